"""Campaigns with scenarios of one's own ([scenarios] name = "FILE.py:NAME"): a row runs
exactly what simulate() gives that scenario with the row's parameters applied, each row on
a fresh copy; keys follow the file's bytes, not its path; what cannot run is refused
before anything runs, naming the entry."""

import json
import shutil

import numpy as np
import pytest

from puma_ftc import campaign, faults, metrics
from puma_ftc.batch import simulate_batch
from puma_ftc.campaign import main, read_results
from puma_ftc.campaign_build import _base, build_scenario, sim_options
from puma_ftc.campaign_controllers import build_controller
from puma_ftc.campaign_own_scenarios import own_base
from puma_ftc.campaign_spec import SpecError, load_spec, parse_spec
from puma_ftc.controllers import controller_gains, make_controller
from puma_ftc.executors import Task, run_task
from puma_ftc.gains import reference_configurations, suggested_gains
from puma_ftc.plant import PinocchioPlant
from puma_ftc.robot import load_puma
from puma_ftc.robots import load
from puma_ftc.simulate import SimOptions, simulate

from own_files_helpers import assert_metrics_equal, run_as_module, run_rows

MINE = '''
from dataclasses import dataclass

import numpy as np
from puma_ftc import faults
from puma_ftc.controllers import Controller
from puma_ftc.scenarios import Scenario

CALLS = []  # counted()'s calls


@dataclass(frozen=True)
class Swing:
    """q_d = amp sin(w t) on every joint; sample only (no evaluate)."""
    amp: float = 0.2
    w: float = 3.0
    n: int = 3
    late: float = np.inf  # sample raises after this time
    short: bool = False  # sample gives one joint too few

    def sample(self, t):
        if t > self.late:
            raise ZeroDivisionError("the reference gave up")
        s, c = np.sin(self.w * t), np.cos(self.w * t)
        one = np.ones(self.n - self.short)
        return (self.amp * s * one, self.amp * self.w * c * one,
                -self.amp * self.w ** 2 * s * one)


class Counting:
    """Adds 0.5 N m per call made so far to joint 1's torque from 0.1 s: its count lives
    in __init__ (reset does not clear it), so a reused object would carry it on."""
    n = 3
    onsets = np.array([0.1, np.inf, np.inf])

    def __init__(self):
        self.calls = 0

    def apply(self, t, u):
        self.calls += 1
        u = np.array(u, float)
        u[0] += 0.5 * self.calls * (t >= 0.1)
        return u

    def active(self, t):
        return np.array([t >= 0.1, False, False])

    def reset(self):
        pass

    def validate(self, n, duration):
        pass


def _scenario(fault, payload=None, n=3, meta=None, ref=None):
    ref = ref or Swing(n=n)
    return Scenario(name="swing", reference=ref, fault=fault,
                    payload=payload or faults.ConstantPayload(1.5),
                    q0=np.full(n, 0.01), duration=0.4, meta=meta or {})


def additive():
    return _scenario(faults.Additive(U0=[40.0, -30.0, 20.0], onset=0.15, end=0.3,
                                     joints=(0, 2)))


def wobble():
    return _scenario(faults.CallableFault(lambda t, u: u + 30.0 * np.sin(20.0 * t),
                                          onset=0.1, n=3))


def calm():
    return _scenario(faults.NoFault())


def pulses():
    return _scenario(faults.Intermittent(U0=[10.0, 0.0, -10.0], onset=0.1, period=0.05,
                                         duty=0.3))


def creep():
    return _scenario(faults.Drift(rate=20.0, limit=5.0, onset=0.1, n=3))


def weak():
    return _scenario(faults.LossOfEffectiveness(kappa=0.3, onset=0.2, joints=(1,), n=3))


COUNTING = _scenario(Counting())


def two_joints():
    return _scenario(faults.NoFault(), n=2)


def ur5_named():
    return _scenario(faults.NoFault(), meta={"robot": "ur5-3dof"})


def gives_up():
    return _scenario(faults.NoFault(), ref=Swing(late=0.1))


def bad_first_sample():
    return _scenario(faults.NoFault(), ref=Swing(short=True))


def counted():
    CALLS.append(1)
    return additive()


def puma_named():
    return _scenario(faults.NoFault(), meta={"robot": "puma"})


def uncopyable():
    return _scenario(faults.NoFault(), meta={"draws": (i for i in range(3))})


class PD(Controller):
    name = "pd"

    def step(self, t, q, dq, qd, dqd, ddqd):
        return 3000.0 * (qd - q) + 300.0 * (dqd - dq)


def _offline(t):
    if t > 0.2:
        raise OSError("payload sensor offline")
    return 1.0


def payload_fails():
    return _scenario(faults.NoFault(), payload=faults.CallablePayload(_offline))


@dataclass(frozen=True)
class Uneven(Swing):
    """Its evaluate forgets the amplitude after 0.2 s."""
    def evaluate(self, t):
        t = np.atleast_1d(t)
        rows = [self.sample(x) if x <= 0.2 else tuple(0 * a for a in self.sample(x))
                for x in t]
        return tuple(np.array(col) for col in zip(*rows))


def uneven():
    return _scenario(faults.NoFault(), ref=Uneven())


@dataclass(frozen=True)
class TwoColumns(Swing):
    def evaluate(self, t):
        return tuple(np.array(c) for c in zip(*[self.sample(x)[:2] for x in np.atleast_1d(t)]))


def two_columns():
    return _scenario(faults.NoFault(), ref=TwoColumns())


@dataclass(frozen=True)
class LateUneven(Swing):
    """Its evaluate forgets the amplitude after 0.5 s, past the scenario's 0.4 s."""
    def evaluate(self, t):
        rows = [self.sample(x) if x <= 0.5 else tuple(0 * a for a in self.sample(x))
                for x in np.atleast_1d(t)]
        return tuple(np.array(col) for col in zip(*rows))


def late_uneven():
    return _scenario(faults.NoFault(), ref=LateUneven())


class Tally:
    """A reference that counts its samples in a field."""
    n = 3

    def __init__(self):
        self.calls = 0

    def sample(self, t):
        self.calls += 1
        return Swing().sample(t)


TALLY = _scenario(faults.Additive(U0=[10.0, 0.0, 0.0], onset=0.2, n=3), ref=Tally())


@dataclass(frozen=True)
class ShortLate(Swing):
    def sample(self, t):
        q, dq, ddq = super().sample(t)
        return (q[:2], dq[:2], ddq[:2]) if t > 0.1 else (q, dq, ddq)


def short_late():
    return _scenario(faults.NoFault(), ref=ShortLate())


def swing(amplitude=0.2, steps=1, **more):
    """Its arguments, from [args.<name>]: the reference's amplitude [rad] and a fault of
    steps x 10 N m on joint 1 from 0.2 s."""
    if amplitude < 0:
        raise ValueError(f"amplitude must be >= 0, got {amplitude}")
    return _scenario(faults.Additive(U0=[10.0 * steps, 0.0, 0.0], onset=0.2, n=3),
                     ref=Swing(amp=amplitude, w=more.get("w", 3.0)))


def fixed_swing(amplitude=0.2):
    return swing(amplitude)


def picked(joints=(0,), flag=False, size=10.0, late=np.inf):
    """An Additive of size N m on ``joints`` (0-based) from 0.2 s; its reference raises
    after ``late`` s."""
    assert all(isinstance(j, int) for j in joints), joints
    return _scenario(faults.Additive(U0=size, onset=0.2, joints=tuple(joints), n=3),
                     ref=Swing(late=late))


def raises():
    raise KeyError("no such trajectory")


def not_a_scenario():
    return 3


class Klass:
    pass
'''
OPTIONS = {"duration": 0.4}
LONG = {"duration": 14.0}  # Test 1's fault inside the run (at 12 s)


