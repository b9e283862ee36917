use std::sync::Arc;

use rand::RngCore;
use serde::{Deserialize, Serialize};

use super::{Env, Step, check_arity};
use crate::error::{Error, Result};
pub use crate::map::Connectivity;
use crate::map::moves::MOVES;
use crate::map::{Cell, GridMap};
use crate::planning::generator::{ChartBlock, ChartGenerator, Drawn};

/// The eight neighbours for the `local` encoding, clockwise from north.
const RING: [(isize, isize); 8] = [(-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1)];

/// How the vessel's situation is given to the network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Encoding {
    /// Row and column scaled to [0, 1]: the paper-style 2-dim input.
    #[default]
    Coords,
    /// One input per cell, 1 where the vessel is.
    Onehot,
    /// Coords plus the 8 neighbours' obstacle flags (1 for a reef or the chart's edge),
    /// clockwise from north: a USV's short-range sensing.
    Local,
    /// A k x k window of obstacle flags centred on the vessel (outside the chart counts as
    /// blocked), row by row from the north-west, then the goal's direction (a unit vector,
    /// rows then columns) and its distance `d / (d + k)`: nothing depends on the chart's
    /// size, so one model plans on any chart (issue #14).
    Patch,
}

impl std::str::FromStr for Encoding {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "coords" => Ok(Encoding::Coords),
            "onehot" => Ok(Encoding::Onehot),
            "local" => Ok(Encoding::Local),
            "patch" => Ok(Encoding::Patch),
            _ => Err(format!(
                "unknown encoding {s:?}; the encodings are coords, onehot, local, patch"
            )),
        }
    }
}

impl Encoding {
    /// The observation's length on `map` with the view's extras.
    pub fn observation_dim(self, map: &GridMap) -> usize {
        self.observation_dim_with(map, MazeView::default())
    }

    pub fn observation_dim_with(self, map: &GridMap, view: MazeView) -> usize {
        let base = match self {
            Encoding::Coords => 2,
            Encoding::Onehot => map.height() * map.width(),
            Encoding::Local => 10,
            Encoding::Patch => {
                let k2 = view.patch_size * view.patch_size;
                k2 * (1 + usize::from(view.memory)) + 3
            }
        };
        base + if view.guidance { 2 } else { 0 }
    }
}

/// What the observation holds beyond the encoding's core.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MazeView {
    /// The patch's side (odd), for `Encoding::Patch`.
    pub patch_size: usize,
    /// An episodic-memory channel in the patch: 1 on the cells visited this episode.
    pub memory: bool,
    /// `env.guidance = "geodesic"`: the unit vector of the move along which the free-water
    /// distance to the goal falls fastest (from a distance field over the chart).
    pub guidance: bool,
}

impl Default for MazeView {
    fn default() -> Self {
        MazeView {
            patch_size: 7,
            memory: false,
            guidance: false,
        }
    }
}

/// The maze's rewards; the paper's by default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct MazeRewards {
    /// On reaching the goal (terminated).
    pub goal: f64,
    /// On a move into a reef or off the chart (terminated).
    pub obstacle: f64,
    /// Per move otherwise.
    pub step: f64,
}

impl Default for MazeRewards {
    fn default() -> Self {
        MazeRewards {
            goal: 100.0,
            obstacle: -10.0,
            step: 0.0,
        }
    }
}

/// The paper's grid maze: the vessel starts at the start cell; reaching the goal pays
/// `rewards.goal` and terminates, entering an obstacle (or cutting its corner diagonally)
/// pays `rewards.obstacle` and terminates, any other move pays `rewards.step`. Moving off
/// the chart leaves the vessel in place. The 250-step limit is a [`TimeLimit`](super::TimeLimit).
#[derive(Debug, Clone)]
pub struct Maze {
    map: Arc<GridMap>,
    start: Cell,
    goal: Cell,
    position: Cell,
    connectivity: Connectivity,
    encoding: Encoding,
    rewards: MazeRewards,
    observation: Vec<f32>,
    episode_return: f64,
    view: MazeView,
    /// The cells visited this episode (for the memory channel).
    visited: Vec<bool>,
    /// The free-water distance to the goal from every cell (for the guidance), in moves.
    field: Vec<f64>,
    /// A new chart, start and goal at every reset, when set.
    generator: Option<ChartGenerator>,
    /// The generator's state when it keeps a chart for several episodes.
    block: ChartBlock,
}

