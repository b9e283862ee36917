//! `ipd3qn marinenav-bench`: the evaluation protocol of Lin, McConnell and Englot (IROS
//! 2023, `run_experiments.py`) on the ported marine navigation env ([`crate::env::marinenav`]),
//! with the authors' APF and Bug-algorithm agents ported ([`crate::planners::marinenav`])
//! (issue #43).
//!
//! As the authors run it: each planner has its own env seeded `seed` (15), so that every
//! planner meets the same scenarios, `episodes` (500) a setting. Each setting starts from a
//! fresh env seeded `seed`, as a run of the authors' script per setting does (the issue's
//! measurement in their code); with `continue_stream` the settings run in order on one env,
//! every reset continuing its `RandomState`, as one run of `run_experiments.py` over both
//! settings does. Before each reset the evaluation setup
//! (`exp_setup_5`: start (5, 5), goal (45, 45), the robot still heading pi/4, the boundary
//! set, 5 steps per action, the setting's obstacles and cores). An episode runs until its
//! end or 1,000 actions (`evaluation_classical`). Success, collision and out of area are
//! rates over the episodes; time (`dt N` per action) and energy (`|a| / max a + |w| / max w`
//! per action) are means over the successful ones.

use std::path::PathBuf;
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::env::marinenav::{MarineNav, MarineNavParams, MarineNavState};
use crate::error::Result;
use crate::nn::{self, QNetwork, Workspace};
use crate::output::atomic_write;
use crate::planners::marinenav::{Apf, Bug};

/// `marinenav-bench`'s inputs.
#[derive(Debug, Clone)]
pub struct MarineNavBenchRequest {
    /// `(obstacles, cores)`, run in this order on each planner's env.
    pub settings: Vec<(usize, usize)>,
    pub episodes: usize,
    /// The env's seed (the authors': 15).
    pub seed: u32,
    /// Run the settings on one env, its random stream carrying on (else a fresh env a
    /// setting).
    pub continue_stream: bool,
    pub out: PathBuf,
    /// The command line MARINENAV-BENCH.md names.
    pub command: Vec<String>,
    /// ipd3qn's trained models, a row each (`a+b+c`: an ensemble), trained on
    /// `--env marinenav`.
    pub models: Vec<PathBuf>,
    /// The authors' own agents, in their code (none by default).
    pub authors: Authors,
}

/// Where the authors' rows (their pretrained adaptive IQN, IQN at each CVaR, DQN, and their
/// APF and BA in their code) come from.
#[derive(Debug, Clone, Default)]
pub enum Authors {
    #[default]
    None,
    /// Run `bench/peers/marinenav/authors_rows.py` (embedded) on a checkout of their
    /// repository at e77bbbf with this Python (`requirements-authors.txt`), a process a
    /// setting, in this run.
    Run { checkout: PathBuf, python: PathBuf },
    /// Files that script wrote (`authors-OBSTACLESxCORES.json`), from an earlier run of it on the same
    /// episodes: checked to be of this run's settings, episodes and seed.
    Recorded(Vec<PathBuf>),
}

/// The script that runs the authors' evaluation for one setting (`--authors`).
const AUTHORS_ROWS_PY: &str = include_str!("../../../../bench/peers/marinenav/authors_rows.py");

/// The authors' agent names in their script's data, and as the table gives them.
const AUTHORS_AGENTS: [(&str, &str); 8] = [
    ("adaptive_IQN", "adaptive IQN (authors')"),
    ("IQN_1.0", "IQN, CVaR 1.0 (authors')"),
    ("IQN_0.75", "IQN, CVaR 0.75 (authors')"),
    ("IQN_0.5", "IQN, CVaR 0.5 (authors')"),
    ("IQN_0.25", "IQN, CVaR 0.25 (authors')"),
    ("DQN", "DQN (authors')"),
    ("APF", "APF (authors' code)"),
    ("BA", "BA (authors' code)"),
];

