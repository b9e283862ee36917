//! The vessel env against Nomoto's closed forms, currents, beams and collisions.

use std::sync::Arc;

use ipd3qn::env::usv::current::{CurrentConfig, Vortex};
use ipd3qn::env::usv::vessel::Vessel;
use ipd3qn::env::usv::{Status, Usv};
use ipd3qn::env::{Env, GridMap, MazeEnv, UsvEnv};
use rand::SeedableRng;

const DEG: f64 = std::f64::consts::PI / 180.0;

/// An all-water chart of `n` x `n` cells with S at the south-west and G at the north-east.
pub(crate) fn open_chart(n: usize) -> GridMap {
    let mut rows = vec![".".repeat(n); n];
    rows[n - 1].replace_range(0..1, "S");
    rows[0].replace_range(n - 1..n, "G");
    let refs: Vec<&str> = rows.iter().map(|s| s.as_str()).collect();
    GridMap::from_rows(&refs).unwrap()
}

fn env_on(map: GridMap, configure: impl FnOnce(&mut UsvEnv)) -> Usv {
    let mut c = UsvEnv {
        rudder_commands_deg: Some(vec![-20.0, -10.0, 0.0, 10.0, 20.0]),
        ..Default::default()
    };
    configure(&mut c);
    let (s, g) = (map.start.unwrap(), map.goal.unwrap());
    let params = c.params(&map).unwrap();
    Usv::new(Arc::new(map), s, g, params).unwrap()
}

const ZERO: usize = 2;
const TEN: usize = 3;
const TWENTY: usize = 4;

#[test]
fn straight_ahead_in_a_uniform_current() {
    // Heading north, a 0.5 m/s current toward east: at (7.7175 t, 0.5 t) from the start.
    let mut env = env_on(open_chart(80), |c| {
        c.current = Some(CurrentConfig {
            speed: 0.5,
            direction_deg: 90.0,
            ..Default::default()
        });
    });
    let (n0, e0) = (1000.0, 1000.0);
    env.set_state(&[n0, e0, 0.0, 0.0, 0.0]).unwrap();
    let dt = env.params().decision_s;
    for k in 1..=20 {
        let step = env.step(ZERO);
        assert!(!step.terminated);
        let t = k as f64 * dt;
        let s = env.state();
        assert!((s[0] - (n0 + 7.7175 * t)).abs() < 1e-6, "north at {t} s: {}", s[0]);
        assert!((s[1] - (e0 + 0.5 * t)).abs() < 1e-6, "east at {t} s: {}", s[1]);
    }
}

#[test]
fn heading_after_one_time_constant_from_rest() {
    // From r = 0 with delta = 10 deg held: psi(T) = K delta (T - T (1 - 1/e)) = 73.03 deg.
    let mut env = env_on(open_chart(80), |c| c.decision_s = Some(107.3));
    env.set_state(&[10_000.0, 10_000.0, 0.0, 0.0, 10.0 * DEG]).unwrap();
    let _ = env.step(TEN);
    let psi = env.state()[2];
    let v = Vessel::mariner();
    let expected = v.k * 10.0 * DEG * 107.3 * (-1.0f64).exp();
    assert!((psi - expected).abs() < 1e-12);
    assert!((psi / DEG - 73.03).abs() < 0.005);
}

#[test]
fn the_rudder_reaches_20_deg_in_4_s() {
    let mut env = env_on(open_chart(80), |c| c.decision_s = Some(2.0));
    env.set_state(&[10_000.0, 10_000.0, 0.0, 0.0, 0.0]).unwrap();
    let _ = env.step(TWENTY);
    assert!((env.state()[4] - 10.0 * DEG).abs() < 1e-12);
    let _ = env.step(TWENTY);
    assert!((env.state()[4] - 20.0 * DEG).abs() < 1e-12);
    let _ = env.step(TWENTY);
    assert!(
        (env.state()[4] - 20.0 * DEG).abs() < 1e-12,
        "the command is also the limit of the ramp"
    );
}

/// A steady turn at 10 deg: a circle of radius U / (K delta) closed after 2 pi / (K delta).
fn steady_circle(current: Option<CurrentConfig>) -> (Vec<f64>, Vec<f64>) {
    let v = Vessel::mariner();
    let r = v.k * 10.0 * DEG;
    let period = std::f64::consts::TAU / r;
    let mut env = env_on(open_chart(80), |c| {
        c.decision_s = Some(period / 6.0);
        c.current = current;
    });
    let start = vec![10_000.0, 10_000.0, 0.0, r, 10.0 * DEG];
    env.set_state(&start).unwrap();
    for _ in 0..6 {
        let step = env.step(TEN);
        assert!(!step.terminated);
    }
    (start, env.state())
}

#[test]
fn a_steady_turn_closes_its_circle_and_drifts_with_the_current() {
    let v = Vessel::mariner();
    let r = v.k * 10.0 * DEG;
    assert!((v.speed / r - 239.0).abs() < 0.05, "radius {}", v.speed / r);
    assert!((std::f64::consts::TAU / r - 194.6).abs() < 0.05);
    let (start, end) = steady_circle(None);
    assert!(
        (end[0] - start[0]).abs() < 1e-3 && (end[1] - start[1]).abs() < 1e-3,
        "{end:?}"
    );
    assert!((end[2] - start[2] - std::f64::consts::TAU).abs() < 1e-9);
    let (start, end) = steady_circle(Some(CurrentConfig {
        speed: 0.5,
        direction_deg: 90.0,
        ..Default::default()
    }));
    let drift = end[1] - start[1];
    assert!((drift - 97.30).abs() < 0.01, "drift {drift}");
    assert!((end[0] - start[0]).abs() < 1e-3);
    // Half way round (3 of 6 decisions) the vessel is 2 U / r to starboard of its start.
    let mut env = env_on(open_chart(80), |c| c.decision_s = Some(std::f64::consts::TAU / r / 6.0));
    env.set_state(&[10_000.0, 10_000.0, 0.0, r, 10.0 * DEG]).unwrap();
    for _ in 0..3 {
        let _ = env.step(TEN);
    }
    let s = env.state();
    assert!((s[1] - 10_000.0 - 2.0 * v.speed / r).abs() < 1e-3 && (s[0] - 10_000.0).abs() < 1e-3);
}

