//! The least-time route through a current: Zermelo's navigation problem (Zermelo 1931) on a
//! chart, the reference a vessel's time to the goal is measured against.
//!
//! A vessel that holds speed `U` through the water and steers so that its track over ground
//! runs along the unit direction `e` makes good, in the current `c`,
//!
//! ```text
//! g(e) = c.e + sqrt(U^2 - (c x e)^2)
//! ```
//!
//! (its velocity through the water, `U` long, cancels the cross component `c x e` and adds
//! to the along component). Where `|c x e| >= U`, or `g <= 0`, it cannot make way along `e`:
//! that leg is impassable. The time of a leg is the integral of `ds / g` along it.
//!
//! The method, after VISIR's graph search with current-aware edge times (Mannarini et al.
//! 2016):
//! 1. A* over the free cells' centres, each joined to the centres of the cells whose offset
//!    `(dc, dr)` is primitive (`gcd = 1`) with `max(|dc|, |dr|) <= 3`: 32 headings. The
//!    heuristic, the straight distance over the best ground speed anywhere, `U + |c|max`,
//!    never overestimates.
//! 2. The route found, and the any-angle shortest path cut into legs of about a cell, are
//!    each refined: a vertex is dropped where the direct leg is no slower, and each inner
//!    vertex is moved by a pattern search (steps from a quarter cell down to 1/2048 cell)
//!    while that lowers the time. The faster of the two is the route.
//!
//! The result is a route the vessel could sail, so its time is never below the true least
//! time, save the quadrature's error (two-point Gauss-Legendre on pieces of at most half a
//! cell: exact for a uniform current). Step 3 keeps it never slower than the shortest path
//! (and exact in still water); in a uniform current on open water the route is the straight leg, exact. Land
//! rules are [`super::any_angle::visible`]'s (or [`visible_with_clearance`]'s), off the
//! chart counts as blocked. Points are in cells, as in [`super::any_angle`]: `x` east, `y`
//! south.

use std::collections::BinaryHeap;

use super::any_angle::{self, Open, Point, cell_centre, visible, visible_with_clearance};
use crate::map::GridMap;

/// The water's velocity at a point, in cells per second along `(x, y)` (east, south).
pub type Current<'a> = &'a (dyn Fn(Point) -> (f64, f64) + Sync);

/// The vessel and the current: what a leg's time depends on.
#[derive(Clone, Copy)]
pub struct Flow<'a> {
    /// Speed through the water, cells per second.
    pub speed: f64,
    pub current: Current<'a>,
    /// The largest current speed anywhere on the chart, cells per second (for the heuristic;
    /// too small a value makes the search inexact, too large only slower).
    pub max_current: f64,
}

/// A least-time route: its vertices from start to goal, its time and its length.
#[derive(Debug, Clone, PartialEq)]
pub struct LeastTimeRoute {
    pub waypoints: Vec<Point>,
    /// Seconds.
    pub time_s: f64,
    /// Cells.
    pub length: f64,
}

/// Gauss-Legendre's two nodes on [0, 1] (exact for cubics).
const GAUSS: [f64; 2] = [0.211_324_865_405_187_1, 0.788_675_134_594_812_9];
/// The longest quadrature piece, cells.
const PIECE: f64 = 0.5;
/// The pattern search's finest step, cells.
const MIN_STEP: f64 = 1.0 / 2048.0;
/// The stencil's reach: offsets up to 3 cells, 32 headings.
const REACH: i64 = 3;

impl Flow<'_> {
    /// The ground speed along the unit direction `e` at `p`, or `None` where no heading makes
    /// way along it.
    pub fn ground_speed(&self, p: Point, e: Point) -> Option<f64> {
        let (cx, cy) = (self.current)(p);
        let along = cx * e.0 + cy * e.1;
        let cross = cx * e.1 - cy * e.0;
        let u2 = self.speed * self.speed - cross * cross;
        if u2 <= 0.0 {
            return None;
        }
        let g = along + u2.sqrt();
        (g > 0.0).then_some(g)
    }

    /// The time of the straight leg `a`-`b`, s; `None` where it is impassable.
    pub fn leg_time(&self, a: Point, b: Point) -> Option<f64> {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len = dx.hypot(dy);
        if len == 0.0 {
            return Some(0.0);
        }
        let e = (dx / len, dy / len);
        let pieces = (len / PIECE).ceil().max(1.0);
        let h = len / pieces;
        let mut time = 0.0;
        for k in 0..pieces as usize {
            for t in GAUSS {
                let s = (k as f64 + t) * h;
                let g = self.ground_speed((a.0 + e.0 * s, a.1 + e.1 * s), e)?;
                time += 0.5 * h / g;
            }
        }
        Some(time)
    }

    /// The time along a polyline, s.
    pub fn route_time(&self, points: &[Point]) -> Option<f64> {
        points.windows(2).map(|w| self.leg_time(w[0], w[1])).sum()
    }
}

