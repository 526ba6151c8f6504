"""Campaign edges the other campaign tests left open (found by hand-made mutation testing of
the campaign modules): checks no test reached, the bounds of the parameters' checks, the
random draws, the run-count cap, resuming, planning, the table, the figures' numbers and the
parameters' documented defaults."""

import csv

import numpy as np
import pytest

from puma_ftc import campaign
from puma_ftc.campaign import RESULTS, main, read_results, run_campaign
from puma_ftc.campaign_spec import SpecError, _check_run_count, parse_spec
from puma_ftc.campaign_values import MAX_RUNS, distribution
from puma_ftc.executors import LocalExecutor

REFUSED = [
    ({"campaign": {"plant": "closedform"}},
     "campaign.plant = 'closedform': must be one of auto, closed-form, pinocchio"),
    ({"campaign": {"draws": 0}}, "campaign.draws = 0: must be >= 1"),
    ({"campaign": {"batch": 0}}, "campaign.batch = 0: must be >= 1"),
    # draws of nothing: the same row twice
    ({"campaign": {"draws": 2}}, "campaign.draws = 2 but [random] is empty"),
    ({"fixed": {"noise.q": 1e-5}, "grid": {"seed": [2**63]}},
     "seed = 9223372036854775808: must lie in [0, 2**63)"),
    # TOML's true is no number (it ran as draws = 1)
    ({"campaign": {"draws": True}}, "campaign.draws = True: must be int"),
    ({"fixed": {"fault.scale": True}}, "[fixed] fault.scale = True: must be a number"),
    ({"fixed": {"fault.scale": float("inf")}}, "[fixed] fault.scale = inf: must be finite"),
    ({"fixed": {"fault.joints": []}}, "[fixed] fault.joints = []: must be a joint number"),
    ({"grid": {"fault.scale": {"range": [0, 1, 0]}}}, "fault.scale: range step must not be 0"),
    ({"grid": {"fault.scale": 1.0}}, "[grid] fault.scale = 1.0: a grid axis is a list of values"),
    ({"campaign": {"draws": 2},
      "random": {"fault.scale": {"uniform": [0.5, 1.0], "normal": [1.0, 0.1]}}},
     "[random] fault.scale: give exactly one of uniform, normal"),
    ({"campaign": {"draws": 2}, "random": {"fault.scale": {"uniform": [0.5, 1.0],
                                                           "per_joint": True}}},
     "[random] fault.scale: per_joint only applies to q0_offset_deg and dq0"),
    ({"campaign": {"draws": 2}, "random": {"fault.scale": {"uniform": [1.0, 1.0]}}},
     "[random] fault.scale: empty range uniform [1.0, 1.0]"),
    ({"campaign": {"draws": 2}, "random": {"fault.scale": {"loguniform": [0.0, 1.0]}}},
     "[random] fault.scale: empty range loguniform [0.0, 1.0]"),
    # a bound that is no valid value: half the draws would be negative scales
    ({"campaign": {"draws": 2}, "random": {"fault.scale": {"uniform": [-1.0, 1.0]}}},
     "[random] fault.scale = -1.0: must be >= 0"),
    # every choice is checked, not only those drawn (seed 1 draws pid alone)
    ({"campaign": {"draws": 1, "seed": 1},
      "random": {"controller": {"choice": ["pid", "mpc"]}}},
     "[random] controller = 'mpc': must be one of"),
    # from the second pass (test_campaign_edges2.py)
    # sorted and without repeats: [1, 1] and [1] are one row
    ({"grid": {"fault.joints": [[1, 1], [1]]}}, "runs 0 and 1 have the same parameters"),
    # an empty range of integers, a choice of nothing, gains of no controller: SpecErrors
    # (numpy's 'low >= high', max()'s 'empty sequence' and a KeyError were raised instead)
    ({"campaign": {"draws": 1}, "fixed": {"noise.q": 1e-5},
      "random": {"seed": {"integers": [5, 5]}}}, "[random] seed: empty range integers [5, 5]"),
    ({"campaign": {"draws": 1}, "random": {"controller": {"choice": []}}},
     "[random] controller: choice needs a non-empty list"),
    ({"gains": {"nope": {"c1": 1.0}}}, "[gains.nope]: no gains for 'nope'; known: aft2bc"),
]