impl Maze {
    /// Checks that start and goal are free and that the goal is reachable, so an impossible
    /// chart is an error before any training, not 1000 wasted episodes.
    pub fn new(
        map: Arc<GridMap>,
        start: Cell,
        goal: Cell,
        connectivity: Connectivity,
        encoding: Encoding,
        rewards: MazeRewards,
    ) -> Result<Self> {
        map.check_free(start, "start")?;
        map.check_free(goal, "goal")?;
        if start == goal {
            return Err(Error::invalid(
                format!("{}: the start and the goal are the same cell {start:?}", map.source),
                "choose a goal other than the start",
            ));
        }
        if super::shortest_path(&map, start, goal, connectivity).is_none() {
            let at = map.goal_at.map(|(l, c)| format!(":{l}:{c}")).unwrap_or_default();
            return Err(Error::invalid(
                format!(
                    "{}{at}: the goal (row {}, column {}) cannot be reached from the start (row {}, column {}) with {}-connected moves",
                    map.source,
                    goal.0,
                    goal.1,
                    start.0,
                    start.1,
                    u8::from(connectivity)
                ),
                "open a passage of free water ('.') between them, or move the start or goal",
            ));
        }
        let mut maze = Maze {
            observation: vec![0.0; encoding.observation_dim(&map)],
            map,
            start,
            goal,
            position: start,
            connectivity,
            encoding,
            rewards,
            episode_return: 0.0,
            view: MazeView::default(),
            visited: Vec::new(),
            field: Vec::new(),
            generator: None,
            block: ChartBlock::default(),
        };
        maze.load_chart_parts();
        maze.encode();
        Ok(maze)
    }

    /// The observation's extras (patch size, memory, guidance).
    pub fn with_view(mut self, view: MazeView) -> Result<Self> {
        if view.patch_size.is_multiple_of(2) || view.patch_size < 3 || view.patch_size > 31 {
            return Err(Error::invalid(
                format!("env.patch_size = {} is not an odd number from 3 to 31", view.patch_size),
                "give an odd side, e.g. 7, so that the vessel sits at the patch's centre",
            ));
        }
        self.view = view;
        self.observation = vec![0.0; self.encoding.observation_dim_with(&self.map, view)];
        self.load_chart_parts();
        self.encode();
        Ok(self)
    }

    /// Draws a new chart, start and goal from `generator` at every reset. The encoding must
    /// not depend on the chart's size.
    pub fn with_generator(mut self, generator: ChartGenerator) -> Result<Self> {
        generator.validate("env.chart_generator")?;
        if self.encoding == Encoding::Onehot {
            return Err(Error::invalid(
                "env.chart_generator draws charts of many sizes, but the onehot encoding has one input per cell of one chart",
                "use encoding = \"patch\" (or local, or coords)",
            ));
        }
        self.generator = Some(generator);
        Ok(self)
    }

    /// The per-chart parts: the visited flags and, with guidance, the distance field.
    fn load_chart_parts(&mut self) {
        let n = self.map.height() * self.map.width();
        self.visited.clear();
        self.visited.resize(n, false);
        if self.view.guidance {
            self.field = distance_field(&self.map, self.goal, self.connectivity);
        }
    }

    pub fn view(&self) -> MazeView {
        self.view
    }

    pub fn map(&self) -> &GridMap {
        &self.map
    }

    pub fn start(&self) -> Cell {
        self.start
    }

    pub fn goal(&self) -> Cell {
        self.goal
    }

    pub fn position(&self) -> Cell {
        self.position
    }

    pub fn connectivity(&self) -> Connectivity {
        self.connectivity
    }

    pub fn encoding(&self) -> Encoding {
        self.encoding
    }

    /// Puts the vessel at `cell` (for tracing, and for planning from another start).
    pub fn set_position(&mut self, cell: Cell) -> Result<()> {
        if cell.0 >= self.map.height() || cell.1 >= self.map.width() {
            return Err(Error::invalid(
                format!(
                    "position {cell:?} is off the {}x{} chart",
                    self.map.height(),
                    self.map.width()
                ),
                "give a row and column inside the chart",
            ));
        }
        self.position = cell;
        self.encode();
        Ok(())
    }

    fn blocked_or_edge(&self, r: isize, c: isize) -> bool {
        !self.map.in_bounds(r, c) || self.map.is_blocked((r as usize, c as usize))
    }

