"""The `quadcosim` command line: one subcommand per job; user mistakes give one message and exit status 2."""

from __future__ import annotations

import argparse
import importlib
import sys

from .errors import USER_ERRORS

# Subcommand name -> module that defines `add_parser(subparsers)`; each module's handler returns an exit code.
COMMANDS = {
    "build": "quadcosim.commands.build",
    "run": "quadcosim.commands.run",
    "sweep": "quadcosim.commands.sweep",
    "export-ssp": "quadcosim.commands.export_ssp",
    "reproduce": "quadcosim.commands.reproduce",
    "bench": "quadcosim.commands.bench",
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="quadcosim", description="Adaptive-USDE quadrotor attitude control: FMUs and co-simulation bench"
    )
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in COMMANDS.values():
        importlib.import_module(module).add_parser(sub)
    args = ap.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except USER_ERRORS as exc:
        print(f"quadcosim {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"quadcosim {args.command}: interrupted; no partial result file was left behind", file=sys.stderr)
        return 130


if __name__ == "__main__":
    # `python -m quadcosim.cli` runs this file as __main__: use the package's module so that the exception
    # classes the subcommands raise are the ones main() catches.
    from quadcosim.cli import main as _main

    sys.exit(_main())
