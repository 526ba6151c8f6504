"""Identities for puma_ftc.fuzzy (IT2 sets, rule grids, the basis W) and type reduction."""

import inspect
import itertools
import re

import numpy as np
import pytest

from puma_ftc import fuzzy
from puma_ftc import type_reduction as tr
from puma_ftc.fuzzy import Basis, IT2Gaussian, IT2Partition, IT2System, RuleGrid, set_centroid

TOL = 1e-12


def random_rules(rng, n, kind="plain"):
    """Random firing intervals 0 <= f_lower <= f_upper and consequent intervals.

    kind="ties": values from a coarse lattice, so consequents coincide and some rules have
    f_lower == f_upper, f_lower == 0 or f_upper == 0 (one rule always fires).
    kind="wide": firing strengths spread over 300 orders of magnitude, as far from the
    partitions' centres, where incremental sums (EKM) cancel badly.
    """
    if kind == "ties":
        f = rng.integers(0, 4, size=(2, n)) / 3.0
        c = rng.integers(-3, 4, size=(2, n)) / 2.0
    else:
        f = rng.uniform(0.0, 1.0, size=(2, n))
        if kind == "wide":
            f = 10.0 ** rng.uniform(-300, 0, size=(2, n))
        c = rng.uniform(-5.0, 5.0, size=(2, n))
    f_lower, f_upper = np.sort(f, axis=0)
    f_upper[rng.integers(n)] = max(f_upper.max(), 0.5)
    c_left, c_right = np.sort(c, axis=0)
    return f_lower, f_upper, c_left, c_right


def vertex_extremes(f_lower, f_upper, c_left, c_right):
    """min and max over all 2**N vertices of the firing box: needs no switch-point theory."""
    y_l, y_r = np.inf, -np.inf
    for pick in itertools.product((0, 1), repeat=len(f_lower)):
        f = np.where(pick, f_upper, f_lower)
        if f.sum() > 0:
            y_l = min(y_l, f @ c_left / f.sum())
            y_r = max(y_r, f @ c_right / f.sum())
    return y_l, y_r


# ---------------------------------------------------------------- type reduction


@pytest.mark.parametrize("kind", ["plain", "ties", "wide"])
def test_km_and_ekm_equal_bruteforce_on_random_systems(kind):
    rng = np.random.default_rng(["plain", "ties", "wide"].index(kind))
    for _ in range(300):
        rules = random_rules(rng, int(rng.integers(2, 41)), kind)
        reference = tr.centroid_bruteforce(*rules)
        assert reference[0] <= reference[1]
        for method in (tr.centroid_km, tr.centroid_ekm):
            np.testing.assert_allclose(method(*rules), reference, rtol=0, atol=TOL)


def test_ekm_reaches_the_switch_point_itself_before_km_certifies_it(monkeypatch):
    """EKM's answer is certified by KM steps (``_km_from``), which would also repair a
    wrong EKM update, so the equality with brute force above cannot see one: on
    well-conditioned systems (firing strengths within one decade) the switch point EKM
    hands over must already be KM's fixed point."""
    handed, km_from = [], tr._km_from

    def certify(c, f_lower, f_upper, k, log=False):
        w = tr._switch_weights(f_lower, f_upper, k)
        handed.append(tr._upper_count(c, np.exp(w) if log else w) == k)
        return km_from(c, f_lower, f_upper, k, log)
    monkeypatch.setattr(tr, "_km_from", certify)
    rng = np.random.default_rng(11)
    for _ in range(300):
        n = int(rng.integers(2, 41))
        upper = rng.uniform(0.1, 1.0, n)
        rules = upper * rng.uniform(0.1, 1.0, n), upper, *np.sort(rng.normal(size=(2, n)), 0)
        tr.centroid(*rules, method="ekm")
    assert len(handed) == 600 and all(handed)


def test_bruteforce_equals_enumeration_of_all_vertices():
    rng = np.random.default_rng(7)
    for trial in range(150):
        rules = random_rules(rng, int(rng.integers(1, 9)), ("plain", "ties", "wide")[trial % 3])
        np.testing.assert_allclose(
            tr.centroid_bruteforce(*rules), vertex_extremes(*rules), rtol=0, atol=TOL
        )


def test_single_rule_is_its_consequent_interval():
    for method in tr.CENTROID_METHODS:
        assert tr.centroid([0.2], [0.5], [1.5], [2.0], method=method) == (1.5, 2.0)
        assert tr.defuzzify([0.0], [0.5], [1.5], [2.0], method=method) == 1.75


def test_all_firing_equal_gives_plain_means_of_the_consequents():
    rng = np.random.default_rng(3)
    c_left = rng.uniform(-1, 1, 17)
    c_right = c_left + rng.uniform(0, 1, 17)
    f = np.full(17, 0.3)
    for method in tr.CENTROID_METHODS:
        np.testing.assert_allclose(
            tr.centroid(f, f, c_left, c_right, method), (c_left.mean(), c_right.mean()),
            rtol=0, atol=TOL,
        )


def test_silent_rules_are_ignored_and_rule_order_does_not_matter():
    rng = np.random.default_rng(11)
    f_lower, f_upper, c_left, c_right = random_rules(rng, 12)
    order = rng.permutation(12)
    silent = np.zeros(5)
    for method in tr.CENTROID_METHODS:
        y = tr.centroid(f_lower, f_upper, c_left, c_right, method)
        y_perm = tr.centroid(f_lower[order], f_upper[order], c_left[order], c_right[order],
                             method)
        y_silent = tr.centroid(np.r_[f_lower, silent], np.r_[f_upper, silent],
                               np.r_[c_left, rng.uniform(-9, 9, 5)],
                               np.r_[c_right, rng.uniform(9, 10, 5)], method)
        np.testing.assert_allclose(y_perm, y, rtol=0, atol=TOL)
        np.testing.assert_allclose(y_silent, y, rtol=0, atol=TOL)


def test_centroid_is_invariant_to_scaling_the_firing():
    rng = np.random.default_rng(5)
    f_lower, f_upper, c_left, c_right = random_rules(rng, 20)
    for method in tr.CENTROID_METHODS:
        np.testing.assert_allclose(
            tr.centroid(1e-200 * f_lower, 1e-200 * f_upper, c_left, c_right, method),
            tr.centroid(f_lower, f_upper, c_left, c_right, method), rtol=0, atol=TOL,
        )


def test_firing_strengths_near_overflow_give_the_scaled_answer():
    for method in tr.CENTROID_METHODS:
        assert tr.centroid([1e308, 1e308], [1e308, 1e308], [0.0, 1.0], method=method) == (0.5, 0.5)
    assert tr.nie_tan([1e308, 1e308], [1e308, 1e308], [0.0, 1.0]) == 0.5


