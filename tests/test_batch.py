"""The batched loop equals B single runs of simulate() on the closed-form plant."""

import numpy as np
import pytest

from puma_ftc import faults as F
from puma_ftc import metrics
from puma_ftc.batch import BatchClosedForm, simulate_batch, solve3, supports_batch
from puma_ftc.batch_inputs import BatchInputs
from puma_ftc.batch_metrics import StreamingIndices
from puma_ftc.closed_form import PRINTED, ClosedForm
from puma_ftc.controllers import AFT2BC, PID, ComputedTorque, Controller
from puma_ftc.plant import ClosedFormPlant
from puma_ftc.robot import load_puma
from puma_ftc.scenarios import test1, test2
from puma_ftc.simulate import SimOptions, simulate

D = 1.2  # s: long enough for every fault below to switch on (and off), short for CI


def _mixed():
    """Different faults, onsets, payload profiles, initial states, noise and seeds."""
    s1, s2 = test1(duration=D), test2(duration=D)
    scenarios = [
        s1.replace(fault=F.Additive([100.0, 200.0, 50.0], onset=0.6)),
        s1.replace(fault=F.Additive([300.0, 0.0, 50.0], onset=[0.4, np.inf, 0.9], end=1.1),
                   q0=s1.q0 + 0.01),
        s1.replace(fault=F.Compose(F.LossOfEffectiveness(0.4, 0.5, n=3),
                                   F.Drift(50.0, 0.2, limit=80.0, n=3)),
                   payload=F.ConstantPayload(3.0)),
        s2.replace(fault=F.Intermittent(150.0, 0.3, period=0.4, duty=0.3, n=3),
                   payload=F.StaircasePayload((0.0, 0.5, 1.0), (5.0, 1.0, 7.0))),
        s2.replace(fault=F.NoFault(), dq0=np.array([0.1, -0.1, 0.05])),
        s1.replace(fault=F.Compose(F.Additive(20.0, 0.3, n=3), F.Stuck(0.7, joints=(1,), n=3))),
    ]
    options = [SimOptions(duration=D, seed=10 + i, noise_q=1e-4 * (i % 2),
                          noise_dq=1e-3 * (i % 3 > 0), torque_limit=3000.0 if i == 2 else None)
               for i in range(len(scenarios))]
    return scenarios, options


class _Constant(Controller):
    """``value`` N·m (default 100) on every joint of every run."""

    name = "constant"

    def __init__(self, value=100.0):
        self.value = value

    def reset(self, n, dt, batch=None):
        super().reset(n, dt)

    def step(self, t, q, dq, qd, dqd, ddqd):
        return np.full(np.shape(q), self.value)


def test_the_torque_limit_clips_the_command_and_the_fault_adds_after_it():
    """Worked by hand: 100 N·m clipped to 50, then the additive fault's 30: 80 N·m. Both
    loops: the batch ignoring its torque limit, and the fault added before the clip in
    simulate, passed every test."""
    scenario = test2(duration=0.05).replace(fault=F.Additive(30.0, onset=0.0, n=3))
    limited, free = SimOptions(duration=0.05, torque_limit=50.0), SimOptions(duration=0.05)
    single = simulate(ClosedFormPlant(), _Constant(), scenario, limited)
    batch = simulate_batch([scenario, scenario], _Constant(), [limited, free], traces=True)
    assert batch.status == ["ok", "ok"]
    for trace in (single, batch.traces[0]):
        assert np.all(trace.u_cmd == 100.0) and np.all(trace.u_applied == 80.0)
    assert np.all(batch.traces[1].u_applied == 130.0)  # the other run of the batch: no limit
    assert _close(batch.traces[0].q, single.q)
    # the lower side: −100 clipped to −50, plus 30: −20 N·m (a clip of the upper side alone
    # passed the test above)
    single = simulate(ClosedFormPlant(), _Constant(-100.0), scenario, limited)
    batch = simulate_batch([scenario], _Constant(-100.0), [limited], traces=True)
    for trace in (single, batch.traces[0]):
        assert np.all(trace.u_applied == -20.0)


