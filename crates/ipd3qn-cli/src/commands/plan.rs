//! `ipd3qn plan`: plan a USV's path on a chart with a trained (or freshly trained) network,
//! and measure it against the true shortest path (the paper's Figure 1).

use std::path::PathBuf;
use std::process::ExitCode;

use crate::progress::with_control;
use clap::Args;
use ipd3qn::agent::Algo;
use ipd3qn::config::{ConfigSource, Overrides, Plan, default_config};
use ipd3qn::env::{Encoding, EnvName};
use ipd3qn::experiments::marinenav_bench::{MarineNavPlanRequest, MarineNavPlanner, plan_marinenav};
use ipd3qn::experiments::plan::{
    MazeNetwork, MazePlanRequest, VesselPlanRequest, VesselPlanner, check_model_env, maze_env_of_model, model_source,
    plan_maze, plan_vessel,
};
use ipd3qn::planners::maze::render_text;

use crate::flags::{ChartArgs, EnvArgs, parse_connectivity, parse_encoding};

/// Who plans the vessel's track (`--env usv`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Planner {
    /// The trained Q-network's greedy policy.
    Learned,
    /// Line-of-sight guidance along the any-angle shortest path, PD heading control.
    Los,
    /// Exhaustive search over 3 decisions of rudder commands, at every decision.
    Search,
    /// LOS guidance, with the same controller and gains, along the least-time route in the
    /// current.
    LeastTime,
    /// Velocity obstacles with the COLREG constraints of Kuwata et al. (2014) among the
    /// target ships of [env.traffic], tracking the any-angle route with LOS when none
    /// threatens.
    Vo,
    /// The port of Lin et al.'s artificial potential field agent (`APF.py`), --env marinenav.
    Apf,
    /// The port of Lin et al.'s Bug-algorithm agent (`BA.py`), --env marinenav.
    Bug,
}

#[derive(Debug, Args)]
pub struct PlanArgs {
    /// maze (the paper's grid), usv (a vessel with Nomoto steering on the chart) or
    /// marinenav (Lin et al.'s env, one episode of their evaluation).
    #[arg(long, default_value = "maze", value_parser = crate::flags::parse_env_name)]
    pub env: EnvName,
    /// With --env usv: learned (default), los, least-time, search or vo. With --env
    /// marinenav: learned (with --model), apf or bug.
    #[arg(long, value_enum, default_value = "learned")]
    pub planner: Planner,
    #[command(flatten)]
    pub chart: ChartArgs,
    /// A trained model (model.safetensors from `train`); without it, one is trained first.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Without --model: the algorithm to train (dqn, d3qn, pdqn, pd2qn, pd3qn, ipd3qn,
    /// ipd3qn-n3, ipd3qn-qr or ipd3qn-n3-qr; default ipd3qn).
    #[arg(long = "algo", value_name = "ALGO", value_parser = |s: &str| s.parse::<Algo>())]
    pub algo_flag: Option<Algo>,
    /// Without --model: training episodes (default 1000).
    #[arg(long = "episodes", value_name = "EPISODES")]
    pub episodes_flag: Option<usize>,
    /// Without --model: the training seed (default 0). With --env marinenav: the env's seed
    /// (default 15, the authors').
    #[arg(long)]
    pub seed: Option<u64>,
    /// With --env marinenav: the number of obstacles (default 10, the authors' harder
    /// setting).
    #[arg(long)]
    pub obstacles: Option<usize>,
    /// With --env marinenav: the number of vortex cores (default 8).
    #[arg(long)]
    pub cores: Option<usize>,
    /// With --env marinenav: which episode of the seed's stream, from 0 (default 0);
    /// episode K here is episode K of the setting in `marinenav-bench`.
    #[arg(long)]
    pub episode: Option<usize>,
    /// Maze moves: 4 (the paper's) or 8 (diagonals, no corner cutting); with --model, the
    /// model's own when absent.
    #[arg(long, value_parser = parse_connectivity)]
    pub connectivity: Option<ipd3qn::env::Connectivity>,
    /// Maze observation: coords, onehot, local or patch. `local` by default: it plans far
    /// better than the paper's `coords` (see docs/book/guide/path-planning.md); with --model,
    /// the model's own when absent.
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

impl PlanArgs {
    fn algo(&self) -> Algo {
        self.algo_flag.unwrap_or(Algo::Ipd3qn)
    }

