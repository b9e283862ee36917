//! Equal-budget tuning (Henderson et al., "Deep RL that matters", 2018): every algorithm gets
//! the same search space, the same sampled points and the same seeds; each algorithm's best
//! point is then re-run on fresh seeds the search never saw.
//!
//! - [`Space`]: a key's distribution (`log_uniform`, `uniform`, `choice`), from a TOML file.
//! - [`Space::sample`]: K points, drawn once from a seed, shared by every algorithm.
//! - [`applies`]: a key is tuned for an algorithm when its plan has that key (`tau` for a
//!   soft target update, `period` for a hard one, `sampling.alpha` with prioritized replay).
//! - [`Objective`], [`objective`] and [`best`]: the declared objective, the mean convergence
//!   episode (never converged counts as E + 1), ties broken by the mean final score; by
//!   default of Definition 1 on the training episodes (the paper's measure), or on the greedy
//!   evaluations (`--objective greedy`), which no exploration schedule blurs.

use std::collections::BTreeMap;

use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::error::{Error, ParseError, Result};
use crate::metrics::Direction;

/// One key's distribution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Distribution {
    /// `exp(uniform(ln lo, ln hi))`.
    LogUniform([f64; 2]),
    Uniform([f64; 2]),
    /// One of the values, equally likely (numbers, strings, lists such as `[64, 64]`).
    Choice(Vec<toml::Value>),
}

/// The search space: dotted config keys (`agent.lr`) to distributions, in key order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Space {
    pub keys: BTreeMap<String, Distribution>,
}

/// A sampled point: a value per key.
pub type Point = BTreeMap<String, toml::Value>;

/// The 1-based line and column of `key`'s entry in a TOML text, for error messages.
fn position_of(text: &str, key: &str) -> (usize, usize) {
    for (i, line) in text.lines().enumerate() {
        let t = line.trim_start();
        let quoted = format!("\"{key}\"");
        if t.starts_with(&quoted) || t.starts_with(&format!("{key} ")) || t.starts_with(&format!("{key}=")) {
            return (i + 1, line.len() - t.len() + 1);
        }
    }
    (1, 1)
}

