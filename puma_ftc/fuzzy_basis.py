"""The paper's fuzzy basis W(x) of Eqs. (22)/(25), precomputed for the controller's hot path.

:class:`Basis` is re-exported by :mod:`puma_ftc.fuzzy`, whose sets, partitions and rule
grids it is built from; it lives here so that the hot-path arithmetic (and its measured
choices between numpy reductions) is one file.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ._numbers import number_array

if TYPE_CHECKING:
    from puma_ftc.fuzzy import RuleGrid


_TINY = 1e-200
"""A group's membership sum from which it is normalised as it stands: every normal
membership keeps its full precision, and those that underflow are below 2e-108 of the sum."""
_PLAIN_EXPONENT = 450.0  # exp(-450) = 3.5e-196 > _TINY, with room for rounding

_CHAIN_FROM = 800  # array size from which _last_axis chains (measured crossover ~900)


def _last_axis(op, a):
    """``op`` reduced over the (short) last axis, keeping it: for K = 5 sets a chain of
    elementwise calls is faster than ``op.reduce`` on batched arrays (27 against 186 µs
    for 60,000 numbers) and slower on one step's 60 (3.5 against 1.0 µs), so small arrays
    take ``op.reduce``. Both give the same numbers below 8 sets (numpy's reduce then adds
    left to right; from 8 on it sums pairwise, so those, and K = 1, always take it)."""
    if a.size < _CHAIN_FROM or not 2 <= a.shape[-1] < 8:
        return op.reduce(a, axis=-1, keepdims=True)
    out = op(a[..., 0], a[..., 1])
    for k in range(2, a.shape[-1]):
        op(out, a[..., k], out=out)
    return out[..., None]


@dataclass(frozen=True, eq=False)
class Basis:
    """The paper's fuzzy basis, Eqs. (22)/(25): u_hat = W(x)^T theta with::

        W(x) = ( f_lower(x) / sum_r f_lower_r(x) + f_upper(x) / sum_r f_upper_r(x) ) / 2,

    "the average of the corresponding left and right basis functions". W >= 0, sum W = 1,
    and u_hat is linear in theta. W^T theta is the Begian-Melek-Mendel output with m = n =
    1/2 (M. Begian, W. Melek, J. Mendel, FUZZ-IEEE 2008) for the consequents theta: the
    mean of the lower and the upper firing's type-1 outputs; it is not the Nie-Tan weight
    (f_lower + f_upper) / sum(f_lower + f_upper), where the bounds share one sum.

    Built once per grid for the controller's hot path. It uses that the sum over a full
    product grid factorises, sum_r prod_i mu_{i,k_i} = prod_i sum_k mu_{i,k}, so each
    input's memberships are normalised before the outer product, each (input, bound) group
    of K memberships on its own. A group whose sum is at least 1e-200 is normalised as it
    stands; a smaller one (its memberships underflow) has its exponents shifted by their
    maximum first, which changes nothing mathematically but keeps W defined far outside
    [lo, hi] (one-hot at the nearest edge rule when the sets have one width; inputs beyond
    :data:`puma_ftc.fuzzy.FAR` widths are clipped there). Which formula a group takes depends
    on that group alone, so a batch gives every system the bits it gets alone. The sums are
    only looked at when the whole array is not within a radius of 0 where none can be small
    (one dot product of x with itself tells).

    Parameters
    ----------
    grid : RuleGrid
        Rule grid; every input must have the same number of sets K.
    """

    grid: RuleGrid
    _centre: np.ndarray = field(init=False, repr=False)
    _half_width: np.ndarray = field(init=False, repr=False)
    _neg_inv_2var: np.ndarray = field(init=False, repr=False)
    _uncertain_mean: bool = field(init=False, repr=False)
    _spread: tuple = field(init=False, repr=False)
    _reach: tuple = field(init=False, repr=False)
    _plain2: float = field(init=False, repr=False)

    def __post_init__(self):
        from puma_ftc.fuzzy import RuleGrid  # fuzzy imports this module
        if not isinstance(self.grid, RuleGrid):
            raise ValueError(f"grid must be a RuleGrid, got {type(self.grid).__name__} (one "
                             "partition per input: RuleGrid((partition, partition)))")
        if len(set(self.grid.shape)) != 1:
            raise ValueError(
                f"Basis needs the same number of sets on each input, got {self.grid.shape};"
                " use RuleGrid.firing for unequal partitions"
            )
        params = np.stack([p.params for p in self.grid.partitions], axis=1)  # (4, d, K)
        m1, m2, sigma_lower, sigma_upper = params
        half, d = 0.5 * (m2 - m1), len(m1)
        # Axis -2 of the (d, 2, K) tables: 0 = lower MF, 1 = upper MF.
        tables = {
            "_centre": (0.5 * (m1 + m2))[:, None, :],
            "_half_width": np.stack([half, -half], axis=1),
            "_neg_inv_2var": -0.5 / np.stack([sigma_lower, sigma_upper], axis=1) ** 2,
        }
        for name, table in tables.items():
            table = np.ascontiguousarray(table)
            table.flags.writeable = False
            object.__setattr__(self, name, table)
        object.__setattr__(self, "_uncertain_mean", bool((half > 0).any()))
        lo, hi = np.array([p.reach for p in self.grid.partitions]).T
        object.__setattr__(self, "_reach", (lo, hi))
        # Inputs with x.x below _plain2 are inside every reach and no (input, bound) sum of
        # memberships can fall below _TINY there: for |x_i| < r, the set k of half-width h
        # keeps exp(-(r + |c_k| + h)^2 / (2 sigma^2)) >= exp(-_PLAIN_EXPONENT).
        widest = np.sqrt(2.0 * _PLAIN_EXPONENT) * np.stack([sigma_lower, sigma_upper])
        plain = (widest - np.abs(0.5 * (m1 + m2)) - half).max(axis=-1).min()
        plain = min(plain, -lo.max(), hi.min())
        object.__setattr__(self, "_plain2", plain**2 if plain > 0 else 0.0)
        # mu[_spread[i]] places input i's (..., 2, K) memberships on rule axis i of d.
        object.__setattr__(self, "_spread", tuple(
            (Ellipsis, i, slice(None)) + tuple(slice(None) if j == i else None
                                               for j in range(d))
            for i in range(d)
        ))

    @property
    def n_rules(self):
        """Length R of W."""
        return self.grid.n_rules

    def _log_memberships(self, x):
        """-exponents, shape (..., d, 2, K), lower then upper on axis -2."""
        diff = x[..., None, None] - self._centre
        if not self._uncertain_mean:
            diff *= diff
            return diff * self._neg_inv_2var
        # |x - c| + h: distance to the farther mean; max(|x - c| - h, 0): to [m1, m2].
        d = np.abs(diff) + self._half_width
        np.maximum(d, 0.0, out=d)
        d *= d
        d *= self._neg_inv_2var
        return d

    def _evaluate(self, x):
        """W for a float array x of shape (..., d) already checked."""
        # One BLAS call tells the usual input (x.x < _plain2: no sum of memberships can
        # fall below _TINY) from NaN, inf and inputs farther out.
        if np.vdot(x, x) < self._plain2:
            mu = self._log_memberships(x)
            np.exp(mu, out=mu)
            mu /= _last_axis(np.add, mu)
        else:
            mu = self._far_memberships(x)
        return self._outer(mu, x.shape[:-1])

    def _evaluator(self, x):
        """A :class:`BufferedBasis` of W at the float buffer ``x`` (shape (..., d), refilled
        by the caller between calls): :meth:`_evaluate` with the same bits."""
        return BufferedBasis(self, x)

    def _far_memberships(self, x):
        """Normalised memberships, shape (..., d, 2, K), for any finite x: each (input,
        bound) group whose sum is at least _TINY is normalised as it stands, as near 0 (so a
        batch gives each row the bits that row gives alone); the others have their exponents
        shifted by their maximum first, which resolves the nearest set however far out x is."""
        if not np.isfinite(x).all():
            raise ValueError("x must be finite (no NaN or inf)")
        log_mu = self._log_memberships(np.clip(x, *self._reach))
        mu = np.exp(log_mu)
        total = _last_axis(np.add, mu)
        with np.errstate(divide="ignore", invalid="ignore"):  # the low groups, replaced
            mu /= total
        low = ~(total >= _TINY)[..., 0]
        if low.any():
            shifted = log_mu[low]
            shifted -= _last_axis(np.maximum, shifted)
            np.exp(shifted, out=shifted)
            shifted /= _last_axis(np.add, shifted)
            mu[low] = shifted
        if np.isnan(mu).any():  # every set's exponent was inf: inf - inf
            raise ValueError(OVERFLOW)
        return mu

    def _outer(self, mu, lead):
        """W, shape lead + (R,), from normalised memberships (..., d, 2, K): the outer
        product over the inputs, lower and upper averaged. Two inputs take one matmul of
        (K, 2) by (2, K) per system, which sums the two bounds' products as it multiplies
        (and gives each system the same bits in a batch as alone: one BLAS call of those
        sizes per system); more inputs broadcast."""
        if len(self._spread) == 2:
            w = np.matmul(mu[..., 0, :, :].swapaxes(-1, -2), mu[..., 1, :, :])
        else:
            f = mu[self._spread[0]]
            for index in self._spread[1:]:
                f = f * mu[index]
            f = f.reshape(lead + (2, -1))
            w = f[..., 0, :] + f[..., 1, :]
        w = w.reshape(lead + (-1,))
        w *= 0.5
        return w

    def batch(self, x):
        """W, shape (..., R), for many input vectors `x` of shape (..., d) sharing this
        grid: (J, d) for J joints, or (B, J, d) for B simulations of J joints."""
        x = number_array(x, "x")
        if x.ndim == 0 or x.shape[-1] != self._centre.shape[0]:
            raise ValueError(f"x must have shape (..., {len(self._centre)}), got {x.shape}")
        if x.size == 0:  # no input vector: no row of W
            return np.zeros(x.shape[:-1] + (self.n_rules,))
        return self._evaluate(x)

    def __call__(self, x):
        """W(x), shape (R,), for one input vector `x` of shape (d,), e.g. the normalised
        (e1, de1) of one joint. Bit-identical to the matching row of :meth:`batch`."""
        x = number_array(x, "x")
        if x.shape != self._centre.shape[:1]:
            raise ValueError(f"x must have shape ({self._centre.shape[0]},), got {x.shape};"
                             " use Basis.batch for several input vectors")
        return self._evaluate(x)


class BufferedBasis:
    """W of ``basis`` at its input buffer ``x`` (shape (..., d), which the caller refills
    between calls), computed in buffers made once: :meth:`Basis._evaluate` with the same
    bits. Calling it returns W, one of those buffers, valid until the next call; the caller
    may scale it in place. ``parts``: views of ``x``'s last axis, one per input, to write
    the inputs into. For the controller's hot path (three joints: ~3 µs of ~28 less per
    step, ``benchmarks/bench_aft2bc.py``); other grids than two inputs of sets with
    certain means call :meth:`Basis._evaluate`. A copy (``copy.deepcopy``, pickle) makes
    its views and buffers anew on its own ``x`` (as copied with it: the controller's)."""

    def __init__(self, basis: Basis, x: np.ndarray):
        self.basis, self.x = basis, x
        self._bind()

    def _bind(self):
        basis, x = self.basis, self.x
        self.parts = tuple(x[..., i] for i in range(x.shape[-1]))
        self._plain = len(basis._spread) == 2 and not basis._uncertain_mean
        if not self._plain:
            return
        lead, centre, scale = x.shape[:-1], basis._centre, basis._neg_inv_2var
        x_far = x[..., None, None]
        diff = np.empty(x_far.shape[:-1] + centre.shape[-1:])
        mu = np.empty(lead + scale.shape)
        first, second = mu[..., 0, :, :].swapaxes(-1, -2), mu[..., 1, :, :]
        w = np.empty(first.shape[:-1] + second.shape[-1:])
        self._buffers = (x_far, centre, scale, diff, mu, first, second, w,
                         w.reshape(lead + (-1,)))  # the last: a view of w (contiguous)

    def __getstate__(self):
        return {"basis": self.basis, "x": self.x}  # views and buffers: made anew

    def __setstate__(self, state):
        self.basis, self.x = state["basis"], state["x"]
        self._bind()

    def __call__(self):
        x, basis = self.x, self.basis
        if not self._plain or not np.vdot(x, x) < basis._plain2:  # far out, or NaN
            return basis._evaluate(x)
        x_far, centre, scale, diff, mu, first, second, w, flat = self._buffers
        np.subtract(x_far, centre, out=diff)
        np.multiply(diff, diff, out=diff)
        np.multiply(diff, scale, out=mu)
        np.exp(mu, out=mu)
        np.divide(mu, _last_axis(np.add, mu), out=mu)
        np.matmul(first, second, out=w)
        np.multiply(flat, 0.5, out=flat)
        return flat


OVERFLOW = ("the memberships are undefined at this x: every set's exponent "
            "(distance / sigma)^2 / 2 overflows there, the partition's means lying ~1e154 "
            "sigmas or more apart (puma_ftc.fuzzy.FAR); bring them closer or widen the sets")
