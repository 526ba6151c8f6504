"""`puma-ftc compare`: every controller on Test 1 and Test 2, Table 1 and the figures."""

import csv
import json
import re
from pathlib import Path

import numpy as np
import pytest
from matplotlib import image as mpimg

from puma_ftc import _manifest, cli, metrics
from puma_ftc.compare import TABLE_ROWS, compare, load_gains, markdown, table, write_report
from puma_ftc.controllers import CONTROLLERS, PID, make_controller
from puma_ftc.robot import load_puma, with_model_error
from puma_ftc.scenarios import get_scenario
from puma_ftc.simulate import SimOptions, simulate


@pytest.fixture(scope="module")
def report(compare_report):
    """``puma-ftc compare test1|test2 --out DIR --traces`` (tests/conftest.py)."""
    return compare_report


@pytest.mark.parametrize("name, figures", [("test1", (3, 4, 5, 6)), ("test2", (7, 8, 9, 10))])
def test_compare_writes_table_and_all_figures(report, name, figures):
    d = report[name]
    names = [f"fig{figures[0]:02d}_payload.png", f"fig{figures[1]:02d}_tracking.png",
             f"fig{figures[2]:02d}_errors.png", f"fig{figures[3]:02d}_torques.png",
             "fig11_indices.png", "adaptive_states.png"]
    for png in names:
        img = mpimg.imread(d / png)
        assert img.shape[0] > 200 and img.shape[1] > 400
        assert img[..., :3].std() > 0.05  # not a blank canvas
    text = (d / "table.md").read_text()
    for c in CONTROLLERS:
        assert c in text
    with open(d / "table.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(CONTROLLERS) * len(TABLE_ROWS) * 3
    assert {r["status"] for r in rows} == {"ok"}
    assert {r["unit"] for r in rows if r["index"] == "IAE"} == {"rad·s"}
    assert sorted(p.name for p in (d / "traces").iterdir()) == sorted(f"{c}.npz" for c in CONTROLLERS)


@pytest.mark.parametrize("name", ["aft2bc", "smc"])
def test_saved_traces_are_the_runs(default_runs, name):
    """What --traces saved is the run itself (the other test modules check these files):
    a fresh run of a model-free and a model-based controller on Test 2, to the bit."""
    fresh = simulate(load_puma(), make_controller(name, load_puma()), get_scenario("test2"))
    # as Trace.save stores it, with the conditions compare adds (the scenario's line here)
    line = f"Scenario: {get_scenario('test2').description}."
    fresh.meta = json.loads(json.dumps({**fresh.meta, "conditions": [line]}))
    assert default_runs[name, "test2"] == fresh


def test_a_saved_trace_plays(report, tmp_path):
    """`play D/traces/NAME.npz --html` gives the scene `run --html` gives for that run: the
    same commands and sizes (meshcat's random object UUIDs are the only difference)."""
    a, b = tmp_path / "run.html", tmp_path / "play.html"
    assert cli.main(["run", "test2", "--controller", "aft2bc", "--html", str(a)]) == 0
    assert cli.main(["play", str(report["test2"] / "traces" / "aft2bc.npz"), "--html", str(b)]) == 0
    a, b = a.read_text(), b.read_text()
    assert len(a) > 100_000 and len(a) == len(b) and a.count("data:") == b.count("data:")


def test_no_plot_writes_the_tables_and_traces_only(tmp_path, capsys):
    """--no-plot (write_report(plot=False)): table.md, table.csv and, with --traces, the
    traces; an earlier report's figures in --out go with its other files. Without --out
    there is nothing to leave out: an error, as for --traces."""
    out = tmp_path / "out"
    args = ["compare", "test2-nofault", "--controllers", "pid,aft2bc", "--duration", "0.1",
            "--out", str(out)]
    assert cli.main(args) == 0
    assert len(list(out.glob("*.png"))) == 6  # the five figures and AFT2BC's ε̂
    capsys.readouterr()
    assert cli.main(args + ["--no-plot", "--traces"]) == 0
    assert capsys.readouterr().out.endswith(  # the earlier report's figures: said, and gone
        f"wrote 4 files to {out}; removed 6 files of the earlier one there (adaptive_states.png, "
        "fig07_payload.png, fig08_tracking.png, fig09_errors.png, fig10_torques.png, "
        "fig11_indices.png)\n")
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*")) == [
        ".puma-ftc-files.json", "table.csv", "table.md", "traces", "traces/aft2bc.npz",
        "traces/pid.npz"]
    traces = compare("test2-nofault", ["pid"], SimOptions(duration=0.1))[0]
    assert [p.name for p in write_report(tmp_path / "api", "test2-nofault", traces, {},
                                         plot=False)] == ["table.md", "table.csv"]
    assert cli.main(args[:-2] + ["--no-plot"]) == 2
    assert capsys.readouterr().err == ("puma-ftc: error: --no-plot skips the figures of the "
                                       "--out directory: give --out DIR (without it only the "
                                       "table is printed)\n")


