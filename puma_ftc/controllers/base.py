"""The controller protocol: what every controller in puma_ftc speaks.

A controller sees only what a real one would: the time, the measured q and q̇, and the
reference (q_d, q̇_d, q̈_d). It owns its adaptive states and knows its sample time, given
by :meth:`Controller.reset` before a run. Model-based controllers get their (nominal) model
as a constructor argument, never the plant.

Writing a new controller is one small class::

    class PD(Controller):
        name = "pd"
        def __init__(self, kp=100.0, kd=20.0):
            self.kp, self.kd = kp, kd
        def step(self, t, q, dq, qd, dqd, ddqd):
            return self.kp * (qd - q) + self.kd * (dqd - dq)

State that ``step`` changes (an integral, an estimate) is set in ``reset``, after
``super().reset(n, dt)``, not in ``__init__``: ``simulate`` and ``compare`` reset the
instance before each run, and state set only in ``__init__`` would carry one run's end into
the next run of the same instance.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from types import MappingProxyType

import numpy as np
import pinocchio as pin

from .._numbers import is_real, real_array, whole_number


class Controller(ABC):
    """Base class of all controllers (the protocol).

    ``reset(n, dt)`` is called once before every run with the joint count and the sample
    time; ``step(t, q, dq, qd, dqd, ddqd)`` is called every sample and returns the
    commanded torque (shape (n,), N·m); ``diagnostics()`` returns named fixed-size arrays
    recorded with every sample (adaptive states, estimates, …).

    What :func:`puma_ftc.simulate.simulate` holds a controller to: ``step`` gets copies
    (writing into them changes nothing else); its torque must have shape (n,) at every
    sample (else a ValueError names the controller) and be finite (else the run counts as
    diverged, :class:`~puma_ftc.simulate.SimulationDiverged` naming the controller); the
    diagnostics (a dict of real numbers or arrays) have their keys and shapes fixed by the
    first sample that returns any (earlier rows are NaN; later returning none, other keys,
    another shape or non-numbers is a ValueError). A controller with a batch mode
    (``reset(n, dt, batch=B)``, for :func:`puma_ftc.batch.simulate_batch`) returns torques
    of shape (B, n) and diagnostics with a leading axis of the B runs, (B, ...).
    """

    name: str = "controller"
    #: The unit of each diagnostic, {name: unit} ("N·m", "rad/s"), a mapping: recorded in
    #: the trace's meta and written on the diagnostics figure's axes (a name without one
    #: reads "[?]"); checked before a run. Read-only here: a class gives its own.
    diagnostic_units: Mapping[str, str] = MappingProxyType({})

    def reset(self, n: int, dt: float) -> None:
        """Prepare a run of ``n`` joints sampled every ``dt`` seconds; clear all state."""
        self.n = whole_number(n, "n")
        self.dt = check_positive(dt, "dt")

    @abstractmethod
    def step(self, t: float, q: np.ndarray, dq: np.ndarray, qd: np.ndarray,
             dqd: np.ndarray, ddqd: np.ndarray) -> np.ndarray:
        """Return the commanded joint torque [N·m], shape (n,) (or (B, n) for a controller
        that takes ``reset(n, dt, batch=B)``: AFT2BC and PID).

        ``t`` the sample time [s]; ``q``, ``dq`` the measured joint positions [rad] and
        velocities [rad/s]; ``qd``, ``dqd``, ``ddqd`` the reference q_d, q̇_d, q̈_d at ``t``.
        """

    def diagnostics(self) -> dict[str, np.ndarray]:
        """Named arrays describing the controller's internal state after the last step."""
        return {}


def check_positive(x: float, name: str) -> float:
    """``x`` as float if finite and > 0, else a ValueError that names it as ``name``."""
    if not is_real(x):
        raise ValueError(f"{name} must be a positive number, got {x!r}")
    v = float(x)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be a finite positive number, got {x!r}")
    if v <= 0:
        raise ValueError(f"{name} must be a positive number, got {x!r}")
    return v


check_positive_int = whole_number
"""The earlier name of :func:`puma_ftc._numbers.whole_number` (``check_positive_int(x,
name)``), kept for controllers of one's own that import it."""


def batch_shape(n: int, batch) -> tuple:
    """The shape step() takes after ``reset(n, dt, batch=batch)``: (n,) for ``batch`` None,
    else (B, n); ValueError unless B is a positive integer."""
    return (n,) if batch is None else (whole_number(batch, "batch"), n)


