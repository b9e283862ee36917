//! Scale-out as partition + merge over the resumable runner (as Hydra's submitit launcher
//! and W&B sweeps do it): a cluster's scheduler runs the shards, each shard runs its share of
//! the experiment's fixed run order into the same directory, and `merge` builds the tables
//! once every run is there. No scheduler of our own.
//!
//! - [`Shard`]: `--shard I/N` runs the runs whose index is congruent to I mod N.
//! - [`RunList`]: `DIR/runs.json`, every run of the experiment in its fixed order with its
//!   plan, written by every shard (the same bytes) and checked by `merge`.

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::{RunSpec, check_existing_plans};
use crate::config::Plan;
use crate::error::{Error, Result};
use crate::output::atomic_write;

/// `--shard I/N`: the I-th of N shards, `0 <= I < N`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// The whole experiment, one shard.
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    pub fn is_whole(self) -> bool {
        self.count == 1
    }

    /// Whether the run at `run_index` of the fixed run order is this shard's.
    pub fn contains(self, run_index: usize) -> bool {
        run_index % self.count == self.index
    }

    /// This shard's runs, in their order.
    pub fn select<T: Clone>(self, runs: &[T]) -> Vec<T> {
        runs.iter()
            .enumerate()
            .filter(|(i, _)| self.contains(*i))
            .map(|(_, r)| r.clone())
            .collect()
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Shard, String> {
        let help = "write --shard I/N with 0 <= I < N, e.g. --shard 0/4 (Slurm: --shard ${SLURM_ARRAY_TASK_ID}/N)";
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| format!("--shard {s:?} is not I/N\n  help: {help}"))?;
        let parse = |v: &str| v.trim().parse::<usize>().ok();
        match (parse(i), parse(n)) {
            (Some(index), Some(count)) if count >= 1 && index < count => Ok(Shard { index, count }),
            (Some(_), Some(0)) => Err(format!("--shard {s}: N is 0\n  help: {help}")),
            (Some(index), Some(count)) => Err(format!(
                "--shard {s}: shard {index} does not exist among {count} (they are 0 to {})\n  help: {help}",
                count - 1
            )),
            _ => Err(format!("--shard {s:?}: I and N must be whole numbers\n  help: {help}")),
        }
    }
}

/// One run of a [`RunList`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ListedRun {
    pub name: String,
    /// The run's directory, relative to the experiment's.
    pub dir: PathBuf,
    pub plan: Plan,
}

/// `DIR/runs.json`: what `merge` needs to know of an experiment, whichever command made it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunList {
    /// The command that made it: `compare`, `sweep`, `reproduce`, `path-bench`, `usv-bench`
    /// or `generalize`.
    pub kind: String,
    /// The file whose presence in a run's directory says the run is done.
    #[serde(default = "summary_json")]
    pub done_file: String,
    /// For the benches whose merge is their own last step: the command without `--shard`,
    /// and where it ran, for `merge` to finish it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub command: Option<Invocation>,
    pub runs: Vec<ListedRun>,
}

/// A command line and its working directory.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Invocation {
    pub cwd: PathBuf,
    /// The arguments after the program's name, `--shard` and its value left out.
    pub args: Vec<String>,
}

impl Invocation {
    /// This process's own command line, without `--shard I/N` (so that every shard records
    /// the same one).
    pub fn current() -> Invocation {
        let mut args = Vec::new();
        let mut skip = false;
        for a in std::env::args().skip(1) {
            if skip {
                skip = false;
            } else if a == "--shard" {
                skip = true;
            } else if !a.starts_with("--shard=") {
                args.push(a);
            }
        }
        Invocation {
            cwd: std::env::current_dir().unwrap_or_default(),
            args,
        }
    }
}

fn summary_json() -> String {
    "summary.json".into()
}

/// What `merge` found of a [`RunList`]'s runs on disk.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RunCensus {
    pub done: Vec<String>,
    /// Runs that left `failure.json` (diverged): the tables count them as failed.
    pub failed: Vec<String>,
    /// Runs with neither a `summary.json` nor a `failure.json`.
    pub missing: Vec<String>,
}

