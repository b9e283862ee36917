//! Every env's observation space (Gymnasium's `Box(low, high)`, which the Python package
//! declares) holds every observation of random-action episodes.

use ipd3qn::agent::Algo;
use ipd3qn::config::{ConfigSource, Overrides, Plan, default_config};
use ipd3qn::env::{self, Env, EnvName};
use rand::{Rng, SeedableRng};

fn env_with(name: EnvName, sets: &[&str]) -> Box<dyn Env> {
    let (text, source) = default_config(name);
    let plan = Plan::resolve(
        &ConfigSource {
            text: text.into(),
            name: source.into(),
        },
        &Overrides {
            flags: vec![("env.name".into(), toml::Value::String(name.to_string()))],
            algo: Some(Algo::Dqn),
            sets: sets.iter().map(|s| s.to_string()).collect(),
            ..Default::default()
        },
    )
    .unwrap();
    env::make(&plan.env).unwrap()
}

fn assert_within_bounds(label: &str, env: &mut dyn Env, episodes: usize) {
    let (low, high) = env.observation_bounds();
    assert_eq!(low.len(), env.observation_dim(), "{label}: low");
    assert_eq!(high.len(), env.observation_dim(), "{label}: high");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut actions = rand_chacha::ChaCha8Rng::seed_from_u64(8);
    let check = |obs: &[f32], t: usize| {
        for (i, v) in obs.iter().enumerate() {
            assert!(
                low[i] <= *v && *v <= high[i],
                "{label}: step {t}, component {i} = {v} is outside [{}, {}]",
                low[i],
                high[i]
            );
        }
    };
    for _ in 0..episodes {
        let obs = env.reset(&mut rng).to_vec();
        check(&obs, 0);
        for t in 1.. {
            let a = actions.random_range(0..env.num_actions());
            let step = env.step(a);
            check(step.observation, t);
            if step.terminated || step.truncated {
                break;
            }
        }
    }
}

#[test]
fn classic_control_spaces_are_gymnasiums() {
    let cartpole = env_with(EnvName::CartPoleV1, &[]);
    let (low, high) = cartpole.observation_bounds();
    // gymnasium 1.4: Box([-4.8, -inf, -0.41887903, -inf], [4.8, inf, 0.41887903, inf]).
    assert_eq!(high, vec![4.8f32, f32::INFINITY, 0.418_879_03, f32::INFINITY]);
    assert_eq!(low, high.iter().map(|v| -v).collect::<Vec<_>>());
    let mountain_car = env_with(EnvName::MountainCarV0, &[]);
    assert_eq!(
        mountain_car.observation_bounds(),
        (vec![-1.2f32, -0.07], vec![0.6f32, 0.07])
    );
    for name in [EnvName::CartPole, EnvName::CartPoleV1, EnvName::MountainCar] {
        assert_within_bounds(name.as_str(), env_with(name, &[]).as_mut(), 20);
    }
}

#[test]
fn maze_spaces_hold_every_encoding() {
    for sets in [
        &["env.encoding=coords"][..],
        &["env.encoding=local"],
        &["env.encoding=onehot"],
        &["env.encoding=local", "env.guidance=geodesic", "env.connectivity=8"],
        &["env.encoding=patch", "env.patch_memory=true", "env.guidance=geodesic"],
        &["env.encoding=patch", "env.patch_size=5"],
    ] {
        assert_within_bounds(&sets.join(" "), env_with(EnvName::Maze, sets).as_mut(), 30);
    }
}

#[test]
fn vessel_spaces_hold_beams_goal_yaw_and_current() {
    for sets in [
        &["env.guidance=none"][..],
        &["env.guidance=geodesic_course", "env.random_start_goal=true"],
        // A current faster than the vessel (U = 7.7 m/s): the current components are the
        // unbounded ones, and no others.
        &[
            "env.current.speed=20.0",
            "env.current.direction_deg=45.0",
            "env.guidance=geodesic",
        ],
    ] {
        let mut env = env_with(EnvName::Usv, sets);
        assert_within_bounds(&sets.join(" "), env.as_mut(), 10);
        let (low, high) = env.observation_bounds();
        let unbounded = (0..low.len())
            .filter(|&i| low[i].is_infinite() || high[i].is_infinite())
            .count();
        assert_eq!(unbounded, 2, "{sets:?}");
    }
}
