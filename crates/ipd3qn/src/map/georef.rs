//! Where a chart lies on the Earth: its bbox, its cell size and the projection between
//! lon/lat (WGS84) and the chart's cells.
//!
//! The projection is the local equirectangular one at the bbox's mid-latitude, with the
//! IUGG mean Earth radius R = 6371008.8 m: a degree of longitude is `R cos(lat_mid) pi/180`
//! metres and a degree of latitude `R pi/180`. The grid starts at the bbox's north-west
//! corner; row 0 is the northern edge. Its east-west scale is exact at the mid-latitude and
//! off by `tan(lat) * dlat` at the north and south edges, so over a 50 km chart its distances
//! agree with the haversine distance within 0.2% at 30 N, 0.5% up to 52 N, and 0.7% at 60 N
//! (all tested).

use crate::error::{Error, Result};
use crate::map::{Cell, MAX_SIDE};

/// The mean Earth radius (IUGG), metres.
pub const EARTH_RADIUS_M: f64 = 6_371_008.8;

/// How to write a bbox, for messages.
pub const BBOX_HELP: &str =
    "write the bbox as LON0,LAT0,LON1,LAT1 (west, south, east, north, in degrees), e.g. 121.85,29.75,122.45,30.25";

/// A chart's georeference.
#[derive(Debug, Clone, PartialEq)]
pub struct GeoRef {
    /// West, south, east, north, degrees.
    pub bbox: [f64; 4],
    /// The side of a square cell, metres.
    pub cell_m: f64,
    /// The land polygons the chart was made from, as the chart names them (for figures).
    pub land: Option<String>,
    /// The safety margin around land that `chart --margin-m` blocked, metres.
    pub margin_m: f64,
}

impl GeoRef {
    /// A georeference, with the bbox and cell checked.
    pub fn new(bbox: [f64; 4], cell_m: f64) -> Result<Self> {
        check_bbox(bbox)?;
        if !(cell_m.is_finite() && cell_m > 0.0) {
            return Err(Error::invalid(
                format!("the cell size {cell_m} m is not a positive number"),
                "give --cell-m in metres, e.g. 500",
            ));
        }
        let georef = GeoRef {
            bbox,
            cell_m,
            land: None,
            margin_m: 0.0,
        };
        let (w, h) = georef.extent_m();
        let (rows, cols) = georef.size();
        if rows > MAX_SIDE || cols > MAX_SIDE {
            let fits = (w.max(h) / MAX_SIDE as f64).ceil();
            return Err(Error::invalid(
                format!(
                    "the bbox is {:.1} x {:.1} km: {cols}x{rows} cells of {cell_m} m, more than {MAX_SIDE} a side",
                    w / 1000.0,
                    h / 1000.0
                ),
                format!("give --cell-m {fits} or more, or a smaller bbox"),
            ));
        }
        if rows == 0 || cols == 0 {
            return Err(Error::invalid(
                format!("the bbox is {:.0} x {:.0} m, smaller than one cell of {cell_m} m", w, h),
                format!("give --cell-m {} or less, or a larger bbox", w.min(h).floor().max(1.0)),
            ));
        }
        Ok(georef)
    }

    /// The latitude the projection is taken at: the bbox's middle.
    pub fn lat_mid(&self) -> f64 {
        0.5 * (self.bbox[1] + self.bbox[3])
    }

    /// Metres per degree of longitude and of latitude.
    pub fn metres_per_degree(&self) -> (f64, f64) {
        let per_rad = EARTH_RADIUS_M * std::f64::consts::PI / 180.0;
        (per_rad * self.lat_mid().to_radians().cos(), per_rad)
    }

    /// The bbox's width and height, metres.
    pub fn extent_m(&self) -> (f64, f64) {
        let (mx, my) = self.metres_per_degree();
        ((self.bbox[2] - self.bbox[0]) * mx, (self.bbox[3] - self.bbox[1]) * my)
    }

    /// `(rows, columns)`: `floor(height / cell)`, `floor(width / cell)`.
    pub fn size(&self) -> (usize, usize) {
        let (w, h) = self.extent_m();
        ((h / self.cell_m).floor() as usize, (w / self.cell_m).floor() as usize)
    }

