//! The tests that run outside Rust, so that `cargo test --release --workspace` (the README's
//! one test command) runs every test: the Python package's (pytest, scripts/python-test) and
//! the cluster test on a real local Slurm (scripts/slurm-test). Each gets this build's CLI,
//! after scripts/test-setup has made sure of what they need.

use std::path::Path;
use std::process::Command;

mod setup;

fn run_script(name: &str) {
    setup::ensure();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let status = Command::new(root.join("scripts").join(name))
        .current_dir(&root)
        .env("IPD3QN_BIN", env!("CARGO_BIN_EXE_ipd3qn"))
        .status()
        .unwrap_or_else(|e| panic!("cannot run scripts/{name}: {e}"));
    assert!(status.success(), "scripts/{name} failed: {status}");
}

#[test]
fn the_python_package_tests_pass() {
    run_script("python-test");
}

#[test]
fn sharded_experiments_run_on_a_real_slurm() {
    run_script("slurm-test");
}
