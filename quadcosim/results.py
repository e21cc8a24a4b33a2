"""Result files: the time series streamed to CSV, metrics to JSON; every file written under a temporary
name and moved into place, so an interrupted run leaves no half-written file.

Formatting 17 significant digits is the dearest part of writing the CSV (a fifth of a whole
`quadcosim run` when done in line, measured). `ForkedCsvSink` therefore forks a helper process that
formats and writes the chunks (and draws the figures at the end) on another core while the
co-simulation runs; where forking is not safe (`can_fork_writer`: not Linux, other threads running,
a daemonic worker) the runner writes in line with `CsvSink`. Either way the file holds the same bytes."""

from __future__ import annotations

import json
import os
import pickle
import signal
import sys
import threading
import traceback
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import numpy as np

from .master import Column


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
        self.f.write(_savetxt_bytes(np.column_stack([t, data]), self.fmt).decode("ascii"))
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


def _savetxt_bytes(block: np.ndarray, fmt: str) -> bytes:
    """What np.savetxt(fmt=fmt, delimiter=",") writes for `block`, with each distinct column formatted
    once (a constant column: one value) by one % over a tuple of Python floats, then joined row by row.
    Formatting is the cost: the paper scenario's record has 12 repeated or constant columns of 40."""
    rows, cols = block.shape
    if rows == 0:
        return b""
    texts: dict[bytes, list[str]] = {}
    columns = []
    line = fmt + "\n"
    for j in range(cols):
        col = np.ascontiguousarray(block[:, j])
        key = col.tobytes()
        text = texts.get(key)
        if text is None:
            bits = col.view(np.int64)
            if (bits == bits[0]).all():
                text = [fmt % col[0].item()] * rows
            else:
                text = ((line * rows) % tuple(col.tolist())).split("\n", rows - 1)
                text[-1] = text[-1][:-1]
            texts[key] = text
        columns.append(text)
    return ("\n".join(map(",".join, zip(*columns, strict=True))) + "\n").encode("ascii")


