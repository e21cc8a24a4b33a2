"""`quadcosim build [MODEL ...]`: the same as `python build_fmu.py`."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import BuildError, UsageError
from ..fmus.catalog import FMU_DIR, MODELS


def add_parser(sub) -> None:
    p = sub.add_parser("build", help="build the FMUs into build/fmus (or --out)")
    p.add_argument("models", nargs="*", metavar="MODEL", help=f"default: all of {', '.join(MODELS)}")
    p.add_argument("--out", type=Path, default=FMU_DIR)
    p.set_defaults(handler=handle)


def handle(args) -> int:
    from ..fmus.python import build_one

    unknown = [m for m in args.models if m not in MODELS]
    if unknown:
        raise UsageError(f"unknown FMU(s) {', '.join(unknown)}; known: {', '.join(MODELS)}")
    failed = 0
    for model in args.models or list(MODELS):
        try:
            built = build_one(model, args.out)
            print(f"built {built.path}  (identity {built.identity}, fmpy validate: 0 problems)")
        except BuildError as exc:
            print(f"FAILED {exc}", file=sys.stderr)
            failed += 1
    return 1 if failed else 0
