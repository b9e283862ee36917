//! `ipd3qn slurm`: an experiment as a Slurm job array (one task a shard) and its merge, as
//! two sbatch scripts in the experiment's `--out`, optionally submitted with the merge
//! depending on the array (`afterok`). Slurm schedules; we only shard and merge.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

use anyhow::{Context, bail};
use clap::Args;
use ipd3qn::output::atomic_write;

#[derive(Debug, Args)]
pub struct SlurmArgs {
    /// How many array tasks (shards) to split the experiment into.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub shards: u32,
    /// The partition (`#SBATCH --partition`); the cluster's default when absent.
    #[arg(long)]
    pub partition: Option<String>,
    /// Each task's time limit, HH:MM:SS (or any form sbatch's --time takes).
    #[arg(long)]
    pub time: Option<String>,
    /// Cores per task; the experiment's --jobs within a shard, unless the command sets it.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub cpus_per_task: u32,
    /// Cores for the merge job (for tune and usv-bench it runs the final phase); the tasks'
    /// --cpus-per-task when absent.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub merge_cpus: Option<u32>,
    /// Submit both scripts (sbatch), the merge after the array succeeds, and print the ids.
    #[arg(long)]
    pub submit: bool,
    /// The experiment: an ipd3qn command with --out, e.g. `-- compare --env maze --out DIR`.
    #[arg(last = true, required = true, value_name = "COMMAND")]
    pub command: Vec<String>,
}

/// The commands that take `--shard`.
const SHARDABLE: [&str; 8] = [
    "compare",
    "sweep",
    "reproduce",
    "path-bench",
    "usv-bench",
    "traffic-bench",
    "generalize",
    "tune",
];

/// A word quoted for bash: as it is when it is plain, else in single quotes.
fn quote(word: &str) -> String {
    ipd3qn::output::shell_quote(word)
}

/// A value for an `#SBATCH` line, in sbatch's own quoting: its directive parser knows double
/// quotes and backslash escapes, not bash's single quotes. A value sbatch cannot carry on one
/// line (a newline, a control character) is refused.
fn sbatch_value(flag: &str, value: &str) -> anyhow::Result<String> {
    if let Some(c) = value.chars().find(|c| c.is_control()) {
        bail!(
            "{flag} {value:?} holds the control character {c:?}, which an #SBATCH line cannot carry (a newline would end the directive and run the rest as a command)\n  help: give {flag} without it"
        );
    }
    let plain = !value.is_empty()
        && value
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c));
    Ok(if plain {
        value.to_string()
    } else {
        format!("\"{}\"", value.replace('\\', "\\\\").replace('"', "\\\""))
    })
}

/// What slurm needs of the command line it shards (the dispatcher knows every command).
pub struct Commands {
    /// Whether the command `kind` has the flag `--long`.
    pub takes_flag: fn(&str, &str) -> bool,
    /// The `--out` of a command line.
    pub out_of: fn(&[String]) -> anyhow::Result<PathBuf>,
}

fn has_flag(command: &[String], flag: &str) -> bool {
    command.iter().any(|a| a == flag || a.starts_with(&format!("{flag}=")))
}

struct Scripts {
    array: String,
    merge: String,
}

