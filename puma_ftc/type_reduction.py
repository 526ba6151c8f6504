"""Centroid type reduction for interval type-2 (IT2) fuzzy systems (numpy only).

At one input, an IT2 system with N rules has firing intervals [f_lower_n, f_upper_n]
(0 <= f_lower_n <= f_upper_n) and consequent intervals [c_left_n, c_right_n]. Its
type-reduced set is the interval [y_l, y_r] (Karnik & Mendel 2001)::

    y_l = min  sum_n f_n c_left_n  / sum_n f_n     over f_n in [f_lower_n, f_upper_n]
    y_r = max  sum_n f_n c_right_n / sum_n f_n

and the crisp output is y = (y_l + y_r) / 2. With the c sorted ascending, y_l is attained
at a *switch point* k: f_upper on the k rules with the smallest c, f_lower on the rest;
y_r the other way round. The maximum is computed here as minus the minimum of the
negated problem, so every algorithm is written once, for y_l.

The centroid of an IT2 fuzzy set sampled at points x_n with membership bounds
[mu_lower_n, mu_upper_n] is the same problem with f = mu and c_left = c_right = x.

Rules whose upper firing is 0 carry no weight in any configuration and are dropped first;
at least one rule must have f_upper > 0. Type reduction is invariant to scaling all firing
strengths by one positive factor, and every function here first divides them by the
largest f_upper (so that their sums cannot overflow).

Far outside a partition the firing strengths' ratios underflow: a lower firing can be
1e-1000 of a neighbour's upper one and still decide the interval. :func:`centroid` then
takes their logarithms (``log=True``, as :class:`IT2System` does from
``RuleGrid.log_firing``): KM's sign test forms its terms as logarithms, scaled by their
largest, and each switch point's weights are scaled on their own.

Numerics: the textbook KM test "c_j < y" is fooled when one rule carries nearly all the
weight (firing strengths spanning hundreds of decades, as far outside a partition): y
rounds onto that rule's c and KM stops at a switch point far from the minimum. Here the
test is the sign of sum_n f_n (c_n - c_j), in which rule j's own weight cancels exactly;
KM and EKM then agree with the brute force to a few ulps (see tests/test_fuzzy.py).

References
----------
N. N. Karnik, J. M. Mendel, "Centroid of a type-2 fuzzy set", Information Sciences 132
(2001) 195-220.  [KM]
D. Wu, J. M. Mendel, "Enhanced Karnik-Mendel algorithms", IEEE Trans. Fuzzy Systems 17(4)
(2009) 923-934.  [EKM]
M. Nie, W. W. Tan, "Towards an efficient type-reduction method for interval type-2 fuzzy
logic systems", Proc. IEEE Int. Conf. Fuzzy Systems (FUZZ-IEEE 2008) 1425-1432.  [NT]
"""

from __future__ import annotations

import math

import numpy as np

from ._numbers import real_array

CENTROID_METHODS = ("km", "ekm", "bruteforce")
"""Methods of :func:`centroid`; :func:`defuzzify` also accepts ``"nt"`` (Nie-Tan)."""


