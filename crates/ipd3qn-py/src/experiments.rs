//! The experiments of `ipd3qn::experiments`, as Python functions: each builds the library's
//! request from its arguments (as the CLI builds it from its flags), runs it with the GIL
//! released, and returns its table as a dict of columns. The files it writes are the CLI's.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use ipd3qn::agent::Algo;
use ipd3qn::config::{ConfigSource, Overrides, Spelling};
use ipd3qn::env::{Connectivity, Encoding, EnvName};
use ipd3qn::experiments as lib;
use ipd3qn::experiments::compare::{CompareRequest, ExperimentRequest, parse_algos};
use ipd3qn::experiments::control::{Control, Silent};
use ipd3qn::experiments::generalize::{GeneralizeRequest, parse_style};
use ipd3qn::experiments::path_bench::PathBenchRequest;
use ipd3qn::experiments::usv_bench::{StartHeading, UsvBenchRequest, bench_plan};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::{json_to_py, parse, py_err, value_error};

/// Runs `f` on a worker thread with the GIL released; every 50 ms the calling thread takes
/// the GIL back to let a Ctrl-C through, which sets the cancel flag: the experiment stops at
/// its runs' next episode boundaries, keeping what finished (the CLI's resumption), and
/// `KeyboardInterrupt` is raised.
fn run_detached<T: Send>(py: Python<'_>, f: impl FnOnce(Control) -> ipd3qn::Result<T> + Send) -> PyResult<T> {
    let cancel = AtomicBool::new(false);
    let mut interrupt = None;
    let result = std::thread::scope(|scope| {
        let worker = scope.spawn(|| f(Control::new(&cancel, &Silent)));
        while !worker.is_finished() {
            py.detach(|| std::thread::sleep(Duration::from_millis(50)));
            if interrupt.is_none()
                && let Err(e) = py.check_signals()
            {
                cancel.store(true, Ordering::SeqCst);
                interrupt = Some(e);
            }
        }
        worker.join()
    });
    let result = result.map_err(|_| PyRuntimeError::new_err("the experiment's thread panicked"))?;
    match interrupt {
        Some(e) => Err(e),
        None => result.map_err(py_err),
    }
}

/// A table of rows (anything serde serializes to objects) as a dict of columns, in the order
/// of the first row's fields.
fn row_columns<'py, T: serde::Serialize>(py: Python<'py>, rows: &[T]) -> PyResult<Bound<'py, PyDict>> {
    let rows = serde_json::to_value(rows).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    let rows = rows.as_array().map(Vec::as_slice).unwrap_or_default();
    let names: Vec<String> = match rows.first().and_then(|r| r.as_object()) {
        Some(first) => first.keys().cloned().collect(),
        None => Vec::new(),
    };
    let dict = PyDict::new(py);
    for name in &names {
        let column: Vec<serde_json::Value> = rows.iter().map(|r| r.get(name).cloned().unwrap_or_default()).collect();
        dict.set_item(name, json_to_py(py, &serde_json::Value::Array(column))?)?;
    }
    Ok(dict)
}

/// A CSV cell as the value it writes: empty is None, then an integer, a float, a bool, or
/// the text.
fn cell<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    Ok(if text.is_empty() {
        py.None().into_bound(py)
    } else if let Ok(i) = text.parse::<i64>() {
        i.into_pyobject(py)?.into_any()
    } else if let Ok(x) = text.parse::<f64>() {
        x.into_pyobject(py)?.into_any()
    } else if let Ok(b) = text.parse::<bool>() {
        b.into_pyobject(py)?.to_owned().into_any()
    } else {
        text.into_pyobject(py)?.into_any()
    })
}

fn env_flags(env: Option<EnvName>, map: &Option<PathBuf>, episodes: Option<usize>) -> Vec<(String, toml::Value)> {
    let mut flags = Vec::new();
    if let Some(env) = env {
        flags.push(("env.name".into(), toml::Value::String(env.to_string())));
    }
    if let Some(m) = map {
        flags.push(("env.map".into(), toml::Value::String(m.display().to_string())));
    }
    if let Some(e) = episodes {
        flags.push(("train.episodes".into(), toml::Value::Integer(e as i64)));
    }
    flags
}