    fn encode(&mut self) {
        let (r, c) = self.position;
        let scale = |v: usize, n: usize| if n > 1 { v as f32 / (n - 1) as f32 } else { 0.0 };
        let w = self.map.width();
        if !self.visited.is_empty() {
            self.visited[r * w + c] = true;
        }
        match self.encoding {
            Encoding::Patch => {
                let k = self.view.patch_size;
                let half = (k / 2) as isize;
                let mut i = 0;
                for dr in -half..=half {
                    for dc in -half..=half {
                        let flag = self.blocked_or_edge(r as isize + dr, c as isize + dc);
                        self.observation[i] = if flag { 1.0 } else { 0.0 };
                        i += 1;
                    }
                }
                if self.view.memory {
                    for dr in -half..=half {
                        for dc in -half..=half {
                            let (nr, nc) = (r as isize + dr, c as isize + dc);
                            let seen = self.map.in_bounds(nr, nc) && self.visited[nr as usize * w + nc as usize];
                            self.observation[i] = if seen { 1.0 } else { 0.0 };
                            i += 1;
                        }
                    }
                }
                let (gr, gc) = (self.goal.0 as f64 - r as f64, self.goal.1 as f64 - c as f64);
                let d = gr.hypot(gc);
                let (ur, uc) = if d > 0.0 { (gr / d, gc / d) } else { (0.0, 0.0) };
                self.observation[i] = ur as f32;
                self.observation[i + 1] = uc as f32;
                self.observation[i + 2] = (d / (d + k as f64)) as f32;
            }
            Encoding::Coords | Encoding::Local => {
                self.observation[0] = scale(r, self.map.height());
                self.observation[1] = scale(c, self.map.width());
                if self.encoding == Encoding::Local {
                    for (k, (dr, dc)) in RING.iter().enumerate() {
                        let flag = self.blocked_or_edge(r as isize + dr, c as isize + dc);
                        self.observation[2 + k] = if flag { 1.0 } else { 0.0 };
                    }
                }
            }
            Encoding::Onehot => {
                self.observation.fill(0.0);
                self.observation[r * self.map.width() + c] = 1.0;
            }
        }
        if self.view.guidance {
            let (gr, gc) = self.guidance();
            let n = self.observation.len();
            self.observation[n - 2] = gr;
            self.observation[n - 1] = gc;
        }
    }

    /// The unit vector of the allowed move that lowers the distance to the goal the most
    /// (the first such in action order), `(0, 0)` at the goal or where no move lowers it.
    fn guidance(&self) -> (f32, f32) {
        let w = self.map.width();
        let here = self.field[self.position.0 * w + self.position.1];
        let mut best = (here, (0.0, 0.0));
        for ((nr, nc), _) in self.connectivity.neighbours(&self.map, self.position) {
            let d = self.field[nr * w + nc];
            if d < best.0 {
                let (dr, dc) = (nr as f64 - self.position.0 as f64, nc as f64 - self.position.1 as f64);
                let len = dr.hypot(dc);
                best = (d, ((dr / len) as f32, (dc / len) as f32));
            }
        }
        best.1
    }
}

/// The free-water distance to `goal` from every cell in moves (1 straight, sqrt(2)
/// diagonal), by Dijkstra over the maze's own moves; infinite where the goal cannot be
/// reached.
fn distance_field(map: &GridMap, goal: Cell, connectivity: Connectivity) -> Vec<f64> {
    use std::cmp::Reverse;
    let w = map.width();
    let mut dist = vec![f64::INFINITY; map.height() * w];
    let mut heap = std::collections::BinaryHeap::new();
    dist[goal.0 * w + goal.1] = 0.0;
    // Distances as integer milli-moves in the heap, so that it orders exactly.
    heap.push(Reverse((0u64, goal)));
    while let Some(Reverse((_, cell))) = heap.pop() {
        let d = dist[cell.0 * w + cell.1];
        // Moves are symmetric, so the neighbours from a cell are the cells it is reached from.
        for (next, cost) in connectivity.neighbours(map, cell) {
            let k = next.0 * w + next.1;
            if d + cost < dist[k] - 1e-12 {
                dist[k] = d + cost;
                heap.push(Reverse((((d + cost) * 1e6) as u64, next)));
            }
        }
    }
    dist
}