@pytest.fixture
def mine(tmp_path):
    """A folder holding scen.py (the scenarios above)."""
    (tmp_path / "scen.py").write_text(MINE)
    return tmp_path


@pytest.fixture(autouse=True)
def _fresh_caches():
    """Each test builds its files' scenarios anew (as a fresh worker would)."""
    own_base.cache_clear()
    _base.cache_clear()
    yield
    own_base.cache_clear()
    _base.cache_clear()


def _spec(folder, scenarios, **sections):
    data = {"scenarios": scenarios, "options": sections.pop("options", OPTIONS), **sections}
    return parse_spec(data, base=folder)


def _expected(scenario, controller, params, robot=None):
    trace = simulate(PinocchioPlant(robot or load_puma()), controller, scenario,
                     sim_options(params, OPTIONS))
    return metrics.of_trace(trace)


def test_a_row_equals_simulate_with_that_scenario_and_the_rows_parameters(mine):
    module = run_as_module(mine / "scen.py", "scen_in_test")
    spec = _spec(mine, {"add": "scen.py:additive"},
                 fixed={"scenario": "add"}, grid={"controller": ["pid", "aft2bc"],
                                                  "payload.profile": ["paper", "none"],
                                                  "q0_offset_deg": [0.0, [1.0, 0.0, -2.0]]})
    rows = run_rows(spec)
    assert len(rows) == 8
    for params, got in rows:
        base = module.additive()
        q0 = base.q0 + np.radians(params["q0_offset_deg"])
        payload = base.payload if params["payload.profile"] == "paper" else \
            faults.ConstantPayload(0.0)
        scenario = base.replace(q0=q0, payload=payload)  # its own fault, as it is
        assert_metrics_equal(got, _expected(scenario, make_controller(params["controller"]), params),
                      params)
    assert len({tuple(g["IAE"]) for _, g in rows}) == 8  # every parameter reaches the run


def test_fault_parameters_rebuild_its_fault_from_its_onsets_end_and_u0(mine):
    spec = _spec(mine, {"add": "scen.py:additive", "calm": "scen.py:calm",
                        "wob": "scen.py:wobble"},
                 grid={"scenario": ["add", "calm", "wob"], "controller": ["pid"]})
    own = spec.scenarios
    kept = build_scenario({"scenario": "add"}, 0.4, own).fault
    scaled = build_scenario({"scenario": "add", "fault.scale": 2.0}, 0.4, own).fault
    assert type(kept) is type(scaled) is faults.Additive
    np.testing.assert_array_equal(scaled.U0, 2 * kept.U0)
    np.testing.assert_array_equal(scaled.onsets, kept.onsets)  # joints 1 and 3 at 0.15 s
    np.testing.assert_array_equal(scaled.onsets, [0.15, np.inf, 0.15])
    np.testing.assert_array_equal(scaled.end, kept.end)
    loe = build_scenario({"scenario": "add", "fault.kind": "loe", "fault.end": 0.35}, 0.4,
                         own).fault
    assert type(loe) is faults.LossOfEffectiveness
    np.testing.assert_array_equal(loe.onsets, kept.onsets)
    np.testing.assert_array_equal(loe.end, [0.35] * 3)
    stuck = build_scenario({"scenario": "calm", "fault.kind": "stuck", "fault.onset": 0.2},
                           0.4, own).fault
    np.testing.assert_array_equal(stuck.onsets, [0.2] * 3)
    assert type(build_scenario({"scenario": "wob"}, 0.4, own).fault) is faults.CallableFault
    with pytest.raises(ValueError, match="fault.kind = 'additive' scales the base scenario's "
                                         "U0, and its fault CallableFault has none"):
        build_scenario({"scenario": "wob", "fault.kind": "additive"}, 0.4, own)
    with pytest.raises(ValueError, match="fault.scale: a row that sets a fault parameter "
                                         "rebuilds the base scenario's fault as one of the kinds "
                                         "none, additive, intermittent, loe, drift, stuck "
                                         r"\(fault.kind, by default the base fault's own\), but "
                                         "its CallableFault is none of them: set fault.kind"):
        build_scenario({"scenario": "wob", "fault.scale": 2.0}, 0.4, own)
    with pytest.raises(ValueError, match="its NoFault has none: set fault.onset"):
        build_scenario({"scenario": "calm", "fault.kind": "loe"}, 0.4, own)
    ramp = build_scenario({"scenario": "calm", "payload.profile": "ramp"}, 0.4, own).payload
    assert (ramp.m_start, ramp.m_end, ramp.t_end) == (10.0, 2.0, 0.4)  # the PUMA's defaults