/// One file of the authors' rows, as `authors_rows.py` writes it.
#[derive(Debug, Clone, Deserialize, Serialize)]
struct AuthorsFile {
    obstacles: usize,
    cores: usize,
    #[serde(default)]
    seed: Option<u32>,
    source: String,
    rows: std::collections::BTreeMap<String, AuthorsRow>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
struct AuthorsRow {
    episodes: usize,
    success: f64,
    out_of_area: f64,
    collision: f64,
    time_s: f64,
    energy: f64,
    compute_us: f64,
}

/// The authors' rows for `req`'s settings, each file copied into `req.out` as
/// `authors-OBSTACLESxCORES.json`.
fn authors_rows(req: &MarineNavBenchRequest) -> Result<Vec<Summary>> {
    let files: Vec<PathBuf> = match &req.authors {
        Authors::None => return Ok(Vec::new()),
        Authors::Recorded(files) => files.clone(),
        Authors::Run { checkout, python } => run_authors(req, checkout, python)?,
    };
    let mut out = Vec::new();
    for path in &files {
        let text =
            std::fs::read_to_string(path).map_err(|e| crate::Error::io(path, "cannot read the authors' rows", e))?;
        let file: AuthorsFile = serde_json::from_str(&text).map_err(|e| {
            crate::Error::invalid(
                format!(
                    "{}:{}:{}: not a file of authors_rows.py: {e}",
                    path.display(),
                    e.line(),
                    e.column()
                ),
                "give the authors-OBSTACLESxCORES.json that bench/peers/marinenav/authors_rows.py wrote",
            )
        })?;
        let seed = file.seed.unwrap_or(15);
        let episodes = file.rows.values().map(|r| r.episodes).max().unwrap_or(0);
        if !req.settings.contains(&(file.obstacles, file.cores)) || seed != req.seed || episodes != req.episodes {
            crate::bail!(
                "{}: the authors' rows are of ({} obstacles, {} cores), seed {seed}, {episodes} episodes, but this run has the settings {:?}, seed {} and {} episodes\n  help: give rows of the same episodes, or --authors CHECKOUT to run them",
                path.display(),
                file.obstacles,
                file.cores,
                req.settings,
                req.seed,
                req.episodes
            );
        }
        for (key, name) in AUTHORS_AGENTS {
            let Some(r) = file.rows.get(key) else { continue };
            out.push(Summary {
                planner: name.to_string(),
                obstacles: file.obstacles,
                cores: file.cores,
                success: r.success,
                collision: r.collision,
                out_of_area: r.out_of_area,
                time_s: r.time_s,
                energy: r.energy,
                compute_us: r.compute_us,
            });
        }
        let copy = req.out.join(format!("authors-{}x{}.json", file.obstacles, file.cores));
        if std::fs::canonicalize(path).ok() != std::fs::canonicalize(&copy).ok() {
            atomic_write(&copy, text.as_bytes())?;
        }
    }
    Ok(out)
}

/// Runs the authors' evaluation, a process a setting at once (each on one thread), into
/// `req.out`; the files it wrote.
fn run_authors(
    req: &MarineNavBenchRequest,
    checkout: &std::path::Path,
    python: &std::path::Path,
) -> Result<Vec<PathBuf>> {
    let script = req.out.join(".authors_rows.py");
    atomic_write(&script, AUTHORS_ROWS_PY.as_bytes())?;
    let children = req
        .settings
        .iter()
        .map(|&(o, c)| {
            let json = req.out.join(format!("authors-{o}x{c}.json"));
            let child = std::process::Command::new(python)
                .arg(&script)
                .arg(checkout)
                .args([o.to_string(), c.to_string()])
                .arg(&json)
                .args([req.episodes.to_string(), req.seed.to_string()])
                .env("OMP_NUM_THREADS", "1")
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .map_err(|e| {
                    crate::Error::invalid(
                        format!("--python {}: cannot run it: {e}", python.display()),
                        "give a Python with bench/peers/marinenav/requirements-authors.txt installed",
                    )
                })?;
            Ok((json, child))
        })
        .collect::<Result<Vec<_>>>()?;
    let mut files = Vec::new();
    for (json, child) in children {
        let done = child
            .wait_with_output()
            .map_err(|e| crate::Error::io(&json, "the authors' run", e))?;
        if !done.status.success() {
            let err = String::from_utf8_lossy(&done.stderr);
            let tail: Vec<&str> = err.lines().rev().take(6).collect();
            crate::bail!(
                "the authors' evaluation for {} failed ({}):\n{}\n  help: give --authors a checkout of RobustFieldAutonomyLab/Distributional_RL_Navigation at e77bbbf, and --python one with bench/peers/marinenav/requirements-authors.txt",
                json.display(),
                done.status,
                tail.into_iter().rev().collect::<Vec<_>>().join("\n")
            );
        }
        files.push(json);
    }
    let _ = std::fs::remove_file(&script);
    Ok(files)
}

/// One planner's episode (`rows.csv`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRow {
    pub planner: String,
    pub obstacles: usize,
    pub cores: usize,
    pub episode: usize,
    /// `info["state"]` at the end: "reach goal", "collision", "out of boundary" or, after
    /// 1,000 actions, "normal".
    pub state: String,
    pub actions: usize,
    pub time_s: f64,
    pub energy: f64,
}