class ForkedCsvSink:
    """A CsvSink whose formatting and writing run in a forked helper process (started before any FMU is
    loaded). The parent sends each chunk through a pipe (the pipe's capacity is the only buffer: when
    the helper falls behind, the parent waits, so memory stays flat). `commit()` waits for the file and
    moves it into place; `figures(...)` has the helper draw the figures from the rows it received;
    `abort()` stops the helper and removes the temporary file."""

    def __init__(self, path: Path, fmt: str = "%.17g", keep_rows: int = 0) -> None:
        """keep_rows: the number of rows expected, kept by the helper for the figures (0: none kept)."""
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        self.tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
        self.fmt = fmt
        self.rows = 0
        self.cols: int | None = None
        self.done = False
        down_r, down_w = os.pipe()
        up_r, up_w = os.pipe()
        self.pid = os.fork()
        if self.pid == 0:  # the helper
            code = 1
            try:
                os.close(down_w)
                os.close(up_r)
                signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides: commit or abort
                _helper(Connection(down_r, writable=False), Connection(up_w, readable=False), self.tmp, fmt, keep_rows)
                code = 0
            finally:
                os._exit(code)
        os.close(down_r)
        os.close(up_w)
        self.down = Connection(down_w, readable=False)
        self.up = Connection(up_r, writable=False)

    def set_columns(self, columns: list[Column]) -> None:
        if self.cols is None:
            self.cols = len(columns) + 1
            self._send(("header", csv_header(columns)))

    def __call__(self, t: np.ndarray, data: np.ndarray) -> None:
        block = np.ascontiguousarray(np.column_stack([t, data]))
        self._send(("rows", len(t)))
        self.down.send_bytes(memoryview(block).cast("B"))
        self.rows += len(t)

    def _send(self, obj: Any) -> None:
        self.down.send_bytes(pickle.dumps(obj))

    def _reply(self) -> Any:
        try:
            status, value = pickle.loads(self.up.recv_bytes())
        except EOFError:
            raise RuntimeError(f"the writer of {self.path} stopped unexpectedly") from None
        if status != "ok":
            raise RuntimeError(f"writing {self.path} failed in the writer process:\n{value}")
        return value

    def commit(self) -> None:
        self._send(("commit", None))
        self._reply()
        os.replace(self.tmp, self.path)

    def figures(self, *args: Any) -> list[Path]:
        """plots.figures(time, data, *args) on the rows sent, drawn by the helper."""
        self._send(("figures", args))
        return self._reply()

    def close(self) -> None:
        """End the helper after commit (and figures)."""
        if not self.done:
            self.done = True
            try:
                self._send(("exit", None))
            except OSError:
                pass
            self.down.close()
            self.up.close()
            os.waitpid(self.pid, 0)

    def abort(self) -> None:
        if not self.done:
            self.done = True
            try:
                os.kill(self.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            os.waitpid(self.pid, 0)
            self.down.close()
            self.up.close()
        try:
            os.unlink(self.tmp)
        except FileNotFoundError:
            pass


def _helper(down: Connection, up: Connection, tmp: Path, fmt: str, keep_rows: int) -> None:
    kept: list[np.ndarray] = []  # one preallocated block for the expected rows, more blocks beyond
    filled = 0
    cols = 1
    f = open(tmp, "wb")
    try:
        if keep_rows:  # the figures will be wanted: import matplotlib now, while the parent simulates
            from . import plots  # noqa: F401
        while True:
            what, arg = pickle.loads(down.recv_bytes())
            if what == "rows":  # the chunk follows in the next message
                block = np.frombuffer(down.recv_bytes(), dtype=np.float64).reshape(arg, cols)
                f.write(_savetxt_bytes(block, fmt))
                if keep_rows:
                    if not kept:
                        kept.append(np.empty((keep_rows, cols)))
                    room = min(arg, keep_rows - filled)
                    kept[0][filled:filled + room] = block[:room]
                    if room < arg:
                        kept.append(block[room:].copy())
                    filled += room
            elif what == "header":
                cols = arg.count(",") + 1
                f.write((arg + "\n").encode("utf-8"))
            elif what == "commit":
                f.flush()
                os.fsync(f.fileno())
                f.close()
                up.send_bytes(pickle.dumps(("ok", None)))
            elif what == "figures":
                try:
                    rows = np.concatenate([kept[0][:filled], *kept[1:]]) if len(kept) > 1 else kept[0][:filled]
                    up.send_bytes(pickle.dumps(("ok", _figures_in_two(rows[:, 0], rows[:, 1:], arg))))
                except Exception:
                    up.send_bytes(pickle.dumps(("error", traceback.format_exc())))
            elif what == "exit":
                return
    except EOFError:  # the parent went away: leave nothing behind
        f.close()
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
    except Exception:
        f.close()
        try:
            up.send_bytes(pickle.dumps(("error", traceback.format_exc())))
        except OSError:
            pass


def _figures_in_two(time: np.ndarray, data: np.ndarray, args: tuple) -> list[Path]:
    """plots.figures drawn by this helper and a second forked one, about half each (2 cores)."""
    from .plots import FIGURES, figures

    names = list(FIGURES)
    mine, theirs = set(names[:2]), set(names[2:])  # tracking + errors (insets) | torques, theta_hat, G1_hat
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:
        code = 1
        try:
            os.close(r)
            try:
                reply = ("ok", figures(time, data, *args, only=theirs))
            except Exception:
                reply = ("error", traceback.format_exc())
            with os.fdopen(w, "wb") as f:
                f.write(pickle.dumps(reply))
            code = 0
        finally:
            os._exit(code)
    os.close(w)
    try:
        paths = figures(time, data, *args, only=mine)
    finally:
        with os.fdopen(r, "rb") as f:
            raw = f.read()
        os.waitpid(pid, 0)
    status, value = pickle.loads(raw) if raw else ("error", "the second figure process stopped unexpectedly")
    if status != "ok":
        raise RuntimeError(value)
    got = {p.name: p for p in [*paths, *value]}
    return [got[n] for n in names if n in got]


def can_fork_writer() -> bool:
    """Forking is safe here: POSIX, only this thread running, and not a daemonic multiprocessing worker."""
    if not hasattr(os, "fork") or sys.platform == "darwin" or os.environ.get("QUADCOSIM_NO_WRITER"):
        return False
    import multiprocessing

    return threading.active_count() == 1 and not multiprocessing.current_process().daemon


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
