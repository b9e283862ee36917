//! Sea charts: [`GridMap`], whatever it was made from (a text chart, a Moving AI map, or
//! coastline polygons through [`coast`]), with its [`GeoRef`] when it has one.

pub mod coast;
pub mod georef;
pub mod moves;
pub mod route;

use std::path::Path;

pub use georef::GeoRef;
pub use moves::Connectivity;

use crate::error::{Error, ParseError, Result};

/// A cell `(row, column)`, row 0 at the top.
pub type Cell = (usize, usize);

/// The widest and tallest chart accepted; larger inputs are almost surely not a chart (and a
/// 100 MB line must not become a 100 MB network input).
pub const MAX_SIDE: usize = 4096;

/// A sea chart on a grid: free water or obstacles (reefs), with a start and a goal.
#[derive(Debug, Clone, PartialEq)]
pub struct GridMap {
    height: usize,
    width: usize,
    blocked: Vec<bool>,
    /// Where the start and goal are, when the chart itself gives them (text charts).
    pub start: Option<Cell>,
    pub goal: Option<Cell>,
    /// Where the chart came from, for messages.
    pub source: String,
    /// `(line, column)` of `S` and `G` in the source file, for messages.
    pub start_at: Option<(usize, usize)>,
    pub goal_at: Option<(usize, usize)>,
    /// What was read past and ignored (text after a Moving AI map's rows), for the command
    /// to show once.
    pub warnings: Vec<String>,
    /// Where the chart lies on the Earth, when its comment lines say (`ipd3qn chart`).
    pub georef: Option<GeoRef>,
}

impl GridMap {
    /// A chart of `blocked` cells (row-major), without start or goal.
    pub fn from_blocked(height: usize, width: usize, blocked: Vec<bool>, source: impl Into<String>) -> Self {
        assert_eq!(blocked.len(), height * width, "one flag a cell");
        GridMap {
            height,
            width,
            blocked,
            start: None,
            goal: None,
            source: source.into(),
            start_at: None,
            goal_at: None,
            warnings: Vec::new(),
            georef: None,
        }
    }

    /// The chart as text: `;` lines of its georeference (if any), then one row a line.
    pub fn to_text(&self, header: &str) -> String {
        let mut out = String::with_capacity(header.len() + self.height * (self.width + 1));
        out.push_str(header);
        for row in 0..self.height {
            for col in 0..self.width {
                out.push(match (self.start == Some((row, col)), self.goal == Some((row, col))) {
                    (true, _) => 'S',
                    (_, true) => 'G',
                    _ if self.is_blocked((row, col)) => '#',
                    _ => '.',
                });
            }
            out.push('\n');
        }
        out
    }

    /// The fraction of cells that are blocked.
    pub fn land_fraction(&self) -> f64 {
        self.obstacle_count() as f64 / (self.height * self.width) as f64
    }

    /// A cell given as lon/lat, on a georeferenced chart; `what` names it in messages.
    pub fn cell_at_lonlat(&self, lon: f64, lat: f64, what: &str) -> Result<Cell> {
        let Some(georef) = &self.georef else {
            return Err(Error::invalid(
                format!(
                    "{}: the {what} is given in lon/lat, but the chart is not georeferenced",
                    self.source
                ),
                "give it as a cell ROW,COL, or use a chart made by `ipd3qn chart` (its ';' lines carry a bbox)",
            ));
        };
        let [w, _, e, n] = georef.bbox;
        let cell = georef.cell_of(lon, lat).ok_or_else(|| {
            Error::invalid(
                format!(
                    "{}: the {what} {lon},{lat} is outside the chart ({}x{} cells over lon {w}..{e}, lat {}..{n})",
                    self.source,
                    self.width,
                    self.height,
                    georef.from_xy(0.0, self.height as f64 * georef.cell_m).1
                ),
                "give a position inside the chart, as LON,LAT",
            )
        })?;
        self.check_free(cell, what)?;
        Ok(cell)
    }

