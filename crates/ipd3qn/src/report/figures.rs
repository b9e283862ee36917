//! Figures as PNG and SVG (plotters), written atomically. Text is drawn with DejaVu Sans,
//! embedded, so a figure looks the same on a machine without fonts.

use std::path::Path;

use crate::env::{Cell, GridMap};
use crate::output::atomic_write;
use crate::{Error, Result};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::layout::register_font;

/// A colour per series, colour-blind safe (Okabe-Ito), IPD3QN's always the same.
pub fn colour(k: usize) -> RGBColor {
    const OKABE_ITO: [RGBColor; 8] = [
        RGBColor(230, 159, 0),
        RGBColor(86, 180, 233),
        RGBColor(0, 158, 115),
        RGBColor(204, 121, 167),
        RGBColor(0, 114, 178),
        RGBColor(213, 94, 0),
        RGBColor(0, 0, 0),
        RGBColor(240, 228, 66),
    ];
    OKABE_ITO[k % OKABE_ITO.len()]
}

/// Renders `draw` to `stem.png` and `stem.svg`.
pub(crate) fn render(
    stem: &Path,
    size: (u32, u32),
    draw: &dyn Fn(DrawingArea<SVGBackend, Shift>) -> Result<()>,
    draw_png: &dyn Fn(DrawingArea<BitMapBackend, Shift>) -> Result<()>,
) -> Result<()> {
    register_font();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        draw(root)?;
    }
    atomic_write(&stem.with_extension("svg"), svg.as_bytes())?;
    let (width, height) = size;
    let mut pixels = vec![0u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, size).into_drawing_area();
        draw_png(root)?;
    }
    atomic_write(&stem.with_extension("png"), &encode_png(&pixels, size)?)?;
    Ok(())
}

/// RGB `pixels` as a PNG file, encoded as plotters' own file backend encodes it (through
/// image-rs: the `png` crate with fast compression and adaptive filtering), so that the
/// figures are byte for byte what they were without pulling in image-rs's other codecs.
fn encode_png(pixels: &[u8], (width, height): (u32, u32)) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Fast);
    encoder.set_filter(png::FilterType::Sub);
    encoder.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
    let mut writer = encoder.write_header().map_err(err)?;
    writer.write_image_data(pixels).map_err(err)?;
    writer.finish().map_err(err)?;
    Ok(bytes)
}

fn err<E: std::fmt::Debug>(e: E) -> Error {
    Error::msg(format!("drawing failed: {e:?}"))
}

/// The mean score across seeds, smoothed, at training episodes `x`, with a 95% band (empty
/// when fewer than [`crate::metrics::MIN_INTERVAL_N`] seeds make it).
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    pub group: String,
    pub label: String,
    pub x: Vec<f64>,
    pub mean: Vec<f64>,
    pub low: Vec<f64>,
    pub high: Vec<f64>,
}

/// A learning-curve figure (the paper's Figures 2-4): one line per curve with its 95% band,
/// and the convergence threshold M dashed.
pub struct CurveFigure<'a> {
    pub title: String,
    pub y_label: String,
    pub curves: &'a [Curve],
    pub threshold: Option<f64>,
}

/// The title, wrapped to the figure's width: the chart's area below it, and the caption
/// to give the chart when the title fits on one line (a longer one is drawn centred above
/// the area, line by line).
fn split_title<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<(DrawingArea<DB, Shift>, Option<String>)> {
    let (width, _) = root.dim_in_pixel();
    let title = super::layout::wrap(title, 22.0, width.saturating_sub(24));
    let (head, area) = if title.len() > 1 {
        root.split_vertically(12 + 26 * title.len() as u32)
    } else {
        root.split_vertically(0)
    };
    if let [one] = title.as_slice() {
        return Ok((area, Some(one.clone())));
    }
    let centred = plotters::style::text_anchor::Pos::new(
        plotters::style::text_anchor::HPos::Center,
        plotters::style::text_anchor::VPos::Top,
    );
    for (i, line) in title.iter().enumerate() {
        head.draw(&Text::new(
            line.clone(),
            (width as i32 / 2, 10 + 26 * i as i32),
            ("sans-serif", 22).into_font().color(&BLACK).pos(centred),
        ))
        .map_err(err)?;
    }
    Ok((area, None))
}

