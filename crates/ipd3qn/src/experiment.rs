//! Experiments: many runs (algorithms or parameter values, times seeds) in parallel, each in
//! its own directory, resumable, then analysed across seeds.
//!
//! Layout: `DIR/experiment.json` (what the experiment is), `DIR/<group>/seed-<k>/` (one run,
//! as `train` writes it). A run is complete exactly when its `summary.json` exists; a run
//! that failed (diverged) leaves `failure.json` instead. Running the same experiment again
//! skips every complete or failed run, so an interrupted experiment resumes where it stopped.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::config::Plan;
use crate::error::{Error, Result};
use crate::metrics::{self, Convergence, Direction, Estimate};
use crate::output::{self, atomic_write, read_episodes_csv};
use crate::train::{RunSummary, Trainer};

/// `DIR/experiment.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// "compare" or "sweep".
    pub kind: String,
    pub env: String,
    /// Group directory names, in display order (algorithms, or `param=value`).
    pub groups: Vec<String>,
    /// Display labels of the groups (e.g. "IPD3QN", "lr = 0.01").
    pub labels: Vec<String>,
    pub seeds: Vec<u64>,
    pub episodes: usize,
    pub convergence: Convergence,
    /// The swept parameter, for sweeps.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub param: Option<String>,
}

impl Manifest {
    pub fn load(dir: &Path) -> Result<Manifest> {
        let path = dir.join("experiment.json");
        let text =
            std::fs::read_to_string(&path).map_err(|e| Error::io(&path, "cannot read the experiment manifest", e))?;
        serde_json::from_str(&text).map_err(|e| {
            Error::invalid(
                format!("{}: {e}", path.display()),
                "the directory must be one written by compare, sweep or reproduce",
            )
        })
    }

    pub fn save(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "cannot create the output directory", e))?;
        let json = serde_json::to_vec_pretty(self).expect("a manifest serializes");
        atomic_write(&dir.join("experiment.json"), &json)
    }
}

/// One run of an experiment.
#[derive(Debug, Clone)]
pub struct RunSpec {
    pub group: String,
    pub seed: u64,
    pub plan: Plan,
    pub dir: PathBuf,
}

impl RunSpec {
    pub fn name(&self) -> String {
        format!("{}/{}/seed-{}", self.plan.env.name, self.group, self.seed)
    }
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum RunStatus {
    Finished(RunSummary),
    /// Complete before this invocation: not run again.
    AlreadyDone(RunSummary),
    /// Failed (e.g. diverged); the experiment goes on without it.
    Failed(String),
    /// Stopped by a request to stop, before it finished.
    Interrupted,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct Failure {
    run: String,
    error: String,
}

fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Option<T> {
    serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
}

/// Runs one spec to completion (or to `stop`), writing its directory.
pub fn run_one(spec: &RunSpec, stop: &AtomicBool) -> Result<RunStatus> {
    if let Some(summary) = read_json::<RunSummary>(&spec.dir.join("summary.json")) {
        return Ok(RunStatus::AlreadyDone(summary));
    }
    if let Some(failure) = read_json::<Failure>(&spec.dir.join("failure.json")) {
        return Ok(RunStatus::Failed(failure.error));
    }
    let mut trainer = match output::read_checkpoint(&spec.dir)? {
        Some(c) if c.plan == spec.plan => Trainer::resume(c)?,
        _ => {
            output::write_plan(&spec.dir, &spec.plan)?;
            Trainer::new(&spec.plan, spec.name())?
        }
    };
    while !trainer.is_done() {
        if stop.load(Ordering::Relaxed) {
            // Stopped at an episode boundary: keep the progress for the next invocation.
            if !trainer.episodes.is_empty() {
                output::write_checkpoint(&spec.dir, &trainer)?;
            }
            return Ok(RunStatus::Interrupted);
        }
        if let Err(e) = trainer.run_episode() {
            if e.is_input_error() {
                return Err(e);
            }
            let failure = Failure {
                run: spec.name(),
                error: e.to_string(),
            };
            atomic_write(
                &spec.dir.join("failure.json"),
                &serde_json::to_vec_pretty(&failure).expect("serializes"),
            )?;
            return Ok(RunStatus::Failed(failure.error));
        }
    }
    let summary = output::write_run(&spec.dir, &trainer)?;
    let _ = std::fs::remove_file(spec.dir.join("checkpoint.json"));
    Ok(RunStatus::Finished(summary))
}

/// Runs every spec on `jobs` worker threads. Each run is independent and seeded by its plan,
/// so the results do not depend on `jobs` or on the order runs finish in.
pub fn run_all(
    specs: &[RunSpec],
    jobs: usize,
    stop: &AtomicBool,
    on_done: &(dyn Fn(&RunSpec, &RunStatus) + Sync),
) -> Result<Vec<RunStatus>> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.max(1))
        .build()
        .map_err(|e| Error::invalid(format!("cannot start {jobs} worker threads: {e}"), "lower --jobs"))?;
    pool.install(|| {
        specs
            .par_iter()
            .map(|spec| {
                let status = run_one(spec, stop)?;
                on_done(spec, &status);
                Ok(status)
            })
            .collect()
    })
}

