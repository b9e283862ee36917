//! Configs: TOML and flags, resolved into one validated [`Plan`] (saved beside the results
//! as `plan.toml`, so that every result says exactly how it was made).
//!
//! Resolution order: the config file (or the embedded default for the env), then the
//! command's flags, then each `--set key=value`, then the `--algo` preset's switches (with
//! their parameters from `[presets]`), then the `--set`s once more, so that a `--set` on a
//! switch's parameter (`agent.target_update.tau`) wins over the preset.

mod agent;
mod env;

use serde::{Deserialize, Serialize};

use env::{check_env_keys, check_pairs, final_env_name};

use crate::agent::{AgentConfig, Algo, Keep, PresetParams};
use crate::env::{EnvName, EnvSpec};
use crate::error::{Error, ParseError, Result};
use crate::metrics::{Convergence, Direction};

/// `[train]`: the budget and the seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// The training budget, episodes (E).
    pub episodes: usize,
    /// A budget of env steps beside `episodes` (none by default): the run ends after the
    /// episode in which its env steps reach this, or after `episodes`, whichever comes
    /// first (Lin et al. train for 3,000,000 steps).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub steps: Option<u64>,
    /// The run's seed: the network's initial weights, exploration, replay sampling and the
    /// env's resets all derive from it.
    pub seed: u64,
    /// Greedy evaluation every this many training episodes (0: none).
    pub eval_every: usize,
    /// Greedy episodes per evaluation, on a separate env instance.
    pub eval_episodes: usize,
    /// Validation: every evaluation replays the same `eval_episodes` episodes (charts,
    /// pairs and currents drawn from this seed, so give one no bench uses), and the run
    /// keeps the weights of its best evaluation as `best.safetensors` beside the last
    /// (`model.safetensors`). None: each evaluation draws new episodes, and none is kept.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub validation_seed: Option<u64>,
    /// Envs stepped in lockstep, acting with one batched forward pass; each resets on its
    /// own when its episode ends, and its transitions are stored and learned from in env
    /// order. 1 (one env, the loop of before) by default; a run with N envs is another run
    /// than with 1, the same for any `threads`.
    #[serde(skip_serializing_if = "is_one")]
    pub envs: usize,
    /// Threads that step the `envs` and run the learn step's batch parts
    /// (`agent.batch_parts`): a performance setting, the results are bit-identical for every
    /// value. Useful up to the larger of `envs` and `batch_parts`.
    #[serde(skip_serializing_if = "is_one")]
    pub threads: usize,
    /// The vessel only: train with the shield of `env.shield` (issue #42). Every command the
    /// agent chooses passes the shield; the shield's command is executed, and where it
    /// overrode the agent's the replay stores the agent's own choice with
    /// `env.usv_rewards.shield_veto` added to its reward. The greedy evaluations (and the
    /// validation pick) stay unshielded. False by default: `env.shield` then only shields
    /// planning.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub shield: bool,
}

fn is_one(n: &usize) -> bool {
    *n == 1
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            episodes: 1000,
            steps: None,
            seed: 0,
            eval_every: 0,
            eval_episodes: 5,
            validation_seed: None,
            envs: 1,
            threads: 1,
            shield: false,
        }
    }
}

/// A whole experiment setup for one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plan {
    /// The preset the agent's switches came from; `None` ("custom" in TOML) when the
    /// switches are used as `[agent]` writes them.
    #[serde(default, with = "algo_or_custom")]
    pub algo: Option<Algo>,
    pub env: EnvSpec,
    #[serde(default)]
    pub agent: AgentConfig,
    #[serde(default)]
    pub presets: PresetParams,
    #[serde(default)]
    pub train: TrainConfig,
    /// Definition 1's M and N; the env's own (the paper's) when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub convergence: Option<Convergence>,
}

const MOUNTAINCAR: &str = include_str!("../../../../configs/mountaincar.toml");

