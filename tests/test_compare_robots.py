"""compare() and ``puma-ftc compare`` on robots other than the PUMA: the same runs as
generic_scenarios.setup and simulate give one controller at a time."""

import csv
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from puma_ftc import cli, generic_scenarios, robots
from puma_ftc.compare import compare
from puma_ftc.gains import RULED
from puma_ftc.robot import load_puma, with_model_error
from puma_ftc.scenarios import test1
from puma_ftc.simulate import SimOptions, simulate


def _same(a, b) -> bool:
    return np.array_equal(a.q, b.q) and np.array_equal(a.u_cmd, b.u_cmd)


def test_each_run_is_the_one_setup_and_simulate_give():
    """Plant, gains (the rule over the reference's 51 configurations) and model as
    generic_scenarios.setup builds them for one controller."""
    _, scenario = generic_scenarios.get("ur5-3dof", duration=1.0)
    traces, failures = compare(scenario, ["pid", "ctc", "aft2bc"])
    assert not failures and list(traces) == ["aft2bc", "pid", "ctc"]  # proposed first
    for name, trace in traces.items():
        alone = simulate(*generic_scenarios.setup("ur5-3dof", name, duration=1.0))
        assert _same(trace, alone), name
        assert trace.meta["robot"] == "ur5-3dof"
    # not the PUMA's tuning: its PID, given as an instance, runs otherwise
    from puma_ftc.controllers import make_controller
    puma_pid = make_controller("pid")
    puma_pid.name = "pid-puma"
    tuned = compare(scenario, [puma_pid])[0]["pid-puma"]
    assert not np.allclose(tuned.u_cmd, traces["pid"].u_cmd)


def test_a_scenario_made_for_a_robot_loaded_otherwise_runs_on_that_robot():
    """scenario_for on a UR5 with its wrist locked elsewhere ran on the preset's UR5 (wrist
    at -pi/2) when no robot= was given: the scenario now records how its robot was
    loaded, compare loads that one, and refuses a robot= loaded otherwise."""
    flat = {"wrist_1_joint": 0.0, "wrist_2_joint": 0.0, "wrist_3_joint": 0.0}
    arm = robots.load("ur5-3dof", locked=flat)
    scenario = generic_scenarios.scenario_for(arm, duration=0.5)
    assert scenario.meta["robot_load"]["locked"] == flat
    found = compare(scenario, ["pid"])[0]["pid"]
    assert _same(found, compare(scenario, ["pid"], robot=arm)[0]["pid"])
    assert found.meta["robot_load"]["locked"] == flat
    with pytest.raises(ValueError, match="was made for 'ur5-3dof' loaded as .*wrist_1_joint"
                                         "': 0.0.*not as the robot given"):
        compare(scenario, ["pid"], robot=robots.load("ur5-3dof"))
    made = dataclasses.replace(scenario, meta={**scenario.meta, "robot_load": {"name": "nope"}})
    with pytest.raises(ValueError, match="cannot load robot 'ur5-3dof' as scenario "
                                         "'ur5-3dof-sinusoid' records it .*give robot="):
        compare(made, ["pid"])


def test_by_name_the_default_is_every_controller_with_a_gain_rule():
    traces, failures = compare("double_pendulum-nofault", options=SimOptions(duration=0.5))
    assert sorted([*traces, *failures]) == sorted(RULED)
    alone = simulate(*generic_scenarios.setup("double_pendulum-nofault", "backstepping"),
                     SimOptions(duration=0.5))
    assert _same(traces["backstepping"], alone)


def test_gains_replace_some_of_the_rules_and_nominal_is_the_rules_model_too():
    name, options = "ur5-3dof", SimOptions(duration=0.5)
    _, scenario = generic_scenarios.get(name, duration=1.0)
    wrong = with_model_error(robots.load(name), 0.7, 0.0)
    traces, _ = compare(scenario, ["aft2bc", "ctc"], options, nominal=wrong,
                        gains={"aft2bc": {"c1": 5.0}})
    q_path = scenario.reference.evaluate(np.linspace(0.0, 1.0, 51))[0]
    for c, gains in (("aft2bc", {"c1": 5.0}), ("ctc", None)):
        controller = robots.make_controller(c, wrong, q=q_path, gains=gains)
        assert _same(traces[c], simulate(robots.load(name), controller, scenario, options)), c
    assert controller.gains.kp == pytest.approx(400.0)  # the rule's, not the PUMA's 800
    ruled = robots.make_controller("aft2bc", wrong, q=q_path, gains={"c1": 5.0}).gains
    assert ruled.c1 == 5.0 and ruled.c2 == robots.suggested_gains(wrong, "aft2bc", q=q_path).c2


