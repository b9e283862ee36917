"""Python values to the CLI's ``--set key=value`` strings.

The Rust core resolves a config exactly as ``ipd3qn ... --set`` does, so that a kwarg and a
flag mean the same and fail with the same message. Nested dicts become dotted keys, which
change only the keys given (``current={"speed": 0.5}`` is ``--set env.current.speed=0.5``).
"""

from __future__ import annotations

import json
import math
import os
import re
from typing import Any, Mapping

import numpy as np

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def toml_literal(value: Any) -> str:
    """The TOML literal of a Python value (bool, int, float, str, path, list, dict)."""
    if isinstance(value, np.generic):
        value = value.item()
    elif isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, (str, os.PathLike)):
        # JSON's string escapes are all TOML basic-string escapes.
        return json.dumps(os.fspath(value))
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_literal(v) for v in value) + "]"
    if isinstance(value, Mapping):
        items = ", ".join(f"{_key(k)} = {toml_literal(v)}" for k, v in value.items())
        return "{ " + items + " }" if items else "{}"
    raise ValueError(
        f"{value!r} ({type(value).__name__}) cannot be a config value\n"
        "  help: give a bool, int, float, str, path, list or dict"
    )


def _key(k: Any) -> str:
    k = str(k)
    return k if _BARE_KEY.match(k) else json.dumps(k)


def to_sets(values: Mapping[str, Any], prefix: str = "") -> list[str]:
    """``{"encoding": "patch", "current": {"speed": 0.5}}`` with prefix ``env.`` to
    ``['env.encoding="patch"', 'env.current.speed=0.5']``."""
    sets: list[str] = []
    for key, value in values.items():
        path = f"{prefix}{key}"
        if isinstance(value, Mapping) and value:
            sets.extend(to_sets(value, prefix=f"{path}."))
        else:
            sets.append(f"{path}={toml_literal(value)}")
    return sets
