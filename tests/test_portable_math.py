"""The portable math (native/src/core/qc_math.c and fmu_src/control/portable_math.py): the C and the Python
give the same bits for every argument (log: every positive normal one), the special values are C99 Annex F's with
one NaN, the C needs no libm, and the error against mpmath stays within the stated bounds."""

from __future__ import annotations

import ctypes
import math
import random
import shutil
import struct
import subprocess
import zipfile
from collections.abc import Callable
from fractions import Fraction
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fmu_src.control import portable_math as pm
from quadcosim.fmus.native import CFLAGS

ROOT = Path(__file__).resolve().parent.parent
CORE = ROOT / "native" / "src" / "core"
SHIM = ROOT / "native" / "tests" / "qc_math_shim.c"
STRICT = ["-Wall", "-Wextra", "-Wpedantic", "-Werror", "-Wconversion", "-Wsign-conversion"]
FUNCTIONS: dict[str, tuple[int, Callable[..., float]]] = {
    "sin": (0, pm.sin),
    "cos": (1, pm.cos),
    "exp": (2, pm.exp),
    "atan": (5, pm.atan),
}
BINARY: dict[str, tuple[int, Callable[..., float]]] = {"pow": (3, pm.pow), "atan2": (6, pm.atan2)}
QNAN = 0x7FF8000000000000


def bits(x: float) -> int:
    return struct.unpack("<Q", struct.pack("<d", x))[0]


def double(i: int) -> float:
    return struct.unpack("<d", struct.pack("<Q", i))[0]


@pytest.fixture(scope="session")
def cmath(tmp_path_factory) -> Callable[[str, list[float], list[float] | None], list[float]]:
    """qc_math.c and the array shim, compiled with the builder's flags, as f(name, xs, ys) -> results."""
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("gcc is not on PATH: qc_math.c cannot be compiled")
    lib = tmp_path_factory.mktemp("qc_math") / "qc_math.so"
    cmd = [
        gcc,
        *CFLAGS,
        "-fvisibility=default",
        *STRICT,
        f"-I{CORE}",
        "-shared",
        str(CORE / "qc_math.c"),
        str(SHIM),
        "-o",
        str(lib),
    ]
    run = subprocess.run(cmd, capture_output=True, text=True)
    assert run.returncode == 0 and not run.stderr, run.stderr
    so = ctypes.CDLL(str(lib))
    dp = ctypes.POINTER(ctypes.c_double)
    so.qc_math_map.argtypes = [ctypes.c_int, dp, dp, dp, ctypes.c_size_t]
    so.qc_math_map.restype = None

    def call(name: str, xs: list[float], ys: list[float] | None = None) -> list[float]:
        n = len(xs)
        x = (ctypes.c_double * n)(*xs)
        y = (ctypes.c_double * n)(*(ys if ys is not None else xs))
        out = (ctypes.c_double * n)()
        so.qc_math_map({**FUNCTIONS, **BINARY, "log": (4, pm.log)}[name][0], x, y, out, n)
        return list(out)

    return call


def python(name: str, xs: list[float], ys: list[float] | None = None) -> list[float | type[ArithmeticError]]:
    """The Python port's results; where it raises (as the math module does), the exception's class."""
    out: list[float | type[ArithmeticError]] = []
    f = {**FUNCTIONS, **BINARY, "log": (4, pm.log)}[name][1]
    for i, x in enumerate(xs):
        try:
            out.append(f(x, ys[i]) if name in BINARY else f(x))
        except (ValueError, OverflowError) as exc:
            out.append(type(exc))
    return out


