"""Many scenarios at once: the loop of :func:`puma_ftc.simulate.simulate`, in lock-step over
a batch.

``simulate_batch(scenarios, controller, options)`` runs B scenarios of n joints as one
system of arrays of shape (B, n): the controller steps on a batch of states
(``AFT2BC.reset(n, dt, batch=B)``, ``PID.reset(n, dt, batch=B)``), the plant is the
closed form of Appendix A evaluated for all B states at once (:class:`BatchClosedForm`),
and each scenario keeps its own reference, payload schedule, fault, initial state, noise
and seed (:mod:`puma_ftc.batch_inputs`). The steps are those of ``simulate``: at t_k the
payload m0(t_k), the reference, the noisy measurement, the controller, saturation and fault,
then ``substeps`` RK4 steps under a zero-order hold. The numbers are those of B single runs
of ``simulate(ClosedFormPlant(), controller, scenario, options)`` up to rounding
(``tests/test_batch.py`` checks ≤ 1e-9).

Histories are not kept unless asked (``traces=True``): the indices of
:func:`puma_ftc.metrics.of_trace` are accumulated chunk by chunk
(:mod:`puma_ftc.batch_metrics`). A run that diverges is marked and put back at rest at
its q0 (its results are discarded); the others go on.
"""

from __future__ import annotations

import inspect
import time
from dataclasses import dataclass

import numpy as np

from ._numbers import check_bool
from .batch_inputs import BatchInputs, _payload_key
from .batch_metrics import StreamingIndices
from .closed_form import ClosedForm, _trig
from .plant import ClosedFormPlant, PinocchioPlant
from .robot import Robot
from .run_record import DiagnosticsRecord, diagnostic_units, run_meta
from .scenarios import Scenario
from .simulate import (SimOptions, SimulationDiverged, _rk4, check_record_fits,
                       fault_active_rows, nonfinite_torque_reason, sample_count, sample_times)
from .trace import Trace

#: Samples per chunk of precomputed inputs: bounds memory at ~20 arrays of (chunk, B, n).
DEFAULT_CHUNK = 500


class BatchClosedForm:
    """q̈ of Eq. (3)/(4) for B states at once: ``acceleration(q, dq, u, m0)`` with q, dq, u
    of shape (B, 3) and m0 (B,).

    ``fast=True`` (default) evaluates the trigonometric terms once per call and the terms of
    Appendix A by :class:`ClosedForm`'s own (private) methods, then solves the B 3×3 systems
    by cofactors; ``fast=False`` solves them as ``ClosedForm.forward_dynamics`` does (LAPACK).
    Both honour the model's :class:`closed_form.Errata`; they agree to rounding. Neither
    checks its inputs (``forward_dynamics`` refuses a non-finite state): a run whose state
    turns non-finite is marked diverged by the loop, and the others go on.
    """

    name = "closed-form"
    robot_name = "puma560_3dof"
    nv = 3

    def __init__(self, closed_form: ClosedForm | None = None, fast: bool = True):
        if closed_form is not None and not isinstance(closed_form, ClosedForm):
            raise ValueError(f"closed_form must be a ClosedForm, got {closed_form!r}")
        self.cf = ClosedForm() if closed_form is None else closed_form
        self.fast = check_bool(fast, "fast")

    def meta(self) -> dict:
        """The closed form's errata and parameters, for the traces (``ClosedForm.meta``)."""
        return self.cf.meta()

    def acceleration(self, q, dq, u, m0):
        """q̈ [rad/s²], (B, 3), at joint angles ``q`` [rad] and speeds ``dq`` [rad/s] under
        the applied torques ``u`` [N·m], each (B, 3), with payload masses ``m0`` [kg], (B,)."""
        cf, m0 = self.cf, np.asarray(m0, dtype=float)
        if not self.fast:
            return cf._forward(_trig(q), dq, u, m0)
        return solve3(*cf._forward_terms(_trig(q), dq, u, m0))


