//! `ipd3qn path-bench`: path quality over charts, algorithms and seeds: success rate, mean
//! optimality, and episodes to the first optimal greedy path.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use ipd3qn::config::{ConfigSource, Overrides, Plan, default_config};
use ipd3qn::env::{Cell, Connectivity, EnvName, GridMap, shortest_path};
use ipd3qn::experiment::RunSpec;
use ipd3qn::experiment::shard::{RunList, Shard};
use ipd3qn::nn;
use ipd3qn::output::atomic_write;
use ipd3qn::path_planning::greedy_path;
use ipd3qn::train::Trainer;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::compare::parse_algos;
use super::experiment::default_jobs;
use crate::args::{parse_connectivity, parse_encoding};

#[derive(Debug, Args)]
pub struct PathBenchArgs {
    /// Chart files, or directories of them (`.txt` and `.map`), comma-separated.
    #[arg(long, default_value = "")]
    pub maps: String,
    /// Also generate this many random charts (seeded, reachable, start top-left, goal
    /// bottom-right).
    #[arg(long, default_value_t = 0)]
    pub random_maps: usize,
    #[arg(long, default_value_t = 8)]
    pub random_size: usize,
    #[arg(long, default_value_t = 0.28)]
    pub reef_fraction: f64,
    /// With a Moving AI `.map`: the scenario file giving start and goal.
    #[arg(long)]
    pub scen: Option<PathBuf>,
    #[arg(long, default_value_t = 0)]
    pub scen_index: usize,
    #[arg(long, default_value = "ipd3qn")]
    pub algos: String,
    #[arg(long, default_value_t = 10)]
    pub seeds: u64,
    #[arg(long, default_value_t = 1000)]
    pub episodes: usize,
    /// Default `local` (see README).
    #[arg(long, value_parser = parse_encoding)]
    pub encoding: Option<ipd3qn::env::Encoding>,
    #[arg(long, value_parser = parse_connectivity)]
    pub connectivity: Option<Connectivity>,
    /// Check the greedy path every this many episodes for "episodes to the first optimal path".
    #[arg(long, default_value_t = 10)]
    pub check_every: usize,
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Plan between this many start/goal pairs per chart instead of its S and G (needed for
    /// charts without them, such as `maps/coast/`): free cells, reachable, at least a quarter
    /// of the chart's diagonal apart, drawn from --pair-seed. Each pair is its own training.
    #[arg(long, default_value_t = 0)]
    pub pairs: usize,
    /// The seed the pairs are drawn from.
    #[arg(long, default_value_t = 0)]
    pub pair_seed: u64,
    #[arg(long)]
    pub out: PathBuf,
    /// Run only shard I of N of the trainings (see `compare --shard`); `ipd3qn merge OUT`
    /// then writes the tables.
    #[arg(long, value_name = "I/N", value_parser = |s: &str| s.parse::<Shard>())]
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
struct RunRow {
    map: String,
    /// Which of the drawn pairs (with --pairs), and its cells as `row col`.
    pair: Option<usize>,
    start: String,
    goal: String,
    algo: String,
    seed: u64,
    reached_goal: bool,
    optimal: bool,
    optimality: f64,
    length: f64,
    shortest_length: f64,
    first_optimal_episode: Option<usize>,
    end_reason: String,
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

pub fn chart_files(list: &str) -> anyhow::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for item in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let p = PathBuf::from(item);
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
            anyhow::bail!("--maps: {item}: no such file or directory\n  help: give chart files or directories of them");
        }
    }
    Ok(out)
}

