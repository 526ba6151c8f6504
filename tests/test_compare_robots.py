"""compare() and ``puma-ftc compare`` on robots other than the PUMA: the same runs as
generic_scenarios.setup and simulate give one controller at a time."""

import csv
import dataclasses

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
    # not the PUMA's tuning: those gains give another run (on the UR5 they diverge)
    puma_gains = compare(test1(fault=False, duration=0.2), ["pid"])[0]["pid"]
    assert puma_gains.meta["robot"] == "puma560_3dof"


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
    assert cli.main(["compare", "ur5-3dof", "--controllers", "rfntsm"]) == 2
    assert "['rfntsm'] have gains for the PUMA alone" in capsys.readouterr().err
    assert cli.main(["compare", "ur6"]) == 2
    assert "unknown scenario 'ur6'; known: the PUMA's test1" in capsys.readouterr().err
