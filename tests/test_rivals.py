"""The paper's rivals [19], [25], [27]: boundary-layer SMC, RFNTSM, ASOFNTSM.

Regression numbers below were measured with the default gains, on the Pinocchio plant
at 1 kHz (``simulate(load_puma(), Controller(load_puma()), get_scenario(...))``), and are
pinned: the post-fault peak as an upper bound 10 % above the measurement, the IAE within
5 % of it on both sides (plus 1e-5 rad·s for the tiny ones). The defaults are the tuning
protocol's: a change that makes a rival better is a change of the comparison too (the
SMC's Φ = 1.2 instead of the tuned 1.3 lowers its IAE by 3.5-8 %).
"""

from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

from puma_ftc import metrics
from puma_ftc.controllers import PID, PIDGains
from puma_ftc.controllers.smc import BoundaryLayerSMC, BoundaryLayerSMCGains
from puma_ftc.controllers.terminal_sm import (AdaptiveSecondOrderFNTSM,
                                              AdaptiveSecondOrderFNTSMGains, FastTerminalSMC,
                                              FastTerminalSMCGains)
from puma_ftc.robot import load_puma
from puma_ftc.scenarios import get_scenario
from puma_ftc.simulate import SimOptions, simulate

RIVALS = {"smc": BoundaryLayerSMC, "rfntsm": FastTerminalSMC, "asofntsm": AdaptiveSecondOrderFNTSM}

# Measured IAE per joint [rad·s] and post-fault peak |e| [rad] with default gains.
MEASURED = {
    ("smc", "test1"): ([0.0391, 0.0509, 0.0255], [1.41e-3, 1.66e-3, 1.38e-3]),
    ("smc", "test2"): ([0.00473, 0.00503, 0.00734], [0.60e-3, 0.67e-3, 1.03e-3]),
    ("rfntsm", "test1"): ([0.0489, 0.0656, 0.0277], [4.05e-3, 1.89e-3, 2.05e-3]),
    ("rfntsm", "test2"): ([0.00467, 0.00506, 0.00736], [2.30e-3, 0.94e-3, 1.49e-3]),
    # asofntsm after the shared protocol's search (k2 = 0.0055, α0 = 5000, ε = √2):
    ("asofntsm", "test1"): ([0.02383, 0.02867, 0.00916], [1.71e-3, 1.77e-3, 1.65e-3]),
    ("asofntsm", "test2"): ([1.0e-4, 1.3e-4, 1.2e-4], [0.78e-3, 0.51e-3, 1.23e-3]),
}
# The PID the rivals are compared with, pinned here so that retuning PID's defaults does
# not silently change this comparison (these are the defaults of benchmarks/tune_controllers.py
# at the time of measurement). Its measured Test 1 IAE: 0.0385/0.0557/0.0375, post-fault
# peak 37/42/30 mrad; Test 2: 0.00256/0.00465/0.00519, 13/13/20 mrad.
PID_GAINS = PIDGains(kp=8000.0, ki=64000.0, kd=400.0)
TORQUE_BOUND = 1500.0  # N·m, |u_cmd| after the first 0.5 s


@pytest.fixture(scope="module")
def nominal():
    return load_puma()


@pytest.fixture(scope="module")
def runs(default_runs):
    """One default-gain run of every rival (``simulate(load_puma(), cls(load_puma()), ...)``,
    as ``puma-ftc compare`` saved it; tests/conftest.py) and of PID_GAINS's PID on Test 1
    and Test 2."""
    out = {key: default_runs[key] for key in default_runs if key[0] in RIVALS}
    for test in ("test1", "test2"):
        out["pid", test] = simulate(load_puma(), PID(PID_GAINS), get_scenario(test))
    return out