@pytest.mark.parametrize("spec, message", REFUSED, ids=[m for _, m in REFUSED])
def test_more_bad_specs_are_refused_naming_the_key(spec, message):
    with pytest.raises(SpecError) as exc:
        parse_spec(spec)
    assert message in str(exc.value)


def test_the_bounds_of_the_parameters_checks_are_valid_values():
    """0 for a '>= 0' parameter, 1 for a fraction in [0, 1], 2**63 - 1 for a seed: the
    edges of each check are values a run takes."""
    assert parse_spec({"fixed": {"fault.scale": 0.0}}).runs()[0].params["fault.scale"] == 0.0
    assert parse_spec({"fixed": {"fault.kind": "loe", "fault.kappa": 1.0}}).runs()
    assert parse_spec({"fixed": {"fault.end": float("inf"), "fault.onset": 1.0},
                       "options": {"duration": 2.0}}).runs()  # inf where the parameter allows it
    spec = parse_spec({"fixed": {"noise.q": 1e-5}, "grid": {"seed": [2**63 - 1]}})
    assert spec.runs()[0].params["seed"] == 2**63 - 1
    # integers draws exclude their high bound: [0, 2] draws 0 and 1, both valid fractions
    assert distribution("fault.kappa", {"integers": [0, 2]}).args == (0, 2)


def test_a_range_ends_before_its_stop_and_keeps_the_type_of_its_numbers():
    from puma_ftc.campaign_values import axis_values
    assert axis_values("x", {"range": [0, 10, 3]}, "grid") == [0, 3, 6, 9]  # 9 < 10: kept
    quarters = axis_values("x", {"range": [0, 1, 0.25]}, "grid")
    assert quarters == [0.0, 0.25, 0.5, 0.75] and {type(v) for v in quarters} == {float}


def test_a_per_joint_gain_has_one_key_however_its_numbers_are_written():
    def keys(value):
        return [r.key for r in parse_spec({"gains": {"aft2bc": {"c1": [value]}}}).runs()]
    assert keys([10, 10, 12]) == keys([10.0, 10.0, 12.0])


def test_the_run_count_cap_admits_exactly_its_limit():
    side = int(MAX_RUNS ** 0.5)
    grid = {"fault.onset": list(range(side)), "fault.scale": list(range(side))}
    _check_run_count(grid, {}, {}, 1, {})  # exactly MAX_RUNS runs
    with pytest.raises(SpecError, match="more than 1,000,000"):
        _check_run_count({**grid, "fault.joints": ["1", "2"]}, {}, {}, 1, {})


def test_a_scenario_drawn_at_random_counts_as_its_largest_argument_grid():
    """As a controller drawn at random counts as the one with the most gain combinations."""
    from puma_ftc.campaign_values import Distribution
    scenario = Distribution("scenario", "choice", ("test1", "mine"), False)
    args = {"mine": {"args.mine.x": list(range(1000))}}
    _check_run_count({}, {}, {"scenario": scenario}, 999, {}, args)  # 999,000 runs at most
    with pytest.raises(SpecError, match=r"more than 1,000,000 \(draws: 1001, mine's args"):
        _check_run_count({}, {}, {"scenario": scenario}, 1001, {}, args)


def _draws(value, n=400, name="fault.scale"):
    d = distribution(name, value)
    rng = np.random.default_rng(0)
    return [d.draw(rng) for _ in range(n)]