#[test]
fn a_vortex_sets_the_vessel_along_its_profile() {
    // A vessel held still would be carried at the vortex's speed; here the env's current
    // observation (body frame, over U) at heading north reads (north, east) / U.
    let vortex = Vortex {
        north: 5000.0,
        east: 5000.0,
        core_m: 500.0,
        circulation: 5000.0,
    };
    let mut env = env_on(open_chart(40), |c| {
        c.current = Some(CurrentConfig {
            vortices: vec![vortex],
            ..Default::default()
        });
    });
    let beams = env.params().sensors.beams;
    for d in [250.0, 500.0, 1000.0, 2000.0] {
        env.set_state(&[5000.0 + d, 5000.0, 0.0, 0.0, 0.0]).unwrap();
        let obs = env.observation();
        let (surge, sway) = (obs[beams + 5] as f64, obs[beams + 6] as f64);
        let expected = vortex.tangential_speed(d) / Vessel::mariner().speed;
        assert!(surge.abs() < 1e-6, "north of a clockwise vortex the water flows east");
        assert!((sway - expected).abs() < 1e-6, "d {d}: {sway} vs {expected}");
    }
}

#[test]
fn beams_read_the_chart_by_hand() {
    // 6x6 cells of 100 m; a reef at row 2, column 4. The vessel at the centre of (2, 1),
    // heading east: the beam ahead meets the reef's west face at 250 m, the one astern the
    // chart's west edge at 150 m, the one to port (north) the north edge at 250 m, the one
    // to starboard the south edge at 350 m; range 400 m.
    let map = GridMap::from_rows(&["S.....", "......", "....#.", "......", "......", ".....G"]).unwrap();
    let mut env = env_on(map, |c| {
        c.cell_m = Some(100.0);
        c.sensors = Some(ipd3qn::env::usv::SensorConfig {
            beams: 4,
            sector_deg: 360.0,
            range_m: Some(400.0),
            range_cells: None,
        });
    });
    env.set_state(&[350.0, 150.0, 90.0 * DEG, 0.0, 0.0]).unwrap();
    let obs = env.observation();
    // Beams at 0, 90, 180, 270 deg from the heading: ahead (east), starboard (south),
    // astern (west), port (north).
    let expected = [250.0 / 400.0, 350.0 / 400.0, 150.0 / 400.0, 250.0 / 400.0];
    for (k, e) in expected.iter().enumerate() {
        assert!((obs[k] as f64 - e).abs() < 1e-6, "beam {k}: {} vs {e}", obs[k]);
    }
}

#[test]
fn cutting_the_corner_between_two_diagonal_reefs_is_a_collision() {
    // Reefs at (1, 2) and (2, 1) on a 4x4 chart of 100 m cells: the vessel at the centre of
    // (1, 1) heading south-east aims exactly at the corner they share.
    let map = GridMap::from_rows(&["S...", "..#.", ".#..", "...G"]).unwrap();
    let mut env = env_on(map, |c| {
        c.cell_m = Some(100.0);
        c.goal_radius_m = Some(10.0);
        c.decision_s = Some(20.0);
    });
    env.set_state(&[250.0, 150.0, 135.0 * DEG, 0.0, 0.0]).unwrap();
    let step = env.step(ZERO);
    assert!(step.terminated);
    assert_eq!(step.reward, -100.0 - 0.1);
    assert_eq!(env.status(), Status::Collision);
    // Stopped at the corner (200 m north, 200 m east), not beyond.
    let s = env.state();
    assert!((s[0] - 200.0).abs() < 1e-6 && (s[1] - 200.0).abs() < 1e-6, "{s:?}");
}

#[test]
fn leaving_the_chart_ends_the_episode() {
    let mut env = env_on(open_chart(8), |_| {});
    env.set_state(&[100.0, 1000.0, 180.0 * DEG, 0.0, 0.0]).unwrap();
    let step = env.step(ZERO);
    assert!(step.terminated);
    assert_eq!(env.status(), Status::LeftChart);
    assert!(env.state()[0].abs() < 1e-9);
}

#[test]
fn reaching_the_goal_pays_and_ends() {
    // Start two cells south of the goal, heading north: reached within two decisions.
    let map = GridMap::from_rows(&["..G..", ".....", "..S..", ".....", "....."]).unwrap();
    let mut env = env_on(map, |_| {});
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let _ = env.reset(&mut rng);
    assert!((env.state()[2]).abs() < 1e-12, "initial heading toward the goal: north");
    let mut total = 0.0;
    let mut ended = false;
    for _ in 0..3 {
        let step = env.step(ZERO);
        total += step.reward;
        if step.terminated {
            ended = true;
            break;
        }
    }
    assert!(ended);
    assert_eq!(env.status(), Status::Goal);
    // +100, the progress of the two cells to the goal's centre, and the time penalties.
    assert!(total > 100.0 + 1.0 && total < 100.0 + 2.0 + 1e-9, "{total}");
}

