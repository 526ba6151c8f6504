"""More campaign edges, from the second pass of the hand-made mutation audit of the campaign
modules: the errors the checks of the rows turn into a SpecError before anything runs (a
TypeError of puma_ftc's own code on a scenario of one's own; a controller on another robot
whose gain rule samples a reference that gives up), and what the first pass's mutants left
open."""

import io

import numpy as np
import pytest

from puma_ftc.campaign_own_scenarios import own_base
from puma_ftc.campaign_spec import SpecError, parse_spec

SCENARIOS = '''
import numpy as np
from puma_ftc import faults
from puma_ftc.scenarios import Scenario


class Still:
    n = 3

    def sample(self, t):
        z = np.zeros(3)
        return z, z, z


class GivesUp:
    """q_d = 0, but sample raises after 0.1 s (t = 0 alone is checked when the file loads)."""
    n = 3

    def sample(self, t):
        if t > 0.1:
            raise ZeroDivisionError("the reference gave up")
        z = np.zeros(3)
        return z, z, z


class Keyed:
    """A fault whose onsets are a dict, not one time per joint."""
    n = 3
    onsets = {"joint 1": 0.1}

    def apply(self, t, u):
        return u

    def active(self, t):
        return np.zeros(3, bool)

    def reset(self):
        pass

    def validate(self, n, duration):
        pass


def keyed():
    return Scenario(name="keyed", reference=Still(), fault=Keyed(),
                    payload=faults.ConstantPayload(1.0), q0=np.zeros(3), duration=0.2)


def gives_up():
    return Scenario(name="gives_up", reference=GivesUp(), fault=faults.NoFault(),
                    payload=faults.ConstantPayload(1.0), q0=np.zeros(3), duration=0.4)
'''


@pytest.fixture
def mine(tmp_path):
    """A folder holding scen.py (the scenarios above), built afresh."""
    (tmp_path / "scen.py").write_text(SCENARIOS)
    own_base.cache_clear()
    yield tmp_path
    own_base.cache_clear()


def _spec(folder, scenario, **fixed):
    return parse_spec({"scenarios": {"mine": f"scen.py:{scenario}"},
                       "options": {"duration": 0.2 if scenario == "keyed" else 0.4},
                       "fixed": {"scenario": "mine", "controller": "pid", **fixed}},
                      base=folder)


def test_a_type_error_of_puma_ftc_on_a_rows_own_scenario_is_a_spec_error_naming_the_row(mine):
    """Rebuilding a fault of one's own as a loe fault reads its onsets, a dict here: the
    TypeError numpy raises in puma_ftc's code is refused as the row's, not a traceback."""
    with pytest.raises(SpecError) as exc:
        _spec(mine, "keyed", **{"fault.kind": "loe"})
    assert str(exc.value) == ("run 0 (scenario=mine, controller=pid, fault.kind=loe): fault "
                              "Keyed.onsets must be per-joint onset times [s], got "
                              "{'joint 1': 0.1}")  # it was numpy's "ufunc 'isfinite' ..."


def test_a_gain_rule_on_another_robot_that_samples_a_failing_reference_is_refused(mine):
    """On another robot the gain rule samples the reference over its run: a reference that
    gives up after 0.1 s is refused before anything runs, naming the row and the entry (on
    the PUMA no rule samples it, and the run itself meets the error)."""
    _spec(mine, "gives_up")  # the PUMA: accepted
    with pytest.raises(SpecError) as exc:
        _spec(mine, "gives_up", robot="panda-3dof")
    text = str(exc.value)
    assert text.startswith("run 0 (scenario=mine, controller=pid, robot=panda-3dof): "
                           "[scenarios] mine (")
    assert text.endswith("gives_up): ZeroDivisionError: the reference gave up")


# ---- the checks of the spec's values (campaign_values.py, campaign_spec.py)

def test_an_onset_at_the_runs_end_is_refused_naming_the_parameter():
    """Its own check speaks first (the fault's validate would say it too, per joint)."""
    with pytest.raises(SpecError, match=r"fault.onset = 2.0 s lies outside the run "
                                        r"\(duration 2.0 s\)"):
        parse_spec({"options": {"duration": 2.0}, "fixed": {"fault.onset": 2.0}})


def test_joint_0_is_no_joint():
    """Joints count from 1: a 0 would be read as index -1, the last joint."""
    with pytest.raises(SpecError, match=r"fault.joints = \[0\]: must be a joint number or a "
                                        r"list of them, 1 ... 3"):
        parse_spec({"fixed": {"fault.joints": [0]}})


def test_a_normal_draw_of_std_0_is_refused_even_for_one_draw():
    """Its draws would all be the mean (with two or more, the rows repeat and are refused
    as such; with one, nothing else says so)."""
    with pytest.raises(SpecError, match=r"empty range normal \[1.0, 0.0\] \(std must be > 0\)"):
        parse_spec({"campaign": {"draws": 1},
                    "random": {"fault.scale": {"normal": [1.0, 0.0]}}})


