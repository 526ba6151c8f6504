"""Parts a user writes (faults, payloads, controllers with a batch mode or diagnostics of
their own): what the loops hold them to is checked where it goes wrong, with the part and
the time named, before a long run rather than after it (review of the workflow)."""

import numpy as np
import pytest

from puma_ftc import faults as F
from puma_ftc.batch import simulate_batch
from puma_ftc.compare import compare, write_report
from puma_ftc.controllers import PID, Controller
from puma_ftc.plant import ClosedFormPlant
from puma_ftc.scenarios import test1
from puma_ftc.simulate import simulate
from puma_ftc.trace import Trace


class _Late:
    """A fault of one's own whose validate checks only n: onset 6 s in a 4 s run."""

    n, onsets = 3, np.full(3, 6.0)

    def validate(self, n, duration):
        assert n == self.n

    def apply(self, t, u):
        return u

    def active(self, t):
        return np.zeros(3, bool)

    def reset(self):
        pass


class _Forgets(_Late):
    """apply forgets its return once the fault is on (from 0.02 s)."""

    onsets = np.full(3, 0.02)

    def apply(self, t, u):
        if t < 0.02:
            return u


class _OnsetsMethod(_Late):
    def onsets(self):  # noqa: D102 (a method, where a property was meant)
        return np.zeros(3)


class _Negative:
    """m0 = 10 − 40 t kg, whose validate checks nothing: negative from 0.25 s."""

    def __call__(self, t):
        return 10.0 - 40.0 * t

    def validate(self, duration):
        pass


def test_a_fault_of_ones_own_is_checked_where_it_breaks_the_rule():
    s = test1(fault=False, duration=4.0)
    with pytest.raises(ValueError, match=r"fault onset\(s\) \[6. 6. 6.\] s .* lie outside the run"):
        simulate(ClosedFormPlant(), PID(), s.replace(fault=_Late()))  # metrics refused it after
    with pytest.raises(ValueError, match="lie outside the run"):
        simulate_batch([s.replace(fault=_Late())], PID())
    with pytest.raises(ValueError, match=r"_OnsetsMethod.onsets must be per-joint onset times "
                                         r"\[s\] \(make it a property"):
        simulate(ClosedFormPlant(), PID(), s.replace(fault=_OnsetsMethod()))
    short = test1(fault=False, duration=0.05).replace(fault=_Forgets())
    with pytest.raises(ValueError, match=r"fault _Forgets.apply returned NoneType of shape \(\) "
                                         r"at t = 0.0200 s, expected \(3,\) numbers"):
        simulate(ClosedFormPlant(), PID(), short)  # pinocchio's ArgumentError in aba before
    with pytest.raises(ValueError, match="Compose needs each fault's number of joints n .*"
                                         "_NoN has none"):
        F.Compose(F.Additive(1.0, 0.1, n=3), type("_NoN", (), {})())


def test_a_payload_of_ones_own_that_turns_negative_is_named_with_its_time():
    s = test1(fault=False, duration=0.5).replace(payload=_Negative())
    with pytest.raises(ValueError, match=r"payload _Negative at t = 0.2510 s: payload mass must "
                                         r"be non-negative"):
        simulate(ClosedFormPlant(), PID(), s)
    with pytest.raises(ValueError, match=r"payload _Negative of run 1 at t = 0.2510 s: payload "
                                         r"mass must be non-negative and finite, got -0.0399"):
        simulate_batch([test1(fault=False, duration=0.5), s], PID())  # reported as divergence


class _FlatDiagnostics(PID):
    """A batch-mode PID whose diagnostic has no axis of runs."""

    def diagnostics(self):
        return {"gain_sum": np.array([1.0, 2.0, 3.0])}


def test_batch_diagnostics_need_an_axis_of_runs():
    s = test1(fault=False, duration=0.05)
    with pytest.raises(ValueError, match=r"diagnostic\(s\) \['gain_sum'\] in a batch of 2 runs "
                                         r"have shape \[\(3,\)\]: give each a leading axis"):
        simulate_batch([s, s], _FlatDiagnostics(), traces=True)  # an IndexError after the run
    # (with 3 runs, run b took gain_sum[b] silently: B = n cannot be told apart)
    assert simulate(ClosedFormPlant(), _FlatDiagnostics(), s).diagnostics["gain_sum"].shape == (51, 3)


class _PDWithEstimate(Controller):
    """A PD whose own estimate is named eps_hat, a scalar."""

    name = "pd-est"

    def step(self, t, q, dq, qd, dqd, ddqd):
        return 2000.0 * (qd - q) + 200.0 * (dqd - dq)

    def diagnostics(self):
        return {"eps_hat": 1.0}