def test_a_folder_without_an_earlier_report_or_run_keeps_every_file_of_ones_own(tmp_path):
    """compare --out and run --out removed files by name alone: one's own errors.png,
    payload.png or trace.csv in a fresh folder went, though no report or run had been
    written there."""
    mine = {"errors.png": "mine", "diagnostics.png": "mine", "payload.png": "mine",
            "trace.csv": "mine", "traces/pid.npz": "mine"}
    (tmp_path / "t").mkdir()  # another tool's metrics.json is not an earlier run's
    (tmp_path / "t" / "metrics.json").write_text('{"accuracy": 0.9}')
    for command, out in (("compare", tmp_path / "c"), ("run", tmp_path / "r"),
                         ("run", tmp_path / "t")):
        for name, text in mine.items():
            (out / name).parent.mkdir(parents=True, exist_ok=True)
            (out / name).write_text(text)
        args = ["--controllers" if command == "compare" else "--controller", "pid"]
        assert cli.main([command, "test2-nofault", *args, "--duration", "0.1", "--no-plot"
                         if command == "compare" else "--csv", "--out", str(out)]) == 0
        kept = {n: (out / n).read_text() for n in mine if (out / n).is_file()}
        rewritten = {"trace.csv"} if command == "run" else set()
        assert kept.keys() == mine.keys(), command
        assert {n for n, text in kept.items() if text != "mine"} == rewritten, command
    # an earlier report there, with its list of files: one's own errors.png is not in it
    again = ["compare", "test2-nofault", "--controllers", "pid", "--duration", "0.1",
             "--no-plot", "--out", str(tmp_path / "c")]
    assert cli.main(again) == 0
    assert (tmp_path / "c" / "errors.png").read_text() == "mine"
    # without the list (an older report), a report's names are the report's files
    (tmp_path / "c" / _manifest.NAME).unlink()
    assert cli.main(again) == 0
    assert not (tmp_path / "c" / "errors.png").exists()


def test_saved_traces_need_an_out_directory_and_plain_names(tmp_path, capsys):
    assert cli.main(["compare", "test1-nofault", "--controllers", "pid", "--duration", "0.1",
                     "--traces"]) == 2
    assert "--traces writes into the --out directory" in capsys.readouterr().err
    traces = compare("test1-nofault", ["pid"], SimOptions(duration=0.1))[0]
    for bad in ("../pid", ".pid", "a/b", ""):
        with pytest.raises(ValueError, match="cannot name a trace file"):
            write_report(tmp_path / "r", "test1-nofault", {bad: traces["pid"]}, {},
                         save_traces=True)
        assert not (tmp_path / "r").exists()  # refused before anything is written
    with pytest.raises(ValueError, match=r"\['pid', 'PID'\] differ only in case"):
        write_report(tmp_path / "r", "test1-nofault", {"pid": traces["pid"], "PID": traces["pid"]},
                     {}, save_traces=True)
    assert not (tmp_path / "r").exists()
    paths = write_report(tmp_path / "r", "test1-nofault", {"pid-2.b": traces["pid"]}, {},
                         save_traces=True, plot=False)
    assert tmp_path / "r" / "traces" / "pid-2.b.npz" in paths


def test_one_recovery_band_for_every_controller(tmp_path):
    """By default each run recovers into a band of its own pre-fault error: with the fault
    at 0.8 s that window holds Test 1's initial error, a band of ~0.6 rad and a recovery
    of 0 s though the error grows 35-fold. band= gives every controller the same band."""
    from puma_ftc import faults
    scenario = get_scenario("test1").replace(fault=faults.Additive([350.0, 360.0, 320.0], 0.8,
                                                                   n=3))
    traces, _ = compare(scenario, ["aft2bc"], SimOptions(duration=1.5))
    own = table(traces)["aft2bc"]
    assert np.all(own["band"] > 0.5) and np.all(own["recovery_time"] == 0.0)
    assert np.all(own["post_fault_peak"] > 5e-3)
    common = table(traces, band=1e-3)["aft2bc"]
    assert np.all(common["band"] == 1e-3) and np.all(common["recovery_time"] > 0.05)
    paths = write_report(tmp_path, "test1", traces, {}, band=1e-3, plot=False)
    text = (tmp_path / "table.md").read_text()
    assert "| band [rad] | 1 | 0.001 |" in text and tmp_path / "table.csv" in paths


def test_compare_rejects_unknown_controllers():
    with pytest.raises(ValueError, match="unknown controller"):
        compare("test1", ["aft2bc", "lqg"])


def test_a_proposed_controller_must_be_among_those_given(tmp_path, monkeypatch):
    """compare(proposed="foo") and write_report(proposed="foo") silently showed another."""
    import puma_ftc.compare as cmp
    ran, real = [], cmp.simulate
    monkeypatch.setattr(cmp, "simulate", lambda *a, **k: ran.append(a[1].name) or real(*a, **k))
    with pytest.raises(ValueError, match=r"proposed controller 'foo' is not among those "
                                         r"given \(pid, smc\)"):
        compare("test2-nofault", ["pid", "smc"], proposed="foo")
    assert ran == []
    opts = SimOptions(duration=0.05)
    traces, _ = compare("test2-nofault", ["pid", "smc"], opts, proposed="smc")
    assert ran == ["smc", "pid"] and list(traces) == ["smc", "pid"]  # the proposed first
    ran.clear()
    traces, _ = compare("test2-nofault", ["pid", "aft2bc"], opts)
    assert ran == ["aft2bc", "pid"]  # by default AFT2BC, if it runs
    with pytest.raises(ValueError, match="proposed controller 'foo'"):
        write_report(tmp_path / "r", "test2-nofault", traces, {}, proposed="foo")
    assert not (tmp_path / "r").exists()
    # a proposed controller that diverged: the figures show the first trace
    write_report(tmp_path / "r", "test2-nofault", {"pid": traces["pid"]},
                 {"aft2bc": "diverged"}, proposed="aft2bc")
    assert (tmp_path / "r" / "fig10_torques.png").is_file()


