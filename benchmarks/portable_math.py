"""The portable math (native/src/core/qc_math.c, fmu_src/control/portable_math.py) against the host's libm:
how often the two give the same double, the error of each against mpmath, and the cost of one call in C
and in Python.

    .venv/bin/python benchmarks/portable_math.py [--n 1000000] [--mp 20000] [--seed 1]

Agreement on --n arguments per range (C, both libraries called from one program compiled with the
builder's flags); error in ulp against mpmath at 160 bits on --mp of them (max and mean); the cost in ns
per call, the median of 5 passes over the arguments (C) or over 20 000 of them (Python).
"""

from __future__ import annotations

import argparse
import ctypes
import math
import random
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from fmu_src.control import portable_math as pm  # noqa: E402
from quadcosim.fmus.native import CFLAGS  # noqa: E402

BOTH = r"""
#include <math.h>
#include <stddef.h>
#include "qc_math.h"
#define MAP(name, expr) void name(const double *x, const double *y, double *o, size_t n) \
    { for (size_t i = 0; i < n; i++) o[i] = expr; }
MAP(q_sin, qc_sin(x[i])) MAP(q_cos, qc_cos(x[i])) MAP(q_exp, qc_exp(x[i])) MAP(q_pow, qc_pow(x[i], y[i]))
MAP(h_sin, sin(x[i])) MAP(h_cos, cos(x[i])) MAP(h_exp, exp(x[i])) MAP(h_pow, pow(x[i], y[i]))
"""

# (function, range label, x generator, y generator or None): the cores' arguments first
RANGES: list[tuple[str, str, Callable[[np.random.Generator, int], np.ndarray], Callable | None]] = [
    ("sin", "|x| <= pi/4 (roll, pitch)", lambda g, n: g.uniform(-math.pi / 4, math.pi / 4, n), None),
    ("sin", "[0, 80] (w t, reference)", lambda g, n: g.uniform(0.0, 80.0, n), None),
    ("sin", "|x| <= 1e6", lambda g, n: g.uniform(-1e6, 1e6, n), None),
    ("sin", "any finite double", lambda g, n: _finite_bits(g, n), None),
    ("cos", "|x| <= pi/4 (roll, pitch)", lambda g, n: g.uniform(-math.pi / 4, math.pi / 4, n), None),
    ("cos", "[0, 80] (w t, reference)", lambda g, n: g.uniform(0.0, 80.0, n), None),
    ("cos", "any finite double", lambda g, n: _finite_bits(g, n), None),
    ("exp", "[-1, 0] (filters, RBF nodes)", lambda g, n: g.uniform(-1.0, 0.0, n), None),
    ("exp", "[-745, 709]", lambda g, n: g.uniform(-745.0, 709.0, n), None),
    ("pow", "x^2, |x| <= 100 (RBF distances)", lambda g, n: g.uniform(-100.0, 100.0, n), lambda g, n: np.full(n, 2.0)),
    ("pow", "x in (0, 4), |y| <= 20", lambda g, n: g.uniform(0.0, 4.0, n), lambda g, n: g.uniform(-20.0, 20.0, n)),
]


def _finite_bits(g: np.random.Generator, n: int) -> np.ndarray:
    v = g.integers(0, 2**64, n, dtype=np.uint64, endpoint=False).view(np.float64)
    return np.where(np.isfinite(v), v, 1.0)


def build(tmp: Path) -> ctypes.CDLL:
    src = tmp / "both.c"
    src.write_text(BOTH)
    lib = tmp / "both.so"
    core = ROOT / "native" / "src" / "core"
    cmd = [
        "gcc",
        *CFLAGS,
        "-fvisibility=default",
        f"-I{core}",
        "-shared",
        str(src),
        str(core / "qc_math.c"),
        "-o",
        str(lib),
        "-lm",
    ]
    subprocess.run(cmd, check=True)
    so = ctypes.CDLL(str(lib))
    dp = np.ctypeslib.ndpointer(np.float64, flags="C_CONTIGUOUS")
    for f in ("sin", "cos", "exp", "pow"):
        for p in ("q_", "h_"):
            fn = getattr(so, p + f)
            fn.argtypes, fn.restype = [dp, dp, dp, ctypes.c_size_t], None
    return so


