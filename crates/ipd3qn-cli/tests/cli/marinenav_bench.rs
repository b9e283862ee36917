//! `marinenav-bench` (issue #43): the authors' protocol on the ported env reproduces the
//! classical rows measured in the authors' own code, and bad settings are refused.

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
