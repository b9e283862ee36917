//! `ipd3qn usv-bench`: the vessel's planners on held-out start/goal pairs. IPD3QN is trained
//! with random starts, headings and goals on the chart; LOS guidance has its gains tuned on
//! validation pairs that are never test pairs; the 3-decision search needs no tuning. All
//! three then plan from the same test pairs, in the same current, and write one table.

use std::path::{Path, PathBuf};

use rand::SeedableRng;
use rayon::prelude::*;
use serde::Serialize;

use super::control::Control;
use super::shard::{Invocation, RunList, Shard};
use super::{RunSpec, RunStatus};
use crate::config::{ConfigSource, Overrides, Plan};
use crate::env::usv::Usv;
use crate::env::{Cell, EnvName, TimeLimit};
use crate::error::{Context, Error, Result};
use crate::nn::{self, QNetwork};
use crate::output::atomic_write;
use crate::planners::los::LosGains;
use crate::planners::path::VesselPath;
use crate::planners::rollout::{self, Reference};

/// `usv-bench`: the planners on `pairs` test pairs of the chart of `base`.
#[derive(Debug, Clone)]
pub struct UsvBenchRequest {
    /// The training plan ([`bench_plan`]): its env gives the chart, vessel and current.
    pub base: Plan,
    /// Training seeds (0..N): one model each, every model plans every test pair.
    pub seeds: u64,
    /// Test pairs.
    pub pairs: usize,
    /// Validation pairs for tuning LOS's gains (drawn apart from the test pairs).
    pub validation_pairs: usize,
    /// The seed the pairs are drawn from (test pairs from it, validation pairs from it + 1).
    pub pair_seed: u64,
    /// Skip the 3-decision search planner.
    pub no_search: bool,
    /// How each pair's vessel is headed at the start.
    pub start_heading: StartHeading,
    /// Plan with these trained models instead of training (each is a "seed" of the table).
    pub models: Vec<PathBuf>,
    /// Worker threads (all cores when `None`); the results do not depend on it.
    pub jobs: Option<usize>,
    pub out: PathBuf,
    /// Train only this shard of the seeds, then stop (`merge` finishes the bench).
    pub shard: Option<Shard>,
    /// The command line a shard records for `merge` to finish the run with (the CLI's own,
    /// without `--shard`); used only with `shard`.
    pub invocation: Option<Invocation>,
    /// The command line USV-BENCH.md names (without the program's name).
    pub command: Vec<String>,
}

/// How a bench pair's vessel is headed at the start (issue #29's fair pairs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StartHeading {
    /// Along the first leg of the any-angle shortest path: the way every planner wants to go.
    #[default]
    Path,
    /// Straight at the goal (the rule before): from a start against a shore this puts the bow
    /// on to land closer than the vessel can turn away from, and no planner wins the pair.
    Goal,
}

impl std::str::FromStr for StartHeading {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "path" => Ok(StartHeading::Path),
            "goal" => Ok(StartHeading::Goal),
            _ => Err(format!("unknown start heading {s:?}; the choices are path, goal")),
        }
    }
}

/// What the bench found: a row per planner (and model) and pair, and USV-BENCH.md's text.
#[derive(Debug, Clone)]
pub struct UsvBenchResult {
    pub rows: Vec<Row>,
    pub markdown: String,
}

/// The bench's training plan: the config with the flags, `env.random_start_goal = true`
/// (training draws its own pairs) and the algorithm. The config must be a vessel config;
/// `name_from_flags` says the flags name the env (the embedded default).
pub fn bench_plan(source: &ConfigSource, overrides: &Overrides, config_given: bool) -> Result<Plan> {
    // The config's env first: the flags are the vessel's, and would be refused as keys
    // another env does not read before the clearer message.
    let named = toml::from_str::<toml::Table>(&source.text)
        .ok()
        .and_then(|t| t.get("env")?.get("name")?.as_str().map(str::to_string));
    if let Some(name) = named.filter(|n| n != "usv") {
        crate::bail!("usv-bench is for the vessel env, but the config's env is {name}\n  help: give a usv config");
    }
    let mut overrides = overrides.clone();
    // A --config names its own env (checked below); only the embedded default is made usv.
    if config_given {
        overrides.flags.retain(|(k, _)| k != "env.name");
    }
    overrides
        .flags
        .push(("env.random_start_goal".into(), toml::Value::Boolean(true)));
    let base = Plan::resolve(source, &overrides)?;
    if base.env.name() != EnvName::Usv {
        crate::bail!(
            "usv-bench is for the vessel env, but the config's env is {}\n  help: give a usv config",
            base.env.name()
        );
    }
    Ok(base)
}

