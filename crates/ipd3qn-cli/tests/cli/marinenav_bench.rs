//! `marinenav-bench` and `plan --env marinenav` (issue #43): the authors' protocol on the
//! ported env reproduces the classical rows measured in the authors' own code, the planners
//! choose the authors' actions, and bad settings are refused.

use super::common::*;

/// The measurement in the authors' code (gym 0.26, NumPy 2, seed 15, 500 episodes a
/// setting, one run per setting): APF at (10, 8) 0.578 success, 0.300 collision, 0.072 out of
/// area, 53.7 s and 165.0 energy; BA 0.372, 0.586, 0.012, 49.7 s, 133.1; at (6, 4) APF 0.884
/// and BA 0.692. The ports on the port give the same to the printed digit.
#[test]
fn the_authors_protocol_gives_the_authors_classical_rows() {
    let dir = temp_dir("marinenav-bench");
    let out = dir.display().to_string();
    let o = ipd3qn(&["marinenav-bench", "--out", &out]);
    assert!(o.status.success(), "{}", stderr(&o));
    let md = std::fs::read_to_string(dir.join("MARINENAV-BENCH.md")).unwrap();
    for row in [
        "| APF | 10 | 8 | 0.578 | 0.300 | 0.072 | 53.7 | 165.0 |",
        "| BA | 10 | 8 | 0.372 | 0.586 | 0.012 | 49.7 | 133.1 |",
        "| APF | 6 | 4 | 0.884 |",
        "| BA | 6 | 4 | 0.692 |",
    ] {
        assert!(md.contains(row), "{row} not in\n{md}");
    }
    // The figure of the first episodes: both planners' tracks named in its legend.
    let svg = std::fs::read_to_string(dir.join("episodes.svg")).unwrap();
    assert!(
        svg.contains("\nAPF\n") && svg.contains("\nBA\n"),
        "the legend names the planners"
    );
    assert!(is_png(&dir.join("episodes.png")));
    let rows = std::fs::read_to_string(dir.join("rows.csv")).unwrap();
    assert_eq!(rows.lines().count(), 1 + 2 * 2 * 500);
    assert!(rows.starts_with("planner,obstacles,cores,episode,state,actions,time_s,energy\n"));
    // Again: the same rows, byte for byte.
    let again = temp_dir("marinenav-bench-again");
    let o = ipd3qn(&["marinenav-bench", "--out", &again.display().to_string()]);
    assert!(o.status.success());
    assert_eq!(std::fs::read_to_string(again.join("rows.csv")).unwrap(), rows);
    std::fs::remove_dir_all(&dir).unwrap();
    std::fs::remove_dir_all(&again).unwrap();
}

