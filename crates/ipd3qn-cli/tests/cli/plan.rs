//! `ipd3qn plan`: maze and vessel paths, models, figures.

use crate::common::*;

#[test]
fn plan_trains_plans_and_replans_from_the_saved_model() {
    let dir = temp_dir("plan");
    let (a, b) = (dir.join("a"), dir.join("b"));
    let o = ipd3qn(&[
        "plan",
        "--map",
        "maps/default-8x8.txt",
        "--episodes",
        "300",
        "--seed",
        "1",
        "--out",
        &a.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    assert_eq!(
        text.lines().take(8).filter(|l| l.len() == 8).count(),
        8,
        "the chart is printed: {text}"
    );
    for f in ["path.json", "path.png", "path.svg", "model.safetensors", "plan.toml"] {
        assert!(a.join(f).is_file(), "{f} missing");
    }
    let path: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(a.join("path.json")).unwrap()).unwrap();
    assert_eq!(path["shortest_length"], 14.0);
    for key in [
        "cells",
        "reached_goal",
        "length",
        "optimality",
        "end_reason",
        "shortest_path",
    ] {
        assert!(!path[key].is_null(), "{key}");
    }
    let model = a.join("model.safetensors").display().to_string();
    let o = ipd3qn(&[
        "plan",
        "--map",
        "maps/default-8x8.txt",
        "--model",
        &model,
        "--out",
        &b.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let again: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(b.join("path.json")).unwrap()).unwrap();
    assert_eq!(again, path, "the saved model plans the same path");
    // The figure has the chart's aspect: a 8x8 chart gives a square drawing area, below a
    // title wrapped to the width (22 pixels a line beyond three).
    let (w, h) = png_size(&b.join("path.png"));
    assert!(h - 130 >= w - 40 && (h - 130 - (w - 40)) % 22 == 0, "{w} x {h}");
    assert!(std::fs::read_to_string(b.join("path.svg")).unwrap().contains("<svg"));

    // A model of another shape: a clear error, exit 2, nothing written.
    let c = dir.join("c");
    assert_bad_input(
        &ipd3qn(&[
            "plan",
            "--map",
            "maps/default-8x8.txt",
            "--model",
            &model,
            "--encoding",
            "onehot",
            "--out",
            &c.display().to_string(),
        ]),
        &["model takes 10 inputs", "needs 64 inputs"],
    );
    assert!(!c.exists());
    let junk = write_map(&dir, "junk.safetensors", "not a model");
    assert_bad_input(
        &ipd3qn(&[
            "plan",
            "--map",
            "maps/default-8x8.txt",
            "--model",
            &junk,
            "--out",
            &c.display().to_string(),
        ]),
        &["junk.safetensors", "not a safetensors file"],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn path_figures_keep_a_wide_charts_aspect() {
    let dir = temp_dir("wide");
    let map = write_map(&dir, "wide.txt", "S.......\n........\n.......G\n");
    let o = ipd3qn(&[
        "plan",
        "--map",
        &map,
        "--episodes",
        "20",
        "--out",
        &dir.join("p").display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (w, h) = png_size(&dir.join("p/path.png"));
    assert_eq!((w - 40) * 3, (h - 130) * 8);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn plan_for_the_vessel_writes_its_track() {
    let dir = temp_dir("usv-plan");
    let out = dir.join("los");
    let o = ipd3qn(&[
        "plan",
        "--env",
        "usv",
        "--planner",
        "los",
        "--set",
        "env.vessel.preset=zeefakkel",
        "--set",
        "env.decision_s=10",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("path.json")).unwrap()).unwrap();
    assert_eq!(v["reached_goal"], true, "{v}");
    assert_eq!(v["end_reason"], "goal");
    let ratio = v["length_ratio"].as_f64().unwrap();
    assert!((v["length_m"].as_f64().unwrap() / v["shortest_length_m"].as_f64().unwrap() - ratio).abs() < 1e-12);
    let track = v["trajectory"].as_array().unwrap();
    assert!(track.len() > 10);
    for key in ["north", "east", "psi", "delta"] {
        assert!(track[0][key].is_number(), "{key}");
    }
    assert!(out.join("path.png").exists() && out.join("path.svg").exists());
    // LOS along the least-time route, in a vortex beside the route: the same gains, its own
    // route, a time ratio no smaller than the reference's error allows.
    let fastest = dir.join("least-time");
    let vortex = "env.current.vortex=[{north = 2000.0, east = 2000.0, core_m = 600.0, circulation = 3000.0}]";
    let o = ipd3qn(&[
        "plan",
        "--env",
        "usv",
        "--planner",
        "least-time",
        "--set",
        "env.vessel.preset=zeefakkel",
        "--set",
        "env.decision_s=10",
        "--set",
        vortex,
        "--out",
        fastest.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let f: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(fastest.join("path.json")).unwrap()).unwrap();
    assert_eq!(
        (f["planner"].as_str(), f["reached_goal"].as_bool()),
        (Some("least-time"), Some(true)),
        "{f}"
    );
    assert!(f["time_ratio"].as_f64().unwrap() >= 0.99, "{f}");
    assert!(f["least_time_path_m"].as_array().unwrap().len() >= 2);
    // The learned planner trains first and writes the run beside the track.
    let learned = dir.join("learned");
    let o = ipd3qn(&[
        "plan",
        "--env",
        "usv",
        "--episodes",
        "20",
        "--set",
        "agent.learning_starts=50",
        "--out",
        learned.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(learned.join("path.json").exists() && learned.join("model.safetensors").exists());
    // The maze has no --planner.
    let bad = ipd3qn(&["plan", "--planner", "los", "--out", dir.join("bad").to_str().unwrap()]);
    assert_bad_input(&bad, &["--planner is for --env usv"]);
}

#[test]
fn plan_on_a_georeferenced_chart_writes_the_route_in_lonlat() {
    let chart = root().join("maps/coast/zhoushan-1000m.txt");
    let georef = ipd3qn::env::GridMap::load(&chart).unwrap().georef.unwrap();
    let (start, goal) = ((3, 2), (3, 12));
    let ll = |c| {
        let (lon, lat) = georef.cell_centre(c);
        format!("{lon},{lat}")
    };
    let close = |a: [f64; 2], b: (f64, f64)| (a[0] - b.0).abs() < 1e-9 && (a[1] - b.1).abs() < 1e-9;
    // The maze: the route from the start's centre, the shortest path from start to goal.
    let dir = temp_dir("plan-geo");
    let out = dir.join("maze");
    let o = ipd3qn(&[
        "plan",
        "--map",
        &chart.display().to_string(),
        "--start-lonlat",
        &ll(start),
        "--goal-lonlat",
        &ll(goal),
        "--episodes",
        "40",
        "--out",
        &out.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines = geojson_lines(&out.join("path.geojson"));
    assert_eq!(lines.len(), 2);
    let (route, props) = &lines[0];
    assert!(close(route[0], georef.cell_centre(start)), "{route:?}");
    assert_eq!(props["algorithm"], "IPD3QN");
    assert_eq!(props["seed"], 0);
    let reached = props["reached_goal"].as_bool().unwrap();
    if reached {
        assert!(close(*route.last().unwrap(), georef.cell_centre(goal)));
    }
    let (shortest, sprops) = &lines[1];
    assert!(
        close(shortest[0], georef.cell_centre(start)) && close(*shortest.last().unwrap(), georef.cell_centre(goal))
    );
    // Ten cells east along open water: 10 km.
    assert!(
        (sprops["length_m"].as_f64().unwrap() - 10_000.0).abs() < 1e-6,
        "{sprops:?}"
    );
    let planned: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("path.json")).unwrap()).unwrap();
    assert_eq!(planned["reached_goal"].as_bool(), Some(reached));

    // The vessel with LOS guidance: the track starts at the start and ends in the goal circle.
    let out = dir.join("usv");
    let o = ipd3qn(&[
        "plan",
        "--env",
        "usv",
        "--planner",
        "los",
        "--map",
        &chart.display().to_string(),
        "--start-lonlat",
        &ll(start),
        "--goal-lonlat",
        &ll(goal),
        "--out",
        &out.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines = geojson_lines(&out.join("path.geojson"));
    let (route, props) = &lines[0];
    assert!(close(route[0], georef.cell_centre(start)), "{route:?}");
    assert_eq!(props["reached_goal"], true, "{props:?}");
    let end = route.last().unwrap();
    let (gx, gy) = georef.to_xy(georef.cell_centre(goal).0, georef.cell_centre(goal).1);
    let (ex, ey) = georef.to_xy(end[0], end[1]);
    assert!(
        (gx - ex).hypot(gy - ey) <= 1000.0 + 1e-6,
        "ends {} m from the goal",
        (gx - ex).hypot(gy - ey)
    );
    let (shortest, _) = &lines[1];
    assert!(
        close(shortest[0], georef.cell_centre(start)) && close(*shortest.last().unwrap(), georef.cell_centre(goal))
    );
    assert!(out.join("path.png").exists() && out.join("path.svg").exists());
    // The third line: the least-time route, start to the goal's centre, with its time; the
    // track's time over it is the time ratio, which no track beats (still water here: the
    // least time is the any-angle length over U, up to the goal circle).
    let (fastest, fprops) = &lines[2];
    assert_eq!(fprops["role"], "least-time route", "{fprops:?}");
    assert!(close(fastest[0], georef.cell_centre(start)) && close(*fastest.last().unwrap(), georef.cell_centre(goal)));
    let planned: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("path.json")).unwrap()).unwrap();
    let ratio = planned["time_ratio"].as_f64().unwrap();
    assert!((1.0 - 1e-6..1.5).contains(&ratio), "{planned}");
    assert!((planned["time_s"].as_f64().unwrap() / planned["least_time_s"].as_f64().unwrap() - ratio).abs() < 1e-12);
    assert_eq!(props["time_ratio"], planned["time_ratio"]);

    // A start on land or off the chart: exit 2, nothing written.
    let land = (0..55)
        .flat_map(|r| (0..57).map(move |c| (r, c)))
        .find(|&c| ipd3qn::env::GridMap::load(&chart).unwrap().is_blocked(c));
    for (bad, needle) in [
        (ll(land.unwrap()), "is on an obstacle".to_string()),
        ("121.0,30.0".into(), "outside the chart".into()),
    ] {
        let out = dir.join("bad");
        let o = ipd3qn(&[
            "plan",
            "--map",
            &chart.display().to_string(),
            "--start-lonlat",
            &bad,
            "--goal-lonlat",
            &ll(goal),
            "--episodes",
            "5",
            "--out",
            &out.display().to_string(),
        ]);
        assert_bad_input(&o, &[needle.as_str()]);
        assert!(!out.exists(), "{bad} wrote {}", out.display());
    }
}

#[test]
fn plan_with_a_vessel_model_takes_its_env_and_the_typed_start_and_goal() {
    let dir = temp_dir("model-env");
    let out = dir.join("p");
    let base = [
        "plan",
        "--env",
        "usv",
        "--model",
        "models/zhoushan-usv-ipd3qn-seed1.safetensors",
        "--map",
        "maps/coast/zhoushan-1000m.txt",
        "--start-lonlat",
        "121.87,30.22",
        "--goal-lonlat",
        "122.40,29.80",
        "--out",
    ];
    let args: Vec<&str> = base.iter().copied().chain([out.to_str().unwrap()]).collect();
    let o = ipd3qn(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let path: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("path.json")).unwrap()).unwrap();
    // The typed pair, not a random one of the model's random_start_goal = true.
    let shortest = path["shortest_length_m"].as_f64().unwrap();
    assert!((shortest - 72104.1).abs() < 1.0, "{shortest}");
    // Its plan's config too: the flags still win over its random_start_goal.
    let mut with_config = args.clone();
    with_config.extend(["--config", "models/zhoushan-usv-ipd3qn-seed1.plan.toml"]);
    let o = ipd3qn(&with_config);
    assert!(o.status.success(), "{}", stderr(&o));
    // An env that differs from the model's in what the network sees is refused, named.
    let mut other = args.clone();
    other.extend(["--set", "env.decision_s=20"]);
    assert_bad_input(&ipd3qn(&other), &["env.decision_s (model 16.0, here 20.0)"]);
    let mut other = args.clone();
    other.extend(["--config", "configs/usv.toml"]);
    assert_bad_input(
        &ipd3qn(&other),
        &[
            "another vessel env",
            "env.sensors (model { beams = 12, sector_deg = 360.0, range_m = 4000.0 }, here { beams = 12, sector_deg = 360.0, range_m = 2000.0 })",
        ],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn plan_with_the_shipped_general_vessel_model_plans_on_its_own_generated_chart() {
    // Its metadata, written before keys beside [env.chart_generator] were refused, still has
    // random_start_goal = false there: the model's own plan must not be refused.
    let dir = temp_dir("general-model");
    let out = dir.join("p");
    let o = ipd3qn(&[
        "plan",
        "--env",
        "usv",
        "--model",
        "models/usv-general-ipd3qn.safetensors",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let path: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("path.json")).unwrap()).unwrap();
    assert!(path["shortest_length_m"].as_f64().unwrap() > 0.0, "{path}");
    std::fs::remove_dir_all(&dir).unwrap();
}
