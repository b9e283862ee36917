//! `ipd3qn path-bench`: path quality over charts, algorithms and seeds: success rate, mean
//! optimality, and episodes to the first optimal greedy path.

use std::path::{Path, PathBuf};

use super::RunSpec;
use super::control::Control;
use super::shard::{RunList, Shard};
use crate::agent::Algo;
use crate::config::{ConfigSource, Overrides, Plan, default_config};
use crate::env::{Cell, Connectivity, EnvName, GridMap, shortest_path};
use crate::error::{Context, Error, Result};
use crate::nn;
use crate::output::atomic_write;
use crate::planners::maze::greedy_path;
use crate::run::{RunEnd, RunFiles, run_to_end};
use crate::train::Trainer;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// `path-bench`: every algorithm, seed and start/goal pair on every chart, trained and
/// measured by its final greedy path.
#[derive(Debug, Clone)]
pub struct PathBenchRequest {
    /// Chart files, or directories of them (`.txt` and `.map`), comma-separated.
    pub maps: Vec<PathBuf>,
    /// Also generate this many random charts (seeded, reachable, start top-left, goal
    /// bottom-right).
    pub random_maps: usize,
    pub random_size: usize,
    pub reef_fraction: f64,
    /// With a Moving AI `.map`: the scenario file giving start and goal.
    pub scen: Option<PathBuf>,
    pub scen_index: usize,
    pub algos: Vec<Algo>,
    pub seeds: u64,
    pub episodes: usize,
    /// Default `local` (see docs/book/guide/path-planning.md).
    pub encoding: Option<crate::env::Encoding>,
    pub connectivity: Option<Connectivity>,
    /// Check the greedy path every this many episodes for "episodes to the first optimal path".
    pub check_every: usize,
    pub sets: Vec<String>,
    pub jobs: Option<usize>,
    /// Plan between this many start/goal pairs per chart instead of its S and G (needed for
    /// charts without them, such as `maps/coast/`): free cells, reachable, at least a quarter
    /// of the chart's diagonal apart, drawn from --pair-seed. Each pair is its own training.
    pub pairs: usize,
    /// The seed the pairs are drawn from.
    pub pair_seed: u64,
    pub out: PathBuf,
    /// Run only shard I of N of the trainings (see `compare --shard`); `ipd3qn merge OUT`
    /// then writes the tables.
    pub shard: Option<Shard>,
}

/// What the tables say of the bench as a whole (`path_bench.json`, for `merge`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct BenchInfo {
    encoding: String,
    episodes: usize,
    seeds: u64,
    pairs: usize,
    pair_seed: u64,
}

/// A run's result, `runs/<chart>/[pair-k/]<algo>/seed-s/row.json`.
const ROW_FILE: &str = "row.json";

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunRow {
    pub map: String,
    /// Which of the drawn pairs (with --pairs), and its cells as `row col`.
    pub pair: Option<usize>,
    pub start: String,
    pub goal: String,
    pub algo: String,
    pub seed: u64,
    pub reached_goal: bool,
    pub optimal: bool,
    pub optimality: f64,
    pub length: f64,
    pub shortest_length: f64,
    pub first_optimal_episode: Option<usize>,
    pub end_reason: String,
}

/// A random chart: reefs with probability `fraction`, start top-left, goal bottom-right,
/// redrawn until the goal is reachable.
fn random_chart(size: usize, fraction: f64, seed: u64) -> String {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    loop {
        let mut rows: Vec<Vec<char>> = (0..size)
            .map(|_| {
                (0..size)
                    .map(|_| if rng.random::<f64>() < fraction { '#' } else { '.' })
                    .collect()
            })
            .collect();
        rows[0][0] = 'S';
        rows[size - 1][size - 1] = 'G';
        let text: String = rows.iter().map(|r| r.iter().collect::<String>() + "\n").collect();
        let map = GridMap::parse(&text, "random").expect("a generated chart parses");
        if shortest_path(&map, (0, 0), (size - 1, size - 1), Connectivity::Four).is_some() {
            return text;
        }
    }
}

