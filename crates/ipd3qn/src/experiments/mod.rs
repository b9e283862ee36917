//! Experiments: many runs (algorithms or parameter values, times seeds) in parallel, each in
//! its own directory, resumable, then analysed across seeds.
//!
//! Layout: `DIR/experiment.json` (what the experiment is), `DIR/<group>/seed-<k>/` (one run,
//! as `train` writes it). A run is complete exactly when its `summary.json` exists; a run
//! that failed (diverged) leaves `failure.json` instead. Running the same experiment again
//! skips every complete or failed run, so an interrupted experiment resumes where it stopped.
//! [`shard`] splits the run list across machines and lets `merge` check it.

pub mod bench;
pub mod compare;
pub mod control;
pub mod generalize;
pub mod marinenav_bench;
pub mod path_bench;
pub mod plan;
pub mod reproduce;
pub mod runs;
pub mod shard;
pub mod traffic_bench;
pub mod tune;
pub mod usv_bench;
pub mod verdict;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::config::Plan;
use crate::error::{Error, Result};
use crate::metrics::{self, Convergence, Direction, Estimate};
use crate::output::{self, atomic_write, read_episodes_csv};
use crate::run::{FAILURE_FILE, Failure, RunEnd, RunFiles, run_to_end};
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
    /// Training episodes between greedy evaluations (0: none).
    #[serde(default)]
    pub eval_every: usize,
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
        format!("{}/{}/seed-{}", self.plan.env.name(), self.group, self.seed)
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

fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Option<T> {
    serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
}

/// Runs one spec to completion (or to `stop`), writing its directory, under the directory's
/// lock: a second process on the same run waits for the first and then finds it done.
/// The summary of a finished run: `summary.json` parses and is the summary of this plan (its
/// env, seed and whole episode budget, or its step budget reached). Anything else is not a
/// finished run, and is rerun.
pub fn finished_summary(dir: &Path, plan: &Plan) -> Option<RunSummary> {
    read_json::<RunSummary>(&dir.join("summary.json")).filter(|s| {
        s.env == plan.env.name().to_string()
            && s.seed == plan.train.seed
            && (s.episodes == plan.train.episodes || plan.train.steps.is_some_and(|steps| s.env_steps >= steps))
    })
}

pub fn run_one(spec: &RunSpec, stop: &AtomicBool) -> Result<RunStatus> {
    run_one_every(spec, None, stop)
}

/// [`run_one`], with a checkpoint every `checkpoint_every` episodes as well as on a stop.
pub fn run_one_every(spec: &RunSpec, checkpoint_every: Option<u64>, stop: &AtomicBool) -> Result<RunStatus> {
    // A finished run needs no lock (nor a lock file left in its directory).
    if let Some(summary) = finished_summary(&spec.dir, &spec.plan) {
        return Ok(RunStatus::AlreadyDone(summary));
    }
    let Some(_lock) = crate::run::lock_run(&spec.dir, &|| stop.load(Ordering::Relaxed))? else {
        return Ok(RunStatus::Interrupted);
    };
    output::remove_stale_temporaries(&spec.dir);
    run_one_locked(spec, checkpoint_every, stop)
}

fn run_one_locked(spec: &RunSpec, checkpoint_every: Option<u64>, stop: &AtomicBool) -> Result<RunStatus> {
    if let Some(summary) = finished_summary(&spec.dir, &spec.plan) {
        return Ok(RunStatus::AlreadyDone(summary));
    }
    if let Some(failure) = read_json::<Failure>(&spec.dir.join(FAILURE_FILE)) {
        return Ok(RunStatus::Failed(failure.error));
    }
    let mut trainer = match output::read_checkpoint(&spec.dir)? {
        Some(c) if c.plan == spec.plan => Trainer::resume(c)?,
        _ => {
            output::write_plan(&spec.dir, &spec.plan)?;
            Trainer::new(&spec.plan, spec.name())?
        }
    };
    // Inside a worker pool (run_all's), the run's own threads are that pool's: the seeds and
    // the learn steps' batch parts share its workers (the same bits either way).
    if rayon::current_thread_index().is_some() {
        trainer.share_pool(rayon::current_num_threads());
    }
    let files = RunFiles {
        dir: Some(&spec.dir),
        results: true,
        checkpoint_every,
    };
    Ok(
        match run_to_end(
            &mut trainer,
            files,
            &mut || stop.load(Ordering::Relaxed),
            &mut |_, _| Ok(()),
        )? {
            RunEnd::Finished(summary) => RunStatus::Finished(*summary),
            RunEnd::Diverged(error) => RunStatus::Failed(error.to_string()),
            RunEnd::Stopped => RunStatus::Interrupted,
        },
    )
}