def _exact_extremes(f_lower, f_upper, c_left, c_right):
    """min and max over all 2**N vertices in exact rational arithmetic (no overflow)."""
    from fractions import Fraction
    fl, fu, cl, cr = ([Fraction(float(v)) for v in a] for a in (f_lower, f_upper, c_left, c_right))
    lows, highs = [], []
    for pick in itertools.product((0, 1), repeat=len(fl)):
        f = [u if p else lo for p, lo, u in zip(pick, fl, fu)]
        if sum(f) > 0:
            lows.append(sum(a * b for a, b in zip(f, cl)) / sum(f))
            highs.append(sum(a * b for a, b in zip(f, cr)) / sum(f))
    return float(min(lows)), float(max(highs))


def test_consequents_near_the_float_limit_give_the_exact_interval():
    """Their differences and weighted sums overflowed: (inf, inf), NaN, or a wrong finite
    y_r (1.006e308 for the exact 1.142e308, with only a RuntimeWarning)."""
    from fractions import Fraction
    rng = np.random.default_rng(308)
    case = ([0.1, 0.26, 0.08], [1.0, 0.39, 0.43], [-4.7e307, 1.5e308, -1.4e308],
            [9.2e307, 1.7e308, -1.3e308])
    systems = [case] + [random_rules(rng, int(rng.integers(1, 7))) for _ in range(60)]
    for k, rules in enumerate(systems):
        rules = list(rules)
        if k:  # consequents of up to 1.7e308
            rules[2:] = np.sort(1.7e308 * rng.uniform(-1.0, 1.0, (2, len(rules[0]))), axis=0)
        exact = _exact_extremes(*rules)
        rounding = 1e-14 * np.abs(rules[2:]).max()  # sums of terms of either sign cancel
        with np.errstate(all="raise"):
            for method in tr.CENTROID_METHODS:
                np.testing.assert_allclose(tr.centroid(*rules, method=method), exact,
                                           rtol=1e-14, atol=rounding, err_msg=method)
            fl, fu, cl, cr = ([Fraction(float(v)) for v in a] for a in rules)
            nt = sum((a + b) * (c + d) / 2 for a, b, c, d in zip(fl, fu, cl, cr)) / sum(fl + fu)
            assert tr.nie_tan(*rules) == pytest.approx(float(nt), rel=1e-14, abs=rounding)
    assert tr.centroid([1, 1], [1, 1], [1.7e308, 1.7e308]) == (1.7e308, 1.7e308)
    top = np.finfo(float).max
    for method in tr.CENTROID_METHODS:  # every consequent the largest float: it, exactly
        assert tr.centroid([0.1, 0.2, 0.1], [1.0, 0.3, 0.9], [top] * 3, method=method) == \
            (top, top)  # an OverflowError (the scaled result rounded past it) before
        assert tr.centroid(np.linspace(0.1, 0.5, 6), np.ones(6), [1.7e308] * 6,
                           method=method) == (1.7e308, 1.7e308)
        # small consequents beside a huge one keep their bits (they were scaled to 0)
        for small in (0.1, 1e-10, 1e-300):
            assert tr.centroid([0, 1], [1, 1], [1e308, small], method=method)[0] == small
    assert tr.nie_tan([0.1, 0.2, 0.1], [1.0, 0.3, 0.9], [top] * 3) == top
    # a point interval and the crisp output: (y_l + y_r) / 2 overflowed to inf
    f = [0.3948659916422025, 0.36377613500371564, 0.5594710737095259, 0.6996536475599279,
         0.7540033737267129]  # rounding inverts this point interval's y_l and y_r
    c = [1.3819583826699607e+308, 1.7487700451989668e+308, 1.56985561832651e+308,
         1.3880924169842157e+308, 1.3421270325056622e+308]
    y_l, y_r = tr.centroid(f, f, c)
    assert y_l == y_r and np.isfinite(y_l)
    y_l, y_r = tr.centroid([0.5, 1], [1, 1], [1.7e308, 1.75e308])
    assert tr.defuzzify([0.5, 1], [1, 1], [1.7e308, 1.75e308]) == 0.5 * y_l + 0.5 * y_r < np.inf
    system = IT2System(RuleGrid.uniform(n_inputs=1, k=3), np.full(3, 1.7e308))
    assert system.output([0.1]) == 1.7e308
    # ordinary consequents keep every bit (not scaled)
    rules = random_rules(np.random.default_rng(1), 12)
    assert tr._scaled_consequents(*rules[2:])[2] == 0


def test_nie_tan_equals_its_formula_and_lies_in_the_km_interval():
    rng = np.random.default_rng(2008)
    for _ in range(200):
        f_lower, f_upper, c_left, c_right = random_rules(rng, int(rng.integers(1, 30)))
        f = f_lower + f_upper
        expected = np.sum(f * (c_left + c_right) / 2) / np.sum(f)
        y_nt = tr.nie_tan(f_lower, f_upper, c_left, c_right)
        assert abs(y_nt - expected) <= TOL
        assert tr.defuzzify(f_lower, f_upper, c_left, c_right, method="nt") == y_nt
        y_l, y_r = tr.centroid_km(f_lower, f_upper, c_left, c_right)
        assert y_l - TOL <= y_nt <= y_r + TOL


def test_type1_limit_km_collapses_to_the_weighted_average():
    rng = np.random.default_rng(1)
    for _ in range(100):
        n = int(rng.integers(1, 30))
        f, c = rng.uniform(0.01, 1, n), rng.uniform(-3, 3, n)
        weighted_average = np.sum(f * c) / np.sum(f)
        for method in tr.CENTROID_METHODS:
            y_l, y_r = tr.centroid(f, f, c, method=method)
            assert abs(y_l - weighted_average) <= TOL and abs(y_r - weighted_average) <= TOL
            assert y_l <= y_r  # rounding inverted about a third of these point intervals
        assert abs(tr.nie_tan(f, f, c) - weighted_average) <= TOL


def test_defuzzify_is_the_midpoint_of_the_interval():
    rng = np.random.default_rng(9)
    rules = random_rules(rng, 15)
    for method in tr.CENTROID_METHODS:
        y_l, y_r = tr.centroid(*rules, method=method)
        assert tr.defuzzify(*rules, method=method) == 0.5 * (y_l + y_r)


# ---------------------------------------------------------------- membership functions


def test_lower_membership_never_exceeds_upper():
    rng = np.random.default_rng(4)
    x = np.r_[rng.uniform(-3, 3, 500), -1e6, 1e6, 0.0]
    for _ in range(50):
        m1, m2 = np.sort(rng.uniform(-1, 1, 2)) * rng.integers(0, 2)
        sigma_lower, sigma_upper = np.sort(rng.uniform(0.05, 1, 2))
        lower, upper = IT2Gaussian(m1, m2, sigma_lower, sigma_upper).bounds(x)
        assert np.all(0 <= lower) and np.all(lower <= upper) and np.all(upper <= 1)


