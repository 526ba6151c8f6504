"""Campaigns: the table has one row per run with the metrics of simulate(); a killed
campaign resumes without recomputing or losing rows; Dask gives the local table; bad specs
fail before anything runs, naming the key."""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from puma_ftc import campaign, metrics
from puma_ftc._toml import tomllib
from puma_ftc.campaign import RESULTS, main, read_results, run_campaign
from puma_ftc.campaign_build import build_scenario, sim_options
from puma_ftc.campaign_controllers import build_controller
from puma_ftc.campaign_spec import SpecError, load_spec, parse_spec
from puma_ftc.executors import LocalExecutor
from puma_ftc.plant import ClosedFormPlant, PinocchioPlant
from puma_ftc.robot import load_puma
from puma_ftc.simulate import simulate

ROOT = Path(__file__).resolve().parent.parent
SPEC = {
    "campaign": {"name": "small", "seed": 3, "draws": 2},
    "options": {"duration": 0.6},
    "fixed": {"fault.onset": 0.3, "noise.q": 1e-4},
    "grid": {"controller": ["aft2bc", "ctc"], "fault.scale": [0.5, 1.0]},
    "random": {"q0_offset_deg": {"uniform": [-1.0, 1.0], "per_joint": True},
               "seed": {"integers": [0, 1000]}},
}
SKIP = {"wall_s", "worker", "finished_at"}


def _metrics_of(row):
    return {k: np.array([row[f"{k}_{j}"] for j in (1, 2, 3)]) for k in
            ("IAE", "ISE", "IATE", "ISV", "max_abs_u", "chattering", "post_fault_peak",
             "recovery_time", "IAE_after_fault", "band")}


def _check_row(row, params, options, plant, rtol):
    trace = simulate(plant, build_controller(params), build_scenario(params, options["duration"]),
                     sim_options(params, options))
    expected = metrics.of_trace(trace)
    got = _metrics_of(row)
    for key, value in expected.items():
        assert np.allclose(got[key], value, rtol=rtol, atol=0), key


def test_table_has_one_row_per_run_with_the_metrics_of_simulate(tmp_path, monkeypatch):
    monkeypatch.setattr(campaign, "BATCH_MIN", 1)  # batch even these 4 aft2bc runs
    spec = parse_spec(SPEC)
    res = run_campaign(spec, tmp_path, LocalExecutor(2), progress=False, plot=True)
    runs = spec.runs()
    assert len(runs) == 8 and res.ran == 8 and len(res.rows) == 8
    rows = read_results(tmp_path, spec)
    assert [r["key"] for r in rows] == [r.key for r in runs]
    assert read_results(tmp_path, SPEC) == rows  # a dict (or a path) as run_campaign takes
    (tmp_path / "spec_copy.toml").write_text((tmp_path / "spec.toml").read_text())
    assert read_results(tmp_path, tmp_path / "spec_copy.toml") == rows
    assert {r["status"] for r in rows} == {"ok"}
    assert {r["plant"] for r in rows if r["controller"] == "aft2bc"} == {"closed-form"}
    assert (tmp_path / "sweep_IAE.png").stat().st_size > 0
    assert (tmp_path / "recovery_time.png").stat().st_size > 0
    by_ctrl = {c: [(r, run) for r, run in zip(rows, runs) if run.params["controller"] == c]
               for c in ("aft2bc", "ctc")}
    row, run = by_ctrl["aft2bc"][1]
    assert row["q0_offset_deg_1"] == run.params["q0_offset_deg"][0]
    _check_row(row, run.params, spec.options, ClosedFormPlant(), 1e-9)  # same model
    # puma-ftc run's default plant is Pinocchio: equal to the closed form to ~1e-12
    _check_row(row, run.params, spec.options, PinocchioPlant(load_puma()), 1e-6)
    row, run = by_ctrl["ctc"][0]
    _check_row(row, run.params, spec.options, PinocchioPlant(load_puma()), 1e-12)
    again = run_campaign(spec, tmp_path, LocalExecutor(1), progress=False, plot=False)
    assert again.ran == 0 and again.skipped == 8


def test_small_groups_run_singly_on_pinocchio_where_that_is_faster():
    """A lock-step step costs ~10 single ones whatever the batch's size (campaign's cost
    model), and single runs spread over the workers: "auto" batches a group from
    workers × BATCH_MIN runs on, in pieces of at least BATCH_MIN."""
    def spec_of(n, plant="auto"):
        return parse_spec({"campaign": {"plant": plant}, "options": {"duration": 0.2},
                           "fixed": {"fault.kind": "none", "scenario": "test2", "noise.q": 1e-5},
                           "grid": {"controller": ["pid"], "seed": {"range": [0, n, 1]}}})

    def tasks(n, plant="auto", workers=2, pending=None):
        spec = spec_of(n, plant)
        runs = spec.runs() if pending is None else spec.runs()[:pending]
        return sorted((t.kind, t.plant, len(t.runs)) for t in campaign.plan(runs, spec, workers))
    lone, two = campaign.BATCH_MIN, 2 * campaign.BATCH_MIN
    assert tasks(two - 1) == [("single", "pinocchio", 1)] * (two - 1)
    assert tasks(two) == [("batch", "closed-form", lone)] * 2
    assert tasks(lone, workers=1) == [("batch", "closed-form", lone)]
    # a resumed campaign plans its last 3 rows as the whole spec's group: batched
    assert tasks(two, pending=3) == [("batch", "closed-form", 3)]
    on_closed_form = tasks(lone - 1, "closed-form")  # split to fill both workers
    assert {t[:2] for t in on_closed_form} == {("batch", "closed-form")}
    assert sum(t[2] for t in on_closed_form) == lone - 1 and len(on_closed_form) == 2


def _rows(path):
    """The complete rows of a results file: a SIGKILL during an append can leave the last
    line short, which the campaign drops when it resumes."""
    with open(path, newline="") as f:
        lines = [line for line in f.read().splitlines(keepends=True) if line.endswith("\n")]
    return list(csv.DictReader(lines))


def test_killed_campaign_resumes_without_recomputing_or_losing_rows(tmp_path):
    spec_path = tmp_path / "spec.toml"
    spec_path.write_text("""
[campaign]
name = "kill-me"
batch = 2
[options]
duration = 0.4
[fixed]
controller = "aft2bc"
"fault.onset" = 0.2
"noise.q" = 1e-4
[grid]
seed = { range = [0, 16, 1] }
""")
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "puma_ftc.campaign", str(spec_path), "--out",
                             str(out), "--workers", "2", "--batch", "2", "--quiet", "--no-plot"],
                            cwd=ROOT, env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    results = out / RESULTS
    deadline = time.monotonic() + 60
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if results.exists() and len(_rows(results)) >= 4:
                break
            time.sleep(0.02)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)  # the campaign and its worker processes
        proc.wait()
    before = {r["key"]: r for r in _rows(results)}
    assert 4 <= len(before) < 16, (len(before), proc.stderr.read())
    with open(results, "a") as f:  # as if the kill had come in the middle of a write
        f.write(next(iter(before.values()))["key"] + ",3,test1,aft2b")
    res = run_campaign(load_spec(spec_path), out, LocalExecutor(2), progress=False, plot=False)
    after = _rows(results)
    keys = [r["key"] for r in after]
    assert len(after) == 16 and len(set(keys)) == 16
    assert set(keys) == {r.key for r in load_spec(spec_path).runs()}
    assert res.skipped == len(before) and res.ran == 16 - len(before)
    for r in after:
        if r["key"] in before:
            assert r == before[r["key"]]  # same finished_at and worker: not recomputed
    assert {r["status"] for r in after} == {"ok"}