/// The dotted keys whose values differ between two plans (e.g. `agent.lr`,
/// `agent.sampling.clip`), in sorted order.
pub fn differing_keys(a: &Plan, b: &Plan) -> Vec<String> {
    fn flatten(prefix: &str, v: &toml::Value, out: &mut std::collections::BTreeMap<String, String>) {
        match v {
            toml::Value::Table(t) => {
                for (k, v) in t {
                    let key = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    flatten(&key, v, out);
                }
            }
            other => {
                out.insert(prefix.to_string(), other.to_string());
            }
        }
    }
    let table = |p: &Plan| {
        let mut out = std::collections::BTreeMap::new();
        flatten("", &toml::Value::try_from(p).expect("a plan serializes"), &mut out);
        out
    };
    let (x, y) = (table(a), table(b));
    let mut keys: Vec<String> = x
        .keys()
        .chain(y.keys())
        .filter(|k| x.get(*k) != y.get(*k))
        .cloned()
        .collect();
    keys.sort();
    keys.dedup();
    keys
}

/// Refuses to reuse a run directory made with another plan: a rerun into an existing output
/// directory resumes runs of the same plan, and never passes off stale results as new ones.
pub fn check_existing_plans(specs: &[RunSpec]) -> Result<()> {
    for spec in specs {
        let path = spec.dir.join("plan.toml");
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue;
        };
        let old: Plan = toml::from_str(&text).map_err(|e| {
            Error::invalid(
                format!(
                    "{}: not a plan ipd3qn can read ({})",
                    path.display(),
                    e.message().trim()
                ),
                "give another --out, or remove that run directory",
            )
        })?;
        if old != spec.plan {
            let keys = differing_keys(&old, &spec.plan);
            let root = spec
                .dir
                .parent()
                .and_then(Path::parent)
                .map_or_else(|| spec.dir.display().to_string(), |p| p.display().to_string());
            return Err(Error::invalid(
                format!(
                    "{}: the run there was made with another plan (differing keys: {}); its results would be reused as if they were this experiment's",
                    spec.dir.display(),
                    keys.join(", ")
                ),
                format!("give another --out, or remove {root} to run the experiment afresh"),
            ));
        }
    }
    Ok(())
}

/// Runs every spec on `jobs` worker threads. Each run is independent and seeded by its plan,
/// so the results do not depend on `jobs` or on the order runs finish in.
pub fn run_all(
    specs: &[RunSpec],
    jobs: usize,
    stop: &AtomicBool,
    on_done: &(dyn Fn(&RunSpec, &RunStatus) + Sync),
) -> Result<Vec<RunStatus>> {
    run_all_every(specs, jobs, None, stop, on_done)
}

