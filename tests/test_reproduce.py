"""`quadcosim reproduce`, run once for the session: the files it promises, the behaviour the study must show,
and every number of tables.json recomputed from the time series with a plain numpy implementation."""

from __future__ import annotations

import contextlib
import io
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from fmu_src.control.controllers import CONTROLLERS, DW, G1
from quadcosim.benchmark import compare_report
from quadcosim.cli import main
from quadcosim.cosim.plots import legends_outside
from quadcosim.cosim.sink import read_timeseries
from quadcosim.report import figures as report_figures
from quadcosim.report import format as report_format
from quadcosim.report import html as report_html
from quadcosim.study import figures as study_figures
from quadcosim.study import render
from quadcosim.study.findings import summary_ranking
from quadcosim.study.reproduce import scenario_dir_default
from quadcosim.study.runs import STUDY
from tests.figure_checks import figure_problems

ROOT = Path(__file__).resolve().parent.parent

pytestmark = [pytest.mark.integration, pytest.mark.slow]

AXES = ("roll", "pitch", "yaw")
VEC = ("x", "y", "z")
WINDOWS = {"0-2": (0.0, 2.0), "2-40": (2.0, 40.0), "40-42": (40.0, 42.0), "42-80": (42.0, 80.0), "all": (0.0, 80.0)}
H = 0.001
FIGURES = [
    "fig_headline",
    "fig03_tracking",
    "fig04_errors",
    "fig05_07_theta_hat",
    "fig08_10_G1_hat",
    "fig11_gamma",
    "fig11_gamma_torques",
    "fig12_13_adaptive",
    "fig14_15_usde",
    "fig_eso",
    "fig_rbfnn",
    "fig_comparison_errors",
    "fig_literal",
    "fig_delay",
    "fig_jacobi_errors",
    *[f"torques_{e.scenario}" for e in STUDY if e.group == "comparison"],
]


@pytest.fixture(scope="session")
def study(native_dir, tmp_path_factory):
    """The whole study, run once through the command line into a temporary folder, with one sweep folder to include,
    on the session's native FMI 2 FMUs (the default FMUs of every command; the Python ones give the same bits, and the
    robustness section's quick battery takes minutes on them, seconds on these)."""
    fmu_dir = native_dir / "fmi2"
    tmp = tmp_path_factory.mktemp("reproduce")
    sweep = tmp / "sweeps" / "demo"
    sweep.mkdir(parents=True)
    (sweep / "summary.md").write_text("# Demo sweep\n\n| k | worst RMSE [deg] |\n|---|---|\n| 0.01 | 0.0042 |\n")
    out = tmp / "out"
    stdout, stderr = io.StringIO(), io.StringIO()
    problems: dict[str, list[str]] = {}
    real_save = report_figures.save

    def checked_save(fig, path):  # each study figure checked as saved: legends and labels (tests/figure_checks.py)
        legends_outside(fig)
        problems[path.stem] = figure_problems(fig)
        return real_save(fig, path)

    with pytest.MonkeyPatch.context() as mp, contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        mp.setattr(study_figures, "save", checked_save)  # the study's figures
        mp.setattr(report_figures, "save", checked_save)  # the robustness section's
        # the figures drawn in this process, where save is patched (the study draws them in worker processes)
        mp.setattr(study_figures, "_in_workers", lambda d, families, jobs: [study_figures._draw(d, n, a) for n, a in families])
        # npz-exact: every bit of every run, so that the report's numbers can be recomputed exactly
        # the robustness section's quick battery, its batteries cached in the session's folder
        args = ["--out", str(out), "--fmu-dir", str(fmu_dir), "--sweeps", str(sweep), "--format", "npz-exact"]
        # the vector formats on request (the default is PNG alone); the setting is undone with the patches
        mp.setenv(report_figures.ENV, "png")
        args += ["--figure-formats", "png,svg,pdf"]
        code = main(["reproduce", *args, "--robustness", "quick", "--cache", str(tmp / "cache")])
    tables = json.loads((out / "tables.json").read_text())
    return {
        "code": code,
        "out": out,
        "tables": tables,
        "csv": {},
        "stdout": stdout.getvalue(),
        "stderr": stderr.getvalue(),
        "figure_problems": problems,
        "cache": tmp / "cache",
        "fmu_dir": fmu_dir,
    }


def series(study, name: str) -> dict[str, np.ndarray]:
    """The run's time series by column name (read once per session)."""
    if name not in study["csv"]:
        names, _units, data = read_timeseries(study["out"] / "runs" / name / "timeseries.npz")
        study["csv"][name] = {n: data[:, i] for i, n in enumerate(names)}
    return study["csv"][name]


def window(t: np.ndarray, w: str) -> np.ndarray:
    a, b = WINDOWS[w]
    return (t >= a) & ((t <= b) if b >= 80.0 else (t < b))