def test_a_rebuilt_fault_keeps_its_kind_and_that_kinds_parameters(mine):
    """Under a scenario of one's own, fault.kind defaults to its fault's kind, and the
    parameters of that kind not set to its fault's: an Intermittent scaled stays one, with
    its period and duty; a LossOfEffectiveness's kappa set is used (not refused as a
    parameter of loe rows only); a NoFault has no parameters to use."""
    spec = _spec(mine, {"pul": "scen.py:pulses", "weak": "scen.py:weak"},
                 fixed={"controller": "pid"}, grid={"scenario": ["pul", "weak"]})
    own = spec.scenarios
    pul = build_scenario({"scenario": "pul", "fault.scale": 2.0}, 0.4, own).fault
    assert type(pul) is faults.Intermittent
    np.testing.assert_array_equal(pul.U0, [20.0, 0.0, -20.0])
    np.testing.assert_array_equal(pul.period, [0.05] * 3)
    np.testing.assert_array_equal(pul.duty, [0.3] * 3)
    other = build_scenario({"scenario": "pul", "fault.kind": "intermittent"}, 0.4, own).fault
    np.testing.assert_array_equal(other.period, [0.05] * 3)  # its kind: its values too
    spec = _spec(mine, {"weak": "scen.py:weak"},
                 fixed={"scenario": "weak", "controller": "pid"}, grid={"fault.kappa": [0.6]})
    (run,) = spec.runs()
    loe = build_scenario(run.params, 0.4, spec.scenarios).fault
    assert type(loe) is faults.LossOfEffectiveness
    np.testing.assert_array_equal(loe.kappa, [0.6] * 3)
    np.testing.assert_array_equal(loe.onsets, [np.inf, 0.2, np.inf])
    moved = build_scenario({"scenario": "weak", "fault.onset": 0.1}, 0.4, spec.scenarios).fault
    np.testing.assert_array_equal(moved.kappa, [0.3] * 3)
    spec = _spec(mine, {"creep": "scen.py:creep"}, fixed={"scenario": "creep",
                                                          "controller": "pid"})
    drift = build_scenario({"scenario": "creep", "fault.onset": 0.2}, 0.4, spec.scenarios).fault
    assert type(drift) is faults.Drift  # its rate and cap, not the PUMA's 100 N m/s, none
    np.testing.assert_array_equal(drift.rate, [20.0] * 3)
    np.testing.assert_array_equal(drift.limit, [5.0] * 3)
    np.testing.assert_array_equal(drift.onsets, [0.2] * 3)
    with pytest.raises(SpecError, match="fault.scale is set but no run uses it"):
        _spec(mine, {"calm": "scen.py:calm"},
              fixed={"scenario": "calm", "controller": "pid", "fault.scale": 2.0})


def test_each_row_runs_a_copy_so_a_worker_carries_no_state_between_rows(mine):
    """Counting's count is never reset: run twice on one object, the second run would add
    more torque; each row runs a copy of the file's scenario instance."""
    spec = _spec(mine, {"count": "scen.py:COUNTING"},
                 fixed={"scenario": "count", "controller": "pid"})
    first, again = run_rows(spec) + run_rows(spec)
    assert_metrics_equal(again[1], first[1], "the same row again")
    module = run_as_module(mine / "scen.py", "scen_in_test")
    assert_metrics_equal(first[1], _expected(module.COUNTING, make_controller("pid"), first[0]),
                  "a fresh Counting")


def test_a_fault_with_a_batched_form_runs_in_the_lock_step_batch(mine):
    spec = _spec(mine, {"add": "scen.py:additive", "wob": "scen.py:wobble",
                        "calm": "scen.py:calm"}, campaign={"plant": "closed-form"},
                 grid={"scenario": ["add", "wob", "calm"], "controller": ["pid"]})
    tasks = campaign.plan(spec.runs(), spec, workers=1)
    kinds = sorted((t.kind, tuple(p["scenario"] for _, p in t.runs)) for t in tasks)
    assert kinds == [("batch", ("add",)), ("batch", ("calm",)), ("single", ("wob",))]
    batches = [t for t in tasks if t.kind == "batch"]
    assert sorted(o.name for t in batches for o in t.scenarios) == ["add", "calm"]
    module = run_as_module(mine / "scen.py", "scen_in_test")
    rows = [row for t in batches for row in run_task(t)]
    for (_, params), row in zip([r for t in batches for r in t.runs], rows):
        base = getattr(module, {"add": "additive", "calm": "calm"}[params["scenario"]])()
        expected = simulate_batch([base], make_controller("pid"),
                                  [SimOptions(duration=0.4)]).metrics[0]
        for key, value in expected.items():
            np.testing.assert_allclose(row["metrics"][key], value, rtol=1e-12, atol=1e-15,
                                       err_msg=f"{params} {key}")
    assert not np.array_equal(rows[0]["metrics"]["IAE"], rows[1]["metrics"]["IAE"])


def test_on_another_robot_the_gain_rule_sizes_over_its_reference(mine):
    spec = _spec(mine, {"add": "scen.py:additive"},
                 fixed={"robot": "ur5-3dof", "scenario": "add", "controller": "aft2bc"})
    (run,) = spec.runs()
    module = run_as_module(mine / "scen.py", "scen_in_test")
    robot = load("ur5-3dof")
    rule = suggested_gains(robot, "aft2bc", q=reference_configurations(module.additive()),
                           rate=1000.0)
    built = build_controller(run.params, scenarios=spec.scenarios)
    assert built.gains == controller_gains("aft2bc", {}, base=rule)
    ((params, got),) = run_rows(spec)
    from puma_ftc.controllers import REGISTRY
    expected = _expected(module.additive(), REGISTRY["aft2bc"][0](None, built.gains), params,
                         robot)
    assert_metrics_equal(got, expected, "ur5")