/// One seed of one group.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeedResult {
    pub seed: u64,
    pub convergence_episode: Option<usize>,
    pub convergence_stability: Option<f64>,
    pub score_std_after: Option<f64>,
    pub final_mean_score: f64,
    pub env_steps: u64,
    pub wall_seconds: f64,
}

/// Across seeds, for one algorithm or parameter value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroupResult {
    pub group: String,
    pub label: String,
    pub runs: usize,
    pub converged: usize,
    pub fraction_converged: f64,
    /// Runs that failed, with their errors.
    pub failed: Vec<String>,
    /// Runs that never converged count as E + 1.
    pub convergence_episode: Option<Estimate>,
    /// Over the converged runs only.
    pub convergence_stability: Option<Estimate>,
    pub score_std_after: Option<Estimate>,
    pub final_mean_score: Option<Estimate>,
    pub per_seed: Vec<SeedResult>,
}

/// IPD3QN against one baseline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Versus {
    pub baseline: String,
    /// By how many percent IPD3QN's convergence stability (std) is lower, with a bootstrap
    /// 95% interval: the paper's headline figure.
    pub stability_lower_pct: Option<[f64; 3]>,
    /// Mann-Whitney U of IPD3QN's convergence episodes against the baseline's, two-sided p.
    pub convergence_u: f64,
    pub convergence_p: f64,
}

/// `comparison.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    pub manifest: Manifest,
    pub groups: Vec<GroupResult>,
    /// IPD3QN against each other group, when IPD3QN is among them.
    pub versus: Vec<Versus>,
}

/// The mean score per episode across seeds, smoothed, with a 95% band.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    pub group: String,
    pub label: String,
    pub mean: Vec<f64>,
    pub low: Vec<f64>,
    pub high: Vec<f64>,
}

/// A complete run's seed, its score series and its summary.
type SeedSeries = (u64, Vec<f64>, RunSummary);

/// The seeds' score series of a group (complete runs only), read from their `episodes.csv`,
/// and the errors of the runs that failed.
fn group_series(dir: &Path, manifest: &Manifest, group: &str) -> Result<(Vec<SeedSeries>, Vec<String>)> {
    let mut series = Vec::new();
    let mut failed = Vec::new();
    for &seed in &manifest.seeds {
        let run = dir.join(group).join(format!("seed-{seed}"));
        if let Some(failure) = read_json::<Failure>(&run.join("failure.json")) {
            failed.push(failure.error);
            continue;
        }
        let Some(summary) = read_json::<RunSummary>(&run.join("summary.json")) else {
            continue;
        };
        let scores = read_episodes_csv(&run.join("episodes.csv"))?
            .iter()
            .map(|e| e.score)
            .collect();
        series.push((seed, scores, summary));
    }
    Ok((series, failed))
}

