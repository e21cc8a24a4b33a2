"""Every code block of the README and of docs/ runs (or is marked as not run, with the reason); the README's loop
example works for every controller FMU from a folder outside the project."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest

from fmu_src.control.controllers import CONTROLLERS

ROOT = Path(__file__).resolve().parent.parent
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
# Fence languages that run; `text` is output, a diagram or an equation, never a program.
RUNNABLE = {"python", "bash", "sh", "toml", "json"}
NOT_RUN = re.compile(r"<!--\s*not run:\s*(.*?)\s*-->")
FENCE = re.compile(r"^(```|~~~)\s*([\w+-]*)\s*$")
# What the blocks find in their working folder: the project's data, and the session's FMUs as build/.
LINKED = ("scenarios", "examples", "tests", "native")

pytestmark = pytest.mark.integration


@dataclass
class Block:
    """One fenced code block: where it is, its language, its text, and the reason it is not run (if marked so)."""

    file: Path
    line: int
    lang: str
    code: str
    not_run: str | None

    def __str__(self) -> str:
        return f"{self.file.relative_to(ROOT)}:{self.line} ({self.lang or 'no language'})"


def blocks(path: Path) -> list[Block]:
    """The fenced code blocks of a Markdown file, in order."""
    lines = path.read_text(encoding="utf-8").splitlines()
    out, i = [], 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        start, fence, lang = i, m.group(1), m.group(2).lower()
        i += 1
        body = []
        while i < len(lines) and not lines[i].startswith(fence):
            body.append(lines[i])
            i += 1
        marker = NOT_RUN.search(lines[start - 1]) if start > 0 else None
        out.append(Block(path, start + 1, lang, "\n".join(body) + "\n", marker.group(1) if marker else None))
        i += 1
    return out


def indented_blocks(path: Path) -> list[int]:
    """Lines that open a Markdown indented code block (four spaces after a paragraph break, outside a list or fence)."""
    lines = path.read_text(encoding="utf-8").splitlines()
    found, fenced, previous = [], False, ""
    for n, line in enumerate(lines, 1):
        if FENCE.match(line):
            fenced = not fenced
        elif not fenced and line.startswith("    ") and line.strip() and not previous.strip():
            before = next((ln for ln in reversed(lines[: n - 2]) if ln.strip()), "")
            if not re.match(r"\s*([-*]|\d+\.)\s", before) and not before.startswith("  "):
                found.append(n)
        previous = line
    return found


ALL = [b for f in DOCS for b in blocks(f)]


def test_every_code_block_is_fenced_with_a_language_and_runs_or_says_why_not() -> None:
    """Each code block is fenced (no indented blocks), names its language, and is runnable or marked
    `<!-- not run: reason -->` with a reason; `text` blocks (output, diagrams, equations) are not programs."""
    assert [f"{f.relative_to(ROOT)}:{n}" for f in DOCS for n in indented_blocks(f)] == []
    assert [str(b) for b in ALL if not b.lang] == []
    assert [str(b) for b in ALL if b.lang not in RUNNABLE | {"text"} and not b.not_run] == []
    assert [str(b) for b in ALL if b.not_run is not None and len(b.not_run) < 10] == []


@pytest.fixture(scope="module")
def project(fmu_dir: Path, native_dir: Path, tmp_path_factory) -> Path:
    """A working folder laid out like the project: its data linked in, the session's FMUs as build/."""
    where = tmp_path_factory.mktemp("docs_project")
    for name in LINKED:
        (where / name).symlink_to(ROOT / name)
    (where / "build").mkdir()
    (where / "build" / "fmus").symlink_to(fmu_dir)
    (where / "build" / "fmus-native").symlink_to(native_dir)
    (where / "results").mkdir()
    return where


