"""`quadcosim build [MODEL ...] [--kind python|native|all]`: the same as `python build_fmu.py`."""

from __future__ import annotations

import shutil
import sys
from collections.abc import Callable
from pathlib import Path

from ..errors import BuildError, UsageError
from ..fmus.catalog import DEFAULT_KIND, FMU_DIR, FMU_KINDS, MODELS, NATIVE_DIR, NOT_BUILT

KINDS = ("all", "python", "native")


def add_parser(sub) -> None:
    p = sub.add_parser("build", help="build the FMUs: Python into build/fmus, native (C) into build/fmus-native/fmi2 and fmi3")
    add_build_arguments(p)
    p.set_defaults(handler=handle)


def add_build_arguments(p) -> None:
    """The arguments of `quadcosim build` and `python build_fmu.py`."""
    p.add_argument("models", nargs="*", metavar="MODEL", help=f"FMUs to build (default: all of {', '.join(MODELS)})")
    p.add_argument("-o", "--out", type=Path, default=FMU_DIR, help="folder of the Python FMUs (default: build/fmus)")
    p.add_argument(
        "--native-out",
        type=Path,
        default=NATIVE_DIR,
        help="folder of the native FMUs: <DIR>/fmi2/<Model>.fmu and <DIR>/fmi3/<Model>.fmu (default: build/fmus-native)",
    )
    p.add_argument(
        "--kind",
        choices=KINDS,
        default="all",
        help="python: the pythonfmu FMUs; native: the C FMUs (FMI 2 and FMI 3, from the Python FMUs, which must be "
        "built); all (default): both",
    )


def add_fmus_option(p) -> None:
    """--fmus KIND: which implementation of the FMUs a command runs (catalog.FMU_KINDS; overrides scenario.fmus)."""
    p.add_argument(
        "--fmus",
        choices=list(FMU_KINDS),
        help=f"which FMUs: native-fmi2 or native-fmi3 (build/fmus-native/fmi2 or fmi3), python (build/fmus, the "
        f"reference implementation); overrides the scenario's fmus key (default there: {DEFAULT_KIND} once built, "
        "else python); --fmu-dir overrides both",
    )


def build(models: list[str], kind: str, out: Path, native_out: Path, echo: Callable[[str], None] = print) -> int:
    """Build the FMUs of `models` (all if empty) of `kind` (KINDS), one line per FMU; returns the exit status."""
    unknown = [m for m in models if m not in MODELS]
    if unknown:
        raise UsageError(f"unknown FMU(s) {', '.join(unknown)}; known: {', '.join(MODELS)}")
    failed = 0
    chosen = models or list(MODELS)
    if kind in ("all", "python"):
        from ..fmus.python import build_one

        for model in chosen:
            try:
                built = build_one(model, out)
            except BuildError as exc:
                print(f"FAILED {exc}", file=sys.stderr)
                failed += 1
                continue
            echo(f"built {built.path}  (identity {built.identity}, fmpy validate: 0 problems)")
    if kind in ("all", "native") and not _compiler_found(native_out):
        failed += 1
    elif kind in ("all", "native"):
        from ..fmus.native import NativeBuildError, build_native

        (native_out / NOT_BUILT).unlink(missing_ok=True)
        for model in chosen:
            python_fmu = out / f"{model}.fmu"
            if not python_fmu.is_file():
                print(
                    f"FAILED {model} (native): the Python FMU {python_fmu} is missing; build it first (--kind python)",
                    file=sys.stderr,
                )
                failed += 1
                continue
            for version in (2, 3):
                try:
                    path = build_native(model, version, native_out / f"fmi{version}", python_fmu)
                except NativeBuildError as exc:
                    print(f"FAILED {exc}", file=sys.stderr)
                    failed += 1
                    continue
                echo(f"built {path}  (native, FMI {version}.0, fmpy validate: 0 problems)")
    return 1 if failed else 0


def _compiler_found(native_out: Path) -> bool:
    """A C compiler for the native FMUs is on PATH; if not, say so (and what follows) and leave the reason in
    `native_out/NOT_BUILT.txt`, which the commands quote when they fall back to the Python FMUs."""
    if shutil.which("gcc") is not None:
        return True
    reason = "no C compiler (gcc) was found when `python build_fmu.py` ran"
    print(
        f"FAILED native FMUs not built: {reason}; every command will run the Python FMUs (the same results, about "
        "6x slower). Install gcc (Debian: apt-get install gcc), then: python build_fmu.py --kind native",
        file=sys.stderr,
    )
    try:
        native_out.mkdir(parents=True, exist_ok=True)
        (native_out / NOT_BUILT).write_text(reason + "\n", encoding="utf-8")
    except OSError:  # the note is a courtesy; the build's exit status says it already
        pass
    return False


def handle(args) -> int:
    return build(args.models, args.kind, args.out, args.native_out)