/// A planner on a setting (MARINENAV-BENCH.md's table).
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    pub planner: String,
    pub obstacles: usize,
    pub cores: usize,
    pub success: f64,
    pub collision: f64,
    pub out_of_area: f64,
    /// Means over the successful episodes.
    pub time_s: f64,
    pub energy: f64,
    /// Wall-clock compute time per action, microseconds (not in rows.csv: it varies).
    pub compute_us: f64,
}

/// The planners of the table, by name.
#[derive(Debug, Clone)]
enum Planner {
    Apf(Apf),
    Bug(Bug),
    /// A trained model or an ensemble (the argmax of the members' summed Q-values, as
    /// `rollout::plan_learned`), named by its entry.
    Learned {
        name: String,
        members: Vec<(QNetwork, Vec<f32>)>,
    },
}

/// What a learned planner reuses from one action to the next.
struct Scratch {
    input: Vec<f32>,
    workspaces: Vec<Workspace>,
    sum: Vec<f32>,
}

impl Planner {
    fn name(&self) -> &str {
        match self {
            Planner::Apf(_) => "APF",
            Planner::Bug(_) => "BA",
            Planner::Learned { name, .. } => name,
        }
    }

    fn scratch(&self) -> Scratch {
        let members: &[(QNetwork, Vec<f32>)] = match self {
            Planner::Learned { members, .. } => members,
            _ => &[],
        };
        Scratch {
            input: Vec::new(),
            workspaces: members.iter().map(|(net, _)| net.workspace(1)).collect(),
            sum: Vec::new(),
        }
    }

    fn act(&self, observation: &[f64], scratch: &mut Scratch) -> usize {
        match self {
            Planner::Apf(p) => p.act(observation),
            Planner::Bug(p) => p.act(observation),
            Planner::Learned { members, .. } => {
                // The observation as the training env gives it (`MarineNavGym`: f32).
                scratch.input.clear();
                scratch.input.extend(observation.iter().map(|&v| v as f32));
                nn::ensemble_argmax(members, &scratch.input, &mut scratch.workspaces, &mut scratch.sum)
            }
        }
    }
}

/// The models of `entries`, each checked against the env's observation and actions.
fn load_learned(entries: &[PathBuf], params: &MarineNavParams) -> Result<Vec<Planner>> {
    let shape = (params.observation_len(), params.actions().len());
    entries
        .iter()
        .map(|entry| -> Result<Planner> {
            Ok(Planner::Learned {
                name: entry.display().to_string(),
                members: crate::experiments::usv_bench::load_members(
                    entry,
                    shape,
                    "the marinenav env",
                    "give a model trained with --env marinenav",
                )?,
            })
        })
        .collect()
}

/// The episodes of the first setting drawn in `episodes.{svg,png}`.
pub const FIGURE_EPISODES: usize = 4;

/// An episode as drawn: its scenario and the planner's positions after each action, and
/// whether it collided or left the area.
#[derive(Debug, Clone)]
struct Drawn {
    cores: Vec<crate::env::marinenav::Core>,
    obstacles: Vec<crate::env::marinenav::Obstacle>,
    start: [f64; 2],
    goal: [f64; 2],
    track: Vec<(f64, f64)>,
    failed: bool,
}

/// What one planner's run gives: its rows, its compute time per action per setting, and its
/// first episodes as drawn.
type PlannerRun = (Vec<EpisodeRow>, Vec<f64>, Vec<Drawn>);

/// One episode of a planner, from the observation `reset` gave to its end or 1,000 actions.
struct Episode {
    state: MarineNavState,
    actions: Vec<usize>,
    /// The robot's positions after each action (when asked for).
    track: Vec<(f64, f64)>,
    energy: f64,
    /// The planner's compute time over the episode.
    nanos: u128,
}

