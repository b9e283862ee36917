//! The paper's Definition 1: convergence rate and convergence stability.

use serde::{Deserialize, Serialize};

/// Which side of the threshold counts as converged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// Rewards: the rolling mean must be at least M.
    AtLeast,
    /// Step counts: the rolling mean must be at most M.
    AtMost,
}

/// The convergence condition of Definition 1: the mean score over the last `window` (N)
/// episodes meets `threshold` (M).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Convergence {
    /// Definition 1's N: the rolling window of episodes whose mean score is compared with M.
    pub window: usize,
    /// Definition 1's M: the score the rolling mean must reach (or stay under).
    pub threshold: f64,
    /// Whether the mean must be at least M (rewards) or at most M (steps, MountainCar).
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

/// The window of greedy evaluations (one every `eval_every` training episodes) that spans
/// about as many training episodes as Definition 1's N: `round(N / eval_every)`, at least 1.
pub fn greedy_window(window: usize, eval_every: usize) -> usize {
    if eval_every == 0 {
        return window;
    }
    ((window as f64 / eval_every as f64).round() as usize).max(1)
}

/// Definition 1 on the greedy policy: the rolling mean over [`greedy_window`] evaluations
/// must meet the same M.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GreedyReport {
    /// Evaluations in the window, and the training episodes between evaluations.
    pub window_evals: usize,
    pub eval_every: usize,
    /// The training episode after which the window's mean first met M.
    pub convergence_episode: Option<usize>,
    /// Population std of the rolling mean of the evaluations from there to the end.
    pub convergence_stability: Option<f64>,
    /// Mean of the last window's evaluation scores.
    pub final_mean_score: Option<f64>,
}

