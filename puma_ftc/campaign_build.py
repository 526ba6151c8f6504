"""From one campaign row (a dict of parameters) to the objects of a run: the
:class:`Scenario` and the :class:`SimOptions` (its controller:
:mod:`puma_ftc.campaign_controllers`).

The same functions build a row for validation (before anything runs), in the executor, and
in tests that check a row against ``simulate``; the meaning of each parameter is here.
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass

import numpy as np

from . import faults as F
from .campaign_faults import KIND_OF, fault_of, rebuilt_fault  # noqa: F401 (KIND_OF: here too)
from .controllers import CONTROLLERS, REGISTRY
from .robots import PRESETS
from .scenarios import Scenario, get_scenario
from .simulate import SimOptions

#: The PUMA's own scenarios (the paper's Test 1 and Test 2), then the shapes every robot
#: has (:func:`puma_ftc.generic_scenarios.scenario_for`: Test 1's and Test 2's, sized to
#: the robot).
PUMA_BASES = ("test1", "test2")
GENERIC_BASES = ("sinusoid", "cycloid")  # generic_scenarios.KINDS, by the same names
SCENARIO_BASES = (*PUMA_BASES, *GENERIC_BASES)
#: The robot of a row that sets none. A spec that never sets ``robot`` keeps it out of its
#: rows, so their keys and columns are those from before the parameter existed; writing
#: robot = "puma" runs the same numbers under other keys, with a robot column.
DEFAULT_ROBOT = "puma"
#: "additive" is the base scenario's fault (Eq. (5)) with U0 scaled by fault.scale.
FAULT_KINDS = ("additive", "none", "loe", "drift", "intermittent", "stuck")
#: "paper" is the base scenario's schedule (10 -> 2 kg over its nominal duration).
PAYLOAD_PROFILES = ("paper", "none", "constant", "ramp")

@dataclass(frozen=True)
class Param:
    """One run parameter. ``kind``: "float", "int", "str", "vector" (one number per joint)
    or "joints" (1-based joint numbers); ``doc``: what it means, with its unit; ``check``: a
    function of the value returning an error message or None (None: no check); ``choices``:
    the values a "str" may take; ``used_by``: the fault kinds / payload profiles that read
    it (empty: every run); ``allow_inf``: whether an infinite float is accepted;
    ``used_if``: a function of the row (its params) telling whether it reads the parameter
    at all (None: always, within ``used_by``), and ``used_when`` says which rows those are;
    ``hint``: added to the message for a "str" that is none of its choices."""

    kind: str
    doc: str
    check: object = None
    choices: tuple = ()
    used_by: tuple = ()
    allow_inf: bool = False
    used_if: object = None
    used_when: str = ""
    hint: str = ""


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
#: The controllers given a nominal model (on the PUMA, the only ones the model.* parameters
#: reach).
MODEL_BASED = tuple(name for name, (_, _, model_based) in REGISTRY.items() if model_based)
_MODEL_ROWS = (f"the rows of {', '.join(MODEL_BASED)}; on another robot than the PUMA, "
               "those of every controller with a gain rule (it sizes the gains from the "
               "nominal model); and those of a NominalModelController class of [controllers]")
_ARMATURE_ROWS = (f"the rows that read the model (those of {', '.join(MODEL_BASED)}; on "
                  "another robot, every row) on a robot whose model has armature: the PUMA, "
                  "not the other presets")


def _reads_model(params):
    """Whether row ``params`` reads the model.* parameters: a model-based controller's, or
    any row on another robot than the PUMA (its gains come from the nominal model)."""
    return params["controller"] in MODEL_BASED or robot_of(params) != DEFAULT_ROBOT


def _reads_armature(params):
    """Whether row ``params`` reads model.armature_scale: as :func:`_reads_model`, on a robot
    whose model has armature (x 0 or x 5 of none is none)."""
    return _reads_model(params) and has_armature(robot_of(params))


def has_armature(robot: str) -> bool:
    """Whether preset ``robot``'s model has joint armature (the PUMA's motors; the
    example-robot-data presets have none)."""
    return robot == DEFAULT_ROBOT or bool(np.any(_robot(robot).model.armature != 0))

PARAMS = {
    "robot": Param("str", "robot preset (robots.PRESETS)", choices=tuple(PRESETS)),
    "scenario": Param("str", "base scenario", choices=tuple(SCENARIO_BASES),
                      hint=", or a scenario of your own named in [scenarios]"),
    "controller": Param("str", "controller name", choices=tuple(CONTROLLERS),
                        hint=", or a controller of your own named in [controllers]"),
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
    "dq0": Param("vector", "added to q̇(0) [rad/s]"),
    "noise.q": Param("float", "std of q measurement noise [rad]", _ge0),
    "noise.dq": Param("float", "std of dq measurement noise [rad/s]", _ge0),
    "seed": Param("int", "measurement-noise seed", _seed, used_if=_noisy,
                  used_when="runs with measurement noise, noise.q or noise.dq > 0"),
    "model.scale": Param("float", "the nominal model's link masses and inertias x this", _gt0,
                         used_if=_reads_model, used_when=_MODEL_ROWS),
    "model.armature_scale": Param("float", "the nominal model's joint armature x this", _ge0,
                                  used_if=_reads_armature, used_when=_ARMATURE_ROWS),
}


def n_joints(robot: str = DEFAULT_ROBOT) -> int:
    """The number of joints of a campaign run on preset ``robot``: 3 on the PUMA (its
    first three), the preset's joints on another."""
    return 3 if robot == DEFAULT_ROBOT else _robot(robot).nv


