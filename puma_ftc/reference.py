"""Desired joint trajectories with exact first and second derivatives.

Every reference is a small frozen dataclass that follows the :class:`Reference`
protocol:

* ``n`` -- number of joints;
* ``sample(t) -> (q_d, dq_d, ddq_d)`` -- one instant, three arrays of shape ``(n,)``
  in rad, rad/s and rad/s^2. It is called once per controller sample, so it does
  only the arithmetic it needs;
* ``evaluate(t) -> (q_d, dq_d, ddq_d)`` -- a 1-D array of times, three arrays of
  shape ``(len(t), n)``; the same numbers as looping :meth:`sample`, for plots,
  metrics and the batched simulation (a subclass of a built-in reference in which some
  class overrides ``sample`` and not ``evaluate`` is evaluated by looping its ``sample``).

Time is in seconds, angles in radians. The derivatives are written out by hand
(no numerical differentiation); ``tests/test_reference.py`` checks them against
central finite differences, and :func:`check` does the same for a reference of your own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from ._numbers import is_finite, is_real, number_array, whole_number

#: Eq. (50) as read "8/(5 pi)" rad/s ~= 0.509 rad/s (the default, see :func:`eq50`).
OMEGA_EQ50 = 8.0 / (5.0 * np.pi)
#: Eq. (50) as read "8 pi / 5" rad/s ~= 5.03 rad/s (the alternative reading).
OMEGA_EQ50_ALT = 8.0 * np.pi / 5.0

Sample = tuple[np.ndarray, np.ndarray, np.ndarray]


@runtime_checkable
class Reference(Protocol):
    """What the simulator and the controllers need from a desired trajectory."""

    @property
    def n(self) -> int:
        """Number of joints."""

    def sample(self, t: float) -> Sample:
        """(q_d, dq_d, ddq_d) at time ``t`` [s], each of shape (n,) [rad, rad/s, rad/s^2].

        Parameters
        ----------
        t : float
            Time [s].
        """

    def evaluate(self, t: np.ndarray) -> Sample:
        """(q_d, dq_d, ddq_d) at the times ``t``, each of shape (N, n); the same numbers as
        looping :meth:`sample`.

        Parameters
        ----------
        t : array (N,)
            Finite times [s].
        """


def _vector(name: str, value, n: int | None = None) -> np.ndarray:
    """``value`` as a finite, read-only 1-D float array (of length ``n`` if given);
    ValueError for what is not numbers (strings, bools)."""
    arr = number_array(value, name, "a number or an array of numbers")
    if arr.ndim > 1:
        raise ValueError(f"{name} must be a scalar or a 1-D array, got shape {arr.shape}")
    arr = np.atleast_1d(arr)
    if arr.size == 0:
        raise ValueError(f"{name} must not be empty")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr}")
    if n is not None:
        if arr.size == 1:
            arr = np.full(n, arr[0])
        elif arr.size != n:
            raise ValueError(f"{name} has {arr.size} entries, expected n = {n}")
    arr.setflags(write=False)
    return arr


def _joint_count(n: int | None, **arrays) -> int:
    """The joint count implied by ``n`` and the lengths of per-joint arrays."""
    sizes = {k: np.size(v) for k, v in arrays.items() if np.ndim(v) > 0 and np.size(v) != 1}
    if len(set(sizes.values())) > 1:
        raise ValueError(f"per-joint arrays have mismatched lengths: {sizes}")
    implied = next(iter(sizes.values()), None)
    if n is not None:
        n = whole_number(n, "n")
        if implied is not None and implied != n:
            raise ValueError(f"n = {n} but the per-joint arrays have length {implied}: {sizes}")
        return int(n)
    return 1 if implied is None else int(implied)


def evaluate_by_sampling(ref, t) -> Sample:
    """(q_d, dq_d, ddq_d) of ``ref`` at the times ``t`` (N,), each of shape (N, n), by
    calling ``ref.sample`` at each time (as a Python float): the ``evaluate`` of a
    reference that has only ``sample`` (the batched simulation uses it for one), and
    what a built-in reference's vectorised ``evaluate`` gives way to in a subclass whose
    ``sample`` it would not follow (:func:`_vectorised_holds`), so that the two agree."""
    t = _times(t)
    rows = [ref.sample(float(tk)) for tk in t]
    parts = [checked_sample(ref, r, ref.n, tk) for tk, r in zip(t, rows)]
    return tuple(np.array([p[i] for p in parts]).reshape(t.size, ref.n) for i in range(3))


def checked_sample(reference, got, n: int, t: float) -> tuple:
    """What ``reference.sample(t)`` returned, ``got``, as (q_d, q̇_d, q̈_d): three float
    arrays of shape (n,) (a (3, n) array is three rows), else ValueError naming the
    reference and ``t``."""
    try:
        parts = tuple(np.asarray(x, dtype=float) for x in got)
    except (TypeError, ValueError):
        parts = ()
    if len(parts) != 3 or any(x.shape != (n,) for x in parts):
        shapes = ([np.shape(x) for x in got] if isinstance(got, (tuple, list, np.ndarray))
                  else type(got).__name__)
        raise ValueError(f"reference {type(reference).__name__}.sample(t) must return (q_d, "
                         f"dq_d, ddq_d), three arrays of shape ({n},); got {shapes} at "
                         f"t = {t:.4f} s")
    return parts


def _vectorised_holds(ref, base) -> bool:
    """Whether ``base.evaluate``'s own formula still gives ``ref``'s numbers: no class
    between ``type(ref)`` and ``base`` overrides ``sample`` without also overriding
    ``evaluate`` (one that overrides both accounts for its change in its ``evaluate``)."""
    for cls in type(ref).__mro__:
        if cls is base:
            return True
        if "sample" in vars(cls) and "evaluate" not in vars(cls):
            return False
    return True


def _times(t) -> np.ndarray:
    """``t`` as a finite 1-D float array."""
    arr = np.asarray(t, dtype=float)
    if arr.ndim != 1:
        raise ValueError(f"t must be a 1-D array of times, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("t must be finite")
    return arr


@dataclass(frozen=True, eq=False)
class Sinusoid:
    """q_d(t) = offset + amplitude * cos(omega * t + phase), per joint.

    dq_d  = -amplitude * omega   * sin(omega * t + phase)
    ddq_d = -amplitude * omega^2 * cos(omega * t + phase)

    Parameters
    ----------
    offset : float or array (n,)
        Centre of the oscillation [rad].
    amplitude : float or array (n,)
        Amplitude [rad].
    omega : float or array (n,)
        Angular frequency [rad/s].
    phase : float or array (n,)
        Phase at t = 0 [rad].
    n : int, optional
        Number of joints; needed only when every parameter is a scalar (default 1
        then). Scalars are broadcast to all joints.
    """

    offset: np.ndarray
    amplitude: np.ndarray
    omega: np.ndarray
    phase: np.ndarray = 0.0
    n: int | None = None
    _aw: np.ndarray = field(init=False, repr=False)
    _aw2: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        params = dict(offset=self.offset, amplitude=self.amplitude,
                      omega=self.omega, phase=self.phase)
        n = _joint_count(self.n, **params)
        object.__setattr__(self, "n", n)
        for name, value in params.items():
            object.__setattr__(self, name, _vector(name, value, n))
        # Precomputed so that sample() is three multiplies and two trig calls.
        object.__setattr__(self, "_aw", -self.amplitude * self.omega)
        object.__setattr__(self, "_aw2", -self.amplitude * self.omega**2)

    def sample(self, t: float) -> Sample:
        """(q_d, dq_d, ddq_d) at time ``t`` [s], each of shape (n,)."""
        arg = self.omega * t
        arg += self.phase
        s = np.sin(arg)
        c = np.cos(arg, out=arg)
        return self.offset + self.amplitude * c, self._aw * s, self._aw2 * c

    def evaluate(self, t: np.ndarray) -> Sample:
        """(q_d, dq_d, ddq_d) at the times ``t`` (N,), each of shape (N, n) (by looping
        :meth:`sample` in a subclass with a ``sample`` its ``evaluate`` does not cover)."""
        if not _vectorised_holds(self, Sinusoid):
            return evaluate_by_sampling(self, t)
        arg = np.outer(_times(t), self.omega) + self.phase
        s, c = np.sin(arg), np.cos(arg)
        return self.offset + self.amplitude * c, self._aw * s, self._aw2 * c


def eq50(omega: float = OMEGA_EQ50) -> Sinusoid:
    """The Test 1 reference of the paper, Eq. (50), for the 3-joint PUMA 560::

        q1d = cos(w t) - 1
        q2d = cos(w t + pi/2)
        q3d = sin(w t + pi/2) - 1      (= cos(w t) - 1, so q3d equals q1d)

    Our copy of the paper typesets the frequency as the fraction 8 over 5 pi; inline, as
    "8/5 pi", it is ambiguous. The default reads it as typeset,
    w = 8/(5 pi) ~= 0.509 rad/s (:data:`OMEGA_EQ50`): a gentle motion whose peak
    joint speed is 0.5 rad/s. The other reading, w = 8 pi/5 ~= 5.03 rad/s
    (:data:`OMEGA_EQ50_ALT`), would ask about 5 rad/s and 25 rad/s^2 of the PUMA's
    joints; pass ``omega=OMEGA_EQ50_ALT`` to use it.

    Parameters
    ----------
    omega : float
        Angular frequency w [rad/s].
    """
    if not (is_finite(omega)):  # not "1", not an array
        raise ValueError(f"omega must be a finite number [rad/s], got {omega!r}")
    # sin(x + pi/2) is written as cos(x) (phase 0) so that every joint is a cosine.
    return Sinusoid(offset=[-1.0, 0.0, -1.0], amplitude=1.0, omega=omega,
                    phase=[0.0, np.pi / 2, 0.0])


@dataclass(frozen=True, eq=False)
class Cycloid:
    """Cycloidal point-to-point motion, Eq. (51), with D = qf - q0 and s = t / tf::

        q_d   = q0 + D / (2 pi) * [2 pi s - sin(2 pi s)]      0 <= t <= tf
        dq_d  = D / tf * [1 - cos(2 pi s)]
        ddq_d = 2 pi D / tf^2 * sin(2 pi s)

    Before t = 0 the reference holds q0, from t = tf on it holds qf; velocity and
    acceleration are zero there (and, by the formula, at both ends of the motion).

    Parameters
    ----------
    q0 : float or array (n,)
        Start position q_d(0) [rad].
    qf : float or array (n,)
        End position q_d(tf) [rad].
    tf : float
        Duration of the motion [s], > 0.
    n : int, optional
        Number of joints, needed only when q0 and qf are both scalars.
    """

    q0: np.ndarray
    qf: np.ndarray
    tf: float
    n: int | None = None
    _d: np.ndarray = field(init=False, repr=False)
    _zeros: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        n = _joint_count(self.n, q0=self.q0, qf=self.qf)
        object.__setattr__(self, "n", n)
        object.__setattr__(self, "q0", _vector("q0", self.q0, n))
        object.__setattr__(self, "qf", _vector("qf", self.qf, n))
        tf = float(self.tf) if is_real(self.tf) else math.nan  # not True, not "5"
        if not (np.isfinite(tf) and tf > 0.0):
            raise ValueError(f"tf must be finite and > 0 s, got {self.tf!r}")
        object.__setattr__(self, "tf", tf)
        object.__setattr__(self, "_d", self.qf - self.q0)
        object.__setattr__(self, "_zeros", np.zeros(n))

    def sample(self, t: float) -> Sample:
        """(q_d, dq_d, ddq_d) at time ``t`` [s], each of shape (n,)."""
        if t <= 0.0:
            return self.q0.copy(), self._zeros.copy(), self._zeros.copy()
        if t >= self.tf:
            return self.qf.copy(), self._zeros.copy(), self._zeros.copy()
        x = 2.0 * np.pi * t / self.tf
        sx, cx = np.sin(x), np.cos(x)
        q = self.q0 + self._d * ((x - sx) / (2.0 * np.pi))
        return q, self._d * ((1.0 - cx) / self.tf), self._d * (2.0 * np.pi * sx / self.tf**2)

    def evaluate(self, t: np.ndarray) -> Sample:
        """(q_d, dq_d, ddq_d) at the times ``t`` (N,), each of shape (N, n) (by looping
        :meth:`sample` in a subclass with a ``sample`` its ``evaluate`` does not cover)."""
        if not _vectorised_holds(self, Cycloid):
            return evaluate_by_sampling(self, t)
        t = _times(t)
        inside = ((t > 0.0) & (t < self.tf))[:, None]
        x = (2.0 * np.pi * np.clip(t, 0.0, self.tf) / self.tf)[:, None]  # as sample's x
        q = self.q0 + self._d * ((x - np.sin(x)) / (2.0 * np.pi))
        q = np.where(t[:, None] >= self.tf, self.qf, q)
        dq = np.where(inside, self._d * ((1.0 - np.cos(x)) / self.tf), 0.0)
        ddq = np.where(inside, self._d * (2.0 * np.pi * np.sin(x) / self.tf**2), 0.0)
        return q, dq, ddq


@dataclass(frozen=True, eq=False)
class Constant:
    """A set-point: q_d(t) = q, dq_d = ddq_d = 0.

    Parameters
    ----------
    q : float or array (n,)
        The set-point [rad].
    n : int, optional
        Number of joints, needed only when q is a scalar.
    """

    q: np.ndarray
    n: int | None = None
    _zeros: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        n = _joint_count(self.n, q=self.q)
        object.__setattr__(self, "n", n)
        object.__setattr__(self, "q", _vector("q", self.q, n))
        object.__setattr__(self, "_zeros", np.zeros(n))

    def sample(self, t: float) -> Sample:
        """(q_d, dq_d, ddq_d) at time ``t`` [s], each of shape (n,)."""
        return self.q.copy(), self._zeros.copy(), self._zeros.copy()

    def evaluate(self, t: np.ndarray) -> Sample:
        """(q_d, dq_d, ddq_d) at the times ``t`` (N,), each of shape (N, n) (by looping
        :meth:`sample` in a subclass with a ``sample`` its ``evaluate`` does not cover)."""
        if not _vectorised_holds(self, Constant):
            return evaluate_by_sampling(self, t)
        shape = (_times(t).size, self.n)
        return np.broadcast_to(self.q, shape).copy(), np.zeros(shape), np.zeros(shape)


def check(reference, duration: float, points: int = 101, h: float = 1e-5,
          tol: float = 1e-4) -> float:
    """Check a reference of your own before you run it: ``sample(t)`` returns three finite
    arrays of shape (n,), and its dq_d and ddq_d are the derivatives of q_d and dq_d
    (central differences of step ``h`` [s] at ``points`` times spread over [0,
    ``duration``]; kinks, such as the end of a move, are skipped when the two one-sided
    differences disagree); ``evaluate`` (if it has one) gives the same numbers as
    ``sample``. Returns the largest derivative mismatch, relative to the largest derivative
    (or to 1 if that is smaller); ValueError naming the time and the quantity if it
    exceeds ``tol`` or anything else is wrong. The simulator does not call this: a
    reference with deliberate steps is yours to run."""
    # h = 0 or tol = NaN passed anything
    if not (is_finite(h) and h > 0):
        raise ValueError(f"h must be a finite number > 0, got {h!r}")
    if not (is_finite(tol) and tol >= 0):
        raise ValueError(f"tol must be a finite number >= 0, got {tol!r}")
    points = whole_number(points, "points")
    if not is_real(duration) or not (np.isfinite(duration) and duration > 2 * h):
        raise ValueError(f"duration must be longer than 2 h = {2 * h:g} s (the times checked "
                         f"lie in [h, duration - h]), got {duration!r}")
    n = int(reference.n)
    times = np.linspace(h, duration - h, points)
    samples = [reference.sample(t) for t in times]
    worst = 0.0
    for t, sample in zip(times, samples):
        parts = [np.asarray(x, dtype=float) for x in sample]
        if len(parts) != 3 or any(x.shape != (n,) or not np.isfinite(x).all() for x in parts):
            raise ValueError(f"sample({t:g}) must return three finite arrays of shape ({n},)")
        q, dq, ddq = parts
        (qp, dqp, _), (qm, dqm, _) = reference.sample(t + h), reference.sample(t - h)
        for name, got, ahead, behind, here in (("dq_d", dq, qp, qm, q), ("ddq_d", ddq, dqp, dqm, dq)):
            ahead, behind = np.asarray(ahead, float), np.asarray(behind, float)
            fwd, bwd = (ahead - here) / h, (here - behind) / h
            smooth = np.abs(fwd - bwd) <= 1e-2 * (1.0 + np.abs(fwd) + np.abs(bwd))
            scale = max(1.0, float(np.abs(got).max()))
            err = float(np.max(np.where(smooth, np.abs(got - (ahead - behind) / (2 * h)), 0.0)))
            if err / scale > tol:
                raise ValueError(f"{name} at t = {t:g} s is not the derivative: "
                                 f"{np.round(got, 6)} against {np.round((ahead - behind) / (2 * h), 6)} "
                                 "by central differences")
            worst = max(worst, err / scale)
    check_evaluate(reference, times, samples)
    return worst


def check_evaluate(reference, times, samples=None) -> None:
    """ValueError unless ``reference.evaluate(times)`` (if it has one) gives the numbers of
    ``sample(t)`` at each of ``times`` (``samples``: those, if taken already), to 1e-12:
    the batched loop runs ``evaluate``, ``simulate`` runs ``sample``."""
    if not hasattr(reference, "evaluate"):
        return
    samples = samples or [reference.sample(t) for t in times]
    batch = tuple(reference.evaluate(np.asarray(times, dtype=float)))
    if len(batch) != 3:
        raise ValueError(f"evaluate(t) must return three arrays (q_d, dq_d, ddq_d), got "
                         f"{len(batch)}")
    for name, col, i in zip(("q_d", "dq_d", "ddq_d"), batch, range(3)):
        loop = np.array([sample[i] for sample in samples], dtype=float)
        if np.shape(col) != loop.shape or not np.allclose(col, loop, rtol=1e-12, atol=1e-12):
            raise ValueError(f"evaluate(t) gives other {name} than sample(t)")
