use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::{AgentConfig, Distributional, TargetUpdate};
use crate::replay::Sampling;
use crate::schedule::Schedule;

/// The six algorithms the paper compares: one agent, five switches.
///
/// | preset | double | dueling | prioritized | target update | exploration |
/// |---|---|---|---|---|---|
/// | DQN | no | no | no | hard | conventional |
/// | D3QN | yes | yes | no | hard | conventional |
/// | PDQN | no | no | yes | hard | conventional |
/// | PD2QN | yes | no | yes | hard | conventional |
/// | PD3QN | yes | yes | yes | hard | conventional |
/// | IPD3QN | yes | yes | yes | soft | dynamic (Eq. 16) |
///
/// Beyond the paper, three combinations add the switches Rainbow (Hessel et al. 2018) found
/// to matter and the paper's agents lack; each is IPD3QN plus:
///
/// | name | n-step | distributional |
/// |---|---|---|
/// | `ipd3qn-n3` | 3 | no |
/// | `ipd3qn-qr` | 1 | QR-DQN, 16 quantiles |
/// | `ipd3qn-n3-qr` | 3 | QR-DQN, 16 quantiles |
///
/// The six presets have one-step targets and no distributional head. A config that writes
/// its own `n_step` (above 1) or `distributional` keeps it under a combination that has the
/// switch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum Algo {
    Dqn,
    D3qn,
    Pdqn,
    Pd2qn,
    Pd3qn,
    Ipd3qn,
    Ipd3qnN3,
    Ipd3qnQr,
    Ipd3qnN3Qr,
}

/// Which switch parameters a config wrote in its `[agent]` (see [`Algo::apply_keeping`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Keep {
    pub sampling: bool,
    pub target_update: bool,
    pub exploration: bool,
}

/// The switches a preset sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Switches {
    pub double_q: bool,
    pub dueling: bool,
    pub prioritized: bool,
    pub soft_update: bool,
    pub dynamic_epsilon: bool,
    /// The n of n-step targets (1: one-step).
    pub n_step: usize,
    /// Quantiles of a QR-DQN head (1: the Q-value head).
    pub quantiles: usize,
}

/// The n of the combinations' n-step targets, as in Rainbow and the calibration of issue #29.
pub const COMBINATION_N_STEP: usize = 3;
/// The combinations' quantiles.
pub const COMBINATION_QUANTILES: usize = 16;

impl Algo {
    /// In the paper's order of comparison.
    pub const ALL: [Algo; 6] = [
        Algo::Dqn,
        Algo::D3qn,
        Algo::Pdqn,
        Algo::Pd2qn,
        Algo::Pd3qn,
        Algo::Ipd3qn,
    ];

