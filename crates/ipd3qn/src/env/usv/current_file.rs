//! A gridded current read from a NetCDF file (`env.current.file`), as ocean-model products
//! such as CMEMS or HYCOM give it: eastward and northward velocities (m/s) on lon/lat axes
//! (or projected axes in metres), with CF conventions (`units`, `standard_name`,
//! `_FillValue` over land, `scale_factor`/`add_offset` packing), a time axis and perhaps a
//! depth axis.
//!
//! The file's slice is interpolated bilinearly onto the chart's cell centres once
//! ([`CurrentFile::onto`]); between cell centres the env reads it bilinearly again
//! ([`CurrentGrid::at`]). Masked values count as no current. It adds to the uniform and
//! vortex parts of `[env.current]`.
//!
//! Read with `netcdf-reader`, a pure-Rust reader of NetCDF-3 classic and NetCDF-4 (HDF5)
//! files: no system library to install.

use std::path::{Path, PathBuf};

use netcdf_reader::{NcFile, NcSliceInfo, NcSliceInfoElem, NcVariable};

use crate::error::{Error, Result};
use crate::map::GridMap;

/// Names ocean-model products give the eastward and northward velocities, tried in order
/// after the CF `standard_name`s.
const U_NAMES: [&str; 5] = ["uo", "u", "water_u", "ugos", "eastward_velocity"];
const V_NAMES: [&str; 5] = ["vo", "v", "water_v", "vgos", "northward_velocity"];
const U_STANDARD: &str = "eastward_sea_water_velocity";
const V_STANDARD: &str = "northward_sea_water_velocity";

/// The units CF writes for m/s.
fn is_metres_per_second(units: &str) -> bool {
    let u: String = units.split_whitespace().collect::<Vec<_>>().join(" ");
    matches!(
        u.as_str(),
        "m s-1"
            | "m/s"
            | "m s^-1"
            | "m s**-1"
            | "m.s-1"
            | "m.s^-1"
            | "meter second-1"
            | "meters second-1"
            | "metre second-1"
            | "metres second-1"
            | "meters/second"
            | "metres/second"
            | "m sec-1"
    )
}

/// The horizontal axes of the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axes {
    /// Longitude and latitude, degrees: the chart must be georeferenced.
    LonLat,
    /// Metres east and north of the chart's south-west corner (the vessel env's frame).
    Projected,
}

/// One time slice of a file's surface current, on its own grid.
#[derive(Debug, Clone, PartialEq)]
pub struct CurrentFile {
    pub path: PathBuf,
    pub axes: Axes,
    /// Ascending.
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    /// `[iy * nx + ix]`, m/s; NaN where masked.
    pub u: Vec<f64>,
    pub v: Vec<f64>,
    pub u_name: String,
    pub v_name: String,
}

/// The current on a chart's cells (north and east, m/s), read between cell centres
/// bilinearly.
#[derive(Debug, Clone, PartialEq)]
pub struct CurrentGrid {
    height: usize,
    width: usize,
    cell_m: f64,
    /// `[row * width + col]`: (north, east).
    velocity: Vec<(f64, f64)>,
    /// The largest speed of any cell.
    pub max_speed: f64,
}

impl CurrentGrid {
    /// A grid from values at the cell centres, `(north, east)` m/s by `[row * width + col]`.
    pub fn from_cells(height: usize, width: usize, cell_m: f64, velocity: Vec<(f64, f64)>) -> Self {
        assert_eq!(velocity.len(), height * width);
        let max_speed = velocity.iter().map(|v| v.0.hypot(v.1)).fold(0.0, f64::max);
        CurrentGrid {
            height,
            width,
            cell_m,
            velocity,
            max_speed,
        }
    }

