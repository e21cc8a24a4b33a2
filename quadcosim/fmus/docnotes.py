"""What the documentation page of every FMU (Python and native) says beyond its own model: the paper it implements,
the reference trajectory it assumes, and the project's design notes it cites, carried inline so that the page is
readable with the FMU alone."""

from __future__ import annotations

import html
import re
from pathlib import Path

from .catalog import PROJECT, ROOT

PAPER_TITLE = "Adaptive Control With Unknown System Dynamics Estimator for Quadrotor Attitude Tracking"
# A reference to the design notes in a core's documentation: "docs/design.md section 3", "(docs/design.md)".
DESIGN_REF = re.compile(r"docs/design\.md,? section (\d)")
_DESIGN_BARE = re.compile(r"docs/design\.md")


def design_notes(root: Path = ROOT) -> str | None:
    """The project's design decisions (docs/design.md of the sources, else of the project folder), or None."""
    for path in (root / "docs" / "design.md", PROJECT / "docs" / "design.md"):
        if path.is_file():
            return path.read_text(encoding="utf-8")
    return None


def cite(text: str) -> str:
    """`text` with its references to docs/design.md turned into references to the design notes the page carries."""
    return _DESIGN_BARE.sub("the design notes below", DESIGN_REF.sub(r"design note \1 below", text))


def paper_paragraph() -> str:
    """The page's paragraph naming the paper and the reference trajectory the paper does not state (HTML)."""
    return (
        f"<p>Part of quadcosim, the reference implementation of <em>{html.escape(PAPER_TITLE)}</em> as FMI "
        "co-simulation components (equation numbers (n) below are the paper's; the reference trajectory 0.2 sin(0.5 t) "
        "rad of the paper scenario is an assumption: the paper does not state it).</p>"
    )


def design_section(root: Path = ROOT) -> str:
    """The page's design notes section (HTML), empty when the notes are not found."""
    notes = design_notes(root)
    if not notes:
        return ""
    return (
        "<h2>Design notes</h2><p>What the paper leaves open or states inconsistently, and what this FMU does there "
        "(the sections the equations above cite as design notes; the notes name files of the quadcosim source repository, "
        "which this FMU carries only where the equations above say so).</p><pre>" + html.escape(notes) + "</pre>"
    )


def equation_section(doc: str, where: str) -> str:
    """One equation section (HTML): the documentation's first line as the heading, the file inside the FMU that
    implements it, and the rest of the text, its design references pointing to the notes the page carries."""
    title, _, body = doc.strip().partition("\n")
    return (
        f"<h3>{html.escape(cite(title))}</h3><p>Implemented in <code>{html.escape(where)}</code> inside this FMU.</p>"
        f"<pre>{html.escape(cite(body).strip())}</pre>"
    )
