"""Identities for puma_ftc.faults: each fault's formula, memory, composition, validation."""

import inspect
import re

import numpy as np
import pytest

from puma_ftc import faults

U = np.array([10.0, -20.0, 5.0])


def test_no_fault_passes_torque_through():
    f = faults.NoFault()
    out = f.apply(3.0, U)
    np.testing.assert_array_equal(out, U)
    assert out is not U
    assert f.first_onset == np.inf
    faults.NoFault(n=3).validate(3, 10.0)
    with pytest.raises(ValueError, match="3 joints"):
        faults.NoFault(n=3).validate(2, 10.0)


def test_additive_eq5_per_joint_onsets():
    f = faults.test2_fault()
    np.testing.assert_array_equal(f.onsets, [2.0, 2.0, 3.0])
    np.testing.assert_array_equal(f.apply(1.999, U), U)
    np.testing.assert_array_equal(f.apply(2.0, U), U + [150.0, 120.0, 0.0])
    np.testing.assert_array_equal(f.apply(2.5, U), U + [150.0, 120.0, 0.0])
    np.testing.assert_array_equal(f.apply(3.0, U), U + [150.0, 120.0, 230.0])
    np.testing.assert_array_equal(f.active(2.5), [True, True, False])
    assert f.first_onset == 2.0


def test_test1_fault():
    f = faults.test1_fault()
    np.testing.assert_array_equal(f.apply(11.9, U), U)
    np.testing.assert_array_equal(f.apply(12.0, U), U + [350.0, 360.0, 320.0])
    np.testing.assert_array_equal(f.onsets, [12.0, 12.0, 12.0])


def test_additive_end_and_joints():
    f = faults.Additive(U0=7.0, onset=1.0, end=2.0, joints=(1,), n=3)
    np.testing.assert_array_equal(f.onsets, [np.inf, 1.0, np.inf])
    np.testing.assert_array_equal(f.apply(1.5, U), U + [0.0, 7.0, 0.0])
    np.testing.assert_array_equal(f.apply(2.0, U), U)


def test_loss_of_effectiveness():
    f = faults.LossOfEffectiveness(kappa=[0.25, 1.0, 0.0], onset=[1.0, 2.0, 0.0])
    np.testing.assert_array_equal(f.apply(0.5, U), [10.0, -20.0, 5.0])
    np.testing.assert_array_equal(f.apply(1.0, U), [7.5, -20.0, 5.0])
    np.testing.assert_array_equal(f.apply(2.0, U), [7.5, 0.0, 5.0])


def test_drift_grows_linearly_and_saturates():
    f = faults.Drift(rate=[2.0, -4.0, 1.0], onset=[1.0, 1.0, np.inf], limit=[np.inf, 6.0, 1.0])
    np.testing.assert_array_equal(f.apply(0.5, U), U)
    np.testing.assert_allclose(f.apply(2.0, U), U + [2.0, -4.0, 0.0])
    np.testing.assert_allclose(f.apply(4.0, U), U + [6.0, -6.0, 0.0])
    np.testing.assert_array_equal(f.active(4.0), [True, True, False])


def test_stuck_freezes_and_reset_clears():
    f = faults.Stuck(onset=1.0, joints=[0, 2], n=3)
    np.testing.assert_array_equal(f.apply(0.5, U), U)
    np.testing.assert_array_equal(f.apply(1.0, U), U)
    later = np.array([99.0, 98.0, 97.0])
    np.testing.assert_array_equal(f.apply(1.5, later), [10.0, 98.0, 5.0])
    np.testing.assert_array_equal(f.apply(9.0, 2 * later), [10.0, 196.0, 5.0])
    f.reset()
    np.testing.assert_array_equal(f.apply(1.5, later), later)
    np.testing.assert_array_equal(f.apply(2.0, U), [99.0, -20.0, 97.0])


def test_stuck_latches_per_joint_onsets_separately():
    f = faults.Stuck(onset=[1.0, 2.0])
    np.testing.assert_array_equal(f.apply(1.0, [1.0, 1.0]), [1.0, 1.0])
    np.testing.assert_array_equal(f.apply(2.0, [3.0, 3.0]), [1.0, 3.0])
    np.testing.assert_array_equal(f.apply(3.0, [5.0, 5.0]), [1.0, 3.0])


