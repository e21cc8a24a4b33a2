"""Figures of a run (PNG, 200 dpi, legends beside the data): attitude tracking, tracking errors, torques, theta_hat
vs truth, G1_hat vs truth; `figures_in_two` draws them in two processes. Also the figures' common style (print sizes,
legends of at least 9 pt), `legends_outside`, the thinning of a series for drawing (`thin`: the minimum and maximum of
every pixel column, tsdownsample) and the PNG writer of every figure (`png`: one drawing, cropped); the labels in
mathtext with the time-series column they show and the 40 s inertia-switch marker above the axes are in
cosim/plot_labels.py.

A figure is drawn from a thinned copy of each series: a line of 80 000 points drawn into ~1800 pixel columns covers
the same pixels as the line of the minima and maxima of two ranges of each column (tests/test_figures.py compares the
two renderings); the time-series files keep every row."""

from __future__ import annotations

import gc
import io
import os
import pickle
import struct
import traceback
import zlib
from contextlib import contextmanager
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from fmu_src.control.controllers import CONTROLLERS, DW  # noqa: E402

from ..lifetime import fork_helper  # noqa: E402
from .metrics import VEC, SignalMap, lumped_truth  # noqa: E402
from .plot_labels import ANGLE, label, mark_switch, switch_time  # noqa: E402
from .results import atomic_write_bytes  # noqa: E402

DPI = 200  # a run's own figures: a quick look; the study's figures (quadcosim.study.figures) are for print
WIDTH_IN = 9.0  # the width of a run's figures (inches): at most WIDTH_IN * DPI pixel columns of data
ROOM_IN = 3.5  # room for the legends beside a run figure's axes, on the canvas it is drawn on (cropped after)
# A run figure's titles where matplotlib's automatic placement puts them (above the axes: none has tick labels on top),
# without its search of every tick label's box at each drawing (a sixth of a figure's CPU).
FIXED_TITLES = {"axes.titley": 1.0}
PAD_IN = 0.1  # the margin around a figure's tight bounding box (savefig's pad_inches)
STYLE = {
    "font.size": 10,
    "legend.fontsize": 9,
    "axes.titlesize": 10,
    "axes.labelsize": 10,
    "xtick.labelsize": 9,
    "ytick.labelsize": 9,
    "axes.titlepad": 14,  # room above the axes for the inertia-switch label, below the title
    "svg.hashsalt": "quadcosim",  # reproducible SVG ids
    "svg.fonttype": "none",
    "pdf.fonttype": 42,  # TrueType in the PDF: the text stays text for a journal's checks
}
matplotlib.rcParams.update(STYLE)


def legends_outside(fig) -> None:
    """Every legend of `fig` moved beside the data: the legends of a row of axes merged into one, to the right of
    the row's rightmost axes; a figure legend to the right of the figure. Saved with bbox_inches="tight"."""
    main = [a for a in fig.axes if a.get_subplotspec() is not None]
    rows: dict[float, list] = {}
    for a in main:
        rows.setdefault(round(a.get_position().y0, 3), []).append(a)
    for row in rows.values():
        handles, labels = [], []
        for a in row:
            leg = a.get_legend()
            if leg is None:
                continue
            for h, lab in zip(leg.legend_handles, [x.get_text() for x in leg.get_texts()], strict=True):
                if lab not in labels:
                    handles.append(h)
                    labels.append(lab)
            leg.remove()
        if handles:
            right = max(row, key=lambda a: a.get_position().x1)
            right.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, frameon=False)
    for leg in list(fig.legends):
        leg.set_bbox_to_anchor((1.0, 0.5), transform=fig.transFigure)
        leg._loc = 6  # center left: beside the figure, never over an axes
        leg.set_ncols(1)


