"""Controllers, all speaking the :class:`base.Controller` protocol.

``make_controller(name, nominal, gains)`` builds one by name with its default gains
(:data:`DEFAULT_GAINS`, from ``benchmarks/tune_controllers.py``), optionally some of them
replaced; model-based controllers get ``nominal`` (a :class:`puma_ftc.robot.Robot` without
payload or fault). :data:`REGISTRY` is the one table behind it, the campaigns and
``robots.make_controller``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields, replace

from .aft2bc import AFT1BC_GAINS, AFT2BC, AFT2BCGains, type1_twin
from .backstepping import Backstepping, BacksteppingGains
from .base import Controller, NominalModelController
from .computed_torque import ComputedTorque, ComputedTorqueGains
from .pid import PID, PIDGains
from .smc import BoundaryLayerSMC, BoundaryLayerSMCGains
from .terminal_sm import (AdaptiveSecondOrderFNTSM, AdaptiveSecondOrderFNTSMGains,
                          FastTerminalSMC, FastTerminalSMCGains)

#: name -> (build(nominal, gains), default gains, model-based: needs the nominal robot)
REGISTRY = {
    "aft2bc": (lambda nominal, g: AFT2BC(g), AFT2BCGains(), False),
    "aft1bc": (lambda nominal, g: type1_twin(g), AFT1BC_GAINS, False),
    "pid": (lambda nominal, g: PID(g), PIDGains(), False),
    "ctc": (lambda nominal, g: ComputedTorque(nominal, g), ComputedTorqueGains(), True),
    "backstepping": (lambda nominal, g: Backstepping(nominal, g), BacksteppingGains(), True),
    "smc": (lambda nominal, g: BoundaryLayerSMC(nominal, g), BoundaryLayerSMCGains(), True),
    "rfntsm": (lambda nominal, g: FastTerminalSMC(nominal, g), FastTerminalSMCGains(), True),
    "asofntsm": (lambda nominal, g: AdaptiveSecondOrderFNTSM(nominal, g),
                 AdaptiveSecondOrderFNTSMGains(), True),
}
#: The registered controller names -> their default gains (the tuning protocol's).
DEFAULT_GAINS = {name: entry[1] for name, entry in REGISTRY.items()}
#: The registered names (iteration order is the comparison's column order).
CONTROLLERS = tuple(REGISTRY)


def controller_gains(name: str, gains=None, base=None):
    """The gains ``make_controller(name, gains=gains)`` uses: ``base`` (a gains object of
    ``name``'s class; default :data:`DEFAULT_GAINS` of ``name``) with the fields of the
    mapping ``gains`` replaced (None: ``base`` itself), or ``gains`` itself if it is a
    gains object of that class. ValueError for an unknown ``name`` or field, gains of
    another kind, or a value the gains class refuses; TypeError for a ``base`` of another
    class."""
    if name not in REGISTRY:
        raise ValueError(f"unknown controller {name!r}; known: {', '.join(REGISTRY)}")
    kind = type(DEFAULT_GAINS[name])
    default = DEFAULT_GAINS[name] if base is None else base
    if type(default) is not kind:
        raise TypeError(f"base must be a {kind.__name__} for {name!r}, got {type(base).__name__}")
    if isinstance(gains, kind):  # a whole gains object: as it is
        return gains
    if gains is not None and not isinstance(gains, Mapping):
        raise ValueError(f"gains for {name!r} must be a mapping of gain fields (e.g. "
                         f"{{'{fields(kind)[0].name}': ...}}) or a {kind.__name__}, got "
                         f"{type(gains).__name__}")
    if not gains:
        return default
    known = [f.name for f in fields(default)]
    unknown = [k for k in gains if k not in known]
    if unknown:
        raise ValueError(f"unknown gain(s) {unknown} for controller {name!r}; known: "
                         f"{', '.join(known)}")
    return replace(default, **{k: tuple(v) if isinstance(v, list) else v
                               for k, v in gains.items()})


def make_controller(name: str, nominal=None, gains=None) -> Controller:
    """The controller called ``name`` (one of :data:`CONTROLLERS`).

    ``nominal`` is the :class:`puma_ftc.robot.Robot` the model-based controllers (``ctc``,
    ``backstepping``, ``smc``, ``rfntsm``, ``asofntsm``) copy as their model; the model-free
    ones (``aft2bc``, ``aft1bc``, ``pid``) ignore it, so None (default) only suits those
    (TypeError naming the controller otherwise). ``gains``: a mapping of gain fields to
    override in the defaults (:func:`controller_gains`; lists become per-joint tuples), or
    a whole gains object of the controller's class (``ComputedTorqueGains(kp=400.0)``).
    ValueError for an unknown ``name`` or gain.
    """
    gains = controller_gains(name, gains)
    return REGISTRY[name][0](nominal, gains)


__all__ = ["Controller", "NominalModelController", "AFT2BC", "AFT2BCGains", "AFT1BC_GAINS", "type1_twin", "PID",
           "PIDGains", "ComputedTorque", "ComputedTorqueGains", "Backstepping",
           "BacksteppingGains", "BoundaryLayerSMC", "BoundaryLayerSMCGains", "FastTerminalSMC",
           "FastTerminalSMCGains", "AdaptiveSecondOrderFNTSM", "AdaptiveSecondOrderFNTSMGains",
           "REGISTRY", "DEFAULT_GAINS", "CONTROLLERS", "controller_gains", "make_controller"]
