//! What compare, sweep and reproduce share: building the runs, running them in parallel with
//! one progress bar, stopping cleanly on Ctrl-C, and drawing an experiment's tables and figures.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use std::path::PathBuf;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use ipd3qn::config::{ConfigSource, Overrides, Plan};
use ipd3qn::experiment::shard::{RunList, Shard};
use ipd3qn::experiment::{self, Manifest, RunSpec, RunStatus};

use crate::figures::CurveFigure;

/// The flags compare and sweep share.
#[derive(Debug, Args)]
pub struct ExperimentArgs {
    #[command(flatten)]
    pub env: crate::args::EnvArgs,
    /// A TOML config (see configs/); the embedded default of --env when absent.
    #[arg(long)]
    pub config: Option<PathBuf>,
    #[arg(long, default_value_t = 10)]
    pub seeds: u64,
    /// Worker threads (default: all cores). The results do not depend on it.
    #[arg(long)]
    pub jobs: Option<usize>,
    #[arg(long)]
    pub episodes: Option<usize>,
    /// Override a config key: --set agent.lr=0.005 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Episodes of the trailing mean that smooths the learning curves.
    #[arg(long, default_value_t = 10)]
    pub smooth: usize,
    #[arg(long)]
    pub out: PathBuf,
    /// Run only shard I of N: the runs whose index in the experiment's run order is I mod N,
    /// into the same --out; no tables (`ipd3qn merge OUT` makes them once all shards are done).
    #[arg(long, value_name = "I/N", value_parser = |s: &str| s.parse::<Shard>())]
    pub shard: Option<Shard>,
}

impl ExperimentArgs {
    /// The config source and the overrides of these flags (no preset yet).
    pub fn resolve(&self) -> anyhow::Result<(ConfigSource, Overrides)> {
        let source = super::train::config_source(&self.config, &self.env)?;
        let mut flags = self.env.overrides();
        if let Some(e) = self.episodes {
            flags.push(("train.episodes".into(), toml::Value::Integer(e as i64)));
        }
        Ok((
            source,
            Overrides {
                flags,
                algo: None,
                sets: self.sets.clone(),
            },
        ))
    }

    pub fn jobs(&self) -> usize {
        self.jobs.unwrap_or_else(default_jobs)
    }
}

/// Set by SIGINT or SIGTERM: runs stop at their next episode boundary.
pub static STOP: AtomicBool = AtomicBool::new(false);

/// The error for an experiment stopped by a signal (exit code 130).
#[derive(Debug)]
pub struct Interrupted;

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "interrupted: finished runs are kept; run the same command again to finish the experiment"
        )
    }
}

impl std::error::Error for Interrupted {}

pub fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// One plan per seed for `overrides`, into `dir/<group>/seed-<k>`.
pub fn seed_specs(
    source: &ConfigSource,
    overrides: &Overrides,
    group: &str,
    seeds: &[u64],
    dir: &Path,
) -> anyhow::Result<Vec<RunSpec>> {
    seeds
        .iter()
        .map(|&seed| {
            let mut o = overrides.clone();
            o.flags.push(("train.seed".into(), toml::Value::Integer(seed as i64)));
            let plan = Plan::resolve(source, &o)?;
            Ok(RunSpec {
                group: group.to_string(),
                seed,
                plan,
                dir: dir.join(group).join(format!("seed-{seed}")),
            })
        })
        .collect()
}

/// Runs every spec with a progress bar (runs done of total, elapsed, ETA) and a line per
/// finished run. Returns an [`Interrupted`] error if a signal stopped it.
pub fn run_specs(title: &str, specs: &[RunSpec], jobs: usize) -> anyhow::Result<()> {
    let _ = ctrlc::set_handler(|| STOP.store(true, Ordering::SeqCst));
    let bar = ProgressBar::new(specs.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} runs, {elapsed} elapsed, ETA {eta}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    bar.set_prefix(title.to_string());
    let statuses = experiment::run_all(specs, jobs, &STOP, &|spec, status| {
        let line = match status {
            RunStatus::Finished(s) | RunStatus::AlreadyDone(s) => {
                let done = if matches!(status, RunStatus::AlreadyDone(_)) {
                    " (already done)"
                } else {
                    ""
                };
                let conv = s
                    .report
                    .convergence_episode
                    .map_or("did not converge".into(), |e| format!("converged at episode {e}"));
                format!(
                    "{}: {conv}, final mean score {:.2}, {} steps, {:.1} s{done}",
                    spec.name(),
                    s.final_mean_score,
                    s.env_steps,
                    s.wall_seconds
                )
            }
            RunStatus::Failed(e) => format!("{}: FAILED: {e}", spec.name()),
            RunStatus::Interrupted => format!("{}: interrupted", spec.name()),
        };
        if !matches!(status, RunStatus::Interrupted) {
            bar.inc(1);
        }
        if bar.is_hidden() {
            eprintln!("{line}");
        } else {
            bar.println(line);
        }
    })?;
    bar.finish_and_clear();
    if statuses.iter().any(|s| matches!(s, RunStatus::Interrupted)) {
        return Err(Interrupted.into());
    }
    Ok(())
}

