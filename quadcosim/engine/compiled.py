"""The compiled loop (loop.c) for Python: built on first use (build.py), loaded with ctypes, fed the calls as data.

`Loop` holds the calls of one run (each an `Op`: a copy, or an FMI set, get or step with its function, instance
and argument addresses) and runs steps k .. k_end - 1 of it in C with the GIL released, writing the rows into
the caller's numpy arrays. It knows nothing of scenarios: quadcosim.cosim.master turns its orderings' calls into
ops and keeps every check and error text. The benchmark's native floor (quadcosim.perf.native_floor) runs the same
loop over the models' hooks without FMI: its instances are `Model`s and its ops `model_op`s.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

from ..errors import EngineError
from .build import library

SOURCE = Path(__file__).with_name("loop.c")
# qc_model.h, the contract of the models' hooks (and qc_real.h, which it includes): the native floor's calls, built in
# where the project's C sources are (a checkout; `pip install .` leaves them out, and the engine runs FMUs only).
NATIVE = Path(__file__).resolve().parents[2] / "native"
MODEL_HEADERS = (NATIVE / "include", NATIVE / "src" / "core")
# The flags of the native FMUs' build (quadcosim.fmus.native.CFLAGS) that matter here: no FMA contraction, so that
# t0 + k h rounds as Python's does; IEEE semantics. Plus a shared library.
FLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-fno-fast-math", "-fPIC", "-fvisibility=hidden", "-shared", "-Wall", "-Werror")

COPY, SET2, GET2, STEP2, SET3, GET3, STEP3, MODEL_SET, MODEL_GET, MODEL_REFRESH, MODEL_STEP = range(11)
_KINDS = {("set", 2): SET2, ("get", 2): GET2, ("step", 2): STEP2, ("set", 3): SET3, ("get", 3): GET3, ("step", 3): STEP3}
_MODEL_KINDS = {"set": MODEL_SET, "get": MODEL_GET, "refresh": MODEL_REFRESH, "step": MODEL_STEP}
MSG_LEN = 512  # QC_MSG_LEN of qc_model.h


class Op(ctypes.Structure):
    """qe_op of loop.c."""

    _fields_ = [
        ("kind", ctypes.c_int64),
        ("fn", ctypes.c_void_p),
        ("comp", ctypes.c_void_p),
        ("vrs", ctypes.c_void_p),
        ("idx", ctypes.c_void_p),
        ("values", ctypes.c_void_p),
        ("n", ctypes.c_int64),
        ("period", ctypes.c_int64),
        ("h", ctypes.c_double),
    ]


class Model(ctypes.Structure):
    """qe_model of loop.c: an instance of a model called through its hooks (the native floor)."""

    _fields_ = [
        ("model", ctypes.c_void_p),
        ("core", ctypes.c_void_p),
        ("v", ctypes.c_void_p),
        ("stale", ctypes.c_int64),
        ("message", ctypes.c_char * MSG_LEN),
    ]


class Run(ctypes.Structure):
    """qe_run of loop.c."""

    _fields_ = [
        ("ops", ctypes.c_void_p),
        ("n_before", ctypes.c_int64),
        ("n_after", ctypes.c_int64),
        ("cur", ctypes.c_void_p),
        ("t0", ctypes.c_double),
        ("h", ctypes.c_double),
        ("k", ctypes.c_int64),
        ("k_end", ctypes.c_int64),
        ("cols", ctypes.c_void_p),
        ("n_cols", ctypes.c_int64),
        ("every", ctypes.c_int64),
        ("rec_t", ctypes.c_void_p),
        ("rec", ctypes.c_void_p),
        ("rows", ctypes.c_int64),
        ("cancel", ctypes.c_void_p),
        ("yield_at", ctypes.c_double),
        ("failed", ctypes.c_int64),
        ("status", ctypes.c_int64),
    ]


_LIB: list[ctypes.CDLL] = []
_UNAVAILABLE: list[str] = []  # why the library cannot be built here, once found


def _fmi_headers() -> Path:
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def load() -> ctypes.CDLL:
    """The engine's library (built into the user cache on first use); an EngineError saying why not, and what to do."""
    if not _LIB:
        what = "the compiled engine (quadcosim/engine/loop.c)"
        models = (MODEL_HEADERS[0] / "qc_model.h").is_file()
        headers = [_fmi_headers(), *(MODEL_HEADERS if models else ())]
        path = library("qcengine", [SOURCE], headers, (*FLAGS, *(("-DQE_MODELS",) if models else ())), what=what)
        lib = ctypes.CDLL(str(path))  # CDLL: the GIL is released while the loop runs (the FMUs' loggers take it back)
        lib.qe_run_steps.argtypes = [ctypes.POINTER(Run)]
        lib.qe_run_steps.restype = ctypes.c_int
        lib.qe_layout.restype = ctypes.c_int64
        if lib.qe_layout() != 1000 * ctypes.sizeof(Op) + ctypes.sizeof(Run):
            raise EngineError(f"{path}: the compiled engine's structures do not match quadcosim/engine/compiled.py")
        if models:
            for fn, res, args in (
                ("qe_model_layout", ctypes.c_int64, []),
                ("qe_model_vars", ctypes.c_int64, [ctypes.c_void_p]),
                ("qe_model_core_size", ctypes.c_int64, [ctypes.c_void_p]),
                ("qe_model_defaults", None, [ctypes.c_void_p, ctypes.c_void_p]),
                ("qe_model_start", ctypes.c_int, [ctypes.POINTER(Model), ctypes.c_double]),
            ):
                getattr(lib, fn).restype, getattr(lib, fn).argtypes = res, args
        _LIB.append(lib)
    return _LIB[0]


