//! The README and the book, tested (issue #30):
//! - every command in their ```sh blocks runs, in order, as written but for its budget (fewer
//!   episodes, seeds, trials and pairs: the flags of `budget`), and exits 0;
//! - what the commands print and the Markdown they write has no Rust `Debug` text;
//! - every relative link and anchor resolves.
//!
//! `slurm --submit` runs without `--submit` (scripts/slurm-test submits to a real Slurm) and a
//! cluster's `/shared/` filesystem is the scratch directory.
//!
//! The commands run in a scratch directory whose `maps`, `configs`, `models` and `crates` are
//! the repository's, so that their relative paths work and their outputs land there.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

/// README.md and every chapter of the book.
fn documents() -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        let mut entries: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
        entries.sort();
        for p in entries {
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|e| e == "md") {
                out.push(p);
            }
        }
    }
    let mut docs = vec![root().join("README.md")];
    walk(&root().join("docs/book"), &mut docs);
    docs
}

/// The commands of a document's ```sh blocks: continuations joined, comments dropped.
fn commands_of(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut in_sh = false;
    let mut pending = String::new();
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            in_sh = !in_sh && line.trim() == "```sh";
            continue;
        }
        if !in_sh {
            continue;
        }
        let line = line.trim();
        if let Some(head) = line.strip_suffix('\\') {
            pending += head;
            pending.push(' ');
            continue;
        }
        let full = format!("{pending}{line}");
        pending.clear();
        // A ` #` outside quotes starts a comment.
        let comment = full
            .match_indices(" #")
            .map(|(i, _)| i)
            .find(|&i| full[..i].matches('\'').count() % 2 == 0);
        let full = comment.map_or(full.clone(), |i| full[..i].to_string());
        let full = full.split_whitespace().collect::<Vec<_>>().join(" ");
        if !full.is_empty() && !full.starts_with('#') {
            out.push(full);
        }
    }
    out
}

/// Commands that are not run here, each with where it is run instead.
const RUN_ELSEWHERE: &[(&str, &str)] = &[
    ("cargo test --release --workspace", "the test command itself"),
    (
        "cargo install --locked --path crates/ipd3qn-cli",
        "builds the binary these tests run (cargo test builds it)",
    ),
    (
        "pip install ./crates/ipd3qn-py",
        "scripts/python-test installs the package into its venv from the same sources",
    ),
];

/// The budget flags and the largest value the test gives each (the configs' convergence
/// windows, at most 100 episodes, must fit in the episodes).
const BUDGET: &[(&str, u64)] = &[
    ("--episodes", 100),
    ("--seeds", 2),
    ("--final-seeds", 2),
    ("--trials", 2),
    ("--pairs", 4),
    ("--validation-pairs", 2),
    ("--random-maps", 2),
    ("--steps", 2000),
    ("--shards", 2),
    ("--encounters", 2),
];

/// A command as the test runs it: `cargo run --release --` is the binary, each budget flag
/// at most its cap, and the experiments that train without an `--episodes` flag get one.
fn reduced(command: &str) -> Vec<String> {
    let mut words: Vec<String> = shell_words(command);
    if words.starts_with(&["cargo".into(), "run".into(), "--release".into(), "--".into()]) {
        words.drain(..4);
        words.insert(0, "ipd3qn".into());
    }
    for i in 1..words.len() {
        if let Some(&(_, cap)) = BUDGET.iter().find(|(f, _)| *f == words[i - 1])
            && let Ok(n) = words[i].parse::<u64>()
        {
            words[i] = n.min(cap).to_string();
        }
    }
    let sub = words.get(1).cloned().unwrap_or_default();
    let has = |flag: &str| words.iter().any(|w| w == flag);
    let trains = match sub.as_str() {
        "train" | "compare" | "sweep" | "tune" | "path-bench" => true,
        "plan" => !has("--model") && !has("--planner"),
        "usv-bench" => !has("--model"),
        _ => false,
    };
    // `slurm --submit` submits to the cluster the example is written for; scripts/slurm-test
    // submits to a real local Slurm. A cluster's shared filesystem is the scratch directory.
    words.retain(|w| w != "--submit");
    for w in &mut words {
        if let Some(rest) = w.strip_prefix("/shared/") {
            *w = rest.to_string();
        }
    }
    if trains && !words.iter().any(|w| w == "--episodes") {
        // Before any `--` (slurm's experiment command has its own flags).
        let at = words.iter().position(|w| w == "--").unwrap_or(words.len());
        words.splice(at..at, ["--episodes".to_string(), "100".to_string()]);
    }
    words
}

