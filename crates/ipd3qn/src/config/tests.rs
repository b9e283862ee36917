use super::*;

fn source(text: &str) -> ConfigSource {
    ConfigSource {
        text: text.to_string(),
        name: "test.toml".into(),
    }
}

fn with(algo: Option<Algo>, sets: &[&str]) -> Overrides {
    Overrides {
        flags: Vec::new(),
        algo,
        sets: sets.iter().map(|s| s.to_string()).collect(),
    }
}

fn maze() -> ConfigSource {
    let (text, _) = default_config(EnvName::Maze);
    source(text)
}

#[test]
fn embedded_configs_resolve_for_every_preset() {
    for env in EnvName::ALL {
        for algo in Algo::ALL {
            let plan = Plan::default_for(env, algo).unwrap();
            assert_eq!(plan.algo, Some(algo));
            assert_eq!(plan.agent.double_q, algo.switches().double_q);
            // The saved plan reads back as the same plan.
            let again: Plan = toml::from_str(&plan.to_toml()).unwrap();
            assert_eq!(again, plan, "{env} {algo}");
        }
    }
}

#[test]
fn the_papers_values_come_through() {
    let plan = Plan::default_for(EnvName::MountainCar, Algo::Ipd3qn).unwrap();
    assert_eq!(plan.agent.hidden, vec![50]);
    assert_eq!(plan.train.episodes, 400);
    assert!(plan.exploration_is_dynamic());
    assert_eq!(plan.convergence().threshold, 320.0);
    let dqn = Plan::default_for(EnvName::Maze, Algo::Dqn).unwrap();
    assert_eq!(dqn.agent.target_update, TargetUpdate::Hard { period: 200 });
    assert_eq!(dqn.agent.sampling, Sampling::Uniform);
}

impl Plan {
    fn exploration_is_dynamic(&self) -> bool {
        matches!(self.agent.exploration, Schedule::Dynamic { .. })
    }
}

#[test]
fn set_overrides_win_over_the_preset() {
    let plan = Plan::resolve(
        &maze(),
        &with(Some(Algo::Ipd3qn), &["agent.target_update.tau=0.05", "agent.lr=0.005"]),
    )
    .unwrap();
    assert_eq!(plan.agent.target_update, TargetUpdate::Soft { tau: 0.05 });
    assert_eq!(plan.agent.lr, 0.005);
    // A preset parameter set on the command line reaches the preset.
    let plan = Plan::resolve(&maze(), &with(Some(Algo::Dqn), &["presets.hard.period=7"])).unwrap();
    assert_eq!(plan.agent.target_update, TargetUpdate::Hard { period: 7 });
    let plan = Plan::resolve(&maze(), &with(None, &["env.encoding=onehot", "agent.hidden=[64, 32]"])).unwrap();
    assert_eq!(plan.env.encoding, crate::env::Encoding::Onehot);
    assert_eq!(plan.agent.hidden, vec![64, 32]);
}

#[test]
fn unknown_keys_are_errors_with_line_and_column() {
    let text = "[env]\nname = \"maze\"\n\n[agent]\nlearning_rate = 0.1\n";
    let err = Plan::resolve(&source(text), &with(None, &[])).unwrap_err().to_string();
    assert!(err.starts_with("test.toml:5:1: unknown field `learning_rate`"), "{err}");
    let err = Plan::resolve(&source("[env]\nname = \"maze\"\n[agent\n"), &with(None, &[]))
        .unwrap_err()
        .to_string();
    assert!(err.starts_with("test.toml:3:"), "{err}");
    let err = Plan::resolve(&source("[env]\nname = \"pong\"\n"), &with(None, &[]))
        .unwrap_err()
        .to_string();
    assert!(err.starts_with("test.toml:2:8: unknown environment \"pong\""), "{err}");
}

#[test]
fn set_on_a_key_that_does_not_exist_names_the_set() {
    let err = Plan::resolve(&maze(), &with(Some(Algo::Ipd3qn), &["agent.lr=0.1", "agent.lrr=0.1"]))
        .unwrap_err()
        .to_string();
    assert!(err.starts_with("--set agent.lrr=0.1: unknown field `lrr`"), "{err}");
    // tau does not exist for a hard update.
    let err = Plan::resolve(&maze(), &with(Some(Algo::Dqn), &["agent.target_update.tau=0.1"]))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("--set agent.target_update.tau=0.1") && err.contains("unknown field `tau`"),
        "{err}"
    );
    let err = Plan::resolve(&maze(), &with(None, &["agent.lr"]))
        .unwrap_err()
        .to_string();
    assert!(err.contains("not key=value"), "{err}");
}

#[test]
fn out_of_range_values_say_where_and_how() {
    let text = "[env]\nname = \"maze\"\n[agent]\nlr = -0.5\n";
    let err = Plan::resolve(&source(text), &with(None, &[])).unwrap_err().to_string();
    assert!(
        err.starts_with("test.toml:4:6: agent.lr: the learning rate is -0.5"),
        "{err}"
    );
    assert!(err.contains("help:"), "{err}");
    for (set, needle) in [
        ("agent.target_update.tau=0", "tau is 0"),
        ("agent.target_update.tau=1.5", "tau is 1.5"),
        ("agent.sampling.alpha=1.2", "alpha is 1.2"),
        ("agent.batch_size=5000", "batch size is 5000"),
        ("train.episodes=0", "budget is 0"),
        ("convergence.window=5000", "window N is 5000"),
        ("agent.gamma=2", "discount factor is 2"),
    ] {
        let err = Plan::resolve(&maze(), &with(Some(Algo::Ipd3qn), &[set]))
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with(&format!("--set {set}: ")) && err.contains(needle),
            "{set}: {err}"
        );
    }
}

#[test]
fn locate_finds_keys_in_sections_and_dotted() {
    let text = "a = 1\n[agent]\n# lr = 3\nlr = 0.5 # note\n[agent.sampling]\n  alpha =2\n";
    assert_eq!(locate(text, "a"), Some((1, 5)));
    assert_eq!(locate(text, "agent.lr"), Some((4, 6)));
    assert_eq!(locate(text, "agent.sampling.alpha"), Some((6, 10)));
    assert_eq!(locate(text, "agent.gamma"), None);
}
