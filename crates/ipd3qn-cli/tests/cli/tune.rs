//! `ipd3qn tune`: equal-budget studies, their shards and report.

use std::path::Path;

use crate::common::*;

#[test]
fn tune_gives_every_algorithm_the_same_points_and_fresh_final_seeds() {
    let dir = temp_dir("tune");
    let o = tune(&dir, "3", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("tune.json")).unwrap()).unwrap();
    assert_eq!(info["points"].as_array().unwrap().len(), 3);
    let csv = std::fs::read_to_string(dir.join("tuning.csv")).unwrap();
    let mut reader = csv.lines().skip(1).map(|l| l.to_string()).collect::<Vec<_>>();
    reader.sort();
    // The same sampled lr, gamma and hidden for DQN and IPD3QN in each trial (their target
    // updates differ: period for DQN's hard update, tau for IPD3QN's soft one).
    let plans = |algo: &str, trial: usize| -> toml::Table {
        let p = dir.join(format!("search/{algo}/trial-{trial}/seed-0/plan.toml"));
        toml::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    for t in 0..3 {
        let (a, b) = (plans("dqn", t), plans("ipd3qn", t));
        for key in ["lr", "gamma", "hidden", "batch_size"] {
            assert_eq!(a["agent"][key], b["agent"][key], "trial {t}: agent.{key}");
        }
        let point = &info["points"][t];
        assert_eq!(a["agent"]["lr"].as_float(), point["agent.lr"].as_f64());
        assert_eq!(a["agent"]["target_update"]["kind"].as_str(), Some("hard"));
        assert_eq!(
            a["agent"]["target_update"]["period"].as_integer(),
            point["agent.target_update.period"].as_i64()
        );
        assert_eq!(
            b["agent"]["target_update"]["tau"].as_float(),
            point["agent.target_update.tau"].as_f64()
        );
    }
    let seeds = |phase: &str| -> std::collections::BTreeSet<u64> {
        reader
            .iter()
            .filter(|l| l.starts_with(phase))
            .map(|l| l.split(',').nth(3).unwrap().parse().unwrap())
            .collect()
    };
    assert_eq!(seeds("search"), [0, 1].into());
    assert_eq!(
        seeds("final"),
        [2, 3, 4, 5, 6].into(),
        "fresh seeds, never the search's"
    );
    assert_eq!(reader.len(), 2 * 3 * 2 + 2 * 5, "a row per (algorithm, trial, seed)");
    for file in ["TUNING.md", "spread.png", "final/comparison.json"] {
        assert!(dir.join(file).is_file(), "{file}");
    }
    let md = std::fs::read_to_string(dir.join("TUNING.md")).unwrap();
    assert!(
        md.contains("## The paper's claims at the tuned settings") && md.contains("IPD3QN converges faster than DQN")
    );
    // A choice of lists is plotted at its index, and the axis says which index is which.
    let svg = std::fs::read_to_string(dir.join("spread.svg")).unwrap();
    assert!(
        svg.contains("agent.hidden (0 = [20], 1 = [64], 2 = [64, 64])"),
        "{}",
        &svg[..300]
    );

    // Interrupted: runs of both phases lost; the same command finishes them, to the same report.
    for run in [
        "search/dqn/trial-1/seed-1",
        "search/ipd3qn/trial-2/seed-0",
        "final/ipd3qn/seed-4",
    ] {
        std::fs::remove_dir_all(dir.join(run)).unwrap();
    }
    let o = tune(&dir, "3", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("(already done)"));
    assert_eq!(std::fs::read_to_string(dir.join("TUNING.md")).unwrap(), md);
}

#[test]
fn tune_refuses_bad_spaces_and_flags() {
    let dir = temp_dir("tune-bad");
    let space = write_map(&dir, "space.toml", "\"agent.lr\" = { log_uniform = [-1.0, 0.1] }\n");
    let out = dir.join("out").display().to_string();
    let o = ipd3qn(&["tune", "--env", "maze", "--space", &space, "--out", &out]);
    assert_bad_input(&o, &["space.toml:1:1", "LOW > 0", "help:"]);
    let space = write_map(&dir, "space2.toml", "\"agent.batch_size\" = { choice = [0] }\n");
    let o = ipd3qn(&[
        "tune", "--env", "maze", "--space", &space, "--trials", "1", "--out", &out,
    ]);
    assert_bad_input(&o, &["trial 0 (agent.batch_size=0)", "batch_size"]);
    assert!(!dir.join("out").exists(), "nothing written on bad input");
}

