//! One network update (sample a batch of 32, TD targets, backward, RMSProp, target update)
//! for the paper's nets and a larger one; and one greedy action.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use ipd3qn::agent::{Agent, AgentConfig, TargetUpdate};
use ipd3qn::replay::Sampling;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn agent(input: usize, hidden: &[usize], actions: usize, double_q: bool, dueling: bool) -> (Agent, ChaCha8Rng) {
    let config = AgentConfig {
        double_q,
        dueling,
        hidden: hidden.to_vec(),
        sampling: Sampling::Uniform,
        target_update: TargetUpdate::Hard { period: 100 },
        ..AgentConfig::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut agent = Agent::new(config, input, actions, &mut rng);
    let obs: Vec<f32> = (0..input).map(|_| rng.random_range(-1.0..1.0)).collect();
    for k in 0..2000 {
        agent.remember(&obs, k % actions, 0.1, &obs, k % 50 == 0, false);
    }
    (agent, rng)
}

fn bench(c: &mut Criterion) {
    let nets: [(&str, usize, &[usize], usize); 6] = [
        ("4-20-2", 4, &[20], 2),
        ("2-50-3", 2, &[50], 3),
        ("2-20-4", 2, &[20], 4),
        ("64-20-4", 64, &[20], 4),
        ("64-64-64-4", 64, &[64, 64], 4),
        ("64-128-128-4", 64, &[128, 128], 4),
    ];
    let mut group = c.benchmark_group("update");
    for (name, input, hidden, actions) in nets {
        for (double_q, dueling, kind) in [
            (false, false, "dqn"),
            (true, false, "double"),
            (false, true, "dqn-dueling"),
            (true, true, "double-dueling"),
        ] {
            let (mut agent, mut rng) = agent(input, hidden, actions, double_q, dueling);
            group.bench_function(BenchmarkId::new(kind, name), |b| b.iter(|| agent.learn(&mut rng)));
        }
    }
    group.finish();
    let mut group = c.benchmark_group("act");
    for (name, input, hidden, actions) in nets {
        let (mut agent, _) = agent(input, hidden, actions, true, true);
        let obs = vec![0.1f32; input];
        group.bench_function(name, |b| b.iter(|| agent.greedy_action(std::hint::black_box(&obs))));
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