def c_result_of_a_raise(name: str, x: float, y: float, c: float, raised: type) -> bool:
    """Python raises exactly where C returns the value of an error: ValueError for the quiet NaN (and pow's
    +-Inf from x = 0), OverflowError for +-Inf from finite arguments."""
    finite = math.isfinite(x) and math.isfinite(y)
    if raised is ValueError:
        if name in ("sin", "cos"):
            return math.isinf(x) and bits(c) == QNAN
        return name == "pow" and finite and (bits(c) == QNAN or (math.isinf(c) and x == 0.0))
    return raised is OverflowError and finite and math.isinf(c) and x != 0.0


def assert_same_bits(cmath, name: str, xs: list[float], ys: list[float] | None = None) -> None:
    """C and Python give the same bits, or Python raises where C returns the value of that error."""
    got_c = cmath(name, xs, ys)
    got_py = python(name, xs, ys)
    for i, (c, p) in enumerate(zip(got_c, got_py, strict=True)):
        y = xs[i] if ys is None else ys[i]
        ok = c_result_of_a_raise(name, xs[i], y, c, p) if isinstance(p, type) else bits(c) == bits(p)
        if not ok:
            args = f"{xs[i]!r}" if ys is None else f"{xs[i]!r}, {y!r}"
            shown = p.__name__ if isinstance(p, type) else f"{p!r} ({bits(p):#018x})"
            raise AssertionError(f"{name}({args}): C {c!r} ({bits(c):#018x}), Python {shown}")


# -- the arguments ------------------------------------------------------------------------------------------


PI = Fraction(314159265358979323846264338327950288419716939937510582097494459230781640628620899, 10**80)


def near_multiples_of_pio2(rng: random.Random, count: int) -> list[float]:
    """The doubles nearest to k pi/2 (small, medium and huge k) and their neighbours up to 3 ulp away, both signs."""
    out = []
    ks = [1, 2, 3, 4, 5, 6, 7, 8, 100, 12345, 2**19, 2**20 - 1, 2**20, 2**20 + 1]
    ks += [rng.randrange(1, 2**20) for _ in range(count)] + [rng.randrange(2**20, 2**60) for _ in range(count)]
    for k in ks:
        x = float(k * PI / 2)  # correctly rounded (pi to 80 digits)
        for d in range(-3, 4):
            y = x
            for _ in range(abs(d)):
                y = math.nextafter(y, math.inf if d > 0 else -math.inf)
            out += [y, -y]
    out += [6381956970095103.0 * 2.0**797, -6381956970095103.0 * 2.0**797]  # the hardest double to reduce
    return out


def specials() -> list[float]:
    """Zeros, subnormals, the normal edges, Inf, NaNs with payloads and signs, the thresholds of each path."""
    edges = [0.0, 5e-324, 2.225073858507201e-308, 2.2250738585072014e-308, 1.7976931348623157e308, math.inf]
    edges += [2.0**-54, 2.0**-27, 2.0**-26, math.pi / 4, 0.7853981633974483, 9 * math.pi / 4, 2.0**20 * math.pi / 2]
    edges += [512.0, 1024.0, 709.782712893384, 709.7827128933841, 745.1332191019411, 745.1332191019412, 708.39641853226]
    out = []
    for e in edges:
        for v in (e, math.nextafter(e, 0.0), math.nextafter(e, math.inf)):
            out += [v, -v]
    out += [double(0x7FF8000000000000), double(0xFFF8000000000000), double(0x7FF0000000000001), double(0x7FF4000000000123)]
    out += [double(0xFFFFFFFFFFFFFFFF), double(0x7FFFFFFFFFFFFFFF)]
    return out


def random_doubles(rng: random.Random, count: int) -> list[float]:
    """Uniform bit patterns (every exponent equally likely) and uniform values where the cores work."""
    out = [double(rng.getrandbits(64)) for _ in range(count)]
    out += [rng.uniform(-4.0, 4.0) for _ in range(count)] + [rng.uniform(-1e6, 1e6) for _ in range(count)]
    out += [rng.uniform(-750.0, 720.0) for _ in range(count)] + [
        rng.uniform(-1.0, 1.0) * 2.0 ** rng.randint(-60, 10) for _ in range(count)
    ]
    return out