def test_uncertain_sigma_matches_the_two_gaussians_and_peaks_at_the_centre():
    mf = IT2Gaussian.uncertain_sigma(0.3, 0.2, 0.5)
    x = np.linspace(-2, 2, 101)
    np.testing.assert_allclose(mf.lower(x), np.exp(-(x - 0.3) ** 2 / (2 * 0.2**2)), rtol=1e-15)
    np.testing.assert_allclose(mf.upper(x), np.exp(-(x - 0.3) ** 2 / (2 * 0.5**2)), rtol=1e-15)
    assert mf.upper(0.3) == 1.0 and mf.lower(0.3) == 1.0
    with np.errstate(all="raise"):  # far out: membership 0, without an overflow warning
        lower, upper = mf.bounds(np.array([1e200, -1e300]))
    assert not lower.any() and not upper.any()


def test_uncertain_mean_has_a_flat_top_and_lower_is_the_smaller_gaussian():
    mf = IT2Gaussian(m1=-0.2, m2=0.4, sigma_lower=0.3, sigma_upper=0.3)
    inside = np.linspace(-0.2, 0.4, 31)
    np.testing.assert_array_equal(mf.upper(inside), 1.0)
    x = np.linspace(-2, 2, 201)
    g1, g2 = (np.exp(-(x - m) ** 2 / (2 * 0.3**2)) for m in (-0.2, 0.4))
    np.testing.assert_allclose(mf.lower(x), np.minimum(g1, g2), rtol=1e-15)
    outside = np.abs(x - 0.1) > 0.3
    np.testing.assert_allclose(mf.upper(x)[outside], np.maximum(g1, g2)[outside], rtol=1e-15)
    assert mf.lower(0.1) < 1.0


def test_type1_gaussian_has_equal_bounds():
    mf = IT2Gaussian.type1(0.5, 0.25)
    x = np.linspace(-1, 2, 50)
    lower, upper = mf.bounds(x)
    np.testing.assert_array_equal(lower, upper)
    np.testing.assert_allclose(upper, np.exp(-(x - 0.5) ** 2 / (2 * 0.25**2)), rtol=1e-15)


def test_uniform_partition_is_the_papers_five_sets_with_documented_sigmas():
    partition = IT2Partition.uniform()
    assert partition.k == 5
    np.testing.assert_allclose([s.m1 for s in partition.sets], [-1, -0.5, 0, 0.5, 1])
    spacing = 0.5
    sigma_upper = fuzzy.UPPER_SIGMA_PER_SPACING * spacing
    for s in partition.sets:
        assert s.m1 == s.m2
        assert s.sigma_upper == pytest.approx(0.3) == pytest.approx(sigma_upper)
        assert s.sigma_lower == pytest.approx(fuzzy.LOWER_TO_UPPER_SIGMA * sigma_upper)
    # The documented crossing of neighbouring upper MFs halfway between centres.
    assert partition.sets[0].upper(-0.75) == pytest.approx(np.exp(-1 / 2.88))


def test_uniform_partition_places_each_mean_interval_around_its_centre():
    partition = IT2Partition.uniform(k=4, lo=-2, hi=4, sigma=(0.4, 0.9), spread=0.1)
    np.testing.assert_allclose([(s.m1, s.m2) for s in partition.sets],
                               [(-2.1, -1.9), (-0.1, 0.1), (1.9, 2.1), (3.9, 4.1)], atol=1e-15)
    assert all((s.sigma_lower, s.sigma_upper) == (0.4, 0.9) for s in partition.sets)


def test_partition_evaluates_each_set():
    partition = IT2Partition.uniform(k=4, lo=-2, hi=3, sigma=(0.4, 0.9), spread=0.1)
    x = np.random.default_rng(0).uniform(-4, 5, (6, 7))
    lower, upper = partition.bounds(x)
    assert lower.shape == upper.shape == (6, 7, 4)
    for k, mf in enumerate(partition.sets):
        np.testing.assert_array_equal(lower[..., k], mf.lower(x))
        np.testing.assert_array_equal(upper[..., k], mf.upper(x))


# ---------------------------------------------------------------- rule grid and basis


def test_rule_order_is_the_outer_product_first_input_slowest():
    grid = RuleGrid((IT2Partition.uniform(k=3), IT2Partition.uniform(k=4, sigma=0.3)))
    x = np.array([0.2, -0.6])
    f_lower, f_upper = grid.firing(x)
    assert grid.n_rules == 12 and f_lower.shape == (12,)
    (l1, u1), (l2, u2) = (p.bounds(xi) for p, xi in zip(grid.partitions, x))
    np.testing.assert_allclose(f_lower, np.outer(l1, l2).ravel(), rtol=1e-15)
    np.testing.assert_allclose(f_upper, np.outer(u1, u2).ravel(), rtol=1e-15)
    assert np.all(f_lower <= f_upper)


def test_scaled_firing_is_a_common_positive_multiple():
    grid = RuleGrid.uniform(spread=0.05)
    x = np.array([0.7, -1.3])
    f_lower, f_upper = grid.firing(x)
    s_lower, s_upper = grid.firing(x, scaled=True)
    assert s_upper.max() == 1.0
    factor = s_upper / f_upper
    np.testing.assert_allclose(factor, factor[0], rtol=1e-12)
    np.testing.assert_allclose(s_lower, factor[0] * f_lower, rtol=1e-12)


BASES = {
    "paper": Basis(RuleGrid.uniform()),
    "uncertain mean": Basis(RuleGrid.uniform(spread=0.1)),
    "three inputs": Basis(RuleGrid.uniform(n_inputs=3, k=3, sigma=(0.3, 0.5))),
    "nine sets": Basis(RuleGrid.uniform(k=9)),  # numpy sums 8 or more terms pairwise
    # certain and uncertain means in one partition (one test of "any set uncertain")
    "mixed means": Basis(RuleGrid((IT2Partition((IT2Gaussian(-1.1, -0.9, 0.3, 0.4),
                                                  IT2Gaussian.uncertain_sigma(0.0, 0.3, 0.4),
                                                  IT2Gaussian.type1(1.0, 0.4))),
                                   IT2Partition.uniform(k=3)))),
}


def random_inputs(rng, shape):
    """Mostly in [-1.5, 1.5], some far outside the partitions."""
    x = rng.uniform(-1.5, 1.5, shape)
    far = rng.random(shape) < 0.2
    x[far] = rng.choice([-1e12, -1e3, -30.0, 7.0, 1e4, 1e100], size=far.sum())
    return x


