"""Build every FMU (or the ones named) into build/fmus/<ModelName>.fmu, fix up and validate each.

    python build_fmu.py                      # all seven FMUs
    python build_fmu.py QuadrotorPlant ...   # only these
    python build_fmu.py --out DIR

Exits non-zero naming the FMU and the reason when a build or `fmpy validate` fails.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from quadcosim.errors import BuildError  # noqa: E402
from quadcosim.fmus.catalog import FMU_DIR, MODELS  # noqa: E402
from quadcosim.fmus.python import build_one  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("models", nargs="*", metavar="MODEL", help=f"FMUs to build (default: all of {', '.join(MODELS)})")
    ap.add_argument("--out", type=Path, default=FMU_DIR, help="output folder (default: build/fmus)")
    args = ap.parse_args(argv)
    unknown = [m for m in args.models if m not in MODELS]
    if unknown:
        print(f"build_fmu.py: unknown FMU(s) {', '.join(unknown)}; known: {', '.join(MODELS)}", file=sys.stderr)
        return 2
    failed = 0
    for model in args.models or list(MODELS):
        try:
            built = build_one(model, args.out)
        except BuildError as exc:
            print(f"FAILED {exc}", file=sys.stderr)
            failed += 1
            continue
        print(f"built {built.path}  (identity {built.identity}, fmpy validate: 0 problems)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
