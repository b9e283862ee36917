use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::*;

fn prioritized(alpha: f64, beta: f64) -> Sampling {
    Sampling::Prioritized {
        alpha,
        beta,
        beta_increment: 0.0,
        eps: 0.0,
        clip: None,
    }
}

proptest! {
    #[test]
    fn tree_total_is_the_sum_of_its_leaves(capacity in 1usize..300, updates in prop::collection::vec((0usize..300, 0.0f64..100.0), 0..400)) {
        let mut tree = SumTree::new(capacity);
        let mut leaves = vec![0.0; capacity];
        for (i, p) in updates {
            let i = i % capacity;
            tree.set(i, p);
            // The tree stores f32.
            leaves[i] = f64::from(p as f32);
        }
        let sum: f64 = leaves.iter().sum();
        // f32 sums: a rounding error of 2^-24 at each of at most 9 levels.
        prop_assert!((tree.total() - sum).abs() <= 1e-6 * sum.max(1.0));
        for (i, &p) in leaves.iter().enumerate() {
            prop_assert_eq!(tree.get(i), p);
        }
        // Every leaf not lost in the f32 rounding of the total is reachable by its own
        // cumulative mass.
        let mut cumulative = 0.0;
        for (i, &p) in leaves.iter().enumerate() {
            if p > 1e-4 * sum {
                prop_assert_eq!(tree.find(cumulative + p / 2.0), i);
            }
            cumulative += p;
        }
    }

    #[test]
    fn batched_set_and_find_equal_the_reference_walks(capacity in 1usize..200, updates in prop::collection::vec((0usize..200, 0.0f64..10.0), 1..40), masses in prop::collection::vec(0.0f64..1.0, 1..40)) {
        let mut one = SumTree::new(capacity);
        let mut many = SumTree::new(capacity);
        let (indices, priorities): (Vec<usize>, Vec<f32>) = updates.iter().map(|&(i, p)| (i % capacity, p as f32)).unzip();
        for (&i, &p) in indices.iter().zip(&priorities) {
            one.set_reference(i, f64::from(p));
        }
        many.set_many(&indices, &priorities);
        prop_assert_eq!(&one, &many);
        let scaled: Vec<f32> = masses.iter().map(|m| (m * one.total()) as f32).collect();
        let single: Vec<usize> = scaled.iter().map(|&m| one.find_reference(f64::from(m))).collect();
        let mut out = vec![0; scaled.len()];
        many.find_many(&scaled, &mut out);
        prop_assert_eq!(single, out);
    }

    #[test]
    fn find_never_returns_an_empty_leaf(filled in 1usize..64, mass in 0.0f64..1.0) {
        let mut tree = SumTree::new(64);
        for i in 0..filled {
            tree.set(i, 0.1 + i as f64);
        }
        let index = tree.find(mass * tree.total() * 1.01);
        prop_assert!(index < filled);
        // The batched descent, which checks for empty subtrees only at the end, too; the
        // masses at and past the total are the ones that reach the empty leaves.
        let masses = [(mass * tree.total() * 1.01) as f32, tree.total() as f32, (tree.total() * 1.5) as f32];
        let mut out = [0; 3];
        tree.find_many(&masses, &mut out);
        for (&m, &i) in masses.iter().zip(&out) {
            prop_assert_eq!(i, tree.find_reference(f64::from(m)));
            prop_assert!(i < filled);
        }
    }
}

#[test]
fn min_tree_counts_filled_leaves_only() {
    let mut tree = SumTree::new(8);
    assert_eq!(tree.min(), f64::INFINITY);
    tree.set(0, 3.0);
    tree.set(1, 2.0);
    assert_eq!(tree.min(), 2.0, "empty leaves must not count as priority 0");
}

#[test]
fn sampling_frequencies_match_priorities() {
    // Chi-square goodness of fit: 10 cells, 9 degrees of freedom; the 0.999 quantile is 27.9.
    let mut replay = Replay::new(10, 1, prioritized(1.0, 0.4));
    for i in 0..10 {
        replay.push(&[i as f32], 0, 0.0, &[0.0], false, 1);
    }
    let priorities: Vec<f32> = (0..10).map(|i| 0.5 + i as f32).collect();
    replay.update_priorities(&(0..10).collect::<Vec<_>>(), &priorities);
    let total: f64 = priorities.iter().map(|&p| f64::from(p)).sum();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut batch = Batch::new(32, 1);
    let mut counts = [0u64; 10];
    let rounds = 3000;
    for _ in 0..rounds {
        replay.sample(&mut rng, &mut batch);
        for &i in &batch.indices {
            counts[i] += 1;
        }
    }
    let draws = (rounds * 32) as f64;
    let chi2: f64 = counts
        .iter()
        .zip(&priorities)
        .map(|(&c, &p)| {
            let expected = draws * f64::from(p) / total;
            (c as f64 - expected).powi(2) / expected
        })
        .sum();
    assert!(chi2 < 27.9, "chi-square {chi2}, counts {counts:?}");
}