def thin(x: np.ndarray, y: np.ndarray, columns: int) -> tuple[np.ndarray, np.ndarray]:
    """The points of the line (x, y) that matter when it is drawn into `columns` pixel columns: in each of 2 * columns
    equal ranges of x, the minimum and the maximum of y (tsdownsample's MinMax, in time order), so the drawn line
    covers the same pixels as the whole series (two ranges a column: the antialiased edges match too; every n-th
    point would drop a one-sample spike). x must be increasing; a series that is short already is kept."""
    n_out = 4 * columns
    if len(x) <= n_out:
        return x, y
    from tsdownsample import MinMaxDownsampler

    xs, ys = np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(y, dtype=float)
    idx = MinMaxDownsampler().downsample(xs, ys, n_out=n_out)
    return x[idx], y[idx]


def png(fig, dpi: int, compress_level: int = 1) -> bytes:
    """`fig` as PNG at `dpi`, its tight bounding box and PAD_IN around it (what savefig's bbox_inches="tight" writes,
    a legend beside the axes included) from one drawing of it: the box is measured before the drawing, where
    savefig's "tight" lays the whole figure out a first time to measure it. No metadata: the same figure gives the
    same bytes. Compression level 1: a fifth of the CPU of the default, files 18 % larger."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig.set_dpi(dpi)
    box = fig.get_tightbbox(FigureCanvasAgg(fig).get_renderer()).padded(PAD_IN)
    buf = io.BytesIO()
    fig.savefig(
        buf, format="png", dpi=dpi, bbox_inches=box, metadata={"Software": None}, pil_kwargs={"compress_level": compress_level}
    )
    return buf.getvalue()


def png_drawn_once(fig, dpi: int, compress_level: int = 1, width_in: float | None = None) -> bytes:
    """`fig` as PNG at `dpi`: drawn once on its canvas, cropped to what it drew and PAD_IN around it, for a figure laid
    out with room on its canvas for everything it draws (a run's figures: `_three_axes`). Measuring the tight box
    first (`png`) costs nearly a second drawing; the drawing is the same, its margins within 0.1 in of the tight box's
    (which holds each text's whole extent, where this crop holds what is drawn). A figure whose drawing reaches the
    canvas's edge (nothing says what lies beyond) is written by `png`. With `width_in`, the crop runs from the canvas's
    left edge to at least `width_in` inches (figures of one width)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig.set_dpi(dpi)
    # An Agg canvas the figure has already (pyplot's, or that of an earlier drawing of a reused run figure) keeps its
    # renderer, and with it the renderer's caches of each text's layout and of each label's mathtext.
    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    canvas.draw()
    rgba = np.asarray(canvas.buffer_rgba())
    face = (np.array(matplotlib.colors.to_rgba(fig.get_facecolor())) * 255).round().astype(np.uint8)
    inked = rgba.view(np.uint32)[..., 0] != face.view(np.uint32)[0]  # one comparison a pixel
    rows, cols = np.flatnonzero(inked.any(axis=1)), np.flatnonzero(inked.any(axis=0))
    height, width = inked.shape
    if face[3] != 255 or not len(rows) or not _on_canvas(fig, canvas.get_renderer(), width, height):
        return png(fig, dpi, compress_level)
    pad = round(PAD_IN * dpi)
    top, bottom = max(rows[0] - pad, 0), min(rows[-1] + 1 + pad, height)
    left, right = max(cols[0] - pad, 0), min(cols[-1] + 1 + pad, width)
    if width_in is not None:
        left, right = 0, min(max(right, round(width_in * dpi)), width)
    return png_of_pixels(rgba[top:bottom, left:right, :3], compress_level)


def png_of_pixels(rgb: np.ndarray, compress_level: int = 1) -> bytes:
    """The PNG of an 8-bit RGB image (rows x columns x 3): every row unfiltered, the whole deflated at
    `compress_level`, no metadata. A drawn figure is mostly runs of one colour, which deflate finds unfiltered as well
    as after PIL's adaptive choice of a filter per row (the same size within 1 %), at a quarter of its CPU."""
    height, width, _ = rgb.shape
    rows = np.empty((height, 1 + 3 * width), np.uint8)
    rows[:, 0] = 0  # filter type None
    for k in range(3):  # channel by channel: a sixth of the time of one copy of the interleaved pixels
        rows[:, 1 + k :: 3] = rgb[:, :, k]

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(data, zlib.crc32(kind)))

    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)  # 8 bits, RGB, deflate, no interlace
    image = chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(rows, compress_level)) + chunk(b"IEND", b"")
    return b"\x89PNG\r\n\x1a\n" + image


