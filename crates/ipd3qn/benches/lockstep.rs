//! `train.envs`/`train.threads` on the vessel (the shipped general config: generated island
//! charts, random currents with vortices): env steps per second with T = 1 and T = 2
//! threads, measured in interleaved rounds (T = 1, T = 2, T = 1, ...) so that a slow minute
//! of a shared machine slows both alike; the figures are medians over the rounds.
//!
//! Two loads:
//! - `rollout`: acting and stepping only (no learn step: `train_every` beyond the run),
//!   the part the threads split;
//! - `training`: as configured, one learn step per env step on the main thread.
//!
//! `cargo bench -p ipd3qn --bench lockstep [-- ROUNDS EPISODES ENVS]`

use std::path::PathBuf;
use std::time::Instant;

use ipd3qn::config::{ConfigSource, Overrides, Plan};
use ipd3qn::train::Trainer;

fn plan(envs: usize, episodes: usize, learn: bool) -> Plan {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let source = ConfigSource::load(Some(&root.join("configs/usv-general.toml")), None).unwrap();
    let mut sets = vec![
        format!("train.episodes={episodes}"),
        format!("train.envs={envs}"),
        "convergence.window=1".to_string(),
    ];
    if !learn {
        sets.push("agent.train_every=100000000".to_string());
    }
    let overrides = Overrides {
        sets,
        ..Overrides::default()
    };
    Plan::resolve(&source, &overrides).unwrap()
}

/// Env steps per second of one run of `plan` on `threads` threads.
fn rate(plan: &Plan, threads: usize) -> (f64, u64) {
    let mut plan = plan.clone();
    plan.train.threads = threads;
    let mut t = Trainer::new(&plan, "bench").unwrap();
    let start = Instant::now();
    t.run(&mut |_| {}).unwrap();
    (t.env_steps() as f64 / start.elapsed().as_secs_f64(), t.env_steps())
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let rounds = args.first().copied().unwrap_or(5);
    let episodes = args.get(1).copied().unwrap_or(200);
    let envs = args.get(2).copied().unwrap_or(8);
    // 1: rollout only, 2: training only (for a profiler).
    let only = args.get(3).copied().unwrap_or(0);
    println!("lockstep on the vessel: {envs} envs, {episodes} episodes a run, {rounds} interleaved rounds");
    for (k, (name, learn)) in [("rollout", false), ("training", true)].into_iter().enumerate() {
        if only != 0 && only != k + 1 {
            continue;
        }
        let plan = plan(envs, episodes, learn);
        let (mut one, mut two, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
        let mut steps = 0;
        for _ in 0..rounds {
            let (a, s1) = rate(&plan, 1);
            let (b, s2) = rate(&plan, 2);
            // The same run on both: the thread count changes nothing but the speed.
            assert_eq!(s1, s2, "T = 1 and T = 2 stepped differently");
            steps = s1;
            one.push(a);
            two.push(b);
            ratios.push(b / a);
        }
        println!(
            "{name:>8}: {steps} env steps a run; T=1 {:.0} steps/s, T=2 {:.0} steps/s, T=2/T=1 {:.2}x (median of per-round ratios; min {:.2}, max {:.2})",
            median(one),
            median(two),
            median(ratios.clone()),
            ratios.iter().copied().fold(f64::INFINITY, f64::min),
            ratios.iter().copied().fold(0.0, f64::max),
        );
    }
}
