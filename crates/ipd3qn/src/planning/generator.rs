//! Generated charts, for training one model over a distribution of charts (issue #14): a new
//! chart, start and goal drawn from the episode's generator at every reset.
//!
//! Two styles: `scattered` reefs (each cell equally likely, an exact count of them), and
//! `islands` (blobs grown from random seeds, like the shipped coast charts). The reef
//! fraction is drawn from its range and met exactly (`round(f * cells)` reefs), so it always
//! lands in range up to one cell. Start and goal are free, connected (4-way, which is also
//! 8-way without corner cutting), and at least a quarter of the chart's diagonal apart.
//!
//! With `every = K` a chart is kept for K episodes, each with a new start and goal on it.
//! The chart is then drawn from a seed that the K-th reset draws, and that seed and the reset
//! count are the env's carry ([`crate::env::Env::carry`]), so that a resumed run rebuilds the
//! chart in use and goes on bit-identically.

use rand::{Rng, RngCore, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::map::{Cell, GridMap, MAX_SIDE};

/// `[env.chart_generator]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ChartGenerator {
    /// `[min, max]` of each side, cells (height and width drawn separately).
    pub size: [usize; 2],
    /// `[min, max]` of the fraction of cells that are reefs.
    pub reef_fraction: [f64; 2],
    #[serde(default)]
    pub style: ChartStyle,
    /// A new chart every this many episodes (1: every episode); a new start and goal every
    /// episode either way.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub every: usize,
}

fn one() -> usize {
    1
}

fn is_one(k: &usize) -> bool {
    *k == 1
}

/// What a generator keeps between resets when `every > 1`: the resets so far and the seed of
/// the chart in use.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ChartBlock {
    pub resets: u64,
    pub chart_seed: u64,
}

impl ChartBlock {
    pub fn carry(&self) -> Vec<u64> {
        vec![self.resets, self.chart_seed]
    }
}

/// What a reset gets from [`ChartGenerator::next`].
#[derive(Debug, Clone)]
pub enum Drawn {
    /// A new chart with its start and goal.
    Chart(Box<GeneratedChart>),
    /// A new start and goal on the chart in use.
    Pair(Cell, Cell),
}

/// How the reefs lie.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum ChartStyle {
    /// Each reef at a uniformly random cell.
    #[default]
    Scattered,
    /// Reefs grown as blobs from random seed cells (one seed per 40 reef cells or so).
    Islands,
}

/// One drawn chart with its start and goal.
#[derive(Debug, Clone)]
pub struct GeneratedChart {
    pub map: GridMap,
    pub start: Cell,
    pub goal: Cell,
}

impl ChartGenerator {
    /// Checks the ranges; `what` names the config table in messages.
    pub fn validate(&self, what: &str) -> Result<()> {
        let [lo, hi] = self.size;
        if lo < 4 || lo > hi || hi > MAX_SIDE {
            return Err(Error::invalid(
                format!("{what}.size = [{lo}, {hi}] is not a range of sides from 4 to {MAX_SIDE}"),
                "give [min, max] with 4 <= min <= max, e.g. size = [16, 16]",
            ));
        }
        let [a, b] = self.reef_fraction;
        if !(a.is_finite() && b.is_finite() && 0.0 <= a && a <= b && b <= 0.6) {
            return Err(Error::invalid(
                format!("{what}.reef_fraction = [{a}, {b}] is not a range within [0, 0.6]"),
                "give [min, max], e.g. reef_fraction = [0.2, 0.3]; above 0.6 few charts stay connected",
            ));
        }
        if self.every == 0 {
            return Err(Error::invalid(
                format!("{what}.every = 0 is not a number of episodes"),
                "give 1 (a new chart every episode) or more, e.g. every = 10",
            ));
        }
        Ok(())
    }

    /// This reset's chart (or start and goal on the chart in use, `current`), advancing
    /// `block`. With `every = 1` the chart is drawn from `rng` itself, as it always was.
    pub fn next(&self, block: &mut ChartBlock, current: &GridMap, rng: &mut dyn RngCore) -> Drawn {
        if self.every <= 1 {
            return Drawn::Chart(Box::new(self.generate(rng)));
        }
        let new_chart = block.resets.is_multiple_of(self.every as u64);
        block.resets += 1;
        if new_chart {
            block.chart_seed = rng.next_u64();
            return Drawn::Chart(Box::new(self.chart_of(block.chart_seed)));
        }
        for _ in 0..64 {
            if let Some((start, goal)) = pick_pair(current, rng) {
                return Drawn::Pair(start, goal);
            }
        }
        // A chart whose pairs are rare (they exist: the chart was drawn with one): that pair.
        let c = self.chart_of(block.chart_seed);
        Drawn::Pair(c.start, c.goal)
    }