fn jobs_or_all(jobs: Option<usize>) -> usize {
    jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// `ipd3qn compare`: returns `comparison.csv` as a dict of columns.
#[pyfunction]
#[pyo3(signature = (out, env=None, algos="all", seeds=10, episodes=None, config=None, sets=Vec::new(), map=None, jobs=None, smooth=10))]
#[allow(clippy::too_many_arguments)]
pub fn compare<'py>(
    py: Python<'py>,
    out: PathBuf,
    env: Option<&str>,
    algos: &str,
    seeds: u64,
    episodes: Option<usize>,
    config: Option<PathBuf>,
    sets: Vec<String>,
    map: Option<PathBuf>,
    jobs: Option<usize>,
    smooth: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let name = env.map(parse::<EnvName>).transpose()?;
    let source = ConfigSource::load(config.as_deref(), name).map_err(py_err)?;
    let req = CompareRequest {
        experiment: ExperimentRequest {
            source,
            overrides: Overrides {
                flags: env_flags(name, &map, episodes),
                algo: None,
                sets,
                spelling: Spelling::KeywordArguments,
            },
            seeds,
            out,
            jobs: jobs_or_all(jobs),
            shard: None,
            smooth,
        },
        algos: parse_algos(algos).map_err(py_err)?,
    };
    let comparison = run_detached(py, |ctl| lib::compare::compare(&req, ctl))?.expect("no shard, so tables");
    let (header, rows) = comparison.table();
    let dict = PyDict::new(py);
    for (j, name) in header.iter().enumerate() {
        let column = rows.iter().map(|r| cell(py, &r[j])).collect::<PyResult<Vec<_>>>()?;
        dict.set_item(name, column)?;
    }
    Ok(dict)
}

/// `ipd3qn usv-bench`: returns `pairs.csv` as a dict of columns.
#[pyfunction]
#[pyo3(signature = (out, config=None, sets=Vec::new(), map=None, algo="ipd3qn", episodes=None, seeds=3, pairs=100, validation_pairs=20, pair_seed=1000, no_search=false, models=Vec::new(), jobs=None, start_heading="path"))]
#[allow(clippy::too_many_arguments)]
pub fn usv_bench<'py>(
    py: Python<'py>,
    out: PathBuf,
    config: Option<PathBuf>,
    sets: Vec<String>,
    map: Option<PathBuf>,
    algo: &str,
    episodes: Option<usize>,
    seeds: u64,
    pairs: usize,
    validation_pairs: usize,
    pair_seed: u64,
    no_search: bool,
    models: Vec<PathBuf>,
    jobs: Option<usize>,
    start_heading: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let source = ConfigSource::load(config.as_deref(), Some(EnvName::Usv)).map_err(py_err)?;
    let overrides = Overrides {
        flags: env_flags(Some(EnvName::Usv), &map, episodes),
        algo: Some(parse::<Algo>(algo)?),
        sets,
        spelling: Spelling::KeywordArguments,
    };
    // The CLI command this call is, for USV-BENCH.md.
    let mut command = vec!["usv-bench".to_string()];
    if let Some(m) = &map {
        command.extend(["--map".into(), m.display().to_string()]);
    }
    if !models.is_empty() {
        let list: Vec<String> = models.iter().map(|m| m.display().to_string()).collect();
        command.extend(["--model".into(), list.join(",")]);
    }
    command.extend(["--pairs".into(), pairs.to_string()]);
    // Every other argument the call gives a value other than its default, as its CLI flag.
    if let Some(c) = &config {
        command.extend(["--config".into(), c.display().to_string()]);
    }
    for set in &overrides.sets {
        command.extend(["--set".into(), set.clone()]);
    }
    let numbers = [
        ("--algo", (algo != "ipd3qn").then(|| algo.to_string())),
        ("--episodes", episodes.map(|e| e.to_string())),
        ("--seeds", (seeds != 3).then(|| seeds.to_string())),
        (
            "--validation-pairs",
            (validation_pairs != 20).then(|| validation_pairs.to_string()),
        ),
        ("--pair-seed", (pair_seed != 1000).then(|| pair_seed.to_string())),
        (
            "--start-heading",
            (start_heading != "path").then(|| start_heading.to_string()),
        ),
    ];
    for (flag, value) in numbers {
        if let Some(v) = value {
            command.extend([flag.to_string(), v]);
        }
    }
    if no_search {
        command.push("--no-search".into());
    }
    command.extend(["--out".into(), out.display().to_string()]);
    let req = UsvBenchRequest {
        base: bench_plan(&source, &overrides, config.is_some()).map_err(py_err)?,
        seeds,
        pairs,
        validation_pairs,
        pair_seed,
        no_search,
        start_heading: parse::<StartHeading>(start_heading)?,
        models,
        jobs,
        out,
        shard: None,
        invocation: None,
        command,
    };
    let result = run_detached(py, |ctl| lib::usv_bench::usv_bench(&req, ctl))?.expect("no shard, so tables");
    row_columns(py, &result.rows)
}