@pytest.fixture(scope="module")
def tables(report):
    """{test: {controller: {index: per-joint array}}} read back from the CLI's table.csv."""
    out = {}
    for name, d in report.items():
        rows = {}
        with open(d / "table.csv") as f:
            for r in csv.DictReader(f):
                rows.setdefault(r["controller"], {}).setdefault(r["index"], []).append(float(r["value"]))
        out[name] = {c: {k: np.array(v) for k, v in m.items()} for c, m in rows.items()}
    return out


def test_measured_ranking_against_the_papers_claim(tables):
    """The paper claims AFT2BC has the lowest IAE. With every controller tuned by the same
    protocol (benchmarks/tune_controllers.py), measured IAE per joint [rad·s]:

    Test 1  aft2bc 0.0321 0.0314 0.0320 | pid 0.0385 0.0520 0.0401 | smc 0.0391 0.0509 0.0255
            rfntsm 0.0489 0.0656 0.0277 | asofntsm 0.0238 0.0287 0.0092
    Test 2  aft2bc 0.00046 0.00061 0.00087 | pid 0.0035 0.0064 0.0070
            smc 0.0047 0.0050 0.0073 | rfntsm 0.0047 0.0051 0.0074 | asofntsm 0.00010 0.00013 0.00012

    So the claim holds against PID and the model-based computed torque and backstepping
    (every joint, both tests), against SMC and RFNTSM on Test 2 and on joints 1-2 of Test 1,
    and does not hold against the adaptive second-order FNTSM (docs/reproduction.md).
    """
    for name in ("test1", "test2"):
        iae = {c: m["IAE"] for c, m in tables[name].items()}
        for rival in ("pid", "ctc", "backstepping"):
            assert np.all(iae["aft2bc"] < iae[rival]), (name, rival)
        assert np.all(iae["asofntsm"] < iae["aft2bc"]), name
    t1 = {c: m["IAE"] for c, m in tables["test1"].items()}
    t2 = {c: m["IAE"] for c, m in tables["test2"].items()}
    for rival in ("smc", "rfntsm"):
        assert np.all(t2["aft2bc"] < t2[rival]), rival
        assert np.all(t1["aft2bc"][:2] < t1[rival][:2]) and t1["aft2bc"][2] > t1[rival][2], rival


def test_ranking_after_the_fault(tables):
    """The IAE from the fault onset on [rad·s], per joint (the initial-error transient,
    92-95 % of AFT2BC's Test 1 IAE per joint, excluded):

    Test 1  aft2bc 0.00140 0.00184 0.00125 | pid 0.0079 0.0122 0.0099
            smc 0.0179 0.0193 0.0166 | rfntsm 0.0175 0.0188 0.0161 | asofntsm 1.0e-4 1.3e-4 0.9e-4
    Test 2  aft2bc 0.00045 0.00053 0.00074 | pid 0.0034 0.0055 0.0055
            smc 0.0047 0.0049 0.0069 | rfntsm 0.0047 0.0047 0.0067 | asofntsm 0.9e-4 1.0e-4 0.5e-4

    In faulty operation AFT2BC is 5.6-13x better than PID and the first-order sliding modes
    on every joint of both tests, and 4.8-14x worse than the adaptive second-order FNTSM.
    """
    for name in ("test1", "test2"):
        after = {c: m["IAE_after_fault"] for c, m in tables[name].items()}
        for rival in ("pid", "smc", "rfntsm", "ctc", "backstepping"):
            assert np.all(after["aft2bc"] < 0.25 * after[rival]), (name, rival)
        assert np.all(after["asofntsm"] < 0.25 * after["aft2bc"]), name


def test_test2_ranking_over_the_cycloids_final_time(default_runs):
    """Eqs. (53)-(56) integrate over [0, t_f]; on Test 2 t_f is also the cycloids' final
    time, 5 s of the 10 s run. Over [0, 5 s], IAE [10⁻⁵ rad·s]: aft2bc 38.8 56.9 77.8,
    asofntsm 6.5 10.4 10.5, smc 177 208 247, rfntsm 185 224 270, pid 346 575 665 (the whole
    run: 45.6 61.2 86.7, 10.0 12.8 12.1, 472 503 734, ...); ISV 32-38 % of the whole run's.
    AFT2BC's place is the whole run's (behind asofntsm, ahead of smc, rfntsm, pid; those
    three reorder); the SMC's IAE is 3-5x AFT2BC's there, 8-10x over the run."""
    tf = get_scenario("test2").reference.tf
    iae, share = {}, {}
    for c in ("aft2bc", "asofntsm", "smc", "rfntsm", "pid"):
        tr = default_runs[c, "test2"]
        k = tr.t <= tf + 1e-9
        part = metrics.indices(tr.t[k], tr.q_ref[k] - tr.q[k], tr.u_cmd[k])
        iae[c], share[c] = part["IAE"], part["ISV"] / metrics.of_trace(tr)["ISV"]
        assert np.all((share[c] > 0.3) & (share[c] < 0.4)), c
    assert tf == 5.0 and np.allclose(iae["aft2bc"], [38.8e-5, 56.9e-5, 77.8e-5], rtol=0.02)
    assert np.all(iae["asofntsm"] < iae["aft2bc"])
    for rival in ("smc", "rfntsm", "pid"):
        assert np.all(iae["aft2bc"] < iae[rival]), rival
    assert np.all((iae["smc"] > 3 * iae["aft2bc"]) & (iae["smc"] < 5 * iae["aft2bc"]))


