"""The kernels' inline sin and cos (trig.h) against glibc's, through numpy.

Two kinds: ``rs3_sin``/``rs3_cos`` (an angle whose sine and cosine are both
used; within 1 ulp of glibc) and ``rs3_lone_sin``/``rs3_lone_cos`` (one of
them; within 2 ulp), each also in float.
"""

import ctypes
import re

import mpmath
import numpy as np
import pytest

from rs3kit.compile.build import load_library
from rs3kit.compile.codegen import TRIG, rollout_source
from rs3kit.compile.graph import rollout_programs
from rs3kit.costs import QuadraticCost
from rs3kit.systems import CartPole, Pendulum

F64 = ctypes.POINTER(ctypes.c_double)
KINDS = {"pair": ("rs3_sin", "rs3_cos"), "lone": ("rs3_lone_sin", "rs3_lone_cos")}
# The largest error against glibc, in ulp of the exact value.
ULP = {"pair": 1, "lone": 2}


def _wrapper(name: str, sin: str, cos: str, cast: str) -> str:
    return f"""
void {name}(long n, const double *x, double *s, double *c)
{{
    #pragma omp simd
    for (long i = 0; i < n; ++i) {{
        s[i] = {sin}(({cast})x[i]);
        c[i] = {cos}(({cast})x[i]);
    }}
}}
"""


@pytest.fixture(scope="module")
def library():
    source = "#include <math.h>\n" + TRIG
    for kind, (sin, cos) in KINDS.items():
        source += _wrapper(kind, sin, cos, "double")
        source += _wrapper(f"{kind}_float", f"{sin}f", f"{cos}f", "float")
    return load_library(source, strict=False)


def _apply(library, name: str, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    function = getattr(library, name)
    function.argtypes = [ctypes.c_long, F64, F64, F64]
    x = np.ascontiguousarray(x, dtype=np.float64)
    s, c = np.empty_like(x), np.empty_like(x)
    function(x.size, x.ctypes.data_as(F64), s.ctypes.data_as(F64), c.ctypes.data_as(F64))
    return s, c


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("scale", [1e-8, 1.0, np.pi, 50.0, 1e3, 1e5])
def test_within_its_ulp_of_glibc(library, kind, scale) -> None:
    x = np.random.default_rng(7).uniform(-scale, scale, 200_000)
    s, c = _apply(library, kind, x)
    for got, expected in ((s, np.sin(x)), (c, np.cos(x))):
        ulp = np.spacing(np.abs(expected))
        assert np.all(np.abs(got - expected) <= ULP[kind] * ulp)


@pytest.mark.parametrize("kind", KINDS)
def test_boundaries_and_special_values(library, kind) -> None:
    k = np.arange(-40, 41)
    x = np.concatenate([k * np.pi / 2, np.nextafter(k * np.pi / 4, np.inf), [0.0, -0.0]])
    s, c = _apply(library, kind, x)
    np.testing.assert_allclose(s, np.sin(x), rtol=0, atol=2.3e-16)
    np.testing.assert_allclose(c, np.cos(x), rtol=0, atol=2.3e-16)
    s, c = _apply(library, kind, np.array([np.inf, -np.inf, np.nan]))
    assert np.isnan(s).all()
    assert np.isnan(c).all()


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("scale", [1.0, np.pi, 50.0, 1e3])
def test_float_versions_within_two_float_ulp(library, kind, scale) -> None:
    x = np.random.default_rng(8).uniform(-scale, scale, 100_000).astype(np.float32)
    exact = x.astype(np.float64)
    s, c = _apply(library, f"{kind}_float", exact)
    for got, expected in ((s, np.sin(exact)), (c, np.cos(exact))):
        # float's resolution near the value, and at least that of 2**-24
        ulp = np.spacing(np.maximum(np.abs(expected), 2.0**-24).astype(np.float32))
        assert np.all(np.abs(got - expected) <= 2 * ulp)


def test_lone_polynomial_coefficients_against_mpmath() -> None:
    """The odd polynomial's rounded coefficients, in 40 digits: within 1e-17 of sin."""
    body = TRIG[TRIG.index("rs3_sin_odd(double r)") :]
    body = body[: body.index("return")]
    coefficients = [mpmath.mpf(c) for c in re.findall(r"[-+]?\d\.\d+e[-+]\d+", body)]
    assert len(coefficients) == 8
    with mpmath.workdps(40):
        worst = mpmath.mpf(0)
        for r in mpmath.linspace(mpmath.mpf("1e-6"), mpmath.pi / 2, 2000):
            z = r * r
            # A plain sum: mpmath.polyval is deprecated from mpmath 1.4.
            poly = mpmath.fsum(c * z**k for k, c in enumerate(coefficients))
            worst = max(worst, abs((r + r * z * poly) / mpmath.sin(r) - 1))
    assert worst < 1e-17


@pytest.mark.parametrize(
    ("model", "cost", "expected"),
    [
        (Pendulum(), QuadraticCost([1.0, 0.1], [0.01], [0.0, 0.0], angles=(0,)), "lone"),
        (CartPole(), QuadraticCost([1.0] * 4, [0.01], [0.0] * 4, angles=(2,)), "pair"),
    ],
)
def test_code_generator_picks_the_kind_per_angle(model, cost, expected) -> None:
    stage, terminal = rollout_programs(model, cost, None)
    source = rollout_source(stage, terminal, vector_math=True, inline_trig=True)
    body = source[source.index(TRIG) + len(TRIG) :]
    lone = re.findall(r"rs3_lone_(?:sin|cos)\(", body)
    pair = re.findall(r"rs3_(?:sin|cos)\(", body)
    assert (len(lone) > 0, len(pair) > 0) == (expected == "lone", expected == "pair")