#[test]
fn tune_with_the_greedy_objective_chooses_by_the_greedy_evaluations() {
    let dir = temp_dir("tune-greedy");
    // A low M so that runs converge within 80 episodes, where the two curves disagree.
    let o = tune(
        &dir,
        "5",
        &[
            "--objective",
            "greedy",
            "--episodes",
            "80",
            "--set",
            "convergence.threshold=20",
            "--set",
            "convergence.window=10",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("tune.json")).unwrap()).unwrap();
    assert_eq!(info["objective"], "greedy");
    let md = std::fs::read_to_string(dir.join("TUNING.md")).unwrap();
    assert!(
        md.contains("(`--objective greedy`)") && md.contains("convergence episode on the greedy policy's evaluations"),
        "{md}"
    );
    // The best trial of each algorithm is the one of least mean greedy convergence episode
    // (never = 81), ties to the higher greedy final score, then the first trial.
    let mut reader = csv::Reader::from_path(dir.join("tuning.csv")).unwrap();
    let header = reader.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    let best_by = |algo: &str, conv_col: &str, score_col: &str| -> usize {
        let mut by_trial = [(0.0, 0.0); 5];
        for r in rows
            .iter()
            .filter(|r| &r[col("phase")] == "search" && &r[col("algo")] == algo)
        {
            let t: usize = r[col("trial")].parse().unwrap();
            let conv: f64 = r[col(conv_col)].parse().unwrap_or(81.0);
            let score: f64 = r[col(score_col)].parse().expect("a score on every row");
            by_trial[t].0 += conv / 2.0;
            by_trial[t].1 += score / 2.0;
        }
        (0..5)
            .min_by(|&a, &b| {
                by_trial[a]
                    .0
                    .total_cmp(&by_trial[b].0)
                    .then(by_trial[b].1.total_cmp(&by_trial[a].1))
                    .then(a.cmp(&b))
            })
            .unwrap()
    };
    let mut disagree = 0;
    for algo in ["dqn", "ipd3qn"] {
        let expected = best_by(algo, "greedy_convergence_episode", "greedy_final_mean_score");
        disagree += usize::from(expected != best_by(algo, "convergence_episode", "final_mean_score"));
        let finals: Vec<usize> = rows
            .iter()
            .filter(|r| &r[col("phase")] == "final" && &r[col("algo")] == algo)
            .map(|r| r[col("trial")].parse().unwrap())
            .collect();
        assert_eq!(finals, vec![expected; 5], "{algo}");
    }
    assert!(
        disagree > 0,
        "the training objective would choose the same points here: no test of the choice"
    );

    // A plan without greedy evaluations cannot be tuned on them: exit 2, nothing written.
    let out = dir.join("none");
    let o = tune(&out, "2", &["--objective", "greedy", "--set", "train.eval_every=0"]);
    assert_bad_input(&o, &["--objective greedy", "train.eval_every = 0", "help:"]);
    assert!(!out.exists(), "nothing written on bad input");
    let o = tune(&out, "2", &["--objective", "fastest"]);
    assert_bad_input(&o, &["unknown objective \"fastest\"", "training", "greedy"]);
}

#[test]
fn tune_shards_merge_to_the_unsharded_study() {
    let dir = temp_dir("tune-shards");
    let run = |out: &Path, extra: &[&str]| {
        let o = tune(out, "2", extra);
        assert!(o.status.success(), "{}", stderr(&o));
    };
    let (parts, whole) = (dir.join("parts"), dir.join("whole"));
    run(&parts, &["--shard", "1/3"]);
    let o = ipd3qn(&["merge", &parts.display().to_string()]);
    assert_eq!(o.status.code(), Some(1), "shards 0 and 2 are missing: {}", stderr(&o));
    run(&parts, &["--shard", "0/3"]);
    run(&parts, &["--shard", "2/3"]);
    assert!(!parts.join("TUNING.md").exists(), "no shard writes the report");
    // The merge runs the final phase only: the search runs the shards made stay as they are.
    let search = mtimes(&parts, "summary.json");
    assert_eq!(search.len(), 2 * 2 * 2, "2 algorithms x 2 points x 2 seeds: {search:?}");
    let o = ipd3qn(&["merge", &parts.display().to_string()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let after = mtimes(&parts, "summary.json");
    for (path, t) in &search {
        assert_eq!(
            after.get(path),
            Some(t),
            "{}: the merge retrained a search run",
            path.display()
        );
    }
    assert_eq!(after.len(), search.len() + 2 * 5, "and the 2 x 5 final runs");
    run(&whole, &[]);
    assert_eq!(
        std::fs::read_to_string(parts.join("TUNING.md")).unwrap(),
        std::fs::read_to_string(whole.join("TUNING.md")).unwrap()
    );
    assert_eq!(
        csv_without(&parts.join("tuning.csv"), &[]),
        csv_without(&whole.join("tuning.csv"), &[])
    );
}
