"""Plant backends for the simulation loop: forward dynamics with the current payload.

:class:`PinocchioPlant` (the default) runs ``pinocchio.aba`` on a :class:`robot.Robot`
with the payload as a point mass at the tool frame. :class:`ClosedFormPlant` runs the
numpy closed form of Appendix A (Eq. (3)/(4), typos as chosen by its ``Errata``), so a
user can run exactly the paper's model. Both take the torque the actuators *apply*.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .closed_form import CORRECTED, ClosedForm, Errata, _trig, check_mass
from .robot import Robot


class PinocchioPlant:
    """Forward dynamics by ABA on ``robot`` (any Pinocchio model with nq == nv)."""

    name = "pinocchio"

    def __init__(self, robot: Robot):
        if robot.nq != robot.nv:
            raise ValueError("the simulator integrates q with q̇ directly and needs nq == nv "
                             f"(revolute or prismatic joints); this model has nq={robot.nq}, "
                             f"nv={robot.nv}")
        self.robot = robot
        self.nv = robot.nv
        model, data = robot.model, robot.data
        self.acceleration = lambda q, v, tau: pin.aba(model, data, q, v, tau)

    @property
    def payload(self) -> float:
        """The payload mass currently on the robot, kg."""
        return self.robot.payload

    def set_payload(self, m0: float) -> None:
        """Put ``m0`` kg at the tool frame of the robot (:meth:`robot.Robot.set_payload`)."""
        self.robot.set_payload(m0)


class ClosedFormPlant:
    """Forward dynamics by the closed form of Appendix A (3 joints only).

    Runs ``closed_form`` (a :class:`closed_form.ClosedForm`) if given, else
    ``ClosedForm(errata=errata)`` with the paper's parameters (``errata`` default
    ``CORRECTED``); giving both is a ValueError (the closed form carries its own errata).
    """

    name = "closed-form"
    robot_name = "puma560_3dof"  # what a trace records as its robot
    nv = 3

    def __init__(self, errata: Errata | None = None, closed_form: ClosedForm | None = None):
        if closed_form is not None and errata is not None:
            raise ValueError("give errata or closed_form, not both: closed_form has its errata")
        self.cf = closed_form or ClosedForm(errata=CORRECTED if errata is None else errata)
        self.payload = 0.0

    def meta(self) -> dict:
        """The closed form's errata and parameters, for the trace (``ClosedForm.meta``)."""
        return self.cf.meta()

    def set_payload(self, m0: float) -> None:
        """Use payload mass ``m0`` [kg] from now on; ValueError if it is negative, NaN or
        inf (as :meth:`robot.Robot.set_payload`)."""
        m = float(m0)
        if not 0.0 <= m < np.inf:  # a scalar test: this runs every control step
            check_mass(m)
        self.payload = m

    def acceleration(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q̈ [rad/s²] of Eq. (3)/(4) at ``q`` [rad], ``v`` = q̇ [rad/s] under the applied
        torque ``tau`` [N·m], with the current payload.

        Unchecked, as Pinocchio's ABA is (``ClosedForm.forward_dynamics`` checks its
        arguments): a state that turns non-finite inside an RK4 step gives a non-finite q̈,
        which :func:`~puma_ftc.simulate.simulate` reports as :class:`SimulationDiverged`
        like on the Pinocchio plant, not as a ValueError."""
        return self.cf._forward(_trig(np.asarray(q, float)), np.asarray(v, float),
                                np.asarray(tau, float), np.asarray(self.payload))


def _is_the_paper_puma(robot) -> bool:
    """Whether ``robot``'s inverse dynamics (its payload included) equal the corrected
    closed form's at one generic state (they agree to ~1e-12 for ``load_puma()``)."""
    q, dq, ddq = np.array([0.3, -0.5, 0.7]), np.array([0.4, -0.2, 0.9]), np.array([1.0, 2.0, -1.5])
    try:
        mine = robot.inverse_dynamics(q, dq, ddq)
    except (AttributeError, TypeError, ValueError):  # not a Robot of three joints
        return False
    paper = ClosedForm().inverse_dynamics(q, dq, ddq, robot.payload)
    return bool(np.allclose(mine, paper, rtol=1e-8, atol=1e-8))


def make_plant(kind: str, robot: Robot | None = None):
    """The plant of ``kind``: ``"pinocchio"`` (a :class:`PinocchioPlant` on ``robot``,
    required) or ``"closed-form"`` (a corrected :class:`ClosedFormPlant`: the PUMA of
    Appendix A, so ``robot`` must be None or the PUMA). Raises ValueError for any other
    ``kind``, or a closed form asked for another robot."""
    if kind == "pinocchio":
        if robot is None:
            raise ValueError("the pinocchio plant needs a robot")
        return PinocchioPlant(robot)
    if kind == "closed-form":
        name = getattr(robot, "name", "puma560_3dof")
        if robot is not None and name != "puma560_3dof":
            raise ValueError(f"the closed-form plant is the PUMA's (Appendix A), not robot "
                             f"{name!r}'s: use the pinocchio plant")
        if robot is not None and not _is_the_paper_puma(robot):  # it would be ignored
            raise ValueError("the closed-form plant is the paper's PUMA (Appendix A); this "
                             "robot's dynamics differ from it (a model error, another "
                             "armature?): use the pinocchio plant")
        return ClosedFormPlant()
    raise ValueError(f"unknown plant {kind!r}; known: pinocchio, closed-form")
