"""Campaigns on other robots than the PUMA (``robot = "<preset>"``): a row runs exactly what
``generic_scenarios.setup`` builds for that robot, on the Pinocchio plant, with the gain
rule's gains; what cannot run there is refused before anything runs, naming why."""

import numpy as np
import pytest

from puma_ftc import campaign, metrics
from puma_ftc.campaign import read_results, run_campaign
from puma_ftc.campaign_controllers import build_controller, rule_gains
from puma_ftc.campaign_spec import SpecError, parse_spec
from puma_ftc.executors import LocalExecutor, Task, run_task
from puma_ftc.generic_scenarios import setup
from puma_ftc.simulate import SimOptions, simulate

pytestmark = pytest.mark.xdist_group("robots")  # the presets load once per worker


def _row_metrics(spec):
    """{index: per-joint values} of each row of ``spec`` (a dict), run one by one."""
    s = parse_spec(spec)
    out = []
    for run in s.runs():
        (row,) = run_task(Task("single", ((run.key, run.params),), s.options, "pinocchio", 0.0))
        assert row["status"] == "ok" and row["plant"] == "pinocchio", row["message"]
        out.append((run.params, row["metrics"]))
    return out


@pytest.mark.parametrize("scenario, fault, name, duration, rate, controllers", [
    ("cycloid", "additive", "ur5-3dof-cycloid", 3.5, 1000.0, ["aft2bc", "backstepping"]),
    ("sinusoid", "none", "ur5-3dof-nofault", 0.5, 1000.0, ["pid", "ctc", "aft1bc"]),
    ("sinusoid", "none", "ur5-3dof-nofault", 0.5, 400.0, ["aft2bc"]),  # gains for the rate
])
def test_a_row_runs_what_setup_builds_for_the_robot(scenario, fault, name, duration, rate,
                                                    controllers):
    spec = {"options": {"duration": duration, "rate": rate},
            "grid": {"controller": controllers},
            "fixed": {"robot": "ur5-3dof", "scenario": scenario, "fault.kind": fault}}
    rows = _row_metrics(spec)
    assert [p["controller"] for p, _ in rows] == controllers
    for params, got in rows:
        trace = simulate(*setup(name, params["controller"], rate=rate),
                         SimOptions(duration=duration, rate=rate))
        for key, value in metrics.of_trace(trace).items():
            np.testing.assert_array_equal(got[key], value, err_msg=f"{params} {key}")


def test_the_robot_default_scenario_and_gains_and_columns(tmp_path):
    spec = parse_spec({"options": {"duration": 0.3}, "fixed": {"robot": "double_pendulum",
                       "fault.onset": 0.1, "q0_offset_deg": [1.0, -1.0]},
                       "grid": {"controller": ["aft2bc", "pid"]},
                       "gains": {"aft2bc": {"c1": [8.0, 12.0]}}})
    assert spec.robots == ("double_pendulum",) and spec.n_joints == 2
    assert {r.params["scenario"] for r in spec.runs()} == {"sinusoid"}  # not the PUMA's test1
    res = run_campaign(spec, tmp_path, LocalExecutor(1), progress=False, plot=False)
    assert res.errors == [] and res.ran == 3
    rows = read_results(tmp_path, spec)
    assert {r["robot"] for r in rows} == {"double_pendulum"}  # a text column
    assert "IAE_2" in rows[0] and "IAE_3" not in rows[0]
    assert "q0_offset_deg_2" in rows[0] and "q0_offset_deg_3" not in rows[0]
    aft = [r for r in spec.runs() if r.params["controller"] == "aft2bc"]
    rule = rule_gains("double_pendulum", "sinusoid", "aft2bc", 1000.0)
    for run in aft:  # the rule's gains, c1 replaced
        gains = build_controller(run.params).gains
        assert gains.c1 == run.params["gains.aft2bc.c1"] and gains.c2 == rule.c2


def test_a_wrong_model_is_what_setup_makes_of_it_the_rule_sizing_from_it():
    spec = {"options": {"duration": 0.5}, "grid": {"controller": ["aft2bc", "backstepping"]},
            "fixed": {"robot": "ur5-3dof", "fault.kind": "none", "model.scale": 1.5}}
    for params, got in _row_metrics(spec):
        built = setup("ur5-3dof-nofault", params["controller"], model_error=(1.5, 1.0))
        trace = simulate(*built, SimOptions(duration=0.5))
        for key, value in metrics.of_trace(trace).items():
            np.testing.assert_array_equal(got[key], value, err_msg=f"{params} {key}")
    row = {"robot": "ur5-3dof", "scenario": "sinusoid", "controller": "backstepping"}
    exact, wrong = build_controller(row), build_controller({**row, "model.scale": 1.5})
    assert wrong.gains.c2 != exact.gains.c2  # the model reached the rule
    mass = [sum(i.mass for i in c.model.inertias[1:]) for c in (exact, wrong)]  # [0]: base
    assert mass[1] == pytest.approx(1.5 * mass[0])


