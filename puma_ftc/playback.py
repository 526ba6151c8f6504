"""Playback of a trace in Meshcat: live on a loopback-only server, or as one HTML file.

Scene (under ``/meshcat``): ``robot``, the arm on the measured q(t); ``ghost``, a translucent
copy of the moving links on q_d(t); ``fault``, a red copy shown instead of a link while its
joint's actuator is faulty; ``paths`` (desired, actual) of the tool; ``payload``, a steel ball
at the tool following m0(t); ``labels``, scenario, controller and time (a sprite per time step:
a texture cannot be keyframed). :func:`play` and :func:`export_html` load it as an animation;
the viewer's page shows what each colour means (:func:`playback_look.legend_html`).

meshcat 0.3.2 traps worked around: ``Visualizer.close()`` and Pinocchio's ``setCameraPosition``
raise AttributeError; the stock server listens on all interfaces and shifts taken ports; the
three.js mixer writes a value only when it differs from its own last write, so state sent
outside the clip (a pose after ``set_animation``, the final frame) shows or not depending on
order and timing: the state outside the clip is its first frame, ``set_animation`` comes last.
``static_html()`` breaks that last rule: it writes the scene tree root first, and
``set_animation`` is stored at the root, so the page starts the clip before the rest of the
scene is even built, and the t = 0 state arriving later overwrites what the mixer showed
(on a slow load: the t = 0 label over the current one, links hidden).
:func:`puma_ftc.playback_html.export_html` reorders the page's commands (there, with the
rest of the HTML page; its names import from here too).
"""

from __future__ import annotations

import math
import warnings
import webbrowser
from collections import namedtuple

import meshcat.geometry as mg
import meshcat.transformations as tf
import numpy as np
import pinocchio as pin
from meshcat.animation import Animation, AnimationClip, AnimationTrack
from pinocchio.visualize import MeshcatVisualizer

from ._numbers import is_real
from .meshcat_server import (MeshcatServer, PortInUseError,  # noqa: F401 (re-exported)
                             TimedSetAnimation)
from .playback_look import (ACTUAL_COLOR, DESIRED_COLOR, FAULT_RGBA,  # noqa: F401 (re-exported)
                            GHOST_RGBA, PAYLOAD_COLOR, _TextSprite, legend_html, legend_of)
from .trace import check_is_trace
from .trace_robot import robot_of

VIEW_DIRECTION = np.array([0.7, -1.2, 0.65]) / np.linalg.norm([0.7, -1.2, 0.65])  # to the camera
LABEL_SIZE = 0.6  # m: the labels' width beside a drawing of half-diagonal LABEL_RADIUS
LABEL_RADIUS = 0.67  # m (the labels had that size beside the PUMA before the view was
# framed by the drawing); the labels and the world axes scale with the drawing
MAX_FRAMES = 3000  # a clip's steps between frames (it has one frame more): a 25 s run at
# 30 fps takes 750; at --speed 0.01 it would take 75,000. As many frames more, at most,
# where a fault starts or stops between two (_frames)
STEEL_DENSITY = 7850.0  # kg/m^3: m0 is drawn as a steel ball, r = (3 m0 / (4 pi rho))^(1/3)


_Samples = namedtuple("_Samples", "t q q_ref payload fault title label")  # t from 0


