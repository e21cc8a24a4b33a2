"""In CI (QUADCOSIM_CI=1) a skipped test fails, unless its reason is one no install step can fix (conftest.py): a lost
install step shows as a failure instead of a test that silently stops running."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("ci", [False, True])
def test_a_skip_for_a_missing_package_fails_only_in_ci(ci):
    env = {k: v for k, v in os.environ.items() if k != "QUADCOSIM_CI"} | ({"QUADCOSIM_CI": "1"} if ci else {})
    run = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "no:xdist", "-rA", "tests/ci_skip_probe.py"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    out = run.stdout
    if ci:
        assert run.returncode == 1, out
        assert "1 failed, 1 skipped" in out and "skipped under QUADCOSIM_CI=1" in out and "quadcosim_no_such_package" in out
    else:
        assert run.returncode == 0 and "2 skipped" in out, out
