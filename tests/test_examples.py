"""The example scripts run as documented."""

import runpy
from pathlib import Path

import numpy as np

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _load(name):
    return runpy.run_path(str(EXAMPLES / name), run_name="example")


def test_custom_controller_example_runs_against_aft2bc(tmp_path):
    results = _load("custom_controller.py")["main"](["--scenario", "test2", "--out", str(tmp_path)])
    assert set(results) == {"pd+bias", "aft2bc"}
    for m in results.values():
        assert np.all(m["IAE"] < 0.05)
    header = next(line for line in (tmp_path / "table.md").read_text().splitlines()
                  if line.startswith("| index"))
    assert header == "| index | joint | pd+bias | aft2bc |"  # proposed: first, as compare's
    assert (tmp_path / "diagnostics.png").is_file() and not (tmp_path / "adaptive_states.png").exists()


def test_custom_controller_example_refuses_a_fault_outside_a_short_run(capsys):
    import pytest
    with pytest.raises(SystemExit):  # a raw traceback from inside compare before
        _load("custom_controller.py")["main"](["--duration", "2"])
    assert "lie outside the run [0, 2.0) s; a shorter run without the fault: test1-nofault" \
        in capsys.readouterr().err


def test_the_examples_refuse_bad_arguments_as_the_cli_does(capsys):
    """Raw tracebacks before (a fault after a short run, a misspelt scenario or controller),
    and --duration 0 silently ran the whole scenario."""
    import pytest
    for script, argv, message in (
            ("compare_controllers.py", ["--duration", "5"],
             "a shorter run without the fault: test1-nofault"),
            ("compare_controllers.py", ["--scenario", "tset1"], "unknown scenario 'tset1'"),
            ("compare_controllers.py", ["--controllers", "pid,foo"],
             "unknown controller(s) ['foo']; known: aft2bc"),
            ("compare_controllers.py", ["--scenario", "test1-nofault", "--duration", "0"],
             "duration must be a positive number of seconds, got 0.0"),
            ("custom_controller.py", ["--scenario", "tset1"], "unknown scenario 'tset1'"),
            ("custom_controller.py", ["--duration", "0"], "duration must be a positive number"),
            ("custom_scenario.py", ["--duration", "2"], "--duration must be more than 3 s"),
            ("custom_scenario.py", ["--duration", "0"], "--duration must be more than 3 s"),
            ("custom_scenario.py", ["--duration", "inf"], "--duration must be more than 3 s"),
            ("compare_controllers.py", ["--scenario", "test1-nofault", "--duration", "1e300"],
             "more than 2**53"),
            ("custom_controller.py", ["--scenario", "test1-nofault", "--duration", "1e300"],
             "more than 2**53")):
        with pytest.raises(SystemExit):
            _load(script)["main"](argv)
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err, (script, argv, err)


def test_compare_takes_controller_instances_beside_names():
    import pytest

    from puma_ftc.compare import compare
    from puma_ftc.controllers import PID, make_controller
    from puma_ftc.simulate import SimOptions
    opts = SimOptions(duration=0.3)
    mine = PID()
    mine.name = "my-pid"
    traces, _ = compare("test2-nofault", [mine, "pid"], opts)
    assert list(traces) == ["my-pid", "pid"]
    assert np.array_equal(traces["my-pid"].u_cmd, traces["pid"].u_cmd)  # same default gains
    class Blowup(PID):
        name = "blowup"

        def step(self, t, q, dq, qd, dqd, ddqd):
            return super().step(t, q, dq, qd, dqd, ddqd) * (np.inf if t > 0.1 else 1.0)
    traces, failures = compare("test2-nofault", ["pid", Blowup()], opts)
    assert list(traces) == ["pid"] and "'blowup' returned a non-finite torque" in failures["blowup"]
    with pytest.raises(ValueError, match=r"name\(s\) \['pid'\] given twice"):
        compare("test2-nofault", [make_controller("pid"), "pid"], opts)
    with pytest.raises(ValueError, match="which this comparison does not run by name"):
        compare("test2-nofault", [mine], opts, gains={"my-pid": {"kp": 1.0}})
    from puma_ftc.robot import load_puma, with_model_error
    ctc = make_controller("ctc", load_puma())  # an instance: the exact model, not `nominal`
    ctc.name = "my-ctc"
    with pytest.warns(UserWarning, match=r"\['my-ctc'\] keep the model they were built with"):
        compare("test2-nofault", [ctc, "ctc"], opts, nominal=with_model_error(load_puma(), 0.8, 0))


def test_compare_example_writes_the_report(tmp_path):
    traces = _load("compare_controllers.py")["main"](
        ["--scenario", "test2", "--controllers", "pid,aft2bc", "--duration", "4", "--out", str(tmp_path)])
    assert (tmp_path / "table.md").is_file() and (tmp_path / "fig08_tracking.png").is_file()
    pay = traces["pid"].payload  # the ramp spans the shorter run, as with `puma-ftc compare`
    assert traces["pid"].t[-1] == 4.0 and pay[0] == 10.0 and pay[-1] == 2.0


def test_examples_have_docstrings_and_main():
    for path in EXAMPLES.glob("*.py"):
        text = path.read_text()
        assert text.startswith('"""'), path
        assert 'if __name__ == "__main__":' in text, path


def test_every_shipped_gain_set_builds_its_controllers():
    from puma_ftc.compare import load_gains
    from puma_ftc.controllers import make_controller
    from puma_ftc.robot import load_puma
    files = sorted((EXAMPLES / "gains").glob("*.toml"))
    assert [f.name for f in files] == ["fast_reference_tv5e4.toml", "model_error.toml",
                                       "model_error_no_armature.toml",
                                       "no_initial_bound.toml", "noise_tv1e5.toml",
                                       "noise_tv1e6.toml", "noise_tv3e5.toml", "on_test2.toml"]
    for path in files:
        gains = load_gains(path)
        # The model-error sets re-tune only the model-based rivals (the others need no model).
        expected = ({"asofntsm"} if path.name.startswith("model_error")
                    else {"aft2bc", "asofntsm", "pid", "smc", "rfntsm"})
        assert expected <= set(gains), path
        for name, table in gains.items():
            c = make_controller(name, load_puma(), table)
            for field, value in table.items():
                assert getattr(c.gains, field) == value, (path.name, name, field)


def test_custom_scenario_example_runs_its_own_reference_fault_and_payload(tmp_path):
    mod = _load("custom_scenario.py")
    sc = mod["scenario"]()
    np.testing.assert_array_equal(sc.fault.onsets, [np.inf, 3.0, np.inf])
    assert (sc.payload(0.5), sc.payload(3.0), sc.payload(7.0)) == (0.0, 5.0, 0.0)
    results = mod["main"](["--out", str(tmp_path)])
    assert set(results) == {"aft2bc", "pid", "asofntsm"}
    for m in results.values():  # the fault is joint 2's alone, so are the fault metrics
        assert np.isnan(m["IAE_after_fault"][[0, 2]]).all() and m["IAE_after_fault"][1] > 0
    assert (tmp_path / "errors.png").stat().st_size > 10_000
