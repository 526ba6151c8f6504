"""A stand-alone interval type-2 fuzzy system (a rule grid with interval consequents,
type-reduced by KM, EKM, the brute force or Nie-Tan) and the centroid of one IT2 set:
the users of :mod:`puma_ftc.type_reduction`'s algorithms. Both are reachable from
:mod:`puma_ftc.fuzzy`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._numbers import number_array
from .type_reduction import centroid, defuzzify


@dataclass(frozen=True, eq=False)
class IT2System:
    """Stand-alone IT2 fuzzy system: rule grid plus an interval consequent per rule.

    y(x) is the type-reduced centroid of the fired rules (Karnik & Mendel 2001), see
    :func:`puma_ftc.type_reduction.centroid`.

    Parameters
    ----------
    grid : puma_ftc.fuzzy.RuleGrid
        Antecedents (anything with ``n_inputs``, ``n_rules`` and ``log_firing(x)``, or
        ``firing(x, scaled)``, which underflows far out).
    c_left, c_right : array_like, shape (R,) or the grid's shape (K1, K2, ...)
        Consequent interval [c_left_r, c_right_r] of each rule; c_right=None gives crisp
        consequents. Rules are numbered in C order over the inputs (the first input
        varies slowest: rule i*K2 + j pairs set i of input 1 with set j of input 2), so a
        table of the grid's shape, entry [i, j] for that pair, is read as its ``ravel()``.
    """

    grid: object
    c_left: np.ndarray
    c_right: np.ndarray = None

    def __post_init__(self):
        if not all(hasattr(self.grid, a) for a in ("n_inputs", "n_rules")) or not (
                hasattr(self.grid, "log_firing") or hasattr(self.grid, "firing")):
            raise ValueError(f"grid must be a RuleGrid (or have n_inputs, n_rules and "
                             f"log_firing(x) or firing(x, scaled)), got "
                             f"{type(self.grid).__name__}")
        table = tuple(getattr(self.grid, "shape", ()))  # (K1, K2, ...) of a RuleGrid
        given = {"c_left": self.c_left,
                 "c_right": self.c_left if self.c_right is None else self.c_right}
        arrays = []
        for name, value in given.items():
            c = number_array(value, name, "numbers, one per rule")  # as centroid takes them
            arrays.append(c.ravel() if c.ndim > 1 and c.shape == table else c)
        c_left, c_right = arrays
        for name, c in (("c_left", c_left), ("c_right", c_right)):
            if c.shape != (self.grid.n_rules,):
                raise ValueError(
                    f"{name} must have shape ({self.grid.n_rules},), one per rule, "
                    f"or the grid's {table}, got {c.shape}"
                )
            if not np.isfinite(c).all():
                raise ValueError(f"{name} must be finite (no NaN or inf)")
            c.flags.writeable = False
        if (c_left > c_right).any():
            raise ValueError("c_left must be <= c_right for every rule")
        object.__setattr__(self, "c_left", c_left)
        object.__setattr__(self, "c_right", c_right)

    def _inputs(self, x) -> np.ndarray:
        """``x`` as a float array of shape (d,) or (..., d); ValueError otherwise."""
        x = number_array(x, "x")  # not "0.5" nor True, as the consequents
        if x.ndim == 0 or x.shape[-1] != self.grid.n_inputs:
            raise ValueError(f"x must have shape ({self.grid.n_inputs},) or (..., "
                             f"{self.grid.n_inputs}), got {x.shape}")
        return x

    def _firing(self, x):
        """(f_lower, f_upper, log): the firing at one checked input ``x`` (d,), as
        logarithms (log True) from a grid with ``log_firing``, else as it is."""
        if hasattr(self.grid, "log_firing"):  # exact also far outside the partitions
            f_lower, f_upper = self.grid.log_firing(x)
            if np.isnan(f_upper).any() or not (f_upper > -np.inf).any():
                from .fuzzy_basis import OVERFLOW  # every exponent inf: no rule fires
                raise ValueError(OVERFLOW)
            return f_lower, f_upper, True
        return (*self.grid.firing(x, scaled=True), False)  # a grid of one's own

    def _each(self, x, one, shape=()):
        """``one(f_lower, f_upper, log)`` at the input ``x`` (d,), or an array of its
        results (each of ``shape``) over a batch (..., d), one type reduction per input
        (a batch of none: an empty array)."""
        x = self._inputs(x)
        if x.ndim == 1:
            return one(*self._firing(x))
        rows = [one(*self._firing(xi)) for xi in x.reshape(-1, x.shape[-1])]
        return np.array(rows, dtype=float).reshape(x.shape[:-1] + shape)

    def interval(self, x, method="km"):
        """Type-reduced interval (y_l, y_r) at one input, or an array (..., 2) of them
        for a batch of inputs.

        Parameters
        ----------
        x : array_like, shape (d,) or (..., d)
            One input vector, or a batch of them.
        method : {"km", "ekm", "bruteforce"}
            Centroid algorithm.
        """
        return self._each(x, lambda fl, fu, log: centroid(fl, fu, self.c_left, self.c_right,
                                                          method, log=log), (2,))

    def output(self, x, method="km"):
        """Crisp output: (y_l + y_r)/2, or the Nie-Tan closed form for method="nt"; a
        float at one input, an array (...,) for a batch of inputs.

        Parameters
        ----------
        x : array_like, shape (d,) or (..., d)
            One input vector, or a batch of them.
        method : {"km", "ekm", "bruteforce", "nt"}
            Type-reduction method.
        """
        return self._each(x, lambda fl, fu, log: defuzzify(fl, fu, self.c_left, self.c_right,
                                                           method, log=log))


def set_centroid(mf, x, method="km"):
    """Centroid interval [c_l, c_r] of an IT2 set sampled at points x (Karnik, Mendel 2001).

    Parameters
    ----------
    mf : puma_ftc.fuzzy.IT2Gaussian
        The set (anything with ``bounds(x) -> (lower, upper)``).
    x : array_like, shape (N,)
        Sample points of the domain.
    method : {"km", "ekm", "bruteforce"}
        Centroid algorithm.
    """
    x = number_array(x, "x", "sample points (numbers)")  # as the sets' bounds take them
    if x.ndim != 1 or x.size == 0:
        raise ValueError(f"x must be a non-empty 1-D array of sample points, got shape {x.shape}")
    lower, upper = (np.asarray(b, dtype=float) for b in mf.bounds(x))
    if lower.shape != x.shape or upper.shape != x.shape:
        raise ValueError(f"the set's bounds(x) must give a lower and an upper membership per "
                         f"sample point, shape {x.shape}; got {lower.shape} and {upper.shape}")
    if (lower > upper).any():
        i = int(np.argmax(lower > upper))
        raise ValueError(f"the set's lower membership exceeds its upper one at x = "
                         f"{float(x[i])!r} (sample {i}): {float(lower[i])!r} > "
                         f"{float(upper[i])!r}")
    if not upper.max() > 0:
        raise ValueError("the set's upper membership is 0 at every sample point: sample "
                         "where the set lies")
    return centroid(lower, upper, x, None, method)