def _children(pid):
    path = Path(f"/proc/{pid}/task/{pid}/children")
    return [int(c) for c in path.read_text().split()] if path.exists() else []


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs Linux /proc")
def test_workers_exit_when_the_campaign_is_killed(tmp_path):
    """SIGKILL leaves the pool no chance to shut down: the workers notice their parent is
    gone (executors._exit_with) instead of waiting for tasks forever."""
    spec_path = tmp_path / "spec.toml"
    spec_path.write_text('[options]\nduration = 3.0\n[fixed]\ncontroller = "ctc"\n'
                         '"fault.kind" = "none"\n"noise.q" = 1e-5\n'
                         '[grid]\nseed = { range = [0, 8, 1] }\n')
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "puma_ftc.campaign", str(spec_path), "--out",
                             str(tmp_path / "out"), "--workers", "2", "--quiet", "--no-plot"],
                            cwd=ROOT, env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and len(_children(proc.pid)) < 2:
            time.sleep(0.05)
        workers = _children(proc.pid)
        assert len(workers) >= 2, "the pool never started"
        os.kill(proc.pid, signal.SIGKILL)  # the campaign alone, not its process group
        proc.wait()
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and any(Path(f"/proc/{w}").exists() for w in workers):
            time.sleep(0.1)
        alive = [w for w in workers if Path(f"/proc/{w}").exists()
                 and Path(f"/proc/{w}/stat").read_text().split()[2] != "Z"]
        assert not alive, f"workers {alive} outlived the campaign"
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def test_dask_without_a_scheduler_says_so_and_writes_nothing(tmp_path, capsys):
    from puma_ftc import cli
    spec_path = tmp_path / "spec.toml"
    spec_path.write_text(SPEC_TOML)
    out = tmp_path / "out"
    assert cli.main(["campaign", str(spec_path), "--out", str(out), "--executor", "dask"]) == 2
    assert "--executor dask needs --scheduler ADDRESS" in capsys.readouterr().err
    assert not out.exists()
    # a dry run said all was well, then the real one refused
    assert cli.main(["campaign", str(spec_path), "--out", str(out), "--executor", "dask",
                     "--dry-run"]) == 2
    assert "--executor dask needs --scheduler ADDRESS" in capsys.readouterr().err


def test_dask_cluster_gives_the_local_table(tmp_path):
    """puma-ftc campaign --executor dask --scheduler tcp://127.0.0.1:PORT, on a LocalCluster
    of this process (worker threads, every socket on the loopback)."""
    try:  # a dev dependency (pyproject's [dev]): missing, this test fails, it does not skip
        import distributed
        import psutil  # required by distributed
    except ImportError as exc:
        pytest.fail(f"{exc}: pip install -e '.[dev]' (dask[distributed])")
    spec_path = tmp_path / "spec.toml"
    spec_path.write_text(SPEC_TOML)
    spec = load_spec(spec_path)
    local = run_campaign(spec, tmp_path / "local", LocalExecutor(1), progress=False, plot=False)
    others = {c.laddr for c in psutil.Process().net_connections(kind="inet")  # not the cluster's
              if c.status == psutil.CONN_LISTEN}
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  host="127.0.0.1", protocol="tcp://",
                                  dashboard_address="127.0.0.1:0",
                                  worker_dashboard_address="127.0.0.1:0") as cluster:
        listening = [c.laddr.ip for c in psutil.Process().net_connections(kind="inet")
                     if c.status == psutil.CONN_LISTEN and c.laddr not in others]
        assert listening and all(ip in ("127.0.0.1", "::1") for ip in listening), listening
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        assert main([str(spec_path), "--out", str(tmp_path / "dask"), "--executor", "dask",
                     "--scheduler", address, "--quiet", "--no-plot"]) == 0
    remote = read_results(tmp_path / "dask", spec)
    expected = read_results(tmp_path / "local", spec)
    assert len(remote) == len(local.rows) == 8
    for a, b in zip(expected, remote):
        assert {k: v for k, v in a.items() if k not in SKIP} == \
            {k: v for k, v in b.items() if k not in SKIP}
    assert {r["worker"] for r in remote} == {f"{os.uname().nodename}:{os.getpid()}"}


SPEC_TOML = """
[campaign]
name = "small"
seed = 3
draws = 2
[options]
duration = 0.6
[fixed]
"fault.onset" = 0.3
"noise.q" = 1e-4
[grid]
controller = ["aft2bc", "ctc"]
"fault.scale" = [0.5, 1.0]
[random]
q0_offset_deg = { uniform = [-1.0, 1.0], per_joint = true }
seed = { integers = [0, 1000] }
"""


def test_toml_and_dict_specs_agree(tmp_path):
    path = tmp_path / "spec.toml"
    path.write_text(SPEC_TOML)
    assert [r.key for r in load_spec(path).runs()] == [r.key for r in parse_spec(SPEC).runs()]


