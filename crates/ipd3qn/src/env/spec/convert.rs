//! The flat [`EnvConfig`] from and to the typed [`EnvSpec`] it is parsed and written
//! through.

use super::EnvConfig;
use crate::env::typed::{ClassicEnv, EnvName, EnvSpec, MazeEnv, UsvEnv};

impl EnvConfig {
    /// The typed `[env]` of this env (what a plan writes).
    pub fn to_spec(&self) -> EnvSpec {
        let c = self;
        let classic = || ClassicEnv {
            max_steps: c.max_steps,
            reset_bounds: c.reset_bounds,
        };
        match c.name {
            EnvName::CartPoleV0 => EnvSpec::CartPoleV0(classic()),
            EnvName::CartPoleV1 => EnvSpec::CartPoleV1(classic()),
            EnvName::CartPole => EnvSpec::CartPole(classic()),
            EnvName::MountainCarV0 => EnvSpec::MountainCarV0(classic()),
            EnvName::MountainCar => EnvSpec::MountainCar(classic()),
            EnvName::Maze => EnvSpec::Maze(MazeEnv {
                map: c.map.clone(),
                scen: c.scen.clone(),
                scen_index: c.scen_index,
                start: c.start,
                goal: c.goal,
                start_lonlat: c.start_lonlat,
                goal_lonlat: c.goal_lonlat,
                encoding: c.encoding,
                connectivity: c.connectivity,
                max_steps: c.max_steps,
                rewards: c.rewards,
                patch_size: c.patch_size,
                patch_memory: c.patch_memory,
                chart_generator: c.chart_generator.clone(),
                guidance: c.guidance,
            }),
            EnvName::Usv => EnvSpec::Usv(UsvEnv {
                map: c.map.clone(),
                scen: c.scen.clone(),
                scen_index: c.scen_index,
                start: c.start,
                goal: c.goal,
                start_lonlat: c.start_lonlat,
                goal_lonlat: c.goal_lonlat,
                max_steps: c.max_steps,
                chart_generator: c.chart_generator.clone(),
                cell_m: c.cell_m,
                vessel: c.vessel.clone(),
                rudder_commands_deg: c.rudder_commands_deg.clone(),
                decision_s: c.decision_s,
                current: c.current.clone(),
                sensors: c.sensors.clone(),
                guidance: c.guidance,
                goal_radius_m: c.goal_radius_m,
                goal_radius_cells: c.goal_radius_cells,
                random_start_goal: c.random_start_goal,
                min_distance_m: c.min_distance_m,
                usv_rewards: c.usv_rewards,
                current_observation: c.current_observation,
                shield: c.shield,
                traffic: c.traffic.clone(),
            }),
        }
    }
}

impl From<EnvSpec> for EnvConfig {
    fn from(spec: EnvSpec) -> Self {
        let classic = |name: EnvName, e: ClassicEnv| {
            let mut c = EnvConfig::new(name);
            c.max_steps = e.max_steps;
            c.reset_bounds = e.reset_bounds;
            c
        };
        match spec {
            EnvSpec::CartPoleV0(e) => classic(EnvName::CartPoleV0, e),
            EnvSpec::CartPoleV1(e) => classic(EnvName::CartPoleV1, e),
            EnvSpec::CartPole(e) => classic(EnvName::CartPole, e),
            EnvSpec::MountainCarV0(e) => classic(EnvName::MountainCarV0, e),
            EnvSpec::MountainCar(e) => classic(EnvName::MountainCar, e),
            EnvSpec::Maze(e) => {
                let mut c = EnvConfig::new(EnvName::Maze);
                c.map = e.map;
                c.scen = e.scen;
                c.scen_index = e.scen_index;
                c.start = e.start;
                c.goal = e.goal;
                c.start_lonlat = e.start_lonlat;
                c.goal_lonlat = e.goal_lonlat;
                c.encoding = e.encoding;
                c.connectivity = e.connectivity;
                c.max_steps = e.max_steps;
                c.rewards = e.rewards;
                c.patch_size = e.patch_size;
                c.patch_memory = e.patch_memory;
                c.chart_generator = e.chart_generator;
                c.guidance = e.guidance;
                c
            }
            EnvSpec::Usv(e) => {
                let mut c = EnvConfig::new(EnvName::Usv);
                c.map = e.map;
                c.scen = e.scen;
                c.scen_index = e.scen_index;
                c.start = e.start;
                c.goal = e.goal;
                c.start_lonlat = e.start_lonlat;
                c.goal_lonlat = e.goal_lonlat;
                c.max_steps = e.max_steps;
                c.chart_generator = e.chart_generator;
                c.cell_m = e.cell_m;
                c.vessel = e.vessel;
                c.rudder_commands_deg = e.rudder_commands_deg;
                c.decision_s = e.decision_s;
                c.current = e.current;
                c.sensors = e.sensors;
                c.guidance = e.guidance;
                c.goal_radius_m = e.goal_radius_m;
                c.goal_radius_cells = e.goal_radius_cells;
                c.random_start_goal = e.random_start_goal;
                c.min_distance_m = e.min_distance_m;
                c.usv_rewards = e.usv_rewards;
                c.current_observation = e.current_observation;
                c.shield = e.shield;
                c.traffic = e.traffic;
                c
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::Encoding;

    #[test]
    fn the_flat_config_gives_back_its_struct() {
        let spec: EnvSpec = toml::from_str("name = \"maze\"\nencoding = \"patch\"\n").unwrap();
        let config = EnvConfig::from(spec.clone());
        assert_eq!(config.encoding, Encoding::Patch);
        assert_eq!(config.to_spec(), spec);
    }
}