/// One row of `pairs.csv`.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    pub planner: String,
    pub seed: Option<u64>,
    pub pair: usize,
    pub start_row: usize,
    pub start_col: usize,
    pub goal_row: usize,
    pub goal_col: usize,
    pub reached_goal: bool,
    pub end_reason: String,
    pub length_m: f64,
    pub shortest_length_m: f64,
    pub length_ratio: Option<f64>,
    /// The time sailed over the least-time reference's, in the pair's current.
    pub time_ratio: Option<f64>,
    pub time_s: f64,
    pub least_time_s: Option<f64>,
    /// Decisions taken.
    pub decisions: usize,
    /// Shielded: the decisions at which the shield changed the planner's command, and those
    /// at which it accepted none.
    pub shield_interventions: Option<usize>,
    pub shield_infeasible: Option<usize>,
}

fn row(planner: &str, seed: Option<u64>, pair: usize, (s, g): (Cell, Cell), p: &VesselPath) -> Row {
    Row {
        planner: planner.to_string(),
        seed,
        pair,
        start_row: s.0,
        start_col: s.1,
        goal_row: g.0,
        goal_col: g.1,
        reached_goal: p.reached_goal,
        end_reason: p.end_reason.name().to_string(),
        length_m: p.track.length_m,
        shortest_length_m: p.track.shortest_length_m,
        length_ratio: p.track.length_ratio,
        time_ratio: p.track.time_ratio,
        time_s: p.track.time_s,
        least_time_s: p.track.least_time_s,
        decisions: p.track.trajectory.len().saturating_sub(1),
        shield_interventions: p.track.shield_interventions,
        shield_infeasible: p.track.shield_interventions.map(|_| p.track.shield_infeasible.len()),
    }
}

