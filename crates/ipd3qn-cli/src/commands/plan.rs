//! `ipd3qn plan`: plan a USV's path on a chart with a trained (or freshly trained) network,
//! and measure it against the true shortest path (the paper's Figure 1).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use ipd3qn::agent::Algo;
use ipd3qn::config::{ConfigSource, Overrides, Plan, default_config};
use ipd3qn::env::{Encoding, EnvConfig, EnvName};
use ipd3qn::experiments::plan::{maze_for, write_path_outputs};
use ipd3qn::nn;
use ipd3qn::output::atomic_write;
use ipd3qn::planners::maze::render_text;
use ipd3qn::train::Trainer;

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
}

#[derive(Debug, Args)]
pub struct PlanArgs {
    /// maze (the paper's grid) or usv (a vessel with Nomoto steering on the chart).
    #[arg(long, default_value = "maze", value_parser = crate::flags::parse_env_name)]
    pub env: EnvName,
    /// With --env usv: learned (default), los or search.
    #[arg(long, value_enum, default_value = "learned")]
    pub planner: Planner,
    #[command(flatten)]
    pub chart: ChartArgs,
    /// A trained model (model.safetensors from `train`); without it, one is trained first.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Without --model: the algorithm to train (dqn, d3qn, pdqn, pd2qn, pd3qn or ipd3qn;
    /// default ipd3qn).
    #[arg(long = "algo", value_name = "ALGO", value_parser = |s: &str| s.parse::<Algo>())]
    pub algo_flag: Option<Algo>,
    /// Without --model: training episodes (default 1000).
    #[arg(long = "episodes", value_name = "EPISODES")]
    pub episodes_flag: Option<usize>,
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

impl PlanArgs {
    fn algo(&self) -> Algo {
        self.algo_flag.unwrap_or(Algo::Ipd3qn)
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
            Planner::Learned => "learned",
            Planner::Los => "los",
            Planner::Search => "search",
        }
    }
}

pub fn run(args: PlanArgs) -> anyhow::Result<ExitCode> {
    args.check_flags()?;
    match args.env {
        EnvName::Maze if args.planner != Planner::Learned => {
            anyhow::bail!(
                "--planner is for --env usv\n  help: the maze's classical reference is `ipd3qn shortest-path`"
            )
        }
        EnvName::Maze => {}
        EnvName::Usv => return run_usv(args),
        other => anyhow::bail!("plan takes --env maze or --env usv, not {other}\n  help: e.g. --env usv"),
    }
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
            // The model's own encoding, moves, patch and guidance unless the flags say otherwise.
            let mut config = match meta.get("plan").and_then(|t| toml::from_str::<Plan>(t).ok()) {
                Some(plan) => EnvConfig::maze_as_trained(&plan.env),
                None => EnvConfig::new(EnvName::Maze),
            };
            let mut flags_only = env_args.clone();
            flags_only.encoding = args.encoding;
            flags_only.apply(&mut config);
            crate::progress::warn_chart(&config);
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
            let mut trainer = Trainer::new(&plan, format!("plan/{}/seed-{}", args.algo(), args.seed))?;
            trainer.run(&mut |_| {})?;
            ipd3qn::output::write_plan(&args.out, &plan)?;
            ipd3qn::output::write_run(&args.out, &trainer)?;
            let agent = trainer.agent();
            crate::progress::warn_chart(&plan.env);
            let env = plan.env.make_maze()?;
            (
                env,
                agent.network().clone(),
                agent.online_params().to_vec(),
                format!(
                    "{} after {} episodes ({:?} encoding, seed {})",
                    args.algo().label(),
                    args.episodes(),
                    plan.env.encoding,
                    args.seed
                ),
            )
        }
    };
    let (algorithm, seed) = match &args.model {
        Some(m) => (format!("model {}", m.display()), None),
        None => (args.algo().label().to_string(), Some(args.seed)),
    };
    let planned = write_path_outputs(&args.out, &mut env, &net, &params, &what, &algorithm, seed)?;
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

/// The plan `plan` trains with: the config, the chart flags, `--episodes`, `--seed`, `--algo`
/// and `--set` (a window N above a short budget shrinks to it, so that a quick plan runs).
fn training_plan(args: &PlanArgs, source: &ConfigSource, env_args: &EnvArgs) -> anyhow::Result<Plan> {
    let mut flags = env_args.overrides();
    flags.push(("train.episodes".into(), toml::Value::Integer(args.episodes() as i64)));
    flags.push(("train.seed".into(), toml::Value::Integer(args.seed as i64)));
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
        },
    )?)
}