    /// A chart from rows of `.`, `#`, `S`, `G` (for tests and generated charts).
    pub fn from_rows(rows: &[&str]) -> Result<Self> {
        Self::parse(&rows.join("\n"), "<rows>")
    }

    pub fn height(&self) -> usize {
        self.height
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn in_bounds(&self, row: isize, col: isize) -> bool {
        row >= 0 && col >= 0 && (row as usize) < self.height && (col as usize) < self.width
    }

    pub fn is_blocked(&self, (row, col): Cell) -> bool {
        self.blocked[row * self.width + col]
    }

    pub fn obstacle_count(&self) -> usize {
        self.blocked.iter().filter(|b| **b).count()
    }

    /// Reads a chart file: a Moving AI `.map` (first line `type ...`) or the text format.
    pub fn load(path: &Path) -> Result<Self> {
        let name = path.display().to_string();
        let meta = std::fs::metadata(path).map_err(|e| Error::io(path, "cannot read the map", e))?;
        if meta.len() > (MAX_SIDE * (MAX_SIDE + 2) + 4096) as u64 {
            return Err(ParseError::file(
                &name,
                format!(
                    "the file is {} bytes, too large for a chart of at most {MAX_SIDE}x{MAX_SIDE} cells",
                    meta.len()
                ),
                "give a chart file: one row of cells per line",
            )
            .into());
        }
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, "cannot read the map", e))?;
        let text = String::from_utf8(bytes).map_err(|e| {
            let upto = &e.as_bytes()[..e.utf8_error().valid_up_to()];
            let line = upto.iter().filter(|b| **b == b'\n').count() + 1;
            let column = upto.iter().rev().take_while(|b| **b != b'\n').count() + 1;
            Error::from(ParseError::at(
                &name,
                line,
                column,
                "the file is not UTF-8 text",
                "save the chart as plain text",
            ))
        })?;
        Self::parse(&text, &name)
    }

    /// Parses a chart; `source` names it in error messages.
    pub fn parse(text: &str, source: &str) -> Result<Self> {
        let first = text.lines().find(|l| !l.trim().is_empty()).unwrap_or("");
        if first.trim_start().starts_with("type ") {
            parse_moving_ai(text, source)
        } else {
            parse_text(text, source)
        }
    }

    /// The cell's start or goal given explicitly (Moving AI maps, `--start`/`--goal`): checks
    /// that it is on the chart and free.
    pub fn check_free(&self, cell: Cell, what: &str) -> Result<()> {
        if cell.0 >= self.height || cell.1 >= self.width {
            return Err(Error::invalid(
                format!(
                    "{}: the {what} (row {}, column {}) is off the {}x{} chart",
                    self.source, cell.0, cell.1, self.height, self.width
                ),
                format!("give a row below {} and a column below {}", self.height, self.width),
            ));
        }
        if self.is_blocked(cell) {
            return Err(Error::invalid(
                format!(
                    "{}: the {what} (row {}, column {}) is on an obstacle",
                    self.source, cell.0, cell.1
                ),
                "choose a free-water cell",
            ));
        }
        Ok(())
    }
}

