"""The figures of a run and of sweeps, checked as a journal would where a program can: legends and labels off the
data, one label style, sweep axes and colour bars that name the metric, its unit and the colour scale's range."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from quadcosim.cosim import metrics as M
from quadcosim.cosim import plots
from quadcosim.sweeps.summary import colour_scale
from tests.figure_checks import figure_problems


@pytest.mark.integration
def test_run_figures_keep_legends_and_the_switch_label_off_the_data(native_dir: Path, monkeypatch) -> None:
    """Each figure of `quadcosim run` (a 41 s run: the inertia switch inside it), after the legends are placed as when
    saved: no legend on an axes, the switch label above its axes and clear of the title, every label 'quantity [unit]';
    the five saved equally wide, and the errors and torques with their steady-state insets."""
    import quadcosim as qc

    monkeypatch.setenv("QUADCOSIM_NATIVE_DIR", str(native_dir))
    res = qc.run(qc.load("paper", stop=41.0))
    sm = M.SignalMap.from_columns(res.signals, "plant", "reference", "controller")
    drawn, widths = 0, set()
    for name, draw in plots.FIGURES.items():
        fig = draw(res.time, res.data, sm, "paper", "AdaptiveUSDEController")
        if fig is None:
            continue
        plots.legends_outside(fig)
        assert figure_problems(fig) == [], name
        widths.add(_grey(plots.saved_png(fig)).shape[1])
        if name in ("errors.png", "torques.png"):  # the steady state beside the transient: an inset per axis
            assert [len(a.child_axes) for a in fig.axes] == [1, 1, 1], name
        drawn += 1
        plots.plt.close(fig)
    assert drawn == len(plots.FIGURES)
    assert widths == {round(plots.SAVED_WIDTH_IN * plots.DPI)}, widths  # the five PNGs equally wide: each fits the width


def test_metric_names_carry_words_and_units() -> None:
    """A metric path reads as its quantity, axis, window and unit on a sweep figure's axis."""
    assert M.metric_label("tracking.2-40.roll.rmse_deg") == "RMSE, roll, 2-40 s [deg]"
    assert M.metric_label("effort.all.total.tv") == "total variation of tau, all axes, whole run [N.m]"
    assert M.metric_label("estimation.42-80.theta_rmse.y") == "RMSE of theta_hat, y, 42-80 s [1]"
    assert M.metric_label("tracking.0-2.yaw.sigma_e_rad") == "sigma_e of eq. (41), yaw, 0-2 s [rad]"


def test_colour_scale_states_its_range_and_does_not_magnify_a_small_spread() -> None:
    """Values within 0.2 % of each other are coloured from zero (near-equal cells look near-equal) and the colour bar
    says their span in % ; a spread over a factor 50 is logarithmic; otherwise linear from the smallest to the largest."""
    norm, words = colour_scale(np.array([0.004410, 0.004415, 0.004419]))
    assert norm.vmin == 0.0 and norm.vmax == pytest.approx(0.004419)
    assert "0.00441 to 0.004419" in words and "(0.2 %)" in words
    norm, words = colour_scale(np.array([0.001, 1.0]))
    assert type(norm).__name__ == "LogNorm" and words.startswith("log scale")
    norm, words = colour_scale(np.array([1.0, 2.0]))
    assert (norm.vmin, norm.vmax) == (1.0, 2.0) and words == "linear, 1 to 2"


def _grey(png_bytes: bytes) -> np.ndarray:
    import io

    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png_bytes)).convert("L")).astype(int)


