//! The least-time reference on a 100x100 island chart in a current with two vortices
//! (issue #28's target: under 1 s on one core).

use criterion::{Criterion, criterion_group, criterion_main};
use ipd3qn::env::usv::current::{CurrentField, Vortex};
use ipd3qn::planning::any_angle::cell_centre;
use ipd3qn::planning::generator::{ChartGenerator, ChartStyle};
use ipd3qn::planning::least_time::{Flow, least_time_route};

fn bench(c: &mut Criterion) {
    let generator = ChartGenerator {
        size: [100, 100],
        reef_fraction: [0.15, 0.15],
        style: ChartStyle::Islands,
        every: 1,
    };
    let chart = generator.chart_of(3);
    let cell_m = 500.0;
    let h = chart.map.height() as f64;
    // Two vortices of 1.5 m/s peak beside a 0.3 m/s uniform drift; the vessel makes 2 m/s.
    let field = CurrentField {
        uniform: (0.3 * 0.5f64.cos(), 0.3 * 0.5f64.sin()),
        vortices: vec![
            Vortex {
                north: 30_000.0,
                east: 20_000.0,
                core_m: 3_000.0,
                circulation: 1.5 * std::f64::consts::TAU * 3_000.0,
            },
            Vortex {
                north: 15_000.0,
                east: 35_000.0,
                core_m: 4_000.0,
                circulation: -1.5 * std::f64::consts::TAU * 4_000.0,
            },
        ],
        grid: None,
    };
    let current = |(x, y): (f64, f64)| {
        let (vn, ve) = field.at((h - y) * cell_m, x * cell_m);
        (ve / cell_m, -vn / cell_m)
    };
    let flow = Flow {
        speed: 2.0 / cell_m,
        current: &current,
        max_current: 3.3 / cell_m,
    };
    // Corner to corner: the first free cells from the north-west and the south-east.
    let free = |r: usize, c: usize| !chart.map.is_blocked((r, c));
    let nw = (0..100)
        .flat_map(|k| (0..=k).map(move |i| (i, k - i)))
        .find(|&(r, c)| free(r, c))
        .unwrap();
    let se = (0..100)
        .flat_map(|k| (0..=k).map(move |i| (99 - i, 99 - (k - i))))
        .find(|&(r, c)| free(r, c))
        .unwrap();
    let (s, g) = (cell_centre(nw), cell_centre(se));
    let route = least_time_route(&chart.map, s, g, flow, 0.0).expect("the generator's pairs are reachable");
    println!(
        "least-time route: {:.0} s over {:.1} cells, {} waypoints",
        route.time_s,
        route.length,
        route.waypoints.len()
    );
    let mut group = c.benchmark_group("least_time");
    group.sample_size(10);
    group.bench_function("100x100, two vortices", |b| {
        b.iter(|| least_time_route(&chart.map, s, g, flow, 0.0))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
