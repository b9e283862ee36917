//! `ipd3qn bench`: end-to-end training throughput on one thread, per preset.
//!
//! With `--repeat R` the presets run in R interleaved rounds (every preset once per round)
//! and each figure is the median over the rounds. Interleaving matters on a shared machine:
//! a slow minute then slows every preset of its round alike, so the prioritized-replay
//! overhead, taken as a ratio within each round, stays honest even when absolute speeds drift.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::Args;
use ipd3qn::agent::{Agent, Algo};
use ipd3qn::config::{Overrides, Plan};
use ipd3qn::env::EnvName;
use ipd3qn::train::Trainer;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use ipd3qn::experiments::compare::parse_algos;

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// The env and, for the maze, its chart and encoding (cartpole when neither --env nor
    /// --config is given).
    #[command(flatten)]
    pub env: crate::flags::EnvArgs,
    /// A TOML config (see configs/), as `train` takes: any env, encoding and `agent.hidden`.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override a config key: --set agent.hidden=[128,128] (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    #[arg(long, default_value = "all")]
    pub algos: String,
    /// Time the network update alone (sample, TD targets, backward, optimizer, target
    /// update, priorities) on a replay buffer of random transitions: microseconds per
    /// update for each preset's switches.
    #[arg(long, requires = "shape")]
    pub update_only: bool,
    /// With --update-only: the net as INPUT,HIDDEN...,ACTIONS, e.g. 64,128,128,4.
    #[arg(long, value_parser = parse_shape, requires = "update_only")]
    pub shape: Option<Shape>,
    /// With --update-only: the batch size.
    #[arg(long, default_value_t = 32, value_parser = clap::value_parser!(u64).range(1..))]
    pub batch: u64,
    /// With --update-only: updates per preset and round.
    #[arg(long, default_value_t = 2000, value_parser = clap::value_parser!(u64).range(1..))]
    pub updates: u64,
    /// Environment steps per preset and round.
    #[arg(long, default_value_t = 200_000, value_parser = clap::value_parser!(u64).range(1..))]
    pub steps: u64,
    /// Interleaved rounds; figures are medians over them.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    pub repeat: u32,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Print a JSON array instead of a table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Serialize)]
struct Row {
    env: String,
    algo: String,
    steps: u64,
    updates: u64,
    rounds: u32,
    /// Median seconds per round.
    seconds: f64,
    steps_per_second: f64,
    updates_per_second: f64,
    steps_per_second_min: f64,
    steps_per_second_max: f64,
    /// For a prioritized preset whose uniform twin (same switches, uniform replay) was run
    /// too: the twin, and the median over rounds of seconds(prioritized) / seconds(twin) - 1.
    #[serde(skip_serializing_if = "Option::is_none")]
    uniform_twin: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    prioritized_overhead: Option<f64>,
}

impl Row {
    /// `+28.3% vs dqn` for a prioritized preset measured beside its uniform twin, else empty.
    fn overhead_text(&self) -> String {
        match (&self.uniform_twin, self.prioritized_overhead) {
            (Some(twin), Some(o)) => format!("{:+.1}% vs {twin}", 100.0 * o),
            _ => String::new(),
        }
    }
}

/// The preset with the same network, target and exploration switches but uniform replay.
fn uniform_twin(algo: Algo) -> Option<Algo> {
    match algo {
        Algo::Pdqn => Some(Algo::Dqn),
        Algo::Pd3qn => Some(Algo::D3qn),
        _ => None,
    }
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        (values[n / 2 - 1] + values[n / 2]) / 2.0
    }
}

/// `64,128,128,4` into its sizes: the input, the hidden layers (any number), the actions.
fn parse_shape(s: &str) -> Result<Shape, String> {
    let sizes = crate::flags::parse_list(s, "a positive whole number", |v| {
        v.parse::<usize>().ok().filter(|&n| n > 0)
    })?;
    if sizes.len() < 2 {
        return Err(format!(
            "{s:?} has {} sizes; write INPUT,HIDDEN...,ACTIONS, e.g. 64,128,128,4",
            sizes.len()
        ));
    }
    Ok(Shape(sizes))
}

/// A net's layer sizes, input first, actions last.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Shape(pub Vec<usize>);

/// The plan of a preset from the flags: --config or the env's embedded config, the env
/// flags, the --sets.
fn plan_for(args: &BenchArgs, algo: Algo) -> anyhow::Result<Plan> {
    let mut env = args.env.clone();
    if env.env.is_none() && args.config.is_none() {
        env.env = Some(EnvName::CartPole);
    }
    let source = crate::flags::config_source(&args.config, &env)?;
    Ok(Plan::resolve(
        &source,
        &Overrides {
            flags: env.overrides(),
            algo: Some(algo),
            sets: args.sets.clone(),
        },
    )?)
}

