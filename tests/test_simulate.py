"""The closed loop: accuracy, determinism, files, backends, and errors."""

import dataclasses
import json
import os
import re
import select
import signal
import subprocess
import sys
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from puma_ftc import cli, cli_playback, cli_util, faults, metrics
from puma_ftc.controllers import PID, ComputedTorque, ComputedTorqueGains, Controller, PIDGains, make_controller
from puma_ftc.faults import Additive, NoFault
from puma_ftc.payloads import CallablePayload, ConstantPayload
from puma_ftc.plant import ClosedFormPlant, PinocchioPlant, make_plant
from puma_ftc.reference import Constant, Sinusoid
from puma_ftc.robot import Robot, load_puma
from puma_ftc.scenarios import Scenario, get_scenario, test1, test2
from puma_ftc.simulate import SimOptions, SimulationDiverged, simulate
from puma_ftc.trace import Trace


@pytest.fixture
def robot():
    return load_puma()


@pytest.fixture(scope="module")
def nominal():
    return load_puma()


CTC_GAINS = ComputedTorqueGains(kp=400.0, kd=40.0)  # the gains the numbers below were measured with


class ConstantTorque(Controller):
    name = "constant"

    def __init__(self, u):
        self.u = np.asarray(u, float)

    def step(self, t, q, dq, qd, dqd, ddqd):
        return self.u


def test_computed_torque_on_exact_plant_leaves_only_the_zoh_residual(nominal):
    # Measured in this test's window (3 s <= t <= 6 s, after the 0.3 rad initial error has
    # decayed): max |e| is 7.8e-6 rad at 1 kHz and 3.9e-6 at 2 kHz (joint 3; over 3-10 s:
    # 1.1e-5 and 5.5e-6): the zero-order hold's residual, first order in the sample time.
    worst = {}
    for rate in (1000.0, 2000.0):
        tr = simulate(load_puma(), ComputedTorque(nominal, CTC_GAINS), get_scenario("test1-nominal"),
                      SimOptions(rate=rate, duration=6.0))
        worst[rate] = np.abs(tr.error[tr.t >= 3.0]).max()
        assert np.abs(tr.error[0]).max() > 0.25  # the transient is real
    assert worst[1000.0] < 1.5e-5
    assert worst[2000.0] < 1e-5
    assert 1.8 < worst[1000.0] / worst[2000.0] < 2.2


def test_computed_torque_with_payload_and_fault_does_not_track(nominal):
    tr = simulate(load_puma(), ComputedTorque(nominal, CTC_GAINS), get_scenario("test1"))
    e = np.abs(tr.error)
    # Measured: 0.057 rad (joint 3) before the fault from the payload alone, 0.64 rad after.
    assert e[(tr.t >= 3) & (tr.t < 12)].max() > 1e-2
    assert e[tr.t >= 13].max() > 0.3


def _free_swing(rate):
    sc = Scenario("swing", Constant([0.0, 0.0, 0.0]), ConstantPayload(2.0), NoFault(),
                  q0=[0.2, 0.4, -0.3], duration=1.0)
    tr = simulate(load_puma(), ConstantTorque([5.0, 30.0, 10.0]), sc, SimOptions(rate=rate))
    return np.concatenate([tr.q[-1], tr.dq[-1]])


def test_rk4_converges_at_fourth_order():
    exact = _free_swing(3200.0)
    errs = [np.abs(_free_swing(r) - exact).max() for r in (100.0, 200.0, 400.0)]
    assert errs[0] > 1e-9  # the comparison is not below round-off
    for coarse, fine in zip(errs, errs[1:]):
        assert 12.0 < coarse / fine < 20.0


def test_same_seed_same_trace_and_noise_matters(nominal):
    opts = SimOptions(duration=4.0, noise_q=1e-4, noise_dq=1e-3, seed=7)
    a = simulate(load_puma(), make_controller("pid"), get_scenario("test2"), opts)
    b = simulate(load_puma(), make_controller("pid"), get_scenario("test2"), opts)
    assert a == b
    assert np.array_equal(a.u_cmd, b.u_cmd)
    c = simulate(load_puma(), make_controller("pid"), get_scenario("test2"),
                 SimOptions(duration=4.0, noise_q=1e-4, noise_dq=1e-3, seed=8))
    assert not np.array_equal(a.u_cmd, c.u_cmd)


class _Seen(PID):
    """PID that keeps the measured q and q̇ it was given."""

    def reset(self, n, dt, batch=None):
        super().reset(n, dt, batch)
        self.seen = []

    def step(self, t, q, dq, qd, dqd, ddqd):
        self.seen.append((q.copy(), dq.copy()))
        return super().step(t, q, dq, qd, dqd, ddqd)


def _measured(noise_q, noise_dq, duration=0.1, seed=5):
    c, sc = _Seen(), test1(fault=False, duration=duration)
    tr = simulate(ClosedFormPlant(), c, sc, SimOptions(duration=duration, noise_q=noise_q,
                                                       noise_dq=noise_dq, seed=seed))
    q, dq = (np.array(x) for x in zip(*c.seen))
    return q - tr.q, dq - tr.dq


def test_the_speed_noise_of_a_seed_does_not_depend_on_noise_q():
    # q's draws are made whatever noise_q: a sweep of noise_q pairs the q̇ noise (it did not
    # when noise_q was 0, which skipped them)
    q_none, dq_alone = _measured(0.0, 1e-3)
    q_both, dq_both = _measured(1e-4, 1e-3)
    assert np.array_equal(dq_alone, dq_both) and np.abs(dq_both).max() > 1e-4
    q_alone, dq_none = _measured(1e-4, 0.0)
    assert np.array_equal(q_alone, q_both) and np.abs(q_both).max() > 1e-5
    assert not q_none.any() and not dq_none.any()
    # the stream layout SimOptions states: q's rows × n normals, then q̇'s
    z = np.random.default_rng(5).standard_normal((2, 101, 3))
    assert np.allclose(q_alone, 1e-4 * z[0], atol=1e-15)
    assert np.allclose(dq_both, 1e-3 * z[1], atol=1e-15)


def test_trace_save_load_roundtrip_and_csv(tmp_path):
    tr = simulate(load_puma(), make_controller("pid"), get_scenario("test1-nofault"), SimOptions(duration=0.5))
    path = tr.save(tmp_path / "run" / "trace.npz")
    back = Trace.load(path)
    assert back == tr
    assert back.diagnostics.keys() == {"integral"}
    assert Trace.load(tmp_path / "run") == tr  # a run directory works too
    tr.save(tmp_path / "bare")  # written as bare.npz, and read back under the same name
    assert Trace.load(tmp_path / "bare") == tr
    csv = tr.to_csv(tmp_path / "trace.csv")
    header = csv.read_text().splitlines()[0].split(",")
    assert header[:4] == ["t", "q1", "q2", "q3"] and header[-4:] == [
        "ddq_ref3", "integral1", "integral2", "integral3"]
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert data.shape == (tr.t.size, len(header))
    assert np.allclose(data[:, 1:4], tr.q, rtol=1e-9, atol=1e-12)
    with pytest.raises(ValueError, match="CSV file .* cannot be read back as a trace"):
        Trace.load(csv)
    with pytest.raises(ValueError, match="a CSV export is Trace.to_csv"):
        tr.save(tmp_path / "a.csv")


def test_every_csv_column_is_its_own_signal_and_the_error_is_q_d_minus_q(tmp_path):
    """With a torque limit and a fault, u_applied differs from u_cmd: each column of the CSV
    export holds its own signal (u_cmd twice passed); e1 = q_d − q, Eq. (8)."""
    from puma_ftc.faults import Additive
    scenario = get_scenario("test1-nofault").replace(fault=Additive(30.0, onset=0.05, n=3))
    tr = simulate(load_puma(), make_controller("pid"), scenario,
                  SimOptions(duration=0.1, torque_limit=2000.0))
    assert not np.allclose(tr.u_applied, tr.u_cmd)
    header = (csv := tr.to_csv(tmp_path / "t.csv")).read_text().splitlines()[0].split(",")
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    for key in ("q", "dq", "q_ref", "dq_ref", "ddq_ref", "u_cmd", "u_applied"):
        cols = [header.index(f"{key}{j}") for j in (1, 2, 3)]
        assert np.allclose(data[:, cols], getattr(tr, key), rtol=1e-9, atol=1e-9), key
    cols = [header.index(f"integral{j}") for j in (1, 2, 3)]
    assert np.abs(tr.diagnostics["integral"]).max() > 0
    assert np.allclose(data[:, cols], tr.diagnostics["integral"], rtol=1e-9, atol=1e-12)
    assert np.array_equal(data[:, header.index("payload")], tr.payload)
    assert np.array_equal(data[:, [header.index(f"fault{j}") for j in (1, 2, 3)]],
                          tr.fault_active.astype(float))
    # Test 1 starts above its reference (q(0) = q_d(0) + [0.30, 0.25, 0.30] rad): e1(0) < 0
    assert np.allclose(tr.error[0], [-0.3002, -0.2496, -0.3002], atol=1e-4)


def test_a_hand_built_trace_with_arrays_of_other_lengths_is_refused_naming_the_shapes(tmp_path):
    """Measured data of one's own as a Trace: a q of 50 rows beside t of 100 failed later,
    in the metrics, with numpy's 'operands could not be broadcast together'."""
    N = 100
    t, z, flags = np.arange(N) * 1e-3, np.zeros((N, 3)), np.zeros((N, 3), bool)
    good = Trace(list(t), z, z, z + 0.1, z, z, z, z, np.zeros(N), flags)
    assert isinstance(good.t, np.ndarray) and good.n == 3
    assert np.allclose(metrics.of_trace(good)["IAE"], 0.1 * (N - 1) * 1e-3)
    for changed, shown in (({"q": z[:50]}, r"q \(50, 3\)"), ({"u_cmd": z[:, :2]}, r"u_cmd \(100, 2\)"),
                           ({"payload": np.zeros(N - 1)}, r"payload \(99,\)"),
                           ({"fault_active": flags[:, :1]}, r"fault_active \(100, 1\)"),
                           ({"t": np.zeros((N, 1))}, r"t \(100, 1\)")):
        with pytest.raises(ValueError, match="its arrays do not fit together .*" + shown):
            dataclasses.replace(good, **changed)
    with pytest.raises(ValueError, match=r"diagnostics need one row per sample of t \(100,\)"):
        dataclasses.replace(good, diagnostics={"theta": np.zeros((5, 3))})
    damaged = tmp_path / "damaged.npz"
    good.save(damaged)
    with np.load(damaged) as f:
        stored = dict(f)
    stored["dq"] = stored["dq"][:10]
    np.savez(damaged, **stored)
    with pytest.raises(ValueError, match=r"not a readable puma-ftc trace.*dq \(10, 3\)"):
        Trace.load(damaged)


def test_meta_records_the_run_s_duration_and_small_payload_tables_in_full():
    from puma_ftc.payloads import StaircasePayload
    times = tuple(float(k) * 0.01 for k in range(10))
    masses = tuple(float(k) + 0.5 for k in range(10))
    scenario = get_scenario("test1-nofault").replace(payload=StaircasePayload(times, masses))
    tr = simulate(load_puma(), make_controller("pid"), scenario, SimOptions(duration=0.05))
    assert tr.meta["duration"] == 0.05  # the run's, not the scenario's 25 s
    assert all(repr(m) in tr.meta["payload"] for m in masses)  # 20 numbers: in full
    assert "sha256" not in tr.meta["payload"]


def test_trace_names_with_dots_do_not_overwrite_each_other(tmp_path):
    a = simulate(load_puma(), make_controller("pid"), get_scenario("test1-nofault"), SimOptions(duration=0.1))
    b = simulate(load_puma(), make_controller("pid", gains={"kp": 4000.0}),
                 get_scenario("test1-nofault"), SimOptions(duration=0.1))
    assert a.save(tmp_path / "kp_0.5").name == "kp_0.5.npz"
    assert b.save(tmp_path / "kp_0.7").name == "kp_0.7.npz"
    assert Trace.load(tmp_path / "kp_0.5") == a and Trace.load(tmp_path / "kp_0.7.npz") == b
    (tmp_path / "run").mkdir()
    assert a.save(tmp_path / "run") == tmp_path / "run" / "trace.npz"  # as load reads it