def ulp_error(got: float, exact) -> float:
    import mpmath

    near = float(exact)
    e = math.frexp(near)[1] if near != 0.0 else -1074
    if abs(exact) < mpmath.ldexp(1, e - 1):
        e -= 1
    return float(abs(mpmath.mpf(got) - exact) / mpmath.ldexp(1, max(e - 53, -1074)))


def errors(f: str, xs: np.ndarray, ys: np.ndarray, q: np.ndarray, h: np.ndarray, m: int) -> tuple[list[float], list[float]]:
    import mpmath

    mpmath.mp.prec = 160
    eq, eh = [], []
    for i in range(min(m, len(xs))):
        x = mpmath.mpf(float(xs[i]))
        exact = mpmath.power(x, mpmath.mpf(float(ys[i]))) if f == "pow" else getattr(mpmath, f)(x)
        if exact == 0 or not (math.isfinite(q[i]) and math.isfinite(h[i])) or abs(exact) < mpmath.ldexp(1, -1022):
            continue
        eq.append(ulp_error(float(q[i]), exact))
        eh.append(ulp_error(float(h[i]), exact))
    return eq, eh


def c_ns(fn, xs: np.ndarray, ys: np.ndarray, out: np.ndarray) -> float:
    ts = []
    for _ in range(5):
        t0 = time.perf_counter()
        fn(xs, ys, out, len(xs))
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts) / len(xs) * 1e9


def py_ns(f: str, xs: list[float], ys: list[float], port: bool) -> float:
    fn = getattr(pm if port else math, f)
    ts = []
    for _ in range(5):
        t0 = time.perf_counter()
        if f == "pow":
            for x, y in zip(xs, ys, strict=True):
                fn(x, y)
        else:
            for x in xs:
                fn(x)
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts) / len(xs) * 1e9


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000, help="arguments per range for the agreement (C)")
    ap.add_argument("--mp", type=int, default=20_000, help="arguments per range checked against mpmath")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    if shutil.which("gcc") is None:
        sys.exit("gcc is not on PATH")
    g = np.random.default_rng(args.seed)
    with tempfile.TemporaryDirectory() as tmp:
        so = build(Path(tmp))
        print(f"host libm: {' '.join(__import__('platform').libc_ver())}, {args.n} arguments per range, {args.mp} against mpmath")
        print(f"{'function':8s} {'range':34s} {'equal':>9s} {'port max/mean ulp':>18s} {'libm max/mean ulp':>18s}")
        for f, label, gx, gy in RANGES:
            xs = np.ascontiguousarray(gx(g, args.n))
            ys = np.ascontiguousarray(gy(g, args.n) if gy else xs)
            q, h = np.empty_like(xs), np.empty_like(xs)
            getattr(so, "q_" + f)(xs, ys, q, len(xs))
            getattr(so, "h_" + f)(xs, ys, h, len(xs))
            both = np.isfinite(q) | np.isfinite(h)
            equal = np.count_nonzero(q.view(np.uint64)[both] == h.view(np.uint64)[both]) / max(np.count_nonzero(both), 1)
            eq, eh = errors(f, xs, ys, q, h, args.mp)
            print(
                f"{f:8s} {label:34s} {100 * equal:8.3f}% {max(eq):8.3f} / {statistics.mean(eq):.3f}  "
                f"{max(eh):8.3f} / {statistics.mean(eh):.3f}"
            )
        print("\ncost per call [ns]        C portable   C libm   Python port   Python math")
        rng = random.Random(args.seed)
        for f, lo, hi in (
            ("sin", -0.78, 0.78),
            ("sin", 0.0, 80.0),
            ("cos", 0.0, 80.0),
            ("exp", -1.0, 0.0),
            ("pow", -100.0, 100.0),
        ):
            xs = np.ascontiguousarray(g.uniform(lo, hi, args.n))
            ys = np.full(args.n, 2.0)
            out = np.empty_like(xs)
            pxs = [rng.uniform(lo, hi) for _ in range(20000)]
            pys = [2.0] * len(pxs)
            cq, ch = c_ns(getattr(so, "q_" + f), xs, ys, out), c_ns(getattr(so, "h_" + f), xs, ys, out)
            pq, ph = py_ns(f, pxs, pys, True), py_ns(f, pxs, pys, False)
            print(f"{f + f' [{lo:g}, {hi:g}]':24s} {cq:11.1f} {ch:8.1f} {pq:13.0f} {ph:13.0f}")


if __name__ == "__main__":
    main()