/// `evals` are `(training episode, mean greedy score)`, in order.
pub fn greedy_convergence(evals: &[(usize, f64)], criterion: &Convergence, eval_every: usize) -> GreedyReport {
    let window = greedy_window(criterion.window, eval_every);
    let scores: Vec<f64> = evals.iter().map(|e| e.1).collect();
    let c = Convergence { window, ..*criterion };
    let r = convergence(&scores, &c);
    let tail = &scores[scores.len().saturating_sub(window)..];
    GreedyReport {
        window_evals: window,
        eval_every,
        convergence_episode: r.convergence_episode.map(|k| evals[k - 1].0),
        convergence_stability: r.convergence_stability,
        final_mean_score: (!tail.is_empty()).then(|| mean(tail)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn greedy_convergence_reads_evaluations_in_training_episodes() {
        assert_eq!(greedy_window(50, 5), 10);
        assert_eq!(greedy_window(45, 20), 2);
        assert_eq!(greedy_window(100, 20), 5);
        assert_eq!(greedy_window(3, 20), 1);
        let c = Convergence {
            window: 10,
            threshold: 70.0,
            direction: Direction::AtLeast,
        };
        // Evaluations every 5 episodes, a window of 2: 0, 100, 100, 0 -> means 50, 100, 50.
        let evals = [(5, 0.0), (10, 100.0), (15, 100.0), (20, 0.0)];
        let r = greedy_convergence(&evals, &c, 5);
        assert_eq!(r.window_evals, 2);
        assert_eq!(r.convergence_episode, Some(15));
        assert_eq!(r.convergence_stability, Some(25.0));
        assert_eq!(r.final_mean_score, Some(50.0));
        let never = greedy_convergence(&[(5, 0.0), (10, 60.0)], &c, 5);
        assert_eq!((never.convergence_episode, never.convergence_stability), (None, None));
    }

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

/// The fewest values a bootstrap interval is computed over: a resample of 1-4 values is not
/// an interval worth printing (over one value it is that value, twice).
pub const MIN_INTERVAL_N: usize = 5;

/// A location estimate across seeds with its bootstrap 95% confidence interval (`None` over
/// fewer than [`MIN_INTERVAL_N`] values).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    pub n: usize,
    pub mean: f64,
    pub ci_low: Option<f64>,
    pub ci_high: Option<f64>,
    pub median: f64,
    /// Interquartile mean: the mean of the middle 50% (Agarwal et al., 2021), robust to a
    /// few outlying seeds and less noisy than the median.
    pub iqm: f64,
}

pub fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// The interquartile mean, with fractional weights at the quartile boundaries so that it is
/// defined for any n (for n < 4 it is a weighted middle).
pub fn iqm(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len() as f64;
    if v.is_empty() {
        return f64::NAN;
    }
    let (lo, hi) = (0.25 * n, 0.75 * n);
    let mut sum = 0.0;
    for (i, x) in v.iter().enumerate() {
        // The overlap of [i, i+1) with [lo, hi).
        let w = ((i + 1) as f64).min(hi) - (i as f64).max(lo);
        if w > 0.0 {
            sum += w * x;
        }
    }
    sum / (hi - lo)
}

pub fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

/// Percentile bootstrap of `statistic` over resamples of `values` (deterministic: a fixed
/// ChaCha8 stream, so reports are reproducible).
pub fn bootstrap_ci(values: &[f64], resamples: usize, statistic: impl Fn(&[f64]) -> f64) -> (f64, f64) {
    use rand::{Rng, SeedableRng};
    if values.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x1bd3);
    let mut sample = vec![0.0; values.len()];
    let mut stats: Vec<f64> = (0..resamples)
        .map(|_| {
            for s in sample.iter_mut() {
                *s = values[rng.random_range(0..values.len())];
            }
            statistic(&sample)
        })
        .collect();
    stats.sort_by(f64::total_cmp);
    let at = |q: f64| stats[((q * (resamples - 1) as f64).round() as usize).min(resamples - 1)];
    (at(0.025), at(0.975))
}

pub fn estimate(values: &[f64]) -> Estimate {
    let ci = (values.len() >= MIN_INTERVAL_N).then(|| bootstrap_ci(values, 2000, mean));
    Estimate {
        n: values.len(),
        mean: mean(values),
        ci_low: ci.map(|c| c.0),
        ci_high: ci.map(|c| c.1),
        median: median(values),
        iqm: iqm(values),
    }
}

/// `100 * (1 - mean(a) / mean(b))`: by how many percent `a`'s mean is lower than `b`'s, with a
/// bootstrap 95% interval resampling each group independently (`None` when either group has
/// fewer than [`MIN_INTERVAL_N`] values).
pub fn percent_lower(a: &[f64], b: &[f64]) -> (Option<f64>, Option<(f64, f64)>) {
    use rand::{Rng, SeedableRng};
    // Relative to a baseline mean of 0 there is no percentage (it would print inf or NaN).
    if mean(b) == 0.0 || !mean(b).is_finite() {
        return (None, None);
    }
    let point = Some(100.0 * (1.0 - mean(a) / mean(b)));
    if a.len() < MIN_INTERVAL_N || b.len() < MIN_INTERVAL_N {
        return (point, None);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x5ab1e);
    let resamples = 2000;
    let mut stats: Vec<f64> = (0..resamples)
        .map(|_| {
            let ma = (0..a.len()).map(|_| a[rng.random_range(0..a.len())]).sum::<f64>() / a.len() as f64;
            let mb = (0..b.len()).map(|_| b[rng.random_range(0..b.len())]).sum::<f64>() / b.len() as f64;
            100.0 * (1.0 - ma / mb)
        })
        .collect();
    // A resample whose baseline mean is 0 has no percentage either; the interval is over the
    // others, and undefined when they are fewer than all but 5%.
    stats.retain(|x| x.is_finite());
    if stats.len() < resamples * 95 / 100 {
        return (point, None);
    }
    stats.sort_by(f64::total_cmp);
    let at = |q: f64| stats[(q * (stats.len() - 1) as f64).round() as usize];
    (point, Some((at(0.025), at(0.975))))
}

/// The Mann-Whitney U test of `a` against `b`: `(U_a, two-sided p)`, by the normal
/// approximation with tie correction and continuity correction. `U_a` counts the pairs where
/// `a` is larger (ties count one half).
pub fn mann_whitney_u(a: &[f64], b: &[f64]) -> (f64, f64) {
    let (n1, n2) = (a.len() as f64, b.len() as f64);
    if a.is_empty() || b.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mut all: Vec<(f64, bool)> = a
        .iter()
        .map(|&x| (x, true))
        .chain(b.iter().map(|&x| (x, false)))
        .collect();
    all.sort_by(|x, y| x.0.total_cmp(&y.0));
    let n = all.len();
    let mut ranks = vec![0.0; n];
    let mut tie_term = 0.0;
    let mut i = 0;
    while i < n {
        let mut j = i;
        while j + 1 < n && all[j + 1].0 == all[i].0 {
            j += 1;
        }
        let rank = (i + j) as f64 / 2.0 + 1.0;
        for r in &mut ranks[i..=j] {
            *r = rank;
        }
        let t = (j - i + 1) as f64;
        tie_term += t * t * t - t;
        i = j + 1;
    }
    let r1: f64 = all.iter().zip(&ranks).filter(|(x, _)| x.1).map(|(_, r)| r).sum();
    let u1 = r1 - n1 * (n1 + 1.0) / 2.0;
    let mu = n1 * n2 / 2.0;
    let nn = n1 + n2;
    let sigma = (n1 * n2 / 12.0 * ((nn + 1.0) - tie_term / (nn * (nn - 1.0)))).sqrt();
    if sigma == 0.0 {
        return (u1, 1.0);
    }
    let z = ((u1 - mu).abs() - 0.5).max(0.0) / sigma;
    (u1, (2.0 * normal_sf(z)).min(1.0))
}

/// The standard normal survival function `P(Z > z)`, via `erfc` (W. J. Cody's rational
/// approximation as in Numerical Recipes' `erfcc`, relative error below 1.2e-7).
pub fn normal_sf(z: f64) -> f64 {
    0.5 * erfc(z / std::f64::consts::SQRT_2)
}

fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let poly = -z * z - 1.265_512_23
        + t * (1.000_023_68
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_203_98 + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77))))))));
    let r = t * poly.exp();
    if x >= 0.0 { r } else { 2.0 - r }
}

