"""The native FMUs compute the same doubles on every platform they carry a binary for.

One C host (tests/c_host/platform_loop.c) runs the closed loop (plant, reference and a controller: 5 s of
the paper scenario with the inertia switch moved to 2.5 s) over the Linux x86_64 binaries natively, the
Windows x86_64 ones under wine and the aarch64 Linux ones under qemu-user, FMI 2 and FMI 3, and every
signal of every row equals our master over the Python FMUs bit for bit.

Outside CI, a platform whose runner or compiler is missing (wine; qemu-aarch64 and Debian's aarch64 C
library; zig) is skipped with the reason; in CI (.ci/run installs them and sets QUADCOSIM_CI=1) nothing
skips.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from quadcosim.cosim import scenario as S
from quadcosim.fmus.native import build_native, fmi_headers_dir, zig_cc

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parent.parent
HOST = ROOT / "tests" / "c_host" / "platform_loop.c"
CI = os.environ.get("QUADCOSIM_CI") == "1"
STOP = 5.0
T_SWITCH = 2.5  # the inertia switch inside the run
# the paper's controller (backstepping, USDE, adaptive law: sin, cos, exp), the RBF network (exp, x^2), the ESO
CONTROLLERS = ("AdaptiveUSDEController", "RBFNNController", "ESOController")
MODELS = ("QuadrotorPlant", "AttitudeReference", *CONTROLLERS)
ROLE_ORDER = {"controller": 0, "plant": 1, "reference": 2}  # Gauss-Seidel, as the master steps them
AARCH64_SYSROOT = Path("/usr/aarch64-linux-gnu")  # Debian's libc6-arm64-cross: the C library qemu-aarch64 runs with

# (platform label, FMI version, binaries folder, library suffix, host): every binary a native FMU carries that
# something here can run
RUNS = [
    ("linux-x86_64", 2, "linux64", ".so", "native"),
    ("linux-x86_64", 3, "x86_64-linux", ".so", "native"),
    ("windows-x86_64", 2, "win64", ".dll", "wine"),
    ("windows-x86_64", 3, "x86_64-windows", ".dll", "wine"),
    ("linux-aarch64", 3, "aarch64-linux", ".so", "qemu"),
]


def require(ok: bool, why: str) -> None:
    """Skip with the reason outside CI; in CI a missing tool is a failure (.ci/run installs every one)."""
    if not ok:
        if CI:
            pytest.fail(f"{why}: .ci/run should have installed it")
        pytest.skip(why)


@pytest.fixture(scope="module")
def platform_fmus(fmu_dir: Path, tmp_path_factory) -> Path:
    """The native FMUs of MODELS with every cross-built binary (zig): <dir>/fmi2 and <dir>/fmi3."""
    require(zig_cc() is not None, "zig is not installed (pip install ziglang): no binaries for other platforms")
    out = tmp_path_factory.mktemp("platform_fmus")
    for model in MODELS:
        for version in (2, 3):
            build_native(model, version, out / f"fmi{version}", fmu_dir / f"{model}.fmu", validate=False, cross=True)
    return out


@pytest.fixture(scope="module")
def hosts(tmp_path_factory) -> dict[str, list[str]]:
    """platform_loop.c compiled for each host: {host: the command that runs it}."""
    out = tmp_path_factory.mktemp("platform_hosts")
    flags = [
        "-std=c99",
        "-O2",
        "-Wall",
        "-Wextra",
        "-Wpedantic",
        "-Werror",
        "-isystem",
        str(fmi_headers_dir()),
    ]  # (the standard headers: not ours to warn about)
    made: dict[str, list[str]] = {}
    gcc = shutil.which("gcc")
    if gcc is not None:
        subprocess.run([gcc, *flags, str(HOST), "-o", str(out / "loop"), "-ldl"], check=True, capture_output=True, text=True)
        made["native"] = [str(out / "loop")]
    zig = zig_cc()
    if zig is not None:
        for target, exe, libs in (("x86_64-windows-gnu", "loop.exe", []), ("aarch64-linux-gnu.2.17", "loop_aarch64", ["-ldl"])):
            run = subprocess.run(
                [*zig, "-target", target, *flags, str(HOST), "-o", str(out / exe), *libs], capture_output=True, text=True
            )
            assert run.returncode == 0, f"zig cc -target {target}: {run.stderr}"
        made["wine"] = ["wine", str(out / "loop.exe")]
        made["qemu"] = ["qemu-aarch64", "-L", str(AARCH64_SYSROOT), str(out / "loop_aarch64")]
    return made


def runner_missing(host: str) -> str | None:
    """Why `host` cannot run here, or None."""
    if host == "native":
        return None if shutil.which("gcc") else "gcc is not on PATH"
    if host == "wine":
        return None if shutil.which("wine") else "wine is not installed (Debian: apt-get install wine wine64)"
    if shutil.which("qemu-aarch64") is None:
        return "qemu-aarch64 is not installed (Debian: apt-get install qemu-user)"
    if not (AARCH64_SYSROOT / "lib" / "ld-linux-aarch64.so.1").exists():
        return f"no aarch64 C library in {AARCH64_SYSROOT} (Debian: apt-get install libc6-arm64-cross)"
    return None


def scenario(controller: str, fmu_dir: Path) -> S.Scenario:
    """The paper scenario with `controller`, STOP seconds long, the inertia switch at T_SWITCH."""
    sc = S.load(ROOT / "scenarios" / "paper.toml", fmu_dir).with_settings(stop=STOP)
    ctrl = sc.controller
    ctrl.model = controller
    ctrl.fmu = fmu_dir / f"{controller}.fmu"
    sc.role("plant").parameters["t_switch"] = T_SWITCH
    return sc


@pytest.fixture(scope="module")
def python_runs(fmu_dir: Path) -> dict[str, tuple[list[str], np.ndarray]]:
    """Our master over the Python FMUs (the reference implementation): {controller: (columns, rows)}."""
    out = {}
    for controller in CONTROLLERS:
        result = scenario(controller, fmu_dir).master().run(keep=True)
        assert result.error is None, result.error
        out[controller] = ([c.name for c in result.columns], result.data.copy())
    return out


def write_plan(sc: S.Scenario, fmus: Path, version: int, folder: str, suffix: str, work: Path) -> list[str]:
    """The binaries of `folder` next to the plan file of platform_loop.c; the record's column names."""
    real = "Real" if version == 2 else "Float64"
    comps = list(sc.components.values())
    mds = {c.name: read_model_description(str(fmus / f"fmi{version}" / f"{c.model}.fmu")) for c in comps}
    columns: list[str] = []
    first: dict[str, int] = {}
    for c in comps:  # the master's column order: instance by instance, in scenario order
        first[c.name] = len(columns)
        columns += [f"{c.name}.{v.name}" for v in mds[c.name].modelVariables if v.causality == "output" and v.type == real]
    index = {n: j for j, n in enumerate(columns)}
    steps = int(round((sc.stop - sc.start) / sc.step))
    lines = [f"fmi {version} steps {steps} step {sc.step.hex()} start {sc.start.hex()} outputs {len(columns)} fmus {len(comps)}"]
    for c in sorted(comps, key=lambda c: ROLE_ORDER[c.role]):
        md = mds[c.name]
        with zipfile.ZipFile(fmus / f"fmi{version}" / f"{c.model}.fmu") as zf:
            (work / f"{c.model}{suffix}").write_bytes(zf.read(f"binaries/{folder}/{c.model}{suffix}"))
        byname = {v.name: v for v in md.modelVariables}
        outs = [v for v in md.modelVariables if v.causality == "output" and v.type == real]
        conns = [k for k in sc.connections if k.dst.split(".", 1)[0] == c.name]
        params = [f"{byname[name].valueReference} {float(value).hex()}" for name, value in c.parameters.items()]
        token = md.guid if version == 2 else md.instantiationToken
        lines.append(f"fmu ./{c.model}{suffix} {token} {c.name} {first[c.name]} {len(outs)} {int(c.role == 'plant')}")
        lines.append("outvr " + " ".join(str(v.valueReference) for v in outs))
        lines.append(
            f"inputs {len(conns)} " + " ".join(f"{byname[k.dst.split('.', 1)[1]].valueReference} {index[k.src]}" for k in conns)
        )
        lines.append(f"params {len(params)} " + " ".join(params))
    (work / "plan.txt").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return columns