@pytest.mark.parametrize("name", BASES)
def test_basis_is_a_partition_of_unity_everywhere(name):
    basis = BASES[name]
    d = basis.grid.n_inputs
    w = basis.batch(random_inputs(np.random.default_rng(0), (2000, d)))
    assert w.shape == (2000, basis.n_rules)
    assert np.all(w >= 0)
    np.testing.assert_allclose(w.sum(axis=-1), 1.0, rtol=0, atol=1e-14)


@pytest.mark.parametrize("name", BASES)
def test_basis_equals_the_papers_definition(name):
    basis = BASES[name]
    rng = np.random.default_rng(1)
    for x in rng.uniform(-3, 3, (200, basis.grid.n_inputs)):
        f_lower, f_upper = basis.grid.firing(x)
        expected = 0.5 * (f_lower / f_lower.sum() + f_upper / f_upper.sum())
        np.testing.assert_allclose(basis(x), expected, rtol=1e-12, atol=1e-300)


def test_basis_far_outside_is_the_corner_rule():
    expected = np.zeros(25)
    expected[4 * 5 + 0] = 1.0
    # Up to 1e15 the exponents resolve the nearest set by themselves; from 1e16 rounding
    # made every set equally near, and from ~1e154 the squares overflowed, before inputs
    # were clipped to the partitions' reach (fuzzy.FAR).
    for far in (1e6, 1e16, 1e100, 1e300, np.finfo(float).max):
        x = np.array([far, -far])
        np.testing.assert_array_equal(BASES["paper"](x), expected)
        np.testing.assert_array_equal(BASES["paper"].batch(np.tile(x, (500, 1)))[-1], expected)
        f_lower, f_upper = RuleGrid.uniform().firing(x, scaled=True)
        assert np.isfinite(f_upper).all() and f_upper.argmax() == 20 and f_upper.max() == 1.0
        system = IT2System(RuleGrid.uniform(sigma=0.3), np.arange(25.0))
        assert system.output(x) == 20.0


def _softmax_basis(grid, x):
    """W of Eq. (22) from each input's exponents by log-sum-exp: defined where every
    membership underflows."""
    w = 0.0
    for bound in (0, 1):
        f = np.ones(1)
        for i, partition in enumerate(grid.partitions):
            e = -partition.exponents(np.float64(x[i]))[bound]
            p = np.exp(e - e.max())
            f = np.outer(f, p / p.sum()).ravel()
        w = w + 0.5 * f
    return w


NARROW = Basis(RuleGrid.uniform(sigma=(0.004, 0.005)))  # memberships underflow between sets
NARROW_SPREAD = Basis(RuleGrid.uniform(sigma=(0.004, 0.0048), spread=0.04))  # means 10 σ wide


def test_basis_between_narrow_sets_where_every_membership_underflows():
    assert np.exp(-NARROW.grid.partitions[0].exponents(np.float64(0.25))[0]).max() == 0.0
    rng = np.random.default_rng(5)
    for basis in (NARROW, NARROW_SPREAD):
        for x in [np.array([0.25, -0.75]), np.array([0.0, 0.26])] + list(rng.uniform(-1.2, 1.2, (50, 2))):
            w = basis(x)
            np.testing.assert_allclose(w, _softmax_basis(basis.grid, x), rtol=1e-12, atol=1e-300)
            assert w.sum() == pytest.approx(1.0, abs=1e-14)


@pytest.mark.parametrize("basis", list(BASES.values()) + [NARROW, NARROW_SPREAD],
                         ids=list(BASES) + ["narrow", "narrow with uncertain means"])
def test_near_path_holds_to_its_radius(basis):
    """Inside x.x < _plain2 no input's membership sum underflows: there the far path
    (which shifts the groups that do) gives the same bits as the near one."""
    from puma_ftc import fuzzy_basis
    d, radius = basis.grid.n_inputs, np.sqrt(basis._plain2)
    assert radius > 0.05
    rng = np.random.default_rng(6)
    for direction in np.vstack([np.eye(d), -np.eye(d), rng.normal(size=(20, d))]):
        x = direction / np.linalg.norm(direction) * radius * (1 - 1e-9)
        log_mu = basis._log_memberships(x)
        assert (np.exp(log_mu).sum(axis=-1) >= fuzzy_basis._TINY).all()
        np.testing.assert_array_equal(basis(x), basis._outer(basis._far_memberships(x), ()))


@pytest.mark.parametrize("basis", [*BASES.values(), NARROW, Basis(RuleGrid.uniform(sigma=0.3))],
                         ids=[*BASES, "narrow", "type-1"])
@pytest.mark.parametrize("lead", [(3,), (1,), (40, 3)], ids=["3 joints", "1", "batch of 40"])
def test_evaluator_gives_the_bits_of_evaluate(basis, lead):
    """The controller's buffered W (fuzzy_basis.Basis._evaluator) is _evaluate's, near 0 and
    far out, for one system and a batch big enough that _last_axis chains (>= 800 numbers);
    scaling the returned W in place, as the controller does, spoils no later call; NaN
    raises as in _evaluate."""
    x = np.empty(lead + (basis.grid.n_inputs,))
    evaluate = basis._evaluator(x)
    rng = np.random.default_rng(7)
    for scale in np.geomspace(0.01, 1e3, 40):
        x[...] = rng.normal(size=x.shape) * scale
        w = evaluate()
        np.testing.assert_array_equal(w, basis._evaluate(x.copy()))
        w *= 7.0
    x[(0,) * x.ndim] = np.nan
    with pytest.raises(ValueError, match="finite"):
        evaluate()


def test_far_inputs_are_clipped_to_each_partitions_reach():
    # A partition far from 0 (the fast path's "inside every reach" test cannot hold there).
    partition = IT2Partition.uniform(lo=1e9, hi=1e9 + 2.0)
    lo, hi = partition.reach
    assert lo == pytest.approx(1e9 - fuzzy.FAR * 0.3) and hi == pytest.approx(1e9 + 2 + fuzzy.FAR * 0.3)
    basis = Basis(RuleGrid((partition, partition)))
    assert basis(np.array([1e9 + 1.0, 1e9 + 1.0])).argmax() == 12  # the middle rule
    np.testing.assert_array_equal(basis(np.zeros(2)), np.eye(25)[0])  # below: the first


def test_basis_of_one_set_per_input_is_one():
    one = IT2Partition((IT2Gaussian.type1(0.0, 1.0),))
    basis = Basis(RuleGrid((one, one)))
    assert basis(np.array([0.3, 0.2])).tolist() == [1.0]
    np.testing.assert_array_equal(basis.batch(np.zeros((400, 2))), np.ones((400, 1)))


