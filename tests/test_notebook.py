"""examples/quickstart.ipynb runs top to bottom on a real Jupyter kernel, and is kept in the repository without outputs."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOK = ROOT / "examples" / "quickstart.ipynb"


def test_notebook_is_stored_without_outputs() -> None:
    """Every code cell of the stored notebook has no outputs and no execution count (diffs stay readable)."""
    nb = json.loads(NOTEBOOK.read_text(encoding="utf-8"))
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert code and all(c["outputs"] == [] and c["execution_count"] is None for c in code)


@pytest.mark.integration
def test_notebook_executes_on_a_jupyter_kernel(fmu_dir: Path, native_dir: Path, monkeypatch, tmp_path: Path) -> None:
    """The notebook runs cell by cell on an ipykernel without an error (the session's FMUs found through the
    environment), draws its figures, and prints the steady-window RMSE of the paper scenario below 0.01 deg."""
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    monkeypatch.setenv("QUADCOSIM_FMU_DIR", str(fmu_dir))
    monkeypatch.setenv("QUADCOSIM_NATIVE_DIR", str(native_dir))
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbclient.NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute(
        env=dict(os.environ)
    )
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    images = [o for o in outputs if o.output_type == "display_data" and "image/png" in o.get("data", {})]
    assert len(images) >= 2
    text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    assert "2-40 s: RMSE [deg]" in text and "worst-axis RMSE 2-20 s" in text
    rmse = [float(v) for line in text.splitlines() if "s: RMSE [deg]" in line for v in line.split("'")[3::4]]
    assert rmse and max(rmse) < 0.01, text