/// The route with vertices dropped wherever the leg that replaces them is open (keeping
/// `clearance`) and costs at most `tolerance` (a fraction) more time than the legs it
/// replaces: fewer, longer legs for a guidance law to track. Not the reference.
pub fn simplify(map: &GridMap, route: &[Point], flow: &Flow<'_>, clearance: f64, tolerance: f64) -> Vec<Point> {
    let land = Land::new(map, clearance);
    let mut out = route.to_vec();
    drop_vertices(&mut out, &|a, b| land.leg(flow, a, b), tolerance);
    out
}

/// The time along `route` until it first comes within `radius` of `centre` (all in cells),
/// s: the time a vessel sailing it would be counted as reaching a goal circle. The whole
/// route's time when it never does.
pub fn time_to_circle(flow: &Flow<'_>, route: &[Point], centre: Point, radius: f64) -> Option<f64> {
    let inside = |p: Point| (p.0 - centre.0).hypot(p.1 - centre.1) <= radius;
    if route.first().is_some_and(|&p| inside(p)) {
        return Some(0.0);
    }
    let mut time = 0.0;
    for w in route.windows(2) {
        let (a, b) = (w[0], w[1]);
        // |a + t (b - a) - centre|^2 = radius^2: the smaller root, where the leg enters.
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let (fx, fy) = (a.0 - centre.0, a.1 - centre.1);
        let qa = dx * dx + dy * dy;
        let qb = 2.0 * (fx * dx + fy * dy);
        let qc = fx * fx + fy * fy - radius * radius;
        let disc = qb * qb - 4.0 * qa * qc;
        if qa > 0.0 && disc >= 0.0 {
            let t = (-qb - disc.sqrt()) / (2.0 * qa);
            if (0.0..=1.0).contains(&t) {
                return Some(time + flow.leg_time(a, (a.0 + t * dx, a.1 + t * dy))?);
            }
        }
        time += flow.leg_time(a, b)?;
    }
    Some(time)
}

/// Where a leg may run: free water, keeping `clearance` cells from land when above 0.
struct Land<'a> {
    map: &'a GridMap,
    clearance: f64,
    /// Blocked cells above and left of each grid vertex (a summed-area table), so that a leg
    /// whose box holds no land is passed without walking it.
    blocked: Vec<u32>,
}

impl<'a> Land<'a> {
    /// The time of the leg `a`-`b` where it runs in open water and makes way.
    fn leg(&self, flow: &Flow<'_>, a: Point, b: Point) -> Option<f64> {
        if self.open(a, b) { flow.leg_time(a, b) } else { None }
    }

    fn new(map: &'a GridMap, clearance: f64) -> Self {
        let (w, h) = (map.width(), map.height());
        let mut blocked = vec![0u32; (w + 1) * (h + 1)];
        for r in 0..h {
            for c in 0..w {
                blocked[(r + 1) * (w + 1) + c + 1] =
                    u32::from(map.is_blocked((r, c))) + blocked[r * (w + 1) + c + 1] + blocked[(r + 1) * (w + 1) + c]
                        - blocked[r * (w + 1) + c];
            }
        }
        Land {
            map,
            clearance,
            blocked,
        }
    }

    fn open(&self, a: Point, b: Point) -> bool {
        let (w, h) = (self.map.width() as f64, self.map.height() as f64);
        let m = self.clearance + 1e-9;
        let (x0, x1) = (a.0.min(b.0) - m, a.0.max(b.0) + m);
        let (y0, y1) = (a.1.min(b.1) - m, a.1.max(b.1) + m);
        if x0 > 0.0 && y0 > 0.0 && x1 < w && y1 < h {
            let (c0, c1) = (x0.floor() as usize, x1.floor() as usize + 1);
            let (r0, r1) = (y0.floor() as usize, y1.floor() as usize + 1);
            let stride = self.map.width() + 1;
            let at = |r: usize, c: usize| self.blocked[r * stride + c];
            if at(r1, c1) + at(r0, c0) == at(r0, c1) + at(r1, c0) {
                return true;
            }
        }
        if self.clearance > 0.0 {
            visible_with_clearance(self.map, a, b, self.clearance)
        } else {
            visible(self.map, a, b)
        }
    }
}