def test_a_fault_that_never_starts_has_the_metrics_of_simulate():
    """An onset at infinity on every joint: no fault indices in the batch either."""
    scenario = test2(duration=0.2).replace(fault=F.Additive(30.0, onset=np.inf, n=3))
    faulty = scenario.replace(fault=F.Additive(30.0, onset=0.1, n=3))
    opts = SimOptions(duration=0.2)
    batch = simulate_batch([scenario, faulty], PID(), [opts, opts])
    expected = metrics.of_trace(simulate(ClosedFormPlant(), PID(), scenario, opts))
    assert batch.metrics[0].keys() == expected.keys()
    assert "recovery_time" not in batch.metrics[0] and "recovery_time" in batch.metrics[1]


def test_noise_on_one_joint_only_as_simulate():
    """noise_q = (1e-3, 0, 0): the batch draws it (a check for noise on every joint drew
    none) as simulate does."""
    scenario = test2(fault=False, duration=0.2)
    noisy = SimOptions(duration=0.2, noise_q=(1e-3, 0.0, 0.0), noise_dq=(0.0, 0.0, 1e-2), seed=4)
    single = simulate(ClosedFormPlant(), PID(), scenario, noisy)
    clean = simulate(ClosedFormPlant(), PID(), scenario, SimOptions(duration=0.2))
    batch = simulate_batch([scenario], PID(), [noisy], traces=True)
    assert not np.allclose(single.q, clean.q)
    for name in ("q", "dq", "u_cmd"):
        assert _close(getattr(batch.traces[0], name), getattr(single, name)), name


