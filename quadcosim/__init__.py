"""quadcosim: co-simulation bench of the adaptive-USDE quadrotor attitude controller (see docs/architecture.md)."""

from __future__ import annotations


def __getattr__(name: str) -> str:
    """`quadcosim.__version__`, read from the installed metadata when first asked for (importlib.metadata costs about
    a tenth of a second of every command's start-up otherwise)."""
    if name != "__version__":
        raise AttributeError(f"module 'quadcosim' has no attribute {name!r}")
    from importlib.metadata import PackageNotFoundError, version

    try:
        found = version("quadcosim")
    except PackageNotFoundError:  # a source checkout that was never installed
        found = "0.1.0"
    globals()["__version__"] = found
    return found