@pytest.mark.parametrize("test", ["test1", "test2"])
@pytest.mark.parametrize("name", list(RIVALS))
def test_rival_tracks_under_payload_and_fault_within_the_torque_bound(runs, name, test):
    tr = runs[name, test]
    assert tr.t[-1] == pytest.approx(get_scenario(test).duration)  # ran to the end
    assert np.all(np.isfinite(tr.u_cmd)) and np.all(np.isfinite(tr.q))
    assert np.abs(tr.u_cmd[tr.t > 0.5]).max() <= TORQUE_BOUND
    m = metrics.of_trace(tr)
    iae, peak = (np.array(x) for x in MEASURED[name, test])
    np.testing.assert_array_less(m["IAE"], 1.05 * iae + 1e-5)
    np.testing.assert_array_less(0.95 * iae - 1e-5, m["IAE"])
    np.testing.assert_array_less(m["post_fault_peak"], 1.1 * peak)


@pytest.mark.parametrize("test", ["test1", "test2"])
@pytest.mark.parametrize("name", list(RIVALS))
def test_rival_peaks_far_below_pid_after_the_fault(runs, name, test):
    # Measured: every rival's post-fault peak is 6-40x below the PID's on every joint.
    rival = metrics.of_trace(runs[name, test])
    pid = metrics.of_trace(runs["pid", test])
    np.testing.assert_array_less(4 * rival["post_fault_peak"], pid["post_fault_peak"])


@pytest.mark.parametrize("test", ["test1", "test2"])
def test_second_order_rival_beats_pid_iae_on_every_joint(runs, test):
    # The integral of the switching term removes the fault's steady error; the
    # first-order rivals keep |s| ~ φ|Δ|/K after the fault and lose to PID's integral on
    # Test 2 (and RFNTSM on Test 1's joints 1, 2; see MEASURED).
    rival = metrics.of_trace(runs["asofntsm", test])
    pid = metrics.of_trace(runs["pid", test])
    np.testing.assert_array_less(rival["IAE"], 0.8 * pid["IAE"])


@pytest.mark.parametrize("name", list(RIVALS))
def test_rival_on_the_nominal_scenario_converges(nominal, name):
    # Measured max |e| over 5 s <= t <= 6 s: below 1.3e-6 rad for all three (the
    # 0.3 rad initial error is gone; what remains is the zero-order hold's residual).
    tr = simulate(load_puma(), RIVALS[name](nominal), get_scenario("test1-nominal"),
                  SimOptions(duration=6.0))
    assert np.abs(tr.error[0]).max() > 0.25
    assert np.abs(tr.error[tr.t >= 5.0]).max() < 1e-5


def test_adaptive_gains_stay_finite_non_negative_and_inside_their_bounds(runs):
    g1, g2 = FastTerminalSMCGains(), AdaptiveSecondOrderFNTSMGains()
    for test in ("test1", "test2"):
        k_hat = runs["rfntsm", test].diagnostics["k_hat"]
        assert np.all(np.isfinite(k_hat)) and np.all(k_hat >= 0)
        assert k_hat.min() >= g1.k0 and k_hat.max() <= g1.k_max
        assert k_hat.max() > g1.k0 + 100  # the adaptation acted (after the fault)
        d = runs["asofntsm", test].diagnostics
        assert np.all(np.isfinite(d["alpha"])) and np.all(d["alpha"] >= 0)
        assert d["alpha"].min() >= g2.alpha0 and d["alpha"].max() <= g2.alpha_max
        assert d["alpha"].max() > g2.alpha0
        assert np.abs(d["w"]).max() <= g2.w_max
    # After the Test 1 fault the integral carries the fault torque (U0 = 350/360/320 N·m
    # plus the payload's share), opposite in sign since u_f = u + U0.
    w_end = runs["asofntsm", "test1"].diagnostics["w"][-1]
    np.testing.assert_allclose(w_end, [-350.0, -377.0, -328.0], atol=15.0)