/// The embedded default config of an env (the paper's setup), and the name it is known by.
pub fn default_config(env: EnvName) -> (&'static str, &'static str) {
    match env {
        EnvName::CartPole | EnvName::CartPoleV0 | EnvName::CartPoleV1 => (
            include_str!("../../../../configs/cartpole.toml"),
            "configs/cartpole.toml (embedded)",
        ),
        EnvName::MountainCar => (MOUNTAINCAR, "configs/mountaincar.toml (embedded)"),
        // The paper's M = 320 steps cannot fail under Gymnasium's 200-step limit: v0 keeps the
        // paper's agent and takes Gymnasium's own criterion (see `default_convergence`).
        EnvName::MountainCarV0 => (
            MOUNTAINCAR.split("\n[convergence]").next().unwrap_or(MOUNTAINCAR),
            "configs/mountaincar.toml (embedded, without its [convergence])",
        ),
        EnvName::Maze => (
            include_str!("../../../../configs/maze.toml"),
            "configs/maze.toml (embedded)",
        ),
        EnvName::Usv => (
            include_str!("../../../../configs/usv.toml"),
            "configs/usv.toml (embedded)",
        ),
        EnvName::MarineNav => (
            include_str!("../../../../configs/marinenav.toml"),
            "configs/marinenav.toml (embedded)",
        ),
    }
}

/// Definition 1's settings from the paper, per env.
pub fn default_convergence(env: EnvName) -> Convergence {
    match env {
        EnvName::CartPole | EnvName::CartPoleV0 | EnvName::CartPoleV1 => Convergence {
            window: 100,
            threshold: 195.0,
            direction: Direction::AtLeast,
        },
        EnvName::MountainCar => Convergence {
            window: 45,
            threshold: 320.0,
            direction: Direction::AtMost,
        },
        // Gymnasium's `reward_threshold` of MountainCar-v0 is -110 over 100 episodes: at most
        // 110 steps to the goal.
        EnvName::MountainCarV0 => Convergence {
            window: 100,
            threshold: 110.0,
            direction: Direction::AtMost,
        },
        EnvName::Maze => Convergence {
            window: 50,
            threshold: 70.0,
            direction: Direction::AtLeast,
        },
        // Ours (the paper has no vessel): mostly successes over 50 episodes.
        EnvName::Usv => Convergence {
            window: 50,
            threshold: 90.0,
            direction: Direction::AtLeast,
        },
        // Ours (the authors read success rates): a return of 60 over 100 episodes is mostly
        // goals (+100 and the progress, less a point an action).
        EnvName::MarineNav => Convergence {
            window: 100,
            threshold: 60.0,
            direction: Direction::AtLeast,
        },
    }
}

/// A config's text and the name it is reported by.
#[derive(Debug, Clone)]
pub struct ConfigSource {
    pub text: String,
    pub name: String,
}

impl ConfigSource {
    /// The config a command starts from: the file `config`, else the embedded default of
    /// `env` (as `train --config FILE` and `train --env NAME` choose; the CLI and the Python
    /// package both call this).
    pub fn load(config: Option<&std::path::Path>, env: Option<EnvName>) -> Result<ConfigSource> {
        match (config, env) {
            (Some(path), _) => {
                let text = std::fs::read_to_string(path).map_err(|e| {
                    Error::invalid(
                        format!("{}: cannot read the config: {e}", path.display()),
                        "check the path",
                    )
                })?;
                Ok(ConfigSource {
                    text,
                    name: path.display().to_string(),
                })
            }
            (None, Some(name)) => {
                let (text, source) = default_config(name);
                Ok(ConfigSource {
                    text: text.to_string(),
                    name: source.to_string(),
                })
            }
            (None, None) => Err(Error::invalid("give --env NAME or --config FILE", "e.g. --env maze")),
        }
    }
}

/// What the command line adds on top of a config file.
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    /// `key = value` pairs from the command's own flags (e.g. `--episodes`), as TOML values.
    pub flags: Vec<(String, toml::Value)>,
    pub algo: Option<Algo>,
    /// `--set key=value`, as written.
    pub sets: Vec<String>,
    /// How the front end spells `flags` in an error placed on one: the CLI's `--episodes 0`,
    /// or Python's keyword argument `episodes=0`.
    pub spelling: Spelling,
}

