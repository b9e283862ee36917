//! `ipd3qn merge DIR`: the tables, figures and report of an experiment whose runs were made by
//! shards (`--shard I/N`, e.g. a Slurm job array), once every run is there. The result is the
//! same as the experiment run unsharded on one machine: the same runs, the same analysis.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use ipd3qn::experiments::shard::RunList;

/// Runs a recorded command line (without the program name) over what its shards left.
pub type Rerun = dyn Fn(&[String], &RunList, &std::path::Path) -> anyhow::Result<()>;

#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The experiment's --out directory (every shard's).
    pub dir: PathBuf,
    /// Episodes of the trailing mean that smooths the learning curves.
    #[arg(long, default_value_t = 10)]
    pub smooth: usize,
}

/// `rerun` runs a bench's recorded command line to its end (the dispatcher knows every
/// command; merge knows none).
pub fn run(args: MergeArgs, rerun: &Rerun) -> anyhow::Result<ExitCode> {
    let list = RunList::load(&args.dir)?;
    // A run directory whose plan is not the list's is an error (exit 2), before anything.
    let census = list.census(&args.dir)?;
    for run in &census.failed {
        eprintln!("failed: {run} (failure.json; the tables count it as failed)");
    }
    if !census.missing.is_empty() {
        for run in &census.missing {
            eprintln!("missing: {run}");
        }
        eprintln!(
            "error: {} of {} runs are missing; nothing was written\n  help: run (or resubmit) the shards that have not finished; finished runs are skipped",
            census.missing.len(),
            list.runs.len()
        );
        return Ok(ExitCode::from(1));
    }
    match list.kind.as_str() {
        "compare" | "sweep" => {
            let comparison = ipd3qn::experiments::runs::write_tables_and_figures(&args.dir, args.smooth)?;
            print!("{}", comparison.to_markdown());
        }
        "reproduce" => {
            let report = crate::progress::with_control(|ctl| ipd3qn::experiments::reproduce::finish(&args.dir, ctl))?;
            println!("{}", report.display());
        }
        "path-bench" => print!(
            "{}",
            ipd3qn::experiments::path_bench::write_tables(&args.dir, &list)?.markdown
        ),
        "usv-bench" | "traffic-bench" | "generalize" | "tune" => {
            // The bench's own last steps, with the command its shards recorded.
            let root = std::path::absolute(&args.dir)?;
            let command = list.command.as_ref().ok_or_else(|| {
                anyhow::anyhow!(
                    "{}: no command recorded\n  help: rerun the bench's shards",
                    args.dir.display()
                )
            })?;
            std::env::set_current_dir(&command.cwd)
                .map_err(|e| anyhow::anyhow!("{}: cannot enter the bench's directory: {e}", command.cwd.display()))?;
            rerun(&command.args, &list, &root)?;
        }
        other => anyhow::bail!(
            "{}: a run list of `{other}`, which merge does not know\n  help: merge the --out of compare, sweep or reproduce",
            args.dir.join(RunList::FILE).display()
        ),
    }
    println!(
        "merged {} runs ({} failed) in {}",
        list.runs.len(),
        census.failed.len(),
        args.dir.display()
    );
    Ok(ExitCode::SUCCESS)
}