    fn seed(&self) -> u64 {
        self.seed.unwrap_or(0)
    }

    fn episodes(&self) -> usize {
        self.episodes_flag.unwrap_or(1000)
    }

    /// Flags that this planner would ignore are errors that say why.
    fn check_flags(&self) -> anyhow::Result<()> {
        let training = [
            ("--algo", self.algo_flag.is_some()),
            ("--episodes", self.episodes_flag.is_some()),
        ];
        let given = |flags: &[(&'static str, bool)]| -> Vec<&'static str> {
            flags.iter().filter_map(|(f, set)| set.then_some(*f)).collect()
        };
        let marinenav = [
            ("--obstacles", self.obstacles.is_some()),
            ("--cores", self.cores.is_some()),
            ("--episode", self.episode.is_some()),
        ];
        if self.env != EnvName::MarineNav {
            let unused = given(&marinenav);
            if !unused.is_empty() {
                anyhow::bail!(
                    "{} given, but they set Lin et al.'s episode\n  help: remove {}, or plan with --env marinenav",
                    unused.join(" and "),
                    unused.join(" and ")
                );
            }
        }
        if self.env == EnvName::Usv && self.planner != Planner::Learned {
            let unused = given(&[training[0], training[1], ("--model", self.model.is_some())]);
            if !unused.is_empty() {
                anyhow::bail!(
                    "{} given, but --planner {} uses no network\n  help: remove {}, or plan with --planner learned",
                    unused.join(" and "),
                    self.planner.as_str(),
                    unused.join(" and ")
                );
            }
        }
        if self.model.is_some() {
            let mut unused = given(&training);
            if self.env == EnvName::Maze {
                // The maze model's own plan gives the env; nothing is trained.
                unused.extend(given(&[
                    ("--config", self.config.is_some()),
                    ("--set", !self.sets.is_empty()),
                ]));
            }
            if !unused.is_empty() {
                anyhow::bail!(
                    "{} given with --model, which is trained already\n  help: remove {}, or drop --model to train a new one",
                    unused.join(" and "),
                    unused.join(" and ")
                );
            }
        }
        Ok(())
    }
}

impl Planner {
    fn as_str(self) -> &'static str {
        match self {
            Planner::Apf => "apf",
            Planner::Bug => "bug",
            _ => self.vessel().expect("a vessel planner").as_str(),
        }
    }

    /// The planner of `--env usv`; APF and Bug are Lin et al.'s, for their env.
    fn vessel(self) -> anyhow::Result<VesselPlanner> {
        Ok(match self {
            Planner::Learned => VesselPlanner::Learned,
            Planner::Los => VesselPlanner::Los,
            Planner::Search => VesselPlanner::Search,
            Planner::LeastTime => VesselPlanner::LeastTime,
            Planner::Vo => VesselPlanner::Vo,
            Planner::Apf | Planner::Bug => anyhow::bail!(
                "--planner {} is Lin et al.'s agent for their env\n  help: plan with --env marinenav, or on the chart with --planner los, least-time, search, vo or learned",
                self.as_str()
            ),
        })
    }
}

pub fn run(args: PlanArgs) -> anyhow::Result<ExitCode> {
    args.check_flags()?;
    match args.env {
        EnvName::Maze if args.planner != Planner::Learned => {
            anyhow::bail!(
                "--planner is for --env usv and --env marinenav\n  help: the maze's classical reference is `ipd3qn shortest-path`"
            )
        }
        EnvName::Maze => {}
        EnvName::Usv => return run_usv(args),
        EnvName::MarineNav => return run_marinenav(args),
        other => anyhow::bail!("plan takes --env maze, usv or marinenav, not {other}\n  help: e.g. --env usv"),
    }
    let env_args = EnvArgs {
        env: Some(EnvName::Maze),
        chart: args.chart.clone(),
        connectivity: args.connectivity,
        encoding: Some(args.encoding.unwrap_or(Encoding::Local)),
        max_steps: None,
    };
    let network = match &args.model {
        Some(model) => {
            // The model's own encoding, moves, patch and guidance unless the flags say otherwise.
            let mut config = maze_env_of_model(model)?;
            let mut flags_only = env_args.clone();
            flags_only.encoding = args.encoding;
            flags_only.apply_to_maze(&mut config);
            crate::progress::warn_all(config.chart().warnings());
            MazeNetwork::Model {
                path: model.clone(),
                env: Box::new(config),
            }
        }
        None => {
            let source = match &args.config {
                Some(_) => crate::flags::config_source(&args.config, &env_args)?,
                None => {
                    let (text, name) = default_config(EnvName::Maze);
                    ConfigSource {
                        text: text.into(),
                        name: name.into(),
                    }
                }
            };
            let plan = training_plan(&args, &source, &env_args)?;
            crate::progress::warn_chart(&plan.env);
            MazeNetwork::Train(Box::new(plan))
        }
    };
    let req = MazePlanRequest {
        network,
        out: args.out.clone(),
    };
    let (planned, env) = with_control(|ctl| plan_maze(&req, ctl))?;
    print!("{}", render_text(env.inner(), &planned.track.cells));
    println!(
        "reached_goal {}, length {}, shortest {}, optimality {:.3}, end {} -> {}",
        planned.reached_goal,
        planned.track.length,
        planned.track.shortest_length,
        planned.track.optimality,
        planned.end_reason.name(),
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// The plan `plan` trains with: the config, the chart flags, `--episodes`, `--seed`, `--algo`
/// and `--set` (a window N above a short budget shrinks to it, so that a quick plan runs).
fn training_plan(args: &PlanArgs, source: &ConfigSource, env_args: &EnvArgs) -> anyhow::Result<Plan> {
    let mut flags = env_args.overrides();
    flags.push(("train.episodes".into(), toml::Value::Integer(args.episodes() as i64)));
    flags.push(("train.seed".into(), toml::Value::Integer(args.seed() as i64)));
    if args.episodes() < 50 {
        flags.push((
            "convergence.window".into(),
            toml::Value::Integer(args.episodes().max(1) as i64),
        ));
    }
    Ok(Plan::resolve(
        source,
        &Overrides {
            flags,
            algo: Some(args.algo()),
            sets: args.sets.clone(),
            ..Default::default()
        },
    )?)
}

/// `plan --env usv`: train (or load) a model and roll out its greedy policy, or run a
/// classical planner; write path.json and path.png/svg.
fn run_usv(args: PlanArgs) -> anyhow::Result<ExitCode> {
    let env_args = EnvArgs {
        env: Some(EnvName::Usv),
        chart: args.chart.clone(),
        connectivity: None,
        encoding: None,
        max_steps: None,
    };
    if args.connectivity.is_some() || args.encoding.is_some() {
        anyhow::bail!(
            "--connectivity and --encoding are the maze's\n  help: the vessel's observation is set by [env.sensors] and env.guidance"
        );
    }
    // A model's own plan: the env it was trained in, by default the env it plans in.
    // An ensemble (`--model a,b,c` or `a+b+c`) plans in its first member's env; every
    // member must have been trained in it.
    let members = args
        .model
        .as_deref()
        .map(ipd3qn::experiments::usv_bench::ensemble_files)
        .unwrap_or_default();
    let model_plan = match (args.planner, members.first()) {
        (Planner::Learned, Some(model)) => ipd3qn::experiments::plan::model_plan(model)?,
        _ => None,
    };
    let source = match (&args.config, &model_plan) {
        (None, Some(trained)) => {
            let chart_given = args.chart.map.is_some() || args.chart.scen.is_some();
            model_source(trained, args.model.as_ref().expect("a model"), chart_given)
        }
        _ => crate::flags::config_source(&args.config, &env_args)?,
    };
    let plan = training_plan(&args, &source, &env_args)?;
    if model_plan.is_some() {
        for m in &members {
            if let Some(trained) = ipd3qn::experiments::plan::model_plan(m)? {
                check_model_env(
                    trained.env.expect_usv("a vessel model's plan")?,
                    plan.env.expect_usv("plan")?,
                    m,
                )?;
            }
        }
    }
    crate::progress::warn_chart(&plan.env);
    let req = VesselPlanRequest {
        plan,
        planner: args.planner.vessel()?,
        model: args.model.clone(),
        seed: args.seed(),
        out: args.out.clone(),
    };
    let path = with_control(|ctl| plan_vessel(&req, ctl))?;
    println!(
        "reached_goal {}, length {:.1} m, shortest {:.1} m, length_ratio {}, time {:.0} s, least time {}, time_ratio {}, end {} -> {}",
        path.reached_goal,
        path.track.length_m,
        path.track.shortest_length_m,
        path.track.length_ratio.map_or("n/a".into(), |r| format!("{r:.3}")),
        path.track.time_s,
        path.track.least_time_s.map_or("n/a".into(), |t| format!("{t:.0} s")),
        path.track.time_ratio.map_or("n/a".into(), |r| format!("{r:.3}")),
        path.end_reason,
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// `plan --env marinenav`: one episode of Lin et al.'s evaluation (start (5, 5), goal
/// (45, 45), the setting's obstacles and cores, the seed's K-th scenario) with a trained
/// model, or their APF or Bug agent; writes path.json and path.png/svg.
fn run_marinenav(args: PlanArgs) -> anyhow::Result<ExitCode> {
    let unused: Vec<&str> = [
        ("--algo", args.algo_flag.is_some()),
        ("--episodes", args.episodes_flag.is_some()),
        ("--config", args.config.is_some()),
        ("--set", !args.sets.is_empty()),
        ("--connectivity", args.connectivity.is_some()),
        ("--encoding", args.encoding.is_some()),
        ("--map", args.chart.map.is_some()),
        ("--scen", args.chart.scen.is_some()),
    ]
    .iter()
    .filter_map(|(f, set)| set.then_some(*f))
    .collect();
    if !unused.is_empty() {
        anyhow::bail!(
            "{} given, but plan --env marinenav plays the authors' evaluation episode as it is\n  help: remove {}; train a model with `ipd3qn train --env marinenav` and give it with --model",
            unused.join(" and "),
            unused.join(" and ")
        );
    }
    let planner = match (args.planner, &args.model) {
        (Planner::Learned, Some(model)) => MarineNavPlanner::Learned(model.clone()),
        (Planner::Learned, None) => anyhow::bail!(
            "--env marinenav plans with a trained model, and none is given\n  help: give --model models/marinenav-ipd3qn-n3-seed0.safetensors (or an ensemble a+b), or --planner apf or bug"
        ),
        (Planner::Apf, None) => MarineNavPlanner::Apf,
        (Planner::Bug, None) => MarineNavPlanner::Bug,
        (Planner::Apf | Planner::Bug, Some(_)) => anyhow::bail!(
            "--model given, but --planner {} uses no network\n  help: remove --model, or plan with --planner learned",
            args.planner.as_str()
        ),
        (other, _) => anyhow::bail!(
            "--planner {} is a planner for the chart (--env usv)\n  help: with --env marinenav give --planner learned, apf or bug",
            other.as_str()
        ),
    };
    let seed = args.seed.unwrap_or(15);
    let seed = u32::try_from(seed).map_err(|_| {
        anyhow::anyhow!("--seed {seed}: the authors' env takes a 32-bit seed\n  help: give a seed from 0 to 4294967295")
    })?;
    let req = MarineNavPlanRequest {
        planner,
        obstacles: args.obstacles.unwrap_or(10),
        cores: args.cores.unwrap_or(8),
        seed,
        episode: args.episode.unwrap_or(0),
        out: args.out.clone(),
    };
    let p = plan_marinenav(&req)?;
    println!(
        "reached_goal {}, state {}, actions {}, time {:.1} s, energy {:.1} -> {}",
        p.reached_goal,
        p.state,
        p.actions.len(),
        p.time_s,
        p.energy,
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