def test_intermittent_duty_cycle():
    # On for 0.5 s of every 2 s from t = 2 s, cleared at t = 9 s.
    f = faults.Intermittent(U0=[5.0, 0.0, -1.0], onset=2.0, period=2.0, duty=0.25, end=9.0)
    on = {1.9: False, 2.0: True, 2.4: True, 2.6: False, 3.9: False, 4.1: True, 4.6: False,
          8.2: True, 9.0: False, 10.1: False}
    for t, expected in on.items():
        np.testing.assert_array_equal(f.active(t), [expected] * 3)
        np.testing.assert_array_equal(f.apply(t, U), U + (f.U0 if expected else 0.0))


@pytest.mark.parametrize("onset, period, duty", [(0.1, 0.1, 0.5), (0.3, 0.4, 0.3), (0.013, 0.07, 0.2)])
def test_intermittent_pulses_have_one_length_at_the_sample_times(onset, period, duty):
    f = faults.Intermittent(U0=1.0, onset=onset, period=period, duty=duty, n=1)
    on = np.array([f.active(k * 1e-3)[0] for k in range(20_001)]).astype(int)
    edges = np.diff(np.r_[0, on, 0])
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    assert starts[0] == round(onset / 1e-3)
    np.testing.assert_array_equal((stops - starts)[:-1], round(duty * period / 1e-3))
    np.testing.assert_array_equal(np.diff(starts), round(period / 1e-3))