impl CurveFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<()> {
        root.fill(&WHITE).map_err(err)?;
        let len = self
            .curves
            .iter()
            .filter_map(|c| c.x.last().copied())
            .fold(2.0, f64::max);
        let (lo, hi) = self.value_range();
        let pad = ((hi - lo) * 0.05).max(1e-9);
        let (area, caption) = split_title(&root, &self.title)?;
        let mut builder = ChartBuilder::on(&area);
        if let Some(one) = &caption {
            builder.caption(one, ("sans-serif", 22));
        }
        let mut chart = builder
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(65)
            .build_cartesian_2d(1f64..len, (lo - pad)..(hi + pad))
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("training episode")
            .y_desc(&self.y_label)
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_label_formatter(&|y| {
                if (hi - lo) >= 20.0 {
                    format!("{y:.0}")
                } else {
                    format!("{y:.2}")
                }
            })
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 16))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(err)?;
        for (k, c) in self.curves.iter().enumerate() {
            if c.low.is_empty() {
                continue;
            }
            let colour = colour(k);
            let mut band: Vec<(f64, f64)> = c.x.iter().copied().zip(c.high.iter().copied()).collect();
            band.extend(c.x.iter().copied().zip(c.low.iter().copied()).rev());
            chart
                .draw_series(std::iter::once(Polygon::new(band, colour.mix(0.18))))
                .map_err(err)?;
        }
        for (k, c) in self.curves.iter().enumerate() {
            let colour = colour(k);
            chart
                .draw_series(LineSeries::new(
                    c.x.iter().copied().zip(c.mean.iter().copied()),
                    colour.stroke_width(2),
                ))
                .map_err(err)?
                .label(c.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], colour.stroke_width(3)));
        }
        if let Some(m) = self.threshold {
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(1.0, m), (len, m)],
                    8,
                    5,
                    BLACK.mix(0.7).stroke_width(1),
                ))
                .map_err(err)?
                .label(format!("threshold M = {m}"))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], BLACK.mix(0.7)));
        }
        let corner = self.legend_corner(chart.plotting_area().dim_in_pixel(), len, (lo, hi, pad));
        chart
            .configure_series_labels()
            .position(corner)
            .label_font(("sans-serif", 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
        Ok(())
    }

    /// The lowest and highest value drawn: the band when there is one (5 seeds or more),
    /// else the mean, and the threshold.
    fn value_range(&self) -> (f64, f64) {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for c in self.curves {
            for v in c.low.iter().chain(&c.high).chain(&c.mean) {
                lo = lo.min(*v);
                hi = hi.max(*v);
            }
        }
        if let Some(m) = self.threshold {
            lo = lo.min(m);
            hi = hi.max(m);
        }
        if !lo.is_finite() || !hi.is_finite() {
            (lo, hi) = (0.0, 1.0);
        }
        (lo, hi)
    }

    /// The legend's corner: where it hides the fewest points of the curves, in a plotting
    /// area of `(pw, ph)` pixels spanning episodes `1..len` and values `lo - pad..hi + pad`.
    fn legend_corner(&self, (pw, ph): (u32, u32), len: f64, (lo, hi, pad): (f64, f64, f64)) -> SeriesLabelPosition {
        let labels = self.curves.len() + usize::from(self.threshold.is_some());
        let widest = self
            .curves
            .iter()
            .map(|c| super::layout::text_width(&c.label, 14.0))
            .max()
            .unwrap_or(0);
        let box_frac = ((widest + 50) as f64 / pw as f64, (labels * 20 + 10) as f64 / ph as f64);
        let (span_x, span_y) = ((len - 1.0).max(1e-9), (hi - lo + 2.0 * pad).max(1e-9));
        let points = self.curves.iter().flat_map(|c| {
            c.x.iter()
                .zip(&c.mean)
                .map(move |(x, y)| ((x - 1.0) / span_x, (y - lo + pad) / span_y))
        });
        super::layout::emptiest_corner(points, box_frac)
    }

    pub fn write(&self, stem: &Path) -> Result<()> {
        render(stem, (1000, 620), &|r| self.draw(r), &|r| self.draw(r))
    }
}

/// The chart with a planned path and the shortest path (the paper's Figure 1): obstacles
/// black, water white, the goal yellow, the start marked.
/// A chart figure's size: cells of about `across / max(side)` pixels (at least `min_cell`,
/// at most 70), a title above and a legend below.
/// `below_cells`: how far (in cells) a drawing reaches past the chart's south edge (the goal
/// circle of a goal near it), which the legend must clear.
fn chart_layout(
    map: &GridMap,
    across: u32,
    min_cell: u32,
    title: &str,
    legend: &[&str],
    below_cells: f64,
) -> ChartLayout {
    let cell = (across / map.width().max(map.height()) as u32).clamp(min_cell, 70);
    let (dx, dy) = chart_margin(map);
    let width = cell * map.width() as u32 + 40 + dx as u32;
    // The title's lines at 17 px, 22 apart from y = 8; the chart below them (at 70 when
    // they are at most three).
    let title = super::layout::wrap(title, 17.0, width - 40);
    let y0 = 70.max(8 + 22 * title.len() as i32 + 18);
    let legend = super::layout::legend_rows(legend, 14.0, 20 + dx, width - 40 - dx as u32);
    let rows = legend.iter().map(|l| l.1).max().unwrap_or(0) + 1;
    let below = (below_cells.max(0.0) * cell as f64).ceil() as i32;
    ChartLayout {
        size: (
            width,
            cell * map.height() as u32 + 130 + dy as u32 + (y0 - 70) as u32 + 20 * (rows - 1) as u32 + below as u32,
        ),
        cell: cell as i32,
        origin: (20 + dx, y0),
        legend_y: y0 + map.height() as i32 * cell as i32 + 14 + dy + below,
        title,
        legend,
    }
}

