"""--scenario-arg KEY=VALUE: the paper's ambiguities (Eq. (50)'s frequency, Test 2's t_f and
end points) one flag away, and any scenario function's keyword arguments."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from puma_ftc import cli
from puma_ftc.reference import OMEGA_EQ50, OMEGA_EQ50_ALT
from puma_ftc.scenario_args import parse_assignment
from puma_ftc.scenarios import test1, test2
from puma_ftc.trace import Trace


def _ran(tmp_path, *argv) -> tuple[Trace, dict]:
    out = tmp_path / "run"
    assert cli.main(["run", *argv, "--controller", "pid", "--out", str(out)]) == 0
    return Trace.load(out / "trace.npz"), json.loads((out / "metrics.json").read_text())


def test_test1_at_the_other_reading_of_eq50(tmp_path, capsys):
    trace, saved = _ran(tmp_path, "test1-nofault", "--duration", "1",
                        "--scenario-arg", f"omega={OMEGA_EQ50_ALT!r}")
    expected = test1(fault=False, omega=OMEGA_EQ50_ALT, duration=1.0).reference
    wrong = test1(fault=False, omega=OMEGA_EQ50, duration=1.0).reference
    k = [0, 250, 500, 1000]
    np.testing.assert_allclose(trace.q_ref[k], [expected.sample(t)[0] for t in trace.t[k]],
                               rtol=0, atol=1e-12)
    assert not np.allclose(trace.q_ref[k], [wrong.sample(t)[0] for t in trace.t[k]])
    line = f"Scenario built with omega = {OMEGA_EQ50_ALT!r} (set by --scenario-arg)."
    assert line in saved["conditions"] and line in capsys.readouterr().out


def test_test2s_final_time_and_end_points_and_the_report_says_so(tmp_path):
    trace, saved = _ran(tmp_path, "test2-nominal", "--duration", "4", "--scenario-arg", "tf=3",
                        "--scenario-arg", "qf_deg=[30, -40, 35]")
    assert "Scenario built with tf = 3, qf_deg = [30, -40, 35] (set by --scenario-arg)." \
        in saved["conditions"]
    ref = test2(fault=False, payload=False, qf_deg=(30.0, -40.0, 35.0), tf=3.0,
                duration=4.0).reference
    np.testing.assert_allclose(trace.q_ref[-1], np.radians([30.0, -40.0, 35.0]), atol=1e-12)
    np.testing.assert_allclose(trace.q_ref[2000], ref.sample(2.0)[0], atol=1e-12)
    out = tmp_path / "cmp"
    assert cli.main(["compare", "test2-nominal", "--controllers", "pid", "--duration", "4",
                     "--scenario-arg", "tf=3", "--out", str(out), "--no-plot"]) == 0
    assert "Scenario built with tf = 3 (set by --scenario-arg)." in (out / "table.md").read_text()


def test_the_payload_as_a_staircase_the_other_reading_of_figs_3_and_7(tmp_path, capsys):
    trace, saved = _ran(tmp_path, "test1-nofault", "--duration", "2",
                        "--scenario-arg", "payload_steps=4")
    levels = np.linspace(10.0, 2.0, 4)
    np.testing.assert_array_equal(trace.payload, levels[np.minimum(trace.t // 0.5, 3).astype(int)])
    assert test1(payload_steps=0).payload == test1().payload  # the default: the ramp
    for scenario, value, message in (
            ("test1-nominal", "3", "payload_steps shapes the payload, and this scenario has none"),
            ("test2", "1", "payload_steps must be 0 (the ramp) or an integer >= 2"),
            ("test2", "2.5", "--scenario-arg payload_steps = 2.5: must be a whole number")):
        assert cli.main(["run", scenario, "--scenario-arg", f"payload_steps={value}"]) == 2
        assert message in capsys.readouterr().err


def test_another_robots_scenario_and_ones_own_take_their_functions_arguments(tmp_path):
    trace, _ = _ran(tmp_path, "ur5-3dof-nofault", "--duration", "1",
                    "--scenario-arg", "amplitude=0.125")
    span = np.ptp(trace.q_ref, axis=0)
    assert np.all(span <= 2 * 0.125 + 1e-12) and np.all(span > 0.1)  # the sinusoid's, ±A
    out = tmp_path / "cmp"  # compare on another robot too
    assert cli.main(["compare", "ur5-3dof-nofault", "--controllers", "pid", "--duration", "1",
                     "--scenario-arg", "amplitude=0.125", "--traces", "--no-plot",
                     "--out", str(out)]) == 0
    np.testing.assert_array_equal(Trace.load(out / "traces" / "pid.npz").q_ref, trace.q_ref)
    mine = tmp_path / "mine.py"
    mine.write_text("from puma_ftc.scenarios import get_scenario\n"
                    "def moved(duration=2.0, tf=1.0):\n"
                    "    return get_scenario('test2-nominal', duration=duration, tf=tf)\n")
    trace, saved = _ran(tmp_path, f"{mine}:moved", "--scenario-arg", "tf=0.5")
    assert trace.t[-1] == 2.0  # its own default duration, with the argument given
    np.testing.assert_allclose(trace.q_ref[500], trace.q_ref[-1], atol=1e-12)  # there at 0.5 s
    assert not np.allclose(trace.q_ref[400], trace.q_ref[-1])


@pytest.mark.parametrize("argv, message", [
    (["test1", "--scenario-arg", "tf=3"],
     "--scenario-arg tf: test1() takes no argument 'tf' (it takes omega, payload_steps)"),
    (["test1-nofault", "--scenario-arg", "fault=true"], "--scenario-arg fault: fault is not "
     "given this way: the scenario's name sets it (test1, test1-nofault, -nopayload, -nominal)"),
    (["test1", "--scenario-arg", "duration=3"],
     "--scenario-arg duration: duration is not given this way: --duration"),
    (["test1", "--scenario-arg", "omega=1", "--scenario-arg", "omega=2"],
     "--scenario-arg omega: given twice"),
    (["test1", "--scenario-arg", "omega=[1, 2]"],
     "omega must be a finite number [rad/s], got [1, 2] (test1 built with --scenario-arg "
     "omega=[1, 2])"),
    (["test2-nominal", "--scenario-arg", "qf_deg=[30, -40]"],
     "qf_deg needs 3 angles [deg], one per joint, got [30, -40] (test2-nominal built "
     "with --scenario-arg qf_deg=[30, -40])"),
    (["test2", "--scenario-arg", "tf=nan"], "--scenario-arg tf = nan: must be finite"),
    (["test2-nofault", "--scenario-arg", "tf=1.5"], "--scenario-arg tf = 1.5 s: the cycloids "
     "end after the run (1 s), which never reaches q_d(t_f); give --duration 1.5 or more"),
    (["ur5-3dof", "--scenario-arg", "kind=1"],
     "--scenario-arg kind: kind is not given this way: the scenario's name sets it"),
    (["ur5-3dof", "--scenario-arg", "fault_basis='effort'"],
     "--scenario-arg fault_basis: fault_basis is not given this way: its values are words"),
    (["test1", "--scenario-arg", "omega='x'"],
     "--scenario-arg omega = 'x': an argument is a number, a boolean or a list"),
    (["ur5-3dof", "--scenario-arg", "duration=3"],
     "--scenario-arg duration: duration is not given this way: --duration"),
    (["ur5-3dof", "--scenario-arg", "omega=[1, 2, 3]"], "float() argument must be a string "
     "or a real number, not 'list' (ur5-3dof built with --scenario-arg omega=[1, 2, 3])"),
    (["panda-3dof-cycloid-nofault", "--scenario-arg", "omega=1"], "omega is a sinusoid's "
     "frequency; a cycloid has none (its move takes half the duration) "
     "(panda-3dof-cycloid-nofault built with --scenario-arg omega=1)"),
    (["test1", "--scenario-arg", "omega=" + "9" * 400], "--scenario-arg omega = 999"),
    (["test2", "--scenario-arg", "qf_deg=30"], "--scenario-arg qf_deg = 30: its default is a "
     "sequence ((36.0, -40.0, 35.0)): give a list, qf_deg=[...]"),
    (["examples/custom_scenario.py:scenario", "--scenario-arg", "nope=1"],
     "--scenario-arg nope: scenario() takes no argument 'nope' (it takes wobble)"),
    (["examples/custom_scenario.py:scenario", "--scenario-arg", "duration=1"],
     "--scenario-arg duration: duration is not given this way: --duration"),
])
def test_a_bad_scenario_argument_is_refused_before_anything_runs(capsys, monkeypatch, argv,
                                                                 message):
    monkeypatch.chdir(Path(__file__).parents[1])  # examples/
    assert cli.main(["run", *argv, "--duration", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"puma-ftc: error: {message}"), err
    if "omega=999" in message:
        assert err.rstrip().endswith("must be finite")


def test_the_error_names_the_arguments_where_they_made_the_scenario_fail(capsys):
    # the scenario's function failed: named, on the command's every path
    for command in (["run"], ["compare", "--controllers", "pid"]):
        assert cli.main([*command, "ur5-3dof", "--scenario-arg", "amplitude=9"]) == 2
        assert capsys.readouterr().err.startswith(
            "puma-ftc: error: the reference leaves the position limits of joint(s)")
        # (the message's end: read again, whole)
        assert cli.main([*command, "ur5-3dof", "--scenario-arg", "amplitude=9"]) == 2
        assert capsys.readouterr().err.rstrip().endswith(
            "(ur5-3dof built with --scenario-arg amplitude=9)")
    # not where something else failed: the run's length, the controller
    assert cli.main(["run", "test1", "--duration", "2", "--scenario-arg", "omega=5.03"]) == 2
    err = capsys.readouterr().err
    assert "lie outside the run" in err and "built with" not in err
    assert cli.main(["run", "ur5-3dof", "--controller", "nope", "--scenario-arg",
                     "amplitude=0.1"]) == 2
    err = capsys.readouterr().err
    assert "no gain rule for controller 'nope'" in err and "built with" not in err


def test_a_scenario_that_is_no_function_takes_no_arguments(tmp_path, capsys):
    mine = tmp_path / "fixed.py"
    mine.write_text("from puma_ftc.scenarios import get_scenario\n"
                    "fixed = get_scenario('test2-nominal')\n"
                    "def only(tf, /, duration=2.0):\n"
                    "    return get_scenario('test2-nominal', tf=tf, duration=duration)\n")
    assert cli.main(["run", f"{mine}:fixed", "--scenario-arg", "tf=2"]) == 2
    assert "fixed is not a function, so it takes no arguments" in capsys.readouterr().err
    assert cli.main(["run", f"{mine}:only", "--scenario-arg", "tf=2"]) == 2  # positional only
    assert "only() takes no argument 'tf' (it takes none by name)" in capsys.readouterr().err
    example = Path(__file__).parents[1] / "examples" / "custom_scenario.py"
    assert cli.main(["run", f"{example}:scenario", "--scenario-arg", "wobble=[1, 2]"]) == 2
    assert f"scenario '{example}:scenario' with --scenario-arg wobble=[1, 2]: scenario() " \
        "failed: TypeError" in capsys.readouterr().err  # its own error, named


@pytest.mark.parametrize("text, expected", [
    ("omega=5.03", ("omega", 5.03)), (" tf = 4 ", ("tf", 4)), ("on=true", ("on", True)),
    ("qf_deg=[30, -40, 35]", ("qf_deg", [30, -40, 35])), ("s='x'", ("s", "x"))])
def test_key_value_reads_the_value_as_toml(text, expected):
    assert parse_assignment(text) == expected


@pytest.mark.parametrize("text", ["omega", "=5", "1x=2", "a=", "a=b", "a=1\nb=2", "a=[1,"])
def test_what_is_no_key_value_is_refused_by_the_parser(text):
    with pytest.raises(argparse.ArgumentTypeError):
        parse_assignment(text)
    with pytest.raises(argparse.ArgumentTypeError, match="KEY is a Python name: fault_size, "
                       "not fault-size"):
        parse_assignment("fault-size=2")


def test_an_unquoted_list_split_by_the_shell_is_said_to_be(capsys):
    with pytest.raises(SystemExit):
        cli.main(["run", "test2", "--scenario-arg", "qf_deg=[30,", "-40,", "35]"])
    assert "qf_deg=[30,: the shell split the list at its spaces: quote it, " \
        "\"qf_deg=[a, b, c]\", or write it without spaces, qf_deg=[a,b,c]" \
        in capsys.readouterr().err
    with pytest.raises(argparse.ArgumentTypeError, match="the value must be a number"):
        parse_assignment("qf_deg=[30,-40,35")  # a bracket missing: no split by the shell


def test_a_misspelt_scenario_is_offered_the_nearest_name(capsys):
    for wrong, right in (("test1_nofault", "test1-nofault"),
                         ("ur5-3dof-nofalt", "ur5-3dof-nofault")):
        assert cli.main(["run", wrong]) == 2
        assert capsys.readouterr().err.startswith(
            f"puma-ftc: error: unknown scenario {wrong!r} (did you mean {right}?); known:")


def test_a_scenario_says_what_it_is_its_readings_of_the_paper_included():
    from puma_ftc import generic_scenarios
    from puma_ftc.cli_setup import _scenario_line
    from puma_ftc.scenarios import Scenario, get_scenario
    assert test1(omega=OMEGA_EQ50_ALT, fault=False, payload_steps=3).description == (
        "Eq. (50) sinusoids at ω = 5.02655 rad/s = 8π/5, no fault, payload 10 → 2 kg, a "
        "staircase of 3 levels over the run")
    assert test1(omega=1.0).description.startswith("Eq. (50) sinusoids at ω = 1 rad/s, additive "
                                                   "faults of [350, 360, 320] N·m at 12 s")
    assert test1(payload_steps=3).meta["payload_steps"] == 3 and "payload_steps" not in test1().meta
    assert get_scenario("test2-nopayload", tf=4.5, qf_deg=[30, -40.5, 35]).description == (
        "Eq. (51) cycloids to q_d(t_f) = [30, -40.5, 35]° at t_f = 4.5 s, Eq. (52)'s additive "
        "faults of [150, 120, 230] N·m at 2, 2, 3 s, no payload")
    _, ur5 = generic_scenarios.get("ur5-3dof-nominal", duration=4.0)
    assert ur5.description == ("sinusoid around home on ur5-3dof (ω = 1.571 rad/s), no fault, "
                               "no payload")
    _, panda = generic_scenarios.get("panda-3dof-cycloid", duration=3.0)
    assert panda.description == ("cycloid around home on panda-3dof (t_f = 1.5 s), additive "
                                 "faults, payload ramp m_hi → m_hi/5")
    assert _scenario_line(ur5.replace(description="mine.")) == ["Scenario: mine."]
    assert _scenario_line(ur5.replace(description="")) == []


def test_ones_own_scenario_run_longer_says_its_parts_keep_their_times(tmp_path):
    mine = tmp_path / "fixed.py"
    mine.write_text("from puma_ftc.scenarios import test1\n"
                    "def fixed():\n    return test1(fault=False)\n")  # no duration: replaced
    trace, saved = _ran(tmp_path, f"{mine}:fixed", "--duration", "2")
    assert trace.payload[-1] == pytest.approx(10.0 - 8.0 * 2 / 25)  # its 25 s ramp, 2 s in
    assert saved["conditions"][0].endswith(
        "a linear ramp over the run (built for 25 s and run for 2 s: its parts keep their "
        "times).")


def test_tf_at_the_end_of_the_run_is_let_through(tmp_path):
    trace, _ = _ran(tmp_path, "test2-nofault", "--duration", "1.5", "--scenario-arg", "tf=1.5")
    np.testing.assert_allclose(trace.q_ref[-1], np.radians(test2().meta["qf_deg"]), atol=1e-12)


def test_a_misspelt_flag_is_offered_the_nearest_of_the_commands_own(capsys):
    for wrong in ("--scenario_arg", "--scenario-args"):
        with pytest.raises(SystemExit):
            cli.main(["run", "test1", wrong, "omega=5"])
        assert f"unrecognized arguments: {wrong} omega=5 ({wrong}: did you mean " \
            "--scenario-arg?)" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli.main(["run", "test1", "--xyz"])
    assert capsys.readouterr().err.rstrip().endswith("unrecognized arguments: --xyz")
