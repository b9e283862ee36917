//! Target ships in the vessel env (issue #31): the Imazu geometry about the own ship, the
//! safety domain's collision at the moment the closed form gives, and the targets'
//! observation.

use std::sync::Arc;

use ipd3qn::env::usv::traffic::{TrafficConfig, imazu_courses};
use ipd3qn::env::usv::{Status, TARGET_INPUTS, Usv};
use ipd3qn::env::{Env, EnvConfig, EnvName};

use super::usv::open_chart;

fn traffic(text: &str) -> TrafficConfig {
    toml::from_str(text).unwrap()
}

/// The vessel on an all-water chart of `n` x `n` cells of 1 km (S at the south-west, G at the
/// north-east) with `traffic`, its beams reaching `range_m`.
fn env(n: usize, traffic: TrafficConfig, range_m: f64) -> Usv {
    let map = open_chart(n);
    let mut c = EnvConfig::new(EnvName::Usv);
    c.cell_m = Some(1000.0);
    c.decision_s = Some(16.0);
    c.traffic = Some(traffic);
    c.sensors = Some(ipd3qn::env::usv::SensorConfig {
        range_m: Some(range_m),
        ..Default::default()
    });
    let (s, g) = (map.start.unwrap(), map.goal.unwrap());
    let params = c.usv_params(&map).unwrap();
    Usv::new(Arc::new(map), s, g, params).unwrap()
}

/// Imazu 1 with the own ship holding its course: the head-on target (as long as the own ship,
/// L) closes at 2U and its hull touches the safety domain (one own-ship length) at
/// `T - (L + L/2) / 2U`, T = 25 minutes, exactly as the straight-line closed form says.
#[test]
fn a_head_on_target_collides_when_the_closed_form_says() {
    let mut e = env(30, traffic("scenario = \"imazu-1\""), 40_000.0);
    let own = e.own_state();
    let target = e.targets()[0].state;
    // 2 U T ahead on the own heading (45 degrees: from S to G), on the reciprocal course.
    let u = own.speed;
    let (dn, de) = (target.north - own.north, target.east - own.east);
    assert!((dn.hypot(de) - 2.0 * u * 1500.0).abs() < 1e-6, "{dn} {de}");
    assert!((de.atan2(dn) - own.course).abs() < 1e-9);
    assert!(((target.course - own.course).to_degrees() - 180.0).abs() < 1e-9);
    let straight = 2; // the 0-degree rudder command
    let mut steps = 0;
    while e.status() == Status::Running && steps < 200 {
        let step = e.step(straight);
        steps += 1;
        if step.terminated {
            assert!(step.reward < -50.0, "the collision reward");
        }
    }
    assert_eq!(e.status(), Status::TargetCollision);
    let l = ipd3qn::env::usv::vessel::Vessel::mariner().length_m;
    let expected = 1500.0 - 1.5 * l / (2.0 * u);
    assert!(
        (e.time_s() - expected).abs() < 1e-6,
        "{} against {expected}",
        e.time_s()
    );
}

/// The observation gives the nearest targets first, zeros where none is, and nothing beyond
/// the sensors' range.
#[test]
fn the_nearest_targets_are_observed_in_order_and_padded_with_zeros() {
    let t = traffic("scenario = \"imazu-12\"\nobserved = 5");
    let e = env(40, t.clone(), 60_000.0);
    let obs = e.observation().to_vec();
    let targets = &obs[obs.len() - 5 * TARGET_INPUTS..];
    let range: Vec<f64> = (0..5)
        .map(|k| {
            let f = &targets[k * TARGET_INPUTS..];
            60_000.0 * (f[0] as f64).hypot(f[1] as f64)
        })
        .collect();
    assert_eq!(imazu_courses(12).unwrap().len(), 3);
    assert!(
        range[0] > 0.0 && range[0] <= range[1] && range[1] <= range[2],
        "{range:?}"
    );
    assert!(
        targets[3 * TARGET_INPUTS..].iter().all(|&v| v == 0.0),
        "two empty places"
    );
    // Against the targets themselves: the first place is the nearest one.
    let own = e.own_state();
    let nearest = e
        .targets()
        .iter()
        .map(|t| (t.state.north - own.north).hypot(t.state.east - own.east))
        .fold(f64::INFINITY, f64::min);
    assert!((range[0] - nearest).abs() < 0.05, "{} against {nearest}", range[0]);
    // Every target on a collision course: DCPA 0, TCPA 25 minutes over the time to cross the
    // range at U, clipped.
    for k in 0..3 {
        let f = &targets[k * TARGET_INPUTS..(k + 1) * TARGET_INPUTS];
        assert!(f[4].abs() < 1e-4, "DCPA {}", f[4]);
        assert!(f[5] > 0.0, "TCPA {}", f[5]);
    }
    // Out of the sensors' range (1.5 km; the nearest, on course 350, starts 2 U T sin 5 deg,
    // 2.0 km, away): nothing seen.
    let blind = env(40, t, 1_500.0);
    let obs = blind.observation();
    assert!(obs[obs.len() - 5 * TARGET_INPUTS..].iter().all(|&v| v == 0.0));
    assert_eq!(obs.len(), e.observation().len());
}