@pytest.mark.parametrize("name", list(RIVALS))
def test_reset_clears_the_adaptive_states(nominal, name):
    ctrl = RIVALS[name](nominal)
    options = SimOptions(duration=3.5)  # both Test 2 fault onsets (2 s, 3 s) inside
    a = simulate(load_puma(), ctrl, get_scenario("test2"), options)
    b = simulate(load_puma(), ctrl, get_scenario("test2"), options)
    assert a == b
    for key, v in a.diagnostics.items():  # states moved, so a missed reset would show
        assert np.ptp(v, axis=0).max() > 0, key


def _plant_qdd(model, q, dq, u):
    return pin.aba(model, model.createData(), q, dq, u)


def _state():
    rng = np.random.default_rng(3)
    q, dq, qd, dqd, ddqd = (rng.uniform(-0.5, 0.5, 3) for _ in range(5))
    return q, dq, qd, dqd, ddqd


def test_smc_equivalent_control_holds_the_surface_on_the_exact_model(nominal):
    # s = ė + Λe; with u − K sat(s/Φ) applied to the nominal model, ṡ = ë + Λė = 0.
    g = BoundaryLayerSMCGains()
    ctrl = BoundaryLayerSMC(nominal, g)
    ctrl.reset(3, 1e-3)
    q, dq, qd, dqd, ddqd = _state()
    u = ctrl.step(0.0, q, dq, qd, dqd, ddqd)
    u_eq = u - g.k * np.clip(ctrl.diagnostics()["s"] / g.phi, -1, 1)
    qdd = _plant_qdd(nominal.model, q, dq, u_eq)
    np.testing.assert_allclose((ddqd - qdd) + g.lam * (dqd - dq), 0.0, atol=1e-9)


def test_terminal_equivalent_control_holds_the_surface_on_the_exact_model(nominal):
    # With K̂ = k0 = 0 at the first sample, u = u_eq; ṡ along (e, ė, ë) by central
    # differences of the surface itself must vanish (checks the chain rule and signs).
    g = FastTerminalSMCGains(k0=0.0)
    ctrl = FastTerminalSMC(nominal, g)
    ctrl.reset(3, 1e-3)
    q, dq, qd, dqd, ddqd = _state()
    u = ctrl.step(0.0, q, dq, qd, dqd, ddqd)
    e, de = qd - q, dqd - dq
    dde = ddqd - _plant_qdd(nominal.model, q, dq, u)

    def s(e, de):
        return e + g.k1 * np.abs(e) ** g.a * np.sign(e) + g.k2 * np.abs(de) ** g.b * np.sign(de)

    np.testing.assert_allclose(ctrl.diagnostics()["s"], s(e, de), rtol=1e-12)
    h = 1e-6
    sdot = (s(e + h * de, de + h * dde) - s(e - h * de, de - h * dde)) / (2 * h)
    sdot_free = (s(e + h * de, de) - s(e - h * de, de)) / (2 * h)  # without the control
    assert np.abs(sdot).max() < 1e-6 * np.abs(sdot_free).max()


@pytest.mark.parametrize("cross_term", [True, False])
def test_backstepping_gives_eq18_on_the_exact_model(nominal, cross_term):
    """Eq. (18): with the vector law, V2 = ½|e1|² + ½ e2ᵀMe2 decays as V̇2 = −c1|e1|² −
    c2|e2|²; Eq. (17) as printed (no cross term) leaves e1ᵀe2 over. V̇2 from the plant's q̈
    (ABA) and Ṁ by central differences of CRBA along q̇."""
    from puma_ftc.controllers.backstepping import Backstepping, BacksteppingGains
    g = BacksteppingGains(c1=7.0, c2=30.0, cross_term=cross_term)
    ctrl = Backstepping(nominal, g)
    ctrl.reset(3, 1e-3)
    rng = np.random.default_rng(5)
    model, data = nominal.model, nominal.model.createData()
    for _ in range(10):
        q, dq, qd, dqd, ddqd = (rng.uniform(-1.0, 1.0, 3) for _ in range(5))
        u = ctrl.step(0.0, q, dq, qd, dqd, ddqd)
        e1, e2 = qd - q, dqd + g.c1 * (qd - q) - dq
        de1 = dqd - dq
        de2 = ddqd + g.c1 * de1 - _plant_qdd(model, q, dq, u)
        h = 1e-6
        dM = (pin.crba(model, data, q + h * dq).copy() - pin.crba(model, data, q - h * dq)) / (2 * h)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        dM = np.triu(dM) + np.triu(dM, 1).T
        dV = e1 @ de1 + e2 @ M @ de2 + 0.5 * e2 @ dM @ e2
        expected = -g.c1 * e1 @ e1 - g.c2 * e2 @ e2 + (0.0 if cross_term else e1 @ e2)
        assert dV == pytest.approx(expected, rel=1e-7, abs=1e-9)


