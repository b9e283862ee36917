//! Gymnasium's `render_mode="rgb_array"` for the chart envs: the chart, the goal and the
//! vessel as an RGB image, `height x width x 3` bytes in row-major order.
//!
//! Positions are in cell coordinates, `x` east and `y` south from the chart's north-west
//! corner (as [`super::usv::sensors`] uses), so the maze (cell centres) and the vessel
//! (anywhere) draw alike.

use crate::map::GridMap;

/// What a frame shows.
#[derive(Debug, Clone, Copy)]
pub struct Scene<'a> {
    pub map: &'a GridMap,
    /// The goal's centre, cells `(x, y)`.
    pub goal: (f64, f64),
    /// The goal region's radius, cells (the maze's is half a cell).
    pub goal_radius: f64,
    /// The vessel, cells `(x, y)`.
    pub vessel: (f64, f64),
    /// The heading psi (radians, from north toward east), for a vessel that has one.
    pub heading: Option<f64>,
}

/// An RGB image.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Frame {
    pub height: usize,
    pub width: usize,
    /// `height * width * 3` bytes, row-major, RGB.
    pub pixels: Vec<u8>,
}

pub const WATER: [u8; 3] = [206, 228, 246];
pub const LAND: [u8; 3] = [96, 96, 96];
pub const GOAL: [u8; 3] = [46, 160, 67];
pub const VESSEL: [u8; 3] = [214, 39, 40];

impl Frame {
    pub fn pixel(&self, row: usize, col: usize) -> [u8; 3] {
        let i = (row * self.width + col) * 3;
        [self.pixels[i], self.pixels[i + 1], self.pixels[i + 2]]
    }

    fn put(&mut self, row: usize, col: usize, rgb: [u8; 3]) {
        let i = (row * self.width + col) * 3;
        self.pixels[i..i + 3].copy_from_slice(&rgb);
    }
}

/// The pixels a side of a cell takes: a frame of about 512 pixels on its long side, at
/// least 2 and at most 32 a cell.
pub fn cell_px(map: &GridMap) -> usize {
    (512 / map.height().max(map.width())).clamp(2, 32)
}

/// Draws `scene` at `px` pixels a cell: the chart, the goal disc, the vessel's disc and,
/// with a heading, a line from its centre toward the bow.
pub fn rgb(scene: &Scene<'_>, px: usize) -> Frame {
    let map = scene.map;
    let (height, width) = (map.height() * px, map.width() * px);
    let mut frame = Frame {
        height,
        width,
        pixels: vec![0; height * width * 3],
    };
    for row in 0..height {
        for col in 0..width {
            let cell = (row / px, col / px);
            frame.put(row, col, if map.is_blocked(cell) { LAND } else { WATER });
        }
    }
    let s = px as f64;
    let disc = |frame: &mut Frame, (x, y): (f64, f64), radius: f64, rgb: [u8; 3]| {
        let (cx, cy, r) = (x * s, y * s, radius * s);
        let rows = ((cy - r).floor().max(0.0) as usize)..((cy + r).ceil().min(height as f64) as usize);
        for row in rows {
            let cols = ((cx - r).floor().max(0.0) as usize)..((cx + r).ceil().min(width as f64) as usize);
            for col in cols {
                // The pixel's centre inside the disc.
                if (col as f64 + 0.5 - cx).hypot(row as f64 + 0.5 - cy) <= r {
                    frame.put(row, col, rgb);
                }
            }
        }
    };
    disc(&mut frame, scene.goal, scene.goal_radius.max(0.5 / s), GOAL);
    let vessel_radius = 0.3;
    disc(&mut frame, scene.vessel, vessel_radius, VESSEL);
    if let Some(psi) = scene.heading {
        // North is -y, east is +x.
        let (dx, dy) = (psi.sin(), -psi.cos());
        let steps = (2.0 * vessel_radius * s).ceil() as usize * 2;
        for k in 0..=steps {
            let t = 2.0 * vessel_radius * k as f64 / steps as f64;
            let (x, y) = ((scene.vessel.0 + dx * t) * s, (scene.vessel.1 + dy * t) * s);
            if x >= 0.0 && y >= 0.0 && (x as usize) < width && (y as usize) < height {
                frame.put(y as usize, x as usize, VESSEL);
            }
        }
    }
    frame
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_chart_goal_and_vessel_land_on_their_pixels() {
        let map = GridMap::from_rows(&["S.#", "..G"]).unwrap();
        let scene = Scene {
            map: &map,
            goal: (2.5, 1.5),
            goal_radius: 0.5,
            // Off the pixel grid's lines, so that the heading line lies on one pixel row.
            vessel: (0.55, 0.55),
            heading: Some(std::f64::consts::FRAC_PI_2),
        };
        let f = rgb(&scene, 10);
        assert_eq!((f.height, f.width, f.pixels.len()), (20, 30, 20 * 30 * 3));
        assert_eq!(f.pixel(2, 22), LAND, "the reef at row 0, col 2");
        assert_eq!(f.pixel(1, 12), WATER);
        assert_eq!(f.pixel(15, 25), GOAL, "the goal's centre");
        assert_eq!(f.pixel(5, 5), VESSEL, "the vessel's centre");
        assert_eq!(f.pixel(5, 10), VESSEL, "the heading line points east");
        assert_eq!(f.pixel(0, 5), WATER, "and not north");
    }

    #[test]
    fn a_frame_is_about_512_pixels_on_its_long_side() {
        let map = GridMap::from_blocked(8, 16, vec![false; 128], "t");
        assert_eq!(cell_px(&map), 32);
        let big = GridMap::from_blocked(100, 300, vec![false; 30000], "t");
        assert_eq!(cell_px(&big), 2);
    }
}