    /// The current at `(north, east)` m: bilinear between the four nearest cell centres,
    /// held at the edge value beyond the outer centres.
    pub fn at(&self, north: f64, east: f64) -> (f64, f64) {
        // Continuous cell coordinates of the centres: col + 0.5 east, row + 0.5 south.
        let fx = (east / self.cell_m - 0.5).clamp(0.0, (self.width - 1) as f64);
        let fy = (self.height as f64 - north / self.cell_m - 0.5).clamp(0.0, (self.height - 1) as f64);
        let (c0, r0) = (fx.floor() as usize, fy.floor() as usize);
        let (c1, r1) = ((c0 + 1).min(self.width - 1), (r0 + 1).min(self.height - 1));
        let (tx, ty) = (fx - c0 as f64, fy - r0 as f64);
        let at = |r: usize, c: usize| self.velocity[r * self.width + c];
        let lerp = |a: (f64, f64), b: (f64, f64), t: f64| (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
        lerp(lerp(at(r0, c0), at(r0, c1), tx), lerp(at(r1, c0), at(r1, c1), tx), ty)
    }
}

fn bad(path: &Path, what: impl std::fmt::Display, help: &str) -> Error {
    Error::invalid(format!("{}: {what}", path.display()), help)
}

fn attr_string(var: &NcVariable, name: &str) -> Option<String> {
    var.attribute(name).and_then(|a| a.value.as_string())
}

/// The variable whose `standard_name` is `standard`, else the first of `names` present.
fn find_velocity<'a>(file: &'a NcFile, given: Option<&str>, standard: &str, names: &[&str]) -> Option<&'a NcVariable> {
    let vars = file.variables().ok()?;
    if let Some(name) = given {
        return vars.iter().find(|v| v.name() == name);
    }
    vars.iter()
        .find(|v| attr_string(v, "standard_name").as_deref() == Some(standard))
        .or_else(|| names.iter().find_map(|n| vars.iter().find(|v| v.name() == *n)))
}

/// What a dimension of the velocity variable is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    Time,
    Depth,
    X(Axes),
    Y(Axes),
}

fn role_of(file: &NcFile, dim: &str) -> Option<Role> {
    let var = file.variables().ok()?.iter().find(|v| v.name() == dim);
    let standard = var.and_then(|v| attr_string(v, "standard_name")).unwrap_or_default();
    let units = var.and_then(|v| attr_string(v, "units")).unwrap_or_default();
    let axis = var.and_then(|v| attr_string(v, "axis")).unwrap_or_default();
    let name = dim.to_ascii_lowercase();
    if standard == "longitude" || units.starts_with("degrees_east") || name == "lon" || name == "longitude" {
        Some(Role::X(Axes::LonLat))
    } else if standard == "latitude" || units.starts_with("degrees_north") || name == "lat" || name == "latitude" {
        Some(Role::Y(Axes::LonLat))
    } else if standard == "projection_x_coordinate" || axis == "X" || name == "x" {
        Some(Role::X(Axes::Projected))
    } else if standard == "projection_y_coordinate" || axis == "Y" || name == "y" {
        Some(Role::Y(Axes::Projected))
    } else if standard == "time" || axis == "T" || name == "time" || units.contains(" since ") {
        Some(Role::Time)
    } else if standard == "depth" || axis == "Z" || name == "depth" || name == "lev" || name == "z" {
        Some(Role::Depth)
    } else {
        None
    }
}

