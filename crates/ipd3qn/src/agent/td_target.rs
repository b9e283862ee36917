use crate::nn::argmax;

/// TD targets `y = r + gamma^m * (1 - terminated) * Q_target(s', a*)`, where `a*` is the
/// argmax of the target net (DQN) or, given `q_next_online`, of the online net (Double-Q,
/// Eq. 6), and `m` the env steps the transition spans (`steps`: 1 for one-step targets; for
/// an n-step transition (Sutton and Barto 2018, Eq. 7.1) `r` is already the discounted sum
/// of its `m` rewards and `s'` the state `m` steps on). A truncated transition is stored as
/// not terminated, so it bootstraps.
#[allow(clippy::too_many_arguments)]
pub fn td_targets(
    rewards: &[f32],
    terminated: &[bool],
    steps: &[u16],
    q_next_target: &[f32],
    q_next_online: Option<&[f32]>,
    gamma: f32,
    num_actions: usize,
    out: &mut [f32],
) {
    let n = num_actions;
    for i in 0..rewards.len() {
        let target_row = &q_next_target[i * n..(i + 1) * n];
        let a_star = match q_next_online {
            Some(online) => argmax(&online[i * n..(i + 1) * n]),
            None => argmax(target_row),
        };
        let discount = match steps[i] {
            1 => gamma,
            m => gamma.powi(i32::from(m)),
        };
        let bootstrap = if terminated[i] {
            0.0
        } else {
            discount * target_row[a_star]
        };
        out[i] = rewards[i] + bootstrap;
    }
}

/// QR-DQN's target quantiles (Dabney et al. 2018, Algorithm 1):
/// `T theta_k = r + gamma^m (1 - terminated) theta'_k(s', a*)` for each of the `k` quantiles of the target net at `a*`,
/// the argmax of the quantile means of the online net (Double-Q) or, without it, of the
/// target net. `q_next_*` hold `actions x k` values per row, action-major; `out` gets `k`
/// per row.
#[allow(clippy::too_many_arguments)]
pub fn quantile_td_targets(
    rewards: &[f32],
    terminated: &[bool],
    steps: &[u16],
    q_next_target: &[f32],
    q_next_online: Option<&[f32]>,
    gamma: f32,
    num_actions: usize,
    k: usize,
    out: &mut [f32],
) {
    let width = num_actions * k;
    for i in 0..rewards.len() {
        let target_row = &q_next_target[i * width..(i + 1) * width];
        let chooser = q_next_online.map_or(target_row, |online| &online[i * width..(i + 1) * width]);
        // The argmax of the quantile means (the first on ties), as `nn::argmax` over
        // `nn::quantile_means` but without a buffer.
        let mean = |a: usize| chooser[a * k..(a + 1) * k].iter().sum::<f32>() / k as f32;
        let mut a_star = 0;
        for a in 1..num_actions {
            if mean(a) > mean(a_star) {
                a_star = a;
            }
        }
        let discount = gamma.powi(i32::from(steps[i]));
        let out_row = &mut out[i * k..(i + 1) * k];
        for (o, &theta) in out_row.iter_mut().zip(&target_row[a_star * k..(a_star + 1) * k]) {
            *o = if terminated[i] {
                rewards[i]
            } else {
                rewards[i] + discount * theta
            };
        }
    }
}

