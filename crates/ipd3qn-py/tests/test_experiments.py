"""`ipd3qn.compare`, `usv_bench`, `generalize`, `path_bench`: the library's experiments,
writing the CLI's files byte for byte (wall times aside) and returning their tables."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest

import ipd3qn

from conftest import REPO, run_cli

TIMING = ("wall_seconds", "policy_us", "astar_us")


def normalised(path: Path, out: Path) -> bytes:
    """A result file with what differs between two identical runs taken out: wall-time
    columns and fields, and the output directory's own path."""
    data = path.read_bytes()
    if path.suffix not in (".csv", ".json", ".md", ".toml"):
        return data
    text = data.decode().replace(str(out), "OUT")
    if path.suffix == ".csv":
        rows = list(csv.reader(io.StringIO(text)))
        keep = [j for j, name in enumerate(rows[0]) if name not in TIMING] if rows else []
        return "\n".join(",".join(r[j] for j in keep) for r in rows).encode()
    if path.suffix == ".json":
        lines = [
            line.split(":")[0] + ": 0" if line.strip().strip('"').startswith(TIMING) else line
            for line in text.splitlines()
        ]
        return "\n".join(lines).encode()
    if path.suffix == ".md":
        # GENERALIZE.md's two time columns are its last two.
        lines = []
        for line in text.splitlines():
            if "time (us)" in line or (line.startswith("| ") and path.name == "GENERALIZE.md"):
                line = "|".join(line.split("|")[:-3])
            lines.append(line)
        return "\n".join(lines).encode()
    return text.encode()


def assert_same_files(ours: Path, theirs: Path) -> int:
    """Every file of the CLI's output is in ours, the same once normalised; returns how many."""
    files = sorted(p.relative_to(theirs) for p in theirs.rglob("*") if p.is_file())
    assert files, f"the CLI wrote nothing in {theirs}"
    mine = sorted(p.relative_to(ours) for p in ours.rglob("*") if p.is_file())
    assert mine == files
    for rel in files:
        # report.html is a view of the other files, wall times and the directory's name
        # included; both must have it.
        if rel.name == "report.html":
            continue
        assert normalised(ours / rel, ours) == normalised(theirs / rel, theirs), rel
    return len(files)


def csv_columns(path: Path) -> dict[str, list[str]]:
    with path.open() as f:
        rows = list(csv.DictReader(f))
    return {k: [r[k] for r in rows] for k in rows[0]}


def as_cell(v: object) -> str:
    """A returned value as the CSV writes it."""
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    return str(v)


def test_compare_writes_the_clis_experiment_and_returns_its_table(cli, tmp_path):
    ours, theirs = tmp_path / "python", tmp_path / "cli"
    table = ipd3qn.compare(out=ours, env="maze", algos=["dqn", "ipd3qn"], seeds=2, episodes=60, jobs=2)
    run_cli(
        cli, "compare", "--env", "maze", "--algos", "dqn,ipd3qn", "--seeds", "2", "--episodes", "60",
        "--jobs", "2", "--out", str(theirs),
    )
    assert assert_same_files(ours, theirs) > 10
    written = csv_columns(theirs / "comparison.csv")
    assert list(table) == list(written)
    assert table["group"] == ["dqn", "ipd3qn"]
    assert isinstance(table["runs"][0], int)
    for name, column in written.items():
        got = [as_cell(v) for v in table[name]]
        # Floats come back as Python floats: compare them as numbers, not as text.
        for g, w in zip(got, column):
            assert g == w or float(g) == float(w), (name, g, w)


def test_usv_bench_with_a_model_writes_the_clis_tables(cli, tmp_path):
    ours, theirs = tmp_path / "python", tmp_path / "cli"
    # Absolute paths: the test may run from any directory.
    model = str(REPO / "models/usv-general-ipd3qn.safetensors")
    chart = str(REPO / "maps/coast/stockholm-1000m.txt")
    # --model as the CLI spells it, one path.
    # Two validation pairs: LOS's tuning over them is most of the bench's time.
    table = ipd3qn.usv_bench(out=ours, map=chart, model=model, pairs=5, validation_pairs=2, jobs=2)
    run_cli(
        cli, "usv-bench", "--map", chart, "--model", model, "--pairs", "5", "--validation-pairs", "2",
        "--jobs", "2", "--out", str(theirs),
    )
    # USV-BENCH.md names the command: ours gives the CLI command it is (with every argument
    # off its default, here --validation-pairs), without --jobs.
    md = lambda d: normalised(d / "USV-BENCH.md", d).replace(b" --jobs 2", b"")  # noqa: E731
    assert md(ours) == md(theirs)
    assert normalised(ours / "pairs.csv", ours) == normalised(theirs / "pairs.csv", theirs)
    written = csv_columns(theirs / "pairs.csv")
    assert table["planner"] == written["planner"]
    assert set(table["planner"]) == {"learned", "least-time", "los", "search"}
    assert [as_cell(v) for v in table["reached_goal"]] == written["reached_goal"]
    assert table["length_m"] == [float(x) for x in written["length_m"]]


def test_generalize_writes_the_clis_tables(cli, tmp_path):
    ours, theirs = tmp_path / "python", tmp_path / "cli"
    model = "models/maze-patch-8-16-ipd3qn.safetensors"
    table = ipd3qn.generalize(model=REPO / model, out=ours, random_maps=3)
    run_cli(cli, "generalize", "--model", str(REPO / model), "--random-maps", "3", "--out", str(theirs))
    # generalize_pairs.csv, GENERALIZE.md and report.html.
    assert assert_same_files(ours, theirs) == 3
    written = csv_columns(theirs / "generalize_pairs.csv")
    assert table["chart"] == written["chart"] == ["generated-0", "generated-1", "generated-2"]
    assert table["optimality"] == [float(x) for x in written["optimality"]]