def environment(fmu_dir: Path, native_dir: Path) -> dict[str, str]:
    """The blocks' environment: this venv's commands first, the session's FMUs, no display."""
    return {
        **os.environ,
        "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}",
        "QUADCOSIM_FMU_DIR": str(fmu_dir),
        "QUADCOSIM_NATIVE_DIR": str(native_dir),
        "MPLBACKEND": "Agg",
        "PYTHONWARNINGS": "error::quadcosim.errors.FmuFallback",  # the native FMUs are built: no fallback
    }


def run_block(block: Block, cwd: Path, env: dict[str, str]) -> None:
    """Run one block in `cwd` (Python and shell in a subprocess; TOML parsed, a scenario checked; JSON parsed)."""
    if block.lang == "json":
        json.loads(block.code)
        return
    if block.lang == "toml":
        data = tomllib.loads(block.code)
        if "components" in data:  # a scenario: checked against the FMUs
            from quadcosim.cosim import scenario as S

            S.parse(data, f"{block}", Path(env["QUADCOSIM_NATIVE_DIR"]) / "fmi2")
        elif "sweep" in data:  # a sweep file, as if it were in scenarios/sweeps/
            from quadcosim.sweeps import parse as SW

            SW.parse(data, cwd / "scenarios" / "sweeps" / "doc.toml", Path(env["QUADCOSIM_NATIVE_DIR"]) / "fmi2")
        return
    if block.lang == "python":
        cmd = [sys.executable, "-c", block.code]
    else:
        cmd = ["bash", "-euo", "pipefail", "-c", block.code]
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"{block} failed ({proc.returncode}):\n{block.code}\n--- stderr:\n{proc.stderr[-3000:]}"


def runnable(doc: Path) -> list[Block]:
    """The blocks of a page that run (a runnable language, not marked `not run`), in the page's order."""
    return [b for b in blocks(doc) if b.lang in RUNNABLE and b.not_run is None]


# Only the pages that have a runnable block: a page of prose and output alone has nothing to run (and no skip).
RUN_DOCS = [d for d in DOCS if runnable(d)]


@pytest.mark.parametrize("doc", RUN_DOCS, ids=[str(d.relative_to(ROOT)) for d in RUN_DOCS])
def test_code_blocks_of_a_page_run_in_order(doc: Path, project: Path, fmu_dir: Path, native_dir: Path) -> None:
    """Every runnable block of a page runs without error, in the page's order, in one working folder laid out
    like the project (a later block may read what an earlier one wrote)."""
    todo = runnable(doc)
    env = environment(fmu_dir, native_dir)
    for block in todo:
        run_block(block, project, env)


def test_the_quick_start_makes_the_figure_it_names(project: Path, fmu_dir: Path, native_dir: Path) -> None:
    """The README's quick start (its first two lines install and build, as the session did): its last line, run in a
    folder laid out like the project, exits 0 and writes the figure the README points to."""
    quick = [b for b in blocks(ROOT / "README.md") if "python build_fmu.py" in b.code and "quadcosim run" in b.code]
    assert len(quick) == 1 and quick[0].code.count("\n") == 3, "the quick start is three lines"
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert readme.index(quick[0].code) < readme.index("## In one minute")  # at the top
    last = quick[0].code.strip().splitlines()[-1].split("#")[0]
    proc = subprocess.run(["bash", "-c", last], cwd=project, env=environment(fmu_dir, native_dir), capture_output=True, text=True)
    assert proc.returncode == 0 and (project / "results" / "paper" / "tracking.png").is_file(), proc.stderr


# PX4's gains at its v1.13.3 defaults: its rate loop is slower than its attitude loop on this vehicle (docs/flying.md).
UNTRACKED_AT_DEFAULTS = {"CascadePIDController"}


def readme_loop() -> str:
    """The README's block that drives a controller FMU from a plant loop of the user's own."""
    found = [b.code for b in blocks(ROOT / "README.md") if b.lang == "python" and "FMU2Slave" in b.code]
    assert len(found) == 1
    return found[0]


