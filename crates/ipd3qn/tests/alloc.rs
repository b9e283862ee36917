//! No allocation on the training hot path: act, step, store, learn (with prioritized replay,
//! Double-Q, dueling, soft update), counted by `allocation-counter`'s global allocator.

use ipd3qn::agent::{Agent, Algo};
use ipd3qn::config::Plan;
use ipd3qn::env::{self, EnvName};
use rand::SeedableRng;

#[test]
fn the_training_step_does_not_allocate() {
    for (env_name, algo) in [
        (EnvName::CartPole, Algo::Ipd3qn),
        (EnvName::Maze, Algo::Pd3qn),
        (EnvName::MountainCar, Algo::Dqn),
    ] {
        let plan = Plan::default_for(env_name, algo).unwrap();
        let mut env = env::make(&plan.env).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let mut agent = Agent::new(plan.agent.clone(), env.observation_dim(), env.num_actions(), &mut rng);
        let mut observation = env.reset(&mut rng).to_vec();
        let mut run = |steps: usize, agent: &mut Agent| {
            for _ in 0..steps {
                let action = agent.act(&observation, 0.3, &mut rng);
                let step = env.step(action);
                agent.remember(&observation, action, step.reward, step.observation, step.terminated);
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
        assert_eq!(info.count_total, 0, "{env_name}/{algo}: allocations on the hot path");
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