impl CurrentFile {
    /// Reads the slice `time` (an index into the time axis; the first depth level, the
    /// surface, when there is a depth axis) of the file's eastward and northward velocities.
    /// `u_name`/`v_name` name the variables; the CF standard names, then the usual product
    /// names, are tried when absent.
    pub fn load(path: &Path, time: usize, u_name: Option<&str>, v_name: Option<&str>) -> Result<Self> {
        let help_file = "give a NetCDF file (classic or NetCDF-4) with CF attributes, e.g. CMEMS's uo/vo";
        let file = NcFile::open(path).map_err(|e| bad(path, format!("cannot read it as NetCDF: {e}"), help_file))?;
        let (u_var, v_var) = velocities(&file, path, u_name, v_name)?;
        let dims: Vec<String> = u_var.dimensions().iter().map(|d| d.name.clone()).collect();
        let v_dims: Vec<String> = v_var.dimensions().iter().map(|d| d.name.clone()).collect();
        if dims != v_dims {
            return Err(bad(
                path,
                format!(
                    "{} is on ({}) but {} on ({})",
                    u_var.name(),
                    dims.join(", "),
                    v_var.name(),
                    v_dims.join(", ")
                ),
                "give both velocities on the same grid",
            ));
        }
        let roles: Vec<Option<Role>> = dims.iter().map(|d| role_of(&file, d)).collect();
        let find = |want: &dyn Fn(Role) -> bool| roles.iter().position(|r| r.is_some_and(want));
        let ix = find(&|r| matches!(r, Role::X(_)));
        let iy = find(&|r| matches!(r, Role::Y(_)));
        let (Some(ix), Some(iy)) = (ix, iy) else {
            return Err(bad(
                path,
                format!(
                    "{} has no horizontal axes among its dimensions ({}): none is longitude/latitude (standard_name, degrees_east/degrees_north) or projection_x/y_coordinate",
                    u_var.name(),
                    dims.join(", ")
                ),
                "give the axes CF attributes (standard_name or units)",
            ));
        };
        let axes = match (roles[ix], roles[iy]) {
            (Some(Role::X(a)), Some(Role::Y(b))) if a == b => a,
            _ => {
                return Err(bad(
                    path,
                    "one horizontal axis is longitude/latitude and the other projected",
                    "give both axes in degrees or both in metres",
                ));
            }
        };
        let selection = selection(path, u_var, &roles, (ix, iy), time)?;
        let read = |var: &NcVariable| -> Result<Vec<f64>> {
            let a = file
                .read_variable_slice_unpacked_masked(var.name(), &selection)
                .map_err(|e| bad(path, format!("cannot read {}: {e}", var.name()), help_file))?;
            Ok(a.iter().copied().collect())
        };
        let axis = |k: usize| -> Result<Vec<f64>> {
            let name = &dims[k];
            let a = file.read_variable_as_f64(name).map_err(|_| {
                bad(
                    path,
                    format!("the axis {name} has no coordinate variable"),
                    "give the axis its values as a variable of the same name",
                )
            })?;
            Ok(a.iter().copied().collect())
        };
        let (x, y) = (axis(ix)?, axis(iy)?);
        let (mut u, mut v) = (read(u_var)?, read(v_var)?);
        // Row-major over the kept dimensions, in the file's order: y then x, or x then y.
        let (nx, ny) = (x.len(), y.len());
        if ix < iy {
            u = transpose(&u, nx, ny);
            v = transpose(&v, nx, ny);
        }
        let mut out = CurrentFile {
            path: path.to_path_buf(),
            axes,
            x,
            y,
            u,
            v,
            u_name: u_var.name().to_string(),
            v_name: v_var.name().to_string(),
        };
        out.make_ascending()?;
        Ok(out)
    }

    /// Axes in ascending order (products store latitude either way), the values with them.
    fn make_ascending(&mut self) -> Result<()> {
        let (nx, ny) = (self.x.len(), self.y.len());
        let strictly = |a: &[f64], up: bool| a.windows(2).all(|w| if up { w[1] > w[0] } else { w[1] < w[0] });
        for (name, axis) in [("x/longitude", &self.x), ("y/latitude", &self.y)] {
            if axis.len() < 2 || !(strictly(axis, true) || strictly(axis, false)) || axis.iter().any(|a| !a.is_finite())
            {
                return Err(bad(
                    &self.path,
                    format!("the {name} axis is not strictly monotonic with at least 2 values"),
                    "give a regular grid",
                ));
            }
        }
        if self.x[0] > self.x[1] {
            self.x.reverse();
            for row in 0..ny {
                self.u[row * nx..(row + 1) * nx].reverse();
                self.v[row * nx..(row + 1) * nx].reverse();
            }
        }
        if self.y[0] > self.y[1] {
            self.y.reverse();
            let flip = |a: &mut Vec<f64>| {
                let rows: Vec<Vec<f64>> = a.chunks(nx).rev().map(<[f64]>::to_vec).collect();
                *a = rows.concat();
            };
            flip(&mut self.u);
            flip(&mut self.v);
        }
        Ok(())
    }