/// A ship along waypoints turns at each and sails on along its last leg.
#[test]
fn a_ship_follows_its_waypoints() {
    let t = traffic(
        "[[ship]]\nstart = [5000.0, 5000.0]\nspeed_mps = 10.0\nwaypoints = [[5000.0, 6000.0], [6000.0, 6000.0]]\n",
    );
    let mut ship = t.targets((0.0, 0.0), 0.0, 7.7, 160.0).remove(0);
    assert_eq!(ship.length_m, 100.0, "the default length");
    // East 1000 m (100 s), then north 1000 m (100 s), then on north.
    ship.advance(150.0);
    assert!(
        (ship.state.east - 6000.0).abs() < 1e-9 && (ship.state.north - 5500.0).abs() < 1e-9,
        "{:?}",
        ship.state
    );
    ship.advance(100.0);
    assert!(
        (ship.state.north - 6500.0).abs() < 1e-9 && ship.state.course.abs() < 1e-12,
        "{:?}",
        ship.state
    );
}

#[test]
fn bad_traffic_is_refused_with_the_key_and_how() {
    for (text, what) in [
        (
            "scenario = \"imazu-23\"",
            "env.traffic.scenario = \"imazu-23\" is not a scenario",
        ),
        (
            "domain_lengths = 0.0",
            "env.traffic.domain_lengths = 0 must be positive",
        ),
        (
            "[[ship]]\nstart = [0.0, 0.0]\nspeed_mps = 5.0\ncourse_deg = 0.0\nlength_m = -1.0",
            "env.traffic.ship[0].length_m = -1 must be positive",
        ),
        (
            "[[ship]]\nstart = [0.0, 0.0]\nspeed_mps = 5.0",
            "env.traffic.ship[0] needs exactly one of course_deg and waypoints",
        ),
    ] {
        let (w, h) = traffic(text).check().unwrap_err();
        assert!(w.starts_with(what) && !h.is_empty(), "{w}");
    }
}

/// The path's traffic report (`path.json`): Imazu 1 sailed straight is a head-on encounter
/// that did not comply, ending in the domain; a hard starboard turn first complies.
#[test]
fn a_planned_path_reports_its_encounters() {
    use ipd3qn::env::TimeLimit;
    use ipd3qn::env::usv::traffic::Encounter;
    use ipd3qn::planners::rollout::{Reference, rollout};
    let run = |policy: &mut dyn FnMut(&Usv, &[f32]) -> usize| {
        let u = env(30, traffic("scenario = \"imazu-1\""), 40_000.0);
        let reference = Reference::of(&u, false);
        let mut e = TimeLimit::new(u, 200);
        rollout(&mut e, "test", &reference, policy)
    };
    let straight = run(&mut |_, _| 2);
    assert_eq!(straight.end_reason.name(), "target_collision");
    let t = straight.track.traffic.as_ref().expect("a traffic report");
    let l = ipd3qn::env::usv::vessel::Vessel::mariner().length_m;
    assert_eq!(t.targets.len(), 1);
    assert!((t.min_range_m - 1.5 * l).abs() < 1.0, "{}", t.min_range_m);
    let enc = t.targets[0].encounter.as_ref().expect("an encounter");
    assert_eq!(enc.kind, Encounter::HeadOn);
    assert!(!enc.complied, "{enc:?}");
    assert_eq!(t.targets[0].track_m.len(), straight.track.trajectory.len());
    // Straight into the encounter (it begins within 6 NM, from 778 s on, at 2U closing from
    // 2U T), then hard to starboard for 10 decisions (160 s) from 880 s, 9.5 km off, then
    // straight.
    let mut k = 0;
    let turned = run(&mut |_, _| {
        k += 1;
        if (56..=65).contains(&k) { 4 } else { 2 }
    });
    let enc = turned.track.traffic.as_ref().unwrap().targets[0]
        .encounter
        .clone()
        .unwrap();
    assert!(enc.complied && enc.reason.contains("starboard"), "{enc:?}");
    assert_ne!(turned.end_reason.name(), "target_collision");
}