impl Env for Maze {
    fn observation_dim(&self) -> usize {
        self.observation.len()
    }

    fn num_actions(&self) -> usize {
        self.connectivity.num_actions()
    }

    /// Flags, scaled coordinates and the patch's distance term lie in [0, 1]; the unit
    /// vectors (the patch's goal direction, the guidance) in [-1, 1].
    fn observation_bounds(&self) -> (Vec<f32>, Vec<f32>) {
        let n = self.observation.len();
        let mut low = vec![0.0; n];
        let mut signed = |i: usize| low[i] = -1.0;
        if self.encoding == Encoding::Patch {
            let at = n - 3 - 2 * usize::from(self.view.guidance);
            signed(at);
            signed(at + 1);
        }
        if self.view.guidance {
            signed(n - 2);
            signed(n - 1);
        }
        (low, vec![1.0; n])
    }

    fn reset(&mut self, rng: &mut dyn RngCore) -> &[f32] {
        // A fixed chart reads nothing from the generator; a generated one draws a new chart.
        if let Some(g) = &self.generator {
            match g.next(&mut self.block, &self.map, rng) {
                Drawn::Chart(drawn) => {
                    self.map = Arc::new(drawn.map);
                    self.start = drawn.start;
                    self.goal = drawn.goal;
                }
                Drawn::Pair(start, goal) => {
                    self.start = start;
                    self.goal = goal;
                }
            }
        }
        self.position = self.start;
        self.episode_return = 0.0;
        if self.generator.is_some() {
            self.load_chart_parts();
        } else {
            self.visited.fill(false);
        }
        self.encode();
        &self.observation
    }

    fn step(&mut self, action: usize) -> Step<'_> {
        assert!(
            action < self.num_actions(),
            "maze action {action} is out of range 0..{}",
            self.num_actions()
        );
        let (dr, dc) = MOVES[action];
        let (r, c) = (self.position.0 as isize, self.position.1 as isize);
        let (nr, nc) = (r + dr, c + dc);
        let (reward, terminated) = if !self.map.in_bounds(nr, nc) {
            (self.rewards.step, false)
        } else {
            let next = (nr as usize, nc as usize);
            let corner_cut = dr != 0 && dc != 0 && (self.blocked_or_edge(r + dr, c) || self.blocked_or_edge(r, c + dc));
            if self.map.is_blocked(next) {
                self.position = next;
                (self.rewards.obstacle, true)
            } else if corner_cut {
                // The hull would scrape the reef's corner: a collision, the vessel stays.
                (self.rewards.obstacle, true)
            } else if next == self.goal {
                self.position = next;
                (self.rewards.goal, true)
            } else {
                self.position = next;
                (self.rewards.step, false)
            }
        };
        self.episode_return += reward;
        self.encode();
        Step {
            observation: &self.observation,
            reward,
            terminated,
            truncated: false,
        }
    }

    fn observation(&self) -> &[f32] {
        &self.observation
    }

    /// The episode return (the paper reads the maze's convergence from it).
    fn score(&self) -> f64 {
        self.episode_return
    }

    fn state(&self) -> Vec<f64> {
        vec![self.position.0 as f64, self.position.1 as f64]
    }

    fn set_state(&mut self, state: &[f64]) -> Result<()> {
        check_arity("the maze", state, 2)?;
        if state.iter().any(|v| *v < 0.0 || v.fract() != 0.0) {
            return Err(Error::invalid(
                format!("maze state {state:?} is not a cell"),
                "give a row and a column as whole numbers",
            ));
        }
        self.set_position((state[0] as usize, state[1] as usize))
    }

    fn scene(&self) -> Option<super::render::Scene<'_>> {
        let centre = |(r, c): Cell| (c as f64 + 0.5, r as f64 + 0.5);
        Some(super::render::Scene {
            map: &self.map,
            goal: centre(self.goal),
            goal_radius: 0.5,
            vessel: centre(self.position),
            heading: None,
        })
    }

    fn carry(&self) -> Vec<u64> {
        ChartGenerator::carry(self.generator.as_ref(), &self.block)
    }

    fn restore_carry(&mut self, carry: &[u64]) -> Result<()> {
        if let Some(map) = ChartGenerator::restore_carry(self.generator.as_ref(), &mut self.block, carry, "a maze")? {
            self.map = Arc::new(map);
        }
        Ok(())
    }
}
