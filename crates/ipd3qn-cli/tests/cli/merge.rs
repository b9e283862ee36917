//! `ipd3qn merge`: sharded experiments merged to the unsharded result.

use std::path::Path;
use std::process::Output;

use crate::common::*;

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
