//! `report.html` in a real browser (issue #30): headless Chromium (Debian's `chromium`,
//! which scripts/test-setup installs as root) opens a report of two planners' routes on a
//! coast chart and a maze path, and the test checks that
//! - the page loads with no console message, no script error and no network request;
//! - the map holds one vector layer per feature of the route files, the chart layers and the
//!   start and goal markers;
//! - a screenshot is not blank: its map area varies, and the coastline's colour is drawn.

use std::path::{Path, PathBuf};
use std::process::Command;

mod setup;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn ipd3qn(args: &[&str]) {
    let o = Command::new(env!("CARGO_BIN_EXE_ipd3qn"))
        .current_dir(root())
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
}

fn chromium(args: &[&str], page: &Path) -> (String, String) {
    setup::ensure();
    let url = format!("file://{}", page.display());
    let o = Command::new("chromium")
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--enable-logging=stderr",
            "--v=0",
        ])
        .args(["--virtual-time-budget=5000", "--host-resolver-rules=MAP * ~NOTFOUND"])
        .args(args)
        .arg(&url)
        .output()
        .unwrap_or_else(|e| panic!("cannot run chromium (scripts/test-setup installs it as root): {e}"));
    assert!(o.status.success(), "chromium: {}", String::from_utf8_lossy(&o.stderr));
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn features(path: &Path) -> Vec<serde_json::Value> {
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    v["features"].as_array().unwrap().clone()
}

/// An attribute of the first element that has it, from the DOM chromium dumps.
fn attribute<'a>(dom: &'a str, name: &str) -> Option<&'a str> {
    let start = dom.find(&format!("{name}=\""))? + name.len() + 2;
    Some(&dom[start..start + dom[start..].find('"')?])
}

#[test]
fn the_report_opens_offline_in_chromium_with_every_layer_on_its_map() {
    let dir = std::env::temp_dir().join(format!("ipd3qn-report-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = |name: &str| dir.join(name).display().to_string();
    let (learned, los, maze) = (out("learned"), out("los"), out("maze"));
    let pair = [
        "--map",
        "maps/coast/zhoushan-1000m.txt",
        "--start-lonlat",
        "121.87,30.22",
        "--goal-lonlat",
        "122.40,29.80",
    ];
    let model = "models/usv-general-ipd3qn-n3-qr-drift.safetensors";
    ipd3qn(
        &[
            &["plan", "--env", "usv", "--model", model][..],
            &pair,
            &["--out", &learned],
        ]
        .concat(),
    );
    // LOS in the model's env (the same random current), so both share one map.
    let env = [
        "--set",
        "env.decision_s=16",
        "--set",
        "env.goal_radius_m=500",
        "--set",
        "env.max_steps=1000",
        "--set",
        "env.current.random={max_speed = 0.5, vortices = 2, core_m = [1000.0, 3000.0], max_circulation = 20000.0}",
    ];
    ipd3qn(
        &[
            &["plan", "--env", "usv", "--planner", "los"][..],
            &pair,
            &env,
            &["--out", &los],
        ]
        .concat(),
    );
    ipd3qn(&[
        "plan",
        "--map",
        "maps/default-8x8.txt",
        "--episodes",
        "100",
        "--out",
        &maze,
    ]);
    ipd3qn(&["report", dir.to_str().unwrap()]);
    let page = dir.join("report.html");
    let html = std::fs::read_to_string(&page).unwrap();
    // Leaflet's own source names its site (the attribution control's link, off here).
    let leaflet = include_str!("../../ipd3qn/assets/leaflet/leaflet.js");
    assert!(html.contains(leaflet), "Leaflet is inlined");
    let html = html.replace(leaflet, "");
    for external in [
        "<script src",
        "<link ",
        "src=\"http",
        "href=\"http",
        "url(http",
        "@import",
    ] {
        assert!(
            !html.contains(external),
            "report.html refers outside itself: {external}"
        );
    }

    let (dom, log) = chromium(&["--dump-dom"], &page);
    let console: Vec<&str> = log.lines().filter(|l| l.contains(":CONSOLE")).collect();
    assert!(console.is_empty(), "console messages:\n{}", console.join("\n"));
    assert_eq!(
        attribute(&dom, "data-ready"),
        Some("yes"),
        "the page's script did not finish"
    );
    assert_eq!(attribute(&dom, "data-errors"), None, "script errors");
    assert_eq!(attribute(&dom, "data-resources"), Some("0"), "network requests");
    // One map (both routes share the chart, pair and current): the chart layers, each
    // route file's features (the references once), and the start and goal markers.
    assert_eq!(dom.matches("class=\"map").count(), 1, "maps");
    let chart = features(&dir.join("learned/chart.geojson"));
    assert!(chart.iter().filter(|f| f["properties"]["role"] == "current").count() > 50);
    let routes = features(&dir.join("learned/path.geojson")).len() + 1;
    let expected = chart.len() + routes + 2;
    assert_eq!(
        attribute(&dom, "data-vector-layers"),
        Some(expected.to_string().as_str())
    );
    // The maze path (no georeference) is an SVG figure.
    assert!(dom.contains("maze/path.svg"), "the maze's figure");

    let shot = dir.join("shot.png");
    let arg = format!("--screenshot={}", shot.display());
    chromium(&[&arg, "--window-size=1200,900", "--hide-scrollbars"], &page);
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&shot).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = info.line_size / info.width as usize;
    // The map's part of the page: below the headings.
    let (w, h) = (info.width as usize, info.height as usize);
    let (mut n, mut sum, mut sum2, mut land) = (0.0, 0.0, 0.0, 0usize);
    for y in h / 3..h {
        for x in 0..w {
            let p = &buf[y * info.line_size + x * channels..][..3];
            let lum = 0.299 * p[0] as f64 + 0.587 * p[1] as f64 + 0.114 * p[2] as f64;
            n += 1.0;
            sum += lum;
            sum2 += lum * lum;
            // The coastline's fill, #cdbe96.
            if (p[0] as i32 - 205).abs() < 8 && (p[1] as i32 - 190).abs() < 8 && (p[2] as i32 - 150).abs() < 8 {
                land += 1;
            }
        }
    }
    let variance = sum2 / n - (sum / n).powi(2);
    assert!(variance > 200.0, "a blank screenshot: luminance variance {variance:.1}");
    assert!(
        land as f64 > 0.02 * n,
        "the coastline is not drawn: {land} land pixels of {n}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