/// Runs `planner` on `env` from the observation `obs` (`evaluation_classical`'s loop).
fn run_episode(
    planner: &Planner,
    env: &mut MarineNav,
    mut obs: Vec<f64>,
    scratch: &mut Scratch,
    track: bool,
) -> Episode {
    let table = env.params.actions();
    let (a_max, w_max) = (
        env.params.a.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        env.params.w.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    );
    let mut e = Episode {
        state: MarineNavState::Normal,
        actions: Vec::new(),
        track: Vec::new(),
        energy: 0.0,
        nanos: 0,
    };
    while e.actions.len() < 1000 {
        let t = Instant::now();
        let action = planner.act(&obs, scratch);
        e.nanos += t.elapsed().as_nanos();
        let (a, w) = table[action];
        e.energy += (a / a_max).abs() + (w / w_max).abs();
        let s = env.step(action);
        if track {
            e.track.push((env.robot.x, env.robot.y));
        }
        e.actions.push(action);
        obs = s.observation;
        e.state = s.state;
        if s.done {
            break;
        }
    }
    e
}

/// One planner through every setting.
fn run_planner(planner: &Planner, req: &MarineNavBenchRequest) -> PlannerRun {
    let first = req.settings.first().copied().unwrap_or((10, 8));
    let mut env = MarineNav::new(MarineNavParams::evaluation(first.0, first.1), req.seed);
    let mut rows = Vec::new();
    let mut compute = Vec::new();
    let mut drawn = Vec::new();
    let mut scratch = planner.scratch();
    for (setting, &(obstacles, cores)) in req.settings.iter().enumerate() {
        if !req.continue_stream {
            env = MarineNav::new(MarineNavParams::evaluation(obstacles, cores), req.seed);
        }
        let (mut nanos, mut decided) = (0u128, 0u64);
        for episode in 0..req.episodes {
            // exp_setup_5 before every reset; the RandomState carries on.
            env.params = MarineNavParams::evaluation(obstacles, cores);
            let obs = env.reset();
            let draw = setting == 0 && episode < FIGURE_EPISODES;
            let e = run_episode(planner, &mut env, obs, &mut scratch, draw);
            nanos += e.nanos;
            decided += e.actions.len() as u64;
            if draw {
                drawn.push(Drawn {
                    cores: env.cores.clone(),
                    obstacles: env.obstacles.clone(),
                    start: env.start,
                    goal: env.goal,
                    track: e.track,
                    failed: matches!(e.state, MarineNavState::Collision | MarineNavState::OutOfBoundary),
                });
            }
            let n = e.actions.len();
            rows.push(EpisodeRow {
                planner: planner.name().into(),
                obstacles,
                cores,
                episode,
                state: e.state.name().into(),
                actions: n,
                time_s: env.params.dt * env.params.n as f64 * n as f64,
                energy: e.energy,
            });
        }
        compute.push(nanos as f64 / 1000.0 / decided.max(1) as f64);
    }
    (rows, compute, drawn)
}

/// Who plans in `plan --env marinenav`.
#[derive(Debug, Clone)]
pub enum MarineNavPlanner {
    /// The port of the authors' `APF.py`.
    Apf,
    /// The port of the authors' `BA.py`.
    Bug,
    /// A model trained with `--env marinenav`, or an ensemble (`a+b+c` or `a,b,c`).
    Learned(PathBuf),
}

/// `plan --env marinenav`: one episode of the authors' protocol.
#[derive(Debug, Clone)]
pub struct MarineNavPlanRequest {
    pub planner: MarineNavPlanner,
    pub obstacles: usize,
    pub cores: usize,
    /// The env's seed (the authors': 15).
    pub seed: u32,
    /// Which episode of the stream the seed gives (0: the first), as `marinenav-bench`
    /// numbers them: episode K of a setting here is episode K of that setting there.
    pub episode: usize,
    pub out: PathBuf,
}

