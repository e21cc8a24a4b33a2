"""Result files: every file written under a temporary name and moved into place (an interrupted run leaves no
half-written file), JSON, and reading back a time-series CSV (the time series itself is written by cosim.sink)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np


def atomic_write_bytes(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)  # a failed write leaves neither a temporary nor a partial file
        raise


def atomic_write_json(path: Path, obj: Any) -> None:
    atomic_write_bytes(path, (json.dumps(obj, indent=2, sort_keys=False, allow_nan=False) + "\n").encode())


def read_csv(path: Path) -> tuple[list[str], list[str], np.ndarray]:
    """(names, units, data) of a time-series CSV written by cosim.sink.CsvSink; data column 0 is time."""
    with open(path, encoding="utf-8") as f:
        header = f.readline().rstrip("\n").split(",")
    names, units = [], []
    for h in header:
        name, _, unit = h.rpartition(" [")
        names.append(name)
        units.append(unit.rstrip("]"))
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return names, units, data