def test_basis_output_is_linear_in_theta():
    basis = BASES["paper"]
    rng = np.random.default_rng(2)
    theta1, theta2 = rng.normal(size=(2, 25))
    for x in random_inputs(rng, (100, 2)):
        w = basis(x)
        a, b = rng.normal(size=2)
        assert w @ (a * theta1 + b * theta2) == pytest.approx(
            a * (w @ theta1) + b * (w @ theta2), rel=1e-12, abs=1e-12
        )


@pytest.mark.parametrize("name", BASES)
def test_batched_basis_is_bit_identical_to_one_call_per_system(name):
    basis = BASES[name]
    rng = np.random.default_rng(3)
    joints = random_inputs(rng, (3, basis.grid.n_inputs))
    np.testing.assert_array_equal(basis.batch(joints), np.stack([basis(x) for x in joints]))
    # 8 simulations take op.reduce inside, 64 the elementwise chain (fuzzy_basis._CHAIN_FROM).
    for runs in (8, 64):
        sims = random_inputs(rng, (runs, 3, basis.grid.n_inputs))
        per_system = np.array([[basis(x) for x in joints_b] for joints_b in sims])
        np.testing.assert_array_equal(basis.batch(sims), per_system)
    for lead in ((0,), (0, 3), (4, 0)):  # no input vector at all: W with no rows
        assert basis.batch(np.zeros(lead + (basis.grid.n_inputs,))).shape == lead + (basis.n_rules,)


@pytest.mark.parametrize("k", range(2, 10))
def test_batched_basis_is_bit_identical_to_one_call_per_system_for_every_k(k):
    """The elementwise chain (large batches) and op.reduce (one call) must add alike for
    every number of sets: numpy's reduce is left to right below 8 terms, pairwise from 8."""
    basis = Basis(RuleGrid.uniform(k=k))
    sims = random_inputs(np.random.default_rng(k), (200, 3, 2))
    assert sims.size * k >= 800  # the chain's size (fuzzy_basis._CHAIN_FROM)
    per_system = np.array([[basis(x) for x in joints] for joints in sims])
    np.testing.assert_array_equal(basis.batch(sims), per_system)


# ---------------------------------------------------------------- IT2 system


def test_it2_system_methods_agree_and_nie_tan_lies_inside():
    rng = np.random.default_rng(4)
    grid = RuleGrid.uniform(spread=0.05)
    c_left = rng.uniform(-2, 2, grid.n_rules)
    system = IT2System(grid, c_left, c_left + rng.uniform(0, 0.5, grid.n_rules))
    for x in random_inputs(rng, (50, 2)):
        y_l, y_r = system.interval(x)
        np.testing.assert_allclose(system.interval(x, "ekm"), (y_l, y_r), rtol=0, atol=TOL)
        np.testing.assert_allclose(system.interval(x, "bruteforce"), (y_l, y_r), rtol=0,
                                   atol=TOL)
        assert system.output(x) == 0.5 * (y_l + y_r)
        assert y_l - TOL <= system.output(x, "nt") <= y_r + TOL


def test_it2_system_with_one_consequent_everywhere_outputs_it():
    system = IT2System(RuleGrid.uniform(), np.full(25, 2.5))
    for x in ([0.1, 0.2], [-40.0, 3.0]):
        for method in ("km", "ekm", "nt"):
            assert system.output(x, method) == pytest.approx(2.5, rel=1e-14)


def log_vertex_extremes(log_lower, log_upper, c):
    """As :func:`vertex_extremes`, from logarithms: each vertex's weights scaled on their
    own, so ratios beyond 1e-308 count."""
    c_left, c_right = (c, c) if np.ndim(c) == 1 else c
    y_l, y_r = np.inf, -np.inf
    for pick in itertools.product((0, 1), repeat=len(c_left)):
        w = np.where(pick, log_upper, log_lower)
        if np.isfinite(w.max()):
            w = np.exp(w - w.max())
            y_l, y_r = min(y_l, w @ c_left / w.sum()), max(y_r, w @ c_right / w.sum())
    return y_l, y_r


@pytest.mark.parametrize("grid", [RuleGrid((IT2Partition.uniform(),)),
                                  RuleGrid((IT2Partition.uniform(k=3, sigma=(0.48, 0.6)),)),
                                  RuleGrid.uniform(k=3, spread=0.1)])
def test_it2_system_is_exact_far_outside_its_partitions(grid):
    """Far out, a lower firing 1e-1000 of a neighbour's upper one still decides y_l and
    y_r: the linear firing underflowed there and gave [0, 1] at x = 50 (5 sets) and
    (1, 1) from x = 1000 (3 sets), where the exact interval is [-1, 1]."""
    rng = np.random.default_rng(8)
    c = np.linspace(-1.0, 1.0, grid.n_rules)
    system = IT2System(grid, c)
    far = [3.0, 10.0, 50.0, 200.0, 1e3, 1e5, 1e300]
    points = [np.full(grid.n_inputs, s * x) for x in far for s in (1, -1)]
    points += list(rng.uniform(-300, 300, (20, grid.n_inputs)))
    for x in points:
        reference = log_vertex_extremes(*grid.log_firing(x), c)
        for method in tr.CENTROID_METHODS:
            np.testing.assert_allclose(system.interval(x, method), reference, rtol=0,
                                       atol=TOL, err_msg=f"{method} at x = {x}")
        assert reference[0] - TOL <= system.output(x, "nt") <= reference[1] + TOL
    assert system.interval(np.full(grid.n_inputs, 50.0)) == pytest.approx((-1.0, 1.0))


def test_log_firing_centroid_equals_the_vertex_enumeration_with_any_consequents():
    """Consequents in any order of the rules: each switch point's weights underflowed
    beside its largest, the sign test came out 0, KM cycled and stopped anywhere (0.7 for
    -0.3 below), EKM too."""
    grid = RuleGrid.uniform(n_inputs=2, k=2, sigma=(0.08, 0.1), spread=0.2)
    system = IT2System(grid, [-0.3, 0.7, -0.6, -0.2])
    for method in tr.CENTROID_METHODS:
        assert system.interval([-7.0, 7.0], method) == pytest.approx((-0.3, 0.7), abs=TOL)
    rng = np.random.default_rng(11)
    for _ in range(400):
        n = int(rng.integers(1, 9))
        span = 10 ** rng.uniform(0, 4)  # log firing spread over up to 1e4 (e^-10000)
        log_upper = -rng.uniform(0, span, n)
        log_lower = log_upper - rng.uniform(0, span, n)
        log_lower[rng.random(n) < 0.1] = -np.inf
        c_left = rng.uniform(-1, 1, n)
        c_right = c_left + rng.uniform(0, 0.5, n)
        reference = log_vertex_extremes(log_lower, log_upper, (c_left, c_right))
        for method in tr.CENTROID_METHODS:
            np.testing.assert_allclose(tr.centroid(log_lower, log_upper, c_left, c_right,
                                                   method, log=True),
                                       reference, rtol=0, atol=TOL, err_msg=method)