/// The chart files of `list`: each file, and each directory's `.txt` and `.map` files in
/// name order.
pub fn chart_files(list: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in list {
        let (p, item) = (p.clone(), p.display());
        if p.is_dir() {
            let mut files: Vec<PathBuf> = std::fs::read_dir(&p)?
                .flatten()
                .map(|e| e.path())
                .filter(|f| matches!(f.extension().and_then(|e| e.to_str()), Some("txt" | "map")))
                .collect();
            files.sort();
            out.extend(files);
        } else if p.is_file() {
            out.push(p);
        } else {
            crate::bail!("--maps: {item}: no such file or directory\n  help: give chart files or directories of them");
        }
    }
    Ok(out)
}

/// What the bench found: a row per run (`path_bench_runs.csv`) and `path_bench.md`'s text.
#[derive(Debug, Clone)]
pub struct PathBenchResult {
    pub rows: Vec<RunRow>,
    pub markdown: String,
}

/// Trains (or resumes) every run, each through the one run loop, and writes the tables;
/// `None` for a shard.
pub fn path_bench(args: &PathBenchRequest, ctl: Control) -> Result<Option<PathBenchResult>> {
    let maps = charts(args)?;
    let jobs_list = bench_runs(args, &maps, ctl)?;
    let info = BenchInfo {
        encoding: format!("{:?}", args.encoding.unwrap_or(crate::env::Encoding::Local)).to_lowercase(),
        episodes: args.episodes,
        seeds: args.seeds,
        pairs: args.pairs,
        pair_seed: args.pair_seed,
    };
    let specs: Vec<RunSpec> = jobs_list
        .iter()
        .map(|(map, pair, algo, seed, plan)| {
            let run = run_name(map, pair, algo, *seed);
            RunSpec {
                group: run.rsplit_once('/').map_or(run.clone(), |(g, _)| g.to_string()),
                seed: *seed,
                plan: plan.clone(),
                dir: args.out.join("runs").join(&run),
            }
        })
        .collect();
    let list = RunList::of("path-bench", &specs, &args.out).done_when(ROW_FILE);
    // A run directory of another plan is not reused; then the list and the table's header.
    crate::experiments::check_existing_plans(&specs)?;
    list.save(&args.out)?;
    atomic_write(&args.out.join("path_bench.json"), &serde_json::to_vec_pretty(&info)?)?;
    let shard = args.shard.unwrap_or(Shard::WHOLE);
    let mine: Vec<usize> = (0..jobs_list.len()).filter(|&i| shard.contains(i)).collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()?;
    let check_every = args.check_every.max(1);
    pool.install(|| {
        mine.par_iter()
            .map(|&i| -> Result<()> {
                let dir = &specs[i].dir;
                if dir.join(ROW_FILE).is_file() {
                    return Ok(());
                }
                let row = train_and_measure(&jobs_list[i], dir, check_every, ctl)?;
                atomic_write(&dir.join(ROW_FILE), &serde_json::to_vec_pretty(&row)?)?;
                Ok(())
            })
            .collect::<Result<Vec<_>>>()
    })?;
    if !shard.is_whole() {
        ctl.progress.note(&format!(
            "shard {shard}: {} of {} runs done in {}; when every shard is done: ipd3qn merge {}",
            mine.len(),
            specs.len(),
            args.out.display(),
            args.out.display()
        ));
        return Ok(None);
    }
    write_tables(&args.out, &list).map(Some)
}

/// One run of the bench: its chart, pair (none: the chart's own S and G), algorithm, seed
/// and plan.
type BenchRun = (PathBuf, Option<usize>, Algo, u64, Plan);

