//! The paper's Definition 1: convergence rate and convergence stability.

use serde::{Deserialize, Serialize};

/// Which side of the threshold counts as converged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// Rewards: the rolling mean must be at least M.
    AtLeast,
    /// Step counts: the rolling mean must be at most M.
    AtMost,
}

/// The convergence condition of Definition 1: the mean score over the last `window` (N)
/// episodes meets `threshold` (M).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Convergence {
    pub window: usize,
    pub threshold: f64,
    pub direction: Direction,
}

impl Convergence {
    fn meets(&self, mean: f64) -> bool {
        match self.direction {
            Direction::AtLeast => mean >= self.threshold,
            Direction::AtMost => mean <= self.threshold,
        }
    }
}

/// `m_e`, the mean of the last `window` scores, for e = window..=E (index 0 is e = window).
pub fn rolling_mean(scores: &[f64], window: usize) -> Vec<f64> {
    if window == 0 || scores.len() < window {
        return Vec::new();
    }
    // Each mean summed afresh (not a running sum): the criterion compares with M, and a
    // drifting running sum could flip a comparison at the boundary.
    (0..=scores.len() - window)
        .map(|k| scores[k..k + window].iter().sum::<f64>() / window as f64)
        .collect()
}

/// What Definition 1 says of one run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ConvergenceReport {
    /// The convergence rate: the first episode (1-based) whose rolling mean meets M; `None`
    /// if the run never converged.
    pub convergence_episode: Option<usize>,
    /// The convergence stability: population standard deviation of the rolling mean from
    /// the convergence episode to the end.
    pub convergence_stability: Option<f64>,
    /// Mean and population standard deviation of the raw scores over the same range.
    pub score_mean_after: Option<f64>,
    pub score_std_after: Option<f64>,
}

fn mean_std(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    (mean, var.sqrt())
}

pub fn convergence(scores: &[f64], criterion: &Convergence) -> ConvergenceReport {
    let means = rolling_mean(scores, criterion.window);
    let Some(k) = means.iter().position(|&m| criterion.meets(m)) else {
        return ConvergenceReport {
            convergence_episode: None,
            convergence_stability: None,
            score_mean_after: None,
            score_std_after: None,
        };
    };
    let episode = k + criterion.window; // 1-based episode of means[k]
    let (_, stability) = mean_std(&means[k..]);
    let (mean_after, std_after) = mean_std(&scores[episode - 1..]);
    ConvergenceReport {
        convergence_episode: Some(episode),
        convergence_stability: Some(stability),
        score_mean_after: Some(mean_after),
        score_std_after: Some(std_after),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const AT_LEAST: Convergence = Convergence {
        window: 3,
        threshold: 10.0,
        direction: Direction::AtLeast,
    };

    #[test]
    fn never_converging() {
        let r = convergence(&[1.0, 2.0, 3.0, 9.0, 9.0], &AT_LEAST);
        assert_eq!(r.convergence_episode, None);
        assert_eq!(r.convergence_stability, None);
        // Fewer episodes than the window: no rolling mean, no convergence.
        assert_eq!(convergence(&[50.0, 50.0], &AT_LEAST).convergence_episode, None);
    }

    #[test]
    fn converging_at_exactly_the_window() {
        let r = convergence(&[10.0, 10.0, 10.0, 4.0], &AT_LEAST);
        assert_eq!(r.convergence_episode, Some(3));
        // m_3 = 10, m_4 = 8: population std 1.
        assert!((r.convergence_stability.unwrap() - 1.0).abs() < 1e-12);
        // Raw scores from episode 3: 10, 4 -> mean 7, std 3.
        assert_eq!(r.score_mean_after, Some(7.0));
        assert_eq!(r.score_std_after, Some(3.0));
    }

    #[test]
    fn the_at_most_direction_for_step_counts() {
        let c = Convergence {
            window: 2,
            threshold: 320.0,
            direction: Direction::AtMost,
        };
        let r = convergence(&[2000.0, 900.0, 400.0, 240.0, 300.0], &c);
        // Means: 1450, 650, 320, 270 -> the first at most 320 is m_4.
        assert_eq!(r.convergence_episode, Some(4));
    }

    #[test]
    fn a_constant_series_has_zero_stability() {
        let r = convergence(&[12.0; 10], &AT_LEAST);
        assert_eq!(r.convergence_episode, Some(3));
        assert_eq!(r.convergence_stability, Some(0.0));
        assert_eq!(r.score_std_after, Some(0.0));
    }
}