/// The quantile Huber loss of one transition (Dabney et al. 2018, Eq. 10, kappa = 1), summed
/// over the `k` online quantiles `theta` and averaged over the `k` target quantiles
/// `targets`: `sum_j mean_i |tau_j - 1{u_ij < 0}| L(u_ij)`, `u_ij = T_i - theta_j`, with the
/// quantile midpoints `tau_j = (2j + 1) / 2k` (0-based j) and `L` the Huber loss. Writes
/// the loss's derivative with respect to each `theta_j` into `d_theta`.
pub fn quantile_huber_loss(theta: &[f32], targets: &[f32], d_theta: &mut [f32]) -> f32 {
    let k = theta.len();
    let mut loss = 0.0f32;
    for (j, (&t, d)) in theta.iter().zip(d_theta.iter_mut()).enumerate() {
        let tau = (2 * j + 1) as f32 / (2 * k) as f32;
        let (mut lj, mut gj) = (0.0f32, 0.0f32);
        for &y in targets {
            let u = y - t;
            let weight = if u < 0.0 { 1.0 - tau } else { tau };
            let (huber, slope) = if u.abs() <= 1.0 {
                (0.5 * u * u, u)
            } else {
                (u.abs() - 0.5, u.signum())
            };
            lj += weight * huber;
            // d/dtheta of L(y - theta) is -L'(u).
            gj -= weight * slope;
        }
        loss += lj / targets.len() as f32;
        *d = gj / targets.len() as f32;
    }
    loss
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantile_huber_loss_on_hand_computed_values() {
        // Two quantiles, tau = 1/4 and 3/4; targets 0 and 3.
        // theta_0 = 1: u = -1 (weight 3/4, Huber 1/2) and u = 2 (weight 1/4, Huber 1.5):
        //   (3/8 + 3/8) / 2 = 0.375; slope: -(3/4 (-1) + 1/4 (1)) / 2 = 0.25.
        // theta_1 = 0.5: u = -0.5 (weight 1/4, Huber 1/8) and u = 2.5 (weight 3/4, Huber 2):
        //   (1/32 + 3/2) / 2 = 0.765625; slope: -(1/4 (-0.5) + 3/4 (1)) / 2 = -0.3125.
        let mut d = [0.0; 2];
        let loss = quantile_huber_loss(&[1.0, 0.5], &[0.0, 3.0], &mut d);
        assert_eq!(loss, 0.375 + 0.765625);
        assert_eq!(d, [0.25, -0.3125]);
        // Every quantile at the one target: no loss, no gradient.
        let loss = quantile_huber_loss(&[2.0, 2.0, 2.0], &[2.0, 2.0, 2.0], &mut [9.0; 3]);
        assert_eq!(loss, 0.0);
    }

    #[test]
    fn quantile_huber_loss_gradient_matches_finite_differences() {
        let theta = [0.3f32, -1.7, 2.2, 0.9];
        let targets = [1.0f32, -0.4, 3.5, 0.95];
        let mut d = [0.0; 4];
        quantile_huber_loss(&theta, &targets, &mut d);
        for j in 0..4 {
            let h = 1e-3;
            let (mut up, mut down) = (theta, theta);
            up[j] += h;
            down[j] -= h;
            let numeric = (quantile_huber_loss(&up, &targets, &mut [0.0; 4])
                - quantile_huber_loss(&down, &targets, &mut [0.0; 4]))
                / (2.0 * h);
            assert!((numeric - d[j]).abs() < 1e-3, "quantile {j}: {numeric} vs {}", d[j]);
        }
    }

    #[test]
    fn quantile_targets_take_the_action_of_the_best_quantile_mean() {
        // Two actions x two quantiles per row. Row 0: the target net's means are 1.5 and 2.5
        // (DQN picks action 1); the online net's 4 and 0 (Double-Q picks action 0). Row 1 is
        // terminated: the reward alone, in every quantile.
        let q_target = [1.0, 2.0, 0.0, 5.0, /**/ 9.0, 9.0, 9.0, 9.0];
        let q_online = [3.0, 5.0, 0.0, 0.0, /**/ 0.0, 0.0, 0.0, 0.0];
        let mut out = [0.0; 4];
        let (r, done, steps) = ([1.0, -1.0], [false, true], [1, 1]);
        quantile_td_targets(&r, &done, &steps, &q_target, None, 0.5, 2, 2, &mut out);
        assert_eq!(out, [1.0, 3.5, -1.0, -1.0]);
        quantile_td_targets(&r, &done, &steps, &q_target, Some(&q_online), 0.5, 2, 2, &mut out);
        assert_eq!(out, [1.5, 2.0, -1.0, -1.0]);
        // A 3-step transition bootstraps with gamma^3.
        quantile_td_targets(&[0.0], &[false], &[3], &q_target[..4], None, 0.5, 2, 2, &mut out[..2]);
        assert_eq!(&out[..2], &[0.0, 0.625]);
    }

    #[test]
    fn dqn_and_double_q_targets_on_hand_made_tables() {
        let rewards = [1.0, 0.5, -1.0];
        let terminated = [false, false, true];
        // Rows: Q_target(s', .) over 3 actions.
        let q_target = [2.0, 5.0, 3.0, /**/ 4.0, 1.0, 0.0, /**/ 9.0, 9.0, 9.0];
        let q_online = [0.0, 0.0, 7.0, /**/ 0.0, 6.0, 0.0, /**/ 9.0, 0.0, 0.0];
        let mut out = [0.0; 3];
        td_targets(&rewards, &terminated, &[1; 3], &q_target, None, 0.9, 3, &mut out);
        // DQN: max of the target row.
        assert_eq!(out, [1.0 + 0.9 * 5.0, 0.5 + 0.9 * 4.0, -1.0]);
        td_targets(
            &rewards,
            &terminated,
            &[1; 3],
            &q_target,
            Some(&q_online),
            0.9,
            3,
            &mut out,
        );
        // Double: the online net picks action 2 and 1; the target net values them.
        assert_eq!(out, [1.0 + 0.9 * 3.0, 0.5 + 0.9 * 1.0, -1.0]);
    }

    #[test]
    fn terminal_transitions_do_not_bootstrap() {
        let mut out = [0.0; 2];
        td_targets(
            &[0.0, 0.0],
            &[true, false],
            &[1, 1],
            &[100.0, 100.0, 100.0, 100.0],
            None,
            0.99,
            2,
            &mut out,
        );
        assert_eq!(out, [0.0, 99.0]);
    }

    #[test]
    fn an_n_step_transition_bootstraps_with_gamma_to_the_steps_it_spans() {
        // Three steps with rewards 1, 2, 3 at gamma 0.5: r = 1 + 0.5 2 + 0.25 3 = 2.75, and
        // the bootstrap 0.125 max Q(s_3) = 0.125 * 8 = 1. A two-step transition cut by the
        // time limit bootstraps with 0.25; a terminated one not at all.
        let mut out = [0.0; 3];
        td_targets(
            &[2.75, 2.0, 2.0],
            &[false, false, true],
            &[3, 2, 2],
            &[8.0, 1.0, /**/ 4.0, 0.0, /**/ 5.0, 5.0],
            None,
            0.5,
            2,
            &mut out,
        );
        assert_eq!(out, [3.75, 3.0, 2.0]);
    }
}
