//! No allocation on the training hot path: act, step, store, learn (with prioritized replay,
//! Double-Q, dueling, soft update), counted by `allocation-counter`'s global allocator.

use ipd3qn::agent::{Agent, Algo};
use ipd3qn::config::Plan;
use ipd3qn::env::{self, EnvName};
use ipd3qn::nn::GEMM_MIN_WEIGHTS;
use rand::SeedableRng;

#[test]
fn the_training_step_does_not_allocate() {
    // The paper's nets (the loops): no allocation at all. And a 64-128-128-4 net on the maze's
    // one-hot chart, whose larger layers run through the `gemm` crate: it allocates its packing
    // scratch on every call (a fixed number per update, checked below), nothing else does.
    let big = {
        let (text, name) = ipd3qn::config::default_config(EnvName::Maze);
        let source = ipd3qn::config::ConfigSource {
            text: text.into(),
            name: name.into(),
        };
        let sets = vec!["env.encoding=onehot".to_string(), "agent.hidden=[128, 128]".to_string()];
        let overrides = ipd3qn::config::Overrides {
            flags: Vec::new(),
            algo: Some(Algo::Ipd3qn),
            sets,
            ..Default::default()
        };
        Plan::resolve(&source, &overrides).unwrap()
    };
    assert_eq!(big.agent.hidden, vec![128, 128]);
    // The vessel with random starts, goals and currents: every reset redraws the current and
    // recomputes the distance field, in buffers kept from the first episode.
    let usv = {
        let (text, name) = ipd3qn::config::default_config(EnvName::Usv);
        let source = ipd3qn::config::ConfigSource {
            text: text.into(),
            name: name.into(),
        };
        let sets = vec![
            "env.random_start_goal=true".to_string(),
            "env.current.random={max_speed = 0.5, vortices = 2, max_circulation = 3000.0}".to_string(),
            "agent.hidden=[20]".to_string(),
            "agent.learning_starts=200".to_string(),
        ];
        let overrides = ipd3qn::config::Overrides {
            flags: Vec::new(),
            algo: Some(Algo::Ipd3qn),
            sets,
            ..Default::default()
        };
        Plan::resolve(&source, &overrides).unwrap()
    };
    for (env_name, algo, plan) in [
        (EnvName::CartPole, Algo::Ipd3qn, None),
        (EnvName::Maze, Algo::Pd3qn, None),
        (EnvName::MountainCar, Algo::Dqn, None),
        (EnvName::Maze, Algo::Ipd3qn, Some(big)),
        (EnvName::Usv, Algo::Ipd3qn, Some(usv)),
    ] {
        let plan = plan.unwrap_or_else(|| Plan::default_for(env_name, algo).unwrap());
        let mut env = env::make(&plan.env).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let mut agent = Agent::new(plan.agent.clone(), env.observation_dim(), env.num_actions(), &mut rng);
        let mut observation = env.reset(&mut rng).to_vec();
        let mut run = |steps: usize, agent: &mut Agent| {
            for _ in 0..steps {
                let action = agent.act(&observation, 0.3, &mut rng);
                let step = env.step(action);
                agent.remember(
                    &observation,
                    action,
                    step.reward,
                    step.observation,
                    step.terminated,
                    step.truncated,
                );
                observation.copy_from_slice(step.observation);
                let done = step.terminated || step.truncated;
                if agent.can_learn() {
                    let _ = agent.learn(&mut rng);
                }
                if done {
                    observation.copy_from_slice(env.reset(&mut rng));
                }
            }
        };
        run(500, &mut agent); // warm up: the buffer fills, scratch space reaches its size
        let info = allocation_counter::measure(|| run(2000, &mut agent));
        assert!(agent.learn_steps() > 2000);
        let spec = agent.network().spec();
        let sizes: Vec<usize> = std::iter::once(spec.input)
            .chain(spec.hidden.iter().copied())
            .chain(std::iter::once(spec.outputs))
            .collect();
        if sizes.windows(2).all(|l| l[0] * l[1] < GEMM_MIN_WEIGHTS) {
            assert_eq!(info.count_total, 0, "{env_name}/{algo}: allocations on the hot path");
        } else {
            // Only the GEMM's scratch: at most 2 allocations per GEMM call, 9 calls per update.
            let per_step = info.count_total as f64 / 2000.0;
            assert!(
                per_step > 0.0 && per_step <= 18.0,
                "{env_name}/{algo}: {per_step} allocations a step"
            );
        }
        // The counter does count: a learn step after a fresh agent's first batch allocates
        // nothing, but building an agent does.
        let info = allocation_counter::measure(|| {
            drop(Agent::new(
                plan.agent.clone(),
                4,
                2,
                &mut rand_chacha::ChaCha8Rng::seed_from_u64(1),
            ))
        });
        assert!(info.count_total > 0);
    }
}
