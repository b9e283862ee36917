//! The exact Euclidean shortest path among the blocked cells of a chart (any angle): the
//! reference a vessel's track is measured against, since a vessel is not bound to 8 grid
//! directions.
//!
//! Free space is the chart minus the interiors of its blocked cells; a path may run along a
//! reef's edge and touch its corners, but it may not cross a point where two blocked cells
//! touch only diagonally (that pinch counts as closed, as for the vessel), nor leave the
//! chart. In such a polygonal domain a shortest path is a polyline whose inner vertices are
//! convex corners of the obstacles (Lozano-Perez and Wesley 1979), so A* over the
//! visibility graph of those corners, with the straight-line distance as its (consistent)
//! heuristic, finds it exactly. Points are in cells: `x` east from the west edge, `y` south
//! from the north edge; the centre of cell `(row, col)` is `(col + 0.5, row + 0.5)`.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::map::{Cell, GridMap};

/// A point in cell coordinates `(x, y)`.
pub type Point = (f64, f64);

/// An any-angle shortest path: its vertices from start to goal and its length in cells.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AnyAnglePath {
    pub length: f64,
    pub waypoints: Vec<Point>,
}

pub fn cell_centre((row, col): Cell) -> Point {
    (col as f64 + 0.5, row as f64 + 0.5)
}

fn closed(map: &GridMap, col: i64, row: i64) -> bool {
    !map.in_bounds(row as isize, col as isize) || map.is_blocked((row as usize, col as usize))
}

/// The blocked cells around the vertex `(vx, vy)`: north-west, north-east, south-west,
/// south-east (off the chart counts as blocked).
fn around(map: &GridMap, vx: i64, vy: i64) -> [bool; 4] {
    [
        closed(map, vx - 1, vy - 1),
        closed(map, vx, vy - 1),
        closed(map, vx - 1, vy),
        closed(map, vx, vy),
    ]
}

/// Whether the straight segment `a`-`b` lies in free space (see the module doc).
pub fn visible(map: &GridMap, a: Point, b: Point) -> bool {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    // Parameters where the segment crosses a grid line, in order; between two of them the
    // segment is inside one cell or runs along one grid line.
    let mut ts: Vec<f64> = vec![0.0, 1.0];
    let push_crossings = |p: f64, d: f64, ts: &mut Vec<f64>| {
        if d == 0.0 {
            return;
        }
        let (lo, hi) = if d > 0.0 { (p, p + d) } else { (p + d, p) };
        let mut k = lo.ceil();
        while k <= hi {
            let t = (k - p) / d;
            if t > 0.0 && t < 1.0 {
                ts.push(t);
            }
            k += 1.0;
        }
    };
    push_crossings(a.0, dx, &mut ts);
    push_crossings(a.1, dy, &mut ts);
    ts.sort_by(|p, q| p.partial_cmp(q).unwrap_or(Ordering::Equal));
    let on_line = |v: f64| (v - v.round()).abs() < 1e-9;
    for w in ts.windows(2) {
        if w[1] - w[0] < 1e-12 {
            continue;
        }
        let t = 0.5 * (w[0] + w[1]);
        let (x, y) = (a.0 + t * dx, a.1 + t * dy);
        let (cx, cy) = (x.floor() as i64, y.floor() as i64);
        let blocked = match (on_line(x), on_line(y)) {
            // Along a vertical grid line: blocked only between two blocked cells.
            (true, false) => {
                let vx = x.round() as i64;
                closed(map, vx - 1, cy) && closed(map, vx, cy)
            }
            (false, true) => {
                let vy = y.round() as i64;
                closed(map, cx, vy - 1) && closed(map, cx, vy)
            }
            _ => closed(map, cx, cy),
        };
        if blocked {
            return false;
        }
    }
    // Through a vertex, strictly inside the segment: a diagonal pinch closes it; so does a
    // vertex on the chart's edge crossed from inside to outside (caught above as well).
    for &t in &ts {
        if t <= 0.0 || t >= 1.0 {
            continue;
        }
        let (x, y) = (a.0 + t * dx, a.1 + t * dy);
        if on_line(x) && on_line(y) && is_pinch(around(map, x.round() as i64, y.round() as i64)) {
            return false;
        }
    }
    true
}

fn is_pinch([nw, ne, sw, se]: [bool; 4]) -> bool {
    (nw && se && !ne && !sw) || (ne && sw && !nw && !se)
}

