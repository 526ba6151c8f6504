"""Interval type-2 (IT2) fuzzy sets, rule grids and the fuzzy basis W(x) of the paper.

Pieces, each usable on its own (their code needs numpy alone; importing the module still
runs the package's ``__init__``, which loads Pinocchio):

* :class:`IT2Gaussian` -- Gaussian membership function with uncertain standard deviation
  [sigma_lower, sigma_upper] and optionally uncertain mean [m1, m2] (Mendel 2001, ch. 6).
* :class:`IT2Partition` -- K such sets on one input; :meth:`IT2Partition.uniform` gives
  the paper's five sets on the normalised interval [-1, 1] (Section 4).
* :class:`RuleGrid` -- every combination of one set per input (K1*K2*... rules), product
  t-norm, giving firing intervals [f_lower_r, f_upper_r].
* :class:`Basis` -- the paper's basis of Eqs. (22)/(25),
  W(x) = (f_lower/sum f_lower + f_upper/sum f_upper) / 2, precomputed for the controller;
  defined in :mod:`puma_ftc.fuzzy_basis`, re-exported here.
* :class:`IT2System`, :func:`set_centroid` -- a rule grid with interval consequents,
  type-reduced by KM, EKM or Nie-Tan (the algorithms: :mod:`puma_ftc.type_reduction`);
  defined in :mod:`puma_ftc.fuzzy_system`, re-exported here.

Rules are numbered in C order over the inputs (the first input varies slowest), so for
two inputs rule r = i*K2 + j pairs set i of input 1 with set j of input 2 and
f_r = mu1_i * mu2_j, i.e. f = outer(mu1, mu2).ravel().

References
----------
J. M. Mendel, "Uncertain Rule-Based Fuzzy Logic Systems", Prentice Hall, 2001.
N. N. Karnik, J. M. Mendel, Information Sciences 132 (2001) 195-220 (KM centroid).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from puma_ftc._numbers import is_finite, number_array, real_array, whole_number

# Re-exported, so that every class of the toolkit is reachable from this module; the
# type-reduction functions (centroid, nie_tan, defuzzify, ...) are in type_reduction.
from puma_ftc.fuzzy_basis import OVERFLOW, Basis  # noqa: F401
from puma_ftc.fuzzy_system import IT2System, set_centroid  # noqa: F401

__all__ = ["IT2Gaussian", "IT2Partition", "RuleGrid", "Basis", "IT2System", "set_centroid",
           "UPPER_SIGMA_PER_SPACING", "LOWER_TO_UPPER_SIGMA", "FAR", "SIGMA_RANGE"]

UPPER_SIGMA_PER_SPACING = 0.6
"""Default sigma_upper of :meth:`IT2Partition.uniform` as a fraction of centre spacing.

Neighbouring upper MFs then cross at exp(-1/2.88) = 0.71, so every point of [lo, hi]
belongs to some set with upper membership >= 0.71."""

LOWER_TO_UPPER_SIGMA = 0.8
"""Default sigma_lower / sigma_upper: neighbouring lower MFs then cross at 0.58, so the
footprint of uncertainty is 0.71 - 0.58 = 0.13 wide there and 0 at the centres."""


FAR = 1e8
"""Inputs are clipped to within FAR * (widest sigma_upper) of a partition's outermost means.

