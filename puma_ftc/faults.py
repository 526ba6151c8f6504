"""Actuator faults, as functions of time (payload schedules: :mod:`puma_ftc.payloads`).

Actuator faults map the commanded torque u [N m] to the applied torque
u_f = f(t, u); Eq. (5), u_f = u + U0, is the additive case. Every fault has ``n``
(joints), ``apply(t, u) -> u_f`` (shape (n,), a new array), ``active(t)`` (bool
(n,)), ``onsets`` (per-joint onset times [s]) and ``first_onset`` (their minimum),
``reset()`` (forget internal memory; only :class:`Stuck` has any) and
``validate(n, duration)`` (ValueError unless the fault fits the run).

Which joints are faulty follows one rule: joint j is faulty from ``onsets[j]`` on (until
its ``end``, for the faults that take one: every kind here but :class:`NoFault` and
:class:`Compose`), and never if ``onsets[j]`` is np.inf. ``onset`` is a scalar (all joints)
or a per-joint array; ``joints=(i, ...)``, accepted by every fault but :class:`NoFault` and
:class:`Compose`, is shorthand that
sets the onset of every joint *not* listed to np.inf. Joints are numbered from 0 here, as
every per-joint array is indexed (campaign specs' ``fault.joints`` count from 1, and so do
messages that say so). A joint whose fault is zero (U0 = 0) but whose onset is finite still
counts as faulty, with recovery metrics of its own: fault some joints only with
``joints=`` or onset np.inf. Other per-joint parameters
are scalars (broadcast) or arrays of length n; n comes from their lengths or ``n=``.

Payload schedules m0(t) [kg] are in :mod:`puma_ftc.payloads` and re-exported here.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._fault_base import _Fault, _Timed


@dataclass(frozen=True, eq=False)
class NoFault(_Timed):
    """The healthy actuator: u_f = u.

    Parameters
    ----------
    n : int, optional -- joints; None (default) fits any robot, and then ``onsets``
        and ``active(t)`` are empty arrays.
    """

    n: int | None = None

    @property
    def onsets(self) -> np.ndarray:
        """All np.inf."""
        return np.full(self.n or 0, np.inf)

    def active(self, t: float) -> np.ndarray:
        """All False, whatever the time ``t`` [s]."""
        return np.zeros(self.n or 0, dtype=bool)

    def apply(self, t: float, u: np.ndarray) -> np.ndarray:
        """A copy of ``u``, whatever the time ``t`` [s]."""
        return np.array(u, dtype=float)


@dataclass(frozen=True, eq=False)
class Additive(_Fault):
    """Abrupt additive fault, Eq. (5): u_f = u + U0 while onset <= t < end.

    Parameters
    ----------
    U0 : float or array (n,) -- added torque [N m].
    onset : float or array (n,) -- onset [s]; np.inf = never (Eq. (52): 2, 2, 3 s).
    end : float or array (n,) -- the fault clears at ``end`` [s]; np.inf = never.
    joints, n : the faulty joints (numbered from 0) and the joint count, as for every fault.
    """

    U0: np.ndarray
    onset: np.ndarray
    end: np.ndarray = np.inf
    _params = ("U0",)

    def _check(self) -> None:
        if not np.all(np.isfinite(self.U0)):
            raise ValueError(f"U0 must be finite, got {self.U0}")

    def _apply(self, t: float, u: np.ndarray) -> np.ndarray:
        return u + np.where(self.active(t), self.U0, 0.0)


@dataclass(frozen=True, eq=False)
class LossOfEffectiveness(_Fault):
    """Partial loss of effectiveness: u_f = (1 - kappa) u while onset <= t < end.

    Parameters
    ----------
    kappa : float or array (n,) -- lost fraction, 0 (healthy) ... 1 (dead actuator).
    onset : float or array (n,) -- onset [s]; np.inf = never.
    end : float or array (n,) -- the actuator recovers at ``end`` [s]; np.inf = never.
    joints, n : the faulty joints (numbered from 0) and the joint count, as for every fault.
    """

    kappa: np.ndarray
    onset: np.ndarray
    end: np.ndarray = np.inf
    _params = ("kappa",)

    def _check(self) -> None:
        if np.any((self.kappa < 0.0) | (self.kappa > 1.0)):
            raise ValueError(f"kappa must lie in [0, 1], got {self.kappa}")

    def _apply(self, t: float, u: np.ndarray) -> np.ndarray:
        return u * np.where(self.active(t), 1.0 - self.kappa, 1.0)


@dataclass(frozen=True, eq=False)
class Drift(_Fault):
    """Incipient bias: u_f = u + clip(rate (t - onset), -limit, limit) while
    onset <= t < end.

    Parameters
    ----------
    rate : float or array (n,) -- growth rate of the bias [N m / s].
    onset : float or array (n,) -- onset [s]; np.inf = never.
    limit : float or array (n,) -- cap on |bias| [N m], >= 0; np.inf = none.
    end : float or array (n,) -- the bias vanishes at ``end`` [s] (a repaired or
        recalibrated actuator); np.inf = never.
    joints, n : the faulty joints (numbered from 0) and the joint count, as for every fault.
    """

    rate: np.ndarray
    onset: np.ndarray
    limit: np.ndarray = np.inf
    end: np.ndarray = np.inf
    _params = ("rate", "limit")

    def _check(self) -> None:
        if not np.all(np.isfinite(self.rate)):
            raise ValueError(f"rate must be finite, got {self.rate}")
        if np.any(self.limit < 0.0):
            raise ValueError(f"limit must be >= 0 N m, got {self.limit}")

    def _apply(self, t: float, u: np.ndarray) -> np.ndarray:
        # t - inf = -inf, so joints that are never faulty get a zero bias.
        bias = np.clip(self.rate * np.maximum(t - self.onset, 0.0), -self.limit, self.limit)
        return u + np.where(self.active(t), bias, 0.0)


@dataclass(frozen=True, eq=False)
class Stuck(_Fault):
    """Lock-in-place: from onset on (until ``end``), a faulty joint applies the torque it
    was commanded at the first call of :meth:`apply` with t >= onset, whatever is
    commanded afterwards. This fault has memory; :meth:`reset` clears it.

    Parameters
    ----------
    onset : float or array (n,) -- onset [s]; np.inf = never.
    end : float or array (n,) -- the joint is freed at ``end`` [s] and applies what is
        commanded again; np.inf = never.
    joints, n : the faulty joints (numbered from 0) and the joint count, as for every fault.
    """

    onset: np.ndarray
    end: np.ndarray = np.inf
    _held: np.ndarray = field(init=False, repr=False)
    _latched: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "_held", np.zeros(self.n))
        object.__setattr__(self, "_latched", np.zeros(self.n, dtype=bool))

    def reset(self) -> None:
        """Forget the held torques."""
        self._held[:] = 0.0
        self._latched[:] = False

    def _apply(self, t: float, u: np.ndarray) -> np.ndarray:
        on = self.active(t)
        new = on & ~self._latched
        self._held[new] = u[new]
        self._latched[new] = True
        return np.where(on, self._held, u)


@dataclass(frozen=True, eq=False)
class Intermittent(_Fault):
    """Intermittent additive fault: u_f = u + U0 while onset <= t < end and
    (t - onset) mod period < duty * period (the first part of every period). Times within
    ``EDGE`` = 1e-9 periods of a pulse's start or end count as exactly on it, so that
    sampled pulses have one length (at 1 kHz, 50 samples for 50 ms: plain floating-point
    ``mod`` made them 49, 50 or 51).

    Parameters
    ----------
    U0 : float or array (n,) -- added torque while on [N m].
    onset : float or array (n,) -- start of the first pulse [s]; np.inf = never.
    period : float or array (n,) -- pulse period [s], > 0.
    duty : float or array (n,) -- fraction of each period the fault is on, in [0, 1].
    end : float or array (n,) -- the fault clears for good at ``end`` [s].
    joints, n : the faulty joints (numbered from 0) and the joint count, as for every fault.
    """

    U0: np.ndarray
    onset: np.ndarray
    period: np.ndarray
    duty: np.ndarray
    end: np.ndarray = np.inf
    _params = ("U0", "period", "duty")
    EDGE = 1e-9

    def _check(self) -> None:
        if not np.all(np.isfinite(self.U0)):
            raise ValueError(f"U0 must be finite, got {self.U0}")
        if not np.all(np.isfinite(self.period) & (self.period > 0.0)):
            raise ValueError(f"period must be finite and > 0 s, got {self.period}")
        if np.any((self.duty < 0.0) | (self.duty > 1.0)):
            raise ValueError(f"duty must lie in [0, 1], got {self.duty}")

    def active(self, t: float) -> np.ndarray:
        """Boolean array (n,): joints whose pulse is on at time ``t`` [s]."""
        started = (t >= self.onset) & (t < self.end)
        phase = np.where(started, t - self.onset, 0.0) / self.period  # in periods
        # Within EDGE periods of a pulse edge counts as on it: a sample time that is
        # exactly an edge in decimal (onset + k period) rounds to either side in binary.
        frac = phase - np.floor(phase + self.EDGE)
        return started & (frac < self.duty - self.EDGE)

    def _apply(self, t: float, u: np.ndarray) -> np.ndarray:
        return u + np.where(self.active(t), self.U0, 0.0)


@dataclass(frozen=True, eq=False)
class CallableFault(_Fault):
    """Any function of yours as a fault: u_f = fn(t, u) on the faulty joints while
    onset <= t < end, u on the others; e.g. a sinusoidal disturbance on joint 2 from 5 s,
    ``CallableFault(lambda t, u: u + 50.0 * np.sin(2 * np.pi * t), onset=5.0, joints=(1,),
    n=3)``. The onsets count for the metrics (recovery, IAE after the fault) as any fault's.

    Parameters
    ----------
    fn : callable -- ``fn(t, u)``: time [s] and commanded torque (n,) [N m] to the torque
        (n,) it becomes; given a copy of u, called only while some joint is faulty.
    onset : float or array (n,) -- onset [s]; np.inf = never.
    end : float or array (n,) -- the fault clears at ``end`` [s]; np.inf = never.
    joints, n : the faulty joints (numbered from 0) and the joint count, as for every fault.
    """

    fn: object
    onset: np.ndarray
    end: np.ndarray = np.inf

    def _check(self) -> None:
        if not callable(self.fn):
            raise ValueError(f"fn must be callable as fn(t, u), got {self.fn!r}")

    def _apply(self, t: float, u: np.ndarray) -> np.ndarray:
        on = self.active(t)
        if not on.any():
            return u.copy()  # a new array, as every fault's apply returns
        out = np.asarray(self.fn(t, u.copy()), dtype=float)
        if out.shape != u.shape:
            raise ValueError(f"CallableFault fn returned shape {out.shape} at t = {t:g} s, "
                             f"expected {u.shape}")
        return np.where(on, out, u)


@dataclass(frozen=True, eq=False, init=False)
class Compose(_Timed):
    """Faults in series: u_f = f_k(t, ... f_2(t, f_1(t, u))).

    Order matters: with ``loe = LossOfEffectiveness(0.5, 0.0, n=3)`` and
    ``add = Additive(10.0, 0.0, n=3)``, ``Compose(loe, add)`` gives 0.5 u + 10 and
    ``Compose(add, loe)`` gives 0.5 (u + 10). A :class:`Stuck` inside
    latches the torque handed to it by the faults before it. ``onsets`` is the
    per-joint minimum, ``active(t)`` the per-joint "any".

    Parameters
    ----------
    *faults : fault objects -- applied first to last; all must agree on n
        (``NoFault()`` fits any n).
    """

    faults: tuple
    n: int | None

    def __init__(self, *faults) -> None:
        if not faults:
            raise ValueError("Compose needs at least one fault")
        unsized = [type(f).__name__ for f in faults if not hasattr(f, "n")]
        if unsized:  # an AttributeError of the first one otherwise
            raise ValueError(f"Compose needs each fault's number of joints n (None: fits any "
                             f"robot); {', '.join(unsized)} has none")
        sizes = {f.n for f in faults if f.n is not None}
        if len(sizes) > 1:
            raise ValueError(f"composed faults disagree on the number of joints: {sorted(sizes)}")
        object.__setattr__(self, "faults", tuple(faults))
        object.__setattr__(self, "n", next(iter(sizes), None))

    @property
    def onsets(self) -> np.ndarray:
        """Per-joint earliest onset over the composed faults [s]."""
        sized = [f.onsets for f in self.faults if f.n is not None]
        return np.min(sized, axis=0) if sized else np.full(0, np.inf)

    def active(self, t: float) -> np.ndarray:
        """Joints on which any of the composed faults is active at time ``t`` [s]."""
        sized = [np.asarray(f.active(t), dtype=bool) for f in self.faults if f.n is not None]
        # broadcast: for a column of times NoFault's (n,) meets the others' (N, n)
        return np.any(np.broadcast_arrays(*sized), axis=0) if sized else np.zeros(0, dtype=bool)

    def reset(self) -> None:
        """Reset every composed fault."""
        for f in self.faults:
            f.reset()

    def apply(self, t: float, u: np.ndarray) -> np.ndarray:
        """Apply the faults in order, at time ``t`` [s], to the commanded torque ``u`` (n,)."""
        for f in self.faults:
            u = f.apply(t, u)
        return u

    def validate(self, n: int, duration: float) -> None:
        """Validate every composed fault against ``n`` joints and ``duration`` s: one
        ValueError saying what each part that does not fit has wrong, not the first's
        only (which would hide the next until the first is mended)."""
        errors = []
        for i, f in enumerate(self.faults):
            try:
                f.validate(n, duration)
            except ValueError as exc:
                errors.append(f"part {i + 1} ({type(f).__name__}): {exc}")
        if len(errors) == 1:
            raise ValueError(f"Compose, {errors[0]}")
        if errors:
            raise ValueError(f"Compose, {len(errors)} of its {len(self.faults)} parts do not "
                             "fit: " + "; ".join(errors))


#: The fault kinds whose ``apply`` is u + b(t), with b(t) elementwise in t (exact types: a
#: subclass may change ``apply``): :func:`added_torque` evaluates b for many times at once.
ADDED_KINDS = (Additive, Drift, Intermittent)


def added_torque(fault, t) -> np.ndarray:
    """b(t) of ``fault`` (one of :data:`ADDED_KINDS`) at the times ``t`` [s] (1-D), shape
    (len(t), n): row k is, bit for bit, what ``fault.apply(t[k], u)`` adds to u (taken from
    u = -0.0, as -0.0 + b is b for every b, a signed zero too). simulate and the batched loop
    add it to the command instead of calling ``apply`` at each sample."""
    return fault.apply(np.asarray(t, dtype=float)[:, None], np.full(fault.n, -0.0))


def test1_fault() -> Additive:
    """Test 1 (Section 4.1): U0 = [350, 360, 320] N m on all three joints at t = 12 s."""
    return Additive(U0=[350.0, 360.0, 320.0], onset=12.0)


def test2_fault() -> Additive:
    """Test 2, Eq. (52): U0 = [150, 120, 230] N m with onsets [2, 2, 3] s."""
    return Additive(U0=[150.0, 120.0, 230.0], onset=[2.0, 2.0, 3.0])


test1_fault.__test__ = False  # factories, not pytest tests, despite the names
test2_fault.__test__ = False


# Payload schedules live in puma_ftc.payloads; re-exported here for convenience.
from .payloads import (  # noqa: E402,F401
    CallablePayload,
    ConstantPayload,
    RampPayload,
    StaircasePayload,
)
