"""The paper scenario closed loop through real FMUs and the FMPy master (integration tier)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from quadcosim.cosim import metrics as M
from quadcosim.cosim import scenario as S
from quadcosim.cosim.runner import run, signal_map

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def paper_run(fmu_dir):
    """The paper scenario (80 s, 1 ms, Gauss-Seidel, defaults) with the adaptive-USDE controller."""
    sc = S.load(ROOT / "scenarios" / "paper.toml", fmu_dir)
    return run(sc, None, plots=False, progress=False)


def test_paper_loop_stays_finite(paper_run):
    """The loop runs all 80 000 steps with every recorded signal finite."""
    assert paper_run.result.error is None
    assert paper_run.result.rows == 80000
    assert np.all(np.isfinite(paper_run.result.data))


@pytest.mark.parametrize("window", ["2-40", "42-80"])
def test_paper_loop_tracks_within_0_01_deg(paper_run, window):
    """Tracking RMSE per axis stays below 0.01 deg in both steady windows."""
    tr = paper_run.metrics["tracking"][window]
    for axis in ("roll", "pitch", "yaw"):
        assert tr[axis]["rmse_deg"] < 0.01, (window, axis, tr[axis]["rmse_deg"])


def test_metrics_match_a_direct_computation(paper_run):
    """The streamed metrics equal sigma_e, RMSE and IAE computed directly from the record."""
    r, sc = paper_run.result, paper_run.scenario
    names = [c.name for c in r.columns]
    e = r.data[:, names.index("plant.pitch")] - r.data[:, names.index("reference.pitch_ref")]
    w = (r.time >= 2.0) & (r.time < 40.0)
    got = paper_run.metrics["tracking"]["2-40"]["pitch"]
    assert got["sigma_e_rad"] == pytest.approx(np.std(np.abs(e[w])), rel=1e-9)
    assert got["rmse_rad"] == pytest.approx(np.sqrt(np.mean(e[w] ** 2)), rel=1e-12)
    assert got["iae"] == pytest.approx(np.sum(np.abs(e[w])) * sc.step, rel=1e-12)


def _g2_tilde(data, sm):
    """R diag(theta_true - theta_hat) tau: the part of G2 that theta_hat leaves to the USDE."""
    roll, pitch = data[:, sm.angle[0]], data[:, sm.angle[1]]
    sph, cph, tth, sec = np.sin(roll), np.cos(roll), np.tan(pitch), 1.0 / np.cos(pitch)
    d = (data[:, sm.theta_true] - data[:, sm.theta_hat]) * data[:, sm.tau]
    return np.stack(
        [
            d[:, 0] + sph * tth * d[:, 1] + cph * tth * d[:, 2],
            cph * d[:, 1] - sph * d[:, 2],
            sph * sec * d[:, 1] + cph * sec * d[:, 2],
        ],
        axis=1,
    )


def test_g1_hat_is_the_lag_of_g1_plus_the_parameter_error(paper_run):
    """G1_hat equals G1_true + G2 - G2_hat through the filter 1/(k s + 1), to under 1 % of the signal."""
    r = paper_run.result
    sm = signal_map(paper_run.scenario, r.columns)
    target = M.lumped_truth(r.data, sm, "AdaptiveUSDEController") + _g2_tilde(r.data, sm)
    a = np.exp(-paper_run.scenario.step / 0.01)
    lag, z = np.empty_like(target), np.zeros(3)
    for i in range(len(target)):
        lag[i] = z
        z = a * z + (1 - a) * target[i]
    for lo, hi in ((2.0, 40.0), (42.0, 80.0)):
        w = (r.time >= lo) & (r.time < hi)
        err = np.sqrt(np.mean((r.data[w][:, sm.g1_hat] - lag[w]) ** 2, axis=0))
        assert np.all(err < 0.01 * np.std(target[w], axis=0)), (lo, err)


def test_g1_hat_follows_g1_true(paper_run):
    """G1_hat follows G1_true (correlation above 0.9 in both steady windows); the rest is the parameter error."""
    r = paper_run.result
    sm = signal_map(paper_run.scenario, r.columns)
    truth = M.lumped_truth(r.data, sm, "AdaptiveUSDEController")
    g2t = _g2_tilde(r.data, sm)
    for lo, hi in ((2.0, 40.0), (42.0, 80.0)):
        w = (r.time >= lo) & (r.time < hi)
        for i in range(3):
            est, tru = r.data[w, sm.g1_hat[i]], truth[w, i]
            assert np.corrcoef(est, tru)[0, 1] > 0.9, (lo, i)
            # The deviation from G1_true is the unidentified part of G2 (theta_hat has not converged).
            dev = np.sqrt(np.mean((est - tru) ** 2))
            assert dev == pytest.approx(np.sqrt(np.mean(g2t[w, i] ** 2)), rel=0.1), (lo, i)


def test_theta_hat_stays_within_bounds(paper_run):
    """theta_hat never leaves [theta_min, theta_max] (discrete projection)."""
    r = paper_run.result
    sm = signal_map(paper_run.scenario, r.columns)
    th = r.data[:, sm.theta_hat]
    assert th.min() >= 0.0 and th.max() <= 10.0


def test_run_writes_results_atomically(fmu_dir, tmp_path):
    """`run` with an output folder writes timeseries.csv with units, metrics.json and figures, and no temp file."""
    sc = S.load(ROOT / "scenarios" / "paper.toml", fmu_dir).with_settings(stop=3.0)
    out = tmp_path / "res"
    summary = run(sc, out, plots=True, progress=False, timeseries="csv-exact")
    assert summary.ok
    header = (out / "timeseries.csv").read_text().splitlines()[0]
    assert header.startswith("time [s],") and "plant.roll [rad]" in header and "controller.tau_x [N.m]" in header
    rows = (out / "timeseries.csv").read_text().count("\n") - 1
    assert rows == 3000
    assert (out / "metrics.json").stat().st_size > 0
    for fig in ("tracking.png", "errors.png", "torques.png", "theta_hat.png", "G1_hat.png"):
        assert (out / fig).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


def test_failed_run_keeps_complete_rows_and_reports(fmu_dir, tmp_path, capsys):
    """A run the plant stops (paper-literal theta_min, Gamma = 25) exits 1 and keeps every complete row."""
    import json

    from quadcosim.cli import main

    text = (ROOT / "scenarios" / "paper.toml").read_text().replace("stop = 80.0", "stop = 1.0")
    text += "parameters = { theta_min_x = -5.0, theta_min_y = -5.0, theta_min_z = -5.0 }\n"
    path = tmp_path / "literal.toml"
    path.write_text(text)
    out = tmp_path / "out"
    assert main(["run", str(path), "--fmu-dir", str(fmu_dir), "--out", str(out), "--no-plots", "--format", "csv-exact"]) == 1
    assert "simulation stopped" in capsys.readouterr().err
    mets = json.loads((out / "metrics.json").read_text())
    assert mets["completed"] is False and "pitch" in mets["error"]
    lines = (out / "timeseries.csv").read_text().splitlines()
    assert len(lines) - 1 == mets["rows"] > 100
    assert "nan" not in (out / "timeseries.csv").read_text().lower()


def test_interrupted_run_leaves_no_partial_file(fmu_dir, tmp_path):
    """Ctrl-C during `quadcosim run` exits 130 and leaves neither a temporary nor a half-written file."""
    import signal
    import subprocess
    import sys
    import time

    long = tmp_path / "long.toml"
    long.write_text((ROOT / "scenarios" / "paper.toml").read_text().replace("stop = 80.0", "stop = 2000.0"))
    out = tmp_path / "out"
    # SIGINT back to its default in the child (a test run started in the background has it ignored).
    proc = subprocess.Popen(
        [sys.executable, "-m", "quadcosim.cli", "run", str(long), "--fmu-dir", str(fmu_dir), "--out", str(out)],
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.time() + 60
    while time.time() < deadline and not list(tmp_path.glob("out.tmp-*")):
        time.sleep(0.05)  # wait until the run's temporary folder exists (the folder is replaced as a whole at the end)
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["long.toml"]