def test_type2_against_its_type1_twin(tables):
    """Each tuned by the protocol: on Test 1 the type-1 twin is as good (IAE 0.0313/0.0311/
    0.0321 against 0.0321/0.0314/0.0320); on Test 2 type-2 is 26-28 % lower (0.00046/0.00061/
    0.00087 against 0.00062/0.00084/0.00120)."""
    t2, t1 = tables["test1"]["aft2bc"]["IAE"], tables["test1"]["aft1bc"]["IAE"]
    assert np.all(np.abs(t2 - t1) < 0.05 * t1)
    t2, t1 = tables["test2"]["aft2bc"]["IAE"], tables["test2"]["aft1bc"]["IAE"]
    assert np.all(t2 < 0.8 * t1) and np.all(t2 > 0.6 * t1)


def test_type2_at_equal_gains(default_runs):
    """At AFT2BC's own gains the type-2 sets give 1-3 % lower IAE than type-1 sets on Test 1
    and 21-26 % lower on Test 2 (type-1 IAE 0.0325/0.0322/0.0326 and 0.00060/0.00083/0.00110;
    docs/reproduction.md)."""
    from puma_ftc.controllers import AFT2BCGains, type1_twin
    from puma_ftc.metrics import of_trace

    for name, lo, hi in (("test1", 0.0, 0.05), ("test2", 0.15, 0.35)):
        t2 = of_trace(default_runs["aft2bc", name])["IAE"]
        t1 = of_trace(simulate(load_puma(), type1_twin(AFT2BCGains()), get_scenario(name)))["IAE"]
        assert np.all(t2 < (1 - lo) * t1) and np.all(t2 > (1 - hi) * t1), name


def test_compare_with_a_gains_file(tmp_path, capsys):
    good = tmp_path / "gains.toml"
    good.write_text("[pid]\nkp = 16000.0\nkd = [400.0, 500.0, 600.0]\n")
    assert cli.main(["compare", "test1-nofault", "--controllers", "pid", "--duration", "0.3",
                     "--gains", str(good)]) == 0
    default = compare("test1-nofault", ["pid"], SimOptions(duration=0.3))[0]["pid"]
    tuned = compare("test1-nofault", ["pid"], SimOptions(duration=0.3),
                    gains={"pid": {"kp": 16000.0, "kd": [400.0, 500.0, 600.0]}})[0]["pid"]
    assert not np.allclose(default.u_cmd, tuned.u_cmd)
    sets = tmp_path / "sets.toml"  # sigma is the sets' (lower, upper) pair, not per joint
    sets.write_text("[aft2bc]\nsigma = [0.3, 0.45]\n")
    assert cli.main(["compare", "test1-nofault", "--controllers", "aft2bc", "--duration", "0.3",
                     "--gains", str(sets)]) == 0
    for text, message in [("[pid]\nkq = 1.0\n", r"unknown gain\(s\) \['kq'\]"),
                          ("[lqr]\nq = 1.0\n", "unknown controller 'lqr'"),
                          ("pid = 3\n", "must be tables of gains"),
                          ("[pid\n", "not valid TOML"),
                          ("[pid]\nkp = -1.0\n", "gain kp must be positive"),
                          ("[pid]\nkp = true\n", r"bad.toml: \[pid\]: gain kp must be a number"),
                          ('[pid]\nkd = "ten"\n', r"\[pid\]: gain kd must be a number"),
                          ("[pid]\nkp = 1.0\n[smc]\nlam = -1.0\n", r"\[smc\]: gain lam must be"),
                          ("[pid]\nkd = [1.0, 2.0]\n", r"bad.toml: \[pid\]: gain kd has 2 entries for 3 joints"),
                          ("[aft2bc]\nsigma = [0.3, -0.45]\n", r"bad.toml: \[aft2bc\]: .*sigma")]:
        bad = tmp_path / "bad.toml"
        bad.write_text(text)
        assert cli.main(["compare", "test1-nofault", "--controllers", "pid", "--duration", "0.3",
                         "--gains", str(bad)]) == 2
        assert re.search(message, capsys.readouterr().err), text


def test_a_subset_run_uses_its_tables_of_a_gains_file_and_says_so(tmp_path, capsys):
    """The shipped files hold every controller's gains; `--controllers` picks some."""
    path = str(Path(__file__).parents[1] / "examples" / "gains" / "on_test2.toml")
    out = tmp_path / "sub"
    assert cli.main(["compare", "test2-nofault", "--controllers", "pid", "--duration", "0.3",
                     "--gains", path, "--out", str(out), "--no-plot"]) == 0
    note = f"Gains of aft2bc, asofntsm, rfntsm, smc in `{path}` not used"
    text = (out / "table.md").read_text()
    assert not (out / "traces").exists()  # traces only with --traces
    assert note in capsys.readouterr().out and note in text
    gains = load_gains(path)
    same = get_scenario("test2-nofault", duration=0.3)  # as the CLI sizes it
    opts = SimOptions(duration=0.3)
    tuned = table(compare(same, ["pid"], opts, gains={"pid": gains["pid"]})[0])["pid"]["IAE"]
    default = table(compare(same, ["pid"], opts)[0])["pid"]["IAE"]
    assert all(f"{x:.4g}" in text for x in tuned)  # the file's PID gains were used
    assert not any(f"{x:.4g}" in text for x in default)
    with pytest.raises(ValueError, match=r"gains for \[.*'smc'.*\], which this comparison"):
        compare(same, ["pid"], opts, gains=gains)  # the API stays strict
    only = tmp_path / "aft2bc.toml"
    only.write_text("[aft2bc]\nc1 = 30.0\n")
    assert cli.main(["compare", "test2-nofault", "--controllers", "pid", "--duration", "0.3",
                     "--gains", str(only)]) == 0
    out = capsys.readouterr().out
    assert "Gains of aft2bc in" in out and "Gains replaced" not in out  # none was used


