"""Shared fixtures: the repository, the CLI binary the parity tests compare against."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


@pytest.fixture(scope="session")
def cli() -> Path:
    """The `ipd3qn` binary: $IPD3QN_BIN, else target/release/ipd3qn (the README's test
    command builds it before pytest runs)."""
    path = Path(os.environ.get("IPD3QN_BIN", REPO / "target" / "release" / "ipd3qn"))
    assert path.is_file(), f"{path} is missing: run `cargo build --release` first (or set IPD3QN_BIN)"
    return path


def run_cli(cli: Path, *args: str, expect: int = 0) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run([str(cli), *args], cwd=REPO, capture_output=True, text=True, timeout=600)
    assert proc.returncode == expect, f"ipd3qn {' '.join(args)} exited {proc.returncode}:\n{proc.stderr}"
    return proc


def cli_error(cli: Path, *args: str) -> str:
    """The message of a CLI error (exit code 2), without its `error: ` prefix."""
    stderr = run_cli(cli, *args, expect=2).stderr
    assert "error: " in stderr, stderr
    return stderr[stderr.rindex("error: ") + len("error: ") :].rstrip("\n")


def trace(cli: Path, *args: str) -> list[dict]:
    out = run_cli(cli, "trace", *args).stdout
    return [json.loads(line) for line in out.splitlines() if line.strip()]