def test_each_distribution_draws_what_it_names():
    assert set(_draws({"choice": [0.5, 1.0, 2.0]})) == {0.5, 1.0, 2.0}  # the last one too
    assert set(_draws({"integers": [0, 3]})) == {0, 1, 2}  # high excluded
    normal = np.array(_draws({"normal": [10.0, 0.1]}))
    assert abs(normal.mean() - 10.0) < 0.05 and 0.05 < normal.std() < 0.2
    log = np.array(_draws({"loguniform": [1e-3, 1e3]}))
    assert log.min() >= 1e-3 and log.max() < 1e3
    assert 0.1 < np.median(log) < 10.0  # log-uniform: half the draws below 1 (uniform: ~500)


def test_a_grid_axis_of_one_value_is_no_default_heat_map_axis():
    from puma_ftc.campaign_spec import plot_axes
    grid = {"fault.onset": [5.0], "fault.scale": [1.0, 2.0]}
    assert plot_axes(grid, {}) == ("fault.scale", None)


# ---- resuming, planning, the table (campaign.py, campaign_table.py)

DIVERGING = {"options": {"duration": 0.2, "max_speed": 2.0},
             "fixed": {"scenario": "test2", "controller": "pid", "fault.kind": "none"},
             "grid": {"dq0": [0.0, 3.0]}}  # the second starts above max_speed


def test_a_diverged_row_is_done_and_is_not_run_again(tmp_path):
    first = run_campaign(DIVERGING, tmp_path, LocalExecutor(1), progress=False, plot=False)
    assert [r["status"] for r in first.rows] == ["ok", "diverged"]
    rows = read_results(tmp_path, DIVERGING)
    assert rows[0]["message"] == "" and "simulation diverged at t = 0.0010 s" in rows[1]["message"]
    again = run_campaign(DIVERGING, tmp_path, LocalExecutor(1), progress=False, plot=False)
    assert (again.ran, again.skipped) == (0, 2)
    assert len(read_results(tmp_path)) == 2


def test_a_torn_first_row_is_no_row_so_other_options_start_afresh(tmp_path):
    """A first run killed while it wrote its first row leaves the header and part of a
    line: no row ran under the old conditions, so nothing would mix."""
    small = {"options": {"duration": 0.2},
             "fixed": {"scenario": "test2", "controller": "pid", "fault.kind": "none"}}
    run_campaign(small, tmp_path, LocalExecutor(1), progress=False, plot=False)
    header = (tmp_path / RESULTS).read_text().splitlines()[0]
    (tmp_path / RESULTS).write_text(header + "\n0123456789abcdef,0,te")  # no newline: torn
    other = {**small, "options": {"duration": 0.3}}
    res = run_campaign(other, tmp_path, LocalExecutor(1), progress=False, plot=False)
    assert (res.ran, res.skipped) == (1, 0)
    assert len(read_results(tmp_path)) == 1


def _pid_seeds(n, plant="closed-form"):
    return parse_spec({"campaign": {"plant": plant}, "options": {"duration": 0.2},
                       "fixed": {"fault.kind": "none", "scenario": "test2", "noise.q": 1e-5,
                                 "controller": "pid"},
                       "grid": {"seed": {"range": [0, n, 1]}}})


def test_a_lock_step_batch_holds_at_most_batch_runs():
    """--batch (plan's batch) caps every batch, and overrides campaign.batch."""
    spec = _pid_seeds(5)
    tasks = campaign.plan(spec.runs(), spec, 2, batch=2)
    assert {t.kind for t in tasks} == {"batch"}
    assert sorted(len(t.runs) for t in tasks) == [1, 2, 2]


def test_a_closed_form_spec_runs_its_unbatched_controllers_on_the_closed_form(tmp_path):
    spec = parse_spec({"campaign": {"plant": "closed-form"}, "options": {"duration": 0.2},
                       "fixed": {"fault.kind": "none", "scenario": "test2", "controller": "ctc"}})
    assert [(t.kind, t.plant) for t in campaign.plan(spec.runs(), spec, 2)] == \
        [("single", "closed-form")]
    res = run_campaign(spec, tmp_path, LocalExecutor(1), progress=False, plot=False)
    assert [r["plant"] for r in res.rows] == ["closed-form"]


