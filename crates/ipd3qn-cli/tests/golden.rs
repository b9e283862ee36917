//! Byte-identical results across refactors (issue #27): a fixed sample of every experiment
//! kind, run with this binary, must write the files the binary before the redesign wrote.
//! `tests/golden/manifest.txt` holds one hash per file, wall times and paths normalised away.
//! `IPD3QN_BLESS=1 cargo test --release --test golden` rewrites it; do that only for a change
//! meant to change results, and say so in the commit.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The sample: the list, with `reproduce` at one seed to keep the test command short.
fn sample() -> Vec<(&'static str, Vec<&'static str>)> {
    let usv_model = "models/usv-general-ipd3qn.safetensors";
    vec![
        (
            "compare",
            vec![
                "compare",
                "--env",
                "maze",
                "--algos",
                "dqn,ipd3qn",
                "--seeds",
                "2",
                "--episodes",
                "100",
            ],
        ),
        (
            "tune",
            vec![
                "tune",
                "--env",
                "maze",
                "--algos",
                "dqn,ipd3qn",
                "--space",
                "configs/space.toml",
                "--trials",
                "2",
                "--seeds",
                "1",
                "--final-seeds",
                "1",
                "--episodes",
                "100",
            ],
        ),
        (
            "usv-bench",
            vec![
                "usv-bench",
                "--model",
                usv_model,
                "--map",
                "maps/coast/stockholm-1000m.txt",
                "--pairs",
                "10",
                // The start rule the manifest was blessed with (the default is now "path").
                "--start-heading",
                "goal",
            ],
        ),
        (
            "generalize",
            vec![
                "generalize",
                "--model",
                "models/maze-patch-8-16-ipd3qn.safetensors",
                "--random-maps",
                "2",
            ],
        ),
        ("plan-maze", vec!["plan", "--env", "maze", "--episodes", "200"]),
        ("plan-usv", vec!["plan", "--env", "usv", "--model", usv_model]),
        ("plan-usv-los", vec!["plan", "--env", "usv", "--planner", "los"]),
        ("reproduce", vec!["reproduce", "--seeds", "1"]),
    ]
}

/// FNV-1a, 64 bits: a regression check between two runs here, not a cryptographic one.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Whether a column holds a wall time (which differs between any two runs).
fn is_timing(header: &str) -> bool {
    let h = header.trim();
    h.contains("wall") || h.ends_with("_us") || h.contains("(us)")
}

/// The file with what differs between two identical runs taken out: wall-time columns and
/// fields, "N minutes of wall time", and the output directory's own path.
fn normalise(path: &Path, bytes: &[u8], out: &Path) -> Vec<u8> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    if !matches!(ext, "csv" | "json" | "md" | "toml") {
        return bytes.to_vec();
    }
    let text = String::from_utf8_lossy(bytes)
        .replace(&out.display().to_string(), "OUT")
        .replace(env!("CARGO_BIN_EXE_ipd3qn"), "BIN");
    let mut lines = Vec::new();
    let mut timing_columns: Vec<bool> = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = match ext {
            "csv" => {
                if i == 0 {
                    timing_columns = line.split(',').map(is_timing).collect();
                }
                // A quoted field may hold commas; these files quote only leading labels, so
                // the columns are counted from the right.
                let fields: Vec<&str> = line.split(',').collect();
                let offset = fields.len().saturating_sub(timing_columns.len());
                fields
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| !(*j >= offset && timing_columns[j - offset]))
                    .map(|(_, f)| *f)
                    .collect::<Vec<_>>()
                    .join(",")
            }
            "json" => match line.split_once(':') {
                Some((key, _)) if is_timing(key.trim().trim_matches('"')) => format!("{key}: 0"),
                _ => line.to_string(),
            },
            "md" if line.starts_with('|') => {
                let cells: Vec<&str> = line.split('|').collect();
                if !line.contains("---") && cells.iter().any(|c| is_timing(c)) {
                    timing_columns = cells.iter().map(|c| is_timing(c)).collect();
                }
                if cells.len() == timing_columns.len() {
                    cells
                        .iter()
                        .zip(&timing_columns)
                        .map(|(c, t)| if *t { "" } else { c })
                        .collect::<Vec<_>>()
                        .join("|")
                } else {
                    line.to_string()
                }
            }
            "md" => {
                timing_columns.clear();
                match line.find(" minutes of wall time") {
                    Some(end) => {
                        let start = line[..end].rfind(' ').map_or(0, |s| s + 1);
                        format!("{}N{}", &line[..start], &line[end..])
                    }
                    None => line.to_string(),
                }
            }
            _ => line.to_string(),
        };
        lines.push(line);
    }
    lines.join("\n").into_bytes()
}