/// The cells of one row of a text chart (row `height`, on line `line_no`) onto `blocked`,
/// with the `S` and `G` it holds; its length.
fn parse_row(
    line: &str,
    (line_no, height): (usize, usize),
    source: &str,
    blocked: &mut Vec<bool>,
    [start, goal]: [&mut Option<(Cell, (usize, usize))>; 2],
) -> Result<usize> {
    const HELP: &str = "a chart uses '.' free water, '#' obstacle (reef), 'S' start, 'G' goal";
    let mut len = 0;
    for (col, ch) in line.chars().enumerate() {
        if col >= MAX_SIDE {
            return Err(ParseError::at(
                source,
                line_no,
                col + 1,
                format!("the row is wider than {MAX_SIDE} cells"),
                "a chart has at most 4096 columns; check that this is a chart file",
            )
            .into());
        }
        let cell = (height, col);
        let is_blocked = match ch {
            '.' => false,
            '#' => true,
            'S' | 'G' => {
                let slot = if ch == 'S' { &mut *start } else { &mut *goal };
                if let Some((_, (l, c))) = slot {
                    let what = if ch == 'S' { "start" } else { "goal" };
                    return Err(ParseError::at(
                        source,
                        line_no,
                        col + 1,
                        format!("a second {what} '{ch}' (the first is at {l}:{c})"),
                        format!("a chart has exactly one {what}; make one of them '.'"),
                    )
                    .into());
                }
                *slot = Some((cell, (line_no, col + 1)));
                false
            }
            other => {
                return Err(
                    ParseError::at(source, line_no, col + 1, format!("unknown character {other:?}"), HELP).into(),
                );
            }
        };
        blocked.push(is_blocked);
        len += 1;
    }
    Ok(len)
}

/// The georeference the chart's `;` lines give, checked against its `(height, width)`.
fn georef_of(comments: &[(usize, &str)], source: &str, (height, width): (usize, usize)) -> Result<Option<GeoRef>> {
    Ok(match GeoRef::from_comments(comments, source) {
        Some(Ok(g)) => {
            if g.size() != (height, width) {
                let (rows, cols) = g.size();
                return Err(ParseError::file(
                    source,
                    format!(
                        "the georeference gives {cols}x{rows} cells but the chart has {width}x{height} (columns x rows)"
                    ),
                    "remake the chart with `ipd3qn chart`, or fix its bbox or cell size",
                )
                .into());
            }
            Some(g)
        }
        Some(Err(e)) => return Err(e),
        None => None,
    })
}

fn parse_text(text: &str, source: &str) -> Result<GridMap> {
    const HELP: &str = "a chart uses '.' free water, '#' obstacle (reef), 'S' start, 'G' goal";
    let mut blocked = Vec::new();
    let mut width: Option<(usize, usize)> = None; // (width, line of the first row)
    let mut height = 0;
    let mut start: Option<(Cell, (usize, usize))> = None;
    let mut goal: Option<(Cell, (usize, usize))> = None;
    let mut comments = Vec::new();
    for (index, raw) in text.split('\n').enumerate() {
        let line_no = index + 1;
        let line = raw.strip_suffix('\r').unwrap_or(raw);
        if line.starts_with(';') {
            comments.push((line_no, line));
            continue;
        }
        if line.trim().is_empty() {
            continue;
        }
        let len = parse_row(line, (line_no, height), source, &mut blocked, [&mut start, &mut goal])?;
        match width {
            None => width = Some((len, line_no)),
            Some((w, first)) if w != len => {
                return Err(ParseError::at(
                    source,
                    line_no,
                    len.min(w) + 1,
                    format!("this row has {len} cells but the first row (line {first}) has {w}"),
                    "all rows of a chart must have the same length",
                )
                .into());
            }
            Some(_) => {}
        }
        height += 1;
        if height > MAX_SIDE {
            return Err(ParseError::at(
                source,
                line_no,
                1,
                format!("the chart is taller than {MAX_SIDE} rows"),
                "a chart has at most 4096 rows",
            )
            .into());
        }
    }
    let Some((width, _)) = width else {
        return Err(ParseError::file(source, "the chart has no rows", HELP).into());
    };
    // A chart without S or G is whole: the start and goal then come from --start/--goal.
    let georef = georef_of(&comments, source, (height, width))?;
    Ok(GridMap {
        height,
        width,
        blocked,
        start: start.map(|s| s.0),
        goal: goal.map(|g| g.0),
        source: source.to_string(),
        start_at: start.map(|s| s.1),
        goal_at: goal.map(|g| g.1),
        warnings: Vec::new(),
        georef,
    })
}

