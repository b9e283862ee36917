//! `ipd3qn train`: the run files, reproducibility, checkpoints and resumption, bad input.

use std::path::Path;

use crate::common::*;

#[test]
fn train_writes_every_file_and_is_reproducible() {
    let dir = temp_dir("train");
    let (a, b) = (dir.join("a"), dir.join("b"));
    for out in [&a, &b] {
        let o = ipd3qn(&[
            "train",
            "--env",
            "maze",
            "--algo",
            "ipd3qn",
            "--episodes",
            "60",
            "--seed",
            "4",
            "--out",
            &out.display().to_string(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(String::from_utf8_lossy(&o.stdout).contains("maze/ipd3qn/seed-4: 60 episodes"));
    }
    for file in ["plan.toml", "episodes.csv", "summary.json", "model.safetensors"] {
        assert!(a.join(file).is_file(), "{file} missing");
    }
    let csv_a = std::fs::read_to_string(a.join("episodes.csv")).unwrap();
    let csv_b = std::fs::read_to_string(b.join("episodes.csv")).unwrap();
    assert_eq!(csv_a.lines().count(), 61);
    assert!(csv_a.starts_with(
        "env,algo,seed,episode,score,shaped_return,steps,epsilon,td_loss,td_error,learn_steps,env_steps,wall_seconds\n"
    ));
    assert_eq!(strip_wall_time(&csv_a), strip_wall_time(&csv_b));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["episodes"], 60);
    assert_eq!(summary["algo"], "ipd3qn");
    // The saved plan is a config that trains the same run again.
    let c = dir.join("c");
    let o = ipd3qn(&[
        "train",
        "--config",
        &a.join("plan.toml").display().to_string(),
        "--out",
        &c.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        strip_wall_time(&std::fs::read_to_string(c.join("episodes.csv")).unwrap()),
        strip_wall_time(&csv_a)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn train_bad_input_writes_nothing() {
    let dir = temp_dir("train-bad");
    let bad_config = write_map(
        &dir,
        "bad.toml",
        "[env]\nname = \"maze\"\n\n[agent]\nlearning_rate = 0.1\n",
    );
    let walled = write_map(&dir, "walled.txt", "S#.\n##.\n..G\n");
    let out = dir.join("out");
    let o = out.display().to_string();
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            vec!["--env", "maze", "--algo", "rainbow"],
            vec!["unknown algorithm \"rainbow\""],
        ),
        (
            vec!["--config", &bad_config],
            vec!["bad.toml:5:1: unknown field `learning_rate`"],
        ),
        (
            vec!["--env", "maze", "--algo", "dqn", "--set", "agent.lr=-1"],
            vec!["--set agent.lr=-1", "learning rate is -1"],
        ),
        (
            vec![
                "--env",
                "maze",
                "--algo",
                "ipd3qn",
                "--set",
                "agent.target_update.tau=0",
            ],
            vec!["tau is 0"],
        ),
        (
            vec!["--env", "maze", "--algo", "ipd3qn", "--set", "agent.nope=1"],
            vec!["--set agent.nope=1", "unknown field `nope`"],
        ),
        (
            vec!["--env", "maze", "--algo", "ipd3qn", "--episodes", "0"],
            vec!["budget is 0"],
        ),
        (
            vec!["--env", "maze", "--algo", "ipd3qn", "--episodes", "10"],
            vec!["window N is 50", "10 episodes"],
        ),
        (
            vec!["--env", "maze", "--algo", "ipd3qn", "--map", &walled],
            vec!["cannot be reached"],
        ),
        (vec!["--algo", "ipd3qn"], vec!["--env NAME or --config FILE"]),
    ];
    for (args, needles) in &cases {
        let mut all = vec!["train"];
        all.extend(args.iter().copied());
        all.extend(["--out", &o]);
        assert_bad_input(&ipd3qn(&all), needles);
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn train_stops_on_sigint_with_a_checkpoint_and_resumes_to_the_same_result() {
    let dir = temp_dir("resume");
    let (a, b) = (dir.join("a"), dir.join("b"));
    let args = |out: &Path| -> Vec<String> {
        [
            "train",
            "--env",
            "mountaincar",
            "--algo",
            "ipd3qn",
            "--episodes",
            "50",
            "--seed",
            "2",
            "--out",
        ]
        .iter()
        .map(|s| s.to_string())
        .chain([out.display().to_string()])
        .collect()
    };
    let whole = ipd3qn(&args(&a).iter().map(String::as_str).collect::<Vec<_>>());
    assert!(whole.status.success(), "{}", stderr(&whole));
    let b_args = args(&b);
    let plan = b.join("plan.toml");
    let out = interrupt_when(spawn(&b_args.iter().map(String::as_str).collect::<Vec<_>>()), || {
        plan.is_file()
    });
    assert_eq!(out.status.code(), Some(130), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(b.join("checkpoint.json").is_file());
    assert!(!b.join("summary.json").exists());
    let resumed = ipd3qn(&["train", "--resume", &b.display().to_string()]);
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    assert!(!b.join("checkpoint.json").exists());
    let x = std::fs::read_to_string(a.join("episodes.csv")).unwrap();
    let y = std::fs::read_to_string(b.join("episodes.csv")).unwrap();
    assert_eq!(strip_wall_time(&x), strip_wall_time(&y));
    assert_eq!(
        std::fs::read(a.join("model.safetensors")).unwrap(),
        std::fs::read(b.join("model.safetensors")).unwrap()
    );
    // A finished run has no checkpoint left, and says it is complete (issue #30); a
    // directory with no run has none either.
    assert_bad_input(
        &ipd3qn(&["train", "--resume", &a.display().to_string()]),
        &["the run is complete"],
    );
    assert_bad_input(
        &ipd3qn(&["train", "--resume", &dir.display().to_string()]),
        &["no checkpoint.json"],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_unwritable_output_directory_is_a_clear_error() {
    let dir = temp_dir("unwritable");
    let file = write_map(&dir, "a-file", "x");
    let out = format!("{file}/out");
    assert_bad_input(
        &ipd3qn(&[
            "train",
            "--env",
            "maze",
            "--algo",
            "dqn",
            "--episodes",
            "60",
            "--out",
            &out,
        ]),
        &["a-file/out", "cannot create the output directory"],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn checkpoint_every_writes_checkpoints_that_resume_to_the_same_result() {
    let dir = temp_dir("ckpt-every");
    let (a, b) = (dir.join("a"), dir.join("b"));
    let base = [
        "train",
        "--env",
        "mountaincar",
        "--algo",
        "pd3qn",
        "--episodes",
        "50",
        "--seed",
        "5",
        "--checkpoint-every",
        "2",
        "--out",
    ];
    let mut args_a: Vec<String> = base.iter().map(|s| s.to_string()).collect();
    args_a.push(a.display().to_string());
    let whole = ipd3qn(&args_a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(whole.status.success(), "{}", stderr(&whole));
    assert!(
        !a.join("checkpoint.json").exists(),
        "a finished run leaves no stale checkpoint"
    );
    let mut args_b: Vec<String> = base.iter().map(|s| s.to_string()).collect();
    args_b.push(b.display().to_string());
    let checkpoint = b.join("checkpoint.json");
    let out = interrupt_when(spawn(&args_b.iter().map(String::as_str).collect::<Vec<_>>()), || {
        checkpoint.is_file()
    });
    assert_eq!(out.status.code(), Some(130), "{}", String::from_utf8_lossy(&out.stderr));
    let resumed = ipd3qn(&["train", "--resume", &b.display().to_string()]);
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    let x = std::fs::read_to_string(a.join("episodes.csv")).unwrap();
    let y = std::fs::read_to_string(b.join("episodes.csv")).unwrap();
    assert_eq!(strip_wall_time(&x), strip_wall_time(&y));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn train_without_algo_uses_the_envs_own_preset() {
    let dir = temp_dir("no-algo");
    let out = dir.join("maze");
    let o = ipd3qn(&[
        "train",
        "--env",
        "maze",
        "--episodes",
        "60",
        "--out",
        &out.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let plan = std::fs::read_to_string(out.join("plan.toml")).unwrap();
    // The maze's Eq. 19, not CartPole's Eq. 17 (a = 1.5).
    assert!(plan.starts_with("algo = \"ipd3qn\""), "{plan}");
    assert!(
        plan.contains("[agent.exploration]\nkind = \"dynamic\"\na = 1.8\n"),
        "{plan}"
    );
    // The maze evaluates its greedy policy and says so in the summary.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["greedy"]["window_evals"], 10);
    assert_eq!(summary["greedy"]["eval_every"], 5);
    assert_eq!(
        std::fs::read_to_string(out.join("evals.csv")).unwrap().lines().count(),
        13
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn train_refuses_flags_it_would_ignore() {
    let dir = temp_dir("train-flags");
    let out = dir.join("out");
    let o = out.display().to_string();
    let zero = ipd3qn(&["train", "--env", "maze", "--checkpoint-every", "0", "--out", &o]);
    assert_bad_input(&zero, &["--checkpoint-every", "0"]);
    assert!(!out.exists());
    for flags in [
        vec!["--out", "elsewhere"],
        vec!["--env", "cartpole"],
        vec!["--map", "maps/detour-8x8.txt"],
        vec!["--encoding", "local"],
    ] {
        let mut args = vec!["train", "--resume", &o];
        args.extend(flags.iter().copied());
        assert_bad_input(&ipd3qn(&args), &["--resume", "cannot be used with", flags[0]]);
    }
    let v0 = ipd3qn(&[
        "train",
        "--config",
        "configs/mountaincar.toml",
        "--env",
        "mountaincar-v0",
        "--out",
        &o,
    ]);
    assert_bad_input(
        &v0,
        &[
            "configs/mountaincar.toml:",
            "convergence.threshold",
            "cannot fail",
            "help:",
        ],
    );
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_patch_model_plans_on_charts_of_any_size_and_generalize_measures_it() {
    let dir = temp_dir("general");
    let run = dir.join("train");
    let o = ipd3qn(&[
        "train",
        "--config",
        "configs/maze-general.toml",
        "--algo",
        "ipd3qn",
        "--set",
        "train.episodes=30",
        "--set",
        "agent.hidden=[16]",
        "--set",
        "agent.learning_starts=100",
        "--set",
        "convergence.window=10",
        "--out",
        &run.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let model = run.join("maze/ipd3qn/seed-0/model.safetensors");
    let model = if model.exists() {
        model
    } else {
        run.join("model.safetensors")
    };
    let model_s = model.display().to_string();
    // Charts of other sizes than the training's 8-16 cells: 8x8 with S/G, and 38x45.
    for (i, extra) in [
        vec!["--map", "maps/default-8x8.txt"],
        vec![
            "--map",
            "maps/coast/stockholm-1000m.txt",
            "--start",
            "34,18",
            "--goal",
            "7,43",
        ],
    ]
    .iter()
    .enumerate()
    {
        let out = dir.join(format!("plan-{i}"));
        let mut args = vec!["plan", "--model", &model_s];
        args.extend(extra);
        let out_s = out.display().to_string();
        args.extend(["--out", &out_s]);
        let o = ipd3qn(&args);
        assert!(o.status.success(), "{extra:?}: {}", stderr(&o));
        let p: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("path.json")).unwrap()).unwrap();
        assert!(p["shortest_length"].as_f64().unwrap() > 0.0);
    }
    // Another encoding than the model's: a clear error.
    let o = ipd3qn(&[
        "plan",
        "--model",
        &model_s,
        "--encoding",
        "local",
        "--out",
        &dir.join("bad").display().to_string(),
    ]);
    assert_bad_input(&o, &["env.patch_size"]);
    // generalize: rows for every pair, a table per group, and the same numbers again.
    let generalize = |name: &str| {
        let out = dir.join(name);
        let o = ipd3qn(&[
            "generalize",
            "--model",
            &model_s,
            "--maps",
            "maps/coast/stockholm-1000m.txt",
            "--pairs",
            "3",
            "--random-maps",
            "5",
            "--random-size",
            "12",
            "--out",
            &out.display().to_string(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        std::fs::read_to_string(out.join("generalize_pairs.csv")).unwrap()
    };
    let a = generalize("gen-a");
    assert_eq!(a.lines().count(), 1 + 3 + 5, "{a}");
    let md = std::fs::read_to_string(dir.join("gen-a/GENERALIZE.md")).unwrap();
    assert!(
        md.contains("| stockholm-1000m | 3 |") && md.contains("| generated 12x12, 25% reefs (scattered) | 5 |"),
        "{md}"
    );
    // The timings differ between runs; everything else is the same.
    let strip = |csv: &str| -> Vec<String> {
        csv.lines()
            .map(|l| l.rsplitn(3, ',').nth(2).unwrap_or("").to_string())
            .collect()
    };
    assert_eq!(strip(&a), strip(&generalize("gen-b")));
}

#[test]
fn flags_and_keys_an_env_or_planner_would_ignore_are_errors() {
    let dir = temp_dir("ignored-flags");
    let out = dir.join("o").display().to_string();
    assert_bad_input(
        &ipd3qn(&[
            "train",
            "--env",
            "cartpole",
            "--map",
            "maps/default-8x8.txt",
            "--out",
            &out,
        ]),
        &["--map sets env.map", "cartpole env"],
    );
    assert_bad_input(
        &ipd3qn(&[
            "train",
            "--env",
            "cartpole",
            "--set",
            "env.guidance=geodesic",
            "--out",
            &out,
        ]),
        &["--set env.guidance=geodesic", "not read by the cartpole env"],
    );
    assert_bad_input(
        &ipd3qn(&["train", "--env", "usv", "--set", "env.encoding=onehot", "--out", &out]),
        &["env.encoding is not read by the usv env", "env.sensors"],
    );
    for planner in ["los", "search"] {
        for flag in [
            ["--algo", "dqn"],
            ["--episodes", "5"],
            ["--model", "models/usv-general-ipd3qn.safetensors"],
        ] {
            assert_bad_input(
                &ipd3qn(&[
                    "plan",
                    "--env",
                    "usv",
                    "--planner",
                    planner,
                    flag[0],
                    flag[1],
                    "--out",
                    &out,
                ]),
                &[&format!("{} given, but --planner {planner} uses no network", flag[0])],
            );
        }
    }
    assert_bad_input(
        &ipd3qn(&[
            "plan",
            "--model",
            "models/maze-patch-8-16-ipd3qn.safetensors",
            "--episodes",
            "5",
            "--out",
            &out,
        ]),
        &["--episodes given with --model"],
    );
    assert_bad_input(
        &ipd3qn(&["train", "--env", "maze", "--scen-index", "3", "--out", &out]),
        &["env.scen_index = 3 set without env.scen"],
    );
    assert_bad_input(
        &ipd3qn(&[
            "plan",
            "--map",
            "maps/default-8x8.txt",
            "--scen-index",
            "2",
            "--out",
            &out,
        ]),
        &["env.scen_index = 2 set without env.scen"],
    );
    assert!(!dir.join("o").exists(), "nothing written");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_full_disk_is_a_clear_error_leaves_nothing_half_written_and_the_command_resumes() {
    let dir = temp_dir("disk-full");
    let reference = dir.join("reference");
    let mnt = dir.join("mnt");
    let _fs = Tmpfs::mount(&mnt, "2m");
    let out = mnt.join("c");
    let args = |out: &Path| compare_args("maze", "1", &["--set", "agent.hidden=[128,128]"], out);
    let whole = ipd3qn(&args(&reference).iter().map(String::as_str).collect::<Vec<_>>());
    assert!(whole.status.success(), "{}", stderr(&whole));
    // The experiment needs about 6 x 70 kB of models and their CSVs: leave 200 kB.
    let filler = mnt.join("filler");
    std::fs::write(&filler, vec![0u8; 2 * 1024 * 1024 - 200 * 1024]).unwrap();
    let refs = args(&out);
    let refs: Vec<&str> = refs.iter().map(String::as_str).collect();
    let full = ipd3qn(&refs);
    let err = stderr(&full);
    assert!(!full.status.success(), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        err.contains("No space left on device") && err.contains("no space left"),
        "{err}"
    );
    assert!(err.contains(mnt.to_str().unwrap()), "the message names the path: {err}");
    assert_every_file_whole(&out);
    // Space freed: the same command finishes, to the same tables.
    std::fs::remove_file(&filler).unwrap();
    let resumed = ipd3qn(&refs);
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    assert_eq!(
        std::fs::read_to_string(reference.join("comparison.csv")).unwrap(),
        std::fs::read_to_string(out.join("comparison.csv")).unwrap()
    );
    assert_every_file_whole(&out);
    // train alike: a clear error, then the same command resumes.
    std::fs::remove_dir_all(&out).unwrap();
    let filler_size = 2 * 1024 * 1024 - 40 * 1024;
    std::fs::write(&filler, vec![0u8; filler_size]).unwrap();
    let t = mnt.join("t");
    let train = [
        "train",
        "--env",
        "maze",
        "--episodes",
        "60",
        "--set",
        "agent.hidden=[128,128]",
        "--out",
        t.to_str().unwrap(),
    ];
    let o = ipd3qn(&train);
    assert!(
        !o.status.success() && stderr(&o).contains("no space left"),
        "{}",
        stderr(&o)
    );
    assert_every_file_whole(&t);
    std::fs::remove_file(&filler).unwrap();
    let o = ipd3qn(&train);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(t.join("summary.json").is_file());
    drop(_fs);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `agent.n_step`: recorded in the plan, changes the learning, resumes from a checkpoint to
/// the same result (the window is empty at every episode boundary), and a bad value is an
/// error at its --set.
#[test]
fn n_step_targets_are_recorded_change_the_run_and_resume_exactly() {
    let dir = temp_dir("n-step");
    let (a, b, one) = (dir.join("a"), dir.join("b"), dir.join("one"));
    let args = |out: &std::path::Path, n: &str, every: bool| -> Vec<String> {
        let mut v: Vec<String> = [
            "train",
            "--env",
            "mountaincar",
            "--algo",
            "pd3qn",
            "--episodes",
            "50",
            "--seed",
            "3",
            "--set",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        v.push(format!("agent.n_step={n}"));
        if every {
            v.extend(["--checkpoint-every".to_string(), "2".to_string()]);
        }
        v.extend(["--out".to_string(), out.display().to_string()]);
        v
    };
    let run = |v: Vec<String>| ipd3qn(&v.iter().map(String::as_str).collect::<Vec<_>>());
    let whole = run(args(&a, "3", false));
    assert!(whole.status.success(), "{}", stderr(&whole));
    let plan = std::fs::read_to_string(a.join("plan.toml")).unwrap();
    assert!(plan.contains("n_step = 3"), "{plan}");
    let single = run(args(&one, "1", false));
    assert!(single.status.success(), "{}", stderr(&single));
    assert!(
        !std::fs::read_to_string(one.join("plan.toml"))
            .unwrap()
            .contains("n_step")
    );
    let x = std::fs::read_to_string(a.join("episodes.csv")).unwrap();
    assert_ne!(
        strip_wall_time(&x),
        strip_wall_time(&std::fs::read_to_string(one.join("episodes.csv")).unwrap()),
        "3-step targets learned exactly as 1-step ones"
    );
    let checkpoint = b.join("checkpoint.json");
    let v = args(&b, "3", true);
    let out = interrupt_when(spawn(&v.iter().map(String::as_str).collect::<Vec<_>>()), || {
        checkpoint.is_file()
    });
    assert_eq!(out.status.code(), Some(130), "{}", String::from_utf8_lossy(&out.stderr));
    let resumed = ipd3qn(&["train", "--resume", &b.display().to_string()]);
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    let y = std::fs::read_to_string(b.join("episodes.csv")).unwrap();
    assert_eq!(strip_wall_time(&x), strip_wall_time(&y));
    let bad = run(args(&dir.join("bad"), "0", false));
    assert_bad_input(&bad, &["--set agent.n_step=0", "from 1"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The named combinations set their switches (recorded in the plan); a QR-DQN model saves
/// its quantiles, plans with their means, and a quantile count QR-DQN cannot use is an error
/// at its --set.
#[test]
fn combinations_train_a_quantile_head_that_plans() {
    let dir = temp_dir("quantile");
    let a = dir.join("a");
    let o = ipd3qn(&[
        "train",
        "--env",
        "maze",
        "--algo",
        "ipd3qn-n3-qr",
        "--episodes",
        "60",
        "--seed",
        "2",
        "--out",
        &a.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let plan = std::fs::read_to_string(a.join("plan.toml")).unwrap();
    assert!(plan.contains("algo = \"ipd3qn-n3-qr\""), "{plan}");
    assert!(plan.contains("n_step = 3"), "{plan}");
    assert!(
        plan.contains("kind = \"quantile\"") && plan.contains("quantiles = 16"),
        "{plan}"
    );
    let model = std::fs::read(a.join("model.safetensors")).unwrap();
    assert!(String::from_utf8_lossy(&model).contains("\"quantiles\":\"16\""));
    let p = ipd3qn(&[
        "plan",
        "--model",
        &a.join("model.safetensors").display().to_string(),
        "--out",
        &dir.join("path").display().to_string(),
    ]);
    assert!(p.status.success(), "{}", stderr(&p));
    let path = std::fs::read_to_string(dir.join("path/path.json")).unwrap();
    assert!(path.contains("\"end_reason\""), "{path}");
    // The same run as IPD3QN with the two switches written out: the same weights (the
    // metadata differs: that plan says algo = "custom").
    let b = dir.join("b");
    let o = ipd3qn(&[
        "train",
        "--env",
        "maze",
        "--episodes",
        "60",
        "--seed",
        "2",
        "--set",
        "agent.n_step=3",
        "--set",
        "agent.distributional={kind = \"quantile\", quantiles = 16}",
        "--out",
        &b.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let weights = |dir: &std::path::Path| {
        let bytes = std::fs::read(dir.join("model.safetensors")).unwrap();
        let header = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
        bytes[8 + header..].to_vec()
    };
    assert!(
        weights(&a) == weights(&b),
        "the combination and its switches learned differently"
    );
    let bad = ipd3qn(&[
        "train",
        "--env",
        "maze",
        "--episodes",
        "60",
        "--set",
        "agent.distributional={kind = \"quantile\", quantiles = 1}",
        "--out",
        &dir.join("bad").display().to_string(),
    ]);
    assert_bad_input(&bad, &["agent.distributional", "from 2 to 256"]);
    assert!(!dir.join("bad").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `train.envs`/`train.threads`: recorded in the plan when not 1, the same results on 1 and 2
/// threads through the CLI, and out-of-range values are errors at their --set.
#[test]
fn lockstep_envs_train_alike_on_any_thread_count_and_bad_counts_are_refused() {
    let dir = temp_dir("lockstep");
    let run = |out: &str, threads: &str| {
        ipd3qn(&[
            "train",
            "--env",
            "maze",
            "--episodes",
            "60",
            "--set",
            "train.envs=4",
            "--set",
            &format!("train.threads={threads}"),
            "--out",
            &dir.join(out).display().to_string(),
        ])
    };
    for (out, t) in [("t1", "1"), ("t2", "2")] {
        let o = run(out, t);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let plan = std::fs::read_to_string(dir.join("t2/plan.toml")).unwrap();
    assert!(plan.contains("envs = 4") && plan.contains("threads = 2"), "{plan}");
    let csv = |out: &str| strip_wall_time(&std::fs::read_to_string(dir.join(out).join("episodes.csv")).unwrap());
    assert_eq!(csv("t1"), csv("t2"));
    // More threads than envs is a run (the learn step's parts use them); none is not.
    assert_bad_input(
        &run("bad", "0"),
        &["--set train.threads=0", "0 threads; a run takes from 1 to 256"],
    );
    assert!(!dir.join("bad").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `env.shield` shields planning, not training: `train` with it is an error that says where
/// it applies (it was accepted and silently unused), and writes nothing.
#[test]
fn train_refuses_a_shield_it_would_not_use() {
    let dir = temp_dir("shield-train");
    let o = ipd3qn(&[
        "train",
        "--env",
        "usv",
        "--episodes",
        "60",
        "--set",
        "env.shield={horizon_s = 120.0}",
        "--out",
        &dir.join("run").display().to_string(),
    ]);
    assert_bad_input(&o, &["env.shield", "training does not use it", "plan --model"]);
    assert!(!dir.join("run").exists());
    std::fs::remove_dir_all(&dir).ok();
}

/// `train.shield = true` trains behind the honest shield (issue #42): the episodes the
/// shield keeps off land end far less often in a collision than the same seed's without it,
/// each veto is charged `usv_rewards.shield_veto` in the return the agent learns from (the
/// shaped return) but not in the env's score, and the run is the same for 1 and 2 threads.
#[test]
fn train_shield_executes_the_shields_commands_and_charges_each_veto() {
    let dir = temp_dir("train-shield");
    let run = |name: &str, extra: &[&str]| -> Vec<Vec<String>> {
        let out = dir.join(name);
        let mut args = vec![
            "train",
            "--env",
            "usv",
            "--episodes",
            "30",
            "--set",
            "convergence.window=10",
            "--set",
            "env.usv_rewards.shield_veto=-1.0",
        ];
        args.extend(extra);
        let out_s = out.display().to_string();
        args.extend(["--out", out_s.as_str()]);
        let o = ipd3qn(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        csv_without(&out.join("episodes.csv"), &["wall_seconds"])
    };
    let shield = ["--set", "train.shield=true", "--set", "env.shield={horizon_s = 120.0}"];
    let bare = run("bare", &[]);
    let shielded = run("shielded", &shield);
    let col = |rows: &[Vec<String>], name: &str| -> Vec<f64> {
        let i = rows[0].iter().position(|c| c == name).unwrap();
        rows[1..].iter().map(|r| r[i].parse().unwrap()).collect()
    };
    // A collision's -100 dominates an episode's score.
    let collisions = |rows: &[Vec<String>]| col(rows, "score").iter().filter(|&&s| s < -90.0).count();
    assert!(
        collisions(&shielded) * 4 < collisions(&bare),
        "collisions with the shield {} against {} without",
        collisions(&shielded),
        collisions(&bare)
    );
    // Without the shield the agent's return is the score; with it, the score less a whole
    // number of vetoes at -1 each, and some episode has one.
    assert_eq!(col(&bare, "score"), col(&bare, "shaped_return"));
    let vetoes: Vec<f64> = col(&shielded, "score")
        .iter()
        .zip(col(&shielded, "shaped_return"))
        .map(|(s, r)| s - r)
        .collect();
    assert!(
        vetoes.iter().all(|v| v >= &-1e-9 && (v - v.round()).abs() < 1e-6),
        "{vetoes:?}"
    );
    assert!(vetoes.iter().any(|&v| v >= 1.0), "{vetoes:?}");
    let plan = std::fs::read_to_string(dir.join("shielded/plan.toml")).unwrap();
    assert!(plan.contains("shield = true"), "{plan}");
    // Two threads (the learn step split in two parts): the same run.
    let two = run(
        "two",
        &[
            &shield[..],
            &["--set", "train.threads=2", "--set", "agent.batch_parts=2"],
        ]
        .concat(),
    );
    let one = run("one", &[&shield[..], &["--set", "agent.batch_parts=2"]].concat());
    assert_eq!(one, two);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `train.shield` needs an honest `env.shield` on the vessel: without one, on another env or
/// with the oracle, it is an error naming the key, and nothing is written.
#[test]
fn train_shield_needs_the_honest_vessel_shield() {
    let dir = temp_dir("train-shield-bad");
    let out = dir.join("run").display().to_string();
    for (args, says) in [
        (vec!["--env", "usv", "--set", "train.shield=true"], "no env.shield"),
        (vec!["--env", "maze", "--set", "train.shield=true"], "the vessel's"),
        (
            vec![
                "--env",
                "usv",
                "--set",
                "train.shield=true",
                "--set",
                "env.shield={horizon_s = 120.0, oracle = true}",
            ],
            "reads the episode's future",
        ),
    ] {
        let mut argv = vec!["train", "--episodes", "5"];
        argv.extend(args.iter().copied());
        argv.extend(["--out", out.as_str()]);
        let o = ipd3qn(&argv);
        assert_bad_input(&o, &["train.shield", says]);
        assert!(!dir.join("run").exists(), "{args:?}");
    }
}

/// A patch key under another encoding names the encoding as configs write it (it said
/// `Coords`, Rust's debug text).
#[test]
fn a_patch_key_without_the_patch_encoding_names_the_encoding_as_written() {
    let o = ipd3qn(&[
        "train",
        "--env",
        "maze",
        "--set",
        "env.patch_size=5",
        "--out",
        "/nonexistent/x",
    ]);
    assert_bad_input(&o, &["env.patch_size", "the encoding is \"coords\""]);
}

/// `--resume` on a run that finished says so (it asked for --checkpoint-every, as if the run
/// had never left one).
#[test]
fn resuming_a_finished_run_says_it_is_complete() {
    let dir = temp_dir("resume-finished");
    let out = dir.join("run").display().to_string();
    let o = ipd3qn(&["train", "--env", "maze", "--episodes", "60", "--out", &out]);
    assert!(o.status.success(), "{}", stderr(&o));
    let again = ipd3qn(&["train", "--resume", &out]);
    assert_bad_input(&again, &["the run is complete", "nothing to resume"]);
    assert!(!stderr(&again).contains("--checkpoint-every"), "{}", stderr(&again));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Errors that say how to fix them (issue #30): tau under a hard update, period under a
/// soft one, and a number where a list goes (each said only "unknown field" or "expected a
/// sequence").
#[test]
fn set_errors_say_how_to_write_the_key() {
    let run = |args: &[&str]| {
        let mut v = vec!["train", "--env", "maze", "--out", "/nonexistent/x"];
        v.extend_from_slice(args);
        ipd3qn(&v)
    };
    let tau = run(&["--algo", "dqn", "--set", "agent.target_update.tau=0.05"]);
    assert_bad_input(&tau, &["hard", "agent.target_update.period=N", "--algo ipd3qn"]);
    let period = run(&["--set", "agent.target_update.period=5"]);
    assert_bad_input(&period, &["soft", "agent.target_update.tau="]);
    let hidden = run(&["--set", "agent.hidden=64"]);
    assert_bad_input(&hidden, &["agent.hidden is a list", "agent.hidden=[64]"]);
    // The form the hint gives is accepted.
    let dir = temp_dir("hidden-list");
    let ok = ipd3qn(&[
        "train",
        "--env",
        "maze",
        "--episodes",
        "60",
        "--set",
        "agent.hidden=[64]",
        "--out",
        &dir.join("run").display().to_string(),
    ]);
    assert!(ok.status.success(), "{}", stderr(&ok));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A bad value given by a flag is placed on the flag, not on the config line it overrode
/// (`--episodes 0` blamed `configs/maze.toml (embedded):51:12`).
#[test]
fn a_bad_flag_value_is_placed_on_the_flag() {
    let o = ipd3qn(&["train", "--env", "maze", "--episodes", "0", "--out", "/nonexistent/x"]);
    assert_bad_input(&o, &["--episodes 0: the episode budget is 0"]);
    assert!(!stderr(&o).contains("maze.toml"), "{}", stderr(&o));
}

#[test]
fn a_second_trainer_on_one_out_is_refused() {
    // Issue #39: two `train` on one --out both trained it and both exited 0. The first holds
    // the run directory's lock while it trains; the second, a short run that would finish
    // and overwrite the first's files, is refused with exit code 2 and writes nothing.
    let dir = temp_dir("train-lock");
    let out = dir.join("run");
    let out_arg = out.display().to_string();
    let first = spawn(&[
        "train",
        "--env",
        "maze",
        "--episodes",
        "200000",
        "--seed",
        "1",
        "--out",
        &out_arg,
    ]);
    let plan = out.join("plan.toml");
    let started = std::time::Instant::now();
    while !plan.is_file() {
        assert!(
            started.elapsed().as_secs() < 120,
            "the first trainer never wrote its plan"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let second = ipd3qn(&[
        "train",
        "--env",
        "maze",
        "--episodes",
        "60",
        "--seed",
        "2",
        "--out",
        &out_arg,
    ]);
    let first = interrupt_when(first, || true);
    assert_bad_input(&second, &["another process is training this run directory", "--out"]);
    assert!(
        !out.join("summary.json").exists(),
        "the second trainer finished a run in the first's directory"
    );
    let plan = std::fs::read_to_string(&plan).unwrap();
    assert!(
        plan.contains("episodes = 200000"),
        "the first trainer's plan was overwritten:\n{plan}"
    );
    // The first trained on, and stopped on the interrupt as usual (exit 130).
    assert_eq!(first.status.code(), Some(130), "{}", stderr(&first));
    // It left its checkpoint to resume from, as any interrupted run does.
    assert!(out.join("checkpoint.json").is_file());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `train --seeds 3 --threads 2`: three seeds in one process, each seed's directory the same
/// bits as `train --seed S` alone; a second invocation finds them done; bad flags exit 2.
#[test]
fn train_seeds_trains_each_seed_as_alone_in_one_process() {
    let dir = temp_dir("train-seeds");
    let all = dir.join("all");
    let common = ["train", "--env", "maze", "--algo", "ipd3qn", "--episodes", "60"];
    let mut args: Vec<String> = common.iter().map(|s| s.to_string()).collect();
    args.extend(["--seed", "5", "--seeds", "3", "--threads", "2", "--out"].map(String::from));
    args.push(all.display().to_string());
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = ipd3qn(&refs);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("3 seeds: final mean score"));
    for seed in 5..8 {
        let alone = dir.join(format!("alone-{seed}"));
        let mut a: Vec<String> = common.iter().map(|s| s.to_string()).collect();
        a.extend([
            "--seed".to_string(),
            seed.to_string(),
            "--out".into(),
            alone.display().to_string(),
        ]);
        let refs: Vec<&str> = a.iter().map(String::as_str).collect();
        let o = ipd3qn(&refs);
        assert!(o.status.success(), "{}", stderr(&o));
        let together = all.join(format!("seed-{seed}"));
        assert_eq!(
            episodes_without_wall_time(&together.join("episodes.csv")),
            episodes_without_wall_time(&alone.join("episodes.csv")),
            "seed {seed}"
        );
        assert_eq!(
            std::fs::read(together.join("model.safetensors")).unwrap(),
            std::fs::read(alone.join("model.safetensors")).unwrap(),
            "seed {seed}"
        );
        let summary = |d: &Path| {
            without_wall_time(serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap())
        };
        assert_eq!(summary(&together), summary(&alone), "seed {seed}");
    }
    // Run again: every seed is complete and is not trained again.
    let before = mtimes(&all, "model.safetensors");
    let o = ipd3qn(&refs);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(mtimes(&all, "model.safetensors"), before);
    // --seeds 0 and --threads 0 are refused.
    for bad in [["--seeds", "0"], ["--threads", "0"]] {
        let mut b: Vec<String> = common.iter().map(|s| s.to_string()).collect();
        b.extend(bad.map(String::from));
        b.extend(["--out".to_string(), dir.join("bad").display().to_string()]);
        let refs: Vec<&str> = b.iter().map(String::as_str).collect();
        let o = ipd3qn(&refs);
        assert_eq!(o.status.code(), Some(2), "{bad:?}: {}", stderr(&o));
        assert!(!dir.join("bad").exists());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
