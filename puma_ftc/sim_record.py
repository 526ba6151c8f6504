"""The record of one :func:`puma_ftc.simulate.simulate` run: the arrays the loop writes a
row of at each sample, the inputs evaluated before the loop (the built-in references,
payloads and additive faults, a block of samples at a time), and the trace made of them.
"""

from __future__ import annotations

import numpy as np

from . import faults
from .payloads import ConstantPayload, RampPayload, StaircasePayload
from .reference import Constant, Cycloid, Sinusoid
from .run_record import DiagnosticsRecord
from .sim_options import sample_times
from .trace import Trace

#: The reference and payload kinds whose ``evaluate(t)`` gives their ``sample(t_k)`` and
#: ``m0(t_k)`` bit for bit (tests/test_reference.py, tests/test_faults.py): they are
#: evaluated for the whole run before the loop, a block of samples at a time. Any other
#: kind, subclasses included, is called inside the loop, sample by sample.
_EVALUATED_REFERENCES = (Sinusoid, Cycloid, Constant)
_EVALUATED_PAYLOADS = (ConstantPayload, RampPayload, StaircasePayload)
_BLOCK = 4096  # samples per evaluate() call: bounds the temporaries of long runs
#: The fault kinds whose b(t) in u_f = u + b(t) is evaluated before the loop
#: (:func:`faults.added_torque`), as the reference is, and added by the loop
#: (tests/test_simulate.py checks the bits). Any other kind, subclasses and a Compose
#: included, is applied inside the loop, sample by sample.
_ADDED_FAULTS = faults.ADDED_KINDS
#: The fault kinds whose ``active(t)`` is elementwise in t, so that a column of times gives
#: every sample's row in one call (and a Compose of them; :func:`fault_active_rows`).
_ACTIVE_BY_COLUMN = (faults.Additive, faults.LossOfEffectiveness, faults.Drift, faults.Stuck,
                     faults.Intermittent, faults.CallableFault, faults.NoFault)


def _active_by_column(fault) -> bool:
    """Whether ``fault.active`` is elementwise in t: one of the built-in kinds (exact type:
    a subclass may change ``active``) or a Compose of them."""
    if type(fault) is faults.Compose:
        return all(_active_by_column(f) for f in fault.faults)
    return type(fault) in _ACTIVE_BY_COLUMN


def fault_active_rows(fault, t: np.ndarray, n: int) -> np.ndarray:
    """A trace's ``fault_active``: bools of shape (len(t), n), row k ``fault.active(t[k])``
    (no joint where it returns an empty array, as a Compose of sizeless NoFaults does).
    One call on the column ``t[:, None]`` for the built-in kinds, one per sample otherwise."""
    active = np.zeros((t.size, n), dtype=bool)
    if _active_by_column(fault):
        a = np.asarray(fault.active(t[:, None]), dtype=bool)
        if a.size:
            active[:] = a
    else:
        for k, tk in enumerate(t):
            a = np.asarray(fault.active(tk), dtype=bool)
            active[k] = a if a.size else False
    return active


class _Recorder:
    """Preallocated arrays the loop writes into, one row per sample."""

    def __init__(self, rows, n, units=None):
        self.rows, self.n = rows, n
        shape = (rows, n)
        self.q, self.dq, self.q_ref, self.dq_ref, self.ddq_ref, self.u_cmd, self.u_applied = (
            np.empty(shape) for _ in range(7))
        self.payload = np.empty(rows)
        self.diag = DiagnosticsRecord(rows, units=units)
        self.filled = 0  # rows recorded: all of them, but in a run that diverged

    def fill_inputs(self, reference, payload, fault, rate) -> tuple[bool, bool, bool]:
        """Write the reference (q_d, q̇_d, q̈_d) and the payload m0 of every sample into
        their rows before the loop runs, if their kinds are in ``_EVALUATED_REFERENCES`` and
        ``_EVALUATED_PAYLOADS`` (by ``evaluate``, a block of samples at a time), and the
        fault's added torque b(t) into the rows of u_applied if its kind is in
        ``_ADDED_FAULTS`` (the loop adds it to u, then records u_f over it). Returns
        whether each was written; the loop calls the others at each sample, as the user's
        own may depend on the order of calls."""
        ref_rows = type(reference) in _EVALUATED_REFERENCES
        payload_rows = type(payload) in _EVALUATED_PAYLOADS
        fault_rows = type(fault) in _ADDED_FAULTS
        if not (ref_rows or payload_rows or fault_rows):
            return False, False, False
        for k0 in range(0, self.rows, _BLOCK):
            k1 = min(k0 + _BLOCK, self.rows)
            t = sample_times(np.arange(k0, k1), rate)
            if ref_rows:
                self.q_ref[k0:k1], self.dq_ref[k0:k1], self.ddq_ref[k0:k1] = reference.evaluate(t)
            if payload_rows:
                self.payload[k0:k1] = payload.evaluate(t)
            if fault_rows:
                self.u_applied[k0:k1] = faults.added_torque(fault, t)
        return ref_rows, payload_rows, fault_rows

    def record(self, k, q, v, ref, u, u_f, m0, diag):
        """Row k; ``ref`` and ``m0`` are None where :meth:`fill_inputs` wrote them."""
        self.q[k], self.dq[k] = q, v
        if ref is not None:
            self.q_ref[k], self.dq_ref[k], self.ddq_ref[k] = ref
        self.u_cmd[k], self.u_applied[k] = u, u_f
        if m0 is not None:
            self.payload[k] = m0
        self.diag.record(k, diag)
        self.filled = k + 1

    def trace(self, rate, scenario, meta, rows=None) -> Trace:
        """The trace of the first ``rows`` rows (None: all)."""
        rows = self.rows if rows is None else rows
        t = sample_times(np.arange(rows), rate)
        active = fault_active_rows(scenario.fault, t, self.n)
        cut = (lambda a: a) if rows == self.rows else (lambda a: a[:rows].copy())
        return Trace(t=t, q=cut(self.q), dq=cut(self.dq), q_ref=cut(self.q_ref),
                     dq_ref=cut(self.dq_ref), ddq_ref=cut(self.ddq_ref), u_cmd=cut(self.u_cmd),
                     u_applied=cut(self.u_applied), payload=cut(self.payload),
                     fault_active=active,
                     diagnostics={k: cut(v) for k, v in (self.diag.arrays or {}).items()},
                     meta=meta)