    /// Every name `--algo`/`--algos` takes: the paper's six, then the combinations.
    pub const NAMED: [Algo; 9] = [
        Algo::Dqn,
        Algo::D3qn,
        Algo::Pdqn,
        Algo::Pd2qn,
        Algo::Pd3qn,
        Algo::Ipd3qn,
        Algo::Ipd3qnN3,
        Algo::Ipd3qnQr,
        Algo::Ipd3qnN3Qr,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            Algo::Dqn => "dqn",
            Algo::D3qn => "d3qn",
            Algo::Pdqn => "pdqn",
            Algo::Pd2qn => "pd2qn",
            Algo::Pd3qn => "pd3qn",
            Algo::Ipd3qn => "ipd3qn",
            Algo::Ipd3qnN3 => "ipd3qn-n3",
            Algo::Ipd3qnQr => "ipd3qn-qr",
            Algo::Ipd3qnN3Qr => "ipd3qn-n3-qr",
        }
    }

    /// The paper's spelling, for tables and figures.
    pub fn label(self) -> &'static str {
        match self {
            Algo::Dqn => "DQN",
            Algo::D3qn => "D3QN",
            Algo::Pdqn => "PDQN",
            Algo::Pd2qn => "PD2QN",
            Algo::Pd3qn => "PD3QN",
            Algo::Ipd3qn => "IPD3QN",
            Algo::Ipd3qnN3 => "IPD3QN + 3-step",
            Algo::Ipd3qnQr => "IPD3QN + QR",
            Algo::Ipd3qnN3Qr => "IPD3QN + 3-step + QR",
        }
    }

    pub fn switches(self) -> Switches {
        let (double_q, dueling, prioritized) = match self {
            Algo::Dqn => (false, false, false),
            Algo::D3qn => (true, true, false),
            Algo::Pdqn => (false, false, true),
            Algo::Pd2qn => (true, false, true),
            _ => (true, true, true),
        };
        let improved = !matches!(self, Algo::Dqn | Algo::D3qn | Algo::Pdqn | Algo::Pd2qn | Algo::Pd3qn);
        let n_step = match self {
            Algo::Ipd3qnN3 | Algo::Ipd3qnN3Qr => COMBINATION_N_STEP,
            _ => 1,
        };
        let quantiles = match self {
            Algo::Ipd3qnQr | Algo::Ipd3qnN3Qr => COMBINATION_QUANTILES,
            _ => 1,
        };
        Switches {
            double_q,
            dueling,
            prioritized,
            soft_update: improved,
            dynamic_epsilon: improved,
            n_step,
            quantiles,
        }
    }

    /// Sets the five switches of `agent`, taking each switch's parameters from `params`;
    /// every other hyperparameter is left as it is, shared by all six.
    pub fn apply(self, agent: &mut AgentConfig, params: &PresetParams) {
        self.apply_keeping(agent, params, Keep::default());
    }

    /// As [`apply`](Self::apply), but a switch whose parameters `keep` marks as written in
    /// the config's `[agent]` keeps them when they are of the kind the preset picks: the
    /// more specific setting wins (so a saved `plan.toml` reproduces its run).
    pub fn apply_keeping(self, agent: &mut AgentConfig, params: &PresetParams, keep: Keep) {
        let s = self.switches();
        agent.double_q = s.double_q;
        agent.dueling = s.dueling;
        let sampling = if s.prioritized {
            params.prioritized
        } else {
            Sampling::Uniform
        };
        if !(keep.sampling && std::mem::discriminant(&agent.sampling) == std::mem::discriminant(&sampling)) {
            agent.sampling = sampling;
        }
        let update = if s.soft_update { params.soft } else { params.hard };
        if !(keep.target_update && std::mem::discriminant(&agent.target_update) == std::mem::discriminant(&update)) {
            agent.target_update = update;
        }
        let exploration = if s.dynamic_epsilon {
            params.dynamic
        } else {
            params.conventional
        };
        // Any non-dynamic schedule (linear or constant) is a conventional epsilon.
        let dynamic = |x: &Schedule| matches!(x, Schedule::Dynamic { .. });
        if !(keep.exploration && dynamic(&agent.exploration) == dynamic(&exploration)) {
            agent.exploration = exploration;
        }
        if !(s.n_step > 1 && agent.n_step > 1) {
            agent.n_step = s.n_step;
        }
        if !(s.quantiles > 1 && agent.distributional.is_some()) {
            agent.distributional = (s.quantiles > 1).then_some(Distributional::Quantile { quantiles: s.quantiles });
        }
    }
}

impl Algo {
    /// The switches of `agent` that differ from this preset's: `(key, the preset's setting)`,
    /// in the order of the config's keys.
    pub fn differing_switches(self, agent: &AgentConfig) -> Vec<(&'static str, String)> {
        let s = self.switches();
        let mut out = Vec::new();
        if agent.double_q != s.double_q {
            out.push(("agent.double_q", format!("double_q = {}", s.double_q)));
        }
        if agent.dueling != s.dueling {
            out.push(("agent.dueling", format!("dueling = {}", s.dueling)));
        }
        if matches!(agent.sampling, Sampling::Prioritized { .. }) != s.prioritized {
            let kind = if s.prioritized { "prioritized" } else { "uniform" };
            out.push(("agent.sampling", format!("sampling kind = \"{kind}\"")));
        }
        if matches!(agent.target_update, TargetUpdate::Soft { .. }) != s.soft_update {
            let kind = if s.soft_update { "soft" } else { "hard" };
            out.push(("agent.target_update", format!("target_update kind = \"{kind}\"")));
        }
        if matches!(agent.exploration, Schedule::Dynamic { .. }) != s.dynamic_epsilon {
            let kind = if s.dynamic_epsilon {
                "the dynamic epsilon (kind = \"dynamic\")"
            } else {
                "a conventional epsilon (kind = \"linear\" or \"constant\")"
            };
            out.push(("agent.exploration", format!("exploration {kind}")));
        }
        if (agent.n_step > 1) != (s.n_step > 1) {
            out.push(("agent.n_step", format!("n_step = {}", s.n_step)));
        }
        if agent.distributional.is_some() != (s.quantiles > 1) {
            let what = if s.quantiles > 1 {
                format!(
                    "distributional = {{ kind = \"quantile\", quantiles = {} }}",
                    s.quantiles
                )
            } else {
                "no distributional head".to_string()
            };
            out.push(("agent.distributional", what));
        }
        out
    }
}