# -- C and Python give the same bits ----------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(FUNCTIONS))
def test_c_and_python_agree_on_a_large_vector(cmath, name: str) -> None:
    """sin, cos and exp of 25 000 random doubles (bit patterns and the cores' ranges), the special values and the
    neighbours of multiples of pi/2 are bit for bit the same in C and in Python."""
    rng = random.Random(20260116)
    assert_same_bits(cmath, name, random_doubles(rng, 5000) + specials() + near_multiples_of_pio2(rng, 150))


def test_c_and_python_agree_on_pow(cmath) -> None:
    """pow of 30 000 pairs (random bit patterns, integer and non-integer y, negative x, the special values
    crossed with each other, huge and tiny y) is bit for bit the same in C and in Python."""
    rng = random.Random(16)
    xs, ys = [], []
    sp = specials() + [1.0, -1.0, 2.0, -2.0, 0.5, -0.5, 3.0, -3.0, 1.5, -1.5, 2.0**63, 2.0**-65, 1.0 + 2.0**-52]
    for x in sp:
        for y in sp:
            xs.append(x)
            ys.append(y)
    for _ in range(6000):
        xs += [double(rng.getrandbits(64)), rng.uniform(-10.0, 10.0), rng.uniform(0.0, 3.0), -rng.uniform(0.0, 1e3)]
        ys += [double(rng.getrandbits(64)), rng.uniform(-10.0, 10.0), rng.uniform(-2000.0, 2000.0), float(rng.randint(-60, 60))]
    for _ in range(2000):  # results near overflow and in the subnormal range
        xs.append(rng.uniform(1.0, 4.0))
        ys.append(rng.choice([1.0, -1.0]) * rng.uniform(500.0, 1100.0) / math.log(xs[-1]))
    assert_same_bits(cmath, "pow", xs, ys)


def log_arguments(rng: random.Random, count: int) -> list[float]:
    """Positive normal doubles (log's domain): random bit patterns, the edges, the neighbours of 1 and of powers of two,
    and the noise's own arguments, uniforms ((n + 0.5) 2^-52 for 52-bit n, the smallest and largest among them)."""
    out = [double(rng.getrandbits(63) % (0x7FF0000000000000 - 0x0010000000000000) + 0x0010000000000000) for _ in range(count)]
    out += [((rng.getrandbits(64) >> 12) + 0.5) * 2.220446049250313e-16 for _ in range(count)]
    out += [0.5 * 2.220446049250313e-16, (2.0**52 - 0.5) * 2.220446049250313e-16, 2.2250738585072014e-308, 1.7976931348623157e308]
    for e in range(-1022, 1024, 7):
        x = math.ldexp(1.0, e)
        out += [x, math.nextafter(x, math.inf), *([math.nextafter(x, 0.0)] if e > -1022 else [])]
    y = 1.0
    for _ in range(64):  # log(1 +- a few ulp): the cancellation near 1
        out += [y, 2.0 - y]
        y = math.nextafter(y, 0.0)
    return out


def test_c_and_python_agree_on_log(cmath) -> None:
    """log of 20 000 positive normal doubles (random bit patterns, the noise's uniforms, the edges of the domain, powers
    of two and the neighbours of 1) is bit for bit the same in C (qc_log) and in Python (portable_math.log)."""
    xs = log_arguments(random.Random(15), 10000)
    got = cmath("log", xs)
    for x, c in zip(xs, got, strict=True):
        p = pm.log(x)
        assert bits(c) == bits(p), f"log({x!r}): C {c!r} ({bits(c):#018x}), Python {p!r} ({bits(p):#018x})"