def _checked(trace, robot) -> _Samples:
    """The trace's arrays, or ValueError saying what does not fit the robot."""
    meta = getattr(trace, "meta", None) or {}
    ran_on, name = meta.get("robot"), getattr(robot, "name", None)
    if ran_on is not None and name is not None and str(ran_on) != str(name):
        raise ValueError(f"the trace was simulated on robot {ran_on!r}, but the robot given "
                         f"for playback is {name!r}")
    if robot.visual_model is None:
        raise ValueError("the robot has no visual model: load_puma(with_geometry=True)")
    t, n = np.asarray(trace.t, float), robot.nq
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"a playback needs a trace of at least 2 samples, got {t.size}")
    for name, shape in (("q", (t.size, n)), ("q_ref", (t.size, n)),
                        ("fault_active", (t.size, n)), ("payload", (t.size,))):
        if np.shape(getattr(trace, name)) != shape:
            raise ValueError(f"trace.{name} has shape {np.shape(getattr(trace, name))}, but "
                             f"{t.size} samples of the robot's {n} joints need {shape}")
    q, q_ref, m0 = (np.asarray(getattr(trace, k), float) for k in ("q", "q_ref", "payload"))
    if not all(np.isfinite(a).all() for a in (t, q, q_ref, m0)):
        raise ValueError("the trace holds non-finite values (a diverged run?)")
    if np.any(np.diff(t) <= 0) or np.any(m0 < 0):
        raise ValueError("trace.t must increase strictly and trace.payload be non-negative")
    title = " | ".join(str(meta[k]) for k in ("scenario", "controller") if k in meta)
    duration = t[-1] - t[0]  # time labels every 0.5 s, coarser if that makes more than 100
    label = next((s for s in (0.5, 1, 2, 5, 10, 30, 60, 120, 300, 600, 1800, 3600)
                  if duration / s <= 100), 3600 * np.ceil(duration / 360000))  # whole hours
    return _Samples(t - t[0], q, q_ref, m0, np.asarray(trace.fault_active, bool), title, label)


def _placements(model: pin.Model, geom: pin.GeometryModel, Q: np.ndarray) -> np.ndarray:
    """World poses (F, ngeoms, 4, 4) of ``geom``'s objects at the configurations ``Q``."""
    data, gdata = model.createData(), geom.createData()
    scale = [np.diag([*obj.meshScale, 1.0]) for obj in geom.geometryObjects]
    out = np.empty((len(Q), geom.ngeoms, 4, 4))
    for k, q in enumerate(Q):
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, geom, gdata)
        for i in range(geom.ngeoms):
            out[k, i] = gdata.oMg[i].homogeneous @ scale[i]
    return out


_Frames = namedtuple("_Frames", "times poses visible")  # (F,), path -> (F, 4, 4) / (F,) bool