There every membership is exp(-5e15) or less, which is 0 in floating point as it is
farther out, while the exponents, shifted by their minimum (:class:`Basis`,
``RuleGrid.firing(scaled=True)``), still resolve which set is nearest: W keeps its
far-field value at every finite input (rounding, and from ~1e154 overflow, would destroy
it beyond). A partition whose means lie ~1e154 of its sigmas apart or more overflows
between them: there every exponent is inf, and :class:`Basis`, ``RuleGrid.firing(scaled=True)``
and :class:`IT2System` raise ValueError (:data:`OVERFLOW`) rather than return NaN."""


SIGMA_RANGE = (1e-150, 1e150)
"""Bounds on every standard deviation: their squares (and 1 / 2 sigma^2) stay normal
floats. Outside, a membership would be NaN at its own mean (sigma^2 underflows to 0) or
raise OverflowError."""


def _finite_float(value, name):
    """``value`` as a float if it is a finite real number (not a bool, a string or None),
    else a ValueError naming it ``name``."""
    if not is_finite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def _sigma_pair(sigma):
    """(sigma_lower, sigma_upper) from one float (a type-1 partition, also as a list of
    one) or a pair."""
    s = real_array(sigma)  # not True (1.0) nor "5" (5.0)
    if s is None or s.shape not in ((), (1,), (2,)):
        raise ValueError(f"sigma must be one float or a (sigma_lower, sigma_upper) pair, "
                         f"got {sigma!r}")
    return tuple(float(v) for v in np.broadcast_to(s.ravel() if s.ndim else s, (2,)))


def _finite_array(x, name):
    x = number_array(x, name)  # not "0.5" nor True, as the sets' parameters
    if not np.isfinite(x).all():
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    return x


def _gaussian_exponents(x, m1, m2, sigma_lower, sigma_upper):
    """(e_lower, e_upper) with lower = exp(-e_lower), upper = exp(-e_upper).

    The upper MF measures the distance from x to the interval [m1, m2] with sigma_upper
    (so it is 1 between the means); the lower MF the distance to the farther mean with
    sigma_lower (the smaller of the two Gaussians).
    """
    d_out = np.maximum(np.maximum(m1 - x, x - m2), 0.0)
    d_far = np.maximum(np.abs(x - m1), np.abs(x - m2))
    return d_far**2 / (2.0 * sigma_lower**2), d_out**2 / (2.0 * sigma_upper**2)


@dataclass(frozen=True)
class IT2Gaussian:
    """Gaussian IT2 membership function (Mendel 2001, Sections 6.2-6.3)::

        upper(x) = 1                                    for m1 <= x <= m2,
                 = exp(-(x - m)^2 / (2 sigma_upper^2))  otherwise, m the nearer mean;
        lower(x) = min over m in {m1, m2} of exp(-(x - m)^2 / (2 sigma_lower^2)).

    With m1 == m2 it is the Gaussian with uncertain standard deviation; with also
    sigma_lower == sigma_upper it is a type-1 Gaussian (lower == upper).

    Parameters
    ----------
    m1, m2 : float
        Ends of the mean interval, m1 <= m2.
    sigma_lower, sigma_upper : float
        Standard deviations of the lower and upper MF, 0 < sigma_lower <= sigma_upper,
        both within :data:`SIGMA_RANGE`.

    ValueError, naming the field, for anything else (a value that is not a finite number,
    a bool or a string included).
    """

    m1: float
    m2: float
    sigma_lower: float
    sigma_upper: float

    def __post_init__(self):
        for name in ("m1", "m2", "sigma_lower", "sigma_upper"):
            object.__setattr__(self, name, _finite_float(getattr(self, name), name))
        if self.m1 > self.m2:
            raise ValueError(f"m1 ({self.m1}) must be <= m2 ({self.m2})")
        sigmas = f"sigma_lower={self.sigma_lower}, sigma_upper={self.sigma_upper}"
        if self.sigma_lower <= 0 or self.sigma_upper <= 0:
            raise ValueError(f"sigmas must be > 0, got {sigmas}")
        if not all(SIGMA_RANGE[0] <= v <= SIGMA_RANGE[1]
                   for v in (self.sigma_lower, self.sigma_upper)):
            raise ValueError(f"sigmas must lie in [{SIGMA_RANGE[0]:g}, {SIGMA_RANGE[1]:g}] (their "
                             f"squares stay normal floats), got {sigmas}")
        if self.sigma_lower > self.sigma_upper:
            raise ValueError(f"need sigma_lower <= sigma_upper (the upper MF is the wider"
                             f" Gaussian), got {sigmas}")

    @classmethod
    def type1(cls, mean, sigma):
        """Type-1 Gaussian exp(-(x - mean)^2 / (2 sigma^2)), centre `mean`, `sigma` > 0."""
        return cls(mean, mean, sigma, sigma)

    @classmethod
    def uncertain_sigma(cls, mean, sigma_lower, sigma_upper):
        """Gaussian of fixed `mean`, std in [`sigma_lower`, `sigma_upper`]."""
        return cls(mean, mean, sigma_lower, sigma_upper)

    def bounds(self, x):
        """(lower(x), upper(x)) at finite inputs `x` (array_like), each of x's shape."""
        x = _finite_array(x, "x")
        with np.errstate(over="ignore"):  # (x - m)² overflows far out: membership 0, right
            e_lower, e_upper = _gaussian_exponents(
                x, self.m1, self.m2, self.sigma_lower, self.sigma_upper
            )
        return np.exp(-e_lower), np.exp(-e_upper)

    def lower(self, x):
        """Lower membership at `x`, as :meth:`bounds`."""
        return self.bounds(x)[0]

    def upper(self, x):
        """Upper membership at `x`, as :meth:`bounds`."""
        return self.bounds(x)[1]