def test_a_diagnostic_named_eps_hat_is_not_taken_for_aft2bc(tmp_path):
    """write_report drew AFT2BC's adaptive states for any eps_hat, and failed after the
    runs (IndexError), with no figure and no trace written."""
    traces, failures = compare(test1(fault=False, duration=0.2), [_PDWithEstimate(), "pid"],
                               proposed="pd-est")
    assert not failures
    written = write_report(tmp_path, "mine", traces, failures, proposed="pd-est", save_traces=True)
    assert not (tmp_path / "adaptive_states.png").exists() and len(written) == 10
    assert tmp_path / "diagnostics.png" in written  # its own eps_hat, drawn as it is
    saved = Trace.load(tmp_path / "traces" / "pd-est.npz")
    assert saved.meta.pop("conditions") == ["Duration 0.2 s (the test's: 25 s)."]  # its meta's
    assert saved == traces["pd-est"]


class _ScalarsAtRest:
    """A reference whose sample returns scalars once it holds still (from 0.02 s)."""

    n = 3

    def sample(self, t):
        if t < 0.02:
            return np.full(3, t), np.ones(3), np.zeros(3)
        return np.full(3, 0.02), 0.0, 0.0


def test_a_reference_that_returns_another_shape_is_named_with_its_time():
    """simulate checked only the first sample (then broadcast the scalars silently); the
    batch failed with a reshape error of the whole block."""
    s = test1(fault=False, duration=0.05).replace(reference=_ScalarsAtRest())
    message = (r"reference _ScalarsAtRest.sample\(t\) must return \(q_d, dq_d, ddq_d\), three "
               r"arrays of shape \(3,\); got \[\(3,\), \(\), \(\)\] at t = 0.0200 s")
    with pytest.raises(ValueError, match=message):
        simulate(ClosedFormPlant(), PID(), s)
    with pytest.raises(ValueError, match=message):
        simulate_batch([s], PID())


class _Singular(PID):
    name = "singular"

    def step(self, t, q, dq, qd, dqd, ddqd):
        if t >= 0.02:
            np.linalg.inv(np.zeros((3, 3)))
        return super().step(t, q, dq, qd, dqd, ddqd)


@pytest.mark.skipif(not hasattr(Exception, "add_note"), reason="exception notes: Python 3.11")
def test_a_controller_that_raises_in_compare_is_named():
    with pytest.raises(np.linalg.LinAlgError) as info:
        compare(test1(fault=False, duration=0.05), ["pid", _Singular()])
    assert info.value.__notes__ == [
        "(raised at t = 0.0200 s of the run of controller 'singular')",  # numpy's, not ours
        "(compare: while running controller 'singular'; run to the end: pid; diverged: none)"]


from dataclasses import dataclass, field  # noqa: E402


@dataclass(frozen=True, eq=False)
class _Waypoints:
    """A reference of one's own holding a waypoint table (20,001 × 3)."""

    table: np.ndarray = field(default_factory=lambda: np.zeros((20001, 3)))
    times: tuple = tuple(range(100))
    n: int = 3

    def sample(self, t):
        return self.table[0], np.zeros(3), np.zeros(3)


def test_a_large_part_is_described_by_digest_not_in_full(tmp_path):
    """describe put the whole table in every trace's meta: 6 MB for 11 samples."""
    s = test1(fault=False, duration=0.01)
    a = simulate(ClosedFormPlant(), PID(), s.replace(reference=_Waypoints())).meta["reference"]
    b = simulate(ClosedFormPlant(), PID(), s.replace(reference=_Waypoints())).meta["reference"]
    other = _Waypoints(table=np.ones((20001, 3)))
    c = simulate(ClosedFormPlant(), PID(), s.replace(reference=other)).meta["reference"]
    assert a == b != c and len(a) < 200
    assert a.startswith("_Waypoints(table=array(shape=(20001, 3), sha256=")
    assert "times=array(shape=(100,), sha256=" in a and a.endswith(", n=3)")
    # the digest is of the values: the same in another process, unlike an object array's
    # bytes (its pointers); a description past 2000 characters is digested whole
    from puma_ftc.run_record import describe
    assert describe(_Waypoints()) == a
    many = describe(F.Compose(*(F.Additive(float(k), 0.1, n=3) for k in range(70))))
    assert many.startswith("Compose(<") and "characters>, sha256=" in many
    assert many != describe(F.Compose(*(F.Additive(float(k), 0.2, n=3) for k in range(70))))
    assert "object, object" in describe(_Waypoints(table=np.array([object()] * 70)))