/// [`run_all`], each run writing a checkpoint every `checkpoint_every` episodes.
///
/// One pool of `jobs` workers runs the seeds and, inside each run, its learn step's batch
/// parts and its lockstep envs: a run left alone at the end (or one run on two workers)
/// has the idle workers for its parts.
pub fn run_all_every(
    specs: &[RunSpec],
    jobs: usize,
    checkpoint_every: Option<u64>,
    stop: &AtomicBool,
    on_done: &(dyn Fn(&RunSpec, &RunStatus) + Sync),
) -> Result<Vec<RunStatus>> {
    check_existing_plans(specs)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.max(1))
        .build()
        .map_err(|e| Error::invalid(format!("cannot start {jobs} worker threads: {e}"), "lower --jobs"))?;
    pool.install(|| {
        specs
            .par_iter()
            .map(|spec| {
                let status = run_one_every(spec, checkpoint_every, stop)?;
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
    /// Definition 1 on the greedy evaluations (when the run evaluated).
    #[serde(default)]
    pub greedy_convergence_episode: Option<usize>,
    #[serde(default)]
    pub greedy_convergence_stability: Option<f64>,
    #[serde(default)]
    pub final_greedy_mean_score: Option<f64>,
    pub env_steps: u64,
    pub wall_seconds: f64,
}

/// Definition 1 across the seeds of a group, on one curve: the training episodes (as the
/// paper measures) or the greedy evaluations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Definition1 {
    pub runs: usize,
    pub converged: usize,
    pub fraction_converged: f64,
    /// Runs that never converged count as E + 1.
    pub convergence_episode: Option<Estimate>,
    /// Over the converged runs only (survivor-biased when the groups converge unequally
    /// often: read it with `converged`).
    pub convergence_stability: Option<Estimate>,
    pub final_mean_score: Option<Estimate>,
}

impl Definition1 {
    /// From each run's convergence episode, stability and final score.
    fn from_runs(episodes: &[Option<usize>], stability: &[Option<f64>], finals: &[f64], budget: usize) -> Self {
        let never = (budget + 1) as f64;
        let eps: Vec<f64> = episodes.iter().map(|e| e.map_or(never, |e| e as f64)).collect();
        let stab: Vec<f64> = stability.iter().flatten().copied().collect();
        let some = |v: &[f64]| (!v.is_empty()).then(|| metrics::estimate(v));
        Definition1 {
            runs: episodes.len(),
            converged: stab.len(),
            fraction_converged: if episodes.is_empty() {
                0.0
            } else {
                stab.len() as f64 / episodes.len() as f64
            },
            convergence_episode: some(&eps),
            convergence_stability: some(&stab),
            final_mean_score: some(finals),
        }
    }
}

/// Across seeds, for one algorithm or parameter value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroupResult {
    pub group: String,
    pub label: String,
    pub runs: usize,
    /// Runs that failed, with their errors.
    pub failed: Vec<String>,
    /// Definition 1 on the training episodes, as the paper measures.
    pub training: Definition1,
    /// Definition 1 on the greedy evaluations, when the runs evaluated.
    pub greedy: Option<Definition1>,
    /// The std of the raw training scores after convergence, over the converged runs.
    pub score_std_after: Option<Estimate>,
    pub per_seed: Vec<SeedResult>,
}

/// One group against another on one curve: the tests behind the paper's two claims.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PairTest {
    /// Mann-Whitney U of the first group's convergence episodes (never converged: E + 1)
    /// against the second's, and its two-sided p.
    pub convergence_u: f64,
    pub convergence_p: f64,
    /// By how many percent the first group's mean stability std is lower (when both groups
    /// have a converged run), and its bootstrap 95% interval (when both have at least
    /// [`metrics::MIN_INTERVAL_N`]).
    pub stability_lower_pct: Option<f64>,
    pub stability_lower_ci: Option<[f64; 2]>,
}

impl PairTest {
    pub fn between(a: &[SeedResult], b: &[SeedResult], greedy: bool, budget: usize) -> PairTest {
        let never = (budget + 1) as f64;
        let episodes = |g: &[SeedResult]| -> Vec<f64> {
            g.iter()
                .map(|s| {
                    let e = if greedy {
                        s.greedy_convergence_episode
                    } else {
                        s.convergence_episode
                    };
                    e.map_or(never, |e| e as f64)
                })
                .collect()
        };
        let stability = |g: &[SeedResult]| -> Vec<f64> {
            g.iter()
                .filter_map(|s| {
                    if greedy {
                        s.greedy_convergence_stability
                    } else {
                        s.convergence_stability
                    }
                })
                .collect()
        };
        let (u, p) = metrics::mann_whitney_u(&episodes(a), &episodes(b));
        let (sa, sb) = (stability(a), stability(b));
        let (point, ci) = if sa.is_empty() || sb.is_empty() {
            (None, None)
        } else {
            let (point, ci) = metrics::percent_lower(&sa, &sb);
            (point, ci.map(|(lo, hi)| [lo, hi]))
        };
        PairTest {
            convergence_u: u,
            convergence_p: p,
            stability_lower_pct: point,
            stability_lower_ci: ci,
        }
    }
}

/// IPD3QN against one baseline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Versus {
    pub baseline: String,
    pub training: PairTest,
    pub greedy: Option<PairTest>,
}

/// `comparison.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    pub manifest: Manifest,
    pub groups: Vec<GroupResult>,
    /// IPD3QN against each other group, when IPD3QN is among them.
    pub versus: Vec<Versus>,
}

pub use crate::report::figures::Curve;

/// A complete run: its seed, summary, training scores and greedy evaluations
/// `(episode, mean score)`.
struct SeedSeries {
    seed: u64,
    summary: RunSummary,
    scores: Vec<f64>,
    evals: Vec<(usize, f64)>,
}