/// How a front end spells the values it passes as [`Overrides::flags`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Spelling {
    #[default]
    Flags,
    KeywordArguments,
}

/// `file:line:column` from a byte offset.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

fn toml_error(source: &ConfigSource, err: &toml::de::Error) -> Error {
    let message = err.message().trim().to_string();
    let help = if message.contains("unknown field") {
        "remove the key or correct its spelling (the keys it accepts are listed above)"
    } else if message.contains("missing field") {
        "add the missing key"
    } else {
        "see configs/*.toml for the shape of a config"
    };
    match err.span() {
        Some(span) => {
            let (line, column) = line_column(&source.text, span.start);
            ParseError::at(&source.name, line, column, message, help).into()
        }
        None => ParseError::file(&source.name, message, help).into(),
    }
}

/// Parses `key=value` from `--set`: the value as TOML, or as a bare string if it is not.
pub fn parse_set(set: &str) -> Result<(String, toml::Value)> {
    let Some((key, value)) = set.split_once('=') else {
        return Err(Error::invalid(
            format!("--set {set:?} is not key=value"),
            "write --set section.key=value, e.g. --set agent.lr=0.005",
        ));
    };
    let key = key.trim();
    let valid_key = !key.is_empty()
        && key
            .split('.')
            .all(|part| !part.is_empty() && part.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-'));
    if !valid_key {
        return Err(Error::invalid(
            format!("--set {set:?}: {key:?} is not a key path"),
            "write the dotted path of a config key, e.g. agent.target_update.tau",
        ));
    }
    let value = value.trim();
    let parsed = format!("v = {value}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(value.to_string()));
    Ok((key.to_string(), parsed))
}

fn set_path(table: &mut toml::Table, key: &str, value: toml::Value) -> std::result::Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    let mut current = table;
    for (i, part) in parts[..parts.len() - 1].iter().enumerate() {
        let entry = current
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        current = match entry {
            toml::Value::Table(t) => t,
            _ => return Err(format!("{} is a value, not a section", parts[..=i].join("."))),
        };
    }
    current.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}

/// The other form of a length that a config may give in metres or in cells.
fn length_sibling(key: &str) -> Option<&'static str> {
    match key {
        "env.goal_radius_m" => Some("env.goal_radius_cells"),
        "env.goal_radius_cells" => Some("env.goal_radius_m"),
        "env.sensors.range_m" => Some("env.sensors.range_cells"),
        "env.sensors.range_cells" => Some("env.sensors.range_m"),
        _ => None,
    }
}

fn remove_path(table: &mut toml::Table, key: &str) {
    let mut parts: Vec<&str> = key.split('.').collect();
    let last = parts.pop().expect("a dotted key");
    let mut t = table;
    for p in parts {
        match t.get_mut(p).and_then(toml::Value::as_table_mut) {
            Some(inner) => t = inner,
            None => return,
        }
    }
    t.remove(last);
}

fn to_value<T: Serialize>(v: &T) -> toml::Value {
    toml::Value::try_from(v).expect("config values serialize to TOML")
}

/// The preset: --algo, else the config's `algo` (as --set may have changed it), else
/// IPD3QN; always with the config's own [presets]. "custom" (`None`) uses [agent] as written.
fn chosen_algo(
    flag: Option<Algo>,
    sets: &[(String, String, toml::Value)],
    file_algo: Option<Option<Algo>>,
) -> Result<Option<Algo>> {
    let set_algo = match sets.iter().rev().find(|(_, k, _)| k == "algo") {
        Some((raw, _, value)) => {
            let mut t = toml::Table::new();
            t.insert("algo".into(), value.clone());
            algo_key(&t).map_err(|e| Error::invalid(format!("--set {raw}: {e}"), ALGO_HELP))?
        }
        None => None,
    };
    Ok(match (flag, set_algo, file_algo) {
        (Some(a), _, _) => Some(a),
        (None, Some(choice), _) | (None, None, Some(choice)) => choice,
        (None, None, None) => Some(Algo::Ipd3qn),
    })
}