def test_terminal_laws_are_finite_at_zero_velocity_error(nominal):
    # The nonsingular surface never raises a quantity that can be 0 to a negative power.
    for cls in (FastTerminalSMC, AdaptiveSecondOrderFNTSM):
        ctrl = cls(nominal)
        ctrl.reset(3, 1e-3)
        q = np.array([0.1, -0.2, 0.3])
        with np.errstate(all="raise"):
            for qd in (q, q + 1e-3):  # e = 0 and ė = 0; then e ≠ 0 and ė = 0
                u = ctrl.step(0.0, q, np.zeros(3), qd, np.zeros(3), np.zeros(3))
                assert np.all(np.isfinite(u))


def test_rivals_are_generic_in_the_number_of_joints():
    model = pin.buildSampleModelManipulator()  # 6 revolute joints
    six = SimpleNamespace(model=model)
    q = pin.neutral(model)
    for cls in RIVALS.values():
        ctrl = cls(six)
        ctrl.reset(model.nv, 1e-3)
        u = ctrl.step(0.0, q, np.zeros(6), q + 0.01, np.zeros(6), np.zeros(6))
        assert u.shape == (6,) and np.all(np.isfinite(u))
        with pytest.raises(ValueError, match="joints"):
            cls(six).reset(3, 1e-3)


BAD_GAINS = [
    (BoundaryLayerSMCGains, {"lam": -1.0}), (BoundaryLayerSMCGains, {"k": 0.0}),
    (BoundaryLayerSMCGains, {"phi": float("nan")}), (BoundaryLayerSMCGains, {"k": [1.0, -1.0, 1.0]}),
    (FastTerminalSMCGains, {"k1": 0.0}), (FastTerminalSMCGains, {"k2": -0.1}),
    (FastTerminalSMCGains, {"b": 1.0}), (FastTerminalSMCGains, {"b": 2.0}),
    (FastTerminalSMCGains, {"a": 1.1, "b": 1.15}), (FastTerminalSMCGains, {"b": float("nan")}),
    (FastTerminalSMCGains, {"a": "two"}), (FastTerminalSMCGains, {"phi": 0.0}),
    (FastTerminalSMCGains, {"gamma": float("inf")}), (FastTerminalSMCGains, {"sigma": -1.0}),
    (FastTerminalSMCGains, {"k0": -1.0}), (FastTerminalSMCGains, {"k0": 2000.0}),
    (AdaptiveSecondOrderFNTSMGains, {"alpha0": 0.0}), (AdaptiveSecondOrderFNTSMGains, {"eps": -1.0}),
    (AdaptiveSecondOrderFNTSMGains, {"alpha0": 3e4}), (AdaptiveSecondOrderFNTSMGains, {"b": 2.5}),
    (AdaptiveSecondOrderFNTSMGains, {"mu": float("nan")}), (AdaptiveSecondOrderFNTSMGains, {"w_max": 0.0}),
    (AdaptiveSecondOrderFNTSMGains, {"omega": -5.0}), (AdaptiveSecondOrderFNTSMGains, {"v_max": 0.0}),
    # a TOML true is not 1, nor a string a number
    (BoundaryLayerSMCGains, {"k": True}), (BoundaryLayerSMCGains, {"lam": (True, 1.0, 1.0)}),
    (AdaptiveSecondOrderFNTSMGains, {"alpha0": "3000"}), (FastTerminalSMCGains, {"a": True}),
]


