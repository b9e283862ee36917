//! The tests' own set-up (a module of each test file that needs it):
//! scripts/test-setup checks what the tests need beyond Rust (chromium, Slurm, Python with
//! venv) and, as root, installs what is missing; without root it fails with one message that
//! names every missing piece and how to install it. Run once a test binary.

use std::path::Path;
use std::process::Command;
use std::sync::OnceLock;

/// Runs scripts/test-setup once; panics with its message when something is missing.
pub fn ensure() {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    let result = DONE.get_or_init(|| {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let o = Command::new(root.join("scripts/test-setup"))
            .output()
            .map_err(|e| format!("cannot run scripts/test-setup: {e}"))?;
        if o.status.success() {
            Ok(())
        } else {
            Err(String::from_utf8_lossy(&o.stderr).into_owned())
        }
    });
    if let Err(message) = result {
        panic!("{message}");
    }
}