/// Splits a command line as `sh` would, for the quoting the documents use (`'...'`).
fn shell_words(line: &str) -> Vec<String> {
    let mut words = Vec::new();
    let mut word = String::new();
    let (mut quoted, mut any) = (false, false);
    for c in line.chars() {
        match c {
            '\'' => {
                quoted = !quoted;
                any = true;
            }
            c if c.is_whitespace() && !quoted => {
                if any || !word.is_empty() {
                    words.push(std::mem::take(&mut word));
                }
                any = false;
            }
            c => word.push(c),
        }
    }
    if any || !word.is_empty() {
        words.push(word);
    }
    words
}

/// Rust `Debug` text that must not reach a user.
fn debug_text(text: &str) -> Vec<String> {
    let words = [
        "Some(",
        "None",
        "OffChart",
        "StepLimit",
        "OneHot",
        "Onehot",
        "GeodesicCourse",
        "Ipd3qn",
        "Pd3qn",
        "Pd2qn",
        "AtLeast",
        "AtMost",
        "Rmsprop",
        "CurrentConfig",
        "1 seeds",
    ];
    let mut found = Vec::new();
    for line in text.lines() {
        for w in words {
            let hit = line.match_indices(w).any(|(i, _)| {
                let before = line[..i].chars().next_back();
                let after = line[i + w.len()..].chars().next();
                !before.is_some_and(|c| c.is_alphanumeric() || c == '_')
                    && (w.ends_with('(') || !after.is_some_and(|c| c.is_alphanumeric() || c == '_'))
            });
            if hit {
                found.push(format!("{w:?} in: {line}"));
            }
        }
        // An enum variant's Debug form: a CamelCase word (`OffChart`), but for the names of
        // things that are spelled so (Gymnasium's envs, products).
        const NAMES: [&str; 8] = [
            "CartPole",
            "MountainCar",
            "PyTorch",
            "GitHub",
            "NetCDF",
            "DejaVu",
            "JavaScript",
            "MovingAI",
        ];
        for word in line.split(|c: char| !c.is_ascii_alphanumeric()) {
            // An upper-case letter, lower-case ones, then another upper-case letter.
            let rest = word.get(1..).unwrap_or("");
            let camel = word.starts_with(|c: char| c.is_ascii_uppercase())
                && rest.starts_with(|c: char| c.is_ascii_lowercase())
                && rest.contains(|c: char| c.is_ascii_uppercase())
                && word.chars().all(|c| c.is_ascii_alphabetic());
            if camel && !NAMES.contains(&word) {
                found.push(format!("the CamelCase {word:?} in: {line}"));
            }
        }
        // A struct's Debug form: `Name { field: ...`.
        let struct_form = line.split(" { ").skip(1).any(|rest| {
            rest.split(':')
                .next()
                .is_some_and(|f| !f.is_empty() && f.chars().all(|c| c.is_ascii_lowercase() || c == '_'))
        }) && line.split(" { ").next().is_some_and(|head| {
            head.split_whitespace()
                .last()
                .is_some_and(|w| w.chars().next().is_some_and(char::is_uppercase))
        });
        if struct_form {
            found.push(format!("a struct's Debug form in: {line}"));
        }
    }
    found
}

fn markdown_written(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let p = entry.path();
        if p.is_symlink() {
            continue;
        }
        if p.is_dir() {
            markdown_written(&p, out);
        } else if p.extension().is_some_and(|e| e == "md") {
            out.push(p);
        }
    }
}

