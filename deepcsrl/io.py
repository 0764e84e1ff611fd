"""Files written atomically: a crash mid-write leaves the previous version intact."""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np


def write_atomic(path: str | os.PathLike, write: Callable[[str], None]) -> Path:
    """Call ``write(temporary_path)``, then move the result onto ``path`` in one step.

    The temporary file lives in the same folder, so the final ``os.replace`` is atomic.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(handle)
    try:
        write(temporary)
        os.replace(temporary, path)
    except BaseException:
        if os.path.exists(temporary):
            os.unlink(temporary)
        raise
    return path


def write_json(path: str | os.PathLike, data) -> Path:
    """Write ``data`` as indented JSON, atomically."""

    def dump(temporary: str) -> None:
        with open(temporary, "w") as file:
            json.dump(data, file, indent=2, allow_nan=False)
            file.write("\n")

    return write_atomic(path, dump)


def finite_or_none(value):
    """JSON has no nan/inf: non-finite numbers (a diverged run's values) become null, in nested
    dicts, lists and tuples too."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: finite_or_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_or_none(v) for v in value]
    return value


def save_array(path: str | os.PathLike, array: np.ndarray) -> None:
    """``np.save`` to exactly ``path`` (``np.save`` given a name appends ``.npy`` to it)."""
    with open(path, "wb") as handle:
        np.save(handle, array)