/// The paper's Definition 1 across seeds, from the runs on disk.
pub fn analyze(dir: &Path) -> Result<Comparison> {
    let manifest = Manifest::load(dir)?;
    let criterion = manifest.convergence;
    let mut groups = Vec::new();
    let mut episodes_by_group = Vec::new();
    let mut stability_by_group = Vec::new();
    for (group, label) in manifest.groups.iter().zip(&manifest.labels) {
        let (series, failed) = group_series(dir, &manifest, group)?;
        let per_seed: Vec<SeedResult> = series
            .iter()
            .map(|(seed, scores, summary)| {
                let r = metrics::convergence(scores, &criterion);
                let tail = &scores[scores.len().saturating_sub(criterion.window)..];
                SeedResult {
                    seed: *seed,
                    convergence_episode: r.convergence_episode,
                    convergence_stability: r.convergence_stability,
                    score_std_after: r.score_std_after,
                    final_mean_score: metrics::mean(tail),
                    env_steps: summary.env_steps,
                    wall_seconds: summary.wall_seconds,
                }
            })
            .collect();
        let never = (manifest.episodes + 1) as f64;
        let episodes: Vec<f64> = per_seed
            .iter()
            .map(|s| s.convergence_episode.map_or(never, |e| e as f64))
            .collect();
        let stability: Vec<f64> = per_seed.iter().filter_map(|s| s.convergence_stability).collect();
        let std_after: Vec<f64> = per_seed.iter().filter_map(|s| s.score_std_after).collect();
        let finals: Vec<f64> = per_seed.iter().map(|s| s.final_mean_score).collect();
        let some = |v: &[f64]| (!v.is_empty()).then(|| metrics::estimate(v));
        groups.push(GroupResult {
            group: group.clone(),
            label: label.clone(),
            runs: per_seed.len(),
            converged: stability.len(),
            fraction_converged: if per_seed.is_empty() {
                0.0
            } else {
                stability.len() as f64 / per_seed.len() as f64
            },
            failed,
            convergence_episode: some(&episodes),
            convergence_stability: some(&stability),
            score_std_after: some(&std_after),
            final_mean_score: some(&finals),
            per_seed,
        });
        episodes_by_group.push(episodes);
        stability_by_group.push(stability);
    }
    let mut versus = Vec::new();
    let reference = manifest.groups.iter().position(|g| g == "ipd3qn");
    if let (true, Some(r)) = (manifest.kind == "compare", reference) {
        for k in (0..groups.len()).filter(|&k| k != r) {
            let (u, p) = metrics::mann_whitney_u(&episodes_by_group[r], &episodes_by_group[k]);
            let (a, b) = (&stability_by_group[r], &stability_by_group[k]);
            let lower = (!a.is_empty() && !b.is_empty()).then(|| {
                let (point, lo, hi) = metrics::percent_lower(a, b);
                [point, lo, hi]
            });
            versus.push(Versus {
                baseline: groups[k].group.clone(),
                stability_lower_pct: lower,
                convergence_u: u,
                convergence_p: p,
            });
        }
    }
    Ok(Comparison {
        manifest,
        groups,
        versus,
    })
}

/// Learning curves: per seed a trailing mean over `smooth` episodes, then across seeds the
/// mean and a 95% band (mean +- 1.96 standard errors).
pub fn curves(dir: &Path, smooth: usize) -> Result<Vec<Curve>> {
    let manifest = Manifest::load(dir)?;
    let mut out = Vec::new();
    for (group, label) in manifest.groups.iter().zip(&manifest.labels) {
        let (series, _) = group_series(dir, &manifest, group)?;
        if series.is_empty() {
            continue;
        }
        let len = series.iter().map(|s| s.1.len()).min().unwrap_or(0);
        let smoothed: Vec<Vec<f64>> = series
            .iter()
            .map(|(_, s, _)| {
                (0..len)
                    .map(|e| {
                        let from = (e + 1).saturating_sub(smooth.max(1));
                        metrics::mean(&s[from..=e])
                    })
                    .collect()
            })
            .collect();
        let n = smoothed.len() as f64;
        let (mut mean, mut low, mut high) = (Vec::new(), Vec::new(), Vec::new());
        for e in 0..len {
            let column: Vec<f64> = smoothed.iter().map(|s| s[e]).collect();
            let m = metrics::mean(&column);
            let sd = if n > 1.0 {
                (column.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
            } else {
                0.0
            };
            let half = 1.96 * sd / n.sqrt();
            mean.push(m);
            low.push(m - half);
            high.push(m + half);
        }
        out.push(Curve {
            group: group.clone(),
            label: label.clone(),
            mean,
            low,
            high,
        });
    }
    Ok(out)
}

fn fmt_estimate(e: &Option<Estimate>, digits: usize) -> String {
    match e {
        Some(e) => format!("{:.d$} [{:.d$}, {:.d$}]", e.mean, e.ci_low, e.ci_high, d = digits),
        None => "n/a".into(),
    }
}

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("n/a".into(), |v| format!("{v:.digits$}"))
}

