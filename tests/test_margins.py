"""The frequency-domain margins (quadcosim/benchmark/margins.py, cosim/spectra.py): the spectra are the DFT at the
multisine's lines, the 3 x 3 loop is recovered from three excited runs, the disk margins are python-control's, the
measurement is linear in the excitation's amplitude, `quadcosim margins --json` gives the documented shape for a
built-in and a user's FMU, and the integer and continuous delay margins agree to one sample for every built-in
controller (the paper's method's disagreement being its initial transient, docs/margins.md)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from fmu_src.control.controllers import CONTROLLERS, PAPER_METHOD
from quadcosim.benchmark import margins as MG
from quadcosim.benchmark import robustness as R
from quadcosim.cosim import spectra as SP
from quadcosim.sweeps.batch import Batches

ROOT = Path(__file__).resolve().parent.parent
KIND = "native-fmi2"
EXAMPLE = ROOT / "examples" / "my_controller" / "MyController.py"


@pytest.fixture(autouse=True)
def _session_fmus(session_build: Path) -> Path:
    """The session's FMUs as build/ of the working folder, for every test here (a checkout in CI has no build/: a test
    that loads a built-in controller without it fails there and only there)."""
    return session_build


def test_the_full_batterys_multisine_has_a_line_every_half_hertz_up_to_11_hz_and_the_quick_ones_from_4_hz():
    """On the full battery's loop the excitation's period is 2 s, so its lines lie every 0.5 Hz up to 11 Hz (a lightly
    damped crossover between two lines 1 Hz apart was misread: INDI at the second inertia, docs/margins.md), its top
    line at the Nyquist frequency; the quick battery's 1 s window keeps its 0.25 s period (lines from 4 Hz)."""
    from plant_models.actuator import excitation_lines

    full = MG.excitation(R.Config(), "x")
    hz = [m / (full["excite_period"] * R.Config().step) for m in excitation_lines(full["excite_lines"], full["excite_top"])]
    low = [f for f in hz if f <= 11.0]
    assert low == [0.5 * i for i in range(1, 23)] and hz[-1] == 500.0
    quick = MG.excitation(R.QUICK, "y")
    assert quick["excite_period"] == 250 and quick["excite_y"] == MG.AMPLITUDE


def test_spectra_are_the_tapered_dft_at_the_lines_and_reject_what_lies_between():
    """A cosine on line m = 3 of a 25-sample period, over 32 periods, gives n/4 (the Hann window's gain) at that line
    and nothing at the others; a sinusoid of amplitude 1 at 0.37 bins (as the disturbance lies below the first line)
    leaks less than 1e-4 of that into every line."""
    h, n = 1e-3, 800
    acc = SP.SpectrumAccumulator(25, [1, 3, 12], [0, 1, 2], [3, 4, 5], h, 0.0, {"0-2": (0.0, 2.0), "2-3": (2.0, 2.8)})
    t = np.arange(2000 + n) * h
    k = np.arange(len(t)) - 2000
    data = np.zeros((len(t), 6))
    data[:, 0] = np.cos(2 * np.pi * 3 * k / 25 + 0.4)
    data[:, 3] = np.cos(2 * np.pi * 0.37 * k / n)
    for a in range(0, len(t), 700):
        acc.update(t[a : a + 700], data[a : a + 700])
    w = acc.result()["windows"]["2-3"]
    assert list(acc.result()["windows"]) == ["2-3"] and w["periods"] == 32 and w["taper"] == "hann"
    u = [complex(*z) for z in w["u"]["x"]]
    assert u[1] == pytest.approx(n / 4 * np.exp(0.4j), rel=1e-9) and abs(u[0]) < 1e-6 * n and abs(u[2]) < 1e-6 * n
    assert max(abs(complex(*z)) for z in w["v"]["x"]) < 1e-4 * n / 4


def test_the_three_excited_runs_give_the_multi_loop_and_the_loop_at_a_time_loops():
    """Spectra made from a known 3 x 3 loop (U = -L V) give back L, and L_i = -U_ii / V_ii of the run exciting i."""
    rng = np.random.default_rng(7)
    L = rng.normal(size=(4, 3, 3)) + 1j * rng.normal(size=(4, 3, 3))
    D = np.eye(3)[None] * (1.0 + 0.5j)
    V = np.linalg.solve(np.eye(3)[None] + L, D)  # v = d - L v
    U = -np.einsum("lij,ljk->lik", L, V)
    siso, mimo = MG.loops({"U": U, "V": V})
    assert np.allclose(mimo, L)
    assert all(np.allclose(siso[i], -U[:, i, i] / V[:, i, i]) for i in range(3))