def test_on_another_robot_a_drift_and_a_payload_default_to_the_robots_sizes(mine):
    """As under a built-in base: a drift to the base's U0 in 1 s, held; a constant payload
    of half the robot's sinusoid's ramp start (a scenario of one's own has no ramp of the
    robot's)."""
    spec = _spec(mine, {"add": "scen.py:additive", "wob": "scen.py:wobble"},
                 fixed={"robot": "ur5-3dof", "controller": "pid"},
                 grid={"scenario": ["add", "wob"]})
    own, row = spec.scenarios, {"robot": "ur5-3dof", "scenario": "add"}
    from puma_ftc.generic_scenarios import scenario_for
    m_hi = scenario_for(load("ur5-3dof"), "sinusoid").meta["payload_max"]
    payload = build_scenario({**row, "payload.profile": "constant"}, 0.4, own).payload
    assert payload.mass == m_hi / 2
    drift = build_scenario({**row, "fault.kind": "drift"}, 0.4, own).fault
    np.testing.assert_array_equal(drift.rate, [40.0, -30.0, 20.0])
    np.testing.assert_array_equal(drift.limit, [40.0, 30.0, 20.0])  # |U0|
    np.testing.assert_array_equal(drift.onsets, [0.15, np.inf, 0.15])
    wob = {**row, "scenario": "wob", "fault.kind": "drift"}
    with pytest.raises(ValueError, match="without fault.rate and fault.limit takes them on "
                                         "this robot from the base scenario's U0"):
        build_scenario(wob, 0.4, own)
    given = build_scenario({**wob, "fault.rate": 5.0, "fault.limit": 9.0}, 0.4, own).fault
    np.testing.assert_array_equal(given.limit, [9.0] * 3)


def test_keys_follow_the_files_bytes_and_name_not_its_path(mine, tmp_path):
    grid = {"scenario": ["add", "test1"], "controller": ["pid"]}

    def keys(folder, entry="scen.py:additive"):
        return {r.params["scenario"]: r.key for r in _spec(folder, {"add": entry}, grid=grid,
                                                           options=LONG).runs()}
    first = keys(mine)
    moved = tmp_path / "elsewhere"
    moved.mkdir()
    shutil.copy(mine / "scen.py", moved / "scen.py")
    assert keys(moved) == first  # moved: resumes
    other = keys(mine, "scen.py:calm")
    assert other["add"] != first["add"] and other["test1"] == first["test1"]
    (mine / "scen.py").write_text(MINE + "\n# edited\n")
    edited = keys(mine)
    assert edited["add"] != first["add"] and edited["test1"] == first["test1"]


def test_a_file_edited_after_the_spec_was_read_is_not_run_under_the_old_key(mine):
    spec = _spec(mine, {"add": "scen.py:additive"},
                 fixed={"scenario": "add", "controller": "pid"})
    (run,) = spec.runs()
    (mine / "scen.py").write_text(MINE.replace("40.0, -30.0", "80.0, -30.0"))
    own_base.cache_clear()  # a fresh worker
    _base.cache_clear()
    with pytest.raises(RuntimeError, match="changed after the spec was read"):
        run_task(Task("single", ((run.key, run.params),), spec.options, "pinocchio", 0.0,
                      scenarios=tuple(spec.scenarios.values())))


def test_the_command_runs_it_on_two_workers_and_keeps_the_file_it_ran(mine, tmp_path, capsys):
    spec_file = mine / "spec.toml"
    spec_file.write_text('[scenarios]\nadd = "scen.py:additive"\nwob = "scen.py:wobble"\n\n'
                         '[options]\nduration = 0.4\n\n'
                         '[grid]\nscenario = ["add", "wob"]\ncontroller = ["pid", "smc"]\n')
    out = tmp_path / "out"
    assert main([str(spec_file), "--out", str(out), "--dry-run"]) == 0
    spec = load_spec(spec_file)
    first, *own = capsys.readouterr().out.splitlines()
    assert "4 runs" in first
    assert own == [f"  [scenarios] {n} = {mine / 'scen.py'}:{a} (sha256 "
                   f"{spec.scenarios[n].digest[:12]})" for n, a in (("add", "additive"),
                                                                   ("wob", "wobble"))]
    assert main([str(spec_file), "--out", str(out), "--workers", "2", "--quiet",
                 "--no-plot"]) == 0
    rows = read_results(out, spec)
    assert sorted((r["scenario"], r["controller"]) for r in rows) == [
        ("add", "pid"), ("add", "smc"), ("wob", "pid"), ("wob", "smc")]
    assert all(r["status"] == "ok" for r in rows)
    digest = spec.scenarios["add"].digest[:12]
    copy = out / "scenarios" / f"add-{digest}.py"
    assert copy.read_bytes() == (mine / "scen.py").read_bytes()
    index = json.loads((out / "scenarios" / "rows.json").read_text())
    assert index == {r["key"]: f"{r['scenario']}-{digest}.py" for r in rows}
    assert not (out / "controllers").exists()
    assert main([str(spec_file), "--out", str(out), "--quiet", "--no-plot"]) == 0
    assert "0 now, 4 already done" in capsys.readouterr().out


