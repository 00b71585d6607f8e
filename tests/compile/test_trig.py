"""The kernels' inline sin and cos (trig.h) against glibc's, through numpy."""

import ctypes

import numpy as np
import pytest

from rs3kit.compile.build import load_library
from rs3kit.compile.codegen import TRIG

F64 = ctypes.POINTER(ctypes.c_double)
TRIG_FLOAT: list = []  # the float versions, filled by the fixture


@pytest.fixture(scope="module")
def trig():
    source = f"""#include <math.h>
{TRIG}
void both(long n, const double *x, double *s, double *c)
{{
    #pragma omp simd
    for (long i = 0; i < n; ++i) {{
        s[i] = rs3_sin(x[i]);
        c[i] = rs3_cos(x[i]);
    }}
}}
void both_float(long n, const double *x, double *s, double *c)
{{
    #pragma omp simd
    for (long i = 0; i < n; ++i) {{
        s[i] = rs3_sinf((float)x[i]);
        c[i] = rs3_cosf((float)x[i]);
    }}
}}
"""
    library = load_library(source, strict=False)
    library.both_float.argtypes = [ctypes.c_long, F64, F64, F64]
    TRIG_FLOAT.append(library.both_float)
    function = library.both
    function.argtypes = [ctypes.c_long, F64, F64, F64]

    def apply(x):
        x = np.ascontiguousarray(x, dtype=np.float64)
        s, c = np.empty_like(x), np.empty_like(x)
        function(x.size, x.ctypes.data_as(F64), s.ctypes.data_as(F64), c.ctypes.data_as(F64))
        return s, c

    return apply


@pytest.mark.parametrize("scale", [1e-8, 1.0, np.pi, 50.0, 1e3, 1e5])
def test_within_one_ulp_of_glibc(trig, scale) -> None:
    x = np.random.default_rng(7).uniform(-scale, scale, 200_000)
    s, c = trig(x)
    for got, expected in ((s, np.sin(x)), (c, np.cos(x))):
        ulp = np.spacing(np.abs(expected))
        assert np.all(np.abs(got - expected) <= ulp)


def test_quadrant_boundaries_and_special_values(trig) -> None:
    k = np.arange(-40, 41)
    x = np.concatenate([k * np.pi / 2, np.nextafter(k * np.pi / 4, np.inf), [0.0, -0.0]])
    s, c = trig(x)
    np.testing.assert_allclose(s, np.sin(x), rtol=0, atol=2.3e-16)
    np.testing.assert_allclose(c, np.cos(x), rtol=0, atol=2.3e-16)
    s, c = trig(np.array([np.inf, -np.inf, np.nan]))
    assert np.isnan(s).all()
    assert np.isnan(c).all()


@pytest.mark.parametrize("scale", [1.0, np.pi, 50.0, 1e3])
def test_float_versions_within_two_float_ulp(trig, scale) -> None:
    x = np.random.default_rng(8).uniform(-scale, scale, 100_000).astype(np.float32)
    exact = x.astype(np.float64)
    s, c = np.empty(x.size), np.empty(x.size)
    TRIG_FLOAT[0](x.size, exact.ctypes.data_as(F64), s.ctypes.data_as(F64), c.ctypes.data_as(F64))
    for got, expected in ((s, np.sin(exact)), (c, np.cos(exact))):
        # float's resolution near the value, and at least that of 2**-24
        ulp = np.spacing(np.maximum(np.abs(expected), 2.0**-24).astype(np.float32))
        assert np.all(np.abs(got - expected) <= 2 * ulp)
