//! `ipd3qn slurm`: job arrays and their scripts.

use std::process::Command;

use crate::common::*;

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