@pytest.mark.parametrize("model", list(CONTROLLERS))
def test_readme_loop_example_runs_for_every_controller_from_any_folder(
    model: str, fmu_dir: Path, native_dir: Path, tmp_path: Path
) -> None:
    """The README's own-loop example, with its controller replaced by each registered controller (and the parameter it
    sets by the controller's free gain at its default where the law has no k_Omega), runs in an empty folder outside
    the project and tracks the reference to within 0.2 deg per axis after 10 s; PX4's cascade at its published
    defaults runs and does not (docs/flying.md: they do not fly this vehicle)."""
    code = readme_loop().replace("AdaptiveUSDEController", model)
    kind = CONTROLLERS[model]
    if "k_Omega" not in {p.name for p in kind.parameters()}:
        gain = kind.free_gain.name
        code = code.replace('vr["k_Omega"]], [10.0]', f'vr["{gain}"]], [{kind.default(gain)!r}]')
    code += "\nimport math\nprint(max(abs(math.degrees(a - 0.2 * math.sin(0.5 * 10.0))) for a in att))\n"
    env = environment(fmu_dir, native_dir)
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    error = float(proc.stdout.strip().splitlines()[-1])
    assert (error > 0.2) if model in UNTRACKED_AT_DEFAULTS else (error < 0.2), (model, error)


@pytest.mark.parametrize("model", ["QuadrotorPlant", "AttitudeReference", *CONTROLLERS])
def test_python_fmu_documentation_is_readable_with_the_fmu_alone(model: str, fmu_dir: Path) -> None:
    """A Python FMU's documentation/index.html names the paper, points to the files inside the FMU that implement each
    equation (and they are there), carries the design notes (cited by the paper's models), and cites no path of the
    repository."""
    import html
    import zipfile

    with zipfile.ZipFile(fmu_dir / f"{model}.fmu") as z:
        page = z.read("documentation/index.html").decode()
        names = set(z.namelist())
    text = html.unescape(re.sub(r"<[^>]+>", " ", page))
    assert "Adaptive Control With Unknown System Dynamics Estimator for Quadrotor Attitude Tracking" in text
    inside = re.findall(r"Implemented in\s+(resources/\S+\.py)", text)
    assert inside and all(p in names for p in inside)
    # note 3 (the paper's gaps closed) is cited by the paper's models; a law of its own (docs/flying.md) need not
    own_law = model in CONTROLLERS and CONTROLLERS[model].make is None
    assert "Design notes" in text and ("design note 3 below" in text or own_law) or model == "AttitudeReference"
    # before the design notes (which name the repository's files as the notes of the project they are)
    outside = re.sub(r"resources/\S+", "", text.split("Design notes")[0])
    assert not re.findall(r"docs/\w+\.md|(?<![\w/])(?:fmu_src|plant_models)[./]\w+", outside)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("model", ["QuadrotorPlant", "AttitudeReference", *CONTROLLERS])
def test_native_fmu_documentation_is_readable_with_the_fmu_alone(model: str, version: int, native_dir: Path) -> None:
    """A native FMU's documentation/index.html names the paper, points each equation to its C file in sources/ (and the
    file is there), carries the design notes, and names no documentation file of the repository."""
    import html
    import zipfile

    with zipfile.ZipFile(native_dir / f"fmi{version}" / f"{model}.fmu") as z:
        page = z.read("documentation/index.html").decode()
        names = set(z.namelist())
    text = html.unescape(re.sub(r"<[^>]+>", " ", page))
    assert "Adaptive Control With Unknown System Dynamics Estimator for Quadrotor Attitude Tracking" in text
    inside = re.findall(r"Implemented in\s+(sources/\S+\.c)", text)
    assert f"sources/{model}.c" in inside and all(p in names for p in inside), inside
    assert "Design notes" in text and "## 3. The controller" in text
    assert not re.findall(r"docs/\w+\.md", text.split("Design notes")[0])
