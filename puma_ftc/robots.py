"""Robots beyond the PUMA: any Pinocchio arm, by name, optionally reduced to a few joints.

``load(name)`` returns a :class:`LoadedRobot` (a :class:`robot.Robot` with a ``home``
configuration) for

* ``"puma"`` -- the paper's 3-DOF PUMA 560, exactly :func:`robot.load_puma`;
* a preset of :data:`PRESETS` (``"ur5-3dof"``, ``"double_pendulum"``, ``"panda-3dof"``):
  an example-robot-data model with its joint subset, locked configuration, tool frame,
  armature and home configuration recorded below;
* any name ``example_robot_data.load`` knows (``"ur5"``, ``"panda"``, ``"z1"``, ...);
* a path to a URDF file.

``joints=`` keeps a subset of the joints and locks the others with
``pinocchio.buildReducedModel`` at the configuration ``locked`` gives (default: the
robot's reference posture from its SRDF, else ``pinocchio.neutral``); the visual and
collision models are reduced with the same call, so Meshcat shows the robot's own meshes.
The simulator integrates q with q̇ (nq == nv), so joints with nq != nv (continuous joints
stored as (cos, sin), free flyers) are rejected unless they are locked.

Controller gains tuned on the PUMA (link inertias of 1-15 kg m^2) do not carry over to a
0.6 kg double pendulum: :func:`suggested_gains` rescales them from the model, and
:func:`make_controller` builds a controller with them. ``docs/robots.md`` has the rules
and a worked example.
"""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from .robot import PUMA_URDF, TOOL_FRAME, Robot, build_from_urdf, load_puma
from .robot_joints import (check_nq_equals_nv, joint_id, joints_to_lock, kept_names, q_of,
                           reduce_models, reference_configuration)

PUMA_HOME_DEG = (17.2, 14.3, 17.2)  # the paper's Test 1 start, q(0)


class LoadedRobot(Robot):
    """A :class:`robot.Robot` that also knows where it came from and its home pose.

    ``model``, ``tool_frame``, ``visual_model``, ``collision_model`` and ``name`` are as
    for :class:`robot.Robot`. ``home`` [rad] is the configuration generic scenarios move
    around (default: ``pinocchio.neutral(model)``); ``source`` the preset,
    example-robot-data name or URDF path (made absolute when loaded); ``locked`` the
    locked joints and the values [rad or m] they are locked at (empty if the model is not
    reduced).
    """

    def __init__(self, model, tool_frame, visual_model=None, collision_model=None,
                 name="robot", home=None, source="", locked=None):
        super().__init__(model, tool_frame, visual_model, collision_model, name)
        home = pin.neutral(model) if home is None else np.asarray(home, dtype=float)
        self.home, _ = self.check_state(home)
        self.source = source
        self.locked = dict(locked or {})

    @property
    def joint_names(self) -> list[str]:
        return list(self.model.names)[1:]

    def load_args(self) -> dict:
        """Keyword arguments of :func:`load` that rebuild this robot's kinematics and
        geometry (not its armature or home): ``name`` (the source; a URDF path is absolute),
        ``joints``, ``locked`` and ``tool_frame``; plain JSON values, recorded
        in every trace's meta so that ``puma-ftc play`` can rebuild the robot."""
        return {"name": self.source, "joints": self.joint_names, "locked": dict(self.locked),
                "tool_frame": self.tool_frame}


@dataclass(frozen=True)
class Preset:
    """A named robot: an example-robot-data model, the joints kept, where the others are
    locked, the tool frame, the armature and the home configuration.

    ``source`` is the example-robot-data name (``"puma"``: :func:`robot.load_puma`);
    ``tool_frame`` the payload and task frame; ``home`` the home configuration [rad] of
    the kept joints; ``joints`` the joints kept (None: all but the keys of ``locked``);
    ``description`` a one-line human-readable summary. ``locked`` maps joint names to
    values [rad]; joints neither kept nor listed are locked at the robot's reference
    posture. ``armature`` None keeps the model's own: zero in example-robot-data's arms,
    which publish no motor data (docs/robots.md says why we do not invent any). ``frames``
    adds (name, parent joint, xyz [m]) frames before the reduction, for models whose URDF
    has no frame at the tool point.
    """

    source: str
    tool_frame: str
    home: tuple
    joints: tuple | None = None
    locked: dict = field(default_factory=dict)
    armature: float | tuple | None = None
    frames: tuple = ()
    description: str = ""


