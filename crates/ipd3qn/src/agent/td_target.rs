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

#[cfg(test)]
mod tests {
    use super::*;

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