fn files(dir: &Path, base: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            files(&path, base, out);
        } else if path.file_name().is_some_and(|n| n == "report.html") {
            // A view of the other files (their wall times too), tested by tests/report.rs.
            continue;
        } else {
            out.push(path.strip_prefix(base).unwrap().to_path_buf());
        }
    }
}

#[test]
fn the_sample_writes_the_same_files_as_before_the_redesign() {
    let dir = std::env::temp_dir().join(format!("ipd3qn-golden-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut hashes = BTreeMap::new();
    for (name, args) in sample() {
        let out = dir.join(name);
        let o = Command::new(env!("CARGO_BIN_EXE_ipd3qn"))
            .current_dir(root())
            .args(&args)
            .args(["--out", out.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        let mut found = Vec::new();
        files(&out, &dir, &mut found);
        for rel in found {
            let bytes = std::fs::read(dir.join(&rel)).unwrap();
            let key = rel.display().to_string();
            hashes.insert(key, fnv1a(&normalise(&rel, &bytes, &out)));
        }
    }
    // User text, not Rust's debug text (issue #30): config names, plurals, no `Some(..)`.
    let text = |rel: &str| std::fs::read_to_string(dir.join(rel)).unwrap();
    let generalize = text("generalize/GENERALIZE.md");
    assert!(
        generalize.contains("encoding patch,") && generalize.contains("guidance geodesic,"),
        "{generalize}"
    );
    let report = text("reproduce/REPORT.md");
    assert!(report.contains(": 1 seed per algorithm"), "{report}");
    let end = report
        .split("; end: ")
        .nth(1)
        .expect("the maze path's end")
        .split('.')
        .next()
        .unwrap();
    assert!(
        !end.is_empty() && end.chars().all(|c| c.is_ascii_lowercase() || c == '_'),
        "end: {end}"
    );
    for md in [&generalize, &report] {
        assert!(!md.contains("Some(") && !md.contains("Config {"), "debug text in {md}");
    }
    let manifest: String = hashes.iter().map(|(k, h)| format!("{h:016x}  {k}\n")).collect();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/manifest.txt");
    if std::env::var("IPD3QN_BLESS").is_ok_and(|v| v == "1") {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, &manifest).unwrap();
    }
    let expected = std::fs::read_to_string(&path).unwrap();
    let want: BTreeMap<&str, &str> = expected
        .lines()
        .filter_map(|l| l.split_once("  ").map(|(h, k)| (k, h)))
        .collect();
    let got: BTreeMap<String, String> = hashes.iter().map(|(k, h)| (k.clone(), format!("{h:016x}"))).collect();
    let mut differ = Vec::new();
    for (k, h) in &want {
        match got.get(*k) {
            None => differ.push(format!("missing: {k}")),
            Some(g) if g != h => differ.push(format!("differs: {k}")),
            _ => {}
        }
    }
    for k in got.keys().filter(|k| !want.contains_key(k.as_str())) {
        differ.push(format!("new: {k}"));
    }
    assert!(
        differ.is_empty(),
        "{} of {} files are not as before (outputs kept in {}):\n{}",
        differ.len(),
        want.len(),
        dir.display(),
        differ.join("\n")
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn normalise_blanks_wall_times_only() {
    let out = Path::new("/x/out");
    let csv = b"env,seed,score,wall_seconds\nmaze,0,-10,0.0001\n";
    assert_eq!(normalise(Path::new("a.csv"), csv, out), b"env,seed,score\nmaze,0,-10");
    let json = b"{\n  \"score\": 3,\n  \"wall_seconds\": 0.05,\n  \"out\": \"/x/out/a\"\n}";
    assert_eq!(
        String::from_utf8(normalise(Path::new("a.json"), json, out)).unwrap(),
        "{\n  \"score\": 3,\n  \"wall_seconds\": 0\n  \"out\": \"OUT/a\"\n}"
    );
    let md = b"| a | policy time (us) |\n|---|---|\n| 1 | 113 |\n\nMade in 3.3 minutes of wall time.";
    assert_eq!(
        String::from_utf8(normalise(Path::new("a.md"), md, out)).unwrap(),
        "| a ||\n|---||\n| 1 ||\n\nMade in N minutes of wall time."
    );
}