def test_compare_with_a_wrong_nominal_model(tmp_path, capsys):
    """``nominal`` reaches the model-based controllers and only them; the CLI's model-error
    and noise options are applied, written into table.md, and bad values refused."""
    opts = SimOptions(duration=0.3)
    names = ["aft2bc", "ctc"]
    exact = compare("test1-nofault", names, opts)[0]
    wrong = compare("test1-nofault", names, opts, nominal=with_model_error(load_puma(), 0.8, 0.0))[0]
    assert np.array_equal(exact["aft2bc"].u_cmd, wrong["aft2bc"].u_cmd)  # model-free
    assert not np.allclose(exact["ctc"].u_cmd, wrong["ctc"].u_cmd)
    out = tmp_path / "wrong"
    assert cli.main(["compare", "test1-nofault", "--controllers", "ctc", "--duration", "0.3",
                     "--model-scale", "0.8", "--armature-scale", "0", "--noise-q", "1e-5",
                     "--out", str(out), "--no-plot"]) == 0
    text = (out / "table.md").read_text()
    assert "link inertial parameters ×0.8, joint armature ×0." in text
    assert "σ_q = 1e-05 rad" in text and "seed 0" in text
    same = get_scenario("test1-nofault", duration=0.3)  # as the CLI sizes it
    noisy = compare(same, ["ctc"], SimOptions(duration=0.3, noise_q=1e-5),
                    nominal=with_model_error(load_puma(), 0.8, 0.0))[0]["ctc"]
    row = table({"ctc": noisy})["ctc"]["IAE"]
    assert all(f"{x:.4g}" in text for x in row)  # the CLI ran exactly this comparison
    capsys.readouterr()
    for flags, message in [(["--model-scale", "0"], "argument --model-scale: must be a positive"),
                           (["--armature-scale", "-1"], "argument --armature-scale: must be a "
                                                        "non-negative"),
                           (["--noise-q", "-1"], "argument --noise-q: must be a non-negative "
                                                 "number, got -1"),
                           (["--noise-dq", "nan"], "argument --noise-dq: must be a non-negative"),
                           (["--duration", "0"], "argument --duration: must be a positive "
                                                 "number, got 0"),
                           (["--rate", "-5"], "argument --rate: must be a positive number"),
                           (["--torque-limit", "0"], "argument --torque-limit: must be a "
                                                     "positive number")]:
        for command in ("compare", "run"):  # argparse: usage and the flag, exit status 2
            with pytest.raises(SystemExit):
                cli.main([command, "test1-nofault", *flags])
            assert re.search(message, capsys.readouterr().err), (command, flags)
    assert cli.main(["compare", "test1-nofault", "--controllers", "pid", "--duration", "0.1",
                     "--armature-scale", "0"]) == 0
    assert "(no model-based controller ran)" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        cli.main(["compare", "test1-nofault", "--seed", "-1"])
    assert "must be a non-negative integer" in capsys.readouterr().err


def test_the_figures_name_the_runs_that_diverged_and_are_not_drawn():
    """A diverged controller was simply missing from the figures' legends, and the
    single-run figures showed another controller's run without saying why."""
    import matplotlib.pyplot as plt

    from puma_ftc.compare_report import report_figures
    from puma_ftc.scenarios import test1
    traces, failures = compare(test1(fault=False, duration=0.1), ["aft2bc", "pid"],
                               gains={"aft2bc": {"c2": 5000.0}})  # diverges at 1 kHz
    assert list(failures) == ["aft2bc"] and list(traces) == ["pid"]
    figs = report_figures("test1-nofault", traces, failures, table(traces), "test1")
    titles = {name: fig._suptitle.get_text() if fig._suptitle else fig.axes[0].get_title()
              for name, fig in figs.items()}
    assert titles == {
        "fig03_payload.png": "Payload variation (test1-nofault)",
        "fig04_tracking.png": "Joint angle tracking (test1-nofault)\n"
                              "(diverged, not drawn: aft2bc)",
        "fig05_errors.png": "Tracking errors (test1-nofault)\n(diverged, not drawn: aft2bc)",
        "fig06_torques.png": "Control input of pid (test1-nofault)\n"
                             "(aft2bc diverged: pid drawn instead)",
        "fig11_indices.png": "Performance indices (test1-nofault)\n"
                             "(diverged, not drawn: aft2bc)",
        "diagnostics.png": "Controller diagnostics of pid (test1-nofault)\n"
                           "(aft2bc diverged: pid drawn instead)"}
    for fig in figs.values():
        plt.close(fig)
    calm = report_figures("test1-nofault", traces, {}, table(traces), None, proposed="pid")
    assert "\n" not in calm["torques.png"]._suptitle.get_text()
    for fig in calm.values():
        plt.close(fig)