def test_numpy_values_in_meta_are_saved_as_numbers(tmp_path):
    tr = simulate(load_puma(), make_controller("pid"), get_scenario("test1-nofault"), SimOptions(duration=0.01))
    tr.meta.update(trial=np.int64(7), gains=np.array([1.5, 2.0]), ok=np.bool_(True))
    back = Trace.load(tr.save(tmp_path / "a"))
    assert back.meta["trial"] == 7 and back.meta["gains"] == [1.5, 2.0] and back.meta["ok"] is True
    tr.meta["robot_obj"] = object()
    with pytest.raises(TypeError, match="trace meta holds a object"):
        tr.save(tmp_path / "b")
    assert not list(tmp_path.glob("*b*"))  # nothing written
    del tr.meta["robot_obj"]
    tr.diagnostics["short"] = np.zeros(3)  # saved, then loaded back as shape (3,)
    with pytest.raises(ValueError, match=r"diagnostics need one row per sample of t \(11,\): "
                                         r"\{'short': \(3,\)\}"):
        tr.save(tmp_path / "c")
    assert not list(tmp_path.glob("*c*"))
    del tr.diagnostics["short"]
    arrays = {k: v for k, v in np.load(tr.save(tmp_path / "d.npz")).items()}
    np.savez(tmp_path / "e.npz", **arrays, **{"diag/short": np.zeros(3)})
    with pytest.raises(ValueError, match="not a readable puma-ftc trace: its diagnostics need"):
        Trace.load(tmp_path / "e.npz")