PRESETS = {
    "puma": Preset(
        source="puma", tool_frame=TOOL_FRAME, home=tuple(np.radians(PUMA_HOME_DEG)),
        description="the paper's 3-DOF PUMA 560 (urdf/puma560_3dof.urdf, motor armature)"),
    "ur5-3dof": Preset(
        source="ur5", tool_frame="tool0",
        joints=("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"),
        # UR's home pose wrist: tool pointing straight down (z of tool0 = -z of the world)
        locked={"wrist_1_joint": -math.pi / 2, "wrist_2_joint": -math.pi / 2,
                "wrist_3_joint": 0.0},
        # upper arm vertical, forearm horizontal: G = [0, -15.9, -15.9] N m
        home=(0.0, -math.pi / 2, math.pi / 2),
        description="UR5 shoulder pan / shoulder lift / elbow; wrist locked at "
                    "(-pi/2, -pi/2, 0) with the tool pointing down"),
    "double_pendulum": Preset(
        source="double_pendulum", tool_frame="tip",
        # centre of the rounded end of link2's mesh (it spans z = -0.0105 ... 0.22 m)
        frames=(("tip", "joint2", (-0.005, 0.0, 0.2095)),),
        # both links horizontal (q = 0 is upright): the largest gravity torque
        home=(math.pi / 2, 0.0),
        description="example-robot-data's 2-link pendulum (0.6 kg, 0.31 m), tool frame "
                    "at the tip of link 2"),
    "panda-3dof": Preset(
        source="panda", tool_frame="panda_hand_tcp",
        joints=("panda_joint1", "panda_joint2", "panda_joint4"),
        # the others stay at the SRDF "default" posture (q3 = q5 = 0, q6 = pi/2, q7 = pi/4)
        home=(0.0, -math.pi / 4, -3 * math.pi / 4),
        description="Franka Panda shoulder / shoulder / elbow (joints 1, 2, 4); joints 3, "
                    "5, 6, 7 and the fingers locked at the SRDF default posture"),
}

# Tool frames for example-robot-data names loaded without a preset (else the last body).
_TOOL_FRAMES = {"ur3": "tool0", "ur5": "tool0", "ur10": "tool0", "ur3_limited": "tool0",
                "ur5_limited": "tool0", "ur10_limited": "tool0", "panda": "panda_hand_tcp"}


def known_robots() -> list[str]:
    """The presets, then every name example-robot-data's loader registry offers."""
    from example_robot_data import robots_loader

    return list(PRESETS) + sorted(n for n in robots_loader.ROBOTS if n not in PRESETS)


def load(name: str = "puma", joints=None, locked=None, tool_frame: str | None = None,
         armature=None, home=None, with_geometry: bool = False,
         package_dirs=None) -> LoadedRobot:
    """A robot by preset name, example-robot-data name or URDF path (see module docstring).

    Parameters
    ----------
    name : str -- ``"puma"`` (default), a key of :data:`PRESETS`, a name of
        ``example_robot_data.robots_loader.ROBOTS``, or the path of a ``.urdf`` file.
    joints : sequence of str, optional -- joints to keep, each once and in the model's
        order (the reduced model keeps it); all others are locked.
    locked : dict {joint name: value} or array (nq of the full model), optional -- where
        locked joints are held [rad or m]; a dict's values are finite, inside the joint's
        limits, and (cos θ, sin θ) for a continuous joint. With ``joints=None``, a dict's
        keys are the joints to lock. On a preset these add to (or change) the preset's own
        locks. Default: the reference posture (SRDF) or ``pinocchio.neutral``, taken as
        the model gives it.
    tool_frame : str, optional -- payload and task frame; default: the preset's, the
        known one for the robot, else the last body frame of the (reduced) model.
    armature : float or array (nv,), optional -- motor inertia [kg m^2] on the kept
        joints; default: the model's own (zero in example-robot-data's arms).
    home : array (nv,), optional -- home configuration [rad]; default: the preset's (for
        the joints a preset keeps), else the kept joints' values in the reference posture.
    with_geometry : bool -- also load (and reduce) the visual and collision models.
    package_dirs : list of str, optional -- mesh search paths, for a URDF path only.
    """
    if isinstance(joints, str):  # one joint's name: not its letters ("no joint 'e'")
        joints = [joints]
    preset = PRESETS.get(name)
    if preset is not None:
        return _load_preset(name, preset, joints, locked, tool_frame, armature, home,
                            with_geometry)
    if str(name).endswith(".urdf") or Path(str(name)).is_file():
        model, visual, collision, q_ref = _from_urdf(name, with_geometry, package_dirs)
        source = str(Path(name).resolve())  # now: the working directory may change later
        if armature is None and Path(source) == PUMA_URDF.resolve():
            warnings.warn("the PUMA's URDF cannot carry its motor armature: loaded by path it "
                          "has none (M off by up to 2.78 kg m^2); robots.load('puma') or "
                          "load_puma() adds it", stacklevel=2)
    else:
        model, visual, collision, q_ref = _from_example_robot_data(name, with_geometry)
        source = name
    return _assemble(model, visual, collision, q_ref, joints, locked,
                     tool_frame or _TOOL_FRAMES.get(name), armature, home,
                     Path(str(name)).stem, source)