/// Where a chart figure's parts go ([`chart_layout`]).
struct ChartLayout {
    size: (u32, u32),
    /// Pixels per cell.
    cell: i32,
    /// The chart's top-left pixel.
    origin: (i32, i32),
    title: Vec<String>,
    /// The legend's first row; each item's `(x, row)`, rows 20 pixels apart.
    legend_y: i32,
    legend: Vec<(i32, i32)>,
}

/// The chart's left edge and the legend's extra drop: a georeferenced chart leaves room for
/// its latitude labels on the left and longitude labels below.
fn chart_margin(map: &GridMap) -> (i32, i32) {
    if map.georef.is_some() { (52, 22) } else { (0, 0) }
}

/// The land polygons of a georeferenced chart, read from the file its `;` lines name
/// (relative to the chart's folder first), in the grid's metres. `None`, with a warning,
/// when they cannot be read: the figure then shows the cells alone.
pub fn coast_of(map: &GridMap) -> Option<geo::MultiPolygon<f64>> {
    land_of(map).map(|l| l.projected(map.georef.as_ref().expect("land only on a georeferenced chart")))
}

/// The land polygons (lon/lat) a georeferenced chart was made from, found beside the chart
/// or where its header says; `None`, with a warning, when they cannot be read.
pub fn land_of(map: &GridMap) -> Option<crate::map::coast::Land> {
    let georef = map.georef.as_ref()?;
    let land = georef.land.as_ref()?;
    let beside = Path::new(&map.source).parent().map(|d| d.join(land));
    let path = beside
        .filter(|p| p.exists())
        .unwrap_or_else(|| Path::new(land).to_path_buf());
    match crate::map::coast::Land::load(&path) {
        Ok(l) => Some(l),
        Err(e) => {
            eprintln!("warning: the figure shows the chart's cells only: {e}");
            None
        }
    }
}

/// Draws the coastline polygons over the cells, the lon/lat ticks around the chart and a
/// scale bar in km. `(x0, y0)` is the chart's top-left pixel and `px` pixels per metre.
fn draw_coast<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    map: &GridMap,
    coast: Option<&geo::MultiPolygon<f64>>,
    (x0, y0): (i32, i32),
    px: f64,
) -> Result<()> {
    let Some(georef) = &map.georef else { return Ok(()) };
    let at = |x: f64, y: f64| (x0 + (x * px).round() as i32, y0 + (y * px).round() as i32);
    let (wm, hm) = (map.width() as f64 * georef.cell_m, map.height() as f64 * georef.cell_m);
    let clip = |(x, y): (i32, i32)| (x.clamp(x0, at(wm, 0.0).0), y.clamp(y0, at(0.0, hm).1));
    if let Some(coast) = coast {
        draw_land(root, coast, &|x, y| clip(at(x, y)))?;
    }
    let frame = RGBColor(40, 40, 40);
    root.draw(&Rectangle::new([at(0.0, 0.0), at(wm, hm)], frame.stroke_width(1)))
        .map_err(err)?;
    draw_lonlat_ticks(root, georef, (wm, hm), &at)?;
    draw_scale_bar(root, (wm, hm), px, &at)
}

/// The land polygons, filled, their holes as water, and the coastline; `at` gives a point's
/// pixel, clipped to the chart.
fn draw_land<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    coast: &geo::MultiPolygon<f64>,
    at: &dyn Fn(f64, f64) -> (i32, i32),
) -> Result<()> {
    let land = RGBColor(205, 190, 150);
    let water = RGBColor(222, 235, 247);
    for polygon in &coast.0 {
        let ring = |r: &geo::LineString<f64>| -> Vec<(i32, i32)> { r.0.iter().map(|c| at(c.x, c.y)).collect() };
        root.draw(&Polygon::new(ring(polygon.exterior()), land.mix(0.85).filled()))
            .map_err(err)?;
        for hole in polygon.interiors() {
            root.draw(&Polygon::new(ring(hole), water.filled())).map_err(err)?;
        }
        root.draw(&PathElement::new(
            ring(polygon.exterior()),
            RGBColor(90, 70, 40).stroke_width(1),
        ))
        .map_err(err)?;
    }
    Ok(())
}

