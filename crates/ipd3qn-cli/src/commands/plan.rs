//! `ipd3qn plan`: plan a USV's path on a chart with a trained (or freshly trained) network,
//! and measure it against the true shortest path (the paper's Figure 1).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use ipd3qn::agent::Algo;
use ipd3qn::config::{ConfigSource, Overrides, Plan, default_config};
use ipd3qn::env::{Encoding, EnvConfig, EnvName, Maze, TimeLimit};
use ipd3qn::nn::{self, QNetwork};
use ipd3qn::output::atomic_write;
use ipd3qn::path_planning::{PlannedPath, greedy_path, render_text};
use ipd3qn::train::Trainer;

use crate::args::{ChartArgs, EnvArgs, parse_connectivity, parse_encoding};
use crate::figures::PathFigure;

#[derive(Debug, Args)]
pub struct PlanArgs {
    #[command(flatten)]
    pub chart: ChartArgs,
    /// A trained model (model.safetensors from `train`); without it, one is trained first.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Without --model: the algorithm to train (dqn, d3qn, pdqn, pd2qn, pd3qn or ipd3qn).
    #[arg(long, default_value = "ipd3qn", value_parser = |s: &str| s.parse::<Algo>())]
    pub algo: Algo,
    /// Without --model: training episodes.
    #[arg(long, default_value_t = 1000)]
    pub episodes: usize,
    /// Without --model: the training seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Maze moves: 4 (the paper's) or 8 (diagonals, no corner cutting); with --model, the
    /// model's own when absent.
    #[arg(long, value_parser = parse_connectivity)]
    pub connectivity: Option<ipd3qn::env::Connectivity>,
    /// Maze observation: coords, onehot or local. `local` by default: it plans far better
    /// than the paper's `coords` (see README); with --model, the model's own when absent.
    #[arg(long, value_parser = parse_encoding)]
    pub encoding: Option<Encoding>,
    /// Without --model: a TOML config to train with (see configs/); the embedded maze
    /// default when absent.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Without --model: override a config key, e.g. --set agent.lr=0.005 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// The output directory: path.json, path.png and path.svg, and without --model the
    /// training run's files (model.safetensors, episodes.csv, ...).
    #[arg(long)]
    pub out: PathBuf,
}

/// Writes `path.json`, `path.png` and `path.svg` for a greedy rollout of `net` on `env`.
pub fn write_path_outputs(
    out: &Path,
    env: &mut TimeLimit<Maze>,
    net: &QNetwork,
    params: &[f32],
    what: &str,
) -> anyhow::Result<PlannedPath> {
    let mut ws = net.workspace(1);
    let planned = greedy_path(env, &mut |obs| nn::argmax(net.forward(params, obs, 1, &mut ws)));
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create the output directory", out.display()))?;
    atomic_write(&out.join("path.json"), &serde_json::to_vec_pretty(&planned)?)?;
    let maze = env.inner();
    let verdict = if planned.reached_goal {
        format!(
            "length {} (shortest {}), optimality {:.3}",
            planned.length, planned.shortest_length, planned.optimality
        )
    } else {
        format!(
            "goal not reached ({:?}); shortest {}",
            planned.end_reason, planned.shortest_length
        )
    };
    PathFigure {
        title: format!("{what}\n{verdict}"),
        map: maze.map(),
        start: maze.start(),
        goal: maze.goal(),
        path: &planned.cells,
        shortest: &planned.shortest_path,
    }
    .write(&out.join("path"))?;
    Ok(planned)
}