/// The next non-blank line of a Moving AI header, which must be `key ...`: its line number
/// and the rest of the line.
fn moving_ai_header<'a>(
    lines: &mut impl Iterator<Item = (usize, &'a str)>,
    key: &str,
    source: &str,
) -> Result<(usize, String)> {
    for (no, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let mut parts = line.split_whitespace();
        if parts.next() != Some(key) {
            return Err(ParseError::at(
                source,
                no,
                1,
                format!("expected the header line '{key} ...', found {:?}", truncate(line)),
                "a Moving AI map starts with the lines 'type octile', 'height H', 'width W', 'map'",
            )
            .into());
        }
        return Ok((no, parts.collect::<Vec<_>>().join(" ")));
    }
    Err(ParseError::file(
        source,
        format!("the header line '{key}' is missing"),
        "a Moving AI map starts with the lines 'type octile', 'height H', 'width W', 'map'",
    )
    .into())
}

/// The Moving AI benchmark format: `type octile`, `height H`, `width W`, `map`, then H rows
/// of W characters. Passable: `.`, `G`, `S` (terrain there, not start and goal); blocked:
/// everything else (`@`, `O`, `T`, `W`).
fn parse_moving_ai(text: &str, source: &str) -> Result<GridMap> {
    let mut lines = text
        .split('\n')
        .enumerate()
        .map(|(i, l)| (i + 1, l.strip_suffix('\r').unwrap_or(l)));
    let mut header = |key: &str| moving_ai_header(&mut lines, key, source);
    header("type")?;
    let mut number = |key: &str| -> Result<usize> {
        let (no, value) = header(key)?;
        match value.parse::<usize>() {
            Ok(n) if (1..=MAX_SIDE).contains(&n) => Ok(n),
            _ => Err(ParseError::at(
                source,
                no,
                key.len() + 2,
                format!("{key} {value:?} is not a whole number from 1 to {MAX_SIDE}"),
                format!("write '{key} N'"),
            )
            .into()),
        }
    };
    let height = number("height")?;
    let width = number("width")?;
    header("map")?;
    let mut blocked = Vec::with_capacity(height * width);
    let mut rows = 0;
    let mut last_line = 0;
    let mut warnings = Vec::new();
    for (no, line) in lines {
        last_line = no;
        if rows == height {
            if line.trim().is_empty() {
                continue;
            }
            // As the reference loaders do: exactly `height` rows are the map; published
            // copies often append text (a citation block, say), which is not the map's.
            warnings.push(format!(
                "{source}:{no}: ignored the text from here to the end of the file: the map's {height} rows (its header's height) end before it"
            ));
            break;
        }
        let cells: Vec<char> = line.chars().take(width + 1).collect();
        if cells.len() != width {
            return Err(ParseError::at(
                source,
                no,
                cells.len().min(width) + 1,
                format!(
                    "row {} has {} cells but the header says width {width}",
                    rows,
                    if cells.len() > width {
                        format!("more than {width}")
                    } else {
                        cells.len().to_string()
                    }
                ),
                "every row must have exactly 'width' characters",
            )
            .into());
        }
        blocked.extend(cells.iter().map(|c| !matches!(c, '.' | 'G' | 'S')));
        rows += 1;
    }
    if rows < height {
        return Err(ParseError::at(
            source,
            last_line.max(1),
            1,
            format!("the map has {rows} rows but the header says height {height}"),
            "add the missing rows or fix 'height'",
        )
        .into());
    }
    Ok(GridMap {
        height,
        width,
        blocked,
        start: None,
        goal: None,
        source: source.to_string(),
        start_at: None,
        goal_at: None,
        warnings,
        georef: None,
    })
}

fn truncate(line: &str) -> String {
    line.chars().take(40).collect()
}