#[cfg(test)]
mod across_seed_tests {
    use super::*;

    #[test]
    fn median_and_iqm() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        // IQM of 1..=8: the middle four, 3..=6.
        assert_eq!(iqm(&[8.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]), 4.5);
        // One seed: everything is that seed, and there is no interval.
        let e = estimate(&[7.0]);
        assert_eq!(
            (e.mean, e.median, e.iqm, e.ci_low, e.ci_high),
            (7.0, 7.0, 7.0, None, None)
        );
        // Four values: still no interval; five: one.
        assert_eq!(estimate(&[1.0, 2.0, 3.0, 4.0]).ci_low, None);
        let e = estimate(&[1.0, 2.0, 3.0, 4.0, 5.0]);
        assert!(e.ci_low.unwrap() < 3.0 && 3.0 < e.ci_high.unwrap());
    }

    #[test]
    fn bootstrap_interval_covers_the_mean_and_shrinks_with_n() {
        let small: Vec<f64> = (0..10).map(|i| i as f64).collect();
        let large: Vec<f64> = (0..1000).map(|i| (i % 10) as f64).collect();
        let (a, b) = bootstrap_ci(&small, 2000, mean);
        let (c, d) = bootstrap_ci(&large, 2000, mean);
        assert!(a < 4.5 && 4.5 < b);
        assert!(c < 4.5 && 4.5 < d);
        assert!(d - c < (b - a) / 5.0);
    }

    #[test]
    fn mann_whitney_against_known_values() {
        // Fully separated groups of 5: U = 0 or 25; exact two-sided p = 2/252 = 0.0079, the
        // normal approximation with continuity correction gives about 0.012.
        let (u, p) = mann_whitney_u(&[1.0, 2.0, 3.0, 4.0, 5.0], &[6.0, 7.0, 8.0, 9.0, 10.0]);
        assert_eq!(u, 0.0);
        assert!((p - 0.01219).abs() < 5e-4, "{p}");
        let (u, p) = mann_whitney_u(&[1.0, 2.0, 3.0], &[1.0, 2.0, 3.0]);
        assert_eq!(u, 4.5);
        assert!(p > 0.99);
        assert!((normal_sf(1.959964) - 0.025).abs() < 1e-6);
    }

    #[test]
    fn percent_lower_is_relative_to_the_baseline() {
        assert_eq!(percent_lower(&[1.0; 5], &[4.0; 5]), (Some(75.0), Some((75.0, 75.0))));
        // One value against three: a point, no interval.
        assert_eq!(percent_lower(&[1.0], &[4.0, 4.0, 4.0]), (Some(75.0), None));
        // A baseline whose stability std is 0: undefined, not -inf or NaN.
        assert_eq!(percent_lower(&[1.0; 5], &[0.0; 5]), (None, None));
        assert_eq!(percent_lower(&[0.0; 5], &[0.0; 5]), (None, None));
    }
}