def test_an_it2_system_takes_a_grid_of_ones_own_with_firing_only():
    grid = RuleGrid.uniform(spread=0.05)

    class OwnGrid:  # the protocol before log_firing
        n_inputs, n_rules, firing = grid.n_inputs, grid.n_rules, grid.firing

    c = np.linspace(-1.0, 1.0, grid.n_rules)
    # at (10, 10) every unscaled firing underflows to 0: the system asks for it scaled
    for x in ([0.1, -0.3], [0.9, 0.2], [10.0, 10.0]):
        np.testing.assert_allclose(IT2System(OwnGrid(), c).interval(x),
                                   IT2System(grid, c).interval(x), rtol=0, atol=TOL)
    assert not grid.firing([10.0, 10.0])[1].any()


    class Broken(OwnGrid):
        def firing(self, x, scaled=False):
            return -np.ones(25), np.ones(25)

    with pytest.raises(ValueError, match="f_lower must be >= 0"):  # checked as it is given
        IT2System(Broken(), c).interval([0.0, 0.0])


def test_a_sigma_of_one_item_is_a_type1_partition_as_one_float_is():
    lo, up = IT2Partition.uniform(sigma=[0.3]).params[2:]
    assert np.array_equal(lo, up) and np.all(up == 0.3)


def test_log_firing_is_the_log_of_the_firing_and_centroid_takes_it():
    rng = np.random.default_rng(9)
    grid = RuleGrid.uniform(spread=0.05)
    x = random_inputs(rng, (40, 2))
    log_lower, log_upper = grid.log_firing(x)
    f_lower, f_upper = grid.firing(x)
    np.testing.assert_allclose(np.exp(log_lower), f_lower, rtol=1e-12, atol=0)
    np.testing.assert_allclose(np.exp(log_upper), f_upper, rtol=1e-12, atol=0)
    for trial in range(99):
        kind = ("plain", "ties", "wide")[trial % 3]
        fl, fu, cl, cr = random_rules(rng, int(rng.integers(1, 30)), kind)
        with np.errstate(divide="ignore"):  # a rule that never fires: log 0 = -inf
            logs = np.log(fl), np.log(fu)
        for method in tr.CENTROID_METHODS:
            np.testing.assert_allclose(tr.centroid(*logs, cl, cr, method, log=True),
                                       tr.centroid(fl, fu, cl, cr, method), rtol=0, atol=TOL)
        assert tr.nie_tan(*logs, cl, cr, log=True) == pytest.approx(tr.nie_tan(fl, fu, cl, cr),
                                                                    abs=TOL)


def test_set_centroid_is_symmetric_for_a_symmetric_set():
    x = np.linspace(-3, 3, 601)
    c_l, c_r = set_centroid(IT2Gaussian.uncertain_sigma(0.0, 0.3, 0.6), x)
    assert c_l < 0 < c_r and c_l == pytest.approx(-c_r, abs=1e-12)
    c_l, c_r = set_centroid(IT2Gaussian.type1(0.4, 0.3), x, method="ekm")
    assert c_l == pytest.approx(0.4, abs=1e-9) and c_r == pytest.approx(c_l, abs=1e-12)


def test_km_and_ekm_take_a_finely_sampled_set_in_linear_memory():
    """1e5 sample points: an N x N work array would need 75 GiB (it did, once)."""
    mf = IT2Gaussian.uncertain_sigma(0.5, 0.2, 0.4)
    coarse = set_centroid(mf, np.linspace(-2, 3, 4001))
    fine = {m: set_centroid(mf, np.linspace(-2, 3, 100001), m) for m in ("km", "ekm")}
    assert fine["km"] == pytest.approx(fine["ekm"], abs=1e-12)
    c_l, c_r = fine["km"]
    assert c_l + c_r == pytest.approx(1.0, abs=1e-9)  # symmetric about the mean 0.5
    assert (c_l, c_r) == pytest.approx(coarse, abs=1e-6)


# ---------------------------------------------------------------- bad input


class _Bounds:
    """A set of one's own: anything with bounds(x) -> (lower, upper)."""

    def __init__(self, bounds):
        self.bounds = bounds