impl RunList {
    pub const FILE: &'static str = "runs.json";

    /// The list of `specs`, whose directories lie under `root`.
    pub fn of(kind: &str, specs: &[RunSpec], root: &Path) -> RunList {
        RunList {
            kind: kind.to_string(),
            done_file: summary_json(),
            command: None,
            runs: specs
                .iter()
                .map(|s| ListedRun {
                    name: s.name(),
                    dir: s.dir.strip_prefix(root).unwrap_or(&s.dir).to_path_buf(),
                    plan: s.plan.clone(),
                })
                .collect(),
        }
    }

    /// A list that records the command that made it, for `merge` to finish.
    pub fn with_command(mut self, command: Invocation) -> RunList {
        self.command = Some(command);
        self
    }

    /// A list whose runs are done when `file` exists (a run that writes no `summary.json`).
    pub fn done_when(mut self, file: &str) -> RunList {
        self.done_file = file.to_string();
        self
    }

    /// Writes `root/runs.json` (atomically), or checks the one there: a list on disk with
    /// other runs (a shard started with other arguments) is an error naming the difference,
    /// since the shards would partition two different experiments into one directory.
    pub fn save(&self, root: &Path) -> Result<()> {
        std::fs::create_dir_all(root).map_err(|e| Error::io(root, "cannot create the output directory", e))?;
        let path = root.join(Self::FILE);
        if path.is_file() {
            let old = RunList::load(root)?;
            return match self.difference(&old) {
                // The first writer's command stays (shards may differ in --jobs alone).
                None => Ok(()),
                Some(what) => Err(Error::invalid(
                    format!(
                        "{}: the experiment there was planned with other arguments: {what}",
                        path.display()
                    ),
                    "start every shard with the same command (only --shard differs), give another --out, or remove the directory to plan afresh",
                )),
            };
        }
        let json = serde_json::to_vec_pretty(self).expect("a run list serializes");
        atomic_write(&path, &json)
    }

    /// How this list differs from `old` (the one on disk), if it does, in what it runs.
    fn difference(&self, old: &RunList) -> Option<String> {
        if self.kind != old.kind {
            return Some(format!(
                "it is a {} experiment, this command is {}",
                old.kind, self.kind
            ));
        }
        if self.done_file != old.done_file {
            return Some(format!(
                "its runs are done at {}, here at {}",
                old.done_file, self.done_file
            ));
        }
        if self.runs.len() != old.runs.len() {
            return Some(format!(
                "it has {} runs, this command {}",
                old.runs.len(),
                self.runs.len()
            ));
        }
        for (i, (a, b)) in old.runs.iter().zip(&self.runs).enumerate() {
            if a.dir != b.dir {
                return Some(format!(
                    "run {i} is {} there and {} here",
                    a.dir.display(),
                    b.dir.display()
                ));
            }
            if a.plan != b.plan {
                return Some(format!(
                    "run {} has another plan (differing keys: {})",
                    a.dir.display(),
                    super::differing_keys(&a.plan, &b.plan).join(", ")
                ));
            }
        }
        None
    }

    pub fn load(root: &Path) -> Result<RunList> {
        let path = root.join(Self::FILE);
        let text = std::fs::read_to_string(&path).map_err(|e| {
            Error::invalid(
                format!("{}: cannot read the experiment's run list: {e}", path.display()),
                "give the --out directory of a sharded compare, sweep, reproduce, path-bench, usv-bench or generalize",
            )
        })?;
        serde_json::from_str(&text).map_err(|e| {
            Error::invalid(
                format!("{}: not a run list ipd3qn wrote ({e})", path.display()),
                "give the --out directory of a sharded compare, sweep, reproduce, path-bench, usv-bench or generalize",
            )
        })
    }

    /// The specs of the list, with their directories under `root`.
    pub fn specs(&self, root: &Path) -> Vec<RunSpec> {
        self.runs
            .iter()
            .map(|r| RunSpec {
                group: r
                    .dir
                    .parent()
                    .and_then(Path::file_name)
                    .map_or_else(String::new, |g| g.to_string_lossy().into_owned()),
                seed: r.plan.train.seed,
                plan: r.plan.clone(),
                dir: root.join(&r.dir),
            })
            .collect()
    }

