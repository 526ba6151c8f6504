"""The command line at its edges: what `run`, `compare`, `play` and their argument types do
that no other test pinned (each test here fails on a mutant of cli, cli_commands,
cli_util or cli_playback that the suite let through, in a mutation audit of 2026-12-18)."""

import argparse
import csv
import json
import math
import re
import sys

import numpy as np
import pytest

from puma_ftc import cli
from puma_ftc.cli_playback import check_playback
from puma_ftc.cli_util import (_nonnegative_float, _nonnegative_int, _port, _positive_float,
                               _positive_int, _write_json)
from puma_ftc.controllers import make_controller
from puma_ftc.robot import load_puma
from puma_ftc.scenarios import get_scenario
from puma_ftc.simulate import SimOptions, simulate
from puma_ftc.trace import Trace


def test_run_seed_reaches_the_noise(tmp_path):
    """--seed seeds the measurement noise of the run (it was only printed in the notes)."""
    out = tmp_path / "s"
    assert cli.main(["run", "test2-nofault", "--controller", "pid", "--duration", "0.1",
                     "--noise-q", "1e-3", "--seed", "3", "--out", str(out)]) == 0
    tr = Trace.load(out)
    assert tr.meta["seed"] == 3
    sc = get_scenario("test2-nofault", duration=0.1)
    same = simulate(load_puma(), make_controller("pid"), sc,
                    SimOptions(duration=0.1, noise_q=1e-3, seed=3))
    other = simulate(load_puma(), make_controller("pid"), sc,
                     SimOptions(duration=0.1, noise_q=1e-3, seed=0))
    assert np.array_equal(tr.u_cmd, same.u_cmd) and not np.array_equal(tr.u_cmd, other.u_cmd)