class _Stacked(_ScalarsAtRest):
    """A reference whose sample returns one (3, n) array."""

    def sample(self, t):
        return np.stack([np.full(3, t), np.ones(3), np.zeros(3)])


class _ObjectFault(_Forgets):
    """apply returns an object array of the right shape once the fault is on."""

    def apply(self, t, u):
        return u if t < 0.02 else np.array([None] * 3)


def test_samples_and_torques_of_ones_own_in_any_numeric_form_or_a_clear_error():
    s = test1(fault=False, duration=0.05)
    stacked = s.replace(reference=_Stacked())
    single = simulate(ClosedFormPlant(), PID(), stacked)
    batch = simulate_batch([stacked], PID(), traces=True).traces[0]  # refused it as 'ndarray'
    assert np.array_equal(single.q_ref, batch.q_ref) and single.q_ref[-1, 0] == 0.05
    from puma_ftc.simulate import SimulationDiverged
    with pytest.raises(SimulationDiverged, match=r"at t = 0.0200 s \(fault _ObjectFault returned a "
                                                 r"non-finite torque \[nan nan nan\]\)"):
        simulate(ClosedFormPlant(), PID(), s.replace(fault=_ObjectFault()))  # isfinite's TypeError
    from puma_ftc._numbers import real_array
    assert real_array([np.array(1.0), 2, np.float32(3.0)]).tolist() == [1.0, 2.0, 3.0]
    assert real_array(np.array([1.0, True], dtype=object)) is None
    # an object array of numbers is numbers (type reduction refused it, 747706f took it)
    assert real_array(np.array([0.5, 2], dtype=object)).tolist() == [0.5, 2.0]
    from puma_ftc import type_reduction as tr
    assert tr.centroid(np.array([0.1, 0.2], dtype=object), [1, 1], [0, 1]) == \
        tr.centroid([0.1, 0.2], [1, 1], [0, 1])


def test_traces_are_saved_before_the_figures(tmp_path, monkeypatch):
    from puma_ftc import plots
    traces, failures = compare(test1(fault=False, duration=0.1), ["pid"])

    def broken(*args, **kwargs):
        raise RuntimeError("a figure failed")

    monkeypatch.setattr(plots, "errors", broken)
    with pytest.raises(RuntimeError, match="a figure failed"):
        write_report(tmp_path, "mine", traces, failures, save_traces=True)
    assert (tmp_path / "traces" / "pid.npz").is_file()  # the run is not lost


class _Returns(Controller):
    """Returns ``value`` as its torque (a step that forgets its return gives None)."""

    name = "returns"

    def __init__(self, value):
        self.value = value

    def step(self, t, q, dq, qd, dqd, ddqd):
        return self.value


class _NoBaseReset(Controller):
    """A reset of one's own that forgets super().reset(n, dt); step reads self.dt."""

    name = "nobase"

    def reset(self, n, dt):
        self.integral = np.zeros(n)

    def step(self, t, q, dq, qd, dqd, ddqd):
        self.integral += (qd - q) * self.dt
        return 100.0 * (qd - q)


class _NMethod:
    """A reference whose n is a method, where a property was meant."""

    def n(self):  # noqa: D102
        return 3

    def sample(self, t):
        return np.zeros(3), np.zeros(3), np.zeros(3)


class _SampleOnly:
    """A reference of one's own with sample alone (evaluate is optional)."""

    n = 3

    def __init__(self, home):
        self.home = np.asarray(home, float)

    def sample(self, t):
        w = 2 * np.pi / 3.0
        return (self.home + 0.1 * np.sin(w * t), np.full(3, 0.1 * w * np.cos(w * t)),
                np.full(3, -0.1 * w * w * np.sin(w * t)))


def test_torques_of_ones_own_that_are_not_real_numbers_are_named():
    s = test1(fault=False, duration=0.01)
    for value, message in [(None, r"returned None at t = 0.0000 s \(does its step end without "
                                  r"'return u'\?\)"),
                           (np.array(["1", "2", "3"]), r"a torque is real numbers \(not strings"),
                           (np.array([1j, 0, 0]), r"a torque is real numbers"),
                           ([True, False, True], r"a torque is real numbers")]:
        with pytest.raises(ValueError, match=r"controller 'returns' .*" + message):
            simulate(ClosedFormPlant(), _Returns(value), s)
    ok = simulate(ClosedFormPlant(), _Returns([1, 2, 3]), s)  # ints in a list are numbers
    assert ok.u_cmd[-1].tolist() == [1.0, 2.0, 3.0]