def _as_rules(f_lower, f_upper, c_left, c_right, log=False):
    """Validate the rule arrays; return them as 1-D float arrays of one length, the firing
    scaled so that the largest f_upper is 1 (with ``log``: they are logarithms, -inf for
    a rule that does not fire, and shifted so that the largest is 0)."""
    c_right = c_left if c_right is None else c_right
    names = ("f_lower", "f_upper", "c_left", "c_right")
    arrays = [real_array(a) for a in (f_lower, f_upper, c_left, c_right)]
    for i, (name, a) in enumerate(zip(names, arrays)):
        if a is None:  # numpy would read True as 1 and "0.2" as 0.2
            raise ValueError(f"{name} must be an array of numbers, got "
                             f"{(f_lower, f_upper, c_left, c_right)[i]!r}")
        if a.ndim != 1 or a.size == 0:
            raise ValueError(f"{name} must be a non-empty 1-D array, got shape {a.shape}")
        if log and i < 2:
            if np.isnan(a).any() or (a == np.inf).any():
                raise ValueError(f"{name} must be logarithms of firing strengths: no NaN or "
                                 "+inf (-inf for a rule that does not fire)")
        elif not np.isfinite(a).all():
            raise ValueError(f"{name} must be finite (no NaN or inf)")
    if len({a.shape for a in arrays}) != 1:
        shapes = ", ".join(f"{n}{a.shape}" for n, a in zip(names, arrays))
        raise ValueError(f"shape mismatch: {shapes}; need one entry per rule in each")
    fl, fu, cl, cr = arrays
    if not log and (fl < 0).any():
        raise ValueError("f_lower must be >= 0 (firing strengths are memberships)")
    if (fl > fu).any():
        i = int(np.argmax(fl > fu))
        raise ValueError(f"f_lower must be <= f_upper for every rule: rule {i} (from 0) has "
                         f"{float(fl[i])!r} > {float(fu[i])!r}")
    scale = fu.max()
    if not scale > (-np.inf if log else 0):
        hint = "" if log else (" (far outside the sets the firing underflows: give "
                               "RuleGrid.log_firing with log=True)")
        raise ValueError(f"at least one rule must fire: all f_upper are "
                         f"{'-inf' if log else '0'}{hint}")
    if (cl > cr).any():
        i = int(np.argmax(cl > cr))
        raise ValueError(f"c_left must be <= c_right for every rule: rule {i} (from 0) has "
                         f"{float(cl[i])!r} > {float(cr[i])!r}")
    # The result is invariant to one common factor: divide by the largest f_upper so that
    # sums cannot overflow (f near 1e308); a largest f_upper of 1 leaves every bit as is.
    if log:
        return fl - scale, fu - scale, cl, cr
    return fl / scale, fu / scale, cl, cr


_FLOAT_MAX = float(np.finfo(float).max)


def _scaled_consequents(c_left, c_right):
    """(c_left, c_right, exponent): consequents near the float limit divided by 2**exponent
    (exactly), so that their differences and weighted sums cannot overflow; undo it with
    :func:`_unscaled`. Others are returned as they are (exponent 0). The exponent is the
    smallest that brings them under the limit, so small consequents beside them keep
    their bits (down to 2**exponent times the smallest normal float)."""
    big = max(np.abs(c_left).max(), np.abs(c_right).max())
    limit = _FLOAT_MAX / (4 * len(c_left))  # every sum below stays under half the limit
    if big < limit:
        return c_left, c_right, 0
    exponent = math.frexp(big)[1] - math.frexp(limit)[1] + 1  # big / 2**exponent < limit
    return np.ldexp(c_left, -exponent), np.ldexp(c_right, -exponent), exponent


def _unscaled(y, exponent, lo, hi):
    """``y`` computed from consequents scaled by :func:`_scaled_consequents`, times
    2**exponent; first kept within [lo, hi] (the scaled consequents' range, where every
    centroid lies), as rounding may leave it by an ulp, and past the float limit."""
    if exponent == 0:
        return y
    return math.ldexp(min(max(y, lo), hi), exponent)


def _switch_weights(f_lower, f_upper, k):
    """Weights at switch point k of the minimum: f_upper on rules [0, k), f_lower after
    (their logarithms, from logarithms)."""
    return np.concatenate((f_upper[:k], f_lower[k:]))


def _mean(c, w, log=False):
    """sum w c / sum w; from logarithms (``log``) the weights scaled so that the largest
    is 1 (a switch point k >= 1 keeps one finite: rule 0's f_upper)."""
    if log:
        w = np.exp(w - w.max())
    return float(w @ c / w.sum())


def _switch_index(c, y):
    """k in [1, N] with c[k-1] <= y < c[k]: how many rules take f_upper for the minimum.

    k >= 1 keeps the denominator positive (all f_upper > 0 after dropping silent rules),
    and loses nothing: giving the smallest c its upper weight never raises the minimum.
    """
    return min(max(int(np.searchsorted(c, y, side="right")), 1), len(c))