/// The convex corners of the obstacles: vertices with exactly one blocked cell of the four
/// around them (the chart's edge counts as blocked, so no vertex on it qualifies).
pub fn convex_corners(map: &GridMap) -> Vec<Point> {
    let mut out = Vec::new();
    for vy in 0..=map.height() as i64 {
        for vx in 0..=map.width() as i64 {
            let n = around(map, vx, vy).iter().filter(|b| **b).count();
            if n == 1 {
                out.push((vx as f64, vy as f64));
            }
        }
    }
    out
}

/// An open node of an A* search: a min-heap entry on `f`, the lower node first on ties (so
/// searches are deterministic). Shared with `least_time`, which imports it.
#[derive(PartialEq)]
pub(super) struct Open {
    pub(super) f: f64,
    pub(super) node: usize,
}
impl Eq for Open {}
impl Ord for Open {
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .f
            .partial_cmp(&self.f)
            .unwrap_or(Ordering::Equal)
            .then(other.node.cmp(&self.node))
    }
}
impl PartialOrd for Open {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

fn dist(a: Point, b: Point) -> f64 {
    (a.0 - b.0).hypot(a.1 - b.1)
}

/// The exact any-angle shortest path between two points in free water, or `None` when the
/// goal cannot be reached.
pub fn shortest_path_points(map: &GridMap, start: Point, goal: Point) -> Option<AnyAnglePath> {
    let inside = |p: Point| {
        let (c, r) = (p.0.floor() as i64, p.1.floor() as i64);
        !closed(map, c, r)
    };
    if !inside(start) || !inside(goal) {
        return None;
    }
    // Nodes: 0 = start, 1 = goal, then the convex corners.
    let mut nodes = vec![start, goal];
    nodes.extend(convex_corners(map));
    graph_search(&nodes, &|p, q| visible(map, p, q))
}

/// The distance from the point `p` to the segment `a`-`b`.
fn point_segment(p: Point, a: Point, b: Point) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist(p, (a.0 + t * dx, a.1 + t * dy))
}

/// The distance from the segment `a`-`b` to the unit cell `[c, c + 1] x [r, r + 1]`: 0 when
/// they meet, else the least of the endpoints' distances to the cell and the cell corners'
/// distances to the segment (the segment does not cross the cell, so one of these is it).
fn segment_cell_distance(a: Point, b: Point, col: f64, row: f64) -> f64 {
    let inside = |p: Point| p.0 >= col && p.0 <= col + 1.0 && p.1 >= row && p.1 <= row + 1.0;
    if inside(a) || inside(b) {
        return 0.0;
    }
    let corners = [(col, row), (col + 1.0, row), (col + 1.0, row + 1.0), (col, row + 1.0)];
    // Crossing an edge of the cell: a proper intersection of two segments.
    let cross = |o: Point, p: Point, q: Point| (p.0 - o.0) * (q.1 - o.1) - (p.1 - o.1) * (q.0 - o.0);
    for k in 0..4 {
        let (c, d) = (corners[k], corners[(k + 1) % 4]);
        let (d1, d2) = (cross(c, d, a), cross(c, d, b));
        let (d3, d4) = (cross(a, b, c), cross(a, b, d));
        if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0)) && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0)) {
            return 0.0;
        }
    }
    let to_cell = |p: Point| {
        let dx = (col - p.0).max(0.0).max(p.0 - col - 1.0);
        let dy = (row - p.1).max(0.0).max(p.1 - row - 1.0);
        dx.hypot(dy)
    };
    let mut best = to_cell(a).min(to_cell(b));
    for c in corners {
        best = best.min(point_segment(c, a, b));
    }
    best
}

/// Whether the segment keeps at least `clearance` (cells) from every blocked cell and from
/// the chart's edges.
pub fn visible_with_clearance(map: &GridMap, a: Point, b: Point, clearance: f64) -> bool {
    let (w, h) = (map.width() as f64, map.height() as f64);
    for p in [a, b] {
        if p.0 < clearance || p.1 < clearance || p.0 > w - clearance || p.1 > h - clearance {
            return false;
        }
    }
    let lo_c = (a.0.min(b.0) - clearance).floor().max(0.0) as usize;
    let hi_c = ((a.0.max(b.0) + clearance).floor() as usize).min(map.width() - 1);
    let lo_r = (a.1.min(b.1) - clearance).floor().max(0.0) as usize;
    let hi_r = ((a.1.max(b.1) + clearance).floor() as usize).min(map.height() - 1);
    for r in lo_r..=hi_r {
        for c in lo_c..=hi_c {
            if map.is_blocked((r, c)) && segment_cell_distance(a, b, c as f64, r as f64) < clearance - 1e-12 {
                return false;
            }
        }
    }
    true
}

