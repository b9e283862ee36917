//! `ipd3qn report DIR`: DIR as one self-contained page, `DIR/report.html` (figures, tables,
//! verdicts, and each route on an interactive map); see `ipd3qn::report::html`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

#[derive(Debug, Args)]
pub struct ReportArgs {
    /// An output directory of any command (reproduce, usv-bench, plan, ...), or a folder of
    /// several: routes on the same chart between the same start and goal share one map.
    pub dir: PathBuf,
}

pub fn run(args: ReportArgs) -> anyhow::Result<ExitCode> {
    let s = ipd3qn::report::html::write_report(&args.dir)?;
    use ipd3qn::output::count;
    println!(
        "{}: {}, {}, {} with {}",
        s.path.display(),
        count(s.documents as u64, "document", "documents"),
        count(s.figures as u64, "figure", "figures"),
        count(s.maps as u64, "map", "maps"),
        count(s.routes as u64, "route", "routes"),
    );
    Ok(ExitCode::SUCCESS)
}