@pytest.mark.parametrize("scenarios, sections, message", [
    ({"test1": "scen.py:additive"}, {}, "'test1' is the built-in scenario 'test1'"),
    ({"Sinusoid": "scen.py:additive"}, {}, "'Sinusoid' is the built-in scenario 'sinusoid'"),
    ({"a/b": "scen.py:additive"}, {}, "[scenarios] 'a/b': a name is 1 to 64 letters"),
    ({"add": 3}, {}, "[scenarios] add = 3: must be a string"),
    ({"add": "scen.py"}, {}, "give FILE.py:NAME, e.g. examples/custom_scenario.py:scenario"),
    ({"add": "nothere.py:additive"}, {}, "no file"),
    ({"add": "scen.py:nope"}, {}, "has no 'nope'; its scenarios: COUNTING, TALLY, _offline, _scenario, additive, bad_first_sample, calm, "
                                  "counted, creep, fixed_swing, gives_up, late_uneven, not_a_scenario, "
                                  "payload_fails, "
                                  "picked, pulses, puma_named, raises, short_late, swing, two_columns, "
                                  "two_joints, uncopyable, uneven, ur5_named, weak, wobble"),
    ({"add": "scen.py:Klass"}, {}, "Klass is a class, not a Scenario"),
    ({"add": "scen.py:np"}, {}, "np is of type module, not a Scenario"),
    ({"add": "scen.py:not_a_scenario"}, {}, "not_a_scenario is not a Scenario or a function "
                                            "returning one (got int)"),
    ({"add": "scen.py:raises"}, {}, "[scenarios] add = '{file}:raises': raises() failed: "
                                    "KeyError: 'no such trajectory'"),
    ({"add": "scen.py:uncopyable"}, {}, "[scenarios] add ({file}:uncopyable): each row runs a "
                                        "copy of the scenario, and copying it failed: "
                                        "TypeError: cannot pickle 'generator' object"),
    ({"add": "scen.py:ur5_named"}, {"fixed": {"scenario": "add", "robot": "panda-3dof",
                                              "controller": "pid"}},
     "its meta names robot 'ur5-3dof', and the row runs on panda-3dof ('panda-3dof')"),
    ({"add": "scen.py:additive"}, {"fixed": {"scenario": "add", "fault.joints": [1, 2]}},
     "fault.joints = 1,2: the base scenario's fault has onsets [0.15  inf 0.15] s (inf: a "
     "joint it never faults), so a chosen joint would have no onset: set fault.onset too"),
    ({"late": "scen.py:payload_fails"}, {"fixed": {"scenario": "late"}},
     "(scenario=late, controller=aft2bc): [scenarios] late ({file}:payload_fails): "
     "OSError: payload sensor offline"),
    ({"even": "scen.py:uneven"}, {"fixed": {"scenario": "even", "controller": "pid"}},
     "[scenarios] even ({file}:uneven): ValueError: evaluate(t) gives other q_d than "
     "sample(t)"),
    ({"add": "scen.py:bad_first_sample"}, {}, "[scenarios] add ({file}:bad_first_sample): "
                                              "ValueError: reference"),
    ({"add": "scen.py:two_joints"}, {"fixed": {"scenario": "add"}},
     "has 2 joints; robot puma has 3"),
    ({"add": "scen.py:ur5_named"}, {"fixed": {"scenario": "add"}},
     "its meta names robot 'ur5-3dof', and the row runs on puma ('puma560_3dof')"),
    ({"add": "scen.py:additive"}, {"fixed": {"scenario": "test1"}, "options": LONG},
     "[scenarios] add is set but no run uses it (name it in scenario"),
    ({"wob": "scen.py:wobble"}, {"fixed": {"scenario": "wob", "fault.scale": 2.0}},
     "fault.scale: a row that sets a fault parameter rebuilds the base scenario's fault as "
     "one of the kinds none, additive, intermittent, loe, drift, stuck (fault.kind, by "
     "default the base fault's own), but its CallableFault is none of them: set fault.kind"),
    ({"wob": "scen.py:wobble"}, {"fixed": {"scenario": "wob", "fault.kind": "intermittent"}},
     "its fault CallableFault has none"),
    ({}, {"fixed": {"scenario": "add"}}, "cycloid, or a scenario of your own named in "
                                         "[scenarios]"),
])
def test_what_cannot_run_is_refused_before_anything_runs(mine, scenarios, sections, message):
    with pytest.raises(SpecError) as info:
        _spec(mine, scenarios, **sections)
    assert message.replace("{file}", str(mine / "scen.py")) in str(info.value)


def test_a_moved_onset_drops_its_faults_end_and_a_meta_may_name_the_preset(mine):
    spec = _spec(mine, {"add": "scen.py:additive", "puma": "scen.py:puma_named"},
                 fixed={"controller": "pid"}, grid={"scenario": ["add", "puma"]})
    own = spec.scenarios
    moved = build_scenario({"scenario": "add", "fault.onset": 0.35}, 0.4, own).fault
    np.testing.assert_array_equal(moved.onsets, [0.35, np.inf, 0.35])
    np.testing.assert_array_equal(moved.end, [np.inf] * 3)  # not its 0.3 s, before 0.35 s
    spec = _spec(mine, {"add": "scen.py:ur5_named"},
                 fixed={"scenario": "add", "robot": "ur5-3dof", "controller": "pid"})
    assert len(spec.runs()) == 1


def test_the_function_runs_once_per_process(mine):
    from puma_ftc.own_files import own_attribute

    spec = _spec(mine, {"c": "scen.py:counted"}, fixed={"scenario": "c"},
                 grid={"controller": ["pid", "smc"]})
    run_rows(spec)
    module = own_attribute(spec.scenarios["c"].source, "test", "scenario")[0]
    assert module.CALLS == [1]


def test_a_batch_holds_the_rows_of_one_scenario_of_ones_own_so_one_file_fails_alone(mine,
                                                                                   tmp_path):
    from puma_ftc.campaign import LocalExecutor, run_campaign

    spec = _spec(mine, {"late": "scen.py:gives_up"}, campaign={"plant": "closed-form"},
                 fixed={"fault.kind": "none", "controller": "pid"},
                 grid={"scenario": ["test2", "late"]})
    tasks = campaign.plan(spec.runs(), spec, workers=1)
    assert sorted((t.kind, tuple(p["scenario"] for _, p in t.runs)) for t in tasks) == [
        ("batch", ("late",)), ("batch", ("test2",))]
    res = run_campaign(spec, tmp_path, LocalExecutor(1), progress=False, plot=False)
    assert res.ran == 1 and len(res.errors) == 1 and "[scenarios] late" in res.errors[0]
    assert [r["scenario"] for r in read_results(tmp_path, spec)] == ["test2"]


