//! `ipd3qn usv-bench`: the vessel planners on held-out pairs.

use std::path::Path;

use crate::common::*;

#[test]
fn usv_bench_writes_one_table_and_does_not_depend_on_the_threads() {
    let dir = temp_dir("usv-bench");
    let run = |jobs: &str, out: &str| {
        ipd3qn(&[
            "usv-bench",
            "--map",
            "maps/random-32-32-20.map",
            "--set",
            "env.cell_m=1000",
            "--set",
            "env.decision_s=32",
            "--set",
            "agent.learning_starts=100",
            "--set",
            "convergence.window=10",
            "--episodes",
            "30",
            "--seeds",
            "2",
            "--pairs",
            "4",
            "--validation-pairs",
            "2",
            "--jobs",
            jobs,
            "--out",
            out,
        ])
    };
    let (a, b) = (dir.join("a"), dir.join("b"));
    let out = run("1", a.to_str().unwrap());
    assert!(out.status.success(), "{}", stderr(&out));
    let out = run("2", b.to_str().unwrap());
    assert!(out.status.success(), "{}", stderr(&out));
    let rows = std::fs::read_to_string(a.join("pairs.csv")).unwrap();
    assert_eq!(rows, std::fs::read_to_string(b.join("pairs.csv")).unwrap());
    // A header, and per pair: 2 learned runs, LOS, least-time and the search.
    assert_eq!(rows.lines().count(), 1 + 4 * 5);
    let table = std::fs::read_to_string(a.join("USV-BENCH.md")).unwrap();
    for planner in ["| learned | 8 |", "| los | 4 |", "| least-time | 4 |", "| search | 4 |"] {
        assert!(table.contains(planner), "{planner} in {table}");
    }
    // No track beats the least-time reference by more than the reference's discretisation
    // error (1%); a run that reached the goal has a time ratio, one that did not has none.
    let mut csv = csv::Reader::from_reader(rows.as_bytes());
    let header = csv.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (reached, ratio) = (col("reached_goal"), col("time_ratio"));
    for r in csv.records() {
        let r = r.unwrap();
        match (&r[reached], r[ratio].parse::<f64>()) {
            ("true", Ok(t)) => assert!(t >= 0.99, "{r:?}"),
            ("false", Err(_)) => {}
            _ => panic!("{r:?}"),
        }
    }
    // A run again reuses the trained models (same plan): none is written again.
    let models = mtimes(&a, "model.safetensors");
    assert_eq!(models.len(), 2, "{models:?}");
    let again = run("2", a.to_str().unwrap());
    assert!(again.status.success());
    assert_eq!(rows, std::fs::read_to_string(a.join("pairs.csv")).unwrap());
    assert_eq!(mtimes(&a, "model.safetensors"), models, "the models were retrained");
    // A config of another env, and a chart with too few connected pairs: clear errors, exit 2.
    let maze = ipd3qn(&[
        "usv-bench",
        "--config",
        "configs/maze.toml",
        "--out",
        dir.join("c").to_str().unwrap(),
    ]);
    assert_bad_input(&maze, &["usv-bench is for the vessel env", "maze"]);
    let tiny = ipd3qn(&[
        "usv-bench",
        "--map",
        "maps/default-8x8.txt",
        "--pairs",
        "5000",
        "--out",
        dir.join("d").to_str().unwrap(),
    ]);
    // 52 free cells give fewer than 5000 distinct ordered pairs.
    assert_bad_input(&tiny, &["start/goal pairs", "of 5000"]);
    assert!(!dir.join("d").join("pairs.csv").exists());
}