@pytest.mark.parametrize("cls, kwargs", BAD_GAINS)
def test_bad_gains_are_rejected(cls, kwargs):
    with pytest.raises(ValueError):
        cls(**kwargs)


def test_gains_that_read_as_something_else_are_refused_by_name():
    """A string exponent ("3" ran as 3.0), a string or number as cross_term ("false" turned
    the cross term on), a bool or string sigma (True ran as σ = 1) and bounds of two
    lengths (numpy's broadcast error) are refused, naming what is wrong."""
    from puma_ftc.controllers.aft2bc import AFT2BCGains
    from puma_ftc.controllers.backstepping import BacksteppingGains
    for kwargs, message in [
            ({"a": "3"}, "exponents a, b must be numbers"),
            ({"k0": [100.0, 200.0], "k_max": [1000.0, 2000.0, 3000.0]},
             "k0 has 2 entries and k_max 3"),
            ({"k1": [[1.0], [2.0, 3.0]]}, "gain k1 must be a number or a per-joint list")]:
        with pytest.raises(ValueError, match=message):
            FastTerminalSMCGains(**kwargs)
    with pytest.raises(ValueError, match="alpha0 has 2 entries and alpha_max 3"):
        AdaptiveSecondOrderFNTSMGains(alpha0=[100.0, 200.0], alpha_max=[1e4, 2e4, 3e4])
    # a 0-d array is a number, as for every other gain (it was refused)
    assert FastTerminalSMCGains(a=np.array(3.0)) == FastTerminalSMCGains(a=3.0)
    with pytest.raises(ValueError, match="exponents a, b must be numbers"):
        FastTerminalSMCGains(b=True)
    for bad in ("false", 1, None, float("nan")):
        with pytest.raises(ValueError, match="gain cross_term must be true or false"):
            BacksteppingGains(cross_term=bad)
    assert BacksteppingGains(cross_term=np.bool_(False)).cross_term == np.False_
    for bad in (True, "5", ["0.1", "0.2"], [True, 0.5]):
        with pytest.raises(ValueError, match="gain sigma: sigma must be one float or a"):
            AFT2BCGains(sigma=bad)


@pytest.mark.parametrize("name", ["ctc", "backstepping", "smc", "rfntsm", "asofntsm"])
def test_model_based_steps_check_their_inputs_and_a_refused_reset_changes_nothing(nominal, name):
    from puma_ftc.controllers import make_controller
    c = make_controller(name, nominal)
    z3, z2 = np.zeros(3), np.zeros(2)
    with pytest.raises(ValueError, match=r"\.step\(\) before reset\(n, dt\): call reset first"):
        c.step(0.0, z3, z3, z3, z3, z3)  # an AttributeError of a gain
    c.reset(3, 1e-3)
    with pytest.raises(ValueError, match=r"takes q, dq, qd, dqd of shape \(3,\)"):
        c.step(0.0, z2, z2, z2, z2, z2)
    with pytest.raises(ValueError, match="nominal model has 3 joints, the run has 2"):
        c.reset(2, 5e-3)
    assert (c.n, c.dt) == (3, 1e-3)  # it had become 2, 0.005
    assert c.step(0.0, z3, z3, z3, z3, z3).shape == (3,)


def test_gains_accept_zero_where_zero_means_off():
    FastTerminalSMCGains(k0=0.0, sigma=0.0)
    AdaptiveSecondOrderFNTSMGains(mu=0.0)


def test_per_joint_gains_of_the_wrong_length_are_rejected_at_reset(nominal):
    ctrl = BoundaryLayerSMC(nominal, BoundaryLayerSMCGains(lam=(100.0, 100.0)))
    with pytest.raises(ValueError, match="2 entries for 3 joints"):
        ctrl.reset(3, 1e-3)