def test_a_failure_of_its_code_in_a_run_names_the_entry_the_line_and_the_row(mine):
    spec = _spec(mine, {"late": "scen.py:gives_up"},
                 fixed={"scenario": "late", "controller": "pid"})
    (run,) = spec.runs()
    with pytest.raises(RuntimeError) as info:
        run_task(Task("single", ((run.key, run.params),), spec.options, "pinocchio", 0.0,
                      scenarios=tuple(spec.scenarios.values())))
    text = str(info.value)
    assert text.startswith(f"[scenarios] late ({mine / 'scen.py'}:gives_up): "
                           "ZeroDivisionError: the reference gave up (at ")
    assert "in sample); row scenario=late, controller=pid" in text
    batch = Task("batch", ((run.key, run.params),) * 2, spec.options, "closed-form", 0.0,
                 scenarios=tuple(spec.scenarios.values()))
    with pytest.raises(RuntimeError) as info:  # the batch's own error, named too
        run_task(batch)
    assert str(info.value).startswith(f"[scenarios] late ({mine / 'scen.py'}:gives_up): "
                                      "ZeroDivisionError: the reference gave up (at ")
    assert str(info.value).endswith("in sample); in a lock-step batch of 2 row(s)")
    spec = parse_spec({"scenarios": {"late": "scen.py:gives_up"}, "options": OPTIONS,
                       "controllers": {"pd": "scen.py:PD"},
                       "fixed": {"scenario": "late", "controller": "pd"}}, base=mine)
    (run,) = spec.runs()
    with pytest.raises(RuntimeError) as info:  # one file, two entries: both named
        run_task(Task("single", ((run.key, run.params),), spec.options, "pinocchio", 0.0,
                      tuple(spec.controllers.values()), tuple(spec.scenarios.values())))
    assert str(info.value).startswith("[controllers] pd (")
    assert "in sample) (that code is also [scenarios] late's, from the same folder: the error " \
        "is in the code of one of them); row scenario=late, controller=pd" in str(info.value)


def test_the_example_spec_gives_what_compare_gives_its_scenario(tmp_path):
    """examples/campaign_own_scenario.toml: its rows with the scenario's own payload are
    compare() of examples/custom_scenario.py's scenario(wobble=...) on the same
    controllers (checked at the wobble that is not scenario()'s default: the [args]
    reached it; the other wobble's rows are made the same way). The spec and the file are
    run as shipped, with ``[options] duration = 4.0`` added: half the 8 s, a second of the
    wobble (from 3 s), and half the time of the test."""
    import shutil
    from pathlib import Path

    from puma_ftc.campaign import LocalExecutor, run_campaign
    from puma_ftc.compare import compare, table

    examples = Path(__file__).resolve().parents[1] / "examples"
    shutil.copy(examples / "custom_scenario.py", tmp_path)
    shipped = (examples / "campaign_own_scenario.toml").read_text()
    assert "[options]" not in shipped
    (tmp_path / "spec.toml").write_text(shipped + "\n[options]\nduration = 4.0\n")
    spec = load_spec(tmp_path / "spec.toml")
    res = run_campaign(spec, tmp_path / "out", LocalExecutor(1), progress=False, plot=False)
    assert res.ran == 12 and not res.errors
    module = run_as_module(examples / "custom_scenario.py", "scen_in_test")
    results = read_results(tmp_path / "out", spec)
    own = {(r["controller"], r["args.min-jerk.wobble"]): r for r in results
           if r["payload.profile"] == "paper"}
    assert sorted(own) == [(c, w) for c in ("aft2bc", "asofntsm", "pid") for w in (75.0, 150.0)]
    traces, failures = compare(module.scenario(wobble=75.0), ["aft2bc", "pid", "asofntsm"],
                               SimOptions(duration=4.0))
    assert all(tr.t[-1] == 4.0 for tr in traces.values())
    assert not failures
    expected = table(traces)
    for name in traces:
        for key in ("IAE", "ISV", "post_fault_peak"):
            got = [own[name, 75.0][f"{key}_{j}"] for j in (1, 2, 3)]
            np.testing.assert_array_equal(got, expected[name][key], err_msg=key)
        other = [own[name, 150.0][f"post_fault_peak_{j}"] for j in (1, 2, 3)]
        assert other != [own[name, 75.0][f"post_fault_peak_{j}"] for j in (1, 2, 3)], name


def test_args_call_its_function_for_its_rows_only_and_each_row_equals_simulate(mine):
    """[args.<name>]: keyword arguments of the scenario's function, an axis crossed with
    that scenario's rows only; a row equals simulate() of what the function returns."""
    module = run_as_module(mine / "scen.py", "scen_in_test")
    entries = {"sw": "scen.py:swing", "calm": "scen.py:calm"}
    spec = _spec(mine, entries, args={"sw": {"amplitude": [0.1, 0.3], "steps": 2.0, "w": 4}},
                 fixed={"controller": "pid"}, grid={"scenario": ["sw", "calm"]})
    params = [r.params for r in spec.runs()]
    assert params == [
        {"scenario": "sw", "controller": "pid", "args.sw.amplitude": 0.1,
         "args.sw.steps": 2, "args.sw.w": 4.0},  # steps an int, as its default
        {"scenario": "sw", "controller": "pid", "args.sw.amplitude": 0.3,
         "args.sw.steps": 2, "args.sw.w": 4.0},
        {"scenario": "calm", "controller": "pid"}]  # another scenario's rows: none
    assert type(params[0]["args.sw.steps"]) is int and type(params[0]["args.sw.w"]) is float
    for p, got in run_rows(spec)[:2]:
        expected = module.swing(amplitude=p["args.sw.amplitude"], steps=2, w=4.0)
        assert_metrics_equal(got, _expected(expected, make_controller("pid"), p), p)
    assert len({r.key for r in spec.runs()}) == 3
    again = _spec(mine, entries, args={"sw": {"amplitude": [0.1, 0.3], "steps": 2, "w": 4.0}},
                  fixed={"controller": "pid"}, grid={"scenario": ["sw", "calm"]})
    assert [r.key for r in again.runs()] == [r.key for r in spec.runs()]  # 2 = 2.0