    /// The chart a block's seed gives.
    pub fn chart_of(&self, seed: u64) -> GeneratedChart {
        self.generate(&mut rand_chacha::ChaCha8Rng::seed_from_u64(seed))
    }

    /// An env's [`crate::env::Env::carry`]: the block when the chart is kept, else nothing.
    pub fn carry(generator: Option<&ChartGenerator>, block: &ChartBlock) -> Vec<u64> {
        match generator {
            Some(g) if g.every > 1 => block.carry(),
            _ => Vec::new(),
        }
    }

    /// An env's [`crate::env::Env::restore_carry`]: sets `block` and returns the chart to keep
    /// using, if any. `what` names a fixed-chart env in the error for a carry it cannot hold.
    pub fn restore_carry(
        generator: Option<&ChartGenerator>,
        block: &mut ChartBlock,
        carry: &[u64],
        what: &str,
    ) -> Result<Option<GridMap>> {
        let Some(g) = generator else {
            return if carry.is_empty() {
                Ok(None)
            } else {
                Err(Error::invalid(
                    format!("the checkpoint carries {carry:?} for {what} on a fixed chart"),
                    "resume from the checkpoint's own directory; do not edit its plan",
                ))
            };
        };
        let (restored, kept) = g.restore(carry)?;
        *block = restored;
        Ok(kept)
    }

    /// The block of a checkpoint's carry, and the chart in use if the next reset keeps it.
    pub fn restore(&self, carry: &[u64]) -> Result<(ChartBlock, Option<GridMap>)> {
        match carry {
            [] if self.every <= 1 => Ok((ChartBlock::default(), None)),
            &[resets, chart_seed] if self.every > 1 => {
                let block = ChartBlock { resets, chart_seed };
                let keep = !resets.is_multiple_of(self.every as u64);
                Ok((block, keep.then(|| self.chart_of(chart_seed).map)))
            }
            _ => Err(Error::invalid(
                format!(
                    "the checkpoint's chart carry {carry:?} does not fit env.chart_generator.every = {}",
                    self.every
                ),
                "resume from the checkpoint's own directory; do not edit its plan",
            )),
        }
    }

    /// Draws a chart, a start and a goal. Redraws (from the same generator) until start and
    /// goal can be connected; the draws are a pure function of the generator's state.
    pub fn generate(&self, rng: &mut dyn RngCore) -> GeneratedChart {
        loop {
            let h = rng.random_range(self.size[0]..=self.size[1]);
            let w = rng.random_range(self.size[0]..=self.size[1]);
            let f = if self.reef_fraction[0] == self.reef_fraction[1] {
                self.reef_fraction[0]
            } else {
                rng.random_range(self.reef_fraction[0]..=self.reef_fraction[1])
            };
            let reefs = (f * (h * w) as f64).round() as usize;
            let blocked = match self.style {
                ChartStyle::Scattered => scattered(h, w, reefs, rng),
                ChartStyle::Islands => islands(h, w, reefs, rng),
            };
            let map = GridMap::from_blocked(h, w, blocked, format!("generated {h}x{w} ({:?})", self.style));
            if let Some((start, goal)) = pick_pair(&map, rng) {
                return GeneratedChart { map, start, goal };
            }
        }
    }
}

/// Exactly `reefs` distinct cells, by a partial Fisher-Yates shuffle.
fn scattered(h: usize, w: usize, reefs: usize, rng: &mut dyn RngCore) -> Vec<bool> {
    let mut cells: Vec<usize> = (0..h * w).collect();
    let mut blocked = vec![false; h * w];
    for k in 0..reefs.min(h * w) {
        let j = rng.random_range(k..cells.len());
        cells.swap(k, j);
        blocked[cells[k]] = true;
    }
    blocked
}

