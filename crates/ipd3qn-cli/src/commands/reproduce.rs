//! `ipd3qn reproduce`: every experiment of the paper, then `REPORT.md` with each claim beside
//! what was measured and a verdict.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use ipd3qn::agent::Algo;
use ipd3qn::config::{ConfigSource, Overrides, default_config};
use ipd3qn::env::EnvName;
use ipd3qn::experiment::{Comparison, RunSpec};
use ipd3qn::output::atomic_write;
use serde::{Deserialize, Serialize};

use super::compare::{PAPER_ORDER, compare_specs};
use super::experiment::{default_jobs, run_specs, write_tables_and_figures};
use super::sweep::sweep_specs;

#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// Seeds per algorithm (and per swept value): 10, or 3 with --quick.
    #[arg(long)]
    pub seeds: Option<u64>,
    /// 3 seeds: the whole reproduction in minutes (the README's main command).
    #[arg(long)]
    pub quick: bool,
    #[arg(long)]
    pub jobs: Option<usize>,
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
}

/// The paper's claimed reductions of the stability std, IPD3QN against DQN, D3QN, PD2QN,
/// PDQN, PD3QN (in this order).
const CLAIMS: [(&str, [f64; 5]); 3] = [
    ("cartpole", [87.3, 80.1, 92.5, 67.8, 54.8]),
    ("mountaincar", [53.9, 10.4, 37.9, 34.2, 15.8]),
    ("maze", [59.6, 53.1, 54.3, 61.1, 46.2]),
];

/// The sweeps of the paper's Figure 3 (its values are not given; ours bracket the defaults).
fn sweeps(env: &str) -> Vec<(&'static str, Vec<&'static str>)> {
    let lr = if env == "mountaincar" {
        vec!["0.0005", "0.001", "0.005", "0.01"]
    } else {
        vec!["0.001", "0.005", "0.01", "0.05"]
    };
    vec![
        ("agent.lr", lr),
        ("agent.gamma", vec!["0.8", "0.9", "0.95", "0.99"]),
        ("agent.target_update.tau", vec!["0.001", "0.01", "0.05", "0.1"]),
    ]
}

/// `reproduce.json`: how the reproduction was run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ReproduceInfo {
    pub seeds: u64,
    pub quick: bool,
    pub jobs: usize,
    pub wall_seconds: Option<f64>,
    pub command: String,
}

fn source(env: EnvName) -> ConfigSource {
    let (text, name) = default_config(env);
    ConfigSource {
        text: text.into(),
        name: name.into(),
    }
}

pub fn run(args: ReproduceArgs) -> anyhow::Result<ExitCode> {
    let started = Instant::now();
    let seeds = args.seeds.unwrap_or(if args.quick { 3 } else { 10 });
    let jobs = args.jobs.unwrap_or_else(default_jobs);
    let out = &args.out;
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create the output directory", out.display()))?;
    let mut info = ReproduceInfo {
        seeds,
        quick: args.quick,
        jobs,
        wall_seconds: None,
        command: std::env::args().collect::<Vec<_>>().join(" "),
    };
    // Keep the wall time of an earlier, interrupted invocation out of this one's.
    atomic_write(&out.join("reproduce.json"), &serde_json::to_vec_pretty(&info)?)?;

    let none = Overrides::default();
    let mut specs: Vec<RunSpec> = Vec::new();
    let mut dirs = Vec::new();
    for env in [EnvName::CartPole, EnvName::MountainCar, EnvName::Maze] {
        let dir = out.join(env.as_str());
        specs.extend(compare_specs(&source(env), &none, &PAPER_ORDER, seeds, &dir)?);
        dirs.push(dir);
    }
    for env in [EnvName::CartPole, EnvName::MountainCar] {
        for (key, values) in sweeps(env.as_str()) {
            let short = key.rsplit('.').next().unwrap_or(key);
            let dir = out.join("sweeps").join(format!("{env}-{short}"));
            let values: Vec<String> = values.iter().map(|v| v.to_string()).collect();
            specs.extend(sweep_specs(
                &source(env),
                &none,
                Algo::Ipd3qn,
                key,
                &values,
                seeds,
                &dir,
            )?);
            dirs.push(dir);
        }
    }
    // A swept value equal to the default makes the same plan as the comparison's IPD3QN run:
    // run it once and copy it.
    let mut unique: Vec<RunSpec> = Vec::new();
    let mut copies: Vec<(PathBuf, RunSpec)> = Vec::new();
    for spec in specs {
        match unique.iter().find(|u| u.plan == spec.plan) {
            Some(original) => copies.push((original.dir.clone(), spec)),
            None => unique.push(spec),
        }
    }
    // The longest runs first, so that no core idles at the end waiting for one.
    unique.sort_by_key(|s| std::cmp::Reverse(s.plan.train.episodes * s.plan.env.max_steps() as usize));
    run_specs("reproduce", &unique, jobs)?;
    for (from, spec) in &copies {
        copy_run(from, spec)?;
    }
    for dir in &dirs {
        write_tables_and_figures(dir, 10)?;
    }
    path_figure(out)?;
    info.wall_seconds = Some(started.elapsed().as_secs_f64());
    atomic_write(&out.join("reproduce.json"), &serde_json::to_vec_pretty(&info)?)?;
    write_report(out)?;
    println!("{}", out.join("REPORT.md").display());
    Ok(ExitCode::SUCCESS)
}

