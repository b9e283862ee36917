//! `ipd3qn path-bench`: path quality over charts and seeds.

use std::path::Path;

use crate::common::*;

#[test]
fn path_bench_plans_between_drawn_pairs_on_a_chart_without_s_and_g() {
    let dir = temp_dir("path-bench-pairs");
    let chart = "maps/coast/stockholm-1000m.txt";
    // Without pairs, a chart with no S or G is a clear error.
    let o = ipd3qn(&[
        "path-bench",
        "--maps",
        chart,
        "--seeds",
        "1",
        "--episodes",
        "5",
        "--out",
        &dir.display().to_string(),
    ]);
    assert_bad_input(&o, &["no start is given", "--pairs N"]);
    let run = |out: &Path| {
        let o = ipd3qn(&[
            "path-bench",
            "--maps",
            chart,
            "--pairs",
            "2",
            "--pair-seed",
            "7",
            "--seeds",
            "1",
            "--episodes",
            "20",
            "--jobs",
            "2",
            "--out",
            &out.display().to_string(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        std::fs::read_to_string(out.join("path_bench_runs.csv")).unwrap()
    };
    let a = run(&dir.join("a"));
    let rows: Vec<&str> = a.lines().skip(1).collect();
    assert_eq!(rows.len(), 2, "{a}");
    let map = ipd3qn::env::GridMap::load(&root().join(chart)).unwrap();
    let diagonal = ((map.height().pow(2) + map.width().pow(2)) as f64).sqrt();
    let mut cells = Vec::new();
    for (k, row) in rows.iter().enumerate() {
        let f: Vec<&str> = row.split(',').collect();
        assert_eq!(f[1], k.to_string());
        let cell = |s: &str| -> (usize, usize) {
            let v: Vec<usize> = s.split(' ').map(|x| x.parse().unwrap()).collect();
            (v[0], v[1])
        };
        let (s, g) = (cell(f[2]), cell(f[3]));
        assert!(!map.is_blocked(s) && !map.is_blocked(g));
        let d = ((s.0 as f64 - g.0 as f64).powi(2) + (s.1 as f64 - g.1 as f64).powi(2)).sqrt();
        assert!(d >= 0.25 * diagonal, "{d}");
        // The shortest path is the exact one between the pair.
        let exact = ipd3qn::env::shortest_path(&map, s, g, ipd3qn::env::Connectivity::Four).unwrap();
        assert_eq!(f[10].parse::<f64>().unwrap(), exact.length);
        cells.push((s, g));
    }
    assert_ne!(cells[0], cells[1]);
    // Seeded: the same pairs and results again.
    assert_eq!(run(&dir.join("b")), a);
}

#[test]
fn path_bench_shards_merge_to_the_unsharded_tables() {
    let dir = temp_dir("path-bench-shards");
    let bench = |out: &Path, extra: &[&str]| {
        let out = out.display().to_string();
        let mut args = vec![
            "path-bench",
            "--maps",
            "maps/default-8x8.txt,maps/detour-8x8.txt",
            "--algos",
            "dqn,ipd3qn",
            "--seeds",
            "2",
            "--episodes",
            "60",
            "--jobs",
            "1",
            "--out",
            &out,
        ];
        args.extend_from_slice(extra);
        ipd3qn(&args)
    };
    let (parts, whole) = (dir.join("parts"), dir.join("whole"));
    for shard in ["1/2", "0/2"] {
        let o = bench(&parts, &["--shard", shard]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(!parts.join("path_bench.md").exists(), "no shard writes the tables");
    }
    assert!(ipd3qn(&["merge", &parts.display().to_string()]).status.success());
    assert!(bench(&whole, &[]).status.success());
    for file in ["path_bench.md", "path_bench.csv", "path_bench_runs.csv"] {
        assert_eq!(
            std::fs::read(parts.join(file)).unwrap(),
            std::fs::read(whole.join(file)).unwrap(),
            "{file}"
        );
    }
}
