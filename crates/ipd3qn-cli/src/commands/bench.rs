//! `ipd3qn bench`: end-to-end training throughput on one thread, per preset.

use std::process::ExitCode;
use std::time::Instant;

use clap::Args;
use ipd3qn::config::Plan;
use ipd3qn::env::EnvName;
use ipd3qn::train::Trainer;
use serde::Serialize;

use super::compare::parse_algos;

#[derive(Debug, Args)]
pub struct BenchArgs {
    #[arg(long, default_value = "cartpole", value_parser = crate::args::parse_env_name)]
    pub env: EnvName,
    #[arg(long, default_value = "all")]
    pub algos: String,
    /// Environment steps per preset.
    #[arg(long, default_value_t = 200_000)]
    pub steps: u64,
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
    seconds: f64,
    steps_per_second: f64,
    updates_per_second: f64,
}

pub fn run(args: BenchArgs) -> anyhow::Result<ExitCode> {
    let algos = parse_algos(&args.algos)?;
    let mut rows = Vec::new();
    for algo in algos {
        let mut plan = Plan::default_for(args.env, algo)?;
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
        let (steps, updates) = (trainer.env_steps(), trainer.agent().learn_steps());
        rows.push(Row {
            env: args.env.to_string(),
            algo: algo.to_string(),
            steps,
            updates,
            seconds,
            steps_per_second: steps as f64 / seconds,
            updates_per_second: updates as f64 / seconds,
        });
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        println!("| env | algo | env steps | updates | seconds | steps/s | updates/s |\n|---|---|---|---|---|---|---|");
        for r in &rows {
            println!(
                "| {} | {} | {} | {} | {:.2} | {:.0} | {:.0} |",
                r.env, r.algo, r.steps, r.updates, r.seconds, r.steps_per_second, r.updates_per_second
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
