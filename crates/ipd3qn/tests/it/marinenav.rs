//! Lin et al.'s marine navigation env as a training env (`--env marinenav`, issue #43): the
//! Gymnasium face of the port, its curriculum clock, its validation, its config and a run's
//! step budget.

use ipd3qn::config::{ConfigSource, Overrides, Plan};
use ipd3qn::env::marinenav::{MarineNav, MarineNavGym, MarineNavParams, Schedule};
use ipd3qn::env::{self, Env, EnvName, EnvSpec};
use ipd3qn::train::Trainer;
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn plan(sets: &[&str]) -> Plan {
    let source = ConfigSource::load(None, Some(EnvName::MarineNav)).unwrap();
    let overrides = Overrides {
        sets: sets.iter().map(|s| s.to_string()).collect(),
        ..Overrides::default()
    };
    Plan::resolve(&source, &overrides).unwrap()
}

fn authors_schedule() -> Schedule {
    Schedule {
        timesteps: vec![0, 1_000_000, 2_000_000],
        num_cores: vec![4, 6, 8],
        num_obstacles: vec![6, 8, 10],
        min_start_goal_dis: vec![30.0, 35.0, 40.0],
    }
}

/// A reset draws a u32 from the caller's rng and is then the authors' env seeded with it:
/// the same scenario and observation (as f32), and every step the same reward; "too long
/// episode" is a truncation, the other ends terminations.
#[test]
fn the_gym_env_is_the_port_seeded_from_the_callers_rng() {
    let params = MarineNavParams::evaluation(10, 8);
    let mut ends = std::collections::BTreeSet::new();
    for seed in 0..12u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let s = rng.clone().next_u32();
        let mut gym = MarineNavGym::new(params.clone()).unwrap();
        let mut port = MarineNav::new(params.clone(), s);
        let first: Vec<f32> = port.reset().iter().map(|&v| v as f32).collect();
        assert_eq!(gym.reset(&mut rng), &first[..]);
        assert_eq!(gym.inner().obstacles, port.obstacles);
        assert_eq!(gym.inner().cores, port.cores);
        // A fixed action sequence that turns and speeds up: it hits, leaves, arrives or runs
        // out of time depending on the scenario.
        for t in 0.. {
            let action = [5, 8, 2, 7, 4, 1][(t / 7 + seed as usize) % 6];
            let want = port.step(action);
            let got = gym.step(action);
            let obs: Vec<f32> = want.observation.iter().map(|&v| v as f32).collect();
            assert_eq!(got.observation, &obs[..]);
            assert_eq!(got.reward, want.reward);
            assert_eq!(got.truncated, want.state.name() == "too long episode");
            assert_eq!(got.terminated, want.done && !got.truncated);
            if want.done {
                ends.insert(want.state.name());
                break;
            }
        }
    }
    assert!(
        ends.len() >= 2,
        "the episodes should end in more than one way: {ends:?}"
    );
}

/// The curriculum reads the steps over all episodes, which the carry keeps: restored past
/// 1,000,000 steps the reset draws the second stage's 6 cores and 8 obstacles; from 0, the
/// first stage's 4 and 6.
#[test]
fn the_curriculum_clock_is_the_carry() {
    let params = MarineNavParams {
        schedule: Some(authors_schedule()),
        ..MarineNavParams::default()
    };
    let mut gym = MarineNavGym::new(params).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let _ = gym.reset(&mut rng);
    assert_eq!((gym.inner().cores.len(), gym.inner().obstacles.len()), (4, 6));
    let _ = gym.step(4);
    assert_eq!(gym.carry(), vec![1, 0]);
    gym.restore_carry(&[1_000_000, 0]).unwrap();
    let _ = gym.reset(&mut rng);
    assert_eq!((gym.inner().cores.len(), gym.inner().obstacles.len()), (6, 8));
    assert!(gym.restore_carry(&[3]).is_err());
}