/// Copies a finished run into the directory of an identical one, `summary.json` last.
fn copy_run(from: &Path, spec: &RunSpec) -> anyhow::Result<()> {
    if spec.dir.join("summary.json").is_file() {
        return Ok(());
    }
    std::fs::create_dir_all(&spec.dir)?;
    for file in ["plan.toml", "episodes.csv", "evals.csv", "model.safetensors"] {
        if from.join(file).is_file() {
            atomic_write(&spec.dir.join(file), &std::fs::read(from.join(file))?)?;
        }
    }
    let mut summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(from.join("summary.json"))?)?;
    summary["run"] = serde_json::Value::String(spec.name());
    summary["copied_from"] = serde_json::Value::String(from.display().to_string());
    atomic_write(&spec.dir.join("summary.json"), &serde_json::to_vec_pretty(&summary)?)?;
    Ok(())
}

/// The USV path figure from IPD3QN's seed-0 maze model.
fn path_figure(out: &Path) -> anyhow::Result<()> {
    let run = out.join("maze").join("ipd3qn").join("seed-0");
    let model = run.join("model.safetensors");
    let bytes = std::fs::read(&model).with_context(|| format!("{}: cannot read the model", model.display()))?;
    let (net, params, _) = ipd3qn::nn::load_safetensors(&bytes, &model)?;
    let plan_text = std::fs::read_to_string(run.join("plan.toml"))?;
    let plan: ipd3qn::config::Plan = toml::from_str(&plan_text)?;
    let mut env = super::plan::maze_for(&plan.env, &net, &model)?;
    super::plan::write_path_outputs(
        &out.join("maze-path"),
        &mut env,
        &net,
        &params,
        "IPD3QN on the default 8x8 chart (paper's coords encoding, seed 0)",
    )?;
    Ok(())
}

fn load(out: &Path, sub: &str) -> Option<Comparison> {
    serde_json::from_str(&std::fs::read_to_string(out.join(sub).join("comparison.json")).ok()?).ok()
}

/// The verdict on "IPD3QN converges faster than B".
fn faster_verdict(c: &Comparison, baseline: &str) -> (String, &'static str) {
    let median = |g: &str| {
        c.groups
            .iter()
            .find(|x| x.group == g)
            .and_then(|x| x.convergence_episode.map(|e| e.median))
    };
    let converged = |g: &str| c.groups.iter().find(|x| x.group == g).map_or(0, |x| x.converged);
    let v = c.versus.iter().find(|v| v.baseline == baseline);
    let (Some(a), Some(b), Some(v)) = (median("ipd3qn"), median(baseline), v) else {
        return ("no data".into(), "not confirmed");
    };
    let text = format!(
        "median {a:.0} vs {b:.0} (converged {}/{} vs {}/{}), Mann-Whitney p = {:.3}",
        converged("ipd3qn"),
        c.manifest.seeds.len(),
        converged(baseline),
        c.manifest.seeds.len(),
        v.convergence_p
    );
    let verdict = if a < b && v.convergence_p < 0.05 {
        "confirmed"
    } else if a < b {
        "mixed (faster, not significant)"
    } else {
        "not confirmed"
    };
    (text, verdict)
}

fn stability_verdict(c: &Comparison, baseline: &str, claimed: f64) -> (String, &'static str) {
    let Some([p, lo, hi]) = c
        .versus
        .iter()
        .find(|v| v.baseline == baseline)
        .and_then(|v| v.stability_lower_pct)
    else {
        return ("n/a (a group never converged)".into(), "not confirmed");
    };
    let inside = if lo <= claimed && claimed <= hi {
        "the paper's figure is inside our interval"
    } else {
        "the paper's figure is outside our interval"
    };
    let text = format!("{p:.1}% [{lo:.1}, {hi:.1}]; {inside}");
    let verdict = if lo > 0.0 {
        "confirmed"
    } else if p > 0.0 {
        "mixed (lower, not significant)"
    } else {
        "not confirmed"
    };
    (text, verdict)
}

