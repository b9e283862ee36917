//! Experiments under faults: SIGINT, SIGKILL, another plan on disk, bad summaries, shards.

use std::path::{Path, PathBuf};

use crate::common::*;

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
fn shard_flags_are_checked() {
    let dir = temp_dir("shard-flags");
    for (shard, needle) in [("2/2", "shard 2 does not exist among 2"), ("1of2", "is not I/N")] {
        assert_bad_input(&sharded(&dir, &["--shard", shard]), &[needle]);
    }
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