/// The complete runs of a group, read from their CSV files, and the errors of the runs that
/// failed. A run that neither failed nor has a summary that parses is an error naming every
/// such run: the tables would otherwise hold fewer runs than the experiment has.
fn group_series(dir: &Path, manifest: &Manifest, group: &str) -> Result<(Vec<SeedSeries>, Vec<String>)> {
    let mut series = Vec::new();
    let mut failed = Vec::new();
    let mut unusable = Vec::new();
    for &seed in &manifest.seeds {
        let run = dir.join(group).join(format!("seed-{seed}"));
        if let Some(failure) = read_json::<Failure>(&run.join("failure.json")) {
            failed.push(failure.error);
            continue;
        }
        let path = run.join("summary.json");
        let Some(summary) = read_json::<RunSummary>(&path) else {
            let why = if path.is_file() {
                "summary.json does not parse"
            } else {
                "no summary.json"
            };
            unusable.push(format!("{} ({why})", run.display()));
            continue;
        };
        let scores = read_episodes_csv(&run.join("episodes.csv"))?
            .iter()
            .map(|e| e.score)
            .collect();
        let evals_path = run.join("evals.csv");
        let evals = if evals_path.is_file() {
            output::read_evals_csv(&evals_path)?
                .iter()
                .map(|e| (e.episode, e.eval_mean_score))
                .collect()
        } else {
            Vec::new()
        };
        series.push(SeedSeries {
            seed,
            summary,
            scores,
            evals,
        });
    }
    if !unusable.is_empty() {
        return Err(Error::invalid(
            format!(
                "{} of the experiment's runs cannot be used: {}",
                unusable.len(),
                unusable.join(", ")
            ),
            "run the experiment's command again: it reruns them (with --shard, the shard that has them), then merge",
        ));
    }
    Ok((series, failed))
}

/// The paper's Definition 1 across seeds, from the runs on disk, on the training episodes
/// and on the greedy evaluations.
pub fn analyze(dir: &Path) -> Result<Comparison> {
    let manifest = Manifest::load(dir)?;
    let criterion = manifest.convergence;
    let budget = manifest.episodes;
    let mut groups = Vec::new();
    for (group, label) in manifest.groups.iter().zip(&manifest.labels) {
        let (series, failed) = group_series(dir, &manifest, group)?;
        let per_seed: Vec<SeedResult> = series
            .iter()
            .map(|s| {
                let r = metrics::convergence(&s.scores, &criterion);
                let tail = &s.scores[s.scores.len().saturating_sub(criterion.window)..];
                let g = (!s.evals.is_empty())
                    .then(|| metrics::greedy_convergence(&s.evals, &criterion, manifest.eval_every));
                SeedResult {
                    seed: s.seed,
                    convergence_episode: r.convergence_episode,
                    convergence_stability: r.convergence_stability,
                    score_std_after: r.score_std_after,
                    final_mean_score: metrics::mean(tail),
                    greedy_convergence_episode: g.and_then(|g| g.convergence_episode),
                    greedy_convergence_stability: g.and_then(|g| g.convergence_stability),
                    final_greedy_mean_score: g.and_then(|g| g.final_mean_score),
                    env_steps: s.summary.env_steps,
                    wall_seconds: s.summary.wall_seconds,
                }
            })
            .collect();
        let training = Definition1::from_runs(
            &per_seed.iter().map(|s| s.convergence_episode).collect::<Vec<_>>(),
            &per_seed.iter().map(|s| s.convergence_stability).collect::<Vec<_>>(),
            &per_seed.iter().map(|s| s.final_mean_score).collect::<Vec<_>>(),
            budget,
        );
        let evaluated = !per_seed.is_empty() && series.iter().all(|s| !s.evals.is_empty());
        let greedy = evaluated.then(|| {
            Definition1::from_runs(
                &per_seed
                    .iter()
                    .map(|s| s.greedy_convergence_episode)
                    .collect::<Vec<_>>(),
                &per_seed
                    .iter()
                    .map(|s| s.greedy_convergence_stability)
                    .collect::<Vec<_>>(),
                &per_seed
                    .iter()
                    .filter_map(|s| s.final_greedy_mean_score)
                    .collect::<Vec<_>>(),
                budget,
            )
        });
        let std_after: Vec<f64> = per_seed.iter().filter_map(|s| s.score_std_after).collect();
        groups.push(GroupResult {
            group: group.clone(),
            label: label.clone(),
            runs: per_seed.len(),
            failed,
            training,
            greedy,
            score_std_after: (!std_after.is_empty()).then(|| metrics::estimate(&std_after)),
            per_seed,
        });
    }
    let mut versus = Vec::new();
    let reference = manifest.groups.iter().position(|g| g == "ipd3qn");
    if let (true, Some(r)) = (manifest.kind == "compare", reference) {
        for k in (0..groups.len()).filter(|&k| k != r) {
            let (a, b) = (&groups[r], &groups[k]);
            versus.push(Versus {
                baseline: b.group.clone(),
                training: PairTest::between(&a.per_seed, &b.per_seed, false, budget),
                greedy: (a.greedy.is_some() && b.greedy.is_some())
                    .then(|| PairTest::between(&a.per_seed, &b.per_seed, true, budget)),
            });
        }
    }
    Ok(Comparison {
        manifest,
        groups,
        versus,
    })
}

