//! What the command tests share: running the binary, temporary directories, and the
//! comparisons of result files.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn ipd3qn(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ipd3qn"))
        .args(args)
        .current_dir(root())
        .output()
        .unwrap()
}

pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

pub fn fixture(name: &str) -> String {
    root()
        .join("crates/ipd3qn/tests/fixtures")
        .join(name)
        .display()
        .to_string()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Exit code 2, no panic, and a message that contains each of `needles`.
pub fn assert_bad_input(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert!(!err.contains("panicked") && !err.contains("RUST_BACKTRACE"), "{err}");
    for n in needles {
        assert!(err.contains(n), "expected {n:?} in: {err}");
    }
}

pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ipd3qn-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

pub fn write_map(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

pub fn strip_wall_time(csv: &str) -> String {
    csv.lines()
        .map(|l| l.rsplit_once(',').map_or(l, |(head, _)| head))
        .collect::<Vec<_>>()
        .join("\n")
}

pub fn tiny_compare(out: &Path, jobs: &str) -> Output {
    tiny_compare_with(out, jobs, &[])
}

/// The tiny comparison with `extra` flags.
pub fn tiny_compare_with(out: &Path, jobs: &str, extra: &[&str]) -> Output {
    let out = out.display().to_string();
    let mut args = vec![
        "compare",
        "--env",
        "maze",
        "--algos",
        "dqn,ipd3qn",
        "--seeds",
        "2",
        "--episodes",
        "60",
        "--set",
        "convergence.window=10",
        "--set",
        "convergence.threshold=-5",
        "--jobs",
        jobs,
        "--out",
        &out,
    ];
    args.extend(extra);
    ipd3qn(&args)
}

pub fn is_png(path: &Path) -> bool {
    std::fs::read(path)
        .map(|b| b.len() > 1000 && b.starts_with(b"\x89PNG\r\n\x1a\n"))
        .unwrap_or(false)
}

pub fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert!(
        b.starts_with(b"\x89PNG\r\n\x1a\n") && &b[12..16] == b"IHDR",
        "not a PNG"
    );
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20))
}

pub fn interrupt_when(mut child: std::process::Child, ready: impl Fn() -> bool) -> Output {
    let started = std::time::Instant::now();
    while !ready() {
        assert!(started.elapsed().as_secs() < 120, "never became ready");
        if child.try_wait().unwrap().is_some() {
            panic!("finished before it could be interrupted");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    child.wait_with_output().unwrap()
}

/// Starts the CLI with SIGINT ignored, as a background job of a non-interactive shell starts
/// its children (POSIX: an asynchronous list without job control), so that the interrupt
/// tests show the CLI's handler takes SIGINT whatever disposition it inherits.
pub fn spawn(args: &[&str]) -> std::process::Child {
    Command::new("sh")
        .args(["-c", "trap '' INT; exec \"$0\" \"$@\"", env!("CARGO_BIN_EXE_ipd3qn")])
        .args(args)
        .current_dir(root())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

/// `compare --env ENV --algos dqn,ipd3qn --seeds 3 --episodes 60 --jobs JOBS`, then `extra`
/// and `--out OUT`: the small experiment the interrupt and fault tests share.
pub fn compare_args(env: &str, jobs: &str, extra: &[&str], out: &Path) -> Vec<String> {
    let head = [
        "compare",
        "--env",
        env,
        "--algos",
        "dqn,ipd3qn",
        "--seeds",
        "3",
        "--episodes",
        "60",
        "--jobs",
        jobs,
    ];
    head.iter()
        .chain(extra)
        .map(|s| s.to_string())
        .chain(["--out".to_string(), out.display().to_string()])
        .collect()
}

/// A LineString's positions (lon, lat) and its properties.
pub type GeoLine = (Vec<[f64; 2]>, serde_json::Map<String, serde_json::Value>);

/// The LineStrings of a `path.geojson`, parsed back with the `geojson` crate.
pub fn geojson_lines(path: &Path) -> Vec<GeoLine> {
    let text = std::fs::read_to_string(path).unwrap();
    let geojson::GeoJson::FeatureCollection(fc) = text.parse::<geojson::GeoJson>().unwrap() else {
        panic!("not a FeatureCollection: {text}")
    };
    fc.features
        .into_iter()
        .map(|f| {
            let geojson::GeometryValue::LineString { coordinates } = f.geometry.unwrap().value else {
                panic!("not a LineString")
            };
            let points = coordinates.iter().map(|p| [p.as_slice()[0], p.as_slice()[1]]).collect();
            (points, f.properties.unwrap())
        })
        .collect()
}

/// A JSON value without its `wall_seconds` keys, the one quantity that differs between runs.
pub fn without_wall_time(v: serde_json::Value) -> serde_json::Value {
    use serde_json::Value;
    match v {
        Value::Object(m) => Value::Object(
            m.into_iter()
                .filter(|(k, _)| k != "wall_seconds")
                .map(|(k, v)| (k, without_wall_time(v)))
                .collect(),
        ),
        Value::Array(a) => Value::Array(a.into_iter().map(without_wall_time).collect()),
        other => other,
    }
}

/// An episodes.csv without its last column, `wall_seconds`.
pub fn episodes_without_wall_time(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| l.rsplit_once(',').unwrap().0.to_string())
        .collect()
}

pub const SHARDED: [&str; 9] = [
    "compare",
    "--env",
    "maze",
    "--algos",
    "dqn,ipd3qn",
    "--seeds",
    "3",
    "--episodes",
    "60",
];

pub fn sharded(out: &Path, extra: &[&str]) -> Output {
    let mut args = SHARDED.to_vec();
    let out = out.display().to_string();
    args.extend(["--out", &out, "--jobs", "1"]);
    args.extend_from_slice(extra);
    ipd3qn(&args)
}

/// A CSV's rows without the columns named in `drop` (wall-clock timings).
pub fn csv_without(path: &Path, drop: &[&str]) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let keep: Vec<usize> = (0..header.len()).filter(|&i| !drop.contains(&header[i])).collect();
    std::iter::once(text.lines().next().unwrap())
        .chain(lines)
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            keep.iter().map(|&i| cells[i].to_string()).collect()
        })
        .collect()
}