def _on_canvas(fig, renderer, width: int, height: int) -> bool:
    """Whether what may be drawn beyond the axes (legends, titles, labels, annotations) lies on the canvas, as drawn: a
    legend cut by the canvas's edge may leave no ink on the edge itself (a gap between two letters)."""
    outer = [*fig.legends, *fig.texts]
    for ax in fig.axes:
        outer += [ax.get_legend(), ax.title, ax._left_title, ax._right_title, ax.xaxis.label, ax.yaxis.label, *ax.texts]
    for artist in outer:
        if artist is None or not artist.get_visible() or (hasattr(artist, "get_text") and not artist.get_text()):
            continue
        box = artist.get_window_extent(renderer)
        if box.x0 < 0 or box.y0 < 0 or box.x1 > width or box.y1 > height:
            return False
    return True


SAVED_WIDTH_IN = 11.2  # inches of every run figure as saved, from the figure's left edge: its axes, labels and legends fit


def saved_png(fig) -> bytes:
    """A run figure's PNG: from the figure's left edge to SAVED_WIDTH_IN (further if its drawing reaches beyond), so
    that the five figures of a run come out equally wide, their axes at the same place, whether they carry a legend
    beside them or not."""
    return png_drawn_once(fig, DPI, width_in=SAVED_WIDTH_IN)


def _save(fig, path: Path) -> None:
    legends_outside(fig)
    saved = False
    try:
        atomic_write_bytes(path, saved_png(fig), parents=False)  # never recreate a run's folder removed meanwhile
        saved = True
    finally:
        _done_with(fig, reuse=saved)


def figures(
    time: np.ndarray, data: np.ndarray, sm: SignalMap, out: Path, title: str, controller_model: str, only: set[str] | None = None
) -> list[Path]:
    """Write the standard figures of one run into `out` (those named in `only`, if given); return their paths."""
    paths = []
    for name, draw in FIGURES.items():
        if only is not None and name not in only:
            continue
        with plt.rc_context(FIXED_TITLES):
            fig = draw(time, data, sm, title, controller_model)
        if fig is not None:
            paths.append(out / name)
            _save(fig, paths[-1])
    return paths


@contextmanager
def _collector_off():
    """Python's cyclic garbage collector stopped (and what exists frozen, out of its reach) meanwhile: drawing makes
    thousands of objects a figure, whose collections scanned matplotlib's whole heap again and again (a fifth of a
    figure's CPU in the writer's helper) and, after a fork, wrote to the pages the two processes share."""
    was, frozen = gc.isenabled(), gc.get_freeze_count()
    gc.disable()
    gc.freeze()
    try:
        yield
    finally:
        if not frozen:  # what was frozen before (a command's imports: cli.py) stays so, and what this froze with it
            gc.unfreeze()
        if was:
            gc.enable()


def figures_in_two(time: np.ndarray, data: np.ndarray, sm: SignalMap, out: Path, title: str, controller_model: str) -> list[Path]:
    """`figures`, drawn by this process and a forked second one, about half each (2 cores); the same files."""
    with _collector_off():
        return _in_two(time, data, sm, out, title, controller_model)


def _in_two(time: np.ndarray, data: np.ndarray, sm: SignalMap, out: Path, title: str, controller_model: str) -> list[Path]:
    names = list(FIGURES)
    # By their measured CPU (paper scenario, after warm()): the two with steady-state insets, 0.19 s each | tracking
    # 0.13 s, theta_hat 0.12 s, G1_hat 0.14 s (either of the last two absent for some controllers).
    mine = {"errors.png", "torques.png"}
    theirs = set(names) - mine
    args = (sm, out, title, controller_model)
    r, w = os.pipe()
    pid = fork_helper()  # the writer helper killed (an aborted run): this half of the figures ends with it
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


