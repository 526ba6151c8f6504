"""The fault of one campaign row: the base scenario's, kept, or rebuilt from the row's
``fault.*`` parameters (their meaning: :data:`campaign_build.PARAMS` and
``docs/campaigns.md``). :mod:`puma_ftc.campaign_build` builds the rest of the row's
scenario.
"""

from __future__ import annotations

import numpy as np

from . import faults as F
from ._fault_base import checked_onsets


#: The fault kind of each built-in fault class (a base of one's own keeps its kind).
KIND_OF = {F.NoFault: "none", F.Additive: "additive", F.Intermittent: "intermittent",
           F.LossOfEffectiveness: "loe", F.Drift: "drift", F.Stuck: "stuck"}


def fault_of(params, base, own):
    """The fault of the row ``params`` on the base scenario ``base``: its fault kept
    (``own``: a scenario of one's own, and no ``fault.*`` parameter), else
    :func:`rebuilt_fault`."""
    if own and not any(k.startswith("fault.") for k in params):
        return base.fault
    return rebuilt_fault(params, base, own)


def rebuilt_fault(p, base, own=False):
    """The fault of row ``p`` from base scenario ``base`` (``own``: one of [scenarios]: the
    kind defaults to its fault's, and so do that kind's parameters; its fault may lack what
    a kind needs, or ``fault.joints`` pick none of the joints it faults: ValueError saying
    what)."""
    fault = _rebuilt(p, base, own)
    joints = p.get("fault.joints")
    if own and joints is not None and "fault.onset" not in p \
            and not isinstance(fault, F.NoFault):
        chosen = [int(j) for j in joints.split(",")]
        onsets = np.asarray(base.fault.onsets, dtype=float)
        if onsets.size != base.n or not all(np.isfinite(onsets[j - 1]) for j in chosen):
            raise ValueError(f"fault.joints = {joints}: the base scenario's fault has onsets "
                             f"{base.fault.onsets} s (inf: a joint it never faults), so a "
                             "chosen joint would have no onset: set fault.onset too")
    return fault


def _kind(p, base, own) -> str:
    """The row's fault kind: its ``fault.kind``; else the base fault's (``own``) or
    "additive"; ValueError for a base fault of one's own of none of the kinds."""
    kind = p.get("fault.kind", KIND_OF.get(type(base.fault)) if own else "additive")
    if kind is None:
        given = ", ".join(k for k in p if k.startswith("fault."))
        raise ValueError(f"{given}: a row that sets a fault parameter rebuilds the base "
                         f"scenario's fault as one of the kinds {', '.join(KIND_OF.values())} "
                         f"(fault.kind, by default the base fault's own), but its "
                         f"{type(base.fault).__name__} is none of them: set fault.kind (loe "
                         "and stuck take its onsets)")
    return kind


def _timing(p, base, own, kind) -> dict:
    """The keyword arguments every kind takes: ``onset`` and ``end`` [s], ``n`` and the
    row's ``joints`` (numbered from 1 in the row, from 0 in the fault)."""
    base_onsets = checked_onsets(base.fault, base.n)  # a fault of one's own: checked, named
    if own and "fault.onset" not in p and not np.isfinite(base_onsets).any():
        raise ValueError(f"fault.kind = {kind!r} takes its onset from the base scenario's "
                         f"fault, and its {type(base.fault).__name__} has none: set fault.onset")
    onset = p.get("fault.onset", base_onsets)
    joints = p.get("fault.joints")
    faulty = np.isfinite(base_onsets)
    if own and "fault.onset" in p and joints is None and faulty.any():
        onset = np.where(faulty, onset, np.inf)  # on the joints its fault faults
    kw = {"n": base.n}
    if joints is not None:
        kw["joints"] = tuple(int(j) - 1 for j in joints.split(","))
    # a base of one's own keeps its end while its onsets stay (a moved onset: never, as a
    # built-in base's)
    kept = own and "fault.onset" not in p
    end = p.get("fault.end", getattr(base.fault, "end", np.inf) if kept else np.inf)
    return {"onset": onset, "end": end, **kw}


def _rebuilt(p, base, own):
    """The fault of :func:`rebuilt_fault`, of the row's kind, before its joints' check."""
    kind = _kind(p, base, own)
    if kind == "none":
        return F.NoFault()
    same = own and KIND_OF.get(type(base.fault)) == kind
    kw = _timing(p, base, own, kind)

    def default(name, value):  # the base fault's own value of a parameter of its kind
        return getattr(base.fault, name) if same else value

    def u0_base(needs):
        if not hasattr(base.fault, "U0"):  # only a scenario of one's own can lack one
            raise ValueError(f"{needs} the base scenario's U0, and its fault "
                             f"{type(base.fault).__name__} has none (an Additive or "
                             "Intermittent fault has one)")
        return np.asarray(base.fault.U0)

    if kind in ("additive", "intermittent"):
        u0 = p.get("fault.scale", 1.0) * u0_base(f"fault.kind = {kind!r} scales")
    if kind == "additive":
        return F.Additive(U0=u0, **kw)
    if kind == "intermittent":
        return F.Intermittent(U0=u0, period=p.get("fault.period", default("period", 1.0)),
                              duty=p.get("fault.duty", default("duty", 0.5)), **kw)
    if kind == "loe":
        return F.LossOfEffectiveness(kappa=p.get("fault.kappa", default("kappa", 0.5)), **kw)
    if kind == "drift":
        from .campaign_build import DEFAULT_ROBOT, robot_of  # it imports this module

        # elsewhere than on the PUMA, generic_scenarios' drift: to the base U0 in 1 s, held
        if same:
            rate, limit = base.fault.rate, base.fault.limit
        elif robot_of(p) == DEFAULT_ROBOT:
            rate, limit = 100.0, np.inf
        elif "fault.rate" in p and "fault.limit" in p:
            rate = limit = None
        else:
            rate = u0_base("fault.kind = 'drift' without fault.rate and fault.limit takes "
                           "them on this robot from")
            limit = np.abs(rate)  # a cap on |bias| (a base of one's own may have U0 < 0)
        return F.Drift(rate=p.get("fault.rate", rate), limit=p.get("fault.limit", limit), **kw)
    return F.Stuck(**kw)
