"""The rest of a run as lean as the simulation: a `quadcosim run` imports only what it uses (no plotting library in the
main process, no package metadata), asks git once per command (the processes it starts are told), and the npz
writer's memory stays flat (tests/test_formats.py)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from quadcosim.cosim import provenance

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "scenarios" / "paper.toml"
HEAVY = ("matplotlib", "scipy", "tqdm", "dask", "distributed", "pythonfmu", "PIL", "pandas")


@pytest.mark.integration
@pytest.mark.parametrize("figures", [False, True])
def test_a_run_imports_no_plotting_and_no_metadata_in_its_process(native_dir, tmp_path, figures):
    """`quadcosim run` over native FMUs loads none of matplotlib, scipy, tqdm, dask, pythonfmu or importlib.metadata
    in its own process, with or without figures (the figures are drawn by its forked helper)."""
    short = tmp_path / "short.toml"
    short.write_text(PAPER.read_text(encoding="utf-8").replace("stop = 80.0", "stop = 0.5"), encoding="utf-8")
    args = ["run", str(short), "--fmu-dir", str(native_dir / "fmi2"), "--out", str(tmp_path / "out")]
    args += [] if figures else ["--no-plots"]
    code = (
        "import sys\nfrom quadcosim.cli import main\n"
        f"assert main({args!r}) == 0\n"
        f"print(sorted(m for m in sys.modules if m.split('.')[0] in {HEAVY!r} or m == 'importlib.metadata'))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "[]"
    assert (tmp_path / "out" / "tracking.png").is_file() == figures


def test_git_is_asked_once_per_command_and_the_processes_it_starts_are_told(monkeypatch):
    """git_state() runs one `git status` and keeps the answer in the environment: a second call and a child
    process (whose PATH has no git) get the same commit without asking."""
    monkeypatch.setenv(provenance._GIT_ENV, "")  # restored after the test, whatever git_state writes
    monkeypatch.delenv(provenance._GIT_ENV)
    calls = []
    real = subprocess.run

    def counting(cmd, *a, **k):
        calls.append(cmd)
        return real(cmd, *a, **k)

    monkeypatch.setattr(provenance.subprocess, "run", counting)
    first = provenance.git_state()
    assert provenance.git_state() == first and len(calls) == 1
    if first["commit"] is None:
        pytest.skip("not a git checkout")
    assert len(first["commit"]) == 40 and isinstance(first["dirty"], bool)
    code = "import json\nfrom quadcosim.cosim.provenance import git_state\nprint(json.dumps(git_state()))"
    env = dict(os.environ, PATH="/nonexistent")
    child = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60, check=True)
    assert json.loads(child.stdout) == first


def test_git_state_outside_a_repository_is_none(tmp_path, monkeypatch):
    """Where the tree is no git repository, commit and dirty are None (and that answer is kept too)."""
    monkeypatch.setenv(provenance._GIT_ENV, "")
    monkeypatch.delenv(provenance._GIT_ENV)
    assert provenance.git_state(tmp_path) == {"commit": None, "dirty": None}
