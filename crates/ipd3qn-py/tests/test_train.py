"""`ipd3qn.train`: the same run as the CLI's, the GIL released, Ctrl-C, bad input."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

import ipd3qn

from conftest import REPO, cli_error, run_cli


def rows_without_wall_time(path: Path) -> list[dict]:
    """episodes.csv without its one column that differs between reruns."""
    with path.open() as f:
        rows = list(csv.DictReader(f))
    for row in rows:
        row.pop("wall_seconds")
    return rows


def summary_without_wall_time(path: Path) -> dict:
    summary = json.loads(path.read_text())
    summary.pop("wall_seconds")
    return summary


@pytest.mark.parametrize(
    "env,algo,seed,episodes,sets,cli_sets",
    [
        ("maze", "ipd3qn", 3, 60, {}, []),
        (
            "cartpole",
            "pd3qn",
            1,
            120,
            {"agent.lr": 0.005, "train.eval_every": 20},
            ["agent.lr=0.005", "train.eval_every=20"],
        ),
        ("usv", "d3qn", 2, 60, {"env.current": {"speed": 0.4}}, ["env.current.speed=0.4"]),
    ],
)
def test_train_writes_the_clis_run(cli, tmp_path, env, algo, seed, episodes, sets, cli_sets):
    ours, theirs = tmp_path / "python", tmp_path / "cli"
    result = ipd3qn.train(env=env, algo=algo, seed=seed, episodes=episodes, set=sets, out=ours)
    flags = [arg for s in cli_sets for arg in ("--set", s)]
    run_cli(
        cli, "train", "--env", env, "--algo", algo, "--seed", str(seed), "--episodes", str(episodes), *flags,
        "--out", str(theirs),
    )
    assert rows_without_wall_time(ours / "episodes.csv") == rows_without_wall_time(theirs / "episodes.csv")
    assert (ours / "plan.toml").read_text() == (theirs / "plan.toml").read_text()
    assert (ours / "model.safetensors").read_bytes() == (theirs / "model.safetensors").read_bytes()
    assert summary_without_wall_time(ours / "summary.json") == summary_without_wall_time(theirs / "summary.json")
    if (theirs / "evals.csv").exists():
        assert (ours / "evals.csv").read_text() == (theirs / "evals.csv").read_text()
    # The returned records are the files' rows.
    episodes = result["episodes"]
    with (ours / "episodes.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(episodes["episode"]) == len(rows) == episodes_run(result)
    assert list(episodes) == list(rows[0])
    for i, row in enumerate(rows):
        assert float(row["score"]) == episodes["score"][i]
        assert int(row["env_steps"]) == episodes["env_steps"][i]
        assert row["env"] == episodes["env"][i] and int(row["seed"]) == episodes["seed"][i]
    assert result["summary"]["run"] == f"{env}/{algo}/seed-{seed}"
    assert result["plan"] == (ours / "plan.toml").read_text()


def episodes_run(result) -> int:
    return result["summary"]["episodes"]


def test_train_without_out_returns_the_same_records(tmp_path):
    a = ipd3qn.train(env="maze", algo="dqn", seed=5, episodes=60)
    b = ipd3qn.train(env="maze", algo="dqn", seed=5, episodes=60, out=tmp_path / "run")
    for column in a["episodes"]:
        if column != "wall_seconds":
            assert a["episodes"][column] == b["episodes"][column], column


def test_pandas_style_columns():
    result = ipd3qn.train(env="mountaincar-v0", algo="dqn", seed=0, episodes=100)
    columns = result["episodes"]
    assert {len(v) for v in columns.values()} == {100}
    assert columns["env"] == ["mountaincar-v0"] * 100
    assert all(s == 200 for s in columns["steps"])


@pytest.mark.parametrize(
    "kwargs,cli_args",
    [
        ({"set": {"agent.lr": -1.0}}, ["--set", "agent.lr=-1.0"]),
        ({"set": {"agent.batch_size": 0}}, ["--set", "agent.batch_size=0"]),
        ({"set": {"env.encoding": "bogus"}}, ["--set", 'env.encoding="bogus"']),
        ({"config": "no/such.toml"}, ["--config", "no/such.toml"]),
    ],
)
def test_bad_input_raises_the_clis_message(cli, tmp_path, monkeypatch, kwargs, cli_args):
    monkeypatch.chdir(REPO)
    expected = cli_error(cli, "train", "--env", "maze", *cli_args, "--out", str(tmp_path / "cli"))
    with pytest.raises(ValueError) as raised:
        ipd3qn.train(env="maze", out=tmp_path / "python", **kwargs)
    assert str(raised.value) == expected
    assert not (tmp_path / "python").exists(), "nothing is written on bad input"


def test_bad_names_raise_value_errors():
    with pytest.raises(ValueError, match="unknown algorithm"):
        ipd3qn.train(env="maze", algo="sarsa")
    with pytest.raises(ValueError, match="unknown environment"):
        ipd3qn.train(env="lake")
    with pytest.raises(ValueError, match="give --env NAME or --config FILE"):
        ipd3qn.train()


def test_the_gil_is_released_while_training():
    ticks = []
    stop = threading.Event()

    def tick():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    thread = threading.Thread(target=tick)
    thread.start()
    try:
        started = time.perf_counter()
        ipd3qn.train(env="cartpole", algo="dqn", seed=0, episodes=300)
        ended = time.perf_counter()
    finally:
        stop.set()
        thread.join()
    during = [t for t in ticks if started < t < ended]
    # A thread that ran only at the 50 ms slice boundaries would tick about once per slice;
    # with the GIL free it ticks every millisecond or so.
    assert len(during) > 5 * max(1.0, (ended - started) / 0.05), (len(during), ended - started)


def ignore_sigint():
    """What a background job of a non-interactive shell gets (POSIX: an asynchronous list
    without job control starts with SIGINT ignored), as some CI runners do."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@pytest.mark.parametrize("launcher", ["sigint-default", "sigint-ignored"])
