"""The `quadcosim` command line: one subcommand per job; every error a user can cause is one line
`quadcosim <command>: error: <message>`: exit status 2 for a mistake, 1 for a failed run, 130 for an interrupt."""

from __future__ import annotations

import argparse
import contextlib
import gc
import importlib
import os
import signal
import sys
import threading
import warnings
from collections.abc import Iterator

from .errors import RUN_ERRORS, USER_ERRORS, FmuFallback, Interrupted, abbreviate

# Subcommand name -> module that defines `add_parser(subparsers)`; each module's handler returns an exit code.
COMMANDS = {
    "build": "quadcosim.commands.build",
    "run": "quadcosim.commands.run",
    "sweep": "quadcosim.commands.sweep",
    "export-ssp": "quadcosim.commands.export_ssp",
    "reproduce": "quadcosim.commands.reproduce",
    "bench": "quadcosim.commands.bench",
    "compare": "quadcosim.commands.compare",
    "robustness": "quadcosim.commands.robustness",
    "margins": "quadcosim.commands.margins",
}


EXAMPLES = """examples:
  python build_fmu.py                          # build the FMUs first (a few minutes)
  quadcosim run paper                          # the paper's scenario: results/paper/ (figures in it)
  quadcosim run paper --set controller.Gamma=5 --stop 10
  quadcosim reproduce                          # the whole study: results/reproduce/report.html
  quadcosim sweep monte_carlo                  # a Monte Carlo sweep on Dask (pip install 'quadcosim[dist]')
  quadcosim compare MyController.fmu --quick   # your controller FMU beside the built-in ones (needs Dask)
  quadcosim COMMAND --help                     # the options of one command"""


def _sigterm_as_interrupt() -> None:
    """SIGTERM and SIGHUP (the terminal closed) stop a command as Ctrl-C does (clean-up runs, temporaries are removed),
    unless they are ignored."""
    if threading.current_thread() is not threading.main_thread():
        return
    for signum in (signal.SIGTERM, signal.SIGHUP):
        if signal.getsignal(signum) is signal.SIG_DFL:
            signal.signal(signum, signal.default_int_handler)


class _Version(argparse.Action):
    """--version: the installed version, looked up only when asked for."""

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        import quadcosim

        print(f"quadcosim {quadcosim.__version__}")
        parser.exit()


def _one_line(exc: BaseException) -> str:
    """The exception's text on one line, long values abbreviated (errors.abbreviate)."""
    lines = [ln for ln in str(exc).splitlines() if ln.strip()]
    return abbreviate(" ".join(ln.strip() for ln in lines)) if lines else type(exc).__name__


def _notes_as_one_line(name: str) -> None:
    """The FMU fallback note (native FMUs not built) as one line `quadcosim <command>: note: ...`, once."""
    show = warnings.showwarning

    def showwarning(message, category, filename, lineno, file=None, line=None) -> None:
        if issubclass(category, FmuFallback):
            print(f"{name}: note: {message}", file=sys.stderr, flush=True)
        else:
            show(message, category, filename, lineno, file, line)

    warnings.showwarning = showwarning
    warnings.simplefilter("once", FmuFallback)


@contextlib.contextmanager
def _no_collection(freeze: bool) -> Iterator[None]:
    """No cyclic garbage collection inside, and with `freeze` every object then alive moved out of the collector's
    reach (gc.freeze; only in the process of one command: a caller's garbage would be frozen too). The commands'
    imports (numpy, FMPy, the registry's dataclasses) build objects that live as long as the process; collecting
    while they are built, and walking them in every later full collection, cost 25-40 ms of a command's start at
    load 3 for nothing freed. The collector's own state is restored after."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if freeze:
            gc.freeze()
        if enabled:
            gc.enable()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="quadcosim",
        description="Adaptive-USDE quadrotor attitude control: FMUs and co-simulation bench",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("--version", action=_Version, nargs=0, help="print the version and exit")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")
    with _no_collection(freeze=argv is None):
        for module in COMMANDS.values():
            importlib.import_module(module).add_parser(sub)
    args = ap.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)  # for a command that runs itself again in a child
    _sigterm_as_interrupt()
    name = f"quadcosim {args.command}"
    _notes_as_one_line(name)
    code = _dispatch(args, name)
    if os.environ.get("QUADCOSIM_IN_CHILD"):  # the child of a command (sweeps.isolation.command_in_child)
        from .sweeps.isolation import note_exit_status

        note_exit_status(code)
    if code == 130 and argv is None:
        _leave_now(code)
    return code


def _leave_now(code: int) -> None:
    """After an interrupt, as the program itself (not when called with arguments, as a test or a script does): run the
    exit handlers (the clean-ups: unpacked FMUs, child processes) and leave without the interpreter's teardown of every
    module and object, which takes seconds of a loaded machine's CPU after a study: a stop is prompt."""
    import atexit

    atexit._run_exitfuncs()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def _dispatch(args: argparse.Namespace, name: str) -> int:
    """The command's exit status: its handler's, or that of the one-line message of what it raised."""
    try:
        return int(args.handler(args) or 0)
    except USER_ERRORS as exc:
        print(f"{name}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except RUN_ERRORS as exc:
        print(f"{name}: error: {_one_line(exc)}", file=sys.stderr)
        return 1
    except Interrupted as exc:
        print(f"{name}: interrupted: {_one_line(exc)}", file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        left = {"run": "; the result folder holds the previous complete run or nothing (docs/results.md)"}
        print(f"{name}: interrupted{left.get(args.command, '')}", file=sys.stderr)
        return 130
    except MemoryError:
        print(f"{name}: error: out of memory", file=sys.stderr)
        return 1
    except OSError as exc:  # the file system refused something the checks could not foresee
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        print(f"{name}: error: {exc.strerror or _one_line(exc)}{where}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    # `python -m quadcosim.cli` runs this file as __main__: use the package's module so that the exception
    # classes the subcommands raise are the ones main() catches.
    from quadcosim.cli import main as _main

    sys.exit(_main())