/// Starts the env on a pair; the pair's own generator draws the current's random part, so
/// every planner meets the same water on the same pair.
pub(crate) fn start_on(
    env: &mut TimeLimit<Usv>,
    pair: usize,
    (s, g): (Cell, Cell),
    pair_seed: u64,
    heading: StartHeading,
) -> Result<()> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(pair_seed ^ (pair as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    env.inner_mut().reset_to(s, g, Some(&mut rng))?;
    if heading == StartHeading::Path
        && let Some(path) = crate::planning::any_angle::shortest_path(env.inner().map(), s, g)
        && path.waypoints.len() >= 2
    {
        // Points are (x east, y south) in cells: north is -dy.
        let (a, b) = (path.waypoints[0], path.waypoints[1]);
        env.inner_mut().set_heading((b.0 - a.0).atan2(a.1 - b.1));
    }
    env.restart_clock();
    Ok(())
}

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// Runs the bench (training or loading the models, tuning LOS, every planner on every test
/// pair) and writes `pairs.csv`, `USV-BENCH.md` and `failures/`; `None` for a shard.
pub fn usv_bench(args: &UsvBenchRequest, ctl: Control) -> Result<Option<UsvBenchResult>> {
    let base = &args.base;
    super::compare::warn_chart(&base.env, ctl);
    let probe = base.env.make_usv()?;
    let (map, params) = (probe.inner().map().clone(), probe.inner().params().clone());
    let (test, validation) = draw_pairs(args, &map)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()
        .context("cannot start the worker threads")?;
    let train_spec = |seed: u64| {
        let mut plan = base.clone();
        plan.train.seed = seed;
        RunSpec {
            group: "train".into(),
            seed,
            plan,
            dir: args.out.join("train").join(format!("seed-{seed}")),
        }
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("{}: cannot create the output directory", args.out.display()))?;

    // 1. Train (or reuse) one model per seed; a shard trains its share and stops there.
    if let Some(shard) = args.shard {
        if !args.models.is_empty() {
            crate::bail!("--shard splits the training, and --model trains nothing\n  help: leave out --shard");
        }
        let specs: Vec<RunSpec> = (0..args.seeds).map(train_spec).collect();
        super::check_existing_plans(&specs)?;
        RunList::of("usv-bench", &specs, &args.out)
            .with_command(args.invocation.clone().unwrap_or_else(Invocation::current))
            .save(&args.out)?;
        let mine = shard.select(&(0..args.seeds).collect::<Vec<_>>());
        pool.install(|| {
            mine.par_iter()
                .map(|&seed| train_one(&train_spec(seed), ctl).map(|_| ()))
                .collect::<Result<Vec<_>>>()
        })?;
        ctl.progress.note(&format!(
            "shard {shard}: {} of {} trainings done in {}; when every shard is done: ipd3qn merge {}",
            mine.len(),
            args.seeds,
            args.out.display(),
            args.out.display()
        ));
        return Ok(None);
    }
    let started = std::time::Instant::now();
    let models = models(args, &probe, &pool, &train_spec, ctl)?;
    let train_wall = started.elapsed().as_secs_f64();
    // 2. Tune LOS on the validation pairs: success first, then the mean length ratio.
    let los = tune_los(args, &probe, &validation, &pool);
    // 3. Every planner on every test pair.
    let rows = plan_test_pairs(args, &probe, &test, &models, los.gains, &pool)?;
    write_failure_figures(args, &probe, &rows, &models, los.gains)?;
    // 4. Tables.
    let mut csv = csv::Writer::from_writer(Vec::new());
    for r in &rows {
        csv.serialize(r)?;
    }
    atomic_write(&args.out.join("pairs.csv"), &csv.into_inner()?)?;
    let setup = Setup {
        map: &map,
        params: &params,
        test: test.len(),
        validation: validation.len(),
        models: &models,
        train_wall,
        threads: pool.current_num_threads(),
        los,
    };
    let md = report(args, &setup, &rows);
    atomic_write(&args.out.join("USV-BENCH.md"), md.as_bytes())?;
    crate::report::html::write_report(&args.out)?;
    Ok(Some(UsvBenchResult { rows, markdown: md }))
}

/// A start/goal pair of cells.
type Pair = (Cell, Cell);

/// A learned planner: one trained network and its parameters, or an ensemble of them
/// (`--model a+b+c`), and its training's wall time (0 when loaded).
#[derive(Debug, Clone)]
pub(crate) struct Model {
    pub members: Vec<(QNetwork, Vec<f32>)>,
    pub train_seconds: f64,
}

/// The test pairs, and the validation pairs drawn apart from them.
fn draw_pairs(args: &UsvBenchRequest, map: &crate::map::GridMap) -> Result<(Vec<Pair>, Vec<Pair>)> {
    let diagonal_cells = (map.height() as f64).hypot(map.width() as f64);
    let test = rollout::draw_pairs(map, args.pairs, 0.25 * diagonal_cells, args.pair_seed);
    let validation: Vec<Pair> = rollout::draw_pairs(
        map,
        4 * args.validation_pairs,
        0.25 * diagonal_cells,
        args.pair_seed + 1,
    )
    .into_iter()
    .filter(|p| !test.contains(p))
    .take(args.validation_pairs)
    .collect();
    if test.len() < args.pairs {
        crate::bail!(
            "{}: only {} start/goal pairs a quarter of the diagonal apart and connected were found of {}\n  help: give a chart with more connected free water",
            map.source,
            test.len(),
            args.pairs
        );
    }
    Ok((test, validation))
}

/// One model per seed, trained (or found on disk), or the given models checked against the
/// env's shape.
fn models(
    args: &UsvBenchRequest,
    probe: &TimeLimit<Usv>,
    pool: &rayon::ThreadPool,
    train_spec: &(dyn Fn(u64) -> RunSpec + Sync),
    ctl: Control,
) -> Result<Vec<Model>> {
    Ok(if args.models.is_empty() {
        let specs: Vec<RunSpec> = (0..args.seeds).map(train_spec).collect();
        super::check_existing_plans(&specs)?;
        pool.install(|| {
            specs
                .par_iter()
                .map(|spec| train_one(spec, ctl))
                .collect::<Result<Vec<_>>>()
        })?
    } else {
        load_models(&args.models, probe)?
    })
}

/// Trained models from their files, each checked against the env's shape.
pub(crate) fn load_models(paths: &[PathBuf], probe: &TimeLimit<Usv>) -> Result<Vec<Model>> {
    let (dim, actions) = (
        crate::env::Env::observation_dim(probe),
        crate::env::Env::num_actions(probe),
    );
    paths
        .iter()
        .map(|entry| -> Result<Model> {
            Ok(Model {
                members: load_members(
                    entry,
                    (dim, actions),
                    "this vessel env",
                    "give the env keys the model was trained with (beams, guidance, rudder commands, action)",
                )?,
                train_seconds: 0.0,
            })
        })
        .collect()
}

/// The networks of one model entry ([`ensemble_files`]), each checked to take `shape.0`
/// inputs and give `shape.1` actions, as `env` (named in the error, with `help`) needs.
pub(crate) fn load_members(
    entry: &Path,
    (dim, actions): (usize, usize),
    env: &str,
    help: &str,
) -> Result<Vec<(QNetwork, Vec<f32>)>> {
    ensemble_files(entry)
        .iter()
        .map(|m| -> Result<(QNetwork, Vec<f32>)> {
            let bytes = std::fs::read(m).with_context(|| format!("{}: cannot read the model", m.display()))?;
            let (net, params, _) = crate::nn::load_safetensors(&bytes, m)?;
            if net.spec().input != dim || net.spec().outputs != actions {
                crate::bail!(
                    "{}: the model takes {} inputs and gives {} actions, but {env} needs {dim} and {actions}\n  help: {help}",
                    m.display(),
                    net.spec().input,
                    net.spec().outputs
                );
            }
            Ok((net, params))
        })
        .collect()
}

/// The files of one model entry: `a+b+c` is an ensemble of three, and so is `a,b,c` where
/// one model is given (`plan --model`; the benches' `--model` lists entries with commas,
/// each a learned planner of its own, so an ensemble there is `a+b+c`).
pub fn ensemble_files(entry: &Path) -> Vec<PathBuf> {
    entry.to_string_lossy().split(['+', ',']).map(PathBuf::from).collect()
}

/// LOS's gains tuned on the validation pairs, and how they did there.
#[derive(Debug, Clone, Copy)]
struct TunedLos {
    gains: LosGains,
    /// Validation pairs reached with them.
    reached: usize,
    mean_ratio: f64,
    /// The size of the grid searched.
    grid: usize,
}

/// The grid search over LOS's gains on the validation pairs: success first, then the mean
/// length ratio.
fn tune_los(args: &UsvBenchRequest, probe: &TimeLimit<Usv>, validation: &[Pair], pool: &rayon::ThreadPool) -> TunedLos {
    let params = probe.inner().params();
    let defaults = LosGains::default_for(params);
    let mut grid = Vec::new();
    for kp in [0.5, 1.0, 2.0, 4.0] {
        for kd_t in [0.0, 0.25, 0.5, 1.0] {
            for look in [0.5, 1.0, 2.0] {
                for clear in [0.2, 0.35] {
                    grid.push(LosGains {
                        kp,
                        kd: kd_t * params.vessel.t,
                        lookahead_m: look * params.cell_m,
                        acceptance_m: defaults.acceptance_m,
                        clearance_m: clear * params.cell_m,
                    });
                }
            }
        }
    }
    let mut env = probe.clone();
    env.inner_mut().set_shield(None);
    // Each validation pair's reference once, not once per gain: it depends on the pair only.
    let references: Vec<Option<Reference>> = validation
        .iter()
        .enumerate()
        .map(|(i, &pair)| {
            start_on(&mut env, i, pair, args.pair_seed + 1, args.start_heading)
                .ok()
                .map(|()| Reference::of(env.inner(), false))
        })
        .collect();
    let scored: Vec<(usize, f64, LosGains)> = pool.install(|| {
        grid.par_iter()
            .map(|&gains| {
                let mut env = env.clone();
                let (mut ok, mut ratios) = (0, 0.0);
                for (i, (&pair, reference)) in validation.iter().zip(&references).enumerate() {
                    let Some(reference) = reference else { continue };
                    start_on(&mut env, i, pair, args.pair_seed + 1, args.start_heading)
                        .expect("it started when its reference was made");
                    if let Some(p) = rollout::plan_los(&mut env, reference, gains)
                        && let Some(r) = p.track.length_ratio
                    {
                        ok += 1;
                        ratios += r;
                    }
                }
                (ok, if ok > 0 { ratios / ok as f64 } else { f64::INFINITY }, gains)
            })
            .collect()
    });
    let (best_ok, best_ratio, gains) = scored
        .iter()
        .copied()
        .min_by(|a, b| {
            b.0.cmp(&a.0)
                .then(a.1.partial_cmp(&b.1).unwrap_or(std::cmp::Ordering::Equal))
        })
        .expect("a non-empty grid");

    TunedLos {
        gains,
        reached: best_ok,
        mean_ratio: best_ratio,
        grid: grid.len(),
    }
}

/// Every planner (each model, LOS, the search) on every test pair, in the pair's own current.
fn plan_test_pairs(
    args: &UsvBenchRequest,
    probe: &TimeLimit<Usv>,
    test: &[Pair],
    models: &[Model],
    gains: LosGains,
    pool: &rayon::ThreadPool,
) -> Result<Vec<Row>> {
    let mut rows: Vec<Row> = pool
        .install(|| {
            test.par_iter()
                .enumerate()
                .map(|(i, &pair)| -> Result<Vec<Row>> {
                    let mut env = probe.clone();
                    let mut out = Vec::new();
                    // One reference per pair, in the pair's own current: every planner meets
                    // the same water.
                    start_on(&mut env, i, pair, args.pair_seed, args.start_heading)?;
                    let reference = Reference::of(env.inner(), true);
                    // Each planner without the shield, and (with env.shield) with it.
                    let shield = probe.inner().params().shield;
                    for shielded in std::iter::once(None).chain(shield.into_iter().flat_map(|s| s.both()).map(Some)) {
                        env.inner_mut().set_shield(shielded);
                        for (seed, model) in models.iter().enumerate() {
                            start_on(&mut env, i, pair, args.pair_seed, args.start_heading)?;
                            let p = rollout::plan_learned(&mut env, &reference, &model.members);
                            out.push(row(&p.planner, Some(seed as u64), i, pair, &p));
                        }
                        start_on(&mut env, i, pair, args.pair_seed, args.start_heading)?;
                        if let Some(p) = rollout::plan_los(&mut env, &reference, gains) {
                            out.push(row(&p.planner, None, i, pair, &p));
                        }
                        start_on(&mut env, i, pair, args.pair_seed, args.start_heading)?;
                        if let Some(p) = rollout::plan_least_time(&mut env, &reference, gains) {
                            out.push(row(&p.planner, None, i, pair, &p));
                        }
                    }
                    env.inner_mut().set_shield(None);
                    if !args.no_search {
                        start_on(&mut env, i, pair, args.pair_seed, args.start_heading)?;
                        let p = rollout::plan_search(&mut env, &reference, 3);
                        out.push(row("search", None, i, pair, &p));
                    }
                    Ok(out)
                })
                .collect::<Result<Vec<_>>>()
        })?
        .into_iter()
        .flatten()
        .collect();
    rows.sort_by(|a, b| (a.planner.as_str(), a.seed, a.pair).cmp(&(b.planner.as_str(), b.seed, b.pair)));
    Ok(rows)
}

/// What USV-BENCH.md says of the bench besides its rows.
struct Setup<'a> {
    map: &'a crate::map::GridMap,
    params: &'a crate::env::usv::UsvParams,
    test: usize,
    validation: usize,
    models: &'a [Model],
    train_wall: f64,
    threads: usize,
    los: TunedLos,
}