def test_disk_margins_of_the_measured_points_are_python_controls_of_the_transfer_function():
    """For L(s) = 20 / (s (s + 4)) at 200 frequencies, the smallest disk margin over the interpolants equals
    control.disk_margins of the transfer function itself on the same frequencies (SISO and a 2 x 2 diagonal loop), and
    the tuning's one-pass screening gives the same margin, gain and phase margins and frequency."""
    import control

    w = np.logspace(-1, 2, 200)
    tf = control.tf([20.0], [1.0, 4.0, 0.0])
    resp = tf(1j * w)
    dm, dgm, dpm = control.disk_margins(tf, w)
    got = MG.disk(resp[:, None, None], w)
    assert (got["disk_margin"], got["disk_gain_margin_db"], got["disk_phase_margin_deg"]) == pytest.approx((dm, dgm, dpm))
    two = np.zeros((200, 2, 2), dtype=complex)
    two[:, 0, 0], two[:, 1, 1] = resp, 2.0 * resp
    dm2, _, _ = control.disk_margins(control.append(tf, 2.0 * tf), w)
    assert MG.disk(two, w)["disk_margin"] == pytest.approx(dm2, rel=1e-6)
    screen = MG.disk_screen(resp, w)
    assert screen == pytest.approx(got, rel=1e-9)


@pytest.mark.integration
def test_doubling_the_excitation_moves_the_measured_loop_by_less_than_one_percent_near_crossover(_session_fmus):
    """The ESO's loop-at-a-time roll loop at the lines within a factor 2 of its crossover: the same within 1 % with the
    multisine's amplitude doubled (the measurement is of the linearised loop)."""
    sub = R.builtin("ESOController", KIND)
    with Batches(workers=0) as b:
        once = MG.responses(b.run(MG.excited_runs(sub, R.QUICK)))["J0"]
        twice = MG.responses(b.run(MG.excited_runs(sub, R.QUICK, amplitude=2 * MG.AMPLITUDE)))["J0"]
    l1, l2 = MG.loops(once)[0][0], MG.loops(twice)[0][0]
    wc = MG.siso_margins(l1, once["omega"])["crossover_rad_s"]
    near = (once["omega"] > wc / 2) & (once["omega"] < 2 * wc)
    assert near.sum() >= 3
    assert np.max(np.abs(l2[near] / l1[near] - 1.0)) < 0.01


def test_the_classical_margins_between_the_lines_follow_the_loop_not_a_spline_of_its_real_and_imaginary_parts():
    """L(s) = k (s + 8)^2 / (s^3 (s/80 + 1)^2) with its crossover at 12 rad/s (|L| in the hundreds at the first lines,
    the phase rising through -180 deg just before crossover, as INDI's at the second inertia) sampled at the full
    battery's lines: the phase margin and crossover from `siso_margins` are python-control's of the transfer function
    itself within 0.1 deg and 0.5 %; python-control's spline through the same lines reads the phase margin 1.8 deg low."""
    import warnings

    import control

    from plant_models.actuator import excitation_lines

    ex = MG.excitation(R.Config(), "x")
    hz = np.array(excitation_lines(ex["excite_lines"], ex["excite_top"])) / (ex["excite_period"] * R.Config().step)
    w = 2 * np.pi * hz
    base = control.tf(np.polymul([1, 8.0], [1, 8.0]), np.polymul([1, 0, 0, 0], np.polymul([1 / 80, 1], [1 / 80, 1])))
    tf = base / abs(base(12j))
    _, pm, _, _, wc, _ = control.stability_margins(tf)
    got = MG.siso_margins(tf(1j * w), w)
    assert got["phase_margin_deg"] == pytest.approx(pm, abs=0.1) and got["crossover_rad_s"] == pytest.approx(wc, rel=0.005)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        _, spline, _, _, _, _ = control.stability_margins(control.frd(tf(1j * w), w, smooth=True))
    assert pm - spline > 1.5


def test_the_reference_run_has_the_excited_runs_lines_and_no_excitation(_session_fmus):
    """The unexcited reference of a measurement asks its actuator for the multisine's period and lines with no
    amplitude, and gets spectra at the same lines as the excited runs; an actuator given neither gets none."""
    sub = R.builtin("USDEController", KIND)
    ref, *excited = MG.excited_runs(sub, R.Config())
    act = ref.role("actuator").parameters
    assert not any(k in act for k in ("excite_x", "excite_y", "excite_z")) and act["excite_period"] == 2000
    assert SP.excitation_of(ref) == SP.excitation_of(excited[0]) and SP.excitation_of(ref) is not None
    plain = R.loop(sub, R.Config(), actuator={"delay": 1})
    assert SP.excitation_of(plain) is None