def test_other_robots_run_on_pinocchio_the_puma_in_batches(monkeypatch):
    spec = parse_spec({"options": {"duration": 0.2}, "fixed": {"fault.kind": "none"},
                       "grid": {"robot": ["puma", "ur5-3dof"], "scenario": ["sinusoid"],
                                "q0_offset_deg": [[float(i), 0.0, 0.0] for i in range(12)]}})
    assert spec.robots == ("puma", "ur5-3dof") and len(spec.runs()) == 24
    tasks = campaign.plan(spec.runs(), spec, 1)
    robot_of = {run.key: run.params["robot"] for run in spec.runs()}
    batched = {robot_of[k] for t in tasks if t.kind == "batch" for k, _ in t.runs}
    single = {robot_of[k] for t in tasks if t.kind == "single" for k, _ in t.runs}
    assert batched == {"puma"} and single == {"ur5-3dof"}


BAD = [
    ({"fixed": {"robot": "ur5-3dof", "scenario": "test1"}}, "'test1' is the PUMA's"),
    ({"fixed": {"robot": "ur5-3dof", "controller": "smc"}}, "smc have no gain rule for ur5-3dof"),
    ({"campaign": {"plant": "closed-form"}, "fixed": {"robot": "ur5-3dof"}},
     "'closed-form' is the PUMA's"),
    ({"grid": {"robot": ["puma", "double_pendulum"]}}, "as many joints"),
    ({"fixed": {"robot": "ur5"}}, "must be one of puma, ur5-3dof"),
    ({"fixed": {"robot": "double_pendulum", "q0_offset_deg": [1.0, 2.0, 3.0]}},
     "a list of 2 of them"),
    ({"fixed": {"robot": "double_pendulum", "fault.joints": 3}}, "1 ... 2"),
    ({"fixed": {"model.scale": 1.2}}, "on another robot than the PUMA, those of every "
                                      "controller with a gain rule"),
    ({"fixed": {"robot": "ur5-3dof", "model.armature_scale": 2.0}},  # its armature is 0
     "model.armature_scale is set but no run uses it (it applies to the rows that read the "
     "model (those of ctc"),
    ({"fixed": {"robot": "double_pendulum"}, "grid": {"robot": ["ur5-3dof"]}},
     "robot is set in more than one of [fixed], [grid], [random]"),
    ({"fixed": {"robot": "ur5-3dof"}, "grid": {"controller": ["aft2bc", "smc", "rfntsm"]}},
     "controller(s) smc, rfntsm have no gain rule for ur5-3dof"),
    ({"grid": {"robot": ["ur5-3dof", "panda-3dof"], "controller": ["smc"]}},
     "smc have no gain rule for ur5-3dof, panda-3dof"),
    ({"grid": {"robot": ["puma", "ur5-3dof"]}, "fixed": {"fault.onset": 12.0}},
     "run 1 (scenario=sinusoid, controller=aft2bc, fault.onset=12.0, robot=ur5-3dof): "
     "fault.onset = 12.0 s lies outside the run (duration 10.0 s)"),
    ({"campaign": {"draws": 2}, "random": {"robot": {"uniform": [0, 1]}}},
     "[random] robot: uniform draws numbers; draw robot with choice = [...] of puma"),
    ({"fixed": {"robot": "double_pendulum"}, "gains": {"aft2bc": {"c2": [[1.0, 2.0, 3.0]]}}},
     "(on double_pendulum)"),
]


@pytest.mark.parametrize("spec, message", BAD, ids=[m for _, m in BAD])
def test_what_cannot_run_on_the_robot_is_refused_before_anything_runs(spec, message):
    with pytest.raises(SpecError, match=None) as info:
        parse_spec(spec)
    assert message in str(info.value)