#[test]
fn random_episodes_are_reproducible_from_the_seed() {
    let run = |seed: u64| {
        let map = GridMap::from_rows(&[
            "S.......", "..##....", "..##..#.", "......#.", ".#......", ".#..##..", "....##..", ".......G",
        ])
        .unwrap();
        let mut env = env_on(map, |c| {
            c.random_start_goal = Some(true);
            c.current = Some(CurrentConfig {
                random: Some(ipd3qn::env::usv::current::RandomCurrent {
                    max_speed: 0.5,
                    vortices: 2,
                    core_m: [200.0, 400.0],
                    max_circulation: 2000.0,
                }),
                ..Default::default()
            });
        });
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut states = Vec::new();
        for ep in 0..5 {
            let _ = env.reset(&mut rng);
            states.push(env.state());
            for k in 0..30 {
                let step = env.step((k + ep) % 5);
                if step.terminated {
                    break;
                }
                states.push(env.state());
            }
        }
        states
    };
    assert_eq!(run(7), run(7));
    assert_ne!(run(7), run(8));
}

#[test]
fn any_angle_paths_on_the_shipped_charts_lie_between_the_line_and_the_8_way_path() {
    use ipd3qn::env::{Connectivity, parse_scenarios, shortest_path};
    use ipd3qn::planning::any_angle;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    type Cell = (usize, usize);
    let mut problems: Vec<(GridMap, Cell, Cell)> = Vec::new();
    for name in ["maps/default-8x8.txt", "maps/detour-8x8.txt"] {
        let m = GridMap::load(&root.join(name)).unwrap();
        let (s, g) = (m.start.unwrap(), m.goal.unwrap());
        problems.push((m, s, g));
    }
    let m = GridMap::load(&root.join("maps/random-32-32-20.map")).unwrap();
    let text = std::fs::read_to_string(root.join("maps/random-32-32-20-random-1.scen")).unwrap();
    for p in parse_scenarios(&text, "scen").unwrap().iter().step_by(8) {
        problems.push((m.clone(), p.start, p.goal));
    }
    assert!(problems.len() > 40);
    for (m, s, g) in &problems {
        let grid = shortest_path(m, *s, *g, Connectivity::Eight).unwrap().length;
        let any = any_angle::shortest_path(m, *s, *g).unwrap();
        let line = ((s.0 as f64 - g.0 as f64).powi(2) + (s.1 as f64 - g.1 as f64).powi(2)).sqrt();
        assert!(
            any.length <= grid + 1e-9 && any.length >= line - 1e-9,
            "{s:?} -> {g:?}: {} vs {grid} and {line}",
            any.length
        );
        for w in any.waypoints.windows(2) {
            assert!(any_angle::visible(m, w[0], w[1]));
        }
        // Consecutive legs sum to the length.
        let sum: f64 = any
            .waypoints
            .windows(2)
            .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
            .sum();
        assert!((sum - any.length).abs() < 1e-9);
    }
}

#[test]
fn random_pairs_on_a_chart_of_small_islands_of_water_still_reset() {
    // Free water only in two separate 1x2 pools: no pair is min_distance_m apart within one
    // pool, so the draw falls back to the farthest reachable cell instead of looping.
    let map = GridMap::from_rows(&["S.######", "########", "########", "######.G"]).unwrap();
    let mut env = env_on(map, |c| {
        c.random_start_goal = Some(true);
        c.min_distance_m = Some(1000.0);
    });
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    for _ in 0..5 {
        let _ = env.reset(&mut rng);
        let (n, e) = env.position_m();
        let (gn, ge) = env.goal_m();
        assert!((n - gn).hypot(e - ge) > 0.0, "start and goal differ");
    }
}

#[test]
fn lookahead_guidance_aims_at_the_farthest_cell_of_the_way_in_sight() {
    use ipd3qn::env::usv::Guidance;
    // A corridor up column 1, then east along row 1 to the goal. Heading north.
    let map = || {
        GridMap::from_rows(&[
            "##########",
            "#.......G#",
            "#.########",
            "#.########",
            "#.########",
            "#S########",
            "##########",
        ])
        .unwrap()
    };
    let obs_at = |guidance: Guidance, x: f64, y: f64| {
        let mut env = env_on(map(), |c| c.guidance = Some(guidance));
        let cell = env.params().cell_m;
        env.set_state(&[(7.0 - y) * cell, x * cell, 0.0, 0.0, 0.0]).unwrap();
        env.observation().to_vec()
    };
    let k = obs_at(Guidance::None, 1.5, 1.9).len();
    let bearing = |o: &[f32], i: usize| (o[i] as f64).atan2(o[i + 1] as f64).to_degrees();
    // In the turn's cell, 0.4 south of row 1's centre line: the next cell east is the
    // geodesic way (68.2 deg), and the 4th one along the row is in sight (84.3 deg).
    let o = obs_at(Guidance::GeodesicLookahead, 1.5, 1.9);
    assert_eq!(o.len(), k + 4);
    assert_eq!(&o[..k + 2], &obs_at(Guidance::Geodesic, 1.5, 1.9)[..]);
    assert!(
        (bearing(&o, k) - 1f64.atan2(0.4).to_degrees()).abs() < 1e-4,
        "{:?}",
        &o[k..]
    );
    assert!(
        (bearing(&o, k + 2) - 4f64.atan2(0.4).to_degrees()).abs() < 1e-4,
        "{:?}",
        &o[k..]
    );
    // One cell down the corridor the corner hides the row: the carrot is the corner cell's
    // centre, due north, where the way turns.
    let o = obs_at(Guidance::GeodesicLookahead, 1.5, 2.7);
    assert!(bearing(&o, k + 2).abs() < 1e-4, "{:?}", &o[k..]);
    // Along row 1, two cells before the goal: the chain ends at the goal, the carrot is its
    // centre, due east.
    let o = obs_at(Guidance::GeodesicLookahead, 6.5, 1.5);
    assert!((bearing(&o, k + 2) - 90.0).abs() < 1e-4, "{:?}", &o[k..]);
    // The maze has no slow turns: the option is refused there by name.
    let c = MazeEnv {
        encoding: ipd3qn::env::Encoding::Patch,
        guidance: Some(Guidance::GeodesicLookahead),
        ..Default::default()
    };
    assert!(c.view().unwrap_err().to_string().contains("geodesic_lookahead"));
}