fn scripts(args: &SlurmArgs, commands: &Commands, bin: &Path, cwd: &Path, out: &Path) -> anyhow::Result<Scripts> {
    let n = args.shards;
    let logs = out.join("slurm");
    let partition = args
        .partition
        .as_deref()
        .map(|p| sbatch_value("--partition", p))
        .transpose()?;
    let time = args.time.as_deref().map(|t| sbatch_value("--time", t)).transpose()?;
    let shard_log = sbatch_value("--out", &logs.join("shard-%a.out").display().to_string())?;
    let merge_log = sbatch_value("--out", &logs.join("merge.out").display().to_string())?;
    let header = |name: &str, extra: &[String]| {
        let mut s = String::from("#!/bin/bash\n");
        s += &format!("#SBATCH --job-name={}\n", quote(name));
        for line in extra {
            s += &format!("#SBATCH {line}\n");
        }
        if let Some(p) = &partition {
            s += &format!("#SBATCH --partition={p}\n");
        }
        if let Some(t) = &time {
            s += &format!("#SBATCH --time={t}\n");
        }
        s += "# Written by `ipd3qn slurm`; resubmitting skips the runs already finished.\n";
        s += "set -euo pipefail\n";
        s += &format!("cd {}\n", quote(&cwd.display().to_string()));
        s
    };
    let kind = &args.command[0];
    let mut array = header(
        &format!("ipd3qn-{kind}"),
        &[
            format!("--array=0-{}", n - 1),
            format!("--cpus-per-task={}", args.cpus_per_task),
            format!("--output={shard_log}"),
        ],
    );
    let mut words: Vec<String> = std::iter::once(bin.display().to_string())
        .chain(args.command.iter().cloned())
        .map(|w| quote(&w))
        .collect();
    // Only a command that has --jobs gets one (generalize has none).
    if (commands.takes_flag)(kind, "jobs") && !has_flag(&args.command, "--jobs") {
        words.push(format!("--jobs {}", args.cpus_per_task));
    }
    words.push(format!("--shard \"${{SLURM_ARRAY_TASK_ID}}/{n}\""));
    array += &format!("exec {}\n", words.join(" "));
    let mut merge = header(
        &format!("ipd3qn-{kind}-merge"),
        &[
            format!("--cpus-per-task={}", args.merge_cpus.unwrap_or(args.cpus_per_task)),
            format!("--output={merge_log}"),
        ],
    );
    merge += &format!(
        "exec {} merge {}\n",
        quote(&bin.display().to_string()),
        quote(&out.display().to_string())
    );
    Ok(Scripts { array, merge })
}

/// `sbatch --parsable ...`: the job id it prints (`123`, or `123;cluster`).
fn sbatch(args: &[String]) -> anyhow::Result<String> {
    let output = Command::new("sbatch").arg("--parsable").args(args).output().map_err(|e| {
        anyhow::anyhow!(
            "cannot run sbatch: {e}\n  help: run on a Slurm login node, or leave out --submit and submit the scripts yourself"
        )
    })?;
    if !output.status.success() {
        bail!(
            "sbatch {} failed: {}\n  help: check the partition, the time limit and the cluster's state (sinfo)",
            args.join(" "),
            String::from_utf8_lossy(&output.stderr).trim()
        );
    }
    let id = String::from_utf8_lossy(&output.stdout);
    let id = id.trim().split(';').next().unwrap_or_default().to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        bail!("sbatch printed {id:?}, not a job id");
    }
    Ok(id)
}

