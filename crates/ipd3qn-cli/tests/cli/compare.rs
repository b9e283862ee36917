//! `ipd3qn compare`: tables and figures, agreement with the runs, bad input before writing.

use std::path::Path;

use crate::common::*;

#[test]
fn compare_writes_every_file_and_agrees_with_the_runs() {
    let dir = temp_dir("compare");
    let out = dir.join("cmp");
    let o = tiny_compare(&out, "2");
    assert!(o.status.success(), "{}", stderr(&o));
    for f in [
        "experiment.json",
        "comparison.json",
        "comparison.csv",
        "comparison.md",
        "curves.png",
        "curves.svg",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    assert!(is_png(&out.join("curves.png")));
    assert!(
        std::fs::read_to_string(out.join("curves.svg"))
            .unwrap()
            .contains("<svg")
    );
    let cmp: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("comparison.json")).unwrap()).unwrap();
    let groups = cmp["groups"].as_array().unwrap();
    assert_eq!(groups.len(), 2);
    assert_eq!(groups[0]["group"], "dqn");
    for g in groups {
        assert_eq!(g["runs"], 2);
        for s in g["per_seed"].as_array().unwrap() {
            let run = out
                .join(g["group"].as_str().unwrap())
                .join(format!("seed-{}", s["seed"]));
            let summary: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
            assert_eq!(s["convergence_episode"], summary["convergence_episode"]);
            assert_eq!(s["convergence_stability"], summary["convergence_stability"]);
            assert_eq!(s["env_steps"], summary["env_steps"]);
        }
    }
    assert_eq!(cmp["versus"][0]["baseline"], "dqn");
    let csv = std::fs::read_to_string(out.join("comparison.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3);
    assert!(
        std::fs::read_to_string(out.join("comparison.md"))
            .unwrap()
            .contains("| IPD3QN |")
    );

    // plot rebuilds the tables and figures from the CSVs, without training.
    let before = std::fs::metadata(out.join("dqn/seed-0/episodes.csv"))
        .unwrap()
        .modified()
        .unwrap();
    for f in [
        "comparison.json",
        "comparison.csv",
        "comparison.md",
        "curves.png",
        "curves.svg",
    ] {
        std::fs::remove_file(out.join(f)).unwrap();
    }
    let p = ipd3qn(&["plot", &out.display().to_string()]);
    assert!(p.status.success(), "{}", stderr(&p));
    assert!(is_png(&out.join("curves.png")));
    assert_eq!(std::fs::read_to_string(out.join("comparison.csv")).unwrap(), csv);
    assert_eq!(
        std::fs::metadata(out.join("dqn/seed-0/episodes.csv"))
            .unwrap()
            .modified()
            .unwrap(),
        before
    );

    // Resume: only the run whose summary is gone is run again.
    std::fs::remove_file(out.join("ipd3qn/seed-1/summary.json")).unwrap();
    let r = tiny_compare(&out, "2");
    assert!(r.status.success(), "{}", stderr(&r));
    let err = stderr(&r);
    assert_eq!(err.matches("(already done)").count(), 3, "{err}");
    assert!(out.join("ipd3qn/seed-1/summary.json").is_file());
    assert_eq!(std::fs::read_to_string(out.join("comparison.csv")).unwrap(), csv);
    assert_eq!(
        std::fs::metadata(out.join("dqn/seed-0/episodes.csv"))
            .unwrap()
            .modified()
            .unwrap(),
        before
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_diverging_run_is_reported_and_the_experiment_goes_on() {
    let dir = temp_dir("diverge");
    let out = dir.join("d");
    let o = ipd3qn(&[
        "compare",
        "--env",
        "mountaincar",
        "--algos",
        "dqn",
        "--seeds",
        "2",
        "--episodes",
        "50",
        "--set",
        "agent.lr=1e30",
        "--out",
        &out.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("FAILED: run mountaincar/dqn/seed-0: the TD loss became"),
        "{}",
        stderr(&o)
    );
    assert!(out.join("dqn/seed-0/failure.json").is_file());
    let cmp: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("comparison.json")).unwrap()).unwrap();
    assert_eq!(cmp["groups"][0]["failed"].as_array().unwrap().len(), 2);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn compare_labels_an_algorithm_whose_switch_a_set_changed() {
    let dir = temp_dir("relabel");
    let out = dir.join("cmp");
    let o = tiny_compare_with(&out, "2", &["--set", "agent.double_q=true"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let c: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("comparison.json")).unwrap()).unwrap();
    let labels: Vec<&str> = c["groups"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| g["label"].as_str().unwrap())
        .collect();
    // DQN with a double-Q target is no longer the paper's DQN; IPD3QN has one already.
    assert_eq!(labels, ["DQN (agent.double_q changed)", "IPD3QN"]);
    let md = std::fs::read_to_string(out.join("comparison.md")).unwrap();
    assert!(md.contains("| DQN (agent.double_q changed) |"), "{md}");
    let plan = std::fs::read_to_string(out.join("dqn/seed-0/plan.toml")).unwrap();
    assert!(plan.contains("algo = \"custom\""), "{plan}");
}

#[test]
fn compare_measures_definition_1_on_the_greedy_policy_too() {
    let dir = temp_dir("greedy");
    let out = dir.join("cmp");
    assert!(tiny_compare(&out, "2").status.success());
    let md = std::fs::read_to_string(out.join("comparison.md")).unwrap();
    assert!(md.contains("As the paper measures (training episodes"), "{md}");
    // window N = 10 episodes, one evaluation every 5: a window of 2 evaluations.
    assert!(
        md.contains("Greedy policy") && md.contains("last 2 evaluations, spanning 10 episodes"),
        "{md}"
    );
    // Two seeds: no interval anywhere.
    assert!(md.contains("n/a (k < 5)"), "{md}");
    let headers = md.matches(" [95% CI]").count();
    assert_eq!(
        md.matches(" [").count(),
        md.matches(" [n/a (k < 5)]").count() + headers,
        "{md}"
    );
    let c: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("comparison.json")).unwrap()).unwrap();
    for g in c["groups"].as_array().unwrap() {
        assert_eq!(g["greedy"]["runs"], 2);
        assert!(g["training"]["convergence_episode"]["ci_low"].is_null());
        for s in g["per_seed"].as_array().unwrap() {
            let summary: serde_json::Value = serde_json::from_str(
                &std::fs::read_to_string(
                    out.join(g["group"].as_str().unwrap())
                        .join(format!("seed-{}/summary.json", s["seed"])),
                )
                .unwrap(),
            )
            .unwrap();
            assert_eq!(
                s["greedy_convergence_episode"],
                summary["greedy"]["convergence_episode"]
            );
        }
    }
    assert!(is_png(&out.join("curves-greedy.png")));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_three_seed_report_tests_no_stability_claim() {
    let dir = temp_dir("report");
    let out = dir.join("results");
    let o = ipd3qn(&[
        "compare",
        "--env",
        "maze",
        "--seeds",
        "3",
        "--episodes",
        "120",
        "--out",
        &out.join("maze").display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::write(
        out.join("reproduce.json"),
        r#"{"seeds": 3, "quick": true, "jobs": 2, "wall_seconds": null, "command": "ipd3qn reproduce --quick"}"#,
    )
    .unwrap();
    let o = ipd3qn(&["plot", &out.display().to_string()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let report = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    for word in [
        "*confirmed*",
        "*mixed*",
        "*not confirmed*",
        "*contradicted*",
        "*untestable*",
    ] {
        assert!(report.contains(word), "{word} is not defined");
    }
    assert!(report.contains("`--quick` (3 seeds) cannot test stability claims"));
    let rows: Vec<&str> = report.lines().filter(|l| l.contains("% lower than")).collect();
    assert_eq!(rows.len(), 5);
    for row in rows {
        let cells: Vec<&str> = row.split(" | ").collect();
        // Training and greedy verdicts.
        assert_eq!(cells[2], "untestable", "{row}");
        assert_eq!(cells[4].trim_end_matches(" |"), "untestable", "{row}");
    }
    // The summary counts the five stability claims of each measure as untestable.
    assert!(
        report
            .contains("| maze | stability std lower | as the paper measures (training episodes) | 0 | 0 | 0 | 0 | 5 |"),
        "{report}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_gemm_sized_net_trains_bit_identically_across_runs_and_jobs() {
    // 64-128-128-4 on the one-hot 8x8 chart: its larger layers run through the GEMM.
    let dir = temp_dir("gemm-determinism");
    let run = |out: &Path, jobs: &str| {
        let o = ipd3qn(&[
            "compare",
            "--env",
            "maze",
            "--encoding",
            "onehot",
            "--set",
            "agent.hidden=[128,128]",
            "--algos",
            "dqn,ipd3qn",
            "--seeds",
            "2",
            "--episodes",
            "60",
            "--set",
            "convergence.window=10",
            "--jobs",
            jobs,
            "--out",
            &out.display().to_string(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
    };
    let (a, b) = (dir.join("a"), dir.join("b"));
    run(&a, "1");
    run(&b, "2");
    for group in ["dqn", "ipd3qn"] {
        for seed in 0..2 {
            let run = format!("{group}/seed-{seed}");
            let model = |d: &Path| std::fs::read(d.join(&run).join("model.safetensors")).unwrap();
            assert_eq!(model(&a), model(&b), "{run}: model bytes differ");
            let csv = |d: &Path| strip_wall_time(&std::fs::read_to_string(d.join(&run).join("episodes.csv")).unwrap());
            assert_eq!(csv(&a), csv(&b), "{run}");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn experiment_commands_reject_bad_input_before_writing() {
    let dir = temp_dir("exp-bad");
    let out = dir.join("out");
    let o = out.display().to_string();
    let walled = write_map(&dir, "walled.txt", "S#.\n##.\n..G\n");
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            vec!["compare", "--env", "maze", "--algos", "dqn,rainbow"],
            vec!["unknown algorithm \"rainbow\""],
        ),
        (
            vec!["compare", "--env", "maze", "--set", "agent.sampling.alpha=2"],
            vec!["alpha is 2"],
        ),
        (
            vec!["compare", "--env", "maze", "--map", &walled],
            vec!["cannot be reached"],
        ),
        (
            vec!["sweep", "--env", "maze", "--param", "agent.nope=1,2"],
            vec!["--set agent.nope=1", "unknown field `nope`"],
        ),
        (
            vec!["sweep", "--env", "maze", "--param", "agent.lr=-1,0.1"],
            vec!["learning rate is -1"],
        ),
        (vec!["compare", "--env", "maze", "--frobnicate"], vec!["--frobnicate"]),
        (
            vec!["path-bench", "--maps", "no/such/chart.txt"],
            vec!["no/such/chart.txt: no such file"],
        ),
    ];
    for (args, needles) in &cases {
        let mut all = args.clone();
        all.extend(["--out", &o]);
        assert_bad_input(&ipd3qn(&all), needles);
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
    assert_bad_input(&ipd3qn(&["plot", &dir.display().to_string()]), &["no experiment.json"]);
    // A truncated model file.
    let trained = dir.join("t");
    assert!(
        ipd3qn(&[
            "train",
            "--env",
            "maze",
            "--algo",
            "dqn",
            "--episodes",
            "50",
            "--out",
            &trained.display().to_string()
        ])
        .status
        .success()
    );
    let bytes = std::fs::read(trained.join("model.safetensors")).unwrap();
    let cut = dir.join("cut.safetensors");
    std::fs::write(&cut, &bytes[..bytes.len() - 100]).unwrap();
    assert_bad_input(
        &ipd3qn(&[
            "plan",
            "--map",
            "maps/default-8x8.txt",
            "--model",
            &cut.display().to_string(),
            "--out",
            &o,
        ]),
        &["cut.safetensors"],
    );
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}