def test_read_results_gives_back_each_rows_arguments_as_the_row_held_them(mine, tmp_path):
    """An argument whose default is an int reads back as that int, a float argument as a
    float and a list argument as its list: the table's rows equal the spec's, types too."""
    spec_file = mine / "spec.toml"
    spec_file.write_text('[scenarios]\nsw = "scen.py:swing"\npick = "scen.py:picked"\n\n'
                         '[args.sw]\nsteps = [1, 2]\nw = 4\n\n'
                         '[args.pick]\njoints = [[0, 2]]\nsize = 5\n\n'
                         '[options]\nduration = 0.4\n\n'
                         '[grid]\nscenario = ["sw", "pick"]\ncontroller = ["pid"]\n')
    out = tmp_path / "out"
    assert main([str(spec_file), "--out", str(out), "--quiet", "--no-plot"]) == 0
    spec = load_spec(spec_file)
    rows = read_results(out, spec)
    assert len(rows) == 3 and all(r["status"] == "ok" for r in rows)
    for run, row in zip(spec.runs(), rows):
        held = {k: row[k] for k in run.params}
        assert held == run.params
        assert [type(v) for v in held.values()] == [type(v) for v in run.params.values()]
    assert type(rows[0]["args.sw.steps"]) is int and type(rows[0]["args.sw.w"]) is float
    assert rows[2]["args.pick.joints"] == [0, 2] and type(rows[2]["args.pick.size"]) is float


@pytest.mark.parametrize("args, message", [
    ({"test1": {"T": 1.0}}, "[args.test1]: 'test1' is not a scenario of [scenarios] (known: "
                            "sw, inst); the built-in scenarios take no arguments"),
    ({"inst": {"T": 1.0}}, "[args.inst]: COUNTING is not a function, so it takes no arguments"),
    ({"sw": {"amplitude": "big"}}, "[args.sw] amplitude = 'big': an argument is a number, a "
                                   "boolean or a list of numbers"),
    ({"sw": {"amplitude": [0.1, 0.1]}}, "[args.sw] amplitude lists 0.1 twice"),
    ({"sw": {"steps": 1.5}}, "[args.sw] steps = 1.5: must be a whole number (its default is 1)"),
    ({"sw": {"amplitude": -1.0}}, "[scenarios] sw = '{file}:swing' with {\"amplitude\": -1.0}: "
                                  "swing() failed: ValueError: amplitude must be >= 0, got -1.0"),
    ({"sw": 3}, "[args] must hold one table per scenario of [scenarios]"),
])
def test_bad_args_are_refused_naming_the_table(mine, args, message):
    with pytest.raises(SpecError) as info:
        _spec(mine, {"sw": "scen.py:swing", "inst": "scen.py:COUNTING"}, args=args,
              grid={"scenario": ["sw", "inst"]}, fixed={"controller": "pid"})
    assert message.replace("{file}", str(mine / "scen.py")) in str(info.value)
    with pytest.raises(SpecError, match=r"\[args.sw\] T: fixed_swing\(\) takes no argument 'T' "
                                        r"\(it takes amplitude\)"):
        _spec(mine, {"sw": "scen.py:fixed_swing"}, args={"sw": {"T": 1.0}},
              fixed={"scenario": "sw", "controller": "pid"})


def test_errors_in_the_code_it_imports_and_in_its_parts_checks_name_the_entry(mine):
    """A neighbour module's error is the entry's too (when the spec is read, and in a run);
    a reference sample of the wrong shape, found by puma_ftc's check mid-run, is the
    scenario's, not the row's controller of one's own."""
    (mine / "traj.py").write_text(
        "import numpy as np\n"
        "class Broken:\n"
        "    def __init__(self):\n"
        "        pass\n"
        "    def __call__(self, t):\n"
        "        return 1.0\n"
        "    def validate(self, duration):\n"
        "        raise KeyError('no calibration table')\n")
    (mine / "uses.py").write_text(
        "from scen import _scenario\nfrom puma_ftc import faults\nfrom traj import Broken\n"
        "def broken():\n    return _scenario(faults.NoFault(), payload=Broken())\n")
    with pytest.raises(SpecError) as info:
        _spec(mine, {"b": "uses.py:broken"}, fixed={"scenario": "b", "controller": "pid"})
    assert f"[scenarios] b ({mine / 'uses.py'}:broken): KeyError: 'no calibration table'" \
        in str(info.value)
    spec = parse_spec({"scenarios": {"late": "scen.py:short_late"}, "options": OPTIONS,
                       "controllers": {"pd": "other.py:PD"},
                       "fixed": {"scenario": "late", "controller": "pd"}},
                      base=_other_pd(mine))
    (run,) = spec.runs()
    with pytest.raises(RuntimeError) as info:
        run_task(Task("single", ((run.key, run.params),), spec.options, "pinocchio", 0.0,
                      tuple(spec.controllers.values()), tuple(spec.scenarios.values())))
    assert str(info.value).startswith("[scenarios] late (")


def _other_pd(mine):
    """``mine`` with other.py beside scen.py: a controller of one's own in another file."""
    (mine / "other.py").write_text("from scen import PD\n")
    return mine


def test_evaluate_is_checked_for_three_arrays_and_over_the_runs_duration(mine):
    with pytest.raises(SpecError, match="evaluate\\(t\\) must return three arrays"):
        _spec(mine, {"two": "scen.py:two_columns"}, fixed={"scenario": "two",
                                                            "controller": "pid"})
    _spec(mine, {"lu": "scen.py:late_uneven"}, fixed={"scenario": "lu", "controller": "pid"})
    with pytest.raises(SpecError, match="evaluate\\(t\\) gives other q_d than sample"):
        _spec(mine, {"lu": "scen.py:late_uneven"}, options={"duration": 0.8},
              fixed={"scenario": "lu", "controller": "pid"})


def test_fault_joints_with_an_onset_fault_the_joints_chosen(mine):
    spec = _spec(mine, {"add": "scen.py:additive"}, fixed={"scenario": "add",
                                                           "controller": "pid"})
    fault = build_scenario({"scenario": "add", "fault.joints": "2", "fault.onset": 0.1}, 0.4,
                           spec.scenarios).fault
    np.testing.assert_array_equal(fault.onsets, [np.inf, 0.1, np.inf])