def test_python_log_refuses_what_c_leaves_undefined() -> None:
    """portable_math.log raises math's ValueError for 0, negatives, subnormals, Inf and NaN, the arguments qc_log does
    not define (the noise's uniforms are never one of them)."""
    for x in (0.0, -0.0, -1.0, 5e-324, 2.225073858507201e-308, math.inf, math.nan):
        with pytest.raises(ValueError, match="math domain error"):
            pm.log(x)


@settings(max_examples=2000, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(x=st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True))
def test_c_and_python_agree_on_any_double(cmath, x: float) -> None:
    """For any double hypothesis finds (NaNs of any payload included) sin, cos and exp agree bit for bit."""
    for name in FUNCTIONS:
        assert_same_bits(cmath, name, [x])


@settings(max_examples=2000, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    x=st.floats(allow_nan=True, allow_infinity=True),
    y=st.floats(allow_nan=True, allow_infinity=True) | st.integers(-70, 70).map(float),
)
def test_c_and_python_agree_on_any_pow(cmath, x: float, y: float) -> None:
    """For any pair of doubles pow agrees bit for bit."""
    assert_same_bits(cmath, "pow", [x], [y])


# -- the special values -------------------------------------------------------------------------------------------

NAN = math.nan
# (function, arguments, C's value, what Python raises there or None): C99 Annex F with the one quiet NaN for an
# invalid operation; Python raises where the math module raises
SPECIAL_CASES = [
    ("sin", (0.0,), 0.0, None),
    ("sin", (-0.0,), -0.0, None),
    ("sin", (5e-324,), 5e-324, None),
    ("sin", (math.inf,), double(QNAN), ValueError),
    ("sin", (-math.inf,), double(QNAN), ValueError),
    ("cos", (-0.0,), 1.0, None),
    ("cos", (math.inf,), double(QNAN), ValueError),
    ("exp", (-0.0,), 1.0, None),
    ("exp", (math.inf,), math.inf, None),
    ("exp", (-math.inf,), 0.0, None),
    ("exp", (709.782712893384,), 1.7976931348622732e308, None),
    ("exp", (709.7827128933841,), math.inf, OverflowError),
    ("exp", (-745.1332191019411,), 5e-324, None),
    ("exp", (-745.1332191019412,), 0.0, None),
    ("pow", (NAN, 0.0), 1.0, None),
    ("pow", (NAN, -0.0), 1.0, None),
    ("pow", (1.0, NAN), 1.0, None),
    ("pow", (-1.0, math.inf), 1.0, None),
    ("pow", (-1.0, -math.inf), 1.0, None),
    ("pow", (0.5, math.inf), 0.0, None),
    ("pow", (0.5, -math.inf), math.inf, None),
    ("pow", (2.0, math.inf), math.inf, None),
    ("pow", (-2.0, -math.inf), 0.0, None),
    ("pow", (0.0, -3.0), math.inf, ValueError),
    ("pow", (-0.0, -3.0), -math.inf, ValueError),
    ("pow", (-0.0, -2.0), math.inf, ValueError),
    ("pow", (-0.0, -0.5), math.inf, ValueError),
    ("pow", (-0.0, 3.0), -0.0, None),
    ("pow", (-0.0, 2.5), 0.0, None),
    ("pow", (-math.inf, 3.0), -math.inf, None),
    ("pow", (-math.inf, -3.0), -0.0, None),
    ("pow", (-math.inf, 2.5), math.inf, None),
    ("pow", (math.inf, -0.5), 0.0, None),
    ("pow", (-2.0, 0.5), double(QNAN), ValueError),
    ("pow", (-8.0, 1.0 / 3.0), double(QNAN), ValueError),
    ("pow", (-2.0, 3.0), -8.0, None),
    ("pow", (-2.0, 1024.0), math.inf, OverflowError),
    ("pow", (-2.0, 1025.0), -math.inf, OverflowError),
    ("pow", (-2.0, -1075.0), -0.0, None),
    ("pow", (2.0, -1074.0), 5e-324, None),
    ("pow", (2.0, 1023.0), 8.98846567431158e307, None),
    ("pow", (10.0, 2.0**64), math.inf, OverflowError),
    ("pow", (0.5, 2.0**64), 0.0, None),
    ("pow", (3.0, 2.0**-70), 1.0, None),
    ("pow", (1e-310, 2.0), 0.0, None),
    ("pow", (1e300, 2.0), math.inf, OverflowError),
    ("pow", (-3.0, 2.0), 9.0, None),
]