def robot_of(params: dict) -> str:
    """The robot preset of row ``params`` (:data:`DEFAULT_ROBOT` if it sets none)."""
    return params.get("robot", DEFAULT_ROBOT)


def load_robot(name: str):
    """A fresh copy of preset ``name`` (a plant, a controller's nominal model, a robot to
    size a scenario on: :func:`generic_scenarios.scenario_for` sets its payload while it
    sizes the fault)."""
    from .robots import load
    return load(name)


#: The preset, loaded once per process and never changed: its joint count, armature and
#: the gain rule's sizes (suggested_gains reads the model only).
_robot = functools.lru_cache(maxsize=None)(load_robot)


def default_scenario(robot: str) -> str:
    """The base scenario of a row of ``robot`` that names none: the PUMA's Test 1, another
    robot's sinusoid (Test 1's shape)."""
    return PUMA_BASES[0] if robot == DEFAULT_ROBOT else "sinusoid"


def scenario_of(params: dict, scenarios=None):
    """The base scenario row ``params`` names: a built-in's name, or the entry of
    ``scenarios`` (the spec's [scenarios], {name: :class:`campaign_own.OwnScenario`}) of
    that name."""
    name = params.get("scenario", default_scenario(robot_of(params)))
    return (scenarios or {}).get(name, name)


def args_of(params: dict) -> str:
    """The keyword arguments row ``params`` gives its scenario of one's own (its
    ``args.<scenario>.<name>`` parameters, from the spec's [args.<scenario>]), as JSON with
    sorted keys ("{}": none)."""
    prefix = f"args.{params.get('scenario')}."
    return json.dumps({k[len(prefix):]: v for k, v in params.items() if k.startswith(prefix)},
                      sort_keys=True)


def base_scenario(params: dict, scenarios=None) -> Scenario:
    """The base scenario of row ``params``: the PUMA's ``test1``/``test2``
    (:func:`scenarios.get_scenario`), or the ``sinusoid``/``cycloid`` of
    :func:`generic_scenarios.scenario_for` on the row's robot with its defaults (10 s, the
    fault and the payload ramp sized to the robot), as ``generic_scenarios.get`` builds
    them, or a scenario of one's own of ``scenarios`` called with the row's [args]
    (:func:`campaign_own_scenarios.own_base`; not a copy: :func:`build_scenario` copies
    it). ValueError for test1/test2 on another robot, and for a scenario of one's own with
    another number of joints than the robot, or whose meta names another robot."""
    return _base(robot_of(params), scenario_of(params, scenarios), args_of(params))


@functools.lru_cache(maxsize=256)
def _base(robot: str, name, args: str = "{}") -> Scenario:
    if not isinstance(name, str):  # an entry of [scenarios], called with ``args``
        from .campaign_own_scenarios import own_base
        return _fits(own_base(name, args), name, robot)
    if name in PUMA_BASES:
        if robot != DEFAULT_ROBOT:
            raise ValueError(f"scenario {name!r} is the PUMA's; on {robot} use "
                             f"{' or '.join(GENERIC_BASES)} (Test 1's or Test 2's shape, "
                             "sized to the robot)")
        return get_scenario(name)
    from .generic_scenarios import scenario_for
    return scenario_for(load_robot(robot), name, name=f"{robot}-{name}")


def _fits(scenario: Scenario, own, robot: str) -> Scenario:
    """``scenario`` (of the [scenarios] entry ``own``) if it fits preset ``robot``: as many
    joints, and no other robot in its meta; else ValueError naming the entry."""
    from .scenarios import PUMA_NAME

    named = scenario.meta.get("robot")
    robot_name = PUMA_NAME if robot == DEFAULT_ROBOT else _robot(robot).name
    if scenario.n != n_joints(robot):
        raise ValueError(f"[scenarios] {own.name} ({own.source}) has {scenario.n} joints; "
                         f"robot {robot} has {n_joints(robot)}")
    if named is not None and named not in (robot_name, robot):  # its name or the preset's
        raise ValueError(f"[scenarios] {own.name} ({own.source}): its meta names robot "
                         f"{named!r}, and the row runs on {robot} ({robot_name!r})")
    return scenario