    /// The current at the file's coordinates `(x, y)`, bilinear; masked corners count as no
    /// current. `None` outside the axes.
    fn sample(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        let cell = |axis: &[f64], p: f64| -> Option<(usize, f64)> {
            if p < axis[0] || p > axis[axis.len() - 1] {
                return None;
            }
            let i = axis.partition_point(|&a| a <= p).clamp(1, axis.len() - 1) - 1;
            Some((i, (p - axis[i]) / (axis[i + 1] - axis[i])))
        };
        let (i, tx) = cell(&self.x, x)?;
        let (j, ty) = cell(&self.y, y)?;
        let nx = self.x.len();
        let val = |a: &[f64], jj: usize, ii: usize| {
            let z = a[jj * nx + ii];
            if z.is_finite() { z } else { 0.0 }
        };
        let bil = |a: &[f64]| {
            let lo = val(a, j, i) * (1.0 - tx) + val(a, j, i + 1) * tx;
            let hi = val(a, j + 1, i) * (1.0 - tx) + val(a, j + 1, i + 1) * tx;
            lo * (1.0 - ty) + hi * ty
        };
        Some((bil(&self.v), bil(&self.u)))
    }

    /// The field at each of the chart's cell centres; an error when the axes do not cover
    /// the chart (every cell centre), and a warning (returned) when masked points of the file
    /// fall on the chart's water.
    pub fn onto(&self, map: &GridMap, cell_m: f64) -> Result<(CurrentGrid, Vec<String>)> {
        let (h, w) = (map.height(), map.width());
        let georef = map.georef.as_ref();
        if self.axes == Axes::LonLat && georef.is_none() {
            return Err(bad(
                &self.path,
                format!(
                    "the current is on longitude/latitude axes, but {} is not georeferenced",
                    map.source
                ),
                "use a chart made by `ipd3qn chart`, or give the file projected axes x/y in metres from the chart's south-west corner",
            ));
        }
        // A cell centre in the file's coordinates.
        let coords = |r: usize, c: usize| -> (f64, f64) {
            match (self.axes, georef) {
                (Axes::LonLat, Some(g)) => g.cell_centre((r, c)),
                _ => ((c as f64 + 0.5) * cell_m, (h - r) as f64 * cell_m - 0.5 * cell_m),
            }
        };
        let mut velocity = Vec::with_capacity(h * w);
        for r in 0..h {
            for c in 0..w {
                let (x, y) = coords(r, c);
                let Some(vel) = self.sample(x, y) else {
                    let unit = if self.axes == Axes::LonLat { "deg" } else { "m" };
                    return Err(bad(
                        &self.path,
                        format!(
                            "its axes ({} to {} x {} to {} {unit}) do not cover {}: the centre of cell ({r}, {c}) is at ({x}, {y})",
                            self.x[0],
                            self.x[self.x.len() - 1],
                            self.y[0],
                            self.y[self.y.len() - 1],
                            map.source
                        ),
                        "give a file over the whole chart (with a margin of one grid step)",
                    ));
                };
                velocity.push(vel);
            }
        }
        // Masked points on the chart's water: counted as no current, but said.
        let mut on_water = 0;
        for (j, &y) in self.y.iter().enumerate() {
            for (i, &x) in self.x.iter().enumerate() {
                let k = j * self.x.len() + i;
                if self.u[k].is_finite() && self.v[k].is_finite() {
                    continue;
                }
                let cell = match (self.axes, georef) {
                    (Axes::LonLat, Some(g)) => g.cell_of(x, y),
                    _ => {
                        let (col, row) = (x / cell_m, h as f64 - y / cell_m);
                        (col >= 0.0 && row >= 0.0 && (col as usize) < w && (row as usize) < h)
                            .then_some((row as usize, col as usize))
                    }
                };
                if cell.is_some_and(|c| !map.is_blocked(c)) {
                    on_water += 1;
                }
            }
        }
        let mut warnings = Vec::new();
        if on_water > 0 {
            warnings.push(format!(
                "{}: {on_water} masked points of {}/{} fall on water of {}; they count as no current",
                self.path.display(),
                self.u_name,
                self.v_name,
                map.source
            ));
        }
        Ok((CurrentGrid::from_cells(h, w, cell_m, velocity), warnings))
    }
}

