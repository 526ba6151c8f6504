"""Which joints of a Pinocchio model a robot keeps, and the configuration the others are
locked at (``robots.load(..., joints=, locked=)``): checked, then reduced with
``pinocchio.buildReducedModel``, the visual and collision models with it.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def joint_id(model, joint_name) -> int:
    """The id in ``model`` of the joint named ``joint_name``; ValueError listing the
    model's joints if it has none of that name."""
    if not model.existJointName(joint_name):
        raise ValueError(f"model has no joint {joint_name!r}; joints: "
                         f"{', '.join(list(model.names)[1:])}")
    return model.getJointId(joint_name)


def q_of(model, q, j) -> np.ndarray:
    """The entries of the configuration ``q`` of ``model`` that are joint ``j``'s (a view)."""
    return q[model.joints[j].idx_q:model.joints[j].idx_q + model.joints[j].nq]


def reference_configuration(model, q_ref, locked) -> np.ndarray:
    """The configuration locked joints are held at: ``q_ref`` with ``locked`` applied.
    The values given are checked (:func:`check_locked_value`); the model's own reference
    posture is taken as it is (some models ship one outside their own limits)."""
    if locked is None:
        return np.array(q_ref, dtype=float)
    if not isinstance(locked, dict):
        q = np.array(locked, dtype=float)
        if q.shape != (model.nq,):
            raise ValueError(f"locked configuration must have nq = {model.nq} entries, "
                             f"got shape {q.shape}")
        if not np.all(np.isfinite(q)):
            raise ValueError(f"locked configuration must be finite, got {q.tolist()}")
        return q
    q = np.array(q_ref, dtype=float)
    for joint_name, value in locked.items():
        j = joint_id(model, joint_name)
        i, nq = model.joints[j].idx_q, model.joints[j].nq
        q[i:i + nq] = check_locked_value(model, j, value)
    return q


def check_locked_value(model, j, value) -> np.ndarray:
    """``value`` for locking joint ``j``: nq numbers (one for a revolute or prismatic
    joint; (cos, sin) for a continuous one, as ``load_args`` records it), finite, and
    inside the joint's limits where the model has any (finite, lower < upper: a URDF
    without limits gives 0 and 0), to 1e-9 of them."""
    name, i, nq = model.names[j], model.joints[j].idx_q, model.joints[j].nq
    try:
        v = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        v = None
    if v is None or v.shape != (nq,):
        raise ValueError(f"joint {name!r} is locked at {value!r}: give {nq} number(s) "
                         f"(its nq = {nq}" + ("; a continuous joint takes (cos θ, sin θ))"
                                              if nq == 2 else ")"))
    if not np.all(np.isfinite(v)):
        raise ValueError(f"joint {name!r} is locked at {v.tolist()}: must be finite")
    lo, hi = model.lowerPositionLimit[i:i + nq], model.upperPositionLimit[i:i + nq]
    limited = np.isfinite(lo) & np.isfinite(hi) & (lo < hi)
    tol = 1e-9 * np.maximum(1.0, np.maximum(np.abs(lo), np.abs(hi)))
    if np.any(limited & ((v < lo - tol) | (v > hi + tol))):
        raise ValueError(f"joint {name!r} is locked at {v.tolist()}, outside its limits "
                         f"[{lo.tolist()}, {hi.tolist()}]")
    return v


def kept_names(model, joints, locked) -> list[str]:
    """The joints that ``joints`` and ``locked`` keep, in the model's order."""
    lock = set(joints_to_lock(model, joints, locked))
    return [model.names[j] for j in range(1, model.njoints) if j not in lock]


def joints_to_lock(model, joints, locked) -> list[int]:
    """Ids of the joints to lock: all but ``joints`` if given (in the model's order: a
    reduced model keeps it), else the keys of a ``locked`` dict, else none."""
    if joints is not None:
        ids = [joint_id(model, j) for j in joints]
        if ids != sorted(set(ids)):
            order = [model.names[j] for j in sorted(set(ids))]
            raise ValueError(f"joints {list(joints)} must be listed once each, in the model's "
                             f"order {order} (the reduced model keeps that order)")
        keep = set(ids)
        if isinstance(locked, dict):
            both = [j for j in locked if model.getJointId(j) in keep]
            if both:
                raise ValueError(f"joints {both} are both kept and locked")
        return [j for j in range(1, model.njoints) if j not in keep]
    if isinstance(locked, dict):
        return sorted(model.getJointId(j) for j in locked)
    return []


def reduce_models(model, visual, collision, lock, q_ref):
    """(model, visual, collision) of ``pinocchio.buildReducedModel``: ``model`` with the
    joints of the ids ``lock`` locked at the configuration ``q_ref``, and the ``visual`` and
    ``collision`` geometry models (None: none) reduced with it, by the geometry overload."""
    geoms = [g for g in (visual, collision) if g is not None]
    if not geoms:
        return pin.buildReducedModel(model, lock, q_ref), None, None
    model, reduced = pin.buildReducedModel(model, geoms, lock, q_ref)
    it = iter(reduced)
    return (model, next(it) if visual is not None else None,
            next(it) if collision is not None else None)


def check_nq_equals_nv(model, all_names) -> None:
    """ValueError naming the joints with nq != nv of ``model`` (continuous joints, free
    flyers), which the simulator cannot integrate, if it has any; ``all_names``: every
    joint of the model before it was reduced, for the message."""
    if model.nq == model.nv:
        return
    bad = [f"{model.names[j]} ({model.joints[j].shortname()}: nq={model.joints[j].nq}, "
           f"nv={model.joints[j].nv})" for j in range(1, model.njoints)
           if model.joints[j].nq != model.joints[j].nv]
    raise ValueError(
        f"the simulator integrates q with q̇ and needs nq == nv, but this model has nq = "
        f"{model.nq}, nv = {model.nv} because of joint(s) {', '.join(bad)}. Lock them, or "
        f"keep only revolute/prismatic joints with joints=[...] (joints: "
        f"{', '.join(all_names)})")