@pytest.mark.integration
def test_a_disturbance_beside_the_first_line_does_not_move_the_measured_loop(_session_fmus):
    """Draw 0 of the battery puts the yaw disturbance's 1.5 w component (2.84 rad/s) within two bins of the first line
    (0.5 Hz = 3.14 rad/s) at 42 times the excitation's amplitude: with the reference run subtracted, USDE only's margins
    there equal those of the same plant with the disturbance at 1 rad/s to 1 % (without it the yaw disk margin read
    0.69 against 1.44, and the phase margin -1.3 deg)."""
    sub = R.builtin("USDEController", KIND)
    draw = R.mc_plant(sub, 0)
    assert 1.5 * draw["dist_freq"] > 2.8
    with Batches(workers=0) as b:
        near, far = (R.drive(MG.measure(sub, R.Config(), p), b) for p in (draw, draw | {"dist_freq": 1.0}))
    for a, c in zip(near["inertias"], far["inertias"], strict=True):
        for axis in R.AXES:
            for f in ("disk_margin", "phase_margin_deg", "delay_margin_ms"):
                assert a["axes"][axis][f] == pytest.approx(c["axes"][axis][f], rel=0.01), (a["inertia"], axis, f)
        assert a["multiloop"]["disk_margin"] == pytest.approx(c["multiloop"]["disk_margin"], rel=0.01)
    assert near["inertias"][0]["axes"]["yaw"]["disk_margin"] > 1.3


@pytest.mark.integration
def test_margins_json_has_the_documented_shape_for_a_builtin_and_a_users_fmu(_session_fmus, tmp_path, capsys):
    """`quadcosim margins X.fmu --json --quick`: a list of one object per inertia measured ({axes: roll, pitch, yaw with
    the seven margins, multiloop, inertia}), finite, for the native ESO and for the example controller (a Python FMU)."""
    from quadcosim.cli import main
    from tests.test_compare import pythonfmu_build

    mine = pythonfmu_build(EXAMPLE, tmp_path)
    for fmu in (_session_fmus / "fmus-native" / "fmi2" / "ESOController.fmu", mine):
        capsys.readouterr()
        assert main(["margins", str(fmu), "--json", "--quick"]) == 0
        got = json.loads(capsys.readouterr().out)
        assert [g["inertia"] for g in got] == ["J0"]
        assert set(got[0]) == {"axes", "multiloop", "inertia"} and list(got[0]["axes"]) == list(R.AXES)
        for axis in got[0]["axes"].values():
            assert list(axis) == list(MG.FIELDS)
            assert axis["delay_margin_ms"] > 0 and 0 < axis["disk_margin"] < 2 and axis["crossover_rad_s"] > 0
        assert 0 < got[0]["multiloop"]["disk_margin"] < 2


@pytest.mark.integration
@pytest.mark.slow
def test_integer_and_continuous_delay_margins_agree_to_one_sample_for_every_builtin(_session_fmus):
    """On the full battery's loop, the time-domain delay margin (whole samples, actuator side) and the continuous one
    (phase margin over crossover, the smallest over axes and both inertias) differ by at most one sample for every
    built-in controller but the paper's method; its delayed loop fails in the initial transient (before the 2 s the
    frequency response is measured from) and, started at rest on the reference, tracks at that delay."""
    config = R.Config()
    subs = {m: R.builtin(m, KIND) for m in CONTROLLERS}
    with Batches(workers=0) as b:
        got = R.drive(R.lockstep({m: MG.crosscheck(s, config) for m, s in subs.items()}), b)
        for m, c in got.items():
            if "error" in c:  # PX4's cascade at its scaled defaults does not fly this vehicle (docs/flying.md)
                assert m == "CascadePIDController", (m, c["error"])
                continue
            a = c["agreement"]
            assert a["continuous_samples"] is not None and a["continuous_samples"] > 0, m
            if m != PAPER_METHOD.model_name:
                assert a["agree"], (m, a)
                continue
            td = c["time_domain"]["actuator"]
            assert not a["agree"] and td["first_failing_time_s"] is not None and td["first_failing_time_s"] < 2.0
            at_rest = {"roll0": 0.0, "pitch0": 0.0, "yaw0": 0.0}
            (res,) = b.run([R.loop(subs[m], config, plant=at_rest, actuator={"delay": int(td["first_failing"])})])
            (ref,) = b.run([R.loop(subs[m], config, plant=at_rest)])
            assert R.tracks(res, R.steady_rmse(ref)), R.outcome(res)
            assert math.ceil(a["continuous_samples"]) >= td["first_failing"]