@pytest.mark.parametrize("name", ["ctc", "backstepping", "smc", "rfntsm", "asofntsm"])
def test_model_based_controller_without_a_nominal_model_says_so(name):
    from puma_ftc.controllers import make_controller
    with pytest.raises(TypeError, match="is model-based: it needs the nominal robot"):
        make_controller(name)
    with pytest.raises(TypeError, match="got 'a robot'"):
        make_controller(name, "a robot")


def test_make_controller_overrides_gains_and_names_an_unknown_one():
    from puma_ftc.controllers import DEFAULT_GAINS, make_controller
    c = make_controller("asofntsm", load_puma(), {"alpha0": 6000.0, "k2": [0.005, 0.006, 0.007]})
    assert c.gains.alpha0 == 6000.0 and c.gains.k2 == (0.005, 0.006, 0.007)
    assert c.gains.eps == DEFAULT_GAINS["asofntsm"].eps  # the rest stays at the defaults
    with pytest.raises(ValueError, match=r"unknown gain\(s\) \['alpha'\] for controller "
                                         "'asofntsm'; known: k1"):
        make_controller("asofntsm", load_puma(), {"alpha": 1.0})
    with pytest.raises(ValueError, match="gain alpha0 must be positive"):
        make_controller("asofntsm", load_puma(), {"alpha0": -1.0})
    with pytest.raises(ValueError, match="unknown controller 'mpc'"):
        make_controller("mpc")
    # a whole gains object is taken as it is; one of another controller, or a list, named
    # (it was "TypeError: 'ComputedTorqueGains' object is not iterable"; a docs trial)
    from puma_ftc.controllers import ComputedTorqueGains, PIDGains
    mine = ComputedTorqueGains(kp=400.0, kd=40.0)
    assert make_controller("ctc", load_puma(), mine).gains is mine
    for wrong in (PIDGains(), [1.0, 2.0]):
        with pytest.raises(ValueError, match="gains for 'ctc' must be a mapping of gain fields "
                                             r"\(e.g. \{'kp': ...\}\) or a ComputedTorqueGains"):
            make_controller("ctc", load_puma(), wrong)


def test_check_positive_takes_numpy_scalars_and_refuses_bools_strings_and_arrays():
    from puma_ftc.controllers.base import check_positive
    assert check_positive(np.array(0.5), "x") == 0.5 and check_positive(np.float32(2), "x") == 2
    for bad in (True, "3", np.array([1.0]), None):
        with pytest.raises(ValueError, match="^x must be a positive number"):
            check_positive(bad, "x")


@pytest.mark.parametrize("bad", [0, -2, 2.5, None, "3", float("nan"), float("inf"), True,
                                 np.array([3])])
def test_whole_number_names_the_argument(bad):
    from puma_ftc._numbers import whole_number
    with pytest.raises(ValueError, match="^n must be a positive integer"):
        whole_number(bad, "n")
    with pytest.raises(ValueError, match="^k must be an integer >= 2"):
        whole_number(bad, "k", 2)


@pytest.mark.parametrize("name", ["aft2bc", "aft1bc", "pid", "ctc", "backstepping", "smc",
                                  "rfntsm", "asofntsm"])
def test_every_controller_takes_an_integral_float_joint_count(name):
    """reset(3.0, dt) is reset(3, dt) everywhere (the check took 3.0, then np.full failed)."""
    from puma_ftc.controllers import make_controller
    from puma_ftc.controllers.base import check_positive_int  # the earlier name, kept
    a, b = make_controller(name, load_puma()), make_controller(name, load_puma())
    a.reset(3.0, 1e-3)
    b.reset(3, 1e-3)
    args = (0.0, np.zeros(3), np.zeros(3), np.full(3, 0.01), np.zeros(3), np.zeros(3))
    assert np.array_equal(a.step(*args), b.step(*args))
    assert check_positive_int(3.0, "n") == 3