impl Plan {
    /// Resolves a config and the command line into a validated plan.
    pub fn resolve(source: &ConfigSource, overrides: &Overrides) -> Result<Plan> {
        let mut table: toml::Table = source
            .text
            .parse()
            .map_err(|e: toml::de::Error| toml_error(source, &e))?;
        let file_env_keys: Vec<String> = table
            .get("env")
            .and_then(|e| e.as_table())
            .map(|e| e.keys().cloned().collect())
            .unwrap_or_default();
        let sets: Vec<(String, String, toml::Value)> = overrides
            .sets
            .iter()
            .map(|s| parse_set(s).map(|(k, v)| (s.clone(), k, v)))
            .collect::<Result<_>>()?;
        // The keys the env will not read, each placed at its line or flag, before the env's
        // struct refuses them with serde's plainer message.
        let name = final_env_name(&table, overrides, &sets);
        if let Some(name) = name {
            check_env_keys(source, &file_env_keys, overrides, &sets, name)?;
        }
        // The file alone, so that its own errors point into it (for the env it names; one
        // the flags rename is read with theirs below).
        let file_name = table.get("env").and_then(|e| e.get("name")).and_then(|n| n.as_str());
        if name.is_none() || file_name.is_none() || file_name == name.map(EnvName::as_str) {
            toml::from_str::<Plan>(&source.text).map_err(|e| toml_error(source, &e))?;
        }
        let file_algo = algo_key(&table).map_err(|e| at_key(source, "algo", e))?;
        check_file_switches(source, &table, file_algo, overrides.algo.is_some())?;
        let written = |section: &str| {
            let in_file = table
                .get("agent")
                .and_then(|a| a.as_table())
                .is_some_and(|a| a.contains_key(section));
            let prefix = format!("agent.{section}");
            in_file || overrides.sets.iter().any(|s| s.trim_start().starts_with(&prefix))
        };
        let keep = Keep {
            sampling: written("sampling"),
            target_update: written("target_update"),
            exploration: written("exploration"),
        };
        for (key, value) in &overrides.flags {
            set_path(&mut table, key, value.clone()).map_err(|e| Error::invalid(e, "check the flag"))?;
        }
        // Every key present (defaults filled in), so that a --set can change a nested value
        // the file left out, such as agent.target_update.tau.
        let mut complete = Plan::deserialize(toml::Value::Table(table))
            .map_err(|e| Error::invalid(e.message().trim().to_string(), "check the flags"))?;
        // The env's own criterion when the file gives none, so that --set can change one key.
        complete
            .convergence
            .get_or_insert_with(|| default_convergence(complete.env.name()));
        let toml::Value::Table(mut table) = to_value(&complete) else {
            unreachable!("a plan is a table")
        };
        let apply_sets = |table: &mut toml::Table| -> Result<()> {
            for (raw, key, value) in &sets {
                let bad = |e: String| {
                    let help = set_help(key, &e);
                    Error::invalid(format!("--set {raw}: {e}"), help)
                };
                set_path(table, key, value.clone()).map_err(bad)?;
                // A length given once in metres and once in cells: the --set wins, the file's
                // other form goes.
                if let Some(other) = length_sibling(key) {
                    remove_path(table, other);
                }
                // Each --set is checked on its own so an error names the one that caused it.
                Plan::deserialize(toml::Value::Table(table.clone()))
                    .map_err(|e| bad(e.message().trim().to_string()))?;
            }
            Ok(())
        };
        apply_sets(&mut table)?;
        let algo = chosen_algo(overrides.algo, &sets, file_algo)?;
        if let Some(algo) = algo {
            let plan = Plan::deserialize(toml::Value::Table(table.clone()))
                .map_err(|e| Error::invalid(e.message().trim().to_string(), "check the config"))?;
            let mut agent = plan.agent.clone();
            algo.apply_keeping(&mut agent, &plan.presets, keep);
            set_path(&mut table, "algo", toml::Value::String(algo.to_string())).expect("top level");
            let agent_value = to_value(&agent);
            table.insert("agent".into(), agent_value);
            apply_sets(&mut table)?;
        } else {
            set_path(&mut table, "algo", toml::Value::String("custom".into())).expect("top level");
        }
        let mut plan = Plan::deserialize(toml::Value::Table(table))
            .map_err(|e| Error::invalid(e.message().trim().to_string(), "check the config"))?;
        // A --set that changed a switch after the preset leaves a combination no preset has:
        // say so in the plan rather than label it with the preset's name.
        if let Some(a) = plan.algo
            && !a.differing_switches(&plan.agent).is_empty()
        {
            plan.algo = None;
        }
        if plan.convergence.is_none() {
            plan.convergence = Some(default_convergence(plan.env.name()));
        }
        check_pairs(source, overrides, &sets, &mut plan.env)?;
        if let Some(usv) = plan.env.usv_mut() {
            usv.fill_defaults();
        }
        plan.validate(source, (&overrides.flags, overrides.spelling), &sets)?;
        Ok(plan)
    }