#[test]
fn geodesic_guidance_points_the_free_water_way_relative_to_heading_and_course() {
    use ipd3qn::env::usv::Guidance;
    // Open water, the goal due east of the vessel, which heads north in a 2 m/s current
    // toward east: the way is 90 deg off the heading, and 90 - atan(2 / 7.7175) = 75.47 deg
    // off the course over ground.
    let mut rows = vec![".".repeat(20); 20];
    rows[10].replace_range(2..3, "S");
    rows[10].replace_range(17..18, "G");
    let refs: Vec<&str> = rows.iter().map(|s| s.as_str()).collect();
    let current = CurrentConfig {
        speed: 2.0,
        direction_deg: 90.0,
        ..Default::default()
    };
    let obs_with = |guidance: Guidance| {
        let mut env = env_on(GridMap::from_rows(&refs).unwrap(), |c| {
            c.guidance = Some(guidance);
            c.current = Some(current.clone());
        });
        let (n, e) = env.position_m();
        env.set_state(&[n, e, 0.0, 0.0, 0.0]).unwrap();
        env.observation().to_vec()
    };
    let plain = obs_with(Guidance::None);
    let geodesic = obs_with(Guidance::Geodesic);
    let course = obs_with(Guidance::GeodesicCourse);
    assert_eq!((geodesic.len(), course.len()), (plain.len() + 2, plain.len() + 4));
    assert_eq!(&geodesic[..plain.len()], &plain[..]);
    let k = plain.len();
    assert!(
        (geodesic[k] - 1.0).abs() < 1e-6 && geodesic[k + 1].abs() < 1e-6,
        "{:?}",
        &geodesic[k..]
    );
    assert_eq!(&course[..k + 2], &geodesic[..]);
    let off = (90.0 - (2.0f64 / 7.7175).atan().to_degrees()) * DEG;
    assert!((course[k + 2] as f64 - off.sin()).abs() < 1e-6, "{:?}", &course[k..]);
    assert!((course[k + 3] as f64 - off.cos()).abs() < 1e-6, "{:?}", &course[k..]);
}

#[test]
fn a_generated_chart_every_episode_keeps_the_observation_and_is_reproducible() {
    use ipd3qn::planning::generator::{ChartGenerator, ChartStyle};
    let mut c = UsvEnv {
        cell_m: Some(1000.0),
        decision_s: Some(16.0),
        chart_generator: Some(ChartGenerator {
            size: [10, 20],
            reef_fraction: [0.1, 0.3],
            style: ChartStyle::Islands,
            every: 1,
        }),
        ..Default::default()
    };
    let mut a = c.make().unwrap();
    let mut b = c.make().unwrap();
    let dim = a.observation_dim();
    let (mut ra, mut rb) = (
        rand_chacha::ChaCha8Rng::seed_from_u64(4),
        rand_chacha::ChaCha8Rng::seed_from_u64(4),
    );
    let mut sizes = std::collections::HashSet::new();
    for _ in 0..10 {
        let oa = a.reset(&mut ra).to_vec();
        let ob = b.reset(&mut rb).to_vec();
        assert_eq!(oa, ob);
        assert_eq!(oa.len(), dim);
        let map = a.inner().map().clone();
        assert_eq!(&map, b.inner().map());
        sizes.insert((map.height(), map.width()));
        // The vessel starts on free water of this chart, and a few steps run on it.
        let (n, e) = a.inner().position_m();
        let cell = ((map.height() as f64 - n / 1000.0) as usize, (e / 1000.0) as usize);
        assert!(!map.is_blocked(cell));
        for _ in 0..5 {
            let (sa, sb) = (a.step(2).reward, b.step(2).reward);
            assert_eq!(sa, sb);
        }
    }
    assert!(sizes.len() > 3, "{sizes:?}");
    // A chart beside a generator is an error.
    c.map = Some("maps/default-8x8.txt".into());
    assert!(c.make().unwrap_err().to_string().contains("env.map"));
}

#[test]
fn non_finite_states_are_refused_whichever_value_it_is() {
    let mut env = env_on(open_chart(8), |_| {});
    for i in 0..5 {
        for bad in [f64::NAN, f64::INFINITY] {
            let mut state = [1000.0, 1000.0, 0.5, 0.01, 0.1];
            state[i] = bad;
            let e = env.set_state(&state).unwrap_err().to_string();
            assert!(e.contains("not a finite number"), "{i}: {e}");
        }
    }
    // Out of range: the rudder beyond its limit, a position off the chart.
    assert!(env.set_state(&[1000.0, 1000.0, 0.0, 0.0, 90.0 * DEG]).is_err());
    assert!(env.set_state(&[-1.0, 1000.0, 0.0, 0.0, 0.0]).is_err());
    let v = env.params().vessel;
    let e = env
        .set_state(&[1000.0, 1000.0, 0.0, 1.01 * v.k * v.rudder_max, 0.0])
        .unwrap_err();
    assert!(e.to_string().contains("exceeds K delta_max"), "{e}");
    env.set_state(&[1000.0, 1000.0, 0.0, v.k * v.rudder_max, 0.0]).unwrap();
    env.set_state(&[1000.0, 1000.0, 0.5, 0.01, 0.1]).unwrap();
}

