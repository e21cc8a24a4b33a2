"""Where the master's rows go: the `Sink` protocol, the two file sinks (`NpzSink`: compressed numpy arrays, the
default; `CsvSink`: the 17-digit CSV), the time-series formats (`FORMATS`) and their reader (`read_timeseries`),
and `ForkedSink`, which runs a file sink in a helper process on another core.

The master hands a sink the record's columns once (`set_columns`), then the rows chunk by chunk (`write`).
A `FileSink` writes one file all or nothing: under a temporary name, moved into place by `commit()`,
removed by `abort()`. The formats are described in docs/results.md ("Time-series formats").

Formatting 17 significant digits is the dearest part of writing the CSV (a fifth of a whole
`quadcosim run` when done in line, measured). `ForkedSink` therefore forks a helper process, before any
FMU is loaded, that runs the file sink on another core while the co-simulation runs, and that can hand
the rows it received to a function at the end (the runner draws the figures there). Where forking is not
safe (`can_fork`: not Linux, other threads running, a daemonic worker) the runner uses the file sink in
line. Either way the file holds the same bytes.
"""

from __future__ import annotations

import importlib
import io
import itertools
import json
import lzma
import os
import pickle
import signal
import struct
import sys
import threading
import traceback
import zipfile
import zlib
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any, BinaryIO, Protocol

import numpy as np

from ..lifetime import fork_helper


@dataclass
class Column:
    """One column of the record: an output of one FMU instance."""

    name: str  # "instance.variable"
    unit: str
    instance: str
    variable: str


class Sink(Protocol):
    """Receives the record: its columns once, before the first step, then the rows chunk by chunk, in order."""

    def set_columns(self, columns: list[Column]) -> None: ...

    def write(self, time: np.ndarray, data: np.ndarray) -> None:
        """A chunk of rows: time (rows,) and data (rows x columns), valid during the call only (the master writes the
        next chunk into the same buffer): a sink that keeps rows copies them."""


class FileSink(Sink, Protocol):
    """A sink that writes one file, all or nothing."""

    path: Path

    def commit(self) -> None:
        """Finish the file and move it into place."""

    def abort(self) -> None:
        """Remove what was written; the destination is left as it was."""


def csv_header(columns: list[Column]) -> str:
    return ",".join(["time [s]"] + [f"{c.name} [{c.unit or '1'}]" for c in columns])


class CsvSink:
    """The record as CSV (a header line, then np.savetxt's text of every row: time and every column, `fmt`),
    streamed to a temporary file beside `path`; `commit()` moves it into place."""

    def __init__(self, path: Path, fmt: str = "%.17g") -> None:
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        self.tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
        self.fmt = fmt
        self.rows = 0
        self.f: BinaryIO | None = None

    def set_columns(self, columns: list[Column]) -> None:
        if self.f is None:
            self.f = open(self.tmp, "wb")
            self.f.write((csv_header(columns) + "\n").encode("utf-8"))

    def write(self, time: np.ndarray, data: np.ndarray) -> None:
        self.f.write(_savetxt_bytes(np.column_stack([time, data]), self.fmt))
        self.rows += len(time)

    def commit(self) -> None:
        self.f.flush()
        os.fsync(self.f.fileno())
        self.f.close()
        os.replace(self.tmp, self.path)

    def abort(self) -> None:
        if self.f is not None and not self.f.closed:
            self.f.close()
        self.tmp.unlink(missing_ok=True)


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


def _npy_header(dtype: np.dtype, rows: int) -> bytes:
    """The .npy header (format 1.0) of a 1-D array of `rows` values of `dtype`, as np.save writes it."""
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buf, {"descr": np.lib.format.dtype_to_descr(dtype), "fortran_order": False, "shape": (rows,)}
    )
    return buf.getvalue()


def _crc32_concat(crc_a: int, crc_b: int, len_b: int) -> int:
    """The CRC-32 of A + B from the CRC-32s of A and B (CRC-32 is affine in the data: zlib's crc32_combine)."""
    zeros = bytes(len_b)
    return zlib.crc32(zeros, crc_a) ^ crc_b ^ zlib.crc32(zeros)