/// The run's name, `<chart>/[pair-k/]<algo>/seed-s`, and its directory under `runs/`.
fn run_name(map: &Path, pair: &Option<usize>, algo: &Algo, seed: u64) -> String {
    let stem = map
        .file_stem()
        .map_or("map".into(), |s| s.to_string_lossy().into_owned());
    match pair {
        Some(k) => format!("{stem}/pair-{k}/{algo}/seed-{seed}"),
        None => format!("{stem}/{algo}/seed-{seed}"),
    }
}

/// The chart files, and the random charts written into `OUT/maps/`.
fn charts(args: &PathBenchRequest) -> Result<Vec<PathBuf>> {
    let mut maps = chart_files(&args.maps)?;
    if args.random_maps > 0 {
        let dir = args.out.join("maps");
        std::fs::create_dir_all(&dir).with_context(|| format!("{}: cannot create", dir.display()))?;
        for k in 0..args.random_maps {
            let path = dir.join(format!("random-{}x{}-{k}.txt", args.random_size, args.random_size));
            atomic_write(
                &path,
                random_chart(args.random_size, args.reef_fraction, k as u64).as_bytes(),
            )?;
            maps.push(path);
        }
    }
    if maps.is_empty() {
        crate::bail!("no charts: give --maps FILES_OR_DIRS or --random-maps N");
    }
    Ok(maps)
}

/// Every chart x pair x algorithm x seed, each with its plan (checked: the chart builds).
fn bench_runs(args: &PathBenchRequest, maps: &[PathBuf], ctl: Control) -> Result<Vec<BenchRun>> {
    let algos = args.algos.clone();
    let (text, name) = default_config(EnvName::Maze);
    let source = ConfigSource {
        text: text.into(),
        name: name.into(),
    };
    let mut jobs_list = Vec::new();
    for map in maps {
        // The chart's own S and G, or the drawn pairs.
        let pairs: Vec<Option<(usize, Cell, Cell)>> = if args.pairs == 0 {
            vec![None]
        } else {
            let chart = GridMap::load(map)?;
            let diagonal = ((chart.height().pow(2) + chart.width().pow(2)) as f64).sqrt();
            let drawn = crate::planners::rollout::draw_pairs(&chart, args.pairs, 0.25 * diagonal, args.pair_seed);
            if drawn.len() < args.pairs {
                crate::bail!(
                    "{}: only {} start/goal pairs a quarter of the diagonal apart could be drawn, not {}\n  help: ask for fewer --pairs",
                    map.display(),
                    drawn.len(),
                    args.pairs
                );
            }
            drawn
                .into_iter()
                .enumerate()
                .map(|(k, (s, g))| Some((k, s, g)))
                .collect()
        };
        for pair in pairs {
            for &algo in &algos {
                for seed in 0..args.seeds {
                    let mut flags = vec![
                        ("env.map".to_string(), toml::Value::String(map.display().to_string())),
                        (
                            "env.encoding".to_string(),
                            toml::Value::String(
                                format!("{:?}", args.encoding.unwrap_or(crate::env::Encoding::Local)).to_lowercase(),
                            ),
                        ),
                        ("train.episodes".to_string(), toml::Value::Integer(args.episodes as i64)),
                        ("train.seed".to_string(), toml::Value::Integer(seed as i64)),
                        (
                            "convergence.window".to_string(),
                            toml::Value::Integer(args.episodes.min(50) as i64),
                        ),
                    ];
                    if let Some(c) = args.connectivity {
                        flags.push(("env.connectivity".into(), toml::Value::Integer(i64::from(u8::from(c)))));
                    }
                    if let Some((_, s, g)) = pair {
                        let cell = |c: (usize, usize)| {
                            toml::Value::Array(vec![toml::Value::Integer(c.0 as i64), toml::Value::Integer(c.1 as i64)])
                        };
                        flags.push(("env.start".into(), cell(s)));
                        flags.push(("env.goal".into(), cell(g)));
                    }
                    if let Some(scen) = &args.scen
                        && map.extension().and_then(|e| e.to_str()) == Some("map")
                    {
                        flags.push(("env.scen".into(), toml::Value::String(scen.display().to_string())));
                        flags.push(("env.scen_index".into(), toml::Value::Integer(args.scen_index as i64)));
                    }
                    let plan = Plan::resolve(
                        &source,
                        &Overrides {
                            flags,
                            algo: Some(algo),
                            sets: args.sets.clone(),
                            ..Default::default()
                        },
                    )?;
                    super::compare::warn_chart(&plan.env, ctl);
                    plan.env.make_maze().map_err(|e| {
                        if args.pairs == 0 {
                            crate::error_msg!("{e}\n  help: a chart without S and G needs --pairs N")
                        } else {
                            e
                        }
                    })?;
                    jobs_list.push((map.clone(), pair.map(|p| p.0), algo, seed, plan));
                }
            }
        }
    }
    Ok(jobs_list)
}

