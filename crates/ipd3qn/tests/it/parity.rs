//! Gymnasium parity: every step of the recorded reference trajectories (gymnasium 1.4.0)
//! must match bit for bit: f64 state, f32 observation, reward, terminated, truncated.

use ipd3qn::env::seeding::NumpyPcg64;
use ipd3qn::env::{CartPole, Env, MountainCar, RewardScheme, TimeLimit};
use serde_json::Value;

fn load(name: &str) -> Value {
    let path = format!("{}/tests/fixtures/{name}", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

fn make(traj: &Value) -> Box<dyn Env> {
    let limit = traj["max_episode_steps"].as_u64().unwrap() as u32;
    let bounds = traj["reset_options"]
        .as_object()
        .map(|o| (o["low"].as_f64().unwrap(), o["high"].as_f64().unwrap()));
    match traj["env_id"].as_str().unwrap() {
        "CartPole-v0" | "CartPole-v1" => {
            let mut env = CartPole::new(RewardScheme::Gymnasium);
            if let Some((l, h)) = bounds {
                env = env.with_reset_bounds(l, h);
            }
            Box::new(TimeLimit::new(env, limit))
        }
        "MountainCar-v0" => {
            let mut env = MountainCar::new(RewardScheme::Gymnasium);
            if let Some((l, h)) = bounds {
                env = env.with_reset_bounds(l, h);
            }
            Box::new(TimeLimit::new(env, limit))
        }
        other => panic!("unknown env {other}"),
    }
}

/// Returns the number of steps checked.
fn check_file(name: &str) -> usize {
    let data = load(name);
    let mut checked = 0;
    for (k, traj) in data["trajectories"].as_array().unwrap().iter().enumerate() {
        let mut env = make(traj);
        let seed: u128 = traj["seed_str"].as_str().unwrap().parse().unwrap();
        let mut rng = NumpyPcg64::from_seed(seed);
        if let Some(block) = traj.get("rng").filter(|b| !b.is_null()) {
            // Seeding stage by stage: PCG64 state after SeedSequence, then the raw draws.
            let state: u128 = block["pcg64_state_after_seeding"].as_str().unwrap().parse().unwrap();
            let inc: u128 = block["pcg64_inc"].as_str().unwrap().parse().unwrap();
            assert_eq!((rng.state, rng.inc), (state, inc), "{name} #{k}: PCG64 seeding");
            let mut probe = rng.clone();
            for raw in block["first_u64"].as_array().unwrap() {
                let want: u64 = raw.as_str().unwrap().parse().unwrap();
                assert_eq!(rand::RngCore::next_u64(&mut probe), want, "{name} #{k}: raw draw");
            }
        }
        let states: Vec<Vec<f64>> = traj["states"].as_array().unwrap().iter().map(floats).collect();
        let obs: Vec<Vec<f64>> = traj["obs"].as_array().unwrap().iter().map(floats).collect();
        let reset_obs = env.reset(&mut rng).to_vec();
        if traj["set_state"].is_null() {
            // The seeded reset itself reproduces Gymnasium's initial state.
            assert_eq!(env.state(), states[0], "{name} #{k}: reset(seed={seed})");
            let want: Vec<f32> = obs[0].iter().map(|&v| v as f32).collect();
            assert_eq!(reset_obs, want, "{name} #{k}: reset observation");
        }
        env.set_state(&states[0]).unwrap();
        let actions = traj["actions"].as_array().unwrap();
        for (t, a) in actions.iter().enumerate() {
            let step = env.step(a.as_u64().unwrap() as usize);
            let observation = step.observation.to_vec();
            let (reward, terminated, truncated) = (step.reward, step.terminated, step.truncated);
            let state = env.state();
            for (i, (got, want)) in state.iter().zip(&states[t + 1]).enumerate() {
                assert_eq!(
                    got.to_bits(),
                    want.to_bits(),
                    "{name} #{k} step {} state[{i}]: {got} != {want}",
                    t + 1
                );
            }
            let want_obs: Vec<f32> = obs[t + 1].iter().map(|&v| v as f32).collect();
            assert_eq!(observation, want_obs, "{name} #{k} step {}: observation", t + 1);
            assert_eq!(
                reward,
                traj["rewards"][t].as_f64().unwrap(),
                "{name} #{k} step {}: reward",
                t + 1
            );
            assert_eq!(
                terminated,
                traj["terminated"][t].as_bool().unwrap(),
                "{name} #{k} step {}: terminated",
                t + 1
            );
            assert_eq!(
                truncated,
                traj["truncated"][t].as_bool().unwrap(),
                "{name} #{k} step {}: truncated",
                t + 1
            );
            checked += 1;
        }
        assert_eq!(actions.len(), traj["length"].as_u64().unwrap() as usize);
    }
    checked
}

#[test]
fn cartpole_matches_gymnasium_on_every_reference_step() {
    assert_eq!(check_file("cartpole_public.json"), 394);
}

#[test]
fn mountaincar_matches_gymnasium_on_every_reference_step() {
    assert_eq!(check_file("mountaincar_public.json"), 522);
}

#[test]
fn theta_threshold_is_computed_in_gymnasiums_order() {
    assert_eq!(CartPole::theta_threshold_radians().to_bits(), 0x3fca_cee9_f37b_ebd5);
    assert_ne!(CartPole::theta_threshold_radians(), 12f64.to_radians());
}

#[test]
fn truncation_is_set_also_on_a_terminating_step() {
    // A pole already past the threshold terminates on the first step; with a 1-step limit
    // that step is truncated too.
    let mut env = TimeLimit::new(CartPole::new(RewardScheme::Gymnasium), 1);
    env.set_state(&[0.0, 0.0, 0.3, 0.0]).unwrap();
    let step = env.step(0);
    assert!(step.terminated && step.truncated);
}

#[test]
fn paper_reward_shaping() {
    let mut cp = CartPole::new(RewardScheme::Paper);
    cp.set_state(&[0.0; 4]).unwrap();
    assert_eq!(cp.step(1).reward, 0.1);
    cp.set_state(&[0.0, 0.0, 0.3, 0.0]).unwrap();
    let s = cp.step(1);
    assert!(s.terminated);
    assert_eq!(s.reward, -1.0);
    assert_eq!(cp.score(), 2.0, "score counts steps balanced, not the shaped reward");

    let mut mc = MountainCar::new(RewardScheme::Paper);
    mc.set_state(&[-0.3, 0.0]).unwrap();
    let r = mc.step(1).reward;
    let position = mc.state()[0];
    assert_eq!(r, (position + 0.5).abs());
    assert_eq!(mc.score(), 1.0);
}
