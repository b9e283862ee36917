//! `ipd3qn chart`: the shipped coast charts, bad input.

use std::path::Path;

use crate::common::*;

#[test]
fn chart_reproduces_a_shipped_coast_chart_and_its_routes_are_in_lonlat() {
    let dir = temp_dir("chart");
    let out = dir.join("z.txt").display().to_string();
    let o = ipd3qn(&[
        "chart",
        "--land",
        "maps/coast/zhoushan.geojson",
        "--bbox",
        "121.85,29.75,122.45,30.25",
        "--cell-m",
        "1000",
        "--out",
        &out,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("57x55 cells") && stdout.contains("land fraction 0.3486"),
        "{stdout}"
    );
    let rows = |p: &str| -> Vec<String> {
        std::fs::read_to_string(p)
            .unwrap()
            .lines()
            .filter(|l| !l.starts_with(';'))
            .map(String::from)
            .collect()
    };
    assert_eq!(
        rows(&out),
        rows(&root().join("maps/coast/zhoushan-1000m.txt").display().to_string())
    );
    // The chart it wrote is georeferenced: a lon/lat start works on it.
    let o = ipd3qn(&[
        "shortest-path",
        "--map",
        &out,
        "--start-lonlat",
        "121.86,30.24",
        "--goal-lonlat",
        "121.90,30.15",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let grid: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        grid["length_m"].as_f64().unwrap(),
        1000.0 * grid["length"].as_f64().unwrap()
    );
    assert_eq!(
        grid["path_lonlat"].as_array().unwrap().len(),
        grid["path"].as_array().unwrap().len()
    );
    // Any angle on a georeferenced chart: `length` stays in cells, the metres come beside it.
    let o = ipd3qn(&[
        "shortest-path",
        "--any-angle",
        "--map",
        &out,
        "--start-lonlat",
        "121.86,30.24",
        "--goal-lonlat",
        "121.90,30.15",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let any: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(any["unit"], "cells");
    assert_eq!(
        any["length_m"].as_f64().unwrap(),
        1000.0 * any["length"].as_f64().unwrap()
    );
    let ends = any["waypoints_lonlat"].as_array().unwrap();
    let first = [ends[0][0].as_f64().unwrap(), ends[0][1].as_f64().unwrap()];
    let georef = ipd3qn::env::GridMap::load(Path::new(&out)).unwrap().georef.unwrap();
    assert_eq!(georef.cell_of(first[0], first[1]), georef.cell_of(121.86, 30.24));
    assert!(any["length"].as_f64().unwrap() <= grid["length"].as_f64().unwrap());
}

#[test]
fn chart_refuses_bad_input_writing_nothing_and_warns_of_open_water() {
    let dir = temp_dir("chart-bad");
    let out = dir.join("z.txt").display().to_string();
    let bad = dir.join("bad.txt");
    let bad_s = bad.display().to_string();
    let not_json = write_map(&dir, "not.geojson", "{\"type\": \"FeatureCollection\",\n  oops}");
    let points = write_map(&dir, "points.geojson", r#"{"type":"Point","coordinates":[122.0,30.0]}"#);
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            vec!["--land", &not_json, "--bbox", "121.85,29.75,122.45,30.25"],
            vec!["not.geojson:2:", "not JSON"],
        ),
        (
            vec!["--land", &points, "--bbox", "121.85,29.75,122.45,30.25"],
            vec!["no Polygon or MultiPolygon"],
        ),
        (
            vec![
                "--land",
                "maps/coast/zhoushan.geojson",
                "--bbox",
                "29.75,121.85,30.25,122.45",
            ],
            vec!["look swapped", "LON0,LAT0,LON1,LAT1"],
        ),
        (
            vec!["--land", "maps/coast/zhoushan.geojson", "--bbox", "121.85,29.75,122.45"],
            vec!["four numbers"],
        ),
        (
            vec![
                "--land",
                "maps/coast/zhoushan.geojson",
                "--bbox",
                "122.45,29.75,121.85,30.25",
            ],
            vec!["west edge"],
        ),
        (
            vec!["--land", "missing.geojson", "--bbox", "121.85,29.75,122.45,30.25"],
            vec!["missing.geojson: cannot read"],
        ),
    ];
    for (args, needles) in &cases {
        let mut all = vec!["chart"];
        all.extend(args);
        all.extend(["--cell-m", "1000", "--out", &bad_s]);
        assert_bad_input(&ipd3qn(&all), needles);
        assert!(!bad.exists(), "{args:?} wrote {bad_s}");
    }
    // Too many cells a side: the message says which cell size would fit.
    let o = ipd3qn(&[
        "chart",
        "--land",
        "maps/coast/zhoushan.geojson",
        "--bbox",
        "121.85,29.75,122.45,30.25",
        "--cell-m",
        "10",
        "--out",
        &bad_s,
    ]);
    assert_bad_input(&o, &["more than 4096", "--cell-m 15"]);
    assert!(!bad.exists());
    // A bbox over open water: a warning, and the chart.
    let o = ipd3qn(&[
        "chart",
        "--land",
        "maps/coast/zhoushan.geojson",
        "--bbox",
        "123.0,29.0,123.2,29.2",
        "--cell-m",
        "1000",
        "--out",
        &out,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("has no land in it"), "{}", stderr(&o));
}