/// The least-time route from `start` to `goal` (points in free water, in cells), keeping
/// `clearance` cells from land (0: the land rules of the any-angle reference); `None` when
/// no route makes way to the goal.
pub fn least_time_route(
    map: &GridMap,
    start: Point,
    goal: Point,
    flow: Flow<'_>,
    clearance: f64,
) -> Option<LeastTimeRoute> {
    let land = Land::new(map, clearance);
    let graph = graph_route(&land, start, goal, &flow)
        .map(|route| refine(&land, pull(&route, &|a, b| land.leg(&flow, a, b)), &flow));
    let shortest = if clearance > 0.0 {
        any_angle::path_with_clearance(map, start, goal, clearance)
    } else {
        any_angle::shortest_path_points(map, start, goal)
    };
    let shortest = shortest.and_then(|p| Some((p.waypoints.clone(), flow.route_time(&p.waypoints)?)));
    let best = [graph, shortest]
        .into_iter()
        .flatten()
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    let (waypoints, time_s) = best;
    let length = waypoints
        .windows(2)
        .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
        .sum();
    Some(LeastTimeRoute {
        waypoints,
        time_s,
        length,
    })
}

/// The polyline with every leg cut into pieces of at most one cell, so that refinement can
/// bend it where the current pays.
fn densify(points: &[Point]) -> Vec<Point> {
    let mut out = vec![points[0]];
    for w in points.windows(2) {
        let (a, b) = (w[0], w[1]);
        let n = (a.0 - b.0).hypot(a.1 - b.1).ceil().max(1.0) as usize;
        for k in 1..=n {
            let t = k as f64 / n as f64;
            out.push((a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t));
        }
    }
    out
}

fn gcd(a: i64, b: i64) -> i64 {
    if b == 0 { a.abs() } else { gcd(b, a % b) }
}

/// Step 1: A* over the cell centres with the 32-heading stencil. Nodes are the cells
/// `row * width + col`, then the start and the goal.
fn graph_route(land: &Land<'_>, start: Point, goal: Point, flow: &Flow<'_>) -> Option<Vec<Point>> {
    let map = land.map;
    let (w, h) = (map.width() as i64, map.height() as i64);
    let cells = (w * h) as usize;
    let (s, gl) = (cells, cells + 1);
    let point = |n: usize| match n {
        n if n == s => start,
        n if n == gl => goal,
        n => cell_centre((n / w as usize, n % w as usize)),
    };
    let cell_of = |p: Point| (p.1.floor() as i64, p.0.floor() as i64);
    let (goal_r, goal_c) = cell_of(goal);
    let stencil: Vec<(i64, i64)> = (-REACH..=REACH)
        .flat_map(|dr| (-REACH..=REACH).map(move |dc| (dr, dc)))
        .filter(|&(dr, dc)| gcd(dr, dc) == 1)
        .collect();
    let best_speed = flow.speed + flow.max_current;
    let heuristic = |p: Point| (p.0 - goal.0).hypot(p.1 - goal.1) / best_speed;
    let mut g = vec![f64::INFINITY; cells + 2];
    let mut parent = vec![usize::MAX; cells + 2];
    let mut done = vec![false; cells + 2];
    let mut open = BinaryHeap::new();
    g[s] = 0.0;
    open.push(Open {
        f: heuristic(start),
        node: s,
    });
    let mut targets = Vec::with_capacity(64);
    while let Some(Open { node, .. }) = open.pop() {
        if std::mem::replace(&mut done[node], true) {
            continue;
        }
        if node == gl {
            let mut route = vec![goal];
            let mut at = gl;
            while at != s {
                at = parent[at];
                route.push(point(at));
            }
            route.reverse();
            return Some(route);
        }
        let p = point(node);
        let (r, c) = cell_of(p);
        targets.clear();
        if node == s {
            // From the start, every cell in reach (its own included).
            for dr in -REACH..=REACH {
                for dc in -REACH..=REACH {
                    targets.push((r + dr, c + dc));
                }
            }
        } else {
            targets.extend(stencil.iter().map(|&(dr, dc)| (r + dr, c + dc)));
        }
        let mut next: Vec<usize> = targets
            .iter()
            .filter(|&&(tr, tc)| tr >= 0 && tc >= 0 && tr < h && tc < w)
            .filter(|&&(tr, tc)| !map.is_blocked((tr as usize, tc as usize)))
            .map(|&(tr, tc)| (tr * w + tc) as usize)
            .collect();
        if (r - goal_r).abs() <= REACH && (c - goal_c).abs() <= REACH {
            next.push(gl);
        }
        for m in next {
            if done[m] {
                continue;
            }
            let q = point(m);
            let Some(t) = flow.leg_time(p, q) else { continue };
            let cand = g[node] + t;
            if cand < g[m] && land.open(p, q) {
                g[m] = cand;
                parent[m] = node;
                open.push(Open {
                    f: cand + heuristic(q),
                    node: m,
                });
            }
        }
    }
    None
}

