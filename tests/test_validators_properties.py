"""Property tests of the validators in rs3kit._validation (hypothesis).

Each validator either returns what the contract says (a float64 array of the
required shape, equal to the input) or raises the documented exception with
the argument's name in the message; never anything in between.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from rs3kit import ShapeError
from rs3kit._validation import (
    as_array,
    check_covariance,
    check_finite,
    check_std,
    check_weights,
    real_array,
)

SHAPES = hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=4)
REAL_DTYPES = st.sampled_from([np.float64, np.float32, np.int64, np.int8, np.bool_])
FINITE = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True)


@settings(max_examples=150, deadline=None)
@given(hnp.arrays(REAL_DTYPES, SHAPES), st.integers(0, 3))
def test_as_array_keeps_real_values_or_names_the_argument(array, ndim) -> None:
    if array.ndim != ndim:
        with pytest.raises(ShapeError, match=r"^arg must have"):
            as_array(array, "arg", ndim=ndim)
        return
    if array.size == 0 and ndim > 0:
        with pytest.raises(ShapeError, match=r"^arg must not be empty"):
            as_array(array, "arg", ndim=ndim)
        return
    result = as_array(array, "arg", ndim=ndim)
    assert result.dtype == np.float64
    assert result.shape == array.shape
    np.testing.assert_array_equal(result, array.astype(np.float64))


@settings(max_examples=100, deadline=None)
@given(hnp.arrays(np.complex128, SHAPES, elements=st.complex_numbers(max_magnitude=1e6)))
def test_complex_arrays_are_refused_even_with_zero_imaginary_parts(array) -> None:
    with pytest.raises(TypeError, match=r"^arg must be real"):
        real_array(array, "arg")
    with pytest.raises(TypeError, match=r"^arg must be real"):
        as_array(array, "arg", ndim=array.ndim)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.one_of(st.text(max_size=3), st.none(), st.just(object())), min_size=1))
def test_non_numbers_are_a_type_error_naming_the_argument(values) -> None:
    with pytest.raises(TypeError, match=r"^arg must be"):
        real_array(values, "arg")


@settings(max_examples=150, deadline=None)
@given(
    st.integers(1, 5),
    st.data(),
)
def test_as_array_checks_every_fixed_axis(size, data) -> None:
    shape = data.draw(st.tuples(st.integers(0, 6), st.integers(0, 6)))
    array = np.zeros(shape)
    required = (None, size)
    if shape[0] < 1:  # the axes are checked in order
        with pytest.raises(ShapeError, match="at least 1 entries on axis 0"):
            as_array(array, "arg", ndim=2, shape=required)
    elif shape[1] != size:
        with pytest.raises(ShapeError, match=rf"^arg must have shape \(\*, {size}\)"):
            as_array(array, "arg", ndim=2, shape=required)
    else:
        assert as_array(array, "arg", ndim=2, shape=required).shape == shape


@settings(max_examples=150, deadline=None)
@given(hnp.arrays(np.float64, SHAPES, elements=ANY_FLOAT))
def test_check_finite_raises_exactly_for_nan_or_inf(array) -> None:
    if np.isfinite(array).all():
        check_finite(array, "arg")
    else:
        with pytest.raises(ValueError, match=r"^arg must be finite"):
            check_finite(array, "arg")


@settings(max_examples=100, deadline=None)
@given(st.lists(ANY_FLOAT, min_size=1, max_size=6))
def test_check_std_accepts_exactly_finite_non_negative_vectors(values) -> None:
    array = np.array(values)
    if np.isfinite(array).all() and (array >= 0).all():
        np.testing.assert_array_equal(check_std(values, len(values), "std"), array)
    else:
        with pytest.raises(ValueError, match=r"^std must be"):
            check_std(values, len(values), "std")


@settings(max_examples=100, deadline=None)
@given(st.integers(1, 5), st.data())
def test_check_covariance_accepts_gram_matrices_and_refuses_asymmetry(size, data) -> None:
    factor = data.draw(hnp.arrays(np.float64, (size, size), elements=FINITE))
    gram = factor @ factor.T
    result = check_covariance(gram, size, "cov")
    np.testing.assert_array_equal(result, gram)
    assert result is not gram  # a copy: the caller's array is never kept or changed
    if size > 1:
        skew = gram.copy()
        skew[0, 1] += 1.0 + abs(gram).max()
        with pytest.raises(ValueError, match=r"^cov must be symmetric"):
            check_covariance(skew, size, "cov")
    with pytest.raises(ShapeError, match=r"^cov must have shape"):
        check_covariance(np.zeros(size + 1), size, "cov")


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(0.0, 10.0), min_size=1, max_size=8))
def test_check_weights_accepts_normalised_vectors_only(values) -> None:
    array = np.array(values)
    total = array.sum()
    if total > 0:
        normalised = array / total
        if abs(normalised.sum() - 1.0) <= 1e-9:
            np.testing.assert_array_equal(check_weights(normalised, len(values)), normalised)
    if abs(total - 1.0) > 1e-9:
        with pytest.raises(ValueError, match=r"^weights must sum to 1"):
            check_weights(array, len(values))
    with pytest.raises(ShapeError, match=r"^weights must have shape"):
        check_weights(np.append(array, 0.0), len(values))
