//! `ipd3qn chart`: a georeferenced text chart from GeoJSON land polygons.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use ipd3qn::map::coast::{self, Land};
use ipd3qn::map::georef::{GeoRef, parse_bbox};

#[derive(Debug, Args)]
pub struct ChartArgs {
    /// GeoJSON land polygons in lon/lat (WGS84): a FeatureCollection, a Feature or a bare
    /// Polygon or MultiPolygon; holes are water.
    #[arg(long)]
    pub land: PathBuf,
    /// LON0,LAT0,LON1,LAT1: west, south, east, north, in degrees.
    #[arg(long, allow_hyphen_values = true)]
    pub bbox: String,
    /// The side of a square cell, metres.
    #[arg(long, allow_hyphen_values = true)]
    pub cell_m: f64,
    /// Also block every cell within this distance of land, metres (a safety margin).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub margin_m: f64,
    /// The chart to write (`#` land, `.` water, `;` lines with the georeference).
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(args: ChartArgs) -> anyhow::Result<ExitCode> {
    // Everything is checked before anything is written.
    let bbox = parse_bbox(&args.bbox)?;
    let mut georef = GeoRef::new(bbox, args.cell_m)?;
    let land = Land::load(&args.land)?;
    for w in &land.warnings {
        eprintln!("warning: {w}");
    }
    // The chart names its land file as given, so a figure can find the polygons again
    // (relative paths are taken from the chart's folder first).
    georef.land = Some(land_name(&args));
    let map = coast::chart(&land, georef.clone(), args.margin_m)?;
    let fraction = map.land_fraction();
    let source = land
        .source
        .clone()
        .unwrap_or_else(|| format!("land polygons from {}", args.land.display()));
    let header = map
        .georef
        .as_ref()
        .expect("charted")
        .header(&land.title, &source, fraction);
    ipd3qn::output::atomic_write(&args.out, map.to_text(&header).as_bytes())?;
    let (rows, cols) = (map.height(), map.width());
    if map.obstacle_count() == 0 {
        eprintln!(
            "warning: the bbox {} has no land in it: the chart is open water",
            args.bbox
        );
    } else if map.obstacle_count() == rows * cols {
        eprintln!("warning: the bbox {} has no water in it: every cell is land", args.bbox);
    }
    println!(
        "{}: {cols}x{rows} cells (columns x rows) of {} m, land fraction {:.4} ({:.1}%)",
        args.out.display(),
        args.cell_m,
        fraction,
        100.0 * fraction
    );
    Ok(ExitCode::SUCCESS)
}

/// The land file as the chart will name it: relative to the chart's folder when both are in
/// one tree, else as given.
fn land_name(args: &ChartArgs) -> String {
    let dir = args.out.parent().filter(|d| !d.as_os_str().is_empty());
    let land = std::path::absolute(&args.land).unwrap_or_else(|_| args.land.clone());
    if let Some(dir) = dir.and_then(|d| std::path::absolute(d).ok())
        && let Ok(rel) = land.strip_prefix(&dir)
    {
        return rel.display().to_string();
    }
    if dir.is_none()
        && let Ok(cwd) = std::env::current_dir()
        && let Ok(rel) = land.strip_prefix(&cwd)
    {
        return rel.display().to_string();
    }
    args.land.display().to_string()
}
