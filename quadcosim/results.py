"""Result files: the time series streamed to CSV, metrics to JSON; every file written under a temporary
name and moved into place, so an interrupted run leaves no half-written file."""

from __future__ import annotations

import io
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from .master import Column


def atomic_write_bytes(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def atomic_write_json(path: Path, obj: Any) -> None:
    atomic_write_bytes(path, (json.dumps(obj, indent=2, sort_keys=False, allow_nan=False) + "\n").encode())


def csv_header(columns: list[Column]) -> str:
    return ",".join(["time [s]"] + [f"{c.name} [{c.unit or '1'}]" for c in columns])


class CsvSink:
    """Streams rows to `<path>` through a temporary file; `commit()` moves it into place."""

    def __init__(self, path: Path, columns: list[Column], fmt: str = "%.17g") -> None:
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        self.tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
        self.f = open(self.tmp, "w", encoding="utf-8", newline="\n")
        self.f.write(csv_header(columns) + "\n")
        self.fmt = fmt
        self.rows = 0

    def __call__(self, t: np.ndarray, data: np.ndarray) -> None:
        block = np.column_stack([t, data])
        buf = io.StringIO()
        np.savetxt(buf, block, fmt=self.fmt, delimiter=",")
        self.f.write(buf.getvalue())
        self.rows += len(t)

    def commit(self) -> None:
        self.f.flush()
        os.fsync(self.f.fileno())
        self.f.close()
        os.replace(self.tmp, self.path)

    def abort(self) -> None:
        if not self.f.closed:
            self.f.close()
        try:
            os.unlink(self.tmp)
        except FileNotFoundError:
            pass


def read_csv(path: Path) -> tuple[list[str], list[str], np.ndarray]:
    """(names, units, data) of a time-series CSV written by CsvSink; data column 0 is time."""
    with open(path, encoding="utf-8") as f:
        header = f.readline().rstrip("\n").split(",")
    names, units = [], []
    for h in header:
        name, _, unit = h.rpartition(" [")
        names.append(name)
        units.append(unit.rstrip("]"))
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return names, units, data