/// One planned episode (`path.json`: `plan`'s schema, `planner`, `env`, `reached_goal`,
/// `end_reason`, then this env's own fields).
#[derive(Debug, Clone, Serialize)]
pub struct MarineNavPlanned {
    /// `apf`, `bug` or `learned`.
    pub planner: String,
    /// `marinenav`.
    pub env: String,
    pub reached_goal: bool,
    /// `plan`'s end: `goal`, `obstacle`, `left_chart` (out of the area) or `step_limit`
    /// (1,000 actions).
    pub end_reason: String,
    /// The model (`a+b`: an ensemble) of `learned`.
    pub model: Option<PathBuf>,
    pub obstacles: usize,
    pub cores: usize,
    pub seed: u32,
    pub episode: usize,
    /// `info["state"]` at the end: "reach goal", "collision", "out of boundary" or, after
    /// 1,000 actions, "normal".
    pub state: String,
    pub time_s: f64,
    pub energy: f64,
    pub start: [f64; 2],
    pub goal: [f64; 2],
    /// The action indices (`a` major, `w` minor, as the authors' `actions`).
    pub actions: Vec<usize>,
    /// The robot's position after each action, metres.
    pub track: Vec<[f64; 2]>,
    pub vortex_cores: Vec<crate::env::marinenav::Core>,
    pub static_obstacles: Vec<crate::env::marinenav::Obstacle>,
}

/// Plans one episode and writes `path.json`, `path.svg` and `path.png` into `req.out`.
pub fn plan_marinenav(req: &MarineNavPlanRequest) -> Result<MarineNavPlanned> {
    let params = MarineNavParams::evaluation(req.obstacles, req.cores);
    params.check()?;
    let planner = match &req.planner {
        MarineNavPlanner::Apf => Planner::Apf(Apf::new(params.a, params.w)),
        MarineNavPlanner::Bug => Planner::Bug(Bug::new(params.a, params.w)),
        MarineNavPlanner::Learned(model) => load_learned(std::slice::from_ref(model), &params)?.remove(0),
    };
    let mut env = MarineNav::new(params.clone(), req.seed);
    let mut obs = Vec::new();
    for _ in 0..=req.episode {
        // exp_setup_5 before every reset, as the bench; a reset's draws do not depend on the
        // episode before it, so the K-th reset gives episode K.
        env.params = params.clone();
        obs = env.reset();
    }
    let mut scratch = planner.scratch();
    let e = run_episode(&planner, &mut env, obs, &mut scratch, true);
    let (kind, model) = match &req.planner {
        MarineNavPlanner::Apf => ("apf", None),
        MarineNavPlanner::Bug => ("bug", None),
        MarineNavPlanner::Learned(m) => ("learned", Some(m.clone())),
    };
    let planned = MarineNavPlanned {
        planner: kind.into(),
        env: "marinenav".into(),
        reached_goal: e.state == MarineNavState::ReachGoal,
        end_reason: match e.state {
            MarineNavState::ReachGoal => "goal",
            MarineNavState::Collision => "obstacle",
            MarineNavState::OutOfBoundary => "left_chart",
            _ => "step_limit",
        }
        .into(),
        model,
        obstacles: req.obstacles,
        cores: req.cores,
        seed: req.seed,
        episode: req.episode,
        state: e.state.name().into(),
        time_s: env.params.dt * env.params.n as f64 * e.actions.len() as f64,
        energy: e.energy,
        start: env.start,
        goal: env.goal,
        actions: e.actions,
        track: e.track.iter().map(|&(x, y)| [x, y]).collect(),
        vortex_cores: env.cores.clone(),
        static_obstacles: env.obstacles.clone(),
    };
    std::fs::create_dir_all(&req.out).map_err(|e| crate::Error::io(&req.out, "cannot create the directory", e))?;
    // The legend's name: the model's file stem, or how many models an ensemble has.
    let legend = match &req.planner {
        MarineNavPlanner::Learned(model) => {
            let files = crate::experiments::usv_bench::ensemble_files(model);
            match files.as_slice() {
                [one] => one
                    .file_stem()
                    .map_or(planner.name().to_string(), |s| s.to_string_lossy().into_owned()),
                many => format!("ensemble of {} models", many.len()),
            }
        }
        _ => planner.name().to_string(),
    };
    let panel = crate::report::marinenav::EpisodePanel {
        title: format!(
            "({} obstacles, {} cores), seed {}, episode {}: {}",
            req.obstacles, req.cores, req.seed, req.episode, planned.state
        ),
        area: (params.width, params.height),
        start: planned.start,
        goal: planned.goal,
        cores: planned.vortex_cores.clone(),
        obstacles: planned.static_obstacles.clone(),
        tracks: vec![(
            legend,
            e.track,
            matches!(e.state, MarineNavState::Collision | MarineNavState::OutOfBoundary),
        )],
    };
    crate::report::marinenav::write(&req.out.join("path"), &[panel])?;
    atomic_write(&req.out.join("path.json"), &serde_json::to_vec_pretty(&planned)?)?;
    Ok(planned)
}