BAD = [
    ({"campaing": {}}, "campaing"),
    ({"campaign": {"nmae": "x"}}, "nmae"),
    ({"options": {"rate": -5.0}}, "rate"),
    ({"grid": {"fault.scal": [1.0]}}, "fault.scal"),
    ({"grid": {"fault.onset": []}}, "fault.onset: empty"),
    ({"grid": {"seed": {"range": [5, 5, 1]}}}, "seed: empty"),
    ({"grid": {"fault.onset": {"linspace": [1.0, 2.0, 0]}}}, "fault.onset: empty"),
    ({"campaign": {"draws": 2}, "random": {"fault.onset": {"uniform": [3.0, 1.0]}}},
     "fault.onset: empty range"),
    ({"grid": {"fault.scale": [1.0, -1.0]}}, "fault.scale = -1.0"),
    ({"grid": {"controller": ["aft2bc"]}, "gains": {"aft2bc": {"c2": [600.0, -1.0]}}},
     "[gains.aft2bc] c2 = -1.0"),
    ({"gains": {"aft2bc": {"c9": [1.0]}}}, "c9"),
    ({"gains": {"pid": {"kp": [1.0]}}}, "gains.pid"),
    ({"fixed": {"fault.onset": 30.0}}, "fault.onset = 30.0"),
    ({"fixed": {"fault.kappa": 0.5}}, "fault.kappa is set but no run uses it"),
    ({"fixed": {"controller": "mpc"}}, "controller = 'mpc'"),
    ({"fixed": {"seed": 1.5}}, "seed = 1.5"),
    ({"random": {"seed": {"integers": [0, 10]}}}, "campaign.draws"),
    ({"campaign": {"draws": 2}, "random": {"seed": {"integers": [0, 1e30]}}},
     "[random] seed: integers needs [low, high] whole numbers within ±2^63"),
    ({"campaign": {"draws": 2}, "random": {"seed": {"integers": [0, 10.5]}}},
     "[random] seed: integers needs [low, high] whole numbers"),
    ({"grid": {"fault.scale": [1.0, 1.0]}}, "runs 0 and 1 have the same parameters "
                                            "(scenario=test1, controller=aft2bc, fault.scale=1.0)"),
    # the repeat comes from [random]: two draws of the same seed
    ({"campaign": {"draws": 4}, "fixed": {"noise.q": 1e-5},
      "random": {"seed": {"integers": [0, 2]}}}, "have the same parameters"),
    ({"grid": {"fault.scale": [1.0, 2.0]}, "plot": {"x": "fault.onset"}}, "plot.x"),
    ({"plot": {"metric": "IAEE"}}, "plot.metric"),
    ({"campaign": 3}, "[campaign] must be a table"),
    ({"campaign": {"draws": 2}, "random": {"q0_offset_deg": {"choice": [[1, 2, 3]],
                                                             "per_joint": True}}},
     "choice with per_joint picks one number per joint"),
    ({"fixed": {"model.scale": 0.8}}, "model.scale is set but no run uses it (it applies to "
                                      "the rows of ctc, backstepping, smc, rfntsm, asofntsm; "
                                      "on another robot"),
    ({"fixed": {"controller": "ctc", "model.scale": 0.0}}, "model.scale = 0.0"),
    ({"fixed": {"controller": "ctc", "model.armature_scale": -1.0}},
     "model.armature_scale = -1.0"),
    # the base scenario's own fault onset (12 s) against a shorter run
    ({"options": {"duration": 5.0}}, "fault onset(s) [12. 12. 12.] s of joint(s) 1, 2, 3 "
                                     "(counting from 1) lie outside the run"),
    # inside the run, but first active at its last sample, whose torque never acts
    ({"options": {"duration": 12.0005, "rate": 2000.0}, "fixed": {"fault.onset": 12.0002}},
     "lie after t = 12.0 s, the last sample whose torque acts in a 12.0005 s run at 2000 Hz"),
    ({"campaign": {"seed": -1}}, "campaign.seed = -1: must be >= 0"),
    ({"grid": {"controller": ["pid"]}, "gains": {"pid": {"kp": [True]}}},
     "[gains.pid] kp = True: gain kp must be a number"),
    # values the gains class takes but the controller refuses when a run resets it
    ({"gains": {"aft2bc": {"sigma": [[1.0, -1.0]]}}},
     "[gains.aft2bc] sigma = [1.0, -1.0]: gain sigma: sigmas must be > 0"),
    # one gain spelled two ways is one value: 400 and 400.0 would be two rows, two keys
    ({"gains": {"aft2bc": {"c2": [400, 400.0]}}}, "c2 lists 400.0 twice"),
    ({"grid": {"fault.scale": {"range": ["a", 2, 1]}}}, "range needs [start, stop, step] finite"),
    ({"grid": {"fault.scale": {"linspace": [0, "2", 3]}}}, "linspace needs finite first and last"),
    ({"grid": {"fault.scale": {"linspace": [0, 2, True]}}}, "linspace num must be an integer"),
    ({"grid": {"fault.scale": {"range": [0, 1e12, 1]}}}, "gives 1e+12 values, more than"),
    ({"grid": {"fault.scale": {"range": [0, 1]}}}, "use a list, {range = [start, stop, step]} "
                                                   "or {linspace"),
    ({"fixed": {"fault.joints": True}}, "fault.joints = True: must be a joint number"),
    ({"campaign": {"draws": 2}, "random": {"q0_offset_deg": {"uniform": [0, 1],
                                                             "per_joint": "yes"}}},
     "per_joint must be true or false"),
    ({"campaign": {"draws": 2}, "random": {"fault.scale": {"uniform": [False, True]}}},
     "uniform needs [low, high] finite numbers"),
    # plot axes: a per-joint gain, a random draw, x = y
    ({"gains": {"aft2bc": {"c1": [[10.0, 10.0, 12.0], [8.0, 8.0, 8.0]], "c2": [400.0, 500.0]}},
      "plot": {"x": "gains.aft2bc.c1"}}, "plot.x = 'gains.aft2bc.c1': must be a scalar"),
    ({"campaign": {"draws": 3}, "random": {"fault.scale": {"uniform": [0.5, 1.5]}},
      "plot": {"x": "fault.scale"}}, "a [random] one takes a new value in every draw"),
    ({"grid": {"fault.scale": [1.0, 2.0]}, "plot": {"y": "fault.scale"}},
     "plot.y = 'fault.scale' is also plot.x (by default the first swept grid axis)"),
    ({"grid": {"fault.scale": [1.0, 2.0]}, "plot": {"x": "fault.scale", "y": "fault.scale"}},
     "plot.y = 'fault.scale' is also plot.x: set another"),
    ({"grid": {"fault.onset": {"range": [5.0, 10.0, 1e-320]}}}, "gives 5e+320 values, more than"),
    ({"grid": {"fault.onset": {"range": [-1e308, 1e308, 1.0]}}}, "gives 2e+308 values, more than"),
    ({"fixed": {"fault.scale": 1.0}, "plot": {"y": "fault.scale"}},
     "plot.y = 'fault.scale' needs a plot.x (no swept grid axis to default it to)"),
    ({"gains": {"aft2bc": {"c1": [[10.0, 10.0]]}}}, "c1 has 2 entries for 3 joints"),
    ({"gains": {"aft2bc": {"c1": [10.0, 10.0, 12.0]}}}, "c1 lists 10.0 twice (a per-joint gain"),
    ({"options": {"duration": 0.0004}, "fixed": {"fault.kind": "none"}},
     "options.duration = 0.0004: duration 0.0004 s is shorter than one sample at 1000 Hz"),
    ({"options": {"duration": 1.0004}}, "options.duration = 1.0004: duration 1.0004 s is "
                                        "1000.4 samples at 1000 Hz, not a whole number"),
    # numpy's "Maximum allowed dimension exceeded" from inside every task before
    ({"options": {"duration": 1e300}, "fixed": {"fault.kind": "none"}},
     "options.duration = 1e+300: duration 1e+300 s is 1e+303 samples at 1000 Hz: more than "
     "2**53"),
    ({"options": {"torque_limit": float("inf")}}, "torque_limit must be positive and finite"),
    # no duration given: the scenario's own 25 s at a rate that does not divide it
    ({"options": {"rate": 666.67}}, "duration 25.0 s is 16666.75 samples at 666.67 Hz"),
    # one key in two sections: the fixed value would be silently dropped
    ({"fixed": {"fault.onset": 0.3}, "grid": {"fault.onset": [0.2, 0.4]}},
     "fault.onset is set in more than one of [fixed], [grid], [random]"),
    ({"campaign": {"draws": 2}, "grid": {"seed": [1, 2]},
      "random": {"seed": {"integers": [0, 10]}}},
     "seed is set in more than one of"),
    # accepted, then (with pyarrow) the int64 parquet column would fail after every run
    ({"grid": {"seed": [1, 2**64 + 5]}}, "must lie in [0, 2**63)"),
    # one parameter twice in a section (quoted and dotted): the last one silently won
    ({"grid": {"fault.scale": [0.5, 1.0], "fault": {"scale": [2.0]}}},
     "fault.scale is set twice in [grid]"),
    ({"fixed": {"fault.onset": 5.0, "fault": {"onset": 6.0}}}, "fault.onset is set twice in [fixed]"),
    # a seed without noise changes nothing: every row the same numbers under its own key
    ({"fixed": {"fault.kind": "none"}, "grid": {"seed": [1, 2, 3]}},
     "seed is set but no run uses it (it applies to runs with measurement noise, noise.q or "
     "noise.dq > 0)"),
    ({"campaign": {"seed": 5}}, "campaign.seed = 5 seeds the [random] draws, and there are none"),
    # a gain checked beside the others it runs with: this pair fails in every run
    ({"fixed": {"controller": "rfntsm"}, "gains": {"rfntsm": {"a": [1.6], "b": [1.7]}}},
     "[gains.rfntsm] a = 1.6, b = 1.7: exponent a must exceed b = 1.7"),
    # integers past the floats: OverflowError tracebacks before (also test_huge_integers...)
    ({"fixed": {"fault.scale": 10**400}}, "fault.scale = 1000"),
    ({"options": {"rate": 10**400}}, "options.rate = 1000"),
    ({"fixed": {"q0_offset_deg": 10**400}}, "must be a finite number or a list of 3"),
    ({"grid": {"fault.scale": {"range": [0, 10**400, 1]}}}, "range needs [start, stop, step] finite"),
    # too many runs: the expansion alone would fill the memory
    ({"campaign": {"draws": 10**9}, "random": {"fault.scale": {"uniform": [0.5, 1.5]}}},
     "the spec asks for 1e+09 runs, more than 1,000,000 (draws: 1000000000)"),
    ({"grid": {"fault.scale": {"linspace": [0, 1, 100000]},
               "fault.onset": {"linspace": [1, 10, 100000]}}}, "asks for 1e+10 runs"),
]