GOOD = dict(f_lower=[0.1, 0.2], f_upper=[0.3, 0.4], c_left=[0.0, 1.0], c_right=[0.5, 1.5])
T1 = IT2Gaussian.type1(0.0, 0.1)  # covers [-0.5, 0.5], nothing near 50


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: IT2Gaussian(0, 0, 0.0, 1.0), "sigmas must be > 0"),
        (lambda: IT2Gaussian(0, 0, -0.1, 1.0), "sigmas must be > 0"),
        (lambda: IT2Gaussian(0, 0, 0.5, 0.2), "sigma_lower <= sigma_upper"),
        (lambda: IT2Gaussian(0.3, 0.1, 0.2, 0.2), "m1 .* must be <= m2"),
        (lambda: IT2Gaussian(np.nan, 0, 0.2, 0.2), "m1 must be a finite number"),
        # strings and bools were read as numbers, None gave float()'s TypeError
        (lambda: IT2Gaussian(0, 0, "0.1", "0.2"), "sigma_lower must be a finite number"),
        (lambda: IT2Gaussian(0, 0, True, True), "sigma_lower must be a finite number, got True"),
        (lambda: IT2Gaussian(None, 0, 0.1, 0.2), "m1 must be a finite number, got None"),
        (lambda: IT2Partition.uniform(lo="a"), "lo must be a finite number, got 'a'"),
        (lambda: IT2Partition.uniform(lo=-1e308, hi=1e308), "hi - lo must be a finite number"),
        # sigma**2 underflowed to 0 (NaN memberships, a NaN W) or overflowed (OverflowError)
        (lambda: IT2Gaussian.type1(0.0, 1e-200), r"sigmas must lie in \[1e-150, 1e\+150\]"),
        (lambda: IT2Gaussian.type1(0.0, 1e200), "sigmas must lie in"),
        (lambda: IT2Partition.uniform(sigma=1e-160), "sigmas must lie in"),
        (lambda: RuleGrid(IT2Partition.uniform()), r"got one IT2Partition: give \(partition,\)"),
        (lambda: RuleGrid(5), "non-empty sequence of IT2Partition"),
        (lambda: Basis(IT2Partition.uniform()), "grid must be a RuleGrid, got IT2Partition"),
        (lambda: IT2System(BASES["paper"], np.zeros(25)), "grid must be a RuleGrid .*got Basis"),
        (lambda: tr.centroid([True, False], [True, True], [0, 1]), "f_lower must be an array of"),
        (lambda: tr.centroid(["0.1", "0.2"], [1, 1], [0, 1]), "f_lower must be an array of"),
        (lambda: tr.centroid([0.1, [0.2]], [1, 1], [0, 1]), "f_lower must be an array of"),
        (lambda: tr.nie_tan([0.1, 0.2], [1, 1], [0, "1"]), "c_left must be an array of"),
        (lambda: set_centroid(T1, [0.0, 0.1], method="nope"), "unknown method 'nope'"),
        (lambda: IT2Gaussian.type1(0, 0.2).bounds([0.0, np.nan]), "x must be finite"),
        (lambda: IT2Partition.uniform(k=1), "k must be an integer >= 2"),
        (lambda: IT2Partition.uniform(lo=1, hi=1), "need lo < hi"),
        (lambda: IT2Partition.uniform(spread=-0.1), "spread must be >= 0"),
        (lambda: IT2Partition.uniform(sigma=(0.3, 0.1)), "sigma_lower <= sigma_upper"),
        (lambda: IT2Partition(()), "non-empty sequence of IT2Gaussian"),
        (lambda: RuleGrid.uniform().firing([0.1, 0.2, 0.3]), r"shape \(\.\.\., 2\)"),
        (lambda: Basis(RuleGrid((IT2Partition.uniform(k=3), IT2Partition.uniform(k=5)))),
         "same number of sets"),
        (lambda: BASES["paper"]([0.1, np.nan]), "x must be finite"),
        (lambda: BASES["paper"]([0.1, np.inf]), "x must be finite"),
        (lambda: BASES["paper"].batch(np.full((3, 2), np.nan)), "x must be finite"),
        (lambda: BASES["paper"]([0.1, 0.2, 0.3]), r"shape \(2,\)"),
        (lambda: BASES["paper"](np.zeros((3, 2))), "use Basis.batch"),
        (lambda: BASES["paper"].batch(np.zeros((3, 4))), r"shape \(\.\.\., 2\)"),
        (lambda: tr.centroid(**{**GOOD, "f_upper": [0.3]}), "shape mismatch"),
        (lambda: tr.centroid(**{**GOOD, "f_lower": [0.5, 0.2]}),
         r"f_lower must be <= f_upper for every rule: rule 0 \(from 0\) has 0.5 > 0.3"),
        (lambda: tr.centroid(**{**GOOD, "f_lower": [-0.1, 0.2]}), "f_lower must be >= 0"),
        (lambda: tr.centroid([0, 0], [0, 0], [0, 1]), "all f_upper are 0"),
        (lambda: tr.centroid(**{**GOOD, "c_right": [-1, 2]}),
         r"c_left must be <= c_right for every rule: rule 0 \(from 0\) has 0.0 > -1.0"),
        (lambda: tr.centroid(**{**GOOD, "c_left": [np.nan, 1]}), "c_left must be finite"),
        (lambda: tr.centroid([], [], []), "non-empty 1-D"),
        (lambda: tr.centroid([0.0, np.nan], [0.0, 0.0], [0, 1], log=True), "logarithms"),
        (lambda: tr.centroid([0.0, 0.0], [0.0, np.inf], [0, 1], log=True), "no NaN or .inf"),
        (lambda: tr.centroid([-np.inf] * 2, [-np.inf] * 2, [0, 1], log=True), "must fire"),
        (lambda: tr.centroid([0.0, -1.0], [-1.0, 0.0], [0, 1], log=True), "f_lower must be <="),
        (lambda: tr.centroid(**GOOD, method="kmm"), "unknown method 'kmm'"),
        (lambda: tr.defuzzify(**GOOD, method="cos"), "unknown method 'cos'"),
        (lambda: IT2System(RuleGrid.uniform(), np.zeros(24)), r"shape \(25,\), one per rule"),
        (lambda: IT2System(RuleGrid.uniform(), np.ones(25), np.zeros(25)), "c_left must be <="),
        (lambda: IT2System(RuleGrid.uniform(), np.zeros(25)).output([0.0]), r"shape \(2,\)"),
        (lambda: IT2Partition.uniform(sigma=(0.1, 0.2, 0.3)), "one float or a .sigma_lower"),
        (lambda: IT2Partition.uniform(sigma="wide"), "one float or a .sigma_lower"),
        (lambda: IT2Partition(IT2Gaussian.type1(0.0, 1.0)), "non-empty sequence of IT2Gaussian"),
        (lambda: IT2Partition(5), "non-empty sequence of IT2Gaussian"),
        (lambda: set_centroid(T1, []), "non-empty 1-D array of sample"),
        (lambda: set_centroid(T1, np.zeros((2, 3))), "1-D array of sample"),
        (lambda: set_centroid(T1, [50.0, 60.0]), "0 at every sample point"),
        (lambda: set_centroid(_Bounds(lambda x: (x[:2], x[:2])), np.ones(5)),
         r"a lower and an upper membership per sample point, shape \(5,\); got \(2,\) and"),
        (lambda: set_centroid(_Bounds(lambda x: (x, x - 0.5 * (x > 1))), [0.5, 1.0, 1.5]),
         r"lower membership exceeds its upper one at x = 1.5 \(sample 2\): 1.5 > 1.0"),
        (lambda: IT2Partition.uniform(k="5"), "k must be an integer >= 2, got '5'"),
        (lambda: IT2Partition.uniform(k=None), "k must be an integer >= 2, got None"),
        (lambda: RuleGrid.uniform(n_inputs=True), "n_inputs must be a positive integer"),
    ],
)
def test_bad_input_is_rejected_with_a_clear_message(make, message):
    with pytest.raises(ValueError, match=message):
        make()


# ---------------------------------------------------------------- documentation


def public_callables():
    for module in (fuzzy, tr):
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
                continue
            if inspect.isfunction(obj):
                yield f"{module.__name__}.{name}", obj, obj
            elif inspect.isclass(obj):
                yield f"{module.__name__}.{name}", obj.__init__, obj
                for attr, member in vars(obj).items():
                    func = getattr(member, "__func__", member)
                    if not attr.startswith("_") or attr == "__call__":
                        if inspect.isfunction(func):
                            yield f"{module.__name__}.{name}.{attr}", func, func


def test_every_public_parameter_is_documented():
    missing = []
    for qualname, func, documented in public_callables():
        doc = inspect.getdoc(documented) or ""
        for param in inspect.signature(func).parameters:
            if param not in ("self", "cls") and not re.search(rf"\b{param}\b", doc):
                missing.append(f"{qualname}({param})")
    assert not missing, f"undocumented parameters: {missing}"


