"""Stability margins of a controller FMU, measured on the nonlinear co-simulated loop (docs/margins.md).

The loop is broken at the plant input: the ActuatorModel adds its test multisine d to the commanded torque u of one
axis (plant_models/actuator.py: AMPLITUDE per line, LINES lines from 0.5 to 500 Hz, period PERIOD_S), the plant gets
v = u + d, and the controller's commanded torque and the applied torque are transformed at the lines over the steady
windows (cosim/spectra.py), less those of the same loop unexcited (a reference run: the tracking's, the disturbance's
and the inertia switch's torques are in both, and a disturbance component within a few bins of a line is not rejected
by any window). With u = -L v, one run per excited axis j gives the column j of

    U(jw) = -L(jw) V(jw),   so   L(jw) = -U(jw) V(jw)^-1      (3 x 3, the multi-loop loop at the plant input)

and the loop-at-a-time loop of axis i (broken at i, the other two closed) is L_i = -U_ii / V_ii of the run exciting i.
Each inertia phase of the paper scenario is its own window: J0 the steady window before the inertia switch (2-40 s),
J1 the one after it (42-80 s). The margins are python-control's, not computed here:

- classical gain and phase margins and crossovers: `stability_margins(..., returnall=True)` of `frd` of L_i densified
  between the lines by shape-preserving interpolation of log |L| and phase in log w (`bode_dense`): the gain margin
  is the smallest upward one over the -180 deg phase crossings (dB; None when the phase crosses -180 deg nowhere in
  the band with |L| < 1), `gain_margin_low_db` the largest downward one (a loop whose phase passes -180 deg at low
  frequency, where |L| > 1, is stable only above that gain); the phase margin and crossover are python-control's
  (the crossover with the smallest |PM|);
- continuous delay margin: the smallest, over the gain crossovers w_c, of the phase margin there (taken in [0, 360)
  deg) over w_c, in ms: the added loop delay that first brings the loop to the critical point;
- disk margins (Seiler, Packard and Gahinet, "An introduction to disk margins", IEEE Control Systems Magazine 40(5),
  2020; balanced, skew 0): `disk_margins` at each line, of the real rational system G_w(s) = Re L + Im L (s - w)/(s + w)
  whose response at s = jw is the measured L(jw) (disk_margins takes a state-space system, not frequency data); the
  smallest over the lines, with the disk-based gain (dB) and phase (deg) margins there. Loop-at-a-time on L_i, and
  multi-loop on the 3 x 3 L (simultaneous independent perturbations on the three axes, the mu upper bound of SLICOT
  AB13MD through slycot).

The estimators are fed the commanded torque (the battery's loop; `tau_source` at the controller's default), and the
runs use the controller at the parameters the subject gives.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Generator
from pathlib import Path
from typing import Any

import numpy as np

from ..cosim import spectra as SPECTRA
from ..cosim.scenario import Scenario
from ..sweeps.batch import Call
from . import robustness as R

# The multisine's period (docs/margins.md, "The excitation"): 2 s, so that lines lie every 0.5 Hz up to 6 Hz. With 1 s
# (1 Hz apart) INDI's loop at the second inertia, whose pitch crossover (15.4 rad/s, 2.45 Hz) falls between two lines
# with a 4.7 deg phase margin, read 14.2 deg at 14.9 rad/s from the interpolation between the lines: a continuous delay
# margin of 16.6 ms where the loop has 5.3 (the time domain: it tracks with 5 samples and not with 6).
PERIOD_S = 2.0
LINES = 48  # every harmonic up to 11 Hz (twice the 1 s period's density there), then log-spaced as before
AMPLITUDE = 2e-3  # N.m per line of the multisine (docs/margins.md: doubling it moves L by less than 1 % near crossover)
EXCITED = ("x", "y", "z")
PHASES = (("J0", 2.0, 40.0), ("J1", 42.0, 80.0))  # inertia phase, and the steady window it is measured on
FIELDS = (
    "gain_margin_db",
    "phase_margin_deg",
    "crossover_rad_s",
    "delay_margin_ms",
    "disk_margin",
    "disk_gain_margin_db",
    "disk_phase_margin_deg",
)
MULTILOOP_FIELDS = ("disk_margin", "disk_gain_margin_db", "disk_phase_margin_deg", "disk_frequency_rad_s")
FEED = "commanded"  # the estimators' torque feed in these loops

Probe = Generator[list[Scenario], list[dict[str, Any]], Any]


def excitation(config: R.Config, axis: str | None, amplitude: float = AMPLITUDE) -> dict[str, float]:
    """The ActuatorModel's parameters of the multisine on `axis`: a period of PERIOD_S (2 s: 2000 samples at 1 ms,
    48 lines: every 0.5 Hz up to 11 Hz), halved until the first steady window holds SPECTRA.TAPER_FROM periods (the
    quick battery's 1 s window: 0.25 s, lines from 4 Hz), its top line at the Nyquist frequency. With `axis` None, no
    amplitude: the unexcited reference run, with the spectra at the same lines (cosim/spectra.py)."""
    window = round((min(config.stop, PHASES[0][2]) - PHASES[0][1]) / config.step)
    period = round(PERIOD_S / config.step)
    while period > 8 and window // period < SPECTRA.TAPER_FROM:
        period //= 2
    lines = {"excite_period": period, "excite_lines": LINES, "excite_top": period // 2}
    return lines if axis is None else {f"excite_{axis}": amplitude, **lines}


def excited_loop(
    subject: R.Subject,
    config: R.Config,
    axis: str | None,
    plant: dict[str, float] | None = None,
    amplitude: float = AMPLITUDE,
) -> Scenario:
    """The battery's loop with the multisine on the commanded torque of `axis` (None: the unexcited reference)."""
    act = excitation(config, axis, amplitude)
    return R.loop(subject, config, plant=plant, actuator=act, name=f"excite_{axis or 'none'}")


def excited_runs(
    subject: R.Subject, config: R.Config, plant: dict[str, float] | None = None, amplitude: float = AMPLITUDE
) -> list[Scenario]:
    """The runs of one measurement, in the order `responses` takes them: the unexcited reference, then one per axis."""
    return [excited_loop(subject, config, a, plant, amplitude) for a in (None, *EXCITED)]


def measure(
    subject: R.Subject,
    config: R.Config,
    plant: dict[str, float] | None = None,
    amplitude: float = AMPLITUDE,
    multiloop: bool = True,
) -> Probe:
    """The reference run and the three excited runs of one loop (`excited_runs`), then its margins per inertia phase
    (`margins_of`; without `multiloop`, the screening form of the tuning's search: no multi-loop disk margin, the
    loop-at-a-time one by `disk_screen`), computed by a worker of the cluster (a Call: 0.5 to 2 s of python-control
    each, which the client would otherwise spend alone between two rounds while the workers wait)."""
    results = yield excited_runs(subject, config, plant, amplitude)
    (margins,) = yield [Call(margins_of, (results, multiloop))]
    return margins


def responses(results: list[dict[str, Any]]) -> dict[str, dict[str, Any]] | str:
    """Per inertia phase measured, {omega (rad/s), U, V (lines x 3 x 3: output axis, excited axis)} of the runs of
    `excited_runs`, each excited run's spectra less the reference's: what the excitation alone causes (the reference
    tracking, the disturbance and the inertia switch are in both and cancel, to the loop's departure from linearity);
    or why none."""
    for a, res in zip(("none", *EXCITED), results, strict=True):
        if res.get("status") != "ok":
            return f"the run exciting {a} did not complete ({res.get('error')})"
    spectra = [res["metrics"].get("spectra") for res in results]
    if any(s is None for s in spectra):
        return "a run has no spectra (its actuator has no test multisine)"
    out = {}
    for phase, a, b in PHASES:
        name = _window(spectra[0], a, b)
        if name is None or any(name not in s["windows"] for s in spectra):
            continue
        ref = _coefficients(spectra[0]["windows"][name])
        U = np.empty((len(spectra[0]["lines_hz"]), 3, 3), dtype=complex)
        V = np.empty_like(U)
        for j, s in enumerate(spectra[1:]):
            u, v = _coefficients(s["windows"][name])
            U[:, :, j], V[:, :, j] = u - ref[0], v - ref[1]
        omega = 2.0 * math.pi * np.asarray(spectra[0]["lines_hz"])
        out[phase] = {"omega": omega, "U": U, "V": V, "window": name}
    return out or "the runs reach no steady window of a whole period"


def _coefficients(window: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """The commanded and applied torques' coefficients of one spectra window, each lines x 3 (axes)."""
    return tuple(np.array([[complex(re, im) for re, im in window[key][axis]] for axis in EXCITED]).T for key in ("u", "v"))


def _window(spectra: dict[str, Any], a: float, b: float) -> str | None:
    """The spectra's window inside [a, b] that starts at a (the quick battery's 3 s run has "2-3")."""
    names = [n for n in spectra["windows"] if _span(n)[0] == a and _span(n)[1] <= b]
    return names[0] if names else None


def _span(name: str) -> tuple[float, float]:
    lo, hi = name.split("-")
    return float(lo), float(hi)


def loops(resp: dict[str, Any]) -> tuple[list[np.ndarray], np.ndarray]:
    """The loop-at-a-time loops L_i (lines) and the multi-loop L (lines x 3 x 3) of one phase's response."""
    U, V = resp["U"], resp["V"]
    siso = [-U[:, i, i] / V[:, i, i] for i in range(3)]
    mimo = -np.einsum("lij,ljk->lik", U, np.linalg.inv(V))
    return siso, mimo


def margins_of(results: list[dict[str, Any]], multiloop: bool = True) -> dict[str, Any]:
    """The margins of the runs of `excited_runs`: {"inertias": [{"inertia", "axes", "multiloop", "window"}, ...]}, or
    {"error"} when a run failed; without `multiloop` the multi-loop disk margin is left out (None)."""
    resp = responses(results)
    if isinstance(resp, str):
        return {"error": resp, "inertias": []}
    out = []
    for phase, r in resp.items():
        siso, mimo = loops(r)
        axes = {name: siso_margins(L, r["omega"], screen=not multiloop) for name, L in zip(R.AXES, siso, strict=True)}
        ml = disk(mimo, r["omega"]) if multiloop else dict.fromkeys(MULTILOOP_FIELDS)
        out.append({"inertia": phase, "axes": axes, "multiloop": ml, "window": r["window"]})
    return R.finite({"inertias": out, "feed": FEED})


def siso_margins(L: np.ndarray, omega: np.ndarray, screen: bool = False) -> dict[str, float | None]:
    """The classical, delay and disk margins of one loop-at-a-time loop measured at `omega` (the disk margin by
    `disk_screen` with `screen`)."""
    import control

    sys = control.frd(*bode_dense(L, omega))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # python-control warns of frequencies outside the data at the band's ends
        gms, pms, _, _, wcs, _ = control.stability_margins(sys, returnall=True)
    gms, pms, wcs = np.atleast_1d(gms), np.atleast_1d(pms), np.atleast_1d(wcs)
    up = [20.0 * math.log10(g) for g in gms if math.isfinite(g) and g > 1.0]
    down = [20.0 * math.log10(g) for g in gms if 0.0 < g < 1.0]
    delays = [math.radians(p % 360.0) / w for p, w in zip(pms, wcs, strict=True) if w > 0]
    first = int(np.argmin(np.abs(pms))) if len(pms) else None  # python-control's choice: the smallest |PM|
    d = disk_screen(L, omega) if screen else disk(L[:, None, None], omega)
    return {
        "gain_margin_db": min(up) if up else None,
        "gain_margin_low_db": max(down) if down else None,
        "phase_margin_deg": float(pms[first]) if first is not None else None,
        "crossover_rad_s": float(wcs[first]) if first is not None else None,
        "delay_margin_ms": 1000.0 * min(delays) if delays else None,
        **{k: d[k] for k in ("disk_margin", "disk_gain_margin_db", "disk_phase_margin_deg", "disk_frequency_rad_s")},
    }


DENSE = 4  # points per interval, in the intervals between two lines where the classical margins' crossings lie


def bode_dense(L: np.ndarray, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The measured loop with DENSE log-spaced points in every interval between two (finite) lines where |L| crosses 1
    or the phase crosses -180 deg (mod 360), by shape-preserving cubic interpolation (PCHIP) of log |L| and the
    unwrapped phase in log w: Bode's coordinates, where a loop's response is smooth. python-control's own
    interpolation of frequency data is a spline of Re L and Im L, which span orders of magnitude over the band: a 50 %
    change at the 3 rad/s line, where |L| is 500, moved INDI's pitch phase margin at the second inertia from 4.7 to 5.3
    deg between the lines at 12.6 and 15.7 rad/s (docs/margins.md); on a loop of that shape sampled at the battery's
    lines the spline is off by 1.8 deg and this by less than 0.1 (tests/test_margins.py). Only the intervals that hold
    a crossing: densifying all of them reads INDI's margins within 0.02 deg, at several times python-control's cost
    (every tuning evaluation computes 126 of these)."""
    from scipy.interpolate import PchipInterpolator

    ok = np.isfinite(L) & (L != 0)
    L, omega = L[ok], omega[ok]
    if len(omega) < 2:
        return L, omega
    x, logmag, phase = np.log(omega), np.log(np.abs(L)), np.unwrap(np.angle(L))
    turns = np.floor((phase + math.pi) / (2.0 * math.pi))  # changes where the phase passes -180 deg (mod 360)
    cross = (np.diff(np.sign(logmag)) != 0) | (np.diff(turns) != 0)
    parts = [np.linspace(x[i], x[i + 1], DENSE, endpoint=False) if cross[i] else x[i : i + 1] for i in range(len(x) - 1)]
    dense = np.append(np.concatenate(parts), x[-1])
    mag = PchipInterpolator(x, logmag)(dense)
    ph = PchipInterpolator(x, phase)(dense)
    return np.exp(mag + 1j * ph), np.exp(dense)


def interpolant(L: np.ndarray, w: float) -> Any:
    """A real state-space system G(s) = Re L + Im L (s - w)/(s + w): G(jw) = L (square L)."""
    import control

    n = L.shape[0]
    return control.ss(-w * np.eye(n), np.eye(n), -2.0 * w * L.imag, L.real + L.imag)


def disk(L: np.ndarray, omega: np.ndarray) -> dict[str, float | None]:
    """The balanced disk margin of the loop L (lines x n x n) over the measured lines: python-control's disk_margins at
    each line of its interpolant, the smallest."""
    import control

    best: tuple[float, float, float, float] | None = None
    for Lw, w in zip(L, omega, strict=True):
        if not np.all(np.isfinite(Lw)):
            continue
        dm, dgm, dpm = control.disk_margins(interpolant(Lw, float(w)), np.array([w]), returnall=True)
        if best is None or dm[0] < best[0]:
            best = (float(dm[0]), float(dgm[0]), float(dpm[0]), float(w))
    if best is None:
        return dict.fromkeys(MULTILOOP_FIELDS)
    return dict(zip(MULTILOOP_FIELDS, best, strict=True))


def disk_screen(L: np.ndarray, omega: np.ndarray) -> dict[str, float | None]:
    """The loop-at-a-time disk margin as `disk` gives it (tests/test_margins.py), in one pass over the lines: the
    balanced sensitivity S - 1/2 of python-control's frd(L) fed back, alpha = 1 / max |S - 1/2|, and the disk's real-axis
    intercepts gamma = (1 -+ alpha/2) / (1 +- alpha/2) as disk_margins has them (skew 0)."""
    import control

    ok = np.isfinite(L)
    if not ok.any():
        return dict.fromkeys(MULTILOOP_FIELDS)
    one = control.frd(np.ones(int(ok.sum())), omega[ok])
    S = control.feedback(one, control.frd(L[ok], omega[ok]))
    mag = np.abs(S.frdata[0, 0] - 0.5)  # sigma = 0: the balanced S + (sigma - 1)/2
    i = int(np.argmax(mag))
    alpha = 1.0 / mag[i]
    lo, hi = (1.0 - alpha / 2.0) / (1.0 + alpha / 2.0), (1.0 + alpha / 2.0) / (1.0 - alpha / 2.0) if alpha < 2.0 else math.inf
    gm = 20.0 * math.log10(min(1.0 / lo, hi)) if lo > 0 else math.inf
    c = (1.0 + lo * hi) / (lo + hi) if math.isfinite(hi) else None
    pm = 90.0 if c is None else (math.degrees(math.acos(c)) if abs(c) < 1.0 else math.inf)
    return dict(zip(MULTILOOP_FIELDS, (float(alpha), gm, pm, float(omega[ok][i])), strict=True))


def worst(m: dict[str, Any], field: str) -> float | None:
    """The smallest of one margin over the axes and the inertia phases of a measurement (None when none has it)."""
    values = [ax.get(field) for inertia in m.get("inertias", []) for ax in inertia["axes"].values()]
    values = [v for v in values if v is not None]
    return min(values) if values else None


def worst_multiloop(m: dict[str, Any]) -> float | None:
    """The smallest multi-loop disk margin over the inertia phases."""
    values = [i["multiloop"].get("disk_margin") for i in m.get("inertias", [])]
    values = [v for v in values if v is not None]
    return min(values) if values else None


# ------------------------------------------------------------------------------------- one FMU, and the cross-check


def subject_of(fmu: Path, kind: str, parameters: dict[str, float] | None = None) -> R.Subject:
    """A controller FMU with the controllers' interface (checked first: InterfaceError) in the battery's loop of the
    FMUs of `kind`."""
    from .interface import check_interface

    iface = check_interface(Path(fmu))
    return R.Subject(iface.model, Path(fmu), **R.loop_fmus(kind), parameters=dict(parameters or {}))


def crosscheck(subject: R.Subject, config: R.Config) -> Probe:
    """The frequency-domain margins beside the time-domain delay margins (actuator side, the bisection of the battery,
    and sensor side), and whether the integer and continuous delay margins agree to one sample."""
    (res,) = yield [R.loop(subject, config, name="nominal")]
    nominal = R.steady_rmse(res)
    if nominal is None or R.diverged(res):
        return {"error": "the nominal run does not complete or diverges", "inertias": []}
    got = yield from R.lockstep(
        {
            "margins": measure(subject, config),
            "actuator": R.delay_margin(subject, config, nominal),
            "sensor": R.delay_margin(subject, config, nominal, side="sensor"),
        }
    )
    out = dict(got["margins"])
    out["time_domain"] = {"actuator": _brief(got["actuator"]), "sensor": _brief(got["sensor"])}
    out["agreement"] = agreement(out, got["actuator"]["samples"], config.step)
    return out


def _brief(margin: dict[str, Any]) -> dict[str, Any]:
    first = next((p for p in margin["probes"] if p["value"] == margin["first_failing"]), None)
    return {
        "samples": margin["samples"],
        "ms": margin["ms"],
        "first_failing": margin["first_failing"],
        "first_failing_time_s": first.get("fail_time_s") if first else None,
        "feed": FEED,
    }


def agreement(m: dict[str, Any], samples: int, step: float) -> dict[str, Any]:
    """The integer delay margin (samples) against the continuous one (the smallest over axes and inertias, in samples):
    they agree when they differ by at most one sample."""
    cont = worst(m, "delay_margin_ms")
    if cont is None:
        return {"integer_samples": samples, "continuous_samples": None, "agree": False}
    c = cont / (1000.0 * step)
    return {"integer_samples": samples, "continuous_samples": c, "agree": abs(samples - c) <= 1.0}


def run_margins(
    fmu: Path,
    *,
    kind: str = "native-fmi2",
    quick: bool = False,
    parameters: dict[str, float] | None = None,
    check: bool = False,
    workers: int | None = 0,
    scheduler: str | None = None,
) -> dict[str, Any]:
    """The margins of one controller FMU (`measure`), with the time-domain cross-check when `check`."""
    from ..sweeps.batch import Batches

    config = R.QUICK if quick else R.Config()
    sub = subject_of(fmu, kind, parameters)
    with Batches(workers=workers, scheduler=scheduler, timeout=config.timeout) as batches:
        return R.drive(crosscheck(sub, config) if check else measure(sub, config), batches)


def as_json(m: dict[str, Any]) -> list[dict[str, Any]]:
    """The margins in the documented shape: one object per inertia phase, {"axes": {axis: the seven FIELDS},
    "multiloop": {disk margin, its gain and phase margins, its frequency}, "inertia": "J0" | "J1"}."""
    return [
        {
            "axes": {a: {f: v.get(f) for f in FIELDS} for a, v in i["axes"].items()},
            "multiloop": {f: i["multiloop"].get(f) for f in MULTILOOP_FIELDS},
            "inertia": i["inertia"],
        }
        for i in m.get("inertias", [])
    ]