/// The summaries of `rows` (compute times per planner and setting from `compute`).
pub fn summarise(rows: &[EpisodeRow], compute: &[(String, usize, usize, f64)]) -> Vec<Summary> {
    let mut out = Vec::new();
    for (planner, obstacles, cores, us) in compute {
        let of: Vec<&EpisodeRow> = rows
            .iter()
            .filter(|r| &r.planner == planner && r.obstacles == *obstacles && r.cores == *cores)
            .collect();
        let n = of.len().max(1) as f64;
        let rate = |s: &str| of.iter().filter(|r| r.state == s).count() as f64 / n;
        let ok: Vec<&&EpisodeRow> = of.iter().filter(|r| r.state == "reach goal").collect();
        let mean = |f: &dyn Fn(&EpisodeRow) -> f64| {
            if ok.is_empty() {
                f64::NAN
            } else {
                ok.iter().map(|r| f(r)).sum::<f64>() / ok.len() as f64
            }
        };
        out.push(Summary {
            planner: planner.clone(),
            obstacles: *obstacles,
            cores: *cores,
            success: rate("reach goal"),
            collision: rate("collision"),
            out_of_area: rate("out of boundary"),
            time_s: mean(&|r| r.time_s),
            energy: mean(&|r| r.energy),
            compute_us: *us,
        });
    }
    out
}

/// Runs the bench and writes `rows.csv` and `MARINENAV-BENCH.md`; returns the markdown.
pub fn marinenav_bench(req: &MarineNavBenchRequest) -> Result<String> {
    if req.settings.is_empty() || req.episodes == 0 {
        crate::bail!("marinenav-bench needs a setting and an episode\n  help: give --settings 10x8,6x4 --episodes 500");
    }
    let params = MarineNavParams::default();
    let mut planners = load_learned(&req.models, &params)?;
    planners.extend([
        Planner::Apf(Apf::new(params.a, params.w)),
        Planner::Bug(Bug::new(params.a, params.w)),
    ]);
    let results: Vec<PlannerRun> = planners.par_iter().map(|p| run_planner(p, req)).collect();
    let mut rows = Vec::new();
    let mut compute = Vec::new();
    // Every planner meets the same scenarios: the first planner's give the panels.
    let (first_obstacles, first_cores) = req.settings[0];
    let mut panels: Vec<crate::report::marinenav::EpisodePanel> = results[0]
        .2
        .iter()
        .enumerate()
        .map(|(k, d)| crate::report::marinenav::EpisodePanel {
            title: format!("({first_obstacles} obstacles, {first_cores} cores), episode {k}"),
            area: (50.0, 50.0),
            start: d.start,
            goal: d.goal,
            cores: d.cores.clone(),
            obstacles: d.obstacles.clone(),
            tracks: Vec::new(),
        })
        .collect();
    for (p, (r, c, d)) in planners.iter().zip(results) {
        for (panel, drawn) in panels.iter_mut().zip(d) {
            panel.tracks.push((p.name().to_string(), drawn.track, drawn.failed));
        }
        rows.extend(r);
        for (&(o, k), us) in req.settings.iter().zip(c) {
            compute.push((p.name().to_string(), o, k, us));
        }
    }
    std::fs::create_dir_all(&req.out).map_err(|e| crate::Error::io(&req.out, "cannot create the directory", e))?;
    let authors = authors_rows(req)?;
    let mut csv = csv::Writer::from_writer(Vec::new());
    for r in &rows {
        csv.serialize(r)?;
    }
    atomic_write(&req.out.join("rows.csv"), &csv.into_inner()?)?;
    crate::report::marinenav::write(&req.out.join("episodes"), &panels)?;
    let mut summaries = summarise(&rows, &compute);
    summaries.extend(authors);
    let md = markdown(req, &summaries);
    atomic_write(&req.out.join("MARINENAV-BENCH.md"), md.as_bytes())?;
    Ok(md)
}

