//! What `plan` writes for a maze: the greedy path of a trained network as `path.json`,
//! `path.png`, `path.svg` (and `path.geojson` on a georeferenced chart).

use std::path::Path;

use crate::env::{EnvConfig, Maze, TimeLimit};
use crate::error::{Context, Result};
use crate::nn::{self, QNetwork};
use crate::output::atomic_write;
use crate::planners::maze::{PlannedPath, greedy_path};
use crate::report::figures::PathFigure;

/// Writes `path.json`, `path.png` and `path.svg` for a greedy rollout of `net` on `env`.
pub fn write_path_outputs(
    out: &Path,
    env: &mut TimeLimit<Maze>,
    net: &QNetwork,
    params: &[f32],
    what: &str,
    algorithm: &str,
    seed: Option<u64>,
) -> Result<PlannedPath> {
    let mut ws = net.workspace(1);
    let planned = greedy_path(env, &mut |obs| nn::argmax(net.forward(params, obs, 1, &mut ws)));
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create the output directory", out.display()))?;
    atomic_write(&out.join("path.json"), &serde_json::to_vec_pretty(&planned)?)?;
    let maze = env.inner();
    let verdict = if planned.reached_goal {
        format!(
            "length {} (shortest {}), optimality {:.3}",
            planned.length, planned.shortest_length, planned.optimality
        )
    } else {
        format!(
            "goal not reached ({:?}); shortest {}",
            planned.end_reason, planned.shortest_length
        )
    };
    if let Some(georef) = &maze.map().georef {
        use crate::map::route::{RouteLine, routes_geojson};
        let cell_m = georef.cell_m;
        let route = RouteLine::through_cells(georef, &planned.cells)
            .with("role", "route")
            .with("env", "maze")
            .with("algorithm", algorithm)
            .with("seed", seed)
            .with("reached_goal", planned.reached_goal)
            .with("end_reason", format!("{:?}", planned.end_reason))
            .with("length_m", planned.length * cell_m)
            .with("shortest_length_m", planned.shortest_length * cell_m)
            .with("optimality", planned.optimality);
        let moves = format!("{}-way grid moves", u8::from(maze.connectivity()));
        let shortest = RouteLine::through_cells(georef, &planned.shortest_path)
            .with("role", "shortest path")
            .with("method", format!("exact shortest path, {moves}"))
            .with("length_m", planned.shortest_length * cell_m);
        atomic_write(&out.join("path.geojson"), routes_geojson(&[route, shortest]).as_bytes())?;
    }
    let coast = crate::report::figures::coast_of(maze.map());
    PathFigure {
        title: format!("{what}\n{verdict}"),
        map: maze.map(),
        coast: coast.as_ref(),
        start: maze.start(),
        goal: maze.goal(),
        path: &planned.cells,
        shortest: &planned.shortest_path,
    }
    .write(&out.join("path"))?;
    Ok(planned)
}

/// The maze of a plan, checked against a model's shape.
pub fn maze_for(env: &EnvConfig, net: &QNetwork, model: &Path) -> Result<TimeLimit<Maze>> {
    let maze = env.make_maze()?;
    let (dim, actions) = (
        crate::env::Env::observation_dim(&maze),
        crate::env::Env::num_actions(&maze),
    );
    let spec = net.spec();
    if spec.input != dim || spec.outputs != actions {
        crate::bail!(
            "{}: the model takes {} inputs and gives {} actions, but this chart with encoding {:?} and {}-connected moves needs {dim} inputs and {actions} actions\n  help: plan with the --encoding and --connectivity the model was trained with (see its plan metadata), or train a new model",
            model.display(),
            spec.input,
            spec.outputs,
            env.encoding,
            u8::from(env.connectivity)
        );
    }
    Ok(maze)
}