/// Per seed a trailing mean over `smooth` points, then across seeds the mean and a 95% band
/// (mean +- 1.96 standard errors; none over fewer than [`metrics::MIN_INTERVAL_N`] seeds).
fn across_seeds(series: &[Vec<f64>], smooth: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let len = series.iter().map(Vec::len).min().unwrap_or(0);
    let smoothed: Vec<Vec<f64>> = series
        .iter()
        .map(|s| {
            (0..len)
                .map(|e| {
                    let from = (e + 1).saturating_sub(smooth.max(1));
                    metrics::mean(&s[from..=e])
                })
                .collect()
        })
        .collect();
    let n = smoothed.len() as f64;
    let band = smoothed.len() >= metrics::MIN_INTERVAL_N;
    let (mut mean, mut low, mut high) = (Vec::new(), Vec::new(), Vec::new());
    for e in 0..len {
        let column: Vec<f64> = smoothed.iter().map(|s| s[e]).collect();
        let m = metrics::mean(&column);
        mean.push(m);
        if band {
            let sd = (column.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
            let half = 1.96 * sd / n.sqrt();
            low.push(m - half);
            high.push(m + half);
        }
    }
    (mean, low, high)
}

/// Learning curves on the training episodes (`greedy` false, smoothed over `smooth`
/// episodes) or on the greedy evaluations (smoothed over as many evaluations as span about
/// `smooth` episodes).
pub fn curves(dir: &Path, smooth: usize, greedy: bool) -> Result<Vec<Curve>> {
    let manifest = Manifest::load(dir)?;
    let mut out = Vec::new();
    for (group, label) in manifest.groups.iter().zip(&manifest.labels) {
        let (series, _) = group_series(dir, &manifest, group)?;
        if series.is_empty() || (greedy && series.iter().any(|s| s.evals.is_empty())) {
            continue;
        }
        let (values, x, smooth): (Vec<Vec<f64>>, Vec<f64>, usize) = if greedy {
            let values = series.iter().map(|s| s.evals.iter().map(|e| e.1).collect()).collect();
            let shortest = series.iter().min_by_key(|s| s.evals.len()).expect("not empty");
            let x = shortest.evals.iter().map(|e| e.0 as f64).collect();
            (values, x, metrics::greedy_window(smooth, manifest.eval_every))
        } else {
            let values: Vec<Vec<f64>> = series.iter().map(|s| s.scores.clone()).collect();
            let len = values.iter().map(Vec::len).min().unwrap_or(0);
            (values, (1..=len).map(|e| e as f64).collect(), smooth)
        };
        let (mean, low, high) = across_seeds(&values, smooth);
        out.push(Curve {
            group: group.clone(),
            label: label.clone(),
            x,
            mean,
            low,
            high,
        });
    }
    Ok(out)
}

/// A bench table's shield cell over one planner's runs, each `(decisions, interventions,
/// infeasible decisions)`: the share of decisions at which the shield changed the command
/// (`of N{unit}`) and the infeasible ones; `-` for an unshielded planner.
pub(crate) fn shield_cell(runs: impl Iterator<Item = (usize, Option<usize>, Option<usize>)>, unit: &str) -> String {
    let (mut decisions, mut interventions, mut infeasible) = (0, Some(0), 0);
    for (d, n, i) in runs {
        decisions += d;
        interventions = interventions.zip(n).map(|(a, b)| a + b);
        infeasible += i.unwrap_or(0);
    }
    match interventions {
        Some(n) => format!(
            "{:.1}% of {decisions}{unit}, {infeasible}",
            100.0 * n as f64 / decisions.max(1) as f64
        ),
        None => "-".to_string(),
    }
}

/// `mean [low, high]`, or `mean [n/a (k < 5)]` without an interval.
fn fmt_estimate(e: &Option<Estimate>, digits: usize) -> String {
    match e {
        Some(Estimate {
            mean,
            ci_low: Some(lo),
            ci_high: Some(hi),
            ..
        }) => format!("{mean:.digits$} [{lo:.digits$}, {hi:.digits$}]"),
        Some(e) => format!("{:.digits$} [n/a (k < {})]", e.mean, metrics::MIN_INTERVAL_N),
        None => "n/a".into(),
    }
}

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("n/a".into(), |v| format!("{v:.digits$}"))
}

