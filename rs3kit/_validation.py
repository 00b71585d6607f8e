"""The one place where array arguments are checked.

Every public entry point converts its inputs with these helpers, so that
errors read the same everywhere and no function reshapes what it is given.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit.exceptions import ShapeError

__all__ = [
    "NOISE_MODELS",
    "as_array",
    "check_covariance",
    "check_finite",
    "check_no_nan",
    "check_noise_model",
    "check_positive_int",
    "check_real",
    "check_std",
    "check_time_steps",
    "check_weights",
    "returned_array",
]

FloatArray = NDArray[np.float64]

# Tolerance on the sum of probability weights: weights that sum to 1 within
# this absolute tolerance are accepted (and used as given).
WEIGHT_SUM_ATOL = 1e-9

#: Where additive control noise enters, relative to the control bounds:
#: ``"clipped"`` applies ``clip(u + w)`` (the noise stays inside the bounds);
#: ``"unclipped"`` applies ``clip(u) + w`` (the noise adds to the bounded
#: control and may carry it past the bounds).
NOISE_MODELS: tuple[str, ...] = ("clipped", "unclipped")


def real_array(value: ArrayLike, name: str) -> FloatArray:
    """Read ``value`` as a float64 array of any shape, refusing what is not real.

    Parameters
    ----------
    value : array_like
        The argument as given by the caller.
    name : str
        Its name, used in error messages.

    Returns
    -------
    ndarray
        A float64 view or copy of ``value``.

    Raises
    ------
    TypeError
        If ``value`` is complex (the cast would drop the imaginary part) or
        not numbers: strings, ``None`` (which numpy reads as NaN), other
        objects, ragged lists.
    """
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as error:
        message = f"{name} must be an array of real numbers"
        raise TypeError(message) from error
    if raw.dtype.kind == "c":
        message = f"{name} must be real, got complex values"
        raise TypeError(message)
    if raw.dtype.kind == "O":  # Fractions, Decimals, big ints: real; None reads as NaN
        if any(item is None or isinstance(item, complex) for item in raw.flat):
            message = f"{name} must be an array of real numbers, got None or complex entries"
            raise TypeError(message)
        try:
            return raw.astype(np.float64)
        except (TypeError, ValueError) as error:
            message = f"{name} must be an array of real numbers"
            raise TypeError(message) from error
    if raw.dtype.kind not in "biuf":  # strings, dates
        message = f"{name} must be an array of real numbers, got dtype {raw.dtype}"
        raise TypeError(message)
    return raw.astype(np.float64, copy=False)


def as_array(
    value: ArrayLike,
    name: str,
    *,
    ndim: int,
    shape: Sequence[int | None] | None = None,
    min_size: int = 1,
) -> FloatArray:
    """Convert ``value`` to a float64 array of a fixed rank and check its shape.

    Parameters
    ----------
    value : array_like
        The argument as given by the caller.
    name : str
        Its name, used in error messages.
    ndim : int
        The required number of dimensions. Nothing is squeezed or expanded.
    shape : sequence of int or None, optional
        The required size of each axis; ``None`` leaves an axis free.
    min_size : int, default 1
        The smallest size allowed on every free axis.

    Returns
    -------
    ndarray of shape ``shape``
        A float64 view or copy of ``value``.

    Raises
    ------
    ShapeError
        If the rank or a size differs from the requirement.
    TypeError
        If ``value`` cannot be read as real numbers (complex values
        included: their imaginary part would be lost).
    """
    array = real_array(value, name)
    if array.ndim != ndim:
        message = f"{name} must have {ndim} dimension(s), got shape {array.shape}"
        raise ShapeError(message)
    if shape is not None:
        for axis, (got, want) in enumerate(zip(array.shape, shape, strict=True)):
            if want is None:
                if got < min_size:
                    message = (
                        f"{name} must have at least {min_size} entries on axis "
                        f"{axis}, got shape {array.shape}"
                    )
                    raise ShapeError(message)
            elif got != want:
                sizes = ["*" if size is None else str(size) for size in shape]
                expected = f"({sizes[0]},)" if len(sizes) == 1 else f"({', '.join(sizes)})"
                message = f"{name} must have shape {expected}, got {array.shape}"
                raise ShapeError(message)
    elif any(size < min_size for size in array.shape):
        message = f"{name} must not be empty, got shape {array.shape}"
        raise ShapeError(message)
    return array


def returned_array(
    value: ArrayLike, shape: tuple[int, ...], owner: object, method: str, where: str = ""
) -> FloatArray:
    """Check what a user-implemented method returned: float64 of exactly ``shape``.

    Parameters
    ----------
    value : array_like
        What the method returned.
    shape : tuple of int
        The shape it must have.
    owner : object
        The object whose method it is (its class names it in the message).
    method : str
        The method's name (``"_step"``).
    where : str, optional
        Where it was called, appended to the message (``" in the stepped
        rollout"``).

    Returns
    -------
    ndarray of shape ``shape``
        ``value`` as float64.

    Raises
    ------
    ShapeError
        ``"<Class>.<method> returned shape <got><where>, expected <shape>"``.
    TypeError
        If ``value`` is not real numbers.
    """
    name = f"{type(owner).__name__}.{method}"
    array = real_array(value, name)
    if array.shape != tuple(shape):
        message = f"{name} returned shape {array.shape}{where}, expected {tuple(shape)}"
        raise ShapeError(message)
    return array


def check_no_nan(array: FloatArray, name: str) -> None:
    """Raise ``ValueError`` if ``array`` holds a NaN.

    Parameters
    ----------
    array : ndarray of any shape
        The array to check.
    name : str
        Its name, used in the error message.

    Raises
    ------
    ValueError
        If any entry is NaN.
    """
    if np.isnan(array).any():
        message = f"{name} contains NaN"
        raise ValueError(message)


def check_finite(array: FloatArray, name: str) -> None:
    """Raise ``ValueError`` if ``array`` holds a NaN or an infinity.

    Parameters
    ----------
    array : ndarray of any shape
        The array to check.
    name : str
        Its name, used in the error message.

    Raises
    ------
    ValueError
        If any entry is NaN or infinite.
    """
    if not np.isfinite(array).all():
        message = f"{name} must be finite (no NaN or inf)"
        raise ValueError(message)


def _real_scalar(value: object, name: str) -> float:
    """``value`` as a float if it is one real number (not a bool), else ``TypeError``.

    Python and numpy numbers, :class:`numbers.Real` (``Fraction``) and 0-d
    real arrays count; complex numbers, strings and sequences do not.
    """
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf":
        return float(value)
    real = isinstance(value, (numbers.Real, np.integer, np.floating))
    if not real or isinstance(value, (bool, np.bool_)):
        message = f"{name} must be a real number, got {type(value).__name__}"
        raise TypeError(message)
    return float(value)


def check_real(
    value: float,
    name: str,
    *,
    low: float = -np.inf,
    high: float = np.inf,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """Check a finite real scalar against an interval and return it as float.

    Parameters
    ----------
    value : float
        The scalar to check.
    name : str
        Its name, used in the error message.
    low, high : float, optional
        The interval's end points (infinite by default).
    low_open, high_open : bool, default False
        Whether each end point is excluded.

    Returns
    -------
    float
        ``value`` as a Python float.

    Raises
    ------
    TypeError
        If ``value`` is not a real scalar.
    ValueError
        If ``value`` is not finite or lies outside the interval.
    """
    number = _real_scalar(value, name)
    below = number <= low if low_open else number < low
    above = number >= high if high_open else number > high
    if not np.isfinite(number) or below or above:
        left = "(" if low_open else "["
        right = ")" if high_open else "]"
        message = f"{name} must be finite and in {left}{low}, {high}{right}, got {value!r}"
        raise ValueError(message)
    return number


def check_positive_reals(**values: float) -> None:
    """Check that each named scalar is a finite real number above zero.

    Parameters
    ----------
    **values : float
        The scalars, by argument name (a mass, a length, a time step).

    Raises
    ------
    TypeError
        If a value is not a real number.
    ValueError
        If a value is not finite or not positive; the message names it.
    """
    for name, value in values.items():
        check_real(value, name, low=0.0, low_open=True)


def check_bound(value: float, name: str) -> float:
    """Check a symmetric actuator bound: positive, possibly infinite, not NaN.

    Parameters
    ----------
    value : float
        The bound (``inf`` for none).
    name : str
        Its name, used in the error message.

    Returns
    -------
    float
        ``value`` as a Python float.

    Raises
    ------
    TypeError
        If ``value`` is not a real number.
    ValueError
        If ``value`` is NaN or not positive.
    """
    number = _real_scalar(value, name)
    if not number > 0.0:  # also NaN
        message = f"{name} must be positive (inf for no bound), got {value!r}"
        raise ValueError(message)
    return number


def check_rng(rng: object, name: str = "rng") -> None:
    """Raise ``TypeError`` unless ``rng`` is a :class:`numpy.random.Generator`.

    Parameters
    ----------
    rng : object
        The generator a stochastic call was given.
    name : str, default "rng"
        Its name, used in the message.

    Raises
    ------
    TypeError
        If it is not a ``numpy.random.Generator`` (``None`` and the legacy
        ``RandomState`` included: rs3kit uses no global random state).
    """
    if not isinstance(rng, np.random.Generator):
        message = f"{name} must be a numpy.random.Generator, got {type(rng).__name__}"
        if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool):
            message += f" (for the seed {rng}, pass numpy.random.default_rng({rng}))"
        raise TypeError(message)


def check_positive_int(value: int, name: str, *, minimum: int = 1) -> int:
    """Check that ``value`` is an integer of at least ``minimum``.

    Parameters
    ----------
    value : int
        The integer to check.
    name : str
        Its name, used in the error message.
    minimum : int, default 1
        The smallest value allowed.

    Returns
    -------
    int
        ``value`` as a Python int.

    Raises
    ------
    TypeError
        If ``value`` is not an integer.
    ValueError
        If ``value`` is below ``minimum``.
    """
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        message = f"{name} must be an integer, got {type(value).__name__}"
        raise TypeError(message)
    if value < minimum:
        message = f"{name} must be >= {minimum}, got {value}"
        raise ValueError(message)
    return int(value)


def check_weights(weights: ArrayLike, size: int, name: str = "weights") -> FloatArray:
    """Check a probability vector: shape ``(size,)``, finite, >= 0, sums to 1.

    Parameters
    ----------
    weights : array_like of shape (size,)
        The probability weights.
    size : int
        The required length.
    name : str, default "weights"
        The argument's name, used in error messages.

    Returns
    -------
    ndarray of shape (size,)
        The weights as float64, unchanged.

    Raises
    ------
    ShapeError
        If the shape is not ``(size,)``.
    ValueError
        If an entry is negative or not finite, or the sum differs from 1 by
        more than ``1e-9``.
    """
    array = as_array(weights, name, ndim=1, shape=(size,))
    check_finite(array, name)
    if (array < 0).any():
        message = f"{name} must be non-negative"
        raise ValueError(message)
    total = float(array.sum())
    if abs(total - 1.0) > WEIGHT_SUM_ATOL:
        message = f"{name} must sum to 1, got {total!r}"
        raise ValueError(message)
    return array


def check_time_steps(time_steps: int | None, dim: int) -> int | None:
    """Check that ``time_steps`` divides a parameter length ``dim``.

    Parameters
    ----------
    time_steps : int or None
        Number of time blocks, or ``None`` for parameters without time index.
    dim : int
        Parameter length ``D``.

    Returns
    -------
    int or None
        ``time_steps`` as given.

    Raises
    ------
    ValueError
        If ``time_steps`` is not a positive divisor of ``dim``.
    """
    if time_steps is None:
        return None
    time_steps = check_positive_int(time_steps, "time_steps")
    if dim % time_steps:
        message = f"time_steps={time_steps} must divide the dimension {dim}"
        raise ValueError(message)
    return time_steps


def check_model_dimensions(name: str, part: object, model: object) -> None:
    """Check that a policy or rollout has the model's ``nx`` and ``nu``.

    Parameters
    ----------
    name : str
        What ``part`` is, for the message (``"policy"``, ``"rollout"``).
    part, model : object
        Objects with ``nx`` and ``nu`` attributes.

    Raises
    ------
    ShapeError
        If the dimensions differ.
    """
    ours = (part.nx, part.nu)  # type: ignore[attr-defined]
    theirs = (model.nx, model.nu)  # type: ignore[attr-defined]
    if ours != theirs:
        message = (
            f"the {name} is for nx={ours[0]}, nu={ours[1]}; "
            f"the model has nx={theirs[0]}, nu={theirs[1]}"
        )
        raise ShapeError(message)


def check_cost_dimensions(cost: object, model: object) -> None:
    """Check that a cost that declares ``nx`` and ``nu`` (as QuadraticCost does) fits the model.

    Parameters
    ----------
    cost, model : object
        The cost (its ``nx``/``nu`` are optional) and the model.

    Raises
    ------
    ShapeError
        If the cost declares other dimensions than the model's.
    """
    ours = (getattr(cost, "nx", None), getattr(cost, "nu", None))
    theirs = (model.nx, model.nu)  # type: ignore[attr-defined]
    if all(isinstance(size, int) for size in ours) and ours != theirs:
        message = (
            f"the cost is for nx={ours[0]}, nu={ours[1]}; "
            f"the model has nx={theirs[0]}, nu={theirs[1]}"
        )
        raise ShapeError(message)


def check_shift(steps: int, time_steps: int, dim: int) -> tuple[int, int]:
    """Check the arguments of a shift of ``time_steps`` blocks of a length-``dim`` vector.

    Parameters
    ----------
    steps : int
        Blocks to drop, ``0 <= steps <= time_steps``.
    time_steps : int
        Number of blocks, a positive divisor of ``dim``.
    dim : int
        The vector's length ``D``.

    Returns
    -------
    steps, time_steps : int
        As given.

    Raises
    ------
    ValueError
        If ``time_steps`` does not divide ``dim`` or ``steps`` is out of range.
    """
    blocks = check_time_steps(time_steps, dim)
    if blocks is None:
        message = "time_steps must be an int, got None"
        raise TypeError(message)
    steps = check_positive_int(steps, "steps", minimum=0)
    if steps > blocks:
        message = f"steps must be <= time_steps={blocks}, got {steps}"
        raise ValueError(message)
    return steps, blocks


def check_covariance(value: ArrayLike, size: int, name: str) -> FloatArray:
    """Check a covariance: variances ``(size,)`` or a matrix ``(size, size)``.

    Parameters
    ----------
    value : array_like of shape (size,) or (size, size)
        Diagonal variances, or a symmetric positive semi-definite matrix.
    size : int
        The dimension.
    name : str
        The argument's name, used in error messages.

    Returns
    -------
    ndarray of shape (size, size)
        The covariance matrix (a new array).

    Raises
    ------
    ShapeError
        If the shape is neither ``(size,)`` nor ``(size, size)``.
    ValueError
        If an entry is not finite, the matrix is not symmetric, or it has a
        negative eigenvalue (beyond round-off).
    """
    array = real_array(value, name)
    if array.shape == (size,):
        check_finite(array, name)
        if (array < 0).any():
            message = f"{name} must have non-negative variances, got {array.tolist()}"
            raise ValueError(message)
        return np.diag(array)
    if array.shape != (size, size):
        message = f"{name} must have shape ({size},) or ({size}, {size}), got {array.shape}"
        raise ShapeError(message)
    check_finite(array, name)
    scale = float(np.abs(array).max()) if size else 0.0
    if not np.allclose(array, array.T, rtol=0.0, atol=1e-12 * max(scale, 1.0)):
        message = f"{name} must be symmetric"
        raise ValueError(message)
    if size and np.linalg.eigvalsh(array).min() < -1e-10 * max(scale, 1e-300):
        message = f"{name} must be positive semi-definite"
        raise ValueError(message)
    return np.array(array, dtype=np.float64)


def check_std(value: ArrayLike | None, size: int | None, name: str) -> FloatArray:
    """Check a vector of standard deviations: finite and non-negative.

    Parameters
    ----------
    value : array_like of shape (size,) or None
        The standard deviations; ``None`` means zeros (needs ``size``).
    size : int or None
        The required length (any length when ``None``).
    name : str
        The argument's name, used in error messages.

    Returns
    -------
    ndarray of shape (size,)
        A float64 copy.

    Raises
    ------
    ShapeError
        If the shape is not ``(size,)``.
    ValueError
        If an entry is negative or not finite.
    """
    if value is None:
        if size is None:
            message = f"{name} needs a size when it is None"
            raise ValueError(message)
        return np.zeros(size)
    array = as_array(value, name, ndim=1, shape=(size,)).copy()
    check_finite(array, name)
    if (array < 0).any():
        message = f"{name} must be non-negative"
        raise ValueError(message)
    return array


def check_noise_model(value: object, name: str = "noise_model") -> str:
    """Check a noise model name: one of :data:`NOISE_MODELS`.

    Parameters
    ----------
    value : object
        The name.
    name : str, default "noise_model"
        The argument's name, used in error messages.

    Returns
    -------
    str
        ``value``.

    Raises
    ------
    ValueError
        If ``value`` is not ``"clipped"`` or ``"unclipped"``.
    """
    if not isinstance(value, str) or value not in NOISE_MODELS:
        message = (
            f"{name} must be 'clipped' (the plant applies clip(u + w)) or 'unclipped' "
            f"(clip(u) + w), got {value!r}"
        )
        raise ValueError(message)
    return value