def test_read_results_with_a_spec_gives_that_spec_s_rows_alone(tmp_path):
    both = {"options": {"duration": 0.2}, "fixed": {"scenario": "test2", "fault.kind": "none"},
            "grid": {"controller": ["pid", "aft2bc"]}}
    run_campaign(both, tmp_path, LocalExecutor(1), progress=False, plot=False)
    narrower = {**both, "grid": {"controller": ["aft2bc"]}}
    rows = read_results(tmp_path, narrower)
    assert [(r["run"], r["controller"]) for r in rows] == [(0, "aft2bc")]
    assert len(read_results(tmp_path)) == 2


def test_faulty_joints_read_back_as_the_row_held_them(tmp_path):
    spec = {"options": {"duration": 0.2},
            "fixed": {"scenario": "test2", "controller": "pid", "fault.onset": 0.1},
            "grid": {"fault.joints": [[1, 3], 2]}}
    run_campaign(spec, tmp_path, LocalExecutor(1), progress=False, plot=False)
    assert [r["fault.joints"] for r in read_results(tmp_path, spec)] == ["1,3", "2"]


def test_rows_appended_to_a_table_follow_its_column_order(tmp_path):
    """A table whose columns are this spec's in another order (axes reordered): new rows
    are written in the file's order, under its header."""
    from puma_ftc.campaign_table import ResultsFile
    path = tmp_path / RESULTS
    ResultsFile(path, ["key", "a", "b"])
    table = ResultsFile(path, ["key", "b", "a"])
    table.append([{"key": "k1", "a": 1.5, "b": "x"}])
    with open(path, newline="") as f:
        assert list(csv.DictReader(f)) == [{"key": "k1", "a": "1.5", "b": "x"}]


def test_a_cell_with_a_newline_stays_on_its_row_s_line(tmp_path):
    """One line per row: a torn last line is found by its missing newline, and a table
    whose first row's message had a newline would read as torn."""
    from puma_ftc.campaign_table import ResultsFile
    path = tmp_path / RESULTS
    table = ResultsFile(path, ["key", "message"])
    table.append([{"key": "k1", "message": "first line\nsecond line"}, {"key": "k2"}])
    lines = path.read_text().splitlines()
    assert lines == ["key,message", "k1,first line second line", "k2,"]


def test_the_command_reports_a_campaign_already_running_in_out(tmp_path, capsys, hold_lock):
    spec = tmp_path / "spec.toml"
    spec.write_text('[options]\nduration = 0.2\n[fixed]\nscenario = "test2"\n'
                    'controller = "pid"\n"fault.kind" = "none"\n')
    out = tmp_path / "out"
    out.mkdir()
    hold_lock(out / ".lock")
    assert main([str(spec), "--out", str(out), "--workers", "1", "--quiet"]) == 2
    assert f"puma-ftc campaign: error: another campaign is running in {out}" in \
        capsys.readouterr().err
    assert not (out / RESULTS).exists()


# ---- the figures' numbers (campaign_plot.py)

def test_a_heat_map_cell_leaves_out_its_diverged_runs():
    """A run that diverged is counted in its cell, not averaged in (its numbers stop at the
    divergence)."""
    import matplotlib
    from puma_ftc.campaign_plot import _heatmaps
    rows = [{"controller": "pid", "fault.scale": 1.0, "status": st, "IAE_1": v, "IAE_2": 0.0,
             "IAE_3": 0.0} for st, v in (("ok", 1.0), ("diverged", 5.0))]
    fig = _heatmaps(rows, [("pid", None)], "fault.scale", None, "IAE")
    assert [t.get_text() for t in fig.axes[0].texts] == ["1\n1 div."]
    matplotlib.pyplot.close(fig)