/// Longitude ticks below and latitude ticks left of a chart `wm` x `hm` metres, at a round
/// step giving 3 to 6 of each.
fn draw_lonlat_ticks<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    georef: &crate::map::GeoRef,
    (wm, hm): (f64, f64),
    at: &dyn Fn(f64, f64) -> (i32, i32),
) -> Result<()> {
    let font = ("sans-serif", 12).into_font().color(&BLACK);
    let frame = RGBColor(40, 40, 40);
    let step_for = |span: f64| {
        [0.01, 0.02, 0.05, 0.1, 0.2, 0.25, 0.5, 1.0, 2.0, 5.0]
            .into_iter()
            .find(|s| span / s <= 6.0)
            .unwrap_or(10.0)
    };
    let (lon_w, lat_n) = georef.from_xy(0.0, 0.0);
    let (lon_e, lat_s) = georef.from_xy(wm, hm);
    let decimals = |s: f64| {
        if s >= 1.0 {
            0
        } else if s >= 0.1 {
            1
        } else {
            2
        }
    };
    let step = step_for(lon_e - lon_w);
    let mut lon = (lon_w / step).ceil() * step;
    while lon <= lon_e + 1e-9 {
        let (x, _) = georef.to_xy(lon, lat_n);
        let (px_x, py) = at(x, hm);
        root.draw(&PathElement::new(
            vec![(px_x, py), (px_x, py + 5)],
            frame.stroke_width(1),
        ))
        .map_err(err)?;
        let label = format!(
            "{:.*}°{}",
            decimals(step),
            lon.abs(),
            if lon >= 0.0 { "E" } else { "W" }
        );
        root.draw(&Text::new(label, (px_x - 18, py + 7), font.clone()))
            .map_err(err)?;
        lon += step;
    }
    let step = step_for(lat_n - lat_s);
    let mut lat = (lat_s / step).ceil() * step;
    while lat <= lat_n + 1e-9 {
        let (_, y) = georef.to_xy(lon_w, lat);
        let (px_x, py) = at(0.0, y);
        root.draw(&PathElement::new(
            vec![(px_x - 5, py), (px_x, py)],
            frame.stroke_width(1),
        ))
        .map_err(err)?;
        let label = format!(
            "{:.*}°{}",
            decimals(step),
            lat.abs(),
            if lat >= 0.0 { "N" } else { "S" }
        );
        root.draw(&Text::new(label, (px_x - 50, py - 6), font.clone()))
            .map_err(err)?;
        lat += step;
    }
    Ok(())
}

/// A scale bar of a round length near a quarter of the chart's width, bottom left.
fn draw_scale_bar<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    (wm, hm): (f64, f64),
    px: f64,
    at: &dyn Fn(f64, f64) -> (i32, i32),
) -> Result<()> {
    let font = ("sans-serif", 12).into_font().color(&BLACK);
    let km = [0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0]
        .into_iter()
        .rev()
        .find(|k| k * 1000.0 <= 0.3 * wm)
        .unwrap_or(0.5);
    let (bx, by) = at(0.04 * wm, 0.95 * hm);
    let len = (km * 1000.0 * px).round() as i32;
    root.draw(&Rectangle::new(
        [(bx - 4, by - 20), (bx + len + 4, by + 6)],
        WHITE.mix(0.8).filled(),
    ))
    .map_err(err)?;
    root.draw(&Rectangle::new([(bx, by - 3), (bx + len, by + 3)], BLACK.filled()))
        .map_err(err)?;
    root.draw(&Rectangle::new(
        [(bx + len / 2, by - 3), (bx + len, by + 3)],
        WHITE.filled(),
    ))
    .map_err(err)?;
    root.draw(&Rectangle::new(
        [(bx, by - 3), (bx + len, by + 3)],
        BLACK.stroke_width(1),
    ))
    .map_err(err)?;
    root.draw(&Text::new(format!("{km} km"), (bx, by - 18), font))
        .map_err(err)?;
    Ok(())
}

/// The title lines at the top of a chart figure.
fn draw_title<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, title: &[String], x0: i32) -> Result<()> {
    for (i, line) in title.iter().enumerate() {
        root.draw(&Text::new(
            line.to_string(),
            (x0, 8 + 22 * i as i32),
            ("sans-serif", 17).into_font().color(&BLACK),
        ))
        .map_err(err)?;
    }
    Ok(())
}

