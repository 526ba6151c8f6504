"""Controller gains scaled to a robot from its nominal model.

Gains tuned on the PUMA (link inertias of 1-15 kg m^2, ``benchmarks/tune_controllers.py``)
do not carry over to a 0.6 kg double pendulum at a 1 kHz zero-order hold: the
proportional path must keep λ_max(dt M⁻¹ diag c2) well below 2. :func:`suggested_gains`
rescales the PUMA defaults from the model; :func:`make_controller` builds a controller
with them. ``docs/robots.md`` has the rules and a worked example.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ._numbers import is_real, real_array
from .robot import Robot

#: The controllers :func:`suggested_gains` can scale to another robot (the sliding-mode
#: rivals' gains are the PUMA's alone).
RULED = ("aft2bc", "aft1bc", "ctc", "pid", "backstepping")

#: Sampled-loop margin ρ = λ_max(dt M⁻¹ diag c2) of the proportional path (stable below 2).
RHO = 0.5


def reference_configurations(scenario, count: int = 51) -> np.ndarray:
    """(count, n) configurations of ``scenario``'s reference, evenly spaced over its
    duration (both ends): the ``q`` the gain rule is sized over wherever the package
    builds a controller for a scenario (``generic_scenarios.setup``, ``compare`` and
    campaigns on another robot); a reference without ``evaluate`` is sampled
    (:func:`reference.evaluate_by_sampling`)."""
    from .reference import evaluate_by_sampling
    t = np.linspace(0.0, scenario.duration, count)
    ref = scenario.reference
    return (ref.evaluate(t) if hasattr(ref, "evaluate") else evaluate_by_sampling(ref, t))[0]


def inertia_scale(robot: Robot, q=None) -> np.ndarray:
    """Effective inertia per joint [kg m^2]: min over the configurations ``q`` (one (nv,)
    or several (k, nv); default ``robot.home``, zeros for a robot without one) of μ(q) · M_jj(q), with μ the smallest
    eigenvalue of the unit-diagonal D^-1/2 M D^-1/2 (D = diag M, nominal model).

    A diagonal gain K = (ρ/dt) diag(m) then satisfies λ_max(dt M(q)⁻¹ K) ≤ ρ at every
    given q: the coupled joints cannot gang up (μ = 0.054 for the double pendulum at home,
    so the diagonal alone would overestimate the safe gain 18-fold).
    """
    q = np.atleast_2d(_configurations(robot, q))
    out = []
    for qi in q:
        M = robot.inertia(qi)
        d = np.sqrt(np.diag(M))
        mu = np.linalg.eigvalsh(M / np.outer(d, d))[0]
        out.append(mu * np.diag(M))
    return np.min(out, axis=0)


def gravity_scale(robot: Robot, q=None, floor: float = 0.25) -> np.ndarray:
    """Largest |G_j(q)| per joint over the configurations ``q`` [N m], with the payload
    currently on ``robot``; joints below ``floor`` times the largest joint's value (a
    vertical axis carries no gravity) are raised to it, so every joint gets a size.
    ValueError for a ``floor`` that is not a number in [0, 1], or a ``q`` that is not the
    robot's configurations."""
    if not (is_real(floor) and 0.0 <= floor <= 1.0):
        raise ValueError(f"floor must be a number in [0, 1] (a fraction of the largest "
                         f"joint's torque), got {floor!r}")
    q = np.atleast_2d(_configurations(robot, q))
    g = np.max([np.abs(robot.gravity(qi)) for qi in q], axis=0)
    top = g.max()
    if not top > 0:
        raise ValueError(f"{robot.name} has no gravity torque at these configurations; give "
                         "a torque scale: suggested_gains(torque_scale=...), or "
                         "scenario_for(fault_basis='effort')")
    return np.maximum(g, floor * top)


def _configurations(robot, q):
    if q is None:  # a plain robot.Robot (the PUMA of load_puma) has no home: q = 0 then
        q = getattr(robot, "home", None)
        q = np.zeros(robot.nq) if q is None else q
    given, q = q, real_array(q)
    if q is None or not np.isfinite(q).all():
        raise ValueError(f"q must be finite numbers (configurations of {robot.name}), "
                         f"got {given!r}")
    if q.ndim == 0 or q.shape[-1] != robot.nq or q.ndim > 2:
        raise ValueError(f"q must have shape ({robot.nq},) or (k, {robot.nq}), got {q.shape}")
    return q