def test_a_run_that_never_left_the_band_is_no_recovery():
    from puma_ftc.campaign_plot import _outcomes
    rows = [{"controller": "pid", "status": "ok", "recovery_time_1": t, "recovery_time_2": 0.0,
             "recovery_time_3": 0.0} for t in (0.0, 0.4)]
    counts, times, healthy = _outcomes(rows)
    assert times == [0.4] and healthy == 0
    assert counts == {"recovered": 1, "never left the band": 1, "never recovered": 0,
                      "diverged": 0}


def test_the_figures_draw_this_spec_s_rows_not_the_table_s_others(tmp_path):
    """A narrower spec on the table of a wider one: its figures are of its rows (here one
    run without a fault: nothing to draw), not of the diverged row it does not ask for."""
    wide = run_campaign(DIVERGING, tmp_path, LocalExecutor(1), progress=False)
    assert [p.name for p in wide.figures] == ["recovery_time.png"]  # the divergence
    narrower = {**DIVERGING, "grid": {"dq0": [0.0]}}
    res = run_campaign(narrower, tmp_path, LocalExecutor(1), progress=False)
    assert (res.ran, res.skipped, res.figures) == (0, 1, [])
    assert not (tmp_path / "recovery_time.png").exists()


def test_a_pinocchio_spec_runs_every_row_singly_on_pinocchio():
    spec = _pid_seeds(3, plant="pinocchio")
    assert sorted((t.kind, t.plant, len(t.runs)) for t in campaign.plan(spec.runs(), spec, 2)) \
        == [("single", "pinocchio", 1)] * 3


def test_a_lock_step_batch_holds_rows_of_one_gain_set(tmp_path):
    """A batch runs one controller (its first row's gains): rows of other gains run apart,
    each with its own."""
    spec = parse_spec({"campaign": {"plant": "closed-form"}, "options": {"duration": 0.3},
                       "fixed": {"controller": "aft2bc", "scenario": "test2", "fault.onset": 0.1},
                       "gains": {"aft2bc": {"c2": [300.0, 900.0]}}})
    tasks = campaign.plan(spec.runs(), spec, 1)
    assert [(t.kind, len(t.runs)) for t in tasks] == [("batch", 1), ("batch", 1)]
    run_campaign(spec, tmp_path, LocalExecutor(1), progress=False, plot=False)
    rows = read_results(tmp_path, spec)
    assert [r["gains.aft2bc.c2"] for r in rows] == [300.0, 900.0]
    assert rows[0]["IAE_1"] != rows[1]["IAE_1"]


def test_a_refused_spec_leaves_conditions_json_as_it_was(tmp_path):
    """A table of the header alone (a first run interrupted) and a spec of other columns
    and other [options]: refused for its columns, and conditions.json still records the
    first spec's conditions."""
    small = {"options": {"duration": 0.2},
             "fixed": {"scenario": "test2", "controller": "pid", "fault.kind": "none"}}
    run_campaign(small, tmp_path, LocalExecutor(1), progress=False, plot=False)
    header = (tmp_path / RESULTS).read_text().splitlines()[0]
    (tmp_path / RESULTS).write_text(header + "\n")
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    other = {"options": {"duration": 0.3},
             "fixed": {**small["fixed"], "noise.q": 1e-5}}
    with pytest.raises(SpecError, match="other columns than this spec"):
        run_campaign(other, tmp_path, LocalExecutor(1), progress=False, plot=False)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_groups_of_equal_cost_are_not_split_past_the_fair_share():
    """Two lock-step groups of the same cost on two workers: one batch each (splitting
    them would add a lock-step batch's fixed cost per step and gain nothing)."""
    spec = parse_spec({"campaign": {"plant": "closed-form"}, "options": {"duration": 0.2},
                       "fixed": {"fault.kind": "none", "scenario": "test2", "noise.q": 1e-5},
                       "grid": {"controller": ["pid", "aft2bc"], "seed": {"range": [0, 5, 1]}}})
    tasks = campaign.plan(spec.runs(), spec, 2)
    assert sorted((t.kind, len(t.runs)) for t in tasks) == [("batch", 5), ("batch", 5)]


