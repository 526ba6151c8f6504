"""Controllers, all speaking the :class:`base.Controller` protocol.

``make_controller(name, nominal)`` builds one by name with its default gains; model-based
controllers get ``nominal`` (a :class:`puma_ftc.robot.Robot` without payload or fault).
"""

from __future__ import annotations

from .aft2bc import AFT2BC, AFT2BCGains, type1_twin
from .backstepping import Backstepping, BacksteppingGains
from .base import Controller
from .computed_torque import ComputedTorque, ComputedTorqueGains
from .pid import PID, PIDGains
from .smc import BoundaryLayerSMC, BoundaryLayerSMCGains
from .terminal_sm import (AdaptiveSecondOrderFNTSM, AdaptiveSecondOrderFNTSMGains,
                          FastTerminalSMC, FastTerminalSMCGains)

CONTROLLERS = {
    "aft2bc": lambda nominal: AFT2BC(),
    "aft1bc": lambda nominal: type1_twin(),
    "pid": lambda nominal: PID(),
    "ctc": lambda nominal: ComputedTorque(nominal),
    "backstepping": lambda nominal: Backstepping(nominal),
    "smc": lambda nominal: BoundaryLayerSMC(nominal),
    "rfntsm": lambda nominal: FastTerminalSMC(nominal),
    "asofntsm": lambda nominal: AdaptiveSecondOrderFNTSM(nominal),
}


def make_controller(name: str, nominal=None) -> Controller:
    """The controller called ``name`` (a key of ``CONTROLLERS``) with its default gains.

    ``nominal`` is the :class:`puma_ftc.robot.Robot` the model-based controllers (``ctc``,
    ``backstepping``, ``smc``, ``rfntsm``, ``asofntsm``) copy as their model; the model-free
    ones (``aft2bc``, ``aft1bc``, ``pid``) ignore it, so None (default) only suits those
    (TypeError naming the controller otherwise). ValueError for an unknown ``name``.
    """
    try:
        factory = CONTROLLERS[name]
    except KeyError:
        raise ValueError(f"unknown controller {name!r}; known: {', '.join(CONTROLLERS)}") from None
    return factory(nominal)


__all__ = ["Controller", "AFT2BC", "AFT2BCGains", "type1_twin", "PID", "PIDGains", "ComputedTorque", "ComputedTorqueGains",
           "Backstepping", "BacksteppingGains", "BoundaryLayerSMC", "BoundaryLayerSMCGains",
           "FastTerminalSMC", "FastTerminalSMCGains", "AdaptiveSecondOrderFNTSM",
           "AdaptiveSecondOrderFNTSMGains", "CONTROLLERS", "make_controller"]