/// Trains one run through the one run loop, probing its greedy path every `check_every`
/// episodes for the first optimal one, and measures its final greedy path.
fn train_and_measure(job: &BenchRun, dir: &Path, check_every: usize, ctl: Control) -> Result<RunRow> {
    let (map, pair, algo, seed, plan) = job;
    crate::output::write_plan(dir, plan)?;
    let stem = map
        .file_stem()
        .map_or("map".into(), |s| s.to_string_lossy().into_owned());
    let run = run_name(map, pair, algo, *seed);
    let mut trainer = Trainer::new(plan, run.clone())?;
    let mut probe = plan.env.make_maze()?;
    let cell = |c: (usize, usize)| format!("{} {}", c.0, c.1);
    let (start, goal) = (cell(probe.inner().start()), cell(probe.inner().goal()));
    let mut first_optimal = None;
    let mut ws = trainer.agent().network().workspace(1);
    let files = RunFiles {
        dir: Some(dir),
        results: false,
        checkpoint_every: None,
    };
    // The greedy path every `check_every` episodes, until the first optimal one.
    let mut probe_every = |t: &Trainer, record: &crate::train::EpisodeRecord| {
        let e = record.episode;
        if first_optimal.is_none() && e.is_multiple_of(check_every) {
            let agent = t.agent();
            let (net, params) = (agent.network(), agent.online_params());
            let p = greedy_path(&mut probe, &mut |obs| nn::argmax(net.q_values(params, obs, 1, &mut ws)));
            if p.track.optimality == 1.0 {
                first_optimal = Some(e);
            }
        }
        Ok(())
    };
    match run_to_end(&mut trainer, files, &mut || ctl.cancelled(), &mut probe_every)? {
        RunEnd::Finished(_) => {}
        RunEnd::Stopped => return Err(Error::Interrupted),
        RunEnd::Diverged(e) => return Err(e),
    }
    let agent = trainer.agent();
    let (net, params) = (agent.network(), agent.online_params());
    let p = greedy_path(&mut probe, &mut |obs| nn::argmax(net.q_values(params, obs, 1, &mut ws)));
    let row = RunRow {
        map: stem,
        pair: *pair,
        start,
        goal,
        algo: algo.to_string(),
        seed: *seed,
        reached_goal: p.reached_goal,
        optimal: p.track.optimality == 1.0,
        optimality: p.track.optimality,
        length: p.track.length,
        shortest_length: p.track.shortest_length,
        first_optimal_episode: first_optimal,
        end_reason: p.end_reason.name().to_string(),
    };
    ctl.progress.line(&format!(
        "{run}: reached {} optimality {:.3}, first optimal path {}",
        row.reached_goal,
        row.optimality,
        row.first_optimal_episode
            .map_or("never".to_string(), |e| format!("at episode {e}"))
    ));
    atomic_write(&dir.join(ROW_FILE), &serde_json::to_vec_pretty(&row)?)?;
    Ok(row)
}

