"""Spectra of a run with a test excitation: the commanded and the applied torque at the excitation's lines, per window.

When the scenario's ActuatorModel adds its test multisine (any `excite_x/y/z` > 0; plant_models/actuator.py), or is
given its `excite_period` with every amplitude 0 (the unexcited reference run), the runner also gives, for every window
of the metrics that starts at 2 s or later (the steady windows, and the one the inertia switch opens), the discrete
Fourier coefficients

    U_l = sum_k u_k exp(-2 pi i m_l k / P),   V_l = sum_k v_k exp(-2 pi i m_l k / P)

of the controller's commanded torque u and the actuator's applied torque v on each axis, at the multisine's harmonics
m_l of its period P (samples), k counted from the window's first sample, over the whole periods the window holds (the
rest of it left out, so that every line is exactly on a DFT bin; a line at the Nyquist frequency, P/2, has the real
coefficients (-1)^k, as a sampled loop's response there is real). With TAPER_FROM periods or more the samples are
weighted by a Hann window w_k = (1 - cos(2 pi k / n)) / 2 over the window's n samples, so that a sinusoid many bins
from every line leaks into them by little (less than 1e-4 of its amplitude from 32 bins away, tests/test_margins.py,
against about 1 % untapered); the lines, TAPER_FROM bins apart at least, do not mix. A sinusoid near a line is not
rejected by any window: the disturbance's 1.5 w yaw component lies within two bins of the full battery's first line
(0.5 Hz) on draws with w near 2 rad/s, at up to 100 times the excitation's amplitude. The margins therefore take the
loop's response from the difference between an excited run and the same loop unexcited (benchmark/margins.py).
metrics["spectra"] = {"lines_hz", "period",
"windows": {name: {"periods", "u": {x: [[re, im], ...]}, "v": {...}}}}.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import fields
from typing import Any

import numpy as np

from plant_models.actuator import AXES, ActuatorParams, excitation_lines

from .scenario import Scenario

STEADY_FROM = 2.0  # s: windows that start here or later get spectra
TAPER_FROM = 4  # periods: a window of fewer is not tapered (its lines would be fewer than 3 bins apart)
BASIS_CACHE_BYTES = 192 * 2**20  # the memoised bases of one process: an 80 s run's windows and chunks need about 60 MB


class BasisCache:
    """The tapered bases of the chunks a run's windows see, kept for the next run: every run of a battery has the same
    period, lines, windows and chunk boundaries, so that all but the first of a process's runs index a stored basis
    instead of building it (half the spectra's time). Keyed by everything the basis is a function of (period, lines,
    the window's length n and the chunk's first offset and length); least recently used out first beyond `limit` bytes.
    The stored arrays are read-only: the same values go into the same matrix product, bit for bit."""

    def __init__(self, limit: int = BASIS_CACHE_BYTES) -> None:
        self.limit = limit
        self.bytes = 0
        self.hits = self.misses = 0
        self._store: OrderedDict[tuple, np.ndarray] = OrderedDict()

    def get(self, key: tuple, build) -> np.ndarray:
        """The basis of `key`, from the store or `build()` (stored when it fits the limit)."""
        got = self._store.get(key)
        if got is not None:
            self._store.move_to_end(key)
            self.hits += 1
            return got
        self.misses += 1
        basis = build()
        if basis.nbytes <= self.limit:
            basis.setflags(write=False)
            self._store[key] = basis
            self.bytes += basis.nbytes
            while self.bytes > self.limit:
                self.bytes -= self._store.popitem(last=False)[1].nbytes
        return basis

    def clear(self) -> None:
        """Forget every stored basis."""
        self._store.clear()
        self.bytes = 0


BASES = BasisCache()  # this process's (a worker's long-lived run process serves every run of its battery)


def _actuator_value(params: dict[str, Any], name: str) -> float:
    if name in params:
        return float(params[name])
    return float(next(f.default for f in fields(ActuatorParams) if f.name == name))


def excitation_of(sc: Scenario) -> tuple[int, list[int]] | None:
    """(period in samples, harmonics) of the scenario's test excitation; None when it has none. A scenario whose
    actuator is given `excite_period` with every amplitude 0 has one that adds nothing: the spectra at its lines of the
    unexcited loop, the reference the margins subtract (benchmark/margins.py)."""
    act = sc.role("actuator")
    if act is None:
        return None
    p = act.parameters
    if "excite_period" not in p and not any(_actuator_value(p, f"excite_{a}") != 0.0 for a in AXES):
        return None
    period = int(_actuator_value(p, "excite_period"))
    lines = excitation_lines(int(_actuator_value(p, "excite_lines")), int(_actuator_value(p, "excite_top")))
    return period, lines


class SpectrumAccumulator:
    """Feed the record's chunks in order; `result()` gives metrics["spectra"]."""

    def __init__(
        self, period: int, lines: list[int], u: list[int], v: list[int], step: float, start: float, windows: dict
    ) -> None:
        self.period = period
        self.m = np.asarray(lines, dtype=np.int64)
        self.cols = list(u) + list(v)
        self.step = step
        self.start = start
        self.windows: dict[str, tuple[int, int]] = {}
        for name, (a, b) in windows.items():
            if name == "all" or a < STEADY_FROM:
                continue
            k0 = round((a - start) / step)
            n = (round((b - start) / step) - k0) // period * period
            if n > 0:
                self.windows[name] = (k0, n)
        self.sums = {name: np.zeros((len(lines), 6), dtype=complex) for name in self.windows}
        self.counts = dict.fromkeys(self.windows, 0)
        # exp(-2 pi i r / P) for every residue r = m k mod P, by the expression the basis had element by element (the
        # same bits, tests/test_battery_rate.py), once: a run's chunks then index it instead of taking 10^5 complex
        # exponentials each.
        self.phases = np.exp(-2j * math.pi * np.arange(period, dtype=np.int64) / period)

    def update(self, t: np.ndarray, data: np.ndarray) -> None:
        """Add a chunk of rows (times t, the record's columns)."""
        k = np.rint((t - self.start) / self.step).astype(np.int64)
        for name, (k0, n) in self.windows.items():
            sel = (k >= k0) & (k < k0 + n)
            if not sel.any():
                continue
            j = k[sel] - k0
            self.sums[name] += self._basis(j, n) @ data[np.ix_(sel, self.cols)]
            self.counts[name] += int(sel.sum())

    def basis(self, j: np.ndarray, n: int) -> np.ndarray:
        """The basis of the samples j (offsets in a window of n samples): exp(-2 pi i m_l j / P) per line, the Nyquist
        line's real part only, Hann-tapered over the n samples when the window holds TAPER_FROM periods or more."""
        basis = self.phases[np.outer(self.m, j) % self.period]
        basis[2 * self.m == self.period] = basis[2 * self.m == self.period].real  # the Nyquist line: exactly real
        if n // self.period >= TAPER_FROM:
            basis *= 0.5 - 0.5 * np.cos(2.0 * math.pi * j / n)
        return basis

    def _basis(self, j: np.ndarray, n: int) -> np.ndarray:
        """basis(j, n), from this process's BASES when j is a run of consecutive offsets (a chunk of a run that goes on:
        a function of its first offset and length alone); built here otherwise."""
        if len(j) > 1 and not bool((np.diff(j) == 1).all()):
            return self.basis(j, n)
        key = (self.period, self.m.tobytes(), n, int(j[0]), len(j))
        return BASES.get(key, lambda: self.basis(j, n))

    def result(self) -> dict[str, Any]:
        """metrics["spectra"] (module docstring)."""
        h = self.step * self.period
        out: dict[str, Any] = {"lines_hz": [float(m / h) for m in self.m], "period": self.period, "windows": {}}
        for name, (_, n) in self.windows.items():
            if self.counts[name] != n:  # a run that ended inside the window: no spectrum of it
                continue
            s = self.sums[name]
            out["windows"][name] = {
                "periods": n // self.period,
                "taper": "hann" if n // self.period >= TAPER_FROM else "none",
                "u": {a: [[float(z.real), float(z.imag)] for z in s[:, i]] for i, a in enumerate(AXES)},
                "v": {a: [[float(z.real), float(z.imag)] for z in s[:, 3 + i]] for i, a in enumerate(AXES)},
            }
        return out
