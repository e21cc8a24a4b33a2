"""quadcosim: co-simulation bench of the adaptive-USDE quadrotor attitude controller (see docs/architecture.md)."""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("quadcosim")
except PackageNotFoundError:  # a source checkout that was never installed
    __version__ = "0.1.0"