#[test]
fn time_and_track_end_at_the_moment_the_vessel_leaves_the_chart() {
    // Heading south, straight, 100 m from the southern edge in still water: off the chart
    // after exactly 100 / U s and 100 m, partway through a substep.
    let mut env = env_on(open_chart(8), |_| {});
    env.set_state(&[100.0, 1000.0, 180.0 * DEG, 0.0, 0.0]).unwrap();
    assert!(env.step(ZERO).terminated);
    let u = env.params().vessel.speed;
    let h = env.params().decision_s / env.params().substeps as f64;
    assert!((100.0 / u / h).fract() > 0.01, "the event falls inside a substep");
    assert!((env.time_s() - 100.0 / u).abs() < 1e-9, "time_s {}", env.time_s());
    assert!((env.sailed_m() - 100.0).abs() < 1e-9, "sailed {}", env.sailed_m());
}

#[test]
fn the_track_length_follows_the_arcs_of_the_turns() {
    // A hard turn on open water in still water: over ground the vessel sails at U all the
    // time, so its track is U t. Chords between 16 s decisions would cut every arc's corner.
    let mut env = ipd3qn::env::TimeLimit::new(env_on(open_chart(60), |c| c.decision_s = Some(16.0)), 30);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let _ = env.reset(&mut rng);
    env.inner_mut().set_state(&[15000.0, 15000.0, 0.0, 0.0, 0.0]).unwrap();
    let reference = ipd3qn::planners::rollout::Reference::of(env.inner(), false);
    let path = ipd3qn::planners::rollout::rollout(&mut env, "hard turn", &reference, &mut |_, _| TWENTY);
    assert_eq!(path.end_reason.name(), "step_limit");
    let u = env.inner().params().vessel.speed;
    let expected = u * path.track.time_s;
    assert!(
        (path.track.length_m - expected).abs() < 1e-6 * expected,
        "length {} m, U t = {expected} m",
        path.track.length_m
    );
    let chords: f64 = path
        .track
        .trajectory
        .windows(2)
        .map(|w| (w[1].north - w[0].north).hypot(w[1].east - w[0].east))
        .sum();
    assert!(chords < 0.99 * expected, "the decision chords are shorter: {chords}");
}

/// `env.current_observation`: "drift" is the current as GPS and compass measure it over the
/// last hold: 0 before the first, then, in a uniform current, exactly that current (in the
/// body frame, over U) while turning; in a vortex the average along the hold, not the value
/// at the vessel. "none" says nothing; "true" is the field at the vessel.
#[test]
fn the_current_the_vessel_observes_true_drift_or_none() {
    let make = |obs: &str, current: CurrentConfig| {
        let mut env = env_on(open_chart(80), |c| {
            c.current = Some(current);
            c.current_observation = Some(serde_json::from_value(serde_json::json!(obs)).unwrap());
        });
        env.set_state(&[20000.0, 20000.0, 0.3, 0.0, 0.0]).unwrap();
        env
    };
    let uniform = CurrentConfig {
        speed: 0.8,
        direction_deg: 60.0,
        ..Default::default()
    };
    let (mut truth, mut drift, mut none) = (
        make("true", uniform.clone()),
        make("drift", uniform.clone()),
        make("none", uniform.clone()),
    );
    let b = truth.params().sensors.beams;
    let current = |env: &Usv| {
        let o = env.observation();
        (o[b + 5], o[b + 6])
    };
    assert_eq!(current(&drift), (0.0, 0.0), "nothing measured before the first hold");
    assert_ne!(current(&truth), (0.0, 0.0));
    for _ in 0..5 {
        // A hard turn: the heading sweeps during the hold; the drift is still the current.
        for env in [&mut truth, &mut drift, &mut none] {
            let _ = env.step(TWENTY);
        }
        let (t, d) = (current(&truth), current(&drift));
        assert!(
            (t.0 - d.0).abs() < 1e-5 && (t.1 - d.1).abs() < 1e-5,
            "{t:?} against {d:?}"
        );
        assert_eq!(current(&none), (0.0, 0.0));
    }
    // Beside a vortex the hold's average differs from the value where the vessel ends.
    let vortex = CurrentConfig {
        vortices: vec![Vortex {
            north: 20000.0,
            east: 21500.0,
            core_m: 800.0,
            circulation: 20000.0,
        }],
        ..Default::default()
    };
    let (mut truth, mut drift) = (make("true", vortex.clone()), make("drift", vortex));
    let _ = truth.step(ZERO);
    let _ = drift.step(ZERO);
    let (t, d) = (current(&truth), current(&drift));
    assert!((t.0 - d.0).abs() + (t.1 - d.1).abs() > 1e-3, "{t:?} against {d:?}");
}

