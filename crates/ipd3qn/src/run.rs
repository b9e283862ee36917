//! The one run loop: a [`Trainer`] to the end of its budget, with checkpoints, resumption
//! from one, divergence handled one way, and cancellation at episode boundaries. `train`,
//! every experiment, path-bench and the Python package all run through [`run_to_end`].

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::output::{self, atomic_write};
use crate::train::{EpisodeRecord, RunSummary, Trainer};

/// What a diverged run leaves in its directory (`failure.json`) instead of `summary.json`:
/// an experiment that meets it again skips the run and reports it.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Failure {
    pub run: String,
    pub error: String,
}

/// The file a diverged run leaves.
pub const FAILURE_FILE: &str = "failure.json";

/// Where and what the loop writes.
#[derive(Debug, Clone, Copy, Default)]
pub struct RunFiles<'a> {
    /// The run's directory: its checkpoint, `failure.json` and (with `results`) its result
    /// files. `None` writes nothing.
    pub dir: Option<&'a Path>,
    /// Whether a finished run writes its results (`write_run`) there; path-bench keeps only
    /// its own row.
    pub results: bool,
    /// A checkpoint every K episodes as well as on cancellation.
    pub checkpoint_every: Option<u64>,
}

/// How [`run_to_end`] ended.
#[derive(Debug)]
pub enum RunEnd {
    /// The whole budget ran; the summary (written with `results`).
    Finished(Box<RunSummary>),
    /// Training diverged ([`Error::Divergence`]); `failure.json` says so (when there is a
    /// directory).
    Diverged(Error),
    /// `stop` said stop at an episode boundary; a checkpoint holds the progress.
    Stopped,
}

/// Runs `trainer` to the end of its budget. Before each episode `stop` is asked whether to
/// stop; after each, `on_episode` sees the trainer and its record (a progress bar, a greedy
/// probe). A divergence ends the run as [`RunEnd::Diverged`]; any other error (an input
/// error, an I/O error) is returned.
pub fn run_to_end(
    trainer: &mut Trainer,
    files: RunFiles,
    stop: &mut dyn FnMut() -> bool,
    on_episode: &mut dyn FnMut(&Trainer, &EpisodeRecord) -> Result<()>,
) -> Result<RunEnd> {
    while !trainer.is_done() {
        if stop() {
            // Stopped at an episode boundary: keep the progress for the next invocation.
            if let Some(dir) = files.dir
                && !trainer.episodes.is_empty()
            {
                output::write_checkpoint(dir, trainer)?;
            }
            return Ok(RunEnd::Stopped);
        }
        let record = match trainer.run_episode() {
            Ok(record) => record.clone(),
            Err(e) if e.is_input_error() => return Err(e),
            Err(e) => {
                let failure = Failure {
                    run: trainer.run_name().to_string(),
                    error: e.to_string(),
                };
                if let Some(dir) = files.dir {
                    atomic_write(&dir.join(FAILURE_FILE), &serde_json::to_vec_pretty(&failure)?)?;
                }
                return Ok(RunEnd::Diverged(e));
            }
        };
        on_episode(trainer, &record)?;
        if let (Some(dir), Some(k)) = (files.dir, files.checkpoint_every)
            && (record.episode as u64).is_multiple_of(k)
            && !trainer.is_done()
        {
            output::write_checkpoint(dir, trainer)?;
        }
    }
    let summary = match files.dir {
        Some(dir) if files.results => output::write_run(dir, trainer)?,
        _ => trainer.summary(),
    };
    // The run is whole: a checkpoint of it would only be resumed into the same end.
    if let Some(dir) = files.dir {
        let _ = std::fs::remove_file(dir.join("checkpoint.json"));
    }
    Ok(RunEnd::Finished(Box::new(summary)))
}

/// The lock file of a run directory: held (an advisory `flock`, released by the OS on any
/// exit, SIGKILL included) while a process trains the run.
pub const LOCK_FILE: &str = "lock";

fn open_lock(dir: &Path) -> Result<(std::fs::File, std::path::PathBuf)> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "cannot create the output directory", e))?;
    let path = dir.join(LOCK_FILE);
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| Error::io(&path, "cannot open the run's lock file", e))?;
    Ok((file, path))
}

/// Takes the run directory's lock, waiting while another process holds it (two shards
/// started on one `--out`): never two trainers on one run. `None` when `stop` said stop
/// while waiting.
pub fn lock_run(dir: &Path, stop: &dyn Fn() -> bool) -> Result<Option<std::fs::File>> {
    let (file, path) = open_lock(dir)?;
    loop {
        match file.try_lock() {
            Ok(()) => return Ok(Some(file)),
            Err(std::fs::TryLockError::WouldBlock) => {
                if stop() {
                    return Ok(None);
                }
                std::thread::sleep(std::time::Duration::from_millis(50));
            }
            Err(std::fs::TryLockError::Error(e)) => {
                return Err(Error::io(&path, "cannot lock the run directory", e));
            }
        }
    }
}

/// Takes the run directory's lock or refuses at once (an input error, exit code 2 in the
/// CLI): `train` on a directory another process is training. Waiting, as an experiment's
/// shards do, would only retrain the same run over the first one's files.
pub fn try_lock_run(dir: &Path) -> Result<std::fs::File> {
    let (file, path) = open_lock(dir)?;
    match file.try_lock() {
        Ok(()) => Ok(file),
        Err(std::fs::TryLockError::WouldBlock) => Err(Error::invalid(
            format!(
                "{}: another process is training this run directory (it holds {})",
                dir.display(),
                path.display()
            ),
            "wait for it to finish (then --resume or read its results), or give another --out",
        )),
        Err(std::fs::TryLockError::Error(e)) => Err(Error::io(&path, "cannot lock the run directory", e)),
    }
}