pub fn run(args: PathBenchArgs) -> anyhow::Result<ExitCode> {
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
        anyhow::bail!("no charts: give --maps FILES_OR_DIRS or --random-maps N");
    }
    let algos = parse_algos(&args.algos)?;
    let (text, name) = default_config(EnvName::Maze);
    let source = ConfigSource {
        text: text.into(),
        name: name.into(),
    };
    let mut jobs_list = Vec::new();
    for map in &maps {
        // The chart's own S and G, or the drawn pairs.
        let pairs: Vec<Option<(usize, Cell, Cell)>> = if args.pairs == 0 {
            vec![None]
        } else {
            let chart = GridMap::load(map)?;
            let diagonal = ((chart.height().pow(2) + chart.width().pow(2)) as f64).sqrt();
            let drawn = ipd3qn::planning::rollout::draw_pairs(&chart, args.pairs, 0.25 * diagonal, args.pair_seed);
            if drawn.len() < args.pairs {
                anyhow::bail!(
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
                                format!("{:?}", args.encoding.unwrap_or(ipd3qn::env::Encoding::Local)).to_lowercase(),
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
                        },
                    )?;
                    super::warn_chart(&plan.env);
                    plan.env.make_maze().map_err(|e| {
                        if args.pairs == 0 {
                            anyhow::anyhow!("{e}\n  help: a chart without S and G needs --pairs N")
                        } else {
                            e.into()
                        }
                    })?;
                    jobs_list.push((map.clone(), pair.map(|p| p.0), algo, seed, plan));
                }
            }
        }
    }
    let info = BenchInfo {
        encoding: format!("{:?}", args.encoding.unwrap_or(ipd3qn::env::Encoding::Local)).to_lowercase(),
        episodes: args.episodes,
        seeds: args.seeds,
        pairs: args.pairs,
        pair_seed: args.pair_seed,
    };
    let run_name = |map: &Path, pair: &Option<usize>, algo: &ipd3qn::agent::Algo, seed: u64| {
        let stem = map
            .file_stem()
            .map_or("map".into(), |s| s.to_string_lossy().into_owned());
        match pair {
            Some(k) => format!("{stem}/pair-{k}/{algo}/seed-{seed}"),
            None => format!("{stem}/{algo}/seed-{seed}"),
        }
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
    ipd3qn::experiment::check_existing_plans(&specs)?;
    list.save(&args.out)?;
    atomic_write(&args.out.join("path_bench.json"), &serde_json::to_vec_pretty(&info)?)?;
    let shard = args.shard.unwrap_or(Shard::WHOLE);
    let mine: Vec<usize> = (0..jobs_list.len()).filter(|&i| shard.contains(i)).collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or_else(default_jobs))
        .build()?;
    let check_every = args.check_every.max(1);
    pool.install(|| {
        mine.par_iter()
            .map(|&i| -> anyhow::Result<()> {
                let (map, pair, algo, seed, plan) = &jobs_list[i];
                let dir = &specs[i].dir;
                if dir.join(ROW_FILE).is_file() {
                    return Ok(());
                }
                ipd3qn::output::write_plan(dir, plan)?;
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
                while !trainer.is_done() {
                    trainer.run_episode()?;
                    let e = trainer.episodes.len();
                    if first_optimal.is_none() && e % check_every == 0 {
                        let agent = trainer.agent();
                        let (net, params) = (agent.network(), agent.online_params());
                        let p = greedy_path(&mut probe, &mut |obs| nn::argmax(net.forward(params, obs, 1, &mut ws)));
                        if p.optimality == 1.0 {
                            first_optimal = Some(e);
                        }
                    }
                }
                let agent = trainer.agent();
                let (net, params) = (agent.network(), agent.online_params());
                let p = greedy_path(&mut probe, &mut |obs| nn::argmax(net.forward(params, obs, 1, &mut ws)));
                let row = RunRow {
                    map: stem,
                    pair: *pair,
                    start,
                    goal,
                    algo: algo.to_string(),
                    seed: *seed,
                    reached_goal: p.reached_goal,
                    optimal: p.optimality == 1.0,
                    optimality: p.optimality,
                    length: p.length,
                    shortest_length: p.shortest_length,
                    first_optimal_episode: first_optimal,
                    end_reason: format!("{:?}", p.end_reason).to_lowercase(),
                };
                eprintln!(
                    "{run}: reached {} optimality {:.3} first optimal {:?}",
                    row.reached_goal, row.optimality, row.first_optimal_episode
                );
                atomic_write(&dir.join(ROW_FILE), &serde_json::to_vec_pretty(&row)?)?;
                Ok(())
            })
            .collect::<anyhow::Result<Vec<_>>>()
    })?;
    if !shard.is_whole() {
        println!(
            "shard {shard}: {} of {} runs done in {}; when every shard is done: ipd3qn merge {}",
            mine.len(),
            specs.len(),
            args.out.display(),
            args.out.display()
        );
        return Ok(ExitCode::SUCCESS);
    }
    write_tables(&args.out, &list)?;
    Ok(ExitCode::SUCCESS)
}

/// `path_bench_runs.csv`, `path_bench.csv` and `path_bench.md` from every run's `row.json`
/// (the unsharded bench's last step, and `merge`'s).
pub fn write_tables(out: &Path, list: &RunList) -> anyhow::Result<()> {
    let info_path = out.join("path_bench.json");
    let info: BenchInfo = serde_json::from_str(
        &std::fs::read_to_string(&info_path).with_context(|| format!("{}: cannot read", info_path.display()))?,
    )?;
    let rows: Vec<RunRow> = list
        .runs
        .iter()
        .map(|r| -> anyhow::Result<RunRow> {
            let path = out.join(&r.dir).join(ROW_FILE);
            Ok(serde_json::from_str(
                &std::fs::read_to_string(&path).with_context(|| format!("{}: cannot read", path.display()))?,
            )?)
        })
        .collect::<anyhow::Result<_>>()?;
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
            Some(ipd3qn::metrics::median(&firsts))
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
    print!("{md}");
    Ok(())
}
