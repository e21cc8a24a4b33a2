"""A process that ran Python FMUs ends without touching freed memory: pythonfmu 0.7's export library clears a static
shared_ptr from a destructor that runs after the C++ static destructors destroyed it (a use-after-free at exit that now
and then aborts the process with "corrupted double-linked list"); the master releases each library's state at
interpreter exit (quadcosim.lifetime.release_pythonfmu_at_exit). Checked under valgrind, which sees every such read."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [
    pytest.mark.integration,
    pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed (.ci/run installs it)"),
]

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = """
import sys
from pathlib import Path
from quadcosim.cosim import scenario as S
from quadcosim.cosim import master
from quadcosim.cosim.runner import run
if sys.argv[2] == "without":
    master.release_pythonfmu_at_exit = lambda library: None
sc = S.load(Path(sys.argv[3]), Path(sys.argv[1])).with_settings(stop=0.002)
assert run(sc, None, plots=False, progress=False).result.error is None
print("ran")
"""


def _under_valgrind(fmu_dir: Path, mode: str, tmp_path: Path) -> str:
    """valgrind's report of a process that runs 2 ms of the paper scenario over the Python FMUs and exits."""
    script = tmp_path / "run.py"
    script.write_text(SCRIPT)
    env = {**os.environ, "PYTHONMALLOC": "malloc"}
    cmd = [
        "valgrind",
        "--error-limit=no",
        sys.executable,
        str(script),
        str(fmu_dir),
        mode,
        str(ROOT / "scenarios" / "paper.toml"),
    ]
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=1800)
    assert done.returncode == 0 and "ran" in done.stdout, done.stderr[-3000:]
    return done.stderr


def test_a_process_that_ran_python_fmus_reads_no_freed_memory_at_exit(fmu_dir: Path, tmp_path: Path) -> None:
    """Without the release, valgrind reports pythonfmu's read of freed memory in finalizePythonInterpreter at exit (the
    defect is there); with it, as the master runs, none."""
    assert "finalizePythonInterpreter" in _under_valgrind(fmu_dir, "without", tmp_path)
    assert "finalizePythonInterpreter" not in _under_valgrind(fmu_dir, "with", tmp_path)