class _Passthrough:
    """Stands in for zipfile's compressor of a member whose compressed bytes are written as they are."""

    def compress(self, data: bytes) -> bytes:
        return data

    def flush(self) -> bytes:
        return b""


class _LzmaMember:
    """The compressed bytes of one LZMA zip member (APPNOTE 5.8: version, properties, a raw LZMA1 stream), its literal
    coder aligned to the values (lc 0, lp = pb = log2 of the item size: 2 for float32, 3 for float64, each byte
    modelled by its place in the value) at preset 0's dictionary; any zip reader (np.load) decodes it."""

    DICT = 1 << 18
    LC = 0

    def __init__(self, itemsize: int = 4) -> None:
        align = {1: 0, 2: 1, 4: 2}.get(itemsize, 3)  # lp and pb reach 4 at most; 3 (8 bytes) fits float64
        filt = {"id": lzma.FILTER_LZMA1, "preset": 0, "dict_size": self.DICT, "lc": self.LC, "lp": align, "pb": align}
        self.comp = lzma.LZMACompressor(lzma.FORMAT_RAW, filters=[filt])
        props = bytes([(align * 5 + align) * 9 + self.LC]) + struct.pack("<I", self.DICT)
        self.head: bytes | None = struct.pack("<BBH", 9, 4, len(props)) + props  # LZMA SDK version 9.4, then props

    def compress(self, data: bytes) -> bytes:
        head, self.head = self.head or b"", None
        return head + self.comp.compress(data)

    def flush(self) -> bytes:
        return (self.head or b"") + self.comp.flush()


def _member_info(name: str, compress_type: int) -> zipfile.ZipInfo:
    """Member `name`.npy of an archive: a fixed date and mode, so that its bytes depend on the data only."""
    info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
    info.compress_type = compress_type
    info.external_attr = 0o644 << 16
    return info


def _write_lzma_member(
    z: zipfile.ZipFile, info: zipfile.ZipInfo, itemsize: int, chunks: Iterable[bytes], crc: int, size: int
) -> None:
    """Member `info` of `z` from the raw bytes `chunks` (their CRC-32 `crc` and length `size`), compressed as
    `_LzmaMember` for values of `itemsize` bytes, one stream block by block."""
    comp = _LzmaMember(itemsize)
    with z.open(info, "w", force_zip64=True) as member:
        member._compressor = _Passthrough()
        for chunk in chunks:
            member.write(comp.compress(chunk))
        member.write(comp.flush())
        member._crc, member._file_size = crc, size


