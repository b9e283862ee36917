//! Runs the real `ipd3qn` binary: exit codes, messages, and the trace output's exactness.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn ipd3qn(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ipd3qn"))
        .args(args)
        .current_dir(root())
        .output()
        .unwrap()
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn fixture(name: &str) -> String {
    root()
        .join("crates/ipd3qn/tests/fixtures")
        .join(name)
        .display()
        .to_string()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Exit code 2, no panic, and a message that contains each of `needles`.
fn assert_bad_input(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert!(!err.contains("panicked") && !err.contains("RUST_BACKTRACE"), "{err}");
    for n in needles {
        assert!(err.contains(n), "expected {n:?} in: {err}");
    }
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ipd3qn-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write_map(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

#[test]
fn trace_reproduces_a_reference_trajectory_exactly() {
    let data: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(fixture("cartpole_public.json")).unwrap()).unwrap();
    for traj in data["trajectories"].as_array().unwrap() {
        let env = match traj["env_id"].as_str().unwrap() {
            "CartPole-v1" => "cartpole-v1",
            _ => "cartpole-v0",
        };
        let init: Vec<String> = traj["states"][0]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.to_string())
            .collect();
        let actions: Vec<String> = traj["actions"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.to_string())
            .collect();
        let out = ipd3qn(&[
            "trace",
            "--env",
            env,
            "--init",
            &init.join(","),
            "--actions",
            &actions.join(","),
        ]);
        assert!(out.status.success(), "{}", stderr(&out));
        let lines: Vec<serde_json::Value> = String::from_utf8(out.stdout)
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(lines.len(), traj["length"].as_u64().unwrap() as usize);
        for (t, line) in lines.iter().enumerate() {
            assert_eq!(line["step"], t + 1);
            assert_eq!(line["state"], traj["states"][t + 1], "step {}", t + 1);
            assert_eq!(line["observation"], traj["obs"][t + 1], "step {}", t + 1);
            assert_eq!(line["terminated"], traj["terminated"][t]);
            assert_eq!(line["truncated"], traj["truncated"][t]);
        }
    }
}

#[test]
fn trace_with_a_gymnasium_seed_reproduces_the_reset() {
    let data: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(fixture("mountaincar_public.json")).unwrap()).unwrap();
    let traj = &data["trajectories"][0];
    assert!(traj["set_state"].is_null() && traj["reset_options"].is_null());
    let seed = traj["seed_str"].as_str().unwrap();
    let out = ipd3qn(&[
        "trace",
        "--env",
        "mountaincar-v0",
        "--seed",
        seed,
        "--actions",
        &traj["actions"][0].to_string(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let line: serde_json::Value =
        serde_json::from_str(String::from_utf8(out.stdout).unwrap().lines().next().unwrap()).unwrap();
    assert_eq!(line["state"], traj["states"][1]);
}

#[test]
fn trace_accepts_negative_initial_values_both_ways() {
    let a = ipd3qn(&[
        "trace",
        "--env",
        "mountaincar-v0",
        "--init=-0.5,-0.01",
        "--actions",
        "0",
    ]);
    let b = ipd3qn(&[
        "trace",
        "--env",
        "mountaincar-v0",
        "--init",
        "-0.5,-0.01",
        "--actions",
        "0",
    ]);
    assert!(a.status.success(), "{}", stderr(&a));
    assert_eq!(a.stdout, b.stdout);
}

#[test]
fn trace_stops_after_the_terminating_step() {
    let out = ipd3qn(&[
        "trace",
        "--env",
        "cartpole-v1",
        "--init",
        "0,0,0.2094,1",
        "--actions",
        "0,0,0,0",
    ]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(text.lines().count(), 1);
    assert!(text.contains("\"terminated\":true"));
}

#[test]
fn trace_bad_input() {
    assert_bad_input(
        &ipd3qn(&["trace", "--env", "cartpole-v1", "--init", "0,0,0", "--actions", "0"]),
        &["4 values", "3 were given"],
    );
    assert_bad_input(
        &ipd3qn(&["trace", "--env", "cartpole-v1", "--init", "0,0,0,0", "--actions", "0,2"]),
        &["action 2 (item 2) is out of range", "0 to 1"],
    );
    assert_bad_input(
        &ipd3qn(&["trace", "--env", "cartpole-v1", "--init", "0,0,0,0", "--actions", "0,x"]),
        &["item 2 (\"x\")"],
    );
    assert_bad_input(
        &ipd3qn(&["trace", "--env", "cartpole-v1", "--init", "0,a,0,0", "--actions", "0"]),
        &["--init", "item 2"],
    );
    assert_bad_input(
        &ipd3qn(&["trace", "--env", "pendulum", "--actions", "0"]),
        &["unknown environment \"pendulum\"", "cartpole-v1"],
    );
    assert_bad_input(
        &ipd3qn(&["trace", "--env", "cartpole-v1", "--actions", "0"]),
        &["--init", "--seed"],
    );
    assert_bad_input(
        &ipd3qn(&[
            "trace",
            "--env",
            "cartpole",
            "--init",
            "0,0,0,0",
            "--actions",
            "0",
            "--frobnicate",
        ]),
        &["--frobnicate"],
    );
}

#[test]
fn shortest_path_prints_json() {
    let out = ipd3qn(&["shortest-path", "--map", "maps/default-8x8.txt"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["length"], 14.0);
    assert_eq!(v["path"].as_array().unwrap().len(), 15);
}

#[test]
fn shortest_path_checks_a_moving_ai_scenario_file() {
    let out = ipd3qn(&[
        "shortest-path",
        "--map",
        &fixture("random-32-32-20.map"),
        "--scen",
        &fixture("random-32-32-20-random-1.scen"),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(String::from_utf8(out.stdout).unwrap().trim(), "409 passed, 0 failed");
    // 4-way moves cannot match the 8-way optimal lengths: failures, exit code 1.
    let four = ipd3qn(&[
        "shortest-path",
        "--map",
        &fixture("random-32-32-20.map"),
        "--scen",
        &fixture("random-32-32-20-random-1.scen"),
        "--connectivity",
        "4",
    ]);
    assert_eq!(four.status.code(), Some(1));
    assert!(String::from_utf8(four.stdout).unwrap().trim().ends_with(" failed"));
}

#[test]
fn bad_maps_are_clear_errors() {
    let dir = temp_dir("maps");
    let cases: Vec<(String, Vec<&str>)> = vec![
        (
            write_map(&dir, "nostart.txt", "...\n..G\n"),
            vec!["nostart.txt: no start is given", "--start ROW,COL", "--start-lonlat"],
        ),
        (
            write_map(&dir, "twogoals.txt", "S.G\n..G\n"),
            vec!["twogoals.txt:2:3: a second goal", "exactly one goal"],
        ),
        (
            write_map(&dir, "ragged.txt", "S..\n.\n..G\n"),
            vec!["ragged.txt:2:2: this row has 1 cells", "same length"],
        ),
        (
            write_map(&dir, "unknown.txt", "S..\n.*.\n..G\n"),
            vec!["unknown.txt:2:2: unknown character '*'"],
        ),
        (
            write_map(&dir, "walled.txt", "S#.\n##.\n..G\n"),
            vec!["walled.txt:3:3: the goal", "cannot be reached"],
        ),
        (
            write_map(&dir, "empty.txt", ""),
            vec!["empty.txt: the chart has no rows"],
        ),
        (
            dir.join("missing.txt").display().to_string(),
            vec!["missing.txt: cannot read the map"],
        ),
    ];
    for (map, needles) in &cases {
        assert_bad_input(
            &ipd3qn(&["trace", "--env", "maze", "--map", map, "--actions", "0"]),
            needles,
        );
    }
    for (map, needles) in &cases[..4] {
        assert_bad_input(&ipd3qn(&["shortest-path", "--map", map]), needles);
    }
}

#[test]
fn a_100_mb_line_is_refused_quickly_and_clearly() {
    let dir = temp_dir("huge");
    let path = dir.join("huge.txt");
    let mut text = String::from("S");
    text.push_str(&".".repeat(100 * 1024 * 1024));
    text.push_str("G\n");
    std::fs::write(&path, text).unwrap();
    let out = ipd3qn(&[
        "trace",
        "--env",
        "maze",
        "--map",
        &path.display().to_string(),
        "--actions",
        "0",
    ]);
    assert_bad_input(&out, &["huge.txt", "too large"]);
    assert!(stderr(&out).len() < 1000, "the message must not echo the line");
    std::fs::remove_dir_all(&dir).unwrap();
}

fn strip_wall_time(csv: &str) -> String {
    csv.lines()
        .map(|l| l.rsplit_once(',').map_or(l, |(head, _)| head))
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn train_writes_every_file_and_is_reproducible() {
    let dir = temp_dir("train");
    let (a, b) = (dir.join("a"), dir.join("b"));
    for out in [&a, &b] {
        let o = ipd3qn(&[
            "train",
            "--env",
            "maze",
            "--algo",
            "ipd3qn",
            "--episodes",
            "60",
            "--seed",
            "4",
            "--out",
            &out.display().to_string(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(String::from_utf8_lossy(&o.stdout).contains("maze/ipd3qn/seed-4: 60 episodes"));
    }
    for file in ["plan.toml", "episodes.csv", "summary.json", "model.safetensors"] {
        assert!(a.join(file).is_file(), "{file} missing");
    }
    let csv_a = std::fs::read_to_string(a.join("episodes.csv")).unwrap();
    let csv_b = std::fs::read_to_string(b.join("episodes.csv")).unwrap();
    assert_eq!(csv_a.lines().count(), 61);
    assert!(csv_a.starts_with(
        "env,algo,seed,episode,score,shaped_return,steps,epsilon,td_loss,td_error,learn_steps,env_steps,wall_seconds\n"
    ));
    assert_eq!(strip_wall_time(&csv_a), strip_wall_time(&csv_b));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["episodes"], 60);
    assert_eq!(summary["algo"], "ipd3qn");
    // The saved plan is a config that trains the same run again.
    let c = dir.join("c");
    let o = ipd3qn(&[
        "train",
        "--config",
        &a.join("plan.toml").display().to_string(),
        "--out",
        &c.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        strip_wall_time(&std::fs::read_to_string(c.join("episodes.csv")).unwrap()),
        strip_wall_time(&csv_a)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn train_bad_input_writes_nothing() {
    let dir = temp_dir("train-bad");
    let bad_config = write_map(
        &dir,
        "bad.toml",
        "[env]\nname = \"maze\"\n\n[agent]\nlearning_rate = 0.1\n",
    );
    let walled = write_map(&dir, "walled.txt", "S#.\n##.\n..G\n");
    let out = dir.join("out");
    let o = out.display().to_string();
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            vec!["--env", "maze", "--algo", "rainbow"],
            vec!["unknown algorithm \"rainbow\""],
        ),
        (
            vec!["--config", &bad_config],
            vec!["bad.toml:5:1: unknown field `learning_rate`"],
        ),
        (
            vec!["--env", "maze", "--algo", "dqn", "--set", "agent.lr=-1"],
            vec!["--set agent.lr=-1", "learning rate is -1"],
        ),
        (
            vec![
                "--env",
                "maze",
                "--algo",
                "ipd3qn",
                "--set",
                "agent.target_update.tau=0",
            ],
            vec!["tau is 0"],
        ),
        (
            vec!["--env", "maze", "--algo", "ipd3qn", "--set", "agent.nope=1"],
            vec!["--set agent.nope=1", "unknown field `nope`"],
        ),
        (
            vec!["--env", "maze", "--algo", "ipd3qn", "--episodes", "0"],
            vec!["budget is 0"],
        ),
        (
            vec!["--env", "maze", "--algo", "ipd3qn", "--episodes", "10"],
            vec!["window N is 50", "10 episodes"],
        ),
        (
            vec!["--env", "maze", "--algo", "ipd3qn", "--map", &walled],
            vec!["cannot be reached"],
        ),
        (vec!["--algo", "ipd3qn"], vec!["--env NAME or --config FILE"]),
    ];
    for (args, needles) in &cases {
        let mut all = vec!["train"];
        all.extend(args.iter().copied());
        all.extend(["--out", &o]);
        assert_bad_input(&ipd3qn(&all), needles);
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

fn tiny_compare(out: &Path, jobs: &str) -> Output {
    tiny_compare_with(out, jobs, &[])
}

/// The tiny comparison with `extra` flags.
fn tiny_compare_with(out: &Path, jobs: &str, extra: &[&str]) -> Output {
    let out = out.display().to_string();
    let mut args = vec![
        "compare",
        "--env",
        "maze",
        "--algos",
        "dqn,ipd3qn",
        "--seeds",
        "2",
        "--episodes",
        "60",
        "--set",
        "convergence.window=10",
        "--set",
        "convergence.threshold=-5",
        "--jobs",
        jobs,
        "--out",
        &out,
    ];
    args.extend(extra);
    ipd3qn(&args)
}

fn is_png(path: &Path) -> bool {
    std::fs::read(path)
        .map(|b| b.len() > 1000 && b.starts_with(b"\x89PNG\r\n\x1a\n"))
        .unwrap_or(false)
}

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
fn parallel_and_sequential_runs_give_the_same_numbers() {
    let dir = temp_dir("jobs");
    let (one, two) = (dir.join("one"), dir.join("two"));
    assert!(tiny_compare(&one, "1").status.success());
    assert!(tiny_compare(&two, "2").status.success());
    assert_eq!(
        std::fs::read_to_string(one.join("comparison.csv")).unwrap(),
        std::fs::read_to_string(two.join("comparison.csv")).unwrap()
    );
    for run in ["dqn/seed-0", "dqn/seed-1", "ipd3qn/seed-0", "ipd3qn/seed-1"] {
        let a = std::fs::read_to_string(one.join(run).join("episodes.csv")).unwrap();
        let b = std::fs::read_to_string(two.join(run).join("episodes.csv")).unwrap();
        assert_eq!(strip_wall_time(&a), strip_wall_time(&b), "{run}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sweep_writes_one_group_per_value() {
    let dir = temp_dir("sweep");
    let out = dir.join("sw");
    let o = ipd3qn(&[
        "sweep",
        "--env",
        "maze",
        "--algo",
        "ipd3qn",
        "--param",
        "agent.lr=0.005,0.02",
        "--seeds",
        "1",
        "--episodes",
        "30",
        "--set",
        "convergence.window=10",
        "--out",
        &out.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("lr=0.005/seed-0/summary.json").is_file());
    let plan = std::fs::read_to_string(out.join("lr=0.02/seed-0/plan.toml")).unwrap();
    assert!(plan.contains("lr = 0.02"), "{plan}");
    assert!(is_png(&out.join("curves.png")));
    let md = std::fs::read_to_string(out.join("comparison.md")).unwrap();
    assert!(md.contains("| lr = 0.005 |") && md.contains("| lr = 0.02 |"), "{md}");
    assert_bad_input(
        &ipd3qn(&[
            "sweep",
            "--env",
            "maze",
            "--param",
            "agent.lr",
            "--out",
            &out.display().to_string(),
        ]),
        &["--param", "KEY=V1,V2"],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert!(
        b.starts_with(b"\x89PNG\r\n\x1a\n") && &b[12..16] == b"IHDR",
        "not a PNG"
    );
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20))
}

#[test]
fn plan_trains_plans_and_replans_from_the_saved_model() {
    let dir = temp_dir("plan");
    let (a, b) = (dir.join("a"), dir.join("b"));
    let o = ipd3qn(&[
        "plan",
        "--map",
        "maps/default-8x8.txt",
        "--episodes",
        "300",
        "--seed",
        "1",
        "--out",
        &a.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    assert_eq!(
        text.lines().take(8).filter(|l| l.len() == 8).count(),
        8,
        "the chart is printed: {text}"
    );
    for f in ["path.json", "path.png", "path.svg", "model.safetensors", "plan.toml"] {
        assert!(a.join(f).is_file(), "{f} missing");
    }
    let path: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(a.join("path.json")).unwrap()).unwrap();
    assert_eq!(path["shortest_length"], 14.0);
    for key in [
        "cells",
        "reached_goal",
        "length",
        "optimality",
        "end_reason",
        "shortest_path",
    ] {
        assert!(!path[key].is_null(), "{key}");
    }
    let model = a.join("model.safetensors").display().to_string();
    let o = ipd3qn(&[
        "plan",
        "--map",
        "maps/default-8x8.txt",
        "--model",
        &model,
        "--out",
        &b.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let again: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(b.join("path.json")).unwrap()).unwrap();
    assert_eq!(again, path, "the saved model plans the same path");
    // The figure has the chart's aspect: a 8x8 chart gives a square drawing area.
    let (w, h) = png_size(&b.join("path.png"));
    assert_eq!(w - 40, h - 130);
    assert!(std::fs::read_to_string(b.join("path.svg")).unwrap().contains("<svg"));

    // A model of another shape: a clear error, exit 2, nothing written.
    let c = dir.join("c");
    assert_bad_input(
        &ipd3qn(&[
            "plan",
            "--map",
            "maps/default-8x8.txt",
            "--model",
            &model,
            "--encoding",
            "onehot",
            "--out",
            &c.display().to_string(),
        ]),
        &["model takes 10 inputs", "needs 64 inputs"],
    );
    assert!(!c.exists());
    let junk = write_map(&dir, "junk.safetensors", "not a model");
    assert_bad_input(
        &ipd3qn(&[
            "plan",
            "--map",
            "maps/default-8x8.txt",
            "--model",
            &junk,
            "--out",
            &c.display().to_string(),
        ]),
        &["junk.safetensors", "not a safetensors file"],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn path_figures_keep_a_wide_charts_aspect() {
    let dir = temp_dir("wide");
    let map = write_map(&dir, "wide.txt", "S.......\n........\n.......G\n");
    let o = ipd3qn(&[
        "plan",
        "--map",
        &map,
        "--episodes",
        "20",
        "--out",
        &dir.join("p").display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (w, h) = png_size(&dir.join("p/path.png"));
    assert_eq!((w - 40) * 3, (h - 130) * 8);
    std::fs::remove_dir_all(&dir).unwrap();
}

fn interrupt_when(mut child: std::process::Child, ready: impl Fn() -> bool) -> Output {
    let started = std::time::Instant::now();
    while !ready() {
        assert!(started.elapsed().as_secs() < 120, "never became ready");
        if child.try_wait().unwrap().is_some() {
            panic!("finished before it could be interrupted");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    child.wait_with_output().unwrap()
}

/// Starts the CLI with SIGINT ignored, as a background job of a non-interactive shell starts
/// its children (POSIX: an asynchronous list without job control), so that the interrupt
/// tests show the CLI's handler takes SIGINT whatever disposition it inherits.
fn spawn(args: &[&str]) -> std::process::Child {
    Command::new("sh")
        .args(["-c", "trap '' INT; exec \"$0\" \"$@\"", env!("CARGO_BIN_EXE_ipd3qn")])
        .args(args)
        .current_dir(root())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

/// `compare --env ENV --algos dqn,ipd3qn --seeds 3 --episodes 60 --jobs JOBS`, then `extra`
/// and `--out OUT`: the small experiment the interrupt and fault tests share.
fn compare_args(env: &str, jobs: &str, extra: &[&str], out: &Path) -> Vec<String> {
    let head = [
        "compare",
        "--env",
        env,
        "--algos",
        "dqn,ipd3qn",
        "--seeds",
        "3",
        "--episodes",
        "60",
        "--jobs",
        jobs,
    ];
    head.iter()
        .chain(extra)
        .map(|s| s.to_string())
        .chain(["--out".to_string(), out.display().to_string()])
        .collect()
}

#[test]
fn sigint_keeps_finished_runs_and_the_rerun_equals_an_uninterrupted_experiment() {
    let dir = temp_dir("sigint");
    let (a, b) = (dir.join("a"), dir.join("b"));
    let args = |out: &Path| compare_args("mountaincar", "2", &[], out);
    let whole = ipd3qn(&args(&a).iter().map(String::as_str).collect::<Vec<_>>());
    assert!(whole.status.success(), "{}", stderr(&whole));
    let b_args = args(&b);
    let b_refs: Vec<&str> = b_args.iter().map(String::as_str).collect();
    let first_done = b.join("dqn/seed-0/summary.json");
    let out = interrupt_when(spawn(&b_refs), || first_done.is_file());
    assert_eq!(out.status.code(), Some(130), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("interrupted"));
    assert!(first_done.is_file(), "a finished run is kept");
    assert!(
        !b.join("comparison.json").exists(),
        "no tables from a partial experiment"
    );
    let rerun = ipd3qn(&b_refs);
    assert!(rerun.status.success(), "{}", stderr(&rerun));
    assert!(stderr(&rerun).contains("(already done)"));
    assert_eq!(
        std::fs::read_to_string(a.join("comparison.csv")).unwrap(),
        std::fs::read_to_string(b.join("comparison.csv")).unwrap()
    );
    for run in ["dqn/seed-0", "dqn/seed-2", "ipd3qn/seed-1", "ipd3qn/seed-2"] {
        let x = std::fs::read_to_string(a.join(run).join("episodes.csv")).unwrap();
        let y = std::fs::read_to_string(b.join(run).join("episodes.csv")).unwrap();
        assert_eq!(strip_wall_time(&x), strip_wall_time(&y), "{run}");
        assert!(!b.join(run).join("checkpoint.json").exists());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn train_stops_on_sigint_with_a_checkpoint_and_resumes_to_the_same_result() {
    let dir = temp_dir("resume");
    let (a, b) = (dir.join("a"), dir.join("b"));
    let args = |out: &Path| -> Vec<String> {
        [
            "train",
            "--env",
            "mountaincar",
            "--algo",
            "ipd3qn",
            "--episodes",
            "50",
            "--seed",
            "2",
            "--out",
        ]
        .iter()
        .map(|s| s.to_string())
        .chain([out.display().to_string()])
        .collect()
    };
    let whole = ipd3qn(&args(&a).iter().map(String::as_str).collect::<Vec<_>>());
    assert!(whole.status.success(), "{}", stderr(&whole));
    let b_args = args(&b);
    let plan = b.join("plan.toml");
    let out = interrupt_when(spawn(&b_args.iter().map(String::as_str).collect::<Vec<_>>()), || {
        plan.is_file()
    });
    assert_eq!(out.status.code(), Some(130), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(b.join("checkpoint.json").is_file());
    assert!(!b.join("summary.json").exists());
    let resumed = ipd3qn(&["train", "--resume", &b.display().to_string()]);
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    assert!(!b.join("checkpoint.json").exists());
    let x = std::fs::read_to_string(a.join("episodes.csv")).unwrap();
    let y = std::fs::read_to_string(b.join("episodes.csv")).unwrap();
    assert_eq!(strip_wall_time(&x), strip_wall_time(&y));
    assert_eq!(
        std::fs::read(a.join("model.safetensors")).unwrap(),
        std::fs::read(b.join("model.safetensors")).unwrap()
    );
    assert_bad_input(
        &ipd3qn(&["train", "--resume", &a.display().to_string()]),
        &["no checkpoint.json"],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_unwritable_output_directory_is_a_clear_error() {
    let dir = temp_dir("unwritable");
    let file = write_map(&dir, "a-file", "x");
    let out = format!("{file}/out");
    assert_bad_input(
        &ipd3qn(&[
            "train",
            "--env",
            "maze",
            "--algo",
            "dqn",
            "--episodes",
            "60",
            "--out",
            &out,
        ]),
        &["a-file/out", "cannot create the output directory"],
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

#[test]
fn checkpoint_every_writes_checkpoints_that_resume_to_the_same_result() {
    let dir = temp_dir("ckpt-every");
    let (a, b) = (dir.join("a"), dir.join("b"));
    let base = [
        "train",
        "--env",
        "mountaincar",
        "--algo",
        "pd3qn",
        "--episodes",
        "50",
        "--seed",
        "5",
        "--checkpoint-every",
        "2",
        "--out",
    ];
    let mut args_a: Vec<String> = base.iter().map(|s| s.to_string()).collect();
    args_a.push(a.display().to_string());
    let whole = ipd3qn(&args_a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(whole.status.success(), "{}", stderr(&whole));
    assert!(
        !a.join("checkpoint.json").exists(),
        "a finished run leaves no stale checkpoint"
    );
    let mut args_b: Vec<String> = base.iter().map(|s| s.to_string()).collect();
    args_b.push(b.display().to_string());
    let checkpoint = b.join("checkpoint.json");
    let out = interrupt_when(spawn(&args_b.iter().map(String::as_str).collect::<Vec<_>>()), || {
        checkpoint.is_file()
    });
    assert_eq!(out.status.code(), Some(130), "{}", String::from_utf8_lossy(&out.stderr));
    let resumed = ipd3qn(&["train", "--resume", &b.display().to_string()]);
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    let x = std::fs::read_to_string(a.join("episodes.csv")).unwrap();
    let y = std::fs::read_to_string(b.join("episodes.csv")).unwrap();
    assert_eq!(strip_wall_time(&x), strip_wall_time(&y));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn trace_reset_bounds_are_gymnasiums_reset_options() {
    // A zero-width interval pins the reset: the same as setting that state by hand.
    let pinned = ipd3qn(&[
        "trace",
        "--env",
        "mountaincar-v0",
        "--seed",
        "1",
        "--reset-low=-0.5",
        "--reset-high=-0.5",
        "--actions",
        "2,2",
    ]);
    let by_hand = ipd3qn(&["trace", "--env", "mountaincar-v0", "--init=-0.5,0", "--actions", "2,2"]);
    assert!(pinned.status.success(), "{}", stderr(&pinned));
    assert_eq!(pinned.stdout, by_hand.stdout);
    // Gymnasium's own bounds given explicitly change nothing.
    let explicit = ipd3qn(&[
        "trace",
        "--env",
        "cartpole-v1",
        "--seed",
        "7",
        "--reset-low=-0.05",
        "--reset-high",
        "0.05",
        "--actions",
        "0,1",
    ]);
    let default = ipd3qn(&["trace", "--env", "cartpole-v1", "--seed", "7", "--actions", "0,1"]);
    assert_eq!(explicit.stdout, default.stdout);
    // Other bounds give another start.
    let wide = ipd3qn(&[
        "trace",
        "--env",
        "cartpole-v1",
        "--seed",
        "7",
        "--reset-low=-0.2",
        "--reset-high",
        "0.2",
        "--actions",
        "0,1",
    ]);
    assert_ne!(wide.stdout, default.stdout);
    assert_bad_input(
        &ipd3qn(&["trace", "--env", "maze", "--reset-low", "0", "--actions", "0"]),
        &["reset_bounds is for CartPole and MountainCar"],
    );
    assert_bad_input(
        &ipd3qn(&[
            "trace",
            "--env",
            "cartpole-v1",
            "--seed",
            "1",
            "--reset-low",
            "1",
            "--reset-high",
            "0",
            "--actions",
            "0",
        ]),
        &["not an interval"],
    );
}

#[test]
fn bench_reports_every_preset_and_the_prioritized_overhead() {
    let o = ipd3qn(&[
        "bench",
        "--steps",
        "1500",
        "--algos",
        "dqn,pdqn,ipd3qn",
        "--repeat",
        "3",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let rows: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rows = rows.as_array().unwrap();
    let algos: Vec<&str> = rows.iter().map(|r| r["algo"].as_str().unwrap()).collect();
    assert_eq!(algos, ["dqn", "pdqn", "ipd3qn"]);
    for r in rows {
        assert_eq!(r["env"], "cartpole");
        assert_eq!(r["rounds"], 3);
        let steps = r["steps"].as_u64().unwrap();
        let updates = r["updates"].as_u64().unwrap();
        // One update per step once learning starts.
        assert!(steps >= 1500 && updates > 0 && updates < steps, "{r}");
        let (sps, ups) = (
            r["steps_per_second"].as_f64().unwrap(),
            r["updates_per_second"].as_f64().unwrap(),
        );
        assert!(sps > 0.0 && ups > 0.0 && ups < sps, "{r}");
        let (lo, hi) = (
            r["steps_per_second_min"].as_f64().unwrap(),
            r["steps_per_second_max"].as_f64().unwrap(),
        );
        assert!(lo <= sps && sps <= hi, "{r}");
    }
    // PDQN is DQN with prioritized replay: its overhead is reported against DQN. IPD3QN has
    // no preset that differs from it in the replay alone, so it gets none.
    assert_eq!(rows[1]["uniform_twin"], "dqn");
    assert!(rows[1]["prioritized_overhead"].as_f64().unwrap().is_finite());
    assert!(rows[0].get("uniform_twin").is_none() && rows[2].get("prioritized_overhead").is_none());

    let table = ipd3qn(&["bench", "--steps", "500", "--algos", "dqn,pdqn"]);
    let text = String::from_utf8_lossy(&table.stdout);
    assert!(
        text.contains("| cartpole | pdqn |") && text.contains("vs dqn"),
        "{text}"
    );
    assert!(text.contains("(1 round)"), "{text}");
    assert_bad_input(&ipd3qn(&["bench", "--repeat", "0"]), &["--repeat"]);
    assert_bad_input(&ipd3qn(&["bench", "--steps", "0"]), &["--steps"]);
}

#[test]
fn train_without_algo_uses_the_envs_own_preset() {
    let dir = temp_dir("no-algo");
    let out = dir.join("maze");
    let o = ipd3qn(&[
        "train",
        "--env",
        "maze",
        "--episodes",
        "60",
        "--out",
        &out.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let plan = std::fs::read_to_string(out.join("plan.toml")).unwrap();
    // The maze's Eq. 19, not CartPole's Eq. 17 (a = 1.5).
    assert!(plan.starts_with("algo = \"ipd3qn\""), "{plan}");
    assert!(
        plan.contains("[agent.exploration]\nkind = \"dynamic\"\na = 1.8\n"),
        "{plan}"
    );
    // The maze evaluates its greedy policy and says so in the summary.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["greedy"]["window_evals"], 10);
    assert_eq!(summary["greedy"]["eval_every"], 5);
    assert_eq!(
        std::fs::read_to_string(out.join("evals.csv")).unwrap().lines().count(),
        13
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn train_refuses_flags_it_would_ignore() {
    let dir = temp_dir("train-flags");
    let out = dir.join("out");
    let o = out.display().to_string();
    let zero = ipd3qn(&["train", "--env", "maze", "--checkpoint-every", "0", "--out", &o]);
    assert_bad_input(&zero, &["--checkpoint-every", "0"]);
    assert!(!out.exists());
    for flags in [
        vec!["--out", "elsewhere"],
        vec!["--env", "cartpole"],
        vec!["--map", "maps/detour-8x8.txt"],
        vec!["--encoding", "local"],
    ] {
        let mut args = vec!["train", "--resume", &o];
        args.extend(flags.iter().copied());
        assert_bad_input(&ipd3qn(&args), &["--resume", "cannot be used with", flags[0]]);
    }
    let v0 = ipd3qn(&[
        "train",
        "--config",
        "configs/mountaincar.toml",
        "--env",
        "mountaincar-v0",
        "--out",
        &o,
    ]);
    assert_bad_input(
        &v0,
        &[
            "configs/mountaincar.toml:",
            "convergence.threshold",
            "cannot fail",
            "help:",
        ],
    );
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_rerun_with_another_plan_does_not_reuse_the_old_runs() {
    let dir = temp_dir("stale");
    let out = dir.join("cmp");
    assert!(tiny_compare(&out, "2").status.success());
    let before = std::fs::read(out.join("dqn/seed-0/episodes.csv")).unwrap();
    let o = tiny_compare_with(&out, "2", &["--set", "agent.lr=0.005"]);
    assert_bad_input(&o, &["another plan", "agent.lr", "another --out"]);
    assert_eq!(std::fs::read(out.join("dqn/seed-0/episodes.csv")).unwrap(), before);
    // The same plan still resumes (here: finds every run done).
    let again = tiny_compare(&out, "1");
    assert!(again.status.success(), "{}", stderr(&again));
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
fn moving_ai_files_with_text_appended_are_read_as_the_reference_loaders_do() {
    let dir = temp_dir("movingai-tail");
    let citation = "\n@inproceedings{sturtevant2012benchmarks,\n  title={Benchmarks for Grid-Based Pathfinding},\n  year={2012}\n}\n";
    let map_text = std::fs::read_to_string(fixture("random-32-32-20.map")).unwrap();
    let scen_text = std::fs::read_to_string(fixture("random-32-32-20-random-1.scen")).unwrap();
    let map = write_map(&dir, "cited.map", &format!("{}{citation}", map_text.trim_end()));
    let scen = write_map(&dir, "cited.scen", &format!("{}{citation}", scen_text.trim_end()));
    let map_lines = map_text.trim_end().lines().count();
    let scen_lines = scen_text.trim_end().lines().count();
    let o = ipd3qn(&["shortest-path", "--map", &map, "--scen", &scen]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(String::from_utf8_lossy(&o.stdout).trim(), "409 passed, 0 failed");
    let err = stderr(&o);
    // One warning each, naming the file and the line where the ignored text starts.
    assert_eq!(err.matches("warning:").count(), 2, "{err}");
    assert!(err.contains(&format!("{map}:{}: ignored", map_lines + 1)), "{err}");
    assert!(err.contains(&format!("{scen}:{}: ignored", scen_lines + 1)), "{err}");
    // A malformed line followed by more problems stays an error.
    let mut lines: Vec<&str> = scen_text.lines().collect();
    lines.insert(5, "not a problem");
    let broken = write_map(&dir, "broken.scen", &lines.join("\n"));
    let o = ipd3qn(&["shortest-path", "--map", &map, "--scen", &broken]);
    assert_bad_input(&o, &[&format!("{broken}:6:1"), "expected 9"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bench_measures_any_plan_and_the_update_alone() {
    // Any env, encoding and net, as train takes them.
    let o = ipd3qn(&[
        "bench",
        "--env",
        "maze",
        "--encoding",
        "onehot",
        "--set",
        "agent.hidden=[16,8]",
        "--steps",
        "600",
        "--algos",
        "dqn",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let rows: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(rows[0]["env"], "maze");
    assert!(rows[0]["steps"].as_u64().unwrap() >= 600);
    // The update alone, for each preset's switches.
    let o = ipd3qn(&[
        "bench",
        "--update-only",
        "--shape",
        "12,16,16,3",
        "--batch",
        "8",
        "--updates",
        "50",
        "--algos",
        "d3qn,pd3qn",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let rows: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for r in rows {
        assert_eq!(
            (r["steps"].as_u64(), r["updates"].as_u64()),
            (Some(50), Some(50)),
            "{r}"
        );
        assert!(r["updates_per_second"].as_f64().unwrap() > 0.0);
    }
    assert_eq!(rows[1]["uniform_twin"], "d3qn");
    let table = ipd3qn(&[
        "bench",
        "--update-only",
        "--shape",
        "4,20,2",
        "--updates",
        "20",
        "--algos",
        "dqn",
    ]);
    let text = String::from_utf8_lossy(&table.stdout);
    assert!(text.contains("| 4-20-2 | 32 | dqn | 20 |"), "{text}");
    assert_bad_input(
        &ipd3qn(&["bench", "--update-only", "--shape", "64"]),
        &["--shape", "INPUT,HIDDEN...,ACTIONS"],
    );
    assert_bad_input(&ipd3qn(&["bench", "--update-only"]), &["--shape"]);
    assert_bad_input(
        &ipd3qn(&["bench", "--update-only", "--shape", "4,0,2"]),
        &["--shape", "not a positive"],
    );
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
fn trace_of_the_vessel_follows_nomoto_and_the_current() {
    // An open 40x40 chart; heading north at 10,000 m north and east with a 0.5 m/s current
    // toward east and the rudder amidships: after k decisions of decision_s seconds the
    // vessel is 7.7175 t north and 0.5 t east of its start.
    let dir = temp_dir("usv-trace");
    let mut rows = vec![".".repeat(40); 40];
    rows[39].replace_range(0..1, "S");
    rows[0].replace_range(39..40, "G");
    let map = write_map(&dir, "open.txt", &(rows.join("\n") + "\n"));
    let out = ipd3qn(&[
        "trace",
        "--env",
        "usv",
        "--map",
        &map,
        "--set",
        "env.current.speed=0.5",
        "--set",
        "env.current.direction_deg=90",
        "--set",
        "env.decision_s=10",
        "--init",
        "1000,1000,0,0,0",
        "--actions",
        "2,2,2",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let lines: Vec<serde_json::Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 3);
    for (k, line) in lines.iter().enumerate() {
        let t = 10.0 * (k + 1) as f64;
        let s: Vec<f64> = line["state"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert_eq!(s.len(), 5);
        assert!((s[0] - (1000.0 + 7.7175 * t)).abs() < 1e-6, "{s:?}");
        assert!((s[1] - (1000.0 + 0.5 * t)).abs() < 1e-6, "{s:?}");
        assert_eq!(line["terminated"], false);
    }
    // psi(T) from rest with 10 deg held: 73.03 deg (the state is in radians).
    let out = ipd3qn(&[
        "trace",
        "--env",
        "usv",
        "--map",
        &map,
        "--set",
        "env.decision_s=107.3",
        "--init-deg",
        "5000,5000,0,0,10",
        "--actions",
        "3",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let line: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let psi = line["state"][2].as_f64().unwrap().to_degrees();
    assert!((psi - 73.03).abs() < 0.005, "{psi}");
    // --init takes the units the output prints (radians): a printed state, turning, fed back
    // goes on exactly as the trace it came from.
    let turning = |init_flag: &str, init: &str, actions: &str| -> Vec<Vec<f64>> {
        let o = ipd3qn(&[
            "trace",
            "--env",
            "usv",
            "--map",
            &map,
            "--set",
            "env.decision_s=20",
            init_flag,
            init,
            "--actions",
            actions,
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        String::from_utf8(o.stdout)
            .unwrap()
            .lines()
            .map(|l| {
                let v: serde_json::Value = serde_json::from_str(l).unwrap();
                v["state"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect()
            })
            .collect()
    };
    let whole = turning("--init-deg", "5000,5000,30,0.5,10", "4,4");
    assert!(whole[0][2] > 0.5 && whole[0][3].abs() > 1e-3, "turning: {:?}", whole[0]);
    let printed: Vec<String> = whole[0].iter().map(|v| format!("{v:?}")).collect();
    let resumed = turning("--init", &printed.join(","), "4");
    for i in 0..5 {
        assert!(
            (resumed[0][i] - whole[1][i]).abs() < 1e-9,
            "state[{i}]: {:?} against {:?}",
            resumed[0],
            whole[1]
        );
    }
    // Bad input: a position off the chart, a rudder beyond its limit, a vessel key on the maze.
    let off = ipd3qn(&[
        "trace",
        "--env",
        "usv",
        "--map",
        &map,
        "--init",
        "-5,10,0,0,0",
        "--actions",
        "2",
    ]);
    assert_bad_input(&off, &["off the chart", "south-west corner"]);
    let rudder = ipd3qn(&[
        "trace",
        "--env",
        "usv",
        "--map",
        &map,
        "--init",
        "500,500,0,0,50",
        "--actions",
        "2",
    ]);
    assert_bad_input(&rudder, &["rudder limit"]);
    let maze = ipd3qn(&["trace", "--env", "maze", "--set", "env.cell_m=100", "--actions", "1"]);
    assert_bad_input(&maze, &["env.cell_m", "--env usv"]);
}

#[test]
fn shortest_path_any_angle_is_between_the_line_and_the_grid_path() {
    let out = ipd3qn(&[
        "shortest-path",
        "--map",
        "maps/default-8x8.txt",
        "--any-angle",
        "--cell-m",
        "250",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["unit"], "m");
    assert!((v["length"].as_f64().unwrap() - v["length_m"].as_f64().unwrap()).abs() < 1e-9);
    let any = v["length_cells"].as_f64().unwrap();
    let grid = v["length_8way_cells"].as_f64().unwrap();
    // S (0, 0) to G (7, 7): the straight line is 7 sqrt 2.
    assert!(any >= 7.0 * 2f64.sqrt() - 1e-9 && any <= grid + 1e-9, "{v}");
    assert!((v["length_m"].as_f64().unwrap() - 250.0 * any).abs() < 1e-6);
    let w = v["waypoints"].as_array().unwrap();
    assert_eq!(w.first().unwrap(), &serde_json::json!([0.5, 0.5]));
    assert_eq!(w.last().unwrap(), &serde_json::json!([7.5, 7.5]));
    // In metres from the south-west corner: the start's centre is 7.5 cells north.
    assert_eq!(v["waypoints_m"][0], serde_json::json!([1875.0, 125.0]));
    let bad = ipd3qn(&[
        "shortest-path",
        "--map",
        "maps/default-8x8.txt",
        "--any-angle",
        "--cell-m",
        "-1",
    ]);
    assert_bad_input(&bad, &["--cell-m"]);
}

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
    // A header, and per pair: 2 learned runs, LOS and the search.
    assert_eq!(rows.lines().count(), 1 + 4 * 4);
    let table = std::fs::read_to_string(a.join("USV-BENCH.md")).unwrap();
    for planner in ["| learned | 8 |", "| los | 4 |", "| search | 4 |"] {
        assert!(table.contains(planner), "{planner} in {table}");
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
fn plan_for_the_vessel_writes_its_track() {
    let dir = temp_dir("usv-plan");
    let out = dir.join("los");
    let o = ipd3qn(&[
        "plan",
        "--env",
        "usv",
        "--planner",
        "los",
        "--set",
        "env.vessel.preset=zeefakkel",
        "--set",
        "env.decision_s=10",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("path.json")).unwrap()).unwrap();
    assert_eq!(v["reached_goal"], true, "{v}");
    assert_eq!(v["end_reason"], "goal");
    let ratio = v["length_ratio"].as_f64().unwrap();
    assert!((v["length_m"].as_f64().unwrap() / v["shortest_length_m"].as_f64().unwrap() - ratio).abs() < 1e-12);
    let track = v["trajectory"].as_array().unwrap();
    assert!(track.len() > 10);
    for key in ["north", "east", "psi", "delta"] {
        assert!(track[0][key].is_number(), "{key}");
    }
    assert!(out.join("path.png").exists() && out.join("path.svg").exists());
    // The learned planner trains first and writes the run beside the track.
    let learned = dir.join("learned");
    let o = ipd3qn(&[
        "plan",
        "--env",
        "usv",
        "--episodes",
        "20",
        "--set",
        "agent.learning_starts=50",
        "--out",
        learned.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(learned.join("path.json").exists() && learned.join("model.safetensors").exists());
    // The maze has no --planner.
    let bad = ipd3qn(&["plan", "--planner", "los", "--out", dir.join("bad").to_str().unwrap()]);
    assert_bad_input(&bad, &["--planner is for --env usv"]);
}

#[test]
fn chart_reproduces_a_shipped_coast_chart_and_refuses_bad_input_writing_nothing() {
    let dir = temp_dir("chart");
    let out = dir.join("z.txt").display().to_string();
    let o = ipd3qn(&[
        "chart",
        "--land",
        "maps/coast/zhoushan.geojson",
        "--bbox",
        "121.85,29.75,122.45,30.25",
        "--cell-m",
        "1000",
        "--out",
        &out,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("57x55 cells") && stdout.contains("land fraction 0.3486"),
        "{stdout}"
    );
    let rows = |p: &str| -> Vec<String> {
        std::fs::read_to_string(p)
            .unwrap()
            .lines()
            .filter(|l| !l.starts_with(';'))
            .map(String::from)
            .collect()
    };
    assert_eq!(
        rows(&out),
        rows(&root().join("maps/coast/zhoushan-1000m.txt").display().to_string())
    );
    // The chart it wrote is georeferenced: a lon/lat start works on it.
    let o = ipd3qn(&[
        "shortest-path",
        "--map",
        &out,
        "--start-lonlat",
        "121.86,30.24",
        "--goal-lonlat",
        "121.90,30.15",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let grid: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        grid["length_m"].as_f64().unwrap(),
        1000.0 * grid["length"].as_f64().unwrap()
    );
    assert_eq!(
        grid["path_lonlat"].as_array().unwrap().len(),
        grid["path"].as_array().unwrap().len()
    );
    // Any angle on a georeferenced chart: `length` stays in cells, the metres come beside it.
    let o = ipd3qn(&[
        "shortest-path",
        "--any-angle",
        "--map",
        &out,
        "--start-lonlat",
        "121.86,30.24",
        "--goal-lonlat",
        "121.90,30.15",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let any: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(any["unit"], "cells");
    assert_eq!(
        any["length_m"].as_f64().unwrap(),
        1000.0 * any["length"].as_f64().unwrap()
    );
    let ends = any["waypoints_lonlat"].as_array().unwrap();
    let first = [ends[0][0].as_f64().unwrap(), ends[0][1].as_f64().unwrap()];
    let georef = ipd3qn::env::GridMap::load(Path::new(&out)).unwrap().georef.unwrap();
    assert_eq!(georef.cell_of(first[0], first[1]), georef.cell_of(121.86, 30.24));
    assert!(any["length"].as_f64().unwrap() <= grid["length"].as_f64().unwrap());

    let bad = dir.join("bad.txt");
    let bad_s = bad.display().to_string();
    let not_json = write_map(&dir, "not.geojson", "{\"type\": \"FeatureCollection\",\n  oops}");
    let points = write_map(&dir, "points.geojson", r#"{"type":"Point","coordinates":[122.0,30.0]}"#);
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            vec!["--land", &not_json, "--bbox", "121.85,29.75,122.45,30.25"],
            vec!["not.geojson:2:", "not JSON"],
        ),
        (
            vec!["--land", &points, "--bbox", "121.85,29.75,122.45,30.25"],
            vec!["no Polygon or MultiPolygon"],
        ),
        (
            vec![
                "--land",
                "maps/coast/zhoushan.geojson",
                "--bbox",
                "29.75,121.85,30.25,122.45",
            ],
            vec!["look swapped", "LON0,LAT0,LON1,LAT1"],
        ),
        (
            vec!["--land", "maps/coast/zhoushan.geojson", "--bbox", "121.85,29.75,122.45"],
            vec!["four numbers"],
        ),
        (
            vec![
                "--land",
                "maps/coast/zhoushan.geojson",
                "--bbox",
                "122.45,29.75,121.85,30.25",
            ],
            vec!["west edge"],
        ),
        (
            vec!["--land", "missing.geojson", "--bbox", "121.85,29.75,122.45,30.25"],
            vec!["missing.geojson: cannot read"],
        ),
    ];
    for (args, needles) in &cases {
        let mut all = vec!["chart"];
        all.extend(args);
        all.extend(["--cell-m", "1000", "--out", &bad_s]);
        assert_bad_input(&ipd3qn(&all), needles);
        assert!(!bad.exists(), "{args:?} wrote {bad_s}");
    }
    // Too many cells a side: the message says which cell size would fit.
    let o = ipd3qn(&[
        "chart",
        "--land",
        "maps/coast/zhoushan.geojson",
        "--bbox",
        "121.85,29.75,122.45,30.25",
        "--cell-m",
        "10",
        "--out",
        &bad_s,
    ]);
    assert_bad_input(&o, &["more than 4096", "--cell-m 15"]);
    assert!(!bad.exists());
    // A bbox over open water: a warning, and the chart.
    let o = ipd3qn(&[
        "chart",
        "--land",
        "maps/coast/zhoushan.geojson",
        "--bbox",
        "123.0,29.0,123.2,29.2",
        "--cell-m",
        "1000",
        "--out",
        &out,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("has no land in it"), "{}", stderr(&o));
}

/// A LineString's positions (lon, lat) and its properties.
type GeoLine = (Vec<[f64; 2]>, serde_json::Map<String, serde_json::Value>);

/// The LineStrings of a `path.geojson`, parsed back with the `geojson` crate.
fn geojson_lines(path: &Path) -> Vec<GeoLine> {
    let text = std::fs::read_to_string(path).unwrap();
    let geojson::GeoJson::FeatureCollection(fc) = text.parse::<geojson::GeoJson>().unwrap() else {
        panic!("not a FeatureCollection: {text}")
    };
    fc.features
        .into_iter()
        .map(|f| {
            let geojson::GeometryValue::LineString { coordinates } = f.geometry.unwrap().value else {
                panic!("not a LineString")
            };
            let points = coordinates.iter().map(|p| [p.as_slice()[0], p.as_slice()[1]]).collect();
            (points, f.properties.unwrap())
        })
        .collect()
}

#[test]
fn plan_on_a_georeferenced_chart_writes_the_route_in_lonlat() {
    let chart = root().join("maps/coast/zhoushan-1000m.txt");
    let georef = ipd3qn::env::GridMap::load(&chart).unwrap().georef.unwrap();
    let (start, goal) = ((3, 2), (3, 12));
    let ll = |c| {
        let (lon, lat) = georef.cell_centre(c);
        format!("{lon},{lat}")
    };
    let close = |a: [f64; 2], b: (f64, f64)| (a[0] - b.0).abs() < 1e-9 && (a[1] - b.1).abs() < 1e-9;
    // The maze: the route from the start's centre, the shortest path from start to goal.
    let dir = temp_dir("plan-geo");
    let out = dir.join("maze");
    let o = ipd3qn(&[
        "plan",
        "--map",
        &chart.display().to_string(),
        "--start-lonlat",
        &ll(start),
        "--goal-lonlat",
        &ll(goal),
        "--episodes",
        "40",
        "--out",
        &out.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines = geojson_lines(&out.join("path.geojson"));
    assert_eq!(lines.len(), 2);
    let (route, props) = &lines[0];
    assert!(close(route[0], georef.cell_centre(start)), "{route:?}");
    assert_eq!(props["algorithm"], "IPD3QN");
    assert_eq!(props["seed"], 0);
    let reached = props["reached_goal"].as_bool().unwrap();
    if reached {
        assert!(close(*route.last().unwrap(), georef.cell_centre(goal)));
    }
    let (shortest, sprops) = &lines[1];
    assert!(
        close(shortest[0], georef.cell_centre(start)) && close(*shortest.last().unwrap(), georef.cell_centre(goal))
    );
    // Ten cells east along open water: 10 km.
    assert!(
        (sprops["length_m"].as_f64().unwrap() - 10_000.0).abs() < 1e-6,
        "{sprops:?}"
    );
    let planned: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("path.json")).unwrap()).unwrap();
    assert_eq!(planned["reached_goal"].as_bool(), Some(reached));

    // The vessel with LOS guidance: the track starts at the start and ends in the goal circle.
    let out = dir.join("usv");
    let o = ipd3qn(&[
        "plan",
        "--env",
        "usv",
        "--planner",
        "los",
        "--map",
        &chart.display().to_string(),
        "--start-lonlat",
        &ll(start),
        "--goal-lonlat",
        &ll(goal),
        "--out",
        &out.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines = geojson_lines(&out.join("path.geojson"));
    let (route, props) = &lines[0];
    assert!(close(route[0], georef.cell_centre(start)), "{route:?}");
    assert_eq!(props["reached_goal"], true, "{props:?}");
    let end = route.last().unwrap();
    let (gx, gy) = georef.to_xy(georef.cell_centre(goal).0, georef.cell_centre(goal).1);
    let (ex, ey) = georef.to_xy(end[0], end[1]);
    assert!(
        (gx - ex).hypot(gy - ey) <= 1000.0 + 1e-6,
        "ends {} m from the goal",
        (gx - ex).hypot(gy - ey)
    );
    let (shortest, _) = &lines[1];
    assert!(
        close(shortest[0], georef.cell_centre(start)) && close(*shortest.last().unwrap(), georef.cell_centre(goal))
    );
    assert!(out.join("path.png").exists() && out.join("path.svg").exists());

    // A start on land or off the chart: exit 2, nothing written.
    let land = (0..55)
        .flat_map(|r| (0..57).map(move |c| (r, c)))
        .find(|&c| ipd3qn::env::GridMap::load(&chart).unwrap().is_blocked(c));
    for (bad, needle) in [
        (ll(land.unwrap()), "is on an obstacle".to_string()),
        ("121.0,30.0".into(), "outside the chart".into()),
    ] {
        let out = dir.join("bad");
        let o = ipd3qn(&[
            "plan",
            "--map",
            &chart.display().to_string(),
            "--start-lonlat",
            &bad,
            "--goal-lonlat",
            &ll(goal),
            "--episodes",
            "5",
            "--out",
            &out.display().to_string(),
        ]);
        assert_bad_input(&o, &[needle.as_str()]);
        assert!(!out.exists(), "{bad} wrote {}", out.display());
    }
}

#[test]
fn path_bench_plans_between_drawn_pairs_on_a_chart_without_s_and_g() {
    let dir = temp_dir("path-bench-pairs");
    let chart = "maps/coast/stockholm-1000m.txt";
    // Without pairs, a chart with no S or G is a clear error.
    let o = ipd3qn(&[
        "path-bench",
        "--maps",
        chart,
        "--seeds",
        "1",
        "--episodes",
        "5",
        "--out",
        &dir.display().to_string(),
    ]);
    assert_bad_input(&o, &["no start is given", "--pairs N"]);
    let run = |out: &Path| {
        let o = ipd3qn(&[
            "path-bench",
            "--maps",
            chart,
            "--pairs",
            "2",
            "--pair-seed",
            "7",
            "--seeds",
            "1",
            "--episodes",
            "20",
            "--jobs",
            "2",
            "--out",
            &out.display().to_string(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        std::fs::read_to_string(out.join("path_bench_runs.csv")).unwrap()
    };
    let a = run(&dir.join("a"));
    let rows: Vec<&str> = a.lines().skip(1).collect();
    assert_eq!(rows.len(), 2, "{a}");
    let map = ipd3qn::env::GridMap::load(&root().join(chart)).unwrap();
    let diagonal = ((map.height().pow(2) + map.width().pow(2)) as f64).sqrt();
    let mut cells = Vec::new();
    for (k, row) in rows.iter().enumerate() {
        let f: Vec<&str> = row.split(',').collect();
        assert_eq!(f[1], k.to_string());
        let cell = |s: &str| -> (usize, usize) {
            let v: Vec<usize> = s.split(' ').map(|x| x.parse().unwrap()).collect();
            (v[0], v[1])
        };
        let (s, g) = (cell(f[2]), cell(f[3]));
        assert!(!map.is_blocked(s) && !map.is_blocked(g));
        let d = ((s.0 as f64 - g.0 as f64).powi(2) + (s.1 as f64 - g.1 as f64).powi(2)).sqrt();
        assert!(d >= 0.25 * diagonal, "{d}");
        // The shortest path is the exact one between the pair.
        let exact = ipd3qn::env::shortest_path(&map, s, g, ipd3qn::env::Connectivity::Four).unwrap();
        assert_eq!(f[10].parse::<f64>().unwrap(), exact.length);
        cells.push((s, g));
    }
    assert_ne!(cells[0], cells[1]);
    // Seeded: the same pairs and results again.
    assert_eq!(run(&dir.join("b")), a);
}

#[test]
fn a_patch_model_plans_on_charts_of_any_size_and_generalize_measures_it() {
    let dir = temp_dir("general");
    let run = dir.join("train");
    let o = ipd3qn(&[
        "train",
        "--config",
        "configs/maze-general.toml",
        "--algo",
        "ipd3qn",
        "--set",
        "train.episodes=30",
        "--set",
        "agent.hidden=[16]",
        "--set",
        "agent.learning_starts=100",
        "--set",
        "convergence.window=10",
        "--out",
        &run.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let model = run.join("maze/ipd3qn/seed-0/model.safetensors");
    let model = if model.exists() {
        model
    } else {
        run.join("model.safetensors")
    };
    let model_s = model.display().to_string();
    // Charts of other sizes than the training's 8-16 cells: 8x8 with S/G, and 38x45.
    for (i, extra) in [
        vec!["--map", "maps/default-8x8.txt"],
        vec![
            "--map",
            "maps/coast/stockholm-1000m.txt",
            "--start",
            "34,18",
            "--goal",
            "7,43",
        ],
    ]
    .iter()
    .enumerate()
    {
        let out = dir.join(format!("plan-{i}"));
        let mut args = vec!["plan", "--model", &model_s];
        args.extend(extra);
        let out_s = out.display().to_string();
        args.extend(["--out", &out_s]);
        let o = ipd3qn(&args);
        assert!(o.status.success(), "{extra:?}: {}", stderr(&o));
        let p: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("path.json")).unwrap()).unwrap();
        assert!(p["shortest_length"].as_f64().unwrap() > 0.0);
    }
    // Another encoding than the model's: a clear error.
    let o = ipd3qn(&[
        "plan",
        "--model",
        &model_s,
        "--encoding",
        "local",
        "--out",
        &dir.join("bad").display().to_string(),
    ]);
    assert_bad_input(&o, &["env.patch_size"]);
    // generalize: rows for every pair, a table per group, and the same numbers again.
    let generalize = |name: &str| {
        let out = dir.join(name);
        let o = ipd3qn(&[
            "generalize",
            "--model",
            &model_s,
            "--maps",
            "maps/coast/stockholm-1000m.txt",
            "--pairs",
            "3",
            "--random-maps",
            "5",
            "--random-size",
            "12",
            "--out",
            &out.display().to_string(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        std::fs::read_to_string(out.join("generalize_pairs.csv")).unwrap()
    };
    let a = generalize("gen-a");
    assert_eq!(a.lines().count(), 1 + 3 + 5, "{a}");
    let md = std::fs::read_to_string(dir.join("gen-a/GENERALIZE.md")).unwrap();
    assert!(
        md.contains("| stockholm-1000m | 3 |") && md.contains("| generated 12x12, 25% reefs (scattered) | 5 |"),
        "{md}"
    );
    // The timings differ between runs; everything else is the same.
    let strip = |csv: &str| -> Vec<String> {
        csv.lines()
            .map(|l| l.rsplitn(3, ',').nth(2).unwrap_or("").to_string())
            .collect()
    };
    assert_eq!(strip(&a), strip(&generalize("gen-b")));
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
fn a_file_that_cannot_be_read_is_named_once_with_its_os_error_and_a_help() {
    let o = ipd3qn(&[
        "trace",
        "--env",
        "maze",
        "--map",
        "maps/no-such-chart.txt",
        "--actions",
        "0",
    ]);
    assert_bad_input(
        &o,
        &["maps/no-such-chart.txt: cannot read the map", "help: check the path"],
    );
    // The OS error was printed twice: once in the message and once as its source.
    let err = stderr(&o);
    assert_eq!(err.matches("(os error ").count(), 1, "{err}");
}

/// A JSON value without its `wall_seconds` keys, the one quantity that differs between runs.
fn without_wall_time(v: serde_json::Value) -> serde_json::Value {
    use serde_json::Value;
    match v {
        Value::Object(m) => Value::Object(
            m.into_iter()
                .filter(|(k, _)| k != "wall_seconds")
                .map(|(k, v)| (k, without_wall_time(v)))
                .collect(),
        ),
        Value::Array(a) => Value::Array(a.into_iter().map(without_wall_time).collect()),
        other => other,
    }
}

/// An episodes.csv without its last column, `wall_seconds`.
fn episodes_without_wall_time(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| l.rsplit_once(',').unwrap().0.to_string())
        .collect()
}

const SHARDED: [&str; 9] = [
    "compare",
    "--env",
    "maze",
    "--algos",
    "dqn,ipd3qn",
    "--seeds",
    "3",
    "--episodes",
    "60",
];

fn sharded(out: &Path, extra: &[&str]) -> Output {
    let mut args = SHARDED.to_vec();
    let out = out.display().to_string();
    args.extend(["--out", &out, "--jobs", "1"]);
    args.extend_from_slice(extra);
    ipd3qn(&args)
}

#[test]
fn shards_then_merge_give_the_unsharded_experiment() {
    let dir = temp_dir("shards");
    let (parts, whole) = (dir.join("parts"), dir.join("whole"));
    for shard in ["2/3", "0/3", "1/3"] {
        let o = sharded(&parts, &["--shard", shard]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(String::from_utf8_lossy(&o.stdout).contains(&format!("shard {shard}: 2 of 6 runs done")));
        assert!(!parts.join("comparison.json").exists(), "no shard writes the tables");
    }
    let o = ipd3qn(&["merge", &parts.display().to_string()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(sharded(&whole, &[]).status.success());
    let read = |d: &Path| -> serde_json::Value {
        without_wall_time(serde_json::from_str(&std::fs::read_to_string(d.join("comparison.json")).unwrap()).unwrap())
    };
    assert_eq!(read(&parts), read(&whole));
    for algo in ["dqn", "ipd3qn"] {
        for seed in 0..3 {
            let run = format!("{algo}/seed-{seed}/episodes.csv");
            assert_eq!(
                episodes_without_wall_time(&parts.join(&run)),
                episodes_without_wall_time(&whole.join(&run)),
                "{run}"
            );
        }
    }
    for file in ["comparison.md", "comparison.csv", "curves.png"] {
        assert!(parts.join(file).is_file(), "{file}");
    }
}

#[test]
fn merge_names_the_missing_runs_and_exits_1() {
    let dir = temp_dir("merge-missing");
    assert!(sharded(&dir, &["--shard", "0/2"]).status.success());
    let o = ipd3qn(&["merge", &dir.display().to_string()]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    // Runs 1, 3 and 5 of the order (dqn 0-2, ipd3qn 0-2) are shard 1's.
    for run in [
        "missing: dqn/seed-1",
        "missing: ipd3qn/seed-0",
        "missing: ipd3qn/seed-2",
    ] {
        assert!(err.contains(run), "{run} in {err}");
    }
    assert!(err.contains("3 of 6 runs are missing"), "{err}");
    assert!(!err.contains("dqn/seed-0") && !err.contains("panicked"), "{err}");
    assert!(!dir.join("comparison.json").exists());
}

#[test]
fn merge_refuses_a_run_made_with_another_plan() {
    let dir = temp_dir("merge-plan");
    assert!(sharded(&dir, &[]).status.success());
    // Another experiment's shard wrote into this one's directory.
    let run = dir.join("ipd3qn/seed-1/plan.toml");
    let plan = std::fs::read_to_string(&run).unwrap().replace("lr = 0.01", "lr = 0.02");
    std::fs::write(&run, plan).unwrap();
    let o = ipd3qn(&["merge", &dir.display().to_string()]);
    assert_bad_input(&o, &["ipd3qn/seed-1", "made with another plan", "agent.lr"]);
    let o = ipd3qn(&["merge", &temp_dir("merge-none").display().to_string()]);
    assert_bad_input(&o, &["runs.json", "help:"]);
}

#[test]
fn shard_flags_are_checked() {
    let dir = temp_dir("shard-flags");
    for (shard, needle) in [("2/2", "shard 2 does not exist among 2"), ("1of2", "is not I/N")] {
        assert_bad_input(&sharded(&dir, &["--shard", shard]), &[needle]);
    }
}

#[test]
fn slurm_writes_an_array_of_shards_and_a_merge() {
    let dir = temp_dir("slurm");
    let out = dir.join("exp").display().to_string();
    let o = ipd3qn(&[
        "slurm",
        "--shards",
        "3",
        "--partition",
        "cpu",
        "--time",
        "00:30:00",
        "--",
        "compare",
        "--env",
        "maze",
        "--seeds",
        "30",
        "--out",
        &out,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let array = std::fs::read_to_string(dir.join("exp/slurm/array.sbatch")).unwrap();
    let merge = std::fs::read_to_string(dir.join("exp/slurm/merge.sbatch")).unwrap();
    assert!(
        array.contains("#SBATCH --array=0-2\n") && array.contains("#SBATCH --partition=cpu\n"),
        "{array}"
    );
    assert!(
        array.contains(&format!(
            "compare --env maze --seeds 30 --out {out} --jobs 1 --shard \"${{SLURM_ARRAY_TASK_ID}}/3\""
        )),
        "{array}"
    );
    assert!(merge.contains(&format!("merge {out}\n")), "{merge}");
    // The scripts are bash that parses.
    for script in [&array, &merge] {
        let check = Command::new("bash").args(["-n", "-c", script]).output().unwrap();
        assert!(check.status.success(), "{}", String::from_utf8_lossy(&check.stderr));
    }
    assert_bad_input(
        &ipd3qn(&["slurm", "--shards", "2", "--", "train", "--env", "maze", "--out", &out]),
        &["`train` cannot be sharded"],
    );
    assert_bad_input(
        &ipd3qn(&[
            "slurm", "--shards", "2", "--", "compare", "--env", "maze", "--out", &out, "--shard", "0/2",
        ]),
        &["has --shard already"],
    );
    assert_bad_input(
        &ipd3qn(&["slurm", "--shards", "2", "--", "compare", "--envv", "maze"]),
        &["does not parse"],
    );
}

#[test]
fn path_bench_shards_merge_to_the_unsharded_tables() {
    let dir = temp_dir("path-bench-shards");
    let bench = |out: &Path, extra: &[&str]| {
        let out = out.display().to_string();
        let mut args = vec![
            "path-bench",
            "--maps",
            "maps/default-8x8.txt,maps/detour-8x8.txt",
            "--algos",
            "dqn,ipd3qn",
            "--seeds",
            "2",
            "--episodes",
            "60",
            "--jobs",
            "1",
            "--out",
            &out,
        ];
        args.extend_from_slice(extra);
        ipd3qn(&args)
    };
    let (parts, whole) = (dir.join("parts"), dir.join("whole"));
    for shard in ["1/2", "0/2"] {
        let o = bench(&parts, &["--shard", shard]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(!parts.join("path_bench.md").exists(), "no shard writes the tables");
    }
    assert!(ipd3qn(&["merge", &parts.display().to_string()]).status.success());
    assert!(bench(&whole, &[]).status.success());
    for file in ["path_bench.md", "path_bench.csv", "path_bench_runs.csv"] {
        assert_eq!(
            std::fs::read(parts.join(file)).unwrap(),
            std::fs::read(whole.join(file)).unwrap(),
            "{file}"
        );
    }
}

/// A CSV's rows without the columns named in `drop` (wall-clock timings).
fn csv_without(path: &Path, drop: &[&str]) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let keep: Vec<usize> = (0..header.len()).filter(|&i| !drop.contains(&header[i])).collect();
    std::iter::once(text.lines().next().unwrap())
        .chain(lines)
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            keep.iter().map(|&i| cells[i].to_string()).collect()
        })
        .collect()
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

/// A small maze study of DQN and IPD3QN: `trials` points, 2 search seeds, 5 final seeds,
/// 60 episodes a run; `extra` flags after the rest.
fn tune(out: &Path, trials: &str, extra: &[&str]) -> Output {
    let out = out.display().to_string();
    let mut args = vec![
        "tune",
        "--env",
        "maze",
        "--algos",
        "dqn,ipd3qn",
        "--trials",
        trials,
        "--seeds",
        "2",
        "--final-seeds",
        "5",
        "--space",
        "configs/space.toml",
        "--jobs",
        "1",
        "--out",
        &out,
    ];
    if !extra.contains(&"--episodes") {
        args.extend_from_slice(&["--episodes", "60"]);
    }
    args.extend_from_slice(extra);
    ipd3qn(&args)
}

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
fn reproduce_reports_the_claims_at_tuned_settings() {
    let dir = temp_dir("tuned-report");
    let study = dir.join("study");
    let o = ipd3qn(&[
        "tune",
        "--env",
        "maze",
        "--algos",
        "dqn,pd3qn,ipd3qn",
        "--trials",
        "2",
        "--seeds",
        "1",
        "--final-seeds",
        "5",
        "--episodes",
        "60",
        "--space",
        "configs/space.toml",
        "--jobs",
        "1",
        "--out",
        &study.join("maze").display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // A report directory whose reproduce.json names the study (as `reproduce --tuned` writes).
    let report = dir.join("report");
    std::fs::create_dir_all(&report).unwrap();
    let info = serde_json::json!({
        "seeds": 3, "quick": true, "jobs": 1, "wall_seconds": null, "command": "ipd3qn reproduce --quick",
        "tuned": study,
    });
    std::fs::write(report.join("reproduce.json"), info.to_string()).unwrap();
    let o = ipd3qn(&["plot", &report.display().to_string()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let md = std::fs::read_to_string(report.join("REPORT.md")).unwrap();
    let tuned = md.split("## At tuned settings").nth(1).expect("a tuned section");
    for claim in [
        "IPD3QN converges faster than DQN",
        "IPD3QN converges faster than PD3QN",
        "IPD3QN's stability std is lower than PD3QN's",
    ] {
        assert!(tuned.contains(claim), "{claim} in {tuned}");
    }
    assert!(!tuned.contains("than D3QN"), "only the algorithms the study tuned");
    assert!(
        tuned.contains("| maze | converges faster |"),
        "the verdict counts: {tuned}"
    );
    // Tables kept without their runs (as docs/results/ keeps them): plot leaves them be.
    // It used to redraw them from no runs, into tables of 0 runs.
    let kept = report.join("maze");
    std::fs::create_dir_all(&kept).unwrap();
    for f in ["experiment.json", "comparison.json"] {
        std::fs::copy(study.join("maze/final").join(f), kept.join(f)).unwrap();
    }
    let before = std::fs::read_to_string(kept.join("comparison.json")).unwrap();
    let o = ipd3qn(&["plot", &report.display().to_string()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("none of its runs is here"));
    assert_eq!(std::fs::read_to_string(kept.join("comparison.json")).unwrap(), before);
    let o = ipd3qn(&[
        "reproduce",
        "--quick",
        "--tuned",
        &dir.join("none").display().to_string(),
        "--out",
        &dir.join("r").display().to_string(),
    ]);
    assert_bad_input(&o, &["no tune study in it"]);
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

#[test]
fn flags_and_keys_an_env_or_planner_would_ignore_are_errors() {
    let dir = temp_dir("ignored-flags");
    let out = dir.join("o").display().to_string();
    assert_bad_input(
        &ipd3qn(&[
            "train",
            "--env",
            "cartpole",
            "--map",
            "maps/default-8x8.txt",
            "--out",
            &out,
        ]),
        &["--map sets env.map", "cartpole env"],
    );
    assert_bad_input(
        &ipd3qn(&[
            "train",
            "--env",
            "cartpole",
            "--set",
            "env.guidance=geodesic",
            "--out",
            &out,
        ]),
        &["--set env.guidance=geodesic", "not read by the cartpole env"],
    );
    assert_bad_input(
        &ipd3qn(&["train", "--env", "usv", "--set", "env.encoding=onehot", "--out", &out]),
        &["env.encoding is not read by the usv env", "env.sensors"],
    );
    for planner in ["los", "search"] {
        for flag in [
            ["--algo", "dqn"],
            ["--episodes", "5"],
            ["--model", "models/usv-general-ipd3qn.safetensors"],
        ] {
            assert_bad_input(
                &ipd3qn(&[
                    "plan",
                    "--env",
                    "usv",
                    "--planner",
                    planner,
                    flag[0],
                    flag[1],
                    "--out",
                    &out,
                ]),
                &[&format!("{} given, but --planner {planner} uses no network", flag[0])],
            );
        }
    }
    assert_bad_input(
        &ipd3qn(&[
            "plan",
            "--model",
            "models/maze-patch-8-16-ipd3qn.safetensors",
            "--episodes",
            "5",
            "--out",
            &out,
        ]),
        &["--episodes given with --model"],
    );
    assert_bad_input(
        &ipd3qn(&["train", "--env", "maze", "--scen-index", "3", "--out", &out]),
        &["env.scen_index = 3 set without env.scen"],
    );
    assert_bad_input(
        &ipd3qn(&[
            "plan",
            "--map",
            "maps/default-8x8.txt",
            "--scen-index",
            "2",
            "--out",
            &out,
        ]),
        &["env.scen_index = 2 set without env.scen"],
    );
    assert!(!dir.join("o").exists(), "nothing written");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn plan_with_a_vessel_model_takes_its_env_and_the_typed_start_and_goal() {
    let dir = temp_dir("model-env");
    let out = dir.join("p");
    let base = [
        "plan",
        "--env",
        "usv",
        "--model",
        "models/zhoushan-usv-ipd3qn-seed1.safetensors",
        "--map",
        "maps/coast/zhoushan-1000m.txt",
        "--start-lonlat",
        "121.87,30.22",
        "--goal-lonlat",
        "122.40,29.80",
        "--out",
    ];
    let args: Vec<&str> = base.iter().copied().chain([out.to_str().unwrap()]).collect();
    let o = ipd3qn(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let path: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("path.json")).unwrap()).unwrap();
    // The typed pair, not a random one of the model's random_start_goal = true.
    let shortest = path["shortest_length_m"].as_f64().unwrap();
    assert!((shortest - 72104.1).abs() < 1.0, "{shortest}");
    // Its plan's config too: the flags still win over its random_start_goal.
    let mut with_config = args.clone();
    with_config.extend(["--config", "models/zhoushan-usv-ipd3qn-seed1.plan.toml"]);
    let o = ipd3qn(&with_config);
    assert!(o.status.success(), "{}", stderr(&o));
    // An env that differs from the model's in what the network sees is refused, named.
    let mut other = args.clone();
    other.extend(["--set", "env.decision_s=20"]);
    assert_bad_input(&ipd3qn(&other), &["env.decision_s (model 16.0, here 20.0)"]);
    let mut other = args.clone();
    other.extend(["--config", "configs/usv.toml"]);
    assert_bad_input(
        &ipd3qn(&other),
        &[
            "another vessel env",
            "env.sensors (model { beams = 12, sector_deg = 360.0, range_m = 4000.0 }, here { beams = 12, sector_deg = 360.0, range_m = 2000.0 })",
        ],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn plan_with_the_shipped_general_vessel_model_plans_on_its_own_generated_chart() {
    // Its metadata, written before keys beside [env.chart_generator] were refused, still has
    // random_start_goal = false there: the model's own plan must not be refused.
    let dir = temp_dir("general-model");
    let out = dir.join("p");
    let o = ipd3qn(&[
        "plan",
        "--env",
        "usv",
        "--model",
        "models/usv-general-ipd3qn.safetensors",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let path: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("path.json")).unwrap()).unwrap();
    assert!(path["shortest_length_m"].as_f64().unwrap() > 0.0, "{path}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn two_identical_shards_on_one_out_train_each_run_once_and_merge_to_the_unsharded_result() {
    let dir = temp_dir("twin-shards");
    let (whole, twin) = (dir.join("whole"), dir.join("twin"));
    let args = |out: &Path, shard: Option<&str>| match shard {
        Some(s) => compare_args("maze", "1", &["--shard", s], out),
        None => compare_args("maze", "1", &[], out),
    };
    let o = ipd3qn(&args(&whole, None).iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", stderr(&o));
    // Two processes of the same shard at once, then the other shard, then merge.
    let shard0 = args(&twin, Some("0/2"));
    let shard0: Vec<&str> = shard0.iter().map(String::as_str).collect();
    let (a, b) = (spawn(&shard0), spawn(&shard0));
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    assert!(
        a.status.success() && b.status.success(),
        "{}\n{}",
        stderr(&a),
        stderr(&b)
    );
    // The shard's 3 runs (of 6) were each trained by one process; the other found them done.
    let trained = |o: &Output| {
        stderr(o)
            .lines()
            .filter(|l| l.contains("final mean score") && !l.contains("(already done)"))
            .count()
    };
    let skipped = |o: &Output| stderr(o).lines().filter(|l| l.contains("(already done)")).count();
    assert_eq!(trained(&a) + trained(&b), 3, "{}\n{}", stderr(&a), stderr(&b));
    assert_eq!(skipped(&a) + skipped(&b), 3, "{}\n{}", stderr(&a), stderr(&b));
    let shard1 = args(&twin, Some("1/2"));
    let o = ipd3qn(&shard1.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", stderr(&o));
    let o = ipd3qn(&["merge", twin.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(whole.join("comparison.csv")).unwrap(),
        std::fs::read_to_string(twin.join("comparison.csv")).unwrap()
    );
    // A shard started with other arguments is refused: the run list on disk says another
    // experiment.
    let other: Vec<String> = args(&twin, Some("0/2"))
        .into_iter()
        .map(|a| if a == "3" { "2".to_string() } else { a })
        .collect();
    assert_bad_input(
        &ipd3qn(&other.iter().map(String::as_str).collect::<Vec<_>>()),
        &["planned with other arguments", "it has 6 runs, this command 4"],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_run_whose_summary_does_not_parse_is_named_and_rerun() {
    let dir = temp_dir("bad-summary");
    let out = dir.join("c");
    let args = [
        "compare",
        "--env",
        "maze",
        "--algos",
        "dqn",
        "--seeds",
        "2",
        "--episodes",
        "60",
        "--jobs",
        "1",
        "--out",
        out.to_str().unwrap(),
    ];
    let o = ipd3qn(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = std::fs::read_to_string(out.join("comparison.csv")).unwrap();
    let summary = out.join("dqn/seed-1/summary.json");
    let text = std::fs::read_to_string(&summary).unwrap();
    std::fs::write(&summary, &text[..text.len() / 2]).unwrap();
    // The tables are not redrawn from one run of two: the run is named.
    assert_bad_input(
        &ipd3qn(&["plot", out.to_str().unwrap()]),
        &[
            "1 of the experiment's runs cannot be used",
            "dqn/seed-1 (summary.json does not parse)",
        ],
    );
    // The same command reruns it (and only it) to the same tables.
    let o = ipd3qn(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("seed-0") && err.lines().filter(|l| l.contains("(already done)")).count() == 1,
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(out.join("comparison.csv")).unwrap(), table);
    // A summary of another budget is not this run's either.
    let text = std::fs::read_to_string(&summary).unwrap();
    std::fs::write(&summary, text.replace("\"episodes\": 60", "\"episodes\": 59")).unwrap();
    let o = ipd3qn(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        stderr(&o).lines().filter(|l| l.contains("(already done)")).count(),
        1,
        "{}",
        stderr(&o)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The modification times of every file called `name` under `dir`: a run retrained (its
/// files written again, even with the same bytes) changes them.
fn mtimes(dir: &Path, name: &str) -> std::collections::BTreeMap<PathBuf, std::time::SystemTime> {
    files_under(dir)
        .into_iter()
        .filter(|p| p.file_name().is_some_and(|n| n == name))
        .map(|p| {
            let t = std::fs::metadata(&p).unwrap().modified().unwrap();
            (p, t)
        })
        .collect()
}

/// Every file under `dir`, recursively.
fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else { continue };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p);
            }
        }
    }
    out
}

#[test]
fn sigkill_at_five_moments_then_a_rerun_equals_an_uninterrupted_compare() {
    let dir = temp_dir("sigkill");
    let (a, b) = (dir.join("a"), dir.join("b"));
    let args = |out: &Path| compare_args("mountaincar", "2", &[], out);
    let whole = ipd3qn(&args(&a).iter().map(String::as_str).collect::<Vec<_>>());
    assert!(whole.status.success(), "{}", stderr(&whole));
    let b_args = args(&b);
    let b_refs: Vec<&str> = b_args.iter().map(String::as_str).collect();
    // Moments: after a pseudo-random delay (mid-training), and the instant a file is being
    // written atomically (a `.NAME.PID.tmp` exists: a summary, a CSV, a plan or a model).
    let mut x: u64 = 0x2545_f491;
    let mut kinds = Vec::new();
    for k in 0..5 {
        let mut child = spawn(&b_refs);
        let started = std::time::Instant::now();
        x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let delay = std::time::Duration::from_millis(100 + (x >> 33) % 900);
        let mid_write = k % 2 == 1;
        loop {
            if child.try_wait().unwrap().is_some() {
                break;
            }
            let writing = files_under(&b).iter().any(|p| p.to_string_lossy().ends_with(".tmp"));
            if (mid_write && writing) || (!mid_write && started.elapsed() >= delay) || started.elapsed().as_secs() > 60
            {
                child.kill().unwrap();
                kinds.push(if writing { "during a write" } else { "during training" });
                break;
            }
            std::thread::sleep(std::time::Duration::from_micros(200));
        }
        let _ = child.wait();
    }
    assert!(kinds.len() >= 3, "killed only {} times: {kinds:?}", kinds.len());
    let rerun = ipd3qn(&b_refs);
    assert!(rerun.status.success(), "{}", stderr(&rerun));
    assert_eq!(
        std::fs::read_to_string(a.join("comparison.csv")).unwrap(),
        std::fs::read_to_string(b.join("comparison.csv")).unwrap(),
        "kills: {kinds:?}"
    );
    for algo in ["dqn", "ipd3qn"] {
        for seed in 0..3 {
            let run = format!("{algo}/seed-{seed}");
            let x = std::fs::read_to_string(a.join(&run).join("episodes.csv")).unwrap();
            let y = std::fs::read_to_string(b.join(&run).join("episodes.csv")).unwrap();
            assert_eq!(strip_wall_time(&x), strip_wall_time(&y), "{run}");
            assert_eq!(
                std::fs::read(a.join(&run).join("model.safetensors")).unwrap(),
                std::fs::read(b.join(&run).join("model.safetensors")).unwrap(),
                "{run}"
            );
        }
    }
    // Nothing half-written is left under any name.
    let litter: Vec<PathBuf> = files_under(&b)
        .into_iter()
        .filter(|p| p.to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(litter.is_empty(), "{litter:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A small tmpfs mounted for one test (as root, as CI runs), unmounted when dropped.
struct Tmpfs(PathBuf);

impl Tmpfs {
    fn mount(dir: &Path, size: &str) -> Tmpfs {
        std::fs::create_dir_all(dir).unwrap();
        let o = Command::new("mount")
            .args([
                "-t",
                "tmpfs",
                "-o",
                &format!("size={size}"),
                "tmpfs",
                dir.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "the disk-full test mounts a tmpfs and needs root: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        Tmpfs(dir.to_path_buf())
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

/// Every final file under `dir` is whole: its JSON, TOML, CSV or safetensors reads.
fn assert_every_file_whole(dir: &Path) {
    for p in files_under(dir) {
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if name.starts_with('.') || name == "lock" || name == "filler" {
            continue;
        }
        let bytes = std::fs::read(&p).unwrap();
        let text = || String::from_utf8(bytes.clone()).unwrap();
        if name.ends_with(".json") {
            assert!(
                serde_json::from_slice::<serde_json::Value>(&bytes).is_ok(),
                "{}",
                p.display()
            );
        } else if name.ends_with(".toml") {
            assert!(text().parse::<toml::Table>().is_ok(), "{}", p.display());
        } else if name.ends_with(".csv") {
            let t = text();
            assert!(t.ends_with('\n'), "{} ends mid-line", p.display());
            let widths: Vec<usize> = t.lines().map(|l| l.split(',').count()).collect();
            assert!(widths.windows(2).all(|w| w[0] == w[1]), "{}", p.display());
        } else if name.ends_with(".safetensors") {
            assert!(bytes.len() > 8, "{}", p.display());
            let header = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
            assert!(8 + header <= bytes.len(), "{} is cut", p.display());
        }
    }
}

#[test]
fn a_full_disk_is_a_clear_error_leaves_nothing_half_written_and_the_command_resumes() {
    let dir = temp_dir("disk-full");
    let reference = dir.join("reference");
    let mnt = dir.join("mnt");
    let _fs = Tmpfs::mount(&mnt, "2m");
    let out = mnt.join("c");
    let args = |out: &Path| compare_args("maze", "1", &["--set", "agent.hidden=[128,128]"], out);
    let whole = ipd3qn(&args(&reference).iter().map(String::as_str).collect::<Vec<_>>());
    assert!(whole.status.success(), "{}", stderr(&whole));
    // The experiment needs about 6 x 70 kB of models and their CSVs: leave 200 kB.
    let filler = mnt.join("filler");
    std::fs::write(&filler, vec![0u8; 2 * 1024 * 1024 - 200 * 1024]).unwrap();
    let refs = args(&out);
    let refs: Vec<&str> = refs.iter().map(String::as_str).collect();
    let full = ipd3qn(&refs);
    let err = stderr(&full);
    assert!(!full.status.success(), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        err.contains("No space left on device") && err.contains("no space left"),
        "{err}"
    );
    assert!(err.contains(mnt.to_str().unwrap()), "the message names the path: {err}");
    assert_every_file_whole(&out);
    // Space freed: the same command finishes, to the same tables.
    std::fs::remove_file(&filler).unwrap();
    let resumed = ipd3qn(&refs);
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    assert_eq!(
        std::fs::read_to_string(reference.join("comparison.csv")).unwrap(),
        std::fs::read_to_string(out.join("comparison.csv")).unwrap()
    );
    assert_every_file_whole(&out);
    // train alike: a clear error, then the same command resumes.
    std::fs::remove_dir_all(&out).unwrap();
    let filler_size = 2 * 1024 * 1024 - 40 * 1024;
    std::fs::write(&filler, vec![0u8; filler_size]).unwrap();
    let t = mnt.join("t");
    let train = [
        "train",
        "--env",
        "maze",
        "--episodes",
        "60",
        "--set",
        "agent.hidden=[128,128]",
        "--out",
        t.to_str().unwrap(),
    ];
    let o = ipd3qn(&train);
    assert!(
        !o.status.success() && stderr(&o).contains("no space left"),
        "{}",
        stderr(&o)
    );
    assert_every_file_whole(&t);
    std::fs::remove_file(&filler).unwrap();
    let o = ipd3qn(&train);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(t.join("summary.json").is_file());
    drop(_fs);
    std::fs::remove_dir_all(&dir).unwrap();
}
