//! A batch of 32 from uniform and from prioritized replay (capacity 2000, CartPole-sized).

use criterion::{Criterion, criterion_group, criterion_main};
use ipd3qn::replay::{Batch, Replay, Sampling};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn bench(c: &mut Criterion) {
    let prioritized = Sampling::Prioritized {
        alpha: 0.6,
        beta: 0.4,
        beta_increment: 0.0,
        eps: 0.01,
        clip: Some(1.0),
    };
    for (name, sampling) in [("uniform", Sampling::Uniform), ("prioritized", prioritized)] {
        let mut replay = Replay::new(2000, 4, sampling);
        for k in 0..2000 {
            replay.push(&[k as f32; 4], k % 2, 1.0, &[0.0; 4], false, 1);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut batch = Batch::new(32, 4);
        let errors = vec![0.3f32; 32];
        c.bench_function(&format!("replay/sample_32/{name}"), |b| {
            b.iter(|| replay.sample(&mut rng, &mut batch))
        });
        c.bench_function(&format!("replay/sample_and_update_32/{name}"), |b| {
            b.iter(|| {
                replay.sample(&mut rng, &mut batch);
                replay.update_priorities(&batch.indices, &errors);
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