def test_a_reset_of_ones_own_without_the_base_is_pointed_to():
    with pytest.raises(AttributeError, match="dt") as info:
        simulate(ClosedFormPlant(), _NoBaseReset(), test1(fault=False, duration=0.01))
    assert "must call super().reset(n, dt)" in "".join(getattr(info.value, "__notes__", []))


def test_a_reference_whose_n_is_a_method_is_named():
    with pytest.raises(ValueError, match=r"reference _NMethod.n must be its number of joints "
                                         r"\(an int attribute or property\), got <bound method"):
        test1().replace(reference=_NMethod())


def test_a_payload_function_that_returns_no_mass_is_named_with_its_time():
    from puma_ftc.payloads import CallablePayload
    for value in (None, "5", np.array([5.0])):
        with pytest.raises(ValueError, match=r"CallablePayload: fn\(0.0\) returned .*; a "
                                             r"payload mass is one real number \[kg\]"):
            CallablePayload(lambda t, v=value: v).validate(1.0)
    assert CallablePayload(lambda t: np.float32(2.5))(0.0) == 2.5


def test_compare_on_another_robot_with_a_reference_of_ones_own_and_options_checked():
    from puma_ftc import robots
    from puma_ftc.generic_scenarios import scenario_for
    from puma_ftc.simulate import SimOptions

    ur5 = robots.load("ur5-3dof")
    sc = scenario_for(ur5, duration=0.2, fault=False)
    mine = sc.replace(reference=_SampleOnly(ur5.home), q0=ur5.home)
    traces, failures = compare(mine, ["pid", _Returns(np.zeros(3))], SimOptions())  # it had
    assert set(traces) == {"pid", "returns"} and not failures  # no attribute 'evaluate'
    with pytest.raises(ValueError, match=r"options must be a SimOptions, got dict: "
                                         r"SimOptions\(\*\*those\) makes one"):
        compare(mine, ["pid"], {"rate": 500.0})  # 'dict' object has no attribute 'rate'
    late = test1(duration=0.5).replace(fault=F.Additive(U0=[1.0, 1.0, 1.0], onset=2.0))
    with pytest.raises(ValueError, match="outside the run") as info:
        compare(late, ["pid", "ctc"])  # the scenario's error, before any controller runs
    assert not getattr(info.value, "__notes__", [])


def test_a_controller_named_none_is_refused_by_compare():
    nameless = _Returns(np.zeros(3))
    nameless.name = None
    with pytest.raises(ValueError, match=r"controller\(s\) of class \['_Returns'\] have no name"):
        compare(test1(fault=False, duration=0.01), [nameless, "pid"])


# ---------------------------------------------------- a scenario of one's own, by command line

OWN_SCENARIOS = '''
import numpy as np
from puma_ftc import faults
from puma_ftc.reference import Sinusoid
from puma_ftc.scenarios import Scenario, test1

STILL = test1(fault=False, duration=1.0).replace(name="still")


def no_duration():
    return STILL.replace(name="fixed")


def two_joints():
    return Scenario(name="two", reference=Sinusoid([0.0, 0.0], [0.1, 0.1], [1.0, 1.0],
                                                   [0.0, 0.0]),
                    payload=faults.ConstantPayload(0.0), fault=faults.NoFault(),
                    q0=np.zeros(2), duration=1.0)


def late_fault(duration=2.0):
    fault = faults.Additive(100.0, onset=3.0, n=3)
    return test1(duration=duration).replace(name="late", fault=fault)


def broken():
    raise RuntimeError("no scenario today")


def not_one():
    return 3


def sized(**options):
    return STILL.replace(name="kw", duration=options.get("duration", 1.0) * 2)


def from_ur5():
    return STILL.replace(meta={"robot": "ur5-3dof"})


class Wrong:
    n = 3

    def sample(self, t):
        return np.zeros(2), np.zeros(2), np.zeros(2)


def bad_reference():
    return STILL.replace(reference=Wrong())


def named_test2():
    return test1(fault=False, duration=1.0).replace(name="test2")


NUMBER = 42
'''


def _cli_metrics(out):
    import json
    return {k: np.array(v, dtype=float) for k, v in json.loads((out / "metrics.json").read_text())
            ["metrics"].items()}