    /// The embedded default plan of an env with a preset, as `train --env NAME --algo A` uses.
    pub fn default_for(env: EnvName, algo: Algo) -> Result<Plan> {
        let (text, name) = default_config(env);
        let source = ConfigSource {
            text: text.to_string(),
            name: name.to_string(),
        };
        Plan::resolve(
            &source,
            &Overrides {
                flags: vec![("env.name".into(), toml::Value::String(env.to_string()))],
                algo: Some(algo),
                sets: Vec::new(),
                ..Default::default()
            },
        )
    }

    /// A single run's name, `env/algo/seed-N` (`custom` for a plan no preset names), as
    /// `train` reports it and `summary.json` records it.
    pub fn run_name(&self) -> String {
        format!(
            "{}/{}/seed-{}",
            self.env.name(),
            self.algo.map_or("custom".to_string(), |a| a.to_string()),
            self.train.seed
        )
    }

    pub fn convergence(&self) -> Convergence {
        self.convergence.unwrap_or_else(|| default_convergence(self.env.name()))
    }

    /// Reads a plan a run wrote (`plan.toml`, a model's metadata), also one written before
    /// `[env]` was one struct per env: that writer gave every env the maze's `encoding`,
    /// `connectivity` and `rewards` (and `scen_index`), so those keys are dropped for an env
    /// that does not read them when they hold their defaults, the only values it wrote. A
    /// key set to anything else is left for the parse to refuse by name.
    pub fn from_written(text: &str) -> std::result::Result<Plan, toml::de::Error> {
        let mut table: toml::Table = toml::from_str(text)?;
        if let Some(toml::Value::Table(env)) = table.get_mut("env") {
            let name = env
                .get("name")
                .and_then(|n| n.as_str())
                .and_then(|n| n.parse::<EnvName>().ok());
            if let Some(name) = name.filter(|&n| n != EnvName::Maze) {
                let bare = match toml::Value::try_from(EnvSpec::new(EnvName::Maze)) {
                    Ok(toml::Value::Table(t)) => t,
                    _ => toml::Table::new(),
                };
                let reads = name.keys();
                for key in ["scen_index", "encoding", "connectivity", "rewards"] {
                    if !reads.contains(&key) && env.get(key).is_some() && env.get(key) == bare.get(key) {
                        env.remove(key);
                    }
                }
            }
        }
        toml::Value::Table(table).try_into()
    }

    /// The plan as TOML, as saved in `plan.toml`: only the `[env]` keys its env reads, so that
    /// `--config plan.toml` passes the check that refuses keys an env would ignore.
    pub fn to_toml(&self) -> String {
        // The env's own struct: exactly the keys it reads.
        let mut value = to_value(self);
        if let Some(toml::Value::Table(env)) = value.get_mut("env") {
            // Beside a generator these are not read either (`UsvEnv::ignored_beside`); a
            // model's plan from before that check has them, and must plan again.
            if self.env.chart().is_some_and(|c| c.chart_generator.is_some()) {
                env.remove("random_start_goal");
                env.remove("min_distance_m");
            }
        }
        toml::to_string(&value).expect("a plan serializes to TOML")
    }

