//! Range beams over the chart, and the segment test behind collisions: both walk the cells a
//! ray crosses in order, by Amanatides and Woo's traversal ("A fast voxel traversal algorithm
//! for ray tracing", Eurographics 1987), so the distance to the first blocked cell is exact,
//! not sampled.
//!
//! Coordinates here are in cells: `x` to the east from the chart's west edge, `y` to the
//! south from its north edge, so cell `(row, col)` is `[col, col + 1) x [row, row + 1)`.
//! A ray that passes exactly through a cell corner touches the three cells there; if any of
//! them is blocked (or off the chart), the ray stops at the corner. So a vessel cannot slip
//! between two reefs that touch only diagonally.

use crate::env::GridMap;

fn blocked_or_outside(map: &GridMap, col: i64, row: i64) -> bool {
    !map.in_bounds(row as isize, col as isize) || map.is_blocked((row as usize, col as usize))
}

/// The distance (in cells) along the ray from `(x, y)` in direction `(dx, dy)` (a unit
/// vector) to the first blocked cell or the chart's edge, at most `max_len`. 0 when the ray
/// starts in a blocked cell or off the chart.
pub fn ray_distance(map: &GridMap, x: f64, y: f64, dx: f64, dy: f64, max_len: f64) -> f64 {
    let (mut col, mut row) = (x.floor() as i64, y.floor() as i64);
    if blocked_or_outside(map, col, row) {
        return 0.0;
    }
    let step_x: i64 = if dx > 0.0 { 1 } else { -1 };
    let step_y: i64 = if dy > 0.0 { 1 } else { -1 };
    // Ray parameter at which the next vertical / horizontal cell boundary is crossed, and
    // the parameter between two such crossings.
    let next_boundary = |p: f64, cell: i64, d: f64| {
        if d > 0.0 {
            (cell as f64 + 1.0 - p) / d
        } else if d < 0.0 {
            (cell as f64 - p) / d
        } else {
            f64::INFINITY
        }
    };
    let mut t_max_x = next_boundary(x, col, dx);
    let mut t_max_y = next_boundary(y, row, dy);
    let t_delta_x = if dx != 0.0 { 1.0 / dx.abs() } else { f64::INFINITY };
    let t_delta_y = if dy != 0.0 { 1.0 / dy.abs() } else { f64::INFINITY };
    loop {
        let t = t_max_x.min(t_max_y);
        if t >= max_len {
            return max_len;
        }
        // A tie within rounding is a corner: all three cells beyond it count.
        let tie = (t_max_x - t_max_y).abs() <= 1e-12 * t.max(1.0);
        if tie {
            if blocked_or_outside(map, col + step_x, row)
                || blocked_or_outside(map, col, row + step_y)
                || blocked_or_outside(map, col + step_x, row + step_y)
            {
                return t;
            }
            col += step_x;
            row += step_y;
            t_max_x += t_delta_x;
            t_max_y += t_delta_y;
        } else if t_max_x < t_max_y {
            col += step_x;
            t_max_x += t_delta_x;
            if blocked_or_outside(map, col, row) {
                return t;
            }
        } else {
            row += step_y;
            t_max_y += t_delta_y;
            if blocked_or_outside(map, col, row) {
                return t;
            }
        }
    }
}

/// Whether the straight segment from `(x0, y0)` to `(x1, y1)` (cells) stays in free water
/// on the chart (touching a blocked cell, even at a corner, is not free).
pub fn segment_is_free(map: &GridMap, x0: f64, y0: f64, x1: f64, y1: f64) -> bool {
    let (dx, dy) = (x1 - x0, y1 - y0);
    let len = dx.hypot(dy);
    if len == 0.0 {
        return !blocked_or_outside(map, x0.floor() as i64, y0.floor() as i64);
    }
    ray_distance(map, x0, y0, dx / len, dy / len, len) >= len
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chart() -> GridMap {
        // 5x5, a reef at (1, 3) and one at (3, 1); the rest free.
        GridMap::from_rows(&["S....", "...#.", ".....", ".#...", "....G"]).unwrap()
    }

    #[test]
    fn beams_stop_at_reefs_and_edges_by_hand() {
        let m = chart();
        // From the centre of (2, 2) = (x 2.5, y 2.5).
        let (x, y) = (2.5, 2.5);
        // East: free to the edge at x = 5.
        assert!((ray_distance(&m, x, y, 1.0, 0.0, 10.0) - 2.5).abs() < 1e-12);
        // North (y decreasing): free to the edge at y = 0.
        assert!((ray_distance(&m, x, y, 0.0, -1.0, 10.0) - 2.5).abs() < 1e-12);
        // From (x 3.5, y 3.5) north: the reef (1, 3) spans y in [1, 2): hit at y = 2.
        assert!((ray_distance(&m, 3.5, 3.5, 0.0, -1.0, 10.0) - 1.5).abs() < 1e-12);
        // North-east from (x 2.5, y 2.5): reaches the corner (3, 2) of reef (1, 3) at t =
        // 0.5 sqrt(2): that corner belongs to the reef, so the beam stops there.
        let s = std::f64::consts::FRAC_1_SQRT_2;
        assert!((ray_distance(&m, 2.5, 2.5, s, -s, 10.0) - 0.5f64.sqrt()).abs() < 1e-9);
        // South-west likewise meets reef (3, 1)'s corner (2, 3).
        assert!((ray_distance(&m, 2.5, 2.5, -s, s, 10.0) - 0.5f64.sqrt()).abs() < 1e-9);
        // North-west runs to the chart's corner (0, 0): 2.5 sqrt(2).
        assert!((ray_distance(&m, 2.5, 2.5, -s, -s, 10.0) - 2.5 * 2f64.sqrt()).abs() < 1e-9);
        // A 3-4-5 ray east-south-east from (x 0.5, y 0.5): (0.8, 0.6); the first blocked cell
        // is off the chart at x = 5 (t = 5.625) unless a reef comes first: it passes (1, 3)?
        // At x in [3, 4) y = 0.5 + 0.75 (x - 0.5) is in [2.375, 3.125): rows 2-3, not 1. At
        // x in [1, 2), y in [0.875, 1.625): row 0-1, cols 1: free. Row 3 col 3: free. It
        // leaves through y = 5 at t = 7.5 or x = 5 at t = 5.625: the edge first.
        assert!((ray_distance(&m, 0.5, 0.5, 0.8, 0.6, 10.0) - 5.625).abs() < 1e-9);
        // Capped at the beam's range.
        assert_eq!(ray_distance(&m, 2.5, 2.5, 1.0, 0.0, 1.0), 1.0);
        // Starting in a reef: 0.
        assert_eq!(ray_distance(&m, 3.5, 1.5, 1.0, 0.0, 10.0), 0.0);
    }

    #[test]
    fn a_corner_cut_between_diagonal_reefs_is_blocked() {
        // Reefs at (0, 1) and (1, 0): the free cells (0, 0) and (1, 1) touch only at a corner.
        let m = GridMap::from_rows(&["S#", "#G"]).unwrap();
        assert!(!segment_is_free(&m, 0.5, 0.5, 1.5, 1.5));
        // Within one free cell it is free.
        assert!(segment_is_free(&m, 0.2, 0.2, 0.8, 0.7));
        // Across open water too.
        let open = GridMap::from_rows(&["S.", ".G"]).unwrap();
        assert!(segment_is_free(&open, 0.5, 0.5, 1.5, 1.5));
        // But not off the chart.
        assert!(!segment_is_free(&open, 1.5, 1.5, 2.5, 1.5));
    }
}
