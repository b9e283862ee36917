//! `ipd3qn shortest-path`: exact paths, Moving AI scenarios, bad charts.

use crate::common::*;

#[test]
fn shortest_path_prints_json() {
    let out = ipd3qn(&["shortest-path", "--map", "maps/default-8x8.txt"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["length"], 14.0);
    assert_eq!(v["path"].as_array().unwrap().len(), 15);
}

#[test]
fn shortest_path_checks_a_moving_ai_scenario_file() {
    let out = ipd3qn(&[
        "shortest-path",
        "--map",
        &fixture("random-32-32-20.map"),
        "--scen",
        &fixture("random-32-32-20-random-1.scen"),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(String::from_utf8(out.stdout).unwrap().trim(), "409 passed, 0 failed");
    // 4-way moves cannot match the 8-way optimal lengths: failures, exit code 1.
    let four = ipd3qn(&[
        "shortest-path",
        "--map",
        &fixture("random-32-32-20.map"),
        "--scen",
        &fixture("random-32-32-20-random-1.scen"),
        "--connectivity",
        "4",
    ]);
    assert_eq!(four.status.code(), Some(1));
    assert!(String::from_utf8(four.stdout).unwrap().trim().ends_with(" failed"));
}

#[test]
fn moving_ai_files_with_text_appended_are_read_as_the_reference_loaders_do() {
    let dir = temp_dir("movingai-tail");
    let citation = "\n@inproceedings{sturtevant2012benchmarks,\n  title={Benchmarks for Grid-Based Pathfinding},\n  year={2012}\n}\n";
    let map_text = std::fs::read_to_string(fixture("random-32-32-20.map")).unwrap();
    let scen_text = std::fs::read_to_string(fixture("random-32-32-20-random-1.scen")).unwrap();
    let map = write_map(&dir, "cited.map", &format!("{}{citation}", map_text.trim_end()));
    let scen = write_map(&dir, "cited.scen", &format!("{}{citation}", scen_text.trim_end()));
    let map_lines = map_text.trim_end().lines().count();
    let scen_lines = scen_text.trim_end().lines().count();
    let o = ipd3qn(&["shortest-path", "--map", &map, "--scen", &scen]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(String::from_utf8_lossy(&o.stdout).trim(), "409 passed, 0 failed");
    let err = stderr(&o);
    // One warning each, naming the file and the line where the ignored text starts.
    assert_eq!(err.matches("warning:").count(), 2, "{err}");
    assert!(err.contains(&format!("{map}:{}: ignored", map_lines + 1)), "{err}");
    assert!(err.contains(&format!("{scen}:{}: ignored", scen_lines + 1)), "{err}");
    // A malformed line followed by more problems stays an error.
    let mut lines: Vec<&str> = scen_text.lines().collect();
    lines.insert(5, "not a problem");
    let broken = write_map(&dir, "broken.scen", &lines.join("\n"));
    let o = ipd3qn(&["shortest-path", "--map", &map, "--scen", &broken]);
    assert_bad_input(&o, &[&format!("{broken}:6:1"), "expected 9"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn shortest_path_any_angle_is_between_the_line_and_the_grid_path() {
    let out = ipd3qn(&[
        "shortest-path",
        "--map",
        "maps/default-8x8.txt",
        "--any-angle",
        "--cell-m",
        "250",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["unit"], "m");
    assert!((v["length"].as_f64().unwrap() - v["length_m"].as_f64().unwrap()).abs() < 1e-9);
    let any = v["length_cells"].as_f64().unwrap();
    let grid = v["length_8way_cells"].as_f64().unwrap();
    // S (0, 0) to G (7, 7): the straight line is 7 sqrt 2.
    assert!(any >= 7.0 * 2f64.sqrt() - 1e-9 && any <= grid + 1e-9, "{v}");
    assert!((v["length_m"].as_f64().unwrap() - 250.0 * any).abs() < 1e-6);
    let w = v["waypoints"].as_array().unwrap();
    assert_eq!(w.first().unwrap(), &serde_json::json!([0.5, 0.5]));
    assert_eq!(w.last().unwrap(), &serde_json::json!([7.5, 7.5]));
    // In metres from the south-west corner: the start's centre is 7.5 cells north.
    assert_eq!(v["waypoints_m"][0], serde_json::json!([1875.0, 125.0]));
    let bad = ipd3qn(&[
        "shortest-path",
        "--map",
        "maps/default-8x8.txt",
        "--any-angle",
        "--cell-m",
        "-1",
    ]);
    assert_bad_input(&bad, &["--cell-m"]);
}