def test_run_prints_the_applied_torque_where_saturation_bites(tmp_path, capsys):
    """The "max |u| applied" line is of u_applied, not u_cmd: with a limit that bites they
    differ (at --torque-limit 150 on 0.2 s of test2-nofault they did not)."""
    out = tmp_path / "sat"
    assert cli.main(["run", "test2-nofault", "--controller", "pid", "--duration", "0.2",
                     "--torque-limit", "5", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    tr = Trace.load(out)
    cmd = np.abs(tr.u_cmd).max(axis=0)
    assert np.all(cmd > 5.0)  # it bit on every joint
    line = [s for s in printed.splitlines() if s.startswith("max |u| applied")][0]
    assert line == "max |u| applied (saturated, then the fault) [N·m]: 5, 5, 5"


def test_compare_traces_refuses_a_file_named_traces_before_it_runs(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "traces").write_text("mine")
    assert cli.main(["compare", "test1-nofault", "--controllers", "pid", "--duration", "0.1",
                     "--traces", "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert "traces is a file, where --traces writes a directory" in captured.err
    assert captured.out == "" and (out / "traces").read_text() == "mine"
    assert not (out / "table.md").exists()


OWN_SCENARIO = '''
from puma_ftc.scenarios import test1

def named_test2():
    return test1(fault=False, duration=1.0).replace(name="test2")
'''


def test_an_own_scenario_titles_its_report_and_run_notes_by_its_name_and_duration(tmp_path):
    """compare FILE.py:NAME titles table.md by the scenario's name (not the spec) and gives
    no paper figure numbers even to one called test2; the conditions give its duration."""
    (tmp_path / "mine.py").write_text(OWN_SCENARIO)
    spec = f"{tmp_path / 'mine.py'}:named_test2"
    report = tmp_path / "t2"
    assert cli.main(["compare", spec, "--controllers", "pid", "--duration", "0.3",
                     "--out", str(report)]) == 0
    text = (report / "table.md").read_text()
    assert text.startswith("# test2: performance indices\n")
    assert not list(report.glob("fig*")) and (report / "indices.png").is_file()
    run = tmp_path / "run"
    assert cli.main(["run", spec, "--controller", "pid", "--duration", "0.3",
                     "--out", str(run)]) == 0
    conditions = json.loads((run / "metrics.json").read_text())["conditions"]
    assert conditions[1:] == ["Duration 0.3 s (set by --duration).",
                              f"Scenario of one's own: test2 (`{spec}`), 0.3 s."]
    assert conditions[0].startswith("Scenario: Eq. (50) sinusoids")  # its description


def test_compare_on_another_robot_gives_the_model_error_to_its_controllers(tmp_path):
    """--model-scale on another robot's scenario reaches the nominal model of the gains
    rule and the model-based controllers: the numbers are compare()'s with that nominal."""
    from puma_ftc import generic_scenarios, robots
    from puma_ftc.compare import compare, table
    from puma_ftc.robot import with_model_error

    out = tmp_path / "ur5"
    assert cli.main(["compare", "ur5-3dof-nofault", "--controllers", "ctc", "--duration", "0.2",
                     "--model-scale", "1.5", "--out", str(out), "--no-plot"]) == 0
    with open(out / "table.csv", newline="") as f:
        iae = [float(r["value"]) for r in csv.DictReader(f) if r["index"] == "IAE"]
    robot, sc = generic_scenarios.get("ur5-3dof-nofault", duration=0.2)
    opts = SimOptions(duration=0.2)
    wrong = with_model_error(robots.load("ur5-3dof"), 1.5, 1.0)
    expected = table(compare(sc, ["ctc"], opts, nominal=wrong, robot=robot)[0])["ctc"]["IAE"]
    exact = table(compare(sc, ["ctc"], opts, robot=robot)[0])["ctc"]["IAE"]
    assert iae == list(expected) and iae != list(exact)


def test_run_notes_a_rate_alone_and_defaults_to_pid(tmp_path):
    """A --rate that is not the default is a condition even with the default substeps (the
    line was tested only with both changed); without --controller a run is PID's."""
    out = tmp_path / "r"
    assert cli.main(["run", "test2-nofault", "--duration", "0.2", "--rate", "500",
                     "--out", str(out)]) == 0
    saved = json.loads((out / "metrics.json").read_text())
    assert saved["conditions"] == [
        "Scenario: Eq. (51) cycloids to q_d(t_f) = [36, -40, 35]° at t_f = 5 s, no fault, "
        "payload 10 → 2 kg, a linear ramp over the run.",
        "Controller rate 500 Hz, 1 RK4 step(s) per sample (default 1000 Hz, 1).",
        "Duration 0.2 s (set by --duration)."]
    assert saved["meta"]["controller"] == "pid" and saved["meta"]["rate"] == 500.0
    assert cli.main(["run", "test2-nofault", "--duration", "0.2", "--substeps", "2",
                     "--out", str(out)]) == 0
    assert json.loads((out / "metrics.json").read_text())["conditions"][1] == (
        "Controller rate 1000 Hz, 2 RK4 step(s) per sample (default 1000 Hz, 1).")


def test_check_dynamics_default_tolerance_is_1e_10(capsys):
    assert cli.main(["check-dynamics", "-n", "20"]) == 0
    assert "OK: Pinocchio equals the corrected closed form to 1e-10" in capsys.readouterr().out
    args = cli.build_parser().parse_args(["check-dynamics"])
    assert args.tol == 1e-10 and args.n == 1000 and args.seed == 0


def test_argument_types_at_their_boundaries():
    assert _nonnegative_int("0") == 0 and _positive_int("1") == 1
    assert _nonnegative_float("0") == 0.0 and _positive_float("1e-300") == 1e-300
    assert _port("0") == 0 and _port("65535") == 65535
    for fn, text in ((_nonnegative_int, "-1"), (_positive_int, "0"), (_positive_float, "0"),
                     (_positive_float, "inf"), (_positive_float, "nan"),
                     (_nonnegative_float, "-1e-300"), (_nonnegative_float, "inf"),
                     (_port, "-1"), (_port, "65536")):
        with pytest.raises(argparse.ArgumentTypeError):
            fn(text)


def test_an_infinite_duration_or_rate_is_refused_by_argparse(capsys):
    for flag in ("--duration", "--rate", "--torque-limit"):
        with pytest.raises(SystemExit):
            cli.main(["run", "test1-nofault", flag, "inf"])
        assert f"argument {flag}: must be a positive number, got inf" in capsys.readouterr().err


def test_seed_zero_is_a_seed(tmp_path, capsys):
    """--seed 0 is a valid seed (the documented default), not refused as non-positive."""
    assert cli.main(["run", "test2-nofault", "--duration", "0.1", "--noise-q", "1e-4",
                     "--seed", "0"]) == 0
    assert "seed 0." in capsys.readouterr().out


def test_write_json_writes_non_finite_numpy_scalars_as_strings(tmp_path):
    """A non-finite number anywhere, numpy's float32 too (not a float subclass), is the
    string "inf"/"-inf"/"nan": strict JSON, as the docstring promises."""
    path = tmp_path / "x.json"
    _write_json(path, {"a": np.float32("inf"), "b": [np.float32("-inf"), np.float16("nan")],
                       "c": np.float32(0.5), "d": math.inf})
    text = path.read_text()
    assert json.loads(text) == {"a": "inf", "b": ["-inf", "nan"], "c": 0.5, "d": "inf"}


def _args(**kw):
    return argparse.Namespace(**{"html": None, "port": None, "open": False, "speed": None, **kw})


@pytest.mark.parametrize("name", ["run.html", "run.htm", "RUN.HTML", "Run.Htm"])
def test_html_takes_either_suffix_in_any_case(tmp_path, name):
    args = _args(html=str(tmp_path / name), speed=2.0)
    check_playback(args, live=False)
    assert args.speed == 2.0
    with pytest.raises(ValueError, match="name an .html file"):
        check_playback(_args(html=str(tmp_path / "run.html.npz")), live=False)


def test_run_refuses_a_bad_speed_before_it_simulates(tmp_path, capsys):
    from puma_ftc import cli
    html = tmp_path / "a.html"
    assert cli.main(["run", "test2-nofault", "--duration", "0.1", "--html", str(html),
                     "--speed", "1e-320"]) == 2
    captured = capsys.readouterr()
    assert "speed must be a number in" in captured.err
    assert captured.out == "" and not html.exists()  # refused before the run, not after


def test_play_html_is_written_at_the_speed_asked(tmp_path, monkeypatch):
    """`play DIR --html P --speed 2` hands speed 2 to export_html (it was tested only for
    `run --html`, in a browser)."""
    from puma_ftc import cli, playback_html
    from puma_ftc.controllers import PID
    from puma_ftc.robot import load_puma
    from puma_ftc.scenarios import get_scenario
    from puma_ftc.simulate import SimOptions, simulate

    tr = simulate(load_puma(), PID(), get_scenario("test2-nofault"), SimOptions(duration=0.05))
    tr.save(tmp_path / "run" / "trace.npz")
    calls = []
    monkeypatch.setattr(playback_html, "export_html",
                        lambda trace, path, robot=None, speed=1.0, **kw: calls.append(speed) or path)
    assert cli.main(["play", str(tmp_path / "run"), "--html", str(tmp_path / "p.html"),
                     "--speed", "2"]) == 0
    assert cli.main(["play", str(tmp_path / "run"), "--html", str(tmp_path / "p.html")]) == 0
    assert calls == [2.0, 1.0]


def test_a_seed_that_is_no_number_is_named_as_such(capsys):
    """argparse named the function: "invalid _nonnegative_int value: 'abc'"."""
    with pytest.raises(SystemExit):
        cli.main(["run", "test1", "--seed", "abc"])
    assert "argument --seed: must be a non-negative integer, got 'abc'" in capsys.readouterr().err


_FAILING = '''
import numpy as np
from puma_ftc.controllers.base import Controller


class Refuses(Controller):
    name = "refuses"

    def step(self, t, q, dq, qd, dqd, ddqd):
        if t > 0.05:
            raise ValueError("my own check failed")
        return np.zeros(3)


class Divides(Controller):
    name = "divides"

    def step(self, t, q, dq, qd, dqd, ddqd):
        return 1 // 0 if t > 0.05 else np.zeros(3)


class WrongShape(Controller):
    name = "wrong-shape"

    def step(self, t, q, dq, qd, dqd, ddqd):
        return np.zeros(2)
'''


def test_an_error_raised_in_code_of_ones_own_says_where_and_when(tmp_path, capsys):
    """A ValueError raised in a controller of one's own was one line with neither file nor
    time: it names the line of the file and the sample; exception notes are printed."""
    mine = tmp_path / "mine.py"
    mine.write_text(_FAILING)
    assert cli.main(["run", "test1-nofault", "--controller", f"{mine}:Refuses",
                     "--duration", "0.2"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[-2:] == [f"puma-ftc: error: my own check failed (at {mine}:11, in step)",
                        "  (raised at t = 0.0510 s of the run of controller 'refuses')"]
    assert cli.main(["compare", "test1-nofault", "--add", f"{mine}:Refuses", "--controllers",
                     "pid", "--duration", "0.2", "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[-3:] == [f"puma-ftc: error: my own check failed (at {mine}:11, in step)",
                        "  (raised at t = 0.0510 s of the run of controller 'refuses')",
                        "  (compare: while running controller 'refuses'; run to the end: pid; "
                        "diverged: none)"]
    with pytest.raises(ZeroDivisionError) as info:  # another error: its traceback
        cli.main(["run", "test1-nofault", "--controller", f"{mine}:Divides",
                  "--duration", "0.2"])
    assert info.value.__notes__ == ["(raised at t = 0.0510 s of the run of controller "
                                    "'divides')"]


def test_puma_ftcs_own_checks_are_not_given_a_place_or_a_second_time(tmp_path, capsys):
    mine = tmp_path / "mine.py"
    mine.write_text(_FAILING)
    assert cli.main(["run", "test1-nofault", "--controller", f"{mine}:WrongShape",
                     "--duration", "0.2"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[-1].startswith("puma-ftc: error: controller 'wrong-shape' returned")
    assert "(at " not in err[-1] and "t = 0.0000 s" in err[-1]
    with pytest.raises(ValueError) as info:
        simulate(load_puma(), make_controller("pid"),
                 get_scenario("test1-nofault", duration=0.1).replace(q0=np.full(3, np.nan)))
    assert not getattr(info.value, "__notes__", [])


def test_compare_controllers_may_name_a_controller_of_add_which_runs_once(tmp_path):
    out = tmp_path / "c"
    assert cli.main(["compare", "test1-nofault", "--add",
                     "examples/custom_controller.py:PDPlusAdaptiveBias", "--controllers",
                     "pd+bias,pid", "--duration", "0.1", "--out", str(out), "--no-plot"]) == 0
    header = (out / "table.md").read_text().split("| index | joint |")[1].splitlines()[0]
    assert header == " pid | pd+bias |"
    assert cli.main(["compare", "test1-nofault", "--add",
                     "examples/custom_controller.py:PDPlusAdaptiveBias", "--controllers",
                     "pd+bias", "--duration", "0.1", "--out", str(out), "--no-plot"]) == 0
    header = (out / "table.md").read_text().split("| index | joint |")[1].splitlines()[0]
    assert header == " pd+bias |"


def test_a_reader_that_has_gone_loses_the_output_not_the_files(tmp_path):
    """`puma-ftc compare ... | head -1`: the print past the reader's end raised
    BrokenPipeError, and the command stopped with the runs done and nothing written."""
    import os
    import subprocess
    import sys

    read, write = os.pipe()
    os.close(read)  # every write to the pipe fails at once (python -u: at the first print)
    out = tmp_path / "c"
    try:
        done = subprocess.run(
            [sys.executable, "-u", "-m", "puma_ftc.cli", "compare", "test1-nofault",
             "--controllers", "pid", "--duration", "0.1", "--out", str(out), "--no-plot"],
            stdout=write, stderr=subprocess.PIPE, text=True, timeout=120)
    finally:
        os.close(write)
    assert (done.returncode, done.stderr) == (0, "")
    assert (out / "table.md").is_file() and (out / "table.csv").is_file()


def test_a_file_without_its_name_is_answered_with_what_it_holds(capsys):
    """`--controller FILE.py` (no :NAME) was an "unknown controller" among the built-ins,
    and a scenario's FILE.py an unknown scenario: both name the file's candidates, but not
    its `main`, which the examples' is: their command line (a user trial, below)."""
    for argv, expected in (
            (["run", "test1-nofault", "--controller", "examples/custom_controller.py"],
             "--controller 'examples/custom_controller.py': give FILE.py:NAME, NAME one of the "
             "file's controllers and functions: PDPlusAdaptiveBias"),
            (["compare", "test1-nofault", "--add", "examples/custom_controller.py"],
             "--add 'examples/custom_controller.py': give FILE.py:NAME, NAME one of the file's "
             "controllers and functions: PDPlusAdaptiveBias"),
            (["run", "examples/custom_scenario.py"],
             "scenario 'examples/custom_scenario.py': give FILE.py:NAME, NAME one of the "
             "file's scenarios and functions: scenario"),
            (["run", "test1-nofault", "--controller", "nofile.py"],
             "--controller 'nofile.py': give FILE.py:NAME, e.g. "
             "examples/custom_controller.py:PDPlusAdaptiveBias")):
        assert cli.main([*argv, "--duration", "0.1"]) == 2
        assert capsys.readouterr().err == f"puma-ftc: error: {expected}\n"


_NO_DERIVATIVES = '''
from dataclasses import dataclass

import numpy as np

from puma_ftc.scenarios import get_scenario


@dataclass(frozen=True)
class Still:
    n: int = 3

    def sample(self, t):
        return np.full(3, 0.1 * np.sin(t)), np.zeros(3), np.zeros(3)


def scenario(duration=1.0):
    return get_scenario("test1-nofault", duration=duration).replace(
        reference=Still(), name="still", q0=np.zeros(3))
'''


def test_a_reference_of_ones_own_whose_derivatives_are_wrong_is_warned_of(tmp_path, capsys):
    """It ran silently, with a normal table; it still runs (a step may be deliberate)."""
    mine = tmp_path / "still.py"
    mine.write_text(_NO_DERIVATIVES)
    out = tmp_path / "run"
    assert cli.main(["run", f"{mine}:scenario", "--controller", "pid", "--duration", "0.2",
                     "--out", str(out)]) == 0
    warning = ("its reference fails puma_ftc.reference.check: dq_d at t = 1e-05 s is not the "
               "derivative: [0. 0. 0.] against [0.1 0.1 0.1] by central differences; it ran "
               "as given.")
    assert capsys.readouterr().err.splitlines()[0] == f"puma-ftc: warning: {warning}"
    conditions = json.loads((out / "metrics.json").read_text())["conditions"]
    assert conditions[-1] == f"Warning: {warning}"
    assert cli.main(["run", "examples/custom_scenario.py:scenario", "--controller", "pid",
                     "--duration", "3.5"]) == 0
    assert "warning" not in capsys.readouterr().err  # a reference that passes


def test_run_gains_replaces_the_controllers_gains_from_its_table(tmp_path, capsys):
    """run --gains (compare had it alone): the controller's table of the file."""
    from puma_ftc import generic_scenarios

    gains = tmp_path / "g.toml"
    gains.write_text("[pid]\nkp = 4000.0\n\n[aft2bc]\nc2 = 200.0\n")
    out = tmp_path / "r"
    assert cli.main(["run", "test1-nofault", "--controller", "pid", "--gains", str(gains),
                     "--duration", "0.2", "--out", str(out)]) == 0
    sc = get_scenario("test1-nofault", duration=0.2)
    same = simulate(load_puma(), make_controller("pid", gains={"kp": 4000.0}), sc)
    default = simulate(load_puma(), make_controller("pid"), sc)
    tr = Trace.load(out)
    assert np.array_equal(tr.u_cmd, same.u_cmd) and not np.array_equal(tr.u_cmd, default.u_cmd)
    assert f"Gains replaced from `{gains}`." in tr.meta["conditions"]
    assert cli.main(["run", "ur5-3dof", "--controller", "pid", "--gains", str(gains),
                     "--duration", "0.2", "--out", str(out)]) == 0
    robot, controller, scenario = generic_scenarios.setup("ur5-3dof", "pid", duration=0.2,
                                                          gains={"kp": 4000.0})
    assert controller.gains.kp == 4000.0  # the gain reached the controller the rule built
    ruled = generic_scenarios.setup("ur5-3dof", "pid", duration=0.2)
    got = Trace.load(out).u_cmd
    assert np.array_equal(got, simulate(robot, controller, scenario).u_cmd)
    assert not np.array_equal(got, simulate(*ruled).u_cmd)
    capsys.readouterr()
    for controller, message in (
            ("smc", f"--gains {gains}: no [smc] table (it holds [pid], [aft2bc])"),
            ("examples/custom_controller.py:PDPlusAdaptiveBias",
             "--gains replaces a built-in controller's gains; "
             "examples/custom_controller.py:PDPlusAdaptiveBias is one of your own")):
        assert cli.main(["run", "test1-nofault", "--controller", controller, "--gains",
                         str(gains), "--duration", "0.2"]) == 2
        assert message in capsys.readouterr().err


def test_the_version_is_the_packages(capsys):
    import importlib.metadata

    import puma_ftc
    with pytest.raises(SystemExit) as info:
        cli.main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out == f"puma-ftc {puma_ftc.__version__}\n"
    assert puma_ftc.__version__ == importlib.metadata.version("puma-ftc")  # pyproject's


def test_python_m_puma_ftc_is_the_command(tmp_path):
    """``python -m puma_ftc`` (no __main__ before: 'No module named puma_ftc.__main__')."""
    import subprocess
    import sys

    import puma_ftc
    done = subprocess.run([sys.executable, "-m", "puma_ftc", "--version"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=60)
    assert (done.returncode, done.stdout) == (0, f"puma-ftc {puma_ftc.__version__}\n")
    done = subprocess.run([sys.executable, "-m", "puma_ftc", "run", "nope"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and done.stderr.startswith("puma-ftc: error: unknown scenario")


def test_check_dynamics_aligns_its_numbers_under_the_longest_quantity():
    """The payload row's long name pushed its number out of the column."""
    from puma_ftc.checks import format_report

    lines = format_report({"a:short": 1.0, "b:a much longer quantity name": 2e-15}, 5, 0
                          ).splitlines()
    rows = lines[2:]
    assert {len(r) for r in rows} == {len(rows[1])} == {len("b: a much longer quantity name")
                                                       + 15}
    assert lines[4].endswith("     1.000e+00") and lines[5].endswith("     2.000e-15")


def test_code_of_ones_own_may_replace_stdout_during_a_command(tmp_path):
    """main flushed whatever sys.stdout was at its end: a controller file that silenced
    output (sys.stdout = None) crashed it after the run."""
    import subprocess
    import sys

    mine = tmp_path / "quiet.py"
    mine.write_text("import sys\nfrom puma_ftc.controllers import PID\n\n\n"
                    "def quiet():\n    sys.stdout = None\n    return PID()\n")
    done = subprocess.run([sys.executable, "-m", "puma_ftc.cli", "run", "test1-nofault",
                           "--controller", f"{mine}:quiet", "--duration", "0.1"],
                          capture_output=True, text=True, timeout=120)
    assert (done.returncode, done.stderr) == (0, "")


def test_the_place_of_an_error_is_in_ones_own_code_wherever_that_lies(tmp_path, monkeypatch):
    """A project whose folder is the venv's prefix (python -m venv .) was taken for an
    installed library: only the libraries' folders are left out, not whole prefixes."""
    import sys

    from puma_ftc.cli import _where
    mine = tmp_path / "mine.py"
    mine.write_text("def fail():\n    raise ValueError('mine')\n")
    monkeypatch.setattr(sys, "prefix", str(tmp_path))
    monkeypatch.setattr(sys, "exec_prefix", str(tmp_path))
    scope = {}
    exec(compile(mine.read_text(), str(mine), "exec"), scope)
    with pytest.raises(ValueError) as info:
        scope["fail"]()
    assert _where(info.value) == f" (at {mine}:2, in fail)"
    with pytest.raises(ValueError) as info:
        np.zeros(2) + np.zeros(3)  # raised in C: the innermost Python frame is this one
    assert _where(info.value) == f" (at {__file__}:{info.tb.tb_lineno}, in " \
        "test_the_place_of_an_error_is_in_ones_own_code_wherever_that_lies)"


def test_a_flag_of_another_command_is_named_with_its_command(capsys):
    """`run test1 --no-plot` printed the top level's usage and "unrecognized arguments"
    alone: now run's usage, and that the flag is compare's and campaign's (a user trial)."""
    for argv, expected in (
            (["run", "test1", "--no-plot"], "puma-ftc run: error: unrecognized arguments: "
             "--no-plot (--no-plot is an option of compare, campaign, not of run: run writes "
             "figures only with --figures)"),
            (["compare", "test2", "--figures", "--bogus=3"], "puma-ftc compare: error: "
             "unrecognized arguments: --figures --bogus=3 (--figures is an option of run, not "
             "of compare: compare writes its figures unless --no-plot)"),
            (["play", "x", "--no-plot"], "puma-ftc play: error: unrecognized arguments: "
             "--no-plot (--no-plot is an option of compare, campaign, not of play)"),
            (["compare", "test2", "--bogus"], "puma-ftc compare: error: unrecognized "
             "arguments: --bogus"),
            (["run", "test2", "--", "--out", "x"], "puma-ftc run: error: unrecognized "
             "arguments: --out x"),  # after --, not a flag: no word on other commands
            (["run", "test1", "--no-plot=1"], "puma-ftc run: error: unrecognized arguments: "
             "--no-plot=1 (--no-plot is an option of compare, campaign, not of run: run "
             "writes figures only with --figures)"),
            (["run", "test1", "--controllers", "pid"], "puma-ftc run: error: unrecognized "
             "arguments: --controllers pid (--controllers is an option of compare, not of "
             "run: run takes one --controller)")):
        with pytest.raises(SystemExit) as exit_:
            cli.main(argv)
        assert exit_.value.code == 2
        err = capsys.readouterr().err.splitlines()
        assert err[0].startswith(f"usage: puma-ftc {argv[0]} ") and err[-1] == expected, argv
    with pytest.raises(SystemExit):  # before the command: the top level's, not run's
        cli.main(["--bogus", "run", "test1"])
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("usage: puma-ftc [-h]") and \
        err[-1] == "puma-ftc: error: unrecognized arguments: --bogus"


def test_run_prints_its_indices_in_the_order_of_compares_table(capsys):
    from puma_ftc.compare import TABLE_ROWS
    assert cli.main(["run", "test2", "--controller", "pid", "--duration", "3.5"]) == 0
    rows = [line.split(" [")[0].strip("| ") for line in capsys.readouterr().out.splitlines()
            if line.startswith("| ") and not line.startswith("| index")]
    assert rows == list(TABLE_ROWS)


def test_a_warning_while_a_progress_line_is_up_is_a_line_of_its_own(monkeypatch, terminal):
    """It was printed on compare's (or a run's, a campaign's) progress line, after its text
    (the command's warnings are formatted by cli._format_warning, written by Python)."""
    from puma_ftc.campaign import _Progress
    from puma_ftc.cli_util import CompareProgress, ProgressBar
    monkeypatch.setattr(sys, "stderr", terminal)

    def warned():
        return cli._format_warning("w", UserWarning, "file.py", 1)

    bar = CompareProgress("test1")
    bar("pid", 0, 2)
    assert warned() == "\r" + " " * len("test1: pid (1/2), 0 s") + "\rpuma-ftc: warning: w\n"
    bar(None, 2, 2)
    assert warned() == "puma-ftc: warning: w\n"  # no line up: nothing to clear
    run = ProgressBar(delay=0.0)
    run(1, 4)
    width = len(f"[{'#' * 7:<30}]  25.0 %    0.0 s, ETA 0 s")
    assert warned() == "\r" + " " * width + "\rpuma-ftc: warning: w\n"
    run(4, 4)
    assert warned() == "puma-ftc: warning: w\n"
    runs = _Progress("c", 2, 0, terminal, True)
    runs.update(1, 0)
    assert warned() == "\r" + " " * len("c: 1/2 runs [##########          ]  50 % 0 s, ETA 0 s") \
        + "\rpuma-ftc: warning: w\n"
    runs.close()
    assert warned() == "puma-ftc: warning: w\n"


def test_a_campaign_s_last_line_leaves_no_tail_of_the_one_before(terminal):
    """Its last line (no ETA) is shorter than the one before: the ETA's end was left on it."""
    from puma_ftc.campaign import _Progress
    runs = _Progress("c", 2, 0, terminal, True)
    runs.update(1, 0)
    runs.update(1, 0)
    last = terminal.getvalue().split("\r")[-1]
    assert re.fullmatch(r"c: 2/2 runs \[#{20}\] 100 % 0 s +", last), last
    assert len(last) == len(terminal.getvalue().split("\r")[-2])


def test_a_closed_or_plain_stream_is_no_terminal(terminal):
    import io

    from puma_ftc.cli_util import is_terminal
    closed = io.StringIO()
    closed.close()  # isatty() raises ValueError on it
    assert is_terminal(terminal) and not is_terminal(io.StringIO()) and not is_terminal(closed)
    assert not is_terminal(object())  # no isatty at all


def test_traces_and_no_plot_without_out_name_traces_first(capsys):
    """The checks' order of _compare_checks: --traces before --no-plot, both before any run."""
    assert cli.main(["compare", "test2", "--traces", "--no-plot"]) == 2
    assert capsys.readouterr().err == ("puma-ftc: error: --traces writes into the --out "
                                       "directory: give --out DIR\n")


@pytest.mark.parametrize("argv, what", [
    (["run", "examples/custom_scenario.py:main"], "scenario 'examples/custom_scenario.py:main'"
     ": main() exited (SystemExit 2) instead of returning a Scenario"),
    (["run", "test1-nofault", "--controller", "examples/custom_controller.py:main"],
     "--controller 'examples/custom_controller.py:main': main() exited (SystemExit 2) "
     "instead of returning a Controller")])
def test_a_files_command_line_given_as_its_scenario_or_controller_is_named(argv, what,
                                                                           capsys, monkeypatch):
    """The examples' main() parsed puma-ftc's own arguments and exited with its usage line,
    "__main__.py: error: unrecognized arguments: run ...", as the command's last word."""
    argv = [*argv, "--duration", "0.1"]
    monkeypatch.setattr(sys, "argv", ["puma-ftc", *argv])  # what main() parses, as from a shell
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.endswith(f"puma-ftc: error: {what}: is it the file's command line?\n")


@pytest.mark.parametrize("argv", [
    ["run", "ur5-3dof", "--controller", "aft2bc"], ["compare", "panda-3dof"],
    ["run", "ur5-3dof", "--controller", "examples/custom_controller.py:PDPlusAdaptiveBias"]])
def test_an_armature_scale_where_the_model_has_none_is_refused(argv, capsys):
    """The notes said the nominal model's armature was scaled, and the run was the
    unscaled one's to the bit (a user trial): only the PUMA's preset has an armature."""
    assert cli.main([*argv, "--armature-scale", "0.5", "--model-scale", "0.9",
                     "--duration", "0.1"]) == 2
    assert capsys.readouterr().err.startswith(
        "puma-ftc: error: --armature-scale: the ")
    assert cli.main(["run", "test1-nofault", "--controller", "ctc", "--armature-scale", "0.5",
                     "--duration", "0.1"]) == 0