def test_the_checks_and_the_gain_rule_leave_the_built_scenario_as_it_was(mine):
    """They run on copies: a reference keeping state in a field is not advanced by them."""
    spec = _spec(mine, {"t": "scen.py:TALLY"},
                 fixed={"robot": "ur5-3dof", "scenario": "t", "controller": "pid"})
    assert own_base(spec.scenarios["t"]).reference.calls == 0
    (run,) = spec.runs()
    build_controller(run.params, scenarios=spec.scenarios)  # a gain rule samples it 51 times
    assert own_base(spec.scenarios["t"]).reference.calls == 0


def test_arguments_keep_one_kind_whole_lists_stay_ints_and_a_dotted_name_works(mine):
    spec = _spec(mine, {"p.q": "scen.py:picked"},
                 args={"p.q": {"joints": [[0], [0, 2]], "flag": [True, False]}},
                 fixed={"scenario": "p.q", "controller": "pid"})
    joints = [r.params["args.p.q.joints"] for r in spec.runs()]
    assert joints == [[0], [0], [0, 2], [0, 2]] and all(type(j) is int for j in joints[2])
    fault = build_scenario(spec.runs()[2].params, 0.4, spec.scenarios).fault
    np.testing.assert_array_equal(fault.onsets, [0.2, np.inf, 0.2])
    for given, message in [
            ({"flag": [True, 1]}, "[args.p.q] flag = 1: its default is False, so it must be "
                                  "a boolean"),
            ({"size": [1.0, False]}, "its default is 10.0, so it must be a number"),
            ({"flag": 1}, "its default is False, so it must be a boolean"),
            ({"joints": [0, 2]}, "its default is a sequence ((0,)), so a list value is a "
                                 "nested list: joints = [[0, 2]]"),
            ({"joints": [[0, True]]}, "a list value holds numbers only"),
            ({"size": {"range": [1.0, 1.0, 1.0]}}, "[args.p.q] size: empty range")]:
        with pytest.raises(SpecError) as info:
            _spec(mine, {"p.q": "scen.py:picked"}, args={"p.q": given},
                  fixed={"scenario": "p.q", "controller": "pid"})
        assert message in str(info.value), given
    with pytest.raises(SpecError, match=r"\[args.sw\] w = \[True, 2.0\]: mixes booleans and "
                                        "numbers"):  # no default (**more): one kind still
        _spec(mine, {"sw": "scen.py:swing"}, args={"sw": {"w": [True, 2.0]}},
              fixed={"scenario": "sw", "controller": "pid"})


def test_a_batch_holds_one_combination_of_arguments_so_a_bad_one_fails_alone(mine, tmp_path):
    from puma_ftc.campaign import LocalExecutor, run_campaign

    spec = _spec(mine, {"p": "scen.py:picked"}, campaign={"plant": "closed-form"},
                 args={"p": {"late": [1e9, 0.1]}}, fixed={"scenario": "p", "controller": "pid"},
                 grid={"payload.profile": ["paper", "none"]})
    res = run_campaign(spec, tmp_path, LocalExecutor(1), progress=False, plot=False)
    assert res.ran == 2 and len(res.errors) == 1
    assert 'in a lock-step batch of 2 row(s) with [args] {"late": 0.1}' in res.errors[0]
    assert {r["args.p.late"] for r in read_results(tmp_path, spec)} == {1e9}


def test_the_run_count_counts_each_scenarios_arguments(mine):
    from puma_ftc.campaign_spec import _check_run_count
    from puma_ftc.campaign_values import Distribution

    args = {"w": {"args.w.a": list(range(700))}}
    grid = {"scenario": ["w", "test1", "test2"], "fault.scale": list(range(500))}
    _check_run_count(grid, {}, {}, 1, {}, args)  # 500 x 700 + 500 + 500 = 351,000 runs
    with pytest.raises(SpecError, match=r"asks for 1\.4e\+06 runs.*w's args: 700 "
                                        "combinations"):
        _check_run_count({**grid, "payload.profile": [1, 2, 3, 4]}, {}, {}, 1, {}, args)
    _check_run_count({"fault.scale": list(range(1400))}, {"scenario": "w"}, {}, 1, {}, args)
    with pytest.raises(SpecError):  # 1500 x 700
        _check_run_count({"fault.scale": list(range(1500))}, {"scenario": "w"}, {}, 1, {},
                         args)
    assert Distribution  # the random scenario case counts the most, as a controller's


def test_evaluate_must_equal_sample_to_1e_12():
    from puma_ftc.reference import check_evaluate

    class Off:
        n = 3

        def __init__(self, off):
            self.off = off

        def sample(self, t):
            return (0.2 * np.sin(3 * t) * np.ones(3), 0.6 * np.cos(3 * t) * np.ones(3),
                    -1.8 * np.sin(3 * t) * np.ones(3))

        def evaluate(self, t):
            q, dq, ddq = zip(*[self.sample(x) for x in np.atleast_1d(t)])
            return np.array(q) + self.off, np.array(dq), np.array(ddq)

    times = np.linspace(0.0, 0.4, 17)
    check_evaluate(Off(1e-14), times)
    with pytest.raises(ValueError, match="evaluate\\(t\\) gives other q_d than sample\\(t\\)"):
        check_evaluate(Off(1e-10), times)


def test_puma_ftcs_own_errors_while_checking_propagate(mine, monkeypatch):
    """A bug of puma_ftc met while reading the spec is not put on the entry."""
    import puma_ftc.campaign_build as build
    import puma_ftc.reference as reference

    def broken(*args, **kwargs):
        raise RuntimeError("a bug of puma_ftc")

    monkeypatch.setattr(reference, "checked_sample", broken)
    with pytest.raises(RuntimeError, match="a bug of puma_ftc"):
        _spec(mine, {"add": "scen.py:additive"}, fixed={"scenario": "add", "controller": "pid"})
    monkeypatch.undo()
    monkeypatch.setattr(build, "build_scenario", broken)
    with pytest.raises(RuntimeError, match="a bug of puma_ftc"):
        _spec(mine, {"add": "scen.py:additive"}, fixed={"scenario": "add", "controller": "pid"})
