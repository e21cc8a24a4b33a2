"""The exceptions users see; `quadcosim.cli` turns them into one message and an exit status, never a traceback.

Importable from anywhere: it imports nothing of the package.
"""

from __future__ import annotations

from pathlib import Path


class UsageError(Exception):
    """A user mistake on the command line or in an input file (exit status 2)."""


class ScenarioError(ValueError):
    """A scenario or sweep file is wrong; str() is the one message for the user (exit status 2)."""

    def __init__(self, source: str | Path, key: str, message: str) -> None:
        self.source, self.key, self.detail = str(source), key, message
        where = f"{self.source}: {key}: " if key else f"{self.source}: "
        super().__init__(where + message)


class SimulationError(RuntimeError):
    """A co-simulation stopped: an FMU refused a call; the message names it, the call, the time and its log."""

    def __init__(self, message: str, time: float | None = None, instance: str | None = None) -> None:
        super().__init__(message)
        self.time = time
        self.instance = instance


class InitializationError(SimulationError):
    """An FMU refused its parameters at initialization (inside the modelDescription range, refused by the model):
    a mistake in the scenario (exit status 2); the message carries the FMU's log."""


class LibcosimError(SimulationError):
    """libcosim refused the SSP or stopped the run; the message carries libcosim's last error."""


class BuildError(RuntimeError):
    """A build or validation of an FMU failed; the message names the FMU and the reason."""


class RecordError(Exception):
    """A sweep's results folder holds a record this sweep must not append to (exit status 2)."""


class SweepSetupError(Exception):
    """The cluster cannot run this sweep: no dask, unreachable scheduler, FMUs the workers cannot read (exit status 2)."""


class FolderBusy(UsageError):
    """Another live process holds the lock of this result folder (exit status 2); the message names both."""


class ResultWriteError(OSError):
    """The result files could not be written (a full disk, ...); the folder keeps the previous run (exit status 1)."""


class Interrupted(Exception):
    """Ctrl-C, SIGINT or SIGTERM stopped a command; the message says what is left (exit status 130)."""


class FmuFallback(UserWarning):
    """The native FMUs (the default) are not built: the Python FMUs run instead; the message says why and what to do."""


# What the command line reports as a user mistake (exit status 2) rather than a failed run.
USER_ERRORS: tuple[type[Exception], ...] = (UsageError, ScenarioError, RecordError, SweepSetupError, InitializationError)
# What it reports as a failed run (exit status 1), in one line.
RUN_ERRORS: tuple[type[Exception], ...] = (ResultWriteError, SimulationError, BuildError)