def npz_lzma_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """The bytes of an .npz archive of `arrays`, np.load's arrays exactly as np.savez's, each member LZMA-compressed
    as `_LzmaMember` (its coder aligned to the values): a run's float64 traces in about 15 % fewer bytes than
    np.savez_compressed gives. The bytes depend on the arrays only."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for name, arr in arrays.items():
            raw = io.BytesIO()
            np.lib.format.write_array(raw, np.asanyarray(arr), allow_pickle=False)
            data = raw.getvalue()
            info = _member_info(name, zipfile.ZIP_LZMA)
            _write_lzma_member(z, info, np.asarray(arr).dtype.itemsize, (data,), zlib.crc32(data), len(data))
    return buf.getvalue()


class _Column:
    """One column of an NpzSink, written as its rows arrive into a spill file beside the archive, with the CRC-32 and
    size of its raw bytes. Its first PROBE rows decide how: deflated (raw deflate at LEVEL) when they shrink to at
    most DEFLATE_BELOW of their size, else stored; with `lzma`, every column is compressed with LZMA when the archive
    is written. Most of a run's columns are noisy doubles that deflate saves 10 % of at 25 MB/s, far slower than the
    compiled run, and LZMA 40 % of at about 15 MB/s; the constant and slow ones deflate shrinks to almost nothing, fast,
    and LZMA further (time, float64 steps of h: 27 kB for 80 000 rows against deflate's 174 kB). The decision
    depends on the values only, so the archive's bytes do too. The .npy header, whose row count is known only at the
    end, goes in front then (for a deflated column as a deflate block of its own: a valid stream, the data's
    references never reach back into it; an LZMA one is one stream of both)."""

    LEVEL = 1  # as small as zlib's default level 6 on these columns (within 0.5 %), faster
    PROBE = 4096  # rows
    DEFLATE_BELOW = 0.8

    def __init__(self, spill: Path, dtype: np.dtype, lzma_stored: bool = False) -> None:
        self.spill = spill
        self.dtype = dtype
        self.lzma = lzma_stored  # every column LZMA-compressed: no deflate probe
        self.comp: Any = None  # the deflate stream, once deflated
        self.deflate: bool | None = False if lzma_stored else None  # undecided until PROBE rows or the end
        self.probe = bytearray()
        self.crc = 0
        self.size = 0
        self.f: BinaryIO | None = open(spill, "wb")

    def add(self, values: np.ndarray) -> None:
        raw = np.ascontiguousarray(values, dtype=self.dtype).tobytes()
        self.crc = zlib.crc32(raw, self.crc)
        self.size += len(raw)
        if self.deflate is None:
            self.probe += raw
            if len(self.probe) >= self.PROBE * self.dtype.itemsize:
                self._decide()
        elif self.deflate:
            self.f.write(self.comp.compress(raw))
        else:
            self.f.write(raw)

    def _decide(self) -> None:
        comp = zlib.compressobj(self.LEVEL, zlib.DEFLATED, -15)
        head = comp.compress(bytes(self.probe))
        self.deflate = len(head) + len(comp.copy().flush()) <= self.DEFLATE_BELOW * max(1, len(self.probe))
        if self.deflate:
            self.comp = comp
            self.f.write(head)
        else:
            self.f.write(self.probe)
        self.probe = bytearray()

    def write_member(self, z: zipfile.ZipFile, name: str, rows: int) -> None:
        """The column as member `name`.npy of `z`: header, then the spilled data, copied block by block."""
        if self.deflate is None:
            self._decide()
        if self.deflate:
            self.f.write(self.comp.flush())
        self.f.close()
        self.f = None
        header = _npy_header(self.dtype, rows)
        info = _member_info(name, zipfile.ZIP_DEFLATED if self.deflate else zipfile.ZIP_LZMA if self.lzma else zipfile.ZIP_STORED)
        if not self.deflate and self.lzma:
            self._write_lzma(z, info, header)
            return
        with z.open(info, "w", force_zip64=True) as member:
            if self.deflate:
                hcomp = zlib.compressobj(self.LEVEL, zlib.DEFLATED, -15)
                member._compressor = _Passthrough()
                member.write(hcomp.compress(header) + hcomp.flush(zlib.Z_SYNC_FLUSH))  # not final: the data's follow
            else:
                member.write(header)
            for block in self._blocks():
                member.write(block)
            if self.deflate:  # zipfile records the CRC and size of the uncompressed member: the header and the values
                member._crc = _crc32_concat(zlib.crc32(header), self.crc, self.size)
                member._file_size = len(header) + self.size
        self.spill.unlink()

    def _write_lzma(self, z: zipfile.ZipFile, info: zipfile.ZipInfo, header: bytes) -> None:
        """The column as an LZMA member: the header and the spilled values in one stream, compressed block by block."""
        crc = _crc32_concat(zlib.crc32(header), self.crc, self.size)
        _write_lzma_member(z, info, self.dtype.itemsize, itertools.chain((header,), self._blocks()), crc, len(header) + self.size)
        self.spill.unlink()

    def _blocks(self) -> Iterator[bytes]:
        """The spilled values, 1 MiB at a time."""
        with open(self.spill, "rb") as f:
            while block := f.read(1 << 20):
                yield block

    def discard(self) -> None:
        if self.f is not None:
            self.f.close()
            self.f = None
        self.spill.unlink(missing_ok=True)


class NpzSink:
    """The record as a numpy .npz archive: one array per column, named like the CSV column without its unit
    ("time", "plant.roll"), so `dict(np.load(path))` is the table; the units are JSON in the archive's comment
    ({"units": {name: unit}}, `npz_units`). Time is always float64 (exact); the other columns are `dtype` (float32:
    7 significant digits; float64: every bit), each deflated or stored as its values make worth it (`_Column`).

    Each column is compressed as its rows arrive (in the writer's helper process, beside the co-simulation) into a
    spill file of its own beside the archive, so memory stays flat however long the run (`--stream-only`); `commit()`
    writes the archive from them. The archive's bytes depend on the data only."""

    def __init__(self, path: Path, dtype: type = np.float32, lzma_stored: bool = False) -> None:
        self.path = path
        self.lzma = lzma_stored
        path.parent.mkdir(parents=True, exist_ok=True)
        self.tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
        self.dtype = np.dtype(dtype)
        self.rows = 0
        self.names: list[str] | None = None
        self.units: list[str] = []
        self.columns: list[_Column] = []

    def set_columns(self, columns: list[Column]) -> None:
        if self.names is None:
            self.names = ["time"] + [c.name for c in columns]
            self.units = ["s"] + [c.unit or "1" for c in columns]
            self.tmp.touch()
            for j in range(len(self.names)):
                spill = self.path.with_name(f".{self.path.name}.col{j}.tmp{os.getpid()}")
                self.columns.append(_Column(spill, np.dtype(np.float64) if j == 0 else self.dtype, self.lzma))

    def write(self, time: np.ndarray, data: np.ndarray) -> None:
        self.columns[0].add(time)
        for j, col in enumerate(self.columns[1:]):
            col.add(data[:, j])
        self.rows += len(time)

    def commit(self) -> None:
        with open(self.tmp, "wb") as f:
            with zipfile.ZipFile(f, "w", compression=zipfile.ZIP_DEFLATED) as z:
                z.comment = json.dumps({"units": dict(zip(self.names, self.units, strict=True))}).encode()
                for name, col in zip(self.names, self.columns, strict=True):
                    col.write_member(z, name, self.rows)
            f.flush()
            os.fsync(f.fileno())
        self.columns = []
        os.replace(self.tmp, self.path)

    def abort(self) -> None:
        for col in self.columns:
            col.discard()
        self.columns = []
        self.tmp.unlink(missing_ok=True)


# The file sink of each time-series format, by its key: a format of FORMATS needs its entry here.
SINKS: dict[str, Callable[[Path], FileSink]] = {
    "npz": lambda path: NpzSink(path, np.float32),
    "npz-compact": lambda path: NpzSink(path, np.float32, lzma_stored=True),
    "npz-exact": lambda path: NpzSink(path, np.float64),
    "csv-exact": CsvSink,
}


@dataclass(frozen=True)
class TimeseriesFormat:
    """A time-series format: its option name, the file it writes and how."""

    key: str
    file: str
    description: str

    def sink(self, out_dir: Path) -> FileSink:
        """The file sink of this format in `out_dir`; ValueError, naming the key and the known ones, for a key no sink
        writes (never a file of one suffix written in another format)."""
        try:
            make = SINKS[self.key]
        except KeyError:
            raise ValueError(
                f"time-series format {self.key!r}: no sink writes it; the known formats: {', '.join(SINKS)}"
            ) from None
        return make(out_dir / self.file)


FORMATS: dict[str, TimeseriesFormat] = {
    f.key: f
    for f in (
        TimeseriesFormat(
            "npz", "timeseries.npz", "numpy arrays (deflate), time float64, the other columns float32 (7 significant digits)"
        ),
        TimeseriesFormat("npz-exact", "timeseries.npz", "numpy arrays (deflate), every column float64 (every bit)"),
        TimeseriesFormat(
            "npz-compact",
            "timeseries.npz",
            "as npz, every column compressed with LZMA: about 40 % smaller, a second more CPU a run",
        ),
        TimeseriesFormat("csv-exact", "timeseries.csv", "CSV text, 17 significant digits (every bit; about 9 times larger)"),
    )
}
DEFAULT_FORMAT = "npz"
STUDY_FORMAT = "npz-compact"  # reproduce's runs: 18 of them kept for the report, the bytes matter more than a second


def timeseries_format(key: str, where: str = "--format") -> TimeseriesFormat:
    """The format named `key`; a ValueError naming `where` and the choices otherwise."""
    try:
        return FORMATS[key]
    except (KeyError, TypeError):
        raise ValueError(f"{where} {key!r}: unknown time-series format; choose one of {', '.join(FORMATS)}") from None


def npz_units(path: Path) -> dict[str, str]:
    """{column: unit} of a timeseries.npz written by NpzSink (from the archive's comment)."""
    with zipfile.ZipFile(path) as z:
        try:
            return json.loads(z.comment.decode() or "{}").get("units", {})
        except ValueError:
            return {}


def read_timeseries(path: Path) -> tuple[list[str], list[str], np.ndarray]:
    """(names, units, data as float64, column 0 time) of a time series in any of FORMATS: a file, or a run's folder
    (its timeseries.npz, else its timeseries.csv)."""
    path = Path(path)
    if path.is_dir():
        path = next((path / f for f in ("timeseries.npz", "timeseries.csv") if (path / f).is_file()), path / "timeseries.npz")
    if path.suffix == ".csv":
        from .results import read_csv

        return read_csv(path)
    with np.load(path) as z:
        names = list(z.files)
        data = np.column_stack([z[n].astype(np.float64) for n in names]) if names else np.empty((0, 0))
    units = npz_units(path)
    return names, [units.get(n, "") for n in names], data


PIPE_BYTES = 1 << 20  # the rows' pipe: 16 times Linux's default, so that the loop rarely waits for the helper


def _widen(fd: int) -> None:
    """Give the pipe `fd` PIPE_BYTES of capacity where the system allows (Linux; its limit is
    /proc/sys/fs/pipe-max-size, 1 MiB by default); elsewhere, or refused, it keeps its own."""
    import fcntl

    if hasattr(fcntl, "F_SETPIPE_SZ"):
        try:
            fcntl.fcntl(fd, fcntl.F_SETPIPE_SZ, PIPE_BYTES)
        except OSError:
            pass


class ForkedSink:
    """A FileSink run by a forked helper process (started before any FMU is loaded). The parent sends each
    chunk through a pipe (the pipe's capacity is the only buffer: when the helper falls behind, the parent
    waits, so memory stays flat). `commit()` waits until the file is in place; `call(target, ...)` has the
    helper run fn(time, data, ...) on the rows it kept; `abort()` stops the helper and removes the file."""

    def __init__(self, sink: FileSink, keep_rows: int = 0, preload: tuple[str | tuple[str, ...], ...] = ()) -> None:
        """keep_rows: the number of rows expected, kept by the helper for `call` (0: none kept);
        preload: modules the helper imports at once, while the parent simulates, and whose warm() it runs (an entry
        (name, *args): warm(*args))."""
        self.sink = sink
        self.path = sink.path
        self.rows = 0
        self.cols: int | None = None
        self.done = False
        down_r, down_w = os.pipe()
        _widen(down_w)
        up_r, up_w = os.pipe()
        self.pid = fork_helper()  # it dies with its parent: no orphan writes into a folder the clean-up removed
        if self.pid == 0:  # the helper
            code = 1
            try:
                os.close(down_w)
                os.close(up_r)
                signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides: commit or abort
                _serve(Connection(down_r, writable=False), Connection(up_w, readable=False), sink, keep_rows, preload)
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
            self._send(("columns", columns))

    def write(self, time: np.ndarray, data: np.ndarray) -> None:
        block = np.ascontiguousarray(np.column_stack([time, data]))
        self._send(("rows", len(time)))
        self.down.send_bytes(memoryview(block).cast("B"))
        self.rows += len(time)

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

    def call(self, target: str, *args: Any) -> Any:
        """fn(time, data, *args) run by the helper on the rows it kept, fn named "module:function" (the helper
        imports it: this process need not); returns its result."""
        self._send(("call", (target, args)))
        return self._reply()

    def close(self) -> None:
        """End the helper after commit (and call)."""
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
        self.sink.abort()  # the helper was killed: remove its temporary file from here


class _KeptRows:
    """The rows the helper keeps for `call`: one preallocated block for the rows expected, more blocks beyond."""

    def __init__(self, expected: int) -> None:
        self.expected = expected
        self.blocks: list[np.ndarray] = []
        self.filled = 0

    def add(self, block: np.ndarray) -> None:
        if not self.expected:
            return
        if not self.blocks:
            self.blocks.append(np.empty((self.expected, block.shape[1])))
        room = min(len(block), self.expected - self.filled)
        self.blocks[0][self.filled : self.filled + room] = block[:room]
        if room < len(block):
            self.blocks.append(block[room:].copy())
        self.filled += room

    def rows(self) -> np.ndarray:
        first = self.blocks[0][: self.filled]
        return np.concatenate([first, *self.blocks[1:]]) if len(self.blocks) > 1 else first


def _preload(modules: tuple[str | tuple[str, ...], ...]) -> None:
    """Import each module and run its warm(*args), if it has one (an entry: the module's name, or (name, *args)); a
    failure here is the call's to report, not the helper's."""
    for entry in modules:
        name, *args = (entry,) if isinstance(entry, str) else entry
        try:
            warm = getattr(importlib.import_module(name), "warm", None)
            if callable(warm):
                warm(*args)
        except Exception:  # the call that needs the module imports it again and reports what is wrong
            pass


def _serve(down: Connection, up: Connection, sink: FileSink, keep_rows: int, preload: tuple) -> None:
    """The helper's loop: columns, rows, commit, call, exit, in the order the parent sends them."""
    kept = _KeptRows(keep_rows)
    cols = 1
    # The modules to preload (matplotlib for the figures: half a second) are imported beside the rows, not before
    # them: a compiled run sends all its rows in a fraction of a second and would otherwise wait for the import; a
    # module's warm(), if it has one, fills its caches there too (the figures' fonts and labels: cosim.plots.warm).
    loading = threading.Thread(target=_preload, args=(preload,), daemon=True)
    loading.start()
    try:
        while True:
            what, arg = pickle.loads(down.recv_bytes())
            if what == "rows":  # the chunk follows in the next message
                block = np.frombuffer(down.recv_bytes(), dtype=np.float64).reshape(arg, cols)
                sink.write(block[:, 0], block[:, 1:])
                kept.add(block)
            elif what == "columns":
                cols = len(arg) + 1
                sink.set_columns(arg)
            elif what == "commit":
                sink.commit()
                up.send_bytes(pickle.dumps(("ok", None)))
            elif what == "call":
                target, args = arg
                loading.join()
                try:
                    module, _, name = target.partition(":")
                    fn = getattr(importlib.import_module(module), name)
                    rows = kept.rows()
                    up.send_bytes(pickle.dumps(("ok", fn(rows[:, 0], rows[:, 1:], *args))))
                except Exception:
                    up.send_bytes(pickle.dumps(("error", traceback.format_exc())))
            elif what == "exit":
                return
    except EOFError:  # the parent went away: leave nothing behind
        sink.abort()
    except Exception:
        sink.abort()
        try:
            up.send_bytes(pickle.dumps(("error", traceback.format_exc())))
        except OSError:
            pass


def can_fork() -> bool:
    """Forking a helper is safe here: POSIX, only this thread running, and not a daemonic multiprocessing worker."""
    if not hasattr(os, "fork") or sys.platform == "darwin" or os.environ.get("QUADCOSIM_NO_WRITER"):
        return False
    import multiprocessing

    return threading.active_count() == 1 and not multiprocessing.current_process().daemon
