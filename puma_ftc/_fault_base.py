"""What every actuator fault of :mod:`puma_ftc.faults` shares: per-joint parameters, the
onset rule (joint j is faulty from ``onsets[j]`` on, until ``end[j]`` for a fault with an
``end``, never if the onset is np.inf), ``active``,
``validate`` and the shape check of ``apply``. The fault kinds themselves, and the rules
they follow, are documented in :mod:`puma_ftc.faults`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._numbers import number_array, whole_number


def _per_joint(name: str, value, n: int) -> np.ndarray:
    """``value`` broadcast to a read-only float array of shape (n,); NaN rejected, and what
    is not numbers (numpy would read "350" as 350, True as 1 and None as NaN)."""
    arr = number_array(value, name, "a number or one per joint")
    arr = np.atleast_1d(arr)
    if arr.ndim != 1 or arr.size not in (1, n):
        raise ValueError(f"{name} must be a scalar or have n = {n} entries, got shape {arr.shape}")
    if np.any(np.isnan(arr)):
        raise ValueError(f"{name} must not contain NaN, got {arr}")
    arr = np.broadcast_to(arr, (n,)).copy()
    arr.setflags(write=False)
    return arr


def _joint_count(n, params: dict) -> int:
    """n from the explicit ``n`` or the lengths of per-joint parameters."""
    sizes = {k: np.size(v) for k, v in params.items() if np.ndim(v) > 0 and np.size(v) != 1}
    if len(set(sizes.values())) > 1:
        raise ValueError(f"per-joint parameters have mismatched lengths: {sizes}")
    implied = next(iter(sizes.values()), None)
    if n is None:
        if implied is None:
            raise ValueError("cannot tell the number of joints: pass n= or per-joint arrays")
        return int(implied)
    n = whole_number(n, "n")
    if implied is not None and implied != n:
        raise ValueError(f"n = {n} but per-joint parameters have length {implied}: {sizes}")
    return int(n)


def checked_onsets(fault, n: int) -> np.ndarray:
    """``fault.onsets`` as a float array of shape (n,) (or (0,): a NoFault without n);
    ValueError naming the fault's class for anything else (a method instead of a
    property, non-numbers, another length)."""
    name = type(fault).__name__
    onsets = fault.onsets
    if callable(onsets):
        raise ValueError(f"fault {name}.onsets must be per-joint onset times [s] (make it a "
                         "property or an attribute), got a method")
    try:
        onsets = np.asarray(onsets, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"fault {name}.onsets must be per-joint onset times [s], got "
                         f"{onsets!r}") from None
    if onsets.shape not in ((0,), (n,)):
        raise ValueError(f"fault {name} has onsets of shape {onsets.shape}, expected ({n},)")
    return onsets


def _validate_fit(own_n, onsets: np.ndarray, n: int, duration: float) -> None:
    if not (np.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be finite and > 0 s, got {duration}")
    if own_n is not None and own_n != n:
        raise ValueError(f"fault is defined for {own_n} joints, the robot has {n}")
    bad = np.isfinite(onsets) & ((onsets < 0) | (onsets >= duration))
    if np.any(bad):
        which = ", ".join(str(j + 1) for j in np.flatnonzero(bad))
        raise ValueError(f"fault onset(s) {onsets[bad]} s of joint(s) {which} (counting from 1) "
                         f"lie outside the run [0, {duration}) s")


class _Timed:
    """``first_onset``, ``validate`` and a no-op ``reset`` for anything with ``n`` and
    ``onsets``."""

    @property
    def first_onset(self) -> float:
        """Earliest onset over the joints [s]; np.inf if no joint is ever faulty."""
        return float(np.min(self.onsets, initial=np.inf))

    def validate(self, n: int, duration: float) -> None:
        """Raise ValueError unless the fault fits ``n`` joints and a run of ``duration`` s."""
        _validate_fit(self.n, self.onsets, n, duration)

    def reset(self) -> None:
        """Forget internal memory; a no-op for memoryless faults."""


@dataclass(frozen=True, eq=False)
class _Fault(_Timed):
    """Normalisation, ``active`` and the ``u`` shape check shared by the faults.

    Subclasses are frozen dataclasses with a field ``onset`` (and optionally
    ``end``), name their other per-joint fields in ``_params``, check them in
    ``_check`` and implement ``_apply``.

    Parameters
    ----------
    joints : sequence of int, optional -- the faulty joints, numbered from 0; every other
        joint gets onset np.inf. Keyword only.
    n : int, optional -- number of joints, needed only if every per-joint parameter
        is a scalar. Keyword only.
    """

    joints: tuple[int, ...] | None = field(default=None, kw_only=True)
    n: int | None = field(default=None, kw_only=True)
    _params = ()

    def __post_init__(self) -> None:
        values = {k: getattr(self, k) for k in (*self._params, "onset")}
        ends = {"end": self.end} if hasattr(self, "end") else {}  # its length tells n too
        n = _joint_count(self.n, {**values, **ends})
        object.__setattr__(self, "n", n)
        for name, value in values.items():
            object.__setattr__(self, name, _per_joint(name, value, n))
        if np.any(self.onset == -np.inf):
            raise ValueError(f"onset must be a time in s or np.inf (never), got {self.onset}")
        if self.joints is not None:
            items = np.atleast_1d(np.asarray(self.joints, dtype=object)).ravel().tolist()
            if any(isinstance(j, (bool, np.bool_)) or not isinstance(j, (int, np.integer))
                   for j in items):  # 1.5, True: not a joint number
                raise ValueError(f"joints must be joint numbers (ints, from 0), got {self.joints!r}")
            joints = tuple(int(j) for j in items)
            if any(not 0 <= j < n for j in joints):
                raise ValueError(f"joints {joints} out of range for n = {n} (numbered from 0: "
                                 f"0 ... {n - 1})")
            onset = np.where(np.isin(np.arange(n), joints), self.onset, np.inf)
            onset.setflags(write=False)
            object.__setattr__(self, "joints", joints)
            object.__setattr__(self, "onset", onset)
        if hasattr(self, "end"):
            object.__setattr__(self, "end", _per_joint("end", self.end, n))
            if np.any(np.isfinite(self.onset) & (self.end <= self.onset)):
                raise ValueError(f"end {self.end} must be later than onset {self.onset}")
        self._check()

    def _check(self) -> None:
        """Parameter checks specific to a fault type."""

    @property
    def onsets(self) -> np.ndarray:
        """Per-joint onset times [s]; np.inf for joints that are never faulty."""
        return self.onset

    def active(self, t: float) -> np.ndarray:
        """Boolean array (n,): which joints are faulty at time ``t`` [s]."""
        on = t >= self.onset
        return on & (t < self.end) if hasattr(self, "end") else on

    def apply(self, t: float, u: np.ndarray) -> np.ndarray:
        """Applied torque u_f [N m] at time ``t`` [s] for commanded torque ``u`` (n,)."""
        u = np.asarray(u, dtype=float)
        if u.shape != (self.n,):
            raise ValueError(f"u must have shape ({self.n},), got {u.shape}")
        return self._apply(t, u)