def test_the_robot_given_runs_a_scenario_without_one_and_the_puma_keeps_its_defaults():
    _, made = generic_scenarios.get("double_pendulum-nofault")
    bare = dataclasses.replace(made, meta={})  # a hand-built scenario names no robot
    options = SimOptions(duration=0.3)
    pendulum = robots.load("double_pendulum")
    ours = compare(bare, ["pid"], options, robot=pendulum)[0]["pid"]
    assert _same(ours, compare(made, ["pid"], options)[0]["pid"])
    assert pendulum.payload == 0.0  # restored after each run
    scenario = test1(fault=False, duration=0.2)
    assert _same(compare(scenario, ["pid"], robot=load_puma())[0]["pid"],
                 compare(scenario, ["pid"])[0]["pid"])


@pytest.mark.parametrize("call, message", [
    (lambda sc: compare(sc, ["aft2bc", "smc"]),
     r"\['smc'\] have gains for the PUMA alone, no rule that sizes them to 'ur5-3dof'"),
    (lambda sc: compare(sc, ["pid"], robot=robots.load("panda-3dof")),
     "scenario 'ur5-3dof' is for robot 'ur5-3dof', not for the robot given, 'panda-3dof'"),
    (lambda sc: compare(sc, ["pid"], robot=load_puma()),
     "is for robot 'ur5-3dof', not for the robot given, 'puma560_3dof'"),
    # the PUMA's own scenarios name their robot: not run on another one of 3 joints
    (lambda sc: compare("test1", ["pid"], robot=robots.load("ur5-3dof")),
     "scenario 'test1' is for robot 'puma560_3dof', not for the robot given, 'ur5-3dof'"),
    (lambda sc: compare(sc, ["ctc"], nominal=robots.load("double_pendulum")),
     "nominal robot 'double_pendulum' has 2 joints, scenario 'ur5-3dof' 3"),
    (lambda sc: compare(test1(), ["ctc"], nominal="puma"), "nominal must be a puma_ftc Robot"),
    (lambda sc: compare(dataclasses.replace(sc, meta={"robot": "myarm"}), ["pid"]),
     "is for robot 'myarm', which is not a preset .*: give robot="),
    (lambda sc: compare(dataclasses.replace(sc, meta={}), ["pid"],
                        robot=robots.load("double_pendulum")),
     "scenario 'ur5-3dof' has 3 joints, robot 'double_pendulum' 2"),
    (lambda sc: compare(sc, ["pid"], robot="ur5-3dof"),
     "robot must be a puma_ftc Robot .*, got str"),
    (lambda sc: compare(3, ["pid"]), "scenario must be a Scenario or a scenario's name, got int"),
])
def test_refusals_before_any_run(call, message):
    _, scenario = generic_scenarios.get("ur5-3dof")
    with pytest.raises(ValueError, match=message):
        call(scenario)


def test_a_nominal_robot_of_another_name_is_warned_about():
    _, scenario = generic_scenarios.get("ur5-3dof-nofault", duration=0.05)
    with pytest.warns(UserWarning, match="nominal is robot 'panda-3dof', the runs are on "
                                         "'ur5-3dof'"):
        compare(scenario, ["ctc"], nominal=robots.load("panda-3dof"))
    with pytest.warns(UserWarning, match="nominal is robot 'ur5-3dof', the runs are on "
                                         "'puma560_3dof'"):
        compare(test1(fault=False, duration=0.05), ["ctc"], nominal=robots.load("ur5-3dof"))


def test_the_command_compares_on_another_robot(tmp_path, capsys):
    out = tmp_path / "ur5"
    assert cli.main(["compare", "ur5-3dof-cycloid", "--duration", "1", "--controllers",
                     "pid,aft2bc", "--out", str(out)]) == 0
    with open(out / "table.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert {(r["controller"], r["joint"]) for r in rows} == \
        {(c, str(j)) for c in ("aft2bc", "pid") for j in (1, 2, 3)}
    alone = simulate(*generic_scenarios.setup("ur5-3dof-cycloid", "pid", duration=1.0))
    iae = [float(r["value"]) for r in rows if r["controller"] == "pid" and r["index"] == "IAE"]
    from puma_ftc.metrics import of_trace
    assert iae == list(of_trace(alone)["IAE"])
    note = "Robot ur5-3dof: gains from the gains rule (puma_ftc.gains.suggested_gains)"
    assert note in (out / "table.md").read_text() and note in capsys.readouterr().out
    assert sorted(p.name for p in out.glob("*.png")) == [  # no paper figure numbers
        "adaptive_states.png", "errors.png", "indices.png", "payload.png", "torques.png",
        "tracking.png"]
    # the PUMA's gains file: the tables of controllers without a rule here are skipped
    path = str(Path(__file__).parents[1] / "examples" / "gains" / "on_test2.toml")
    assert cli.main(["compare", "ur5-3dof", "--duration", "0.5", "--gains", path]) == 0
    assert (f"Gains of asofntsm, rfntsm, smc in `{path}` not used (no gain rule on this "
            "robot).") in capsys.readouterr().out
    assert cli.main(["compare", "ur5-3dof", "--controllers", "rfntsm"]) == 2
    assert "['rfntsm'] have gains for the PUMA alone" in capsys.readouterr().err
    assert cli.main(["compare", "ur6"]) == 2
    assert "unknown scenario 'ur6'; known: the PUMA's test1" in capsys.readouterr().err