def _drawn(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The grey pixels of (t, y) drawn as a run figure draws a line (its width, its dpi)."""
    fig, ax = plots.plt.subplots(figsize=(plots.WIDTH_IN, 3))
    ax.plot(t, y, lw=0.8)
    ax.set_ylim(-0.3, 0.3)
    out = _grey(plots.png(fig, plots.DPI))
    plots.plt.close(fig)
    return out


def _differing(a: np.ndarray, b: np.ndarray) -> float:
    """The fraction of pixels whose grey differs by more than a quarter of the scale (a 1-pixel size change cropped)."""
    h, w = min(a.shape[0], b.shape[0]), min(a.shape[1], b.shape[1])
    return float((np.abs(a[:h, :w] - b[:h, :w]) > 64).mean())


def test_a_thinned_series_draws_the_pixels_of_the_whole_series() -> None:
    """A noisy 80 000-point series with a one-sample spike, drawn at a run figure's width and resolution from the copy
    `thin` makes (at most four points a pixel column), differs from its drawing in full in under 0.1 % of the pixels and
    keeps the spike, where every tenth point (as many points) differs in ten times as many and loses it."""
    t = np.arange(80000) * 1e-3
    y = 0.2 * np.sin(0.5 * t) + 0.002 * np.random.default_rng(1).standard_normal(len(t))
    y[40000] = 0.25  # one sample, 50 mrad above its neighbours
    columns = int(plots.WIDTH_IN * plots.DPI)
    tt, yy = plots.thin(t, y, columns)
    assert len(tt) <= 4 * columns and np.all(np.diff(tt) > 0) and yy.max() == y.max() and yy.min() == y.min()
    full = _drawn(t, y)
    assert _differing(full, _drawn(tt, yy)) < 0.001
    every = slice(None, None, len(t) // len(tt))
    assert y[every].max() < 0.25 and _differing(full, _drawn(t[every], y[every])) > 10 * _differing(full, _drawn(tt, yy))
    short = (t[:100], y[:100])
    assert plots.thin(*short, columns) == short  # a short series is drawn as it is


def test_png_is_the_tight_figure_drawn_once() -> None:
    """plots.png writes the picture savefig(bbox_inches="tight") writes, legend beside the axes included: the same size
    within two pixels, the same pixels but for a few antialiased edges, with no metadata (the same bytes twice)."""
    import io

    fig, ax = plots.plt.subplots(figsize=(6, 3))
    ax.plot([0, 1, 2], [0, 1, 0], label="a legend beside the axes")
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0))
    ours = plots.png(fig, 150)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=150, bbox_inches="tight")
    plots.plt.close(fig)
    a, b = _grey(ours), _grey(buf.getvalue())
    assert abs(a.shape[0] - b.shape[0]) <= 2 and abs(a.shape[1] - b.shape[1]) <= 2
    # savefig places the box at a fraction of a pixel: the pictures are compared at their best alignment
    shifts = [(dy, dx) for dy in range(-2, 3) for dx in range(-2, 3)]
    assert min(_differing(a[max(dy, 0) :, max(dx, 0) :], b[max(-dy, 0) :, max(-dx, 0) :]) for dy, dx in shifts) < 0.01
    assert b"tEXt" not in ours and b"iTXt" not in ours
    fig, ax = plots.plt.subplots(figsize=(6, 3))
    ax.plot([0, 1, 2], [0, 1, 0], label="a legend beside the axes")
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0))
    assert plots.png(fig, 150) == ours
    plots.plt.close(fig)


def test_report_figures_are_png_unless_vector_formats_are_asked(tmp_path: Path, monkeypatch) -> None:
    """A report figure is its PNG alone by default, with a preview a third of its size made from it;
    QUADCOSIM_FIGURE_FORMATS (the commands' --figure-formats) adds the SVG and the PDF; an unknown format is one
    UsageError naming it."""
    from quadcosim.errors import UsageError
    from quadcosim.report import figures as F

    def figure():
        fig, ax = F.pyplot().subplots(figsize=(4, 3))
        ax.plot([0, 1], [1, 0])
        return fig

    monkeypatch.delenv(F.ENV, raising=False)
    preview = F.save(figure(), tmp_path / "a.png")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png"]
    big, small = _grey((tmp_path / "a.png").read_bytes()), _grey(preview)
    assert small.shape == (-(-big.shape[0] // 3), -(-big.shape[1] // 3))  # a block of 3 x 3 pixels each
    monkeypatch.setenv(F.ENV, "png,svg,pdf")
    F.save(figure(), tmp_path / "b.png")
    assert (tmp_path / "b.svg").read_bytes().find(b"<svg") >= 0 and (tmp_path / "b.pdf").read_bytes()[:5] == b"%PDF-"
    assert F.parse_formats("pdf") == ("png", "pdf")
    with pytest.raises(UsageError, match="--figure-formats 'png,jpg': jpg is not one of png, svg, pdf"):
        F.parse_formats("png,jpg")


def _ink(a: np.ndarray) -> np.ndarray:
    """The grey image cropped to what is drawn (not white)."""
    rows, cols = np.flatnonzero((a < 255).any(axis=1)), np.flatnonzero((a < 255).any(axis=0))
    return a[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1]


def test_a_run_figure_drawn_once_is_its_tight_picture() -> None:
    """A run figure written from one drawing on its wider canvas (png_drawn_once, legends beside the axes) is the
    picture of its tight box (png): the same drawing (under 1 % of the pixels differ, at antialiased edges: the tight
    box sits at a fraction of a pixel), its margins within 0.1 in of the tight box's (what
    is drawn, where the tight box holds the whole extent of each text);
    a figure drawing past its canvas's edge is written through the tight box, the legend kept whole."""

    def figure(room: bool):
        fig, axs = plots._three_axes() if room else plots.plt.subplots(3, 1, figsize=(plots.WIDTH_IN, 7))
        for i, ax in enumerate(axs):
            ax.plot([0, 40, 80], [0, i + 1, 0], label=plots.label("angle", i))
        plots._finish(axs, "a run", legend=True, at=40.0)
        plots.legends_outside(fig)
        return fig

    once, tight = plots.png_drawn_once(figure(True), plots.DPI), plots.png(figure(True), plots.DPI)
    a, b = _grey(once), _grey(tight)
    close = 0.1 * plots.DPI
    assert abs(a.shape[0] - b.shape[0]) <= close and abs(a.shape[1] - b.shape[1]) <= close
    ink_a, ink_b = _ink(a), _ink(b)  # savefig's box sits at a fraction of a pixel: compared at their best alignment
    assert abs(ink_a.shape[0] - ink_b.shape[0]) <= 2 and abs(ink_a.shape[1] - ink_b.shape[1]) <= 2
    shifts = [(dy, dx) for dy in range(-2, 3) for dx in range(-2, 3)]
    assert min(_differing(ink_a[max(dy, 0) :, max(dx, 0) :], ink_b[max(-dy, 0) :, max(-dx, 0) :]) for dy, dx in shifts) < 0.01
    past = figure(False)  # a 9-in canvas: the legends run past its right edge
    assert _grey(plots.png_drawn_once(past, plots.DPI)).shape == _grey(plots.png(past, plots.DPI)).shape
    plots.plt.close("all")


def test_warm_up_leaves_the_figures_as_they_are(tmp_path: Path) -> None:
    """plots.warm (what the writer's helper runs while the rows arrive) changes no byte of the figures drawn after it."""
    t = np.arange(8000) * 1e-2
    data = np.column_stack([np.sin(t), np.cos(t)])

    def drawn() -> bytes:
        fig, axs = plots._three_axes()
        for i, ax in enumerate(axs):
            plots._line(ax, t, data[:, i % 2], label=plots.label("angle", i))
        plots._finish(axs, "paper: attitude tracking", legend=True, at=plots.switch_time(t, None))
        plots.legends_outside(fig)
        out = plots.png_drawn_once(fig, plots.DPI)
        plots.plt.close(fig)
        return out

    before = drawn()
    plots.warm()
    assert drawn() == before


def _made_up_run(rows: int = 4000) -> tuple[np.ndarray, np.ndarray, M.SignalMap]:
    """An 80 s record with every signal the run figures show (angle, ref, tau, theta_hat, theta_true, G1 hat, truth)."""
    t = np.linspace(0.0, 80.0, rows)
    data = 0.1 * np.sin(np.outer(t, np.arange(1, 22) * 0.05)) + np.arange(21) * 0.01
    data[rows // 2 :, 12:15] += 0.5  # the inertia switch at 40 s
    return t, data, M.SignalMap(*(list(range(3 * k, 3 * k + 3)) for k in range(7)))


def test_a_reused_run_figure_draws_what_a_new_one_draws(tmp_path: Path) -> None:
    """Each run figure drawn on the figure the one before it left (its axes, ticks, hidden insets and renderer kept)
    has the pixels of the same figure drawn on a new figure, whatever came before: clipped limits, insets, legends."""
    t, data, sm = _made_up_run()

    def drawn(name: str, where: Path) -> np.ndarray:
        where.mkdir(exist_ok=True)
        (path,) = plots.figures(t, data, sm, where, "made up", "AdaptiveUSDEController", only={name})
        return _grey(path.read_bytes())

    order = [
        "G1_hat.png",
        "tracking.png",
        "errors.png",
        "torques.png",
        "theta_hat.png",
        "errors.png",
        "G1_hat.png",
        "tracking.png",
    ]
    for k, name in enumerate(order):
        reused = drawn(name, tmp_path / f"reused{k}")
        plots._SPARE.clear()
        new = drawn(name, tmp_path / f"new{k}")
        assert reused.shape == new.shape and (reused == new).all(), (k, name)


def test_png_of_pixels_decodes_to_those_pixels() -> None:
    """The run figures' PNG writer gives a PNG any reader decodes to the very pixels it was given."""
    import io

    from PIL import Image

    rgb = np.random.default_rng(3).integers(0, 256, (37, 53, 3), dtype=np.uint8)
    rgb[5:20] = 255  # runs of one colour, as in a figure
    decoded = np.asarray(Image.open(io.BytesIO(plots.png_of_pixels(rgb))).convert("RGB"))
    assert decoded.shape == rgb.shape and (decoded == rgb).all()


def test_a_forked_process_reads_its_fonts_at_an_offset_of_its_own() -> None:
    """After warm() (its fonts open, held by the parsed labels), a forked process that moves a font file's offset
    leaves the parent's where it was: the two figure processes never read a glyph at the other's offset."""
    import os

    plots.warm()
    fonts = []
    for name in os.listdir("/proc/self/fd"):
        try:
            if os.readlink(f"/proc/self/fd/{name}").endswith(".ttf"):
                fonts.append(int(name))
        except OSError:
            continue
    assert fonts
    os.lseek(fonts[0], 100, os.SEEK_SET)
    pid = os.fork()
    if pid == 0:
        os.lseek(fonts[0], 5000, os.SEEK_SET)
        os._exit(0)
    os.waitpid(pid, 0)
    assert os.lseek(fonts[0], 0, os.SEEK_CUR) == 100
