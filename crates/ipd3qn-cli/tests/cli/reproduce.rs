//! `ipd3qn reproduce`: the report.

use crate::common::*;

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