def _close(a, b, tol=1e-9):
    """|a − b| ≤ tol relative to the signal's scale (a stuck joint's torque reaches 1e6 N·m)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = max(1.0, float(np.nanmax(np.abs(b)[np.isfinite(b)], initial=0.0)))
    same_inf = np.array_equal(np.isinf(a), np.isinf(b)) and np.array_equal(np.isnan(a), np.isnan(b))
    fin = np.isfinite(b)
    return same_inf and np.all(np.abs(a[fin] - b[fin]) <= tol * scale)


@pytest.fixture(scope="module")
def mixed_runs():
    scenarios, options = _mixed()
    batch = simulate_batch(scenarios, AFT2BC(), options, traces=True, chunk=400)
    singles = [simulate(ClosedFormPlant(), AFT2BC(), s, o) for s, o in zip(scenarios, options)]
    return batch, singles


def test_batched_traces_equal_single_runs(mixed_runs):
    batch, singles = mixed_runs
    assert batch.status == ["ok"] * len(singles)
    for bt, st in zip(batch.traces, singles):
        for name in ("q", "dq", "q_ref", "dq_ref", "ddq_ref", "u_cmd", "u_applied"):
            assert _close(getattr(bt, name), getattr(st, name)), name
        assert np.array_equal(bt.payload, st.payload)
        assert np.array_equal(bt.fault_active, st.fault_active)
        assert np.array_equal(bt.t, st.t)
        assert bt.meta == st.meta
        for key, value in st.diagnostics.items():
            assert _close(bt.diagnostics[key], value), key


def test_batched_metrics_equal_of_trace(mixed_runs):
    batch, singles = mixed_runs
    for m, st in zip(batch.metrics, singles):
        expected = metrics.of_trace(st)
        assert m.keys() == expected.keys()
        for key, value in expected.items():
            assert _close(m[key], value), key
    assert "recovery_time" not in batch.metrics[4]  # NoFault: no fault indices, as of_trace


def test_batch_is_not_looped_per_scenario():
    """One batch of B is one loop: the plant is asked for q̈ as often for B = 64 runs as for
    one (300 samples × 4 RK4 stages), each time for all 64 states at once. (The speed-up
    itself is measured in benchmarks/bench_campaign.py, not here.)"""

    class Counting(BatchClosedForm):
        def __init__(self):
            super().__init__()
            self.shapes = []

        def acceleration(self, q, dq, u, m0):
            self.shapes.append(np.shape(q))
            return super().acceleration(q, dq, u, m0)

    s = test1(fault=False, duration=0.3)
    one, many = Counting(), Counting()
    simulate_batch([s], AFT2BC(), SimOptions(duration=0.3), plant=one)
    simulate_batch([s] * 64, AFT2BC(), SimOptions(duration=0.3), plant=many)
    assert len(one.shapes) == len(many.shapes) == 300 * 4
    assert set(many.shapes) == {(64, 3)}


def test_pid_batched_equals_single():
    scenarios, options = _mixed()
    batch = simulate_batch(scenarios[:2], PID(), options[:2], traces=True)
    for bt, s, o in zip(batch.traces, scenarios, options):
        st = simulate(ClosedFormPlant(), PID(), s, o)
        assert _close(bt.q, st.q) and _close(bt.u_cmd, st.u_cmd)


def test_a_reference_subclass_runs_its_own_sample_in_the_batch():
    # the batch evaluates references ahead by evaluate: a subclass that changes sample
    # only must still be followed as simulate follows it (sample at each step)
    base = test1(fault=False, duration=0.3)

    class Lifted(type(base.reference)):
        def sample(self, t):
            q, dq, ddq = super().sample(t)
            return q + 0.05 * t, dq + 0.05, ddq

    lifted = base.replace(reference=Lifted(**{k: getattr(base.reference, k)
                                              for k in ("offset", "amplitude", "omega", "phase")}))
    opts = SimOptions(duration=0.3)
    batch = simulate_batch([lifted, base], AFT2BC(), opts, traces=True)
    for bt, sc in zip(batch.traces, (lifted, base)):
        st = simulate(ClosedFormPlant(), AFT2BC(), sc, opts)
        assert _close(bt.q_ref, st.q_ref) and _close(bt.dq_ref, st.dq_ref)
        assert _close(bt.q, st.q) and _close(bt.u_cmd, st.u_cmd)
    assert np.abs(batch.traces[0].q_ref - batch.traces[1].q_ref).max() > 0.01


def test_a_reference_and_a_payload_of_ones_own_without_evaluate_run_in_the_batch():
    # a Scenario needs only sample (reference) and __call__, validate (payload)
    base = test2(fault=False, duration=0.3)

    class OnlySample:
        n = 3

        def sample(self, t):
            return np.full(3, 0.1 * t), np.full(3, 0.1), np.zeros(3)

    class OnlyCall:
        def __call__(self, t):
            return 4.0 + t

        def validate(self, duration):
            pass

    sc = base.replace(reference=OnlySample(), payload=OnlyCall())
    opts = SimOptions(duration=0.3)
    bt = simulate_batch([sc], PID(), opts, traces=True).traces[0]
    st = simulate(ClosedFormPlant(), PID(), sc, opts)
    assert np.array_equal(bt.payload, st.payload) and np.array_equal(bt.q_ref, st.q_ref)
    assert _close(bt.q, st.q) and _close(bt.u_cmd, st.u_cmd)


def test_a_compose_with_a_sized_no_fault_traces_as_simulate():
    # Compose.active on a column of times met NoFault's (n,) with the others' (N, n)
    s = test1(fault=False, duration=0.3).replace(
        fault=F.Compose(F.NoFault(n=3), F.Additive(1.0, onset=0.1, joints=(2,), n=3)))
    bt = simulate_batch([s], PID(), SimOptions(duration=0.3), traces=True).traces[0]
    st = simulate(ClosedFormPlant(), PID(), s, SimOptions(duration=0.3))
    assert np.array_equal(bt.fault_active, st.fault_active) and bt.fault_active[:, 2].sum() == 201
    assert not bt.fault_active[:, :2].any() and _close(bt.u_applied, st.u_applied)


def test_divergence_marks_the_run_and_the_others_go_on():
    s = test1(fault=False, duration=0.5)
    slow = SimOptions(duration=0.5, max_speed=0.05)
    batch = simulate_batch([s, s], AFT2BC(), [SimOptions(duration=0.5), slow])
    assert batch.status == ["ok", "diverged"] and batch.metrics[1] is None
    with pytest.raises(RuntimeError) as single:
        simulate(ClosedFormPlant(), AFT2BC(), s, slow)
    assert batch.messages[1] == str(single.value)
    ok = metrics.of_trace(simulate(ClosedFormPlant(), AFT2BC(), s, SimOptions(duration=0.5)))
    assert _close(batch.metrics[0]["IAE"], ok["IAE"])


class _Keys(PID):
    """PID whose diagnostics change keys at sample 3."""

    def reset(self, n, dt, batch=None):
        super().reset(n, dt, batch)
        self.k = 0

    def diagnostics(self):
        self.k += 1
        return {"a" if self.k < 3 else "b": np.zeros(self._shape)}


def test_bad_calls_are_clear_errors_before_the_loop_or_as_simulate_gives_them():
    s = test1(fault=False, duration=0.1)
    for plant, what in ((load_puma(), "Robot"), (ClosedFormPlant(), "ClosedFormPlant")):
        with pytest.raises(ValueError, match=f"give a BatchClosedForm, not a {what}"):
            simulate_batch([s], PID(), plant=plant)  # failed inside the loop, or with
            # 'Robot' object has no attribute 'acceleration'
    with pytest.raises(ValueError, match=r"takes a list of scenarios; for one run, \[scenario\]"):
        simulate_batch(s, PID())  # 'Scenario' object is not iterable
    with pytest.raises(ValueError, match=r"takes Scenario objects, got \['str'\]"):
        simulate_batch(["test1"], PID())
    with pytest.raises(ValueError, match="options must be a SimOptions, got dict"):
        simulate(ClosedFormPlant(), PID(), s, {"rate": 500})
    for run in (lambda: simulate(ClosedFormPlant(), _Keys(), s),
                lambda: simulate_batch([s, s], _Keys(), traces=True)):
        with pytest.raises(ValueError, match=r"diagnostics changed keys at sample 2: \['b'\], "
                                             r"first \['a'\]"):
            run()


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # the overflow, on purpose
@pytest.mark.parametrize("fast", [True, False])
def test_a_state_that_turns_non_finite_marks_its_run_on_either_solver(fast):
    # fast=False called ClosedForm.forward_dynamics, which refuses a non-finite state: the
    # ValueError of run 0 lost the whole batch
    s = test1(fault=False, duration=0.2)
    huge = s.replace(fault=F.Additive(1e300, onset=0.1, joints=(0,), n=3))
    opts = SimOptions(duration=0.2, max_speed=1e200)
    res = simulate_batch([huge, s], PID(), opts, plant=BatchClosedForm(fast=fast))
    assert res.status == ["diverged", "ok"] and "non-finite state" in res.messages[0]
    with pytest.raises(RuntimeError) as single:
        simulate(ClosedFormPlant(), PID(), huge, opts)
    assert res.messages[0] == str(single.value)


@pytest.mark.parametrize("errata", [None, PRINTED])
def test_batched_dynamics_equal_closed_form(errata):
    cf = ClosedForm() if errata is None else ClosedForm(errata=errata)
    rng = np.random.default_rng(3)
    q, dq, u = rng.uniform(-3, 3, (3, 200, 3))
    u *= 300
    m0 = rng.uniform(0, 10, 200)
    expected = cf.forward_dynamics(q, dq, u, m0)
    for fast in (True, False):
        got = BatchClosedForm(cf, fast=fast).acceleration(q, dq, u, m0)
        assert np.allclose(got, expected, rtol=1e-12, atol=1e-12)


def test_solve3_against_lapack():
    rng = np.random.default_rng(4)
    a = rng.standard_normal((50, 3, 3)) + 3 * np.eye(3)
    r = rng.standard_normal((50, 3))
    assert np.allclose(solve3(a, r), np.linalg.solve(a, r[..., None])[..., 0], rtol=1e-12)


FAULTS = [F.Additive([1.0, 2.0, 3.0], onset=[0.1, 0.3, np.inf], end=0.7),
          F.LossOfEffectiveness([0.2, 0.5, 1.0], onset=0.25),
          F.Drift([10.0, -5.0, 1.0], onset=0.2, limit=[1.0, 2.0, np.inf]),
          F.Intermittent(7.0, onset=0.1, period=0.13, duty=0.4, end=0.8, n=3),
          F.Compose(F.Additive(4.0, 0.3, n=3), F.LossOfEffectiveness(0.5, 0.5, n=3),
                    F.Stuck(0.6, joints=(2,), n=3))]


def test_fault_stages_apply_exactly_like_the_fault():
    """The batched u_f = a ⊙ u + b (and the Stuck latch) is bit-identical to fault.apply."""
    s = test1(fault=False, duration=1.0)
    scenarios = [s.replace(fault=f) for f in FAULTS]
    inputs = BatchInputs(scenarios, [SimOptions()] * len(FAULTS), 3, 1000.0, 1001)
    from puma_ftc.batch import _Loop
    loop = _Loop.__new__(_Loop)
    loop.held = [None] * inputs.depth
    rng = np.random.default_rng(0)
    t = inputs.times(0, 1000)
    stages = inputs.fault(t)
    for f in FAULTS:
        f.reset()
    for i, tk in enumerate(t):
        u = rng.uniform(-100, 100, (len(FAULTS), 3))
        got = u
        for d, stage in enumerate(stages):
            got = loop._stage(d, i, got, *stage)
        for b, f in enumerate(FAULTS):
            assert np.array_equal(got[b], f.apply(tk, u[b])), (type(f).__name__, tk)


def test_streaming_indices_equal_indices_in_chunks():
    rng = np.random.default_rng(7)
    rows, n, rate = 1201, 3, 1000.0
    t = np.arange(rows) / rate
    e = rng.standard_normal((rows, 2, n)) * 1e-3
    e[700:, 0] *= 20  # a fault-like excursion that ends
    e[1100:, 0] *= 0.01
    e[-1, 1, 2] = 1.0  # still outside the band at the last sample: recovery inf
    u = rng.standard_normal((rows, 2, n)) * 100
    onsets = np.array([[0.7, 0.7, np.inf], [0.5, 0.9, 1.1]])
    acc = StreamingIndices(rate, rows, onsets, np.array([True, True]))
    for k0 in range(0, rows, 250):
        acc.update(k0, e[k0:k0 + 250], u[k0:k0 + 250])
    for b in range(2):
        expected = metrics.indices(t, e[:, b], u[:, b], fault_onset=onsets[b])
        got = acc.result(b)
        assert got.keys() == expected.keys()
        for key in expected:
            assert _close(got[key], expected[key], 1e-12), key
    assert np.isinf(acc.result(1)["recovery_time"][2])


def test_bad_batches_are_refused():
    s = test1(fault=False, duration=0.1)
    ctc = ComputedTorque(load_puma())
    with pytest.raises(ValueError, match="no batch mode"):
        simulate_batch([s], ctc, SimOptions(duration=0.1))
    assert not supports_batch(ctc) and supports_batch(PID())
    with pytest.raises(ValueError, match="share rate"):
        simulate_batch([s, s], AFT2BC(),
                       [SimOptions(duration=0.1), SimOptions(rate=500.0, duration=0.1)])
    with pytest.raises(ValueError, match="one duration"):
        simulate_batch([s, s.replace(duration=0.2)], AFT2BC(), SimOptions())

    class Odd(F.Additive):
        pass

    with pytest.raises(ValueError, match="Odd has no batched form"):
        simulate_batch([s.replace(fault=Odd(1.0, 0.05, n=3))], AFT2BC(), SimOptions(duration=0.1))


class _Scribbler(PID):
    """PID that overwrites every input array after using it (legal: they are its own)."""

    def step(self, t, q, dq, qd, dqd, ddqd):
        u = super().step(t, q, dq, qd, dqd, ddqd)
        for x in (q, dq, qd, dqd, ddqd):
            x[...] = 1e3
        return u


def test_a_controller_writing_into_its_inputs_moves_nothing_but_itself():
    s = test1(fault=False, duration=0.3)
    res = simulate_batch([s, s], _Scribbler(), SimOptions(), traces=True)
    single = simulate(ClosedFormPlant(), _Scribbler(), s)
    assert res.status == ["ok", "ok"]
    for tr in res.traces:
        for name in ("q", "dq", "q_ref", "dq_ref", "ddq_ref", "u_cmd"):
            assert _close(getattr(tr, name), getattr(single, name)), name


class _NaNAfter:
    """A reference that turns non-finite (q_d = NaN) from t0 on."""

    def __init__(self, ref, t0):
        self.ref, self.t0, self.n = ref, t0, ref.n

    def sample(self, t):
        qd, dqd, ddqd = self.ref.sample(t)
        return (qd * np.nan if t >= self.t0 else qd), dqd, ddqd

    def evaluate(self, t):
        qd, dqd, ddqd = self.ref.evaluate(t)
        return np.where(np.asarray(t)[..., None] >= self.t0, np.nan, qd), dqd, ddqd


@pytest.mark.parametrize("make", [PID, AFT2BC])
def test_a_non_finite_torque_is_reported_as_simulate_does(make):
    """The batch checks every sample's torque: a run whose reference turns NaN at 0.5 s
    dies then, blamed on the reference as simulate blames it (not 'non-finite state' a
    sample later); the other run is untouched (AFT2BC's W was NaN for the whole batch)."""
    from puma_ftc.simulate import SimulationDiverged
    good = test1(fault=False, duration=1.0)
    bad = good.replace(reference=_NaNAfter(good.reference, 0.5))
    with pytest.raises(SimulationDiverged) as single:
        simulate(ClosedFormPlant(), make(), bad)
    res = simulate_batch([bad, good], make(), SimOptions(), traces=True)
    assert res.status == ["diverged", "ok"]
    assert res.messages[0] == str(single.value)
    assert "t = 0.5000 s (the reference returned a non-finite q_d" in res.messages[0]
    alone = simulate_batch([good], make(), SimOptions(), traces=True)
    assert res.traces[1] == alone.traces[0]


class _Wide(PID):
    """A PID whose batched step returns one joint too many."""

    def step(self, t, q, dq, qd, dqd, ddqd):
        u = super().step(t, q, dq, qd, dqd, ddqd)
        return np.concatenate([u, np.zeros(u.shape[:-1] + (1,))], axis=-1)


def test_a_batched_torque_of_the_wrong_shape_is_named():
    s = test1(fault=False, duration=0.1)
    with pytest.raises(ValueError, match=r"returned torque of shape \(2, 4\) in batch mode, "
                                         r"expected \(2, 3\)"):
        simulate_batch([s, s], _Wide())


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # the overflow, on purpose
def test_a_run_that_dies_is_put_at_rest_so_its_state_never_reaches_the_others():
    """Its non-finite velocity would reach AFT2BC's basis, evaluated over the whole batch,
    and turn every run's torque NaN (both runs diverged)."""
    s = test1(fault=False, duration=1.0)
    bad = s.replace(fault=F.Additive(1e300, onset=0.5, n=3))
    b = simulate_batch([s, bad], AFT2BC())
    assert b.status == ["ok", "diverged"]
    alone = metrics.of_trace(simulate(ClosedFormPlant(), AFT2BC(), s))
    assert _close(b.metrics[0]["IAE"], alone["IAE"])


def test_a_speed_at_the_bound_is_admissible_as_in_simulate():
    """|q̇| = max_speed diverged ("|dq| = 7.7 > max_speed = 7.7"), in the batch and in
    simulate alike; beyond it does."""
    s = test1(fault=False, duration=0.2)
    free = simulate_batch([s], PID(), SimOptions(duration=0.2), traces=True).traces[0]
    peak = float(np.abs(free.dq).max())
    at = simulate_batch([s, s], PID(), [SimOptions(duration=0.2, max_speed=peak),
                                        SimOptions(duration=0.2, max_speed=peak * (1 - 1e-12))])
    assert at.status == ["ok", "diverged"]