/// The maze of a plan, checked against a model's shape.
pub fn maze_for(env: &EnvConfig, net: &QNetwork, model: &Path) -> anyhow::Result<TimeLimit<Maze>> {
    super::warn_chart(env);
    let maze = env.make_maze()?;
    let (dim, actions) = (
        ipd3qn::env::Env::observation_dim(&maze),
        ipd3qn::env::Env::num_actions(&maze),
    );
    let spec = net.spec();
    if spec.input != dim || spec.outputs != actions {
        anyhow::bail!(
            "{}: the model takes {} inputs and gives {} actions, but this chart with encoding {:?} and {}-connected moves needs {dim} inputs and {actions} actions\n  help: plan with the --encoding and --connectivity the model was trained with (see its plan metadata), or train a new model",
            model.display(),
            spec.input,
            spec.outputs,
            env.encoding,
            u8::from(env.connectivity)
        );
    }
    Ok(maze)
}

pub fn run(args: PlanArgs) -> anyhow::Result<ExitCode> {
    let env_args = EnvArgs {
        env: Some(EnvName::Maze),
        chart: args.chart.clone(),
        connectivity: args.connectivity,
        encoding: Some(args.encoding.unwrap_or(Encoding::Local)),
        max_steps: None,
    };
    let (mut env, net, params, what) = match &args.model {
        Some(model) => {
            let bytes = std::fs::read(model).with_context(|| format!("{}: cannot read the model", model.display()))?;
            let (net, params, meta) = nn::load_safetensors(&bytes, model)?;
            let mut config = EnvConfig::new(EnvName::Maze);
            // The model's own encoding and moves unless the flags say otherwise.
            if let Some(plan) = meta.get("plan").and_then(|t| toml::from_str::<Plan>(t).ok()) {
                config.encoding = plan.env.encoding;
                config.connectivity = plan.env.connectivity;
                config.rewards = plan.env.rewards;
            }
            let mut flags_only = env_args.clone();
            flags_only.encoding = args.encoding;
            flags_only.apply(&mut config);
            let env = maze_for(&config, &net, model)?;
            (
                env,
                net,
                params,
                format!(
                    "{} (model {})",
                    config
                        .map
                        .as_ref()
                        .map_or("default 8x8 chart".into(), |m| m.display().to_string()),
                    model.display()
                ),
            )
        }
        None => {
            let source = match &args.config {
                Some(_) => super::train::config_source(&args.config, &env_args)?,
                None => {
                    let (text, name) = default_config(EnvName::Maze);
                    ConfigSource {
                        text: text.into(),
                        name: name.into(),
                    }
                }
            };
            let mut flags = env_args.overrides();
            flags.push(("train.episodes".into(), toml::Value::Integer(args.episodes as i64)));
            flags.push(("train.seed".into(), toml::Value::Integer(args.seed as i64)));
            if args.episodes < 50 {
                flags.push((
                    "convergence.window".into(),
                    toml::Value::Integer(args.episodes.max(1) as i64),
                ));
            }
            let plan = Plan::resolve(
                &source,
                &Overrides {
                    flags,
                    algo: Some(args.algo),
                    sets: args.sets.clone(),
                },
            )?;
            let mut trainer = Trainer::new(&plan, format!("plan/{}/seed-{}", args.algo, args.seed))?;
            trainer.run(&mut |_| {})?;
            ipd3qn::output::write_plan(&args.out, &plan)?;
            ipd3qn::output::write_run(&args.out, &trainer)?;
            let agent = trainer.agent();
            super::warn_chart(&plan.env);
            let env = plan.env.make_maze()?;
            (
                env,
                agent.network().clone(),
                agent.online_params().to_vec(),
                format!(
                    "{} after {} episodes ({:?} encoding, seed {})",
                    args.algo.label(),
                    args.episodes,
                    plan.env.encoding,
                    args.seed
                ),
            )
        }
    };
    let planned = write_path_outputs(&args.out, &mut env, &net, &params, &what)?;
    print!("{}", render_text(env.inner(), &planned.cells));
    println!(
        "reached_goal {}, length {}, shortest {}, optimality {:.3}, end {:?} -> {}",
        planned.reached_goal,
        planned.length,
        planned.shortest_length,
        planned.optimality,
        planned.end_reason,
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
