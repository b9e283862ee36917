//! What the experiment commands share: their common flags, the progress bar, and the stop
//! flag a Ctrl-C or SIGTERM sets (the library's cancel flag).

use std::sync::atomic::{AtomicBool, Ordering};

use std::path::PathBuf;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use ipd3qn::config::{ConfigSource, Overrides};
use ipd3qn::experiments::compare::ExperimentRequest;
use ipd3qn::experiments::control::{Control, Progress};
use ipd3qn::experiments::shard::Shard;

/// The flags compare and sweep share.
#[derive(Debug, Args)]
pub struct ExperimentArgs {
    #[command(flatten)]
    pub env: crate::args::EnvArgs,
    /// A TOML config (see configs/); the embedded default of --env when absent.
    #[arg(long)]
    pub config: Option<PathBuf>,
    #[arg(long, default_value_t = 10)]
    pub seeds: u64,
    /// Worker threads (default: all cores). The results do not depend on it.
    #[arg(long)]
    pub jobs: Option<usize>,
    #[arg(long)]
    pub episodes: Option<usize>,
    /// Override a config key: --set agent.lr=0.005 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Episodes of the trailing mean that smooths the learning curves.
    #[arg(long, default_value_t = 10)]
    pub smooth: usize,
    #[arg(long)]
    pub out: PathBuf,
    /// Run only shard I of N: the runs whose index in the experiment's run order is I mod N,
    /// into the same --out; no tables (`ipd3qn merge OUT` makes them once all shards are done).
    #[arg(long, value_name = "I/N", value_parser = |s: &str| s.parse::<Shard>())]
    pub shard: Option<Shard>,
}

impl ExperimentArgs {
    /// The config source and the overrides of these flags (no preset yet).
    pub fn resolve(&self) -> anyhow::Result<(ConfigSource, Overrides)> {
        let source = super::train::config_source(&self.config, &self.env)?;
        let mut flags = self.env.overrides();
        if let Some(e) = self.episodes {
            flags.push(("train.episodes".into(), toml::Value::Integer(e as i64)));
        }
        Ok((
            source,
            Overrides {
                flags,
                algo: None,
                sets: self.sets.clone(),
            },
        ))
    }

    /// The library's request for these flags.
    pub fn request(&self) -> anyhow::Result<ExperimentRequest> {
        let (source, overrides) = self.resolve()?;
        Ok(ExperimentRequest {
            source,
            overrides,
            seeds: self.seeds,
            out: self.out.clone(),
            jobs: self.jobs(),
            shard: self.shard,
            smooth: self.smooth,
        })
    }

    pub fn jobs(&self) -> usize {
        self.jobs.unwrap_or_else(default_jobs)
    }
}

/// Set by SIGINT or SIGTERM: runs stop at their next episode boundary.
pub static STOP: AtomicBool = AtomicBool::new(false);

pub fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The progress bar (runs done of total, elapsed, ETA) and a line per finished run; on a
/// terminal-less stderr, the lines alone.
pub struct Bar(std::sync::Mutex<Option<ProgressBar>>);

impl Bar {
    pub fn new() -> Self {
        Bar(std::sync::Mutex::new(None))
    }

    fn with(&self, f: impl FnOnce(&ProgressBar)) {
        if let Some(bar) = self.0.lock().unwrap_or_else(|e| e.into_inner()).as_ref() {
            f(bar)
        }
    }
}

impl Progress for Bar {
    fn start(&self, title: &str, total: u64) {
        let bar = ProgressBar::new(total);
        bar.set_style(
            ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} runs, {elapsed} elapsed, ETA {eta}")
                .expect("a valid template")
                .progress_chars("=> "),
        );
        bar.set_prefix(title.to_string());
        *self.0.lock().unwrap_or_else(|e| e.into_inner()) = Some(bar);
    }
    fn advance(&self) {
        self.with(|b| b.inc(1));
    }
    fn line(&self, text: &str) {
        self.with(|b| {
            if b.is_hidden() {
                eprintln!("{text}")
            } else {
                b.println(text)
            }
        });
    }
    fn finish(&self) {
        if let Some(b) = self.0.lock().unwrap_or_else(|e| e.into_inner()).take() {
            b.finish_and_clear();
        }
    }
    fn note(&self, text: &str) {
        println!("{text}");
    }
    fn warn(&self, text: &str) {
        warn_once(text);
    }
}

/// The control every experiment command runs with: [`STOP`], set by SIGINT or SIGTERM, and a
/// progress bar.
pub fn with_control<T>(f: impl FnOnce(Control) -> T) -> T {
    let _ = ctrlc::set_handler(|| STOP.store(true, Ordering::SeqCst));
    let bar = Bar::new();
    f(Control::new(&STOP, &bar))
}

/// Prints a warning once per process, however many runs or threads give it (a chart's
/// warning comes from every run that reads it).
pub fn warn_once(text: &str) {
    use std::sync::Mutex;
    static SHOWN: Mutex<Vec<String>> = Mutex::new(Vec::new());
    let mut shown = SHOWN.lock().unwrap_or_else(|e| e.into_inner());
    if !shown.iter().any(|s| s == text) {
        eprintln!("warning: {text}");
        shown.push(text.to_string());
    }
}