def _own_font_files() -> None:
    """In a forked process (run at every fork): each font file it inherited open gets an open file of its own, on the
    same descriptor. FreeType reads a font's glyphs from its file as it draws them (seek, then read), and a descriptor
    inherited through a fork shares its file offset with the parent's: the fonts warm() opened, held by the mathtext
    the reused renderer keeps parsed, were otherwise read by both figure processes at once, now and then a glyph from
    the other's offset (FT_Load_Glyph: "invalid outline", "too many hints"). Where /proc/self/fd does not say which
    they are, the parsed mathtext is dropped instead: this process parses its labels again, with fonts of its own."""
    try:
        names = os.listdir("/proc/self/fd")
    except OSError:
        names = None
    for name in names or ():
        try:
            path = os.readlink(f"/proc/self/fd/{name}")
        except OSError:  # the listing's own descriptor, closed since
            continue
        if path.lower().endswith((".ttf", ".otf", ".ttc", ".pfb")):
            try:
                own = os.open(path, os.O_RDONLY | os.O_CLOEXEC)
            except OSError:  # the file gone since it was opened: nothing to reopen it from
                names = None
                continue
            os.dup2(own, int(name), inheritable=False)
            os.close(own)
    if names is None:
        from matplotlib.mathtext import MathTextParser

        MathTextParser._parse_cached.cache_clear()


os.register_at_fork(after_in_child=_own_font_files)  # figures_in_two's second process, and any other fork of this one


# This process's run figure, drawn, saved and emptied, for its next figure: a new figure's axes and their ticks (made
# at its first drawing: 40 % of drawing it) cost a third of a figure; they are laid out the same for every run figure.
_SPARE: list = []


def _three_axes():
    """One figure with a row per axis (roll, pitch, yaw or x, y, z) over a shared time axis: the axes where a
    WIDTH_IN-wide figure has them, on a canvas ROOM_IN wider for the legends beside them (png_drawn_once crops it).
    The one this process emptied after saving its last figure (`_done_with`), or a new one."""
    if _SPARE:
        fig = _SPARE.pop()
        return fig, fig.run_axes
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    wide = WIDTH_IN + ROOM_IN
    margins = {"left": 0.125 * WIDTH_IN / wide, "right": 0.9 * WIDTH_IN / wide}  # matplotlib's defaults, in a 9-in figure
    fig = Figure(figsize=(wide, 7))
    FigureCanvasAgg(fig)  # drawn on Agg, as pyplot's figures here are (outside pyplot: closing it is dropping it)
    fig.run_axes = fig.subplots(3, 1, sharex=True, gridspec_kw=margins)
    return fig, fig.run_axes


def _done_with(fig, reuse: bool) -> None:
    """Close a figure; a run figure (`_three_axes`) is emptied to what a new one holds and kept for the next instead
    (when `reuse`: saved whole): its lines, texts and legends removed, its limits automatic again, its colour cycle
    from the start, its insets emptied so and hidden (`_steady_inset` shows one again); the axes and their ticks stay
    (each drawing sets the ticks' places and labels anew)."""
    axs = getattr(fig, "run_axes", None)
    if axs is None or not reuse or _SPARE:
        plt.close(fig)
        return
    for ax in axs:
        for inset in ax.child_axes:
            _empty(inset)
            inset.set_visible(False)
        _empty(ax)
        ax.set_title("")
        ax.set_ylabel("")
    _SPARE.append(fig)


def _empty(ax) -> None:
    """`ax` without the lines, texts and legend a figure drew on it, its limits automatic, its colour cycle reset."""
    for artist in [*ax.lines, *ax.texts]:
        artist.remove()
    if ax.get_legend() is not None:
        ax.get_legend().remove()
    ax.set_prop_cycle(None)
    ax.relim()
    ax.set_autoscale_on(True)