/// The shield: a planner that holds its rudder amidships toward the chart's edge leaves the
/// chart without it; with it, the vetoed command is replaced by the nearest safe one and the
/// vessel is still on the chart at the step limit. The planner's name says it was shielded.
#[test]
fn the_shield_vetoes_commands_that_no_recovery_keeps_off_land() {
    let run = |shield: Option<ipd3qn::env::usv::ShieldConfig>| {
        let mut env = ipd3qn::env::TimeLimit::new(env_on(open_chart(40), |c| c.decision_s = Some(16.0)), 120);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let _ = env.reset(&mut rng);
        // 3 km south of the north edge, heading north.
        let north = 40.0 * env.inner().params().cell_m - 3000.0;
        env.inner_mut().set_state(&[north, 10000.0, 0.0, 0.0, 0.0]).unwrap();
        env.inner_mut().set_shield(shield);
        let reference = ipd3qn::planners::rollout::Reference::of(env.inner(), false);
        ipd3qn::planners::rollout::rollout(&mut env, "straight", &reference, &mut |_, _| ZERO)
    };
    let bare = run(None);
    assert_eq!(
        (bare.planner.as_str(), bare.end_reason.name()),
        ("straight", "left_chart")
    );
    let shielded = run(Some(ipd3qn::env::usv::ShieldConfig::new(120.0)));
    assert_eq!(shielded.planner, "straight+shield");
    assert_eq!(shielded.end_reason.name(), "step_limit", "{:?}", shielded.end_reason);
    // It turned: some decision's rudder is not amidships.
    assert!(shielded.track.trajectory.iter().any(|p| p.delta.abs() > 1e-6));
    // A horizon that is not a positive time is an error that names the key.
    let c = UsvEnv {
        shield: Some(ipd3qn::env::usv::ShieldConfig::new(-1.0)),
        ..Default::default()
    };
    let err = c.params(&open_chart(10)).unwrap_err().to_string();
    assert!(err.contains("env.shield.horizon_s = -1"), "{err}");
}

/// `train.shield`'s env (`ShieldedEnv`): at every decision it executes the shield's verdict
/// on the agent's command and adds `usv_rewards.shield_veto` where the verdict overrode it,
/// and is otherwise the env itself: the same observation, reward and end as the bare env
/// stepped with the verdict's command. Holding amidships toward the chart's edge, the veto
/// happens, and the vessel stays on the chart. With relative actions the agent's choice
/// reaches the shield as the autopilot's rudder command.
#[test]
fn the_shielded_training_env_executes_the_shields_command_and_charges_the_veto() {
    use ipd3qn::env::usv::{ActionSpace, ShieldConfig, UsvRewards};
    use ipd3qn::planners::shield::{Shield, ShieldedEnv};
    let veto = -7.0;
    for relative in [false, true] {
        let make = || {
            let mut env = ipd3qn::env::TimeLimit::new(
                env_on(open_chart(40), |c| {
                    c.decision_s = Some(16.0);
                    c.shield = Some(ShieldConfig::new(120.0));
                    c.usv_rewards = Some(UsvRewards {
                        shield_veto: veto,
                        ..Default::default()
                    });
                    if relative {
                        c.action = Some(ActionSpace::Relative);
                        c.heading_offsets_deg = Some(vec![-60.0, 0.0, 60.0]);
                    }
                }),
                120,
            );
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
            let _ = env.reset(&mut rng);
            let north = 40.0 * env.inner().params().cell_m - 3000.0;
            env.inner_mut().set_state(&[north, 10000.0, 0.0, 0.0, 0.0]).unwrap();
            env
        };
        let mut bare = make();
        let mut shielded = ShieldedEnv::new(make()).expect("the env has a shield");
        let config = bare.inner().params().shield.unwrap();
        // Amidships, or 60 degrees to port of the guidance toward the goal in the north-east
        // corner: about north, at the chart's edge 3 km ahead.
        let agent = if relative { 0 } else { ZERO };
        let (mut vetoes, mut steps) = (0, 0);
        loop {
            let proposed = bare.inner().rudder_index(agent);
            let space = bare.inner().params().action;
            bare.inner_mut().set_action_space(ActionSpace::Rudder);
            let verdict = Shield(&config).filter(&bare, proposed);
            let b = bare.step(verdict.action);
            let (b_obs, b_reward, b_end) = (b.observation.to_vec(), b.reward, (b.terminated, b.truncated));
            bare.inner_mut().set_action_space(space);
            let s = shielded.step(agent);
            let expected = b_reward + if verdict.action != proposed { veto } else { 0.0 };
            assert_eq!(s.observation, &b_obs[..], "step {steps}");
            assert_eq!(s.reward, expected, "step {steps}");
            assert_eq!((s.terminated, s.truncated), b_end, "step {steps}");
            vetoes += usize::from(verdict.action != proposed);
            steps += 1;
            if b_end.0 || b_end.1 {
                break;
            }
        }
        assert!(vetoes > 0, "relative {relative}: the shield never stepped in");
        assert_eq!(shielded.interventions(), vetoes as u64);
        assert_ne!(bare.inner().status(), Status::LeftChart, "relative {relative}");
        assert_eq!(shielded.score(), bare.score(), "the score is the env's own return");
    }
}