def test_a_report_keeps_a_diverged_run_and_replaces_an_earlier_report(tmp_path, capsys):
    """table.csv lists a controller that diverged (it was dropped: only table.md said so),
    and a report written into the --out of an earlier one removes that one's files it does
    not rewrite (a trace of a run that now diverged, another test's figures), so the
    directory never mixes two reports; other files stay."""
    from puma_ftc.trace import Trace
    out, unstable = tmp_path / "out", tmp_path / "unstable.toml"
    unstable.write_text("[aft2bc]\nc2 = 5000.0\n")  # diverges at the 1 kHz hold (docs)
    args = ["compare", "test1-nofault", "--controllers", "aft2bc,pid", "--duration", "0.1",
            "--out", str(out)]
    assert cli.main(args + ["--traces"]) == 0
    (out / "mine.txt").write_text("kept")
    assert (out / "traces" / "aft2bc.npz").is_file() and (out / "adaptive_states.png").is_file()
    capsys.readouterr()
    assert cli.main(args + ["--traces", "--gains", str(unstable)]) == 0
    headline = capsys.readouterr().out.splitlines()[0]  # it said "1 controller", no more
    assert re.fullmatch(r"test1-nofault: 1 controller in \d+\.\d s; 1 more diverged \(aft2bc\)",
                        headline), headline
    with open(out / "table.csv") as f:
        rows = list(csv.DictReader(f))
    by = {c: [r for r in rows if r["controller"] == c] for c in ("aft2bc", "pid")}
    assert len(by["aft2bc"]) == len(by["pid"]) >= 4 * 3  # the indices of a run without a fault
    assert {(r["value"], r["status"]) for r in by["aft2bc"]} == {("nan", "diverged")}
    assert {r["status"] for r in by["pid"]} == {"ok"}
    assert "aft2bc: simulation diverged" in (out / "table.md").read_text()
    assert not (out / "traces" / "aft2bc.npz").exists()  # the old, stable run's trace
    assert not (out / "adaptive_states.png").exists()  # it was aft2bc's; PID has no ε̂
    pid = Trace.load(out / "traces" / "pid.npz")
    assert pid.meta["conditions"][1:] == [f"Gains replaced from `{unstable}`.",
                                          "Duration 0.1 s (set by --duration)."]
    assert pid.meta["conditions"][0].startswith("Scenario: Eq. (50) sinusoids")
    assert sorted(p.name for p in out.glob("fig*.png")) == [
        "fig03_payload.png", "fig04_tracking.png", "fig05_errors.png", "fig06_torques.png",
        "fig11_indices.png"]
    assert cli.main(["compare", "test2-nofault", "--controllers", "pid", "--duration", "0.1",
                     "--out", str(out)]) == 0
    assert sorted(p.name for p in out.glob("fig*.png")) == [
        "fig07_payload.png", "fig08_tracking.png", "fig09_errors.png", "fig10_torques.png",
        "fig11_indices.png"]
    assert not (out / "traces").exists()  # not asked for this time: no empty folder either
    assert (out / "mine.txt").read_text() == "kept"
    (out / "traces").mkdir()
    (out / "traces" / "notes.txt").write_text("mine")  # a folder with one's own files stays
    np.savez(out / "traces" / "mydata.npz", x=np.arange(3))  # and an .npz of one's own,
    # which was removed as a stale trace (no figure is looked at from here on: --no-plot)
    assert cli.main(["compare", "test2-nofault", "--controllers", "pid", "--duration", "0.1",
                     "--out", str(out), "--traces", "--no-plot"]) == 0
    assert (out / "traces" / "pid.npz").is_file()
    assert cli.main(["compare", "test2-nofault", "--controllers", "ctc", "--duration", "0.1",
                     "--out", str(out), "--no-plot"]) == 0
    assert (out / "traces" / "notes.txt").read_text() == "mine"
    assert sorted(p.name for p in (out / "traces").iterdir()) == ["mydata.npz", "notes.txt"]
    # a folder without its list of files (a report of an older puma-ftc, or the list
    # deleted) is known by names: the old table's names make the paths removed; one that
    # leads out of traces (an edited table.csv) is not a trace's; a table that cannot be
    # read names none
    (out / _manifest.NAME).unlink()
    (tmp_path / "precious.npz").write_text("kept")
    (out / "traces" / "pid.npz").write_text("a trace")
    with open(out / "table.csv", "a", newline="") as f:
        csv.writer(f).writerows([["../../precious", "IAE", "rad·s", 1, 0.1, "ok"],
                                 [str(tmp_path / "precious"), "IAE", "rad·s", 1, 0.1, "ok"],
                                 ["pid", "IAE", "rad·s", 1, 0.1, "ok"]])
    from puma_ftc.compare import report_files
    assert [p.name for p in report_files(out) if p.suffix == ".npz"] == ["pid.npz"]
    (out / "table.csv").write_bytes(b"\xff\xfe not a table")
    assert not [p for p in report_files(out) if p.suffix == ".npz"]
    assert (tmp_path / "precious.npz").read_text() == "kept"


def test_one_name_and_one_note_are_lists_of_one_and_bad_gains_fail_before_any_run(tmp_path,
                                                                                  monkeypatch):
    """compare(s, "pid") said unknown controller(s) ['p', 'i', 'd']; notes="..." wrote a
    line per letter; a gain of the wrong length for the last controller failed after every
    run before it."""
    from puma_ftc.trace import Trace
    opts = SimOptions(duration=0.05)
    traces, _ = compare("test2-nofault", "pid", opts)
    assert list(traces) == ["pid"]
    assert markdown(table(traces), rows="IAE").count("| IAE [rad·s] |") == 3  # one index
    table_md = write_report(tmp_path, "test2-nofault", traces, {}, notes="one note",
                            save_traces=True, plot=False)[0]
    assert "one note\n\n" in table_md.read_text() and "\no\n" not in table_md.read_text()
    assert Trace.load(tmp_path / "traces" / "pid.npz").meta["conditions"] == ["one note"]
    import puma_ftc.compare as cmp
    ran, real = [], cmp.simulate
    monkeypatch.setattr(cmp, "simulate", lambda *a, **k: ran.append(a[1].name) or real(*a, **k))
    with pytest.raises(ValueError, match="gain kp has 2 entries for 3 joints"):
        compare("test2-nofault", ["aft2bc", "pid"], opts, gains={"pid": {"kp": [1.0, 2.0]}})
    assert ran == []  # nothing ran


