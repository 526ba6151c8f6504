"""Scenarios that scale to any robot: Test 1 and Test 2 generalised to n joints.

:func:`scenario_for` builds, for a :class:`robots.LoadedRobot` (or any
:class:`robot.Robot` and a home configuration):

* ``kind="sinusoid"`` (Test 1's shape): q_d,j = home_j + A cos(ω t + φ_j) with
  φ_j = 0, π/2, 0, π/2, ... (Eq. (50)'s phases); default A = 0.5 rad, ω = 2π/duration
  (one period per run; Test 1's 0.509 rad/s over 25 s is 2 periods), duration 10 s,
  fault onset at 0.48·duration (Test 1's 12 of 25 s).
* ``kind="cycloid"`` (Test 2's shape): Eq. (51) from home to home + A·s_j, with
  s_j = +1 for every joint but the last, −1 for the last (Test 2's +90°, +90°, −90°);
  t_f = duration/2, default duration 10 s; onsets 0.4·t_f on every joint but the last,
  0.6·t_f on the last (Test 2's 2, 2, 3 s of t_f = 5 s).

The run starts on the reference (q(0) = q_d(0), q̇(0) = q̇_d(0)) unless ``initial_error``
[rad] is given. The payload (at the tool frame) ramps linearly from
m_hi = ``payload_fraction`` × (moving mass of the model) down to m_hi/5 over the run
(Fig. 3's 10 → 2 kg); the default 0.25 gives 9.9 kg on the PUMA (39.4 kg of links),
4.2 kg on the reduced UR5 (its rated payload is 5 kg), 0.15 kg on the double pendulum.
The fault is per joint, sized by ``fault_size`` × a torque scale: ``fault_basis="gravity"``
(default) is the largest |G_j| along the reference with m_hi on the tool
(:func:`robots.gravity_scale`, joints without gravity raised to 1/4 of the largest);
``"effort"`` is the URDF's effort limit. ``fault_size`` = 1 (default) makes the additive
fault as large as the gravity load it hides behind (Test 1's faults are 2-6× the PUMA's).
The fault is sized with m_hi on the tool even when ``payload=False``, so the variants of a
scenario share one fault.

:data:`REGISTRY` names preset × kind × (fault, payload) combinations, e.g. ``"ur5-3dof"``,
``"ur5-3dof-cycloid"``, ``"double_pendulum-nofault"``; :func:`setup` turns a name into a
plant, a controller with :func:`robots.suggested_gains`, and the scenario.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from . import faults, robots
from .gains import reference_configurations
from .reference import Cycloid, Sinusoid
from .scenarios import Scenario, _check_duration

KINDS = ("sinusoid", "cycloid")
FAULT_KINDS = ("additive", "loe", "drift")


def scenario_for(robot, kind: str = "sinusoid", fault=True, payload=True, home=None,
                 amplitude=0.5, duration: float = 10.0, omega: float | None = None,
                 payload_fraction: float = 0.25, fault_size: float = 1.0,
                 fault_basis: str = "gravity", initial_error=0.0, name: str | None = None
                 ) -> Scenario:
    """A Test 1 (``"sinusoid"``) or Test 2 (``"cycloid"``) shaped scenario for ``robot``.

    Parameters
    ----------
    robot : robots.LoadedRobot or robot.Robot -- sizes the scenario (left unchanged).
    kind : ``"sinusoid"`` or ``"cycloid"`` (see module docstring).
    fault : bool, ``"additive"``, ``"loe"``, ``"drift"`` or a fault object -- True means
        additive (Eq. (5)); ``"loe"`` loses ``min(0.5, fault_size / 2)`` of the torque;
        ``"drift"`` ramps a bias to the additive size over 1 s; False: no fault.
    payload : bool or a payload schedule -- True: the ramp m_hi → m_hi/5; False: none.
    home : array (n,), optional -- centre / start of the motion [rad]; default
        ``robot.home``.
    amplitude : float or array (n,) -- A [rad]: sinusoid amplitude, cycloid stroke.
    duration : float -- run length [s].
    omega : float, optional -- sinusoid frequency [rad/s]; default 2π/duration (a cycloid,
        which moves in duration/2, takes none: ValueError).
    payload_fraction : float -- m_hi as a fraction of the model's moving mass.
    fault_size : float -- fault as a multiple of the torque scale of ``fault_basis``.
    fault_basis : ``"gravity"`` or ``"effort"``.
    initial_error : float or array (n,) -- q(0) − q_d(0) [rad].
    name : str, optional -- the scenario's name; default ``<robot>-<kind>``.
    """
    if kind not in KINDS:
        raise ValueError(f"unknown kind {kind!r}; known: {', '.join(KINDS)}")
    if kind == "cycloid" and omega is not None:  # it was ignored
        raise ValueError("omega is a sinusoid's frequency; a cycloid has none (its move takes "
                         "half the duration)")
    _check_duration(duration)
    n = robot.nv
    home = np.asarray(getattr(robot, "home", None) if home is None else home, dtype=float)
    if home.shape != (n,):
        raise ValueError(f"home must have {n} entries, got {home!r}")
    A = np.broadcast_to(np.asarray(amplitude, dtype=float), (n,))
    if kind == "sinusoid":
        w = 2 * np.pi / duration if omega is None else float(omega)
        ref = Sinusoid(offset=home, amplitude=A, omega=w, phase=(np.arange(n) % 2) * np.pi / 2)
        onset = np.full(n, round(0.48 * duration, 9))  # 0.4 * 1.5 = 0.6000000000000001: a
        # fault of an onset meant to fall on a sample would start a sample late
        meta = {"omega": w}
    else:
        tf = duration / 2
        ref = Cycloid(home, home + A * np.where(np.arange(n) < n - 1, 1.0, -1.0), tf)
        onset = np.where(np.arange(n) < n - 1, round(0.4 * tf, 9), round(0.6 * tf, 9))
        meta = {"tf": tf}
    t = np.linspace(0.0, duration, 201)
    q_path = ref.evaluate(t)[0]
    _check_limits(robot, q_path)
    m_hi = payload_fraction * robot.moving_mass  # not a payload already on the robot
    schedule = _payload(payload, m_hi, duration)
    fault_obj = _fault(fault, robot, q_path, m_hi, onset, fault_size, fault_basis)
    q0, dq0, _ = ref.sample(0.0)
    label = name or f"{robot.name}-{kind}"
    if hasattr(robot, "load_args"):  # how to load it again: compare runs on that robot
        meta["robot_load"] = robot_signature(robot)
    meta.update(robot=robot.name, home=home.tolist(), amplitude=A.tolist(),
                payload_max=float(m_hi) if payload is True else None,
                fault_U0=np.asarray(fault_obj.U0).tolist() if hasattr(fault_obj, "U0") else None)
    return Scenario(name=label, reference=ref, payload=schedule, fault=fault_obj,
                    q0=q0 + initial_error, dq0=dq0, duration=duration, meta=meta,
                    description=f"{kind} around home on {robot.name} ({_motion(kind, meta)}), "
                                f"{_what_fault(fault)}, {_what_payload(payload)}")


def _motion(kind: str, meta: dict) -> str:
    return f"ω = {meta['omega']:.4g} rad/s" if kind == "sinusoid" else f"t_f = {meta['tf']:g} s"


def _what_fault(fault) -> str:
    """The fault of :func:`scenario_for` as its description says it."""
    if fault is True or fault is False:
        return "additive faults" if fault else "no fault"
    return f"{fault} faults" if isinstance(fault, str) else f"fault {type(fault).__name__}"


def _what_payload(payload) -> str:
    if payload is True or payload is False:
        return "payload ramp m_hi → m_hi/5" if payload else "no payload"
    return f"payload {type(payload).__name__}"


scenario_for.__test__ = False


def robot_signature(robot) -> dict:
    """The keyword arguments of :func:`robots.load` that load ``robot`` (a
    :class:`robots.LoadedRobot`) again: :meth:`~robots.LoadedRobot.load_args` and its
    armature; :func:`scenario_for` records them as ``meta["robot_load"]``."""
    return {**robot.load_args(), "armature": robot.model.armature.tolist()}


def torque_scale(robot, q_path, m_hi: float, basis: str = "gravity") -> np.ndarray:
    """Per-joint torque size [N m] of ``robot`` for ``basis``: the largest |G_j| over the
    configurations ``q_path`` ((nq,) or (k, nq)) with ``m_hi`` kg on the tool, each joint
    raised to at least 1/4 of the largest joint's (``"gravity"``, the default;
    :func:`robots.gravity_scale`; the robot's payload is restored after), or the model's effort limits (``"effort"``; ``q_path`` and ``m_hi``
    unused). Raises ValueError for another ``basis`` or effort limits that are not all
    finite and positive."""
    if basis == "effort":
        effort = np.asarray(robot.model.effortLimit, dtype=float)
        if not np.all(np.isfinite(effort) & (effort > 0)):
            raise ValueError(f"{robot.name} has no usable effort limits ({effort}); "
                             "use fault_basis='gravity'")
        return effort
    if basis != "gravity":
        raise ValueError(f"unknown fault_basis {basis!r}; known: gravity, effort")
    before = robot.payload
    robot.set_payload(m_hi)
    try:
        return robots.gravity_scale(robot, q_path)
    finally:
        robot.set_payload(before)


def _fault(fault, robot, q_path, m_hi, onset, size, basis):
    if fault is False or fault is None:
        return faults.NoFault()
    if not isinstance(fault, (bool, str)):
        return fault
    kind = "additive" if fault is True else fault
    if kind not in FAULT_KINDS:
        raise ValueError(f"unknown fault {fault!r}; known: {', '.join(FAULT_KINDS)}")
    U0 = size * torque_scale(robot, q_path, m_hi, basis)
    if kind == "additive":
        return faults.Additive(U0=U0, onset=onset, n=robot.nv)  # n: a 1-joint U0 is ambiguous
    if kind == "loe":
        return faults.LossOfEffectiveness(kappa=min(0.5, size / 2), onset=onset, n=robot.nv)
    return faults.Drift(rate=U0, onset=onset, limit=U0, n=robot.nv)


def _payload(payload, m_hi, duration):
    if payload is True:
        return faults.RampPayload(m_hi, m_hi / 5, 0.0, duration)
    if payload is False or payload is None:
        return faults.ConstantPayload(0.0)
    return payload


def _check_limits(robot, q_path) -> None:
    lo = np.asarray(robot.model.lowerPositionLimit)
    hi = np.asarray(robot.model.upperPositionLimit)
    meaningful = hi > lo  # some URDFs (the double pendulum) write lower = upper = 0
    out = meaningful & ((q_path.min(0) < lo) | (q_path.max(0) > hi))
    if np.any(out):
        names = [robot.model.names[int(j) + 1] for j in np.flatnonzero(out)]
        raise ValueError(f"the reference leaves the position limits of joint(s) {names}: "
                         f"range {q_path.min(0)[out]} ... {q_path.max(0)[out]} rad, limits "
                         f"{lo[out]} ... {hi[out]} rad; change home or amplitude")


def _suffix(fault: bool, payload: bool) -> str:
    return {(True, True): "", (True, False): "-nopayload", (False, True): "-nofault",
            (False, False): "-nominal"}[(fault, payload)]


#: name -> (robot preset, kind, fault, payload)
REGISTRY = {
    f"{preset}{'' if kind == 'sinusoid' else '-cycloid'}{_suffix(f, p)}": (preset, kind, f, p)
    for preset in ("ur5-3dof", "double_pendulum", "panda-3dof")
    for kind in KINDS for f in (True, False) for p in (True, False)
}


class Setup(NamedTuple):
    """What :func:`setup` returns: the plant robot, the controller, the scenario."""

    robot: robots.LoadedRobot
    controller: object
    scenario: Scenario


def check_plant(name: str, plant: str) -> None:
    """ValueError unless the :data:`REGISTRY` scenario ``name`` can run on the plant backend
    ``plant``: "pinocchio" only (the closed form is the PUMA's)."""
    if plant != "pinocchio":
        raise ValueError(f"{name} runs on the pinocchio plant only (the closed form is the "
                         "PUMA's)")


def get(name: str, **kwargs) -> tuple[robots.LoadedRobot, Scenario]:
    """(robot, scenario) for a :data:`REGISTRY` name; ``kwargs`` go to
    :func:`scenario_for`."""
    try:
        preset, kind, fault, payload = REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown generic scenario {name!r}; known: {', '.join(REGISTRY)}") \
            from None
    robot = robots.load(preset)
    return robot, scenario_for(robot, kind, fault=fault, payload=payload, name=name, **kwargs)


def setup(name: str, controller: str = "aft2bc", rate: float = 1000.0, model_error=None,
          gains=None, **kwargs) -> Setup:
    """A :data:`REGISTRY` scenario with a fresh plant and ``controller`` given
    :func:`robots.suggested_gains` for a separate nominal robot (no payload), evaluated
    over the reference's configurations.

    ``name`` is the :data:`REGISTRY` name, ``controller`` a name :func:`robots.make_controller`
    knows (default ``"aft2bc"``), ``rate`` the controller rate [Hz] the gains are scaled
    for; ``model_error``: None (the nominal robot is exact) or (scale, armature_scale) for
    :func:`puma_ftc.robot.with_model_error`, a wrong nominal robot from which both the
    suggested gains and a model-based controller's model then come, as they would for a
    designer holding that model; ``gains``: a mapping of fields replacing some of the
    suggested ones; ``kwargs`` go to :func:`scenario_for` (an unknown keyword raises
    TypeError)."""
    robot, scenario = get(name, **kwargs)
    nominal = robots.load(REGISTRY[name][0])
    if model_error is not None:
        from .robot import with_model_error
        nominal = with_model_error(nominal, *model_error)
    q_path = reference_configurations(scenario)
    return Setup(robot, robots.make_controller(controller, nominal, q=q_path, rate=rate,
                                               gains=gains), scenario)