def test_ctrl_c_raises_keyboard_interrupt_promptly_and_leaves_a_checkpoint(cli, tmp_path, launcher):
    out = tmp_path / "run"
    # Python installs its KeyboardInterrupt handler only when SIGINT is at its default at
    # start-up, so the child sets the disposition it is tested with itself, first thing,
    # rather than inherit whatever the test's own launcher had.
    script = textwrap.dedent(
        f"""
        import signal
        signal.signal(signal.SIGINT, signal.default_int_handler)
        import sys, time, ipd3qn
        print("training", flush=True)
        started = time.perf_counter()
        try:
            ipd3qn.train(env="maze", algo="ipd3qn", seed=4, episodes=10**7, out={str(out)!r})
        except KeyboardInterrupt:
            print(f"interrupted {{time.perf_counter():.6f}}", flush=True)
            sys.exit(3)
        """
    )
    preexec = ignore_sigint if launcher == "sigint-ignored" else None
    proc = subprocess.Popen(
        [sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, cwd=REPO, preexec_fn=preexec
    )
    assert proc.stdout.readline().strip() == "training"
    time.sleep(1.5)
    sent = time.perf_counter()
    proc.send_signal(signal.SIGINT)
    try:
        stdout, _ = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 3, stdout
    caught = float(stdout.split("interrupted ")[1])
    assert caught - sent < 2.0, f"KeyboardInterrupt {caught - sent:.3f} s after SIGINT"
    # The checkpoint resumes with the CLI.
    assert (out / "checkpoint.json").is_file()
    checkpoint = json.loads((out / "checkpoint.json").read_text())
    assert checkpoint["plan"]["train"]["episodes"] == 10**7
    assert not (out / "summary.json").exists()


def test_a_bad_keyword_argument_is_named_as_python_spells_it():
    # The CLI places this on `--episodes 0`; from Python it is the keyword argument.
    with pytest.raises(ValueError, match=r"^episodes=0: the episode budget is 0"):
        ipd3qn.train(env="maze", episodes=0)
    with pytest.raises(ValueError, match=r"^episodes=0: "):
        ipd3qn.compare(out="unused", env="maze", algos="dqn", seeds=1, episodes=0)