/// The vessel keys that decide what a network sees and what its actions do: a model planning
/// in an env that differs in any of them is refused, naming them.
const MODEL_ENV_KEYS: [&str; 6] = [
    "cell_m",
    "vessel",
    "rudder_commands_deg",
    "decision_s",
    "sensors",
    "guidance",
];

fn check_model_env(trained: &EnvConfig, planning: &EnvConfig, model: &Path) -> anyhow::Result<()> {
    let table = |c: &EnvConfig| {
        let mut c = c.clone();
        c.fill_usv_defaults();
        // A range in cells is a range in metres on this chart.
        let cell_m = c.cell_m.expect("filled");
        if let Some(sensors) = &mut c.sensors
            && let Some(cells) = sensors.range_cells.take()
        {
            sensors.range_m = Some(cells * cell_m);
        }
        match toml::Value::try_from(&c) {
            Ok(toml::Value::Table(t)) => t,
            _ => toml::Table::new(),
        }
    };
    let (a, b) = (table(trained), table(planning));
    let differ: Vec<String> = MODEL_ENV_KEYS
        .iter()
        .filter(|k| a.get(**k) != b.get(**k))
        .map(|k| {
            let show = |t: &toml::Table| t.get(*k).map_or("absent".into(), |v| v.to_string());
            format!("env.{k} (model {}, here {})", show(&a), show(&b))
        })
        .collect();
    if !differ.is_empty() {
        anyhow::bail!(
            "{}: the model was trained with another vessel env: {}\n  help: drop the --config or --set that changes them (the model's own plan gives the env), or train a model for this env",
            model.display(),
            differ.join("; ")
        );
    }
    Ok(())
}