def _upper_count(c, w, log=False):
    """As :func:`_switch_index` for y = sum w c / sum w, decided without rounding y.

    sign(y - c_j) = sign(s_j), s_j = sum_n w_n (c_n - c_j). Rule j's own weight drops out
    exactly, so the test stays right when one rule carries nearly all the weight: y then
    rounds onto that rule's c although the exact y lies below it, and comparing with the
    rounded y can stop KM far from the minimum (firing strengths that span many decades,
    as far outside a partition, do this). From logarithms (``log``), where some weight is
    below e^-690 of the largest, each term w_n |c_n - c_j| is formed as a logarithm and
    scaled by the largest term, so that weights too small beside the largest weight to
    be represented still decide; else the weights are exponentiated and the test is the
    linear one. s_j does not increase with j (c ascending), so bisection finds the count
    in O(N log N) time and O(N) memory.
    """
    if log:
        fires = w[w > -np.inf]
        if fires.min() - fires.max() > -690.0:  # every weight a normal float beside the
            w, log = np.exp(w - fires.max()), False  # largest (e^-690 ~ 1e-300): linear
    lo, hi = 0, len(c)  # s_j > 0 for j < lo; s_j <= 0 for j >= hi
    while lo < hi:
        mid = (lo + hi) // 2
        d = c - c[mid]
        if log:  # each term w_n |d_n| as a logarithm, scaled by the largest: none underflows
            keep = d != 0  # that decides (rule j's own, d = 0, would often be the largest)
            terms = w[keep] + np.log(np.abs(d[keep]))
            top = terms.max(initial=-np.inf)
            positive = top > -np.inf and np.sign(d[keep]) @ np.exp(terms - top) > 0
        else:
            positive = w @ d > 0
        if positive:
            lo = mid + 1
        else:
            hi = mid
    return min(max(lo, 1), len(w))


def _km_from(c, f_lower, f_upper, k, log=False):
    """KM steps from switch point k until it stops moving; y there.

    At most N steps in exact arithmetic (Karnik & Mendel 2001); N+1 guards against a
    two-cycle between switch points whose y differ by rounding only.
    """
    for _ in range(len(c) + 1):
        k_new = _upper_count(c, _switch_weights(f_lower, f_upper, k), log)
        if k_new == k:
            break
        k = k_new
    return _mean(c, _switch_weights(f_lower, f_upper, k), log)


def _km_min(c, f_lower, f_upper, log=False):
    """Karnik-Mendel for min sum f c / sum f, c ascending: start from the switch point
    of f = (f_lower + f_upper)/2, then alternate y(k) and k(y) until k is fixed."""
    mid = np.logaddexp(f_lower, f_upper) if log else 0.5 * (f_lower + f_upper)
    return _km_from(c, f_lower, f_upper, _upper_count(c, mid, log), log)


def _ekm_min(c, f_lower, f_upper, k, log=False):
    """Enhanced KM (Wu & Mendel 2009) for min sum f c / sum f; c ascending.

    Starts at switch point k (their k = round(N/2.4) for y_l) and updates numerator a and
    denominator b incrementally over the rules that change side. Those updates cancel
    badly when firing strengths span many decades, so b is re-summed if it stops being
    positive, and the final switch point is certified (and if need be moved) by the
    rounding-proof KM step of :func:`_km_from`, usually in one O(N log N) bisection.
    From logarithms (``log``) the updates run on the firing itself (largest f_upper 1),
    and the certification on the logarithms.
    """
    n = len(c)
    log_lower, log_upper = f_lower, f_upper
    if log:
        f_lower, f_upper = np.exp(f_lower), np.exp(f_upper)
    k = min(max(k, 1), n)
    w = _switch_weights(f_lower, f_upper, k)
    a, b = w @ c, w.sum()
    delta = f_upper - f_lower
    for _ in range(n + 1):
        if not b > 0:  # from logarithms, every weight may underflow: KM decides
            break
        k_new = _switch_index(c, a / b)
        if k_new == k:
            break
        lo, hi = min(k, k_new), max(k, k_new)
        sign = 1.0 if k_new > k else -1.0
        a += sign * (c[lo:hi] @ delta[lo:hi])
        b += sign * delta[lo:hi].sum()
        k = k_new
        if not b > 0:
            w = _switch_weights(f_lower, f_upper, k)
            a, b = w @ c, w.sum()
    return _km_from(c, log_lower, log_upper, k, log)