#[test]
fn usv_bench_plans_with_a_model_trained_over_generated_charts() {
    let dir = temp_dir("usv-general");
    let run = dir.join("train");
    let o = ipd3qn(&[
        "train",
        "--config",
        "configs/usv-general.toml",
        "--set",
        "train.episodes=4",
        "--set",
        "convergence.window=2",
        "--set",
        "agent.learning_starts=50",
        "--set",
        "env.max_steps=60",
        "--out",
        &run.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let model = run.join("model.safetensors").display().to_string();
    // On a chart it never saw, with the keys it was trained with; no training here.
    let bench = |out: &Path, extra: &[&str]| {
        let mut args = vec![
            "usv-bench",
            "--map",
            "maps/random-32-32-20.map",
            "--model",
            &model,
            "--set",
            "env.cell_m=1000",
            "--set",
            "env.decision_s=16",
            "--set",
            "env.goal_radius_m=500",
            "--set",
            "env.sensors.range_m=4000",
            "--set",
            "env.guidance=geodesic",
            "--set",
            "env.max_steps=60",
            "--pairs",
            "2",
            "--validation-pairs",
            "1",
            "--no-search",
            "--out",
        ];
        let out_s = out.display().to_string();
        args.push(&out_s);
        args.extend(extra);
        ipd3qn(&args)
    };
    let out = dir.join("bench");
    let o = bench(&out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let md = std::fs::read_to_string(out.join("USV-BENCH.md")).unwrap();
    assert!(md.contains("No training") && md.contains(&model), "{md}");
    assert!(!out.join("train").exists(), "it trained");
    let rows = std::fs::read_to_string(out.join("pairs.csv")).unwrap();
    assert_eq!(rows.lines().filter(|l| l.starts_with("learned")).count(), 2, "{rows}");
    // A model of another shape: a clear error.
    let o = bench(&dir.join("bad"), &["--set", "env.sensors.beams=8"]);
    assert_bad_input(&o, &["the model takes", "inputs"]);
    // generalize is the maze's; for this vessel model it says where to go, and writes nothing.
    let g = dir.join("generalize");
    let g_s = g.display().to_string();
    let o = ipd3qn(&[
        "generalize",
        "--model",
        &model,
        "--maps",
        "maps/random-32-32-20.map",
        "--out",
        &g_s,
    ]);
    assert_bad_input(&o, &["a model of the usv env", "ipd3qn usv-bench --map CHART --model"]);
    assert!(!g.exists());
}

#[test]
fn usv_bench_and_generalize_shards_merge_to_the_unsharded_results() {
    let dir = temp_dir("bench-shards");
    let run = |args: &[&str], out: &Path, extra: &[&str]| {
        let out = out.display().to_string();
        let mut all = args.to_vec();
        all.extend(["--out", &out]);
        all.extend_from_slice(extra);
        let o = ipd3qn(&all);
        assert!(o.status.success(), "{all:?}: {}", stderr(&o));
    };
    let usv = [
        "usv-bench",
        "--seeds",
        "2",
        "--episodes",
        "60",
        "--pairs",
        "4",
        "--validation-pairs",
        "2",
        "--no-search",
        "--jobs",
        "1",
    ];
    let generalize = [
        "generalize",
        "--model",
        "models/maze-patch-8-16-ipd3qn.safetensors",
        "--random-maps",
        "12",
        "--random-size",
        "10",
        "--maps",
        "maps/detour-8x8.txt",
    ];
    for (args, table, timings, shards) in [
        (&usv[..], "pairs.csv", &[][..], 2),
        (
            &generalize[..],
            "generalize_pairs.csv",
            &["policy_us", "astar_us"][..],
            3,
        ),
    ] {
        let (parts, whole) = (
            dir.join(format!("{}-parts", args[0])),
            dir.join(format!("{}-whole", args[0])),
        );
        for i in 0..shards {
            run(args, &parts, &["--shard", &format!("{i}/{shards}")]);
            assert!(!parts.join(table).exists(), "no shard writes the tables");
        }
        // The merge trains nothing the shards trained: their models and summaries stay.
        let trained = (mtimes(&parts, "model.safetensors"), mtimes(&parts, "summary.json"));
        let o = ipd3qn(&["merge", &parts.display().to_string()]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert_eq!(
            (mtimes(&parts, "model.safetensors"), mtimes(&parts, "summary.json")),
            trained,
            "{}: the merge retrained the shards' runs",
            args[0]
        );
        if args[0] == "usv-bench" {
            // The merged table names the bench's command, not merge's.
            let md = std::fs::read_to_string(parts.join("USV-BENCH.md")).unwrap();
            let line = md.lines().find(|l| l.starts_with("Command:")).unwrap();
            assert!(
                line.starts_with("Command: `ipd3qn usv-bench --seeds 2") && !line.contains("--shard"),
                "{line}"
            );
        }
        run(args, &whole, &[]);
        assert_eq!(
            csv_without(&parts.join(table), timings),
            csv_without(&whole.join(table), timings),
            "{table}"
        );
    }
    let o = ipd3qn(&[
        "usv-bench",
        "--model",
        "x.safetensors",
        "--shard",
        "0/2",
        "--out",
        &dir.display().to_string(),
    ]);
    assert_bad_input(&o, &["--model trains nothing"]);
}