/// `path_bench_runs.csv`, `path_bench.csv` and `path_bench.md` from every run's `row.json`
/// (the unsharded bench's last step, and `merge`'s).
pub fn write_tables(out: &Path, list: &RunList) -> Result<PathBenchResult> {
    let info_path = out.join("path_bench.json");
    let info: BenchInfo = serde_json::from_str(
        &std::fs::read_to_string(&info_path).with_context(|| format!("{}: cannot read", info_path.display()))?,
    )?;
    let rows: Vec<RunRow> = list
        .runs
        .iter()
        .map(|r| -> Result<RunRow> {
            let path = out.join(&r.dir).join(ROW_FILE);
            Ok(serde_json::from_str(
                &std::fs::read_to_string(&path).with_context(|| format!("{}: cannot read", path.display()))?,
            )?)
        })
        .collect::<Result<_>>()?;
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in &rows {
        w.serialize(r)?;
    }
    atomic_write(&out.join("path_bench_runs.csv"), &w.into_inner()?)?;
    let mut summary = csv::Writer::from_writer(Vec::new());
    summary.write_record([
        "map",
        "algo",
        "encoding",
        "runs",
        "success_rate",
        "optimal_rate",
        "mean_optimality",
        "median_first_optimal_episode",
    ])?;
    let encoding = info.encoding.clone();
    let pairs = if info.pairs > 0 {
        format!(
            " on each of {} start/goal pairs (drawn from seed {}; cells in path_bench_runs.csv)",
            info.pairs, info.pair_seed
        )
    } else {
        String::new()
    };
    let mut md = format!(
        "Encoding `{encoding}`, {} episodes, {} seeds per chart and algorithm{pairs}. Success and optimality are the final greedy path's, against the exact shortest path.\n\n| chart | algorithm | success rate | optimal rate | mean optimality | median episodes to the first optimal path |\n|---|---|---|---|---|---|\n",
        info.episodes, info.seeds
    );
    let mut keys: Vec<(String, String)> = rows.iter().map(|r| (r.map.clone(), r.algo.clone())).collect();
    // First-seen order, each (chart, algorithm) once: a chart's pairs interleave its algorithms.
    let mut seen = std::collections::HashSet::new();
    keys.retain(|k| seen.insert(k.clone()));
    for (map, algo) in keys {
        let group: Vec<&RunRow> = rows.iter().filter(|r| r.map == map && r.algo == algo).collect();
        let n = group.len() as f64;
        let success = group.iter().filter(|r| r.reached_goal).count() as f64 / n;
        let optimal = group.iter().filter(|r| r.optimal).count() as f64 / n;
        let mean_opt = group.iter().map(|r| r.optimality).sum::<f64>() / n;
        let firsts: Vec<f64> = group
            .iter()
            .filter_map(|r| r.first_optimal_episode.map(|e| e as f64))
            .collect();
        let median = if firsts.is_empty() {
            None
        } else {
            Some(crate::metrics::median(&firsts))
        };
        summary.write_record([
            map.clone(),
            algo.clone(),
            encoding.clone(),
            group.len().to_string(),
            success.to_string(),
            optimal.to_string(),
            mean_opt.to_string(),
            median.map(|m| m.to_string()).unwrap_or_default(),
        ])?;
        md.push_str(&format!(
            "| {map} | {algo} | {}/{} | {}/{} | {mean_opt:.3} | {} |\n",
            group.iter().filter(|r| r.reached_goal).count(),
            group.len(),
            group.iter().filter(|r| r.optimal).count(),
            group.len(),
            median.map_or("never".into(), |m| format!(
                "{m:.0} ({} of {} runs)",
                firsts.len(),
                group.len()
            ))
        ));
    }
    atomic_write(&out.join("path_bench.csv"), &summary.into_inner()?)?;
    atomic_write(&out.join("path_bench.md"), md.as_bytes())?;
    Ok(PathBenchResult { rows, markdown: md })
}
