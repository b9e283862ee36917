use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;

/// An independent f64 forward pass over the same parameter layout.
fn reference_q(net: &QNetwork, params: &[f64], x: &[f64]) -> Vec<f64> {
    let linear = |l: &Layer, x: &[f64], relu: bool| -> Vec<f64> {
        (0..l.output)
            .map(|o| {
                let mut y = params[l.b + o];
                for i in 0..l.input {
                    y += x[i] * params[l.w + i * l.output + o];
                }
                if relu { y.max(0.0) } else { y }
            })
            .collect()
    };
    let mut h = x.to_vec();
    for l in &net.trunk {
        h = linear(l, &h, true);
    }
    match &net.value {
        None => linear(&net.head, &h, false),
        Some(v) => {
            // Per quantile j (1 for a plain Q-net): V_j + A_aj - mean_a A_aj.
            let k = net.quantiles();
            let value = linear(v, &h, false);
            let a = linear(&net.head, &h, false);
            let actions = a.len() / k;
            let mean: Vec<f64> = (0..k)
                .map(|j| (0..actions).map(|b| a[b * k + j]).sum::<f64>() / actions as f64)
                .collect();
            (0..a.len()).map(|i| value[i % k] + a[i] - mean[i % k]).collect()
        }
    }
}

fn check_gradient(spec: NetSpec, batch: usize, seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let net = QNetwork::new(spec.clone());
    let params = net.init_params(&mut rng);
    let x: Vec<f32> = (0..batch * spec.input).map(|_| rng.random_range(-1.0..1.0)).collect();
    let actions: Vec<usize> = (0..batch).map(|_| rng.random_range(0..spec.outputs)).collect();
    let (k, width) = (net.quantiles(), net.head_width());
    let coef: Vec<f32> = (0..batch * k).map(|_| rng.random_range(-1.0..1.0)).collect();
    // Loss = sum_b sum_j coef_bj * theta_j(x_b)[a_b]: the taken action's outputs only, as in
    // the TD and quantile losses.
    let mut d_q = vec![0.0f32; batch * width];
    for b in 0..batch {
        for j in 0..k {
            d_q[b * width + actions[b] * k + j] = coef[b * k + j];
        }
    }
    let mut ws = net.workspace(batch);
    let mut grads = vec![0.0f32; net.num_params()];
    let _ = net.forward(&params, &x, batch, &mut ws);
    net.backward(&params, batch, &d_q, &mut ws, &mut grads);

    let x64: Vec<f64> = x.iter().map(|&v| f64::from(v)).collect();
    let loss = |p: &[f64]| -> f64 {
        (0..batch)
            .map(|b| {
                let q = reference_q(&net, p, &x64[b * spec.input..(b + 1) * spec.input]);
                (0..k)
                    .map(|j| f64::from(coef[b * k + j]) * q[actions[b] * k + j])
                    .sum::<f64>()
            })
            .sum()
    };
    let mut p64: Vec<f64> = params.iter().map(|&v| f64::from(v)).collect();
    let h = 1e-6;
    for i in 0..net.num_params() {
        let orig = p64[i];
        p64[i] = orig + h;
        let up = loss(&p64);
        p64[i] = orig - h;
        let down = loss(&p64);
        p64[i] = orig;
        let numeric = (up - down) / (2.0 * h);
        let analytic = f64::from(grads[i]);
        assert!(
            (numeric - analytic).abs() <= 1e-4 + 1e-3 * numeric.abs(),
            "{spec:?} param {i}: numeric {numeric} analytic {analytic}"
        );
    }
    // The f32 forward agrees with the f64 reference too.
    let q = net.forward(&params, &x, batch, &mut ws).to_vec();
    for b in 0..batch {
        let r = reference_q(&net, &p64, &x64[b * spec.input..(b + 1) * spec.input]);
        for a in 0..width {
            assert!((f64::from(q[b * width + a]) - r[a]).abs() < 1e-5);
        }
    }
}