def test_inputs_that_are_strings_or_bools_are_refused_as_the_parameters_are():
    """numpy reads "0.5" as 0.5 and True as 1: the sets' parameters refused them, the
    inputs did not (IT2System.output([True]) gave a number; a fuzzy researcher's trial)."""
    part = IT2Partition.uniform()
    grid = RuleGrid((part, part))
    system = IT2System(grid, np.arange(25.0))
    calls = [lambda x: part.sets[0].bounds(x[0]), lambda x: part.bounds(x[0]),
             grid.firing, grid.log_firing, Basis(grid), Basis(grid).batch, system.output,
             system.interval]
    for call in calls:
        for bad in (["0.5", "0.1"], [True, False]):
            with pytest.raises(ValueError, match="x must be numbers"):
                call(bad)
        call([0.5, 0.1])  # numbers pass
    for bad in (["-1", "0", "1"], [True, False]):  # set_centroid's sample points too
        with pytest.raises(ValueError, match="x must be sample points"):
            set_centroid(part.sets[0], bad)


def test_a_partition_whose_exponents_all_overflow_raises_instead_of_giving_nan():
    """Means 2e10 apart with sigma 1e-150: half-way, (distance / sigma)^2 / 2 is inf for
    every set, and the shift by the smallest gave inf - inf = NaN in W and the scaled
    firing (no error, only RuntimeWarnings)."""
    from puma_ftc.fuzzy import OVERFLOW
    from puma_ftc.type_reduction import centroid
    part = IT2Partition([IT2Gaussian.type1(-1e10, 1e-150), IT2Gaussian.type1(1e10, 1e-150)])
    grid = RuleGrid((part,))
    system = IT2System(grid, [0.0, 1.0])
    with np.errstate(all="ignore"):
        for call in (Basis(grid), lambda x: grid.firing(x, scaled=True), system.interval):
            with pytest.raises(ValueError, match=re.escape(OVERFLOW)):
                call([0.0])
        assert list(Basis(grid)([1e10])) == [0.0, 1.0]  # at a mean it is defined
        assert system.interval([1e10]) == (1.0, 1.0)
    with pytest.raises(ValueError, match=r"all f_upper are -inf$"):  # log=True: no hint to it
        centroid([-np.inf, -np.inf], [-np.inf, -np.inf], [0.0, 1.0], log=True)
    with pytest.raises(ValueError, match="give RuleGrid.log_firing with log=True"):
        centroid([0.0, 0.0], [0.0, 0.0], [0.0, 1.0])


def test_w_theta_is_the_bmm_output_with_m_n_one_half():
    """The docstring's claim: W(x)^T theta = (sum f_lower theta / sum f_lower + sum f_upper
    theta / sum f_upper) / 2, Begian-Melek-Mendel with m = n = 1/2; not Nie-Tan."""
    rng = np.random.default_rng(3)
    part = IT2Partition.uniform(spread=0.1)
    grid = RuleGrid((part, part))
    basis = Basis(grid)
    for x in rng.uniform(-1.5, 1.5, size=(50, 2)):
        theta = rng.normal(size=grid.n_rules)
        fl, fu = grid.firing(x)
        bmm = 0.5 * (fl @ theta / fl.sum() + fu @ theta / fu.sum())
        assert basis(x) @ theta == pytest.approx(bmm, abs=1e-12)
        assert tr.defuzzify(fl, fu, theta, None, "nt") != pytest.approx(bmm, abs=1e-6)


def test_consequents_may_be_a_table_of_the_grids_shape_read_in_rule_order():
    """Entry [i, j] is the rule of set i of input 1 and set j of input 2 (C order); a
    (3, 3) table was refused as 'must have shape (9,)', and strings were read as numbers."""
    grid = RuleGrid((IT2Partition.uniform(3), IT2Partition.uniform(3)))
    table = np.arange(9.0).reshape(3, 3) ** 2
    as_table, flat = IT2System(grid, table, table + 1.0), IT2System(grid, table.ravel(),
                                                                    table.ravel() + 1.0)
    for x in ([0.9, -1.0], [-1.0, 0.9], [0.2, 0.3]):
        assert as_table.interval(x) == flat.interval(x)
    one = IT2Partition.uniform(3, sigma=0.3)  # type-1: far out, the nearest corner alone
    corner = IT2System(RuleGrid((one, one)), table, table + 1.0)
    assert corner.interval([-50.0, 50.0]) == (table[0, 2], table[0, 2] + 1.0)
    assert corner.interval([50.0, -50.0]) == (table[2, 0], table[2, 0] + 1.0)
    with pytest.raises(ValueError, match=r"or the grid's \(3, 3\), got \(3, 2\)"):
        IT2System(grid, np.zeros((3, 2)))
    with pytest.raises(ValueError, match="c_left must be numbers, one per rule"):
        IT2System(grid, ["0.5"] * 9)
    with pytest.raises(ValueError, match="c_right must be numbers"):
        IT2System(grid, np.zeros(9), [True] * 9)


def test_interval_and_output_take_a_batch_of_inputs():
    """A batch (..., d) gives what one call per input gives (a (5, 2) batch was refused)."""
    grid = RuleGrid((IT2Partition.uniform(3), IT2Partition.uniform(4)))
    rng = np.random.default_rng(7)
    c = rng.normal(size=grid.n_rules)
    system = IT2System(grid, c - 0.2, c + 0.3)
    x = rng.uniform(-1.5, 1.5, size=(2, 3, 2))
    for method in ("km", "ekm", "nt"):
        y = system.output(x, method)
        assert y.shape == (2, 3)
        assert [[system.output(xi, method) for xi in row] for row in x] == y.tolist()
    y = system.interval(x, "ekm")
    assert y.shape == (2, 3, 2)
    assert [[list(system.interval(xi, "ekm")) for xi in row] for row in x] == y.tolist()
    assert isinstance(system.output(x[0, 0]), float)  # one input: a float, as before
    with pytest.raises(ValueError, match=r"x must have shape \(2,\) or \(\.\.\., 2\), got \(4, 3\)"):
        system.output(np.zeros((4, 3)))


def test_a_batch_of_no_inputs_gives_empty_results():
    """firing(np.zeros((0, 2))) raised numpy's "cannot reshape array of size 0", and
    IT2System.interval an IndexError, where Basis.batch gave shape (0, 25) (a user trial)."""
    grid = RuleGrid.uniform()
    system = IT2System(grid, np.arange(25.0))
    for x in (np.zeros((0, 2)), np.zeros((3, 0, 2))):
        batch = x.shape[:-1]
        assert [f.shape for f in (*grid.firing(x), *grid.log_firing(x))] == [batch + (25,)] * 4
        assert system.interval(x).shape == batch + (2,) and system.output(x).shape == batch
    assert system.interval(np.zeros((2, 3, 2))).shape == (2, 3, 2)  # and a full batch as before