/// Step 2: cut the route into legs of at most a cell, move each inner vertex by a pattern
/// search while the time falls (passes until one gains less than a part in 10^8), then drop
/// the vertices a direct leg makes no slower. Returns the route and its time.
fn refine(land: &Land<'_>, route: Vec<Point>, flow: &Flow<'_>) -> (Vec<Point>, f64) {
    let leg = |a: Point, b: Point| land.leg(flow, a, b);
    let mut route = densify(&route);
    let mut time = flow.route_time(&route).unwrap_or(f64::INFINITY);
    const MOVES: [(f64, f64); 8] = [
        (1.0, 0.0),
        (-1.0, 0.0),
        (0.0, 1.0),
        (0.0, -1.0),
        (1.0, 1.0),
        (1.0, -1.0),
        (-1.0, 1.0),
        (-1.0, -1.0),
    ];
    // Each vertex's pattern search starts at twice the step of its last gain, so a pass over
    // a route that has settled costs a few trials a vertex.
    let mut steps = vec![0.25_f64; route.len()];
    for _ in 0..60 {
        for i in 1..route.len().saturating_sub(1) {
            let (a, b) = (route[i - 1], route[i + 1]);
            let cost = |p: Point| Some(leg(a, p)? + leg(p, b)?);
            let Some(mut here) = cost(route[i]) else { continue };
            let mut step = (2.0 * steps[i]).min(0.25);
            let mut gained = MIN_STEP;
            while step >= MIN_STEP {
                let mut moved = false;
                for (dx, dy) in MOVES {
                    let p = (route[i].0 + dx * step, route[i].1 + dy * step);
                    if let Some(t) = cost(p)
                        && t < here - 1e-12
                    {
                        (route[i], here, moved) = (p, t, true);
                        gained = gained.max(step);
                    }
                }
                if !moved {
                    step *= 0.5;
                }
            }
            steps[i] = gained;
        }
        let before = time;
        time = flow.route_time(&route).unwrap_or(f64::INFINITY);
        if before - time <= 1e-8 * time {
            break;
        }
    }
    // Drop the vertices whose neighbours one leg joins no slower (collinear runs, mostly).
    drop_vertices(&mut route, &leg, 1e-12);
    let time = flow.route_time(&route).unwrap_or(f64::INFINITY);
    (route, time)
}

/// Drops each inner vertex whose neighbours one open leg joins in at most `1 + tolerance`
/// times the time of the two legs through it, in one pass from the start.
fn drop_vertices(route: &mut Vec<Point>, leg: &dyn Fn(Point, Point) -> Option<f64>, tolerance: f64) {
    let mut i = 1;
    while i + 1 < route.len() {
        let (a, p, b) = (route[i - 1], route[i], route[i + 1]);
        let via = leg(a, p).zip(leg(p, b)).map(|(x, y)| x + y);
        match (leg(a, b), via) {
            (Some(direct), Some(via)) if direct <= via * (1.0 + tolerance) => {
                route.remove(i);
            }
            _ => i += 1,
        }
    }
}

/// The route with runs of vertices replaced by one leg where that leg is open and sails no
/// slower: from each vertex kept, the leg is stretched forward while it stays so.
fn pull(route: &[Point], leg: &dyn Fn(Point, Point) -> Option<f64>) -> Vec<Point> {
    let times: Vec<f64> = route
        .windows(2)
        .map(|w| leg(w[0], w[1]).unwrap_or(f64::INFINITY))
        .collect();
    let mut out = vec![route[0]];
    let mut i = 0;
    while i + 1 < route.len() {
        let mut j = i + 1;
        let mut along = times[i];
        while j + 1 < route.len() {
            let further = along + times[j];
            if !leg(route[i], route[j + 1]).is_some_and(|t| t <= further * (1.0 + 1e-9)) {
                break;
            }
            along = further;
            j += 1;
        }
        out.push(route[j]);
        i = j;
    }
    out
}