    /// A position in the grid's frame: metres east of the west edge and south of the north
    /// edge.
    pub fn to_xy(&self, lon: f64, lat: f64) -> (f64, f64) {
        let (mx, my) = self.metres_per_degree();
        ((lon - self.bbox[0]) * mx, (self.bbox[3] - lat) * my)
    }

    /// The inverse of [`GeoRef::to_xy`].
    pub fn from_xy(&self, x: f64, y: f64) -> (f64, f64) {
        let (mx, my) = self.metres_per_degree();
        (self.bbox[0] + x / mx, self.bbox[3] - y / my)
    }

    /// The cell a lon/lat lies in, or `None` off the chart.
    pub fn cell_of(&self, lon: f64, lat: f64) -> Option<Cell> {
        let (x, y) = self.to_xy(lon, lat);
        let (rows, cols) = self.size();
        let (col, row) = ((x / self.cell_m).floor(), (y / self.cell_m).floor());
        (col >= 0.0 && row >= 0.0 && (col as usize) < cols && (row as usize) < rows)
            .then_some((row as usize, col as usize))
    }

    /// The lon/lat of a cell's centre.
    pub fn cell_centre(&self, (row, col): Cell) -> (f64, f64) {
        self.from_xy((col as f64 + 0.5) * self.cell_m, (row as f64 + 0.5) * self.cell_m)
    }

    /// The lon/lat of a point in the vessel's frame (metres north of the chart's south edge,
    /// east of its west edge; see `env::usv`).
    pub fn ned_to_lonlat(&self, north: f64, east: f64) -> (f64, f64) {
        let (rows, _) = self.size();
        self.from_xy(east, rows as f64 * self.cell_m - north)
    }

    /// The `;` comment lines a chart file carries: the layout of `maps/coast/*.txt`, then the
    /// land file and margin. [`GeoRef::from_comments`] reads them back.
    pub fn header(&self, title: &str, source: &str, land_fraction: f64) -> String {
        let (rows, cols) = self.size();
        let [w, s, e, n] = self.bbox;
        let mut out = format!(
            "; {title}\n; {source}, bbox {w},{s},{e},{n}; {cols}x{rows} cells of {} m\n\
             ; grid from the north-west corner, equirectangular at latitude {:.4}; land fraction {land_fraction:.4}\n",
            self.cell_m,
            self.lat_mid()
        );
        if let Some(land) = &self.land {
            out.push_str(&format!("; land polygons: {land}; margin {} m\n", self.margin_m));
        }
        out
    }

    /// The georeference in a chart's comment lines (`(line number, text)`), if they carry
    /// one: a `bbox W,S,E,N` and `cells of C m`. `Some(Err)` when they carry a broken one.
    pub fn from_comments(comments: &[(usize, &str)], source: &str) -> Option<Result<GeoRef>> {
        let find = |key: &str| {
            comments.iter().find_map(|&(no, line)| {
                line.find(key)
                    .map(|at| (no, at + key.len() + 1, &line[at + key.len()..]))
            })
        };
        let (bbox_line, bbox_col, rest) = find("bbox ")?;
        let bad = |line: usize, col: usize, what: String, help: &str| -> Option<Result<GeoRef>> {
            Some(Err(crate::error::ParseError::at(source, line, col, what, help).into()))
        };
        let token: String = rest.chars().take_while(|c| !c.is_whitespace() && *c != ';').collect();
        let bbox = match parse_bbox(&token) {
            Ok(b) => b,
            Err(e) => return bad(bbox_line, bbox_col, format!("the chart's georeference: {e}"), BBOX_HELP),
        };
        let Some((cell_line, cell_col, rest)) = find("cells of ") else {
            return bad(
                bbox_line,
                1,
                "the chart gives a bbox but no cell size".into(),
                "add 'NXxNY cells of C m' to the bbox's comment line, as `ipd3qn chart` writes it",
            );
        };
        let cell_m = rest
            .split_whitespace()
            .next()
            .and_then(|t| t.parse::<f64>().ok())
            .filter(|c| c.is_finite() && *c > 0.0);
        let Some(cell_m) = cell_m else {
            return bad(
                cell_line,
                cell_col,
                "the cell size is not a positive number".into(),
                "write 'cells of 500 m'",
            );
        };
        let mut georef = match GeoRef::new(bbox, cell_m) {
            Ok(g) => g,
            Err(e) => return bad(bbox_line, bbox_col, format!("the chart's georeference: {e}"), BBOX_HELP),
        };
        if let Some((_, _, rest)) = find("land polygons: ") {
            let mut parts = rest.split(';');
            georef.land = parts.next().map(|s| s.trim().to_string()).filter(|s| !s.is_empty());
            georef.margin_m = parts
                .next()
                .and_then(|m| m.trim().strip_prefix("margin "))
                .and_then(|m| m.trim_end_matches(" m").trim().parse().ok())
                .unwrap_or(0.0);
        }
        Some(Ok(georef))
    }
}

