"""docs/embedded.md's figures are generated (quadcosim.fmus.embedded.figures): every table of sizes, instructions and
stack is the rendering of docs/embedded-figures.json, the record of the build's measurements, and the record covers
every controller of the registry and every target (a controller added without its measurements fails here)."""

from __future__ import annotations

import json

from fmu_src.control.controllers import CONTROLLERS
from quadcosim.fmus.embedded import figures
from quadcosim.fmus.embedded.targets import TARGETS


def record() -> dict:
    return json.loads(figures.RECORD.read_text(encoding="utf-8"))


def test_every_figure_of_the_page_is_the_rendering_of_the_record() -> None:
    """Rendering docs/embedded-figures.json into docs/embedded.md changes nothing, and the page has every region."""
    page = figures.PAGE.read_text(encoding="utf-8")
    assert figures.render(page, record()) == page
    assert {m["name"] for m in figures.REGION.finditer(page)} == set(figures.RENDER)


def test_the_record_covers_every_controller_and_target() -> None:
    """The record measured every controller of the registry on every target in the sections every build measures
    (sizes, stack, library sizes), and holds in the emulated runs' sections (instructions, memory, float32) exactly the
    controllers its `sections` state, each section with the commit it was measured at."""
    r = record()
    assert [(c["model"], c["key"]) for c in r["controllers"]] == [(m, k.key) for m, k in CONTROLLERS.items()]
    assert set(r["sections"]) == set(figures.SECTIONS)
    assert all(len(s["commit"]) == 40 for s in r["sections"].values()), r["sections"]
    for section in ("sizes", "stack", "library_sizes"):
        assert r["sections"][section]["controllers"] == list(CONTROLLERS), section
    for t, tgt in TARGETS.items():
        assert set(CONTROLLERS) <= set(r["sizes"][t])
        for real in ("double", "float32"):
            assert set(r["bounds"]["targets"][t][real]) == set(r["sections"]["bounds"]["controllers"]), (t, real)
            assert {k.key for k in CONTROLLERS.values()} == set(r["stack"][t][real]), (t, real)
        if tgt.bare_metal:
            assert set(r["library_sizes"][t]["double"]) == {k.key for k in CONTROLLERS.values()}
    assert set(r["float32"]) == set(r["sections"]["float32"]["controllers"])
    assert {"AdaptiveUSDEController", "USDEController", "ESOController", "RBFNNController"} <= set(
        r["sections"]["bounds"]["controllers"]
    ), "the page's aim and the paper's cost claim need these controllers' bounds"