#[test]
fn a_bad_setting_is_refused_with_the_form_to_use() {
    let dir = temp_dir("marinenav-bench-bad");
    let out = dir.display().to_string();
    for (bad, says) in [("10y8", "OBSTACLESxCORES"), ("10xeight", "the cores `eight`")] {
        let o = ipd3qn(&["marinenav-bench", "--settings", bad, "--out", &out]);
        assert_eq!(o.status.code(), Some(2), "{bad}");
        assert!(stderr(&o).contains(says), "{bad}: {}", stderr(&o));
    }
    assert!(!dir.join("rows.csv").exists());
    let o = ipd3qn(&["marinenav-bench", "--episodes", "0", "--out", &out]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--episodes 500"), "{}", stderr(&o));
}

/// `train --env marinenav` trains on the port, and `marinenav-bench --model` gives the model
/// its rows beside APF and BA on the same episodes: the model is the planner the rows name,
/// its row is the same on a second run, and an ensemble of the model with itself acts as the
/// model. A model of another env is refused with exit 2 and no result file.
#[test]
fn a_model_trained_on_the_env_gets_its_rows() {
    let dir = temp_dir("marinenav-model");
    let run = dir.join("run");
    let o = ipd3qn(&[
        "train",
        "--env",
        "marinenav",
        "--set",
        "train.steps=4000",
        "--set",
        "agent.learning_starts=500",
        "--set",
        "train.eval_every=2",
        "--set",
        "train.eval_episodes=2",
        "--out",
        &run.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    assert!(summary["env_steps"].as_u64().unwrap() >= 4000);
    let model = run.join("best.safetensors").display().to_string();
    let pair = format!("{model}+{model}");
    let bench = |out: &std::path::Path| {
        let o = ipd3qn(&[
            "marinenav-bench",
            "--settings",
            "10x8",
            "--episodes",
            "20",
            "--model",
            &format!("{model},{pair}"),
            "--out",
            &out.display().to_string(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        std::fs::read_to_string(out.join("rows.csv")).unwrap()
    };
    let rows = bench(&dir.join("b1"));
    let of = |planner: &str| -> Vec<String> {
        rows.lines()
            .filter(|l| l.starts_with(&format!("{planner},")))
            .map(|l| l[planner.len()..].to_string())
            .collect()
    };
    assert_eq!(of(&model).len(), 20);
    assert_eq!(of(&model), of(&pair), "an ensemble of a model with itself is the model");
    assert_ne!(of(&model), of("APF"));
    assert_eq!(bench(&dir.join("b2")), rows);
    let md = std::fs::read_to_string(dir.join("b1/MARINENAV-BENCH.md")).unwrap();
    assert!(md.contains(&format!("| {model} | 10 | 8 |")), "{md}");

    let usv = dir.join("usv");
    let o = ipd3qn(&[
        "train",
        "--env",
        "usv",
        "--episodes",
        "2",
        "--set",
        "convergence.window=1",
        "--out",
        &usv.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bad = dir.join("bad");
    let o = ipd3qn(&[
        "marinenav-bench",
        "--episodes",
        "5",
        "--model",
        &usv.join("model.safetensors").display().to_string(),
        "--out",
        &bad.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("trained with --env marinenav"), "{}", stderr(&o));
    assert!(!bad.join("rows.csv").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The authors' rows join the table from the files their code wrote on the same episodes
/// (`--authors-rows`), checked to be of this run's settings, episodes and seed, and copied
/// beside the table; `--authors` runs their code and says so clearly when it cannot.
#[test]
fn the_authors_rows_join_the_table_from_their_code() {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let files: Vec<String> = ["10x8", "6x4"]
        .iter()
        .map(|s| {
            root.join(format!("docs/results/marinenav/authors-{s}.json"))
                .display()
                .to_string()
        })
        .collect();
    let list = files.join(",");
    let dir = temp_dir("marinenav-authors");
    let out = dir.join("run").display().to_string();
    let o = ipd3qn(&["marinenav-bench", "--authors-rows", &list, "--out", &out]);
    assert!(o.status.success(), "{}", stderr(&o));
    let md = std::fs::read_to_string(dir.join("run/MARINENAV-BENCH.md")).unwrap();
    for row in [
        "| adaptive IQN (authors') | 10 | 8 | 0.772 | 0.148 | 0.080 | 37.0 | 94.3 |",
        "| DQN (authors') | 6 | 4 | 0.872 |",
        "| APF (authors' code) | 10 | 8 | 0.578 | 0.300 | 0.072 | 53.7 | 165.0 |",
        "| APF | 10 | 8 | 0.578 | 0.300 | 0.072 | 53.7 | 165.0 |",
    ] {
        assert!(md.contains(row), "{row} not in\n{md}");
    }
    assert!(dir.join("run/authors-10x8.json").exists() && dir.join("run/authors-6x4.json").exists());
    // Rows of 500 episodes do not join a run of 20.
    let bad = dir.join("bad").display().to_string();
    let o = ipd3qn(&[
        "marinenav-bench",
        "--episodes",
        "20",
        "--authors-rows",
        &list,
        "--out",
        &bad,
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("500 episodes"), "{}", stderr(&o));
    assert!(!dir.join("bad/rows.csv").exists());
    // Their code, run with a Python that is not there.
    let o = ipd3qn(&[
        "marinenav-bench",
        "--episodes",
        "2",
        "--authors",
        "/nonexistent/checkout",
        "--python",
        "/nonexistent/python3",
        "--out",
        &bad,
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--python /nonexistent/python3"), "{}", stderr(&o));
    assert!(!dir.join("bad/rows.csv").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The authors' APF and BA runs (`bench/peers/marinenav/agents_reference.json`, their code at
/// e77bbbf: seed 15, the first 8 episodes of each setting).
fn agents_reference() -> serde_json::Value {
    let path = root().join("bench/peers/marinenav/agents_reference.json");
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn plan_json(dir: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("path.json")).unwrap()).unwrap()
}

/// `plan --env marinenav --planner apf|bug --episode K` is the authors' agent on the K-th
/// episode of their protocol: action for action, end and energy as their own run of
/// `APF.py` and `BA.py` gives them, in every episode of the reference at both settings.
#[test]
fn plan_with_apf_or_bug_chooses_the_authors_actions() {
    let reference = agents_reference();
    let dir = temp_dir("plan-marinenav");
    for run in reference["runs"].as_array().unwrap() {
        let agent = run["agent"].as_str().unwrap();
        let (obstacles, cores) = (run["obstacles"].to_string(), run["cores"].to_string());
        for (k, episode) in run["episodes"].as_array().unwrap().iter().enumerate() {
            let out = dir.join(format!("{agent}-{obstacles}x{cores}-{k}"));
            let o = ipd3qn(&[
                "plan",
                "--env",
                "marinenav",
                "--planner",
                agent,
                "--obstacles",
                &obstacles,
                "--cores",
                &cores,
                "--episode",
                &k.to_string(),
                "--out",
                &out.display().to_string(),
            ]);
            assert!(o.status.success(), "{}", stderr(&o));
            let p = plan_json(&out);
            let what = format!("{agent} at ({obstacles}, {cores}), episode {k}");
            assert_eq!(p["actions"], episode["actions"], "{what}: the actions");
            assert_eq!(p["state"], episode["state"], "{what}: the end");
            let (ours, theirs) = (p["energy"].as_f64().unwrap(), episode["energy"].as_f64().unwrap());
            assert!(
                (ours - theirs).abs() <= 1e-9 * theirs.abs().max(1.0),
                "{what}: energy {ours} against {theirs}"
            );
            assert_eq!(
                p["track"].as_array().unwrap().len(),
                episode["actions"].as_array().unwrap().len()
            );
            assert_eq!(p["reached_goal"], serde_json::json!(episode["state"] == "reach goal"));
            let end = match episode["state"].as_str().unwrap() {
                "reach goal" => "goal",
                "collision" => "obstacle",
                "out of boundary" => "left_chart",
                _ => "step_limit",
            };
            assert_eq!(p["end_reason"], end, "{what}");
            assert_eq!(
                (p["env"].as_str(), p["planner"].as_str()),
                (Some("marinenav"), Some(agent))
            );
            let stdout = String::from_utf8_lossy(&o.stdout).to_string();
            assert!(
                stdout.contains(&format!("state {}", episode["state"].as_str().unwrap())),
                "{stdout}"
            );
            assert!(is_png(&out.join("path.png")) && out.join("path.svg").exists());
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `plan --env marinenav --model M --episode K` plays the model on the episode
/// `marinenav-bench` numbers K: the same end and the same number of actions as the bench's
/// row for it.
#[test]
fn plan_with_a_model_is_the_benchs_episode() {
    let model = root()
        .join("models/marinenav-ipd3qn-n3-seed0.safetensors")
        .display()
        .to_string();
    let dir = temp_dir("plan-marinenav-model");
    let bench = dir.join("bench");
    let o = ipd3qn(&[
        "marinenav-bench",
        "--settings",
        "6x4",
        "--episodes",
        "5",
        "--model",
        &model,
        "--out",
        &bench.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = std::fs::read_to_string(bench.join("rows.csv")).unwrap();
    let ours: Vec<Vec<String>> = rows
        .lines()
        .filter(|l| l.starts_with(&format!("{model},")))
        .map(|l| l[model.len() + 1..].split(',').map(String::from).collect())
        .collect();
    assert_eq!(ours.len(), 5);
    for (k, row) in ours.iter().enumerate() {
        let out = dir.join(format!("e{k}"));
        let o = ipd3qn(&[
            "plan",
            "--env",
            "marinenav",
            "--model",
            &model,
            "--obstacles",
            "6",
            "--cores",
            "4",
            "--episode",
            &k.to_string(),
            "--out",
            &out.display().to_string(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let p = plan_json(&out);
        // planner,obstacles,cores,episode,state,actions,time_s,energy without the planner.
        assert_eq!(p["state"].as_str().unwrap(), row[3], "episode {k}");
        assert_eq!(
            p["actions"].as_array().unwrap().len().to_string(),
            row[4],
            "episode {k}"
        );
        assert_eq!(p["planner"], "learned");
        assert_eq!(p["model"].as_str().unwrap(), model);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Planners and flags of the other envs are refused with exit 2, what to give instead, and
/// no result file.
#[test]
fn plan_on_marinenav_refuses_what_it_cannot_use() {
    let dir = temp_dir("plan-marinenav-bad");
    let out = dir.display().to_string();
    for (args, says) in [
        (vec!["--env", "marinenav"], "--model models/marinenav"),
        (vec!["--env", "marinenav", "--planner", "los"], "learned, apf or bug"),
        (vec!["--env", "usv", "--planner", "apf"], "--env marinenav"),
        (
            vec!["--env", "usv", "--planner", "los", "--obstacles", "3"],
            "--obstacles",
        ),
        (
            vec!["--env", "marinenav", "--planner", "bug", "--set", "agent.lr=0.1"],
            "--set",
        ),
        (
            vec!["--env", "marinenav", "--planner", "apf", "--seed", "99999999999"],
            "32-bit",
        ),
    ] {
        let mut argv = vec!["plan"];
        argv.extend(args.iter().copied());
        argv.extend(["--out", out.as_str()]);
        let o = ipd3qn(&argv);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("help:"), "{args:?}: {}", stderr(&o));
        assert!(!dir.join("path.json").exists(), "{args:?}");
    }
}