/// Parses `LON0,LAT0,LON1,LAT1` and checks it ([`check_bbox`]).
pub fn parse_bbox(s: &str) -> Result<[f64; 4]> {
    let values: Vec<Option<f64>> = s.split(',').map(|v| v.trim().parse::<f64>().ok()).collect();
    let bbox: [f64; 4] = match values.as_slice() {
        [Some(a), Some(b), Some(c), Some(d)] => [*a, *b, *c, *d],
        _ => {
            return Err(Error::invalid(
                format!("{s:?} is not a bbox of four numbers"),
                BBOX_HELP,
            ));
        }
    };
    check_bbox(bbox)?;
    Ok(bbox)
}

/// A bbox is finite, in range, and west < east, south < north. A latitude beyond 90 degrees
/// is read as lat/lon given in the wrong order, the most common mistake.
pub fn check_bbox([w, s, e, n]: [f64; 4]) -> Result<()> {
    if ![w, s, e, n].iter().all(|v| v.is_finite()) {
        return Err(Error::invalid(
            format!("the bbox {w},{s},{e},{n} has a value that is not a number"),
            BBOX_HELP,
        ));
    }
    if s.abs() > 90.0 || n.abs() > 90.0 {
        return Err(Error::invalid(
            format!(
                "the bbox {w},{s},{e},{n} has a latitude beyond 90 degrees ({}): latitude and longitude look swapped",
                if s.abs() > 90.0 { s } else { n }
            ),
            format!("the order is longitude first: {BBOX_HELP}"),
        ));
    }
    if w.abs() > 180.0 || e.abs() > 180.0 {
        return Err(Error::invalid(
            format!("the bbox {w},{s},{e},{n} has a longitude beyond 180 degrees"),
            BBOX_HELP,
        ));
    }
    if w >= e || s >= n {
        return Err(Error::invalid(
            format!(
                "the bbox {w},{s},{e},{n} is empty or reversed: {}",
                if w >= e {
                    "its west edge is not west of its east edge"
                } else {
                    "its south edge is not south of its north edge"
                }
            ),
            format!("{BBOX_HELP}; a bbox across the antimeridian is not supported: split it"),
        ));
    }
    if s.abs() >= 89.0 || n.abs() >= 89.0 {
        return Err(Error::invalid(
            format!(
                "the bbox {w},{s},{e},{n} reaches within 1 degree of a pole, where the equirectangular projection fails"
            ),
            "choose an area away from the poles",
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn zhoushan() -> GeoRef {
        GeoRef::new([121.85, 29.75, 122.45, 30.25], 1000.0).unwrap()
    }

    #[test]
    fn the_size_is_the_floor_of_the_extent_over_the_cell() {
        // 0.6 deg at 30 N: 57.8 km; 0.5 deg: 55.6 km.
        assert_eq!(zhoushan().size(), (55, 57));
    }

    #[test]
    fn a_cell_centre_goes_to_lonlat_and_back_to_the_same_cell() {
        let g = zhoushan();
        let (rows, cols) = g.size();
        for row in 0..rows {
            for col in 0..cols {
                let (lon, lat) = g.cell_centre((row, col));
                assert_eq!(g.cell_of(lon, lat), Some((row, col)));
            }
        }
        assert_eq!(g.cell_of(121.84, 30.0), None);
        // The bbox's south strip below the last whole row is off the chart.
        assert_eq!(g.cell_of(122.0, 29.7505), None);
    }

    /// The worst relative error of the projection's distance against haversine, over the
    /// bbox's diagonals and edges.
    fn worst_error(g: &GeoRef) -> f64 {
        use geo::{Distance, Haversine, Point};
        let (w, h) = g.extent_m();
        let mut worst: f64 = 0.0;
        for (a, b) in [
            ((0.0, 0.0), (w, h)),
            ((0.0, h), (w, 0.0)),
            ((0.0, 0.0), (w, 0.0)),
            ((0.0, h), (w, h)),
            ((0.0, 0.0), (0.0, h)),
        ] {
            let (lon0, lat0) = g.from_xy(a.0, a.1);
            let (lon1, lat1) = g.from_xy(b.0, b.1);
            let planar = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
            let sphere = Haversine.distance(Point::new(lon0, lat0), Point::new(lon1, lat1));
            worst = worst.max((planar / sphere - 1.0).abs());
        }
        worst
    }

    /// A bbox of `km` x `km` centred on (lon, lat).
    fn square(lon: f64, lat: f64, km: f64) -> GeoRef {
        let dlat = km * 1000.0 / (EARTH_RADIUS_M * std::f64::consts::PI / 180.0);
        let dlon = dlat / lat.to_radians().cos();
        GeoRef::new(
            [lon - dlon / 2.0, lat - dlat / 2.0, lon + dlon / 2.0, lat + dlat / 2.0],
            250.0,
        )
        .unwrap()
    }

    #[test]
    fn distances_agree_with_haversine_within_half_a_percent_over_50_km() {
        // Zhoushan and the Cyclades.
        for (lon, lat) in [(122.15, 30.0), (25.1, 37.15)] {
            let g = square(lon, lat, 50.0);
            let e = worst_error(&g);
            assert!(e < 0.005, "{lat} N: worst relative error {e}");
            // and it is not trivially exact: the north and south edges differ on the sphere
            assert!(e > 1e-4, "{e}");
        }
    }

    #[test]
    fn the_error_grows_with_latitude_as_tan_lat_times_half_the_height_over_r() {
        // The east-west scale is exact at mid-latitude only and is off by tan(lat) dlat at
        // the north and south edges: 0.69% over 50 km at 60 N, where a fjord chart should be
        // kept smaller or the error accepted (the README says so).
        for lat in [30.0_f64, 45.0, 60.0, 63.5] {
            let g = square(10.0, lat, 50.0);
            let bound = lat.to_radians().tan() * 25_000.0 / EARTH_RADIUS_M;
            let e = worst_error(&g);
            assert!(e < 1.05 * bound && e > 0.8 * bound, "{lat} N: {e} against {bound}");
        }
    }

    #[test]
    fn the_vessel_frame_starts_at_the_charts_south_west_corner() {
        let g = zhoushan();
        let (lon, lat) = g.ned_to_lonlat(0.5 * g.cell_m, 0.5 * g.cell_m);
        assert_eq!(g.cell_of(lon, lat), Some((54, 0)));
    }

    #[test]
    fn bad_bboxes_say_what_is_wrong() {
        let msg = |s: &str| parse_bbox(s).unwrap_err().to_string();
        assert!(
            msg("29.75,121.85,30.25,122.45").contains("look swapped"),
            "{}",
            msg("29.75,121.85,30.25,122.45")
        );
        assert!(msg("1,2,3").contains("four numbers"));
        assert!(msg("200,0,201,1").contains("beyond 180"));
        assert!(msg("10,5,9,6").contains("west edge"));
        assert!(msg("10,6,11,5").contains("south edge"));
        let big = GeoRef::new([0.0, 0.0, 10.0, 10.0], 100.0).unwrap_err().to_string();
        assert!(big.contains("more than 4096") && big.contains("--cell-m 272"), "{big}");
        let small = GeoRef::new([0.0, 0.0, 0.001, 0.001], 500.0).unwrap_err().to_string();
        assert!(small.contains("smaller than one cell"), "{small}");
    }

    #[test]
    fn the_header_reads_back() {
        let mut g = zhoushan();
        g.land = Some("zhoushan.geojson".into());
        g.margin_m = 250.0;
        let text = g.header("zhoushan", "Natural Earth", 0.35);
        let lines: Vec<(usize, &str)> = text.lines().enumerate().map(|(i, l)| (i + 1, l)).collect();
        assert_eq!(GeoRef::from_comments(&lines, "x").unwrap().unwrap(), g);
        assert!(text.contains("57x55 cells of 1000 m"), "{text}");
    }
}