/// The maze path figure's legend: label, colour, dashed.
const PATH_LEGEND: [(&str, RGBColor, bool); 4] = [
    ("learned path", RGBColor(213, 94, 0), false),
    ("shortest path", RGBColor(0, 114, 178), true),
    ("start", RGBColor(0, 158, 115), false),
    ("goal", RGBColor(255, 215, 0), false),
];

pub struct PathFigure<'a> {
    pub title: String,
    pub map: &'a GridMap,
    /// The coastline, in the grid's metres, on a georeferenced chart ([`coast_of`]).
    pub coast: Option<&'a geo::MultiPolygon<f64>>,
    pub start: Cell,
    pub goal: Cell,
    pub path: &'a [Cell],
    pub shortest: &'a [Cell],
}

impl PathFigure<'_> {
    pub fn size(&self) -> (u32, u32) {
        self.layout().size
    }

    fn layout(&self) -> ChartLayout {
        chart_layout(self.map, 560, 8, &self.title, &PATH_LEGEND.map(|i| i.0), 0.0)
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<()> {
        root.fill(&WHITE).map_err(err)?;
        let (w, h) = (self.map.width() as i32, self.map.height() as i32);
        let layout = self.layout();
        let cell = layout.cell;
        let (x0, y0) = layout.origin;
        draw_title(&root, &layout.title, 20)?;
        let centre = |(r, c): Cell| (x0 + c as i32 * cell + cell / 2, y0 + r as i32 * cell + cell / 2);
        for r in 0..h {
            for c in 0..w {
                let at = (r as usize, c as usize);
                let fill = if self.map.is_blocked(at) {
                    BLACK
                } else if at == self.goal {
                    RGBColor(255, 215, 0)
                } else {
                    WHITE
                };
                let (x, y) = (x0 + c * cell, y0 + r * cell);
                root.draw(&Rectangle::new([(x, y), (x + cell, y + cell)], fill.filled()))
                    .map_err(err)?;
                root.draw(&Rectangle::new(
                    [(x, y), (x + cell, y + cell)],
                    RGBColor(180, 180, 180).stroke_width(1),
                ))
                .map_err(err)?;
            }
        }
        if let Some(g) = &self.map.georef {
            draw_coast(&root, self.map, self.coast, (x0, y0), cell as f64 / g.cell_m)?;
        }
        let shortest: Vec<(i32, i32)> = self.shortest.iter().map(|&p| centre(p)).collect();
        // The shortest path dashed, drawn segment by segment.
        for pair in shortest.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            let steps = 8;
            for k in (0..steps).step_by(2) {
                let p = |t: i32| (a.0 + (b.0 - a.0) * t / steps, a.1 + (b.1 - a.1) * t / steps);
                root.draw(&PathElement::new(
                    vec![p(k), p(k + 1)],
                    RGBColor(0, 114, 178).stroke_width(3),
                ))
                .map_err(err)?;
            }
        }
        let learned: Vec<(i32, i32)> = self.path.iter().map(|&p| centre(p)).collect();
        root.draw(&PathElement::new(learned.clone(), RGBColor(213, 94, 0).stroke_width(4)))
            .map_err(err)?;
        for &p in &learned {
            root.draw(&Circle::new(p, (cell / 8).max(2), RGBColor(213, 94, 0).filled()))
                .map_err(err)?;
        }
        root.draw(&Circle::new(
            centre(self.start),
            (cell / 3).max(3),
            RGBColor(0, 158, 115).filled(),
        ))
        .map_err(err)?;
        root.draw(&Text::new(
            "S",
            (centre(self.start).0 - cell / 8, centre(self.start).1 - cell / 5),
            ("sans-serif", (cell / 2).max(8)).into_font().color(&WHITE),
        ))
        .map_err(err)?;
        // Legend under the chart.
        for ((label, colour, dashed), &(lx, row)) in PATH_LEGEND.into_iter().zip(&layout.legend) {
            let ly = layout.legend_y + 20 * row;
            if dashed {
                root.draw(&PathElement::new(
                    vec![(lx, ly + 8), (lx + 8, ly + 8)],
                    colour.stroke_width(3),
                ))
                .map_err(err)?;
                root.draw(&PathElement::new(
                    vec![(lx + 14, ly + 8), (lx + 22, ly + 8)],
                    colour.stroke_width(3),
                ))
                .map_err(err)?;
            } else {
                root.draw(&Rectangle::new([(lx, ly + 2), (lx + 22, ly + 14)], colour.filled()))
                    .map_err(err)?;
            }
            root.draw(&Text::new(
                label,
                (lx + 28, ly),
                ("sans-serif", 14).into_font().color(&BLACK),
            ))
            .map_err(err)?;
        }
        root.present().map_err(err)?;
        Ok(())
    }

    pub fn write(&self, stem: &Path) -> Result<()> {
        render(stem, self.size(), &|r| self.draw(r), &|r| self.draw(r))
    }
}

