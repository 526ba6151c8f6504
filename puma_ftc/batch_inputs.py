"""What differs between the scenarios of a batch, evaluated for many samples at once.

The batched loop (:mod:`puma_ftc.batch`) advances B scenarios in lock-step. Everything
that is a known function of time — reference, payload m0(t), fault coefficients — and the
measurement noise is evaluated here for a chunk of samples t_k = k / rate, k0 ≤ k < k1, as
arrays with axes (sample, scenario, joint), so the loop itself has no Python loop over
scenarios. Each value equals what :func:`puma_ftc.simulate.simulate` computes at the same
sample:

* references by their ``evaluate(t)`` (vectorised over time; one that has only ``sample``
  by calling it at each time);
* payload schedules by their ``evaluate(t)`` (for the built-in ones, the arithmetic of
  their ``__call__``, vectorised; one that has only ``__call__`` by calling it);
* faults as a series of stages ``u ← a(t) ⊙ u + b(t)`` (additive, loss of effectiveness,
  drift, intermittent and compositions of them), with a latch for :class:`faults.Stuck`;
  the coefficients come from the fault's own ``apply``/``active`` called with a column of
  times, so no fault formula is restated here;
* noise from ``np.random.default_rng(seed)``: all of q's noise, then all of q̇'s, as in
  ``simulate`` (drawn chunk by chunk from the same stream).

Scenarios that share a reference or a payload schedule (equal parameters) share one
evaluation.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from . import faults as F
from .payloads import evaluate_by_calling
from .reference import evaluate_by_sampling
from .simulate import sample_times

_ADDITIVE = F.ADDED_KINDS  # u_f = u + b(t)
_SCALING = (F.LossOfEffectiveness,)  # u_f = a(t) u


def fault_stages(fault) -> list[tuple[str, object]]:
    """The fault as an ordered list of stages: ``("add", f)``, ``("scale", f)`` or
    ``("latch", f)``; ValueError for a fault kind without a vectorised form."""
    kind = type(fault)
    if kind is F.NoFault:
        return []
    if kind is F.Compose:
        return [stage for f in fault.faults for stage in fault_stages(f)]
    if kind in _ADDITIVE:
        return [("add", fault)]
    if kind in _SCALING:
        return [("scale", fault)]
    if kind is F.Stuck:
        return [("latch", fault)]
    raise ValueError(f"fault type {kind.__name__} has no batched form (known: NoFault, Additive, "
                     "LossOfEffectiveness, Drift, Intermittent, Stuck and Compose of them); "
                     "run it with puma_ftc.simulate")


def _reference_key(ref):
    """Equal keys for references with equal parameters (so they are evaluated once)."""
    if not dataclasses.is_dataclass(ref):
        return ("id", id(ref))
    return (type(ref),) + tuple((f.name, np.asarray(getattr(ref, f.name)).tobytes())
                                for f in dataclasses.fields(ref))


def _payload_key(payload):
    """Payload schedules are frozen dataclasses: equal parameters, equal hash."""
    try:
        hash(payload)
    except TypeError:
        return ("id", id(payload))
    return payload


class _Noise:
    """One scenario's measurement noise, drawn chunk by chunk from the streams of
    ``simulate`` (:func:`puma_ftc.simulate.measurement_noise`): one generator seeded with
    ``seed`` draws all of q's noise (whatever its σ), then q̇'s."""

    def __init__(self, seed, std_q, std_dq, n, rows):
        self.std_q = np.broadcast_to(np.asarray(std_q, float), (n,))
        self.std_dq = np.broadcast_to(np.asarray(std_dq, float), (n,))
        self.n = n
        self.rng_q = np.random.default_rng(seed) if np.any(self.std_q > 0) else None
        self.rng_dq = None
        if np.any(self.std_dq > 0):
            self.rng_dq = np.random.default_rng(seed)
            self.rng_dq.standard_normal((rows, n))  # skip past q's draws

    def draw(self, which, rows):
        rng, std = (self.rng_q, self.std_q) if which == "q" else (self.rng_dq, self.std_dq)
        return None if rng is None else rng.standard_normal((rows, self.n)) * std


class BatchInputs:
    """Reference, payload, fault stages and noise of B scenarios, by chunk of samples.

    ``scenarios``: the B scenarios (n joints each); ``options``: B ``SimOptions`` (noise
    and seed are read); ``rate``: the sample rate [Hz]; ``rows``: samples per run
    (steps + 1).
    """

    def __init__(self, scenarios, options, n: int, rate: float, rows: int):
        self.B, self.n, self.rate = len(scenarios), n, rate
        self._refs = _groups([s.reference for s in scenarios], _reference_key)
        self._payloads = _groups([s.payload for s in scenarios], _payload_key)
        stages = [fault_stages(s.fault) for s in scenarios]
        self.depth = max((len(s) for s in stages), default=0)
        self._stages = stages
        self.has_latch = [any(len(s) > d and s[d][0] == "latch" for s in stages)
                          for d in range(self.depth)]
        self._noise = [_Noise(o.seed, o.noise_q, o.noise_dq, n, rows) for o in options]
        self.noisy_q = [b for b, z in enumerate(self._noise) if z.rng_q is not None]
        self.noisy_dq = [b for b, z in enumerate(self._noise) if z.rng_dq is not None]

    def times(self, k0: int, k1: int) -> np.ndarray:
        """The sample times t_k = k / rate [s] for k0 ≤ k < k1, shape (C,) with C = k1 − k0
        (:func:`puma_ftc.simulate.sample_times`)."""
        return sample_times(np.arange(k0, k1), self.rate)

    def reference(self, t):
        """(q_d, q̇_d, q̈_d) at the sample times ``t`` [s] (C,), each (C, B, n)."""
        out = [np.empty((t.size, self.B, self.n)) for _ in range(3)]
        for ref, idx in self._refs:
            rows = ref.evaluate(t) if hasattr(ref, "evaluate") else evaluate_by_sampling(ref, t)
            for dst, src in zip(out, rows):
                dst[:, idx] = src[:, None, :]
        return out

    def payload(self, t):
        """m0 [kg] at the sample times ``t`` [s] (C,), shape (C, B)."""
        m = np.empty((t.size, self.B))
        for pay, idx in self._payloads:
            values = pay.evaluate(t) if hasattr(pay, "evaluate") else evaluate_by_calling(pay, t)
            m[:, idx] = np.asarray(values, dtype=float)[:, None]
        return m

    def fault(self, t):
        """At the sample times ``t`` [s] (C,), per stage d: (a, b, latch) with a, b (C, B, n)
        or None (= 1, 0) and latch a bool (C, B, n) mask of joints held (None if no scenario
        latches at this stage)."""
        tc = t[:, None]
        shape = (t.size, self.B, self.n)
        ones_u = np.ones(self.n)
        out = []
        for d in range(self.depth):
            a = b = latch = None
            for s, stages in enumerate(self._stages):
                if len(stages) <= d:
                    continue
                kind, f = stages[d]
                if kind == "add":
                    b = np.zeros(shape) if b is None else b
                    b[:, s] = F.added_torque(f, t)
                elif kind == "scale":
                    a = np.ones(shape) if a is None else a
                    a[:, s] = f.apply(tc, ones_u)  # 1 · a(t): exactly a(t)
                else:
                    latch = np.zeros(shape, bool) if latch is None else latch
                    latch[:, s] = f.active(tc)
            out.append((a, b, latch))
        return out

    def noise(self, k0: int, k1: int):
        """Measurement noise on q and q̇ for samples k0 … k1−1: (C, B, n) or None each."""
        out = []
        for which, idx in (("q", self.noisy_q), ("dq", self.noisy_dq)):
            if not idx:
                out.append(None)
                continue
            z = np.zeros((k1 - k0, self.B, self.n))
            for b in idx:
                z[:, b] = self._noise[b].draw(which, k1 - k0)
            out.append(z)
        return out


def _groups(items, key):
    """[(item, indices)] for items grouped by ``key(item)`` (first item of each group)."""
    groups = {}
    for i, item in enumerate(items):
        groups.setdefault(key(item), (item, []))[1].append(i)
    return [(item, np.array(idx)) for item, idx in groups.values()]
