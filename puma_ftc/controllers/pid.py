"""Independent-joint PID: u = Kp e + Ki ∫e dt + Kd ė, with e = q_d − q.

The classic baseline; no model. The integral is the rectangle rule at the sample time
(∫e ← ∫e + e·dt after each step).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._numbers import whole_number
from .base import Controller, batch_shape, gain, step_shape_error


@dataclass(frozen=True)
class PIDGains:
    """Per-joint gains (scalar or length-n): kp [N·m/rad], ki [N·m/(rad·s)], kd [N·m·s/rad].

    Defaults from ``benchmarks/tune_controllers.py`` (the protocol every controller shares)."""

    kp: float | tuple = 8000.0
    ki: float | tuple = 45254.834
    kd: float | tuple = 400.0

    def __post_init__(self):
        gain(self.kp, "kp")
        gain(self.ki, "ki", allow_zero=True)
        gain(self.kd, "kd", allow_zero=True)


class PID(Controller):
    """PID on every joint (see module docstring) with ``gains`` (a :class:`PIDGains`)."""

    name = "pid"
    diagnostic_units = {"integral": "rad·s"}  # of q_d − q
    _shape = None  # what step() takes, set by reset()

    def __init__(self, gains: PIDGains = PIDGains()):
        self.gains = gains

    def reset(self, n: int, dt: float, batch: int | None = None) -> None:
        """As :meth:`Controller.reset` (``n`` joints, sample time ``dt`` [s]; the integral
        restarts at 0); with ``batch`` = B, step() takes (B, n) arrays."""
        shape = batch_shape(whole_number(n, "n"), batch)  # checked before any change
        super().reset(n, dt)
        n = self.n  # an int (3.0 is 3)
        self.kp = gain(self.gains.kp, "kp", n)
        self.ki = gain(self.gains.ki, "ki", n, allow_zero=True)
        self.kd = gain(self.gains.kd, "kd", n, allow_zero=True)
        self._shape = shape
        self.integral = np.zeros(self._shape)

    def step(self, t, q, dq, qd, dqd, ddqd):
        e = qd - q
        de = dqd - dq
        if e.shape != self._shape or de.shape != self._shape:  # else broadcast silently
            raise step_shape_error(self, self._shape, e.shape, de.shape)
        u = self.kp * e + self.ki * self.integral + self.kd * de
        self.integral += e * self.dt
        return u

    def diagnostics(self):
        return {"integral": self.integral.copy()}  # a copy: step() updates it in place
