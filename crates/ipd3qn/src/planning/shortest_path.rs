use std::cmp::Ordering;
use std::collections::{BinaryHeap, VecDeque};

use crate::map::{Cell, Connectivity, GridMap};

/// An optimal path: its cells from start to goal (both included) and its length (moves for
/// 4-way; 1 straight and sqrt(2) diagonal for 8-way).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ShortestPath {
    pub length: f64,
    pub cells: Vec<Cell>,
}

/// The exact shortest path from `start` to `goal`, or `None` when the goal is unreachable.
/// 4-way: breadth-first search. 8-way: A* with the octile distance (admissible and
/// consistent, so the first time the goal is popped its cost is optimal), no corner cutting.
pub fn shortest_path(map: &GridMap, start: Cell, goal: Cell, connectivity: Connectivity) -> Option<ShortestPath> {
    if map.is_blocked(start) || map.is_blocked(goal) {
        return None;
    }
    match connectivity {
        Connectivity::Four => bfs(map, start, goal, Connectivity::Four),
        Connectivity::Eight => astar(map, start, goal),
    }
}

/// The fewest moves from `start` to `goal` (each straight or diagonal move one step, one
/// decision of the maze env): breadth-first search. The maze's least time, in steps; for
/// 4-way moves the shortest path's length.
pub fn least_moves(map: &GridMap, start: Cell, goal: Cell, connectivity: Connectivity) -> Option<usize> {
    if map.is_blocked(start) || map.is_blocked(goal) {
        return None;
    }
    bfs(map, start, goal, connectivity).map(|p| p.cells.len() - 1)
}

fn index(map: &GridMap, (r, c): Cell) -> usize {
    r * map.width() + c
}

fn unwind(map: &GridMap, parent: &[usize], start: Cell, goal: Cell) -> Vec<Cell> {
    let mut cells = vec![goal];
    let mut at = index(map, goal);
    let s = index(map, start);
    while at != s {
        at = parent[at];
        cells.push((at / map.width(), at % map.width()));
    }
    cells.reverse();
    cells
}

fn bfs(map: &GridMap, start: Cell, goal: Cell, connectivity: Connectivity) -> Option<ShortestPath> {
    let n = map.height() * map.width();
    let mut parent = vec![usize::MAX; n];
    let mut queue = VecDeque::new();
    parent[index(map, start)] = index(map, start);
    queue.push_back(start);
    while let Some(cell) = queue.pop_front() {
        if cell == goal {
            let cells = unwind(map, &parent, start, goal);
            return Some(ShortestPath {
                length: (cells.len() - 1) as f64,
                cells,
            });
        }
        for (next, _) in connectivity.neighbours(map, cell) {
            let i = index(map, next);
            if parent[i] == usize::MAX {
                parent[i] = index(map, cell);
                queue.push_back(next);
            }
        }
    }
    None
}

#[derive(PartialEq)]
struct Open {
    f: f64,
    g: f64,
    cell: usize,
}

impl Eq for Open {}

impl Ord for Open {
    fn cmp(&self, other: &Self) -> Ordering {
        // Min-heap on f, ties to the larger g (deeper nodes first).
        other.f.total_cmp(&self.f).then(self.g.total_cmp(&other.g))
    }
}

impl PartialOrd for Open {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

fn octile(a: Cell, b: Cell) -> f64 {
    let dr = a.0.abs_diff(b.0) as f64;
    let dc = a.1.abs_diff(b.1) as f64;
    dr.max(dc) + (std::f64::consts::SQRT_2 - 1.0) * dr.min(dc)
}

fn astar(map: &GridMap, start: Cell, goal: Cell) -> Option<ShortestPath> {
    let n = map.height() * map.width();
    let mut g = vec![f64::INFINITY; n];
    let mut parent = vec![usize::MAX; n];
    let mut closed = vec![false; n];
    let mut open = BinaryHeap::new();
    let s = index(map, start);
    g[s] = 0.0;
    parent[s] = s;
    open.push(Open {
        f: octile(start, goal),
        g: 0.0,
        cell: s,
    });
    while let Some(Open { g: cost, cell, .. }) = open.pop() {
        if closed[cell] {
            continue;
        }
        closed[cell] = true;
        let here = (cell / map.width(), cell % map.width());
        if here == goal {
            return Some(ShortestPath {
                length: cost,
                cells: unwind(map, &parent, start, goal),
            });
        }
        for (next, step) in Connectivity::Eight.neighbours(map, here) {
            let i = index(map, next);
            let ng = cost + step;
            if !closed[i] && ng < g[i] {
                g[i] = ng;
                parent[i] = cell;
                open.push(Open {
                    f: ng + octile(next, goal),
                    g: ng,
                    cell: i,
                });
            }
        }
    }
    None
}