/// `env.action = "relative"`: action k steers the guidance direction plus the k-th heading
/// offset through the autopilot (PD, the LOS planner's default gains) to the nearest rudder
/// command, and holding the 0 offset follows the route where a held rudder does not.
#[test]
fn relative_actions_steer_the_guidance_direction_plus_their_offset() {
    use ipd3qn::env::usv::{ActionSpace, vessel};
    let relative = |map: GridMap| {
        env_on(map, |c| {
            c.action = Some(ActionSpace::Relative);
            c.heading_offsets_deg = Some(vec![-60.0, -30.0, 0.0, 30.0, 60.0]);
        })
    };
    // On the open chart from the south-west corner cell's centre the carrot lies to the
    // north-east. Heading along it, the 0 offset asks for no rudder.
    let mut env = relative(open_chart(12));
    assert_eq!(env.num_actions(), 5);
    let cell = env.params().cell_m;
    env.set_state(&[0.5 * cell, 0.5 * cell, 0.0, 0.0, 0.0]).unwrap();
    // The carrot, from the 0-offset command at headings either side: the command flips
    // sign where the heading crosses the guidance direction.
    let at = |env: &mut Usv, psi_deg: f64, action: usize| {
        env.set_state(&[0.5 * cell, 0.5 * cell, psi_deg * DEG, 0.0, 0.0])
            .unwrap();
        env.params().rudder_commands[env.relative_rudder(action)] / DEG
    };
    assert_eq!(at(&mut env, 45.0, 2), 0.0, "along the diagonal way, no rudder");
    assert_eq!(at(&mut env, 0.0, 2), 20.0, "heading north of the way: starboard");
    assert_eq!(at(&mut env, 90.0, 2), -20.0, "heading east of the way: port");
    // The offsets: 30 deg to port of the way at 45 deg is 15 deg: 30 deg off, full port.
    assert_eq!(at(&mut env, 45.0, 1), -20.0);
    assert_eq!(at(&mut env, 45.0, 3), 20.0);
    // The autopilot's own law, by hand at a heading 8 deg to port of the way, turning at
    // r: delta_c = 2 * 8 deg - (T / 2) r.
    let v = env.params().vessel;
    let r = 0.002;
    env.set_state(&[0.5 * cell, 0.5 * cell, 37.0 * DEG, r, 0.0]).unwrap();
    let wanted = 2.0 * 8.0 * DEG - 0.5 * v.t * r;
    let by_hand = vessel::nearest_command(&env.params().rudder_commands, wanted);
    assert_eq!(env.relative_rudder(2), by_hand);
    assert_eq!(
        env.rudder_index(2),
        by_hand,
        "in a relative env an action is its offset"
    );

    // Holding the 0 offset from a start heading north reaches the goal in the north-east;
    // holding the zero rudder there leaves the chart at its north edge.
    let run = |mut env: Usv, action: usize| {
        env.set_state(&[0.5 * cell, 0.5 * cell, 0.0, 0.0, 0.0]).unwrap();
        for _ in 0..400 {
            if env.step(action).terminated {
                break;
            }
        }
        env.status()
    };
    assert_eq!(run(relative(open_chart(12)), 2), Status::Goal);
    assert_eq!(run(env_on(open_chart(12), |_| {}), ZERO), Status::LeftChart);
    // A planner steps rudder commands in the same env once it says so.
    let mut env = relative(open_chart(12));
    env.set_action_space(ActionSpace::Rudder);
    assert_eq!(env.num_actions(), 5);
    assert_eq!(env.rudder_index(TWENTY), TWENTY);
}

/// A model with relative actions plans (`plan_learned`, as `plan` and the benches run it)
/// exactly the track the relative env itself steps from the same greedy actions, and the env
/// is relative again afterwards.
#[test]
fn a_relative_model_plans_the_track_its_env_steps() {
    use ipd3qn::env::usv::ActionSpace;
    use ipd3qn::nn::{NetSpec, QNetwork};
    let make = || {
        let env = env_on(open_chart(16), |c| {
            c.action = Some(ActionSpace::Relative);
            c.decision_s = Some(16.0);
        });
        let mut env = ipd3qn::env::TimeLimit::new(env, 60);
        let _ = env.reset(&mut rand_chacha::ChaCha8Rng::seed_from_u64(0));
        env.inner_mut().set_state(&[2000.0, 2000.0, 0.5, 0.0, 0.0]).unwrap();
        env
    };
    let mut env = make();
    let net = QNetwork::new(NetSpec {
        input: env.observation_dim(),
        hidden: vec![8],
        outputs: env.num_actions(),
        dueling: false,
        quantiles: 1,
    });
    let params = net.init_params(&mut rand_chacha::ChaCha8Rng::seed_from_u64(3));
    let reference = ipd3qn::planners::rollout::Reference::of(env.inner(), false);
    let path = ipd3qn::planners::rollout::plan_learned(&mut env, &reference, &[(net.clone(), params.clone())]);
    assert_eq!(env.inner().params().action, ActionSpace::Relative);
    // By hand: the greedy action, stepped by the relative env.
    let mut direct = make();
    let mut ws = net.workspace(1);
    let mut track = vec![direct.inner().position_m()];
    let mut actions = std::collections::BTreeSet::new();
    loop {
        let obs = direct.observation().to_vec();
        let a = ipd3qn::nn::argmax(net.q_values(&params, &obs, 1, &mut ws));
        actions.insert(a);
        let s = direct.step(a);
        let over = s.terminated || s.truncated;
        track.push(direct.inner().position_m());
        if over {
            break;
        }
    }
    let planned: Vec<(f64, f64)> = path.track.trajectory.iter().map(|p| (p.north, p.east)).collect();
    assert_eq!(planned, track, "greedy actions {actions:?}");
}