#[test]
fn gradients_match_finite_differences_plain_and_dueling() {
    let shapes = [
        (4, vec![20], 2),
        (2, vec![50], 3),
        (2, vec![20], 4),
        (10, vec![16, 8], 4),
        (3, vec![], 2),
    ];
    for (k, (input, hidden, outputs)) in shapes.into_iter().enumerate() {
        for dueling in [false, true] {
            for quantiles in [1, 3] {
                let spec = NetSpec {
                    input,
                    hidden: hidden.clone(),
                    outputs,
                    dueling,
                    quantiles,
                };
                check_gradient(spec, 5, k as u64);
            }
        }
    }
}

#[test]
fn q_values_are_each_actions_quantile_mean() {
    let net = QNetwork::new(NetSpec {
        input: 3,
        hidden: vec![8],
        outputs: 2,
        dueling: true,
        quantiles: 4,
    });
    let params = net.init_params(&mut ChaCha8Rng::seed_from_u64(5));
    let x = [0.3, -0.2, 0.9, /**/ -0.5, 0.1, 0.4];
    let mut ws = net.workspace(2);
    let theta = net.forward(&params, &x, 2, &mut ws).to_vec();
    assert_eq!(theta.len(), 2 * 2 * 4);
    let q = net.q_values(&params, &x, 2, &mut ws).to_vec();
    for s in 0..2 {
        for a in 0..2 {
            let row = &theta[s * 8 + a * 4..s * 8 + a * 4 + 4];
            let want = (row[0] + row[1] + row[2] + row[3]) / 4.0;
            assert_eq!(q[s * 2 + a], want);
        }
    }
    // The dueling head centres the advantages per quantile: the quantiles averaged over the
    // actions are the value stream's.
    for j in 0..4 {
        let mean = (theta[j] + theta[4 + j]) / 2.0;
        assert!(
            (mean - ws.value[j * 2]).abs() < 1e-6,
            "quantile {j}: {mean} vs {}",
            ws.value[j * 2]
        );
    }
}

#[test]
fn dueling_head_is_mean_centred() {
    let spec = NetSpec {
        input: 3,
        hidden: vec![8],
        outputs: 4,
        dueling: true,
        quantiles: 1,
    };
    let net = QNetwork::new(spec);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let params = net.init_params(&mut rng);
    let mut ws = net.workspace(1);
    let x = [0.3, -0.2, 0.9];
    let q = net.forward(&params, &x, 1, &mut ws).to_vec();
    // mean_a Q = V exactly when the advantages are centred.
    let mean_q = q.iter().sum::<f32>() / 4.0;
    assert!((mean_q - ws.value[0]).abs() < 1e-6, "{mean_q} vs {}", ws.value[0]);
    let mean_a = ws.advantage[..4].iter().sum::<f32>() / 4.0;
    for a in 0..4 {
        assert!((q[a] - (ws.value[0] + ws.advantage[a] - mean_a)).abs() < 1e-6);
    }
}

#[test]
fn save_then_load_gives_identical_q_values() {
    for (dueling, quantiles) in [(false, 1), (true, 1), (true, 5)] {
        let spec = NetSpec {
            input: 10,
            hidden: vec![32, 16],
            outputs: 4,
            dueling,
            quantiles,
        };
        let net = QNetwork::new(spec.clone());
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let params = net.init_params(&mut rng);
        let bytes = save_safetensors(&net, &params, &[("env", "maze".into())]).unwrap();
        // Deterministic bytes: the same model saves to the same file.
        assert!(bytes == save_safetensors(&net, &params, &[("env", "maze".into())]).unwrap());
        let (loaded, loaded_params, meta) = load_safetensors(&bytes, "m.safetensors".as_ref()).unwrap();
        assert_eq!(loaded.spec(), &spec);
        assert_eq!(meta["env"], "maze");
        assert_eq!(loaded_params, params);
        let x: Vec<f32> = (0..30).map(|i| (i as f32 * 0.37).sin()).collect();
        let mut ws = net.workspace(3);
        let a = net.forward(&params, &x, 3, &mut ws).to_vec();
        let b = loaded.forward(&loaded_params, &x, 3, &mut ws).to_vec();
        assert_eq!(a, b);
        assert_eq!(a.len(), 3 * 4 * quantiles);
        // An ordinary net's file says nothing of quantiles (the files before them stay valid).
        let header = String::from_utf8_lossy(&bytes).to_string();
        assert_eq!(header.contains("quantiles"), quantiles > 1, "{header}");
        // A truncated file is an error, not a panic.
        let err = load_safetensors(&bytes[..bytes.len() / 2], "m.safetensors".as_ref()).unwrap_err();
        assert!(err.to_string().contains("m.safetensors"), "{err}");
        assert!(load_safetensors(b"not a model at all", "x".as_ref()).is_err());
    }
}