/// `ipd3qn traffic-bench`: returns `rows.csv` as a dict of columns.
#[pyfunction]
#[pyo3(signature = (out, config=None, sets=Vec::new(), models=Vec::new(), encounters=10, charts=Vec::new(), seed=0, gif=false, jobs=None))]
#[allow(clippy::too_many_arguments)]
pub fn traffic_bench<'py>(
    py: Python<'py>,
    out: PathBuf,
    config: Option<PathBuf>,
    sets: Vec<String>,
    models: Vec<PathBuf>,
    encounters: usize,
    charts: Vec<PathBuf>,
    seed: u64,
    gif: bool,
    jobs: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    use ipd3qn::experiments::traffic_bench::{self as bench, TrafficBenchRequest};
    // The config as the CLI chooses it.
    let source = bench::config_source(config.as_deref(), &models).map_err(py_err)?;
    let overrides = Overrides {
        sets,
        spelling: Spelling::KeywordArguments,
        ..Default::default()
    };
    // The CLI command this call is, for TRAFFIC-BENCH.md.
    let mut command = vec!["traffic-bench".to_string()];
    if let Some(c) = &config {
        command.extend(["--config".into(), c.display().to_string()]);
    }
    for set in &overrides.sets {
        command.extend(["--set".into(), set.clone()]);
    }
    if !models.is_empty() {
        let list: Vec<String> = models.iter().map(|m| m.display().to_string()).collect();
        command.extend(["--model".into(), list.join(",")]);
    }
    if encounters != 10 {
        command.extend(["--encounters".into(), encounters.to_string()]);
    }
    for c in &charts {
        command.extend(["--chart".into(), c.display().to_string()]);
    }
    if seed != 0 {
        command.extend(["--seed".into(), seed.to_string()]);
    }
    if gif {
        command.push("--gif".into());
    }
    command.extend(["--out".into(), out.display().to_string()]);
    let req = TrafficBenchRequest {
        base: ipd3qn::config::Plan::resolve(&source, &overrides).map_err(py_err)?,
        models,
        encounters,
        charts: if charts.is_empty() {
            bench::default_charts()
        } else {
            charts
        },
        seed,
        gif,
        jobs,
        out,
        shard: None,
        invocation: None,
        command,
    };
    let result = run_detached(py, |ctl| bench::traffic_bench(&req, ctl))?.expect("no shard, so tables");
    row_columns(py, &result.rows)
}

/// `ipd3qn generalize`: returns `generalize_pairs.csv` as a dict of columns.
#[pyfunction]
#[pyo3(signature = (model, out, maps=Vec::new(), pairs=20, random_maps=0, random_size=16, reef_fraction=0.25, style="scattered", pair_seed=1_000_000))]
#[allow(clippy::too_many_arguments)]
pub fn generalize<'py>(
    py: Python<'py>,
    model: PathBuf,
    out: PathBuf,
    maps: Vec<PathBuf>,
    pairs: usize,
    random_maps: usize,
    random_size: usize,
    reef_fraction: f64,
    style: &str,
    pair_seed: u64,
) -> PyResult<Bound<'py, PyDict>> {
    let req = GeneralizeRequest {
        model,
        maps,
        pairs,
        random_maps,
        random_size,
        reef_fraction,
        style: parse_style(style).map_err(value_error)?,
        pair_seed,
        out,
        shard: None,
        invocation: None,
    };
    let result = run_detached(py, |ctl| lib::generalize::generalize(&req, ctl))?.expect("no shard, so tables");
    row_columns(py, &result.rows)
}

/// `ipd3qn path-bench`: returns `path_bench_runs.csv` as a dict of columns.
#[pyfunction]
#[pyo3(signature = (out, maps=Vec::new(), random_maps=0, random_size=8, reef_fraction=0.28, scen=None, scen_index=0, algos="ipd3qn", seeds=10, episodes=1000, encoding=None, connectivity=None, check_every=10, sets=Vec::new(), jobs=None, pairs=0, pair_seed=0))]
#[allow(clippy::too_many_arguments)]
pub fn path_bench<'py>(
    py: Python<'py>,
    out: PathBuf,
    maps: Vec<PathBuf>,
    random_maps: usize,
    random_size: usize,
    reef_fraction: f64,
    scen: Option<PathBuf>,
    scen_index: usize,
    algos: &str,
    seeds: u64,
    episodes: usize,
    encoding: Option<&str>,
    connectivity: Option<u8>,
    check_every: usize,
    sets: Vec<String>,
    jobs: Option<usize>,
    pairs: usize,
    pair_seed: u64,
) -> PyResult<Bound<'py, PyDict>> {
    let connectivity = connectivity
        .map(|c| Connectivity::try_from(c).map_err(value_error))
        .transpose()?;
    let req = PathBenchRequest {
        maps,
        random_maps,
        random_size,
        reef_fraction,
        scen,
        scen_index,
        algos: parse_algos(algos).map_err(py_err)?,
        seeds,
        episodes,
        encoding: encoding.map(parse::<Encoding>).transpose()?,
        connectivity,
        check_every,
        sets,
        jobs,
        pairs,
        pair_seed,
        out,
        shard: None,
    };
    let result = run_detached(py, |ctl| lib::path_bench::path_bench(&req, ctl))?.expect("no shard, so tables");
    row_columns(py, &result.rows)
}