def available() -> bool:
    """The engine can be built (or is) and loaded here; the reason it cannot is `unavailable_reason()`."""
    if _LIB:
        return True
    if _UNAVAILABLE:
        return False
    try:
        load()
    except (EngineError, OSError) as exc:
        _UNAVAILABLE.append(str(exc))
        return False
    return True


def unavailable_reason() -> str | None:
    """Why available() said no (None if it did not)."""
    return _UNAVAILABLE[0] if _UNAVAILABLE else None


def copy_op(dest: int, positions: tuple[int, ...]) -> tuple[Op, np.ndarray]:
    """dest[j] = cur[positions[j]]: an instance's inputs gathered into its input buffer at address `dest`."""
    idx = np.asarray(positions, dtype=np.int64)
    return Op(COPY, None, None, None, idx.ctypes.data, dest, len(idx)), idx


def io_op(kind: str, version: int, fn: int, comp: int, vrs: int, values: int, n: int) -> tuple[Op, None]:
    """fmi2SetReal / fmi2GetReal (kind "set" / "get"; FMI 3: fmi3SetFloat64 / fmi3GetFloat64) of n values."""
    return Op(_KINDS[kind, version], fn, comp, vrs, None, values, n), None


def step_op(version: int, fn: int, comp: int, h: float = 0.0) -> tuple[Op, None]:
    """fmi2DoStep / fmi3DoStep of the step's time, over the loop's step (`h` 0) or over `h` (an instance slower than
    the master: its op's `period` says at which steps it is made)."""
    return Op(_KINDS["step", version], fn, comp, None, None, None, 0, 1, h), None


def model_op(kind: str, model: Model, vrs: np.ndarray | None = None, values: int = 0) -> tuple[Op, np.ndarray | None]:
    """A model hook call of the native floor on instance `model`: "set" (v[vrs] from the values at address `values`),
    "get" (v[vrs] to them), "refresh" (the direct-feedthrough outputs, when an input changed) or "step"."""
    n = 0 if vrs is None else len(vrs)
    address = None if vrs is None else vrs.ctypes.data
    return Op(_MODEL_KINDS[kind], None, ctypes.addressof(model), address, None, values or None, n), vrs


class Loop:
    """The calls of one run (`ops`: the n_before calls before the row, then those after it) over the output vector
    `cur`, recording `cols` of it (None: all) for every step k with k % every == 0 into rec_t and rec."""

    def __init__(
        self,
        ops: list[tuple[Op, np.ndarray | None]],
        n_before: int,
        cur: np.ndarray,
        t0: float,
        h: float,
        cols: np.ndarray | None,
        every: int,
        rec_t: np.ndarray,
        rec: np.ndarray,
    ) -> None:
        self.lib = load()
        for a in (cur, rec_t, rec):
            if a.dtype != np.float64 or not a.flags.c_contiguous:
                raise ValueError("the engine's arrays must be C-contiguous float64")
        n_cols = len(cur) if cols is None else len(cols)
        if rec.ndim != 2 or rec.shape[1] != n_cols or len(rec_t) != len(rec):
            raise ValueError(f"the row buffer must be rows x {n_cols}")
        self.ops = (Op * len(ops))(*[op for op, _ in ops])
        self._keep = [a for _, a in ops if a is not None], cur, rec_t, rec  # what the addresses point into
        self.cols = None if cols is None else np.ascontiguousarray(cols, dtype=np.int64)
        self.cancel_flag = ctypes.c_int32(0)
        self.capacity = len(rec)
        self.run_args = Run(
            ctypes.addressof(self.ops),
            n_before,
            len(ops) - n_before,
            cur.ctypes.data,
            t0,
            h,
            0,
            0,
            None if self.cols is None else self.cols.ctypes.data,
            n_cols,
            every,
            rec_t.ctypes.data,
            rec.ctypes.data,
            0,
            ctypes.addressof(self.cancel_flag),
            0.0,
            -1,
            0,
        )

    def run(self, k: int, k_end: int, rows: int, seconds: float | None = None) -> tuple[int, int, int | None, int]:
        """Steps k .. k_end - 1, rows written from row `rows` of the buffer on; returns (next step, rows written, the
        index of the call that failed or None, its status). It returns early, between two steps, after `seconds`
        of wall time or when cancel() was called; the buffer must hold the rows of steps k .. k_end - 1."""
        every = self.run_args.every
        need = rows + -(-k_end // every) - -(-k // every)  # the steps k <= s < k_end with s % every == 0
        if need > self.capacity:
            raise ValueError(f"steps {k}..{k_end - 1}: {need} rows, the buffer holds {self.capacity}")
        r = self.run_args
        r.k, r.k_end, r.rows = k, k_end, rows
        if seconds is None:
            r.yield_at = 0.0
        else:
            import time

            r.yield_at = time.monotonic() + seconds
        self.lib.qe_run_steps(ctypes.byref(r))
        return r.k, r.rows, (None if r.failed < 0 else r.failed), r.status

    def cancel(self) -> None:
        """Stop the loop before its next step (from any thread)."""
        self.cancel_flag.value = 1
