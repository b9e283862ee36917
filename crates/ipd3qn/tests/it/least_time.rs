//! The least-time reference against Zermelo's closed forms (issue #28): still water, a
//! uniform current on open water, and a vortex beside an island.

use ipd3qn::env::GridMap;
use ipd3qn::planning::any_angle::{self, Point};
use ipd3qn::planning::least_time::{Flow, least_time_route};
use rand::{Rng, SeedableRng};

fn open_water(n: usize) -> GridMap {
    let row = ".".repeat(n);
    let rows: Vec<&str> = (0..n).map(|_| row.as_str()).collect();
    GridMap::from_rows(&rows).unwrap()
}

fn still(speed: f64) -> Flow<'static> {
    Flow {
        speed,
        current: &|_| (0.0, 0.0),
        max_current: 0.0,
    }
}

/// Still water: time x U is the any-angle length, within 1% and never below it, on a
/// chart with reefs, over 30 random pairs.
#[test]
fn in_still_water_the_time_is_the_any_angle_length_over_u() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../maps/random-32-32-20.map")).unwrap();
    let map = GridMap::parse(&text, "random-32-32-20.map").unwrap();
    let free: Vec<(usize, usize)> = (0..map.height())
        .flat_map(|r| (0..map.width()).map(move |c| (r, c)))
        .filter(|&c| !map.is_blocked(c))
        .collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let speed = 0.02;
    let mut tried = 0;
    while tried < 30 {
        let s = free[rng.random_range(0..free.len())];
        let g = free[rng.random_range(0..free.len())];
        let Some(shortest) = any_angle::shortest_path(&map, s, g) else {
            continue;
        };
        tried += 1;
        let route = least_time_route(
            &map,
            any_angle::cell_centre(s),
            any_angle::cell_centre(g),
            still(speed),
            0.0,
        )
        .unwrap();
        let sailed = route.time_s * speed;
        assert!(
            sailed >= shortest.length * (1.0 - 1e-9) && sailed <= shortest.length * 1.01,
            "{s:?} -> {g:?}: time x U {sailed}, any-angle {}",
            shortest.length
        );
        assert!((route.length - sailed).abs() < 1e-9 * sailed.max(1.0));
    }
}

/// Zermelo in a uniform current: the straight route's ground speed is
/// `c.e + sqrt(U^2 - (c x e)^2)`, so its time is `L` over that; at 8 angles between the
/// current and the route, within 0.5%.
#[test]
fn in_a_uniform_current_the_time_is_zermelos_closed_form() {
    let map = open_water(40);
    let (speed, c) = (1.0, (0.0_f64, 0.6_f64)); // cells/s; the current flows south (+y)
    let current = move |_: Point| c;
    let flow = Flow {
        speed,
        current: &current,
        max_current: 0.6,
    };
    let start = (20.0, 20.0);
    for k in 0..8 {
        let angle = k as f64 * std::f64::consts::TAU / 8.0 + 0.3;
        let e = (angle.cos(), angle.sin());
        let length = 15.0;
        let goal = (start.0 + e.0 * length, start.1 + e.1 * length);
        let route = least_time_route(&map, start, goal, flow, 0.0).unwrap();
        let along = c.0 * e.0 + c.1 * e.1;
        let cross = c.0 * e.1 - c.1 * e.0;
        let closed_form = length / (along + (speed * speed - cross * cross).sqrt());
        let error = (route.time_s - closed_form) / closed_form;
        assert!(
            (0.0 - 1e-9..=0.005).contains(&error),
            "angle {angle:.2}: {} s against {closed_form} s",
            route.time_s
        );
    }
}

/// A leg the current's cross component makes impassable has no route: U below |c|, the
/// goal straight across the stream on open water with the stream over the whole chart.
#[test]
fn where_the_cross_current_reaches_u_there_is_no_route() {
    let map = open_water(20);
    let current = |_: Point| (0.0, 2.0); // south, twice the vessel's speed
    let flow = Flow {
        speed: 1.0,
        current: &current,
        max_current: 2.0,
    };
    // Due north, against it: no heading makes way.
    assert!(least_time_route(&map, (10.0, 15.0), (10.0, 5.0), flow, 0.0).is_none());
    // Due south, with it: 3 cells/s.
    let down = least_time_route(&map, (10.0, 5.0), (10.0, 15.0), flow, 0.0).unwrap();
    assert!((down.time_s - 10.0 / 3.0).abs() < 1e-9, "{}", down.time_s);
}

/// An island in the middle, a Rankine vortex centred on its north shore: north of the island
/// the vortex's flow runs east when its circulation is positive (clockwise seen from above)
/// and west when negative, and the other way south of it. An eastbound route passes north of
/// the island in the first case and south in the second.
#[test]
fn beside_a_vortex_the_route_takes_the_side_where_the_flow_runs_with_it() {
    let n = 41;
    let rows: Vec<String> = (0..n)
        .map(|r| {
            (0..n)
                .map(|c| {
                    if (17..24).contains(&r) && (17..24).contains(&c) {
                        '#'
                    } else {
                        '.'
                    }
                })
                .collect()
        })
        .collect();
    let rows: Vec<&str> = rows.iter().map(String::as_str).collect();
    let map = GridMap::from_rows(&rows).unwrap();
    let side = |circulation: f64| {
        // Centre (x 20.5, y 17), core 3 cells, computed in (north, east) as the env's
        // vortex is and mapped back to (x east, y south).
        let current = move |(x, y): Point| {
            let (north, east) = (-(y - 17.0), x - 20.5);
            let d = north.hypot(east);
            if d == 0.0 {
                return (0.0, 0.0);
            }
            let core = 3.0;
            let v = if d <= core {
                circulation * d / (std::f64::consts::TAU * core * core)
            } else {
                circulation / (std::f64::consts::TAU * d)
            };
            // Clockwise: the unit tangent in (north, east) is (-east, north) / d.
            let (vn, ve) = (-east / d * v, north / d * v);
            (ve, -vn)
        };
        let flow = Flow {
            speed: 1.0,
            current: &current,
            max_current: circulation.abs() / (std::f64::consts::TAU * 3.0),
        };
        let route = least_time_route(&map, (5.5, 20.5), (35.5, 20.5), flow, 0.0).unwrap();
        // The mean y of the vertices beside the island: north is y < 20.5.
        let beside: Vec<f64> = route
            .waypoints
            .iter()
            .filter(|p| (17.0..24.0).contains(&p.0))
            .map(|p| p.1)
            .collect();
        assert!(!beside.is_empty(), "{:?}", route.waypoints);
        if beside.iter().sum::<f64>() / (beside.len() as f64) < 20.5 {
            "north"
        } else {
            "south"
        }
    };
    // Peak 0.64 cells/s at the core's edge, 0.27 at the south shore.
    assert_eq!(side(12.0), "north");
    assert_eq!(side(-12.0), "south");
}