def test_compare_when_every_controller_diverges_or_none_is_named(tmp_path, capsys):
    """A clear error (exit 2), not a traceback from the empty table; nothing written."""
    unstable = tmp_path / "unstable.toml"
    unstable.write_text("[aft2bc]\nc2 = 5000.0\n")  # past the 1 kHz hold's limit (docs)
    out = tmp_path / "out"
    assert cli.main(["compare", "test1-nofault", "--controllers", "aft2bc", "--duration", "0.1",
                     "--gains", str(unstable), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "every controller diverged: aft2bc: simulation diverged" in err
    assert not out.exists()
    for names in ("", " , "):
        assert cli.main(["compare", "test1-nofault", "--controllers", names]) == 2
        assert "--controllers names no controller" in capsys.readouterr().err
    with pytest.raises(ValueError, match="controllers is empty"):
        compare("test1", [])
    with pytest.raises(ValueError, match="no controller to tabulate"):
        markdown({})


def test_compare_takes_a_torque_limit_and_its_table_says_what_the_indices_measure(tmp_path):
    """`compare` had no --torque-limit (a saturated Table 1 needed Python), and table.md no
    word that ISV, max |u| and chattering are of the commanded torque (a researcher's
    trial)."""
    from puma_ftc.metrics import LEGEND, of_trace
    out = tmp_path / "sat"
    assert cli.main(["compare", "test1-nofault", "--controllers", "pid", "--duration", "0.3",
                     "--torque-limit", "100", "--out", str(out), "--no-plot"]) == 0
    text = (out / "table.md").read_text()
    assert ("Actuator saturation: the commanded torque clipped to ±100 N·m, before the fault; "
            "the indices of u are of the commanded torque.") in text
    assert " ".join(text.split("\n\n")[-1].split()) == LEGEND
    limited = simulate(load_puma(), make_controller("pid"),
                       get_scenario("test1-nofault", duration=0.3),
                       SimOptions(duration=0.3, torque_limit=100.0))
    assert np.abs(limited.u_applied).max() == 100.0  # it bit
    with open(out / "table.csv", newline="") as f:
        iae = [float(r["value"]) for r in csv.DictReader(f) if r["index"] == "IAE"]
    assert iae == list(of_trace(limited)["IAE"])


OWN = '''
import numpy as np
import pinocchio as pin
from puma_ftc.controllers import Controller, NominalModelController

class GravityPD(NominalModelController):
    name = "gpd"
    def step(self, t, q, dq, qd, dqd, ddqd):
        g = pin.computeGeneralizedGravity(self.model, self.data, q)
        return 2000.0 * (qd - q) + 200.0 * (dqd - dq) + g

def made():
    from puma_ftc.controllers import PID
    c = PID()
    c.name = "pid2"
    return c

NOT_ONE = 3
'''


def test_compare_cli_runs_controllers_of_ones_own_from_a_file(tmp_path, capsys):
    root = Path(__file__).resolve().parent.parent
    example = f"{root / 'examples' / 'custom_controller.py'}:PDPlusAdaptiveBias"
    own = tmp_path / "own.py"
    own.write_text(OWN)
    out = tmp_path / "out"
    assert cli.main(["compare", "test1-nofault", "--controllers", "pid", "--duration", "0.3",
                     "--add", example, "--add", f"{own}:GravityPD", "--add", f"{own}:made",
                     "--proposed", "pd+bias", "--out", str(out)]) == 0
    text = (out / "table.md").read_text()
    assert "| index | joint | pd+bias | pid | gpd | pid2 |" in text  # proposed first
    assert f"Controllers of one's own: pd+bias (`{example}`), gpd (`{own}:GravityPD`)" in text
    assert (out / "diagnostics.png").is_file()  # pd+bias's bias, the proposed run's states
    import importlib.util  # the same run as compare() given the instance from Python
    spec = importlib.util.spec_from_file_location("example_cc", root / "examples" /
                                                  "custom_controller.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    from puma_ftc.scenarios import checked_scenario  # as the CLI sizes it (payload ramp)
    traces, _ = compare(checked_scenario("test1-nofault", 0.3, 1000.0),
                        [mod.PDPlusAdaptiveBias()], SimOptions(duration=0.3))
    with open(out / "table.csv", newline="") as f:
        iae = [r for r in csv.DictReader(f) if r["controller"] == "pd+bias"
               and r["index"] == "IAE" and r["joint"] == "1"][0]
    assert float(iae["value"]) == table(traces)["pd+bias"]["IAE"][0]  # written by repr
    capsys.readouterr()
    for spec, message in [("nofile.py:X", "no file nofile.py"),
                          (f"{own}", "give FILE.py:NAME"),
                          (f"{own}:Missing", "has no 'Missing'; its controllers: GravityPD, made"),
                          (f"{own}:NOT_ONE", "NOT_ONE is not a Controller")]:
        assert cli.main(["compare", "test1-nofault", "--controllers", "pid", "--duration",
                         "0.1", "--add", spec]) == 2
        assert message in capsys.readouterr().err, spec


def test_run_cli_takes_a_controller_of_ones_own_from_a_file(tmp_path):
    from puma_ftc.scenarios import checked_scenario
    from puma_ftc.trace import Trace

    own = tmp_path / "own.py"
    own.write_text(OWN)
    out = tmp_path / "run"
    assert cli.main(["run", "test1-nofault", "--controller", f"{own}:GravityPD",
                     "--duration", "0.3", "--out", str(out)]) == 0
    meta = json.loads((out / "metrics.json").read_text())["meta"]
    assert meta["controller"] == "gpd"
    assert f"Controller of one's own: gpd (`{own}:GravityPD`)." in meta["conditions"]
    import importlib.util
    spec = importlib.util.spec_from_file_location("own_gpd", own)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    expected = simulate(load_puma(), mod.GravityPD(load_puma()),
                        checked_scenario("test1-nofault", 0.3, 1000.0), SimOptions(duration=0.3))
    assert np.array_equal(Trace.load(out / "trace.npz").u_cmd, expected.u_cmd)
    assert cli.main(["run", "ur5-3dof-nofault", "--controller", f"{own}:made",
                     "--duration", "0.2"]) == 0  # another robot: its preset, payload-free


MORE = '''
import pickle
import numpy as np
from helper_gains import KP
from puma_ftc.controllers import Controller

class NeedsArgs(Controller):
    name = "needs"
    def __init__(self, kp):
        self.kp = kp
    def step(self, t, q, dq, qd, dqd, ddqd):
        return self.kp * (qd - q)

class Slash(Controller):
    name = "PD w/ bias"
    def step(self, t, q, dq, qd, dqd, ddqd):
        return KP * (qd - q)

class Clash(Slash):
    name = "pid"

class Sibling(Slash):
    name = "sibling"
'''


def test_compare_cli_add_refuses_early_and_names_which(tmp_path, capsys):
    import pickle
    import warnings

    from puma_ftc.cli_util import load_controller

    (tmp_path / "helper_gains.py").write_text("KP = 500.0\n")  # a neighbour it imports
    more, own = tmp_path / "more.py", tmp_path / "own.py"
    more.write_text(MORE)
    own.write_text(OWN)
    short = ["compare", "test1-nofault", "--controllers", "pid", "--duration", "0.1"]
    for extra, message in [
            (["--add", f"{more}:NeedsArgs"], "building NeedsArgs failed: TypeError"),
            (["--add", f"{more}:Clash"], "its name 'pid' is a built-in controller's"),
            (["--add", f"{own}:GravityPD", "--add", f"{own}:GravityPD"], "named alike"),
            (["--add", f"{more}:Slash", "--traces", "--out", str(tmp_path / "o")],
             "['PD w/ bias'] cannot name a trace file")]:
        assert cli.main(short + extra) == 2, extra
        out, err = capsys.readouterr()
        assert message in err and "| index |" not in out, (extra, err)  # before any run
    # run took it, its metrics.json's meta reading "pid" as the built-in's (a user trial)
    assert cli.main(["run", *short[1:2], *short[4:], "--controller", f"{more}:Clash"]) == 2
    assert capsys.readouterr().err == (f"puma-ftc: error: --controller '{more}:Clash': its name "
                                       "'pid' is a built-in controller's, its class Clash one "
                                       "of your own; give it another (name = '...' in its "
                                       "class)\n")
    assert load_controller(f"{more}:Sibling", None).name == "sibling"  # imported its neighbour
    a, b = load_controller(f"{more}:Slash", None), load_controller(f"{more}:Sibling", None)
    assert isinstance(b, type(a)) and pickle.loads(pickle.dumps(a)).name == a.name  # one module
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # it warned that gpd keeps another model: it does not
        assert cli.main(short + ["--add", f"{own}:GravityPD", "--model-scale", "0.8",
                                 "--out", str(tmp_path / "m")]) == 0
    notes = (tmp_path / "m" / "table.md").read_text()
    assert "×0.8, joint armature ×1." in notes and "no model-based controller ran" not in notes
    capsys.readouterr()
    assert cli.main(["compare", "ur5-3dof-nofault", "--duration", "0.2", "--add",
                     f"{own}:made"]) == 0  # the built-ins in their usual order, then one's own
    assert "| index | joint | aft2bc | aft1bc | pid | ctc | backstepping | pid2 |" in \
        capsys.readouterr().out



def test_run_cli_names_its_own_option_in_a_bad_controller_file(tmp_path, capsys):
    assert cli.main(["run", "test1-nofault", "--duration", "0.1", "--controller",
                     f"{tmp_path / 'none.py'}:X"]) == 2
    assert f"--controller '{tmp_path / 'none.py'}:X': no file" in capsys.readouterr().err


def test_compare_says_which_run_it_is_at_on_a_terminal(capsys, terminal):
    """`compare test1` was silent for its 20 s: compare(progress=) is told each run, and the
    command redraws one line of stderr on a terminal, cleared after the last run (nothing
    in a log)."""
    import io

    from puma_ftc.cli_util import CompareProgress
    calls = []
    compare("test2-nofault", ["pid", "aft2bc"], SimOptions(duration=0.05),
            progress=lambda *a: calls.append(a))
    assert calls == [("aft2bc", 0, 2), ("pid", 1, 2), (None, 2, 2)]  # the proposed first

    class Boom(PID):
        name = "boom"

        def step(self, t, *args):
            raise RuntimeError("boom")

    broken = []
    with pytest.raises(RuntimeError, match="boom"):
        compare("test2-nofault", ["pid", Boom()], SimOptions(duration=0.05),
                progress=lambda *a: broken.append(a))
    assert broken == [("pid", 0, 2), ("boom", 1, 2), (None, 2, 2)]  # the line ends here too
    for stream in (terminal, io.StringIO()):
        bar = CompareProgress("test2", stream)
        for call in calls:
            bar(*call)
        if stream is terminal:
            assert re.fullmatch(r"\rtest2: aft2bc \(1/2\), 0 s\rtest2: pid \(2/2\), 0 s   "
                                r"\r {24}\r", stream.getvalue()), stream.getvalue()
        else:
            assert stream.getvalue() == ""
    assert cli.main(["compare", "test2-nofault", "--controllers", "pid", "--duration",
                     "0.05"]) == 0
    assert capsys.readouterr().err == ""  # not a terminal here