/// `p [lo, hi]` percent, or the point with `n/a (k < 5)`, or `n/a` when a group never
/// converged.
pub fn fmt_lower(t: &PairTest) -> String {
    match (t.stability_lower_pct, t.stability_lower_ci) {
        (Some(p), Some([lo, hi])) => format!("{p:.1} [{lo:.1}, {hi:.1}]"),
        (Some(p), None) => format!("{p:.1} [n/a (k < {})]", metrics::MIN_INTERVAL_N),
        _ => "n/a (a group never converged)".into(),
    }
}

impl Comparison {
    /// The number of evaluations in the greedy window and the episodes between them.
    pub fn greedy_window(&self) -> Option<(usize, usize)> {
        let every = self.manifest.eval_every;
        (every > 0 && self.groups.iter().any(|g| g.greedy.is_some()))
            .then(|| (metrics::greedy_window(self.manifest.convergence.window, every), every))
    }

    /// `comparison.csv`: one row per group.
    pub fn to_csv(&self) -> String {
        let (header, rows) = self.table();
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record(&header).expect("in memory");
        for row in &rows {
            w.write_record(row).expect("in memory");
        }
        String::from_utf8(w.into_inner().expect("in memory")).expect("utf-8")
    }

    /// The table of `comparison.csv`: its header and one row of cells per group (an empty
    /// cell where a value does not exist).
    pub fn table(&self) -> (Vec<String>, Vec<Vec<String>>) {
        let mut rows = Vec::new();
        let mut header = vec![
            "env".to_string(),
            "group".into(),
            "label".into(),
            "runs".into(),
            "failed".into(),
        ];
        for prefix in ["", "greedy_"] {
            for column in [
                "converged",
                "fraction_converged",
                "convergence_episode_mean",
                "convergence_episode_ci_low",
                "convergence_episode_ci_high",
                "convergence_episode_median",
                "convergence_episode_iqm",
                "convergence_stability_mean",
                "convergence_stability_ci_low",
                "convergence_stability_ci_high",
                "convergence_stability_median",
                "final_mean_score_mean",
            ] {
                header.push(format!("{prefix}{column}"));
            }
        }
        header.push("score_std_after_mean".into());
        let cell = |v: Option<f64>| v.map(|v| v.to_string()).unwrap_or_default();
        for g in &self.groups {
            let mut row = vec![
                self.manifest.env.clone(),
                g.group.clone(),
                g.label.clone(),
                g.runs.to_string(),
                g.failed.len().to_string(),
            ];
            for d in [Some(&g.training), g.greedy.as_ref()] {
                let ce = d.and_then(|d| d.convergence_episode.as_ref());
                let cs = d.and_then(|d| d.convergence_stability.as_ref());
                row.extend([
                    d.map(|d| d.converged.to_string()).unwrap_or_default(),
                    cell(d.map(|d| d.fraction_converged)),
                    cell(ce.map(|e| e.mean)),
                    cell(ce.and_then(|e| e.ci_low)),
                    cell(ce.and_then(|e| e.ci_high)),
                    cell(ce.map(|e| e.median)),
                    cell(ce.map(|e| e.iqm)),
                    cell(cs.map(|e| e.mean)),
                    cell(cs.and_then(|e| e.ci_low)),
                    cell(cs.and_then(|e| e.ci_high)),
                    cell(cs.map(|e| e.median)),
                    cell(d.and_then(|d| d.final_mean_score.as_ref()).map(|e| e.mean)),
                ]);
            }
            row.push(cell(g.score_std_after.as_ref().map(|e| e.mean)));
            rows.push(row);
        }
        (header, rows)
    }