/// Runs `shard`'s share of `specs` (all of them without one), after writing the run list
/// `merge` checks (`root/runs.json`, the same bytes from every shard). Returns whether this
/// was the whole experiment, so that the caller writes the tables; a shard says how to merge.
pub fn run_shard(
    kind: &str,
    specs: &[RunSpec],
    root: &Path,
    jobs: usize,
    shard: Option<Shard>,
) -> anyhow::Result<bool> {
    ipd3qn::output::remove_stale_temporaries(root);
    RunList::of(kind, specs, root).save(root)?;
    let shard = shard.unwrap_or(Shard::WHOLE);
    let mine = shard.select(specs);
    let title = if shard.is_whole() {
        kind.to_string()
    } else {
        format!("{kind} shard {shard}")
    };
    run_specs(&title, &mine, jobs)?;
    if !shard.is_whole() {
        println!(
            "shard {shard}: {} of {} runs done in {}; when every shard is done: ipd3qn merge {}",
            mine.len(),
            specs.len(),
            root.display(),
            root.display()
        );
    }
    Ok(shard.is_whole())
}

pub fn score_label(env: &str) -> &'static str {
    if env.starts_with("cartpole") {
        "steps balanced"
    } else if env.starts_with("mountaincar") {
        "steps to the goal"
    } else {
        "return"
    }
}

/// Writes `comparison.{json,csv,md}` and `curves.{png,svg}` of the experiment in `dir` from
/// its runs on disk.
pub fn write_tables_and_figures(dir: &Path, smooth: usize) -> anyhow::Result<experiment::Comparison> {
    let comparison = experiment::analyze(dir)?;
    comparison.write(dir)?;
    let m = &comparison.manifest;
    let what = match m.kind.as_str() {
        "sweep" => format!("IPD3QN, {} swept", m.param.as_deref().unwrap_or("?")),
        "compare" => "the algorithms".into(),
        _ => m.param.clone().unwrap_or_else(|| "the groups".into()),
    };
    let band = if m.seeds.len() >= ipd3qn::metrics::MIN_INTERVAL_N {
        "95% band"
    } else {
        "no band (fewer than 5 seeds)"
    };
    let curves = experiment::curves(dir, smooth, false)?;
    CurveFigure {
        title: format!(
            "{}: {what}; training episodes, mean over {} seeds (smoothed over {smooth}), {band}",
            m.env,
            m.seeds.len()
        ),
        y_label: score_label(&m.env).to_string(),
        curves: &curves,
        threshold: Some(m.convergence.threshold),
    }
    .write(&dir.join("curves"))?;
    if let Some((_, every)) = comparison.greedy_window() {
        let curves = experiment::curves(dir, smooth, true)?;
        CurveFigure {
            title: format!(
                "{}: {what}; greedy policy every {every} episodes, mean over {} seeds, {band}",
                m.env,
                m.seeds.len()
            ),
            y_label: format!("greedy {}", score_label(&m.env)),
            curves: &curves,
            threshold: Some(m.convergence.threshold),
        }
        .write(&dir.join("curves-greedy"))?;
    }
    Ok(comparison)
}

/// The manifest for a comparison or sweep of `specs`.
pub fn manifest(
    kind: &str,
    groups: &[(String, String)],
    specs: &[RunSpec],
    seeds: &[u64],
    param: Option<String>,
) -> anyhow::Result<Manifest> {
    let plan = &specs
        .first()
        .ok_or_else(|| anyhow::anyhow!("the experiment has no runs\n  help: give --seeds 1 or more"))?
        .plan;
    Ok(Manifest {
        kind: kind.into(),
        env: plan.env.name.to_string(),
        groups: groups.iter().map(|g| g.0.clone()).collect(),
        labels: groups.iter().map(|g| g.1.clone()).collect(),
        seeds: seeds.to_vec(),
        episodes: plan.train.episodes,
        convergence: plan.convergence(),
        eval_every: plan.train.eval_every,
        param,
    })
}