impl fmt::Display for Algo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Algo {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let lower = s.to_ascii_lowercase();
        Algo::NAMED.into_iter().find(|a| a.as_str() == lower).ok_or_else(|| {
            let names: Vec<_> = Algo::NAMED.iter().map(|a| a.as_str()).collect();
            format!("unknown algorithm {s:?}; the algorithms are {}", names.join(", "))
        })
    }
}

impl TryFrom<String> for Algo {
    type Error = String;
    fn try_from(s: String) -> Result<Self, String> {
        s.parse()
    }
}

impl From<Algo> for String {
    fn from(a: Algo) -> String {
        a.as_str().to_string()
    }
}

/// The parameters each switch uses when a preset turns it on (the `[presets]` section of a
/// config). Defaults: the paper's CartPole setup.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct PresetParams {
    /// Sampling of PDQN, PD2QN, PD3QN, IPD3QN (must be `kind = "prioritized"`).
    pub prioritized: Sampling,
    /// Target update of DQN .. PD3QN (must be `kind = "hard"`).
    pub hard: TargetUpdate,
    /// Target update of IPD3QN (must be `kind = "soft"`).
    pub soft: TargetUpdate,
    /// Exploration of DQN .. PD3QN.
    pub conventional: Schedule,
    /// Exploration of IPD3QN (Eq. 16).
    pub dynamic: Schedule,
}

impl Default for PresetParams {
    fn default() -> Self {
        let agent = AgentConfig::default();
        PresetParams {
            prioritized: agent.sampling,
            hard: TargetUpdate::Hard { period: 100 },
            soft: agent.target_update,
            conventional: Schedule::Linear {
                start: 1.0,
                end: 0.1,
                decrement: 0.001,
            },
            dynamic: agent.exploration,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_six_presets_differ_only_in_their_switches() {
        let base = AgentConfig {
            hidden: vec![7, 5],
            lr: 0.123,
            gamma: 0.77,
            batch_size: 11,
            ..AgentConfig::default()
        };
        let params = PresetParams::default();
        let configs: Vec<AgentConfig> = Algo::ALL
            .iter()
            .map(|a| {
                let mut c = base.clone();
                a.apply(&mut c, &params);
                c
            })
            .collect();
        for c in &configs {
            // Blank the switches: what is left must be identical across the six.
            let mut rest = c.clone();
            Algo::Dqn.apply(&mut rest, &params);
            let mut want = base.clone();
            Algo::Dqn.apply(&mut want, &params);
            assert_eq!(rest, want);
        }
        // And the switches are pairwise distinct.
        for i in 0..6 {
            for j in i + 1..6 {
                assert_ne!(configs[i], configs[j], "{:?} and {:?}", Algo::ALL[i], Algo::ALL[j]);
            }
        }
        let ipd3qn = &configs[5];
        assert!(ipd3qn.double_q && ipd3qn.dueling);
        assert!(matches!(ipd3qn.target_update, TargetUpdate::Soft { .. }));
        assert!(matches!(ipd3qn.exploration, Schedule::Dynamic { .. }));
        assert!(matches!(configs[0].sampling, Sampling::Uniform));
        assert!(!configs[3].dueling && configs[3].double_q);
    }

    #[test]
    fn names_parse_case_insensitively_and_unknown_names_list_the_choices() {
        assert_eq!("IPD3QN".parse::<Algo>(), Ok(Algo::Ipd3qn));
        let err = "rainbow".parse::<Algo>().unwrap_err();
        assert!(
            err.contains("dqn, d3qn, pdqn, pd2qn, pd3qn, ipd3qn, ipd3qn-n3, ipd3qn-qr, ipd3qn-n3-qr"),
            "{err}"
        );
        assert_eq!("ipd3qn-N3-qr".parse::<Algo>(), Ok(Algo::Ipd3qnN3Qr));
        let qr = Algo::Ipd3qnN3Qr.switches();
        assert_eq!((qr.n_step, qr.quantiles), (3, 16));
        assert_eq!(Algo::Ipd3qn.switches().quantiles, 1);
    }
}