impl Space {
    /// Parses a space file: `"agent.lr" = { log_uniform = [1e-4, 1e-1] }`, `"agent.gamma" = {
    /// choice = [0.9, 0.99] }`, `"agent.target_update.tau" = { uniform = [0.001, 0.1] }`.
    pub fn parse(text: &str, source: &str) -> Result<Space> {
        let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            let (line, column) = e
                .span()
                .map(|s| {
                    let before = &text[..s.start.min(text.len())];
                    (
                        before.matches('\n').count() + 1,
                        before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1,
                    )
                })
                .unwrap_or((1, 1));
            ParseError::at(
                source,
                line,
                column,
                e.message().trim(),
                "see docs/book/guide/tuning.md for the shape of a space",
            )
        })?;
        let help = "write \"section.key\" = { log_uniform = [LOW, HIGH] }, { uniform = [LOW, HIGH] } or { choice = [V1, V2, ...] }";
        let mut keys = BTreeMap::new();
        for (key, value) in &table {
            let (line, column) = position_of(text, key);
            let bad = |what: String| -> Error { ParseError::at(source, line, column, what, help).into() };
            if !key.contains('.') {
                return Err(bad(format!(
                    "{key:?} is not a dotted config key (a key of [agent], [env] or [train], e.g. \"agent.lr\"); a space's keys are quoted"
                )));
            }
            let Some(spec) = value.as_table().filter(|t| t.len() == 1) else {
                return Err(bad(format!("{key}: give one distribution, as an inline table")));
            };
            let (kind, args) = spec.iter().next().expect("one entry");
            let pair = || -> Result<[f64; 2]> {
                let v = args.as_array().filter(|a| a.len() == 2).and_then(|a| {
                    let f = |x: &toml::Value| x.as_float().or_else(|| x.as_integer().map(|i| i as f64));
                    Some([f(&a[0])?, f(&a[1])?])
                });
                match v {
                    Some([lo, hi]) if lo.is_finite() && hi.is_finite() && lo < hi => Ok([lo, hi]),
                    _ => Err(bad(format!(
                        "{key}: {kind} takes [LOW, HIGH], two finite numbers with LOW < HIGH"
                    ))),
                }
            };
            let d = match kind.as_str() {
                "log_uniform" => {
                    let [lo, hi] = pair()?;
                    if lo <= 0.0 {
                        return Err(bad(format!("{key}: log_uniform needs LOW > 0, not {lo}")));
                    }
                    Distribution::LogUniform([lo, hi])
                }
                "uniform" => Distribution::Uniform(pair()?),
                "choice" => match args.as_array() {
                    Some(values) if !values.is_empty() => Distribution::Choice(values.clone()),
                    _ => return Err(bad(format!("{key}: choice takes a non-empty list of values"))),
                },
                other => {
                    return Err(bad(format!(
                        "{key}: unknown distribution {other:?}; the distributions are log_uniform, uniform and choice"
                    )));
                }
            };
            keys.insert(key.clone(), d);
        }
        if keys.is_empty() {
            return Err(ParseError::file(source, "the space has no keys", help).into());
        }
        Ok(Space { keys })
    }

    /// `k` points drawn from `seed`: the same points whoever asks, key by key in key order.
    pub fn sample(&self, k: usize, seed: u64) -> Vec<Point> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..k)
            .map(|_| {
                self.keys
                    .iter()
                    .map(|(key, d)| {
                        let v = match d {
                            Distribution::LogUniform([lo, hi]) => {
                                toml::Value::Float(rng.random_range(lo.ln()..hi.ln()).exp())
                            }
                            Distribution::Uniform([lo, hi]) => toml::Value::Float(rng.random_range(*lo..*hi)),
                            Distribution::Choice(values) => values[rng.random_range(0..values.len())].clone(),
                        };
                        (key.clone(), v)
                    })
                    .collect()
            })
            .collect()
    }
}

/// Whether `key` (dotted) exists in a resolved plan's table: the test of whether a key of
/// the space applies to an algorithm (its switches decide which keys its plan has).
pub fn applies(plan: &toml::Table, key: &str) -> bool {
    let mut current = plan;
    let parts: Vec<&str> = key.split('.').collect();
    for (i, part) in parts.iter().enumerate() {
        match current.get(*part) {
            Some(toml::Value::Table(t)) if i + 1 < parts.len() => current = t,
            Some(_) if i + 1 == parts.len() => return true,
            _ => return false,
        }
    }
    false
}

fn table_at<'a>(plan: &'a toml::Table, path: &str) -> Option<&'a toml::Table> {
    path.split('.')
        .try_fold(plan, |t, part| t.get(part).and_then(toml::Value::as_table))
}

/// A point's `--set` strings for the keys that apply to `plan` (an algorithm's resolved
/// plan). A key inside a switch (a table with a `kind`, such as `agent.target_update`) is set
/// as the whole switch, the plan's own with the key changed: a `--set` of one key inside a
/// switch would keep the config's switch rather than the preset's.
pub fn sets(point: &Point, plan: &toml::Table) -> Vec<String> {
    let mut plain = Vec::new();
    let mut switches: BTreeMap<String, toml::Table> = BTreeMap::new();
    for (key, value) in point.iter().filter(|(k, _)| applies(plan, k)) {
        let parent = key.rsplit_once('.').map(|(p, _)| p);
        match parent.and_then(|p| table_at(plan, p).filter(|t| t.contains_key("kind")).map(|t| (p, t))) {
            Some((p, table)) => {
                let name = key.rsplit('.').next().expect("a dotted key");
                switches
                    .entry(p.to_string())
                    .or_insert_with(|| table.clone())
                    .insert(name.to_string(), value.clone());
            }
            None => plain.push(format!("{key}={value}")),
        }
    }
    for (path, table) in switches {
        plain.push(format!("{path}={}", toml::Value::Table(table)));
    }
    plain
}

