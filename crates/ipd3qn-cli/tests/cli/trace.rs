//! `ipd3qn trace`: replays against Gymnasium references, initial states, bad input.

use std::path::Path;

use crate::common::*;

#[test]
fn trace_reproduces_a_reference_trajectory_exactly() {
    let data: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(fixture("cartpole_public.json")).unwrap()).unwrap();
    for traj in data["trajectories"].as_array().unwrap() {
        let env = match traj["env_id"].as_str().unwrap() {
            "CartPole-v1" => "cartpole-v1",
            _ => "cartpole-v0",
        };
        let init: Vec<String> = traj["states"][0]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.to_string())
            .collect();
        let actions: Vec<String> = traj["actions"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.to_string())
            .collect();
        let out = ipd3qn(&[
            "trace",
            "--env",
            env,
            "--init",
            &init.join(","),
            "--actions",
            &actions.join(","),
        ]);
        assert!(out.status.success(), "{}", stderr(&out));
        let lines: Vec<serde_json::Value> = String::from_utf8(out.stdout)
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(lines.len(), traj["length"].as_u64().unwrap() as usize);
        for (t, line) in lines.iter().enumerate() {
            assert_eq!(line["step"], t + 1);
            assert_eq!(line["state"], traj["states"][t + 1], "step {}", t + 1);
            assert_eq!(line["observation"], traj["obs"][t + 1], "step {}", t + 1);
            assert_eq!(line["terminated"], traj["terminated"][t]);
            assert_eq!(line["truncated"], traj["truncated"][t]);
        }
    }
}

