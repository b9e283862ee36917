//! Target ships from an AIS-like CSV (issue #31): `mmsi,time_s,lon,lat,sog_kn,cog_deg`, one
//! position report a row, on a georeferenced chart.
//!
//! Each ship's reports are sorted by time and put in the chart's frame (metres north and
//! east of its south-west corner, by the chart's own equirectangular projection, in which a
//! straight line in lon/lat is a straight line in metres). Between two reports a ship moves in
//! a straight line at constant speed: its position is interpolated linearly in time and its
//! velocity is the leg's displacement over its duration, so that position and velocity agree
//! (the reported SOG and COG are kept, and checked, but the track is the positions'). Before
//! its first report and after its last a ship is not on the chart.

use std::collections::BTreeMap;
use std::path::Path;

use super::ship::ShipState;
use crate::error::{Error, Result};
use crate::map::GeoRef;

/// One position report, in the chart's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Report {
    pub time_s: f64,
    pub north: f64,
    pub east: f64,
    /// Speed over ground, m/s, and course over ground, rad, as reported.
    pub sog: f64,
    pub cog: f64,
}

/// One ship's reports, in time order.
#[derive(Debug, Clone, PartialEq)]
pub struct AisTrack {
    pub mmsi: u64,
    pub reports: Vec<Report>,
}

impl AisTrack {
    /// The last report at or before `time_s`: what a receiver has heard of the ship by
    /// then (`None` before its first report).
    pub fn last_report(&self, time_s: f64) -> Option<&Report> {
        let i = self.reports.partition_point(|p| p.time_s <= time_s);
        i.checked_sub(1).map(|i| &self.reports[i])
    }

    /// Where the ship is at `time_s`, and its velocity; `None` outside its reports' span.
    pub fn at(&self, time_s: f64) -> Option<ShipState> {
        let r = &self.reports;
        let (first, last) = (r.first()?, r.last()?);
        if time_s < first.time_s || time_s > last.time_s {
            return None;
        }
        if r.len() == 1 {
            return Some(ShipState {
                north: first.north,
                east: first.east,
                course: first.cog,
                speed: first.sog,
            });
        }
        // The leg that holds `time_s`: the last report at or before it, and the next.
        let i = r.partition_point(|p| p.time_s <= time_s).clamp(1, r.len() - 1);
        let (a, b) = (&r[i - 1], &r[i]);
        let dt = b.time_s - a.time_s;
        let f = (time_s - a.time_s) / dt;
        let (dn, de) = (b.north - a.north, b.east - a.east);
        Some(ShipState {
            north: a.north + f * dn,
            east: a.east + f * de,
            course: de.atan2(dn).rem_euclid(std::f64::consts::TAU),
            speed: dn.hypot(de) / dt,
        })
    }
}

const KNOT: f64 = 1852.0 / 3600.0;
const COLUMNS: [&str; 6] = ["mmsi", "time_s", "lon", "lat", "sog_kn", "cog_deg"];

/// Reads the CSV at `path` onto `georef`'s chart.
pub fn load(path: &Path, georef: &GeoRef) -> Result<Vec<AisTrack>> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        Error::invalid(
            format!("{}: cannot read the AIS file: {e}", path.display()),
            "check the path (env.traffic.ais)",
        )
    })?;
    parse(&text, &path.display().to_string(), georef)
}