def _bruteforce_min(c, f_lower, f_upper, log=False):
    """Try every switch point k = 0..N; c ascending. Reference for KM and EKM."""
    n = len(c)
    takes_upper = np.tri(n + 1, n, -1, dtype=bool)  # row k: True on columns < k
    weights = np.where(takes_upper, f_upper, f_lower)
    if log:  # each switch point scaled on its own: its largest weight 1
        top = weights.max(axis=1, keepdims=True)
        weights = np.exp(weights - np.where(np.isfinite(top), top, 0.0))
    sums = weights.sum(axis=1)
    fires = sums > 0
    return float(np.min((weights @ c)[fires] / sums[fires]))


def _min_endpoint(c, f_lower, f_upper, method, ekm_start, log):
    order = np.argsort(c, kind="stable")
    c, f_lower, f_upper = c[order], f_lower[order], f_upper[order]
    if len(c) == 1:
        return float(c[0])
    if method == "bruteforce":
        return _bruteforce_min(c, f_lower, f_upper, log)
    if method == "km":
        return _km_min(c, f_lower, f_upper, log)
    return _ekm_min(c, f_lower, f_upper, ekm_start, log)


def centroid(f_lower, f_upper, c_left, c_right=None, method="km", log=False):
    """Type-reduced interval [y_l, y_r] of an IT2 system (centroid type reduction).

    Parameters
    ----------
    f_lower, f_upper : array_like, shape (N,)
        Lower and upper firing strengths, 0 <= f_lower <= f_upper, some f_upper > 0.
    c_left, c_right : array_like, shape (N,)
        Consequent interval of each rule, c_left <= c_right. ``c_right=None`` means crisp
        consequents (c_right = c_left), as in the centroid of an IT2 set.
    method : {"km", "ekm", "bruteforce"}
        Karnik-Mendel, Enhanced KM (Wu & Mendel 2009) or the try-every-switch-point
        reference. All three return the same interval up to rounding. KM and EKM need
        O(N) memory; the reference builds an (N+1, N) array (for checks on small N).
    log : bool
        f_lower and f_upper are natural logarithms of the firing strengths (-inf for a
        rule that does not fire), as from :meth:`puma_ftc.fuzzy.RuleGrid.log_firing`:
        the interval is then exact also where the strengths' ratios underflow (far
        outside a partition, where a lower firing can be 1e-1000 of an upper one).

    Returns
    -------
    (y_l, y_r) : tuple of float
        y_l <= y_r always (where rounding would invert a point interval by a few ulps,
        both are its midpoint).

    Consequents near the float limit (up to ±1.8e308) are handled by scaling them by a
    power of 2, which is exact. ValueError for arrays that are not numbers, of other
    lengths, not finite, f_lower > f_upper, c_left > c_right, or no rule firing.
    """
    if method not in CENTROID_METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {CENTROID_METHODS}")
    fl, fu, cl, cr = _as_rules(f_lower, f_upper, c_left, c_right, log)
    fires = fu > (-np.inf if log else 0)
    fl, fu, cl, cr = fl[fires], fu[fires], cl[fires], cr[fires]
    cl, cr, exponent = _scaled_consequents(cl, cr)
    lo, hi = float(cl.min()), float(cr.max())
    n = len(fl)
    # EKM starting points of Wu & Mendel (2009); for y_r mirrored onto the negated problem.
    y_l = _unscaled(_min_endpoint(cl, fl, fu, method, int(n / 2.4 + 0.5), log), exponent,
                    lo, hi)
    y_r = _unscaled(-_min_endpoint(-cr, fl, fu, method, n - int(n / 1.7 + 0.5), log),
                    exponent, lo, hi)
    if y_l > y_r:  # only by rounding, when the interval is a point (lower = upper, crisp c)
        y_l = y_r = 0.5 * y_l + 0.5 * y_r  # not (y_l + y_r) / 2: that overflows near the limit
    return y_l, y_r


