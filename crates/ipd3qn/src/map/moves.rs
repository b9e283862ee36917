//! The moves of a grid: 4-way (the paper's) or 8-way without corner cutting, and the
//! neighbours a path search expands.

use serde::{Deserialize, Serialize};

use super::{Cell, GridMap};

/// Which moves the vessel has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(try_from = "u8", into = "u8")]
pub enum Connectivity {
    /// Up, down, left, right: the paper's four actions.
    #[default]
    Four,
    /// The four plus the diagonals; a diagonal may not cut the corner of an obstacle.
    Eight,
}

impl TryFrom<u8> for Connectivity {
    type Error = String;
    fn try_from(v: u8) -> Result<Self, String> {
        match v {
            4 => Ok(Connectivity::Four),
            8 => Ok(Connectivity::Eight),
            other => Err(format!("connectivity {other} is not 4 or 8")),
        }
    }
}

impl From<Connectivity> for u8 {
    fn from(c: Connectivity) -> u8 {
        match c {
            Connectivity::Four => 4,
            Connectivity::Eight => 8,
        }
    }
}

/// Action `a` moves by `MOVES[a]` as `(d_row, d_col)`: up, down, left, right, then the
/// diagonals up-left, up-right, down-left, down-right.
pub(crate) const MOVES: [(isize, isize); 8] = [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)];

impl Connectivity {
    pub fn num_actions(self) -> usize {
        match self {
            Connectivity::Four => 4,
            Connectivity::Eight => 8,
        }
    }

    /// The free cells one move away, with the move's cost, for path search. A diagonal needs
    /// both cardinal cells beside it free (no corner cutting, as in the Moving AI benchmark).
    pub fn neighbours(self, map: &GridMap, (r, c): Cell) -> impl Iterator<Item = (Cell, f64)> + '_ {
        MOVES[..self.num_actions()].iter().filter_map(move |&(dr, dc)| {
            let (nr, nc) = (r as isize + dr, c as isize + dc);
            if !map.in_bounds(nr, nc) || map.is_blocked((nr as usize, nc as usize)) {
                return None;
            }
            if dr != 0
                && dc != 0
                && (map.is_blocked(((r as isize + dr) as usize, c)) || map.is_blocked((r, (c as isize + dc) as usize)))
            {
                return None;
            }
            let cost = if dr != 0 && dc != 0 {
                std::f64::consts::SQRT_2
            } else {
                1.0
            };
            Some(((nr as usize, nc as usize), cost))
        })
    }
}
