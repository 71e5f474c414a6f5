"""Input checks shared by the core. They run when parameters are built, never in the hot loop."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from fi_core.exceptions import InvalidParameterError, ShapeError


def check_choice(name: str, value: Any, choices: Sequence[str]) -> str:
    """Return ``value`` if it is one of ``choices``, else raise naming the valid ones."""
    if value not in choices:
        raise InvalidParameterError(name, value, "one of " + ", ".join(repr(c) for c in choices))
    return value


def check_scalar(
    name: str,
    value: Any,
    *,
    low: float = -math.inf,
    high: float = math.inf,
    low_inclusive: bool = True,
    high_inclusive: bool = True,
) -> float:
    """Return ``value`` as a finite float inside the given interval, else raise."""
    if type(value) is float or type(value) is int:  # the common case, without the generic conversions
        x = float(value)
    elif isinstance(value, (str, bytes, bool)):  # "0.1" from a text field is a caller bug, not a number
        raise InvalidParameterError(
            name, value, f"a finite number in {_interval(low, high, low_inclusive, high_inclusive)}"
        )
    else:
        try:
            x = float(value)
        except (TypeError, ValueError):
            interval = _interval(low, high, low_inclusive, high_inclusive)
            raise InvalidParameterError(name, value, f"a finite number in {interval}") from None
    if (
        not math.isfinite(x)
        or x < low
        or (x == low and not low_inclusive)
        or x > high
        or (x == high and not high_inclusive)
    ):
        raise InvalidParameterError(
            name, value, f"a finite number in {_interval(low, high, low_inclusive, high_inclusive)}"
        )
    return x


def _interval(low: float, high: float, low_inclusive: bool, high_inclusive: bool) -> str:
    return ("[" if low_inclusive else "(") + f"{low:g}, {high:g}" + ("]" if high_inclusive else ")")


def check_array(name: str, value: Any, shape: tuple[int | None, ...] | None = None) -> np.ndarray:
    """Return ``value`` as a finite float64 array (a copy), checking its trailing shape.

    Args:
        name: Parameter name used in error messages.
        value: Array-like input.
        shape: Expected trailing shape; ``None`` entries match any size. Leading batch axes are allowed
            only if the shape starts with ``...`` semantics, i.e. here the array must match exactly
            ``len(shape)`` trailing dimensions and may have more leading ones.
    """
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidParameterError(name, value, "a numeric array") from None
    if shape is not None:
        expected = "(..., " + ", ".join("*" if s is None else str(s) for s in shape) + ")"
        if arr.ndim < len(shape):
            raise ShapeError(name, arr.shape, expected)
        trailing = arr.shape[arr.ndim - len(shape) :]
        for got, want in zip(trailing, shape, strict=True):
            if want is not None and got != want:
                raise ShapeError(name, arr.shape, expected)
    if not np.all(np.isfinite(arr)):
        raise InvalidParameterError(name, value, "finite values (no NaN or inf)")
    return arr


def check_gain(name: str, value: Any, size: int, *, low: float = 0.0, high: float = math.inf) -> float | np.ndarray:
    """Validate a gain that is either a positive scalar or a symmetric positive-definite matrix.

    Args:
        name: Parameter name for error messages.
        value: A scalar ``g`` (meaning ``g * I``) or a ``(size, size)`` SPD matrix.
        size: Dimension of the matrix form.
        low: Exclusive lower bound for the scalar form (and for the matrix eigenvalues).
        high: Inclusive upper bound for the scalar form (and for the matrix eigenvalues).

    Returns:
        A float for the scalar form, or a ``(size, size)`` float64 array for the matrix form.
    """
    if np.ndim(value) == 0:
        return check_scalar(name, value, low=low, high=high, low_inclusive=False)
    mat = check_array(name, value)
    if mat.shape != (size, size):
        raise ShapeError(name, mat.shape, f"({size}, {size}) or a scalar")
    if not np.allclose(mat, mat.T, rtol=1e-10, atol=1e-12):
        raise InvalidParameterError(name, value, "a symmetric positive-definite matrix", "not symmetric")
    eig = np.linalg.eigvalsh(mat)
    if eig[0] <= low or eig[-1] > high:
        raise InvalidParameterError(
            name,
            value,
            f"a symmetric positive-definite matrix with eigenvalues in ({low:g}, {high:g}]",
            f"eigenvalues span [{eig[0]:.3g}, {eig[-1]:.3g}]",
        )
    return mat