/// The any-angle shortest path (pixels) dashed and the least-time route dotted.
fn draw_reference_routes<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    shortest: &[(i32, i32)],
    fastest: &[(i32, i32)],
) -> Result<()> {
    for pair in shortest.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let len = (((b.0 - a.0).pow(2) + (b.1 - a.1).pow(2)) as f64).sqrt();
        let steps = ((len / 6.0).ceil() as i32).max(2);
        for k in (0..steps).step_by(2) {
            let p = |t: i32| (a.0 + (b.0 - a.0) * t / steps, a.1 + (b.1 - a.1) * t / steps);
            root.draw(&PathElement::new(
                vec![p(k), p(k + 1)],
                RGBColor(0, 114, 178).stroke_width(2),
            ))
            .map_err(err)?;
        }
    }
    // The least-time route in the same current, dotted.
    for pair in fastest.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let len = (((b.0 - a.0).pow(2) + (b.1 - a.1).pow(2)) as f64).sqrt();
        let steps = ((len / 5.0).ceil() as i32).max(1);
        for k in 0..=steps {
            let p = (a.0 + (b.0 - a.0) * k / steps, a.1 + (b.1 - a.1) * k / steps);
            root.draw(&Circle::new(p, 1, LEAST_TIME.filled())).map_err(err)?;
        }
    }
    Ok(())
}

/// A track figure's legend: the least-time route's entry when there is one, and the
/// current's only when there is a current to see.
fn track_legend(least_time: bool, current_max_speed: f64) -> Vec<(&'static str, RGBColor)> {
    let mut items = vec![
        ("track", RGBColor(213, 94, 0)),
        ("any-angle shortest path", RGBColor(0, 114, 178)),
    ];
    if least_time {
        items.push(("least-time route", LEAST_TIME));
    }
    if current_max_speed > 0.0 {
        items.push(("current", RGBColor(100, 100, 200)));
    }
    items.extend([("start", RGBColor(0, 158, 115)), ("goal", RGBColor(230, 159, 0))]);
    items
}

/// The least-time route's colour (Okabe-Ito's reddish purple).
const LEAST_TIME: RGBColor = RGBColor(204, 121, 167);

/// The vessel's track on its chart (`plan --env usv`): the chart, the any-angle shortest path
/// dashed, the least-time route dotted, the track with heading ticks, the current as arrows and vortex cores as circles,
/// the start and the goal circle.
pub struct TrackFigure<'a> {
    pub title: String,
    pub map: &'a GridMap,
    pub cell_m: f64,
    pub goal_radius_m: f64,
    pub path: &'a crate::planners::path::VesselPath,
    pub current: &'a crate::env::usv::current::CurrentField,
    /// The coastline, in the grid's metres, on a georeferenced chart ([`coast_of`]).
    pub coast: Option<&'a geo::MultiPolygon<f64>>,
}