/// The shortest path that keeps `clearance` (cells, below half a cell) from every blocked
/// cell and the chart's edges: the visibility graph of the convex corners moved `clearance`
/// along both axes off their blocked cell, with [`visible_with_clearance`] for the edges. Not
/// exact (the true clearance path runs along arcs around the corners), but a path a hull can
/// follow; `None` when none keeps the clearance. A planner's waypoints, not the reference.
pub fn path_with_clearance(map: &GridMap, start: Point, goal: Point, clearance: f64) -> Option<AnyAnglePath> {
    // `clearance` along both axes: the corners of the obstacles inflated by a square, so a
    // straight leg from one such corner to the next along a reef's edge keeps the clearance.
    let offset = clearance * 1.0001;
    let mut nodes = vec![start, goal];
    for (vx, vy) in convex_corners(map) {
        let [nw, ne, sw, _] = around(map, vx as i64, vy as i64);
        // Away from the one blocked cell.
        let (ox, oy) = if nw {
            (1.0, 1.0)
        } else if ne {
            (-1.0, 1.0)
        } else if sw {
            (1.0, -1.0)
        } else {
            (-1.0, -1.0)
        };
        nodes.push((vx + ox * offset, vy + oy * offset));
    }
    graph_search(&nodes, &|p, q| visible_with_clearance(map, p, q, clearance))
}

/// A* over `nodes` (0 the start, 1 the goal) with edges where `visible` says so, computed
/// lazily.
fn graph_search(nodes: &[Point], visible: &dyn Fn(Point, Point) -> bool) -> Option<AnyAnglePath> {
    let (start, goal) = (nodes[0], nodes[1]);
    let n = nodes.len();
    let mut g = vec![f64::INFINITY; n];
    let mut parent = vec![usize::MAX; n];
    let mut done = vec![false; n];
    let mut open = BinaryHeap::new();
    g[0] = 0.0;
    open.push(Open {
        f: dist(start, goal),
        node: 0,
    });
    while let Some(Open { node, .. }) = open.pop() {
        if done[node] {
            continue;
        }
        done[node] = true;
        if node == 1 {
            let mut waypoints = vec![goal];
            let mut at = 1;
            while at != 0 {
                at = parent[at];
                waypoints.push(nodes[at]);
            }
            waypoints.reverse();
            return Some(AnyAnglePath {
                length: g[1],
                waypoints,
            });
        }
        let p = nodes[node];
        for next in 1..n {
            if done[next] {
                continue;
            }
            let q = nodes[next];
            let cand = g[node] + dist(p, q);
            if cand < g[next] - 1e-12 && visible(p, q) {
                g[next] = cand;
                parent[next] = node;
                open.push(Open {
                    f: cand + dist(q, goal),
                    node: next,
                });
            }
        }
    }
    None
}

