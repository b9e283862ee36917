//! The 22 Imazu problems (Imazu 1987), as Sawada et al. 2021 and `tud_rl` give them.

use super::ship::ShipState;

/// The overtaken ship's speed in the Imazu cases, as a fraction of the others'.
pub const IMAZU_OVERTAKEN_SPEED: f64 = 0.7 / 1.8;

/// Time from the start to the common point, s (25 minutes).
pub const IMAZU_TIME_S: f64 = 25.0 * 60.0;

/// The targets' courses (degrees) of Imazu case `n` (1 to 22), as `tud_rl` gives them; a
/// course of 0 is the ship the own ship overtakes.
pub fn imazu_courses(n: usize) -> Option<&'static [f64]> {
    const CASES: [&[f64]; 22] = [
        &[180.0],
        &[270.0],
        &[0.0],
        &[45.0],
        &[180.0, 270.0],
        &[350.0, 315.0],
        &[0.0, 315.0],
        &[180.0, 270.0],
        &[330.0, 270.0],
        &[270.0, 15.0],
        &[90.0, 330.0],
        &[180.0, 315.0, 350.0],
        &[180.0, 10.0, 45.0],
        &[350.0, 315.0, 270.0],
        &[0.0, 315.0, 270.0],
        &[45.0, 90.0, 270.0],
        &[0.0, 10.0, 315.0],
        &[225.0, 345.0, 330.0],
        &[15.0, 345.0, 225.0],
        &[0.0, 345.0, 270.0],
        &[345.0, 15.0, 270.0],
        &[0.0, 315.0, 270.0],
    ];
    n.checked_sub(1).and_then(|i| CASES.get(i).copied())
}

/// Imazu case `n`: the own ship at `own` heading north at `own_speed`, and the targets'
/// states at the start, at `speed` (the overtaken one slower), each reaching the own ship's
/// position of [`IMAZU_TIME_S`] on at that moment.
pub fn imazu(n: usize, own: (f64, f64), own_speed: f64, speed: f64) -> Option<Vec<ShipState>> {
    let courses = imazu_courses(n)?;
    let meet = (own.0 + own_speed * IMAZU_TIME_S, own.1);
    Some(
        courses
            .iter()
            .map(|&deg| {
                let course = deg.to_radians();
                let v = if deg == 0.0 {
                    speed * IMAZU_OVERTAKEN_SPEED
                } else {
                    speed
                };
                ShipState {
                    north: meet.0 - v * course.cos() * IMAZU_TIME_S,
                    east: meet.1 - v * course.sin() * IMAZU_TIME_S,
                    course,
                    speed: v,
                }
            })
            .collect(),
    )
}

/// `"imazu-N"` as N, 1 to 22.
pub fn imazu_case(name: &str) -> Option<usize> {
    let n: usize = name.strip_prefix("imazu-")?.parse().ok()?;
    imazu_courses(n).map(|_| n)
}