def test_whole_numbers_are_ints_of_any_kind():
    from puma_ftc._numbers import whole_number
    for good in (3, 3.0, np.int64(3), np.float32(3.0), np.array(3)):
        assert whole_number(good, "n") == 3 and type(whole_number(good, "n")) is int
    assert whole_number(10**30, "n") == 10**30  # a big int stays exact


def test_one_super_twisting_step_integrates_w_by_dt_eps_alpha():
    """Outside the layer (sat = 1) one step from reset adds dt·ε·α0 to w, Euler on
    dw/dt = β̂ sat(s/φ) with β̂ = ε α̂ (β̂ = α̂, ε dropped, passed before)."""
    g = AdaptiveSecondOrderFNTSMGains()
    c = AdaptiveSecondOrderFNTSM(load_puma(), g)
    c.reset(3, 1e-3)
    q = np.array([0.1, -0.2, 0.3])
    qd = q + np.array([0.1, -0.1, 0.1])  # e = ±0.1 rad, |s| far above φ = 1 mrad
    c.step(0.0, q, np.zeros(3), qd, np.zeros(3), np.zeros(3))
    assert np.all(np.abs(c.s) > 10 * g.phi)
    assert np.allclose(c.w, 1e-3 * g.eps * g.alpha0 * np.sign(c.s), rtol=1e-12)
    assert np.allclose(np.sign(c.s), [1.0, -1.0, 1.0])


def test_a_model_based_controller_keeps_its_own_copy_of_the_nominal_model():
    """A payload put on the robot a controller was built from afterwards must not reach
    the controller's model (it would know the payload)."""
    from puma_ftc.controllers import ComputedTorque
    r = load_puma()
    c = ComputedTorque(r)
    c.reset(3, 1e-3)
    q = np.array([0.2, -0.4, 0.6])
    before = c.inverse_dynamics(q, np.zeros(3), np.zeros(3))
    r.set_payload(5.0)
    assert np.array_equal(c.inverse_dynamics(q, np.zeros(3), np.zeros(3)), before)
    assert np.allclose(before, load_puma().gravity(q), atol=1e-12)
    assert not np.allclose(r.gravity(q), before)
    # its gravity(q), for a PD with gravity compensation of one's own: Ĝ of its own model
    from puma_ftc import closed_form
    first = c.gravity(q)
    np.testing.assert_allclose(first, before, rtol=0, atol=1e-12)
    np.testing.assert_allclose(first, closed_form.ClosedForm().gravity(q), rtol=0, atol=1e-10)
    other = c.gravity(q + 0.5)
    assert not np.allclose(other, first) and np.array_equal(first, c.gravity(q))  # no alias


def test_the_rfntsm_gain_stops_at_k_max_and_k0(nominal):
    """K̂ is clipped to [k0, k_max] each step (the default runs never reach k_max, so the
    bounds test above cannot see the upper clip): a large error drives it to k_max and it
    stays; with no error the leakage (at dt·σ = 1.5 it overshoots) stops at k0."""
    c = FastTerminalSMC(nominal, FastTerminalSMCGains(k0=300.0, k_max=310.0, gamma=1e6))
    c.reset(3, 1e-3)
    q, dq = np.zeros(3), np.zeros(3)
    for _ in range(20):
        c.step(0.0, q, dq, q + 0.2, dq, dq)
    np.testing.assert_array_equal(c.k_hat, 310.0)
    c = FastTerminalSMC(nominal, FastTerminalSMCGains(k0=300.0, k_max=310.0, gamma=1e6,
                                                      sigma=1.5e3))
    c.reset(3, 1e-3)
    c.k_hat = np.full(3, 305.0)
    for _ in range(20):
        c.step(0.0, q, dq, q, dq, dq)
    np.testing.assert_array_equal(c.k_hat, 300.0)