    /// Which runs are done, failed or missing; an error if a run's `plan.toml` is not the
    /// plan the list has for it (a shard of another experiment wrote there).
    pub fn census(&self, root: &Path) -> Result<RunCensus> {
        check_existing_plans(&self.specs(root))?;
        let mut census = RunCensus::default();
        for run in &self.runs {
            let dir = root.join(&run.dir);
            let done = if self.done_file == "summary.json" {
                // Done only when its summary parses and is this plan's.
                super::finished_summary(&dir, &run.plan).is_some()
            } else {
                dir.join(&self.done_file).is_file()
            };
            let bucket = if done {
                &mut census.done
            } else if dir.join("failure.json").is_file() {
                &mut census.failed
            } else {
                &mut census.missing
            };
            bucket.push(run.dir.display().to_string());
        }
        Ok(census)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_run_order() {
        let runs: Vec<usize> = (0..23).collect();
        for n in 1..=7 {
            let mut seen = Vec::new();
            for i in 0..n {
                let shard: Shard = format!("{i}/{n}").parse().unwrap();
                let mine = shard.select(&runs);
                assert!(mine.iter().all(|r| r % n == i), "{shard}: {mine:?}");
                seen.extend(mine);
            }
            seen.sort_unstable();
            assert_eq!(seen, runs, "the {n} shards together run every run once");
        }
        assert!(Shard::WHOLE.is_whole() && Shard::WHOLE.select(&runs) == runs);
    }

    #[test]
    fn a_run_list_on_disk_for_other_runs_is_refused_naming_the_difference() {
        let root = std::env::temp_dir().join(format!("ipd3qn-runlist-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let plan = |seed: u64| {
            let mut p = Plan::default_for(crate::env::EnvName::CartPole, crate::agent::Algo::Dqn).unwrap();
            p.train.seed = seed;
            p
        };
        let specs = |seeds: &[u64], lr: f64| -> Vec<RunSpec> {
            seeds
                .iter()
                .map(|&s| {
                    let mut p = plan(s);
                    p.agent.lr = lr;
                    RunSpec {
                        group: "dqn".into(),
                        seed: s,
                        plan: p,
                        dir: root.join("dqn").join(format!("seed-{s}")),
                    }
                })
                .collect()
        };
        RunList::of("compare", &specs(&[0, 1, 2], 0.01), &root)
            .save(&root)
            .unwrap();
        let before = std::fs::read(root.join(RunList::FILE)).unwrap();
        // The same runs again (another shard of the same experiment): accepted, untouched.
        RunList::of("compare", &specs(&[0, 1, 2], 0.01), &root)
            .save(&root)
            .unwrap();
        for (list, needle) in [
            (
                RunList::of("compare", &specs(&[0, 1], 0.01), &root),
                "it has 3 runs, this command 2",
            ),
            (
                RunList::of("sweep", &specs(&[0, 1, 2], 0.01), &root),
                "it is a compare experiment",
            ),
            (
                RunList::of("compare", &specs(&[0, 1, 2], 0.02), &root),
                "differing keys: agent.lr",
            ),
        ] {
            let e = list.save(&root).unwrap_err();
            assert!(e.is_input_error());
            assert!(e.to_string().contains(needle), "{e}");
        }
        assert_eq!(std::fs::read(root.join(RunList::FILE)).unwrap(), before);
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn bad_shards_are_refused_with_a_help() {
        for (s, needle) in [
            ("2/2", "shard 2 does not exist among 2"),
            ("0/0", "N is 0"),
            ("1", "is not I/N"),
            ("a/3", "whole numbers"),
            ("-1/3", "whole numbers"),
        ] {
            let e = s.parse::<Shard>().unwrap_err();
            assert!(e.contains(needle) && e.contains("help:"), "{s}: {e}");
        }
        assert_eq!("3/4".parse::<Shard>().unwrap(), Shard { index: 3, count: 4 });
    }
}