@pytest.mark.parametrize("controller", CONTROLLERS)
@pytest.mark.parametrize(("label", "version", "folder", "suffix", "host"), RUNS, ids=[f"{r[0]}-fmi{r[1]}" for r in RUNS])
def test_closed_loop_equals_the_python_fmus_on_every_platform(
    platform_fmus, hosts, python_runs, fmu_dir, tmp_path, controller, label, version, folder, suffix, host
) -> None:
    """The closed loop over the native binaries of `label` (run natively, under wine or under qemu-user) gives,
    in every signal of every row, the bits our master computes over the Python FMUs."""
    require(runner_missing(host) is None, str(runner_missing(host)))
    require(host in hosts, f"no compiler for the {host} host (zig is not installed)")
    columns = write_plan(scenario(controller, fmu_dir), platform_fmus, version, folder, suffix, tmp_path)
    env = dict(os.environ, WINEDEBUG="-all", WINEDLLOVERRIDES="mscoree,mshtml=")
    env["WINEPREFIX"] = str(tmp_path.parent / "wineprefix")  # one prefix for the module's runs (the first makes it)
    run = subprocess.run(
        [*hosts[host], "plan.txt", "out.bin"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=900
    )
    assert run.returncode == 0, f"{label} FMI {version}: {run.stderr[-2000:]}"
    names, want = python_runs[controller]
    got = np.fromfile(tmp_path / "out.bin", dtype=np.float64).reshape(-1, len(columns))
    want = want[:, [names.index(c) for c in columns]]
    assert got.shape == want.shape == (int(round(STOP / 0.001)), len(columns))
    differ = np.flatnonzero((got.view(np.uint64) != want.view(np.uint64)).any(axis=0))
    assert differ.size == 0, (
        f"{label} FMI {version}, {controller}: {[columns[j] for j in differ]} differ from the Python FMUs, "
        f"by up to {np.max(np.abs(got - want)):.3g}"
    )