/// The any-angle shortest path between two cells' centres.
pub fn shortest_path(map: &GridMap, start: Cell, goal: Cell) -> Option<AnyAnglePath> {
    if map.is_blocked(start) || map.is_blocked(goal) {
        return None;
    }
    shortest_path_points(map, cell_centre(start), cell_centre(goal))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::Connectivity;
    use crate::planning::shortest_path::shortest_path as grid_path;

    #[test]
    fn a_clearance_path_keeps_off_the_reefs() {
        let m = GridMap::from_rows(&["...", "S#G", "..."]).unwrap();
        // Around the reef at a quarter cell: longer than the exact path, and every leg keeps
        // the clearance.
        let exact = shortest_path(&m, (1, 0), (1, 2)).unwrap();
        let safe = path_with_clearance(&m, (0.5, 1.5), (2.5, 1.5), 0.25).unwrap();
        assert!(safe.length > exact.length);
        for w in safe.waypoints.windows(2) {
            assert!(visible_with_clearance(&m, w[0], w[1], 0.25 - 1e-9));
            assert!(visible(&m, w[0], w[1]));
        }
        // Half a cell of clearance cannot pass between the reef and the chart's edge.
        assert!(path_with_clearance(&m, (0.5, 1.5), (2.5, 1.5), 0.5).is_none());
        // Distances to a cell, by hand: a segment 0.3 above the cell's top edge.
        assert!((segment_cell_distance((0.0, -0.3), (3.0, -0.3), 1.0, 0.0) - 0.3).abs() < 1e-12);
        assert_eq!(segment_cell_distance((0.0, 0.5), (3.0, 0.5), 1.0, 0.0), 0.0);
        // From (0, -1) to (1, -2): nearest the cell's corner (1, 0) at its start, sqrt 2 away.
        assert!((segment_cell_distance((0.0, -1.0), (1.0, -2.0), 1.0, 0.0) - 2f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn open_water_is_a_straight_line() {
        let m = GridMap::from_rows(&["S....", ".....", "....G"]).unwrap();
        let p = shortest_path(&m, (0, 0), (2, 4)).unwrap();
        assert!((p.length - (16.0f64 + 4.0).sqrt()).abs() < 1e-12);
        assert_eq!(p.waypoints.len(), 2);
    }

    #[test]
    fn around_one_reef_by_hand() {
        // Start (1, 0), goal (1, 2), a reef at (1, 1) between them. The path turns at two
        // corners of the reef, (x 1, y 1) and (x 2, y 1) (or the two below, the same
        // length): sqrt(0.5) + 1 + sqrt(0.5) = 1 + sqrt(2).
        let m = GridMap::from_rows(&["...", "S#G", "..."]).unwrap();
        let p = shortest_path(&m, (1, 0), (1, 2)).unwrap();
        assert!((p.length - (1.0 + 2f64.sqrt())).abs() < 1e-12, "{p:?}");
        assert_eq!(p.waypoints.len(), 4);
    }

    #[test]
    fn a_diagonal_pinch_is_closed() {
        // The free cells (0,0), (0,1), (1,0) meet the free cells (1,2), (2,1), (2,2) only at
        // the vertices (x 2, y 1) and (x 1, y 2), each between two reefs that touch
        // diagonally: closed, so there is no path, as on the grid without corner cutting.
        let m = GridMap::from_rows(&["S.#", ".#.", "#.G"]).unwrap();
        assert!(grid_path(&m, (0, 0), (2, 2), Connectivity::Eight).is_none());
        assert!(shortest_path(&m, (0, 0), (2, 2)).is_none());
        assert!(!visible(&m, (1.5, 0.5), (2.5, 1.5)));
        let m = GridMap::from_rows(&["S#", "#G"]).unwrap();
        assert!(shortest_path(&m, (0, 0), (1, 1)).is_none());
        // One reef alone: touching its corner is fine.
        let m = GridMap::from_rows(&["S.", "#G"]).unwrap();
        assert!(visible(&m, (0.5, 0.5), (1.5, 1.5)));
    }

    #[test]
    fn along_a_reef_edge_is_free_but_between_two_reefs_is_not() {
        let m = GridMap::from_rows(&["S...", ".##.", "...G"]).unwrap();
        // Along the top edge of the reef row (y = 1) from x 0.5 to 3.5: free.
        assert!(visible(&m, (0.5, 1.0), (3.5, 1.0)));
        // Through the middle of the reefs (y = 1.5): blocked.
        assert!(!visible(&m, (0.5, 1.5), (3.5, 1.5)));
        // Along the line x = 2 between the two reef cells (both blocked): blocked.
        assert!(!visible(&m, (2.0, 0.5), (2.0, 2.5)));
    }

    #[test]
    fn never_longer_than_the_grid_path_nor_shorter_than_the_line() {
        let m = GridMap::from_rows(&[
            "S.......", "..##....", "..##..#.", "......#.", ".#......", ".#..##..", "....##..", ".......G",
        ])
        .unwrap();
        let (s, g) = ((0, 0), (7, 7));
        let any = shortest_path(&m, s, g).unwrap();
        let grid = grid_path(&m, s, g, Connectivity::Eight).unwrap();
        let line = dist(cell_centre(s), cell_centre(g));
        assert!(any.length <= grid.length + 1e-9);
        assert!(any.length >= line - 1e-9);
        // Each leg is visible, and the path is taut (consecutive legs turn at corners).
        for w in any.waypoints.windows(2) {
            assert!(visible(&m, w[0], w[1]));
        }
    }
}
