"""Shared fixtures: the FMUs built once per test session into a temporary folder."""

from __future__ import annotations

from pathlib import Path

import pytest

from quadcosim.fmus.catalog import MODELS
from quadcosim.fmus.python import build_one


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory) -> Path:
    """All seven FMUs, freshly built and validated, in a session-wide temporary folder."""
    out = tmp_path_factory.mktemp("fmus")
    for model in MODELS:
        build_one(model, out)
    return out