def _frames(robot, geoms, s: _Samples, step: float) -> _Frames:
    """Sample the run every ``step`` s of trace time (nearest sample; last frame at the end),
    and at each sample where an actuator's fault starts or stops, so that a fault shorter
    than ``step`` is drawn for as long as it lasts: the first :data:`MAX_FRAMES` of those
    samples, with a warning if there are more (a fault switching faster than the frames is
    then drawn only as it is at them); ``geoms``: the (visual, moving) geometry models of
    :func:`_build_scene`."""
    visual, moving = geoms
    times = np.append(np.arange(0.0, s.t[-1] * (1 - 1e-9), step), s.t[-1])
    i = np.clip(np.searchsorted(s.t, times), 1, s.t.size - 1)
    i -= (times - s.t[i - 1]) < (s.t[i] - times)
    edges = np.setdiff1d(np.flatnonzero((s.fault[1:] != s.fault[:-1]).any(axis=1)) + 1, i)
    if edges.size > MAX_FRAMES:
        warnings.warn(f"the faults start or stop at {edges.size} samples between the clip's "
                      f"frames: it draws the first {MAX_FRAMES} where they fall, and from t = "
                      f"{s.t[edges[MAX_FRAMES]]:.4g} s on the faults only as they are at its "
                      f"frames, {step * 1e3:.3g} ms of the run apart (a fault switching faster "
                      "is not drawn as it ran)", stacklevel=2)
        edges = edges[:MAX_FRAMES]
    if edges.size:  # (the nearest samples grow with the times)
        order = np.argsort(np.concatenate((times, s.t[edges])), kind="stable")
        times, i = np.concatenate((times, s.t[edges]))[order], np.concatenate((i, edges))[order]
    q, poses, visible = s.q[i], {}, {}
    for prefix, geom, Q in (("robot", visual, q), ("ghost", moving, s.q_ref[i]),
                            ("fault", moving, q)):
        P = _placements(robot.model, geom, Q)
        for j, obj in enumerate(geom.geometryObjects):
            poses[f"{prefix}/visuals/{obj.name}"] = P[:, j]
    radius = np.maximum((3 * s.payload[i] / (4 * np.pi * STEEL_DENSITY)) ** (1 / 3), 1e-4)
    poses["payload"] = np.array([np.diag([r, r, r, 1.0]) for r in radius])
    poses["payload"][:, :3, 3] = [robot.tool_position(x) for x in q]
    for obj in moving.geometryObjects:
        on = s.fault[i, robot.model.joints[obj.parentJoint].idx_v]
        visible[f"fault/visuals/{obj.name}"], visible[f"robot/visuals/{obj.name}"] = on, ~on
    for k in range(int(s.t[-1] // s.label) + 1):
        visible[f"labels/time/{k:04d}"] = np.floor(times / s.label + 1e-9) == k
    return _Frames(times, poses, visible)


def _viewable(geom: pin.GeometryModel) -> pin.GeometryModel:
    """A copy of ``geom`` whose file meshes reach Meshcat as triangles from memory.

    meshcat 0.3.2's Collada loader draws the UR5's and the Panda's .dae meshes incompletely
    (links seem apart), colours them only with ``overrideMaterial`` (so the red fault copy
    and the translucent ghost kept the files' grey), and Pinocchio sends each file whole once
    per object (a 2 s UR5 page: 27 MB). Coal's BVH of a loaded mesh holds its vertices
    already scaled, so the copies' meshScale is 1."""
    import coal

    out = pin.GeometryModel()
    for obj in geom.geometryObjects:
        obj = obj.copy()
        if obj.meshPath and isinstance(obj.geometry, coal.BVHModelBase):
            obj.meshPath, obj.meshScale = "", np.ones(3)
        out.addGeometryObject(obj)
    return out


def _build_scene(server: MeshcatServer, robot, s: _Samples, stride: int = 5):
    """A client of ``server`` showing the three robots, the tool paths, the payload, labels;
    and (visual, moving): the robot's geometry as drawn, and its moving part (the base never
    faults nor needs a ghost)."""
    vis, visual, moving = server.visualizer(), _viewable(robot.visual_model), pin.GeometryModel()
    vis.delete()  # a server played on before keeps that scene: another robot's links stayed
    for obj in (o for o in visual.geometryObjects if o.parentJoint > 0):
        moving.addGeometryObject(obj)
    for root, geom, rgba in (("robot", visual, None), ("ghost", moving, GHOST_RGBA),
                             ("fault", moving, FAULT_RGBA)):
        viz = MeshcatVisualizer(robot.model, None, geom)
        viz.initViewer(viewer=vis)
        viz.loadViewerModel(rootNodeName=root, visual_color=rgba)
    every = np.unique(np.append(np.arange(0, s.t.size, stride), s.t.size - 1))
    for name, Q, color in (("desired", s.q_ref, DESIRED_COLOR), ("actual", s.q, ACTUAL_COLOR)):
        points = np.array([robot.tool_position(x) for x in Q[every]], np.float32).T
        vis["paths"][name].set_object(mg.Line(mg.PointsGeometry(points),
                                              mg.LineBasicMaterial(color=color)))
    vis["payload"].set_object(mg.Sphere(1.0), mg.MeshPhongMaterial(color=PAYLOAD_COLOR))
    target, camera, (title_at, time_at), size = _framing(*_drawn_box(robot, (visual, moving), s))
    vis["labels/title"].set_object(_TextSprite(s.title or "puma-ftc", size=size))
    vis["labels/title"].set_transform(tf.translation_matrix(title_at))
    for k in range(int(s.t[-1] // s.label) + 1):
        vis[f"labels/time/{k:04d}"].set_object(_TextSprite(f"t = {k * s.label:g} s", size=size))
        vis[f"labels/time/{k:04d}"].set_transform(tf.translation_matrix(time_at))
    vis["/Grid"].set_property("visible", False)  # at z = 0 it would cut the arm's base
    # The viewer's orbit controls look at the world origin whatever the camera's parent
    # transform, so the drawing is moved to put the box's centre there (the world axes, drawn
    # to the drawing's scale, with it). Camera: not Pinocchio's setCameraPosition (see
    # above); its (x, y, z) is our (x, z, -y).
    vis.set_transform(tf.translation_matrix(-target))
    vis["/Axes"].set_transform(tf.translation_matrix(-target)
                               @ np.diag([size / LABEL_SIZE] * 3 + [1.0]))
    d = camera - target
    vis["/Cameras/default/rotated/<object>"].set_property("position", [d[0], d[2], -d[1]])
    return vis, (visual, moving)


def _drawn_box(robot, geoms, s: _Samples, frames: int = 100):
    """(lo, hi) [m, world]: a box holding every drawn object (the corners of its local
    bounding box) at ~``frames`` configurations of the run, the robot's and the ghost's,
    and the tool's path. Objects without a finite bounding box (a half-space, a plane, no
    geometry) are left out; with none left the box is the tool's path alone."""
    visual, moving = geoms
    pick = np.unique(np.linspace(0, s.t.size - 1, frames).round().astype(int))
    points = [np.array([robot.tool_position(q) for q in Q]) for Q in (s.q[pick], s.q_ref[pick])]
    for geom, Q in ((visual, s.q[pick]), (moving, s.q_ref[pick])):
        index, local = _local_boxes(geom)
        if index:
            P = _placements(robot.model, geom, Q)[:, index]  # (F, G, 4, 4), meshScale included
            points.append(np.einsum("fgij,gcj->fgci", P, local)[..., :3].reshape(-1, 3))
    points = np.vstack(points)
    return points.min(axis=0), points.max(axis=0)


def _local_boxes(geom):
    """Indices of ``geom``'s objects with a finite local bounding box, and the boxes'
    corners (G, 8, 4) in homogeneous coordinates of each object's frame."""
    index, local = [], []
    for i, obj in enumerate(geom.geometryObjects):
        if obj.geometry is None:
            continue
        obj.geometry.computeLocalAABB()
        lo, hi = np.array(obj.geometry.aabb_local.min_), np.array(obj.geometry.aabb_local.max_)
        if not np.all(np.abs([lo, hi]) < 1e6):  # also False for NaN and inf
            continue
        index.append(i)
        local.append([[x, y, z, 1.0] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                      for z in (lo[2], hi[2])])
    return index, np.array(local).reshape(-1, 8, 4)


def _framing(lo, hi):
    """Camera target and position, the title's and time labels' positions, and the labels'
    size [m], for a drawing inside the box [lo, hi]: the camera looks along
    :data:`VIEW_DIRECTION` at the box's centre from 2.2 half-diagonals, so that the whole box
    stays inside meshcat's 75-degree view with a margin; the labels sit above it (1.1 and
    0.97 half-diagonals over the centre), scaled with it. Every robot, from the 0.3 m
    pendulum to the PUMA on its pedestal, is drawn at one size on the screen. Returns
    (target, camera, (title position, time label position), label size)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    centre = 0.5 * (lo + hi)
    r = max(0.5 * float(np.linalg.norm(hi - lo)), 0.05)
    camera = centre + 2.2 * r * VIEW_DIRECTION
    title_at, time_at = centre + [0.0, 0.0, 1.1 * r], centre + [0.0, 0.0, 0.97 * r]
    return centre, camera, (title_at, time_at), LABEL_SIZE * r / LABEL_RADIUS


def _send_frame(vis, frames: _Frames, k: int) -> None:
    """Show frame ``k``: every pose and visibility (the state outside the clip)."""
    for path, T in frames.poses.items():
        vis[path].set_transform(T[k])
    for path, on in frames.visible.items():
        vis[path].set_property("visible", bool(on[k]))


def _animation(vis, frames: _Frames, fps: float) -> Animation:
    """The frames as a meshcat Animation, one clip per node, its key times in the run's
    seconds (counted in frames of 1/fps s: meshcat's clips are keyed in frames)."""
    keys, tracks = (frames.times * fps).tolist(), {}
    for path, T in frames.poses.items():
        # A link hidden (the robot's while it is faulty, the fault copy while it is not)
        # needs no pose keys but the first after a frame it is shown in: three.js
        # interpolates a pose between keys, so that one ends the stretch it is seen in.
        at = np.arange(len(keys))
        if path in frames.visible:
            on = frames.visible[path]
            at = np.flatnonzero(on | np.concatenate(([True], on[:-1])))
            at = np.unique(np.concatenate((at, [len(keys) - 1])))
        T, times = T[at], [keys[i] for i in at]
        scale = np.linalg.norm(T[:, :3, :3], axis=1)  # column norms
        quat = [pin.Quaternion(R).coeffs().tolist() for R in T[:, :3, :3] / scale[:, None, :]]
        node = tracks.setdefault(path, {})
        node["position"] = AnimationTrack("position", "vector3", times, T[:, :3, 3].tolist())
        node["quaternion"] = AnimationTrack("quaternion", "quaternion", times, quat)
        if not np.allclose(scale, 1.0):
            node["scale"] = AnimationTrack("scale", "vector3", times, scale.tolist())
    for path, on in frames.visible.items():
        # three.js steps a boolean track (discrete): a key where the value changes says all
        # (a time label's track keyed every frame was a third of a 25 s page)
        at = np.unique(np.concatenate(([0], np.flatnonzero(on[1:] != on[:-1]) + 1,
                                       [on.size - 1])))
        track = AnimationTrack("visible", "boolean", [keys[i] for i in at], on[at].tolist())
        tracks.setdefault(path, {})["visible"] = track
    clips = {vis[path].path: AnimationClip(node, fps=fps) for path, node in tracks.items()}
    return Animation(clips, default_framerate=fps)


SPEED_RANGE = (1e-6, 1e6)
"""Playback speeds allowed, trace s per wall s: wide enough for any use (a 25 s run in
290 days, or in 25 µs); far beyond, a page that never moves (1e-320) or ends at once."""


def check_speed(speed) -> float:
    """``speed`` as a float if it lies in :data:`SPEED_RANGE`, else a ValueError."""
    value = float(speed) if is_real(speed) else math.nan  # not True, not "2"
    if not SPEED_RANGE[0] <= value <= SPEED_RANGE[1]:
        raise ValueError(f"speed must be a number in [{SPEED_RANGE[0]:g}, {SPEED_RANGE[1]:g}] "
                         f"(trace s per s), got {speed!r}")
    return value


def _prepare(trace, robot, fps: float, speed: float = 1.0):
    """The robot (default: the one the trace ran on, :func:`trace_robot.robot_of`), the
    checked samples, fps and speed; TypeError for a ``trace`` that is not one."""
    check_is_trace(trace)
    if not (is_real(fps) and fps > 0 and np.isfinite(fps)):  # not True, not "30"
        raise ValueError(f"fps must be positive and finite, got {fps!r}")
    speed = check_speed(speed)
    robot = robot_of(trace) if robot is None else robot
    return robot, _checked(trace, robot), float(fps), speed


def check_playable(trace, robot=None, speed: float = 1.0, fps: float = 30.0) -> None:
    """ValueError if :func:`play` or :func:`export_html` would refuse ``trace`` on ``robot``
    at ``speed`` and ``fps``: to check before a server starts."""
    _prepare(trace, robot, fps, speed)


def _load_clip(vis, robot, geoms, s: _Samples, fps: float, play: bool,
               speed: float = 1.0) -> None:
    """Show the first frame, then load the clip (``speed`` trace s per s, a frame every
    1/fps s, at most :data:`MAX_FRAMES` + 1 of them, and at most MAX_FRAMES more where a
    fault starts or stops: three.js interpolates between them):
    ``set_animation`` must be the last command. The clip's time is the run's (so are the
    viewer's time slider and its ``time``); the page plays it at ``speed``."""
    frames = _frames(robot, geoms, s, max(speed / fps, s.t[-1] / MAX_FRAMES))
    _send_frame(vis, frames, 0)
    vis.window.send(TimedSetAnimation(_animation(vis, frames, fps), play, speed))


def new_server(port: int | None = None, trace=None) -> MeshcatServer:
    """A :class:`MeshcatServer` on 127.0.0.1 for playback, its page showing the colour
    legend: of ``trace``'s playback (:func:`puma_ftc.playback_look.legend_of`), or every
    entry (None; set ``server.overlay = legend_of(trace)`` once the run is known).
    ``port`` as MeshcatServer's."""
    return MeshcatServer(port, overlay=legend_html() if trace is None else legend_of(trace))


def play(trace, robot=None, speed: float = 1.0, port: int | None = None,
         open_browser: bool = False, *, server: MeshcatServer | None = None,
         fps: float = 30.0, wait: float = 0.0) -> MeshcatServer:
    """Play ``trace`` in a Meshcat viewer served on 127.0.0.1, as an animation that starts
    in each browser once that browser has built the scene (every page, including one opened
    later, gets the scene and then the clip); replay it from the viewer's Animations
    controls.

    ``robot``: the robot of the run, with its geometry (default: the one the trace ran on,
    rebuilt from its meta by :func:`puma_ftc.trace_robot.robot_of`: the PUMA for a trace
    from before traces named their robot, ValueError for one of a plant of one's own). ``speed``: trace
    seconds per wall-clock second (the clip's time, which the viewer's Animations controls
    show, is the run's; their ``timeScale`` is the speed, and changes it). ``port``: web port
    of a new server (default 7000). ``open_browser``: open the page in the default browser.
    ``server``: a running :class:`MeshcatServer` to use instead (:func:`new_server` makes
    one whose page has the colour legend, as play's own has the trace's). ``fps``:
    animation frames per wall-clock second. ``wait``: seconds to wait for a browser before
    loading the clip.
    Returns the server; if play started it (and printed its URL), the caller closes it.
    The server runs in this process: a script that ends closes the page's connection
    (``with play(trace) as server: input("Enter stops the viewer")`` keeps it).

    (The run is not streamed frame by frame: a browser still building a heavy scene, the
    UR5's or the Panda's meshes, drew a streamed run late, fast or not at all.)
    """
    robot, samples, fps, speed = _prepare(trace, robot, fps, speed)
    if server is not None and port is not None:
        raise ValueError("give either port (for a new server) or server, not both")
    own = server is None
    server = new_server(port, trace) if own else server
    try:
        vis, geoms = _build_scene(server, robot, samples)
        if own:
            print(f"Meshcat viewer: {server.url}", flush=True)
        if open_browser and not webbrowser.open(server.url, new=2):
            print(f"no browser could be opened here: open {server.url} yourself", flush=True)
        server.wait_for_browser(wait)
        _load_clip(vis, robot, geoms, samples, fps, play=True, speed=speed)
    except BaseException:
        if own:
            server.close()
        raise
    return server


_MOVED = ("export_html", "check_html_path", "external_urls")  # to puma_ftc.playback_html


def __getattr__(name):
    """The HTML page's functions (:data:`_MOVED`), which moved to
    :mod:`puma_ftc.playback_html` (importing it here at the top would be a cycle), still
    importable from here."""
    if name in _MOVED:
        from . import playback_html
        return getattr(playback_html, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