/// One timed run of `updates` network updates: (updates, updates, seconds).
fn time_updates(args: &BenchArgs, algo: Algo, shape: &[usize]) -> anyhow::Result<(u64, u64, f64)> {
    let plan = plan_for(args, algo)?;
    let mut config = plan.agent.clone();
    config.hidden = shape[1..shape.len() - 1].to_vec();
    config.batch_size = args.batch as usize;
    config.buffer_capacity = config.buffer_capacity.max(config.batch_size);
    let (input, actions) = (shape[0], shape[shape.len() - 1]);
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    let mut agent = Agent::new(config.clone(), input, actions, &mut rng);
    // A full buffer of random transitions: the update's cost does not depend on their
    // values, only on the shapes and the switches.
    let mut obs = vec![0.0f32; input];
    let mut next = vec![0.0f32; input];
    for k in 0..config.buffer_capacity {
        for v in obs.iter_mut().chain(next.iter_mut()) {
            *v = rng.random_range(-1.0..1.0);
        }
        agent.remember(&obs, k % actions, rng.random_range(-1.0..1.0), &next, k % 50 == 0);
    }
    let started = Instant::now();
    for _ in 0..args.updates {
        let stats = agent.learn(&mut rng);
        std::hint::black_box(stats);
    }
    Ok((args.updates, args.updates, started.elapsed().as_secs_f64()))
}

/// One timed training run: (env steps, learn steps, seconds).
fn time_one(args: &BenchArgs, algo: Algo) -> anyhow::Result<(u64, u64, f64)> {
    let mut plan = plan_for(args, algo)?;
    plan.train.seed = args.seed;
    plan.train.episodes = usize::MAX / 2;
    plan.train.eval_every = 0;
    plan.agent.train_every = 1;
    let mut trainer = Trainer::new(&plan, format!("bench/{algo}"))?;
    let started = Instant::now();
    while trainer.env_steps() < args.steps {
        trainer.run_episode()?;
    }
    let seconds = started.elapsed().as_secs_f64();
    Ok((trainer.env_steps(), trainer.agent().learn_steps(), seconds))
}

pub fn run(args: BenchArgs) -> anyhow::Result<ExitCode> {
    let algos = parse_algos(&args.algos)?;
    let env_name = plan_for(&args, algos[0])?.env.name.to_string();
    // seconds[a][r]: preset a in round r. Same seed every round, so the work is identical
    // and only the time differs.
    let mut seconds = vec![Vec::new(); algos.len()];
    let mut work = vec![(0, 0); algos.len()];
    for _ in 0..args.repeat {
        for (a, &algo) in algos.iter().enumerate() {
            let (steps, updates, s) = match &args.shape {
                Some(shape) if args.update_only => time_updates(&args, algo, &shape.0)?,
                _ => time_one(&args, algo)?,
            };
            work[a] = (steps, updates);
            seconds[a].push(s);
        }
    }
    let rows: Vec<Row> = algos
        .iter()
        .enumerate()
        .map(|(a, &algo)| {
            let (steps, updates) = work[a];
            let mut s = seconds[a].clone();
            let median_seconds = median(&mut s);
            let twin = uniform_twin(algo).and_then(|t| algos.iter().position(|&x| x == t));
            let overhead = twin.map(|t| {
                let mut ratios: Vec<f64> = seconds[a].iter().zip(&seconds[t]).map(|(p, u)| p / u - 1.0).collect();
                median(&mut ratios)
            });
            Row {
                env: env_name.clone(),
                algo: algo.to_string(),
                steps,
                updates,
                rounds: args.repeat,
                seconds: median_seconds,
                steps_per_second: steps as f64 / median_seconds,
                updates_per_second: updates as f64 / median_seconds,
                steps_per_second_min: steps as f64 / s[s.len() - 1],
                steps_per_second_max: steps as f64 / s[0],
                uniform_twin: twin.map(|t| algos[t].to_string()),
                prioritized_overhead: overhead,
            }
        })
        .collect();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else if args.update_only {
        let shape = args.shape.as_ref().map_or(&[][..], |s| &s.0[..]);
        let shape: Vec<String> = shape.iter().map(|n| n.to_string()).collect();
        println!(
            "| net | batch | algo | updates | us/update (median of {} rounds) | range | prioritized overhead |\n|---|---|---|---|---|---|---|",
            args.repeat
        );
        for r in &rows {
            let overhead = r.overhead_text();
            println!(
                "| {} | {} | {} | {} | {:.1} | {:.1}-{:.1} | {} |",
                shape.join("-"),
                args.batch,
                r.algo,
                r.updates,
                1e6 / r.updates_per_second,
                1e6 / r.steps_per_second_max,
                1e6 / r.steps_per_second_min,
                overhead
            );
        }
    } else {
        let rounds = if args.repeat == 1 {
            "1 round".to_string()
        } else {
            format!("{} rounds", args.repeat)
        };
        println!(
            "| env | algo | env steps | updates | seconds | steps/s | updates/s | steps/s range ({rounds}) | prioritized overhead |\n|---|---|---|---|---|---|---|---|---|"
        );
        for r in &rows {
            let overhead = r.overhead_text();
            println!(
                "| {} | {} | {} | {} | {:.2} | {:.0} | {:.0} | {:.0}-{:.0} | {} |",
                r.env,
                r.algo,
                r.steps,
                r.updates,
                r.seconds,
                r.steps_per_second,
                r.updates_per_second,
                r.steps_per_second_min,
                r.steps_per_second_max,
                overhead
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