/// `plan --env usv`: train (or load) a model and roll out its greedy policy, or run a
/// classical planner; write path.json and path.png/svg.
fn run_usv(args: PlanArgs) -> anyhow::Result<ExitCode> {
    use ipd3qn::planners::{los, rollout};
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
    let model_plan = match (args.planner, &args.model) {
        (Planner::Learned, Some(model)) => {
            let bytes = std::fs::read(model).with_context(|| format!("{}: cannot read the model", model.display()))?;
            let (_, _, meta) = nn::load_safetensors(&bytes, model)?;
            meta.get("plan").and_then(|t| toml::from_str::<Plan>(t).ok())
        }
        _ => None,
    };
    let source = match (&args.config, &model_plan) {
        (None, Some(trained)) => {
            let mut trained = trained.clone();
            let chart_given = args.chart.map.is_some() || args.chart.scen.is_some();
            if chart_given {
                // The chart to plan on replaces the charts it was trained on.
                trained.env.chart_generator = None;
            }
            ConfigSource {
                text: trained.to_toml(),
                name: format!("{} (the model's plan)", args.model.as_ref().expect("a model").display()),
            }
        }
        _ => crate::flags::config_source(&args.config, &env_args)?,
    };
    let plan = training_plan(&args, &source, &env_args)?;
    if let (Some(trained), Some(model)) = (&model_plan, &args.model) {
        check_model_env(&trained.env, &plan.env, model)?;
    }
    crate::progress::warn_chart(&plan.env);
    let mut env = plan.env.make_usv()?;
    // The network, for the learned planner.
    let learned = match (args.planner, &args.model) {
        (Planner::Learned, Some(model)) => {
            let bytes = std::fs::read(model).with_context(|| format!("{}: cannot read the model", model.display()))?;
            let (net, params, _) = nn::load_safetensors(&bytes, model)?;
            let spec = net.spec();
            let (dim, actions) = (
                ipd3qn::env::Env::observation_dim(&env),
                ipd3qn::env::Env::num_actions(&env),
            );
            if spec.input != dim || spec.outputs != actions {
                anyhow::bail!(
                    "{}: the model takes {} inputs and gives {} actions, but this vessel env needs {dim} and {actions}\n  help: plan with the config the model was trained with (its beams, guidance and rudder commands)",
                    model.display(),
                    spec.input,
                    spec.outputs
                );
            }
            Some((net, params, format!("model {}", model.display())))
        }
        (Planner::Learned, None) => {
            let mut trainer = Trainer::new(&plan, format!("plan/usv/{}/seed-{}", args.algo(), args.seed))?;
            trainer.run(&mut |_| {})?;
            ipd3qn::output::write_plan(&args.out, &plan)?;
            ipd3qn::output::write_run(&args.out, &trainer)?;
            let agent = trainer.agent();
            Some((
                agent.network().clone(),
                agent.online_params().to_vec(),
                format!(
                    "{} after {} episodes, seed {}",
                    args.algo().label(),
                    args.episodes(),
                    args.seed
                ),
            ))
        }
        _ => None,
    };
    // The episode to plan: the chart's start and goal, or (random starts) the first draw of
    // the planning seed.
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(args.seed);
    let _ = ipd3qn::env::Env::reset(&mut env, &mut rng);
    let (path, what) = match (args.planner, learned) {
        (Planner::Learned, Some((net, params, what))) => (rollout::plan_learned(&mut env, &net, &params), what),
        (Planner::Los, _) => {
            let gains = los::LosGains::default_for(env.inner().params());
            let p = rollout::plan_los(&mut env, gains).ok_or_else(|| {
                anyhow::anyhow!("no free-water path from the start to the goal\n  help: move the start or goal")
            })?;
            (
                p,
                format!(
                    "LOS guidance (kp {}, kd {} s, lookahead {} m, acceptance {} m, clearance {} m)",
                    gains.kp, gains.kd, gains.lookahead_m, gains.acceptance_m, gains.clearance_m
                ),
            )
        }
        (Planner::Search, _) => (
            rollout::plan_search(&mut env, 3),
            "search over 3 decisions of rudder commands".to_string(),
        ),
        (Planner::Learned, None) => unreachable!("a learned planner has a network"),
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("{}: cannot create the output directory", args.out.display()))?;
    atomic_write(&args.out.join("path.json"), &serde_json::to_vec_pretty(&path)?)?;
    let verdict = match path.length_ratio {
        Some(r) => format!(
            "reached the goal: {:.0} m in {:.0} s, shortest {:.0} m, length ratio {r:.3}",
            path.length_m, path.time_s, path.shortest_length_m
        ),
        None => format!(
            "goal not reached ({}); shortest {:.0} m",
            path.end_reason, path.shortest_length_m
        ),
    };
    let u = env.inner();
    if let Some(georef) = &u.map().georef {
        use ipd3qn::map::route::{RouteLine, routes_geojson};
        let algorithm = match (args.planner, &args.model) {
            (Planner::Learned, Some(m)) => format!("model {}", m.display()),
            (Planner::Learned, None) => args.algo().label().to_string(),
            (Planner::Los, _) => "LOS guidance".into(),
            (Planner::Search, _) => "search over 3 decisions".into(),
        };
        let route = RouteLine::through_ned(georef, path.trajectory.iter().map(|p| [p.north, p.east]))
            .with("role", "route")
            .with("env", "usv")
            .with("algorithm", algorithm)
            .with("seed", args.seed)
            .with("reached_goal", path.reached_goal)
            .with("end_reason", path.end_reason.clone())
            .with("length_m", path.length_m)
            .with("time_s", path.time_s)
            .with("shortest_length_m", path.shortest_length_m)
            .with("length_ratio", path.length_ratio)
            .with("optimality", path.length_ratio.map(|r| 1.0 / r));
        let shortest = RouteLine::through_ned(georef, path.shortest_path_m.iter().copied())
            .with("role", "shortest path")
            .with(
                "method",
                "exact any-angle shortest path among the land cells (visibility graph, A*)",
            )
            .with("length_m", path.shortest_length_m);
        atomic_write(
            &args.out.join("path.geojson"),
            routes_geojson(&[route, shortest]).as_bytes(),
        )?;
    }
    let coast = ipd3qn::report::figures::coast_of(u.map());
    ipd3qn::report::figures::TrackFigure {
        title: format!("{what}\n{verdict}"),
        map: u.map(),
        cell_m: u.params().cell_m,
        goal_radius_m: u.params().goal_radius_m,
        path: &path,
        current: u.current_field(),
        coast: coast.as_ref(),
    }
    .write(&args.out.join("path"))?;
    println!(
        "reached_goal {}, length {:.1} m, shortest {:.1} m, length_ratio {}, end {} -> {}",
        path.reached_goal,
        path.length_m,
        path.shortest_length_m,
        path.length_ratio.map_or("n/a".into(), |r| format!("{r:.3}")),
        path.end_reason,
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