/// Parses an AIS CSV; `source` names it in messages (`file:line: ...`).
pub fn parse(text: &str, source: &str, georef: &GeoRef) -> Result<Vec<AisTrack>> {
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| Error::invalid(format!("{source}:1: {e}"), "the first line names the columns"))?
        .iter()
        .map(str::to_string)
        .collect();
    if header != COLUMNS {
        return Err(Error::invalid(
            format!("{source}:1: the columns are {}", header.join(",")),
            format!("the first line must be exactly {}", COLUMNS.join(",")),
        ));
    }
    let mut ships: BTreeMap<u64, Vec<Report>> = BTreeMap::new();
    for row in reader.records() {
        let row =
            row.map_err(|e| Error::invalid(format!("{source}: {e}"), "each row has the six columns of the header"))?;
        let line = row.position().map_or(0, |p| p.line());
        let field = |k: usize| -> Result<f64> {
            let s = &row[k];
            s.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| {
                Error::invalid(
                    format!("{source}:{line}: {} is {s:?}, not a number", COLUMNS[k]),
                    "write a decimal number",
                )
            })
        };
        let mmsi: u64 = row[0].parse().map_err(|_| {
            Error::invalid(
                format!("{source}:{line}: mmsi is {:?}, not a whole number", &row[0]),
                "the MMSI is the ship's 9-digit identity",
            )
        })?;
        let (time_s, lon, lat, sog_kn, cog_deg) = (field(1)?, field(2)?, field(3)?, field(4)?, field(5)?);
        if !(-180.0..=180.0).contains(&lon) || !(-90.0..=90.0).contains(&lat) {
            return Err(Error::invalid(
                format!("{source}:{line}: ({lon}, {lat}) is not a lon/lat"),
                "lon in [-180, 180], lat in [-90, 90], WGS84",
            ));
        }
        if sog_kn < 0.0 || !(0.0..360.0).contains(&cog_deg) {
            return Err(Error::invalid(
                format!("{source}:{line}: sog {sog_kn} kn, cog {cog_deg} deg"),
                "sog_kn >= 0, cog_deg in [0, 360)",
            ));
        }
        let (x, y) = georef.to_xy(lon, lat);
        let (rows, _) = georef.size();
        let reports = ships.entry(mmsi).or_default();
        if reports.iter().any(|r| r.time_s == time_s) {
            return Err(Error::invalid(
                format!("{source}:{line}: ship {mmsi} has two reports at {time_s} s"),
                "keep one report per ship and time",
            ));
        }
        reports.push(Report {
            time_s,
            north: rows as f64 * georef.cell_m - y,
            east: x,
            sog: sog_kn * KNOT,
            cog: cog_deg.to_radians(),
        });
    }
    if ships.is_empty() {
        return Err(Error::invalid(
            format!("{source}: no reports"),
            "add a row per position report",
        ));
    }
    Ok(ships
        .into_iter()
        .map(|(mmsi, mut reports)| {
            reports.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
            AisTrack { mmsi, reports }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chart() -> GeoRef {
        GeoRef::new([121.85, 29.75, 122.45, 30.25], 1000.0).unwrap()
    }

    #[test]
    fn positions_are_interpolated_in_time_and_velocities_agree_with_them() {
        let g = chart();
        // Ship 1: two reports 600 s apart, 0.1 deg of longitude east; ship 2 reported out of
        // order.
        let text = "mmsi,time_s,lon,lat,sog_kn,cog_deg\n\
                    211000001,0,122.0,30.0,18.7,90\n\
                    211000001,600,122.1,30.0,18.7,90\n\
                    211000002,300,122.2,29.9,10,0\n\
                    211000002,0,122.2,29.8,10,0\n";
        let tracks = parse(text, "ais.csv", &g).unwrap();
        assert_eq!(
            tracks.iter().map(|t| t.mmsi).collect::<Vec<_>>(),
            [211000001, 211000002]
        );
        let one = &tracks[0];
        let (a, b) = (one.at(0.0).unwrap(), one.at(600.0).unwrap());
        let mid = one.at(150.0).unwrap();
        // A quarter of the way, in the chart's metres; due east, at the leg's speed.
        assert!((mid.east - (a.east + 0.25 * (b.east - a.east))).abs() < 1e-9);
        assert!((mid.north - a.north).abs() < 1e-9);
        let metres = (b.east - a.east).abs();
        assert!((mid.speed - metres / 600.0).abs() < 1e-9 && (mid.course - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        // 0.1 deg of longitude at the chart's mid-latitude (30.0): about 9.6 km.
        let (mx, _) = g.metres_per_degree();
        assert!((metres - 0.1 * mx).abs() < 1e-6 && (9000.0..10000.0).contains(&metres));
        // The reported SOG is kept, in m/s.
        assert!((one.reports[0].sog - 18.7 * 1852.0 / 3600.0).abs() < 1e-12);
        // Sorted by time: ship 2 heads north.
        let two = tracks[1].at(150.0).unwrap();
        assert!(two.course.abs() < 1e-12 && two.north > tracks[1].reports[0].north);
        // Outside the reports: not on the chart.
        assert!(one.at(-1.0).is_none() && one.at(601.0).is_none());
    }

    #[test]
    fn bad_rows_are_placed_and_say_how_to_fix_them() {
        let g = chart();
        let header = "mmsi,time_s,lon,lat,sog_kn,cog_deg\n";
        for (body, what) in [
            (
                "1,0,122.0,30.0,10,90\n1,x,122.0,30.0,10,90\n",
                "ais.csv:3: time_s is \"x\", not a number",
            ),
            ("1,0,222.0,30.0,10,90\n", "ais.csv:2: (222, 30) is not a lon/lat"),
            ("1,0,122.0,30.0,10,360\n", "ais.csv:2: sog 10 kn, cog 360 deg"),
            (
                "1,0,122.0,30.0,10,90\n1,0,122.1,30.0,10,90\n",
                "ais.csv:3: ship 1 has two reports at 0 s",
            ),
            ("", "ais.csv: no reports"),
        ] {
            let err = parse(&format!("{header}{body}"), "ais.csv", &g)
                .unwrap_err()
                .to_string();
            assert!(err.starts_with(what) && err.contains("help: "), "{err}");
        }
        let err = parse("mmsi,t,lon,lat\n1,0,1,2\n", "ais.csv", &g)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("ais.csv:1: the columns are mmsi,t,lon,lat")
                && err.contains("mmsi,time_s,lon,lat,sog_kn,cog_deg"),
            "{err}"
        );
    }
}