@pytest.mark.parametrize("spec, key", BAD, ids=[k for _, k in BAD])
def test_bad_specs_fail_before_anything_runs(tmp_path, spec, key):
    out = tmp_path / "out"
    with pytest.raises(SpecError) as exc:
        run_campaign(spec, out, LocalExecutor(1), progress=False)
    assert key in str(exc.value)
    assert not out.exists()


def test_huge_integers_are_not_finite_numbers(tmp_path, capsys):
    for spec, where in (({"fixed": {"fault.scale": 10**400}}, "[fixed] fault.scale"),
                        ({"options": {"rate": 10**400}}, "options.rate"),
                        ({"grid": {"seed": [10**400]}}, "[grid] seed")):
        with pytest.raises(SpecError, match=r"must be finite$") as exc:
            parse_spec(spec)
        assert str(exc.value).startswith(f"{where} = 1000")
    path = tmp_path / "huge.toml"
    path.write_text(f'[fixed]\n"fault.scale" = {10**400}\n')
    assert main([str(path), "--out", str(tmp_path / "o"), "--dry-run"]) == 2
    assert "must be finite" in capsys.readouterr().err


def test_range_and_linspace_axes_are_the_decimals_written():
    """np.arange(1.0, 1.3, 0.1) is 1.0, 1.1, 1.2000000000000002, 1.3000000000000003: past
    its stop, and other keys than the list [1.0, 1.1, 1.2] for the same runs."""
    from puma_ftc.campaign_values import axis_values
    assert axis_values("x", {"range": [1.0, 1.3, 0.1]}, "grid") == [1.0, 1.1, 1.2]
    assert axis_values("x", {"range": [0.5, 1.5, 0.1]}, "grid") == \
        [0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4]
    assert axis_values("x", {"range": [0.0, 2.1, 0.3]}, "grid") == \
        [0.0, 0.3, 0.6, 0.9, 1.2, 1.5, 1.8]  # 2.1 / 0.3 = 7.000000000000001: 2.1 too
    assert axis_values("x", {"range": [3, 0, -1]}, "grid") == [3, 2, 1]
    assert all(type(v) is int for v in axis_values("x", {"range": [0, 10, 3]}, "grid"))
    assert axis_values("x", {"linspace": [0, 1, 11]}, "grid") == \
        [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    assert axis_values("x", {"linspace": [4.0, 12.0, 5]}, "grid") == [4.0, 6.0, 8.0, 10.0, 12.0]
    assert axis_values("x", {"linspace": [0.1, 0.9, 9]}, "grid") == \
        [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]  # 0.1 + 0.2 is 0.30000000000000004
    assert axis_values("x", {"linspace": [2, 5, 1]}, "grid") == [2.0]
    third = axis_values("x", {"linspace": [0.0, 1.0, 4]}, "grid")
    assert third[1] == 1 / 3 and third[2] == 2 / 3  # correctly rounded, not 0.6666666666666666
    ranged = {"options": {"duration": 1.3}, "fixed": {"scenario": "test2"},
              "grid": {"fault.onset": {"range": [1.0, 1.3, 0.1]}}}
    listed = {**ranged, "grid": {"fault.onset": [1.0, 1.1, 1.2]}}
    # an onset of 1.3000000000000003 s was refused as outside the 1.3 s run
    assert [r.key for r in parse_spec(ranged).runs()] == [r.key for r in parse_spec(listed).runs()]


def test_gains_are_checked_together_as_the_runs_cross_them():
    """k_max = 3000 beside k0 = 2000 is fine; checked beside the default k0 = 1600 it was
    refused (and a = 1.6 beside b = 1.7 passed, to fail in every run)."""
    spec = parse_spec({"fixed": {"controller": "rfntsm"},
                       "gains": {"rfntsm": {"k0": [[2000.0] * 3], "k_max": [[3000.0] * 3]}}})
    assert len(spec.runs()) == 1
    with pytest.raises(SpecError, match=r"k0 = \[2000.0, 2000.0, 2000.0\], k_max = "
                                        r"\[1800.0, 1800.0, 1800.0\]: .*k_max"):
        parse_spec({"fixed": {"controller": "rfntsm"},
                    "gains": {"rfntsm": {"k0": [[1000.0] * 3, [2000.0] * 3],
                                         "k_max": [[3000.0] * 3, [1800.0] * 3]}}})


def test_the_run_count_is_exact_per_controller():
    """A gain grid multiplies its own controller's rows only: 600 onsets × (1 + 1000 PID
    gains) = 600,600 runs is under the cap (counted as 2 × 600 × 1000 it was refused)."""
    from puma_ftc.campaign_spec import _check_run_count
    from puma_ftc.campaign_values import distribution
    grid = {"controller": ["aft2bc", "pid"], "fault.onset": list(range(600))}
    pid = {"pid": {"kp": list(range(1000))}}
    _check_run_count(grid, {}, {}, 1, pid)
    with pytest.raises(SpecError, match=r"asks for 1\.02e\+06 runs.*pid's gains: 1000 "
                                        r"combinations, aft2bc's gains: 700"):  # 600 (700 + 1000)
        _check_run_count(grid, {}, {}, 1, {**pid, "aft2bc": {"c2": list(range(700))}})
    _check_run_count({"fault.onset": list(range(600))}, {"controller": "pid"}, {}, 1, pid)
    chosen = {"controller": distribution("controller", {"choice": ["aft2bc", "pid"]})}
    with pytest.raises(SpecError, match=r"asks for 1\.2e\+06 runs"):  # 2 draws of up to 600,000
        _check_run_count({"fault.onset": list(range(600))}, {}, chosen, 2, pid)


def test_a_gain_grid_too_large_is_refused_before_it_is_checked():
    grid = {"c1": {"linspace": [5, 15, 1000]}, "c2": {"linspace": [300, 900, 1001]}}
    with pytest.raises(SpecError, match=r"the spec asks for 1e\+06 runs, more than 1,000,000 "
                                        r"\(draws: 1, aft2bc's gains: 1001000 combinations\)"):
        parse_spec({"gains": {"aft2bc": grid}})


def test_a_spec_that_is_not_utf8_is_named(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes('name = "caf\u00e9"\n'.encode("latin-1"))
    with pytest.raises(SpecError, match=f"{path}: not a text file in UTF-8"):
        load_spec(path)


def test_the_spec_of_the_docs_is_valid(tmp_path):
    """docs/campaigns.md's annotated spec parses: 6 controllers x 3 fault sizes x 5 onsets
    x 2 payload profiles x 8 draws, AFT2BC's rows x 2 values of c2 (counted by hand)."""
    text = (ROOT / "docs" / "campaigns.md").read_text()
    block = text.split("## The spec", 1)[1].split("```toml\n", 1)[1].split("```", 1)[0]
    spec = parse_spec(tomllib.loads(block), source=block)
    assert len(spec.runs()) == 5 * 3 * 5 * 2 * 8 + 3 * 5 * 2 * 8 * 2


def test_cli_checks_the_spec_and_reports(tmp_path, capsys):
    assert main([str(ROOT / "examples" / "campaign.toml"), "--out", str(tmp_path), "--dry-run"]) == 0
    assert "72 runs" in capsys.readouterr().out
    assert main([str(ROOT / "examples" / "campaign_model_error.toml"), "--out", str(tmp_path),
                 "--dry-run"]) == 0
    assert "32 runs" in capsys.readouterr().out
    assert main([str(ROOT / "examples" / "campaign_robots.toml"), "--out", str(tmp_path),
                 "--dry-run"]) == 0
    assert "30 runs on ur5-3dof, panda-3dof" in capsys.readouterr().out
    assert main([str(ROOT / "examples" / "campaign_own.toml"), "--out", str(tmp_path),
                 "--dry-run"]) == 0  # its file found beside it, from any folder
    assert "9 runs, parameters: scenario, controller, fault.scale" in capsys.readouterr().out
    bad = tmp_path / "bad.toml"
    bad.write_text('[grid]\n"fault.onset" = []\n')
    assert main([str(bad), "--out", str(tmp_path / "x")]) == 2
    with pytest.raises(ValueError, match="workers must be >= 1, got 0"):
        LocalExecutor(0)
    assert "fault.onset: empty" in capsys.readouterr().err
    for flag in ("--workers", "--batch"):  # refused by the parser, --dry-run or not
        with pytest.raises(SystemExit):
            main([str(ROOT / "examples" / "campaign.toml"), "--out", str(tmp_path), flag, "0",
                  "--dry-run"])
        assert f"argument {flag}: must be a positive integer, got 0" in capsys.readouterr().err


def test_parquet_columns_have_one_type_each():
    """A gain axis with a plain and a per-joint value (kp = [8000, [8000, 8000, 9000]]) made
    pyarrow refuse the column after every run; such a column is JSON text throughout."""
    from puma_ftc.campaign_table import parquet_columns
    rows = [{"kp": 8000.0, "IAE_1": 0.1, "note": ""},
            {"kp": [8000.0, 8000.0, 9000.0], "IAE_1": 0.2, "note": "x"}]
    cols = parquet_columns(rows)
    assert cols["kp"] == ["8000.0", "[8000.0, 8000.0, 9000.0]"]
    assert cols["IAE_1"] == [0.1, 0.2] and cols["note"] == [None, "x"]


def test_random_draws_are_seeded_and_keys_stable():
    a, b = parse_spec(SPEC).runs(), parse_spec(SPEC).runs()
    assert [r.key for r in a] == [r.key for r in b]
    whole = parse_spec({**SPEC, "random": {**SPEC["random"], "seed": {"integers": [0.0, 1000.0]}}})
    assert [r.params["seed"] for r in whole.runs()] == [r.params["seed"] for r in a]  # TOML 0.0
    other = parse_spec({**SPEC, "campaign": {**SPEC["campaign"], "seed": 4}}).runs()
    assert {r.key for r in a}.isdisjoint(r.key for r in other)
    # every controller and grid point sees the same draws (paired comparisons)
    draws = {(r.params["seed"], tuple(r.params["q0_offset_deg"])) for r in a}
    assert len(draws) == 2


def test_only_rows_whose_speed_noise_stream_changed_have_a_new_key():
    """Rows with q̇ noise and no q noise drew another q̇ noise before 2026-12-17: they are
    keyed anew (and rerun once); every other row keeps the key it had."""
    import hashlib
    import json

    from puma_ftc.campaign_spec import SPEC_VERSION, run_key

    def old_key(params, options=None, plant="auto"):  # the key as written before the change
        blob = json.dumps({"v": SPEC_VERSION, "params": params, "options": options or {},
                           "plant": plant}, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    for params in ({}, {"noise.q": 1e-4}, {"noise.q": 1e-4, "noise.dq": 1e-3},
                   {"noise.q": 0.0, "noise.dq": 0.0}):
        assert run_key(params, {}, "auto") == old_key(params), params
    for params in ({"noise.dq": 1e-3}, {"noise.q": 0.0, "noise.dq": 1e-3}):
        assert run_key(params, {}, "auto") != old_key(params), params
    # faulty joints that start at different times (Test 2's 2, 2, 3 s): their default
    # recovery band moved to the second before the first onset, so they run once more
    for params in ({"scenario": "test2"}, {"scenario": "test2", "fault.joints": "1,3"},
                   {"scenario": "test2", "fault.kind": "loe"}):
        assert run_key(params, {}, "auto") != old_key(params), params
    for params in ({"scenario": "test2", "fault.onset": 2.5}, {"scenario": "test2",
                   "fault.joints": "1,2"}, {"scenario": "test2", "fault.kind": "none"},
                   {"scenario": "test2", "fault.joints": "3"}, {"scenario": "test1"}):
        assert run_key(params, {}, "auto") == old_key(params), params
    # the [options] and the plant are in the key too (a table that adopts a spec of other
    # options must not resume its rows): dropping them from the key passed every test
    options = {"rate": 2000.0, "duration": 3.0}
    assert run_key({}, options, "closed-form") == old_key({}, options, "closed-form")
    assert len({run_key({}, {}, "auto"), run_key({}, options, "auto"),
                run_key({}, {}, "closed-form")}) == 3


def test_per_joint_choice_picks_a_number_for_each_joint():
    spec = {"campaign": {"draws": 6, "seed": 1},
            "random": {"q0_offset_deg": {"choice": [-1.0, 0.0, 2.0], "per_joint": True}}}
    offsets = [r.params["q0_offset_deg"] for r in parse_spec(spec).runs()]
    assert len(offsets) == 6 and all(len(o) == 3 for o in offsets)
    assert {x for o in offsets for x in o} <= {-1.0, 0.0, 2.0}
    assert len({tuple(o) for o in offsets}) > 1  # joints and draws differ
    assert any(len(set(o)) > 1 for o in offsets)  # one pick per joint, not per run


def test_every_fault_kind_and_payload_profile_as_simulate(tmp_path):
    spec = load_spec_text(tmp_path, """
[options]
duration = 0.5
[fixed]
"fault.onset" = 0.2
"fault.kappa" = 0.3
"fault.rate" = 400.0
"fault.period" = 0.1
"dq0" = [0.1, 0.0, -0.1]
[grid.fault]
kind = ["none", "loe", "drift", "intermittent", "stuck"]
[grid.payload]
profile = ["constant", "ramp"]
[gains.aft2bc]
c1 = [[10.0, 12.0, 14.0]]
""")
    res = run_campaign(spec, tmp_path / "out", LocalExecutor(1), progress=False, plot=False)
    rows = read_results(tmp_path / "out", spec)
    assert len(rows) == 10 and {r["status"] for r in rows} == {"ok"}
    assert rows[0]["gains.aft2bc.c1"] == [10.0, 12.0, 14.0]
    for row, run in zip(rows[::3], spec.runs()[::3]):
        _check_row(row, run.params, spec.options, ClosedFormPlant(), 1e-9)
    assert np.isnan(rows[0]["recovery_time_1"])  # no fault: no fault indices
    assert res.ran == 10


def load_spec_text(tmp_path, text):
    path = tmp_path / "spec.toml"
    path.write_text(text)
    return load_spec(path)


def test_a_second_campaign_on_the_same_out_dir_is_refused(tmp_path, hold_lock):
    hold_lock(tmp_path / ".lock")
    with pytest.raises(RuntimeError, match="another campaign is running"):
        run_campaign(SPEC, tmp_path, LocalExecutor(1), progress=False)
    assert not (tmp_path / RESULTS).exists()


def test_a_seed_past_2_53_reads_back_as_itself(tmp_path):
    """read_results gave seeds as floats: 2**53 + 1 came back as 2**53, another seed."""
    from puma_ftc.simulate import SimOptions, run
    seed = 2 ** 53 + 1
    spec = {"options": {"duration": 0.05},
            "fixed": {"scenario": "test2", "controller": "pid", "fault.kind": "none",
                      "noise.dq": 1e-3}, "grid": {"seed": [3, seed]}}
    run_campaign(spec, tmp_path, LocalExecutor(1), progress=False, plot=False)
    rows = read_results(tmp_path, spec)
    assert [r["seed"] for r in rows] == [3, seed] and type(rows[1]["seed"]) is int
    again = run("test2-nofault", "pid", options=SimOptions(duration=0.05, noise_dq=1e-3,
                                                            seed=rows[1]["seed"]))
    assert np.array_equal(_metrics_of(rows[1])["IAE"], metrics.of_trace(again)["IAE"])


def test_a_row_with_default_parameters_is_puma_ftc_run(tmp_path):
    """scenario + controller + [options] only: the numbers of `puma-ftc run test2
    --controller ctc --duration 3.5` (simulate.run, Pinocchio plant), to the last bit."""
    from puma_ftc.simulate import SimOptions, run
    spec = {"options": {"duration": 3.5}, "fixed": {"scenario": "test2", "controller": "ctc"}}
    run_campaign(spec, tmp_path, LocalExecutor(1), progress=False, plot=False)
    (row,) = read_results(tmp_path)
    expected = metrics.of_trace(run("test2", "ctc", options=SimOptions(duration=3.5)))
    got = _metrics_of(row)
    for key, value in expected.items():
        assert np.array_equal(got[key], value), key


def test_a_row_with_a_model_error_runs_ctc_on_that_nominal_model(tmp_path):
    """model.scale and model.armature_scale: the numbers of simulate.run with a ctc built
    on robot.with_model_error(load_puma(), 0.8, 0), and not those of the exact model."""
    from puma_ftc.controllers import make_controller
    from puma_ftc.robot import with_model_error
    from puma_ftc.simulate import SimOptions, run
    spec = {"options": {"duration": 3.5},
            "fixed": {"scenario": "test2", "controller": "ctc", "model.armature_scale": 0.0},
            "grid": {"model.scale": [0.8, 1.0]}}
    run_campaign(spec, tmp_path, LocalExecutor(1), progress=False, plot=False)
    rows = {r["model.scale"]: r for r in read_results(tmp_path)}
    ctc = make_controller("ctc", with_model_error(load_puma(), 0.8, 0.0))
    expected = metrics.of_trace(run("test2", ctc, options=SimOptions(duration=3.5)))
    for key, value in expected.items():
        assert np.array_equal(_metrics_of(rows[0.8])[key], value), key
    assert not np.allclose(_metrics_of(rows[1.0])["IAE"], expected["IAE"])


@pytest.mark.parametrize("name", ["aft2bc", "aft1bc", "pid", "ctc", "asofntsm"])
def test_a_row_without_gains_is_the_registered_default(name):
    from puma_ftc.controllers import make_controller
    assert build_controller({"controller": name}).gains == make_controller(name, load_puma()).gains


def test_row_gains_replace_fields_of_the_twins_own_defaults():
    from puma_ftc.controllers import AFT1BC_GAINS
    row = build_controller({"controller": "aft1bc", "gains.aft1bc.c1": 12.0})
    assert row.gains.c1 == 12.0
    assert row.gains.e1_scale == AFT1BC_GAINS.e1_scale  # not AFT2BC's 0.2 on type-1 sets


def test_campaign_main_reports_a_directory_given_as_spec(tmp_path, capsys):
    assert main([str(tmp_path), "--out", str(tmp_path / "out")]) == 2
    assert "puma-ftc campaign: error:" in capsys.readouterr().err


def test_a_refused_rerun_leaves_the_out_dir_as_it_was(tmp_path):
    """Another spec's columns are refused before anything is written: spec.toml still
    describes results.csv."""
    first, other = tmp_path / "a.toml", tmp_path / "b.toml"
    first.write_text('[options]\nduration = 0.2\n[fixed]\nscenario = "test2"\ncontroller = "pid"\n'
                     '"fault.kind" = "none"\n')
    other.write_text(first.read_text() + '"noise.dq" = 1e-4\n')
    out = tmp_path / "out"
    run_campaign(load_spec(first), out, LocalExecutor(1), progress=False, plot=False)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    with pytest.raises(SpecError, match=r"other columns than this spec \(this spec adds "
                                        r"noise.dq\): the parameters set, or the "
                                        r"table's metrics .*, differ; use another --out"):
        run_campaign(load_spec(other), out, LocalExecutor(1), progress=False, plot=False)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    run_campaign(load_spec(other), tmp_path / "out2", LocalExecutor(1), progress=False,
                 plot=False)
    with pytest.raises(SpecError, match=r"other columns than this spec \(the table has "
                                        r"noise.dq, this spec not\)"):
        run_campaign(load_spec(first), tmp_path / "out2", LocalExecutor(1), progress=False,
                     plot=False)


def test_a_heat_map_cell_where_every_run_diverged_is_readable():
    """Its "-" and divergence count in black on light grey, not white on white."""
    import matplotlib
    from puma_ftc.campaign_plot import _heatmaps
    rows = [{"controller": "pid", "fault.scale": s, "status": st, "IAE_1": v, "IAE_2": v,
             "IAE_3": v} for s, st, v in ((1.0, "ok", 0.1), (30.0, "diverged", float("nan")))]
    fig = _heatmaps(rows, [("pid", None)], "fault.scale", None, "IAE")
    ax = fig.axes[0]
    (dead,) = [t for t in ax.texts if "div." in t.get_text()]
    assert dead.get_text() == "-\n1 div."
    bad = ax.images[0].cmap.get_bad()
    assert sum(matplotlib.colors.to_rgba(dead.get_color())[:3]) < 1.5  # dark text
    assert bad[3] == 1.0 and min(bad[:3]) > 0.5  # an opaque light background
    matplotlib.pyplot.close(fig)


def test_many_heat_maps_wrap_onto_rows():
    """Six controllers' heat maps were one row, 2828 x 386 px; now at most three a row, the
    last row's empty place removed, each row labelled."""
    import matplotlib
    from puma_ftc.campaign_plot import PANELS_PER_ROW, _heatmaps
    names = ["aft2bc", "aft1bc", "pid", "smc", "rfntsm"]
    rows = [{"controller": c, "fault.scale": s, "status": "ok", "IAE_1": s, "IAE_2": s,
             "IAE_3": s} for c in names for s in (0.5, 1.0)]
    fig = _heatmaps(rows, [(c, None) for c in names], "fault.scale", None, "IAE")
    panels, bars = fig.axes[:5], fig.axes[5:]
    assert PANELS_PER_ROW == 3 and len(bars) == 5  # a colour bar each, and no sixth panel
    assert [ax.get_title() for ax in panels] == names
    assert [ax.get_subplotspec().rowspan.start for ax in panels] == [0, 0, 0, 1, 1]
    assert [ax.get_ylabel() for ax in panels] == ["(no y axis)", "", "", "(no y axis)", ""]
    width, height = fig.get_size_inches()
    assert width < 13 and height > 6  # was 5 panels wide and one high
    matplotlib.pyplot.close(fig)
    six = _heatmaps(rows + [{**r, "controller": "asofntsm"} for r in rows[:2]],
                    [(c, None) for c in names + ["asofntsm"]], "fault.scale", None, "IAE")
    assert len(six.axes) == 12 and six.get_size_inches()[1] == height  # two full rows
    matplotlib.pyplot.close(six)


SMALL = ('[options]\nduration = 0.2\n[fixed]\nscenario = "test2"\n"fault.kind" = "none"\n'
         '[grid]\ncontroller = ["pid", "aft2bc"]\n')


def test_figures_are_drawn_where_they_show_something_and_the_command_says_which(tmp_path,
                                                                                 capsys):
    """No fault and no swept parameter but controller: recovery_time.png was an empty box
    plot ("0/0 recover"), and nothing said why no heat map was drawn."""
    spec = tmp_path / "small.toml"
    spec.write_text(SMALL)
    assert main([str(spec), "--out", str(tmp_path / "small"), "--workers", "1", "--quiet"]) == 0
    assert "figures: none (no heat map: the grid sweeps no scalar parameter besides controller" \
        in capsys.readouterr().out
    assert not list((tmp_path / "small").glob("*.png"))
    out, swept = tmp_path / "out", SMALL.replace('"fault.kind" = "none"\n', '"fault.onset" = 0.1\n')
    res = run_campaign(parse_spec(tomllib.loads(swept + '"fault.scale" = [0.5, 1.0]\n')), out,
                       LocalExecutor(1), progress=False)
    assert sorted(p.name for p in res.figures) == ["recovery_time.png", "sweep_IAE.png"]
    (out / "sweep_mine.png").write_bytes(b"mine")  # named like a campaign's figure
    spec.write_text(swept + '"fault.scale" = [1.0]\n')  # a narrower spec: no heat map
    assert main([str(spec), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    assert capsys.readouterr().out.endswith(  # the wider spec's heat map, of other rows: gone
        "figures: recovery_time.png (no heat map: the grid sweeps no scalar parameter besides "
        "controller; [plot] x names one)\nremoved 1 figure of an earlier call (sweep_IAE.png)\n")
    assert main([str(spec), "--out", str(out), "--no-plot", "--quiet"]) == 0
    assert capsys.readouterr().out.endswith(
        "removed 1 figure of an earlier call (recovery_time.png)\n")
    assert sorted(p.name for p in out.glob("*.png")) == ["sweep_mine.png"]


def test_a_rerun_under_other_options_or_plant_is_refused_naming_them(tmp_path):
    """Every key changes with [options], so the old rows would stay beside the new ones
    with the same parameter columns: two experiments in one table."""
    out = tmp_path / "out"
    run_campaign(parse_spec(tomllib.loads(SMALL)), out, LocalExecutor(1), progress=False, plot=False)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    for text, named in ((SMALL.replace("0.2", "0.3"), "duration: 0.2 -> 0.3"),
                        (SMALL.replace("[options]\n", "[options]\nrate = 1000.0\n"),
                         "rate: default -> 1000.0"),
                        ("[campaign]\nplant = \"pinocchio\"\n" + SMALL, "plant: auto -> pinocchio")):
        with pytest.raises(SpecError, match="other .options. or campaign.plant") as exc:
            run_campaign(parse_spec(tomllib.loads(text)), out, LocalExecutor(1), progress=False,
                         plot=False)
        assert named in str(exc.value)
        assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    res = run_campaign(parse_spec(tomllib.loads(SMALL)), out, LocalExecutor(1), progress=False)
    assert (res.ran, res.skipped) == (0, 2)  # the same conditions resume
    for rows_left in ("the header alone", "no file"):  # nothing to mix with: start afresh
        if rows_left == "no file":
            (out / RESULTS).unlink()
        else:
            header = (out / RESULTS).read_text().splitlines()[0]
            (out / RESULTS).write_text(header + "\n")
        duration = 0.3 if rows_left == "no file" else 0.25
        res = run_campaign(parse_spec(tomllib.loads(SMALL.replace("0.2", str(duration)))),
                           out, LocalExecutor(1), progress=False, plot=False)
        assert (res.ran, res.skipped) == (2, 0), rows_left
        assert json.loads((out / "conditions.json").read_text())["options"] == \
            {"duration": duration}


def test_rows_carry_their_index_in_the_current_spec(tmp_path):
    out = tmp_path / "out"
    run_campaign(parse_spec(tomllib.loads(SMALL)), out, LocalExecutor(1), progress=False, plot=False)
    wider = parse_spec(tomllib.loads(SMALL.replace('["pid", "aft2bc"]', '["ctc", "pid", "aft2bc"]')))
    res = run_campaign(wider, out, LocalExecutor(1), progress=False, plot=False)
    assert (res.ran, res.skipped) == (1, 2)
    assert [(r["run"], r["controller"]) for r in res.rows] == [("0", "ctc"), ("1", "pid"), ("2", "aft2bc")]
    assert [(r["run"], r["controller"]) for r in read_results(out, wider)] == \
        [(0, "ctc"), (1, "pid"), (2, "aft2bc")]
    # an index, as the file writes it: an int (it was a float), with a spec and without
    assert {type(r["run"]) for r in read_results(out, wider) + read_results(out)} == {int}
    with open(out / RESULTS, newline="") as f:  # the file keeps the index it was written with
        assert [(r["run"], r["controller"]) for r in csv.DictReader(f)] == \
            [("0", "pid"), ("1", "aft2bc"), ("0", "ctc")]
    narrower = parse_spec(tomllib.loads(SMALL.replace('["pid", "aft2bc"]', '["pid"]')))
    res = run_campaign(narrower, out, LocalExecutor(1), progress=False, plot=False)
    assert (res.ran, res.skipped) == (0, 1)  # this spec's rows done, not the table's three


def test_a_dict_spec_is_copied_to_spec_toml(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "spec.toml").write_text("# a stale copy from another spec\n")
    run_campaign(SPEC, out, LocalExecutor(1), progress=False, plot=False)
    assert tomllib.loads((out / "spec.toml").read_text()) == SPEC
    assert [r.key for r in load_spec(out / "spec.toml").runs()] == [r.key for r in parse_spec(SPEC).runs()]


def test_heat_map_cells_count_runs_that_never_recover():
    """Never recovering is an outcome, not missing data: kept in the median, counted."""
    import math

    import matplotlib
    from puma_ftc.campaign_plot import _heatmaps
    rows = [{"controller": "pid", "status": "ok", "fault.scale": s, "recovery_time_1": r,
             "recovery_time_2": 0.1, "recovery_time_3": 0.1}
            for s, r in ((1.0, 0.2), (1.0, math.inf), (1.0, math.inf), (2.0, math.inf), (3.0, 0.3))]
    fig = _heatmaps(rows, [("pid", None)], "fault.scale", None, "recovery_time")
    texts = [t.get_text() for t in fig.axes[0].texts]
    assert texts == ["never\n2 never", "never\n1 never", "0.3"]
    assert "slowest joint" in fig.axes[-1].get_ylabel()
    matplotlib.pyplot.close(fig)


def test_heat_map_cells_count_runs_that_never_left_the_band():
    """A recovery time of 0 (never left the band) is kept in the median and counted, so a
    cell's 0 reads as what it is; a panel without a finite cell has no colour scale."""
    import math

    import matplotlib
    from puma_ftc.campaign_plot import _heatmaps
    rows = [{"controller": c, "status": "ok", "fault.scale": s, "recovery_time_1": r,
             "recovery_time_2": r, "recovery_time_3": r}
            for c, s, r in (("pid", 1.0, 0.0), ("pid", 1.0, 0.0), ("pid", 1.0, 0.4),
                            ("pid", 2.0, 0.3), ("ctc", 1.0, math.inf), ("ctc", 2.0, math.inf))]
    fig = _heatmaps(rows, [("pid", None), ("ctc", None)], "fault.scale", None, "recovery_time")
    assert [t.get_text() for t in fig.axes[0].texts] == ["0\n2 in band", "0.3"]
    assert [t.get_text() for t in fig.axes[1].texts] == ["never\n1 never"] * 2
    bars = fig.axes[2:]
    assert len(bars[0].get_yticks()) > 0 and "(median)" in bars[0].get_ylabel()
    assert len(bars[1].get_yticks()) == 0 and bars[1].get_ylabel() == "no finite cell"
    matplotlib.pyplot.close(fig)


def test_plot_y_alone_takes_the_first_swept_axis_as_x():
    spec = parse_spec({"grid": {"fault.scale": [1.0, 2.0], "fault.onset": [5.0, 6.0]},
                       "plot": {"y": "fault.onset"}})
    from puma_ftc.campaign_spec import plot_axes
    assert plot_axes(spec.grid, spec.plot) == ("fault.scale", "fault.onset")


def test_gains_are_canonical_so_one_gain_has_one_key_and_bools_read_back(tmp_path):
    """400 and 400.0 are one run (as 1 and 1.0 of a parameter are); a bool gain's table
    reads back (it was the string "True", which float() refused after every run)."""
    def keys(value):
        return [r.key for r in parse_spec({"gains": {"aft2bc": {"c2": value}}}).runs()]
    assert keys([400]) == keys([400.0]) and keys([400, 500]) == keys([400.0, 500.0])
    spec = parse_spec({"gains": {"aft2bc": {"n_sets": [5.0], "c1": [[10, 10, 12]]}}})
    params = spec.runs()[0].params
    assert params["gains.aft2bc.n_sets"] == 5 and type(params["gains.aft2bc.n_sets"]) is int
    assert params["gains.aft2bc.c1"] == [10.0, 10.0, 12.0]
    spec = parse_spec(tomllib.loads(
        '[options]\nduration = 0.2\n[fixed]\ncontroller = "backstepping"\n'
        '"fault.onset" = 0.1\n[gains.backstepping]\ncross_term = [true, false]\n'))
    out = tmp_path / "out"
    res = run_campaign(spec, out, LocalExecutor(1), progress=False)
    assert not res.errors and len(res.rows) == 2
    assert [r["gains.backstepping.cross_term"] for r in read_results(out, spec)] == [True, False]


def test_axes_in_another_order_resume_the_same_table(tmp_path):
    """The same parameters in another order: the file's columns are kept, nothing reruns."""
    text = ('[options]\nduration = 0.2\n[fixed]\nscenario = "test2"\n[grid]\n'
            'controller = ["pid", "aft2bc"]\n"fault.scale" = [0.5, 1.0]\n'
            '"fault.onset" = [0.1]\n')
    out = tmp_path / "out"
    first = run_campaign(parse_spec(tomllib.loads(text)), out, LocalExecutor(1), progress=False,
                         plot=False)
    header = (out / RESULTS).read_text().splitlines()[0]
    lines = text.splitlines()
    reordered = "\n".join(lines[:5] + [lines[7], lines[6], lines[5]]) + "\n"
    spec = parse_spec(tomllib.loads(reordered))
    assert spec.params() != parse_spec(tomllib.loads(text)).params()
    again = run_campaign(spec, out, LocalExecutor(1), progress=False, plot=False)
    assert (again.ran, again.skipped) == (0, 4)
    assert (out / RESULTS).read_text().splitlines()[0] == header
    assert {r["key"] for r in again.rows} == {r["key"] for r in first.rows}


def test_a_dask_executor_plans_for_the_cluster_s_threads():
    """It planned for 2 workers whatever the cluster (it had no ``workers``)."""
    try:
        import distributed
    except ImportError as exc:
        pytest.fail(f"{exc}: pip install -e '.[dev]' (dask[distributed])")
    from puma_ftc.executors import DaskExecutor
    with distributed.LocalCluster(n_workers=2, threads_per_worker=2, processes=False,
                                  host="127.0.0.1", protocol="tcp://",
                                  dashboard_address="127.0.0.1:0",
                                  worker_dashboard_address="127.0.0.1:0") as cluster, \
            distributed.Client(cluster) as client:
        assert DaskExecutor(client).workers == 4


def test_cli_refuses_an_option_of_the_other_executor(tmp_path, capsys):
    spec = tmp_path / "spec.toml"
    spec.write_text(SMALL)
    for flags, why in ((["--scheduler", "tcp://127.0.0.1:1"], "--scheduler is for --executor dask"),
                       (["--executor", "dask", "--scheduler", "tcp://127.0.0.1:1", "--workers",
                         "3"], "--workers is for --executor local")):
        assert main([str(spec), "--out", str(tmp_path / "o"), *flags]) == 2
        assert why in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_a_heat_map_over_a_gain_sorts_its_values_and_labels_other_controllers_unset():
    import matplotlib
    from puma_ftc.campaign_plot import _heatmaps
    rows = [{"controller": c, "gains.aft2bc.c2": g, "status": "ok", "IAE_1": 1.0, "IAE_2": 1.0,
             "IAE_3": 1.0} for c, g in (("pid", ""), ("aft2bc", 500.0), ("aft2bc", 400.0),
                                         ("aft2bc", 450.0))]
    fig = _heatmaps(rows, [("pid", None), ("aft2bc", None)], "gains.aft2bc.c2", None, "IAE")
    assert [t.get_text() for t in fig.axes[0].get_xticklabels()] == ["400", "450", "500", "unset"]
    matplotlib.pyplot.close(fig)


def test_fault_end_reaches_every_fault_kind():
    """fault.end was used by additive and intermittent faults alone."""
    for kind in ("additive", "intermittent", "loe", "drift", "stuck"):
        p = {"scenario": "test1", "controller": "pid", "fault.kind": kind, "fault.onset": 1.0,
             "fault.end": 2.0}
        fault = build_scenario(p, 3.0).fault
        assert list(fault.end) == [2.0] * 3 and fault.active(1.25).all(), kind
        assert not fault.active(2.0).any(), kind
    spec = parse_spec({"options": {"duration": 3.0}, "fixed": {"fault.kind": "stuck",
                                                                "fault.onset": 1.0},
                       "grid": {"fault.end": [2.0, 2.5], "controller": ["pid"]}})
    assert [r.params["fault.end"] for r in spec.runs()] == [2.0, 2.5]  # used: not refused
