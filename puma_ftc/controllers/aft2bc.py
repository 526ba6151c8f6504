"""AFT2BC: adaptive interval type-2 fuzzy backstepping control, Eqs. (24)-(29) of the paper.

Per joint j, with e1 = q_d − q (Eq. 8) and e2 = q̇_d + c1 e1 − q̇ (Eq. 12):

    u   = u_a + u_r + u_p                                   (24)
    u_a = W(x)ᵀ θ,            x = (e1 / e1_scale, ė1 / de1_scale)       (25)
    θ̇   = γ e2 W(x) − σ1 θ,   θ(0) = 0                      (26)
    u_r = ε̂ tanh(e2 / χ)                                     (27)
    ε̂̇   = η e2 tanh(e2 / χ) − σ2 ε̂,   ε̂(0) = 0              (28)
    u_p = c2 e2                                              (29)

W(x) is the paper's IT2 basis (:class:`puma_ftc.fuzzy.Basis`): five IT2 Gaussian sets on
each normalised input over [−1, 1] (Section 4), 25 rules per joint, each basis function the
average of the normalised lower and upper firing strengths. The controller needs no model.

Input normalisation is explicit: e1 and ė1 are divided by ``e1_scale`` [rad] and
``de1_scale`` [rad/s]; inputs beyond ±1 saturate smoothly onto the edge sets.

Discretisation (stated, and tested): at each sample t_k the torque uses the states at t_k,
then the adaptive states advance by one explicit Euler step of Eqs. (26) and (28):
θ_{k+1} = θ_k + dt (γ e2 W − σ1 θ_k), ε̂_{k+1} = ε̂_k + dt (η e2 tanh(e2/χ) − σ2 ε̂_k).

The type-1 twin (:func:`type1_twin`) is the same controller on type-1 sets
(σ_lower = σ_upper), so the value of type-2 is measured, not claimed.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from .._numbers import whole_number
from ..fuzzy import Basis, IT2Partition, RuleGrid
from .base import (Controller, batch_shape, check_positive, gain,
                   step_shape_error)


def _vecdot_numpy1(a, b):
    """Σ a b over the last axis: np.vecdot where numpy < 2.0 has none."""
    return np.add.reduce(a * b, axis=-1)


_vecdot = getattr(np, "vecdot", _vecdot_numpy1)


@dataclass(frozen=True)
class AFT2BCGains:
    """Gains with the paper's symbols (scalars or per joint), units SI.

    ``c1`` [1/s] (Eq. 11), ``c2`` [N·m·s/rad] (Eq. 29), ``gamma`` [N·m/rad; W is unitless]
    and ``sigma1`` [1/s] (Eq. 26), ``eta`` [N·m/rad] and ``sigma2`` [1/s] (Eq. 28),
    ``chi`` [rad/s] (Eq. 27), ``e1_scale`` [rad] and ``de1_scale`` [rad/s] (input
    normalisation), ``n_sets`` (fuzzy sets per input), ``sigma`` ((lower, upper) standard
    deviations of the sets on the normalised axis; None: the library default, one float
    for type-1 sets).

    The paper prints no value for any of them (only that c1, c2, γ, σ1, η, σ2, χ are
    positive), nor the normalisation or the sets' widths (docs/scenarios.md).
    Defaults from ``benchmarks/tune_controllers.py``: the protocol every controller shares
    (same torque and smoothness bounds, same stability margin, same search budget): Test 1
    total IAE 0.0955. Searched: c1, c2, γ, e1_scale; σ1, η, σ2, χ kept (σ2 ≥ ~1/s avoids the
    ε̂ wind-up, see tests/test_aft2bc.py). Without the protocol's margin (Test 1 with a
    20 kg initial payload must not diverge) the search reached e1_scale = 0.0125 rad,
    c2 = 300 (total IAE 0.0935), which diverges from 16 kg (15 kg still runs; with the
    other gains at the defaults, docs/reproduction.md); c1 stays at 10 because the
    adaptive law winds up in the initial transient (γ e2 W with e2 ≈ c1·0.3 rad/s) past the
    3 kN·m peak bound.
    """

    c1: float | tuple = 10.0
    c2: float | tuple = 424.26
    gamma: float | tuple = 160000.0
    sigma1: float | tuple = 0.05
    eta: float | tuple = 200.0
    sigma2: float | tuple = 1.0
    chi: float | tuple = 0.05
    e1_scale: float | tuple = 0.2
    de1_scale: float | tuple = 1.0
    n_sets: int = 5
    sigma: float | tuple | None = None

    def __post_init__(self):
        for f in fields(self):
            if f.name in ("n_sets", "sigma"):
                continue
            gain(getattr(self, f.name), f.name)
        whole_number(self.n_sets, "n_sets", 2)
        if self.sigma is not None:  # here, not first when the controller is built
            try:
                IT2Partition.uniform(k=self.n_sets, sigma=self.sigma)
            except ValueError as exc:
                raise ValueError(f"gain sigma: {exc}") from None


class AFT2BC(Controller):
    """The paper's controller, Eqs. (24)-(29) (see module docstring); model-free.

    ``gains``: an :class:`AFT2BCGains` (default: ``AFT2BCGains()``). ``name``: the
    controller's ``name`` (recorded in the trace meta); None keeps ``"aft2bc"``.
    """

    name = "aft2bc"
    diagnostic_units = {"eps_hat": "N·m", "theta_norm": "N·m", "u_a": "N·m", "u_r": "N·m",
                        "u_p": "N·m"}
    _shape = None  # what step() takes, set by reset()

    def __init__(self, gains: AFT2BCGains = AFT2BCGains(), name: str | None = None):
        self.gains = gains
        if name is not None:
            self.name = name
        grid = RuleGrid.uniform(n_inputs=2, k=gains.n_sets, lo=-1.0, hi=1.0, sigma=gains.sigma)
        self.basis = Basis(grid)

    def reset(self, n: int, dt: float, batch: int | None = None) -> None:
        """Prepare a run of ``n`` joints at sample time ``dt``; with ``batch`` = B, step()
        takes arrays of shape (B, n) (B independent runs advanced together, same gains).
        Everything is checked first: a ValueError leaves the controller as it was."""
        n, dt, g = whole_number(n, "n"), check_positive(dt, "dt"), self.gains
        values = {name: gain(getattr(g, name), name, n)
                  for name in ("c1", "c2", "gamma", "sigma1", "eta", "sigma2", "chi")}
        scales = gain(g.e1_scale, "e1_scale", n), gain(g.de1_scale, "de1_scale", n)
        shape = batch_shape(n, batch)
        if np.any(dt * values["sigma1"] > 1.0) or np.any(dt * values["sigma2"] > 1.0):
            raise ValueError(f"need dt·sigma1 <= 1 and dt·sigma2 <= 1 (at dt = {dt:g} s the "
                             "Euler step of the leakage in Eqs. (26), (28) flips the sign of "
                             "θ and ε̂): sample faster or lower sigma1, sigma2")
        super().reset(n, dt)
        for name, value in values.items():
            setattr(self, name, value)
        self.inv_e1, self.inv_de1 = 1.0 / scales[0], 1.0 / scales[1]
        # Euler step of Eqs. (26), (28), rearranged: θ ← (1 − dt σ1) θ + dt γ e2 W.
        self._shape = shape
        lead = shape[:-1]
        self._theta_decay = np.broadcast_to((1.0 - dt * self.sigma1)[:, None],
                                            lead + (n, self.basis.n_rules)).copy()
        self._dt_gamma = dt * self.gamma
        self._eps_decay = 1.0 - dt * self.sigma2
        self._dt_eta = dt * self.eta
        # W at the normalised inputs x, a buffer it owns (.x; .parts: e1's and ė1's columns)
        self._basis_at_x = self.basis._evaluator(np.empty(lead + (n, 2)))
        self.theta = np.zeros(lead + (n, self.basis.n_rules))  # θ(0) = 0, Eq. (26)
        self.eps = np.zeros(lead + (n,))  # ε̂(0) = 0, Eq. (28)
        self._parts = (self.eps.copy(), self.eps.copy(), self.eps.copy())

    def step(self, t, q, dq, qd, dqd, ddqd):
        # Written for speed (one step is ~30 numpy calls on 3-vectors, each costing about
        # as much as the arithmetic in it): same-shape operations, in place where possible.
        e1 = qd - q
        de1 = dqd - dq
        if e1.shape != self._shape or de1.shape != self._shape:  # else broadcast silently
            raise step_shape_error(self, self._shape, e1.shape, de1.shape)
        e2 = self.c1 * e1
        e2 += de1
        W_at_x = self._basis_at_x
        x_e1, x_de1 = W_at_x.parts
        np.multiply(e1, self.inv_e1, out=x_e1)
        np.multiply(de1, self.inv_de1, out=x_de1)
        try:
            W = W_at_x()  # (..., n, R), a buffer of the basis's
        except ValueError:  # a non-finite error (a NaN reference): that joint's torque is not
            W = self._nan_where_not_finite()  # finite, which the loop blames on it
        theta, eps = self.theta, self.eps
        u_a = _vecdot(W, theta)
        th = np.tanh(e2 / self.chi)
        u_r = eps * th
        u_p = self.c2 * e2
        theta *= self._theta_decay
        W *= (self._dt_gamma * e2)[..., None]
        theta += W
        eps *= self._eps_decay
        e2 *= self._dt_eta
        e2 *= th
        eps += e2
        self._parts = (u_a, u_r, u_p)
        u = u_a + u_r
        u += u_p
        return u

    def _nan_where_not_finite(self):
        """W at the inputs for the joints whose inputs are finite (the bits each gets alone:
        in a batch, the other runs go on), NaN for the others."""
        x = self._basis_at_x.x
        W = np.full(x.shape[:-1] + (self.basis.n_rules,), np.nan)
        finite = np.isfinite(x).all(axis=-1)
        if finite.any():
            W[finite] = self.basis._evaluate(x[finite])
        return W

    def diagnostics(self):
        u_a, u_r, u_p = self._parts
        return {"eps_hat": self.eps.copy(), "theta_norm": np.sqrt(_vecdot(self.theta, self.theta)),
                "u_a": u_a, "u_r": u_r, "u_p": u_p}


AFT1BC_GAINS = AFT2BCGains(c2=424.26, gamma=160000.0, e1_scale=0.025)
"""The type-1 twin's own defaults, from the same protocol (benchmarks/tune_controllers.py):
Test 1 total IAE 0.0945."""


def type1_twin(gains: AFT2BCGains = AFT1BC_GAINS) -> AFT2BC:
    """The same controller on type-1 Gaussian sets (σ = the type-2 sets' upper σ); by
    default with its own tuned gains; pass ``AFT2BCGains()`` for AFT2BC's (TypeError for
    anything else: a controller has no attribute ``sigma`` to say so)."""
    if not isinstance(gains, AFT2BCGains):
        raise TypeError(f"gains must be an AFT2BCGains, got {type(gains).__name__} (for "
                        "AFT2BC's own: type1_twin(AFT2BCGains()))")
    sigma = gains.sigma
    if sigma is None:
        sigma = float(IT2Partition.uniform(k=gains.n_sets).params[3, 0])
    elif np.ndim(sigma):
        sigma = float(np.asarray(sigma)[-1])
    return AFT2BC(replace(gains, sigma=sigma), name="aft1bc")
