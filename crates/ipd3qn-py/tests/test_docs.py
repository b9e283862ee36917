"""The README's Python example runs as written (issue #30), in a scratch directory whose
`maps`, `configs` and `models` are the repository's, so that its relative paths work and its
outputs land there."""

from __future__ import annotations

import os
import re
from pathlib import Path

from conftest import REPO


def python_blocks(text: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", text, re.S)


def test_the_readmes_python_example_runs(tmp_path: Path, capsys) -> None:
    blocks = python_blocks((REPO / "README.md").read_text())
    assert blocks, "the README shows Python"
    for shared in ("maps", "configs", "models"):
        (tmp_path / shared).symlink_to(REPO / shared)
    here = os.getcwd()
    os.chdir(tmp_path)
    try:
        for block in blocks:
            exec(compile(block, "README.md", "exec"), {"__name__": "readme"})
    finally:
        os.chdir(here)
    printed = capsys.readouterr().out
    # It trains and prints the convergence episode (a number, or None when it never converged).
    assert printed.strip(), "the example printed nothing"
    assert (tmp_path / "runs" / "py-maze" / "model.safetensors").is_file()


def test_python_blocks_are_found() -> None:
    assert python_blocks("a\n```python\nx = 1\n```\n```sh\ny\n```\n") == ["x = 1\n"]
