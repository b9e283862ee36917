//! `ipd3qn bench`: every preset, any plan.

use crate::common::*;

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