/// One problem of a Moving AI `.scen` file.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub bucket: u32,
    pub map: String,
    pub width: usize,
    pub height: usize,
    /// `(row, column)`, converted from the file's `(x, y)`.
    pub start: Cell,
    pub goal: Cell,
    /// Optimal length for 8-way moves (cost 1 straight, sqrt(2) diagonal, no corner cutting).
    pub optimal_length: f64,
    /// 1-based line in the file.
    pub line: usize,
}

const FIELDS: &str = "bucket, map, width, height, start x, start y, goal x, goal y, optimal length";

/// Parses a Moving AI `.scen` file: `version 1`, then 9 tab-separated fields a line.
pub fn parse_scenarios(text: &str, source: &str) -> Result<Vec<Scenario>> {
    parse_scenarios_with_warnings(text, source).map(|(problems, _)| problems)
}

/// As [`parse_scenarios`], with the warning when text after the problems was ignored: the
/// file ends at the first line after its problems that is not a problem line, unless a
/// problem line follows it (then that line is an error).
pub fn parse_scenarios_with_warnings(text: &str, source: &str) -> Result<(Vec<Scenario>, Vec<String>)> {
    let mut out = Vec::new();
    let mut seen_version = false;
    let lines: Vec<(usize, &str)> = text
        .split('\n')
        .enumerate()
        .map(|(i, raw)| (i + 1, raw.strip_suffix('\r').unwrap_or(raw)))
        .collect();
    let mut warnings = Vec::new();
    for (k, &(no, line)) in lines.iter().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        if !seen_version {
            seen_version = true;
            if line.trim_start().starts_with("version") {
                continue;
            }
        }
        match parse_problem(line, no, source) {
            Ok(p) => out.push(p),
            Err(e) => {
                let more_problems = lines[k + 1..]
                    .iter()
                    .any(|&(n, l)| !l.trim().is_empty() && parse_problem(l, n, source).is_ok());
                if out.is_empty() || more_problems {
                    return Err(e);
                }
                warnings.push(format!(
                    "{source}:{no}: ignored the text from here to the end of the file: it is not a problem line ({FIELDS}), and none follows"
                ));
                break;
            }
        }
    }
    if out.is_empty() {
        return Err(ParseError::file(
            source,
            "the scenario file has no problems",
            format!("after 'version 1', each line has: {FIELDS}"),
        )
        .into());
    }
    Ok((out, warnings))
}

/// One problem line of a `.scen` file (line `no`).
fn parse_problem(line: &str, no: usize, source: &str) -> Result<Scenario> {
    let fields: Vec<&str> = line.split('\t').collect();
    if fields.len() != 9 {
        return Err(ParseError::at(
            source,
            no,
            1,
            format!("{} tab-separated fields, expected 9", fields.len()),
            format!("each line has: {FIELDS}"),
        )
        .into());
    }
    let column_of = |k: usize| fields[..k].iter().map(|f| f.chars().count() + 1).sum::<usize>() + 1;
    let int = |k: usize, name: &str| -> Result<usize> {
        fields[k].trim().parse::<usize>().map_err(|_| {
            ParseError::at(
                source,
                no,
                column_of(k),
                format!("{name} {:?} is not a whole number", truncate(fields[k])),
                format!("each line has: {FIELDS}"),
            )
            .into()
        })
    };
    let bucket = int(0, "bucket")? as u32;
    let width = int(2, "width")?;
    let height = int(3, "height")?;
    let sx = int(4, "start x")?;
    let sy = int(5, "start y")?;
    let gx = int(6, "goal x")?;
    let gy = int(7, "goal y")?;
    let optimal_length = match fields[8].trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => v,
        _ => {
            return Err(ParseError::at(
                source,
                no,
                column_of(8),
                format!("optimal length {:?} is not a non-negative number", truncate(fields[8])),
                format!("each line has: {FIELDS}"),
            )
            .into());
        }
    };
    Ok(Scenario {
        bucket,
        map: fields[1].to_string(),
        width,
        height,
        start: (sy, sx),
        goal: (gy, gx),
        optimal_length,
        line: no,
    })
}