/// A validation plays the authors' evaluation setup (start (5, 5), goal (45, 45), the
/// robot still, 5 steps an action, the boundary set) at each setting in turn.
#[test]
fn a_validation_cycles_through_its_settings_in_the_test_setup() {
    let mut gym = MarineNavGym::validation(&[(10, 8), (6, 4)]).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for k in 0..4 {
        let _ = gym.reset(&mut rng);
        let e = gym.inner();
        let want = if k % 2 == 0 { (10, 8) } else { (6, 4) };
        assert_eq!((e.obstacles.len(), e.cores.len()), want, "reset {k}");
        assert_eq!((e.start, e.goal), ([5.0, 5.0], [45.0, 45.0]));
        assert_eq!((e.params.n, e.params.set_boundary, e.robot.speed), (5, true, 0.0));
    }
    assert!(MarineNavGym::validation(&[]).is_err());
    // The trainer's evaluations use it only under a validation seed.
    let spec = plan(&[]).env;
    let probe = |validation: bool| {
        let mut e = env::make_validation(&spec, validation).unwrap();
        let first = e.reset(&mut ChaCha8Rng::seed_from_u64(0)).to_vec();
        // Still, heading pi/4: the velocity over ground is the current's alone; a training
        // reset's robot moves at a random speed.
        (first[0], first[1])
    };
    assert_ne!(probe(true), probe(false));
}

/// `configs/marinenav.toml` (the embedded default of `--env marinenav`) writes the authors'
/// values, which are the port's defaults (`env::marinenav`'s parity test checks those against
/// their code), and their curriculum.
#[test]
fn the_config_holds_the_authors_values() {
    let plan = plan(&[]);
    let EnvSpec::MarineNav(e) = &plan.env else {
        panic!("{:?}", plan.env.name())
    };
    let want = MarineNavParams {
        schedule: Some(authors_schedule()),
        ..MarineNavParams::default()
    };
    assert_eq!(e.params, want);
    assert_eq!(plan.env.max_steps(), 1000);
    assert_eq!(plan.train.steps, Some(3_000_000));
    // Each of their parameters is a key of its own.
    let p = self::plan(&[
        "env.params.n=5",
        "env.params.num_obs=3",
        "env.params.obs_r_range=[2.0, 2.5]",
    ]);
    let EnvSpec::MarineNav(e) = &p.env else { unreachable!() };
    assert_eq!((e.params.n, e.params.num_obs, e.params.obs_r_range), (5, 3, [2.0, 2.5]));
    assert_eq!(e.params.width, 50.0);
}

/// A value the env cannot run with is refused with its key; an unknown one too.
#[test]
fn bad_parameters_name_their_key() {
    for (set, key) in [
        ("env.params.n=0", "env.params.n"),
        ("env.params.sonar_beams=1", "env.params.sonar_beams"),
        ("env.params.dt=-0.1", "env.params.dt"),
        ("env.params.v_range=[3.0, 1.0]", "env.params.v_range"),
        ("env.params.schedule.timesteps=[0, 5]", "env.params.schedule"),
    ] {
        let err = env::make(&plan(&[set]).env)
            .err()
            .unwrap_or_else(|| panic!("{set} was accepted"));
        assert!(err.to_string().contains(key), "{set}: {err}");
    }
    let source = ConfigSource::load(None, Some(EnvName::MarineNav)).unwrap();
    let err = Plan::resolve(
        &source,
        &Overrides {
            sets: vec!["env.params.speed=1.0".into()],
            ..Overrides::default()
        },
    )
    .unwrap_err();
    assert!(err.to_string().contains("speed"), "{err}");
}

/// `train.steps` ends the run after the episode in which its env steps reach the budget.
#[test]
fn a_step_budget_ends_the_run_after_the_episode_that_reaches_it() {
    let plan = plan(&["train.steps=2500", "agent.learning_starts=500", "train.eval_every=0"]);
    let mut t = Trainer::new(&plan, "m").unwrap();
    t.run(&mut |_| {}).unwrap();
    let last = t.episodes.last().unwrap();
    assert!(t.env_steps() >= 2500, "{}", t.env_steps());
    assert!(t.env_steps() - last.steps < 2500, "ran an episode past the budget");
    assert!(t.episodes.len() < plan.train.episodes);
    let dir = std::env::temp_dir().join(format!("ipd3qn-marinenav-steps-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    ipd3qn::output::write_run(&dir, &t).unwrap();
    // The finished run is known as finished, and not rerun.
    assert!(ipd3qn::experiments::finished_summary(&dir, &plan).is_some());
    let _ = std::fs::remove_dir_all(&dir);
}