#[test]
fn rmsprop_follows_keras_semantics() {
    let mut opt = Optimizer::new(OptimizerConfig::Rmsprop { rho: 0.9, eps: 1e-7 }, 0.01, 1);
    let mut p = [1.0f32];
    opt.step(&mut p, &[0.5]);
    // ms = 0.1 * 0.25 = 0.025; p -= 0.01 * 0.5 / sqrt(0.025 + 1e-7)
    let want = 1.0 - 0.01 * 0.5 / (0.025f32 + 1e-7).sqrt();
    assert!((p[0] - want).abs() < 1e-7, "{} vs {want}", p[0]);
    let mut adam = Optimizer::new(
        OptimizerConfig::Adam {
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        },
        0.1,
        1,
    );
    let mut q = [0.0f32];
    adam.step(&mut q, &[2.0]);
    // The first bias-corrected Adam step is lr * sign(g).
    assert!((q[0] + 0.1).abs() < 1e-6, "{}", q[0]);
}

proptest::proptest! {
    /// Flushing tiny gradients and mean squares (against subnormal slowdowns) changes no
    /// weight: the same bits as the textbook update, and no subnormal mean square is left.
    #[test]
    fn rmsprop_flushing_changes_no_weight(
        p in 1e-6f32..10.0,
        negative in proptest::bool::ANY,
        g_exp in -45.0f32..1.0,
        ms_exp in -45.0f32..1.0,
        steps in 1usize..20,
    ) {
        let (rho, eps, lr) = (0.9f32, 1e-7f32, 0.01f32);
        let p = if negative { -p } else { p };
        let g = 10f32.powf(g_exp) * if negative { 1.0 } else { -1.0 };
        let mut opt = Optimizer::new(OptimizerConfig::Rmsprop { rho: 0.9, eps: 1e-7 }, lr, 1);
        opt.m[0] = 10f32.powf(ms_exp);
        let (mut ms, mut want) = (opt.m[0], p);
        let mut got = [p];
        for _ in 0..steps {
            ms = rho * ms + (1.0 - rho) * g * g;
            want -= lr * g / (ms + eps).sqrt();
            opt.step(&mut got, &[g]);
            proptest::prop_assert!(!opt.m[0].is_subnormal(), "mean square {}", opt.m[0]);
        }
        proptest::prop_assert_eq!(got[0].to_bits(), want.to_bits(), "{} vs {}", got[0], want);
    }
}

#[test]
fn gradient_clipping_bounds_the_norm() {
    let mut g = [3.0f32, 4.0];
    assert_eq!(clip_grad_norm(&mut g, 1.0), 5.0);
    assert!((g[0] - 0.6).abs() < 1e-6 && (g[1] - 0.8).abs() < 1e-6);
    let mut small = [0.1f32];
    clip_grad_norm(&mut small, 1.0);
    assert_eq!(small, [0.1]);
}

#[test]
fn one_observation_gives_the_same_bits_as_in_a_batch() {
    let spec = NetSpec {
        input: 6,
        hidden: vec![16, 8],
        outputs: 3,
        dueling: true,
        quantiles: 1,
    };
    let net = QNetwork::new(spec);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let params = net.init_params(&mut rng);
    let x: Vec<f32> = (0..24).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut ws = net.workspace(4);
    let batch = net.forward(&params, &x, 4, &mut ws).to_vec();
    for s in 0..4 {
        let one = net.forward(&params, &x[s * 6..(s + 1) * 6], 1, &mut ws).to_vec();
        assert_eq!(one, batch[s * 3..(s + 1) * 3].to_vec(), "sample {s}");
    }
}

