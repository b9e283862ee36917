//! `ipd3qn plot DIR`: redraws every table and figure of DIR from the runs' CSV files, without
//! training.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Args;

use ipd3qn::experiments::runs::write_tables_and_figures;

#[derive(Debug, Args)]
pub struct PlotArgs {
    /// An output directory of compare, sweep or reproduce.
    pub dir: PathBuf,
    /// Episodes of the trailing mean that smooths the learning curves.
    #[arg(long, default_value_t = 10)]
    pub smooth: usize,
}

/// The experiment directories at or below `dir` (two levels down at most).
pub fn experiment_dirs(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![(dir.to_path_buf(), 0)];
    while let Some((d, depth)) = stack.pop() {
        if d.join("experiment.json").is_file() {
            out.push(d);
            continue;
        }
        if depth < 2
            && let Ok(entries) = std::fs::read_dir(&d)
        {
            for e in entries.flatten() {
                if e.path().is_dir() {
                    stack.push((e.path(), depth + 1));
                }
            }
        }
    }
    out.sort();
    out
}

pub fn run(args: PlotArgs) -> anyhow::Result<ExitCode> {
    if !args.dir.is_dir() {
        anyhow::bail!(
            "{}: no such directory\n  help: give the --out directory of compare, sweep or reproduce",
            args.dir.display()
        );
    }
    let dirs = experiment_dirs(&args.dir);
    let report = args.dir.join("reproduce.json").is_file();
    if dirs.is_empty() && !report {
        anyhow::bail!(
            "{}: no experiment.json in it or below it\n  help: give the --out directory of compare, sweep or reproduce",
            args.dir.display()
        );
    }
    for d in &dirs {
        // A results directory kept without its runs (only the tables, as in docs/results/):
        // redrawing from no runs would overwrite its tables with empty ones.
        let m = ipd3qn::experiments::Manifest::load(d)?;
        let any_run = m
            .groups
            .iter()
            .any(|g| m.seeds.iter().any(|s| d.join(g).join(format!("seed-{s}")).is_dir()));
        if !any_run && d.join("comparison.json").is_file() {
            println!("kept {}: none of its runs is here, its tables are", d.display());
            continue;
        }
        write_tables_and_figures(d, args.smooth)?;
        println!("redrew {}", d.display());
    }
    if report {
        ipd3qn::experiments::reproduce::write_report(&args.dir)?;
        println!("rewrote {}", args.dir.join("REPORT.md").display());
    }
    Ok(ExitCode::SUCCESS)
}