    fn validate(
        &self,
        source: &ConfigSource,
        (flags, overrides_spelling): (&[(String, toml::Value)], Spelling),
        sets: &[(String, String, toml::Value)],
    ) -> Result<()> {
        // Each part checks itself; the first failure is placed: the last --set of its key,
        // else the command-line flag that gave it, else its line in the file.
        let checked = self
            .check_agent_values()
            .and_then(|()| self.check_learning())
            .and_then(|()| self.check_sampling())
            .and_then(|()| self.check_schedules())
            .and_then(|()| self.check_budget())
            .and_then(|()| self.check_criterion())
            .and_then(|()| self.check_env());
        let Err(Failure { key, what, help }) = checked else {
            return Ok(());
        };
        // A --set of the key or of one inside it (`env.sensors.sector_deg` for `env.sensors`).
        let inside = format!("{key}.");
        let place = if let Some((raw, _, _)) = sets.iter().rev().find(|(_, k, _)| *k == key || k.starts_with(&inside)) {
            format!("--set {raw}")
        } else if let Some((k, value)) = flags.iter().rev().find(|(k, _)| *k == key || k.starts_with(&inside)) {
            match (overrides_spelling, flag_name(k)) {
                (Spelling::KeywordArguments, Some(flag)) => {
                    format!("{}={value}", flag.trim_start_matches("--").replace('-', "_"))
                }
                (Spelling::Flags, Some(flag)) => format!("{flag} {value}"),
                (_, None) => format!("the value giving {k} = {value}"),
            }
        } else {
            match locate(&source.text, &key) {
                Some((line, column)) => format!("{}:{line}:{column}: {key}", source.name),
                None => format!("{key} (from {})", source.name),
            }
        };
        Err(Error::invalid(format!("{place}: {what}"), help))
    }
}

/// The command-line flag that writes a plan key, for placing an error on it.
fn flag_name(key: &str) -> Option<&'static str> {
    Some(match key {
        "train.episodes" => "--episodes",
        "train.seed" => "--seed",
        "env.max_steps" => "--max-steps",
        "env.encoding" => "--encoding",
        "env.connectivity" => "--connectivity",
        "env.map" => "--map",
        "env.scen" => "--scen",
        "env.scen_index" => "--scen-index",
        "env.start" => "--start",
        "env.goal" => "--goal",
        _ => return None,
    })
}

/// The hint for a `--set` that does not fit the plan: how to write it, where the error says
/// more than "unknown" or "invalid type" can.
fn set_help(key: &str, error: &str) -> String {
    if key.starts_with("agent.target_update.") && error.contains("expected `period`") {
        return "this plan's target update is hard (`kind = \"hard\"`, the presets DQN to PD3QN): it copies every `period` learn steps and has no tau; give agent.target_update.period=N, or use --algo ipd3qn (the soft update, Eq. 15, takes tau)".into();
    }
    if key.starts_with("agent.target_update.") && error.contains("expected `tau`") {
        return "this plan's target update is soft (`kind = \"soft\"`, IPD3QN's Eq. 15): it takes tau and has no period; give agent.target_update.tau=0.01, or use a preset with the hard update (e.g. --algo pd3qn)".into();
    }
    if error.contains("expected a sequence") {
        return format!("{key} is a list: write it in brackets, e.g. --set {key}=[64] or --set '{key}=[64, 64]'");
    }
    "check the key against configs/*.toml".into()
}

const ALGO_HELP: &str = "give algo = one of \"dqn\", \"d3qn\", \"pdqn\", \"pd2qn\", \"pd3qn\", \"ipd3qn\" (the paper's presets of the switches), \"ipd3qn-n3\", \"ipd3qn-qr\", \"ipd3qn-n3-qr\" (IPD3QN with 3-step targets and/or a QR-DQN head), or \"custom\" to use [agent]'s switches as written";

/// The `algo` key of a config table: absent (`None`), `Some(None)` for "custom", or a preset.
fn algo_key(table: &toml::Table) -> std::result::Result<Option<Option<Algo>>, String> {
    match table.get("algo") {
        None => Ok(None),
        Some(toml::Value::String(s)) if s.eq_ignore_ascii_case("custom") => Ok(Some(None)),
        Some(toml::Value::String(s)) => s.parse::<Algo>().map(|a| Some(Some(a))),
        Some(other) => Err(format!("algo is {other}, not a name")),
    }
}