fn markdown(req: &MarineNavBenchRequest, summaries: &[Summary]) -> String {
    let mut md = String::from("# marinenav-bench: the marine navigation env of Lin et al. (IROS 2023)\n\n");
    md.push_str(&format!(
        "Command: `ipd3qn {}`\n\n",
        crate::output::shell_line(&req.command)
    ));
    md.push_str(&format!(
        "The authors' protocol (`run_experiments.py`): each planner's env seeded {}, {}, {} episodes each, start (5, 5), goal (45, 45), at most 1,000 actions. Time and energy are means over the successful episodes; compute is the wall clock per action on this machine.\n\n",
        req.seed,
        if req.continue_stream {
            "the settings in order on it, its random stream carrying on (one run of the script over all settings)"
        } else {
            "a fresh env a setting (one run of the script per setting)"
        },
        req.episodes
    ));
    for &(obstacles, cores) in &req.settings {
        md.push_str(&format!("## {obstacles} obstacles, {cores} cores\n\n"));
        md.push_str("| planner | obstacles | cores | success | collision | out of area | time, s | energy | compute per action, us |\n|---|---|---|---|---|---|---|---|---|\n");
        let here: Vec<&Summary> = summaries
            .iter()
            .filter(|s| (s.obstacles, s.cores) == (obstacles, cores))
            .collect();
        for s in &here {
            md.push_str(&format!(
                "| {} | {} | {} | {:.3} | {:.3} | {:.3} | {:.1} | {:.1} | {:.1} |\n",
                s.planner,
                s.obstacles,
                s.cores,
                s.success,
                s.collision,
                s.out_of_area,
                s.time_s,
                s.energy,
                s.compute_us
            ));
        }
        // Over the single models given (training seeds, say): the spread of their success.
        let singles: Vec<f64> = req
            .models
            .iter()
            .filter(|m| crate::experiments::usv_bench::ensemble_files(m).len() == 1)
            .filter_map(|m| here.iter().find(|s| s.planner == m.display().to_string()))
            .map(|s| s.success)
            .collect();
        if singles.len() >= 2 {
            let e = crate::metrics::estimate(&singles);
            let lo = singles.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = singles.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let ci = match (e.ci_low, e.ci_high) {
                (Some(l), Some(h)) => format!("95% bootstrap interval {l:.3}-{h:.3}, "),
                _ => String::new(),
            };
            md.push_str(&format!(
                "\nOver the {} single models: success {:.3} mean ({ci}range {lo:.3}-{hi:.3}).\n",
                singles.len(),
                e.mean
            ));
        }
        md.push('\n');
    }
    md.push_str(&format!(
        "Rows: `rows.csv`, one per planner and episode (ipd3qn's and the ports'; the authors' rows are their script's, in `authors-OBSTACLESxCORES.json`). The first {FIGURE_EPISODES} episodes of the first setting: `episodes.svg`.\n"
    ));
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    /// With `continue_stream` the second setting's episodes are the stream's next ones, not a
    /// fresh seed's first (one run of the authors' script); without it they are a fresh
    /// seed's, the same as the setting run alone.
    #[test]
    fn the_settings_continue_one_random_stream_or_start_afresh() {
        let req = MarineNavBenchRequest {
            settings: vec![(10, 8), (6, 4)],
            episodes: 3,
            seed: 15,
            continue_stream: true,
            out: std::env::temp_dir(),
            command: Vec::new(),
            models: Vec::new(),
            authors: Authors::None,
        };
        let params = MarineNavParams::default();
        let (rows, _, drawn) = run_planner(&Planner::Apf(Apf::new(params.a, params.w)), &req);
        assert_eq!(drawn.len(), 3);
        assert_eq!(drawn[0].track.len(), rows[0].actions);
        assert_eq!(rows.len(), 6);
        let alone = MarineNavBenchRequest {
            settings: vec![(6, 4)],
            ..req.clone()
        };
        let (fresh, _, _) = run_planner(&Planner::Apf(Apf::new(params.a, params.w)), &alone);
        // Same setting, other scenarios.
        assert_ne!(rows[3..], fresh[..]);
        let afresh = MarineNavBenchRequest {
            continue_stream: false,
            ..req.clone()
        };
        let (each, _, _) = run_planner(&Planner::Apf(Apf::new(params.a, params.w)), &afresh);
        assert_eq!(each[3..], fresh[..]);
        assert_eq!(each[..3], rows[..3]);
    }
}
