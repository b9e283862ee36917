//! The five verdicts a claim can get, and the rules that give them, defined once so that
//! every table and report says the same thing by the same word.

use serde::{Deserialize, Serialize};

use super::{Definition1, PairTest};
use crate::metrics::MIN_INTERVAL_N;

/// The significance level of every test behind a verdict.
pub const ALPHA: f64 = 0.05;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The direction holds and is significant (the 95% interval excludes 0, or p < 0.05).
    Confirmed,
    /// The direction holds but is not significant.
    Mixed,
    /// The direction does not hold and the opposite is not significant.
    NotConfirmed,
    /// The opposite direction is significant.
    Contradicted,
    /// The data cannot test the claim.
    Untestable,
}

impl Verdict {
    pub const ALL: [Verdict; 5] = [
        Verdict::Confirmed,
        Verdict::Mixed,
        Verdict::NotConfirmed,
        Verdict::Contradicted,
        Verdict::Untestable,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Confirmed => "confirmed",
            Verdict::Mixed => "mixed",
            Verdict::NotConfirmed => "not confirmed",
            Verdict::Contradicted => "contradicted",
            Verdict::Untestable => "untestable",
        }
    }

    pub fn definition(self) -> &'static str {
        match self {
            Verdict::Confirmed => "the direction holds and is significant (the 95% interval excludes 0, or p < 0.05)",
            Verdict::Mixed => "the direction holds but is not significant",
            Verdict::NotConfirmed => "the direction does not hold and the opposite is not significant",
            Verdict::Contradicted => "the opposite direction is significant",
            Verdict::Untestable => "the data cannot test the claim",
        }
    }

    /// From whether the claimed direction holds, whether the opposite holds, and whether
    /// the difference is significant.
    fn from_direction(holds: bool, opposite: bool, significant: bool) -> Verdict {
        match (holds, opposite, significant) {
            (true, _, true) => Verdict::Confirmed,
            (true, _, false) => Verdict::Mixed,
            (false, true, true) => Verdict::Contradicted,
            _ => Verdict::NotConfirmed,
        }
    }
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A verdict and the measurement it rests on, in words.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Judged {
    pub verdict: Verdict,
    pub measured: String,
}

fn judged(verdict: Verdict, measured: String) -> Judged {
    Judged { verdict, measured }
}

/// "`a` converges faster than `b`": the Mann-Whitney U test of `t` on the convergence
/// episodes (never converged: E + 1) gives both the direction (`a` earlier in more than half
/// of the pairs of runs, ties counting half) and its significance; the medians are reported
/// beside it. (The medians alone cannot tell 3 of 10 converged from 0 of 10 when both
/// medians are E + 1.) Untestable when a group has no runs or neither group converged in any
/// run.
pub fn converges_faster(a: &Definition1, b: &Definition1, t: &PairTest) -> Judged {
    let counts = format!("converged {}/{} vs {}/{}", a.converged, a.runs, b.converged, b.runs);
    let (Some(ea), Some(eb)) = (a.convergence_episode, b.convergence_episode) else {
        return judged(Verdict::Untestable, "no complete runs".into());
    };
    if a.converged == 0 && b.converged == 0 {
        return judged(
            Verdict::Untestable,
            format!("neither group converged in any run ({counts})"),
        );
    }
    let pairs = (a.runs * b.runs) as f64;
    // U counts the pairs in which `a` converged later (ties half).
    let earlier = 1.0 - t.convergence_u / pairs;
    let measured = format!(
        "median episode {:.1} vs {:.1} ({counts}); earlier in {:.0}% of pairs of runs, Mann-Whitney p = {:.4}",
        ea.median,
        eb.median,
        100.0 * earlier,
        t.convergence_p
    );
    let verdict = Verdict::from_direction(earlier > 0.5, earlier < 0.5, t.convergence_p < ALPHA);
    judged(verdict, measured)
}