def test_damaged_trace_files_are_a_clear_value_error(tmp_path):
    tr = simulate(load_puma(), make_controller("pid"), get_scenario("test1-nofault"), SimOptions(duration=0.1))
    good = tr.save(tmp_path / "good.npz").read_bytes()
    bad = tmp_path / "bad.npz"
    for content, why in [(good[:len(good) // 2], "not a readable puma-ftc trace"),
                         (b"hello, not a zip", "not a .npz .zip. file")]:
        bad.write_bytes(content)
        with pytest.raises(ValueError, match=why):
            Trace.load(bad)
    arrays = dict(np.load(tmp_path / "good.npz"))
    for meta, why in [("{not json", "not a readable"), ("[1, 2]", "metadata is a list")]:
        np.savez(bad, **{**arrays, "meta": np.array(meta)})
        with pytest.raises(ValueError, match=why):
            Trace.load(bad)
    np.savez(bad, t=arrays["t"])
    with pytest.raises(ValueError, match="missing"):
        Trace.load(bad)
    for key, value in (("t", arrays["t"][:5]), ("q", arrays["q"][:, :2]),
                       ("payload", arrays["payload"][:, None])):
        np.savez(bad, **{**arrays, key: value})
        with pytest.raises(ValueError, match="do not fit together"):
            Trace.load(bad)
    with pytest.raises(FileNotFoundError):
        Trace.load(tmp_path / "nothing")


def test_a_trace_load_could_not_read_is_not_written(tmp_path):
    tr = simulate(load_puma(), make_controller("pid"), get_scenario("test1-nofault"),
                  SimOptions(duration=0.01))
    tr.diagnostics["ragged"] = np.array([np.zeros(2), np.zeros(3)], dtype=object)
    with pytest.raises(ValueError, match=r"\['diag/ragged'\] hold Python objects"):
        tr.save(tmp_path / "a")
    assert not list(tmp_path.iterdir())  # nothing written
    del tr.diagnostics["ragged"]
    assert tr.save(tmp_path / "X.NPZ").name == "X.NPZ"  # suffixes in any case
    assert Trace.load(tmp_path / "X.NPZ") == tr
    with pytest.raises(ValueError, match="Trace.save writes .npz"):
        tr.save(tmp_path / "X.CSV")
    (tmp_path / "X.CSV").write_text("t\n0\n")
    with pytest.raises(ValueError, match="is a CSV file .a Trace.to_csv export, or a campaign's "
                                         "results.csv."):
        Trace.load(tmp_path / "X.CSV")


def test_save_is_atomic(tmp_path, monkeypatch):
    tr = simulate(load_puma(), make_controller("pid"), get_scenario("test1-nofault"), SimOptions(duration=0.1))
    path = tr.save(tmp_path / "trace.npz")
    before = path.read_bytes()

    def crash(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", crash)
    with pytest.raises(OSError, match="disk full"):
        tr.save(path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["trace.npz"]


def test_backends_track_alike(nominal):
    sc = get_scenario("test1-nofault")
    opts = SimOptions(duration=1.0)
    a = simulate(PinocchioPlant(load_puma()), make_controller("ctc", nominal), sc, opts)
    b = simulate(ClosedFormPlant(), make_controller("ctc", nominal), sc, opts)
    assert b.meta["plant"] == "closed-form"
    # The two models agree to 1e-13 (test_plant); in closed loop over 1 s, measured 1e-12.
    assert np.abs(a.q - b.q).max() < 1e-9
    assert np.abs(a.u_cmd - b.u_cmd).max() < 1e-6


def test_payload_and_fault_reach_the_plant(robot):
    tr = simulate(robot, make_controller("pid"), get_scenario("test1"))
    assert tr.payload[0] == 10.0 and tr.payload[-1] == 2.0
    after = tr.t >= 12.0
    assert np.allclose(tr.u_applied[after] - tr.u_cmd[after], [350.0, 360.0, 320.0])
    assert np.array_equal(tr.u_applied[~after], tr.u_cmd[~after])
    assert np.array_equal(tr.fault_active[:, 0], after)
    assert robot.payload == 0.0  # the run put its payload back: the robot is nominal again


def test_torque_saturation(robot):
    tr = simulate(robot, make_controller("pid"), get_scenario("test1-nofault"),
                  SimOptions(duration=1.0, torque_limit=200.0))
    assert np.abs(tr.u_cmd).max() > 200.0
    assert np.abs(tr.u_applied).max() <= 200.0


def test_metrics_of_trace_use_fault_onsets(robot):
    tr = simulate(robot, make_controller("pid"), get_scenario("test2"))
    m = metrics.of_trace(tr)
    assert np.all(np.isfinite(m["post_fault_peak"]))
    e = np.abs(tr.error)
    assert m["post_fault_peak"][2] == e[tr.t >= 3.0, 2].max()
    healthy = simulate(load_puma(), make_controller("pid"), get_scenario("test2-nofault"))
    assert "recovery_time" not in metrics.of_trace(healthy)


def test_any_pinocchio_model_runs():
    """Nothing in the loop assumes three joints or the PUMA: a 2-link planar arm."""
    model = pin.Model()
    parent = 0
    for i in range(2):
        placement = pin.SE3(np.eye(3), np.array([0.0, 0.0, -0.5 * (i > 0)]))
        parent = model.addJoint(parent, pin.JointModelRY(), placement, f"j{i}")
        model.appendBodyToJoint(parent, pin.Inertia(1.0, np.array([0, 0, -0.25]), np.eye(3) * 0.01), pin.SE3.Identity())
    model.addFrame(pin.Frame("tool", parent, 0, pin.SE3(np.eye(3), np.array([0, 0, -0.5])), pin.FrameType.OP_FRAME))
    arm = Robot(model, "tool", name="planar2")
    sc = Scenario("planar", Sinusoid(offset=0.0, amplitude=0.3, omega=1.0, n=2),
                  ConstantPayload(0.5), Additive(U0=[2.0, 1.0], onset=1.0), q0=[0.3, 0.0], duration=3.0)
    tr = simulate(arm, PID(PIDGains(kp=300.0, ki=300.0, kd=20.0)), sc)
    assert tr.q.shape == (3001, 2)
    assert np.abs(tr.error[tr.t > 2.0]).max() < 0.05


class Exploding(Controller):
    name = "exploding"

    def step(self, t, q, dq, qd, dqd, ddqd):
        return np.full(3, 1e7) if t > 0.05 else np.zeros(3)


class WrongShape(Controller):
    name = "wrong"

    def step(self, t, q, dq, qd, dqd, ddqd):
        return np.zeros(2)


def test_divergence_is_reported_with_time_and_state(robot):
    with pytest.raises(SimulationDiverged, match=r"diverged at t = 0\.\d+ s .*q = "):
        simulate(robot, Exploding(), get_scenario("test1"))
    assert robot.payload == 0.0  # restored on the way out too
    # a state that turns non-finite inside an RK4 step: the same report on both plants
    huge = get_scenario("test1-nofault", duration=0.5).replace(fault=Additive(1e300, onset=0.3, n=3))
    for kind in ("pinocchio", "closed-form"):
        with np.errstate(over="ignore", invalid="ignore"), pytest.raises(
                SimulationDiverged, match=r"diverged at t = 0.3010 s \(non-finite state\)"):
            simulate(make_plant(kind, robot), PID(), huge)


class NaNLate(Controller):
    name = "nan-late"

    def step(self, t, q, dq, qd, dqd, ddqd):
        return np.full(3, np.nan) if t >= 0.05 else np.zeros(3)


def test_a_diverged_run_keeps_what_led_there(robot):
    """SimulationDiverged.trace: the run up to its last sample before the divergence, the
    very rows of a run cut there; its meta says when and why. A torque that is not finite
    at sample k leaves rows 0..k-1; a state that leaves the region after the step from
    sample k, rows 0..k."""
    sc = get_scenario("test1-nofault", duration=2.0)
    unstable = PID(PIDGains(kp=8000.0, ki=0.0, kd=3000.0))  # kd too high for 1 kHz
    with pytest.raises(SimulationDiverged) as info:
        simulate(robot, unstable, sc)
    part = info.value.trace
    assert part.meta["diverged"] == {"t": info.value.t, "message": str(info.value)}
    assert part.t[-1] == pytest.approx(info.value.t - 1e-3) and part.t[-1] > 0.1
    cut = simulate(robot, PID(PIDGains(kp=8000.0, ki=0.0, kd=3000.0)), sc,
                   SimOptions(duration=float(part.t[-1])))
    assert cut.t.size == part.t.size
    for name in ("t", "q", "dq", "q_ref", "u_cmd", "u_applied", "payload", "fault_active"):
        np.testing.assert_array_equal(getattr(part, name), getattr(cut, name), err_msg=name)
    assert part.diagnostics.keys() == cut.diagnostics.keys() and all(
        np.array_equal(part.diagnostics[k], cut.diagnostics[k]) for k in cut.diagnostics)
    assert {k: v for k, v in part.meta.items() if k not in ("diverged", "duration")} == {
        k: v for k, v in cut.meta.items() if k != "duration"}
    assert part.meta["duration"] == 2.0  # what was asked
    with pytest.raises(SimulationDiverged) as info:
        simulate(robot, NaNLate(), sc)
    assert info.value.t == 0.05 and info.value.trace.t[-1] == pytest.approx(0.049)
    with pytest.raises(SimulationDiverged) as info:
        simulate(robot, NaNLate(), sc, SimOptions(rate=10.0))
    assert info.value.trace.t.tolist() == [0.0]  # sample 1 (0.1 s) had no torque
    from puma_ftc.faults import CallableFault
    poisoned = sc.replace(fault=CallableFault(lambda t, u: u + np.nan, onset=0.0, n=3))
    with pytest.raises(SimulationDiverged, match="returned a non-finite torque") as info:
        simulate(robot, PID(), poisoned)
    assert info.value.trace.t.tolist() == [0.0]  # sample 0 recorded, its applied torque NaN
    assert np.isnan(info.value.trace.u_applied).all()


def test_a_run_that_diverges_before_its_fault_is_written_with_no_fault_indices(tmp_path, capsys):
    """Diverged before the fault's onset (the start-up transient of Test 1, fault at 12 s):
    the metrics of the part raised (the onset lay past the record), so run --out wrote
    nothing of the scenarios with a fault. Now the fault's indices are NaN, as a healthy
    joint's; a trace of one's own cut by hand is still refused."""
    mine = tmp_path / "unstable.py"
    mine.write_text("from puma_ftc.controllers import PID, PIDGains\n\n\n"
                    "def unstable():\n    return PID(PIDGains(kp=8000.0, ki=0.0, kd=3000.0))\n")
    out = tmp_path / "run"
    assert cli.main(["run", "test1", "--controller", f"{mine}:unstable", "--out", str(out),
                     "--figures", "--html", str(tmp_path / "part.html")]) == 2
    assert capsys.readouterr().err.splitlines()[-1].startswith("  (the run up to t = 0.427 s")
    part = Trace.load(out)
    assert part.meta["fault_onsets"] == [12.0] * 3 and part.t[-1] == pytest.approx(0.427)
    saved = json.loads((out / "metrics.json").read_text())["metrics"]
    for key in ("post_fault_peak", "recovery_time", "IAE_after_fault", "band"):
        assert saved[key] == ["nan"] * 3, key
    plain = metrics.indices(part.t, part.error, part.u_cmd)  # the indices without a fault
    assert saved["IAE"] == plain["IAE"].tolist() and saved["ISV"] == plain["ISV"].tolist()
    assert (out / "errors.png").is_file() and (tmp_path / "part.html").is_file()
    by_hand = replace(part, meta={k: v for k, v in part.meta.items() if k != "diverged"})
    with pytest.raises(ValueError, match="fault_onset .* must lie in the record"):
        metrics.of_trace(by_hand)
    with pytest.raises(ValueError, match="fault_onset .* must lie in the record"):
        metrics.of_trace(replace(by_hand, meta={**by_hand.meta, "diverged": None}))
    # a fault at the last sample (a severe one, diverging in the step after it) has not
    # acted over any interval of the record; one a sample earlier has
    last, before = float(part.t[-1]), float(part.t[-2])
    at_end = metrics.of_trace(replace(part, meta={**part.meta, "fault_onsets": [last] * 3}))
    assert np.isnan(at_end["post_fault_peak"]).all()
    earlier = metrics.of_trace(replace(part, meta={**part.meta, "fault_onsets": [before] * 3}))
    assert np.isfinite(earlier["post_fault_peak"]).all()


def test_run_out_writes_a_diverged_run_up_to_its_last_sample(tmp_path, capsys):
    mine = tmp_path / "unstable.py"
    mine.write_text("from puma_ftc.controllers import PID, PIDGains\n\n\n"
                    "def unstable():\n    return PID(PIDGains(kp=8000.0, ki=0.0, kd=3000.0))\n")
    out = tmp_path / "run"
    assert cli.main(["run", "test1-nofault", "--controller", f"{mine}:unstable",
                     "--duration", "2", "--out", str(out), "--figures"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[-2].startswith("puma-ftc: error: simulation diverged at t = 0.2940 s")
    assert err[-1] == (f"  (the run up to t = 0.293 s, its last sample before the divergence, "
                       f"is written to {out})")
    tr = Trace.load(out)
    assert tr.t[-1] == pytest.approx(0.293) and tr.meta["diverged"]["t"] == pytest.approx(0.294)
    saved = json.loads((out / "metrics.json").read_text())
    assert saved["conditions"][-1].startswith("Diverged: the run up to t = 0.293 s")
    assert (out / "errors.png").is_file()
    assert cli.main(["run", "test1-nofault", "--controller", f"{mine}:unstable",
                     "--duration", "2"]) == 2  # no --out: nothing written, no note
    assert capsys.readouterr().err.splitlines()[-1].startswith("puma-ftc: error: simulation")
    # fewer than two samples before it (a run's metrics and playback need two): the
    # divergence is still the error (metrics' refusal of one sample replaced it), and
    # the note says why nothing was written
    nan = tmp_path / "nan.py"
    nan.write_text("import numpy as np\nfrom puma_ftc.controllers import Controller\n\n\n"
                   "class Late(Controller):\n    name = 'late'\n\n"
                   "    def step(self, t, q, dq, qd, dqd, ddqd):\n"
                   "        return np.full(3, np.nan) if t >= 0.05 else np.zeros(3)\n")
    for rate, rows in (("10", 1), ("10000", 500)):  # at 10 Hz the second sample is NaN
        short = tmp_path / f"short{rate}"
        code = cli.main(["run", "test1-nofault", "--controller", f"{nan}:Late", "--rate", rate,
                         "--duration", "2", "--out", str(short)])
        err = capsys.readouterr().err.splitlines()
        assert code == 2 and err[-2].startswith("puma-ftc: error: simulation diverged at t = ")
        if rows < 2:
            assert err[-1] == (f"  (nothing written to {short}: 1 sample(s) recorded before "
                               "the divergence, fewer than the 2 a run's files need)")
            assert not short.exists()
        else:
            assert Trace.load(short).t.size == rows


def test_substeps_split_each_sample_into_rk4_steps(robot):
    """substeps = k integrates each sample with k RK4 steps of dt/k: under a constant torque
    (and no payload change) 100 Hz × 4 substeps takes the very steps of 400 Hz × 1; in
    closed loop at 1 kHz, 4 substeps agree with 1 to RK4's accuracy (measured 4e-11 rad)."""
    sc = get_scenario("test1-nominal", duration=0.5)
    c = ConstantTorque([5.0, 30.0, 10.0])
    a = simulate(robot, c, sc, SimOptions(rate=100.0, substeps=4))
    b = simulate(robot, c, sc, SimOptions(rate=400.0))
    assert len(a.t) == 51 and np.array_equal(a.t, b.t[::4])
    np.testing.assert_allclose(a.q, b.q[::4], rtol=0.0, atol=1e-12)
    assert np.abs(a.q[-1] - a.q[0]).max() > 0.1  # the arm moved
    sc = get_scenario("test1-nofault", duration=0.5)
    one = simulate(robot, PID(), sc, SimOptions())
    four = simulate(robot, PID(), sc, SimOptions(substeps=4))
    assert 0.0 < np.abs(four.q - one.q).max() < 1e-8


def test_a_fault_starts_on_its_own_sample_at_any_rate(robot):
    """t_k = k / rate: at 3 kHz, k * (1/rate) put sample 51 at 0.016999999999999998 s and
    a fault with onset 0.017 s started a sample late; likewise in the batch."""
    from puma_ftc.batch import simulate_batch
    from puma_ftc.simulate import sample_times
    for rate in (3000.0, 6000.0, 7000.0):
        k = int(round(0.017 * rate))
        assert sample_times(k, rate) == 0.017
        sc = get_scenario("test1-nofault", duration=0.03).replace(
            fault=Additive(10.0, onset=0.017, n=3))
        single = simulate(robot, PID(), sc, SimOptions(rate=rate))
        batched = simulate_batch([sc], PID(), SimOptions(rate=rate), traces=True).traces[0]
        for tr in (single, batched):
            assert tr.t[k] == 0.017 and not tr.fault_active[k - 1].any() and tr.fault_active[k].all()
            np.testing.assert_allclose(tr.u_applied[k] - tr.u_cmd[k], 10.0, rtol=1e-12)


def test_options_keep_whole_numbers_as_ints_and_refuse_bad_ones_up_front(robot, tmp_path):
    # a numpy seed (rng.integers) or a float substeps used to fail late: at the first RK4
    # step, or in Trace.save at the end of the run (int64 is not JSON)
    o = SimOptions(duration=0.05, substeps=2.0, seed=np.int64(3), noise_q=1e-5)
    assert type(o.substeps) is int and type(o.seed) is int
    tr = simulate(robot, PID(), get_scenario("test2-nominal"), o)
    assert Trace.load(tr.save(tmp_path / "a")).meta["seed"] == 3
    same = simulate(robot, PID(), get_scenario("test2-nominal"),
                    SimOptions(duration=0.05, substeps=2, seed=3, noise_q=1e-5))
    assert np.array_equal(tr.q, same.q)
    for bad in (-1, 1.5, True, "3", None):
        with pytest.raises(ValueError, match="seed must be an integer >= 0"):
            SimOptions(seed=bad)
    for bad in (0, 1.5, True, -2):
        with pytest.raises(ValueError, match="substeps must be a positive integer"):
            SimOptions(substeps=bad)
    for name, bad in (("noise_q", [[1e-4]]), ("noise_dq", "a"), ("torque_limit", []),
                      ("torque_limit", "150"), ("noise_q", True), ("noise_q", None),
                      ("noise_dq", [1e-3, "0", 0.0]), ("torque_limit", [[1.0], [2.0, 3.0]]),
                      ("noise_q", [True, 0.0, 0.0]), ("torque_limit", 1 + 2j)):
        with pytest.raises(ValueError, match=f"{name} must be a number or one number per joint"):
            SimOptions(**{name: bad})  # "150" and True were read as numbers, None as NaN
    per_joint = SimOptions(noise_q=np.array([1e-4, 0, 0]), torque_limit=[100, 200.0, 300])
    assert per_joint.noise_q == (1e-4, 0.0, 0.0) and per_joint.torque_limit == (100.0, 200.0, 300.0)
    assert len({per_joint, SimOptions(noise_q=(1e-4, 0.0, 0.0), torque_limit=(100, 200, 300))}) == 1
    assert type(SimOptions(noise_dq=np.float32(0.5)).noise_dq) is float
    from puma_ftc.batch import simulate_batch
    for name, value in (("noise_q", [1e-4, 0.0]), ("noise_dq", [1e-3] * 4),
                        ("torque_limit", [100.0, 200.0])):
        o = SimOptions(duration=0.05, **{name: value})
        for run in (lambda: simulate(robot, PID(), get_scenario("test2-nominal"), o),
                    lambda: simulate_batch([get_scenario("test2-nominal")], PID(), o)):
            with pytest.raises(ValueError, match=rf"{name} has {len(value)} entries for 3 joints"):
                run()


def test_bad_input_errors(robot):
    with pytest.raises(ValueError, match="unknown scenario 'test3'.*test1"):
        get_scenario("test3")
    with pytest.raises(ValueError, match="'test1' sets fault by its name: choose the scenario"):
        get_scenario("test1", fault=False)  # a raw TypeError ("multiple values") before
    with pytest.raises(ValueError, match="duration must be a positive number of seconds"):
        get_scenario("test2", duration=True)
    with pytest.raises(ValueError, match="unknown controller 'lqr'.*pid"):
        make_controller("lqr")
    tiny = SimOptions(duration=0.01)  # AttributeErrors ('reset', 'n', 'nv') inside before
    for args, message in (((robot, "pid", get_scenario("test2-nominal")),
                           "controller must be a Controller, got 'pid' .by name"),
                          ((robot, PID(), "test1"), "scenario must be a Scenario, got 'test1'"),
                          ((None, PID(), get_scenario("test2-nominal")),
                           "plant must be a Robot or a plant of puma_ftc.plant, got NoneType"),
                          ((robot.model, PID(), get_scenario("test2-nominal")), "got Model$")):
        with pytest.raises(ValueError, match=message):
            simulate(*args, tiny)
    with pytest.raises(ValueError, match="unknown plant"):
        make_plant("mujoco", robot)
    from puma_ftc import robots
    assert isinstance(make_plant("closed-form", robot), ClosedFormPlant)  # the PUMA: fine
    with pytest.raises(ValueError, match="closed-form plant is the PUMA's .* not robot 'ur5-3dof'"):
        make_plant("closed-form", robots.load("ur5-3dof"))
    from puma_ftc.robot import with_model_error
    for other in (with_model_error(robot, 0.8), robots.load("puma", armature=0)):
        with pytest.raises(ValueError, match="this robot's dynamics differ from it"):
            make_plant("closed-form", other)  # silently the paper's PUMA before
    loaded = load_puma()
    loaded.set_payload(3.0)  # a payload is the plant's to carry: still the paper's PUMA
    assert isinstance(make_plant("closed-form", loaded), ClosedFormPlant)
    with pytest.raises(ValueError, match="rate must be a positive"):
        SimOptions(rate=0.0)
    with pytest.raises(ValueError, match="duration must be a positive"):
        SimOptions(duration=-1.0)
    late = get_scenario("test1-nofault", duration=1.0004).replace(
        fault=Additive(10.0, onset=1.0002, n=3))  # after the last sample, t = 1.000 s
    with pytest.raises(ValueError, match=r"duration 1.0004 s is 1000.4 samples at 1000 Hz, not "
                                         r"a whole number: take 1.0 or 1.001 s"):
        simulate(robot, PID(), late)
    from puma_ftc.batch import simulate_batch
    with pytest.raises(ValueError, match="not a whole number"):
        simulate_batch([late], PID())
    for bad in (-1.0, 0.0, float("nan"), float("inf"), (100.0, -1.0, 100.0)):
        with pytest.raises(ValueError, match="torque_limit must be positive and finite"):
            SimOptions(torque_limit=bad)
    with pytest.raises(ValueError, match="noise_q must be non-negative and finite"):
        SimOptions(noise_q=float("inf"))
    with pytest.raises(ValueError, match="^rate must be a finite positive number, got inf"):
        SimOptions(rate=float("inf"))
    for bad in ("5", None, float("inf"), True):  # a string or None: numpy's TypeError before
        with pytest.raises(ValueError, match="duration must be a positive number of seconds"):
            get_scenario("test2", duration=bad)
    from puma_ftc import generic_scenarios
    with pytest.raises(ValueError, match="duration must be a positive number of seconds"):
        generic_scenarios.scenario_for(robots.load("ur5-3dof"), duration="5")
    huge = get_scenario("test2-nominal", duration=1e300)  # a scenario may say so; a run not
    with pytest.raises(ValueError, match=r"1e\+303 samples at 1000 Hz: more than 2\*\*53"):
        simulate(robot, PID(), huge)
    with pytest.raises(ValueError, match="inf samples"):  # an OverflowError before
        simulate(robot, PID(), get_scenario("test2-nominal", duration=1e308))
    from puma_ftc.simulate import sample_count
    assert sample_count(float(2 ** 53), 1.0) == 2 ** 53  # the cap, exactly
    with pytest.raises(ValueError, match="more than 2\\*\\*53"):
        sample_count(float(2 ** 53 + 2), 1.0)
    with pytest.raises(ValueError, match="duration must be a positive"):
        test1(duration=0.0)
    for factory in (test1, test2):  # "no" is truthy: the fault and the name "test1" stayed
        with pytest.raises(ValueError, match="fault must be True or False, got 'no'"):
            factory(fault="no")
        with pytest.raises(ValueError, match="payload must be True or False"):
            factory(payload="false")
    from puma_ftc.batch import simulate_batch as batch
    with pytest.raises(ValueError, match="traces must be True or False"):
        batch([get_scenario("test2-nominal")], PID(), SimOptions(duration=0.05), traces="no")
    with pytest.raises(ValueError, match="q0 must be a finite 1-D"):
        get_scenario("test1").replace(q0=np.zeros((3, 1)))
    with pytest.raises(ValueError, match="reference has 3 joints, q0 has 2"):
        get_scenario("test1").replace(q0=np.zeros(2), dq0=None)
    with pytest.raises(ValueError, match="reference has 3 joints, q0 has 2"):  # not dq0's
        get_scenario("test1").replace(q0=np.zeros(2))
    with pytest.raises(ValueError, match=r"dq0 must be finite with the shape of q0 \(3,\)"):
        get_scenario("test1").replace(dq0=np.zeros(2))
    with pytest.raises(ValueError, match=r"fault Additive is for 2 joints, the scenario has 3 "
                                         r"\(q0\)"):  # at construction, not at simulate
        get_scenario("test1").replace(fault=Additive([1.0, 2.0], 1.0))
    get_scenario("test1").replace(fault=NoFault())  # fits any robot
    with pytest.raises(ValueError, match="onset"):
        simulate(robot, PID(), get_scenario("test1"), SimOptions(duration=5.0))
    negative = get_scenario("test2").replace(payload=CallablePayload(lambda t: 5.0 - t))
    with pytest.raises(ValueError, match="payload mass"):
        simulate(robot, PID(), negative)
    with pytest.raises(ValueError, match=r"shape \(2,\) at t = 0.0000 s, expected \(3,\)"):
        simulate(robot, WrongShape(), get_scenario("test1-nofault"), SimOptions(duration=0.1))
    with pytest.raises(ValueError, match="gain kp must be positive"):
        PIDGains(kp=-1.0)


def test_cli_run_writes_trace_and_metrics(tmp_path, capsys):
    out = tmp_path / "x"
    code = cli.main(["run", "test2", "--controller", "ctc", "--duration", "4", "--out", str(out), "--csv"])
    assert code == 0
    printed = capsys.readouterr().out
    assert "| IAE [rad·s] |" in printed and "| band [rad] |" in printed
    assert "of the commanded torque" in printed  # the legend
    saved = json.loads((out / "metrics.json").read_text())
    tr = Trace.load(out / "trace.npz")
    assert saved["meta"]["controller"] == "ctc" and tr.meta["scenario"] == "test2"
    m = metrics.of_trace(tr)
    for key, value in m.items():  # nothing lost: never recovered (inf) is not no fault (nan)
        np.testing.assert_allclose(np.asarray(saved["metrics"][key], dtype=float),
                                   np.atleast_1d(value), rtol=1e-12, err_msg=key)
    assert np.isinf(m["recovery_time"]).any() and "inf" in saved["metrics"]["recovery_time"]
    assert (out / "trace.csv").is_file()
    assert saved["conditions"] == [T2_LINE, "Duration 4 s (set by --duration)."]
    assert cli.main(["run", "nope"]) == 2
    assert "unknown scenario" in capsys.readouterr().err


T2_LINE = ("Scenario: Eq. (51) cycloids to q_d(t_f) = [36, -40, 35]° at t_f = 5 s, Eq. (52)'s "
           "additive faults of [150, 120, 230] N·m at 2, 2, 3 s, payload 10 → 2 kg, a linear "
           "ramp over the run.")  # what test2 is, first in a run's conditions


def test_the_memory_a_run_can_have_is_read_from_meminfo(tmp_path, monkeypatch):
    """MemAvailable plus SwapFree, in kiB; nothing (no check) without MemAvailable, where
    the free pages alone, without the page cache, would refuse runs that fit."""
    from puma_ftc import sim_options
    info = tmp_path / "meminfo"
    monkeypatch.setattr(sim_options, "MEMINFO", str(info))
    info.write_text("MemTotal:       24000000 kB\nMemFree:   100 kB\n"
                    "MemAvailable:   20000000 kB\nSwapFree:     1000 kB\n")
    assert sim_options.available_memory() == (20000000 + 1000) * 1024.0
    info.write_text("MemTotal:       24000000 kB\nMemAvailable:   20000000 kB\n")
    assert sim_options.available_memory() == 20000000 * 1024.0
    for text in ("MemTotal: 24000000 kB\nMemFree: 100 kB\n", "MemAvailable: lots\n", ""):
        info.write_text(text)
        assert sim_options.available_memory() is None
    info.unlink()
    assert sim_options.available_memory() is None
    sim_options.check_record_fits(10**12, 22)  # unknown memory: not refused


def _cgroups(tmp_path, monkeypatch, groups: str, files: dict) -> None:
    """A /proc/self/cgroup of ``groups`` and a cgroup mount holding ``files`` (path: text)."""
    from puma_ftc import sim_options
    tmp_path.mkdir(parents=True, exist_ok=True)
    (tmp_path / "proc_cgroup").write_text(groups)
    for path, text in files.items():
        (tmp_path / "cg" / path).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / "cg" / path).write_text(text)
    monkeypatch.setattr(sim_options, "PROC_CGROUP", str(tmp_path / "proc_cgroup"))
    monkeypatch.setattr(sim_options, "CGROUP", str(tmp_path / "cg"))


def test_the_memory_a_run_can_have_is_bounded_by_its_cgroups(tmp_path, monkeypatch):
    """A container's memory limit is not in /proc/meminfo: a run that fits the host but not
    the container was let through, and killed. The room is the least, over the groups up
    the tree, of limit - (usage - inactive file cache)."""
    from puma_ftc import sim_options
    (tmp_path / "meminfo").write_text("MemAvailable:   20000000 kB\n")  # 20.48 GB
    monkeypatch.setattr(sim_options, "MEMINFO", str(tmp_path / "meminfo"))
    gib = 2 ** 30
    # v2: the job's group has no limit, its parent 2 GiB (1.5 GiB used, 0.25 of it cache)
    _cgroups(tmp_path / "v2", monkeypatch, "0::/ci/job\n", {
        "ci/memory.max": f"{2 * gib}\n", "ci/memory.current": f"{1.5 * gib:.0f}\n",
        "ci/memory.stat": f"anon 1\ninactive_file {gib // 4}\n",
        "ci/job/memory.max": "max\n", "ci/job/memory.current": "5\n",
        "ci/job/memory.stat": "inactive_file 0\n"})
    assert sim_options.cgroup_room() == sim_options.available_memory() == 0.75 * gib
    # v1 (one line per hierarchy): the limit up the tree, its usage less the cache
    _cgroups(tmp_path / "v1", monkeypatch, "4:memory:/docker/abc\n3:cpu,cpuacct:/docker\n", {
        "memory/docker/abc/memory.stat": f"total_inactive_file {gib}\n"
                                         f"hierarchical_memory_limit {4 * gib}\n",
        "memory/docker/abc/memory.usage_in_bytes": f"{2 * gib}\n"})
    assert sim_options.available_memory() == 3 * gib
    # no limit (v1's "unlimited" is about 2^63), a group of another namespace, unreadable
    # or missing files: no bound from the groups, MemAvailable alone
    for groups, files in (
            ("4:memory:/\n", {"memory/memory.stat": "hierarchical_memory_limit "
                              "9223372036854771712\ntotal_inactive_file 0\n",
                              "memory/memory.usage_in_bytes": "7\n"}),
            ("0::/../../elsewhere\n", {"memory.max": "max\n"}),
            ("0::/\n", {"memory.max": "lots\n", "memory.current": "1\n",
                        "memory.stat": "inactive_file 0\n"}),
            ("0::/job\n", {"job/memory.max": f"{gib}\n"}),  # no usage, no stat
            ("garbage\n", {})):
        _cgroups(tmp_path / f"none{len(files)}{len(groups)}", monkeypatch, groups, files)
        assert sim_options.cgroup_room() is None, groups
        assert sim_options.available_memory() == 20000000 * 1024.0
    # the host's memory is the bound when it is the smaller; the groups' without meminfo
    _cgroups(tmp_path / "v2big", monkeypatch, "0::/\n", {
        "memory.max": f"{64 * gib}\n", "memory.current": "0\n",
        "memory.stat": "inactive_file 0\n"})
    assert sim_options.available_memory() == 20000000 * 1024.0
    (tmp_path / "meminfo").unlink()
    assert sim_options.available_memory() == 64 * gib
    # used beyond the limit (the kernel reclaiming): no room, not a negative one
    _cgroups(tmp_path / "full", monkeypatch, "0::/\n", {
        "memory.max": f"{gib}\n", "memory.current": f"{2 * gib}\n",
        "memory.stat": "inactive_file 0\n"})
    assert sim_options.cgroup_room() == 0.0
    with pytest.raises(MemoryError, match="more than the 0 kB free here"):
        sim_options.check_record_fits(10, 22)


def test_cli_run_too_large_for_memory_is_a_clear_error(capsys, monkeypatch):
    # 10^14 samples: 2 PiB per trace array, beyond any address space, so refused at once
    assert cli.main(["run", "test1-nofault", "--rate", "1e14", "--duration", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("puma-ftc: error: out of memory (") and "lower --rate" in err
    # --rate 1e9: 24 GB per array, which Linux lets numpy allocate one by one (lazily) on
    # a 24 GB machine; the run then filled its reference rows for minutes, silent, and was
    # killed. The record is checked against the free memory first (here made 100 MB: a
    # check that failed would run 10^6 samples, not allocate 176 GB).
    from puma_ftc import sim_options
    from puma_ftc.batch import simulate_batch
    free = sim_options.available_memory()
    assert free is not None and 1e8 < free < 1e14
    monkeypatch.setattr(sim_options, "available_memory", lambda: 1e8)  # bytes
    assert cli.main(["run", "test1-nofault", "--rate", "2e6", "--duration", "0.5"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("puma-ftc: error: out of memory (the record of the run needs 176 MB "
                          "(1000001 samples of 22 numbers), more than the 100 MB free here)")
    assert "lower --rate" in err
    monkeypatch.setattr(sim_options, "available_memory", lambda: 1e4)
    simulate_batch([test1(fault=False, duration=0.02)] * 2, PID(), SimOptions(rate=1e4))
    # (71 kB of traces, were they kept: the batch streams its indices, needs no record)
    monkeypatch.setattr(sim_options, "available_memory", lambda: 4e6)
    tiny = SimOptions(duration=0.2)  # 201 samples: 35 kB
    assert simulate(load_puma(), PID(), get_scenario("test1-nofault"), tiny).t.size == 201
    with pytest.raises(MemoryError, match="the record of the batch of 2 runs needs 7.04 MB"):
        simulate_batch([test1(fault=False, duration=0.2)] * 2, PID(), SimOptions(rate=1e5),
                       traces=True)
    simulate_batch([test1(fault=False, duration=0.02)] * 2, PID(), SimOptions(rate=1e4),
                   traces=True)  # 201 samples each: 71 kB, which fits
    with pytest.raises(MemoryError, match="the record of the run needs 4.4 MB .25001 samples"):
        simulate(load_puma(), PID(), get_scenario("test1-nofault"))


def test_ctrl_c_during_a_cli_run_is_a_quiet_exit(tmp_path):
    """It printed KeyboardInterrupt's whole traceback."""
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parents[1])}
    proc = subprocess.Popen([sys.executable, "-m", "puma_ftc.cli", "run", "test1", "--controller",
                             "aft2bc", "--rate", "10000", "--out", str(tmp_path / "r")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
                            # a suite started in the background has SIGINT ignored, which
                            # the child would inherit (and never see the signal)
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        _interrupt_when_simulating(proc)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, (out, err)
    err = err.decode()
    assert "Traceback" not in err and "puma-ftc: interrupted" in err
    assert not (tmp_path / "r" / "trace.npz").exists()


def _interrupt_when_simulating(proc) -> None:
    """SIGINT to ``proc`` once its progress bar shows (it simulates then)."""
    seen, deadline = b"", time.monotonic() + 120
    while b"%" not in seen and time.monotonic() < deadline:  # the progress bar: simulating
        if select.select([proc.stderr], [], [], 1.0)[0]:  # (it shows after 2 s of the run,
            seen += os.read(proc.stderr.fileno(), 4096)   # a 25 s run at 10 kHz: ~25 s)
    assert b"%" in seen and proc.poll() is None, seen
    proc.send_signal(signal.SIGINT)


def test_cli_run_with_a_wrong_nominal_model(tmp_path, capsys):
    """--model-scale/--armature-scale reach the controller's nominal model and are recorded."""
    from puma_ftc.controllers import make_controller
    from puma_ftc.robot import load_puma, with_model_error
    out = tmp_path / "wrong"
    assert cli.main(["run", "test2", "--controller", "ctc", "--duration", "4", "--out", str(out),
                     "--model-scale", "1.2", "--armature-scale", "0.5"]) == 0
    assert "link inertial parameters ×1.2, joint armature ×0.5" in capsys.readouterr().out
    saved = json.loads((out / "metrics.json").read_text())
    assert saved["conditions"][1:] == ["Nominal model of the model-based controllers: link "
                                       "inertial parameters ×1.2, joint armature ×0.5.",
                                   "Duration 4 s (set by --duration)."]
    c = make_controller("ctc", with_model_error(load_puma(), 1.2, 0.5))
    expected = simulate(load_puma(), c, get_scenario("test2", duration=4.0))
    assert np.array_equal(Trace.load(out / "trace.npz").u_cmd, expected.u_cmd)


def test_progress_is_reported(robot):
    calls = []
    simulate(robot, PID(), get_scenario("test1-nofault"), SimOptions(duration=2.0),
             progress=lambda k, total: calls.append((k, total)))
    assert calls[-1] == (2001, 2001) and len(calls) >= 4


def test_computed_torque_default_gains_reach_1e5_rad_at_1khz(nominal):
    # Measured with the default gains (kp = 800, kd = 56.6): max |e| over 3-6 s is 3.8e-6 rad
    # (joint 3) at 1 kHz (over 3-10 s: 5.5e-6), the zero-order hold's residual.
    tr = simulate(load_puma(), make_controller("ctc", nominal), get_scenario("test1-nominal"),
                  SimOptions(duration=6.0))
    assert np.abs(tr.error[tr.t >= 3.0]).max() < 1e-5


def test_cli_duration_stretches_the_payload_ramp(tmp_path):
    assert cli.main(["run", "test1", "--duration", "14", "--out", str(tmp_path)]) == 0
    tr = Trace.load(tmp_path)
    assert tr.t[-1] == 14.0 and tr.payload[0] == 10.0 and tr.payload[-1] == 2.0


def test_closed_form_plant_checks_its_arguments():
    from puma_ftc.closed_form import PRINTED, ClosedForm
    plant = ClosedFormPlant()
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="payload mass must be"):
            plant.set_payload(bad)
    assert plant.payload == 0.0
    plant.set_payload(2)
    assert plant.payload == 2.0
    with pytest.raises(ValueError, match="not both"):
        ClosedFormPlant(errata=PRINTED, closed_form=ClosedForm())
    assert ClosedFormPlant(errata=PRINTED).cf.errata == PRINTED


def test_progress_bar_of_an_empty_run_does_not_divide_by_zero():
    import io
    out = io.StringIO()
    cli_util.ProgressBar(delay=0.0, stream=out)(0, 0)
    assert "100.0 %" in out.getvalue() and out.getvalue().endswith("\n")


def test_the_progress_bar_redraws_on_a_terminal_and_writes_quarters_to_a_log(terminal):
    """`puma-ftc run ... 2> log` had one long line of bars, each after a \\r."""
    import io

    for stream in (terminal, io.StringIO()):
        bar = cli_util.ProgressBar(delay=0.0, stream=stream)
        for k in range(0, 25_001, 500):
            bar(k, 25_001)
        bar(25_001, 25_001)
        text = stream.getvalue()
        if stream is terminal:
            assert text.count("\r") == 52 and text.count("\n") == 1
        else:
            assert "\r" not in text
            assert [line.split("] ")[1].split(" %")[0].strip() for line in
                    text.splitlines()] == ["26.0", "52.0", "76.0", "100.0"]  # each quarter


def test_a_run_of_many_substeps_reports_its_progress_often_with_an_eta(terminal):
    """At 1 kHz the progress came every 500 samples, whatever the substeps: with 500 a 1 s
    run showed 50 % and 100 % only, with 10⁵ nothing for minutes (a user trial)."""
    calls = []
    simulate(load_puma(), PID(), get_scenario("test1-nofault", duration=0.02),
             SimOptions(substeps=500), progress=lambda k, n: calls.append(k))
    assert calls == [*range(20), 21]  # every sample, then the end (21 samples)
    calls.clear()
    simulate(load_puma(), PID(), get_scenario("test1-nofault", duration=0.02),
             SimOptions(substeps=100), progress=lambda k, n: calls.append(k))
    assert calls == [0, 5, 10, 15, 21]
    calls.clear()
    simulate(load_puma(), PID(), get_scenario("test1-nofault", duration=0.003),
             SimOptions(substeps=1000), progress=lambda k, n: calls.append(k))
    assert calls == [0, 1, 2, 4]  # more substeps than 500: still every sample
    bar = cli_util.ProgressBar(delay=0.0, stream=terminal)
    bar.start -= 10.0  # 10 s in, a quarter done: 30 s to go
    bar(250, 1000)
    assert terminal.getvalue().endswith("25.0 %   10.0 s, ETA 30 s")
    bar(1000, 1000)
    last = terminal.getvalue().split("\r")[-1]
    assert last.startswith(f"[{'#' * 30}] 100.0 %   10.0 s") and last.endswith("     \n")


class _PD(Controller):
    """u = 3000 (qd - q) + 300 (dqd - dq), with optional misbehaviour from sample ``bad_at``."""

    name = "pd-test"

    def __init__(self, misbehave=None, bad_at=5):
        self.misbehave, self.bad_at, self.k = misbehave, bad_at, 0

    def reset(self, n, dt):
        super().reset(n, dt)
        self.k = 0

    def step(self, t, q, dq, qd, dqd, ddqd):
        self.k += 1
        u = 3000.0 * (qd - q) + 300.0 * (dqd - dq)
        if self.misbehave == "scribble":  # writes into every input
            for a in (q, dq, qd, dqd, ddqd):
                a[:] = 0.0
        late = self.k > self.bad_at
        if late and self.misbehave == "nan":
            u[1] = np.nan
        if late and self.misbehave == "short":
            u = u[:2]
        return u

    def diagnostics(self):
        if self.misbehave == "diag-late" and self.k < 3:
            return {}
        if self.misbehave == "diag-keys" and self.k > self.bad_at:
            return {"other": np.zeros(1)}
        if self.misbehave == "diag-shape" and self.k > self.bad_at:
            return {"k": np.zeros(2)}
        late = self.k > self.bad_at
        if late and self.misbehave in ("diag-scalar", "diag-gone", "diag-text", "diag-list",
                                       "diag-none"):
            return {"diag-scalar": {"k": 7.0}, "diag-gone": {}, "diag-text": {"k": ["tracking"]},
                    "diag-list": [1.0], "diag-none": {"k": [None]}}[self.misbehave]
        return {"k": np.array([float(self.k)])}


def test_the_controller_contract_is_enforced_every_sample(robot, tmp_path):
    sc, opts = get_scenario("test2-nominal"), SimOptions(duration=0.2)
    clean = simulate(robot, _PD(), sc, opts)
    scribbled = simulate(robot, _PD("scribble"), sc, opts)
    for field in ("q", "dq", "q_ref", "dq_ref", "ddq_ref", "u_cmd"):
        assert np.array_equal(getattr(clean, field), getattr(scribbled, field)), field
    with pytest.raises(SimulationDiverged, match=r"t = 0.0050 s \(controller 'pd-test' "
                                                 r"returned a non-finite torque"):
        simulate(robot, _PD("nan"), sc, opts)  # a diverged run, as compare and campaigns count it
    with pytest.raises(ValueError, match=r"'pd-test' returned torque of shape \(2,\) at t = 0.0050"):
        simulate(robot, _PD("short"), sc, opts)
    with pytest.raises(ValueError, match="diagnostics changed keys at sample 5"):
        simulate(robot, _PD("diag-keys"), sc, opts)
    with pytest.raises(ValueError, match=r"diagnostic 'k' changed shape at sample 5: \(2,\)"):
        simulate(robot, _PD("diag-shape"), sc, opts)
    for misbehave, message in (("diag-scalar", r"'k' changed shape at sample 5: \(\)"),
                               ("diag-gone", r"changed keys at sample 5: \[\], first \['k'\]"),
                               ("diag-text", r"'k' must be real numbers, got \[.tracking.\]"),
                               ("diag-none", r"'k' must be real numbers, got \[None\]")):
        with pytest.raises(ValueError, match=message):  # not broadcast, dropped or garbled
            simulate(robot, _PD(misbehave), sc, opts)
    with pytest.raises(TypeError, match="must return a dict of arrays, got list at sample 5"):
        simulate(robot, _PD("diag-list"), sc, opts)
    tr = simulate(robot, _PD("diag-late"), sc, opts)
    late = tr.diagnostics["k"]
    assert np.isnan(late[:2]).all() and late[2, 0] == 3.0  # not uninitialised memory
    assert tr == tr and Trace.load(tr.save(tmp_path / "late")) == tr  # NaN rows compare equal


def test_trace_equality_sees_every_difference(robot):
    """Trace == is the oracle of the determinism, reset and round-trip tests: it must tell
    apart traces that differ in any array, the metadata or a diagnostic."""

    from puma_ftc.controllers import AFT2BC
    tr = simulate(robot, AFT2BC(), get_scenario("test1-nofault", duration=0.05))
    assert tr == replace(tr)
    for name in ("t", "q", "dq", "q_ref", "u_cmd", "u_applied", "payload"):
        assert tr != replace(tr, **{name: getattr(tr, name) + 1e-12}), name
    active = tr.fault_active.copy()
    active[0, 0] = not active[0, 0]
    assert tr != replace(tr, fault_active=active)
    assert tr != replace(tr, meta={**tr.meta, "seed": 1})
    key = next(iter(tr.diagnostics))
    assert tr != replace(tr, diagnostics={**tr.diagnostics, key: tr.diagnostics[key] + 1e-12})
    assert tr != replace(tr, diagnostics={k: v for k, v in tr.diagnostics.items() if k != key})
    assert tr.__eq__("not a trace") is NotImplemented


def test_the_cli_records_saturation_and_noise_and_refuses_bad_playback_options(tmp_path, capsys):
    out = tmp_path / "sat"
    assert cli.main(["run", "test2-nofault", "--controller", "pid", "--duration", "0.2",
                     "--torque-limit", "150", "--noise-q", "1e-4", "--out", str(out)]) == 0
    saved = json.loads((out / "metrics.json").read_text())
    assert ("Actuator saturation: the commanded torque clipped to ±150 N·m, before the fault; "
            "the indices of u are of the commanded torque.") in saved["conditions"]
    printed = capsys.readouterr().out  # the table's max_abs_u is commanded; this line applied
    applied = np.abs(Trace.load(out).u_applied).max(axis=0)
    assert ("max |u| applied (saturated, then the fault) [N·m]: "
            + ", ".join(f"{x:.4g}" for x in applied)) in printed
    meta = Trace.load(out).meta
    assert meta["torque_limit"] == [150.0] * 3 and meta["noise_q"] == 1e-4
    assert cli.main(["run", "test2-nofault", "--duration", "0.2", "--csv"]) == 2
    assert "--csv writes trace.csv into --out" in capsys.readouterr().err
    assert cli.main(["run", "test2-nofault", "--duration", "0.2", "--figures"]) == 2
    assert "--figures writes the figures into --out" in capsys.readouterr().err
    figs = tmp_path / "figs"
    assert cli.main(["run", "test2-nofault", "--controller", "aft2bc", "--duration", "0.6",
                     "--out", str(figs), "--figures"]) == 0
    assert sorted(p.name for p in figs.glob("*.png")) == [
        "adaptive_states.png", "errors.png", "payload.png", "torques.png", "tracking.png"]
    assert cli.main(["run", "ur5", "--duration", "0.2"]) == 2
    err = capsys.readouterr().err
    assert "unknown scenario 'ur5'" in err and "ur5-3dof" in err and "test1" in err
    for flags, why in ((["--port", "70000"], "must be a TCP port"),
                       (["--port", "-1"], "must be a TCP port"),
                       (["--speed", "0"], "must be a positive number")):
        with pytest.raises(SystemExit):  # argparse: before anything runs or serves
            cli.main(["run", "test2-nofault", "--duration", "0.2", "--meshcat", *flags])
        assert why in capsys.readouterr().err


class _DoubleIntegrator:
    """A plant of one's own: two unit masses, no robot."""

    name, nv, payload = "double-integrator", 2, 0.0

    def set_payload(self, m0):
        self.payload = m0

    def acceleration(self, q, v, tau):
        return np.asarray(tau, float)


def test_the_trace_says_what_ran_the_errata_the_scenario_parts_and_no_robot_it_did_not_have(
        tmp_path, capsys):
    """The closed form's errata and parameters, and the reference, payload and fault in full,
    are in the meta (a printed and a corrected plant gave equal metas; a scenario changed by
    replace read as the original); a plant without a robot records none (it was recorded
    as the PUMA), and play says so."""
    from puma_ftc.closed_form import PRINTED, ClosedForm
    from puma_ftc.faults import Stuck
    from puma_ftc.params import PAPER
    sc = test1(fault=False, duration=0.05)
    runs = [simulate(ClosedFormPlant(errata=e), PID(), sc) for e in (PRINTED, None)]
    printed, corrected = (tr.meta for tr in runs)
    assert printed["errata"] == dict.fromkeys(printed["errata"], False) and len(printed["errata"]) == 5
    assert corrected["errata"] == dict.fromkeys(printed["errata"], True)
    assert corrected["params"] == "paper" and corrected["robot"] == "puma560_3dof"
    heavy = ClosedFormPlant(closed_form=ClosedForm(params=replace(PAPER, m3=5.0)))
    assert simulate(heavy, PID(), sc).meta["params"]["m3"] == 5.0
    stuck = sc.replace(fault=Stuck(0.02, joints=(1,), n=3))
    meta = simulate(load_puma(), PID(), stuck).meta
    assert meta["scenario"] == "test1-nofault" and meta["fault"] == (
        "Stuck(joints=(1,), n=3, onset=[inf, 0.02, inf], end=[inf, inf, inf])")
    assert meta["reference"].startswith("Sinusoid(offset=[-1.0, 0.0, -1.0], amplitude=[1.0, 1.0, 1.0], "
                                        "omega=[0.5092958178940651,")
    assert meta["payload"] == "RampPayload(m_start=10.0, m_end=2.0, t_start=0.0, t_end=0.05)"
    two = Scenario(name="slide", reference=Constant(np.zeros(2)), payload=ConstantPayload(0.0),
                   fault=NoFault(), q0=np.full(2, 0.1), duration=0.05)
    tr = simulate(_DoubleIntegrator(), PID(), two)
    assert tr.meta["robot"] is None and tr.meta["plant"] == "double-integrator"
    path = tr.save(tmp_path / "di")
    assert cli.main(["play", str(path), "--html", str(tmp_path / "di.html")]) == 2
    assert ("this trace does not name the robot it ran on (its plant 'double-integrator' has "
            "none)") in capsys.readouterr().err and not (tmp_path / "di.html").exists()


def test_run_out_holds_one_run_and_says_what_it_ran_under(tmp_path, capsys):
    """A run into the --out of an earlier one removes that one's trace.csv and figures it
    does not rewrite (trace.csv was AFT2BC's beside a metrics.json of PID); run and compare
    refuse each other's directories; --seed without noise is refused (it changed nothing);
    the conditions name a rate, substeps and duration that are not the defaults."""
    out = tmp_path / "r"
    base = ["run", "test2-nofault", "--duration", "0.2", "--out", str(out)]
    assert cli.main(base + ["--controller", "aft2bc", "--csv", "--figures"]) == 0
    (out / "mine.txt").write_text("kept")
    capsys.readouterr()
    assert cli.main(base + ["--controller", "pid", "--rate", "500", "--substeps", "2"]) == 0
    assert sorted(p.name for p in out.iterdir()) == [  # and the list of the run's files
        ".puma-ftc-files.json", "metrics.json", "mine.txt", "trace.npz"]
    assert capsys.readouterr().out.splitlines()[-1] == (
        f"wrote {out}/trace.npz, {out}/metrics.json; removed 6 files of the earlier one there "
        "(adaptive_states.png, errors.png, payload.png, torques.png, trace.csv, tracking.png)")
    conditions = json.loads((out / "metrics.json").read_text())["conditions"]
    assert conditions[1:] == ["Controller rate 500 Hz, 2 RK4 step(s) per sample (default "
                              "1000 Hz, 1).", "Duration 0.2 s (set by --duration)."]
    assert Trace.load(out).meta["conditions"] == conditions  # as compare's traces carry them
    capsys.readouterr()
    assert cli.main(["compare", "test2-nofault", "--controllers", "pid", "--duration", "0.2",
                     "--out", str(out)]) == 2
    assert "holds the output of `puma-ftc run` (metrics.json)" in capsys.readouterr().err
    report = tmp_path / "c"
    assert cli.main(["compare", "test2-nofault", "--controllers", "pid", "--duration", "0.2",
                     "--out", str(report), "--no-plot"]) == 0
    assert cli.main(base[:-1] + [str(report)]) == 2
    assert "holds the output of `puma-ftc compare` (table.md)" in capsys.readouterr().err
    # a campaign's and theirs do not mix either (it wrote into a run's --out)
    spec = Path(__file__).parents[1] / "examples" / "campaign.toml"
    for there, whose in ((out, "run` (metrics.json)"), (report, "compare` (table.md)")):
        assert cli.main(["campaign", str(spec), "--out", str(there), "--dry-run"]) == 2
        assert f"holds the output of `puma-ftc {whose}" in capsys.readouterr().err
    campaign = tmp_path / "k"
    campaign.mkdir()
    (campaign / "results.csv").write_text("key\n")
    for command in (base[:-1], ["compare", "test2-nofault", "--controllers", "pid", "--out"]):
        assert cli.main(command + [str(campaign)]) == 2
        assert "holds the output of `puma-ftc campaign` (results.csv)" in capsys.readouterr().err
    (report / "table.csv").unlink()
    (report / "table.csv").mkdir()  # found before the runs, not after them
    assert cli.main(["compare", "test2-nofault", "--controllers", "pid,aft2bc", "--duration",
                     "0.2", "--out", str(report)]) == 2
    err = capsys.readouterr()
    assert "table.csv is a directory, where this command writes a file" in err.err
    assert "controllers in" not in err.out
    for command in (base[:-2], ["compare", "test2-nofault", "--duration", "0.2"]):
        assert cli.main(command + ["--seed", "3"]) == 2
        assert "--seed seeds the measurement noise" in capsys.readouterr().err
    assert cli.main(base[:-2] + ["--seed", "3", "--noise-dq", "1e-3"]) == 0
    assert "seed 3." in capsys.readouterr().out


def test_play_rebuilds_a_reduced_robot_loaded_from_a_urdf_path(tmp_path, monkeypatch):
    """simulate records robots.load's arguments (``robot_load``), the URDF path made
    absolute, so `puma-ftc play` rebuilds even a reduced robot from another directory."""
    from puma_ftc import generic_scenarios, robots
    from puma_ftc.robot import URDF_DIR

    monkeypatch.chdir(URDF_DIR.parent)
    with pytest.warns(UserWarning, match="armature"):  # the PUMA's URDF by path has none
        arm = robots.load("urdf/puma560_3dof.urdf", joints=["joint2", "joint3"], locked={"joint1": 0.4})
    monkeypatch.chdir(tmp_path)  # the path was relative to where it was loaded, not to here
    tr = simulate(arm, robots.make_controller("pid", arm),
                  generic_scenarios.scenario_for(arm, fault=False, payload=False, duration=0.05))
    assert tr.meta["robot_load"] == {"name": str(URDF_DIR / "puma560_3dof.urdf"),
                                     "joints": ["joint2", "joint3"], "locked": {"joint1": 0.4},
                                     "tool_frame": "tool"}
    tr.save(tmp_path / "run" / "trace")
    with warnings.catch_warnings():
        warnings.filterwarnings("error", category=UserWarning)  # playback needs no armature: no warning about it
        assert cli.main(["play", "run", "--html", "two.html"]) == 0
    assert (tmp_path / "two.html").stat().st_size > 100_000
    tr.meta["robot_load"] = {**tr.meta["robot_load"], "name": str(tmp_path / "gone.urdf")}
    tr.save(tmp_path / "gone" / "trace")
    with pytest.raises(ValueError, match="cannot rebuild robot 'puma560_3dof'.*export_html"):
        cli_playback.robot_of(Trace.load(tmp_path / "gone"))


def test_play_rebuilds_a_preset_robot_under_its_own_name(tmp_path):
    """A preset whose model is another robot reduced (ur5 -> ur5-3dof) records the preset,
    so `run --html` and `play` rebuild the robot the trace names (they refused it as 'ur5')."""
    from puma_ftc import robots
    for preset in robots.PRESETS:
        robot = robots.load(preset)
        again = robots.load(**robot.load_args())
        assert again.name == robot.name and again.nq == robot.nq, preset  # (home: not rebuilt)
        assert again.tool_frame == robot.tool_frame, preset
    out = tmp_path / "run"
    assert cli.main(["run", "ur5-3dof", "--controller", "pid", "--duration", "0.1",
                     "--out", str(out), "--html", str(tmp_path / "run.html")]) == 0
    tr = Trace.load(out)
    assert tr.meta["robot"] == "ur5-3dof" and tr.meta["robot_load"]["name"] == "ur5-3dof"
    assert cli.main(["play", str(out), "--html", str(tmp_path / "play.html")]) == 0
    assert (tmp_path / "play.html").stat().st_size > 100_000


def test_unwritable_outputs_are_refused_before_anything_runs(tmp_path, capsys):
    a_file = tmp_path / "notes.txt"
    a_file.write_text("x")
    binary = tmp_path / "gains.toml"
    binary.write_bytes(b"\xff\xfe[pid]")
    spec = Path(__file__).parents[1] / "examples" / "campaign.toml"
    for argv, message in (
            (["run", "test1", "--out", str(a_file)], "exists and is not a directory"),
            (["compare", "test1", "--out", str(a_file / "x")], f"{a_file} is not a directory"),
            (["run", "test1", "--html", str(tmp_path)], "exists and is a directory"),
            (["run", "test1", "--html", str(a_file / "p.html")], "is not a directory"),
            (["campaign", str(spec), "--out", str(a_file)], "exists and is not a directory"),
            # --html over the run's own files: the trace or metrics just saved were lost
            (["run", "test1", "--out", str(tmp_path / "r"), "--html", str(tmp_path / "r" /
                                                                          "trace.npz")],
             "name an .html file"),
            (["run", "test1", "--out", str(tmp_path / "r"), "--html", str(tmp_path / "r")],
             "name an .html file"),
            (["play", str(a_file), "--html", str(a_file)], "name an .html file"),
            # flags that would be ignored
            (["run", "test1", "--port", "0"], "--port serves a live viewer"),
            (["run", "test1", "--port", "0", "--open"], "--port and --open serve a live viewer"),
            (["run", "test1", "--speed", "2"], "--speed sets the playback of --meshcat or --html"),
            (["play", str(a_file), "--html", str(tmp_path / "p.html"), "--open"],
             "--open serves a live viewer"),
            # a file system that takes no file (os.access says yes to root there): every run
            # was simulated first, then [Errno 2] said nothing of --out
            (["compare", "test1", "--out", "/proc/puma-ftc-x"], "--out /proc/puma-ftc-x: no file "
                                                               "can be made in /proc ("),
            (["run", "test1", "--html", "/proc/x/p.html"], "--html /proc/x/p.html: no file can"),
            (["run", "test1-nofault", "--gains", str(binary)],
             f"--gains: {binary}: not valid TOML: not UTF-8 text (invalid start byte at byte 0)"),
            (["run", "test1-nofault", "--gains", str(tmp_path / "none.toml")],
             f"--gains {tmp_path / 'none.toml'}: No such file or directory"),
            (["compare", "test1-nofault", "--gains", str(tmp_path)],
             f"--gains {tmp_path}: Is a directory")):
        assert cli.main(argv) == 2, argv
        captured = capsys.readouterr()
        assert message in captured.err and captured.out == "", argv  # nothing simulated
    assert a_file.read_text() == "x" and not (tmp_path / "r").exists()


def test_cli_errors_say_what_to_do(tmp_path, capsys):
    """A run shorter than its fault's onset is refused before it runs, naming the scenario
    without the fault; a file that is no trace, and bad model-error flags, are named."""
    for argv, message in (
            (["run", "test1", "--duration", "2"], "outside the run [0, 2.0) s; a shorter run "
                                                  "without the fault: test1-nofault"),
            (["compare", "test2-nopayload", "--duration", "1"], "without the fault: test2-nominal"),
            (["play", str(Path(__file__))], "is neither a run directory nor a .npz trace")):
        assert cli.main(argv) == 2, argv
        captured = capsys.readouterr()
        assert message in captured.err and captured.out == "", argv
    for flag, value, message in (("--model-scale", "-1", "must be a positive number"),
                                 ("--armature-scale", "-1", "must be a non-negative number")):
        with pytest.raises(SystemExit):
            cli.main(["run", "test1", flag, value])
        assert f"argument {flag}: {message}" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli.main(["check-dynamics", "--seed", "-1"])
    assert "argument --seed: must be a non-negative integer" in capsys.readouterr().err


def test_play_says_which_robots_it_can_rebuild(tmp_path, capsys):
    tr = simulate(load_puma(), PID(), get_scenario("test2-nofault"), SimOptions(duration=0.1))
    for robot, why in (("ur5", "the trace has 3 joints but robot 'ur5' loads with 6"),
                       ("arm", "unknown robot 'arm'")):
        tr.meta["robot"] = robot
        tr.save(tmp_path / robot)
        assert cli.main(["play", str(tmp_path / robot), "--html", str(tmp_path / "x.html")]) == 2
        err = capsys.readouterr().err
        assert why in err and "export_html(trace, path, robot)" in err
    assert not (tmp_path / "x.html").exists()


class _Ref:
    """A reference of one's own: constant q_d, with ways to get it wrong."""

    n = 3

    def __init__(self, wrong=None):
        self.wrong = wrong

    def sample(self, t):
        q = np.array([0.3, 0.2, 0.1])
        if self.wrong == "shape":
            return q[:, None], np.zeros(3), np.zeros(3)
        if self.wrong == "two":
            return q, np.zeros(3)
        if self.wrong == "nan" and t > 0.05:
            q = q * np.nan
        if self.wrong == "tuples":  # plain sequences are fine: the loop makes arrays of them
            return tuple(q), (0.0, 0.0, 0.0), [0.0, 0.0, 0.0]
        return q, np.zeros(3), np.zeros(3)


def test_your_own_reference_fault_and_payload_are_checked_where_they_go_wrong(robot):
    from puma_ftc import faults

    base, opts = get_scenario("test2-nominal"), SimOptions(duration=0.1)
    sc = base.replace(reference=_Ref(), q0=np.array([0.3, 0.2, 0.1]))
    good = simulate(robot, make_controller("pid"), sc, opts)  # a good one runs
    seq = simulate(robot, make_controller("pid"), sc.replace(reference=_Ref("tuples")), opts)
    assert np.array_equal(seq.u_cmd, good.u_cmd)
    for wrong in ("shape", "two"):
        with pytest.raises(ValueError, match=r"_Ref.sample\(t\) must return \(q_d, dq_d, ddq_d\)"):
            simulate(robot, make_controller("pid"), sc.replace(reference=_Ref(wrong)), opts)
    for name in ("pid", "aft2bc", "aft1bc"):  # the fuzzy basis raised "x must be finite"
        with pytest.raises(SimulationDiverged, match="the reference returned a non-finite q_d"):
            simulate(robot, make_controller(name), sc.replace(reference=_Ref("nan")), opts)
    nan_fault = faults.CallableFault(lambda t, u: u * np.nan, onset=0.05, n=3)
    with pytest.raises(SimulationDiverged,  # at the sample whose torque it spoilt
                       match=r"t = 0.0500 s \(fault CallableFault returned a non-finite torque"):
        simulate(robot, make_controller("pid"), sc.replace(fault=nan_fault), opts)
    wide = faults.CallableFault(lambda t, u: np.zeros(4), onset=0.0, n=3)
    with pytest.raises(ValueError, match=r"fn returned shape \(4,\) at t = 0 s, expected \(3,\)"):
        simulate(robot, make_controller("pid"), sc.replace(fault=wide), opts)
    for part, bad, missing in (("fault", lambda t, u: u, "apply, active, onsets, reset, validate"),
                               ("payload", 3.0, "__call__, validate"),
                               ("reference", None, "n, sample")):
        with pytest.raises(TypeError, match=f"{part} .* lacks {missing}: see puma_ftc"):
            base.replace(**{part: bad})


def test_a_callable_fault_on_one_joint_is_that_joints_fault(robot):
    from puma_ftc import faults

    f = faults.CallableFault(lambda t, u: u + 300.0 * np.sin(2 * np.pi * t), onset=1.0,
                             joints=(1,), n=3)
    np.testing.assert_array_equal(f.onsets, [np.inf, 1.0, np.inf])
    np.testing.assert_allclose(f.apply(1.25, np.ones(3)), [1.0, 301.0, 1.0])
    np.testing.assert_array_equal(f.apply(0.5, np.ones(3)), np.ones(3))
    tr = simulate(robot, make_controller("pid"), get_scenario("test2-nominal").replace(fault=f),
                  SimOptions(duration=2.0))
    assert tr.fault_active[:, 1].sum() == 1001 and not tr.fault_active[:, [0, 2]].any()
    m = metrics.of_trace(tr)
    assert np.isnan(m["recovery_time"][[0, 2]]).all() and np.isfinite(m["IAE_after_fault"][1])
    with pytest.raises(ValueError, match="fn must be callable"):
        faults.CallableFault(3.0, onset=0.0, n=3)


def test_a_shed_payload_takes_its_own_energy_with_it(robot):
    """docs/scenarios.md: with u = 0 the arm's energy is conserved on either side of a
    payload drop, and at the drop it changes by exactly the shed mass's own energy at the tool,
    ½ Δm |v_tool|² + Δm g z_tool (point mass, velocities continuous: no impulse)."""

    from puma_ftc.payloads import StaircasePayload

    sc = replace(get_scenario("test1-nominal"), payload=StaircasePayload((0.0, 0.5), (10.0, 2.0)),
                 duration=1.0)
    tr = simulate(robot, ConstantTorque(np.zeros(3)), sc)
    model, data = robot.model, robot.data

    def energy(k, m0):
        robot.set_payload(m0)
        return (pin.computeKineticEnergy(model, data, tr.q[k], tr.dq[k])
                + pin.computePotentialEnergy(model, data, tr.q[k]))

    drop = 500  # t = 0.5 s, the first sample at 2 kg
    assert tr.payload[drop - 1] == 10.0 and tr.payload[drop] == 2.0
    before = [energy(k, 10.0) for k in range(drop)]
    after = [energy(k, 2.0) for k in range(drop, len(tr.t))]
    assert np.ptp(before) < 1e-8 and np.ptp(after) < 1e-8  # measured 8e-10 and 4e-10 J
    assert np.abs(tr.dq[drop]).max() > 0.5  # the arm is moving when the mass leaves
    robot.set_payload(0.0)
    pin.forwardKinematics(model, data, tr.q[drop], tr.dq[drop])
    pin.updateFramePlacements(model, data)
    v_tool = pin.getFrameVelocity(model, data, robot.tool_frame_id, pin.LOCAL_WORLD_ALIGNED).linear
    z_tool = data.oMf[robot.tool_frame_id].translation[2]
    shed = 8.0 * (0.5 * v_tool @ v_tool + 9.81 * z_tool)
    assert after[0] - before[-1] == pytest.approx(-shed, abs=1e-9)  # measured 3e-11 J
    assert after[0] - before[-1] == pytest.approx(40.30, abs=0.005)  # the figure in the docs
    robot.set_payload(0.0)


class _SampledOnly:
    """A reference or payload seen only through sample(t) / __call__(t), so simulate()
    calls it sample by sample instead of evaluating the built-in kind in blocks."""

    def __init__(self, inner):
        self.inner, self.n = inner, getattr(inner, "n", None)

    def sample(self, t):
        assert type(t) is float  # the loop's own sample time k / rate, as before blocks
        return self.inner.sample(t)

    def __call__(self, t):
        assert type(t) is float
        return self.inner(t)

    def validate(self, duration):
        self.inner.validate(duration)


def _applied_only(fault):
    """``fault`` as an instance of a subclass of its kind whose apply(t, u) is called with
    the loop's own float sample time, so simulate() applies it sample by sample instead of
    adding the b(t) of the built-in kind evaluated in blocks."""
    kind = type(fault)

    def apply(self, t, u):
        assert type(t) is float
        return kind.apply(self, t, u)

    sub = type(f"AppliedOnly{kind.__name__}", (kind,), {"apply": apply})
    return sub(**{f.name: getattr(fault, f.name) for f in dataclasses.fields(fault)})


# test2's fault is Additive (Eq. 52), the others are added to test1-nofault: all three
# kinds that simulate() evaluates before the loop
_BLOCK_FAULTS = {"test1-nofault": None, "test2": None,
                 "drift": faults.Drift(rate=[400.0, -300.0, 0.0], onset=[1.0, 4.5, np.inf],
                                       limit=[300.0, 250.0, np.inf], end=[4.0, np.inf, np.inf]),
                 "intermittent": faults.Intermittent(U0=[-200.0, 150.0, 90.0], onset=1.2,
                                                     period=0.3, duty=0.4, end=4.7)}


@pytest.mark.parametrize("name", list(_BLOCK_FAULTS))
def test_blocks_of_evaluated_inputs_give_the_sample_by_sample_run_bit_for_bit(robot, name,
                                                                              monkeypatch):
    # simulate() takes the built-in references and payloads from evaluate() in blocks of
    # 4096 samples, and the added torque of the built-in additive faults from apply() of
    # a column of times; the same objects called at each sample must give the same run
    fault = _BLOCK_FAULTS[name]
    sc = get_scenario("test1-nofault" if fault is not None else name)
    sc = sc if fault is None else sc.replace(fault=fault)
    opts = SimOptions(duration=5.0)  # > one block, and Test 2's cycloid ends at t_f = 5 s
    kind, calls = type(sc.fault), []
    monkeypatch.setattr(kind, "apply", lambda self, t, u, apply=kind.apply:
                        calls.append(np.ndim(t)) or apply(self, t, u))
    blocks = simulate(robot, make_controller("aft2bc"), sc, opts)
    if kind is not faults.NoFault:  # b(t) of a block's column of times, never of a sample
        assert calls == [2, 2] and blocks.t.size == 5001
    own_fault = sc.fault if kind is faults.NoFault else _applied_only(sc.fault)
    single = simulate(robot, make_controller("aft2bc"),
                      sc.replace(reference=_SampledOnly(sc.reference),
                                 payload=_SampledOnly(sc.payload), fault=own_fault), opts)
    assert single.meta["reference"] == single.meta["payload"] == "_SampledOnly"  # not a dataclass
    single.meta.update({k: blocks.meta[k] for k in ("reference", "payload", "fault")})
    assert blocks == single
    for key in ("q", "dq", "q_ref", "dq_ref", "ddq_ref", "u_cmd", "u_applied", "payload"):
        assert getattr(blocks, key).tobytes() == getattr(single, key).tobytes(), key  # ±0 too
    assert blocks.t.size > 4096  # more than one block
    if name != "test1-nofault":  # the fault acted, and its torque is the applied one
        assert blocks.fault_active.any() and not np.array_equal(blocks.u_applied, blocks.u_cmd)


def test_an_added_torque_of_minus_zero_adds_as_the_fault_does(robot):
    """b(t) = -0.0 (a Drift of negative rate at its onset) added to a command of -0.0 is
    -0.0: the b(t) evaluated before the loop came out +0.0 (a reviewer)."""

    class MinusZero(Controller):
        name = "minus-zero"

        def step(self, t, q, dq, qd, dqd, ddqd):
            return np.full(3, -0.0)

    sc = get_scenario("test2-nominal", duration=0.2).replace(
        fault=faults.Drift(rate=-5.0, onset=0.1, n=3))
    blocks = simulate(robot, MinusZero(), sc)
    single = simulate(robot, MinusZero(), sc.replace(fault=_applied_only(sc.fault)))
    assert np.signbit(blocks.u_applied[100]).all()  # the onset sample: -0.0 + -0.0
    assert blocks.u_applied.tobytes() == single.u_applied.tobytes()


def test_your_own_reference_and_payload_are_called_at_their_sample_in_turn_with_the_controller(robot):
    # only the built-in kinds are evaluated before the loop: anything else (a subclass
    # too) is called at each sample, between the controller's steps, as it may depend on it
    calls = []

    class Ref(Sinusoid):
        def sample(self, t):
            calls.append(("ref", t))
            qd, dqd, ddqd = super().sample(t)
            return qd + 0.01, dqd, ddqd

    class Load(ConstantPayload):
        def __call__(self, t):
            calls.append(("payload", t))
            return 2.0 + t

    class Logged(PID):
        def step(self, t, *args):
            calls.append(("step", t))
            return super().step(t, *args)

    base = get_scenario("test1-nofault")
    sc = base.replace(reference=Ref(**{k: getattr(base.reference, k)
                                      for k in ("offset", "amplitude", "omega", "phase")}),
                      payload=Load(0.0))
    tr = simulate(robot, Logged(), sc, SimOptions(duration=0.01))
    run = calls[calls.index(("ref", 0.0)) - 1:]  # before it: the payload's validation
    t = [k / 1000.0 for k in range(11)]
    assert run == [(what, tk) for tk in t for what in ("payload", "ref", "step")]
    np.testing.assert_array_equal(tr.payload, 2.0 + np.array(t))
    np.testing.assert_array_equal(tr.q_ref, base.reference.evaluate(np.array(t))[0] + 0.01)


def test_the_speed_bound_is_each_joints_speed(robot):
    # the loop's first test is |q̇|² < max_speed²; a run whose fastest joint passes the
    # bound by a hair must still stop, and one that stays a hair below must not
    sc, pid = get_scenario("test1-nofault"), make_controller("pid")
    free = simulate(robot, pid, sc, SimOptions(duration=0.2))
    peak = np.abs(free.dq).max()
    norms = np.sqrt((free.dq**2).sum(axis=1))
    assert norms.max() > 1.2 * peak  # other joints move too: the two tests differ here
    with pytest.raises(SimulationDiverged, match="max_speed"):
        simulate(robot, make_controller("pid"), sc, SimOptions(duration=0.2, max_speed=peak * (1 - 1e-12)))
    again = simulate(robot, make_controller("pid"), sc,
                     SimOptions(duration=0.2, max_speed=peak * (1 + 1e-12)))
    assert again == replace(free, meta=again.meta)
    # the bound itself is admissible (|q̇| > max_speed diverges, as the docs and the
    # message say; at the bound it read "|dq| = 7.7 > max_speed = 7.7")
    at = simulate(robot, make_controller("pid"), sc, SimOptions(duration=0.2, max_speed=peak))
    assert at == replace(free, meta=at.meta)


def test_rate_and_speed_bound_of_any_float_type_are_python_floats(robot):
    opts = SimOptions(rate=np.float32(1000.0), max_speed=np.float32(7.7), duration=np.int64(1))
    assert [type(x) for x in (opts.rate, opts.max_speed, opts.duration)] == [float] * 3
    assert opts.max_speed == float(np.float32(7.7))
    sc = get_scenario("test1-nofault")
    a = simulate(robot, make_controller("pid"), sc, SimOptions(rate=np.float32(1000.0), duration=0.1))
    b = simulate(robot, make_controller("pid"), sc, SimOptions(rate=1000.0, duration=0.1))
    assert a == b


def test_fault_active_is_each_samples_active_for_every_fault_kind(robot):
    from puma_ftc import faults

    class Late(faults.Additive):  # active from 0.05 s after its onset; one time at a time
        def active(self, t):
            return np.asarray(super().active(float(t) - 0.05))

    kinds = [faults.Additive([10.0, 0.0, 5.0], onset=[0.1, np.inf, 0.2], end=0.3),
             faults.LossOfEffectiveness(0.3, 0.15, n=3),
             faults.Drift(20.0, 0.1, limit=30.0, joints=(2,), n=3),
             faults.Stuck(0.25, joints=(0,), n=3),
             faults.Intermittent(40.0, 0.05, period=0.1, duty=0.3, n=3),
             faults.CallableFault(lambda t, u: u + 1.0, onset=0.33, joints=(1,), n=3),
             faults.Compose(faults.Additive(5.0, 0.12, n=3), faults.Stuck(0.2, joints=(2,), n=3)),
             faults.Compose(faults.NoFault(n=3), faults.Additive(5.0, 0.12, joints=(1,), n=3)),
             faults.Compose(faults.NoFault(), Late(5.0, 0.12, n=3)),  # per sample: a subclass
             faults.NoFault(n=3), faults.NoFault()]
    sc = get_scenario("test2-nominal")
    for f in kinds:
        tr = simulate(robot, make_controller("pid"), sc.replace(fault=f), SimOptions(duration=0.4))
        want = [np.asarray(f.active(float(t)), bool) for t in tr.t]
        want = np.array([w if w.size else np.zeros(3, bool) for w in want])
        assert np.array_equal(tr.fault_active, want), type(f).__name__
        assert tr.fault_active.any() == (type(f) is not faults.NoFault), type(f).__name__


def test_an_onset_after_the_last_acting_sample_is_refused_and_one_at_it_acts():
    """Onset 2.9995 s in a 3 s run at 1 kHz: the fault was first active at t = 3.0 s, the
    last sample, whose torque is never applied over a step; the run equalled the healthy one
    and the metrics said "recovered in 0 s" (a researcher's trial)."""
    from puma_ftc.batch import simulate_batch

    base = get_scenario("test2", duration=3.0)
    late = base.replace(fault=Additive(1000.0, 2.9995, n=3))
    message = (r"fault onset\(s\) \[2.9995 2.9995 2.9995\] s of joint\(s\) 1, 2, 3 \(counting "
               r"from 1\) lie after t = 2.999 s, the last sample whose torque acts in a 3.0 s "
               r"run at 1000 Hz: the fault would never act")
    with pytest.raises(ValueError, match=message):
        simulate(load_puma(), make_controller("pid"), late)
    with pytest.raises(ValueError, match=message):
        simulate_batch([late], make_controller("pid"))
    with pytest.raises(ValueError, match="lie after t = 2.998 s"):  # at 500 Hz
        simulate(load_puma(), make_controller("pid"), late, SimOptions(rate=500.0))
    last = base.replace(fault=Additive(1000.0, 2.999, n=3))
    tr = simulate(load_puma(), make_controller("pid"), last)
    healthy = simulate(load_puma(), make_controller("pid"), base.replace(fault=NoFault()))
    assert tr.fault_active[-2:].all() and not tr.fault_active[:-2].any()
    assert not np.array_equal(tr.q[-1], healthy.q[-1])  # it acted, over the last step


def test_a_fault_that_acts_at_no_sample_is_refused_a_stage_of_a_compose_too():
    """An Additive from 1.0001 to 1.0009 s at 1 kHz, or a composed Stuck whose onset is
    after the last acting sample (hidden by the Compose's earliest onset), never acted
    and passed (a review of the change)."""
    from puma_ftc import faults as F
    base = get_scenario("test2", duration=3.0)
    with pytest.raises(ValueError, match=r"fault Additive on joint\(s\) 1, 2, 3 \(counting from "
                                         r"1\) is active at no sample of the run at 1000 Hz"):
        simulate(load_puma(), make_controller("pid"),
                 base.replace(fault=F.Additive(1000.0, 1.0001, end=1.0009, n=3)))
    late = F.Compose(F.Additive(100.0, 1.0, n=3), F.Stuck(2.9995, joints=(1,), n=3))
    with pytest.raises(ValueError, match=r"\[2.9995\] s \(the composed Stuck\) of joint\(s\) 2 "
                                         r"\(counting from 1\) lie after t = 2.999 s"):
        simulate(load_puma(), make_controller("pid"), base.replace(fault=late))
    short = F.Compose(F.Additive(1000.0, 1.0001, end=1.0009, joints=(0,), n=3),
                      F.Additive(1.0, 0.5, n=3))
    with pytest.raises(ValueError, match=r"Additive \(the composed Additive\) on joint\(s\) 1 "):
        base.replace(fault=short).validate(3.0, 1000.0)
    # one sample in the window, or pulses of half a sample that still hit one each period
    base.replace(fault=F.Additive(1000.0, 1.0001, end=1.0011, n=3)).validate(3.0, 1000.0)
    pulses = F.Intermittent(50.0, 1.0, period=0.01, duty=0.05, n=3)
    base.replace(fault=pulses).validate(3.0, 1000.0)
    with pytest.raises(ValueError, match="Intermittent on joint"):  # at 300 Hz they miss
        base.replace(fault=F.Intermittent(50.0, 1.001, period=0.01, duty=0.05, end=1.005,
                                          n=3)).validate(3.0, 300.0)


def test_a_divergence_stays_the_error_when_its_part_cannot_be_recorded(robot):
    """Building SimulationDiverged.trace asks the fault which joints were faulty at every
    sample; a fault of one's own whose active() fails there must not replace the error."""
    class Fragile:  # a fault of one's own: its apply blows up, its active() fails
        n, onsets = 3, np.zeros(3)

        def apply(self, t, u):
            return u * 1e12 if t > 0.01 else u

        def active(self, t):
            raise RuntimeError("my active() is broken")

        def reset(self):
            pass

        def validate(self, n, duration):
            pass

    sc = get_scenario("test1-nofault", duration=0.5).replace(fault=Fragile())
    with pytest.raises(SimulationDiverged) as info:
        simulate(robot, PID(), sc)
    assert info.value.trace is None


def test_a_scenario_is_equal_to_itself_only_and_hashable():
    """s == s.replace(q0=s.q0.copy()) raised numpy's "truth value of an array is
    ambiguous", and hash(s) a TypeError (a user trial); its parts compare by identity."""
    s = get_scenario("test2")
    other = s.replace(q0=s.q0.copy())
    assert s == s and s != other and {s: 1, other: 2}[other] == 2
    assert s.reference == other.reference  # the same parts, shared


def test_a_class_a_function_a_progress_or_a_name_that_is_wrong_says_so():
    """simulate(robot, PD, ...) said "got ABCMeta"; progress="yes" "'str' object is not
    callable" after the set-up; a name of None ran (compare refuses it) (a user trial)."""
    robot, sc = load_puma(), get_scenario("test1-nofault", duration=0.01)
    for args, message in (
            ((PID, sc), "got the class PID itself (an instance is meant: PID(...))"),
            ((PID(), test1), "got the function test1 (what it returns is meant: test1(...))")):
        with pytest.raises(ValueError, match=re.escape(message)):
            simulate(robot, *args)
    with pytest.raises(ValueError, match="progress must be None or called as progress"):
        simulate(robot, PID(), sc, progress="yes")
    nameless = PID()
    nameless.name = None
    with pytest.raises(ValueError, match="PID's name must be a non-empty string"):
        simulate(robot, nameless, sc)


def test_a_run_that_diverges_plays_its_part_in_the_live_viewer(tmp_path):
    """`run --meshcat` of a run that diverged printed the error and served nothing, where
    --html wrote the part up to the divergence (a user trial): the viewer serves that part
    until Ctrl-C, and the exit status is still 2."""
    import re
    import urllib.request

    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parents[1])}
    proc = subprocess.Popen([sys.executable, "-m", "puma_ftc.cli", "run", "test1", "--controller",
                             "aft2bc", "--gains",
                             str(Path(__file__).parents[1] / "examples/gains/on_test2.toml"),
                             "--meshcat", "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        seen, deadline = b"", time.monotonic() + 120
        while b"Ctrl-C to quit" not in seen and time.monotonic() < deadline:
            if select.select([proc.stdout], [], [], 1.0)[0]:
                seen += os.read(proc.stdout.fileno(), 4096)
        url = re.search(rb"Meshcat viewer: (http://127\.0\.0\.1:\d+/static/)", seen)
        assert url, seen
        with urllib.request.urlopen(url.group(1).decode(), timeout=10) as page:
            assert page.status == 200 and b"meshcat" in page.read().lower()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    err = err.decode()
    assert proc.returncode == 2, err
    assert "the viewer plays it up to t = 0.092 s, its last sample before" in err
    assert "puma-ftc: error:" in err and "Traceback" not in err