def run_duration(params: dict, options: dict, scenarios=None) -> float:
    """The run length [s] of row ``params``: ``options["duration"]`` (the spec's
    [options]), else the base scenario's (``scenarios``: the spec's [scenarios])."""
    return options.get("duration") or base_scenario(params, scenarios).duration


def sim_options(params: dict, options: dict) -> SimOptions:
    """SimOptions of row ``params``: the spec's [options] ``options`` plus the row's
    ``noise.q`` [rad], ``noise.dq`` [rad/s] (default 0) and ``seed`` (default 0)."""
    return SimOptions(**options, noise_q=params.get("noise.q", 0.0),
                      noise_dq=params.get("noise.dq", 0.0), seed=params.get("seed", 0))


def build_scenario(params: dict, duration: float, scenarios=None) -> Scenario:
    """The scenario of row ``params``: the base (:func:`base_scenario`, ``scenarios``: the
    spec's [scenarios]) with its fault, payload and initial state replaced as the
    parameters say (absent parameters keep the base's; the defaults of a drift and of a
    constant or ramp payload are the PUMA's on the PUMA, sized to the robot on another);
    ``duration`` [s]: the run length, over which the "ramp" payload profile runs.

    A scenario of one's own is deep-copied for each row (its fault and payload may hold
    state). Its fault is kept as it is unless the row sets a ``fault.*`` parameter; then
    the fault is built as for a built-in base, from the base fault's onsets, end and (for
    the kinds that scale it) U0, and a ValueError says what the base fault lacks."""
    base = base_scenario(params, scenarios)
    own = not isinstance(scenario_of(params, scenarios), str)
    if own:
        import copy
        base = copy.deepcopy(base)
    q0 = base.q0 + np.radians(params.get("q0_offset_deg", 0.0))
    dq0 = base.dq0 + np.asarray(params.get("dq0", 0.0), float)
    return base.replace(fault=fault_of(params, base, own), q0=q0, dq0=dq0,
                        payload=_payload(params, base, duration, own))


def row_fault(params: dict, scenarios=None):
    """The fault of row ``params`` (``scenarios``: the spec's [scenarios]) as
    :func:`build_scenario` builds it, without copying the base scenario (not to be run: a
    scenario of one's own gives its own fault object here, for planning to read its
    kind)."""
    own = not isinstance(scenario_of(params, scenarios), str)
    return fault_of(params, base_scenario(params, scenarios), own)


@functools.lru_cache(maxsize=4096)
def onsets_differ(scenario: str, kind: str, onset, joints, robot: str = DEFAULT_ROBOT) -> bool:
    """Whether the faulty joints of a row (base ``scenario``, ``fault.kind``, and
    ``fault.onset`` and ``fault.joints`` or None, on ``robot``) start at different times,
    as Test 2's base fault does (2, 2, 3 s); cached, as every row's key asks."""
    if kind == "none":
        return False
    params = {"fault.kind": kind, "fault.onset": onset, "fault.joints": joints}
    try:
        fault = rebuilt_fault({k: v for k, v in params.items() if v is not None},
                              _base(robot, scenario))
    except (ValueError, TypeError):  # a bad row: the spec's own checks say what is wrong
        return False
    finite = fault.onsets[np.isfinite(fault.onsets)]
    return finite.size > 1 and finite.min() != finite.max()


def fault_kind(params: dict, scenarios=None):
    """The fault kind of row ``params``: its ``fault.kind``; else, under a scenario of one's
    own of ``scenarios``, the kind of that scenario's fault (:data:`KIND_OF`; None for a
    fault of none of those classes: a CallableFault, a Compose, one's own), else
    "additive" (a built-in base's Eq. (5) fault)."""
    if "fault.kind" in params or isinstance(scenario_of(params, scenarios), str):
        return params.get("fault.kind", "additive")
    return KIND_OF.get(type(base_scenario(params, scenarios).fault))


def _payload(p, base, duration, own=False):
    profile = p.get("payload.profile", "paper")
    if profile == "paper":
        return base.payload
    if profile == "none":
        return F.ConstantPayload(0.0)
    # the paper's 10 kg, or the same share of another robot's moving mass (its base ramp's;
    # under a scenario of one's own, that of the robot's sinusoid)
    robot = robot_of(p)
    m_hi = 10.0 if robot == DEFAULT_ROBOT else (
        _base(robot, GENERIC_BASES[0]) if own else base).meta["payload_max"]
    if profile == "constant":
        return F.ConstantPayload(p.get("payload.mass", m_hi / 2))
    return F.RampPayload(p.get("payload.start", m_hi), p.get("payload.end", m_hi / 5), 0.0,
                         duration)


_MOVED = ("BATCHED", "build_controller", "fresh_robot", "gains_of", "is_batched", "rule_gains")


def __getattr__(name):
    """A row's controller (:data:`_MOVED`), which moved to :mod:`puma_ftc.campaign_controllers`
    (importing it here at the top would be a cycle), still importable from here."""
    if name in _MOVED:
        from . import campaign_controllers
        return getattr(campaign_controllers, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