def solve3(a: np.ndarray, r: np.ndarray) -> np.ndarray:
    """x with a x = r for a batch of 3×3 systems, a (B, 3, 3), r (B, 3), by the adjugate
    (Cramer's rule): elementwise over the batch, no per-matrix LAPACK call."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = (
        [a[:, i, j] for j in range(3)] for i in range(3))
    c00 = a11 * a22 - a12 * a21
    c01 = a12 * a20 - a10 * a22
    c02 = a10 * a21 - a11 * a20
    inv_det = 1.0 / (a00 * c00 + a01 * c01 + a02 * c02)
    r0, r1, r2 = r[:, 0], r[:, 1], r[:, 2]
    x = np.empty_like(r)
    x[:, 0] = (c00 * r0 + (a02 * a21 - a01 * a22) * r1 + (a01 * a12 - a02 * a11) * r2) * inv_det
    x[:, 1] = (c01 * r0 + (a00 * a22 - a02 * a20) * r1 + (a02 * a10 - a00 * a12) * r2) * inv_det
    x[:, 2] = (c02 * r0 + (a01 * a20 - a00 * a21) * r1 + (a00 * a11 - a01 * a10) * r2) * inv_det
    return x


def supports_batch(controller) -> bool:
    """Whether ``controller.reset`` takes ``batch=`` (AFT2BC, its twin, PID)."""
    return "batch" in inspect.signature(controller.reset).parameters


def _batched(controller, n, dt, B):
    if not supports_batch(controller):
        raise ValueError(f"controller {controller.name!r} has no batch mode (its reset() takes no "
                         "batch=); run it with puma_ftc.simulate")
    controller.reset(n, dt, batch=B)
    return controller


@dataclass
class BatchResult:
    """``metrics[b]``: the indices of run b as ``metrics.of_trace`` gives them (None if it
    diverged); ``status[b]``: "ok" or "diverged"; ``messages[b]``: why it diverged ("" if
    not); ``traces``: the :class:`Trace` of each run if asked for; ``wall``: seconds;
    ``steps``: control steps per run."""

    metrics: list
    status: list
    messages: list
    traces: list | None
    wall: float
    steps: int


def simulate_batch(scenarios, controller, options=SimOptions(), *, plant=None,
                   traces: bool = False, chunk: int = DEFAULT_CHUNK, progress=None) -> BatchResult:
    """Run ``controller`` (one instance with a batch mode, the same gains for every run; it
    is reset for the batch) on each of ``scenarios``; ``options`` is one :class:`SimOptions`
    or one per scenario (rate, substeps and the run length must agree; noise, seed, torque
    limit and max_speed may differ).

    ``plant``: a :class:`BatchClosedForm` (default: corrected closed form). ``traces``: also
    return every run's :class:`Trace` (memory: ~20 (steps + 1) × B × n floats).
    ``progress(k, total)`` is called once per chunk of samples.
    """
    t_start = time.perf_counter()
    traces = check_bool(traces, "traces")  # "no" is truthy: every trace kept
    if isinstance(scenarios, Scenario):
        raise ValueError("simulate_batch takes a list of scenarios; for one run, [scenario] "
                         "(or puma_ftc.simulate)")
    scenarios = list(scenarios)
    B = len(scenarios)
    if B == 0:
        raise ValueError("simulate_batch needs at least one scenario")
    if not all(isinstance(s, Scenario) for s in scenarios):
        raise ValueError("simulate_batch takes Scenario objects, got "
                         f"{sorted({type(s).__name__ for s in scenarios})}")
    plant = plant or BatchClosedForm()
    if isinstance(plant, (Robot, PinocchioPlant, ClosedFormPlant)):
        raise ValueError(f"simulate_batch steps B runs of the closed form at once: give a "
                         f"BatchClosedForm, not a {type(plant).__name__} (one run at a time: "
                         "puma_ftc.simulate)")
    n = plant.nv
    opts = _options(options, B)
    o0 = opts[0]
    durations = {o.duration or s.duration for o, s in zip(opts, scenarios)}
    for name in ("rate", "substeps"):
        values = sorted({getattr(o, name) for o in opts})
        if len(values) > 1:
            raise ValueError(f"the runs of a batch must share {name}; got {values}")
    if len(durations) > 1:
        raise ValueError(f"the runs of a batch must have one duration; got {sorted(durations)}")
    duration = durations.pop()
    _validate(scenarios, n, duration, o0.rate)
    for o in opts:
        o.check_joints(n)
    dt = 1.0 / o0.rate
    steps = sample_count(duration, o0.rate)
    if traces:  # B traces kept (without them a batch streams its indices, chunk by chunk)
        check_record_fits(B * (steps + 1), 7 * n + 1, f"batch of {B} runs")
    units = diagnostic_units(getattr(controller, "diagnostic_units", None))  # before the run
    ctrl = _batched(controller, n, dt, B)
    loop = _Loop(scenarios, opts, ctrl, plant, n, o0.rate, steps, traces, units)
    loop.run(max(1, int(chunk)), progress)
    return loop.result(time.perf_counter() - t_start)


def _validate(scenarios, n, duration, rate):
    """``Scenario.validate`` for each scenario, but each distinct payload schedule is sampled
    once (its check loops over 1001 times in Python; a batch often shares one schedule)."""
    checked = set()
    for s in scenarios:
        if s.n != n:
            raise ValueError(f"scenario {s.name!r} has {s.n} joints, the plant has {n}")
        key = _payload_key(s.payload)
        if key in checked:
            s.validate_fault(duration, rate)
        else:
            s.validate(duration, rate)
            checked.add(key)


def _options(options, B):
    if isinstance(options, SimOptions):
        return [options] * B
    opts = list(options)
    if len(opts) != B or not all(isinstance(o, SimOptions) for o in opts):
        raise ValueError(f"options must be one SimOptions or {B} of them")
    return opts


class _Loop:
    """The state of a batched run; :meth:`run` advances it chunk by chunk."""

    def __init__(self, scenarios, opts, ctrl, plant, n, rate, steps, traces, units=None):
        B = len(scenarios)
        self.scenarios, self.opts, self.ctrl, self.plant = scenarios, opts, ctrl, plant
        self.B, self.n, self.rate, self.dt, self.steps = B, n, rate, 1.0 / rate, steps
        self.substeps = opts[0].substeps
        self.inputs = BatchInputs(scenarios, opts, n, rate, steps + 1)
        self.q = np.stack([s.q0 for s in scenarios])
        self.v = np.stack([s.dq0 for s in scenarios])
        limits = [np.inf if o.torque_limit is None else o.torque_limit for o in opts]
        self.limit = None if all(o.torque_limit is None for o in opts) else np.stack(
            [np.broadcast_to(np.asarray(x, float), (n,)) for x in limits])
        self.max_speed = np.array([o.max_speed for o in opts])
        onsets = np.full((B, n), np.inf)
        faulty = np.zeros(B, bool)
        for b, s in enumerate(scenarios):
            o = np.asarray(s.fault.onsets, float)
            if o.size:
                onsets[b] = o
                faulty[b] = bool(np.isfinite(o).any())
        self.indices = StreamingIndices(rate, steps + 1, onsets, faulty)
        self.alive = np.ones(B, bool)
        self.messages = [""] * B
        self.held = [None] * self.inputs.depth  # Stuck: held torque and latch per stage
        self.record = _History(steps + 1, B, n, units) if traces else None  # units: checked

    def run(self, chunk, progress):
        rows = self.steps + 1
        for k0 in range(0, rows, chunk):
            k1 = min(k0 + chunk, rows)
            self._chunk(k0, k1)
            if progress is not None:
                progress(k1, rows)

    def _chunk(self, k0, k1):
        inp, ctrl, dt = self.inputs, self.ctrl, self.dt
        t_chunk = inp.times(k0, k1)
        qd_c, dqd_c, ddqd_c = inp.reference(t_chunk)
        m0_c = inp.payload(t_chunk)
        if not np.all((m0_c >= 0) & (m0_c < np.inf)):  # as simulate's set_payload refuses
            i, b = np.argwhere(~((m0_c >= 0) & (m0_c < np.inf)))[0]
            raise ValueError(f"payload {type(self.scenarios[b].payload).__name__} of run {b} "
                             f"at t = {t_chunk[i]:.4f} s: payload mass must be non-negative "
                             f"and finite, got {float(m0_c[i, b])!r} kg")
        stages = inp.fault(t_chunk)
        nq_c, ndq_c = inp.noise(k0, k1)
        e_c = np.empty((k1 - k0, self.B, self.n))
        u_c = np.empty_like(e_c)
        accel, limit, substeps, rec = self.plant.acceleration, self.limit, self.substeps, self.record
        q, v = self.q, self.v
        for i, k in enumerate(range(k0, k1)):
            t = float(t_chunk[i])  # = sample_times(k, rate), computed for the chunk
            # copies, as simulate gives: a controller that writes into its inputs must not
            # move the plant or change the recorded reference (B × n each: cheap here)
            qm = q.copy() if nq_c is None else q + nq_c[i]
            vm = v.copy() if ndq_c is None else v + ndq_c[i]
            u = ctrl.step(t, qm, vm, qd_c[i].copy(), dqd_c[i].copy(), ddqd_c[i].copy())
            if k == 0:
                u = self._check_torque(u)
            if not np.isfinite(u).all():  # as simulate: the controller's (or reference's) fault
                self._nonfinite_torque(t, q, v, u, (qd_c[i], dqd_c[i], ddqd_c[i]))
            u_f = u if limit is None else np.clip(u, -limit, limit)
            for d, (a, b, latch) in enumerate(stages):
                u_f = self._stage(d, i, u_f, a, b, latch)
            np.subtract(qd_c[i], q, out=e_c[i])
            u_c[i] = u
            if rec is not None:
                rec.record(k, q, v, qd_c[i], dqd_c[i], ddqd_c[i], u, u_f, m0_c[i], ctrl.diagnostics())
            if k == self.steps:
                break
            m0 = m0_c[i]
            q, v = _rk4(lambda q_, v_, tau: accel(q_, v_, tau, m0), q, v, u_f, dt, substeps)
            speed = np.abs(v).max(axis=1)
            if not np.all(speed <= self.max_speed):  # as simulate: beyond the bound (or NaN)
                q, v = self._diverged(sample_times(k + 1, self.rate), q, v, speed)
        self.q, self.v = q, v
        self.indices.update(k0, e_c, u_c)

    def _stage(self, d, i, u, a, b, latch):
        if a is not None:
            u = a[i] * u
        if b is not None:
            u = u + b[i]
        if latch is not None:  # faults.Stuck: hold the torque of the first sample on
            if self.held[d] is None:
                self.held[d] = (np.zeros_like(u), np.zeros(u.shape, bool))
            held, latched = self.held[d]
            new = latch[i] & ~latched
            held[new] = u[new]
            latched |= new
            u = np.where(latch[i], held, u)
        return u

    def _check_torque(self, u):
        u = np.asarray(u, dtype=float)
        if u.shape != (self.B, self.n):
            raise ValueError(f"controller {self.ctrl.name!r} returned torque of shape {u.shape} "
                             f"in batch mode, expected ({self.B}, {self.n})")
        return u

    def _nonfinite_torque(self, t, q, v, u, ref):
        """Mark the live runs whose torque at t is not finite, with simulate's message; the
        state they step into is then put back at rest by :meth:`_diverged`."""
        for b in np.flatnonzero(~np.isfinite(u).all(axis=1) & self.alive):
            reason = nonfinite_torque_reason(self.ctrl.name, u[b], [x[b] for x in ref])
            self.messages[b] = str(SimulationDiverged(t, q[b].copy(), v[b].copy(), reason))
            self.alive[b] = False

    def _diverged(self, t, q, v, speed):
        """Mark the runs that just left the admissible region and put every dead run back
        at rest at its q0. A dead run is still stepped (the batch keeps its shape) and put
        back whenever it leaves the region again; its indices and trace are discarded."""
        bad = np.flatnonzero(~(speed <= self.max_speed) & self.alive)
        for b in bad:
            reason = "non-finite state" if not np.isfinite(speed[b]) else \
                f"|dq| = {speed[b]:.6g} > max_speed = {self.max_speed[b]:g} rad/s"
            self.messages[b] = str(SimulationDiverged(t, q[b].copy(), v[b].copy(), reason))
            self.alive[b] = False
        q, v = q.copy(), v.copy()
        dead = ~self.alive
        q[dead] = np.stack([s.q0 for s in self.scenarios])[dead]
        v[dead] = 0.0
        return q, v

    def result(self, wall) -> BatchResult:
        metrics = [self.indices.result(b) if self.alive[b] else None for b in range(self.B)]
        status = ["ok" if a else "diverged" for a in self.alive]
        traces = None
        if self.record is not None:
            traces = [self.record.trace(b, s, o, self.rate, self.ctrl.name, self.plant)
                      if self.alive[b] else None
                      for b, (s, o) in enumerate(zip(self.scenarios, self.opts))]
        return BatchResult(metrics, status, self.messages, traces, wall, self.steps)


class _History:
    """Full histories (samples, runs, joints), for ``traces=True``."""

    FIELDS = ("q", "dq", "q_ref", "dq_ref", "ddq_ref", "u_cmd", "u_applied")

    def __init__(self, rows, B, n, units=None):
        self.rows = rows
        for name in self.FIELDS:
            setattr(self, name, np.empty((rows, B, n)))
        self.payload = np.empty((rows, B))
        self.diag = DiagnosticsRecord(rows, batch=B, units=units)  # as simulate's, (B, ...)

    def record(self, k, q, v, qd, dqd, ddqd, u, u_f, m0, diag):
        for name, x in zip(self.FIELDS, (q, v, qd, dqd, ddqd, u, u_f)):
            getattr(self, name)[k] = x
        self.payload[k] = m0
        self.diag.record(k, diag)

    def trace(self, b, scenario, options, rate, controller_name, plant) -> Trace:
        t = sample_times(np.arange(self.rows), rate)
        n = self.q.shape[2]
        active = fault_active_rows(scenario.fault, t, n)
        meta = run_meta(plant, controller_name, scenario, options,
                        options.duration or scenario.duration, scenario.fault.onsets,
                        self.diag.recorded_units())
        arrays = {name: getattr(self, name)[:, b].copy() for name in self.FIELDS}
        diag = {key: x[:, b].copy() for key, x in (self.diag.arrays or {}).items()}
        return Trace(t=t, payload=self.payload[:, b].copy(), fault_active=active,
                     diagnostics=diag, meta=meta, **arrays)