def _line(ax, t: np.ndarray, y: np.ndarray, *fmt, **kw) -> None:
    """ax.plot of the series (t, y) thinned to the figure's pixel columns (`thin`)."""
    ax.plot(*thin(t, y, int(WIDTH_IN * DPI)), *fmt, **kw)


def _switch(t: np.ndarray, d: np.ndarray, sm: SignalMap) -> float | None:
    return switch_time(t, d[:, sm.theta_true] if sm.theta_true else None)


def _finish(axs, title: str, legend: bool = False, at: float | None = None) -> None:
    if legend:
        for ax in axs:
            ax.legend(loc="best")
    for k, ax in enumerate(axs):
        mark_switch(ax, at, text=k == 0)
    axs[0].set_title(title)
    axs[-1].set_xlabel("time t [s]")


def _tracking(t: np.ndarray, d: np.ndarray, sm: SignalMap, title: str, controller_model: str):
    fig, axs = _three_axes()
    for i, ax in enumerate(axs):
        _line(ax, t, np.degrees(d[:, sm.angle[i]]), lw=1.2, color="tab:blue", label=label("angle", i))
        _line(ax, t, np.degrees(d[:, sm.ref[i]]), "k--", lw=0.9, label=label("ref", i))
        ax.set_ylabel(f"{ANGLE[i]} [deg]")
    _finish(axs, f"{title}: attitude tracking", legend=True, at=_switch(t, d, sm))
    return fig


def _steady_inset(ax, t: np.ndarray, y: np.ndarray, at: float | None) -> None:
    """An inset of `y` from t = 2 s on, on its own scale: the steady state the first seconds' transient hides."""
    steady = t >= 2.0
    if not steady.any():
        return
    lim = float(np.abs(y[steady]).max()) or 1.0
    hidden = [child for child in ax.child_axes if not child.get_visible()]  # the last figure's, emptied (_done_with)
    inset = hidden[0] if hidden else ax.inset_axes([0.55, 0.5, 0.43, 0.45])
    inset.set_visible(True)
    _line(inset, t[steady], y[steady], lw=0.6)
    inset.set_ylim(-1.1 * lim, 1.1 * lim)
    inset.tick_params(labelsize=8)
    mark_switch(inset, at, text=False)


def _errors(t: np.ndarray, d: np.ndarray, sm: SignalMap, title: str, controller_model: str):
    fig, axs = _three_axes()
    for i, ax in enumerate(axs):
        err = np.degrees(d[:, sm.angle[i]] - d[:, sm.ref[i]])
        _line(ax, t, err, lw=0.8)
        ax.set_ylabel(label("e", i, "deg"))
        _steady_inset(ax, t, err, _switch(t, d, sm))
    _finish(axs, f"{title}: attitude tracking errors (inset: t >= 2 s, the same unit)", at=_switch(t, d, sm))
    return fig


def _torques(t: np.ndarray, d: np.ndarray, sm: SignalMap, title: str, controller_model: str):
    fig, axs = _three_axes()
    for i, ax in enumerate(axs):
        _line(ax, t, d[:, sm.tau[i]], lw=0.8)
        ax.set_ylabel(label("tau", i, "N.m"))
        _steady_inset(ax, t, d[:, sm.tau[i]], _switch(t, d, sm))
    _finish(axs, f"{title}: control torques (inset: t >= 2 s, the same unit)", at=_switch(t, d, sm))
    return fig


def _theta_hat(t: np.ndarray, d: np.ndarray, sm: SignalMap, title: str, controller_model: str):
    if not (sm.theta_hat and sm.theta_true and np.any(d[:, sm.theta_hat])):
        return None
    fig, axs = _three_axes()
    for i, ax in enumerate(axs):
        _line(ax, t, d[:, sm.theta_true[i]], "k-", lw=1.6, label=label("theta_true", i))
        _line(ax, t, d[:, sm.theta_hat[i]], "--", color="tab:orange", lw=1.1, label=label("theta_hat", i))
        ax.set_ylabel(rf"$\theta_{VEC[i]}$ [1]")
    _finish(axs, f"{title}: parameter estimates", legend=True, at=_switch(t, d, sm))
    return fig