def suggested_gains(robot: Robot, controller: str = "aft2bc", q=None, rate: float = 1000.0,
                    rho: float = RHO, torque_scale=None):
    """Gains for ``controller`` scaled to ``robot`` from its nominal model.

    With m_j the effective inertia over ``q`` (:func:`inertia_scale`; default
    ``robot.home``), dt = 1/``rate`` (controller rate, Hz) and ρ = ``rho`` (default
    :data:`RHO`):

    * ``"aft2bc"``/``"aft1bc"``: c2_j = ρ m_j / dt, so the proportional path of Eq. (29)
      has the same sampled-loop margin on every joint (a zero-order hold on M q̈ = −c2 q̇
      is stable for c2 dt / m < 2). Each starts from its own PUMA defaults (``"aft1bc"``:
      the type-1 twin's, ``AFT1BC_GAINS``). γ and η, torques per unit error like c2, keep
      those defaults' ratios γ/c2 and η/c2. With τ_j = ``torque_scale`` (default
      :func:`gravity_scale` over ``q``) and r_j = τ_j / c2_j [rad/s], the velocity error
      at which u_p alone gives τ_j: χ_j = max(0.05, r_j), so the slope ε̂/χ of the robust
      term (Eq. (27)) adds at most another ρ once ε̂ has grown to τ_j; and the fuzzy
      input scale de1_scale_j = max(1, 4 r_j), so u_a = Wᵀθ (|θ| ~ τ_j) varies with ė1
      at about c2_j/4. Budget: ρ + ρ + ρ/4 = 1.125 < 2 for the default ρ = 0.5 (the
      PUMA defaults on the wrist, tuned by benchmarks/tune_controllers.py, have
      ρ = 424 · 1e-3 / M_33 = 0.33).
      c1, σ1, σ2 and e1_scale are rates and angles and stay as tuned.
    * ``"ctc"``: M(q) already normalises computed torque, so the defaults carry over; the
      natural frequency √kp is capped at rate/50 (kp and kd scaled together).
    * ``"pid"``: kd_j = ρ m_j / dt, kp_j and ki_j in the PUMA defaults' ratios to kd.
    * ``"backstepping"``: c2_j = ρ m_j / dt times the PUMA defaults' ratio of the
      backstepping c2 to the AFT2BC c2.

    Returns the gains dataclass of the controller: the rescaled fields above as per-joint
    tuples, the others as in the PUMA defaults; for ``"ctc"`` one float kp and kd
    (``robot``, ``q``, ``rho`` and ``torque_scale`` do not affect them).
    Raises ValueError for an unknown ``controller``, a ``rate`` or ``rho`` that is not a
    finite positive number, a ``rho`` of 2 or more (the proportional path's hold is then
    unstable), a ``q`` that is not the robot's configurations (checked for ``"ctc"`` too),
    or a ``torque_scale`` that is not positive, has a length other than the robot's joints
    or is given for a controller that has no use for it (all but ``"aft2bc"``/``"aft1bc"``).
    """
    from .controllers import (AFT1BC_GAINS, AFT2BCGains, BacksteppingGains, ComputedTorqueGains,
                              PIDGains)
    from .controllers.base import check_positive, gain

    try:
        rate, rho = check_positive(rate, "rate"), check_positive(rho, "rho")
    except ValueError:
        raise ValueError(f"rate and rho must be positive, got {rate!r}, {rho!r}") from None
    if rho >= 2.0:
        raise ValueError(f"rho must be below 2, got {rho!r}: a zero-order hold on "
                         "M q̈ = −c2 q̇ is unstable from c2 dt / m = 2")
    if torque_scale is not None and controller in RULED and controller not in ("aft2bc", "aft1bc"):
        raise ValueError(f"torque_scale sizes the robust term of aft2bc and aft1bc; "
                         f"{controller!r} has no use for it")
    dt = 1.0 / rate
    m = inertia_scale(robot, q)  # also checks q
    if controller == "ctc":
        ref = ComputedTorqueGains()
        scale = min(1.0, (rate / 50.0) / np.sqrt(np.max(ref.kp)))
        return ComputedTorqueGains(kp=float(np.max(ref.kp)) * scale**2, kd=float(np.max(ref.kd)) * scale)
    kd = rho * m / dt
    if controller in ("aft2bc", "aft1bc"):
        ref = AFT1BC_GAINS if controller == "aft1bc" else AFT2BCGains()  # each its own tuning
        tau = gravity_scale(robot, q) if torque_scale is None else \
            gain(torque_scale, "torque_scale", len(m))  # positive, one or one per joint
        r = tau / kd
        return replace(ref, c2=_tuple(kd), gamma=_tuple(kd * ref.gamma / ref.c2),
                       eta=_tuple(kd * ref.eta / ref.c2), chi=_tuple(np.maximum(ref.chi, r)),
                       de1_scale=_tuple(np.maximum(ref.de1_scale, 4.0 * r)))
    if controller == "pid":
        ref = PIDGains()
        return PIDGains(kp=_tuple(kd * ref.kp / ref.kd), ki=_tuple(kd * ref.ki / ref.kd),
                        kd=_tuple(kd))
    if controller == "backstepping":
        ref = BacksteppingGains()
        return replace(ref, c2=_tuple(kd * ref.c2 / AFT2BCGains().c2))
    raise ValueError(f"no gain rule for controller {controller!r} (its gains are tuned on the "
                     f"PUMA alone); known: {', '.join(RULED)}")


def make_controller(name: str, nominal: Robot, q=None, rate: float = 1000.0, gains=None):
    """Controller ``name`` with :func:`suggested_gains` for ``nominal`` (a robot without
    payload or fault; model-based controllers get it as their model), over the
    configurations ``q`` (default ``nominal.home``) at ``rate`` Hz; ``gains``: a mapping
    of fields replacing some of those (as for :func:`controllers.make_controller`)."""
    from .controllers import REGISTRY, controller_gains

    suggested = suggested_gains(nominal, name, q=q, rate=rate)  # ValueError: no rule for name
    return REGISTRY[name][0](nominal, controller_gains(name, gains, base=suggested))


def _tuple(a) -> tuple:
    return tuple(float(x) for x in np.asarray(a).ravel())
