"""docs/embedded.md's figures are generated (quadcosim.fmus.embedded.figures): every table of sizes, instructions and
stack is the rendering of docs/embedded-figures.json, the record of the build's measurements, and the record covers
every controller of the registry and every target (a controller added without its measurements fails here)."""

from __future__ import annotations

import json

import pytest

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
    """The record measured every controller of the registry on every target in every section (sizes, stack, library
    sizes, and the emulated runs': instructions, memory, float32), each controller's figures with the commit that
    measured them."""
    r = record()
    assert [(c["model"], c["key"]) for c in r["controllers"]] == [(m, k.key) for m, k in CONTROLLERS.items()]
    assert set(r["sections"]) == set(figures.SECTIONS)
    assert all(len(s["commit"]) == 40 for s in r["sections"].values()), r["sections"]
    for section in ("sizes", "stack", "library_sizes", "bounds", "float32"):
        assert r["sections"][section]["controllers"] == list(CONTROLLERS), section
        commits = r["sections"][section]["commits"]
        assert set(commits) == set(CONTROLLERS) and all(len(c) == 40 for c in commits.values()), section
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


def _measured(tmp_path, monkeypatch, bounds: dict, float32: dict) -> None:
    """build/target/ replaced by `tmp_path` holding these bounds.json and cortex-m4f/float32.json."""
    (tmp_path / "cortex-m4f").mkdir()
    (tmp_path / "bounds.json").write_text(json.dumps(bounds))
    (tmp_path / "cortex-m4f" / "float32.json").write_text(json.dumps(float32))
    monkeypatch.setattr(figures, "TARGET_DIR", tmp_path)


def test_recording_some_controllers_keeps_the_others_with_their_commit(tmp_path, monkeypatch) -> None:
    """Recording the bounds and float32 runs of one controller replaces its figures and its commit only: every other
    controller keeps its figures and the commit that measured them, and the page says which commit measured which."""
    old, model = record(), "GeometricController"
    others = [m for m in CONTROLLERS if m != model]
    runs = {t: {real: {model: {"max": -1}} for real in ("double", "float32")} for t in TARGETS}
    bounds = {"source": old["bounds"]["source"], "controllers": [model], "targets": runs}
    _measured(tmp_path, monkeypatch, bounds, {model: {"paper": "new"}})
    new = figures.collect(["bounds", "float32"], old)
    for section in ("bounds", "float32"):
        commits = new["sections"][section]["commits"]
        assert new["sections"][section]["controllers"] == list(CONTROLLERS)
        assert commits[model] == new["sections"][section]["commit"]
        assert {m: commits[m] for m in others} == {m: old["sections"][section]["commits"][m] for m in others}
    for t in TARGETS:
        for real in ("double", "float32"):
            got, was = new["bounds"]["targets"][t][real], old["bounds"]["targets"][t][real]
            assert got[model] == {"max": -1} and {m: got[m] for m in others} == {m: was[m] for m in others}
    assert new["float32"][model] == {"paper": "new"} and all(new["float32"][m] == old["float32"][m] for m in others)
    if commits[model] != old["sections"]["float32"]["commits"][model]:
        assert f"at commit {commits[model][:7]}: {model}." in figures._missing(new, "float32")


def test_bounds_of_other_runs_than_the_records_are_refused_unless_of_every_controller(tmp_path, monkeypatch) -> None:
    """Bounds of some controllers measured over other runs (another number of draws) than the record's are refused
    with one line naming both, since one table would mix two kinds of run."""
    old = record()
    bounds = {"source": "3 s of something else", "controllers": ["INDIController"], "targets": {}}
    _measured(tmp_path, monkeypatch, bounds, {})
    with pytest.raises(SystemExit, match=r"measured other runs \(3 s of something else\) than the record's"):
        figures.collect(["bounds"], old)