def test_a_payload_profile_s_parameters_are_used_by_its_rows():
    from puma_ftc.campaign_build import build_scenario
    spec = parse_spec({"options": {"duration": 1.0},
                       "fixed": {"fault.kind": "none", "payload.profile": "constant",
                                 "payload.mass": 4.0}})
    (run,) = spec.runs()
    assert build_scenario(run.params, 1.0).payload(0.5) == 4.0
    spec = parse_spec({"options": {"duration": 1.0},
                       "fixed": {"fault.kind": "none", "payload.profile": "ramp",
                                 "payload.start": 6.0, "payload.end": 1.0}})
    (run,) = spec.runs()
    ramp = build_scenario(run.params, 1.0).payload
    assert (ramp(0.0), ramp(0.5), ramp(1.0)) == (6.0, 3.5, 1.0)


# ---- the parameters' defaults and meaning (campaign_build.py, docs/campaigns.md's table)

def test_a_row_s_unset_parameters_take_the_defaults_of_the_docs_table():
    from puma_ftc.campaign_build import build_scenario, sim_options
    row = {"scenario": "test2", "controller": "pid"}

    def fault(kind):
        return build_scenario({**row, "fault.kind": kind}, 3.5).fault
    assert list(fault("loe").kappa) == [0.5] * 3
    assert list(fault("intermittent").period) == [1.0] * 3
    assert list(fault("intermittent").duty) == [0.5] * 3
    assert list(fault("drift").rate) == [100.0] * 3 and list(fault("drift").limit) == [np.inf] * 3
    constant = build_scenario({**row, "payload.profile": "constant"}, 3.5).payload
    ramp = build_scenario({**row, "payload.profile": "ramp"}, 3.5).payload
    assert (constant(0.0), ramp(0.0), ramp(3.5)) == (5.0, 10.0, 2.0)
    assert sim_options({**row, "noise.q": 1e-4}, {}).seed == 0  # simulate's own default


def test_model_errors_are_used_by_every_controller_on_another_robot():
    """There the gain rule sizes the gains from the nominal model, model-free or not."""
    from puma_ftc.campaign_controllers import build_controller
    spec = parse_spec({"options": {"duration": 1.0},
                       "fixed": {"robot": "ur5-3dof", "controller": "pid", "fault.kind": "none",
                                 "model.scale": 0.9}})
    (row,) = [r.params for r in spec.runs()]
    assert row["model.scale"] == 0.9
    exact = {k: v for k, v in row.items() if k != "model.scale"}
    wrong, right = build_controller(row).gains, build_controller(exact).gains
    assert np.all(np.asarray(wrong.kp) < np.asarray(right.kp))  # sized for a lighter arm


def test_campaign_seed_seeds_numpy_s_default_generator_draw_after_draw():
    """The draws of a spec are numpy's default_rng(campaign.seed), one draw after the
    other: a table resumes only if they stay so."""
    spec = parse_spec({"campaign": {"seed": 7, "draws": 3},
                       "random": {"fault.scale": {"uniform": [0.5, 1.5]}}})
    rng = np.random.default_rng(7)
    assert [r.params["fault.scale"] for r in spec.runs()] == \
        [float(rng.uniform(0.5, 1.5)) for _ in range(3)]


def test_heat_map_levels_of_whole_numbers_are_sorted_too():
    """read_results gives seeds (and int arguments of one's own) back as ints, which the
    levels left in their order of appearance: an x axis 7, 3, 5."""
    from puma_ftc.campaign_plot import _levels
    rows = [{"seed": s} for s in (7, 3, 5, 3)] + [{"seed": ""}]
    assert _levels(rows, "seed") == [3, 5, 7, ""]
    mixed = [{"x": v} for v in (2.5, "b", 1, None, False)]  # a bool is no number here
    assert _levels(mixed, "x") == [1, 2.5, "b", False, None]