/// `REPORT.md`, from the experiments on disk.
pub fn write_report(out: &Path) -> anyhow::Result<()> {
    let info: Option<ReproduceInfo> = std::fs::read_to_string(out.join("reproduce.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let mut r = String::new();
    writeln!(r, "# IPD3QN reproduction report\n")?;
    if let Some(i) = &info {
        writeln!(
            r,
            "Made by `{}`: {} seeds per algorithm and per swept value, {} worker threads{}.\n",
            i.command,
            i.seeds,
            i.jobs,
            i.wall_seconds
                .map_or(String::new(), |s| format!(", {:.1} minutes of wall time", s / 60.0))
        )?;
    }
    writeln!(
        r,
        "Each claim of the paper is set beside what we measured. Verdicts: *confirmed* (the direction holds and a 95% interval or a p < 0.05 test supports it), *mixed* (the direction holds but is not significant at these seeds), *not confirmed*. With few seeds (`--quick`), most verdicts can only be mixed: run the full reproduction for 10 seeds.\n"
    )?;
    let names = ["DQN", "D3QN", "PD2QN", "PDQN", "PD3QN"];
    let groups = ["dqn", "d3qn", "pd2qn", "pdqn", "pd3qn"];
    for (env, claimed) in CLAIMS {
        let Some(c) = load(out, env) else { continue };
        writeln!(
            r,
            "## {env}: the six algorithms (the paper's Tables {} and Figure {})\n",
            if env == "maze" { "6-7" } else { "4-5" },
            if env == "maze" { 4 } else { 2 }
        )?;
        writeln!(r, "![learning curves]({env}/curves.png)\n")?;
        r.push_str(&c.to_markdown());
        writeln!(r, "\n| claim | measured | verdict |\n|---|---|---|")?;
        for k in 0..5 {
            let (text, verdict) = faster_verdict(&c, groups[k]);
            writeln!(r, "| IPD3QN converges faster than {} | {text} | {verdict} |", names[k])?;
        }
        for k in 0..5 {
            let (text, verdict) = stability_verdict(&c, groups[k], claimed[k]);
            writeln!(
                r,
                "| IPD3QN's stability std is {}% lower than {}'s | {text} | {verdict} |",
                claimed[k], names[k]
            )?;
        }
        writeln!(r)?;
    }
    writeln!(r, "## Hyperparameter sensitivity of IPD3QN (the paper's Figure 3)\n")?;
    writeln!(
        r,
        "The paper's values are not in its text; ours bracket the defaults. Its qualitative claims: a lower learning rate is more stable; a larger discount factor converges faster; a smaller soft-update coefficient is more stable.\n"
    )?;
    for env in ["cartpole", "mountaincar"] {
        for short in ["lr", "gamma", "tau"] {
            let sub = format!("sweeps/{env}-{short}");
            let Some(c) = load(out, &sub) else { continue };
            writeln!(r, "### {env}, {short}\n\n![]({sub}/curves.png)\n")?;
            r.push_str(&c.to_markdown());
            let (first, last) = (c.groups.first(), c.groups.last());
            if let (Some(a), Some(b)) = (first, last) {
                let (claim, holds) = match short {
                    "gamma" => {
                        let (x, y) = (
                            a.convergence_episode.map(|e| e.median),
                            b.convergence_episode.map(|e| e.median),
                        );
                        (
                            format!(
                                "larger gamma converges faster: median convergence episode {} at {} vs {} at {}",
                                fmt(x),
                                a.label,
                                fmt(y),
                                b.label
                            ),
                            matches!((x, y), (Some(x), Some(y)) if y < x),
                        )
                    }
                    _ => {
                        let (x, y) = (
                            a.convergence_stability.map(|e| e.mean),
                            b.convergence_stability.map(|e| e.mean),
                        );
                        (
                            format!(
                                "smaller {short} is more stable: stability std {} at {} vs {} at {}{}",
                                fmt(x),
                                a.label,
                                fmt(y),
                                b.label,
                                if x.is_none() || y.is_none() {
                                    " (n/a: never converged)"
                                } else {
                                    ""
                                }
                            ),
                            // Only the smaller value converging agrees with the claim too.
                            matches!((x, y), (Some(x), Some(y)) if x < y) || matches!((x, y), (Some(_), None)),
                        )
                    }
                };
                writeln!(
                    r,
                    "\nClaim: {claim}. Verdict: {}.\n",
                    if holds {
                        "holds between the extreme values (not a significance test)"
                    } else {
                        "not confirmed"
                    }
                )?;
            }
        }
    }
    if let Ok(text) = std::fs::read_to_string(out.join("maze-path").join("path.json")) {
        let p: ipd3qn::path_planning::PlannedPath = serde_json::from_str(&text)?;
        writeln!(
            r,
            "## USV path planning (the paper's Figure 1)\n\n![planned path](maze-path/path.png)\n"
        )?;
        writeln!(
            r,
            "IPD3QN's greedy path on the default chart (seed 0): reached the goal: {}; length {} against the shortest {}; optimality {:.3}; end: {:?}. The paper claims the USV plans the optimal path: {}.\n",
            p.reached_goal,
            p.length,
            p.shortest_length,
            p.optimality,
            p.end_reason,
            if p.optimality == 1.0 {
                "confirmed for this seed"
            } else {
                "not confirmed for this seed"
            }
        )?;
    }
    atomic_write(&out.join("REPORT.md"), r.as_bytes())?;
    Ok(())
}

fn fmt(v: Option<f64>) -> String {
    v.map_or("n/a".into(), |v| format!("{v:.3}"))
}