/// Which curve the objective reads Definition 1 on.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// The training episodes, with each algorithm's exploration: the paper's measure.
    #[default]
    Training,
    /// The greedy policy's evaluations (`train.eval_every`), Definition 1 as `compare`'s
    /// greedy table measures it.
    Greedy,
}

impl Objective {
    pub fn as_str(self) -> &'static str {
        match self {
            Objective::Training => "training",
            Objective::Greedy => "greedy",
        }
    }

    /// The words TUNING.md and the figure use for the curve.
    pub fn curve(self) -> &'static str {
        match self {
            Objective::Training => "the training episodes",
            Objective::Greedy => "the greedy policy's evaluations",
        }
    }
}

impl std::str::FromStr for Objective {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Objective, String> {
        match s {
            "training" => Ok(Objective::Training),
            "greedy" => Ok(Objective::Greedy),
            other => Err(format!(
                "unknown objective {other:?}: give training (Definition 1 on the training episodes) or greedy (on the greedy evaluations)"
            )),
        }
    }
}

/// One seed's outcome of one trial.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SeedOutcome {
    pub convergence_episode: Option<usize>,
    /// The mean score of the last N episodes.
    pub final_mean_score: f64,
}

/// The objective of a trial: the mean convergence episode over its seeds, a run that never
/// converged counting as `episodes + 1` (lower is better), and the mean final score (the
/// tie-break).
pub fn objective(seeds: &[SeedOutcome], episodes: usize) -> (f64, f64) {
    let n = seeds.len().max(1) as f64;
    let conv = seeds
        .iter()
        .map(|s| s.convergence_episode.unwrap_or(episodes + 1) as f64)
        .sum::<f64>()
        / n;
    let score = seeds.iter().map(|s| s.final_mean_score).sum::<f64>() / n;
    (conv, score)
}

/// The index of the best trial: the lowest mean convergence episode, then the best mean final
/// score (the higher for `AtLeast` criteria, the lower for `AtMost`), then the first.
pub fn best(trials: &[Vec<SeedOutcome>], episodes: usize, direction: Direction) -> Option<usize> {
    let scored: Vec<(f64, f64)> = trials.iter().map(|t| objective(t, episodes)).collect();
    (0..trials.len()).min_by(|&a, &b| {
        let (ca, sa) = scored[a];
        let (cb, sb) = scored[b];
        let by_score = match direction {
            Direction::AtLeast => sb.total_cmp(&sa),
            Direction::AtMost => sa.total_cmp(&sb),
        };
        ca.total_cmp(&cb).then(by_score).then(a.cmp(&b))
    })
}

