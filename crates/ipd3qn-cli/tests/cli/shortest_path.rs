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

/// `--least-time --env usv`: in still water the any-angle length over U (within 1%, never
/// below); in a uniform current across open water, Zermelo's closed form for the straight
/// route; a current the vessel cannot stem has no route (exit 2), nor has --env maze.
#[test]
fn shortest_path_least_time_meets_zermelos_closed_forms() {
    let dir = temp_dir("least-time");
    let rows = vec![".".repeat(30); 30].join("\n") + "\n";
    let open = write_map(&dir, "open.txt", &rows);
    let output = |sets: &[&str]| {
        let mut args = vec![
            "shortest-path",
            "--least-time",
            "--env",
            "usv",
            "--map",
            &open,
            "--start",
            "20,3",
            "--goal",
            "5,25",
        ];
        for s in sets {
            args.extend(["--set", s]);
        }
        ipd3qn(&args)
    };
    let run = |sets: &[&str]| {
        let o = output(sets);
        assert!(o.status.success(), "{}", stderr(&o));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let still = run(&[]);
    let u = still["speed_mps"].as_f64().unwrap();
    let t = still["time_s"].as_f64().unwrap();
    let any = still["any_angle_length_m"].as_f64().unwrap();
    assert!(t * u >= any * (1.0 - 1e-9) && t * u <= any * 1.01, "{still}");
    assert!((still["still_water_time_s"].as_f64().unwrap() - any / u).abs() < 1e-6);
    let w = still["waypoints"].as_array().unwrap();
    assert_eq!(w.first().unwrap(), &serde_json::json!([20.5, 3.5]));
    assert_eq!(w.last().unwrap(), &serde_json::json!([5.5, 25.5]));
    // 3 m/s toward the east-south-east (112 deg); the vessel makes U through the water.
    let drift = run(&["env.current.speed=3.0", "env.current.direction_deg=112"]);
    let (s, g) = (
        drift["start_m"].as_array().unwrap(),
        drift["goal_m"].as_array().unwrap(),
    );
    let (dn, de) = (
        g[0].as_f64().unwrap() - s[0].as_f64().unwrap(),
        g[1].as_f64().unwrap() - s[1].as_f64().unwrap(),
    );
    let l = dn.hypot(de);
    let e = (dn / l, de / l);
    let c = (3.0 * 112f64.to_radians().cos(), 3.0 * 112f64.to_radians().sin());
    let along = c.0 * e.0 + c.1 * e.1;
    let cross = c.0 * e.1 - c.1 * e.0;
    let closed = l / (along + (u * u - cross * cross).sqrt());
    let got = drift["time_s"].as_f64().unwrap();
    assert!((got - closed).abs() <= 0.005 * closed, "{got} against {closed}");
    assert!(got < t, "a following current is faster than still water");
    // Faster than U against the route everywhere: no way.
    let o = output(&["env.current.speed=20.0", "env.current.direction_deg=270"]);
    assert_bad_input(&o, &["no route makes way"]);
    let o = ipd3qn(&["shortest-path", "--least-time", "--env", "maze", "--map", &open]);
    assert_bad_input(&o, &["--env usv"]);
    std::fs::remove_dir_all(&dir).unwrap();
}
