"""From one campaign row (a dict of parameters) to the objects of a run: the
:class:`Scenario`, the :class:`SimOptions` and the controller.

The same functions build a row for validation (before anything runs), in the executor, and
in tests that check a row against ``simulate``; the meaning of each parameter is here.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from . import faults as F
from .controllers import CONTROLLERS, REGISTRY, make_controller
from .scenarios import Scenario, get_scenario
from .simulate import SimOptions

SCENARIO_BASES = ("test1", "test2")
#: "additive" is the base scenario's fault (Eq. (5)) with U0 scaled by fault.scale.
FAULT_KINDS = ("additive", "none", "loe", "drift", "intermittent", "stuck")
#: "paper" is the base scenario's schedule (10 -> 2 kg over its nominal duration).
PAYLOAD_PROFILES = ("paper", "none", "constant", "ramp")

#: Controllers the batched loop runs (the others run one by one through simulate()).
BATCHED = ("aft2bc", "aft1bc", "pid")


@dataclass(frozen=True)
class Param:
    """One run parameter. ``kind``: "float", "int", "str", "vector" (one number per joint)
    or "joints" (1-based joint numbers); ``doc``: what it means, with its unit; ``check``: a
    function of the value returning an error message or None (None: no check); ``choices``:
    the values a "str" may take; ``used_by``: the fault kinds / payload profiles that read
    it (empty: every run); ``allow_inf``: whether an infinite float is accepted;
    ``used_if``: a function of the row (its params) telling whether it reads the parameter
    at all (None: always, within ``used_by``), and ``used_when`` says which rows those are."""

    kind: str
    doc: str
    check: object = None
    choices: tuple = ()
    used_by: tuple = ()
    allow_inf: bool = False
    used_if: object = None
    used_when: str = ""


def _ge0(x):
    return None if x >= 0 else "must be >= 0"


def _gt0(x):
    return None if x > 0 else "must be > 0"


def _seed(x):
    """A noise seed: its column must fit a parquet int64."""
    return None if 0 <= x < 2**63 else "must lie in [0, 2**63) (its table column is int64)"


def _noisy(params):
    """Whether row ``params`` draws measurement noise (which alone reads the seed)."""
    return params.get("noise.q", 0.0) > 0 or params.get("noise.dq", 0.0) > 0


def _unit(x):
    return None if 0 <= x <= 1 else "must lie in [0, 1]"


_FAULTED = tuple(k for k in FAULT_KINDS if k != "none")
#: The controllers given a nominal model (the only ones the model.* parameters reach).
MODEL_BASED = tuple(name for name, (_, _, model_based) in REGISTRY.items() if model_based)

PARAMS = {
    "scenario": Param("str", "base scenario", choices=tuple(SCENARIO_BASES)),
    "controller": Param("str", "controller name", choices=tuple(CONTROLLERS)),
    "fault.kind": Param("str", "fault model", choices=FAULT_KINDS),
    "fault.scale": Param("float", "U0 = scale x the base scenario's U0", _ge0,
                         used_by=("additive", "intermittent")),
    "fault.onset": Param("float", "onset on every faulty joint [s]", _ge0, used_by=_FAULTED),
    "fault.end": Param("float", "the fault clears at end [s]", _gt0,
                       used_by=_FAULTED, allow_inf=True),
    "fault.joints": Param("joints", "faulty joints (1-based)", used_by=_FAULTED),
    "fault.kappa": Param("float", "lost fraction of torque", _unit, used_by=("loe",)),
    "fault.rate": Param("float", "drift rate [N m/s]", used_by=("drift",)),
    "fault.limit": Param("float", "drift cap [N m]", _ge0, used_by=("drift",), allow_inf=True),
    "fault.period": Param("float", "pulse period [s]", _gt0, used_by=("intermittent",)),
    "fault.duty": Param("float", "pulse duty cycle", _unit, used_by=("intermittent",)),
    "payload.profile": Param("str", "payload schedule", choices=PAYLOAD_PROFILES),
    "payload.mass": Param("float", "constant payload [kg]", _ge0, used_by=("constant",)),
    "payload.start": Param("float", "ramp start mass [kg]", _ge0, used_by=("ramp",)),
    "payload.end": Param("float", "ramp end mass [kg]", _ge0, used_by=("ramp",)),
    "q0_offset_deg": Param("vector", "added to q(0) [deg]"),
    "dq0": Param("vector", "initial joint speed [rad/s]"),
    "noise.q": Param("float", "std of q measurement noise [rad]", _ge0),
    "noise.dq": Param("float", "std of dq measurement noise [rad/s]", _ge0),
    "seed": Param("int", "measurement-noise seed", _seed, used_if=_noisy,
                  used_when="runs with measurement noise, noise.q or noise.dq > 0"),
    "model.scale": Param("float", "the nominal model's link masses and inertias x this", _gt0,
                         used_by=MODEL_BASED),
    "model.armature_scale": Param("float", "the nominal model's joint armature x this", _ge0,
                                  used_by=MODEL_BASED),
}


def n_joints() -> int:
    """The number of joints of a campaign run: 3 (the PUMA's first three)."""
    return 3


def run_duration(params: dict, options: dict) -> float:
    """The run length [s] of row ``params``: ``options["duration"]`` (the spec's
    [options]), else the base scenario's."""
    return options.get("duration") or get_scenario(params.get("scenario", "test1")).duration


def sim_options(params: dict, options: dict) -> SimOptions:
    """SimOptions of row ``params``: the spec's [options] ``options`` plus the row's
    ``noise.q`` [rad], ``noise.dq`` [rad/s] (default 0) and ``seed`` (default 0)."""
    return SimOptions(**options, noise_q=params.get("noise.q", 0.0),
                      noise_dq=params.get("noise.dq", 0.0), seed=params.get("seed", 0))


def build_scenario(params: dict, duration: float) -> Scenario:
    """The scenario of row ``params``: the base (test1/test2) with its fault, payload and
    initial state replaced as the parameters say (absent parameters keep the base's);
    ``duration`` [s]: the run length, over which the "ramp" payload profile runs."""
    base = get_scenario(params.get("scenario", "test1"))
    q0 = base.q0 + np.radians(params.get("q0_offset_deg", 0.0))
    dq0 = base.dq0 + np.asarray(params.get("dq0", 0.0), float)
    return base.replace(fault=_fault(params, base), q0=q0, dq0=dq0,
                        payload=_payload(params, base, duration))


@functools.lru_cache(maxsize=4096)
def onsets_differ(scenario: str, kind: str, onset, joints) -> bool:
    """Whether the faulty joints of a row (base ``scenario``, ``fault.kind``, and
    ``fault.onset`` and ``fault.joints`` or None) start at different times, as Test 2's
    base fault does (2, 2, 3 s); cached, as every row's key asks."""
    if kind == "none":
        return False
    params = {"fault.kind": kind, "fault.onset": onset, "fault.joints": joints}
    try:
        fault = _fault({k: v for k, v in params.items() if v is not None},
                       get_scenario(scenario))
    except (ValueError, TypeError):  # a bad row: the spec's own checks say what is wrong
        return False
    finite = fault.onsets[np.isfinite(fault.onsets)]
    return finite.size > 1 and finite.min() != finite.max()


def _fault(p, base):
    kind = p.get("fault.kind", "additive")
    if kind == "none":
        return F.NoFault()
    onset = p.get("fault.onset", base.fault.onsets)
    joints = p.get("fault.joints")
    kw = {"n": base.n}
    if joints is not None:
        kw["joints"] = tuple(int(j) - 1 for j in joints.split(","))
    u0 = p.get("fault.scale", 1.0) * np.asarray(base.fault.U0)
    end = p.get("fault.end", np.inf)
    if kind == "additive":
        return F.Additive(U0=u0, onset=onset, end=end, **kw)
    if kind == "intermittent":
        return F.Intermittent(U0=u0, onset=onset, period=p.get("fault.period", 1.0),
                              duty=p.get("fault.duty", 0.5), end=end, **kw)
    if kind == "loe":
        return F.LossOfEffectiveness(kappa=p.get("fault.kappa", 0.5), onset=onset, end=end, **kw)
    if kind == "drift":
        return F.Drift(rate=p.get("fault.rate", 100.0), onset=onset,
                       limit=p.get("fault.limit", np.inf), end=end, **kw)
    return F.Stuck(onset=onset, end=end, **kw)


def _payload(p, base, duration):
    profile = p.get("payload.profile", "paper")
    if profile == "paper":
        return base.payload
    if profile == "none":
        return F.ConstantPayload(0.0)
    if profile == "constant":
        return F.ConstantPayload(p.get("payload.mass", 5.0))
    return F.RampPayload(p.get("payload.start", 10.0), p.get("payload.end", 2.0), 0.0, duration)


def gains_of(params: dict) -> dict:
    """{field: value} of the gains.<controller>.<field> entries of row ``params`` (lists
    as tuples)."""
    prefix = f"gains.{params['controller']}."
    return {k[len(prefix):]: tuple(v) if isinstance(v, list) else v
            for k, v in params.items() if k.startswith(prefix)}


def build_controller(params: dict, nominal_factory=None):
    """The controller of row ``params``: ``make_controller``'s defaults for it (for
    ``aft1bc`` the twin's own) with the row's gains replaced; model-based ones get
    ``nominal_factory()`` (None: a fresh nominal PUMA, ``robot.load_puma()``), made wrong
    by the row's ``model.scale`` and ``model.armature_scale`` if it has them
    (:func:`puma_ftc.robot.with_model_error`)."""
    name = params["controller"]
    nominal = None
    if REGISTRY[name][2]:  # model-based
        nominal = _nominal(nominal_factory)
        if "model.scale" in params or "model.armature_scale" in params:
            from .robot import with_model_error
            nominal = with_model_error(nominal, params.get("model.scale", 1.0),
                                       params.get("model.armature_scale", 1.0))
    return make_controller(name, nominal, gains_of(params))


def _nominal(factory):
    if factory is not None:
        return factory()
    from .robot import load_puma
    return load_puma()


def is_batched(controller_name: str) -> bool:
    """Whether controller ``controller_name`` runs in the batched loop (:data:`BATCHED`)."""
    return controller_name in BATCHED