/// The search seeds, `0..s`, and the final seeds, `s..s + f`: never one of the search's.
pub fn seeds(search: u64, fresh: u64) -> (Vec<u64>, Vec<u64>) {
    ((0..search).collect(), (search..search + fresh).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    const SPACE: &str = r#"
"agent.lr" = { log_uniform = [1e-4, 1e-1] }
"agent.gamma" = { choice = [0.9, 0.95, 0.99] }
"agent.hidden" = { choice = [[20], [64], [64, 64]] }
"agent.target_update.tau" = { uniform = [0.001, 0.1] }
"#;

    #[test]
    fn the_same_seed_gives_the_same_points_within_the_space() {
        let space = Space::parse(SPACE, "space.toml").unwrap();
        let a = space.sample(20, 7);
        assert_eq!(a, space.sample(20, 7));
        assert_ne!(a, space.sample(20, 8));
        for p in &a {
            let lr = p["agent.lr"].as_float().unwrap();
            assert!((1e-4..1e-1).contains(&lr), "{lr}");
            let tau = p["agent.target_update.tau"].as_float().unwrap();
            assert!((0.001..0.1).contains(&tau));
            assert!([0.9, 0.95, 0.99].contains(&p["agent.gamma"].as_float().unwrap()));
            assert!(p["agent.hidden"].as_array().is_some());
        }
        // Log-uniform: about a third of the draws in each decade.
        let many = space.sample(3000, 1);
        let low = many.iter().filter(|p| p["agent.lr"].as_float().unwrap() < 1e-3).count();
        assert!((800..1200).contains(&low), "{low} of 3000 below 1e-3");
    }

    #[test]
    fn keys_apply_where_the_plan_has_them() {
        let plan: toml::Table = toml::from_str(
            "[agent]\nlr = 0.01\n[agent.target_update]\nkind = \"hard\"\nperiod = 100\n[agent.sampling]\nkind = \"uniform\"\n",
        )
        .unwrap();
        assert!(applies(&plan, "agent.lr"));
        assert!(applies(&plan, "agent.target_update.period"));
        assert!(!applies(&plan, "agent.target_update.tau"), "a hard update has no tau");
        assert!(!applies(&plan, "agent.sampling.alpha"), "uniform replay has no alpha");
        assert!(!applies(&plan, "agent.lr.x") && !applies(&plan, "train.seed"));
        let point: Point = [
            ("agent.lr".to_string(), toml::Value::Float(0.005)),
            ("agent.target_update.tau".to_string(), toml::Value::Float(0.01)),
        ]
        .into();
        assert_eq!(sets(&point, &plan), vec!["agent.lr=0.005"]);
        let point: Point = [("agent.target_update.period".to_string(), toml::Value::Integer(300))].into();
        assert_eq!(
            sets(&point, &plan),
            vec![r#"agent.target_update={ kind = "hard", period = 300 }"#],
            "the whole switch, so that the preset's kind stays"
        );
    }

    #[test]
    fn the_best_point_on_a_hand_made_table() {
        let s = |c: Option<usize>, f: f64| SeedOutcome {
            convergence_episode: c,
            final_mean_score: f,
        };
        let trials = vec![
            vec![s(Some(100), 10.0), s(None, 5.0)],      // (100 + 501) / 2 = 300.5
            vec![s(Some(200), 10.0), s(Some(300), 5.0)], // 250, score 7.5
            vec![s(Some(250), 20.0), s(Some(250), 9.0)], // 250, score 14.5
            vec![s(None, 50.0), s(None, 50.0)],          // 501
        ];
        assert_eq!(objective(&trials[0], 500), (300.5, 7.5));
        assert_eq!(
            best(&trials, 500, Direction::AtLeast),
            Some(2),
            "the tie goes to the higher score"
        );
        assert_eq!(
            best(&trials, 500, Direction::AtMost),
            Some(1),
            "or to the lower step count"
        );
        assert_eq!(best(&trials[3..], 500, Direction::AtLeast), Some(0));
        assert_eq!(best(&[], 500, Direction::AtLeast), None);
    }

    #[test]
    fn final_seeds_are_never_search_seeds() {
        let (search, fresh) = seeds(5, 10);
        assert_eq!(search, (0..5).collect::<Vec<_>>());
        assert_eq!(fresh.len(), 10);
        assert!(fresh.iter().all(|s| !search.contains(s)));
    }

    #[test]
    fn bad_spaces_say_where_and_how() {
        for (text, needle) in [
            ("\"agent.lr\" = { log_uniform = [0.0, 1.0] }", "LOW > 0"),
            (
                "\"agent.lr\" = { normal = [0.0, 1.0] }",
                "unknown distribution \"normal\"",
            ),
            ("\"agent.lr\" = { uniform = [1.0, 0.5] }", "LOW < HIGH"),
            ("\"agent.gamma\" = { choice = [] }", "non-empty list"),
            ("lr = { choice = [1] }", "not a dotted config key"),
            ("\"agent.lr\" = 0.1", "one distribution"),
            ("\"agent.lr\" = { uniform = [0.1", "space.toml:1:"),
            ("", "no keys"),
        ] {
            let e = Space::parse(text, "space.toml").unwrap_err().to_string();
            assert!(e.contains(needle) && e.contains("space.toml"), "{text}: {e}");
        }
        let e = Space::parse("\n\n  \"agent.lr\" = { uniform = [2, 1] }", "s.toml")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("s.toml:3:3:"), "{e}");
    }
}