/// An ensemble plans with the argmax of its members' summed Q-values: by hand for two
/// untrained nets; a member twice is the member alone; `a+b` and `a,b` name two files.
#[test]
fn an_ensemble_plans_with_its_members_mean_q_values() {
    use ipd3qn::nn::{NetSpec, QNetwork};
    use ipd3qn::planners::rollout::{Reference, plan_learned};
    let make = || {
        let mut env = ipd3qn::env::TimeLimit::new(env_on(open_chart(16), |c| c.decision_s = Some(16.0)), 40);
        let _ = env.reset(&mut rand_chacha::ChaCha8Rng::seed_from_u64(0));
        env.inner_mut().set_state(&[2000.0, 2000.0, 0.5, 0.0, 0.0]).unwrap();
        env
    };
    let env = make();
    let member = |seed: u64| {
        let net = QNetwork::new(NetSpec {
            input: env.observation_dim(),
            hidden: vec![8],
            outputs: env.num_actions(),
            dueling: false,
            quantiles: 1,
        });
        let params = net.init_params(&mut rand_chacha::ChaCha8Rng::seed_from_u64(seed));
        (net, params)
    };
    let (a, b) = (member(1), member(2));
    let track = |models: &[(QNetwork, Vec<f32>)]| {
        let mut env = make();
        let reference = Reference::of(env.inner(), false);
        let p = plan_learned(&mut env, &reference, models);
        p.track.trajectory.iter().map(|t| (t.north, t.east)).collect::<Vec<_>>()
    };
    // By hand: the summed Q-values' argmax, stepped.
    let mut direct = make();
    let (mut wa, mut wb) = (a.0.workspace(1), b.0.workspace(1));
    let mut by_hand = vec![direct.inner().position_m()];
    let mut disagreed = false;
    loop {
        let obs = direct.observation().to_vec();
        let qa = a.0.q_values(&a.1, &obs, 1, &mut wa).to_vec();
        let qb = b.0.q_values(&b.1, &obs, 1, &mut wb).to_vec();
        let sum: Vec<f32> = qa.iter().zip(&qb).map(|(x, y)| x + y).collect();
        disagreed |= ipd3qn::nn::argmax(&qa) != ipd3qn::nn::argmax(&qb);
        let s = direct.step(ipd3qn::nn::argmax(&sum));
        let over = s.terminated || s.truncated;
        by_hand.push(direct.inner().position_m());
        if over {
            break;
        }
    }
    assert!(
        disagreed,
        "the members must disagree somewhere for the test to mean something"
    );
    assert_eq!(track(&[a.clone(), b.clone()]), by_hand);
    assert_eq!(track(&[a.clone(), a.clone()]), track(std::slice::from_ref(&a)));
    let files = ipd3qn::experiments::usv_bench::ensemble_files(std::path::Path::new("x/a.safetensors+y/b.safetensors"));
    assert_eq!(files.len(), 2);
    assert_eq!(
        files,
        ipd3qn::experiments::usv_bench::ensemble_files(std::path::Path::new("x/a.safetensors,y/b.safetensors"))
    );
}

/// `env.relative_to`: "route" is LOS's desired heading along the any-angle route planned
/// where the vessel was placed (its cross-track error pulls it back to the line), "carrot"
/// the bearing of the string-pulled steepest descent from where it is now.
#[test]
fn the_route_guidance_is_los_along_the_route_planned_at_the_start() {
    use ipd3qn::env::usv::{ActionSpace, ROUTE_LOOKAHEAD_CELLS, RelativeTo};
    let make = |to: RelativeTo| {
        env_on(open_chart(20), |c| {
            c.action = Some(ActionSpace::Relative);
            c.relative_to = Some(to);
            c.decision_s = Some(16.0);
        })
    };
    let (mut route, mut carrot) = (make(RelativeTo::Route), make(RelativeTo::Carrot));
    let cell = route.params().cell_m;
    let start = [2.5 * cell, 2.5 * cell, 0.0, 0.0, 0.0];
    route.set_state(&start).unwrap();
    carrot.set_state(&start).unwrap();
    // Steer 60 deg off for a while: the vessel leaves the start-goal line.
    for _ in 0..20 {
        assert!(!route.step(6).terminated);
        assert!(!carrot.step(6).terminated);
    }
    let (n, e) = route.position_m();
    // By hand: the route is the straight line from the start to the goal's centre.
    let goal = route.goal_m();
    let (a, b) = ((start[0], start[1]), goal);
    let pi_p = (b.1 - a.1).atan2(b.0 - a.0);
    let xte = -(n - a.0) * pi_p.sin() + (e - a.1) * pi_p.cos();
    let by_hand = pi_p - (xte / (ROUTE_LOOKAHEAD_CELLS * cell)).atan();
    assert!(xte.abs() > 0.5 * cell, "off the line: {xte} m");
    assert!((route.guidance_heading() - by_hand).abs() < 1e-12);
    // The carrot ignores the line: it points from where it is toward the goal (on the open
    // chart, within the 8-way chain's 45 deg steps), not back to the line.
    let (cn, ce) = carrot.position_m();
    let straight = (goal.1 - ce).atan2(goal.0 - cn);
    let xte_c = -(cn - a.0) * pi_p.sin() + (ce - a.1) * pi_p.cos();
    let to_line = pi_p - (xte_c / (ROUTE_LOOKAHEAD_CELLS * cell)).atan();
    assert!((carrot.guidance_heading() - to_line).abs() > 5f64.to_radians());
    assert!((carrot.guidance_heading() - straight).abs() < 25f64.to_radians());
    // The key needs the relative action.
    let c = UsvEnv {
        relative_to: Some(RelativeTo::Carrot),
        ..Default::default()
    };
    let map = open_chart(8);
    assert!(
        c.params(&map)
            .unwrap_err()
            .to_string()
            .contains("env.relative_to is given, but env.action is \"rudder\"")
    );
}