impl TrackFigure<'_> {
    pub fn size(&self) -> (u32, u32) {
        self.layout().size
    }

    fn legend(&self) -> Vec<(&'static str, RGBColor)> {
        track_legend(!self.path.track.least_time_path_m.is_empty(), self.current.max_speed())
    }

    fn layout(&self) -> ChartLayout {
        let labels: Vec<&str> = self.legend().iter().map(|i| i.0).collect();
        // The goal circle may reach below the chart.
        let below = (self.goal_radius_m - self.path.track.goal_m[0]) / self.cell_m;
        chart_layout(self.map, 640, 6, &self.title, &labels, below)
    }

    /// The current on a coarse lattice of arrows (length: 1 m/s = one lattice spacing), and
    /// each vortex's core; `at` gives the pixel of `(north, east)`.
    fn draw_current<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        at: &dyn Fn(f64, f64) -> (i32, i32),
    ) -> Result<()> {
        let (w, h) = (self.map.width() as i32, self.map.height() as i32);
        let px = self.layout().cell as f64 / self.cell_m;
        let every = (w.max(h) / 12).max(1);
        let spacing = every as f64 * self.cell_m;
        for r in (0..h).step_by(every as usize) {
            for c in (0..w).step_by(every as usize) {
                let (n, e) = (
                    (h - r) as f64 * self.cell_m - 0.5 * spacing,
                    (c as f64 + 0.5) * self.cell_m * every as f64,
                );
                let (vn, ve) = self.current.at(n, e);
                if vn.hypot(ve) < 1e-6 {
                    continue;
                }
                let scale = 0.8 * spacing / 1.0;
                let (a, b) = (at(n, e), at(n + vn * scale, e + ve * scale));
                root.draw(&PathElement::new(vec![a, b], RGBColor(100, 100, 200).stroke_width(1)))
                    .map_err(err)?;
                root.draw(&Circle::new(b, 2, RGBColor(100, 100, 200).filled()))
                    .map_err(err)?;
            }
        }
        for v in &self.current.vortices {
            root.draw(&Circle::new(
                at(v.north, v.east),
                (v.core_m * px).round().max(2.0) as i32,
                RGBColor(100, 100, 200).stroke_width(2),
            ))
            .map_err(err)?;
        }
        Ok(())
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<()> {
        root.fill(&WHITE).map_err(err)?;
        let (w, h) = (self.map.width() as i32, self.map.height() as i32);
        let layout = self.layout();
        let cell = layout.cell;
        let (x0, y0) = layout.origin;
        draw_title(&root, &layout.title, 20)?;
        let px = cell as f64 / self.cell_m;
        let hm = h as f64 * self.cell_m;
        // (north, east) in metres to pixels.
        let at = |n: f64, e: f64| (x0 + (e * px).round() as i32, y0 + ((hm - n) * px).round() as i32);
        for r in 0..h {
            for c in 0..w {
                let fill = if self.map.is_blocked((r as usize, c as usize)) {
                    RGBColor(60, 60, 60)
                } else {
                    RGBColor(222, 235, 247)
                };
                let (x, y) = (x0 + c * cell, y0 + r * cell);
                root.draw(&Rectangle::new([(x, y), (x + cell, y + cell)], fill.filled()))
                    .map_err(err)?;
            }
        }
        draw_coast(&root, self.map, self.coast, (x0, y0), px)?;
        self.draw_current(&root, &at)?;
        // The any-angle shortest path dashed, the least-time route dotted.
        let shortest: Vec<(i32, i32)> = self.path.track.shortest_path_m.iter().map(|p| at(p[0], p[1])).collect();
        let fastest: Vec<(i32, i32)> = self
            .path
            .track
            .least_time_path_m
            .iter()
            .map(|p| at(p[0], p[1]))
            .collect();
        draw_reference_routes(&root, &shortest, &fastest)?;
        // The goal circle and the start.
        let g = self.path.track.goal_m;
        root.draw(&Circle::new(
            at(g[0], g[1]),
            (self.goal_radius_m * px).round().max(3.0) as i32,
            RGBColor(230, 159, 0).filled(),
        ))
        .map_err(err)?;
        let s = self.path.track.start_m;
        root.draw(&Circle::new(
            at(s[0], s[1]),
            (cell / 3).max(3),
            RGBColor(0, 158, 115).filled(),
        ))
        .map_err(err)?;
        // The track, with a heading tick at every decision.
        let track: Vec<(i32, i32)> = self.path.track.trajectory.iter().map(|p| at(p.north, p.east)).collect();
        root.draw(&PathElement::new(track, RGBColor(213, 94, 0).stroke_width(2)))
            .map_err(err)?;
        let tick = 0.35 * self.cell_m;
        for p in &self.path.track.trajectory {
            let (a, b) = (
                at(p.north, p.east),
                at(p.north + tick * p.psi.cos(), p.east + tick * p.psi.sin()),
            );
            root.draw(&PathElement::new(vec![a, b], RGBColor(213, 94, 0).stroke_width(1)))
                .map_err(err)?;
        }
        for ((label, colour), &(lx, row)) in self.legend().into_iter().zip(&layout.legend) {
            let ly = layout.legend_y + 20 * row;
            root.draw(&Rectangle::new([(lx, ly + 2), (lx + 22, ly + 14)], colour.filled()))
                .map_err(err)?;
            root.draw(&Text::new(
                label,
                (lx + 28, ly),
                ("sans-serif", 14).into_font().color(&BLACK),
            ))
            .map_err(err)?;
        }
        root.present().map_err(err)?;
        Ok(())
    }

    pub fn write(&self, stem: &Path) -> Result<()> {
        render(stem, self.size(), &|r| self.draw(r), &|r| self.draw(r))
    }
}

/// One panel of a [`ScatterFigure`]: a key, whether its axis is logarithmic, and its points
/// as `(series, x, y)` (a choice of non-numbers is plotted at its index).
pub struct Panel {
    /// What the x axis says: the key and, for a choice of non-numbers, which index is which.
    pub x_desc: String,
    pub log_x: bool,
    pub points: Vec<(usize, f64, f64)>,
}