#[test]
fn trace_with_a_gymnasium_seed_reproduces_the_reset() {
    let data: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(fixture("mountaincar_public.json")).unwrap()).unwrap();
    let traj = &data["trajectories"][0];
    assert!(traj["set_state"].is_null() && traj["reset_options"].is_null());
    let seed = traj["seed_str"].as_str().unwrap();
    let out = ipd3qn(&[
        "trace",
        "--env",
        "mountaincar-v0",
        "--seed",
        seed,
        "--actions",
        &traj["actions"][0].to_string(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let line: serde_json::Value =
        serde_json::from_str(String::from_utf8(out.stdout).unwrap().lines().next().unwrap()).unwrap();
    assert_eq!(line["state"], traj["states"][1]);
}

#[test]
fn trace_accepts_negative_initial_values_both_ways() {
    let a = ipd3qn(&[
        "trace",
        "--env",
        "mountaincar-v0",
        "--init=-0.5,-0.01",
        "--actions",
        "0",
    ]);
    let b = ipd3qn(&[
        "trace",
        "--env",
        "mountaincar-v0",
        "--init",
        "-0.5,-0.01",
        "--actions",
        "0",
    ]);
    assert!(a.status.success(), "{}", stderr(&a));
    assert_eq!(a.stdout, b.stdout);
}

#[test]
fn trace_stops_after_the_terminating_step() {
    let out = ipd3qn(&[
        "trace",
        "--env",
        "cartpole-v1",
        "--init",
        "0,0,0.2094,1",
        "--actions",
        "0,0,0,0",
    ]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(text.lines().count(), 1);
    assert!(text.contains("\"terminated\":true"));
}

#[test]
fn trace_bad_input() {
    assert_bad_input(
        &ipd3qn(&["trace", "--env", "cartpole-v1", "--init", "0,0,0", "--actions", "0"]),
        &["4 values", "3 were given"],
    );
    assert_bad_input(
        &ipd3qn(&["trace", "--env", "cartpole-v1", "--init", "0,0,0,0", "--actions", "0,2"]),
        &["action 2 (item 2) is out of range", "0 to 1"],
    );
    assert_bad_input(
        &ipd3qn(&["trace", "--env", "cartpole-v1", "--init", "0,0,0,0", "--actions", "0,x"]),
        &["item 2 (\"x\")"],
    );
    assert_bad_input(
        &ipd3qn(&["trace", "--env", "cartpole-v1", "--init", "0,a,0,0", "--actions", "0"]),
        &["--init", "item 2"],
    );
    assert_bad_input(
        &ipd3qn(&["trace", "--env", "pendulum", "--actions", "0"]),
        &["unknown environment \"pendulum\"", "cartpole-v1"],
    );
    assert_bad_input(
        &ipd3qn(&["trace", "--env", "cartpole-v1", "--actions", "0"]),
        &["--init", "--seed"],
    );
    assert_bad_input(
        &ipd3qn(&[
            "trace",
            "--env",
            "cartpole",
            "--init",
            "0,0,0,0",
            "--actions",
            "0",
            "--frobnicate",
        ]),
        &["--frobnicate"],
    );
}

#[test]
fn bad_maps_are_clear_errors() {
    let dir = temp_dir("maps");
    let cases: Vec<(String, Vec<&str>)> = vec![
        (
            write_map(&dir, "nostart.txt", "...\n..G\n"),
            vec!["nostart.txt: no start is given", "--start ROW,COL", "--start-lonlat"],
        ),
        (
            write_map(&dir, "twogoals.txt", "S.G\n..G\n"),
            vec!["twogoals.txt:2:3: a second goal", "exactly one goal"],
        ),
        (
            write_map(&dir, "ragged.txt", "S..\n.\n..G\n"),
            vec!["ragged.txt:2:2: this row has 1 cells", "same length"],
        ),
        (
            write_map(&dir, "unknown.txt", "S..\n.*.\n..G\n"),
            vec!["unknown.txt:2:2: unknown character '*'"],
        ),
        (
            write_map(&dir, "walled.txt", "S#.\n##.\n..G\n"),
            vec!["walled.txt:3:3: the goal", "cannot be reached"],
        ),
        (
            write_map(&dir, "empty.txt", ""),
            vec!["empty.txt: the chart has no rows"],
        ),
        (
            dir.join("missing.txt").display().to_string(),
            vec!["missing.txt: cannot read the map"],
        ),
    ];
    for (map, needles) in &cases {
        assert_bad_input(
            &ipd3qn(&["trace", "--env", "maze", "--map", map, "--actions", "0"]),
            needles,
        );
    }
    for (map, needles) in &cases[..4] {
        assert_bad_input(&ipd3qn(&["shortest-path", "--map", map]), needles);
    }
}

#[test]
fn a_100_mb_line_is_refused_quickly_and_clearly() {
    let dir = temp_dir("huge");
    let path = dir.join("huge.txt");
    let mut text = String::from("S");
    text.push_str(&".".repeat(100 * 1024 * 1024));
    text.push_str("G\n");
    std::fs::write(&path, text).unwrap();
    let out = ipd3qn(&[
        "trace",
        "--env",
        "maze",
        "--map",
        &path.display().to_string(),
        "--actions",
        "0",
    ]);
    assert_bad_input(&out, &["huge.txt", "too large"]);
    assert!(stderr(&out).len() < 1000, "the message must not echo the line");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn trace_reset_bounds_are_gymnasiums_reset_options() {
    // A zero-width interval pins the reset: the same as setting that state by hand.
    let pinned = ipd3qn(&[
        "trace",
        "--env",
        "mountaincar-v0",
        "--seed",
        "1",
        "--reset-low=-0.5",
        "--reset-high=-0.5",
        "--actions",
        "2,2",
    ]);
    let by_hand = ipd3qn(&["trace", "--env", "mountaincar-v0", "--init=-0.5,0", "--actions", "2,2"]);
    assert!(pinned.status.success(), "{}", stderr(&pinned));
    assert_eq!(pinned.stdout, by_hand.stdout);
    // Gymnasium's own bounds given explicitly change nothing.
    let explicit = ipd3qn(&[
        "trace",
        "--env",
        "cartpole-v1",
        "--seed",
        "7",
        "--reset-low=-0.05",
        "--reset-high",
        "0.05",
        "--actions",
        "0,1",
    ]);
    let default = ipd3qn(&["trace", "--env", "cartpole-v1", "--seed", "7", "--actions", "0,1"]);
    assert_eq!(explicit.stdout, default.stdout);
    // Other bounds give another start.
    let wide = ipd3qn(&[
        "trace",
        "--env",
        "cartpole-v1",
        "--seed",
        "7",
        "--reset-low=-0.2",
        "--reset-high",
        "0.2",
        "--actions",
        "0,1",
    ]);
    assert_ne!(wide.stdout, default.stdout);
    assert_bad_input(
        &ipd3qn(&["trace", "--env", "maze", "--reset-low", "0", "--actions", "0"]),
        &["reset_bounds is for CartPole and MountainCar"],
    );
    assert_bad_input(
        &ipd3qn(&[
            "trace",
            "--env",
            "cartpole-v1",
            "--seed",
            "1",
            "--reset-low",
            "1",
            "--reset-high",
            "0",
            "--actions",
            "0",
        ]),
        &["not an interval"],
    );
}

#[test]
fn trace_of_the_vessel_follows_nomoto_and_the_current() {
    // An open 40x40 chart; heading north at 10,000 m north and east with a 0.5 m/s current
    // toward east and the rudder amidships: after k decisions of decision_s seconds the
    // vessel is 7.7175 t north and 0.5 t east of its start.
    let dir = temp_dir("usv-trace");
    let map = open_chart(&dir);
    let out = ipd3qn(&[
        "trace",
        "--env",
        "usv",
        "--map",
        &map,
        "--set",
        "env.current.speed=0.5",
        "--set",
        "env.current.direction_deg=90",
        "--set",
        "env.decision_s=10",
        "--init",
        "1000,1000,0,0,0",
        "--actions",
        "2,2,2",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let lines: Vec<serde_json::Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 3);
    for (k, line) in lines.iter().enumerate() {
        let t = 10.0 * (k + 1) as f64;
        let s: Vec<f64> = line["state"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert_eq!(s.len(), 5);
        assert!((s[0] - (1000.0 + 7.7175 * t)).abs() < 1e-6, "{s:?}");
        assert!((s[1] - (1000.0 + 0.5 * t)).abs() < 1e-6, "{s:?}");
        assert_eq!(line["terminated"], false);
    }
    // psi(T) from rest with 10 deg held: 73.03 deg (the state is in radians).
    let out = ipd3qn(&[
        "trace",
        "--env",
        "usv",
        "--map",
        &map,
        "--set",
        "env.decision_s=107.3",
        "--init-deg",
        "5000,5000,0,0,10",
        "--actions",
        "3",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let line: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let psi = line["state"][2].as_f64().unwrap().to_degrees();
    assert!((psi - 73.03).abs() < 0.005, "{psi}");
}

/// An open 40x40 chart, S bottom-left, G top-right.
fn open_chart(dir: &Path) -> String {
    let mut rows = vec![".".repeat(40); 40];
    rows[39].replace_range(0..1, "S");
    rows[0].replace_range(39..40, "G");
    write_map(dir, "open.txt", &(rows.join("\n") + "\n"))
}

#[test]
fn a_vessel_trace_resumes_from_its_printed_state_and_refuses_bad_input() {
    let dir = temp_dir("usv-trace-init");
    let map = open_chart(&dir);
    // --init takes the units the output prints (radians): a printed state, turning, fed back
    // goes on exactly as the trace it came from.
    let turning = |init_flag: &str, init: &str, actions: &str| -> Vec<Vec<f64>> {
        let o = ipd3qn(&[
            "trace",
            "--env",
            "usv",
            "--map",
            &map,
            "--set",
            "env.decision_s=20",
            init_flag,
            init,
            "--actions",
            actions,
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        String::from_utf8(o.stdout)
            .unwrap()
            .lines()
            .map(|l| {
                let v: serde_json::Value = serde_json::from_str(l).unwrap();
                v["state"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect()
            })
            .collect()
    };
    let whole = turning("--init-deg", "5000,5000,30,0.5,10", "4,4");
    assert!(whole[0][2] > 0.5 && whole[0][3].abs() > 1e-3, "turning: {:?}", whole[0]);
    let printed: Vec<String> = whole[0].iter().map(|v| format!("{v:?}")).collect();
    let resumed = turning("--init", &printed.join(","), "4");
    for i in 0..5 {
        assert!(
            (resumed[0][i] - whole[1][i]).abs() < 1e-9,
            "state[{i}]: {:?} against {:?}",
            resumed[0],
            whole[1]
        );
    }
    // Bad input: a position off the chart, a rudder beyond its limit, a vessel key on the maze.
    let off = ipd3qn(&[
        "trace",
        "--env",
        "usv",
        "--map",
        &map,
        "--init",
        "-5,10,0,0,0",
        "--actions",
        "2",
    ]);
    assert_bad_input(&off, &["off the chart", "south-west corner"]);
    let rudder = ipd3qn(&[
        "trace",
        "--env",
        "usv",
        "--map",
        &map,
        "--init",
        "500,500,0,0,50",
        "--actions",
        "2",
    ]);
    assert_bad_input(&rudder, &["rudder limit"]);
    let maze = ipd3qn(&["trace", "--env", "maze", "--set", "env.cell_m=100", "--actions", "1"]);
    assert_bad_input(&maze, &["env.cell_m", "--env usv"]);
}

#[test]
fn a_file_that_cannot_be_read_is_named_once_with_its_os_error_and_a_help() {
    let o = ipd3qn(&[
        "trace",
        "--env",
        "maze",
        "--map",
        "maps/no-such-chart.txt",
        "--actions",
        "0",
    ]);
    assert_bad_input(
        &o,
        &["maps/no-such-chart.txt: cannot read the map", "help: check the path"],
    );
    // The OS error was printed twice: once in the message and once as its source.
    let err = stderr(&o);
    assert_eq!(err.matches("(os error ").count(), 1, "{err}");
}

/// A bad traffic scenario (issue #31): exit 2, placed on the --set, saying which exist.
#[test]
fn a_bad_traffic_scenario_is_refused_with_exit_2() {
    let o = ipd3qn(&[
        "trace",
        "--env",
        "usv",
        "--set",
        "env.traffic={scenario = \"imazu-23\"}",
        "--actions",
        "2",
    ]);
    assert_bad_input(
        &o,
        &[
            "--set env.traffic={scenario = \"imazu-23\"}: env.traffic.scenario = \"imazu-23\" is not a scenario",
            "\"imazu-1\" to \"imazu-22\"",
        ],
    );
    let o = ipd3qn(&[
        "trace",
        "--env",
        "usv",
        "--set",
        "env.traffic={scenario = \"imazu-1\", reactiv = true}",
        "--actions",
        "2",
    ]);
    assert_bad_input(&o, &["reactiv"]);
    // A good one runs, the targets in the observation.
    let o = ipd3qn(&[
        "trace",
        "--env",
        "usv",
        "--set",
        "env.traffic={scenario = \"imazu-1\"}",
        "--actions",
        "2",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}
