"""Sliding mode control with a boundary layer on the nominal model — rival [19] of the paper.

The paper compares AFT2BC against "[19]", a sliding mode controller in which the
discontinuous sign function is replaced by a saturation (boundary layer), but it prints
neither the law nor the gains. We implement the standard boundary-layer SMC of
Slotine & Sastry (1983) and Slotine & Li, *Applied Nonlinear Control* (1991), §7.2 and
§9.1, in the joint-space form

    e = q_d − q,                         tracking error [rad]
    s = ė + Λ e,                         sliding surface [rad/s]
    u = M̂(q)(q̈_d + Λ ė) + Ĉ(q, q̇)q̇ + Ĝ(q) + K sat(s / Φ),

with sat(x) = min(1, max(−1, x)) per joint. The first three terms are the equivalent
control of the *nominal* model (no payload, no fault), one ``pinocchio.rnea`` call at
q̈ = q̈_d + Λė. On the plant M q̈ + h = u + f (f: additive fault) this gives

    M ṡ = Δ − K sat(s / Φ),   Δ = (M − M̂)(q̈_d + Λė) + (h − ĥ) − f,

so outside the layer |s| ≤ Φ the switching term drives s towards it whenever K dominates
the lumped mismatch Δ (payload, fault); inside it the term is the linear feedback
(K/Φ)s, i.e. a PD on e with gains K/Φ and ΛK/Φ, and a constant Δ leaves |s| ≈ Φ|Δ|/K:
the boundary layer trades the robustness of the sign function for a continuous torque,
the weakness the paper points out. K [N·m], Φ [rad/s] and Λ [1/s] may be scalars or
per joint.

Slotine & Li's robot form (§9.1) has Ĉ(q, q̇) q̇_r with q̇_r = q̇_d + Λe in place of
Ĉ(q, q̇) q̇, which adds C s to the left of the error equation (M ṡ + C s = …); ours is the
computed-torque variant, one RNEA call. Measured with the Coriolis matrix of
``pinocchio.computeCoriolisMatrix``, the textbook form's Test 1 IAE is 0.0389 / 0.0511 /
0.0255 against our 0.0391 / 0.0509 / 0.0255, and Test 2's is the same to three digits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import NominalModelController, gain


def sat(x: np.ndarray) -> np.ndarray:
    """The unit saturation, elementwise: x clipped to [−1, 1]."""
    return np.clip(x, -1.0, 1.0)


@dataclass(frozen=True)
class BoundaryLayerSMCGains:
    """``lam`` Λ [1/s] (surface slope), ``k`` K [N·m] (switching gain), ``phi`` Φ [rad/s]
    (boundary-layer width); scalars or per joint, all > 0.

    Defaults: the tuning protocol of ``benchmarks/tune_controllers.py`` (least total IAE on
    Test 1 at 1 kHz with |u| ≤ 3000 N·m over the run, ≤ 1500 N·m after 0.5 s, total
    variation of u after 0.5 s ≤ 2000 N·m per joint), with the same bounds also required
    on ``test1-nominal`` and its whole-run total variation ≤ 10⁴ N·m per joint (a margin to
    the sampling limit), over a grid in (Λ, K, K/Φ); numbers in tests/test_rivals.py.
    Inside the layer the feedback is a PD with D gain K/Φ ≈ 1700 N·m·s/rad and P gain
    ΛK/Φ ≈ 2.5·10⁵ N·m/rad. K/Φ is bounded by the sampling on the lightest joint
    (joint 3, M ≈ 1.28 kg·m²): the velocity loop of the zero-order hold is unstable for
    K/Φ > 2M/dt ≈ 2560; K/Φ = 2000 (Φ = 1.1) gains 8 % on Test 1 but rings in the
    initial transient of the payload-free arm (total variation 4.5·10⁴ N·m), K/Φ = 3000
    chatters (~10⁷ N·m). Λ = 150 1/s: a constant fault d leaves e ≈ dΦ/(ΛK) (≈ 1.5 mrad for
    Test 1's 360 N·m), so larger Λ is stiffer, but the reaching phase cruises at
    ė ≈ K/(M̂Λ) (the M̂Λė part of the equivalent control opposes K sat): Λ = 120 loses 6 %
    on Test 1, Λ = 200 exceeds 3000 N·m in the initial transient. K = 2200 N·m speeds the
    reaching; after the first 0.5 s |u| stays below 600 N·m.
    """

    lam: float | tuple = 150.0
    k: float | tuple = 2200.0
    phi: float | tuple = 1.3

    def __post_init__(self):
        gain(self.lam, "lam")
        gain(self.k, "k")
        gain(self.phi, "phi")


class BoundaryLayerSMC(NominalModelController):
    """Boundary-layer sliding mode control [19] (module docstring) with the nominal model
    ``nominal`` (a ``robot.Robot``, without payload or fault) and ``gains`` (a
    :class:`BoundaryLayerSMCGains`)."""

    name = "smc"
    diagnostic_units = {"s": "rad/s"}

    def __init__(self, nominal, gains: BoundaryLayerSMCGains = BoundaryLayerSMCGains()):
        super().__init__(nominal)
        self.gains = gains

    def reset(self, n: int, dt: float) -> None:
        super().reset(n, dt)
        n = self.n  # an int (3.0 is 3)
        self.lam = gain(self.gains.lam, "lam", n)
        self.k = gain(self.gains.k, "k", n)
        self.phi = gain(self.gains.phi, "phi", n)
        self.s = np.zeros(n)

    def step(self, t, q, dq, qd, dqd, ddqd):
        e, de = self._errors(q, dq, qd, dqd)
        self.s = de + self.lam * e
        u = self.inverse_dynamics(q, dq, ddqd + self.lam * de)
        return u + self.k * sat(self.s / self.phi)

    def diagnostics(self):
        return {"s": self.s.copy()}