def test_run_and_compare_take_a_scenario_of_ones_own_from_a_file(tmp_path):
    """``FILE.py:NAME`` as the scenario: a function taking ``duration`` sizes it (the
    example's minimum-jerk move), the numbers are simulate()'s and compare()'s."""
    import runpy
    from pathlib import Path

    from puma_ftc import cli, metrics
    from puma_ftc.compare import table
    from puma_ftc.robot import load_puma
    example = Path(__file__).resolve().parent.parent / "examples" / "custom_scenario.py"
    made = runpy.run_path(str(example), run_name="example")["scenario"](4.0)
    assert cli.main(["run", f"{example}:scenario", "--controller", "pid", "--duration", "4",
                     "--out", str(tmp_path / "run")]) == 0
    expected = metrics.of_trace(simulate(load_puma(), PID(), made))
    for key, value in expected.items():
        np.testing.assert_array_equal(_cli_metrics(tmp_path / "run")[key], value, err_msg=key)
    assert cli.main(["compare", f"{example}:scenario", "--controllers", "pid,aft2bc",
                     "--duration", "4", "--out", str(tmp_path / "cmp")]) == 0
    assert "Scenario of one's own: min-jerk" in (tmp_path / "cmp" / "table.md").read_text()
    got = _table_iae(tmp_path / "cmp" / "table.csv")
    ref = table(compare(made, ["pid", "aft2bc"])[0])
    for name in ("pid", "aft2bc"):
        np.testing.assert_array_equal(got[name], ref[name]["IAE"], err_msg=name)
    assert (tmp_path / "cmp" / "indices.png").is_file()  # no paper figure numbers
    (tmp_path / "mine.py").write_text(OWN_SCENARIOS)  # nor for one of one's own called test2
    assert cli.main(["compare", f"{tmp_path / 'mine.py'}:named_test2", "--controllers", "pid",
                     "--duration", "0.3", "--out", str(tmp_path / "t2")]) == 0
    assert not list((tmp_path / "t2").glob("fig*")) and (tmp_path / "t2" / "errors.png").is_file()
    with pytest.raises(ValueError, match="paper_figures=True: 'min-jerk' is none of the paper"):
        write_report(tmp_path / "x", "min-jerk",
                     *compare(test1(fault=False, duration=0.2), ["pid"]), paper_figures=True)


def _table_iae(path):
    """{controller: IAE per joint} of a compare table.csv."""
    import csv
    out = {}
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            if r["index"] == "IAE":
                out.setdefault(r["controller"], []).append(float(r["value"]))
    return {name: np.array(v) for name, v in out.items()}


def test_a_scenario_of_ones_own_is_sized_and_checked_before_it_runs(tmp_path):
    from puma_ftc.own_files import own_scenario
    (tmp_path / "mine.py").write_text(OWN_SCENARIOS)
    f = f"{tmp_path / 'mine.py'}"
    assert own_scenario(f"{f}:STILL", "scenario").duration == 1.0
    assert own_scenario(f"{f}:STILL", "scenario", duration=0.5).duration == 0.5  # replaced
    fixed = own_scenario(f"{f}:no_duration", "scenario", duration=0.5)
    assert fixed.name == "fixed" and fixed.duration == 0.5
    assert own_scenario(f"{f}:sized", "scenario", duration=0.25).duration == 0.5  # **kwargs
    sized = own_scenario(f"{f}:late_fault", "scenario", duration=4.0)  # the file sizes it:
    assert sized.duration == 4.0 and sized.payload.t_end == 4.0  # the ramp spans the run
    for name, duration, message in (
            ("two_joints", None, "the scenario has 2 joints; from the command line"),
            ("late_fault", None, "lie outside the run"),
            ("broken", None, "broken() failed: RuntimeError: no scenario today"),
            ("not_one", None, "not_one is not a Scenario or a function returning one (got int)"),
            ("STILL", 0.0004, "shorter than one sample at 1000 Hz"),
            ("NUMBER", None, "NUMBER is of type int, not a Scenario or a function"),
            ("Wrong", None, "Wrong is a class, not a Scenario"),
            ("from_ur5", None, "its meta names robot 'ur5-3dof'; from the command line"),
            ("bad_reference", None, "Wrong.sample(t) must return (q_d, dq_d, ddq_d), three "
                                    "arrays of shape (3,); got [(2,), (2,), (2,)] at t = 0"),
            ("nothing", None, "has no 'nothing'; its scenarios: STILL, bad_reference, broken,"),
            ("", None, "give FILE.py:NAME, e.g. examples/custom_scenario.py:scenario")):
        with pytest.raises(ValueError) as info:
            own_scenario(f"{f}:{name}", "scenario", duration=duration)
        assert message in str(info.value) and f"scenario '{f}:{name}'" in str(info.value), \
            (name, str(info.value))