/// The GEMM path and the loops agree on random shapes, odd sizes included, forward and
/// backward, within the bound of a sum of k products in f32: |gemm - loops| <= 2 k eps
/// sum |a_i b_i| (plus the bias, summed first by both).
#[test]
fn the_gemm_path_agrees_with_the_loops() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let eps = f32::EPSILON as f64;
    for case in 0..40 {
        let (n_in, n_out, batch) = if case < 4 {
            [(64, 128, 32), (128, 128, 32), (128, 4, 32), (33, 47, 7)][case]
        } else {
            (
                rng.random_range(1..200),
                rng.random_range(1..150),
                rng.random_range(2..41),
            )
        };
        let l = Layer {
            input: n_in,
            output: n_out,
            w: 0,
            b: n_in * n_out,
        };
        let params: Vec<f32> = (0..n_in * n_out + n_out).map(|_| rng.random_range(-1.0..1.0)).collect();
        let x: Vec<f32> = (0..n_in * batch).map(|_| rng.random_range(-1.0..1.0)).collect();
        let dy: Vec<f32> = (0..n_out * batch).map(|_| rng.random_range(-1.0..1.0)).collect();
        let w = &params[..n_in * n_out];
        let within = |got: f32, want: f32, k: usize, magnitude: f64, what: &str| {
            let bound = 2.0 * k as f64 * eps * magnitude + 1e-30;
            assert!(
                ((got - want) as f64).abs() <= bound,
                "{what} {n_in}x{n_out} batch {batch}: {got} vs {want}, bound {bound}"
            );
        };
        // Forward.
        let mut y = [vec![0.0; n_out * batch], vec![0.0; n_out * batch]];
        for (k, kernel) in [Kernel::Loops, Kernel::Gemm].into_iter().enumerate() {
            linear_forward_on(kernel, &x, batch, &l, &params, &mut y[k], false);
        }
        for o in 0..n_out {
            for s in 0..batch {
                let m: f64 = (0..n_in)
                    .map(|i| (x[i * batch + s] * w[i * n_out + o]).abs() as f64)
                    .sum();
                within(
                    y[1][o * batch + s],
                    y[0][o * batch + s],
                    n_in + 1,
                    m + params[l.b + o].abs() as f64,
                    "forward",
                );
            }
        }
        // Backward: dW, db and dX (accumulated onto a non-zero start, as the dueling head does).
        let mut grads = [vec![0.5; params.len()], vec![0.5; params.len()]];
        let mut dx = [vec![0.25; n_in * batch], vec![0.25; n_in * batch]];
        for (k, kernel) in [Kernel::Loops, Kernel::Gemm].into_iter().enumerate() {
            let (g, d) = (&mut grads[k], &mut dx[k]);
            linear_backward_on(kernel, &x, &dy, batch, &l, &params, g, Some(d), true);
        }
        for i in 0..n_in {
            for o in 0..n_out {
                let m: f64 = (0..batch)
                    .map(|s| (x[i * batch + s] * dy[o * batch + s]).abs() as f64)
                    .sum();
                within(
                    grads[1][i * n_out + o],
                    grads[0][i * n_out + o],
                    batch + 1,
                    m + 0.5,
                    "dW",
                );
            }
            for s in 0..batch {
                let m: f64 = (0..n_out)
                    .map(|o| (w[i * n_out + o] * dy[o * batch + s]).abs() as f64)
                    .sum();
                within(dx[1][i * batch + s], dx[0][i * batch + s], n_out + 1, m + 0.25, "dX");
            }
        }
        assert_eq!(grads[1][l.b..], grads[0][l.b..], "db is the same loop on both paths");
    }
}

#[test]
fn layers_pick_their_kernel_by_size() {
    let layer = |input, output| Layer {
        input,
        output,
        w: 0,
        b: 0,
    };
    // The paper's nets (at most 50 x 3) keep the loops; acting (batch 1) always does.
    for (i, o) in [(4, 20), (20, 2), (2, 50), (50, 3), (2, 20), (20, 4)] {
        assert_eq!(Kernel::for_layer(&layer(i, o), 32), Kernel::Loops);
    }
    assert_eq!(Kernel::for_layer(&layer(128, 128), 32), Kernel::Gemm);
    assert_eq!(Kernel::for_layer(&layer(128, 4), 32), Kernel::Gemm);
    assert_eq!(Kernel::for_layer(&layer(64, 4), 32), Kernel::Loops);
    assert_eq!(Kernel::for_layer(&layer(128, 128), 1), Kernel::Loops);
}