/// `reefs` cells grown as blobs: seeds at random cells, then each step a random reef cell
/// adds one of its free 4-neighbours, until the count is met.
fn islands(h: usize, w: usize, reefs: usize, rng: &mut dyn RngCore) -> Vec<bool> {
    let n = h * w;
    let target = reefs.min(n);
    let mut blocked = vec![false; n];
    let mut land: Vec<usize> = Vec::with_capacity(target);
    let seeds = target.div_ceil(40).max(usize::from(target > 0));
    while land.len() < seeds.min(target) {
        let k = rng.random_range(0..n);
        if !blocked[k] {
            blocked[k] = true;
            land.push(k);
        }
    }
    let mut stuck = 0;
    while land.len() < target {
        let k = land[rng.random_range(0..land.len())];
        let (r, c) = (k / w, k % w);
        let next = match rng.random_range(0..4) {
            0 if r > 0 => k - w,
            1 if r + 1 < h => k + w,
            2 if c > 0 => k - 1,
            3 if c + 1 < w => k + 1,
            _ => continue,
        };
        if blocked[next] {
            // A blob grown into the whole chart's corner keeps failing: seed a new one.
            stuck += 1;
            if stuck > 64 {
                let k = rng.random_range(0..n);
                if !blocked[k] {
                    blocked[k] = true;
                    land.push(k);
                }
                stuck = 0;
            }
            continue;
        }
        stuck = 0;
        blocked[next] = true;
        land.push(next);
    }
    blocked
}

/// A free start, and a free goal in its 4-connected component at least a quarter of the
/// diagonal away; `None` after a few tries (the caller redraws the chart).
fn pick_pair(map: &GridMap, rng: &mut dyn RngCore) -> Option<(Cell, Cell)> {
    let (h, w) = (map.height(), map.width());
    let min_d = 0.25 * ((h * h + w * w) as f64).sqrt();
    for _ in 0..8 {
        let start = (rng.random_range(0..h), rng.random_range(0..w));
        if map.is_blocked(start) {
            continue;
        }
        let component = reachable(map, start);
        let far: Vec<Cell> = component
            .into_iter()
            .filter(|&(r, c)| {
                ((r as f64 - start.0 as f64).powi(2) + (c as f64 - start.1 as f64).powi(2)).sqrt() >= min_d
            })
            .collect();
        if !far.is_empty() {
            return Some((start, far[rng.random_range(0..far.len())]));
        }
    }
    None
}