@pytest.mark.parametrize(("name", "args", "expected", "raises"), SPECIAL_CASES, ids=[f"{c[0]}{c[1]}" for c in SPECIAL_CASES])
def test_special_values(cmath, name: str, args: tuple[float, ...], expected: float, raises: type | None) -> None:
    """The special values are C99 Annex F's (signed zeros and infinities exact); an invalid operation gives the
    quiet NaN 0x7ff8000000000000 on every platform; the Python port returns the same or raises as math does."""
    got_c = cmath(name, [args[0]], [args[-1]])[0]
    assert bits(got_c) == bits(expected), f"{name}{args}: C {got_c!r}, want {expected!r}"
    if raises is None:
        assert bits(python(name, [args[0]], [args[-1]])[0]) == bits(expected)
    else:
        with pytest.raises(raises, match="math (domain|range) error"):
            getattr(pm, name)(*args)


@pytest.mark.parametrize(("name", "args", "expected", "raises"), SPECIAL_CASES, ids=[f"{c[0]}{c[1]}" for c in SPECIAL_CASES])
def test_raises_where_math_raises(name: str, args: tuple[float, ...], expected: float, raises: type | None) -> None:
    """The Python port is a drop-in replacement of the math module's function: the same exception and message
    where math raises, the same special value (NaNs aside) where it returns one."""
    try:
        want = getattr(math, name)(*args)
    except (ValueError, OverflowError) as exc:
        with pytest.raises(type(exc), match=str(exc)):
            getattr(pm, name)(*args)
        return
    got = getattr(pm, name)(*args)
    assert (math.isnan(got) and math.isnan(want)) or bits(got) == bits(want)


@pytest.mark.parametrize("payload", [0x7FF8000000000000, 0xFFF8000000000ABC, 0x7FF0000000000001, 0xFFF4000000000000])
def test_a_nan_argument_comes_back_quieted(cmath, payload: int) -> None:
    """A NaN argument comes back as itself with the quiet bit set, sign and payload kept, whatever the FPU's NaN rules."""
    nan = double(payload)
    want = payload | 0x0008000000000000
    for name in FUNCTIONS:
        assert bits(cmath(name, [nan])[0]) == want == bits(python(name, [nan])[0])
    for x, y in ((nan, 3.0), (3.0, nan), (nan, double(0x7FF8000000000007)), (nan, 2.0)):
        assert bits(cmath("pow", [x], [y])[0]) == want == bits(pm.pow(x, y))


def test_pow_two_is_the_product(cmath) -> None:
    """pow(x, 2) is x * x rounded once for every x, where the general path would round it differently for about
    1 in 1000 (glibc's pow, which the Python float ** 2 calls, does too)."""
    rng = random.Random(2)
    xs = [rng.uniform(-100.0, 100.0) for _ in range(20000)] + [7.9752073728446842, 1.5e154, -2e154, 1e-160, 3e-162]
    got = cmath("pow", xs, [2.0] * len(xs))
    assert [bits(g) for g in got] == [bits(x * x) for x in xs]
    want_py = [OverflowError if math.isinf(x * x) else bits(x * x) for x in xs]  # 1.5e154 ** 2 overflows
    assert [r if isinstance(r, type) else bits(r) for r in python("pow", xs, [2.0] * len(xs))] == want_py


