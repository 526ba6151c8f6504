"""AFT2BC (Eqs. 24-29): the adaptive laws, the basis, gains, and closed-loop behaviour."""

import numpy as np
import pytest

from puma_ftc import metrics
from puma_ftc.controllers import PID
from puma_ftc.controllers.aft2bc import AFT2BC, AFT2BCGains, type1_twin
from puma_ftc.robot import load_puma
from puma_ftc.scenarios import get_scenario
from puma_ftc.simulate import SimulationDiverged, simulate


def _state(rng):
    q, dq, qd, dqd, ddqd = (rng.uniform(-1, 1, 3) for _ in range(5))
    return q, dq, qd, dqd, ddqd


def test_one_step_is_the_euler_step_of_eqs_26_28():
    g = AFT2BCGains(c1=[8.0, 10.0, 12.0], c2=500.0, gamma=3e4, sigma1=0.2, eta=150.0,
                    sigma2=2.0, chi=0.1)
    c = AFT2BC(g)
    dt = 1e-3
    c.reset(3, dt)
    rng = np.random.default_rng(3)
    c.theta[:] = rng.normal(size=c.theta.shape)  # a non-trivial adaptive state
    c.eps[:] = [1.0, 2.0, 0.5]
    theta0, eps0 = c.theta.copy(), c.eps.copy()
    q, dq, qd, dqd, ddqd = _state(rng)
    u = c.step(0.0, q, dq, qd, dqd, ddqd)

    e1 = qd - q
    de1 = dqd - dq
    e2 = dqd + np.array(g.c1) * e1 - dq  # Eq. (12)
    W = np.stack([c.basis(np.array([e1[j] / g.e1_scale, de1[j] / g.de1_scale])) for j in range(3)])
    th = np.tanh(e2 / g.chi)
    expected_u = np.sum(W * theta0, axis=1) + eps0 * th + g.c2 * e2  # Eqs. (24), (25), (27), (29)
    assert np.allclose(u, expected_u, rtol=1e-13, atol=1e-10)
    theta_dot = g.gamma * e2[:, None] * W - g.sigma1 * theta0  # Eq. (26)
    eps_dot = g.eta * e2 * th - g.sigma2 * eps0  # Eq. (28)
    assert np.allclose(c.theta, theta0 + dt * theta_dot, rtol=1e-13, atol=1e-12)
    assert np.allclose(c.eps, eps0 + dt * eps_dot, rtol=1e-13, atol=1e-14)
    # the diagnostics (plotted, and quoted in docs/reproduction.md): each term of u, and
    # the adaptive states after the step; swapping u_r and u_p, or |θ|² for |θ|, passed
    d = c.diagnostics()
    np.testing.assert_allclose(d["u_a"], np.sum(W * theta0, axis=1), rtol=1e-13, atol=1e-10)
    np.testing.assert_allclose(d["u_r"], eps0 * th, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(d["u_p"], g.c2 * e2, rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(d["theta_norm"],
                               np.linalg.norm(theta0 + dt * theta_dot, axis=1), rtol=1e-12)
    np.testing.assert_allclose(d["eps_hat"], eps0 + dt * eps_dot, rtol=1e-13, atol=1e-14)


def test_initial_states_are_zero_and_reset_clears_them():
    c = AFT2BC()
    c.reset(3, 1e-3)
    assert not c.theta.any() and not c.eps.any()
    rng = np.random.default_rng(0)
    for k in range(10):
        c.step(k * 1e-3, *_state(rng))
    assert c.theta.any() and c.eps.any()
    c.reset(3, 1e-3)
    assert not c.theta.any() and not c.eps.any()


def test_eps_update_is_never_negative_without_leakage():
    """η e2 tanh(e2/χ) ≥ 0: with σ2 = 0 the gain ε̂ only grows (the wind-up pitfall)."""
    c = AFT2BC(AFT2BCGains(sigma2=1e-12))
    c.reset(3, 1e-3)
    rng = np.random.default_rng(1)
    prev = c.eps.copy()
    for k in range(200):
        c.step(k * 1e-3, *_state(rng))
        assert np.all(c.eps >= prev - 1e-15)
        prev = c.eps.copy()


def test_type1_twin_uses_type1_sets():
    t2, t1 = AFT2BC(), type1_twin()
    assert t1.name == "aft1bc"
    lo, up = t1.basis.grid.partitions[0].params[2:]
    assert np.array_equal(lo, up)
    lo2, up2 = t2.basis.grid.partitions[0].params[2:]
    assert np.all(lo2 < up2) and np.array_equal(up2, up)


@pytest.mark.parametrize("bad", [dict(c1=-1.0), dict(c2=0.0), dict(gamma=np.nan), dict(chi=0.0),
                                 dict(sigma2=-0.1), dict(e1_scale=0.0), dict(eta=[1.0, -1.0, 1.0]),
                                 dict(n_sets=1), dict(c2=True), dict(gamma="8e4"),
                                 dict(chi=[0.1, False, 0.1]), dict(n_sets=None),
                                 dict(n_sets=5.5), dict(sigma=(0.1, 0.2, 0.3)),
                                 dict(sigma="wide"), dict(sigma=(0.3, 0.2)), dict(sigma=-0.1)])
def test_bad_gains_rejected(bad):
    with pytest.raises(ValueError, match=next(iter(bad))):
        AFT2BCGains(**bad)


def test_good_sigma_and_n_sets_are_taken():
    assert AFT2BC(AFT2BCGains(sigma=[0.2, 0.3], n_sets=3.0)).basis.n_rules == 9
    assert type1_twin(AFT2BCGains(sigma=0.3)).basis.n_rules == 25
    with pytest.raises(TypeError, match=r"gains must be an AFT2BCGains, got AFT2BC \(for "
                                        r"AFT2BC's own: type1_twin\(AFT2BCGains\(\)\)\)"):
        type1_twin(AFT2BC())  # it was: 'AFT2BC' object has no attribute 'sigma'


@pytest.mark.parametrize("make", [AFT2BC, PID])
def test_step_refuses_inputs_of_another_shape_than_reset_set(make):
    c, z3 = make(), np.zeros(3)
    with pytest.raises(ValueError, match="before reset"):
        c.step(0.0, z3, z3, z3, z3, z3)
    c.reset(3, 1e-3, batch=4)  # one unbatched state would be broadcast over the 4 runs
    with pytest.raises(ValueError, match=r"shape \(4, 3\) \(as reset\(n, dt, batch\)"):
        c.step(0.0, z3, z3, z3, z3, z3)
    z4 = np.zeros((4, 3))
    assert c.step(0.0, z4, z4, z4, z4, z4).shape == (4, 3)
    c.reset(3, 1e-3)
    with pytest.raises(ValueError, match=r"got qd - q of shape \(2,\)"):
        c.step(0.0, *(np.zeros(2),) * 5)
    with pytest.raises(ValueError, match=r"dqd - dq of shape \(4, 3\)"):
        c.step(0.0, z3, z4, z3, z3, z3)
    for bad in (2.5, "4", True, 0, -1):
        with pytest.raises(ValueError, match="batch must be a positive integer"):
            c.reset(3, 1e-3, batch=bad)


def test_reset_refuses_a_sample_time_at_which_the_leakage_step_flips_sign():
    c = AFT2BC(AFT2BCGains(sigma2=[1.0, 1.0, 2.0]))
    c.reset(3, 0.5)  # 1 − dt σ = 0 on the wrist: ε̂ forgets at once, but keeps its sign
    theta, dt = c.theta, c.dt
    with pytest.raises(ValueError, match=r"dt·sigma1 <= 1 and dt·sigma2 <= 1 \(at dt = 0.51 s"):
        c.reset(3, 0.51)
    assert c.theta is theta and c.dt == dt  # a refused reset leaves it as it was
    with pytest.raises(ValueError, match=r"dt·sigma1 <= 1 .*at dt = 0.51 s"):  # θ's leakage too
        AFT2BC(AFT2BCGains(sigma1=[1.0, 2.0, 1.0])).reset(3, 0.51)
    AFT2BC(AFT2BCGains(sigma1=[1.0, 2.0, 1.0])).reset(3, 0.5)  # its boundary taken too
    with pytest.raises(ValueError, match="batch must be a positive integer"):
        c.reset(3, 0.1, batch=0)
    assert c.theta is theta and c.dt == dt


def test_per_joint_gain_of_wrong_length_rejected():
    c = AFT2BC(AFT2BCGains(c1=[1.0, 2.0]))
    with pytest.raises(ValueError, match="c1 has 2 entries for 3 joints"):
        c.reset(3, 1e-3)


def test_wind_up_with_small_leakage_destabilises_test1():
    """The pitfall of the issue, confirmed: σ2 = 0.01 with η = 2000 lets ε̂ wind up until
    tanh(e2/χ) acts as a high-gain switch; measured with γ = 4e4: divergence at t = 15.098 s,
    3 s after the fault's onset."""
    with pytest.raises(SimulationDiverged) as info:
        simulate(load_puma(), AFT2BC(AFT2BCGains(gamma=4e4, sigma2=0.01, eta=2000.0)),
                 get_scenario("test1"))
    assert 14.5 < info.value.t < 16.0


def _stuck_joint_3(end):
    """Sinusoids (30/20/25 deg at 1/1.5/2 rad/s about [0, -30, 20] deg) from rest on them,
    8 kg picked up at 3 s, joint 3's actuator stuck from 6 s to ``end`` (a new user's
    scenario, its loss of effectiveness on joint 2 left out)."""
    from puma_ftc import faults, reference
    from puma_ftc.payloads import StaircasePayload
    from puma_ftc.scenarios import Scenario

    ref = reference.Sinusoid(offset=np.radians([0.0, -30.0, 20.0]),
                             amplitude=np.radians([30.0, 20.0, 25.0]),
                             omega=[1.0, 1.5, 2.0], phase=0.0)
    return Scenario(name="stuck-3", reference=ref,
                    payload=StaircasePayload(times=(0.0, 3.0), masses=(0.0, 8.0)),
                    fault=faults.Stuck(6.0, end=end, joints=(2,), n=3),
                    q0=ref.sample(0.0)[0], duration=8.0)


def test_theta_winds_up_while_an_actuator_is_stuck_and_aft2bc_diverges_after_it():
    """Beyond the paper's faults (docs/reproduction.md, Pitfalls): a stuck actuator ignores
    u, e2 grows, and θ̇ = γ e2 W − σ1 θ integrates it (no anti-windup in Eq. 26). Measured:
    ‖θ‖ of joint 3 88 at 6 s, 5618 at 6.5 s; after the release AFT2BC diverges at 6.992 s;
    its type-1 twin (‖θ‖ 4197, |u| 1846 N·m) survives, and a 0.2 s stuck stretch does not
    destabilise AFT2BC (‖θ‖ 426 at the release at 6.2 s, 163 at most from 6.25 s on; |u|
    268 N·m). Measured by the runs below, 1 kHz, Pinocchio plant."""
    with pytest.raises(SimulationDiverged) as info:
        simulate(load_puma(), AFT2BC(), _stuck_joint_3(6.5))
    theta = info.value.trace.diagnostics["theta_norm"][:, 2]
    assert theta[6000] == pytest.approx(88, abs=2) and theta[6500] == pytest.approx(5618, rel=0.02)
    assert 6.9 < info.value.t < 7.1
    twin = simulate(load_puma(), type1_twin(), _stuck_joint_3(6.5))  # its own gains
    assert np.nanmax(twin.diagnostics["theta_norm"][:, 2]) == pytest.approx(4197, rel=0.02)
    assert np.abs(twin.u_cmd).max() == pytest.approx(1846, rel=0.02)
    short = simulate(load_puma(), AFT2BC(), _stuck_joint_3(6.2))
    theta = short.diagnostics["theta_norm"][:, 2]
    assert np.nanmax(theta) == pytest.approx(426, rel=0.02)
    assert np.nanargmax(theta) == 6200  # at the release
    assert np.nanmax(theta[short.t > 6.25]) == pytest.approx(163, rel=0.02)
    assert np.abs(short.u_cmd).max() == pytest.approx(268, rel=0.02)


@pytest.fixture(scope="module")
def runs(default_runs):
    """Default-gain AFT2BC on Test 1 and Test 2 (``simulate(load_puma(), AFT2BC(), ...)``,
    as ``puma-ftc compare`` saved them; tests/conftest.py)."""
    return {name: default_runs["aft2bc", name] for name in ("test1", "test2")}


def test_aft2bc_tracks_recovers_and_respects_torque_bound(runs):
    # Regression numbers from this default-gain run (the defaults of tune_controllers.py),
    # Pinocchio plant, 1 kHz: Test 1 IAE [0.03213 0.03138 0.03197], post-fault peak
    # [0.010 0.012 0.007] rad, recovery (back inside the default band) 0.22-0.25 s;
    # Test 2 IAE [0.0004559 0.0006122 0.0008674], recovery 0.08-0.19 s. The 5 % band is
    # relative only: it must exclude the type-1 twin's numbers, 30-36 % higher on Test 2
    # (on Test 1 it is within 1-3 %; tests/test_compare.py compares the two).
    expected_iae = {"test1": [0.03213, 0.03138, 0.03197],
                    "test2": [0.0004559, 0.0006122, 0.0008674]}
    for name, tr in runs.items():
        m = metrics.of_trace(tr)
        assert np.allclose(m["IAE"], expected_iae[name], rtol=0.05, atol=0.0)
        assert np.all(m["post_fault_peak"] < 0.03)
        assert np.all(m["recovery_time"] < 0.5)
        assert np.abs(tr.u_cmd[tr.t > 0.5]).max() <= 1500.0
        assert np.abs(tr.error[tr.t > tr.t[-1] - 2.0]).max() < 5e-3  # recovered by the end


def test_batched_step_equals_single_steps():
    """reset(n, dt, batch=B): B runs in one call give the same numbers as B controllers."""
    rng = np.random.default_rng(5)
    B, steps = 4, 30
    batched = AFT2BC()
    batched.reset(3, 1e-3, batch=B)
    singles = [AFT2BC() for _ in range(B)]
    for c in singles:
        c.reset(3, 1e-3)
    for k in range(steps):
        states = [rng.uniform(-1, 1, (B, 3)) for _ in range(5)]
        u = batched.step(k * 1e-3, *states)
        for b, c in enumerate(singles):
            assert np.array_equal(u[b], c.step(k * 1e-3, *(s[b] for s in states)))
    for b, c in enumerate(singles):
        assert np.array_equal(batched.theta[b], c.theta)
        assert np.array_equal(batched.eps[b], c.eps)


class _Slotted(AFT2BC):
    """A subclass of one's own with a slot: a __getstate__ of AFT2BC's dropped it."""

    __slots__ = ("tag",)


@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
def test_a_copy_keeps_a_subclass_slot_and_of_a_fresh_controller_works(how):
    import copy
    import pickle
    dup = copy.deepcopy if how == "deepcopy" else lambda c: pickle.loads(pickle.dumps(c))
    mine = _Slotted()
    mine.tag = "kept"
    mine.reset(3, 1e-3)
    assert dup(mine).tag == "kept"
    fresh = dup(AFT2BC())  # never reset: nothing to rebind
    fresh.reset(3, 1e-3)
    q, z = np.array([0.1, -0.2, 0.3]), np.zeros(3)
    assert np.array_equal(fresh.step(0.0, q, z, z, z, z), _stepped(q))


def _stepped(q):
    c = AFT2BC()
    c.reset(3, 1e-3)
    z = np.zeros(3)
    return c.step(0.0, q, z, z, z, z)


@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
def test_a_copy_made_mid_run_goes_on_as_a_controller_of_its_own(how):
    """A copy of a controller between steps (copy.deepcopy, or pickle: a campaign's worker)
    continues from the same states on its own buffers. Its W was evaluated at the
    original's inputs (deepcopy kept the closure over them), and pickle refused it."""
    import copy
    import pickle
    rng = np.random.default_rng(8)
    inputs = [[rng.uniform(-0.3, 0.3, 3) for _ in range(5)] for _ in range(40)]
    for batch in (None, 2):
        shape = (3,) if batch is None else (batch, 3)
        grow = lambda k: [np.broadcast_to(x, shape) * (1 + k % 3) for x in inputs[k]]  # noqa: E731
        original, twin = AFT2BC(), AFT2BC()
        for c in (original, twin):
            c.reset(3, 1e-3, batch=batch)
        for k in range(20):
            original.step(k * 1e-3, *grow(k))
            twin.step(k * 1e-3, *grow(k))
        copied = copy.deepcopy(original) if how == "deepcopy" else \
            pickle.loads(pickle.dumps(original))
        for k in range(20, 40):
            original.step(k * 1e-3, *(-3.0 * x for x in grow(k)))  # elsewhere
            u = copied.step(k * 1e-3, *grow(k))
            assert np.array_equal(u, twin.step(k * 1e-3, *grow(k)))
        assert np.array_equal(copied.theta, twin.theta) and np.array_equal(copied.eps, twin.eps)


def test_diagnostics_are_snapshots_not_live_state():
    from puma_ftc.controllers import PID
    q, z = np.array([0.1, -0.2, 0.3]), np.zeros(3)
    for c, key in ((AFT2BC(), "eps_hat"), (PID(), "integral")):
        c.reset(3, 1e-3)
        c.step(0.0, q, z, z, z, z)
        d = c.diagnostics()
        kept = d[key].copy()
        c.step(1e-3, q, z, z, z, z)
        assert np.array_equal(d[key], kept), key  # the next step did not write into it
        assert not np.array_equal(c.diagnostics()[key], kept), key


def test_the_numpy_1_path_gives_the_same_controller(monkeypatch):
    """numpy < 2.0 has no np.vecdot: the fallback sum gives the same torques and states (to
    rounding) over 300 steps of Test 2."""
    from puma_ftc.controllers import aft2bc
    from puma_ftc.simulate import SimOptions

    fast = simulate(load_puma(), AFT2BC(), get_scenario("test2-nofault"), SimOptions(duration=0.3))
    monkeypatch.setattr(aft2bc, "_vecdot", aft2bc._vecdot_numpy1)
    slow = simulate(load_puma(), AFT2BC(), get_scenario("test2-nofault"), SimOptions(duration=0.3))
    assert np.abs(fast.u_cmd).max() > 10.0
    np.testing.assert_allclose(slow.u_cmd, fast.u_cmd, rtol=1e-9, atol=1e-9)
    for key in ("eps_hat", "theta_norm"):
        np.testing.assert_allclose(slow.diagnostics[key], fast.diagnostics[key], rtol=1e-9, atol=1e-12)