/// USV-BENCH.md's text.
fn report(args: &UsvBenchRequest, setup: &Setup, rows: &[Row]) -> String {
    let Setup {
        map,
        params,
        models,
        train_wall,
        ..
    } = *setup;
    let base = &args.base;
    let (gains, best_ok, best_ratio) = (setup.los.gains, setup.los.reached, setup.los.mean_ratio);
    let mut md = String::new();
    md.push_str(&format!(
        "# usv-bench: {} on {} ({}x{} cells of {} m)\n\n",
        args.base.algo.map_or("custom", |a| a.label()),
        map.source,
        map.height(),
        map.width(),
        params.cell_m
    ));
    md.push_str(&format!(
        "Command: `ipd3qn {}`\n\n",
        crate::output::shell_line(&args.command)
    ));
    md.push_str(&format!(
        "{} test pairs and {} validation pairs (free, connected, at least a quarter of the diagonal apart; drawn from seeds {} and {}), {}. Vessel: K {} 1/s, T {} s, U {} m/s, rudder {:.0} deg at {:.0} deg/s; decisions of {:.1} s. Current: {}.\n\n",
        setup.test,
        setup.validation,
        args.pair_seed,
        args.pair_seed + 1,
        match args.start_heading {
            StartHeading::Path => "heading along the first leg of the any-angle path at the start",
            StartHeading::Goal => "heading straight at the goal at the start (--start-heading goal)",
        },
        params.vessel.k,
        params.vessel.t,
        params.vessel.speed,
        params.vessel.rudder_max.to_degrees(),
        params.vessel.rudder_rate.to_degrees(),
        params.decision_s,
        params.current.describe()
    ));
    if args.models.is_empty() {
        md.push_str(&format!(
            "Training: {} x {} episodes with random starts, headings and goals, {:.0} s wall on {} threads (per seed: {}).\n\n",
            crate::output::count(args.seeds, "seed", "seeds"),
            base.train.episodes,
            train_wall,
            setup.threads,
            models.iter().map(|m| format!("{:.0} s", m.train_seconds)).collect::<Vec<_>>().join(", ")
        ));
    } else {
        let names: Vec<String> = args.models.iter().map(|m| format!("`{}`", m.display())).collect();
        md.push_str(&format!(
            "No training: the learned planner is {} (seed k of the rows is the k-th model), trained elsewhere and never on this chart.\n\n",
            names.join(", ")
        ));
    }
    md.push_str(&format!(
        "LOS gains tuned on the validation pairs (grid of {}: kp, kd, lookahead, clearance): kp {}, kd {:.1} s, lookahead {:.0} m, acceptance {:.0} m, clearance {:.0} m; {} of {} validation pairs reached, mean length ratio {:.3}.\n\n",
        setup.los.grid,
        gains.kp,
        gains.kd,
        gains.lookahead_m,
        gains.acceptance_m,
        gains.clearance_m,
        best_ok,
        setup.validation,
        best_ratio
    ));
    md.push_str("| planner | runs | reached the goal | success rate | mean length ratio | median length ratio | mean time ratio | median time ratio | mean time (s) | ends | shield: interventions, infeasible decisions |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    let mut planners: Vec<String> = rows.iter().map(|r| r.planner.clone()).collect();
    planners.dedup();
    for planner in &planners {
        md.push_str(&planner_row(rows, planner));
    }
    md.push_str(&unwon_pairs(rows, &planners));
    md.push_str("\nLength ratio: the track sailed over the any-angle shortest path from the start to the goal's centre, over the runs that reached the goal (the goal circle lets it dip below 1). Time ratio: the time sailed over the least-time route's in the pair's own current, to where that route enters the goal circle (the kinematic limit: no turning dynamics; `least-time` is LOS with the same gains along it). Figures of a failure of each planner: `failures/`. Rows: `pairs.csv`.\n");
    md
}

/// One planner's row of USV-BENCH.md's table.
fn planner_row(rows: &[Row], planner: &str) -> String {
    let these: Vec<&Row> = rows.iter().filter(|r| r.planner == planner).collect();
    let ok: Vec<&&Row> = these.iter().filter(|r| r.reached_goal).collect();
    let mut ratios: Vec<f64> = ok.iter().filter_map(|r| r.length_ratio).collect();
    let mean_ratio = if ratios.is_empty() {
        "n/a".to_string()
    } else {
        format!("{:.3}", ratios.iter().sum::<f64>() / ratios.len() as f64)
    };
    let med = median(&mut ratios).map_or("n/a".into(), |m| format!("{m:.3}"));
    let mut times: Vec<f64> = ok.iter().filter_map(|r| r.time_ratio).collect();
    let mean_time_ratio = if times.is_empty() {
        "n/a".to_string()
    } else {
        format!("{:.3}", times.iter().sum::<f64>() / times.len() as f64)
    };
    let med_time = median(&mut times).map_or("n/a".into(), |m| format!("{m:.3}"));
    let mean_time = if ok.is_empty() {
        "n/a".to_string()
    } else {
        format!("{:.0}", ok.iter().map(|r| r.time_s).sum::<f64>() / ok.len() as f64)
    };
    let mut ends: Vec<(String, usize)> = Vec::new();
    for r in &these {
        match ends.iter_mut().find(|e| e.0 == r.end_reason) {
            Some(e) => e.1 += 1,
            None => ends.push((r.end_reason.clone(), 1)),
        }
    }
    let ends: Vec<String> = ends.iter().map(|(e, n)| format!("{e} {n}")).collect();
    let shield = super::shield_cell(
        these
            .iter()
            .map(|r| (r.decisions, r.shield_interventions, r.shield_infeasible)),
        " decisions",
    );
    format!(
        "| {planner} | {} | {} | {:.1}% | {mean_ratio} | {med} | {mean_time_ratio} | {med_time} | {mean_time} | {} | {shield} |\n",
        these.len(),
        ok.len(),
        100.0 * ok.len() as f64 / these.len().max(1) as f64,
        ends.join(", ")
    )
}

/// USV-BENCH.md's line on the pairs no planner won (none: empty), with each planner's
/// success on the others.
fn unwon_pairs(rows: &[Row], planners: &[String]) -> String {
    let mut pairs: Vec<usize> = rows.iter().map(|r| r.pair).collect();
    pairs.sort_unstable();
    pairs.dedup();
    let lost: Vec<usize> = pairs
        .iter()
        .copied()
        .filter(|&p| !rows.iter().any(|r| r.pair == p && r.reached_goal))
        .collect();
    if lost.is_empty() {
        return String::new();
    }
    let rest = pairs.len() - lost.len();
    let on_rest: Vec<String> = planners
        .iter()
        .map(|planner| {
            let these: Vec<&Row> = rows
                .iter()
                .filter(|r| &r.planner == planner && !lost.contains(&r.pair))
                .collect();
            let ok = these.iter().filter(|r| r.reached_goal).count();
            format!("{planner} {:.1}%", 100.0 * ok as f64 / these.len().max(1) as f64)
        })
        .collect();
    format!(
        "\nNo planner reached the goal on {} of the {} pairs (pairs {}); on the other {rest}: {}.\n",
        lost.len(),
        pairs.len(),
        lost.iter().map(usize::to_string).collect::<Vec<_>>().join(", "),
        on_rest.join(", ")
    )
}

/// Trains one seed through the one run loop (resuming a checkpoint, under the run
/// directory's lock; a finished run on disk with the same plan is loaded, not retrained),
/// and returns its model and training wall time.
fn train_one(spec: &RunSpec, ctl: Control) -> Result<Model> {
    let seconds = match super::run_one(spec, ctl.cancel)? {
        RunStatus::Finished(s) | RunStatus::AlreadyDone(s) => s.wall_seconds,
        RunStatus::Interrupted => return Err(Error::Interrupted),
        RunStatus::Failed(e) => {
            crate::bail!(
                "{}: training failed: {e}\n  help: the bench needs a model per seed; change the config (e.g. a lower agent.lr), or remove the run's failure.json to try again",
                spec.dir.display()
            )
        }
    };
    // The validation's pick when the run validated (`train.validation_seed`), else the last.
    let best = spec.dir.join(crate::output::BEST_MODEL);
    let model = if best.is_file() {
        best
    } else {
        spec.dir.join("model.safetensors")
    };
    let bytes = std::fs::read(&model).with_context(|| format!("{}: cannot read the model", model.display()))?;
    let (net, params, _) = nn::load_safetensors(&bytes, &model)?;
    Ok(Model {
        members: vec![(net, params)],
        train_seconds: seconds,
    })
}

/// `failures/<planner>.png`: the first test pair each planner failed on.
fn write_failure_figures(
    args: &UsvBenchRequest,
    probe: &TimeLimit<Usv>,
    rows: &[Row],
    models: &[Model],
    gains: LosGains,
) -> Result<()> {
    let dir = args.out.join("failures");
    let mut done: Vec<String> = Vec::new();
    for r in rows.iter().filter(|r| !r.reached_goal) {
        let key = match r.seed {
            Some(s) => format!("{}-seed-{s}", r.planner),
            None => r.planner.clone(),
        };
        if done.contains(&key) || (r.planner.starts_with("learned") && r.seed != Some(0)) {
            continue;
        }
        let mut env = probe.clone();
        let pair = ((r.start_row, r.start_col), (r.goal_row, r.goal_col));
        start_on(&mut env, r.pair, pair, args.pair_seed, args.start_heading)?;
        let reference = Reference::of(env.inner(), true);
        let (base, shielded) = match (
            r.planner.strip_suffix("+oracle-shield"),
            r.planner.strip_suffix("+shield"),
        ) {
            (Some(b), _) => (b, Some(true)),
            (None, Some(b)) => (b, Some(false)),
            (None, None) => (r.planner.as_str(), None),
        };
        let shield = probe
            .inner()
            .params()
            .shield
            .zip(shielded)
            .map(|(s, oracle)| s.with_oracle(oracle));
        env.inner_mut().set_shield(shield);
        let path = match base {
            "learned" => {
                let model = &models[r.seed.unwrap_or(0) as usize];
                rollout::plan_learned(&mut env, &reference, &model.members)
            }
            "los" => match rollout::plan_los(&mut env, &reference, gains) {
                Some(p) => p,
                None => continue,
            },
            "least-time" => match rollout::plan_least_time(&mut env, &reference, gains) {
                Some(p) => p,
                None => continue,
            },
            _ => rollout::plan_search(&mut env, &reference, 3),
        };
        std::fs::create_dir_all(&dir).with_context(|| format!("{}: cannot create", dir.display()))?;
        let u = env.inner();
        let coast = crate::report::figures::coast_of(u.map());
        crate::report::figures::TrackFigure {
            title: format!(
                "{key}: test pair {} {:?} -> {:?}\n{} after {:.0} m",
                r.pair, pair.0, pair.1, path.end_reason, path.track.length_m
            ),
            map: u.map(),
            cell_m: u.params().cell_m,
            goal_radius_m: u.params().goal_radius_m,
            path: &path,
            current: u.current_field(),
            coast: coast.as_ref(),
        }
        .write(&dir.join(&key))?;
        done.push(key);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(planner: &str, pair: usize, reached: bool) -> Row {
        Row {
            planner: planner.into(),
            seed: None,
            pair,
            start_row: 0,
            start_col: 0,
            goal_row: 1,
            goal_col: 1,
            reached_goal: reached,
            end_reason: if reached { "goal" } else { "collision" }.into(),
            length_m: 1.0,
            shortest_length_m: 1.0,
            length_ratio: None,
            time_ratio: None,
            time_s: 1.0,
            least_time_s: None,
            decisions: 1,
            shield_interventions: None,
            shield_infeasible: None,
        }
    }

    /// Pair 1 is lost by both planners: it is named, and the success rates are over pairs 0
    /// and 2 (los won both, learned one). Without a lost pair there is no line.
    #[test]
    fn the_pairs_no_planner_won_are_named_and_left_out_of_the_rates() {
        let planners = vec!["learned".to_string(), "los".to_string()];
        let rows = [
            row("learned", 0, true),
            row("learned", 1, false),
            row("learned", 2, false),
            row("los", 0, true),
            row("los", 1, false),
            row("los", 2, true),
        ];
        assert_eq!(
            unwon_pairs(&rows, &planners),
            "\nNo planner reached the goal on 1 of the 3 pairs (pairs 1); on the other 2: learned 50.0%, los 100.0%.\n"
        );
        assert_eq!(unwon_pairs(&[rows[3].clone(), rows[5].clone()], &planners[1..]), "");
    }
}