pub fn run(args: SlurmArgs, commands: &Commands) -> anyhow::Result<ExitCode> {
    let kind = args.command[0].as_str();
    if !SHARDABLE.contains(&kind) {
        bail!(
            "`{kind}` cannot be sharded\n  help: give one of {} after --",
            SHARDABLE.join(", ")
        );
    }
    if has_flag(&args.command, "--shard") {
        bail!("the experiment command has --shard already\n  help: leave it out: each array task adds its own");
    }
    let out = (commands.out_of)(&args.command)?;
    let cwd = std::env::current_dir().context("the current directory")?;
    // The scripts run elsewhere and later: absolute paths, the same binary.
    let out = if out.is_absolute() { out } else { cwd.join(out) };
    let bin = std::env::current_exe().context("the path of this ipd3qn binary")?;
    let s = scripts(&args, commands, &bin, &cwd, &out)?;
    let dir = out.join("slurm");
    std::fs::create_dir_all(&dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    let (array, merge) = (dir.join("array.sbatch"), dir.join("merge.sbatch"));
    atomic_write(&array, s.array.as_bytes())?;
    atomic_write(&merge, s.merge.as_bytes())?;
    println!("{}\n{}", array.display(), merge.display());
    if args.submit {
        let array_id = sbatch(&[array.display().to_string()])?;
        let merge_id = sbatch(&[format!("--dependency=afterok:{array_id}"), merge.display().to_string()])?;
        println!(
            "array job {array_id} ({} tasks), merge job {merge_id} after it",
            args.shards
        );
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_are_quoted_for_bash_only_when_needed() {
        assert_eq!(quote("runs/maze-1"), "runs/maze-1");
        assert_eq!(quote("agent.lr=0.005"), "agent.lr=0.005");
        assert_eq!(quote("a b"), "'a b'");
        assert_eq!(quote("it's"), r"'it'\''s'");
        assert_eq!(quote(r#"env.encoding="patch""#), r#"'env.encoding="patch"'"#);
        assert_eq!(quote(""), "''");
    }

    #[test]
    fn the_array_runs_each_shard_and_the_merge_waits() {
        let args = SlurmArgs::try_parse_from_cli(&[
            "--shards",
            "4",
            "--partition",
            "cpu",
            "--time",
            "01:00:00",
            "--cpus-per-task",
            "2",
            "--",
            "compare",
            "--env",
            "maze",
            "--seeds",
            "30",
            "--set",
            "agent.lr=0.01",
            "--out",
            "runs/x",
        ]);
        let s = scripts(
            &args,
            &TEST_COMMANDS,
            Path::new("/opt/ipd3qn"),
            Path::new("/home/me"),
            Path::new("/home/me/runs/x"),
        )
        .unwrap();
        assert!(s.array.contains("#SBATCH --array=0-3\n"), "{}", s.array);
        assert!(s.array.contains("#SBATCH --partition=cpu\n#SBATCH --time=01:00:00\n"));
        assert!(s.array.contains("#SBATCH --cpus-per-task=2\n"));
        assert!(s.array.contains("cd /home/me\n"));
        assert!(s.array.ends_with(
            "exec /opt/ipd3qn compare --env maze --seeds 30 --set agent.lr=0.01 --out runs/x --jobs 2 --shard \"${SLURM_ARRAY_TASK_ID}/4\"\n"
        ));
        assert!(
            s.merge.ends_with("exec /opt/ipd3qn merge /home/me/runs/x\n"),
            "{}",
            s.merge
        );
        assert!(s.merge.contains("#SBATCH --output=/home/me/runs/x/slurm/merge.out\n"));
        // The merge asks for the tasks' cores unless told otherwise.
        assert!(s.merge.contains("#SBATCH --cpus-per-task=2\n"), "{}", s.merge);
    }

    #[test]
    fn only_commands_with_jobs_get_jobs_and_the_merge_takes_its_own_cpus() {
        let args = SlurmArgs::try_parse_from_cli(&[
            "--shards",
            "2",
            "--cpus-per-task",
            "3",
            "--merge-cpus",
            "4",
            "--",
            "generalize",
            "--model",
            "m",
            "--out",
            "o",
        ]);
        let s = scripts(
            &args,
            &TEST_COMMANDS,
            Path::new("/b"),
            Path::new("/c"),
            Path::new("/c/o"),
        )
        .unwrap();
        assert!(!s.array.contains("--jobs"), "generalize has no --jobs: {}", s.array);
        assert!(s.merge.contains("#SBATCH --cpus-per-task=4\n"), "{}", s.merge);
    }

    #[test]
    fn sbatch_values_are_in_sbatchs_quoting_and_a_newline_is_refused() {
        assert_eq!(super::sbatch_value("--time", "01:00:00").unwrap(), "01:00:00");
        assert_eq!(
            super::sbatch_value("--out", "/r/a b#c/slurm/merge.out").unwrap(),
            "\"/r/a b#c/slurm/merge.out\""
        );
        assert_eq!(super::sbatch_value("--partition", r#"a"b\c"#).unwrap(), r#""a\"b\\c""#);
        let e = super::sbatch_value("--partition", "cpu\nrm -rf /")
            .unwrap_err()
            .to_string();
        assert!(e.contains("control character") && e.contains("--partition"), "{e}");
        let args = SlurmArgs::try_parse_from_cli(&[
            "--shards",
            "2",
            "--time",
            "1:00\necho hi",
            "--",
            "compare",
            "--env",
            "maze",
            "--out",
            "o",
        ]);
        assert!(
            scripts(
                &args,
                &TEST_COMMANDS,
                Path::new("/b"),
                Path::new("/c"),
                Path::new("/c/o")
            )
            .is_err()
        );
    }

    /// The flags as the CLI would parse them after `ipd3qn slurm`.
    #[derive(clap::Parser)]
    struct Parsed {
        #[command(flatten)]
        args: SlurmArgs,
    }

    /// The commands these tests shard: compare and tune take --jobs, generalize does not.
    const TEST_COMMANDS: Commands = Commands {
        takes_flag: |kind, long| long == "jobs" && kind != "generalize",
        out_of: |_| Ok(PathBuf::from("o")),
    };

    impl SlurmArgs {
        fn try_parse_from_cli(argv: &[&str]) -> SlurmArgs {
            let mut full = vec!["slurm"];
            full.extend_from_slice(argv);
            <Parsed as clap::Parser>::try_parse_from(full).unwrap().args
        }
    }
}
