"""What a journal checks in a figure, as far as a program can: legends and the inertia-switch label off the data,
axis labels in one style ("quantity [unit]")."""

from __future__ import annotations

import re

LABEL = re.compile(r".*\S \[[^\[\]]+\]")  # a quantity, then its unit in brackets


def figure_problems(fig) -> list[str]:
    """Every legend that overlaps an axes, every switch label inside its axes or on its title, every axis label
    without a quantity and a bracketed unit."""
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    main = [a for a in fig.axes if a.get_subplotspec() is not None]
    boxes = [a.get_window_extent(r) for a in main]
    out = []
    legends = [a.get_legend() for a in main if a.get_legend() is not None] + list(fig.legends)
    for leg in legends:
        ext = leg.get_window_extent(r)
        if any(ext.overlaps(b) for b in boxes):
            out.append(f"legend {[t.get_text() for t in leg.get_texts()][:2]} lies on an axes")
    for a, box in zip(main, boxes, strict=True):
        for text in a.texts:
            if text.get_text() != "inertia switch":
                continue
            ext = text.get_window_extent(r)
            if ext.y0 < box.y1 - 0.5:
                out.append(f"inertia-switch label inside the axes {a.get_title()!r}")
            if a.get_title() and ext.overlaps(a.title.get_window_extent(r)):
                out.append(f"inertia-switch label on the title {a.get_title()!r}")
        for kind, lab in (("x", a.get_xlabel()), ("y", a.get_ylabel())):
            if lab and not LABEL.fullmatch(lab.splitlines()[0]):  # a second line may name the time-series column
                out.append(f"{kind} label {lab!r}: not 'quantity [unit]'")
    return out