    fn definition1_table(&self, s: &mut String, greedy: bool) {
        s.push_str("| | converged | convergence episode: mean [95% CI] | median | IQM | convergence stability (std), over the converged runs: mean [95% CI] | median | final mean score |\n");
        s.push_str("|---|---|---|---|---|---|---|---|\n");
        for g in &self.groups {
            let Some(d) = (if greedy { g.greedy.as_ref() } else { Some(&g.training) }) else {
                continue;
            };
            let failed = if g.failed.is_empty() {
                String::new()
            } else {
                format!(" ({} failed)", g.failed.len())
            };
            s.push_str(&format!(
                "| {} | {}/{}{failed} | {} | {} | {} | {} (k = {} of {}) | {} | {} |\n",
                g.label,
                d.converged,
                d.runs,
                fmt_estimate(&d.convergence_episode, 1),
                fmt_opt(d.convergence_episode.map(|e| e.median), 1),
                fmt_opt(d.convergence_episode.map(|e| e.iqm), 1),
                fmt_estimate(&d.convergence_stability, 3),
                d.converged,
                d.runs,
                fmt_opt(d.convergence_stability.map(|e| e.median), 3),
                fmt_estimate(&d.final_mean_score, 2),
            ));
        }
    }

    fn versus_table(&self, s: &mut String, greedy: bool) {
        s.push_str("\n| IPD3QN against | stability std lower by (%) [95% CI] | converged (IPD3QN, baseline) | convergence episodes: Mann-Whitney U | p (two-sided) |\n|---|---|---|---|---|\n");
        let ipd3qn = self.groups.iter().find(|g| g.group == "ipd3qn");
        for v in &self.versus {
            let Some(t) = (if greedy { v.greedy.as_ref() } else { Some(&v.training) }) else {
                continue;
            };
            let baseline = self.groups.iter().find(|g| g.group == v.baseline);
            let converged = |g: Option<&GroupResult>| {
                g.and_then(|g| if greedy { g.greedy.as_ref() } else { Some(&g.training) })
                    .map_or("?".into(), |d| format!("{}/{}", d.converged, d.runs))
            };
            s.push_str(&format!(
                "| {} | {} | {}, {} | {:.1} | {:.4} |\n",
                baseline.map_or(v.baseline.as_str(), |g| g.label.as_str()),
                fmt_lower(t),
                converged(ipd3qn),
                converged(baseline),
                t.convergence_u,
                t.convergence_p
            ));
        }
    }

    /// `comparison.md`: the paper's tables of convergence speed and stability, on the
    /// training episodes and on the greedy policy.
    pub fn to_markdown(&self) -> String {
        let m = &self.manifest;
        let c = &m.convergence;
        let dir = match c.direction {
            Direction::AtLeast => ">=",
            Direction::AtMost => "<=",
        };
        let mut s = String::new();
        s.push_str(&format!(
            "Environment `{}`: {} episodes per run, seeds {}; converged when the mean score of the last N = {} episodes is {dir} M = {}. Runs that never converge count as E + 1 = {} in the convergence-episode statistics. Intervals are bootstrap 95% intervals over seeds, computed only over {} or more values.\n\n",
            m.env,
            m.episodes,
            m.seeds.len(),
            c.window,
            c.threshold,
            m.episodes + 1,
            metrics::MIN_INTERVAL_N,
        ));
        s.push_str("As the paper measures (training episodes, with each algorithm's exploration):\n\n");
        self.definition1_table(&mut s, false);
        if !self.versus.is_empty() {
            self.versus_table(&mut s, false);
        }
        if let Some((w, every)) = self.greedy_window() {
            s.push_str(&format!(
                "\nGreedy policy (on a separate env instance every {every} training episodes; converged when the mean of the last {w} evaluations, spanning {} episodes, is {dir} M = {}; the convergence episode is the training episode of the window's last evaluation):\n\n",
                w * every,
                c.threshold
            ));
            self.definition1_table(&mut s, true);
            if self.versus.iter().any(|v| v.greedy.is_some()) {
                self.versus_table(&mut s, true);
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