def _load_preset(name, preset, joints, locked, tool_frame, armature, home, with_geometry):
    key = name  # the robot's source: load_args() rebuilds it through the preset, frames and all
    if preset.source == "puma":
        puma = load_puma(with_geometry=with_geometry)
        model, visual, collision = puma.model, puma.visual_model, puma.collision_model
        q_ref, name = np.asarray(preset.home), puma.name
    else:
        model, visual, collision, q_ref = _from_example_robot_data(preset.source, with_geometry)
    for frame_name, joint, xyz in preset.frames:
        model.addFrame(pin.Frame(frame_name, joint_id(model, joint),
                                 pin.SE3(np.eye(3), np.asarray(xyz)), pin.FrameType.OP_FRAME))
    preset_kept = kept_names(model, preset.joints, dict(preset.locked))
    if joints is None and locked is None:
        joints, locked = preset.joints, dict(preset.locked)
    elif joints is None and isinstance(locked, dict):  # lock these on top of the preset
        if preset.joints is not None:
            joints = [j for j in preset_kept if j not in locked]
        locked = {**preset.locked, **locked}
    elif joints is None:  # a full configuration vector: the preset's joints are kept
        joints = preset.joints
    elif locked is None or isinstance(locked, dict):  # the preset's locks still hold
        locked = {**{k: v for k, v in preset.locked.items() if k not in set(joints)},
                  **(locked or {})}
    kept = kept_names(model, joints, locked)
    if home is None and kept == preset_kept:
        home = preset.home
    elif home is None and all(model.joints[model.getJointId(j)].nq == 1 for j in kept):
        # the preset's home where it has the joint, else the reference posture's value
        given = dict(zip(preset_kept, preset.home))
        ref = reference_configuration(model, q_ref, locked)
        home = [given.get(j, ref[model.joints[model.getJointId(j)].idx_q]) for j in kept]
    arm = preset.armature if armature is None else armature
    return _assemble(model, visual, collision, q_ref, joints, locked,
                     tool_frame or preset.tool_frame, arm, home, name, key)


def _from_example_robot_data(name, with_geometry):
    from example_robot_data import robots_loader

    if name not in robots_loader.ROBOTS:
        raise ValueError(f"unknown robot {name!r}; known: {', '.join(known_robots())}, "
                         "or the path of a .urdf file")
    wrapper = _example_robot_data(name)
    visual = wrapper.visual_model.copy() if with_geometry else None
    collision = wrapper.collision_model.copy() if with_geometry else None
    return wrapper.model.copy(), visual, collision, np.array(wrapper.q0, dtype=float)


@functools.lru_cache(maxsize=None)
def _example_robot_data(name):
    """example_robot_data.load(name), parsed (meshes included) once per process; callers
    get copies of the models, so the cached ones are never changed."""
    import example_robot_data

    return example_robot_data.load(name)


def _from_urdf(path, with_geometry, package_dirs):
    model, visual, collision = build_from_urdf(path, with_geometry, package_dirs)
    return model, visual, collision, pin.neutral(model)


def _assemble(model, visual, collision, q_ref, joints, locked, tool_frame, armature, home,
              name, source):
    names = list(model.names)[1:]
    q_ref = reference_configuration(model, q_ref, locked)
    lock = joints_to_lock(model, joints, locked)
    locked_values = {model.names[j]: q_of(model, q_ref, j) for j in lock}
    kept_q = np.concatenate([q_of(model, q_ref, j) for j in range(1, model.njoints)
                             if j not in lock] or [[]])
    if lock:
        model, visual, collision = reduce_models(model, visual, collision, lock, q_ref)
    check_nq_equals_nv(model, names)
    if armature is not None:
        _set_armature(model, armature)
    tool_frame = tool_frame or _last_body_frame(model)
    same = [str(f.type) for f in model.frames if f.name == tool_frame]
    if len(same) > 1:
        raise ValueError(f"tool frame {tool_frame!r} is ambiguous: {len(same)} frames of this "
                         f"model share the name ({', '.join(same)}); choose another frame")
    return LoadedRobot(model, tool_frame, visual, collision,
                       name=name, home=kept_q if home is None else home, source=source,
                       locked={k: float(v[0]) if v.size == 1 else v.tolist()
                               for k, v in locked_values.items()})


def _set_armature(model, armature) -> None:
    a = np.broadcast_to(np.asarray(armature, dtype=float), (model.nv,)).copy() \
        if np.ndim(armature) == 0 else np.asarray(armature, dtype=float)
    if a.shape != (model.nv,) or not np.all(np.isfinite(a)) or np.any(a < 0):
        raise ValueError(f"armature must be a non-negative scalar or have nv = {model.nv} "
                         f"entries, got {armature!r}")
    model.armature = a


def _last_body_frame(model) -> str:
    """The last body frame on the last joint (the end of a serial chain)."""
    bodies = [f for f in model.frames if f.type == pin.FrameType.BODY]
    on_last = [f for f in bodies if f.parentJoint == model.njoints - 1]
    return (on_last or bodies or list(model.frames))[-1].name


# Gain rules scaled to a robot live in puma_ftc.gains; re-exported for convenience.
from .gains import (  # noqa: E402,F401
    RHO,
    gravity_scale,
    inertia_scale,
    make_controller,
    suggested_gains,
)