@dataclass(frozen=True, eq=False)
class IT2Partition:
    """K IT2 Gaussian sets on one input, evaluated together.

    Parameters
    ----------
    sets : sequence of IT2Gaussian
        The sets, in the order their rules are numbered.
    """

    sets: tuple
    params: np.ndarray = field(init=False, repr=False)
    """(4, K) read-only array of rows m1, m2, sigma_lower, sigma_upper."""
    reach: tuple = field(init=False, repr=False)
    """(lo, hi): inputs are clipped to this interval first (see :data:`FAR`)."""

    def __post_init__(self):
        try:
            sets = () if isinstance(self.sets, IT2Gaussian) else tuple(self.sets)
        except TypeError:  # not a sequence at all
            sets = ()
        if not sets or not all(isinstance(s, IT2Gaussian) for s in sets):
            raise ValueError("sets must be a non-empty sequence of IT2Gaussian")
        params = np.array([[s.m1, s.m2, s.sigma_lower, s.sigma_upper] for s in sets]).T
        params.flags.writeable = False
        object.__setattr__(self, "sets", sets)
        object.__setattr__(self, "params", params)
        margin = FAR * params[3].max()
        object.__setattr__(self, "reach", (params[0].min() - margin, params[1].max() + margin))

    @property
    def k(self):
        """Number of sets K."""
        return len(self.sets)

    @classmethod
    def uniform(cls, k=5, lo=-1.0, hi=1.0, sigma=None, spread=0.0):
        """K sets with centres evenly spaced on [lo, hi], end points included.

        The paper (Section 4) has five sets on [-1, 1]; their even spacing, centres -1,
        -0.5, 0, 0.5, 1, and by default there sigma = (0.24, 0.30) (the rule below for a
        spacing of 0.5) are our choices (the paper prints neither; docs/scenarios.md).

        Parameters
        ----------
        k : int
            Number of sets, >= 2.
        lo, hi : float
            First and last centre, lo < hi.
        sigma : None, float or (float, float)
            (sigma_lower, sigma_upper) of every set; a single float gives a type-1
            partition. None: sigma_upper = UPPER_SIGMA_PER_SPACING * spacing and
            sigma_lower = LOWER_TO_UPPER_SIGMA * sigma_upper.
        spread : float
            Half-width of the uncertain mean: set i has means [c_i - spread, c_i + spread].
        """
        k = whole_number(k, "k", 2)
        lo, hi = _finite_float(lo, "lo"), _finite_float(hi, "hi")
        if not lo < hi:
            raise ValueError(f"need lo < hi, got lo={lo}, hi={hi}")
        if not np.isfinite(hi - lo):
            raise ValueError(f"hi - lo must be a finite number, got lo={lo}, hi={hi}")
        if _finite_float(spread, "spread") < 0:
            raise ValueError(f"spread must be >= 0, got {spread}")
        if sigma is None:
            sigma_upper = UPPER_SIGMA_PER_SPACING * (hi - lo) / (k - 1)
            sigma = (LOWER_TO_UPPER_SIGMA * sigma_upper, sigma_upper)
        sigma_lower, sigma_upper = _sigma_pair(sigma)
        centres = np.linspace(lo, hi, k)
        return cls(tuple(
            IT2Gaussian(c - spread, c + spread, sigma_lower, sigma_upper) for c in centres
        ))

    def exponents(self, x):
        """(e_lower, e_upper) at finite `x`, shape x.shape + (K,); membership = exp(-e).
        `x` is clipped to :attr:`reach` first (see :data:`FAR`)."""
        x = np.clip(_finite_array(x, "x"), *self.reach)[..., None]
        return _gaussian_exponents(x, *self.params)

    def bounds(self, x):
        """(lower, upper) memberships of every set at finite `x`, shape x.shape + (K,)."""
        e_lower, e_upper = self.exponents(x)
        return np.exp(-e_lower), np.exp(-e_upper)