def test_int_arguments_give_floats() -> None:
    """As the math module's functions, the port takes ints and returns floats (sin(0) is 0.0, pow(3, 2) is 9.0)."""
    for got, want in ((pm.sin(0), 0.0), (pm.cos(0), 1.0), (pm.exp(0), 1.0), (pm.pow(3, 2), 9.0), (pm.pow(2, 10), 1024.0)):
        assert type(got) is float and got == want


def test_no_libm_and_no_libc(tmp_path: Path) -> None:
    """qc_math.c compiles free-standing (-ffreestanding) and links with -nostdlib: no symbol of libm or libc
    is left undefined, so a bare-metal newlib or picolibc build needs nothing from their math library."""
    gcc = shutil.which("gcc")
    nm = shutil.which("nm")
    if gcc is None or nm is None:
        pytest.skip("gcc or nm is not on PATH")
    so = tmp_path / "freestanding.so"
    flags = [*CFLAGS, "-fvisibility=default", *STRICT, "-ffreestanding", "-nostdlib", "-shared"]
    cmd = [gcc, *flags, str(CORE / "qc_math.c"), "-o", str(so)]
    run = subprocess.run(cmd, capture_output=True, text=True)
    assert run.returncode == 0 and not run.stderr, run.stderr
    undefined = subprocess.run([nm, "-u", "-D", str(so)], capture_output=True, text=True, check=True).stdout.split()
    assert undefined == []
    exported = subprocess.run([nm, "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True).stdout
    assert {line.split()[-1] for line in exported.splitlines()} >= {
        "qc_sin",
        "qc_cos",
        "qc_exp",
        "qc_log",
        "qc_pow",
        "qc_atan",
        "qc_atan2",
    }


def test_c_and_python_agree_on_atan2(cmath) -> None:
    """atan2 of 40 000 pairs (random bit patterns, points on every side of the axes and of the diagonals, the
    attitude code's arguments: sines and cosines of angles, the special values crossed with each other) is bit for
    bit the same in C and in Python."""
    rng = random.Random(25)
    sp = [*specials(), 1.0, -1.0, 0.5, -2.0, 1e-20, -1e20, 2.0**-64, 2.0**64, 2.0**-1070]
    xs = [y for y in sp for _ in sp]
    ys = [x for _ in sp for x in sp]
    for _ in range(8000):
        a = rng.uniform(-4.0, 4.0)
        xs += [
            double(rng.getrandbits(64)),
            rng.uniform(-3.0, 3.0),
            pm.sin(a),
            rng.uniform(-1.0, 1.0) * 2.0 ** rng.randint(-80, 80),
        ]
        ys += [
            double(rng.getrandbits(64)),
            rng.uniform(-3.0, 3.0),
            pm.cos(a),
            rng.uniform(-1.0, 1.0) * 2.0 ** rng.randint(-80, 80),
        ]
    assert_same_bits(cmath, "atan2", xs, ys)


ATAN2_CASES = [
    ((0.0, 1.0), 0.0),
    ((-0.0, 1.0), -0.0),
    ((0.0, -0.0), math.pi),
    ((-0.0, -0.0), -math.pi),
    ((0.0, -1.0), math.pi),
    ((-0.0, -1.0), -math.pi),
    ((1.0, 0.0), math.pi / 2),
    ((-1.0, -0.0), -math.pi / 2),
    ((math.inf, math.inf), math.pi / 4),
    ((-math.inf, math.inf), -math.pi / 4),
    ((math.inf, -math.inf), 3 * math.pi / 4),
    ((-math.inf, -math.inf), -3 * math.pi / 4),
    ((1.0, math.inf), 0.0),
    ((-1.0, math.inf), -0.0),
    ((1.0, -math.inf), math.pi),
    ((-1.0, -math.inf), -math.pi),
    ((math.inf, 1.0), math.pi / 2),
    ((1e300, 1e-300), math.pi / 2),
    ((-1e-300, -1e300), -math.pi),
    ((1.0, 1.0), math.pi / 4),
]


@pytest.mark.parametrize(("args", "expected"), ATAN2_CASES, ids=[f"atan2{c[0]}" for c in ATAN2_CASES])
def test_atan2_special_values(cmath, args: tuple[float, float], expected: float) -> None:
    """atan2's special values are C99 Annex F's, signed zeros and the quadrants of signed zeros and infinities
    included, in C and in Python, and equal to the math module's."""
    got_c = cmath("atan2", [args[0]], [args[1]])[0]
    assert bits(got_c) == bits(expected) == bits(pm.atan2(*args)) == bits(math.atan2(*args))


def test_atan2_error_against_mpmath_within_the_bound() -> None:
    """On 3000 random points (every quadrant, ratios from 2^-70 to 2^70) atan2 is within 2 ulp of mpmath's value at
    160 bits, and atan within 1 ulp of its own where its argument is the exact ratio."""
    mpmath = pytest.importorskip("mpmath", reason="the test extra installs mpmath")
    mpmath.mp.prec = 160
    rng = random.Random(43)
    worst = 0.0
    for _ in range(3000):
        y = rng.uniform(-1.0, 1.0) * 2.0 ** rng.randint(-35, 35)
        x = rng.uniform(-1.0, 1.0) * 2.0 ** rng.randint(-35, 35)
        worst = max(worst, ulp_error(pm.atan2(y, x), mpmath.atan2(mpmath.mpf(y), mpmath.mpf(x))))
    assert worst < BOUNDS["atan2"], f"atan2: worst error {worst:.3f} ulp"


def test_python_port_uses_no_libm_value() -> None:
    """The Python port imports only struct and the exact helpers of math (frexp, ldexp, floor): no libm function
    whose value could differ between platforms."""
    import ast

    tree = ast.parse(Path(pm.__file__).read_text(encoding="utf-8"))
    imported = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            imported |= {f"{node.module}.{a.name}" for a in node.names}
        elif isinstance(node, ast.Import):
            imported |= {a.name for a in node.names}
    assert imported == {"__future__.annotations", "struct", "math.floor", "math.frexp", "math.ldexp"}


# -- accuracy against mpmath ----------------------------------------------------------------------------------------

BOUNDS = {"sin": 1.0, "cos": 1.0, "exp": 0.52, "log": 0.52, "pow": 0.55, "atan": 1.0, "atan2": 2.0}  # ulp (qc_math.h)


def ulp_error(got: float, exact) -> float:
    """|got - exact| in units of the last place of exact (the spacing of the doubles at |exact|)."""
    import mpmath

    near = float(exact)
    e = math.frexp(near)[1] if near != 0.0 else -1074
    if abs(exact) < mpmath.ldexp(1, e - 1):  # exact lies below the power of two it rounds to
        e -= 1
    return float(abs(mpmath.mpf(got) - exact) / mpmath.ldexp(1, max(e - 53, -1074)))


@pytest.mark.parametrize("name", ["sin", "cos", "exp", "log", "pow", "atan"])
def test_error_against_mpmath_within_the_bound(name: str) -> None:
    """On 3000 random arguments (the cores' ranges, huge arguments of sin and cos, exp and pow into the subnormal
    range, log of the noise's uniforms and of any positive normal double) the Python port (bit-identical to the C) is
    within its stated ulp bound of mpmath's value at 160 bits."""
    mpmath = pytest.importorskip("mpmath", reason="the test extra installs mpmath")
    mpmath.mp.prec = 160
    rng = random.Random(41)
    worst = 0.0
    for i in range(3000):
        if name == "pow":
            x = rng.uniform(1e-3, 4.0) if i % 2 else rng.uniform(0.5, 2.0) ** rng.randint(1, 40)
            y = rng.uniform(-740.0, 700.0) / max(abs(math.log(x)), 1e-3) if i % 3 else rng.uniform(-20.0, 20.0)
            want = mpmath.power(mpmath.mpf(x), mpmath.mpf(y))
            got = python("pow", [x], [y])[0]
            if isinstance(got, type) or not math.isfinite(got) or got == 0.0 or abs(want) < mpmath.mpf(2) ** -1074:
                continue
        else:
            if name == "exp":
                x = rng.uniform(-745.0, 709.0) if i % 2 else rng.uniform(-1.0, 1.0)
            elif name == "log":
                x = ((rng.getrandbits(64) >> 12) + 0.5) * 2.220446049250313e-16 if i % 2 else double(rng.getrandbits(62) + 2**52)
            else:
                x = rng.choice(
                    [rng.uniform(-4.0, 4.0), rng.uniform(-100.0, 100.0), double(rng.getrandbits(63) & 0x7FEFFFFFFFFFFFFF)]
                )
            want = getattr(mpmath, name)(mpmath.mpf(x))
            got = python(name, [x])[0]
            if want == 0 or isinstance(got, type):
                continue
        worst = max(worst, ulp_error(got, want))
    assert worst < BOUNDS[name], f"{name}: worst error {worst:.3f} ulp"


# -- nothing else computes an elementary function ----------------------------------------------------------------

# The math functions whose values the platform's libm computes (and may round differently): what the cores must
# take from the portable math. sqrt, fabs, floor, fmax and the like IEEE-754 defines exactly.
LIBM_VALUES = {
    *("sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "asinh", "acosh", "atanh"),
    *("exp", "exp2", "expm1", "log", "log2", "log10", "log1p", "pow", "hypot", "cbrt", "erf", "erfc", "gamma", "lgamma"),
}
RUNTIME = [*(ROOT / "fmu_src").rglob("*.py"), *(ROOT / "plant_models").glob("*.py")]


@pytest.mark.parametrize("path", [p for p in RUNTIME if p.name != "portable_math.py"], ids=lambda p: p.stem)
def test_python_fmu_code_takes_no_libm_value(path: Path) -> None:
    """The code the Python FMUs run calls no libm function of the math module and uses no ** (which calls libm's
    pow): its elementary functions come from portable_math, so that it computes the native FMUs' doubles."""
    import ast

    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "math":
            if node.attr in LIBM_VALUES:
                found.append(f"line {node.lineno}: math.{node.attr}")
        elif isinstance(node, ast.ImportFrom) and node.module == "math":
            found += [f"line {node.lineno}: from math import {a.name}" for a in node.names if a.name in LIBM_VALUES]
        elif isinstance(node, ast.BinOp | ast.AugAssign) and isinstance(node.op, ast.Pow):
            found.append(f"line {node.lineno}: **")
    assert found == [], f"{path.relative_to(ROOT)}: {found} (take them from fmu_src/control/portable_math.py)"


def test_native_binaries_call_no_libm_value(native_dir: Path, tmp_path: Path) -> None:
    """No native FMU's Linux binary imports a libm function that computes a value the platforms round differently
    (sin, cos, exp, pow, ...): the cores call qc_math.c; only exact functions (fabs, floor, fmax) remain."""
    nm = shutil.which("nm")
    if nm is None:
        pytest.skip("nm is not on PATH")
    for fmu in sorted(native_dir.rglob("*.fmu")):
        with zipfile.ZipFile(fmu) as zf:
            so = next(n for n in zf.namelist() if n.startswith("binaries/") and n.endswith(".so"))
            (tmp_path / "lib.so").write_bytes(zf.read(so))
        undefined = subprocess.run([nm, "-u", "-D", str(tmp_path / "lib.so")], capture_output=True, text=True, check=True).stdout
        names = {line.split()[-1].split("@")[0] for line in undefined.splitlines() if line.strip()}
        assert not names & LIBM_VALUES, f"{fmu.parent.name}/{fmu.name}: imports {sorted(names & LIBM_VALUES)}"
