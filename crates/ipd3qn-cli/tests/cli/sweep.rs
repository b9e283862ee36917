//! `ipd3qn sweep`: one group per value.

use crate::common::*;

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