#[test]
fn alpha_zero_is_uniform() {
    let mut replay = Replay::new(6, 1, prioritized(0.0, 0.5));
    for i in 0..6 {
        replay.push(&[i as f32], 0, 0.0, &[0.0], false, 1);
    }
    replay.update_priorities(&[0, 1, 2, 3, 4, 5], &[0.01, 5.0, 0.2, 100.0, 3.0, 0.5]);
    let tree = replay.tree().unwrap();
    for i in 0..6 {
        assert_eq!(tree.get(i), 1.0);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut batch = Batch::new(6, 1);
    replay.sample(&mut rng, &mut batch);
    assert!(batch.weights.iter().all(|&w| w == 1.0));
}

#[test]
fn importance_weights_follow_eq_13_before_and_after_the_buffer_wraps() {
    let beta = 0.4;
    let mut replay = Replay::new(4, 1, prioritized(1.0, beta));
    // Before the buffer is full: 2 of 4 slots filled.
    replay.push(&[0.0], 0, 0.0, &[0.0], false, 1);
    replay.push(&[1.0], 0, 0.0, &[0.0], false, 1);
    replay.update_priorities(&[0, 1], &[1.0, 4.0]);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut batch = Batch::new(2, 1);
    replay.sample(&mut rng, &mut batch);
    let check = |batch: &Batch, p: &dyn Fn(usize) -> f64, p_min: f64| {
        for (&i, &w) in batch.indices.iter().zip(&batch.weights) {
            let want = (p(i) / p_min).powf(-beta);
            assert!((f64::from(w) - want).abs() < 1e-6, "slot {i}: weight {w}, want {want}");
        }
    };
    check(&batch, &|i| [1.0, 4.0][i], 1.0);
    // The largest weight is 1, at the smallest priority, also with empty slots present.
    assert!(batch.weights.iter().all(|&w| w <= 1.0 + 1e-6));

    // Fill and wrap: slots 0 and 1 are overwritten by new transitions at the max priority.
    for k in 0..4 {
        replay.push(&[k as f32], 0, 0.0, &[0.0], false, 1);
    }
    replay.update_priorities(&[0, 1, 2, 3], &[2.0, 8.0, 0.5, 1.0]);
    let mut batch = Batch::new(4, 1);
    replay.sample(&mut rng, &mut batch);
    check(&batch, &|i| [2.0, 8.0, 0.5, 1.0][i], 0.5);
    // Stratified: with 4 draws over 4 segments, the largest priority is always drawn.
    assert!(batch.indices.contains(&1));
}

#[test]
fn at_beta_one_the_weight_is_the_exact_reciprocal() {
    let mut replay = Replay::new(2, 1, prioritized(1.0, 1.0));
    for k in 0..2 {
        replay.push(&[k as f32], 0, 0.0, &[0.0], false, 1);
    }
    // A ratio whose f32 reciprocal and `powf(ratio, -1)` round differently (glibc).
    let ratio = 1.0019627f32;
    replay.update_priorities(&[0, 1], &[1.0, ratio]);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut batch = Batch::new(2, 1);
    replay.sample(&mut rng, &mut batch);
    let tree = replay.tree().unwrap();
    for (&i, &w) in batch.indices.iter().zip(&batch.weights) {
        let r = (tree.get(i) / tree.min()) as f32;
        assert_eq!(w, 1.0 / r, "slot {i}");
    }
    // Stratified over two equal segments: both slots are drawn.
    assert_eq!(batch.indices, [0, 1]);
}

#[test]
fn priorities_are_clipped_then_raised_to_alpha() {
    let sampling = Sampling::Prioritized {
        alpha: 0.6,
        beta: 0.4,
        beta_increment: 0.25,
        eps: 0.01,
        clip: Some(1.0),
    };
    let mut replay = Replay::new(2, 1, sampling);
    replay.push(&[0.0], 0, 0.0, &[0.0], false, 1);
    replay.push(&[1.0], 0, 0.0, &[0.0], false, 1);
    replay.update_priorities(&[0, 1], &[5.0, -0.5]);
    let tree = replay.tree().unwrap();
    // Priorities are computed in f32.
    assert!((tree.get(0) - 1.01f64.powf(0.6)).abs() < 1e-6);
    assert!((tree.get(1) - 0.51f64.powf(0.6)).abs() < 1e-7);
    // beta anneals per sampled batch and stops at 1.
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut batch = Batch::new(2, 1);
    for want in [0.65, 0.9, 1.0, 1.0] {
        replay.sample(&mut rng, &mut batch);
        assert!((replay.beta().unwrap() - want).abs() < 1e-12);
    }
}

#[test]
fn uniform_storage_wraps_and_keeps_transitions_whole() {
    let mut replay = Replay::new(3, 2, Sampling::Uniform);
    for k in 0..5 {
        replay.push(
            &[k as f32, -(k as f32)],
            k % 2,
            k as f64,
            &[k as f32 + 0.5, 0.0],
            k == 4,
            1,
        );
    }
    assert_eq!(replay.len(), 3);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut batch = Batch::new(64, 2);
    replay.sample(&mut rng, &mut batch);
    for i in 0..64 {
        let k = batch.observations[2 * i];
        assert!((2.0..=4.0).contains(&k), "transition {k} should have been overwritten");
        assert_eq!(batch.observations[2 * i + 1], -k);
        assert_eq!(batch.next_observations[2 * i], k + 0.5);
        assert_eq!(batch.rewards[i], k);
        assert_eq!(batch.actions[i], k as usize % 2);
        assert_eq!(batch.terminated[i], k == 4.0);
    }
}