def test_a_grid_of_scenarios_counts_the_sum_of_their_argument_grids():
    """test1 (1 run) and mine (1000 argument combinations) are 1001 runs per draw."""
    from puma_ftc.campaign_spec import _check_run_count
    grid, args = {"scenario": ["test1", "mine"]}, {"mine": {"args.mine.x": list(range(1000))}}
    _check_run_count(grid, {}, {}, 999, {}, args)  # 999,999 runs
    with pytest.raises(SpecError, match="more than 1,000,000"):
        _check_run_count(grid, {}, {}, 1000, {}, args)  # 1,001,000


def test_the_default_batch_is_500_runs():
    """campaign.batch's documented default (docs/campaigns.md, --batch's help): 60 rows of
    one batched controller run in one lock-step batch."""
    from puma_ftc.campaign import plan
    spec = parse_spec({"campaign": {"plant": "closed-form"}, "options": {"duration": 0.2},
                       "fixed": {"fault.kind": "none", "scenario": "test2", "noise.q": 1e-5,
                                 "controller": "pid"},
                       "grid": {"seed": {"range": [0, 60, 1]}}})
    assert [(t.kind, len(t.runs)) for t in plan(spec.runs(), spec, 1)] == [("batch", 60)]


def test_faulty_joints_are_sorted_once_each():
    assert parse_spec({"fixed": {"fault.joints": [3, 1, 3]}}).runs()[0].params[
        "fault.joints"] == "1,3"


# ---- the table (campaign_table.py)

SMALL = {"options": {"duration": 0.2},
         "fixed": {"scenario": "test2", "controller": "pid", "fault.kind": "none"}}


def test_read_results_skips_a_torn_last_row(tmp_path):
    """A row being written (or cut off by a crash) is no row: read_results reads the table
    as it is, before a resumed campaign cuts the torn line."""
    from puma_ftc.campaign import RESULTS, read_results, run_campaign
    from puma_ftc.executors import LocalExecutor
    run_campaign(SMALL, tmp_path, LocalExecutor(1), progress=False, plot=False)
    rows = read_results(tmp_path)
    with open(tmp_path / RESULTS, "a") as f:
        f.write("0123456789abcdef,1,te")  # no newline: torn
    assert [r["key"] for r in read_results(tmp_path)] == [r["key"] for r in rows]
    assert len(rows) == 1


# ---- the progress bar (campaign.py) and the figures' numbers (campaign_plot.py)

DIVERGING = {"options": {"duration": 0.2, "max_speed": 2.0},
             "fixed": {"scenario": "test2", "controller": "pid", "fault.kind": "none"},
             "grid": {"dq0": [0.0, 3.0]}}  # the second starts above max_speed


def test_the_progress_bar_counts_the_diverged_runs(tmp_path, terminal):
    """On a terminal one line, redrawn; in a log (a file, a pipe) a line at each tenth, so
    that no \\r leaves every bar behind on one long line."""
    from puma_ftc.campaign import run_campaign
    from puma_ftc.executors import LocalExecutor
    bar = "campaign: 2/2 runs (1 diverged) [####################] 100 % "
    log = io.StringIO()
    run_campaign(DIVERGING, tmp_path / "a", LocalExecutor(1), plot=False, stream=terminal)
    assert "\r" + bar in terminal.getvalue() and terminal.getvalue().count("\n") == 1
    run_campaign(DIVERGING, tmp_path / "b", LocalExecutor(1), plot=False, stream=log)
    lines = log.getvalue().splitlines()
    assert "\r" not in log.getvalue() and log.getvalue().endswith("\n")
    assert [line.split(" [")[0] for line in lines] == [
        "campaign: 0/2 runs", "campaign: 1/2 runs", "campaign: 2/2 runs (1 diverged)"]
    assert lines[-1].startswith(bar)


def test_a_diverged_run_is_an_outcome_of_its_own():
    from puma_ftc.campaign_plot import _outcomes
    rows = [{"controller": "pid", "status": st, "recovery_time_1": t, "recovery_time_2": 0.0,
             "recovery_time_3": 0.0} for st, t in (("ok", 0.4), ("diverged", np.nan))]
    counts, times, healthy = _outcomes(rows)
    assert times == [0.4] and healthy == 0
    assert counts == {"recovered": 1, "never left the band": 0, "never recovered": 0,
                      "diverged": 1}


def test_a_heat_map_cell_holds_the_runs_of_its_y_too():
    import matplotlib

    from puma_ftc.campaign_plot import _heatmaps
    rows = [{"controller": "pid", "fault.scale": 1.0, "fault.onset": onset, "status": "ok",
             "IAE_1": v, "IAE_2": 0.0, "IAE_3": 0.0} for onset, v in ((1.0, 1.0), (2.0, 4.0))]
    fig = _heatmaps(rows, [("pid", None)], "fault.scale", "fault.onset", "IAE")
    assert sorted(t.get_text() for t in fig.axes[0].texts) == ["1", "4"]  # not 2.5 twice
    matplotlib.pyplot.close(fig)


# ---- the rows' scenarios (campaign_build.py)

def test_dq0_is_added_to_the_base_initial_velocity():
    from puma_ftc.campaign_build import build_scenario
    s = build_scenario({"scenario": "test2", "controller": "pid", "dq0": [1.0, 0.0, -2.0]}, 1.0)
    np.testing.assert_array_equal(s.dq0, [1.0, 0.0, -2.0])  # Test 2 starts at rest