def _g1_hat(t: np.ndarray, d: np.ndarray, sm: SignalMap, title: str, controller_model: str):
    truth = lumped_truth(d, sm, controller_model)
    if truth is None or not sm.g1_hat:
        return None
    what = "Dw = G1 + G2" if CONTROLLERS[controller_model].lumped_truth == DW else "G1"
    fig, axs = _three_axes()
    for i, ax in enumerate(axs):
        _line(ax, t, truth[:, i], "k-", lw=1.4, label=f"true {what}" + (f" ({label('G1_true', i)})" if what == "G1" else ""))
        _line(ax, t, d[:, sm.g1_hat[i]], "--", color="tab:orange", lw=0.9, label=f"estimate ({label('G1_hat', i)})")
        lim = np.percentile(np.abs(truth[t >= 1.0, i]), 99.5) * 1.5 if (t >= 1.0).any() else None
        if lim:
            ax.set_ylim(-lim, lim)
        ax.set_ylabel(f"{what.split(' ')[0]}, {VEC[i]} " + r"[rad/s$^2$]")
    _finish(axs, f"{title}: lumped-term estimate vs truth (y axis clipped to t >= 1 s)", legend=True, at=_switch(t, d, sm))
    return fig


def warm(controller_model: str = "") -> None:
    """Lay out once, unseen, what the run figures draw: the fonts, the mathtext parser, each label's layout and the
    axes with their ticks are then ready in this process and in the processes it forks (figures_in_two), which would
    each pay for them with their first figure. The writer's helper calls it while the run goes on (cosim.sink: a
    preloaded module's warm()). Each figure is made by its own function from a made-up record with every signal (the
    lumped-term figure as `controller_model` draws it, or once for each kind of lumped truth), and its labels, titles
    and legends are laid out on the renderer the run figures are then drawn with (the spare figure's, `_done_with`),
    where their mathtext stays parsed; nothing is rasterised. The record ends before 2 s: no steady-state insets,
    which each figure makes anew."""
    rows = 64
    t = np.linspace(0.0, 1.9, rows)
    data = np.random.default_rng(0).standard_normal((rows, 21))  # angle, ref, tau, theta_hat, theta_true, G1 hat, true
    data[rows // 2 :, 12:15] += 1.0  # an inertia switch: its marker and label
    sm = SignalMap(*(list(range(3 * k, 3 * k + 3)) for k in range(7)))
    kinds = {c.lumped_truth: name for name, c in CONTROLLERS.items() if c.lumped_truth}
    first, *others = [controller_model] if controller_model in CONTROLLERS else kinds.values()
    with _collector_off(), plt.rc_context(FIXED_TITLES):
        for draw, model in [(draw, first) for draw in FIGURES.values()] + [(_g1_hat, model) for model in others]:
            _lay_out(draw(t, data, sm, "warm", model))


def _lay_out(fig) -> None:
    """warm()'s part for one figure (None: nothing to lay out)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    if fig is None:
        return
    legends_outside(fig)
    fig.set_dpi(DPI)
    renderer = (fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)).get_renderer()
    for ax in fig.run_axes:
        legend = ax.get_legend()
        for text in [ax.title, ax.xaxis.label, ax.yaxis.label, *ax.texts, *(legend.get_texts() if legend else [])]:
            if text.get_text():
                text.get_window_extent(renderer)
        for axis in (ax.xaxis, ax.yaxis):  # the ticks a drawing makes, made once here for both figure processes
            axis.get_major_ticks(len(axis.get_majorticklocs()))
    _done_with(fig, reuse=True)


# The figures, in order; each draws one or returns None when the run has nothing to show for it.
FIGURES = {
    "tracking.png": _tracking,
    "errors.png": _errors,
    "torques.png": _torques,
    "theta_hat.png": _theta_hat,
    "G1_hat.png": _g1_hat,
}
