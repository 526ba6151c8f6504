"""Pinocchio against the closed form of Appendix A, on random states.

``compare(robot, n, seed)`` is what ``puma-ftc check-dynamics`` prints: the largest
absolute difference between Pinocchio's result and the closed form for each quantity,
and how far the printed appendix is from the corrected one.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ._numbers import is_finite, whole_number
from .closed_form import CORRECTED, PRINTED, ClosedForm, Errata
from .robot import Robot


def random_states(robot: Robot, n: int, seed: int, max_velocity: float = 3.0):
    """(q, dq, ddq): ``n`` states of ``robot`` drawn with ``numpy.random.default_rng(seed)``,
    of shapes (n, nq), (n, nv), (n, nv). q [rad] is uniform over the model's joint range
    (±π where the limits are wider or infinite); q̇ [rad/s] and q̈ [rad/s²] are uniform in
    ±``max_velocity`` (default 3). ValueError unless ``n`` is a positive integer, ``seed``
    an integer >= 0 (or None, numpy's fresh entropy) and ``max_velocity`` a finite number
    >= 0."""
    n = whole_number(n, "n (the number of states)")
    seed = None if seed is None else whole_number(seed, "seed", 0)  # None: fresh entropy
    if not (is_finite(max_velocity) and max_velocity >= 0):
        raise ValueError(f"max_velocity must be a finite number >= 0, got {max_velocity!r}")
    rng = np.random.default_rng(seed)
    lo = np.maximum(robot.model.lowerPositionLimit, -np.pi)
    hi = np.minimum(robot.model.upperPositionLimit, np.pi)
    q = rng.uniform(lo, hi, size=(n, robot.nq))
    dq = rng.uniform(-max_velocity, max_velocity, size=(n, robot.nv))
    ddq = rng.uniform(-max_velocity, max_velocity, size=(n, robot.nv))
    return q, dq, ddq


def compare(robot: Robot, n: int = 1000, seed: int = 0, m0: float = 5.0) -> dict[str, float]:
    """Largest |Pinocchio − closed form| over ``n`` random states, per quantity.

    ``robot`` is the 3-DOF PUMA in Pinocchio (:func:`robot.load_puma`); the states are
    :func:`random_states` with ``seed``; the inverse dynamics with the payload of Eq. (2)
    (``m0`` kg at the tool, default 5) is compared whole; ``robot`` is left with the payload
    it had.

    Keys ``pin_vs_corrected:*`` compare with the corrected appendix; ``printed_vs_corrected:*``
    measure the typos of M11, M12 and G, each erratum flag switched off alone;
    ``printed:M - M^T (asymmetry)`` is how far the printed M is from symmetric. A
    difference that is NaN (a broken model: non-finite dynamics) is reported as inf.
    """
    cf = ClosedForm(errata=CORRECTED)
    q, dq, ddq = random_states(robot, n, seed)
    model, data, fid = robot.model, robot.data, robot.tool_frame_id
    worst: dict[str, float] = {}

    def record(key, value):  # NaN (a broken model) counts as inf: max() would drop it
        v = float(np.max(np.abs(value)))
        worst[key] = max(worst.get(key, 0.0), v if v == v else math.inf)

    payload_before = robot.payload  # restored on the way out
    try:
        robot.set_payload(0.0)
        for qi, dqi in zip(q, dq):
            record("pin_vs_corrected:M (crba)", robot.inertia(qi) - cf.inertia(qi))
            record("pin_vs_corrected:Vm qdot (rnea - g)",
                   robot.coriolis(qi, dqi) - cf.coriolis(qi, dqi))
            C = pin.computeCoriolisMatrix(model, data, qi, dqi)
            record("pin_vs_corrected:C qdot (coriolis matrix)", C @ dqi - cf.coriolis(qi, dqi))
            record("pin_vs_corrected:G (with tool mass)", robot.gravity(qi) - cf.gravity(qi))
            record("pin_vs_corrected:J (tool, linear)", robot.tool_jacobian(qi) - cf.jacobian(qi))
            record("pin_vs_corrected:position (tool)", robot.tool_position(qi) - cf.position(qi))
            pin.forwardKinematics(model, data, qi, dqi, np.zeros(robot.nv))
            acc = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            record("pin_vs_corrected:Jdot qdot", acc.linear - cf.jacobian_dot_qdot(qi, dqi))
        robot.set_payload(m0)
        for qi, dqi, ddqi in zip(q, dq, ddq):
            with_payload = robot.inverse_dynamics(qi, dqi, ddqi)
            record(f"pin_vs_corrected:inverse dynamics with payload Eq.(2), m0={m0:g} kg",
                   with_payload - cf.inverse_dynamics(qi, dqi, ddqi, m0))
    finally:
        robot.set_payload(payload_before)

    for flag, what in [("m11_uses_I3", "M11 (I2 twice)"), ("m12_uses_s2", "M12 row 1 (I6 s23)"),
                       ("gravity_with_tool", "G (no tool mass)")]:
        typo = ClosedForm(errata=Errata(**{flag: False}))
        if flag == "gravity_with_tool":
            record(f"printed_vs_corrected:{what}", typo.gravity(q) - cf.gravity(q))
        else:
            record(f"printed_vs_corrected:{what}", typo.inertia(q) - cf.inertia(q))
    printed = ClosedForm(errata=PRINTED).inertia(q)
    record("printed:M - M^T (asymmetry)", printed - np.swapaxes(printed, -1, -2))
    return worst


def format_report(worst: dict[str, float], n: int, seed: int) -> str:
    """The table ``puma-ftc check-dynamics`` prints: the ``worst`` dict of :func:`compare`,
    one row per key, under a title giving ``n`` states and ``seed``."""
    rows = []
    for key, value in worst.items():
        group, name = key.split(":", 1)
        rows.append((f"{group}: {name.strip()}", value))
    width = max([len("quantity"), *(len(label) for label, _ in rows)])  # the longest label
    lines = [f"Pinocchio vs Appendix A on {n} random states (seed {seed})", "",
             f"{'quantity':<{width}} {'max abs diff':>14}", "-" * (width + 15)]
    lines += [f"{label:<{width}} {value:>14.3e}" for label, value in rows]
    return "\n".join(lines)