def test_path_bench_writes_the_clis_tables(cli, tmp_path):
    ours, theirs = tmp_path / "python", tmp_path / "cli"
    table = ipd3qn.path_bench(out=ours, random_maps=2, seeds=1, episodes=40, algos="dqn,ipd3qn", jobs=2)
    run_cli(
        cli, "path-bench", "--random-maps", "2", "--seeds", "1", "--episodes", "40", "--algos", "dqn,ipd3qn",
        "--jobs", "2", "--out", str(theirs),
    )
    assert assert_same_files(ours, theirs) > 6
    written = csv_columns(theirs / "path_bench_runs.csv")
    assert table["algo"] == written["algo"] == ["dqn", "ipd3qn", "dqn", "ipd3qn"]
    assert [as_cell(v) for v in table["first_optimal_episode"]] == written["first_optimal_episode"]


def test_experiments_refuse_bad_input_with_the_clis_message(tmp_path):
    with pytest.raises(ValueError, match="--algos"):
        ipd3qn.compare(out=tmp_path / "a", env="maze", algos="dqn,nope")
    with pytest.raises(ValueError, match="no charts"):
        ipd3qn.path_bench(out=tmp_path / "b")
    # --maps as the CLI takes it: a comma-separated list, each checked.
    with pytest.raises(ValueError, match="no-such.txt: no such file"):
        ipd3qn.path_bench(out=tmp_path / "b", maps=f"{REPO / 'maps/default-8x8.txt'},no-such.txt")
    with pytest.raises(ValueError, match="unknown style"):
        ipd3qn.generalize(model=REPO / "models/maze-patch-8-16-ipd3qn.safetensors", out=tmp_path / "c", style="x")
    assert not (tmp_path / "a").exists()


# About 1 s a run here: long enough that the signal, 0.3 s after the first run starts, finds
# runs in progress (the other two wait for a worker), short enough for the suite's budget.
CTRL_C_EPISODES = 8000


@pytest.fixture(scope="module")
def uninterrupted_compare(cli, tmp_path_factory) -> Path:
    """The CLI's comparison of the Ctrl-C test's experiment, never interrupted: made once,
    the reference of both launchers."""
    theirs = tmp_path_factory.mktemp("uninterrupted") / "cli"
    run_cli(
        cli, "compare", "--env", "maze", "--algos", "dqn,ipd3qn", "--seeds", "2", "--episodes",
        str(CTRL_C_EPISODES), "--jobs", "2", "--out", str(theirs),
    )
    return theirs


@pytest.mark.parametrize("launcher", ["sigint-default", "sigint-ignored"])
def test_ctrl_c_stops_an_experiment_keeping_its_runs_and_the_rerun_finishes_it(uninterrupted_compare, tmp_path, launcher):
    import signal
    import subprocess
    import sys
    import textwrap
    import time

    out, theirs = tmp_path / "python", uninterrupted_compare
    args = dict(env="maze", algos="dqn,ipd3qn", seeds=2, episodes=CTRL_C_EPISODES, jobs=2)
    # The child sets the SIGINT disposition it is tested with itself (see test_train.py).
    script = textwrap.dedent(
        f"""
        import signal
        signal.signal(signal.SIGINT, signal.default_int_handler)
        import sys, time, ipd3qn
        print("running", flush=True)
        try:
            ipd3qn.compare(out={str(out)!r}, **{args!r})
        except KeyboardInterrupt:
            print(f"interrupted {{time.perf_counter():.6f}}", flush=True)
            sys.exit(3)
        """
    )
    preexec = (lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)) if launcher == "sigint-ignored" else None
    proc = subprocess.Popen(
        [sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, cwd=REPO, preexec_fn=preexec
    )
    assert proc.stdout.readline().strip() == "running"
    deadline = time.monotonic() + 60
    while not list(out.rglob("plan.toml")) and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.3)
    sent = time.perf_counter()
    proc.send_signal(signal.SIGINT)
    try:
        stdout, _ = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 3, stdout
    caught = float(stdout.split("interrupted ")[1])
    assert caught - sent < 2.0, f"KeyboardInterrupt {caught - sent:.3f} s after SIGINT"
    assert not (out / "comparison.csv").exists(), "interrupted: no tables"
    stopped = list(out.rglob("checkpoint.json"))
    assert stopped, "the runs in progress keep their progress"
    # The same call finishes the experiment, equal to one never interrupted.
    ipd3qn.compare(out=out, **args)
    assert (out / "comparison.csv").read_bytes() == (theirs / "comparison.csv").read_bytes()
    assert not list(out.rglob("checkpoint.json"))


def test_traffic_bench_writes_the_clis_tables(cli, tmp_path):
    ours, theirs = tmp_path / "python", tmp_path / "cli"
    chart = str(REPO / "maps/coast/zhoushan-1000m.txt")
    table = ipd3qn.traffic_bench(out=ours, encounters=1, charts=[chart], jobs=2)
    run_cli(cli, "traffic-bench", "--encounters", "1", "--chart", chart, "--jobs", "2", "--out", str(theirs))
    for name in ["rows.csv", "encounters.csv"]:
        assert normalised(ours / name, ours) == normalised(theirs / name, theirs), name
    # TRAFFIC-BENCH.md names the CLI command the call is, without --jobs.
    md = lambda d: normalised(d / "TRAFFIC-BENCH.md", d).replace(b" --jobs 2", b"")  # noqa: E731
    assert md(ours) == md(theirs)
    written = csv_columns(theirs / "rows.csv")
    assert table["case"] == written["case"]
    assert set(table["planner"]) == {"los", "vo"}
    assert [as_cell(v) for v in table["reached_goal"]] == written["reached_goal"]
