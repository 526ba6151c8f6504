"""compare() and its report at their edges (each test fails on a mutant of compare or
compare_report that the suite let through, in a mutation audit of 2026-12-18)."""


import numpy as np

from puma_ftc.compare import compare, markdown, notes_text
from puma_ftc.controllers import PID
from puma_ftc.simulate import SimOptions, simulate


def test_one_instance_alone_is_a_list_of_one():
    traces, failures = compare("test2-nofault", PID(), SimOptions(duration=0.05))
    assert list(traces) == ["pid"] and failures == {}


def test_markdown_numbers_the_joints_from_1_and_shows_inf_and_nan_apart():
    tab = {"a": {"IAE": np.array([1.0, 2.0, 3.0]),
                 "recovery_time": np.array([np.inf, np.nan, 0.5])}}
    lines = markdown(tab).splitlines()
    assert [line.split(" | ")[1] for line in lines[2:]] == ["1", "2", "3", "1", "2", "3"]
    assert lines[-3:] == ["| recovery_time [s] | 1 | inf |", "| recovery_time [s] | 2 | - |",
                          "| recovery_time [s] | 3 | 0.5 |"]


def test_notes_text_of_no_notes_is_empty():
    assert notes_text([]) == "" and notes_text(()) == ""
    assert notes_text("one") == "one\n\n" and notes_text(["a", "b"]) == "a\nb\n\n"


def test_compare_on_another_robot_sizes_the_gain_rule_to_the_rate():
    """On another robot each named controller gets the gain rule at options.rate (its kd is
    rho m / dt): compare at 500 Hz runs what generic_scenarios.setup gives at 500 Hz."""
    from puma_ftc import generic_scenarios
    robot, controller, sc = generic_scenarios.setup("ur5-3dof-nofault", "pid", rate=500.0,
                                                    duration=0.2)
    opts = SimOptions(rate=500.0, duration=0.2)
    expected = simulate(robot, controller, sc, opts)
    got = compare(sc, ["pid"], opts, robot=robot)[0]["pid"]
    assert np.array_equal(got.u_cmd, expected.u_cmd)


def test_the_single_run_figures_show_the_proposed_controller(tmp_path):
    """write_report(proposed="pid") draws PID's torques and states (none: no
    adaptive_states.png), not AFT2BC's though it ran; by default AFT2BC's."""
    from puma_ftc.compare import write_report
    traces, _ = compare("test2-nofault", ["aft2bc", "pid"], SimOptions(duration=0.05))
    write_report(tmp_path / "pid", "test2-nofault", traces, {}, proposed="pid")
    assert not (tmp_path / "pid" / "adaptive_states.png").exists()
    write_report(tmp_path / "default", "test2-nofault", traces, {})
    assert (tmp_path / "default" / "adaptive_states.png").is_file()


def test_a_report_of_ones_own_replaces_a_paper_reports_indices_figure(tmp_path):
    """fig11_indices.png is a report's file: a later report without paper figure numbers
    in the same directory removes it (and compare --out checks it is not a directory)."""
    from puma_ftc.compare import report_names, write_report
    assert "fig11_indices.png" in report_names() and "indices.png" in report_names()
    traces, _ = compare("test2-nofault", ["pid"], SimOptions(duration=0.05))
    write_report(tmp_path, "test2-nofault", traces, {})
    assert (tmp_path / "fig11_indices.png").is_file()
    write_report(tmp_path, "mine", traces, {}, paper_figures=False)
    assert (tmp_path / "indices.png").is_file() and not (tmp_path / "fig11_indices.png").exists()


def test_paper_figures_for_a_name_no_test_has_is_refused_before_anything_is_written(tmp_path):
    """It was refused after table.md, table.csv and the traces were written, and the earlier
    report's files were left beside them."""
    import pytest

    from puma_ftc.compare import write_report
    traces, _ = compare("test2-nofault", ["pid"], SimOptions(duration=0.05))
    with pytest.raises(ValueError, match="'min-jerk' is none of the paper's tests"):
        write_report(tmp_path / "x", "min-jerk", traces, {}, paper_figures=True,
                     save_traces=True)
    assert not (tmp_path / "x").exists()


def test_a_report_from_python_says_what_its_runs_ran_under(tmp_path):
    """write_report without notes wrote "# test2: performance indices" and Figures 7-11 for
    a 0.2 s noisy run as for the paper's Test 2 (a user trial): the conditions the traces
    record are written, lines of some runs only with their names; notes=[] writes none,
    as puma-ftc compare gives its own."""
    from types import SimpleNamespace

    from puma_ftc.compare import compare, conditions_of, write_report
    from puma_ftc.simulate import SimOptions
    noisy = SimOptions(duration=0.2, noise_q=1e-4, seed=3, torque_limit=800.0)
    traces = compare("test2-nofault", ["pid", "ctc"], noisy)[0]
    slow = compare("test2-nofault", ["pid"], SimOptions(duration=0.2, rate=500.0,
                                                        torque_limit=(800.0, 900.0, 1e3)))[0]
    expected = ["Duration 0.2 s (the test's: 10 s).",
                "Measurement noise: σ_q = 0.0001 rad, σ_q̇ = 0 rad/s, seed 3.",
                "Actuator saturation: the commanded torque clipped to ±800 N·m, before the "
                "fault; the indices of u are of the commanded torque."]
    assert conditions_of(traces) == expected
    write_report(tmp_path / "a", "test2-nofault", traces, {}, plot=False)
    assert (tmp_path / "a" / "table.md").read_text().startswith(
        "# test2-nofault: performance indices\n\n" + "".join(f"{x}\n" for x in expected) + "\n|")
    assert conditions_of({**traces, "slow": slow["pid"]}) == [
        expected[0], f"pid, ctc: {expected[1]}", f"pid, ctc: {expected[2]}",
        "slow: Controller rate 500 Hz, 1 RK4 step(s) per sample (default 1000 Hz, 1).",
        "slow: Actuator saturation: the commanded torque clipped to ±[800, 900, 1000] N·m, "
        "before the fault; the indices of u are of the commanded torque."]
    default = dict(traces["pid"].meta, duration=10.0, noise_q=0.0, torque_limit=None)
    assert conditions_of({"pid": SimpleNamespace(meta=default)}) == []  # the test as given
    write_report(tmp_path / "b", "test2-nofault", traces, {}, plot=False, notes=[])
    assert (tmp_path / "b" / "table.md").read_text().startswith(
        "# test2-nofault: performance indices\n\n|")