/// The free cells 4-connected to `from`, in BFS order.
fn reachable(map: &GridMap, from: Cell) -> Vec<Cell> {
    let (h, w) = (map.height(), map.width());
    let mut seen = vec![false; h * w];
    let mut out = vec![from];
    seen[from.0 * w + from.1] = true;
    let mut i = 0;
    while i < out.len() {
        let (r, c) = out[i];
        i += 1;
        let near = [(r.wrapping_sub(1), c), (r + 1, c), (r, c.wrapping_sub(1)), (r, c + 1)];
        for (nr, nc) in near {
            if nr < h && nc < w && !seen[nr * w + nc] && !map.is_blocked((nr, nc)) {
                seen[nr * w + nc] = true;
                out.push((nr, nc));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::Connectivity;
    use crate::planning::shortest_path::shortest_path;
    use rand::SeedableRng;

    fn generator(style: ChartStyle) -> ChartGenerator {
        ChartGenerator {
            size: [12, 20],
            reef_fraction: [0.2, 0.35],
            style,
            every: 1,
        }
    }

    #[test]
    fn every_chart_is_connected_from_start_to_goal_with_its_reef_fraction_in_range() {
        for style in [ChartStyle::Scattered, ChartStyle::Islands] {
            let g = generator(style);
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
            for _ in 0..200 {
                let c = g.generate(&mut rng);
                let (h, w) = (c.map.height(), c.map.width());
                assert!((12..=20).contains(&h) && (12..=20).contains(&w));
                let f = c.map.land_fraction();
                let cell = 1.0 / (h * w) as f64;
                assert!(f >= 0.2 - cell && f <= 0.35 + cell, "{style:?}: {f}");
                assert!(!c.map.is_blocked(c.start) && !c.map.is_blocked(c.goal));
                assert!(shortest_path(&c.map, c.start, c.goal, Connectivity::Four).is_some());
                let d = ((c.start.0 as f64 - c.goal.0 as f64).powi(2) + (c.start.1 as f64 - c.goal.1 as f64).powi(2))
                    .sqrt();
                assert!(d >= 0.25 * ((h * h + w * w) as f64).sqrt());
            }
        }
    }

    #[test]
    fn islands_are_clumped_and_scattered_reefs_are_not() {
        // The share of a reef's 4-neighbours that are reefs too: about the fraction when
        // scattered, much more for grown blobs.
        let clumping = |style| {
            let g = ChartGenerator {
                size: [40, 40],
                reef_fraction: [0.3, 0.3],
                style,
                every: 1,
            };
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
            let c = g.generate(&mut rng);
            let (mut same, mut all) = (0, 0);
            for r in 1..39 {
                for col in 1..39 {
                    if c.map.is_blocked((r, col)) {
                        for n in [(r - 1, col), (r + 1, col), (r, col - 1), (r, col + 1)] {
                            all += 1;
                            same += usize::from(c.map.is_blocked(n));
                        }
                    }
                }
            }
            same as f64 / all as f64
        };
        let (s, i) = (clumping(ChartStyle::Scattered), clumping(ChartStyle::Islands));
        assert!(s < 0.4 && i > 0.6, "scattered {s}, islands {i}");
    }

    #[test]
    fn the_same_generator_state_draws_the_same_chart() {
        let g = generator(ChartStyle::Islands);
        let a = g.generate(&mut rand_chacha::ChaCha8Rng::seed_from_u64(9));
        let b = g.generate(&mut rand_chacha::ChaCha8Rng::seed_from_u64(9));
        assert_eq!((a.map, a.start, a.goal), (b.map, b.start, b.goal));
    }

    #[test]
    fn every_k_keeps_a_chart_for_k_resets_with_new_pairs_and_a_carry_rebuilds_it() {
        let g = ChartGenerator {
            every: 3,
            ..generator(ChartStyle::Islands)
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let mut block = ChartBlock::default();
        let mut map = GridMap::from_blocked(4, 4, vec![false; 16], "none".to_string());
        let mut charts = Vec::new();
        let mut pairs = std::collections::HashSet::new();
        for reset in 0..9 {
            match g.next(&mut block, &map, &mut rng) {
                Drawn::Chart(c) => {
                    assert!(reset % 3 == 0, "a new chart at reset {reset}");
                    map = c.map;
                    charts.push(map.clone());
                    pairs.insert((c.start, c.goal));
                }
                Drawn::Pair(start, goal) => {
                    assert!(reset % 3 != 0, "the chart kept at reset {reset}");
                    assert!(shortest_path(&map, start, goal, Connectivity::Four).is_some());
                    pairs.insert((start, goal));
                }
            }
            // Mid-block, the carry alone gives back the chart in use.
            let (restored, kept) = g.restore(&block.carry()).unwrap();
            assert_eq!(restored, block);
            assert_eq!(kept.as_ref(), (reset % 3 != 2).then_some(&map), "reset {reset}");
        }
        assert_eq!(charts.len(), 3);
        assert!(charts[0] != charts[1] && charts[1] != charts[2]);
        assert!(pairs.len() >= 7, "{pairs:?}");
        // every = 1 draws from the rng itself, as before `every` existed.
        let one = generator(ChartStyle::Islands);
        let mut a = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut b = a.clone();
        let Drawn::Chart(c) = one.next(&mut ChartBlock::default(), &map, &mut a) else {
            panic!("every = 1 draws a chart")
        };
        assert_eq!(c.map, one.generate(&mut b).map);
        assert!(one.restore(&[1, 2]).is_err() && g.restore(&[]).is_err());
    }

    #[test]
    fn bad_ranges_are_refused() {
        let mut g = generator(ChartStyle::Scattered);
        g.size = [20, 10];
        assert!(
            g.validate("env.chart_generator")
                .unwrap_err()
                .to_string()
                .contains("size = [20, 10]")
        );
        let mut g = generator(ChartStyle::Scattered);
        g.reef_fraction = [0.5, 0.9];
        assert!(
            g.validate("env.chart_generator")
                .unwrap_err()
                .to_string()
                .contains("reef_fraction")
        );
        let g = ChartGenerator {
            every: 0,
            ..generator(ChartStyle::Scattered)
        };
        assert!(
            g.validate("env.chart_generator")
                .unwrap_err()
                .to_string()
                .contains("every = 0")
        );
    }
}