/// The eastward and northward velocity variables, with units of m/s.
fn velocities<'a>(
    file: &'a NcFile,
    path: &Path,
    u_name: Option<&str>,
    v_name: Option<&str>,
) -> Result<(&'a NcVariable, &'a NcVariable)> {
    let missing = |which: &str, given: Option<&str>, standard: &str, names: &[&str]| {
        let present: Vec<String> = file
            .variables()
            .map(|vs| vs.iter().map(|v| v.name().to_string()).collect())
            .unwrap_or_default();
        let what = match given {
            Some(n) => format!("no variable {n:?} (env.current.{which}_variable)"),
            None => format!(
                "no {which} velocity: no variable with standard_name {standard:?} nor named {}",
                names.join(", ")
            ),
        };
        bad(
            path,
            format!("{what}; the file has {}", present.join(", ")),
            &format!("name the variable with env.current.{which}_variable"),
        )
    };
    let u_var =
        find_velocity(file, u_name, U_STANDARD, &U_NAMES).ok_or_else(|| missing("u", u_name, U_STANDARD, &U_NAMES))?;
    let v_var =
        find_velocity(file, v_name, V_STANDARD, &V_NAMES).ok_or_else(|| missing("v", v_name, V_STANDARD, &V_NAMES))?;
    for var in [u_var, v_var] {
        match attr_string(var, "units") {
            None => {
                return Err(bad(
                    path,
                    format!("variable {} has no units attribute", var.name()),
                    "give it units = \"m s-1\" (the reader does not guess a velocity's unit)",
                ));
            }
            Some(u) if !is_metres_per_second(&u) => {
                return Err(bad(
                    path,
                    format!("variable {} is in {u:?}, not m/s", var.name()),
                    "convert it to m s-1 (e.g. cm/s divided by 100) and set its units attribute",
                ));
            }
            Some(_) => {}
        }
    }
    Ok((u_var, v_var))
}

/// The hyperslab of one time slice at the surface over the whole horizontal grid.
fn selection(
    path: &Path,
    u_var: &NcVariable,
    roles: &[Option<Role>],
    (ix, iy): (usize, usize),
    time: usize,
) -> Result<NcSliceInfo> {
    let mut selection = Vec::with_capacity(roles.len());
    for (k, (dim, role)) in u_var.dimensions().iter().zip(roles).enumerate() {
        let sel = match role {
            _ if k == ix || k == iy => NcSliceInfoElem::Slice {
                start: 0,
                end: dim.size,
                step: 1,
            },
            Some(Role::Time) => {
                if time as u64 >= dim.size {
                    return Err(bad(
                        path,
                        format!(
                            "env.current.time = {time}, but the time axis {} has {} slices",
                            dim.name, dim.size
                        ),
                        &format!("give a time index from 0 to {}", dim.size.saturating_sub(1)),
                    ));
                }
                NcSliceInfoElem::Index(time as u64)
            }
            Some(Role::Depth) => NcSliceInfoElem::Index(0),
            _ if dim.size == 1 => NcSliceInfoElem::Index(0),
            _ => {
                return Err(bad(
                    path,
                    format!(
                        "{} has a dimension {} of size {} that is neither time, depth nor a horizontal axis",
                        u_var.name(),
                        dim.name,
                        dim.size
                    ),
                    "give the surface current on (time, [depth,] lat, lon)",
                ));
            }
        };
        selection.push(sel);
    }
    Ok(NcSliceInfo { selections: selection })
}

/// `[ix][iy]` row-major to `[iy][ix]`.
fn transpose(a: &[f64], nx: usize, ny: usize) -> Vec<f64> {
    let mut out = vec![0.0; a.len()];
    for i in 0..nx {
        for j in 0..ny {
            out[j * nx + i] = a[i * ny + j];
        }
    }
    out
}
