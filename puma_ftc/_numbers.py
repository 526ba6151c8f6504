"""One rule for "a number, or numbers" wherever a value is given: gains, SimOptions'
per-joint values, the fuzzy sets' widths."""

from __future__ import annotations

import math
import numbers

import numpy as np


def is_real(x) -> bool:
    """A real number, not a bool: also a 0-d numeric array (as numpy indexing gives)."""
    if isinstance(x, np.ndarray):
        return x.ndim == 0 and x.dtype.kind in "iuf"
    return isinstance(x, numbers.Real) and not isinstance(x, (bool, np.bool_))


def is_finite(x) -> bool:
    """A finite real number: :func:`is_real`, and neither NaN nor inf (an integer too large
    for a float is not one)."""
    try:
        return is_real(x) and math.isfinite(x)
    except OverflowError:
        return False


def whole_number(value, name: str, least: int = 1) -> int:
    """``value`` as an int if it is a whole number >= ``least`` (an integer, numpy's too,
    or a float such as 3.0), else a ValueError naming it ``name``: not a bool, a string,
    NaN, inf or 2.5."""
    ok = False
    if is_real(value):
        try:
            ok = int(value) == value and value >= least
        except (ValueError, OverflowError):  # nan, inf
            pass
    if not ok:
        what = "a positive integer" if least == 1 else f"an integer >= {least}"
        raise ValueError(f"{name} must be {what}, got {value!r}")
    return int(value)


def number_array(value, name: str, what: str = "numbers (not strings or bools)") -> np.ndarray:
    """:func:`real_array` of ``value``, or a ValueError "``name`` must be ``what``, got
    ..." where it is None (strings and bools, which numpy reads as numbers)."""
    array = real_array(value)
    if array is None:
        raise ValueError(f"{name} must be {what}, got {value!r}")
    return array


def check_bool(value, name: str) -> bool:
    """``value`` as a bool if it is one (numpy's too), else a ValueError naming it ``name``:
    a string such as "no" is truthy, so ``if value`` would read it as True."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def real_array(value) -> np.ndarray | None:
    """``value`` as a float array if it is a real number or a (nested, rectangular) sequence
    of them, else None: bools (which numpy reads as 0 and 1, also beside numbers in a
    list), strings (which it reads as the numbers they spell), None, complex numbers and
    ragged sequences are not numbers here; an object array is one if its items are."""
    if isinstance(value, np.ndarray) and value.dtype.kind != "O":  # object arrays: below
        return value.astype(float) if value.dtype.kind in "iuf" else None
    try:
        items = np.asarray(value, dtype=object)
    except ValueError:
        return None
    if not all(is_real(x) for x in items.ravel()):
        return None
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):  # a ragged sequence numpy kept as objects
        return None