def test_the_absolute_defaults_are_sized_to_the_robot():
    from puma_ftc import robots
    from puma_ftc.campaign_build import build_scenario
    from puma_ftc.generic_scenarios import scenario_for

    arm = robots.load("double_pendulum")  # 0.6 kg of links: the PUMA's 5 kg would be 8x that
    drift = scenario_for(arm, "sinusoid", fault="drift").fault
    row = {"robot": "double_pendulum", "scenario": "sinusoid", "controller": "pid",
           "fault.kind": "drift"}
    got = build_scenario(row, 10.0).fault  # generic_scenarios' drift: to U0 in 1 s, held
    for name in ("rate", "limit", "onset"):
        np.testing.assert_array_equal(getattr(got, name), getattr(drift, name), err_msg=name)
    m_hi = scenario_for(arm, "sinusoid").meta["payload_max"]
    assert build_scenario({**row, "payload.profile": "constant"}, 10.0).payload(3.0) == m_hi / 2
    ramp = build_scenario({**row, "payload.profile": "ramp"}, 4.0).payload
    assert ramp(0.0) == m_hi and ramp(4.0) == pytest.approx(m_hi / 5)
    puma = build_scenario({"controller": "pid", "fault.kind": "drift",
                           "payload.profile": "constant"}, 25.0)
    assert np.all(puma.fault.rate == 100.0) and np.all(np.isinf(puma.fault.limit))
    assert puma.payload(3.0) == 5.0
    rows = _row_metrics({"options": {"duration": 2.0}, "grid": {"payload.profile": [
        "constant", "ramp"]}, "fixed": {**row, "fault.onset": 0.5}})
    assert len(rows) == 2  # both ok (_row_metrics checks); with the PUMA's 100 N m/s drift
    # and 5 kg or 10 -> 2 kg they diverged at 1.29 s and 1.35 s


def test_a_table_of_another_joint_count_is_refused_saying_so(tmp_path):
    spec = {"options": {"duration": 0.1}, "fixed": {"robot": "ur5-3dof", "fault.kind": "none",
                                                    "controller": "pid"}}
    run_campaign(spec, tmp_path, LocalExecutor(1), progress=False, plot=False)
    spec["fixed"]["robot"] = "double_pendulum"
    with pytest.raises(SpecError, match="the table's rows have 3 joints, this spec's robots 2; "
                                        "use another --out"):
        run_campaign(spec, tmp_path, LocalExecutor(1), progress=False, plot=False)
    from puma_ftc.campaign_table import ResultsFile, columns
    (tmp_path / "foreign.csv").write_text("key,run,foo\n")  # no per-joint column at all
    with pytest.raises(SpecError, match=r"the parameters set, or the table's metrics"):
        ResultsFile(tmp_path / "foreign.csv", columns(parse_spec({})))


def test_the_figures_split_the_robots_unless_one_is_an_axis(tmp_path):
    from puma_ftc import campaign_plot

    spec = parse_spec({"options": {"duration": 0.3}, "fixed": {"fault.onset": 0.1},
                       "grid": {"robot": ["ur5-3dof", "panda-3dof"], "fault.scale": [0.5, 1.0],
                                "controller": ["aft2bc", "pid"]},
                       "plot": {"x": "fault.scale"}})
    run_campaign(spec, tmp_path, LocalExecutor(2), progress=False, plot=False)
    rows = read_results(tmp_path, spec)
    fig = campaign_plot._heatmaps(rows, campaign_plot._groups(rows, ("fault.scale", None)),
                                  "fault.scale", None, "IAE")
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert titles == ["aft2bc\nur5-3dof", "pid\nur5-3dof", "aft2bc\npanda-3dof",
                      "pid\npanda-3dof"]
    ur5 = [r for r in rows if r["controller"] == "aft2bc" and r["robot"] == "ur5-3dof"
           and r["fault.scale"] == 0.5]
    first = fig.axes[0].texts[0].get_text()  # the cell of its one run, not the robots' median
    assert first == f"{sum(ur5[0][f'IAE_{j}'] for j in (1, 2, 3)):.3g}"
    box = campaign_plot._recovery(rows, campaign_plot._groups(rows, ()))
    assert [t.get_text() for t in box.axes[1].get_xticklabels()] == titles  # the counts'
    by_axis = campaign_plot._groups(rows, ("robot", "fault.scale"))
    assert by_axis == [("aft2bc", None), ("pid", None)]  # the robot is an axis: not split
    written = campaign_plot.plot_campaign(rows, tmp_path, spec.plot, spec.grid, "robots")
    assert {p.name for p in written} == {"sweep_IAE.png", "recovery_time.png"}