def test_compose_applies_in_order():
    loe = faults.LossOfEffectiveness(kappa=0.5, onset=0.0, n=3)
    add = faults.Additive(U0=10.0, onset=1.0, n=3)
    np.testing.assert_allclose(faults.Compose(loe, add).apply(2.0, U), 0.5 * U + 10.0)
    np.testing.assert_allclose(faults.Compose(add, loe).apply(2.0, U), 0.5 * (U + 10.0))
    both = faults.Compose(faults.NoFault(), loe, add)
    assert both.n == 3
    np.testing.assert_array_equal(both.onsets, [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(both.active(0.5), [True, True, True])


def test_compose_resets_members():
    stuck = faults.Stuck(onset=0.0, n=3)
    comp = faults.Compose(faults.Additive(U0=1.0, onset=0.0, n=3), stuck)
    np.testing.assert_array_equal(comp.apply(0.0, U), U + 1.0)
    np.testing.assert_array_equal(comp.apply(1.0, 0 * U), U + 1.0)
    comp.reset()
    np.testing.assert_array_equal(comp.apply(1.0, 0 * U), np.ones(3))


def test_compose_rejects_mismatched_joint_counts():
    with pytest.raises(ValueError, match="disagree"):
        faults.Compose(faults.Additive([1.0, 2.0], 0.0), faults.Additive([1.0, 2.0, 3.0], 0.0))


@pytest.mark.parametrize("fault, n, duration, message", [
    (faults.test2_fault(), 2, 10.0, "3 joints"),
    (faults.test1_fault(), 3, 12.0, "outside the run"),
    (faults.test1_fault(), 3, 5.0, "outside the run"),
    (faults.Additive(1.0, onset=-1.0, n=3), 3, 5.0, "outside the run"),
    (faults.test1_fault(), 3, -1.0, "duration"),
    (faults.Compose(faults.NoFault(), faults.test1_fault()), 3, 10.0, "outside the run"),
])
def test_validate_errors(fault, n, duration, message):
    with pytest.raises(ValueError, match=message):
        fault.validate(n, duration)


def test_validate_accepts_fitting_fault_and_ignores_never_faulty_joints():
    faults.test1_fault().validate(3, 30.0)
    faults.Additive(1.0, onset=[1.0, np.inf]).validate(2, 5.0)


@pytest.mark.parametrize("fault", [
    faults.NoFault(n=3), faults.Additive(U, onset=1.0), faults.LossOfEffectiveness(0.5, 1.0, n=3),
    faults.Drift(10.0, 1.0, n=3), faults.Stuck(1.0, n=3), faults.Intermittent(5.0, 1.0, period=0.5, duty=0.5, n=3),
    faults.CallableFault(lambda t, u: u, onset=1.0, n=3),
    faults.Compose(faults.CallableFault(lambda t, u: u, onset=1.0, n=3))], ids=lambda f: type(f).__name__)
def test_apply_returns_a_new_array_before_and_after_the_onset(fault):
    for t in (0.0, 2.0):  # before and after the onset
        u = U.copy()
        out = fault.apply(t, u)
        assert out is not u and not np.shares_memory(out, u), t
        out += 1.0
        np.testing.assert_array_equal(u, U)


def test_apply_checks_torque_shape():
    with pytest.raises(ValueError, match="shape"):
        faults.test1_fault().apply(0.0, np.zeros(2))


@pytest.mark.parametrize("make, message", [
    (lambda: faults.LossOfEffectiveness(kappa=1.5, onset=0.0, n=3), "kappa"),
    (lambda: faults.LossOfEffectiveness(kappa=[-0.1, 0.2], onset=0.0), "kappa"),
    (lambda: faults.Additive(U0=[1.0, 2.0], onset=[1.0, 2.0, 3.0]), "mismatched"),
    (lambda: faults.Additive(U0=1.0, onset=1.0), "number of joints"),
    (lambda: faults.Additive(U0=[1.0, np.inf], onset=0.0), "U0"),
    (lambda: faults.Additive(U0=[1.0, 2.0], onset=np.nan), "NaN"),
    (lambda: faults.Additive(U0=[1.0, 2.0], onset=2.0, end=1.0), "end"),
    (lambda: faults.Stuck(onset=1.0, joints=(3,), n=3),
     r"out of range for n = 3 \(numbered from 0: 0 ... 2\)"),
    (lambda: faults.Drift(rate=1.0, onset=0.0, limit=-1.0, n=2), "limit"),
    (lambda: faults.Intermittent(U0=1.0, onset=0.0, period=0.0, duty=0.5, n=2), "period"),
    (lambda: faults.Intermittent(U0=1.0, onset=0.0, period=1.0, duty=1.5, n=2), "duty"),
    (lambda: faults.Compose(), "at least one"),
    # not joint numbers: 1.5 and True were truncated to joint 1 silently
    (lambda: faults.Additive(U0=1.0, onset=0.0, n=3, joints=(1.5,)), "must be joint numbers"),
    (lambda: faults.Additive(U0=1.0, onset=0.0, n=3, joints=(True,)), "must be joint numbers"),
    (lambda: faults.Additive(U0=1.0, onset=0.0, n=3, joints=(0, True)), "must be joint numbers"),
])
def test_bad_fault_parameters_are_rejected(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_payload_schedules():
    assert faults.ConstantPayload(3.5)(100.0) == 3.5
    ramp = faults.RampPayload()
    values = (ramp(-1.0), ramp(0.0), ramp(12.5), ramp(25.0), ramp(40.0))
    assert values == (10.0, 10.0, 6.0, 2.0, 2.0)
    stairs = faults.StaircasePayload(times=[0.0, 5.0, 10.0], masses=[1.0, 4.0, 0.0])
    values = [stairs(t) for t in (-1.0, 0.0, 4.99, 5.0, 9.0, 10.0, 50.0)]
    assert values == [1.0, 1.0, 1.0, 4.0, 4.0, 0.0, 0.0]
    wrapped = faults.CallablePayload(lambda t: 2.0 + np.sin(t))
    assert wrapped(np.pi / 2) == pytest.approx(3.0)
    np.testing.assert_allclose(ramp.evaluate([0.0, 25.0]), [10.0, 2.0])
    for schedule in (ramp, stairs, wrapped, faults.ConstantPayload(0.0)):
        schedule.validate(30.0)


def test_payload_evaluate_gives_the_schedules_numbers_bit_for_bit():
    # simulate() and the batched loop take m0 from evaluate: it must be __call__'s m0,
    # on the sample grid and at the ends and switches themselves
    t = np.concatenate([np.arange(-100, 3001) * 1e-3, [0.5, 2.5, 0.2, 1.0, 2.0, 1e9]])
    # 9.9 -> 1.98 over [0, 2.5]: the formula at t_end is 1.9800000000000004, not m_end
    for p in (faults.RampPayload(10.0, 2.0, 0.5, 2.5), faults.RampPayload(),
              faults.RampPayload(9.9, 1.98, 0.0, 2.5),
              faults.ConstantPayload(4.0),
              faults.StaircasePayload((0.2, 1.0, 2.0), (1.0, 5.0, 0.0)),
              faults.CallablePayload(lambda x: 1.0 + x)):
        got = p.evaluate(t)
        assert got.shape == t.shape
        assert np.array_equal(got, [p(float(x)) for x in t]), p


@pytest.mark.parametrize("kind", [faults.ConstantPayload, faults.RampPayload,
                                  faults.StaircasePayload])
def test_a_payload_subclass_with_its_own_m0_is_evaluated_and_validated_by_it(kind):
    class Lighter(kind):
        def __call__(self, t):
            return super().__call__(t) - 20.0

    p = Lighter(*{faults.ConstantPayload: (4.0,), faults.RampPayload: (),
                  faults.StaircasePayload: ((0.0, 1.0), (5.0, 1.0))}[kind])
    t = np.linspace(0.0, 2.0, 11)
    assert np.array_equal(p.evaluate(t), [p(float(x)) for x in t])
    with pytest.raises(ValueError, match="payload mass must be finite and >= 0 kg"):
        p.validate(2.0)


@pytest.mark.parametrize("make", [
    lambda: faults.ConstantPayload(-1.0),
    lambda: faults.RampPayload(m_end=-2.0),
    lambda: faults.RampPayload(m_start=np.nan),
    lambda: faults.StaircasePayload(times=[0.0, 1.0], masses=[1.0, -0.5]),
])
def test_negative_masses_rejected_at_construction(make):
    with pytest.raises(ValueError, match="mass"):
        make()


@pytest.mark.parametrize("make, message", [
    (lambda: faults.RampPayload(t_start=5.0, t_end=5.0), "t_start < t_end"),
    (lambda: faults.StaircasePayload(times=[0.0, 0.0], masses=[1.0, 2.0]), "increasing"),
    (lambda: faults.StaircasePayload(times=[0.0], masses=[1.0, 2.0]), "as many"),
    (lambda: faults.CallablePayload(3.0), "callable"),
])
def test_bad_schedules_rejected(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_callable_payload_negative_or_nan_caught_by_validate():
    negative_late = faults.CallablePayload(lambda t: 10.0 - t)
    negative_late.validate(10.0)
    with pytest.raises(ValueError, match=r"m0\(1[0-9.]* s\) = -"):
        negative_late.validate(12.0)
    with pytest.raises(ValueError, match="finite"):
        faults.CallablePayload(lambda t: np.nan).validate(1.0)
    with pytest.raises(ValueError, match="duration"):
        faults.ConstantPayload(1.0).validate(0.0)


FAULT_CLASSES = [faults.NoFault, faults.Additive, faults.LossOfEffectiveness, faults.Drift,
                 faults.Stuck, faults.Intermittent, faults.StaircasePayload, faults.Compose]


@pytest.mark.parametrize("cls", FAULT_CLASSES)
def test_every_parameter_is_documented(cls):
    doc = inspect.getdoc(cls)
    for name in inspect.signature(cls).parameters:
        documented = re.search(rf"^\*?(\w+, )*{name}(, \w+)* :", doc, re.MULTILINE)
        assert documented, f"{cls.__name__}: parameter {name!r} is not documented"


def test_unknown_keyword_is_rejected():
    with pytest.raises(TypeError):
        faults.Additive(U0=[1.0, 2.0], onset=1.0, stop=3.0)


def test_parts_refuse_strings_and_bools_for_numbers():
    """numpy and float() read "350" as 350 and True as 1: an actuator lost whole
    (kappa=True), a payload of "5" kg, a fault of "350" N·m, q0 of [True, False, True]."""
    from puma_ftc import faults as F
    from puma_ftc.reference import Cycloid, Sinusoid
    from puma_ftc.scenarios import get_scenario
    for make, message in (
            (lambda: F.Additive(U0="350", onset=1.0, n=3), "U0 must be a number or one per joint"),
            (lambda: F.Additive(U0=None, onset=1.0, n=3), "U0 must be a number or one per joint"),
            (lambda: F.LossOfEffectiveness(kappa=True, onset=1.0, n=3), "kappa must be a number"),
            (lambda: F.ConstantPayload("5"), "must be a finite mass >= 0 kg, got '5'"),
            (lambda: F.ConstantPayload(None), "must be a finite mass"),
            (lambda: F.RampPayload(10.0, 2.0, "0", 5.0), "t_start must be a number of seconds"),
            (lambda: F.StaircasePayload((0.0, True), (5.0, 2.0)), "times.i. must be a number"),
            (lambda: Cycloid(0.0, 1.0, "5"), "tf must be finite and > 0 s, got '5'"),
            (lambda: Sinusoid("0.5", 1.0, 1.0), "offset must be a number or an array of numbers"),
            (lambda: get_scenario("test1").replace(q0=["0", "0", "0"]), "q0 must be a finite 1-D"),
            (lambda: get_scenario("test1").replace(q0=[True, False, True]), "q0 must be a finite"),
            (lambda: get_scenario("test1").replace(dq0=["0", "0", "0"]), "dq0 must be finite")):
        with pytest.raises(ValueError, match=message):
            make()
    # numpy numbers and 0-d arrays are numbers
    assert np.array_equal(F.Additive(U0=np.float32(3.0), onset=np.array(1.0), n=3).U0, [3.0] * 3)
    assert F.RampPayload(np.float64(10.0), 2, np.int64(0), 5).t_start == 0.0


@pytest.mark.parametrize("make, faulty", [
    (lambda **kw: faults.LossOfEffectiveness(0.4, 1.0, **kw), lambda t, u: 0.6 * u),
    (lambda **kw: faults.Drift(100.0, 1.0, limit=30.0, **kw),
     lambda t, u: u + min(100.0 * (t - 1.0), 30.0)),
    (lambda **kw: faults.Stuck(1.0, **kw), lambda t, u: np.array([11.0, -20.0])),  # u(1 s)
])
def test_loe_drift_and_stuck_clear_at_end_as_additive_does(make, faulty):
    """end was Additive's and Intermittent's alone: a loss of effectiveness, a drift or a
    stuck joint could not clear (a researcher's trial). Joint 1 clears at 2 s, joint 2
    never; the torque commanded is u(t) = (10 + t, -20)."""
    fault = make(end=[2.0, np.inf], n=2)
    fault.reset()
    for t in (0.5, 1.0, 1.5, 1.999, 2.0, 3.0):
        u = np.array([10.0 + t, -20.0])
        on = np.array([1.0 <= t < 2.0, t >= 1.0])
        assert list(fault.active(t)) == list(on), t
        assert np.allclose(fault.apply(t, u), np.where(on, faulty(t, u), u), rtol=0,
                           atol=1e-12), t
    never = make(n=2)
    assert (never.end == np.inf).all() and never.active(1e9).all()
    with pytest.raises(ValueError, match="must be later than onset"):
        make(end=1.0, n=2)
    assert make(end=[2.0, 3.0, 4.0]).n == 3  # end's length tells the joints, as onset's


def test_the_batch_and_simulate_agree_on_clearing_faults():
    from puma_ftc.batch import simulate_batch
    from puma_ftc.controllers import PID
    from puma_ftc.plant import ClosedFormPlant
    from puma_ftc.scenarios import test2
    from puma_ftc.simulate import SimOptions, simulate
    base = test2(fault=False, duration=0.4)
    options = SimOptions(duration=0.4)
    kinds = [faults.LossOfEffectiveness(0.5, 0.1, end=0.2, n=3),
             faults.Drift(2000.0, 0.1, end=0.25, n=3),
             faults.Stuck(0.1, end=(0.2, 0.3, np.inf))]
    scenarios = [base.replace(fault=f) for f in kinds]
    batch = simulate_batch(scenarios, PID(), options, traces=True)
    for s, bt in zip(scenarios, batch.traces):
        single = simulate(ClosedFormPlant(), PID(), s, options)
        assert np.allclose(bt.u_applied, single.u_applied, rtol=0, atol=1e-9)
        assert np.array_equal(bt.fault_active, single.fault_active)
        k = int(np.flatnonzero(single.t == 0.3)[0])  # every one cleared on joint 1 by 0.3 s
        assert not single.fault_active[k:, 0].any() and single.fault_active[k - 110, 0]
        assert np.array_equal(single.u_applied[k:, 0], single.u_cmd[k:, 0])


def test_an_onset_of_minus_infinity_is_refused_on_any_joint():
    """It would make the fault act from the start and the first onset −inf."""
    with pytest.raises(ValueError, match="onset must be a time"):
        faults.Additive(1.0, onset=[-np.inf, 1.0, 1.0])


def test_a_callable_payload_is_checked_at_the_runs_last_instant_too():
    from puma_ftc.payloads import CallablePayload
    with pytest.raises(ValueError):
        CallablePayload(lambda t: 1.0 if t < 2 else -1.0).validate(2.0)
    CallablePayload(lambda t: 1.0 if t <= 2 else -1.0).validate(2.0)


def test_a_compose_says_what_each_of_its_parts_has_wrong_at_once():
    """Only the first part's onset outside the run was said; mended, the next one's came
    (a user trial)."""
    both = faults.Compose(faults.LossOfEffectiveness(0.4, 1.0, joints=(0,), n=3),
                          faults.Drift(50.0, 2.0, limit=100.0, joints=(2,), n=3))
    with pytest.raises(ValueError) as info:
        both.validate(3, 0.9)
    assert str(info.value) == (
        "Compose, 2 of its 2 parts do not fit: part 1 (LossOfEffectiveness): fault onset(s) "
        "[1.] s of joint(s) 1 (counting from 1) lie outside the run [0, 0.9) s; part 2 "
        "(Drift): fault onset(s) [2.] s of joint(s) 3 (counting from 1) lie outside the run "
        "[0, 0.9) s")
    with pytest.raises(ValueError, match=r"^Compose, part 2 \(Drift\): fault onset\(s\) \[2\.\]"):
        both.validate(3, 1.5)
    both.validate(3, 2.5)
