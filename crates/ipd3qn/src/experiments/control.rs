//! What a front end hands an experiment besides its request: a cancel flag, checked at every
//! episode boundary, and a progress sink (the CLI's progress bar, Python's silence).

use std::sync::atomic::{AtomicBool, Ordering};

/// Where an experiment reports how far it is. Every method has a do-nothing default.
pub trait Progress: Sync {
    /// A phase of `total` units (runs, pairs) begins.
    fn start(&self, _title: &str, _total: u64) {}
    /// One unit is done.
    fn advance(&self) {}
    /// A line about one finished unit ("dqn seed 0: converged at episode 41, ...").
    fn line(&self, _text: &str) {}
    /// The phase is over.
    fn finish(&self) {}
    /// A message for the user, apart from any phase (the CLI prints it to stdout).
    fn note(&self, _text: &str) {}
    /// A warning (the CLI prints each once per process, to stderr).
    fn warn(&self, _text: &str) {}
}

/// Reports nothing.
pub struct Silent;

impl Progress for Silent {}

/// The cancel flag and the progress sink of one experiment.
#[derive(Clone, Copy)]
pub struct Control<'a> {
    pub cancel: &'a AtomicBool,
    pub progress: &'a dyn Progress,
}

impl<'a> Control<'a> {
    pub fn new(cancel: &'a AtomicBool, progress: &'a dyn Progress) -> Self {
        Control { cancel, progress }
    }

    /// Never cancelled, reports nothing: for tests and library callers that wait.
    pub fn silent() -> Control<'static> {
        static NEVER: AtomicBool = AtomicBool::new(false);
        Control {
            cancel: &NEVER,
            progress: &Silent,
        }
    }

    pub fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::SeqCst)
    }
}