def errors(s: dict[str, np.ndarray]) -> np.ndarray:
    return np.column_stack([s[f"plant.{a}"] - s[f"reference.{a}_ref"] for a in AXES])


def rmse_deg(study, name: str, w: str) -> np.ndarray:
    s = series(study, name)
    e = errors(s)[window(s["time"], w)]
    return np.degrees(np.sqrt(np.mean(e**2, axis=0)))


def test_reproduce_completes_and_writes_every_promised_file(study):
    """The command exits 0 and writes report.md, report.html (figures inline), tables.json, the study figures (PNG, and
    SVG and PDF as --figure-formats asked) and, per scenario, timeseries.npz and metrics.json, leaving no temporary file
    behind."""
    out = study["out"]
    assert study["code"] == 0
    for f in ("report.md", "report.html", "tables.json"):
        assert (out / f).stat().st_size > 0
    figs = study["tables"]["figures"]
    assert set(FIGURES) <= set(figs)
    for f in figs.values():
        assert (out / f["file"]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert b"<svg" in (out / f["vector"]).read_bytes()[:2000]
        assert (out / f["pdf"]).read_bytes()[:5] == b"%PDF-"
    for e in STUDY:
        assert (out / "runs" / e.scenario / "timeseries.npz").is_file()
        assert (out / "runs" / e.scenario / "metrics.json").is_file()
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") == len(figs) + len(study["tables"]["robustness"]["figures"])
    assert not [p for p in out.rglob("*") if ".tmp" in p.name]


def test_report_states_the_assumptions_after_the_summary_and_before_the_details(study):
    """The summary comes first, then a short Assumptions section (the reference trajectory first, pointing to
    docs/design.md), then the main table and the findings."""
    md = (study["out"] / "report.md").read_text()
    assert md.index("## Summary") < md.index("## Assumptions") < md.index("0.2 sin(0.5 t) rad") < md.index("## Main table")
    assert md.index("## Main table") < md.index("## Findings")
    assert "docs/design.md" in md[md.index("## Assumptions") : md.index("## Main table")]
    for needle in (
        "phi^T e_Omega",
        "(R - I) tau",
        "theta_min",
        "x2_f(0) = x2(0)",
        "x2hat(0) = x2(0)",
        "Gamma_w",
        "sigma_w",
        "Jacobi",
    ):
        assert needle in md[md.index("## Assumptions") : md.index("## Main table")], needle


def test_all_five_controllers_stay_finite_on_the_paper_scenario(study):
    """With every default, each of the five controllers completes the 80 s paper scenario with finite signals only."""
    for row in study["tables"]["comparison"]:
        run = study["tables"]["runs"][row["scenario"]]
        assert run["completed"] and run["rows"] == 80000, row["scenario"]
        s = series(study, row["scenario"])
        assert all(np.isfinite(v).all() for v in s.values()), row["scenario"]


@pytest.mark.parametrize("name", ["paper_usde", "paper_eso"])
@pytest.mark.parametrize("w", ["2-40", "42-80"])
def test_usde_only_and_eso_track_within_a_hundredth_of_a_degree(study, name, w):
    """USDE-only and ESO keep the RMS tracking error below 0.01 deg on every axis in both steady windows."""
    assert (rmse_deg(study, name, w) < 0.01).all()


@pytest.mark.parametrize("w", ["2-40", "42-80"])
def test_adaptive_only_is_at_least_ten_times_worse_than_adaptive_usde(study, w):
    """Without a disturbance estimate the adaptive-only controller's steady RMSE is at least ten times the adaptive-USDE
    controller's on every axis."""
    assert (rmse_deg(study, "paper_adaptive", w) >= 10.0 * rmse_deg(study, "paper", w)).all()


def test_paper_literal_gamma_25_stops_with_its_partial_series_and_the_fmu_message(study):
    """The paper-literal run at Gamma = 25 stops early; its time series up to the stop and the FMU's error message are
    kept and reported."""
    run = study["tables"]["runs"]["paper_literal"]
    assert not run["completed"] and 0.0 < run["stop_time_s"] < 80.0
    s = series(study, "paper_literal")
    assert len(s["time"]) == run["rows"] > 0
    assert run["fmu_log_errors"] and "t = " in run["fmu_log_errors"][0]
    md = (study["out"] / "report.md").read_text()
    assert run["fmu_log_errors"][0] in md


def test_theta_min_minus_half_diverges_only_with_loop_delay(study):
    """theta_min = -0.5 completes under Gauss-Seidel and stops under Jacobi, while the default completes under Jacobi."""
    runs = study["tables"]["runs"]
    assert runs["theta_min_m05"]["completed"]
    assert not runs["jacobi_theta_min_m05"]["completed"]
    assert runs["jacobi_adaptive_usde"]["completed"]


def test_tables_json_numbers_are_recomputed_from_the_time_series(study):
    """Every tracking and effort number in tables.json, for every run and window, equals a plain numpy recomputation
    from that run's timeseries.csv (np.std(np.abs(e)), sqrt(mean(e^2)), sums times h, np.diff)."""
    checked = 0
    for name, run in study["tables"]["runs"].items():
        s = series(study, name)
        t, e = s["time"], errors(s)
        tau = np.column_stack([s[f"controller.tau_{v}"] for v in VEC])
        for w, per_axis in run["tracking"].items():
            m = window(t, w)
            assert m.any()
            for i, a in enumerate(AXES):
                ew = e[m, i]
                want = {
                    "sigma_e_rad": np.std(np.abs(ew)),
                    "rmse_rad": np.sqrt(np.mean(ew**2)),
                    "iae": np.sum(np.abs(ew)) * H,
                    "itae": np.sum(t[m] * np.abs(ew)) * H,
                    "max_abs_deg": np.degrees(np.max(np.abs(ew))),
                }
                want["sigma_e_deg"] = np.degrees(want["sigma_e_rad"])
                want["rmse_deg"] = np.degrees(want["rmse_rad"])
                for key, value in want.items():
                    assert per_axis[a][key] == pytest.approx(value, rel=1e-7, abs=1e-14), (name, w, a, key)
                    checked += 1
            for i, v in enumerate(VEC):
                tw = tau[m, i]
                want = {"effort": np.sum(tw**2) * H, "peak": np.max(np.abs(tw)), "tv": np.sum(np.abs(np.diff(tw)))}
                for key, value in want.items():
                    assert run["effort"][w][f"tau_{v}"][key] == pytest.approx(value, rel=1e-7, abs=1e-14), (name, w, v, key)
                    checked += 1
    assert checked > 1000


def _r_diag_tau(s: dict[str, np.ndarray], theta: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """R(Theta) diag(theta) tau per row, R of the paper's eq. (2), written out."""
    ph, th = s["plant.roll"], s["plant.pitch"]
    d = theta * tau
    return np.column_stack(
        [
            d[:, 0] + np.sin(ph) * np.tan(th) * d[:, 1] + np.cos(ph) * np.tan(th) * d[:, 2],
            np.cos(ph) * d[:, 1] - np.sin(ph) * d[:, 2],
            np.sin(ph) / np.cos(th) * d[:, 1] + np.cos(ph) / np.cos(th) * d[:, 2],
        ]
    )


def test_estimation_numbers_are_recomputed_from_the_time_series(study):
    """theta_hat RMSE and end values, and G1_hat RMSE against the truth its registry entry names (G1 for adaptive-USDE,
    G1 + G2 for the lumped estimators, none for adaptive only), equal a numpy recomputation for every run and window."""
    for name, run in study["tables"]["runs"].items():
        s = series(study, name)
        t = s["time"]
        th = np.column_stack([s[f"controller.theta_hat_{v}"] for v in VEC])
        tt = np.column_stack([s[f"plant.theta_true_{v}"] for v in VEC])
        g1h = np.column_stack([s[f"controller.G1_hat_{v}"] for v in VEC])
        g1 = np.column_stack([s[f"plant.G1_true_{v}"] for v in VEC])
        tau = np.column_stack([s[f"controller.tau_{v}"] for v in VEC])
        kind = CONTROLLERS[run["controller"]]
        truth = {G1: g1, DW: g1 + _r_diag_tau(s, tt, tau), None: None}[kind.lumped_truth]
        for w, est in run["estimation"].items():
            m = window(t, w)
            for i, v in enumerate(VEC):
                assert est["theta_rmse"][v] == pytest.approx(np.sqrt(np.mean((th[m, i] - tt[m, i]) ** 2)), rel=1e-7, abs=1e-14)
                assert est["theta_hat_end"][v] == th[m][-1, i]
                assert est["theta_true_end"][v] == tt[m][-1, i]
                if truth is None:
                    assert "G1_rmse" not in est
                else:
                    want = np.sqrt(np.mean((g1h[m, i] - truth[m, i]) ** 2))
                    assert est["G1_rmse"][v] == pytest.approx(want, rel=1e-7, abs=1e-14), (name, w, v)


def test_reported_events_are_recomputed_from_the_time_series(study):
    """The literal run's first time theta_hat reached -1 and the check that G1_hat follows G1 + R diag(theta - theta_hat) tau
    (paper run, 2-40 s) equal a numpy recomputation."""
    runs = study["tables"]["runs"]
    s = series(study, "paper_literal")
    for v in VEC:
        hit = np.flatnonzero(s[f"controller.theta_hat_{v}"] <= -1.0)
        got = runs["paper_literal"]["events"]["theta_hat_below_minus1"][v]
        assert got == (float(s["time"][hit[0]]) if hit.size else None)
    s = series(study, "paper")
    m = window(s["time"], "2-40")
    th = np.column_stack([s[f"controller.theta_hat_{v}"] for v in VEC])
    tt = np.column_stack([s[f"plant.theta_true_{v}"] for v in VEC])
    tau = np.column_stack([s[f"controller.tau_{v}"] for v in VEC])
    target = np.column_stack([s[f"plant.G1_true_{v}"] for v in VEC]) + _r_diag_tau(s, tt - th, tau)
    chk = runs["paper"]["events"]["G1_hat_rmse"]["2-40"]["vs_G1_plus_G2_mismatch"]
    for i, v in enumerate(VEC):
        want = np.sqrt(np.mean((s[f"controller.G1_hat_{v}"][m] - target[m, i]) ** 2))
        assert chk[v] == pytest.approx(want, rel=1e-7)


def test_main_table_prints_the_recomputed_sigma_e_beside_the_paper(study):
    """Each row of the report's main table shows the paper's printed values and our whole-run sigma_e (deg and rad),
    which equals np.std(np.abs(e)) of the run's time series."""
    md = (study["out"] / "report.md").read_text()
    main_table = md[md.index("## Main table") : md.index("## Findings")]
    rows = {
        line.split("|")[1].strip(): [c.strip() for c in line.split("|")[2:-1]]
        for line in main_table.splitlines()
        if line.startswith("| ") and "---" not in line
    }
    for row in (r for r in study["tables"]["comparison"] if r["paper_table"]):  # the paper's five have a row there
        cells = rows[row["paper_table"]]
        s = series(study, row["scenario"])
        sig = np.std(np.abs(errors(s)), axis=0)
        assert cells[:3] == [report_format.printed(row["paper"][a]) for a in AXES]
        assert cells[3:6] == [report_format.fmt(float(np.degrees(x))) for x in sig]
        assert cells[6:9] == [report_format.fmt(float(x)) for x in sig]


def test_requested_sweep_summary_is_included(study):
    """A sweep folder given with --sweeps appears as a section of the report, its headings demoted under 'Sweeps'."""
    md = (study["out"] / "report.md").read_text()
    sweeps = md[md.index("## Sweeps") : md.index("## Figures")]
    assert "### Demo sweep" in sweeps and "| 0.01 | 0.0042 |" in sweeps


def test_without_sweeps_the_report_says_how_to_produce_them(tmp_path):
    """With no sweep results the sweeps section says so and names the command that produces them."""
    text = "\n".join(render.sweeps_section({"sweeps": []}, tmp_path))
    assert "No sweep results" in text and "quadcosim sweep scenarios/sweeps/" in text


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--jobs", "0"], "--jobs 0"),
        (["--fmu-dir", "/nonexistent/fmus"], "/nonexistent/fmus"),
    ],
)
def test_bad_command_line_gives_one_message_and_status_2(tmp_path, capsys, args, needle):
    """A bad option value ends with exit status 2 and one message naming it, before anything runs."""
    assert main(["reproduce", "--out", str(tmp_path / "o"), *args]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_bad_scenario_file_is_named_with_key_and_value_before_any_run(fmu_dir, tmp_path, capsys):
    """A study scenario with an invalid value stops the command with status 2 and a message naming the file, the key
    and the value; no run starts and no output folder appears."""
    scen = tmp_path / "scenarios"
    shutil.copytree(scenario_dir_default(), scen)
    bad = scen / "paper_eso.toml"
    bad.write_text(bad.read_text().replace('fmu = "ESOController"', 'fmu = "ESOController"\nparameters = { omega0 = -3.0 }'))
    out = tmp_path / "o"
    code = main(["reproduce", "--out", str(out), "--fmu-dir", str(fmu_dir), "--scenario-dir", str(scen)])
    err = capsys.readouterr().err
    assert code == 2
    assert "paper_eso.toml" in err and "omega0" in err and "-3.0" in err and "Traceback" not in err
    assert not out.exists()


def _section(md: str, title: str) -> str:
    """The text of one `## title` section of the report."""
    start = md.index(f"## {title}")
    nxt = md.find("\n## ", start + 3)
    return md[start : nxt if nxt > 0 else len(md)]


def test_the_first_screen_holds_the_ranking_the_headline_figure_and_the_robustness_verdict(study):
    """The report's summary, before any other section: the ranking table, beside it the headline figure (each
    controller's steady error in both windows) and the robustness section's verdict linking to that section, which is
    named after what it is (the sensor-and-actuator loop, not "realistic")."""
    md = (study["out"] / "report.md").read_text()
    summary = _section(md, "Summary")
    table = summary.index("| rank (2-40 s)")
    figure = summary.index("](figures/fig_headline.png)")
    verdict = summary.index("**At matched robustness**")
    assert table < figure < verdict and md.index("## Summary") < md.index("## Assumptions")
    assert f"(#{report_html.slug(render.ROBUSTNESS_TITLE)})" in summary[verdict:]
    assert "realistic" not in render.ROBUSTNESS_TITLE and "sensor-and-actuator" in render.ROBUSTNESS_TITLE


def test_summary_ranks_the_steady_windows_from_the_time_series_with_the_best_marked(study):
    """The summary's table gives, per comparison controller, the worst-axis RMSE over 2-40 s and 42-80 s recomputed
    from its time series, its rank in each window, and the best value of each window in bold."""
    md = (study["out"] / "report.md").read_text()
    summary = _section(md, "Summary")
    rows = {
        c[1]: c
        for c in ([x.strip() for x in line.split("|")[1:-1]] for line in summary.splitlines() if line.startswith("| "))
        if c[0].isdigit()
    }
    comp = study["tables"]["comparison"]
    worst = {w: {r["scenario"]: float(rmse_deg(study, r["scenario"], w).max()) for r in comp} for w in ("2-40", "42-80")}
    assert len(rows) == len(comp)
    for w, col, rank_col in (("2-40", 2, 0), ("42-80", 3, 4)):
        order = sorted(worst[w], key=worst[w].get)
        for k, name in enumerate(order):
            cells = rows[study["tables"]["runs"][name]["label"]]
            value = report_format.fmt(worst[w][name])
            assert cells[col] == (f"**{value}**" if k == 0 else value), (w, name)
            assert cells[rank_col] == str(k + 1), (w, name)


def test_summary_headlines_carry_numbers_recomputed_from_the_runs(study):
    """The headlines name the best steady-window controller with its worst-axis RMSE and the adaptive-only ratio, each
    number recomputed from the time series."""
    md = (study["out"] / "report.md").read_text()
    summary = _section(md, "Summary")
    comp = [r["scenario"] for r in study["tables"]["comparison"]]
    worst = {n: float(rmse_deg(study, n, "2-40").max()) for n in comp}
    best = min(worst, key=worst.get)
    assert f"{study['tables']['runs'][best]['label']} tracks best ({report_format.fmt(worst[best])} deg over 2-40 s" in summary
    ratio = worst["paper_adaptive"] / worst["paper"]
    assert f"the steady RMSE is {report_format.fmt(ratio)} times (2-40 s)" in summary


def test_report_has_contents_provenance_and_no_leaked_template_or_design_citation(study):
    """The report links every section from its contents, gives date, commit and every FMU's GUID (as the FMU files
    hold them), and never cites the developers' design notes nor leaks a template phrase."""
    md = (study["out"] / "report.md").read_text()
    html = (study["out"] / "report.html").read_text()
    for title in render.SECTIONS:
        assert f"## {title}" in md and f"](#{report_html.slug(title)})" in md, title
        assert f'id="{report_html.slug(title)}"' in html and f'href="#{report_html.slug(title)}"' in html, title
    prov = study["tables"]["provenance"]
    assert prov["date_utc"] in md and prov["command_line"] in md
    import zipfile

    for model, ident in prov["fmus"].items():
        with zipfile.ZipFile(ident["file"]) as z:
            guid = re.search(r'guid="([^"]+)"', z.read("modelDescription.xml").decode()).group(1)
        assert ident["guid"] == guid and f"`{guid}`" in _section(md, "Provenance"), model
    assert "DESIGN" not in md and "if present" not in md
    for e in STUDY:
        mets = json.loads((study["out"] / "runs" / e.scenario / "metrics.json").read_text())
        assert mets["provenance"]["git"].keys() == {"commit", "dirty"} and mets["provenance"]["fmus"], e.scenario
        assert mets["timeseries"]["format"] == "npz-exact"


def test_html_is_compact_tables_collapsible_and_figures_in_a_grid(study):
    """The HTML folds the per-window tables into <details>, puts the figures side by side with their captions, and
    embeds a screen preview of each figure linked to the print file."""
    html = (study["out"] / "report.html").read_text()
    figs = study["tables"]["figures"]
    assert html.count("<details>") >= 5 and html.count("<details>") == html.count("</details>")
    assert '<div class="grid">' in html
    assert html.count("<figcaption>") == len(figs) + len(study["tables"]["robustness"]["figures"])
    for f in figs.values():
        assert f'<a href="{f["file"]}"><img' in html


def test_console_and_report_give_one_wall_time_and_the_counter_counts_the_runs(study):
    """The wall time printed at the end is the one in the report and tables.json; the progress lines count the runs
    ([k/N], N the number of runs) and the delay check carries no number."""
    t = study["tables"]
    wall = report_format.fmt(t["wall_time_s"])
    assert f"wall time {wall} s" in study["stdout"]
    assert f"wall time of the runs and checks {wall} s" in (study["out"] / "report.md").read_text()
    n = len(STUDY)
    counted = re.findall(r"^\[(\d+)/(\d+)\]", study["stderr"], flags=re.M)
    assert [int(k) for k, _ in counted] == list(range(1, n + 1)) and {int(m) for _, m in counted} == {n}
    assert re.search(r"^\s+delay check", study["stderr"], flags=re.M)


def test_near_singular_run_is_reported_with_the_precision_it_has(study):
    """The paper-literal run that stops after theta_hat passes -1 is reported as stopping 'at about' one significant
    digit of its stop time, never with the stop time's three digits, in the findings and the summary."""
    run = study["tables"]["runs"]["paper_literal"]
    assert report_format.near_singular(run)
    md = (study["out"] / "report.md").read_text()
    text = _section(md, "Findings") + _section(md, "Summary")
    assert f"about {report_format.about(run['stop_time_s'])} s" in text
    assert f"{report_format.fmt(run['stop_time_s'])} s" not in text


def test_stated_bounds_hold_for_every_controller_and_axis(study):
    """The chattering finding's TV bound covers every controller's 2-40 s TV, and the Jacobi finding's per-axis bound
    covers every axis and steady window, each recomputed from the time series."""
    md = (study["out"] / "report.md").read_text()
    comp = [r["scenario"] for r in study["tables"]["comparison"]]
    tv = {}
    for n in comp:
        s = series(study, n)
        m = window(s["time"], "2-40")
        tv[n] = sum(float(np.sum(np.abs(np.diff(s[f"controller.tau_{v}"][m])))) for v in VEC)
    spread = (max(tv.values()) - min(tv.values())) / min(tv.values())
    if spread < 0.05:
        stated = re.search(r"TV of every controller is within ([0-9.e+-]+) %", md)
        assert stated and float(stated.group(1)) >= 100 * spread
    rel = []
    for e in STUDY:
        if e.group != "jacobi" or not study["tables"]["runs"][e.scenario]["completed"]:
            continue
        gs = next(
            r["scenario"]
            for r in study["tables"]["comparison"]
            if study["tables"]["runs"][r["scenario"]]["controller"] == study["tables"]["runs"][e.scenario]["controller"]
        )
        for w in ("2-40", "42-80"):
            rel += list(np.abs(rmse_deg(study, e.scenario, w) / rmse_deg(study, gs, w) - 1.0))
    stated = re.search(r"axis by axis within ([0-9.e+-]+) %", md)
    assert stated and float(stated.group(1)) >= 100 * max(rel)


def test_theta_hat_convergence_statement_follows_the_time_series(study):
    """The findings say theta_hat does not converge exactly when its relative error at 40 s or 80 s (the ends of the
    steady windows, Gamma = 5, 15, 25), recomputed from the time series, exceeds 20 %, and the summary gives the largest."""
    conv = []
    for name in study["tables"]["gamma_runs"]:
        s = series(study, name)
        for w in ("2-40", "42-80"):
            m = window(s["time"], w)
            for v in VEC:
                th, tt = s[f"controller.theta_hat_{v}"][m][-1], s[f"plant.theta_true_{v}"][m][-1]
                conv.append(abs(th - tt) / abs(tt))
    md = (study["out"] / "report.md").read_text()
    assert ("It does not:" in _section(md, "Findings")) == (max(conv) > 0.2)
    assert f"up to {report_format.pct(max(conv))} for Gamma" in _section(md, "Summary")


def test_study_figures_keep_legends_and_labels_off_the_data(study):
    """Every study figure, the robustness section's too, as saved: no legend on an axes, the inertia-switch label
    above its axes and clear of the title, every axis label 'quantity [unit]' (tests/figure_checks.py)."""
    problems = study["figure_problems"]
    assert set(problems) == set(study["tables"]["figures"]) | set(study["tables"]["robustness"]["figures"])
    assert {k: v for k, v in problems.items() if v} == {}


def test_captions_keep_their_stars_and_the_docs_are_links(study):
    """A caption naming columns by pattern (reference.*_ref) shows its star in the HTML, not emphasis; every mention
    of a docs/ page is a link to the page, which exists."""
    md = (study["out"] / "report.md").read_text()
    html = (study["out"] / "report.html").read_text()
    starred = [f["caption"] for f in study["tables"]["figures"].values() if "*" in f["caption"]]
    assert starred, "no caption with a column pattern to check"
    for caption in starred:
        assert caption.replace("*", "\\*") in md
        assert caption.split("*")[0] + "*" in html
    links = re.findall(r"\[docs/([a-z_]+\.md)\]\(([^)]+)\)", md)
    assert links and not re.search(r"(?<![\[/])docs/design\.md(?!\])", md)  # every mention is a link's text
    assert all((study["out"] / target).resolve() == ROOT / "docs" / page for page, target in links)
    assert all(f'<a href="{target}">docs/{page}</a>' in html for page, target in links)


def test_console_ranks_the_steady_windows_and_names_a_stop_as_the_fmu_log_does(study):
    """The console summary ranks the controllers by worst-axis RMSE in the steady windows, the same ranking and values
    as the report; a run that stopped is named by its refused step, whose end is the time the FMU's own message gives."""
    lines = study["stdout"].splitlines()
    head = lines.index("ranking in the steady windows, worst-axis RMSE [deg] (2-40 s / 42-80 s):")
    ranked = summary_ranking(study["tables"])
    for k, row in enumerate(ranked, 1):
        assert lines[head + k].split()[0] == f"{k}." and row["label"] in lines[head + k]
        assert f"{report_format.fmt(row['rmse_2-40'])} / {report_format.fmt(row['rmse_42-80'])}" in lines[head + k]
    runs = study["tables"]["runs"]
    stopped = {n: r for n, r in runs.items() if not r["completed"] and "crash" not in r}
    assert stopped
    for name, r in stopped.items():
        end = r["stop_time_s"] + r["step_s"]
        assert f"{name} (in the step from t = {r['stop_time_s']:.6g} s to {end:.6g} s)" in study["stdout"]
        fmu_times = {float(m) for msg in r["fmu_log_errors"] for m in re.findall(r"t = ([0-9.]+) s", msg)}
        assert not fmu_times or any(abs(x - end) < 1e-6 for x in fmu_times), (name, fmu_times, end)


# -- the robustness section ----------------------------------------------------------------------------------------


def test_robustness_section_has_the_battery_the_matched_ranking_and_its_figures(study):
    """The report's robustness section and tables.json carry the five controllers' batteries at their defaults and the
    matched comparison exactly as the section's own folder (robustness/robustness.json) holds them, each of its
    figures as a PNG inlined in the HTML, and a link to its own report, which lists every probe."""
    rob = study["tables"]["robustness"]
    own = json.loads((study["out"] / "robustness" / "robustness.json").read_text())
    assert rob["run"] and rob["battery"] == own["battery"] == "quick"
    assert rob["batteries"] == own["batteries"] and rob["matched"] == own["matched"]
    assert {r["model"] for r in rob["batteries"]} == set(CONTROLLERS)
    assert set(rob["matched"]["controllers"]) == set(CONTROLLERS)
    md = (study["out"] / "report.md").read_text()
    section = _section(md, render.ROBUSTNESS_TITLE)
    assert "](robustness/report.md)" in section and "## Probes" in (study["out"] / "robustness" / "report.md").read_text()
    html = (study["out"] / "report.html").read_text()
    for key, f in rob["figures"].items():
        assert f["file"] == f"robustness/figures/{key}.png"
        assert (study["out"] / f["file"]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"![{f['caption']}]({f['file']})" in section
        assert f'<a href="{f["file"]}"><img' in html
    for r in rob["batteries"]:  # the ranking table at the defaults: every controller with its delay margin
        assert f"| {r['rank']} | {r['label']} |" in section and f"| {compare_report.delay_text(r)} |" in section


def test_robustness_conclusions_follow_the_ideal_loop_and_the_tuned_gains(study):
    """Each conclusion compares a comparator with the paper's method on the ideal loop (nominal steady RMSE at the
    defaults) and at matched robustness (worst draw at the tuned gains), and says 'holds' exactly when both orderings
    agree; the summary counts them and ranks the tuned controllers by their worst draw, as does the console."""
    rob = study["tables"]["robustness"]
    nominal = {r["model"]: r["nominal"]["steady_rmse_deg"] for r in rob["batteries"]}
    tuned = {}
    for m, c in rob["matched"]["controllers"].items():
        if c["best"] is not None:
            tuned[m] = c["points"][str(c["best"])]["monte_carlo"]["worst_rmse_deg"]
    paper = "AdaptiveUSDEController"
    assert paper in tuned and len(rob["conclusions"]) == len(CONTROLLERS)  # one per comparator, then the rankings

    def rel(a: float, b: float) -> str:  # within 1 %: a tie
        return "as well as" if abs(a - b) <= 0.01 * min(a, b) else ("better than" if a < b else "worse than")

    held = 0
    for m in CONTROLLERS:
        if m == paper:
            continue
        line = next(c for c in rob["conclusions"] if c.startswith(CONTROLLERS[m].label + " tracks"))
        assert line.startswith(f"{CONTROLLERS[m].label} tracks {rel(nominal[m], nominal[paper])} the paper's method")
        agree = rel(nominal[m], nominal[paper]) == rel(tuned[m], tuned[paper])
        assert ("this holds at matched robustness" in line) == agree and ("does not hold" in line) == (not agree)
        assert report_format.fmt(tuned[m]) in line and report_format.fmt(tuned[paper]) in line
        held += agree
        assert line in _section((study["out"] / "report.md").read_text(), render.ROBUSTNESS_TITLE)
        assert line in study["stdout"]
    summary = _section((study["out"] / "report.md").read_text(), "Summary")
    order = sorted(tuned, key=tuned.get)
    head = next(x for x in summary.splitlines() if x.startswith("**At matched robustness**"))
    assert f"{held} of {len(CONTROLLERS) - 1} against the paper's method hold" in head
    pairs = [(a, b) for i, a in enumerate(CONTROLLERS) for b in list(CONTROLLERS)[i + 1 :]]
    same = sum(rel(nominal[a], nominal[b]) == rel(tuned[a], tuned[b]) for a, b in pairs)
    assert f"{same} of {len(pairs)} pairwise" in head
    assert f"{same} of {len(pairs)} pairwise orderings hold" in rob["conclusions"][-1]
    assert [head.index(CONTROLLERS[m].label + " (") for m in order] == sorted(
        head.index(CONTROLLERS[m].label + " (") for m in order
    )
    lines = study["stdout"].splitlines()
    k0 = next(i for i, x in enumerate(lines) if x.startswith("at matched robustness"))
    for k, m in enumerate(order, 1):
        assert lines[k0 + k].split()[0] == f"{k}." and CONTROLLERS[m].label in lines[k0 + k]


def test_a_second_robustness_section_comes_from_the_cache_with_no_run(study, tmp_path):
    """With the FMUs unchanged, the batteries and the matched comparison of the section come from the cache: no run but
    the one of each battery that could not complete, the same numbers."""
    from quadcosim.study.robustness_study import run

    again = run(tmp_path / "again", quick=True, fmu_dir=study["fmu_dir"], cache_dir=study["cache"], echo=lambda m: None)
    rob = study["tables"]["robustness"]
    # a battery that could not complete (PX4's cascade at its defaults does not fly the vehicle: its nominal run fails,
    # the battery stops after it) is never cached, and is run again: that one run each
    incomplete = [r["model"] for r in rob["batteries"] if not r["complete"]]
    assert again.info["cached"] == len(CONTROLLERS) - len(incomplete) and again.info["matched_cached"]
    assert again.info["runs"] == len(incomplete)
    assert json.loads(json.dumps(again.matched)) == rob["matched"]
    assert [r["label"] for r in again.batteries] == [r["label"] for r in rob["batteries"]]


def test_without_the_robustness_section_the_report_says_how_to_get_it():
    """`--robustness off`: the section says that it was not run and which command runs it; no headline."""
    text = "\n".join(render.robustness_section({"run": False}))
    assert "Not run" in text and "quadcosim reproduce" in text and "quadcosim robustness" in text
    assert render.robustness_headlines({"run": False}) == []


def test_a_missing_loop_fmu_is_named_before_any_run(fmu_dir, tmp_path, capsys):
    """A folder of FMUs without the sensor the robustness battery needs is refused with its name, exit 2, before any
    run or folder is made; with --robustness off the same folder is accepted for the study's check."""
    import shutil

    partial = tmp_path / "fmus"
    partial.mkdir()
    for f in fmu_dir.glob("*.fmu"):
        if f.name != "SensorModel.fmu":
            shutil.copy(f, partial / f.name)
    out = tmp_path / "out"
    assert main(["reproduce", "--out", str(out), "--fmu-dir", str(partial)]) == 2
    err = capsys.readouterr().err
    assert "SensorModel.fmu" in err and "Traceback" not in err
    assert not out.exists()


def test_without_dask_the_robustness_section_runs_in_process_with_the_same_numbers(study, tmp_path, monkeypatch):
    """With Dask missing (no `dist` extra), the section runs its runs in this process, says so, and gives the numbers
    the Dask run of the study gave."""
    import sys

    from quadcosim.study.reproduce import RobustnessPlan

    monkeypatch.setitem(sys.modules, "distributed", None)  # `import distributed` raises ImportError
    said: list[str] = []
    plan = RobustnessPlan("quick", "native-fmi2", study["fmu_dir"], None, tmp_path / "robustness")
    rob = plan.run(2, said.append)
    assert any("Dask is not installed" in s for s in said)
    assert rob.info["runs"] > 0 and rob.info["cached"] == 0
    assert json.loads(json.dumps(rob.matched)) == study["tables"]["robustness"]["matched"]