#[test]
fn every_command_of_the_readme_and_the_book_runs() {
    let scratch = std::env::temp_dir().join(format!("ipd3qn-docs-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&scratch);
    std::fs::create_dir_all(&scratch).unwrap();
    for shared in ["maps", "configs", "models", "crates"] {
        std::os::unix::fs::symlink(root().join(shared), scratch.join(shared)).unwrap();
    }
    let bin_dir = Path::new(env!("CARGO_BIN_EXE_ipd3qn")).parent().unwrap().to_path_buf();
    let path = format!("{}:{}", bin_dir.display(), std::env::var("PATH").unwrap_or_default());
    let mut seen = BTreeSet::new();
    let mut elsewhere_seen = BTreeSet::new();
    let mut failures = Vec::new();
    for doc in documents() {
        let text = std::fs::read_to_string(&doc).unwrap();
        for command in commands_of(&text) {
            if let Some((c, _)) = RUN_ELSEWHERE.iter().find(|(c, _)| *c == command) {
                elsewhere_seen.insert(*c);
                continue;
            }
            if !seen.insert(command.clone()) {
                continue;
            }
            let words = reduced(&command);
            let where_ = doc.strip_prefix(root()).unwrap().display().to_string();
            if words[0] != "ipd3qn" {
                failures.push(format!(
                    "{where_}: `{command}` is not an ipd3qn command; run it here or list it in RUN_ELSEWHERE"
                ));
                continue;
            }
            let output = Command::new("ipd3qn")
                .args(&words[1..])
                .current_dir(&scratch)
                .env("PATH", &path)
                .output()
                .unwrap();
            let printed = format!(
                "{}{}",
                String::from_utf8_lossy(&output.stdout),
                String::from_utf8_lossy(&output.stderr)
            );
            if !output.status.success() {
                failures.push(format!(
                    "{where_}: `{}` exited {}:\n{printed}",
                    words.join(" "),
                    output.status
                ));
            }
            for d in debug_text(&printed) {
                failures.push(format!("{where_}: `{}` printed Rust Debug text: {d}", words.join(" ")));
            }
        }
    }
    let mut written = Vec::new();
    markdown_written(&scratch, &mut written);
    for md in written {
        for d in debug_text(&std::fs::read_to_string(&md).unwrap()) {
            failures.push(format!("{} has Rust Debug text: {d}", md.display()));
        }
    }
    for (c, _) in RUN_ELSEWHERE {
        if !elsewhere_seen.contains(c) {
            failures.push(format!("RUN_ELSEWHERE lists `{c}`, which no document shows any more"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
    let _ = std::fs::remove_dir_all(&scratch);
}

/// GitHub's and mdBook's anchor of a heading.
fn anchor(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || *c == ' ' || *c == '-' || *c == '_')
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

fn anchors_of(text: &str) -> BTreeSet<String> {
    let mut fence = false;
    let mut out = BTreeSet::new();
    for line in text.lines() {
        if line.starts_with("```") {
            fence = !fence;
        }
        if !fence && line.starts_with('#') {
            out.insert(anchor(line.trim_start_matches('#')));
        }
    }
    out
}

/// `[text](target)` links outside code, as (target, line number).
fn links_of(text: &str) -> Vec<(String, usize)> {
    let mut fence = false;
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            fence = !fence;
            continue;
        }
        if fence {
            continue;
        }
        let mut rest = line;
        while let Some(i) = rest.find("](") {
            let after = &rest[i + 2..];
            let Some(end) = after.find(')') else { break };
            out.push((after[..end].to_string(), n + 1));
            rest = &after[end..];
        }
    }
    out
}

#[test]
fn every_link_of_the_readme_and_the_book_resolves() {
    let mut broken = Vec::new();
    let mut docs = documents();
    docs.push(root().join("BENCHMARKS.md"));
    docs.push(root().join("models/README.md"));
    for doc in docs {
        let text = std::fs::read_to_string(&doc).unwrap();
        for (target, line) in links_of(&text) {
            if target.starts_with("http://") || target.starts_with("https://") || target.starts_with("mailto:") {
                continue;
            }
            let (file, frag) = target.split_once('#').unwrap_or((&target, ""));
            let path = if file.is_empty() {
                doc.clone()
            } else {
                doc.parent().unwrap().join(file)
            };
            let at = format!("{}:{line}", doc.strip_prefix(root()).unwrap().display());
            if !path.exists() {
                broken.push(format!("{at}: {target} does not exist"));
                continue;
            }
            if !frag.is_empty() && path.extension().is_some_and(|e| e == "md") {
                let anchors = anchors_of(&std::fs::read_to_string(&path).unwrap());
                if !anchors.contains(frag) {
                    broken.push(format!("{at}: {target}: no heading has the anchor #{frag}"));
                }
            }
        }
    }
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
}

#[test]
fn the_command_extraction_joins_lines_and_drops_comments() {
    let text = "x\n```sh\n# a comment\nipd3qn a \\\n    --b 'c # d'   # why\nipd3qn e\n```\n```python\nipd3qn f\n```\n";
    assert_eq!(commands_of(text), ["ipd3qn a --b 'c # d'", "ipd3qn e"]);
    assert_eq!(
        reduced("cargo run --release -- train --episodes 5000"),
        ["ipd3qn", "train", "--episodes", "100"]
    );
    assert_eq!(shell_words("a 'b c' d"), ["a", "b c", "d"]);
    assert!(!debug_text("end: goal, Current: CurrentConfig { speed: 0.0 }").is_empty());
    assert!(!debug_text("first optimal Some(390)").is_empty());
    assert!(debug_text("the goal is reached; None of the runs failed? no: none").len() == 1);
    assert!(!debug_text("end OffChart").is_empty() && debug_text("CartPole-v1 and MountainCar").is_empty());
}
