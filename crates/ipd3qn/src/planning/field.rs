//! The free-water distance to a goal from every cell: Dijkstra from the goal over 8-way
//! moves (1 straight, sqrt 2 diagonal, no corner cutting past a blocked cell), so the
//! distance goes around islands and out of bays instead of through them. The vessel's
//! progress reward and its `geodesic` guidance read it.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::map::{Cell, Connectivity, GridMap};

/// Distances in cells, row-major; `f64::INFINITY` where the goal cannot be reached (and on
/// blocked cells).
#[derive(Debug, Clone)]
pub struct DistanceField {
    pub height: usize,
    pub width: usize,
    pub distance: Vec<f64>,
    /// Dijkstra's queue, kept so that a new goal (every episode, with random goals) costs
    /// no allocation.
    heap: BinaryHeap<Item>,
}

#[derive(Debug, Clone, PartialEq)]
struct Item(f64, usize);
impl Eq for Item {}
impl Ord for Item {
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .0
            .partial_cmp(&self.0)
            .unwrap_or(Ordering::Equal)
            .then(other.1.cmp(&self.1))
    }
}
impl PartialOrd for Item {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl DistanceField {
    /// The field of `goal` on `map`.
    pub fn new(map: &GridMap, goal: Cell) -> Self {
        let mut field = DistanceField {
            height: map.height(),
            width: map.width(),
            distance: vec![f64::INFINITY; map.height() * map.width()],
            heap: BinaryHeap::new(),
        };
        field.refill(map, goal);
        field
    }

    /// Recomputes the field for another goal, reusing the buffers (on another chart, a
    /// generated one say, they are resized).
    pub fn refill(&mut self, map: &GridMap, goal: Cell) {
        (self.height, self.width) = (map.height(), map.width());
        let w = self.width;
        self.distance.clear();
        self.distance.resize(map.height() * w, f64::INFINITY);
        self.heap.clear();
        // Each cell is pushed at most once per neighbour that lowers it (8), and the goal once:
        // room for that from the first fill means no reset on this chart allocates again.
        let bound = 8 * map.height() * w + 1;
        self.heap.reserve(bound.saturating_sub(self.heap.len()));
        if !map.is_blocked(goal) {
            self.distance[goal.0 * w + goal.1] = 0.0;
            self.heap.push(Item(0.0, goal.0 * w + goal.1));
        }
        while let Some(Item(d, i)) = self.heap.pop() {
            if d > self.distance[i] {
                continue;
            }
            // The moves are symmetric, so the neighbours of a cell are the cells it reaches.
            for ((r, c), cost) in Connectivity::Eight.neighbours(map, (i / w, i % w)) {
                let j = r * w + c;
                let nd = d + cost;
                if nd < self.distance[j] {
                    self.distance[j] = nd;
                    self.heap.push(Item(nd, j));
                }
            }
        }
    }

    pub fn at(&self, (r, c): Cell) -> f64 {
        self.distance[r * self.width + c]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::shortest_path::shortest_path;

    #[test]
    fn the_field_is_the_8_way_shortest_path_length_from_every_cell() {
        let m = GridMap::from_rows(&["S...#...", "..#.#.#.", "..#...#.", "..####..", ".......G"]).unwrap();
        let goal = (4, 7);
        let f = DistanceField::new(&m, goal);
        for r in 0..m.height() {
            for c in 0..m.width() {
                let expected = shortest_path(&m, (r, c), goal, Connectivity::Eight).map_or(f64::INFINITY, |p| p.length);
                assert!(
                    (f.at((r, c)) - expected).abs() < 1e-9 || f.at((r, c)) == expected,
                    "({r}, {c})"
                );
            }
        }
    }
}