/// The spread of a tuning objective: a panel per key, the objective of each trial against
/// the key's value (log x for a log-uniform key), one colour per algorithm.
pub struct ScatterFigure<'a> {
    pub title: String,
    pub y_label: String,
    pub panels: &'a [Panel],
    pub series: &'a [String],
}

impl ScatterFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<()> {
        root.fill(&WHITE).map_err(err)?;
        let root = root.titled(&self.title, ("sans-serif", 20)).map_err(err)?;
        let n = self.panels.len().max(1);
        let columns = n.min(3);
        let rows = n.div_ceil(columns);
        let areas = root.split_evenly((rows, columns));
        for (Panel { x_desc, log_x, points }, area) in self.panels.iter().zip(areas) {
            let fold = |f: fn(&(usize, f64, f64)) -> f64| {
                points
                    .iter()
                    .map(f)
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
            };
            let (mut x0, mut x1) = fold(|p| p.1);
            let (mut y0, mut y1) = fold(|p| p.2);
            if !x0.is_finite() {
                (x0, x1) = (0.0, 1.0);
            }
            if !y0.is_finite() {
                (y0, y1) = (0.0, 1.0);
            }
            // A constant axis (every trial at one objective) gets a span of its own, so that
            // its ticks do not collapse onto one value.
            let pad = |lo: f64, hi: f64| {
                if hi - lo > 1e-9 * hi.abs().max(1.0) {
                    (hi - lo) * 0.05
                } else {
                    0.5 * hi.abs().max(1.0)
                }
            };
            let (px, py) = (pad(x0, x1), pad(y0, y1));
            let to_x = |x: f64| if *log_x { x.max(1e-300).log10() } else { x };
            let (lx0, lx1) = if *log_x {
                (to_x(x0) - 0.1, to_x(x1) + 0.1)
            } else {
                (x0 - px, x1 + px)
            };
            let mut chart = ChartBuilder::on(&area)
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(55)
                .build_cartesian_2d(lx0..lx1, (y0 - py)..(y1 + py))
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc(if *log_x {
                    format!("log10 {x_desc}")
                } else {
                    x_desc.clone()
                })
                .y_desc(&self.y_label)
                .draw()
                .map_err(err)?;
            for (k, name) in self.series.iter().enumerate() {
                chart
                    .draw_series(
                        points
                            .iter()
                            .filter(|p| p.0 == k)
                            .map(|p| Circle::new((to_x(p.1), p.2), 4, colour(k).filled())),
                    )
                    .map_err(err)?
                    .label(name.as_str())
                    .legend(move |(x, y)| Circle::new((x, y), 4, colour(k).filled()));
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(err)?;
        }
        Ok(())
    }

    pub fn write(&self, stem: &Path) -> Result<()> {
        let rows = self.panels.len().max(1).div_ceil(3) as u32;
        render(stem, (1200, 40 + 360 * rows), &|r| self.draw(r), &|r| self.draw(r))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_current_has_a_legend_entry_only_when_there_is_a_current() {
        let labels = |l: Vec<(&'static str, RGBColor)>| l.into_iter().map(|i| i.0).collect::<Vec<_>>();
        assert!(!labels(track_legend(true, 0.0)).contains(&"current"));
        assert!(labels(track_legend(true, 0.5)).contains(&"current"));
        assert!(!labels(track_legend(false, 0.5)).contains(&"least-time route"));
    }

    /// A spread whose objective is the same in every trial keeps distinct y ticks (they
    /// collapsed onto one value when the axis spanned 1e-9).
    #[test]
    fn a_constant_objective_keeps_distinct_ticks() {
        let dir = std::env::temp_dir().join(format!("ipd3qn-spread-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let panels = [Panel {
            x_desc: "agent.lr".into(),
            log_x: true,
            points: vec![(0, 0.001, 1001.0), (0, 0.01, 1001.0), (1, 0.1, 1001.0)],
        }];
        let series = ["dqn".to_string(), "ipd3qn".to_string()];
        ScatterFigure {
            title: "spread".into(),
            y_label: "episode".into(),
            panels: &panels,
            series: &series,
        }
        .write(&dir.join("spread"))
        .unwrap();
        let svg = std::fs::read_to_string(dir.join("spread.svg")).unwrap();
        // The y tick labels: right-aligned texts (`text-anchor="end"`).
        let ticks: std::collections::BTreeSet<&str> = svg
            .split("text-anchor=\"end\"")
            .skip(1)
            .filter_map(|t| t.split('>').nth(1)?.split('<').next())
            .map(str::trim)
            .collect();
        assert!(ticks.len() >= 3, "{ticks:?}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