/// A small maze study of DQN and IPD3QN: `trials` points, 2 search seeds, 5 final seeds,
/// 60 episodes a run; `extra` flags after the rest.
pub fn tune(out: &Path, trials: &str, extra: &[&str]) -> Output {
    let out = out.display().to_string();
    let mut args = vec![
        "tune",
        "--env",
        "maze",
        "--algos",
        "dqn,ipd3qn",
        "--trials",
        trials,
        "--seeds",
        "2",
        "--final-seeds",
        "5",
        "--space",
        "configs/space.toml",
        "--jobs",
        "1",
        "--out",
        &out,
    ];
    if !extra.contains(&"--episodes") {
        args.extend_from_slice(&["--episodes", "60"]);
    }
    args.extend_from_slice(extra);
    ipd3qn(&args)
}

/// The modification times of every file called `name` under `dir`: a run retrained (its
/// files written again, even with the same bytes) changes them.
pub fn mtimes(dir: &Path, name: &str) -> std::collections::BTreeMap<PathBuf, std::time::SystemTime> {
    files_under(dir)
        .into_iter()
        .filter(|p| p.file_name().is_some_and(|n| n == name))
        .map(|p| {
            let t = std::fs::metadata(&p).unwrap().modified().unwrap();
            (p, t)
        })
        .collect()
}

/// Every file under `dir`, recursively.
pub fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else { continue };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p);
            }
        }
    }
    out
}

/// A small tmpfs mounted for one test (as root, as CI runs), unmounted when dropped.
pub struct Tmpfs(pub PathBuf);

impl Tmpfs {
    pub fn mount(dir: &Path, size: &str) -> Tmpfs {
        std::fs::create_dir_all(dir).unwrap();
        let o = Command::new("mount")
            .args([
                "-t",
                "tmpfs",
                "-o",
                &format!("size={size}"),
                "tmpfs",
                dir.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "the disk-full test mounts a tmpfs and needs root: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        Tmpfs(dir.to_path_buf())
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

/// Every final file under `dir` is whole: its JSON, TOML, CSV or safetensors reads.
pub fn assert_every_file_whole(dir: &Path) {
    for p in files_under(dir) {
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if name.starts_with('.') || name == "lock" || name == "filler" {
            continue;
        }
        let bytes = std::fs::read(&p).unwrap();
        let text = || String::from_utf8(bytes.clone()).unwrap();
        if name.ends_with(".json") {
            assert!(
                serde_json::from_slice::<serde_json::Value>(&bytes).is_ok(),
                "{}",
                p.display()
            );
        } else if name.ends_with(".toml") {
            assert!(text().parse::<toml::Table>().is_ok(), "{}", p.display());
        } else if name.ends_with(".csv") {
            let t = text();
            assert!(t.ends_with('\n'), "{} ends mid-line", p.display());
            let widths: Vec<usize> = t.lines().map(|l| l.split(',').count()).collect();
            assert!(widths.windows(2).all(|w| w[0] == w[1]), "{}", p.display());
        } else if name.ends_with(".safetensors") {
            assert!(bytes.len() > 8, "{}", p.display());
            let header = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
            assert!(8 + header <= bytes.len(), "{} is cut", p.display());
        }
    }
}