impl Comparison {
    /// `comparison.csv`: one row per group.
    pub fn to_csv(&self) -> String {
        let mut w = csv::Writer::from_writer(Vec::new());
        let header = [
            "env",
            "group",
            "label",
            "runs",
            "converged",
            "fraction_converged",
            "failed",
            "convergence_episode_mean",
            "convergence_episode_ci_low",
            "convergence_episode_ci_high",
            "convergence_episode_median",
            "convergence_episode_iqm",
            "convergence_stability_mean",
            "convergence_stability_ci_low",
            "convergence_stability_ci_high",
            "convergence_stability_median",
            "score_std_after_mean",
            "final_mean_score_mean",
        ];
        w.write_record(header).expect("in memory");
        let cell = |v: Option<f64>| v.map(|v| v.to_string()).unwrap_or_default();
        for g in &self.groups {
            let ce = g.convergence_episode.as_ref();
            let cs = g.convergence_stability.as_ref();
            let row = vec![
                self.manifest.env.clone(),
                g.group.clone(),
                g.label.clone(),
                g.runs.to_string(),
                g.converged.to_string(),
                g.fraction_converged.to_string(),
                g.failed.len().to_string(),
                cell(ce.map(|e| e.mean)),
                cell(ce.map(|e| e.ci_low)),
                cell(ce.map(|e| e.ci_high)),
                cell(ce.map(|e| e.median)),
                cell(ce.map(|e| e.iqm)),
                cell(cs.map(|e| e.mean)),
                cell(cs.map(|e| e.ci_low)),
                cell(cs.map(|e| e.ci_high)),
                cell(cs.map(|e| e.median)),
                cell(g.score_std_after.as_ref().map(|e| e.mean)),
                cell(g.final_mean_score.as_ref().map(|e| e.mean)),
            ];
            w.write_record(&row).expect("in memory");
        }
        String::from_utf8(w.into_inner().expect("in memory")).expect("utf-8")
    }

    /// `comparison.md`: the paper's tables of convergence speed and stability.
    pub fn to_markdown(&self) -> String {
        let m = &self.manifest;
        let c = &m.convergence;
        let dir = match c.direction {
            Direction::AtLeast => ">=",
            Direction::AtMost => "<=",
        };
        let mut s = String::new();
        s.push_str(&format!(
            "Environment `{}`: {} episodes per run, seeds {}; converged when the mean score of the last N = {} episodes is {dir} M = {}. Runs that never converge count as E + 1 = {} in the convergence-episode statistics. Intervals are bootstrap 95% intervals over seeds.\n\n",
            m.env,
            m.episodes,
            m.seeds.len(),
            c.window,
            c.threshold,
            m.episodes + 1
        ));
        s.push_str("| | converged | convergence episode: mean [95% CI] | median | IQM | convergence stability (std): mean [95% CI] | median | std of scores after | final mean score |\n");
        s.push_str("|---|---|---|---|---|---|---|---|---|\n");
        for g in &self.groups {
            let failed = if g.failed.is_empty() {
                String::new()
            } else {
                format!(" ({} failed)", g.failed.len())
            };
            s.push_str(&format!(
                "| {} | {}/{}{failed} | {} | {} | {} | {} | {} | {} | {} |\n",
                g.label,
                g.converged,
                g.runs,
                fmt_estimate(&g.convergence_episode, 1),
                fmt_opt(g.convergence_episode.map(|e| e.median), 1),
                fmt_opt(g.convergence_episode.map(|e| e.iqm), 1),
                fmt_estimate(&g.convergence_stability, 3),
                fmt_opt(g.convergence_stability.map(|e| e.median), 3),
                fmt_estimate(&g.score_std_after, 2),
                fmt_estimate(&g.final_mean_score, 2),
            ));
        }
        if !self.versus.is_empty() {
            s.push_str("\n| IPD3QN against | stability std lower by (%) [95% CI] | convergence episodes: Mann-Whitney U | p (two-sided) |\n|---|---|---|---|\n");
            for v in &self.versus {
                let label = self
                    .groups
                    .iter()
                    .find(|g| g.group == v.baseline)
                    .map_or(v.baseline.as_str(), |g| g.label.as_str());
                let lower = v
                    .stability_lower_pct
                    .map_or("n/a".into(), |[p, lo, hi]| format!("{p:.1} [{lo:.1}, {hi:.1}]"));
                s.push_str(&format!(
                    "| {label} | {lower} | {:.1} | {:.4} |\n",
                    v.convergence_u, v.convergence_p
                ));
            }
        }
        s
    }

    /// Writes `comparison.json`, `comparison.csv` and `comparison.md` into `dir`.
    pub fn write(&self, dir: &Path) -> Result<()> {
        atomic_write(
            &dir.join("comparison.json"),
            &serde_json::to_vec_pretty(self).expect("serializes"),
        )?;
        atomic_write(&dir.join("comparison.csv"), self.to_csv().as_bytes())?;
        atomic_write(&dir.join("comparison.md"), self.to_markdown().as_bytes())
    }
}