@dataclass(frozen=True, eq=False)
class RuleGrid:
    """Full rule base over d inputs: one rule per combination of sets, product t-norm::

        f_lower_r = prod_i lower_{i, k_i}(x_i),  f_upper_r = prod_i upper_{i, k_i}(x_i).

    Parameters
    ----------
    partitions : sequence of IT2Partition
        One partition per input.
    """

    partitions: tuple

    def __post_init__(self):
        if isinstance(self.partitions, IT2Partition):
            raise ValueError("partitions must be a sequence of IT2Partition, one per input, "
                             "got one IT2Partition: give (partition,) for one input")
        try:
            partitions = tuple(self.partitions)
        except TypeError:  # not a sequence at all
            partitions = ()
        if not partitions or not all(isinstance(p, IT2Partition) for p in partitions):
            raise ValueError("partitions must be a non-empty sequence of IT2Partition")
        object.__setattr__(self, "partitions", partitions)

    @classmethod
    def uniform(cls, n_inputs=2, **partition_options):
        """One :meth:`IT2Partition.uniform` partition, built from `partition_options`
        (k, lo, hi, sigma, spread), on each of `n_inputs` inputs (the paper: 2, e1 and
        its time derivative)."""
        n_inputs = whole_number(n_inputs, "n_inputs", 1)
        return cls((IT2Partition.uniform(**partition_options),) * n_inputs)

    @property
    def n_inputs(self):
        """Number of inputs d."""
        return len(self.partitions)

    @property
    def shape(self):
        """(K1, K2, ...): sets per input."""
        return tuple(p.k for p in self.partitions)

    @property
    def n_rules(self):
        """R = K1 * K2 * ..."""
        return int(np.prod(self.shape))

    def firing(self, x, scaled=False):
        """Firing intervals (f_lower, f_upper), each of shape (..., R).

        Parameters
        ----------
        x : array_like, shape (..., d)
            Inputs.
        scaled : bool
            If True, multiply f_lower and f_upper by one common positive factor so that
            the largest f_upper is 1. Type reduction does not change, and the largest
            upper firing stays 1 for inputs far outside the partitions, but others can
            still underflow to 0 beside it: :meth:`log_firing` keeps them.
        """
        lower, upper = [], []
        for e_lower, e_upper in self._exponents(x):
            if scaled:
                shift = e_upper.min(axis=-1, keepdims=True)
                if not np.isfinite(shift).all():  # inf - inf below
                    raise ValueError(OVERFLOW)
                e_lower, e_upper = e_lower - shift, e_upper - shift
            lower.append(np.exp(-e_lower))
            upper.append(np.exp(-e_upper))
        return _grid(np.multiply, lower), _grid(np.multiply, upper)

    def log_firing(self, x):
        """Natural logarithms (ln f_lower, ln f_upper) of :meth:`firing`, each of shape
        (..., R), for inputs ``x`` of shape (..., d): finite where the firing itself
        underflows to 0, far outside the partitions (:class:`IT2System` type-reduces from
        them)."""
        lower, upper = [], []
        for e_lower, e_upper in self._exponents(x):
            lower.append(-e_lower)
            upper.append(-e_upper)
        return _grid(np.add, lower), _grid(np.add, upper)

    def _exponents(self, x):
        x = _finite_array(x, "x")
        if x.ndim == 0 or x.shape[-1] != self.n_inputs:
            raise ValueError(f"x must have shape (..., {self.n_inputs}), got {x.shape}")
        return [p.exponents(x[..., i]) for i, p in enumerate(self.partitions)]


def _grid(combine, memberships):
    """Every combination of per-input values [(..., K1), (..., K2), ...] by ``combine``
    (np.multiply for memberships, np.add for their logarithms): (..., K1 K2 ...)."""
    f = memberships[0]
    for mu in memberships[1:]:
        f = combine(f[..., :, None], mu[..., None, :])
        f = f.reshape(f.shape[:-2] + (f.shape[-2] * f.shape[-1],))  # a batch of 0 too
    return f