def centroid_km(f_lower, f_upper, c_left, c_right=None):
    """[y_l, y_r] by the Karnik-Mendel algorithm; parameters as :func:`centroid`.

    Parameters
    ----------
    f_lower, f_upper, c_left, c_right : array_like, shape (N,)
        See :func:`centroid`.
    """
    return centroid(f_lower, f_upper, c_left, c_right, method="km")


def centroid_ekm(f_lower, f_upper, c_left, c_right=None):
    """[y_l, y_r] by the Enhanced KM algorithm; parameters as :func:`centroid`.

    Parameters
    ----------
    f_lower, f_upper, c_left, c_right : array_like, shape (N,)
        See :func:`centroid`.
    """
    return centroid(f_lower, f_upper, c_left, c_right, method="ekm")


def centroid_bruteforce(f_lower, f_upper, c_left, c_right=None):
    """[y_l, y_r] by sorting and trying all N+1 switch points (the reference).

    Parameters
    ----------
    f_lower, f_upper, c_left, c_right : array_like, shape (N,)
        See :func:`centroid`.
    """
    return centroid(f_lower, f_upper, c_left, c_right, method="bruteforce")


def nie_tan(f_lower, f_upper, c_left, c_right=None, log=False):
    """Closed-form Nie-Tan output (Nie & Tan 2008), no iteration::

        y = sum_n (f_lower_n + f_upper_n) c_n / sum_n (f_lower_n + f_upper_n),
        c_n = (c_left_n + c_right_n) / 2.

    It always lies in the KM interval [y_l, y_r] but is not its midpoint in general.

    Parameters
    ----------
    f_lower, f_upper, c_left, c_right : array_like, shape (N,)
        See :func:`centroid`.
    log : bool
        The firing strengths are logarithms, as in :func:`centroid`.
    """
    fl, fu, cl, cr = _as_rules(f_lower, f_upper, c_left, c_right, log)
    cl, cr, exponent = _scaled_consequents(cl, cr)
    f = np.exp(np.logaddexp(fl, fu)) if log else fl + fu
    y = float(f @ (0.5 * (cl + cr)) / f.sum())
    return _unscaled(y, exponent, float(0.5 * (cl + cr).min()), float(0.5 * (cl + cr).max()))


def defuzzify(f_lower, f_upper, c_left, c_right=None, method="km", log=False):
    """Crisp output: (y_l + y_r)/2 of :func:`centroid`, or the Nie-Tan closed form.

    Parameters
    ----------
    f_lower, f_upper, c_left, c_right : array_like, shape (N,)
        See :func:`centroid`.
    method : {"km", "ekm", "bruteforce", "nt"}
        Centroid method, or ``"nt"`` for :func:`nie_tan`.
    log : bool
        The firing strengths are logarithms, as in :func:`centroid`.
    """
    methods = CENTROID_METHODS + ("nt",)
    if method not in methods:
        raise ValueError(f"unknown method {method!r}; choose one of {methods}")
    if method == "nt":
        return nie_tan(f_lower, f_upper, c_left, c_right, log)
    y_l, y_r = centroid(f_lower, f_upper, c_left, c_right, method=method, log=log)
    return 0.5 * y_l + 0.5 * y_r  # not (y_l + y_r) / 2: that overflows near the float limit


def __getattr__(name):
    """IT2System and set_centroid, which moved to :mod:`puma_ftc.fuzzy_system` (importing
    it here at the top would be a cycle), still importable from here."""
    if name in ("IT2System", "set_centroid"):
        from . import fuzzy_system
        return getattr(fuzzy_system, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
