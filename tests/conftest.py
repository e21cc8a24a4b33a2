"""Shared fixtures: the FMUs built once per test session into a temporary folder."""

from __future__ import annotations

from pathlib import Path

import pytest

from quadcosim.fmus.catalog import MODELS
from quadcosim.fmus.native import build_all_native
from quadcosim.fmus.python import build_one


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory) -> Path:
    """All seven FMUs, freshly built and validated, in a session-wide temporary folder."""
    out = tmp_path_factory.mktemp("fmus")
    for model in MODELS:
        build_one(model, out)
    return out


@pytest.fixture(scope="session")
def native_dir(fmu_dir: Path, tmp_path_factory) -> Path:
    """Every native FMU, FMI 2 (`fmi2/`) and FMI 3 (`fmi3/`), built once per session from the session's Python FMUs
    (host binaries only; the cross-built ones are tested on their own)."""
    out = tmp_path_factory.mktemp("fmus-native")
    build_all_native(out, fmu_dir, cross=False)
    return out
