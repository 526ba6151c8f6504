"""Payload schedules m0(t): the mass carried at the tool frame, in kg, as a function of time.

Each schedule is a frozen dataclass with ``__call__(t) -> float``, ``evaluate(t)`` for an
array of times (the numbers of ``__call__`` at each time, bit for bit) and
``validate(duration)``, which rejects negative or non-finite masses anywhere on the run.
The simulator puts m0(t) at the tool frame as a point mass.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ._numbers import is_real


def _time(name: str, value) -> float:
    """``value`` [s] as a float; ValueError for what is not a number (a string, a bool)."""
    if not is_real(value):
        raise ValueError(f"{name} must be a number of seconds, got {value!r}")
    return float(value)


def _mass(name: str, value) -> float:
    if not is_real(value):  # float() would read "5" and True
        raise ValueError(f"{name} must be a finite mass >= 0 kg, got {value!r}")
    m = float(value)
    if not (np.isfinite(m) and m >= 0.0):
        raise ValueError(f"{name} must be a finite mass >= 0 kg, got {value}")
    return m


def evaluate_by_calling(payload, t: np.ndarray) -> np.ndarray:
    """m0 [kg] of ``payload`` at each time of the 1-D array ``t`` [s], by calling it at each
    time (as a Python float): the ``evaluate`` of a payload that has only ``__call__`` (the
    batched simulation uses it for one), and of a schedule whose ``__call__`` a subclass
    has replaced."""
    return np.array([payload(float(ti)) for ti in np.asarray(t, dtype=float).ravel()])


class _Payload:
    """``evaluate`` and ``validate`` shared by the payload schedules."""

    def evaluate(self, t: np.ndarray) -> np.ndarray:
        """m0 [kg] at each time of the 1-D array ``t`` [s]."""
        return evaluate_by_calling(self, t)

    def _own_call(self, cls) -> bool:
        """Whether m0(t) is still ``cls``'s own, so that ``cls``'s vectorised evaluate
        holds (a subclass with its own ``__call__`` is evaluated by calling it)."""
        return type(self).__call__ is cls.__call__

    def validate(self, duration: float, samples: int = 1001) -> None:
        """Sample m0 at ``samples`` points on [0, duration] s; raise ValueError if any
        value is negative or non-finite."""
        if not (np.isfinite(duration) and duration > 0):
            raise ValueError(f"duration must be finite and > 0 s, got {duration}")
        t = np.linspace(0.0, duration, samples)
        m = self.evaluate(t)
        bad = ~np.isfinite(m) | (m < 0.0)
        if np.any(bad):
            k = int(np.argmax(bad))
            raise ValueError(f"payload mass must be finite and >= 0 kg, "
                             f"got m0({t[k]:.6g} s) = {m[k]}")


@dataclass(frozen=True)
class ConstantPayload(_Payload):
    """m0(t) = mass [kg]."""

    mass: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "mass", _mass("mass", self.mass))

    def __call__(self, t: float) -> float:
        """m0 [kg] at time ``t`` [s]."""
        return self.mass

    def evaluate(self, t: np.ndarray) -> np.ndarray:
        """m0 [kg] at each time of the array ``t`` [s]."""
        if not self._own_call(ConstantPayload):
            return super().evaluate(t)
        return np.full(np.shape(t), self.mass)


@dataclass(frozen=True)
class RampPayload(_Payload):
    """Linear from m_start at t_start to m_end at t_end [kg, s], held outside.

    The defaults, 10 kg -> 2 kg over 0 ... 25 s, are our reading of Fig. 3 ("varied from
    10 kg to 2 kg in the period of 25 sec"); Test 2 ramps over its own 10 s
    (:func:`puma_ftc.scenarios.test2`).
    """

    m_start: float = 10.0
    m_end: float = 2.0
    t_start: float = 0.0
    t_end: float = 25.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "m_start", _mass("m_start", self.m_start))
        object.__setattr__(self, "m_end", _mass("m_end", self.m_end))
        t0, t1 = _time("t_start", self.t_start), _time("t_end", self.t_end)
        if not (np.isfinite(t0) and np.isfinite(t1) and t1 > t0):
            raise ValueError(f"need finite t_start < t_end, got {self.t_start}, {self.t_end}")
        object.__setattr__(self, "t_start", t0)
        object.__setattr__(self, "t_end", t1)

    def __call__(self, t: float) -> float:
        """m0 [kg] at time ``t`` [s]."""
        if t <= self.t_start:
            return self.m_start
        if t >= self.t_end:
            return self.m_end
        s = (t - self.t_start) / (self.t_end - self.t_start)
        return self.m_start + s * (self.m_end - self.m_start)

    def evaluate(self, t: np.ndarray) -> np.ndarray:
        """m0 [kg] at each time of the array ``t`` [s], by the arithmetic of ``__call__``."""
        if not self._own_call(RampPayload):
            return super().evaluate(t)
        t = np.asarray(t, dtype=float)
        s = (t - self.t_start) / (self.t_end - self.t_start)
        m = self.m_start + s * (self.m_end - self.m_start)
        m = np.where(t >= self.t_end, self.m_end, m)
        return np.where(t <= self.t_start, self.m_start, m)


@dataclass(frozen=True)
class StaircasePayload(_Payload):
    """Piecewise constant: m0(t) = masses[i] for times[i] <= t < times[i+1];
    masses[0] also applies before times[0].

    Parameters
    ----------
    times : sequence of float -- strictly increasing switching times [s].
    masses : sequence of float -- mass from each switching time on [kg], >= 0.
    """

    times: tuple[float, ...]
    masses: tuple[float, ...]

    def __post_init__(self) -> None:
        def items(x):  # as given: np.atleast_1d would make True of (0.0, True) a 1.0
            return x if isinstance(x, (list, tuple)) else np.atleast_1d(x)

        times = tuple(_time("times[i]", x) for x in items(self.times))
        masses = tuple(_mass("masses[i]", m) for m in items(self.masses))
        if not times or len(times) != len(masses):
            raise ValueError(f"need as many times as masses (>= 1), "
                             f"got {len(times)} and {len(masses)}")
        if not np.all(np.isfinite(times)) or np.any(np.diff(times) <= 0):
            raise ValueError(f"times must be finite and strictly increasing, got {times}")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "masses", masses)

    def __call__(self, t: float) -> float:
        """m0 [kg] at time ``t`` [s]."""
        return self.masses[max(bisect.bisect_right(self.times, t) - 1, 0)]

    def evaluate(self, t: np.ndarray) -> np.ndarray:
        """m0 [kg] at each time of the array ``t`` [s]."""
        if not self._own_call(StaircasePayload):
            return super().evaluate(t)
        i = np.searchsorted(self.times, np.asarray(t, dtype=float), side="right") - 1
        return np.asarray(self.masses)[np.maximum(i, 0)]


@dataclass(frozen=True)
class CallablePayload(_Payload):
    """Any user function ``fn(t) -> mass`` [s -> kg]; checked by :meth:`validate`."""

    fn: Callable[[float], float]

    def __post_init__(self) -> None:
        if not callable(self.fn):
            raise ValueError(f"fn must be callable, got {self.fn!r}")

    def __call__(self, t: float) -> float:
        """m0 [kg] at time ``t`` [s]; ValueError naming the time if ``fn`` returns what is
        not one real number (None, a string, which float() would read, an array)."""
        m = self.fn(t)
        if not is_real(m):
            raise ValueError(f"CallablePayload: fn({t!r}) returned {m!r}; a payload mass is "
                             "one real number [kg] (not None, a string or an array)")
        return float(m)