def step_shape_error(controller, shape, e, de) -> ValueError:
    """The error of a step() of ``controller`` whose inputs do not have the ``shape`` its
    reset() set (None: reset() was never called); ``e``, ``de``: the shapes of q_d − q and
    q̇_d − q̇."""
    name = type(controller).__name__
    if shape is None:
        return ValueError(f"{name}.step() before reset(n, dt): call reset first (a reset() "
                          "of your own must call super().reset(n, dt))")
    return ValueError(f"{name}.step() takes q, dq, qd, dqd of shape {shape} (as reset(n, dt"
                      f"{'' if len(shape) == 1 else ', batch'}) set), got qd - q of shape "
                      f"{e} and dqd - dq of shape {de}")


def gain(value, name: str, n: int | None = None, allow_zero: bool = False) -> np.ndarray:
    """The gain ``value`` (scalar or per joint) as a float array, checked finite and positive
    (or non-negative with ``allow_zero``); broadcast to shape (``n``,) when ``n`` is given
    (None: left as given). A ValueError names the gain ``name``."""
    a = real_array(value)
    if a is None:  # not a bool, a string, None, a ragged list
        raise ValueError(f"gain {name} must be a number or a per-joint list of numbers, "
                         f"got {value!r}")
    if a.ndim > 1:
        raise ValueError(f"gain {name} must be a scalar or a per-joint vector, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"gain {name} must be finite, got {value!r}")
    if np.any(a < 0) or (not allow_zero and np.any(a == 0)):
        kind = "non-negative" if allow_zero else "positive"
        raise ValueError(f"gain {name} must be {kind}, got {value!r}")
    if n is not None:
        if a.ndim == 1 and a.size != n:
            raise ValueError(f"gain {name} has {a.size} entries for {n} joints")
        a = np.broadcast_to(a, (n,)).copy()
    return a


class NominalModelController(Controller):
    """A controller that owns a copy of the Pinocchio model of ``nominal`` (a
    ``robot.Robot``) as it stands when the controller is made, and evaluates its inverse
    dynamics M̂(q)a + Ĉ(q, q̇)q̇ + Ĝ(q) with RNEA. A payload set on ``nominal`` then
    (``set_payload``) is part of what the controller knows; the rivals of the paper are
    given the robot without payload (``load_puma()``), and never know the fault."""

    def __init__(self, nominal):
        if not isinstance(getattr(nominal, "model", None), pin.Model):
            raise TypeError(f"{type(self).__name__} is model-based: it needs the nominal "
                            f"robot (e.g. robot.load_puma()), got {nominal!r}")
        self.model = nominal.model.copy()
        self.data = self.model.createData()

    _shape = None  # what step() takes, set by reset()

    def reset(self, n: int, dt: float) -> None:
        """Prepare a run of ``n`` joints sampled every ``dt`` seconds, as
        :meth:`Controller.reset`; ValueError, the controller left as it was, unless ``n`` is
        the nominal model's number of joints."""
        n, dt = whole_number(n, "n"), check_positive(dt, "dt")
        if n != self.model.nv:
            raise ValueError(f"nominal model has {self.model.nv} joints, the run has {n}")
        super().reset(n, dt)
        self._shape = (n,)

    def _errors(self, q, dq, qd, dqd) -> tuple[np.ndarray, np.ndarray]:
        """(q_d − q, q̇_d − q̇) for step(); ValueError unless they have the shape reset()
        set (before reset(): say so, not an AttributeError of a missing gain)."""
        e, de = qd - q, dqd - dq
        if e.shape != self._shape or de.shape != self._shape:
            raise step_shape_error(self, self._shape, e.shape, de.shape)
        return e, de

    def inverse_dynamics(self, q, dq, ddq) -> np.ndarray:
        """M̂(q) q̈ + Ĉ(q, q̇) q̇ + Ĝ(q) of the nominal model [N·m], shape (n,), at joint
        positions ``q`` [rad], velocities ``dq`` [rad/s] and accelerations ``ddq``
        [rad/s²], each of shape (n,) (one ``pinocchio.rnea`` call)."""
        return pin.rnea(self.model, self.data, q, dq, ddq)

    def gravity(self, q) -> np.ndarray:
        """Ĝ(q) of the nominal model [N·m], shape (n,), at joint positions ``q`` [rad]
        (``pinocchio.computeGeneralizedGravity``): the torque that holds the arm still
        there, as for a PD with gravity compensation."""
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()
