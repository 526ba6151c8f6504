"""Fast nonsingular terminal sliding mode controllers on the nominal model — rivals [25], [27].

The paper compares AFT2BC against "[25]", a robust fast nonsingular terminal sliding
mode controller with parameter adaptation, and "[27]", an adaptive second-order fast
nonsingular terminal sliding mode controller, but prints neither law nor gains. Both
classes below implement the standard published forms, per joint i, with e = q_d − q:

Surface (nonsingular fast terminal; the form of Yang & Yang 2011, *Int. J. Robust
Nonlinear Control* 21(16):1865–1879, generalising Feng, Yu & Man 2002, *Automatica*
38(12):2159–2167)::

    s = e + k1 sig^a(e) + k2 sig^b(ė),   sig^p(x) = |x|^p sign(x),   1 < b < 2,  a > b.

Equivalent control: ṡ = 0 solved for q̈ on the *nominal* model (one RNEA call)::

    q̈_eq = q̈_d + (1 / (k2 b)) sig^(2−b)(ė) ⊙ (1 + k1 a |e|^(a−1))
    u_eq = M̂(q) q̈_eq + Ĉ(q, q̇) q̇ + Ĝ(q)

Every power has a positive exponent (2 − b > 0, a − 1 > 0, ½): nothing is singular at
e = 0 or ė = 0, which is the point of the nonsingular surface (the textbook form
|ė|^(1−b) never appears). On the plant M q̈ + h = u + f with u = u_eq + v,

    ṡ = −k2 b |ė|^(b−1) ⊙ M⁻¹(v − Δ),   Δ = (M − M̂) q̈_eq + (h − ĥ) − f,

so a switching torque v of the sign of s and larger than the lumped mismatch Δ (payload,
fault) drives s to zero.

:class:`FastTerminalSMC` ([25]) uses a first-order switching term with an adaptive gain
(an adaptive switching gain driven by |s|, so no bound on Δ is needed in advance, as in
Boukattaya, Mezghani & Damak 2018, *ISA Trans.* 77:1–19; leakage is Ioannou's
σ-modification, bounds by projection)::

    u = u_eq + K̂ ⊙ tanh(s / φ),      dK̂/dt = γ|s| − σ(K̂ − k0),   K̂ ∈ [k0, k_max].

:class:`AdaptiveSecondOrderFNTSM` ([27]) uses the super-twisting algorithm (Levant 1993,
*Int. J. Control* 58(6):1247–1263) — the integral of the switching term makes the torque
continuous and rejects a constant fault without a steady error — with the adaptive gains
of Shtessel, Taleb & Plestan 2012 (*Automatica* 48(5):759–769)::

    u = u_eq + v + w,   v = clip(α̂ |s|^½ sat(s/φ), ±v_max),
    dw/dt = β̂ sat(s/φ),  w ∈ [−w_max, w_max],
    dα̂/dt = ω sign(|s| − μ),  α̂ ∈ [α0, α_max],   β̂ = ε α̂.

Our copy of the paper has no reference list, so [25] and [27] themselves could not be
read: these are the standard published forms named above (surface, super-twisting,
gain adaptation), not a reproduction of [25]'s or [27]'s printed equations. Shtessel et
al. write the rate as ω₁√(γ₁/2) and hold α̂ ≥ α_m; here it is one rate ω and the floor α0.
They tie the gains by β = 2εα; whether our β̂ = εα is their β or their β/2 depends on
how their integral term is scaled, which we could not check against the print (as we
recall it, dv/dt = −(β/2) sign(s), and then the two are the same law). ε is a tuned gain
either way; only its meaning would differ by that factor of 2.
Deviations from the cited continuous-time laws, all for the 1 kHz zero-order hold:
sign(s) is replaced by tanh(s/φ) or sat(s/φ) (a boundary layer); v and w are clipped (a
torque bound and anti-windup); adaptive gains are projected onto [lower, upper] bounds.
Adaptive states are integrated by forward Euler at the sample time, after the torque of
the sample is computed (like the PID's integral).

What the boundary layers make of these laws at the default gains (Test 1, measured with
the controllers' diagnostics): from 0.5 s on, the ASOFNTSM's |s| stays inside φ on every
joint except for 18-29 samples between 12.002 and 12.038 s, just after the fault. There
v = (α̂/φ)|s|^½ s is of order |s|^(3/2) and w integrates β̂ s/φ: the loop is the exact
nominal model's equivalent control plus an integral on s, not second-order sliding, and
α̂ rests at its floor α0 (it adapts only in the initial transient and at the fault). With
φ = 1e-9 (sat(s/φ) becomes sign(s), the cited law) the same gains chatter: total variation
of u after 0.5 s 1.7·10⁶–4.6·10⁷ N·m per joint, Test 1 IAE 0.0241 / 0.0333 / 0.0217 against
0.0238 / 0.0287 / 0.0092.

Two readings of ours: the paper's "parameter adaptation" of [25] is read as the adaptive
switching gain K̂ (not an estimate of the robot's dynamic parameters; the nominal model
is exact by default), and its law dK̂/dt = γ|s| omits the factor k2 b |ė|^(b−1) that a
Lyapunov derivation on this surface would carry. The switching torques act per joint,
outside M̂, so while one joint's term saturates it drives the others through M⁻¹ (as in
the cited forms).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._numbers import is_real
from .base import NominalModelController, gain
from .smc import sat


def sig(x: np.ndarray, p: float) -> np.ndarray:
    """sig^p(x) = |x|^p sign(x) elementwise; only called with p > 0 (finite at x = 0)."""
    return np.abs(x) ** p * np.sign(x)


def check_exponents(a, b) -> tuple[float, float]:
    """The surface exponents as floats, checked 1 < b < 2 and a > b (ValueError otherwise,
    also for a string or a bool, which float() would read)."""
    if not all(is_real(x) for x in (a, b)):  # 0-d arrays too, as every other gain takes
        raise ValueError(f"exponents a, b must be numbers, got {a!r}, {b!r}")
    a, b = float(a), float(b)
    if not (math.isfinite(a) and math.isfinite(b)):
        raise ValueError(f"exponents a, b must be finite, got {a!r}, {b!r}")
    if not 1.0 < b < 2.0:
        raise ValueError(f"exponent b must satisfy 1 < b < 2, got {b!r}")
    if not a > b:
        raise ValueError(f"exponent a must exceed b = {b!r}, got {a!r}")
    return a, b


def _check_bounds(low, high, low_name, high_name) -> None:
    low, high = np.asarray(low, float), np.asarray(high, float)
    if low.ndim and high.ndim and low.size != high.size:  # numpy: "could not be broadcast"
        raise ValueError(f"{low_name} has {low.size} entries and {high_name} {high.size}: "
                         "give one value, or one per joint, of each")
    if np.any(high < low):
        raise ValueError(f"{high_name} {high.tolist()!r} must be >= {low_name} {low.tolist()!r}")


class _TerminalSurface(NominalModelController):
    """The surface s(e, ė) and the equivalent control u_eq shared by both controllers."""

    def _setup_surface(self, n: int) -> None:
        g = self.gains
        self.k1 = gain(g.k1, "k1", n)
        self.k2 = gain(g.k2, "k2", n)
        self.a, self.b = check_exponents(g.a, g.b)
        self.s = np.zeros(n)

    def _surface(self, q, dq, qd, dqd, ddqd) -> tuple[np.ndarray, np.ndarray]:
        """(s, u_eq) at this sample (module docstring)."""
        e, de = self._errors(q, dq, qd, dqd)
        a, b = self.a, self.b
        s = e + self.k1 * sig(e, a) + self.k2 * sig(de, b)
        ddq = ddqd + sig(de, 2.0 - b) * (1.0 + self.k1 * a * np.abs(e) ** (a - 1.0)) / (self.k2 * b)
        return s, self.inverse_dynamics(q, dq, ddq)


# Surface defaults shared by both rivals. b close to 1 is forced by the 1 kHz sampling:
# the equivalent control's damping (1/(k2 b))|ė|^(2−b) has an infinite slope at ė = 0 and
# sustains a period-2 velocity limit cycle of amplitude ≈ (dt/(2 k2 b))^(1/(b−1)); with
# b = 1.5 and k2 = 0.01 that is 1e-3 rad/s (seen: ė alternating ±1e-3 rad/s, torque
# chatter ~10⁵–10⁶ N·m of total variation per run), with b = 1.15 and k2 = 0.004–0.005
# it is below 5e-7 rad/s. b = 1.3 and 1.5 with larger
# k2 still chatter (10⁴–10⁶ N·m). k2 (set per controller) is bounded above by the velocity
# gain of the switching term (≈ K̂/φ · k2 b), which must stay well below 2 M₃/dt ≈ 2500
# N·m·s/rad (joint 3, M₃ ≈ 1.28 kg·m²). k1 small: in the reaching phase the term
# k1 a |e|^(a−1) of u_eq brakes the motion (k1 = 1 costs the RFNTSM 15 % of Test 1's IAE).
_K1, _A, _B = 0.2, 2.0, 1.15

# How the defaults were chosen (both classes): hand exploration of the structure above,
# then the project's tuning protocol (benchmarks/tune_controllers.py: least total IAE on
# Test 1 at 1 kHz with |u| ≤ 3000 N·m over the run, ≤ 1500 N·m after 0.5 s and a total
# variation of u after 0.5 s ≤ 2000 N·m per joint), with the same bounds also required on
# ``test1-nominal`` and its whole-run total variation ≤ 10⁴ N·m per joint. That extra
# margin matters: the Test-1-only optimum sits at the sampling limit and chatters with a
# total variation of ~10⁷ N·m on the payload-free arm.


@dataclass(frozen=True)
class FastTerminalSMCGains:
    """Gains of :class:`FastTerminalSMC` (scalars or per joint, except the exponents).

    Surface: ``k1`` [rad^(1−a)], ``k2`` [rad^(1−b)·s^b], exponents ``a`` > ``b``, 1 < b < 2.
    Switching: ``phi`` φ [rad] width of tanh(s/φ); adaptive gain K̂ [N·m] from ``k0``
    (initial value and floor, ≥ 0) to ``k_max``, rate ``gamma`` γ [N·m/(rad·s)], leakage
    ``sigma`` σ [1/s] (≥ 0; 0 = pure integral adaptation, drift held by ``k_max``).

    Defaults (protocol in the comment above; numbers in tests/test_rivals.py): Test 1
    total IAE 0.142. k_max = 1600 N·m: 1200 loses 34 %, 2000 gains 19 % but rings in the
    payload-free transient (total variation 3.9·10⁴ N·m). φ = 6 mrad with k2 = 0.005 keeps the switching term's velocity
    gain k_max k2 b/φ ≈ 1500 N·m·s/rad; φ = 4 mrad gains 13 % on Test 1 but rings on the
    payload-free arm (total variation 4.7·10⁴ N·m), and the Test-1-only protocol optimum
    (k2 = 0.0078, φ = 3 mrad) chatters there at ~10⁷–10⁸ N·m. k0 = 300 N·m covers the
    payload's gravity. γ = 4·10⁶ raises K̂ from ~400 to k_max within 0.5 s of the Test 1
    fault (γ = 10⁶ loses 4 %, 1.6·10⁷ gains 1 %); σ = 1 1/s lets K̂ relax during fault-free
    tracking (Test 1, 1-12 s: mean 380, 990, 890 N·m per joint, peaks 920, 1540, 1280;
    σ = 0.3 or 3 change Test 1 by < 2 %).
    """

    k1: float | tuple = _K1
    k2: float | tuple = 0.005
    a: float = _A
    b: float = _B
    phi: float | tuple = 0.006
    k0: float | tuple = 300.0
    k_max: float | tuple = 1600.0
    gamma: float | tuple = 4e6
    sigma: float | tuple = 1.0

    def __post_init__(self):
        gain(self.k1, "k1")
        gain(self.k2, "k2")
        check_exponents(self.a, self.b)
        gain(self.phi, "phi")
        gain(self.k0, "k0", allow_zero=True)
        gain(self.k_max, "k_max")
        gain(self.gamma, "gamma")
        gain(self.sigma, "sigma", allow_zero=True)
        _check_bounds(self.k0, self.k_max, "k0", "k_max")


class FastTerminalSMC(_TerminalSurface):
    """Robust fast nonsingular terminal SMC with an adaptive switching gain [25]
    (module docstring), with the nominal model ``nominal`` (a ``robot.Robot``, without
    payload or fault) and ``gains`` (a :class:`FastTerminalSMCGains`)."""

    name = "rfntsm"
    diagnostic_units = {"s": "rad", "k_hat": "N·m"}

    def __init__(self, nominal, gains: FastTerminalSMCGains = FastTerminalSMCGains()):
        super().__init__(nominal)
        self.gains = gains

    def reset(self, n: int, dt: float) -> None:
        super().reset(n, dt)
        n = self.n  # an int (3.0 is 3)
        self._setup_surface(n)
        g = self.gains
        self.phi = gain(g.phi, "phi", n)
        self.k0 = gain(g.k0, "k0", n, allow_zero=True)
        self.k_max = gain(g.k_max, "k_max", n)
        self.gamma = gain(g.gamma, "gamma", n)
        self.sigma = gain(g.sigma, "sigma", n, allow_zero=True)
        _check_bounds(self.k0, self.k_max, "k0", "k_max")
        self.k_hat = self.k0.copy()

    def step(self, t, q, dq, qd, dqd, ddqd):
        self.s, u = self._surface(q, dq, qd, dqd, ddqd)
        u = u + self.k_hat * np.tanh(self.s / self.phi)
        rate = self.gamma * np.abs(self.s) - self.sigma * (self.k_hat - self.k0)
        self.k_hat = np.clip(self.k_hat + self.dt * rate, self.k0, self.k_max)
        return u

    def diagnostics(self):
        return {"s": self.s.copy(), "k_hat": self.k_hat.copy()}


@dataclass(frozen=True)
class AdaptiveSecondOrderFNTSMGains:
    """Gains of :class:`AdaptiveSecondOrderFNTSM` (scalars or per joint, except exponents).

    Surface: ``k1``, ``k2``, ``a``, ``b`` as in :class:`FastTerminalSMCGains`.
    Super-twisting: ``phi`` φ [rad] width of sat(s/φ); α̂ [N·m/rad^½] from ``alpha0``
    (initial value and floor) to ``alpha_max``, adapted at rate ``omega`` ω
    [N·m/(rad^½·s)] up while |s| > ``mu`` μ [rad] and down while |s| < μ; β̂ = ``eps``·α̂
    [N·m/s] (ε in rad^½/s); ``v_max`` [N·m] bounds the α̂ term, ``w_max`` [N·m] the integral.

    Defaults: the protocol's search (benchmarks/tune_controllers.py) from the hand-tuned
    point k2 = 0.0039, α0 = 10⁴, ε = 1 (Test 1 total IAE 0.073) moved to k2 = 0.0055, α0 =
    5000, ε = √2 (0.0617), admissible on the payload-free arm too. The sensitivities below
    were measured around the hand-tuned point. The integral w does the fault rejection (it
    ends at minus the fault torque); the α̂ adaptation gains 7 % over α̂ frozen at α0 = 10⁴.
    α0 = 2·10⁴ chatters on the payload-free arm (~10⁷ N·m of total variation), a fixed α =
    3·10⁴ breaks the smoothness bound on Test 1; α_max = 2.5·10⁴. At the hand-tuned ε = 1
    (β̂ = α̂ N·m/s), ε = 2 broke the smoothness bound, ε = 10 chatters at ~10⁶ N·m. φ = 1
    mrad: 0.3 mrad chatters on the payload-free arm, 3 mrad doubles the post-fault peak. k2
    = 0.0039: 0.005 gains 14 % but rings in the payload-free transient (3.9·10⁴ N·m). μ =
    0.1 mrad, ω = 10⁵. v_max = 1600 N·m (1200 loses 17 %, 2000 exceeds 3000 N·m at the
    start). w_max = 1400 N·m bounds the integral, and is not only an anti-windup bound: on
    the payload-free arm w reaches −1400 N·m on joints 1-2 within 0.1 s, so in the initial
    transient it adds up to 1400 N·m to the v_max = 1600 N·m of the switching term (Test 1
    IAE 0.082 at 600, 0.072 at 2000).
    """

    k1: float | tuple = _K1
    k2: float | tuple = 0.0055154
    a: float = _A
    b: float = _B
    phi: float | tuple = 1e-3
    alpha0: float | tuple = 5000.0
    alpha_max: float | tuple = 2.5e4
    omega: float | tuple = 1e5
    mu: float | tuple = 1e-4
    eps: float | tuple = 1.41421
    v_max: float | tuple = 1600.0
    w_max: float | tuple = 1400.0

    def __post_init__(self):
        gain(self.k1, "k1")
        gain(self.k2, "k2")
        check_exponents(self.a, self.b)
        gain(self.phi, "phi")
        gain(self.alpha0, "alpha0")
        gain(self.alpha_max, "alpha_max")
        gain(self.omega, "omega")
        gain(self.mu, "mu", allow_zero=True)
        gain(self.eps, "eps")
        gain(self.v_max, "v_max")
        gain(self.w_max, "w_max")
        _check_bounds(self.alpha0, self.alpha_max, "alpha0", "alpha_max")


class AdaptiveSecondOrderFNTSM(_TerminalSurface):
    """Adaptive super-twisting (second-order) SMC on the fast nonsingular terminal
    surface [27] (module docstring), with the nominal model ``nominal`` (a ``robot.Robot``,
    without payload or fault) and ``gains`` (a :class:`AdaptiveSecondOrderFNTSMGains`)."""

    name = "asofntsm"
    diagnostic_units = {"s": "rad", "alpha": "N·m/rad^½", "w": "N·m"}

    def __init__(self, nominal,
                 gains: AdaptiveSecondOrderFNTSMGains = AdaptiveSecondOrderFNTSMGains()):
        super().__init__(nominal)
        self.gains = gains

    def reset(self, n: int, dt: float) -> None:
        super().reset(n, dt)
        n = self.n  # an int (3.0 is 3)
        self._setup_surface(n)
        g = self.gains
        self.phi = gain(g.phi, "phi", n)
        self.alpha0 = gain(g.alpha0, "alpha0", n)
        self.alpha_max = gain(g.alpha_max, "alpha_max", n)
        self.omega = gain(g.omega, "omega", n)
        self.mu = gain(g.mu, "mu", n, allow_zero=True)
        self.eps = gain(g.eps, "eps", n)
        self.v_max = gain(g.v_max, "v_max", n)
        self.w_max = gain(g.w_max, "w_max", n)
        _check_bounds(self.alpha0, self.alpha_max, "alpha0", "alpha_max")
        self.alpha = self.alpha0.copy()
        self.w = np.zeros(n)

    def step(self, t, q, dq, qd, dqd, ddqd):
        self.s, u = self._surface(q, dq, qd, dqd, ddqd)
        z = sat(self.s / self.phi)
        v = np.clip(self.alpha * np.sqrt(np.abs(self.s)) * z, -self.v_max, self.v_max)
        u = u + v + self.w
        beta = self.eps * self.alpha
        self.w = np.clip(self.w + self.dt * beta * z, -self.w_max, self.w_max)
        rate = self.omega * np.sign(np.abs(self.s) - self.mu)
        self.alpha = np.clip(self.alpha + self.dt * rate, self.alpha0, self.alpha_max)
        return u

    def diagnostics(self):
        return {"s": self.s.copy(), "alpha": self.alpha.copy(), "w": self.w.copy()}