fn at_key(source: &ConfigSource, key: &str, message: String) -> Error {
    match locate(&source.text, key) {
        Some((line, column)) => ParseError::at(&source.name, line, column, message, ALGO_HELP).into(),
        None => ParseError::file(&source.name, message, ALGO_HELP).into(),
    }
}

/// A config whose preset (its `algo`, or IPD3QN when it has none and no `--algo` is given)
/// contradicts a switch its `[agent]` writes is an error naming the key: the preset would
/// silently overwrite what the file says.
fn check_file_switches(
    source: &ConfigSource,
    table: &toml::Table,
    file_algo: Option<Option<Algo>>,
    algo_flag: bool,
) -> Result<()> {
    let (algo, explicit) = match file_algo {
        Some(None) => return Ok(()),
        Some(Some(a)) => (a, true),
        None if algo_flag => return Ok(()),
        None => (Algo::Ipd3qn, false),
    };
    let Some(written) = table.get("agent").and_then(|a| a.as_table()) else {
        return Ok(());
    };
    let Ok(agent) = AgentConfig::deserialize(toml::Value::Table(written.clone())) else {
        // Its own error is reported by the full parse.
        return Ok(());
    };
    for (key, preset) in algo.differing_switches(&agent) {
        let field = key.trim_start_matches("agent.");
        if !written.contains_key(field) {
            continue;
        }
        let why = if explicit {
            format!("{key} contradicts algo = \"{algo}\", whose preset has {preset}")
        } else {
            format!("{key} contradicts the preset this config gets without an algo key (ipd3qn, which has {preset})")
        };
        let help = format!(
            "remove {key} (the preset sets it), or write algo = \"custom\" at the top to use [agent]'s switches as written"
        );
        let sub = if field == "double_q" || field == "dueling" {
            key.to_string()
        } else {
            format!("{key}.kind")
        };
        let (line, column) = locate(&source.text, &sub)
            .or_else(|| locate(&source.text, key))
            .unwrap_or((1, 1));
        return Err(ParseError::at(&source.name, line, column, why, help).into());
    }
    Ok(())
}

/// `Plan::algo` in TOML: a preset's name, or "custom" for none.
mod algo_or_custom {
    use super::Algo;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(algo: &Option<Algo>, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(algo.map_or("custom", Algo::as_str))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<Option<Algo>, D::Error> {
        let name = String::deserialize(d)?;
        if name.eq_ignore_ascii_case("custom") {
            return Ok(None);
        }
        name.parse().map(Some).map_err(serde::de::Error::custom)
    }
}

/// A value out of range: its dotted key, what is wrong, how to fix it. `Plan::validate`
/// places it (file:line:column or the `--set`).
struct Failure {
    key: String,
    what: String,
    help: String,
}

type Checked = std::result::Result<(), Failure>;

fn fail(key: impl AsRef<str>, what: String, help: impl AsRef<str>) -> Checked {
    Err(Failure {
        key: key.as_ref().to_string(),
        what,
        help: help.as_ref().to_string(),
    })
}

/// True for a positive number; false for zero, negatives and NaN.
fn positive(x: f64) -> bool {
    x > 0.0
}

/// The line and column of `key`'s value in TOML `text`, for the usual layouts (`[a.b]` then
/// `c = ...`, or dotted keys); `None` if not found.
fn locate(text: &str, key: &str) -> Option<(usize, usize)> {
    let mut section = String::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if let Some(header) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            section = header.trim().to_string();
            if section == key {
                // A table written as its own section: its header.
                return Some((i + 1, raw.find('[').map_or(1, |p| p + 2)));
            }
            continue;
        }
        if let Some((k, _)) = line.split_once('=') {
            let k = k.trim();
            let full = if section.is_empty() {
                k.to_string()
            } else {
                format!("{section}.{k}")
            };
            if full == key {
                let column = raw
                    .find('=')
                    .map_or(1, |p| p + 2 + raw[p + 1..].len() - raw[p + 1..].trim_start().len());
                return Some((i + 1, column));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests;

pub mod reference;