/// "`a`'s convergence stability std is lower than `b`'s": testable only when both groups
/// have at least [`MIN_INTERVAL_N`] converged runs; then the bootstrap interval of the
/// percentage by which it is lower decides.
pub fn lower_stability(a: &Definition1, b: &Definition1, t: &PairTest) -> Judged {
    if a.converged < MIN_INTERVAL_N || b.converged < MIN_INTERVAL_N {
        return judged(
            Verdict::Untestable,
            format!(
                "untestable ({} of {} vs {} of {} converged; each group needs {MIN_INTERVAL_N})",
                a.converged, a.runs, b.converged, b.runs
            ),
        );
    }
    let (Some(p), Some([lo, hi])) = (t.stability_lower_pct, t.stability_lower_ci) else {
        return judged(Verdict::Untestable, "no interval".into());
    };
    let measured = format!(
        "{p:.1}% [{lo:.1}, {hi:.1}] lower (converged {}/{} vs {}/{})",
        a.converged, a.runs, b.converged, b.runs
    );
    let verdict = Verdict::from_direction(p > 0.0, p < 0.0, lo > 0.0 || hi < 0.0);
    judged(verdict, measured)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::estimate;

    fn group(episodes: &[f64], converged: usize, stability: &[f64]) -> Definition1 {
        Definition1 {
            runs: episodes.len(),
            converged,
            fraction_converged: converged as f64 / episodes.len() as f64,
            convergence_episode: Some(estimate(episodes)),
            convergence_stability: (!stability.is_empty()).then(|| estimate(stability)),
            final_mean_score: None,
        }
    }

    fn test(p: f64, lower: Option<f64>, ci: Option<[f64; 2]>) -> PairTest {
        PairTest {
            convergence_u: f64::NAN,
            convergence_p: p,
            stability_lower_pct: lower,
            stability_lower_ci: ci,
        }
    }

    #[test]
    fn a_stability_claim_on_one_converged_run_is_untestable() {
        // The `--quick` MountainCar case: 1 of 3 IPD3QN runs converged.
        let a = group(&[98.0, 401.0, 401.0], 1, &[5.0]);
        let b = group(&[46.0, 45.0, 47.0], 3, &[9.0, 8.0, 7.0]);
        let j = lower_stability(&a, &b, &test(0.2, Some(37.5), Some([37.5, 37.5])));
        assert_eq!(j.verdict, Verdict::Untestable);
        assert!(j.measured.contains("1 of 3 vs 3 of 3"), "{}", j.measured);
    }

    #[test]
    fn stability_verdicts_follow_the_interval() {
        let a = group(&[10.0; 6], 6, &[1.0; 6]);
        let b = group(&[10.0; 6], 6, &[2.0; 6]);
        let v = |p, lo, hi| lower_stability(&a, &b, &test(1.0, Some(p), Some([lo, hi]))).verdict;
        assert_eq!(v(30.0, 5.0, 50.0), Verdict::Confirmed);
        assert_eq!(v(30.0, -5.0, 50.0), Verdict::Mixed);
        assert_eq!(v(-30.0, -50.0, 5.0), Verdict::NotConfirmed);
        assert_eq!(v(-30.0, -50.0, -5.0), Verdict::Contradicted);
    }

    /// The real test between two groups' convergence episodes.
    fn faster(a: &[f64], b: &[f64], never: f64) -> Verdict {
        let group_of = |e: &[f64]| group(e, e.iter().filter(|&&x| x < never).count(), &[]);
        let (u, p) = crate::metrics::mann_whitney_u(a, b);
        let mut t = test(p, None, None);
        t.convergence_u = u;
        converges_faster(&group_of(a), &group_of(b), &t).verdict
    }

    #[test]
    fn a_significantly_slower_group_contradicts_converges_faster() {
        // MountainCar at 10 seeds: IPD3QN median 98.5 against 46, p = 0.0002.
        let slow = [98.0, 99.0, 97.0, 100.0, 401.0, 98.5, 120.0, 401.0, 401.0, 95.0];
        let fast = [46.0, 45.0, 47.0, 46.0, 44.0, 46.5, 48.0, 45.5, 47.0, 46.0];
        assert_eq!(faster(&slow, &fast, 401.0), Verdict::Contradicted);
        assert_eq!(faster(&fast, &slow, 401.0), Verdict::Confirmed);
        assert_eq!(faster(&slow[..3], &fast[..3], 401.0), Verdict::NotConfirmed);
        assert_eq!(faster(&fast[..3], &slow[..3], 401.0), Verdict::Mixed);
        // Both medians at E + 1, but 3 of 10 converged against none: the direction holds.
        let some = [401.0, 401.0, 401.0, 401.0, 401.0, 401.0, 401.0, 200.0, 300.0, 250.0];
        assert_eq!(faster(&some, &[401.0; 10], 401.0), Verdict::Mixed);
        assert_eq!(faster(&[401.0; 10], &some, 401.0), Verdict::NotConfirmed);
        assert_eq!(faster(&[401.0; 5], &[401.0; 5], 401.0), Verdict::Untestable);
    }
}
