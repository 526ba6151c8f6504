"""Meshcat playback: a loopback-only server, one self-contained HTML file, a real browser.

The browser tests drive Debian's chromium (``apt-get install chromium``) through
playwright-python (``pip install playwright``; never ``playwright install``). Missing either
is a test failure, so that CI cannot pass without looking; ``PUMA_FTC_NO_BROWSER=1`` skips
them on a machine without a browser.
"""

import base64
import contextlib
import copy
import dataclasses
import errno
import io
import json
import logging
import os
import re
import socket
import threading
import time
import types
import urllib.request
import warnings
from pathlib import Path

import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
import pytest
from matplotlib import image as mpimg
from pinocchio.visualize import MeshcatVisualizer

from puma_ftc import playback, playback_look
from puma_ftc.meshcat_server import overlaid
from puma_ftc.playback import MeshcatServer, PortInUseError, play
from puma_ftc.playback_html import export_html
from puma_ftc.robot import load_puma
from puma_ftc.simulate import SimOptions, run
from puma_ftc.trace import Trace

CHROMIUM = os.environ.get("PUMA_FTC_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = ["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
                 "--headless", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]
VIEWPORT = {"width": 800, "height": 600}
MOVING = ["link1_0", "link2_0", "link2_1", "link3_0", "link3_1", "tool_0"]


NO_PROXY = urllib.request.build_opener(urllib.request.ProxyHandler({}))  # 127.0.0.1 direct


def page_of(url: str) -> str:
    """The text a server on 127.0.0.1 serves at ``url``."""
    return NO_PROXY.open(url, timeout=5).read().decode()


@pytest.fixture(scope="module")
def robot():
    return load_puma(with_geometry=True)


@pytest.fixture(scope="module")
def trace():
    # Test 2 cut at 3.5 s keeps both fault onsets: joints 1 and 2 at 2 s, joint 3 at 3 s.
    return run("test2", "pid", options=SimOptions(duration=3.5))


@pytest.fixture(scope="module")
def browser():
    if os.environ.get("PUMA_FTC_NO_BROWSER") == "1" and not os.environ.get("CI"):
        pytest.skip("PUMA_FTC_NO_BROWSER=1: browser tests skipped (never on CI)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.fail("playwright-python is not installed: pip install playwright (it drives "
                    f"{CHROMIUM}; do not run `playwright install`)", pytrace=False)
    if not os.access(CHROMIUM, os.X_OK):
        pytest.fail(f"no chromium at {CHROMIUM}: apt-get install chromium "
                    "(or set PUMA_FTC_CHROMIUM)", pytrace=False)
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield b
        b.close()


def _listening() -> set:
    """(address, port) of every TCP socket of this process in LISTEN state (/proc/net)."""
    inodes = set()
    for fd in os.listdir("/proc/self/fd"):
        try:
            m = re.fullmatch(r"socket:\[(\d+)\]", os.readlink(f"/proc/self/fd/{fd}"))
        except OSError:
            continue
        if m:
            inodes.add(m.group(1))
    found = set()
    for family, table in ((socket.AF_INET, "tcp"), (socket.AF_INET6, "tcp6")):
        path = Path("/proc/net") / table
        for line in path.read_text().splitlines()[1:] if path.exists() else []:
            fields = line.split()
            if fields[3] == "0A" and fields[9] in inodes:  # 0A: LISTEN
                address, port = fields[1].split(":")
                raw = bytes.fromhex(address)  # 32-bit words in host (little-endian) order
                raw = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
                found.add((socket.inet_ntop(family, raw), int(port, 16)))
    return found


def test_server_listens_on_loopback_only_and_closes_cleanly():
    before = _listening()
    server = MeshcatServer(port=0)
    try:
        zmq_port = int(server.zmq_url.rsplit(":", 1)[1])
        ours = _listening() - before
        assert {port for _, port in ours} == {server.port, zmq_port}
        assert {address for address, _ in ours} == {"127.0.0.1"}, ours
        assert b"MeshCat.Viewer" in NO_PROXY.open(server.url, timeout=5).read()
    finally:
        server.close()
    assert _listening() == before
    MeshcatServer(port=server.port, zmq_port=zmq_port).close()  # both ports free again


def _reply(port: int, path: str, host: str, upgrade: bool = False, whole: bool = False) -> bytes:
    """What the server on 127.0.0.1:``port`` answers a GET of ``path`` sent with the ``Host``
    header ``host`` (a websocket handshake if ``upgrade``): its status line, or with
    ``whole`` all it sends before it closes the connection."""
    lines = [f"GET {path} HTTP/1.1", f"Host: {host}", "Connection: close"]
    if upgrade:
        lines[-1:] = ["Connection: Upgrade", "Upgrade: websocket", "Sec-WebSocket-Version: 13",
                      "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ=="]
    with socket.create_connection(("127.0.0.1", port), timeout=5) as sock:
        sock.sendall(("\r\n".join(lines) + "\r\n\r\n").encode())
        reply = b""
        while whole or b"\r\n" not in reply:
            chunk = sock.recv(4096)
            if not chunk:
                break
            reply += chunk
    return reply


def _status(port: int, path: str, host: str, upgrade: bool = False) -> int:
    """The HTTP status of :func:`_reply`."""
    return int(_reply(port, path, host, upgrade).split(b" ", 2)[1])


def test_the_server_answers_only_requests_addressed_to_a_loopback_name(caplog, capfd):
    # DNS rebinding: a page at evil.example that resolves its name to 127.0.0.1 is one origin
    # with the server to the browser, so only the Host header tells the two apart.
    with MeshcatServer(port=0) as server:
        for host in ("127.0.0.1", f"127.0.0.1:{server.port}", f"localhost:{server.port}",
                     f"LocalHost:{server.port}", f"[::1]:{server.port}"):
            assert _status(server.port, "/static/", host) == 200, host
            assert _status(server.port, "/static/main.min.js", host) == 200, host
            assert _status(server.port, "/", host, upgrade=True) == 101, host
        for host in (f"evil.example:{server.port}", "127.0.0.1.evil.example", "0.0.0.0",
                     f"127.0.0.2:{server.port}", "evil.localhost", "notlocalhost",
                     "localhost.evil.example", "localhost."):
            assert _status(server.port, "/static/", host) == 403, host
            assert _status(server.port, "/static/main.min.js", host) == 403, host
            assert _status(server.port, "/", host, upgrade=True) == 403, host
        refused = _reply(server.port, "/static/", "evil.example", whole=True)
        assert refused.endswith(b"\r\n\r\npuma-ftc's Meshcat server answers only requests "
                                b"addressed to 127.0.0.1, localhost or [::1]\n"), refused
        assert b"text/plain" in refused and b"evil" not in refused
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]  # nothing logged
    assert capfd.readouterr().err == ""


@pytest.mark.parametrize("blocked_on", ["127.0.0.1", "0.0.0.0"])
def test_a_taken_port_is_a_clear_error_not_a_shift(blocked_on):
    with socket.socket() as blocker:
        blocker.bind((blocked_on, 0))
        blocker.listen()
        port = blocker.getsockname()[1]
        before = _listening()
        with pytest.raises(PortInUseError, match=f"^web port {port} on 127.0.0.1 is already in "
                                                 "use") as exc:  # no "[Errno 98] " before it
            MeshcatServer(port=port)
        assert exc.value.errno == errno.EADDRINUSE and exc.value.args[0] == errno.EADDRINUSE
        assert exc.value.strerror == str(exc.value)
        with pytest.raises(PortInUseError, match=f"zmq port {port} on 127.0.0.1"):
            MeshcatServer(port=0, zmq_port=port)
        assert _listening() == before  # nothing half-open, nothing moved to another port


def _thread_errors(monkeypatch) -> list:
    errors = []
    monkeypatch.setattr(threading, "excepthook", lambda args: errors.append(args.exc_value))
    return errors


def test_a_server_thread_that_fails_to_start_says_why_at_once(monkeypatch):
    """The caller waited the whole 10 s for a generic "did not start", and the cause was
    only a traceback printed by the thread."""
    from puma_ftc import meshcat_server

    def broken(*args, **kwargs):
        raise OSError("no event loop for you")

    errors, before = _thread_errors(monkeypatch), _listening()
    monkeypatch.setattr(meshcat_server._LoopbackBridge, "__init__", broken)
    started = time.monotonic()
    with pytest.raises(RuntimeError, match="did not start: OSError..no event loop for you"):
        MeshcatServer(port=0)
    assert time.monotonic() - started < 5 and not errors and _listening() == before


def test_a_server_thread_too_slow_to_start_is_abandoned_untouched(monkeypatch):
    """On a start timeout the thread was left to run on closed sockets and print a
    ZMQError traceback later."""
    from puma_ftc import meshcat_server

    real, bridges = meshcat_server.MeshcatServer._serve, []

    def slow(self, *args):
        time.sleep(1.0)
        real(self, *args)

    class Counted(meshcat_server._LoopbackBridge):
        def __init__(self, *args):
            bridges.append(self)
            super().__init__(*args)

    monkeypatch.setattr(meshcat_server, "_LoopbackBridge", Counted)

    def servers():
        return {t for t in threading.enumerate() if t.name.startswith("meshcat-server-")}

    errors, before, threads = _thread_errors(monkeypatch), _listening(), servers()
    monkeypatch.setattr(meshcat_server.MeshcatServer, "_serve", slow)
    monkeypatch.setattr(meshcat_server.MeshcatServer, "START_TIMEOUT", 0.2)
    with pytest.raises(RuntimeError, match="did not start within 0.2 s"):
        MeshcatServer(port=0)
    for thread in servers() - threads:  # it wakes, finds itself abandoned and returns
        thread.join(timeout=30)
    assert not errors and _listening() == before and not (servers() - threads)
    assert not bridges  # it set nothing up on the closed sockets


@pytest.mark.parametrize("ports", [(70000, None), (1.5, None), (True, None), (-1, None),
                                   ("7000", None), (0, 70000), (0, False)])
def test_a_port_that_is_not_one_is_refused_not_moved(ports):
    """70000 served on 4464 (70000 mod 65536), 1.5 and True on port 1."""
    before = _listening()
    with pytest.raises(ValueError, match=r"must be an integer in 0 \.\.\. 65535"):
        MeshcatServer(*ports)
    assert _listening() == before


def test_run_meshcat_on_a_taken_port_fails_before_it_simulates(capsys):
    """The whole run was simulated (and lost, without --out) before the port was tried."""
    from puma_ftc import cli

    with socket.socket() as blocker:
        blocker.bind(("127.0.0.1", 0))
        blocker.listen()
        port = blocker.getsockname()[1]
        assert cli.main(["run", "test1", "--meshcat", "--port", str(port)]) == 2
    captured = capsys.readouterr()
    assert f"web port {port} on 127.0.0.1 is already in use" in captured.err
    assert captured.out == ""


def test_a_closed_server_is_an_error_not_a_hang(trace, robot):
    server = MeshcatServer(port=0)
    server.close()
    outcome = []

    def use_it():
        try:
            play(trace, robot, server=server)
        except RuntimeError as exc:
            outcome.append(str(exc))

    worker = threading.Thread(target=use_it, daemon=True)
    worker.start()
    worker.join(timeout=20)  # it waited forever for an answer of the closed server
    assert not worker.is_alive() and outcome and "is closed" in outcome[0]
    with pytest.raises(RuntimeError, match="is closed"):
        server.wait_for_browser(0.1)


def test_a_server_played_on_before_shows_this_run_only(trace, robot):
    """Another robot's links, played there before, stayed drawn (frozen) beside this one."""
    with MeshcatServer(port=0) as server:
        server.visualizer()["earlier_robot"].set_object(mg.Box([0.1, 0.1, 0.1]))
        assert "earlier_robot" in list(server.bridge.tree["meshcat"])
        play(trace, robot, server=server)
        assert sorted(server.bridge.tree["meshcat"]) == sorted(
            ["robot", "ghost", "fault", "paths", "payload", "labels"])


def test_a_visibility_track_keeps_a_key_only_where_its_value_changes(trace, robot):
    """three.js steps a boolean track: keyed where the value changes (and at the ends) it
    shows at every frame what a key per frame showed, in a fraction of the page."""
    samples = playback._checked(trace, robot)
    with MeshcatServer(port=0) as server:
        vis, geoms = playback._build_scene(server, robot, samples)
        frames = playback._frames(robot, geoms, samples, 1 / 30)
        clips = playback._animation(vis, frames, 30.0).clips
    keys = frames.times * 30.0
    assert len(frames.visible) == 2 * len(MOVING) + 8  # each as robot or fault copy; labels
    for path, on in frames.visible.items():
        track = clips[vis[path].path].tracks["visible"]
        assert track.frames[0] == keys[0] and track.frames[-1] == keys[-1]
        changes = set(np.flatnonzero(on[1:] != on[:-1]) + 1)
        assert len(track.frames) == len({0, on.size - 1} | changes) <= 4
        shown = np.array(track.values)[np.searchsorted(track.frames, keys, side="right") - 1]
        np.testing.assert_array_equal(shown, on, err_msg=path)
        # its pose: keyed at every frame it is shown in and the one after (three.js
        # interpolates between keys), at each end, nowhere else
        if path not in frames.poses:  # a time label
            continue
        posed = clips[vis[path].path].tracks["position"]
        seen = set(np.flatnonzero(on)) | set(np.flatnonzero(on[:-1]) + 1)
        assert posed.frames == [keys[i] for i in sorted(seen | {0, on.size - 1})]
        at = [int(np.flatnonzero(keys == f)[0]) for f in posed.frames]
        np.testing.assert_array_equal(posed.values, frames.poses[path][at, :3, 3])


def _pulse_run():
    """1.5 s of test2-nominal under PID with a 20 ms fault on joint 2, from 1.005 s."""
    from puma_ftc import faults
    from puma_ftc.scenarios import get_scenario
    pulse = faults.Additive(U0=300.0, onset=1.005, end=1.025, joints=(1,), n=3)
    return run(get_scenario("test2-nominal").replace(fault=pulse), "pid",
               options=SimOptions(duration=1.5))


def test_a_fault_shorter_than_a_frame_is_drawn_while_it_lasts(robot):
    """A 20 ms fault on joint 2, between two frames 1/30 s apart, was listed in the legend
    and never drawn: its first sample and the first after it are frames too."""
    samples = playback._checked(_pulse_run(), robot)
    with MeshcatServer(port=0) as server:
        vis, geoms = playback._build_scene(server, robot, samples)
        frames = playback._frames(robot, geoms, samples, 1 / 30)
        clips = playback._animation(vis, frames, 30.0).clips
    uniform = np.append(np.arange(0.0, 1.5 * (1 - 1e-9), 1 / 30), 1.5)
    assert not ((uniform >= 1.005) & (uniform < 1.025)).any()  # no frame of its own
    assert frames.times.size == uniform.size + 2 and np.all(np.diff(frames.times) > 0)
    np.testing.assert_array_equal(np.setdiff1d(frames.times, uniform), [1.005, 1.025])
    link = next(f"fault/visuals/{o.name}" for o in geoms[1].geometryObjects
                if robot.model.joints[o.parentJoint].idx_v == 1)  # a link joint 2 moves
    on = frames.visible[link]
    np.testing.assert_array_equal(frames.times[on], [1.005])  # on from 1.005, off at 1.025
    np.testing.assert_array_equal(frames.visible[link.replace("fault/", "robot/")], ~on)
    track = clips[vis[link].path].tracks["visible"]
    assert True in track.values and track.frames[track.values.index(True)] == \
        pytest.approx(1.005 * 30)


def test_open_says_so_when_no_browser_can_be_opened(trace, robot, monkeypatch, capsys):
    """--open printed the URL alone and waited, where no browser could be opened."""
    import webbrowser
    opened = []
    monkeypatch.setattr(webbrowser, "open", lambda url, new=0: opened.append(url) or False)
    with play(trace, robot, port=0, open_browser=True) as server:
        printed = capsys.readouterr().out
    assert opened == [server.url]
    assert printed.splitlines() == [f"Meshcat viewer: {server.url}",
                                    f"no browser could be opened here: open {server.url} "
                                    "yourself"]


@pytest.mark.parametrize("duration, step", [(3.5, 0.5), (7000.0, 120.0), (1e6, 10800.0)])
def test_time_labels_stay_few_and_finite_on_long_runs(trace, robot, duration, step):
    """Past 6000 s the step was inf, and its one label "t = nan s"."""
    long = copy.copy(trace)
    long.t = trace.t * (duration / trace.t[-1])
    s = playback._checked(long, robot)
    assert s.label == step and s.t[-1] / s.label <= 100


def test_labels_name_the_run_and_count_time_in_seconds(trace, robot):
    """No test read the labels' text: "t = 4 ms" for "t = 2 s" passed."""
    import umsgpack
    from meshcat.servers.tree import find_node

    with contextlib.redirect_stdout(io.StringIO()):
        server = play(trace, robot, port=0)
    try:
        def text(*path):
            node = find_node(server.bridge.tree, ["meshcat", "labels", *path])
            return umsgpack.unpackb(node.object)["object"]["textures"][0]["text"]

        assert text("title") == f"{trace.meta['scenario']} | {trace.meta['controller']}" \
            == "test2 | pid"
        times = find_node(server.bridge.tree, ["meshcat", "labels", "time"])
        assert sorted(times) == [f"{k:04d}" for k in range(8)]  # 0 ... 3.5 s by 0.5 s
        assert [text("time", k) for k in sorted(times)] == \
            ["t = 0 s", "t = 0.5 s", "t = 1 s", "t = 1.5 s", "t = 2 s", "t = 2.5 s", "t = 3 s",
             "t = 3.5 s"]
    finally:
        server.close()


def test_the_meshcat_0_3_2_traps_we_work_around_are_still_there(robot):
    # If one of these stops raising, meshcat was fixed and the workaround can go.
    with MeshcatServer(port=0) as server:
        vis = server.visualizer()
        viz = MeshcatVisualizer(robot.model, None, robot.visual_model)
        viz.initViewer(viewer=vis)
        with pytest.raises(AttributeError, match="set_cam_pos"):
            viz.setCameraPosition([1.0, 1.0, 1.0])
        with pytest.raises(AttributeError, match="close"):
            vis.close()


def _cut(trace, rows=slice(None), cols=slice(None), **changes):
    arrays = {k: getattr(trace, k)[rows] for k in ("t", "q", "dq", "q_ref", "dq_ref",
                                                   "ddq_ref", "u_cmd", "u_applied", "payload",
                                                   "fault_active")}
    for k in ("q", "dq", "q_ref", "dq_ref", "ddq_ref", "u_cmd", "u_applied", "fault_active"):
        arrays[k] = arrays[k][:, cols]
    diagnostics = {k: v[rows] for k, v in trace.diagnostics.items()}
    return dataclasses.replace(trace, **arrays, diagnostics=diagnostics, **changes)


def _nan_q(trace):
    q = trace.q.copy()
    q[7, 1] = np.nan
    return dataclasses.replace(trace, q=q)


@pytest.mark.parametrize("bad, message", [
    (lambda tr: _cut(tr, cols=slice(0, 2)), r"shape \(3501, 2\).*3 joints need \(3501, 3\)"),
    (lambda tr: _cut(tr, rows=slice(0, 1)), "at least 2 samples, got 1"),
    (_nan_q, "non-finite"),
])
def test_bad_traces_are_refused_before_anything_starts(trace, robot, tmp_path, bad, message):
    before = _listening()
    with pytest.raises(ValueError, match=message):
        play(bad(trace), robot, port=0)
    with pytest.raises(ValueError, match=message):
        export_html(bad(trace), tmp_path / "x.html", robot)
    assert _listening() == before and not (tmp_path / "x.html").exists()


def test_a_trace_of_no_samples_cannot_be_made_to_play(trace):
    with pytest.raises(ValueError, match=r"do not fit together \(one row per sample of t, at "
                                         r"least one"):
        _cut(trace, rows=slice(0, 0))


def test_bad_settings_are_refused(trace, robot, tmp_path):
    # 1e-320 gave key times of inf (an overflow warning, a clip of Infinity s); 1e308 a clip
    # of 0 s, a page that opens on its last frame and never plays
    for speed in (0.0, 1e-320, 1e308, float("nan"), True, "2"):
        with pytest.raises(ValueError, match=r"speed must be a number in \[1e-06, 1e\+06\]"):
            play(trace, robot, speed=speed, port=0)
    with pytest.raises(ValueError, match="speed must be a number in"):
        export_html(trace, tmp_path / "x.html", robot, speed=1e-320)
    assert not (tmp_path / "x.html").exists()
    for fps in (-1, True, "30"):
        with pytest.raises(ValueError, match="fps must be positive"):
            export_html(trace, tmp_path / "x.html", robot, fps=fps)
    with pytest.raises(ValueError, match="visual model"):
        export_html(trace, tmp_path / "x.html", load_puma())
    with pytest.raises(ValueError, match="not both"), MeshcatServer(port=0) as server:
        play(trace, robot, port=0, server=server)
    kept = tmp_path / "trace.npz"  # export_html replaced a run's trace as readily as a page
    kept.write_bytes(b"a run")
    for path, message in ((kept, "name an .html file"), ("", "names no file"),
                          (tmp_path, "exists and is a directory")):
        with pytest.raises(ValueError, match=f"path {path} ?: ?{message}|path {message}"):
            export_html(trace, path, robot)
    (tmp_path / "d.html").mkdir()
    with pytest.raises(ValueError, match="d.html: exists and is a directory"):
        export_html(trace, tmp_path / "d.html", robot)
    assert kept.read_bytes() == b"a run"


def test_a_trace_of_another_robot_is_refused(trace, robot, tmp_path):
    from puma_ftc import robots

    ur5 = robots.load("ur5-3dof", with_geometry=True)  # 3 joints too: only the name differs
    assert trace.meta["robot"] == "puma560_3dof" and ur5.nq == trace.q.shape[1]
    message = re.escape("simulated on robot 'puma560_3dof', but the robot given for playback "
                        "is 'ur5-3dof'")
    before = _listening()
    with pytest.raises(ValueError, match=message):
        play(trace, ur5, port=0)
    with pytest.raises(ValueError, match=message):
        export_html(trace, tmp_path / "x.html", ur5)
    assert _listening() == before and not (tmp_path / "x.html").exists()
    unnamed = dataclasses.replace(trace, meta={k: v for k, v in trace.meta.items()
                                               if k != "robot"})
    assert export_html(unnamed, tmp_path / "y.html", robot).exists()  # no name: not checked


def _ndc(camera, target, points, aspect=VIEWPORT["width"] / VIEWPORT["height"], fov=75.0):
    """Where ``points`` land on the screen of a z-up camera at ``camera`` looking at
    ``target`` (meshcat's default 75-degree vertical view): (x, y) in [-1, 1] if visible."""
    f = np.subtract(target, camera) / np.linalg.norm(np.subtract(target, camera))
    right = np.cross(f, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, f)
    rel = np.asarray(points, float) - camera
    depth, half = rel @ f, np.tan(np.radians(fov / 2))
    assert np.all(depth > 0)
    return np.stack([rel @ right / (depth * half * aspect), rel @ up / (depth * half)], axis=-1)


@pytest.mark.parametrize("lo, hi", [([-0.15, -0.11, -0.7], [0.77, 0.42, 0.1]),  # the PUMA
                                    ([-0.3, -0.13, 0.0], [0.4, 0.13, 0.78]),  # the Panda
                                    ([-0.04, -0.32, 0.0], [0.03, 0.03, 0.06]),  # the pendulum
                                    ([5.0, 5.0, 5.0], [5.0, 5.0, 5.0])])  # one point
def test_every_robot_is_framed_whole_with_its_labels_above_it(lo, hi):
    target, camera, (title, time), size = playback._framing(lo, hi)
    corners = [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    box = _ndc(camera, target, corners)
    assert np.abs(box).max() < 0.8  # the whole drawing on screen, with a margin
    labels = _ndc(camera, target, [title, time])
    assert np.abs(labels[:, 0]).max() < 0.1  # centred
    assert box[:, 1].max() < labels[1, 1] < labels[0, 1] < 0.85  # above it, title on top
    scale = 0.5 * np.linalg.norm(np.subtract(hi, lo))
    if scale > 0.05:  # labels as big beside the robot whatever its size
        assert size == pytest.approx(playback.LABEL_SIZE * scale / playback.LABEL_RADIUS)


def _box(robot, trace, visual=None):
    visual = playback._viewable(robot.visual_model) if visual is None else visual
    moving = pin.GeometryModel()
    for obj in (o for o in visual.geometryObjects if o.parentJoint > 0):
        moving.addGeometryObject(obj)
    return playback._drawn_box(robot, (visual, moving), playback._checked(trace, robot))


def test_the_drawn_box_holds_the_robot_and_its_ghost_over_the_run(robot, trace):
    lo, hi = _box(robot, trace)
    assert lo[2] < -0.6  # the pedestal, below the shoulder at z = 0
    assert np.all(hi - lo < 2.0)  # and nothing far beyond the arm
    away = dataclasses.replace(trace, q_ref=trace.q_ref + [1.5, -1.0, 1.0])  # a far ghost
    lo, hi = _box(robot, away)
    visual = playback._viewable(robot.visual_model)
    for Q in (away.q[::50], away.q_ref[::50]):  # every drawn object's origin, robot and ghost
        origins = playback._placements(robot.model, visual, Q)[..., :3, 3].reshape(-1, 3)
        assert np.all(origins >= lo - 1e-12) and np.all(origins <= hi + 1e-12)


def test_objects_without_a_finite_box_are_left_out_of_the_framing(robot, trace, tmp_path):
    import coal
    visual = playback._viewable(robot.visual_model)
    box = _box(robot, trace, visual)
    floor = pin.GeometryObject("floor", 0, pin.SE3.Identity(), coal.Halfspace(np.array([0, 0, 1.0]), -1.0))
    visual.addGeometryObject(floor)
    assert np.array_equal(_box(robot, trace, visual), box)
    bare = copy.copy(robot)
    bare.visual_model = pin.GeometryModel()  # nothing drawn: the tool's path frames the view
    lo, hi = _box(bare, trace)
    assert np.all(np.isfinite([lo, hi])) and np.all(hi - lo < 2.0)
    export_html(trace, tmp_path / "bare.html", bare)
    assert (tmp_path / "bare.html").stat().st_size > 0


def test_external_urls_flags_what_would_leave_the_file():
    assert playback.external_urls('<script src="https://cdn.example/three.js"></script>')
    assert playback.external_urls("<img src='pic.png'>")
    assert playback.external_urls("a{background:url(http://x/y.png)}")
    assert not playback.external_urls('<img src="data:image/png;base64,AAAA">')
    assert not playback.external_urls('document.createElementNS("http://www.w3.org/1999/xhtml")')


@pytest.fixture(scope="module")
def exported(trace, robot, tmp_path_factory):
    return export_html(trace, tmp_path_factory.mktemp("html") / "test2.html", robot)


def test_exported_html_takes_the_umask_as_any_new_file(trace, robot, tmp_path):
    """Written to a temporary name first (atomic), it still gets the umask's mode."""
    old = os.umask(0o077)
    try:
        path = export_html(trace, tmp_path / "private.html", robot)
    finally:
        os.umask(old)
    assert path.stat().st_mode & 0o777 == 0o600 and not list(tmp_path.glob(".*.tmp"))


def test_exported_html_is_one_file_that_needs_no_network(exported):
    html = exported.read_text(encoding="utf-8")
    assert "<title>test2 | pid (puma-ftc)</title>" in html  # not meshcat's "MeshCat"
    # Independent of playback.external_urls: the only http(s) URL in the file is the XHTML
    # namespace name inside three.js (an identifier, never fetched).
    assert set(re.findall(r"https?://[^\s\"'`<>)]*", html)) <= {"http://www.w3.org/1999/xhtml"}
    assert not re.search(r"""\b(?:src|href)\s*=\s*["'](?!data:)""", html, re.I)
    assert not re.search(r"<link\b|@import", html, re.I)
    assert "viewer.connect(" not in html  # no websocket: nothing to talk to
    assert "handle_command_bytearray" in html and "set_animation" not in html[:100]


READY = """() => { try {
    return viewer.animator.actions.length > 0 && viewer.scene_tree.children.meshcat
        .children.paths.children.actual.children['<object>'].object.type === 'Line';
} catch (e) { return false; } }"""
SCENE = """() => {
    const kid = (n, ...path) => path.reduce((m, k) => m && m.children[k], n);
    const root = viewer.scene_tree.children.meshcat;
    const objects = (...path) => Object.fromEntries(Object.entries(kid(root, ...path).children)
        .map(([name, n]) => [name, n.children['<object>'] ? n.children['<object>'].object.type : null]));
    return {robot: objects('robot', 'visuals'), ghost: objects('ghost', 'visuals'),
            fault: objects('fault', 'visuals'), paths: objects('paths'),
            payload: kid(root, 'payload', '<object>').object.type,
            duration: viewer.animator.duration,
            clips: viewer.animator.actions.map(a => a.getClip().duration)};
}"""
TIME_SCALE = """() => [viewer.animator.mixer.timeScale, viewer.animator.folder.__folders.default
    .__controllers.find(c => c.property === 'timeScale').domElement.querySelector('input').value]"""
# Play the clip again from its start: the wall time (ms) and the animator's time at each
# of its updates (meshcat's: the mixer advanced by the wall time since the last), to its end
# or for 1.5 s.
PLAY_TIMED = """() => new Promise(done => {
    const animator = viewer.animator, update = animator.update, clock = [];
    animator.pause();
    animator.reset();
    const start = performance.now();
    animator.update = function () {
        update.call(this);
        if (this.playing && performance.now() < start + 1500) {
            clock.push([performance.now(), this.time]);
        } else { this.pause(); this.update = update; done(clock); }
    };
    animator.play(); })"""


def _rate(page, duration):
    """Run seconds per wall second of the page's clip, played again from its start."""
    clock = np.array(page.evaluate(PLAY_TIMED))  # (wall ms, clip s) at each frame it played
    inside = clock[(clock[:, 1] > 0) & (clock[:, 1] < duration - 1e-9)]  # not at its end
    assert len(inside) >= 2, clock
    return np.ptp(inside[:, 1]) / (np.ptp(inside[:, 0]) / 1e3)
NEXT_FRAME = "() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))"
ROBOTS = ['robot', 'ghost', 'fault', 'payload']
SHOW = """([on, nodes]) => { for (const k of nodes)
    viewer.scene_tree.children.meshcat.children[k].object.visible = on; viewer.set_dirty(); }"""


def _assert_scene(page, duration):
    scene = page.evaluate(SCENE)
    assert scene["robot"] == {name: "Mesh" for name in ["base_link_0"] + MOVING}
    assert scene["ghost"] == scene["fault"] == {name: "Mesh" for name in MOVING}
    assert scene["paths"] == {"desired": "Line", "actual": "Line"}
    assert scene["payload"] == "Mesh"
    assert scene["duration"] == pytest.approx(duration, abs=1e-4)
    assert np.allclose(scene["clips"], duration, atol=1e-4)  # every node's clip spans the run


def _image(page, path=None):
    return mpimg.imread(io.BytesIO(page.screenshot(path=path)), format="png")[..., :3]


def _mask(page, nodes=ROBOTS, path=None) -> np.ndarray:
    """Pixels that change when ``nodes`` (of /meshcat) are hidden (the screenshot saved)."""
    shown = _image(page, path)
    page.evaluate(SHOW, [False, nodes])
    page.evaluate(NEXT_FRAME)
    without = _image(page)
    page.evaluate(SHOW, [True, nodes])
    page.evaluate(NEXT_FRAME)
    assert np.ptp(without) > 0.2  # the page rendered (meshcat's sky gradient), not a blank
    return np.abs(shown - without).max(axis=-1) > 0.1


def _robot_pixels(page, path) -> int:
    """Pixels of the robots and the payload (the screenshot saved)."""
    return int(_mask(page, path=path).sum())


def _assert_framed(page):
    """The robots whole on the screen, the labels above them and not cut at the top."""
    robot, labels = _mask(page), _mask(page, ["labels"])
    rows, cols = np.nonzero(robot)
    label_rows = np.nonzero(labels.any(axis=1))[0]
    height, width = robot.shape
    assert rows.min() > 0.05 * height and rows.max() < 0.95 * height
    assert cols.min() > 0.05 * width and cols.max() < 0.95 * width
    assert 0.02 * height < label_rows.min() and label_rows.max() < rows.min()


def _legend_box(page) -> np.ndarray:
    """A mask of the screen's pixels under the colour legend (which has a red swatch)."""
    box = page.evaluate("() => document.getElementById('puma-ftc-legend')"
                        ".getBoundingClientRect().toJSON()")
    shape = (page.viewport_size["height"], page.viewport_size["width"])
    rows, cols = np.indices(shape)
    return ((rows >= box["top"] - 1) & (rows <= box["bottom"] + 1)
            & (cols >= box["left"] - 1) & (cols <= box["right"] + 1))


def _red_pixels(image, leave_out=False) -> int:
    """Red pixels of ``image``, but where the mask ``leave_out`` is set."""
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return int(((r > 0.45) & (g < 0.2 * r + 0.05) & (b < 0.2 * r + 0.05) & ~leave_out).sum())


def test_exported_html_plays_offline_in_a_browser(browser, exported, trace, robot):
    page = browser.new_page(viewport=VIEWPORT)
    requests = []
    page.on("request", lambda r: requests.append(r.url))
    page.goto(exported.as_uri())
    page.wait_for_function(READY, timeout=30_000)
    assert all(u.startswith(("file:", "data:")) for u in requests), requests
    _assert_scene(page, trace.t[-1])
    page.evaluate("() => { viewer.animator.pause(); viewer.scene_tree.children.Axes.object.visible = false; }")
    # The framing the page shows: the drawing moved to put its box's centre at the orbit
    # centre (the world origin), the camera at the offset meshcat reads as (x, z, -y).
    target, camera, _, _ = playback._framing(*_box(robot, trace))
    shown = page.evaluate("""() => [viewer.scene_tree.children.meshcat.object.position.toArray(),
                                    viewer.camera.position.toArray()]""")
    d = camera - target
    assert np.allclose(shown[0], -target, atol=1e-6)
    assert np.allclose(shown[1], [d[0], d[2], -d[1]], atol=1e-6)
    pixels = {}
    for t in (1.0, 2.5):  # before and after the fault onset of joints 1 and 2 (2 s)
        page.evaluate(f"() => viewer.animator.seek({t})")
        page.evaluate(NEXT_FRAME)
        shot = exported.with_name(f"exported_t{t}.png")
        pixels[t] = _robot_pixels(page, shot), _red_pixels(mpimg.imread(shot)[..., :3],
                                                           _legend_box(page))
        _assert_framed(page)
    # Measured at 800x600: 11.0k and 12.9k robot pixels; 0 red pixels at 1 s, 1.6k at 2.5 s.
    assert pixels[1.0][0] > 3000 and pixels[2.5][0] > 3000
    assert pixels[1.0][1] < 50 < 500 < pixels[2.5][1]
    nodes = page.evaluate("""() => { const m = viewer.scene_tree.children.meshcat.children;
        const v = (g, n) => m[g].children.visuals.children[n].object;
        const p = o => o.position.toArray();
        return {fault: ['link1_0', 'link2_1', 'link3_1'].map(n => v('fault', n).visible),
                robot: ['link1_0', 'link2_1', 'link3_1'].map(n => v('robot', n).visible),
                labels: Object.entries(m.labels.children.time.children)
                    .filter(([k, n]) => n.object.visible).map(([k, n]) => k),
                tool: p(v('robot', 'tool_0')), ghost: p(v('ghost', 'tool_0')),
                ball: [p(m.payload.object), m.payload.object.scale.x]}; }""")
    k = int(np.argmin(np.abs(trace.t - 2.5)))
    assert nodes["fault"] == [True, True, False] and nodes["robot"] == [False, False, True]
    assert nodes["labels"] == ["0005"]  # t = 2.5 s only: state outside the clip is its frame 0
    assert np.allclose(nodes["tool"], robot.tool_position(trace.q[k]), atol=1e-5)
    assert np.allclose(nodes["ghost"], robot.tool_position(trace.q_ref[k]), atol=1e-5)
    assert np.allclose(nodes["ball"][0], nodes["tool"], atol=1e-6)
    steel_ball = (3 * trace.payload[k] / (4 * np.pi * playback.STEEL_DENSITY)) ** (1 / 3)
    assert nodes["ball"][1] == pytest.approx(steel_ball, rel=1e-5)
    page.close()


def test_live_playback_in_a_browser(browser, trace, robot, tmp_path):
    with MeshcatServer(port=0) as server:
        page = browser.new_page(viewport=VIEWPORT)
        page.goto(server.url)
        page.wait_for_function("() => typeof viewer !== 'undefined' && "
                               "viewer.connection.readyState === 1", timeout=30_000)
        assert play(trace, robot, speed=0.5, server=server, wait=10.0) is server
        page.wait_for_function(READY, timeout=30_000)
        _assert_scene(page, trace.t[-1])  # the clip's time is the run's; played at 0.5
        assert page.evaluate(TIME_SCALE) == [0.5, "0.5"]
        pixels = _robot_pixels(page, tmp_path / "live.png")
        assert pixels > 3000  # measured: 12.7k
        late = browser.new_page(viewport=VIEWPORT)  # a page opened after play returned
        late.goto(server.url)
        late.wait_for_function(READY, timeout=30_000)
        _assert_scene(late, trace.t[-1])
        assert late.evaluate(TIME_SCALE) == [0.5, "0.5"]
        # each page plays the clip once it has the scene (the late page gets the animation
        # after the scene, not first as meshcat's own server sends it). The animator's
        # clock says so while it plays and after: at the end meshcat stops the actions and
        # sets their times back to 0, which a loaded machine may reach before we look.
        # Each page is in front when looked at, as a page behind draws no frames.
        for p in (page, late):
            p.bring_to_front()
            p.wait_for_function("() => viewer.animator.time > 0.05", timeout=30_000)
            assert p.evaluate("() => viewer.animator.time") <= trace.t[-1] + 1e-6
        # played again at another speed, every page takes it; a plain meshcat animation
        # (no timeScale in its options) plays at meshcat's own rate, not the last one's
        play(trace, robot, speed=4.0, server=server)
        for p in (page, late):
            p.wait_for_function("() => viewer.animator.mixer.timeScale === 4", timeout=30_000)
            assert p.evaluate(TIME_SCALE) == [4, "4"]
        from meshcat.animation import Animation
        plain = Animation()
        vis = server.visualizer()
        with plain.at_frame(vis["meshcat/payload"], 30) as frame:
            frame.set_transform(np.eye(4))
        vis.set_animation(plain, play=False)
        for p in (page, late):
            p.wait_for_function("() => viewer.animator.duration === 1", timeout=30_000)
            assert p.evaluate(TIME_SCALE) == [1, "1"]
        page.close()
        late.close()


def test_exported_html_plays_at_the_speed_asked(browser, tmp_path):
    """--speed was ignored with --html: the page always played at trace speed. Then it
    played a clip keyed in page seconds, so that meshcat's time slider read half the run's
    time at --speed 2: the clip is the run's 1 s, played 2 run seconds per second."""
    from puma_ftc import cli

    assert cli.main(["run", "test2-nominal", "--controller", "pid", "--duration", "1",
                     "--html", str(tmp_path / "fast.html"), "--speed", "2"]) == 0
    page = browser.new_page(viewport=VIEWPORT)
    page.goto((tmp_path / "fast.html").as_uri())
    page.wait_for_function(READY, timeout=30_000)
    assert page.evaluate("() => viewer.animator.duration") == pytest.approx(1.0, abs=1e-6)
    assert page.evaluate("() => viewer.animator.time_scrubber.__max") == pytest.approx(1.0)
    assert page.evaluate(TIME_SCALE) == [2, "2"]
    assert _rate(page, 1.0) == pytest.approx(2.0, rel=0.1)  # run s per wall s (measured: 2.00)
    page.close()


@pytest.mark.parametrize("speed, shown", [(0.125, "0.125"), (6.6, "6.6"), (0.004, "0.004")])
def test_a_page_plays_at_any_speed_and_its_control_shows_it(browser, trace, robot, tmp_path,
                                                             speed, shown):
    """meshcat's timeScale control steps by 0.01: 0.125 read 0.13, and 0.004 read 0 (a page
    that looked paused); its step is now fine enough for three digits of the speed."""
    page = browser.new_page(viewport=VIEWPORT)
    page.goto(export_html(trace, tmp_path / "page.html", robot, speed=speed).as_uri())
    page.wait_for_function(READY, timeout=30_000)
    assert page.evaluate(TIME_SCALE) == [speed, shown]
    if speed > 0.1:  # (at 0.004 a frame moves the clip by less than a key)
        assert _rate(page, trace.t[-1]) == pytest.approx(speed, rel=0.1)
    page.close()


def test_cli_exports_html_of_a_saved_run(tmp_path, capsys):
    from puma_ftc import cli

    out = tmp_path / "run"
    assert cli.main(["run", "test2", "--controller", "pid", "--duration", "3.5", "--out", str(out),
                     "--html", str(tmp_path / "a.html")]) == 0
    assert cli.main(["play", str(out), "--html", str(tmp_path / "b.html")]) == 0
    a, b = (tmp_path / "a.html").read_text(), (tmp_path / "b.html").read_text()
    # the same scene from the saved trace as from the run: the same commands and sizes
    # (meshcat's random object UUIDs, base64-encoded inside, are the only difference)
    assert len(a) > 100_000 and len(a) == len(b) and a.count("data:") == b.count("data:")
    assert not playback.external_urls(a)
    assert cli.main(["play", str(tmp_path / "missing")]) == 2
    assert capsys.readouterr().err == (f"puma-ftc: error: no trace at {tmp_path / 'missing'}: "
                                       "no such run directory, nor a file "
                                       f"{tmp_path / 'missing.npz'}\n")
    report = tmp_path / "report"  # a compare report's directory: where its traces are
    assert cli.main(["compare", "test2-nofault", "--controllers", "pid", "--duration", "0.2",
                     "--out", str(report), "--no-plot"]) == 0
    assert cli.main(["play", str(report)]) == 2
    assert "is a compare report without traces: puma-ftc compare --traces (or " \
        "write_report(..., save_traces=True)) writes them, as " \
        f"{report}/traces/<controller>.npz" in capsys.readouterr().err
    assert cli.main(["compare", "test2-nofault", "--controllers", "pid", "--duration", "0.2",
                     "--traces", "--out", str(report), "--no-plot"]) == 0
    assert cli.main(["play", str(report)]) == 2
    assert f"play one of its traces, in {report / 'traces'}: pid.npz" in capsys.readouterr().err
    assert cli.main(["play", str(report / "traces")]) == 2  # the folder of traces itself
    assert capsys.readouterr().err == (f"puma-ftc: error: no trace file at {report}/traces/"
                                       f"trace.npz; the traces in {report}/traces: pid.npz\n")
    with pytest.raises(ValueError, match="neither a run directory nor a .npz trace"):
        Trace.load(report / "table.md")  # a file that exists: not FileNotFoundError
    for argv, message in ((["--speed", "abc"], "argument --speed: must be a positive number, "
                                                "got 'abc'"),  # "invalid _positive_float value"
                          (["--speed", "1e-320", "--html", str(tmp_path / "c.html")],
                           "speed must be a number in"),
                          (["--port", "0", "--html", str(tmp_path / "c.html")],
                           "--port serves a live viewer")):
        with pytest.raises(SystemExit) if "argument" in message else contextlib.nullcontext():
            assert cli.main(["play", str(out), *argv]) == 2
        assert message in capsys.readouterr().err
    assert not (tmp_path / "c.html").exists()


def test_cli_play_refuses_a_bad_trace_before_it_serves(trace, tmp_path, capsys):
    """The live viewer started, printed its URL, then refused the trace."""
    from puma_ftc import cli

    path = tmp_path / "nan.npz"
    _nan_q(trace).save(path)
    before = _listening()
    assert cli.main(["play", str(path), "--port", "0"]) == 2
    out, err = capsys.readouterr()
    assert "non-finite" in err and "Meshcat viewer" not in out + err
    assert _listening() == before


def test_a_trace_that_does_not_name_its_robot_plays_on_its_scenarios(tmp_path):
    """Traces from before meta["robot"]: a UR5 run was drawn on the PUMA."""
    from puma_ftc import cli_playback, robots
    from puma_ftc.generic_scenarios import setup
    from puma_ftc.simulate import simulate

    robot, controller, scenario = setup("ur5-3dof-nofault", "pid")
    ur5 = simulate(robot, controller, scenario, SimOptions(duration=0.2))
    old = dataclasses.replace(ur5, meta={k: v for k, v in ur5.meta.items()
                                         if k not in ("robot", "robot_load")})
    assert cli_playback.robot_of(old).name == robots.load("ur5-3dof").name == ur5.meta["robot"]
    puma = dataclasses.replace(old, meta={**old.meta, "scenario": "test2"})
    assert cli_playback.robot_of(puma).name == "puma560_3dof"
    odd = dataclasses.replace(ur5, meta={**ur5.meta, "scenario": ["not", "a", "name"]})
    assert cli_playback.robot_of(odd).name == "ur5-3dof"  # named: the scenario is not looked at
    assert cli_playback.robot_of(dataclasses.replace(old, meta={**old.meta, "scenario": {}})).name \
        == "puma560_3dof"  # an unhashable scenario: TypeError before


# A page that loads slowly: every drawing command is handled 15 ms late (busy wait, as on a
# slow machine; about 1.4 s for this page). Each frame the viewer draws while the animation
# plays is recorded: its time, the time labels drawn, the moving links drawn twice or never
# (robot and red fault copy: exactly one of them must be drawn).
SLOW_LOAD_RECORDER = """(() => {
    let meshcat;
    Object.defineProperty(window, 'MeshCat', {configurable: true, get: () => meshcat, set: m => {
        meshcat = m;
        const handle = m.Viewer.prototype.handle_command;
        m.Viewer.prototype.handle_command = function (cmd) {
            const end = performance.now() + 15;
            while (performance.now() < end);
            return handle.call(this, cmd);
        };
    }});
    window.__frames = [];
    const drawn = n => n !== undefined && n.object.visible && n.children['<object>'] !== undefined;
    const record = () => {
        requestAnimationFrame(record);
        if (typeof viewer === 'undefined' || !viewer.animator.playing) return;
        try {
            const m = viewer.scene_tree.children.meshcat.children;
            const robot = m.robot.children.visuals.children;
            const fault = m.fault.children.visuals.children;
            window.__frames.push([viewer.animator.time,
                Object.keys(m.labels.children.time.children)
                    .filter(k => drawn(m.labels.children.time.children[k])),
                Object.keys(fault).filter(k => drawn(robot[k]) === drawn(fault[k]))]);
        } catch (e) { window.__frames.push([viewer.animator.time, null, String(e)]); }
    };
    requestAnimationFrame(record);
})()"""
LABELS = """() => Object.entries(viewer.scene_tree.children.meshcat.children.labels.children.time
    .children).filter(([k, n]) => n.object.visible).map(([k, n]) => k)"""


def test_exported_html_plays_right_from_the_start_after_a_slow_load(browser, exported, trace):
    # The reviewer's bug: t = 0 label drawn all through the first playback, over the current
    # one, and links drawn neither as robot nor as fault copy (set_animation ran first, then
    # the scene's t = 0 state overwrote what the already playing animation had shown).
    page = browser.new_page(viewport=VIEWPORT)
    page.add_init_script(SLOW_LOAD_RECORDER)
    page.goto(exported.as_uri())
    page.wait_for_function("() => window.__frames.length > 0 && !viewer.animator.playing",
                           timeout=30_000)
    frames, final = page.evaluate("() => window.__frames"), page.evaluate(LABELS)
    page.close()
    step = 0.5  # s per time label for a 3.5 s run
    wrong = [(round(t, 3), labels, links) for t, labels, links in frames
             if labels is None or links or len(labels) != 1
             or not int(labels[0]) * step - 0.05 <= t < (int(labels[0]) + 1) * step + 0.05]
    assert not wrong, f"{len(wrong)} of {len(frames)} frames wrong: {wrong[:3]} ... {wrong[-3:]}"
    # (a loaded machine drew 26 frames of the 3.5 s clip; an idle one draws many more)
    times = [t for t, _, _ in frames]
    gap = max(np.diff(times), default=0.0)  # a loaded machine's longest pause between frames
    assert len(frames) >= 10 and frames[0][0] < step
    assert frames[-1][0] > trace.t[-1] - max(step, 2 * gap)
    assert final == ["0007"]  # the last frame, clamped when the clip ends


def test_export_html_without_a_robot_draws_the_one_the_trace_ran_on(tmp_path):
    """A UR5 trace given to export_html without a robot was drawn on the PUMA: "the robot
    given for playback is 'puma560_3dof'", though none was given."""
    from puma_ftc.generic_scenarios import setup
    from puma_ftc.simulate import simulate
    robot, controller, scenario = setup("ur5-3dof-nofault", "pid")
    ur5 = simulate(robot, controller, scenario, SimOptions(duration=0.2))
    page = export_html(ur5, tmp_path / "ur5.html")
    assert page.stat().st_size > 100_000
    assert "ur5" in page.read_text().lower()
    own = dataclasses.replace(ur5, meta={**ur5.meta, "robot": None, "robot_load": None})
    with pytest.raises(ValueError, match="does not name the robot it ran on"):
        export_html(own, tmp_path / "own.html")


@pytest.fixture(scope="module")
def ur5_page(tmp_path_factory):
    """(meshcat's own static page, its commands in order, ours) for a 0.3 s UR5 run."""
    from puma_ftc import playback_html, robots
    from puma_ftc.generic_scenarios import setup
    from puma_ftc.simulate import simulate
    ur5, controller, scenario = setup("ur5-3dof-nofault", "pid")
    tr = simulate(ur5, controller, scenario, SimOptions(duration=0.3))
    robot, samples, fps, speed = playback._prepare(tr, robots.load("ur5-3dof", with_geometry=True),
                                                   30.0, 1.0)
    with MeshcatServer(port=0) as server:
        vis, geoms = playback._build_scene(server, robot, samples)
        playback._load_clip(vis, robot, geoms, samples, fps, play=True, speed=speed)
        theirs = vis.static_html()
    commands = [base64.b64decode(b) for b in playback_html._COMMAND.findall(theirs)]
    commands.append(commands.pop(next(k for k, c in enumerate(commands)
                                      if c.startswith(playback_html._SET_ANIMATION))))
    path = tmp_path_factory.mktemp("ur5") / "ur5.html"
    path.write_text(playback_html._titled(playback_html._animation_last(theirs), tr))
    return theirs, commands, path


def _commands_of(page: str) -> list[bytes]:
    """The commands our page hands the viewer, rebuilt from its pieces as its script does."""
    from puma_ftc.playback_html import _VIEWER
    script = page[page.index(_VIEWER):]
    pieces = [base64.b64decode(b) for b in
              re.findall(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]*)"\)',
                         script)]
    order = json.loads(re.search(r"for \(const parts of (\[\[.*?\]\])\)", script).group(1))
    return [b"".join(pieces[k] for k in parts) for parts in order]


def test_a_page_stores_the_copies_meshes_once_and_gives_the_viewer_meshcats_bytes(ur5_page):
    theirs, commands, path = ur5_page
    ours = path.read_text()
    assert _commands_of(ours) == commands  # byte for byte, the animation last
    # the robot, the ghost and the fault copy send the same arrays: stored once
    # (measured: 7.76 -> 3.01 MB; the 2 s run of bench_playback.py 7.9 -> 3.1 MB)
    assert len(ours) < 0.45 * len(theirs)
    assert not playback.external_urls(ours)


INTS = (0, 127, 128, 255, 256, 65535, 65536, 2**32 - 1, 2**32, 2**64 - 1, -1, -32, -33,
        -128, -129, -32768, -32769, -2**31, -2**31 - 1, -2**63)  # each width's bounds


def test_the_payloads_found_in_a_command_are_its_large_strings_arrays_and_exts():
    import random

    import umsgpack  # meshcat's own msgpack

    from puma_ftc.playback_html import SHARED, _payloads
    rng = random.Random(0)
    sizes = (0, 3, 31, 32, 300, SHARED - 1, SHARED, 70_000)
    fixstr = (15, 16, 20, 31)  # ASCII: fixstr lengths of 0x10 ... 0x1f

    def value(depth=0):
        r = rng.random()
        if depth > 2 or r < 0.3:
            return rng.choice([None, True, False, rng.choice(INTS), rng.randint(-2**62, 2**63),
                               rng.random(), "é" * rng.choice(sizes), b"b" * rng.choice(sizes),
                               "p" * rng.choice(fixstr),
                               umsgpack.Ext(rng.randint(1, 40), b"x" * rng.choice(
                                   (1, 2, 4, 8, 16) + sizes))])
        if r < 0.65:
            return [value(depth + 1) for _ in range(rng.choice([0, 3, 16, 20]))]
        return {f"k{i}" * rng.choice([1, 400]): value(depth + 1)
                for i in range(rng.choice([0, 2, 15, 17]))}

    def large(v):
        if isinstance(v, dict):
            return [p for k, x in v.items() for p in large(k) + large(x)]
        if isinstance(v, list):
            return [p for x in v for p in large(x)]
        raw = v.encode() if isinstance(v, str) else v.data if isinstance(v, umsgpack.Ext) else v
        return [raw] if isinstance(raw, bytes) and len(raw) >= SHARED else []

    for k in range(600):
        v = value()
        data = umsgpack.packb(v, force_float_precision="single" if k % 2 else "double")
        assert [data[a:b] for a, b in _payloads(data)] == large(v)
    # the widths umsgpack never writes for these values: array32 and map32 of a few items
    big = b"\xc5\x04\x00" + b"z" * SHARED  # bin16 of 1024 bytes
    assert _payloads(b"\xdd\x00\x00\x00\x02\x01" + big) == [(9, 9 + SHARED)]
    assert _payloads(b"\xdf\x00\x00\x00\x01\xa1k" + big) == [(10, 10 + SHARED)]
    # not one msgpack value: nothing split (a reserved byte, cut short, bytes after, too deep)
    for bad in (b"\xc1", b"\x92\x01", b"\x01\x02", big + b"\x00", big[:-1],
                b"\x91" * 5000 + big):
        assert _payloads(bad) == [], bad[:8]


# What the viewer is handed: each command's length, byte offset in its buffer, and FNV-1a.
RECEIVED_RECORDER = """(() => {
    let meshcat;
    window.__received = [];
    Object.defineProperty(window, 'MeshCat', {configurable: true, get: () => meshcat, set: m => {
        meshcat = m;
        const handle = m.Viewer.prototype.handle_command_bytearray;
        m.Viewer.prototype.handle_command_bytearray = function (bytes) {
            let h = 0x811c9dc5;
            for (let i = 0; i < bytes.length; i++) h = Math.imul(h ^ bytes[i], 0x01000193) >>> 0;
            window.__received.push([bytes.length, bytes.byteOffset, h]);
            return handle.call(this, bytes);
        };
    }});
})()"""


def _fnv1a(data: bytes) -> int:
    h = 0x811C9DC5
    for byte in data:
        h = ((h ^ byte) * 0x01000193) & 0xFFFFFFFF
    return h


def test_a_mesh_robots_page_draws_every_copy_from_the_shared_arrays(browser, ur5_page):
    page = browser.new_page(viewport=VIEWPORT)
    errors = []
    page.on("console", lambda m: m.type == "error" and errors.append(m.text))
    page.add_init_script(RECEIVED_RECORDER)
    page.goto(ur5_page[2].as_uri())
    page.wait_for_function("() => viewer.animator.actions.length > 0", timeout=30_000)
    # the page's own script hands the viewer meshcat's commands, in order, each whole in a
    # buffer of its own
    assert page.evaluate("() => window.__received") == [[len(c), 0, _fnv1a(c)]
                                                        for c in ur5_page[1]]
    counts = page.evaluate("""() => { const m = viewer.scene_tree.children.meshcat.children;
        const count = g => Object.fromEntries(Object.entries(m[g].children.visuals.children)
            .map(([k, n]) => [k, n.children['<object>'].object.geometry
                              .attributes.position.count]));
        return {robot: count('robot'), ghost: count('ghost'), fault: count('fault')}; }""")
    assert not errors, errors
    assert counts["ghost"] == counts["fault"] and counts["ghost"].items() <= counts["robot"].items()
    assert len(counts["ghost"]) >= 3 and min(counts["ghost"].values()) > 100
    page.evaluate("() => { viewer.animator.pause(); viewer.animator.seek(0.1); }")
    page.evaluate(NEXT_FRAME)
    assert _robot_pixels(page, ur5_page[2].with_suffix(".png")) > 3000
    page.close()


LEGEND_BOXES = """() => [document.getElementById('puma-ftc-legend'),
    ...document.getElementById('puma-ftc-legend').children]
    .map(e => e.getBoundingClientRect().toJSON())"""


def test_more_fault_switches_than_the_clip_draws_are_drawn_first_and_warned_of(
        robot, tmp_path, monkeypatch, capsys):
    """A fault switching more often than MAX_FRAMES times lost every frame of its own (the
    4 ms pulses of a 10 s run were drawn as a 20 ms beat, silently): the first MAX_FRAMES
    switches are frames, and a warning says from when the drawing is only at the frames."""
    from puma_ftc import cli, faults
    from puma_ftc.scenarios import get_scenario
    flicker = faults.Intermittent(U0=300.0, onset=0.1, period=0.1, duty=0.5, joints=(2,), n=3)
    tr = run(get_scenario("test2-nominal").replace(fault=flicker), "pid",
             options=SimOptions(duration=1.52))
    switches = np.flatnonzero(np.diff(tr.fault_active[:, 2])) + 1  # 29, at 0.1, 0.15, ...
    monkeypatch.setattr(playback, "MAX_FRAMES", 10)
    samples = playback._checked(tr, robot)
    with MeshcatServer(port=0) as server:
        vis, geoms = playback._build_scene(server, robot, samples)
        with pytest.warns(UserWarning) as caught:
            frames = playback._frames(robot, geoms, samples, 1 / 6.6)  # none at a switch
    assert str(caught[0].message) == (
        f"the faults start or stop at {switches.size} samples between the clip's frames: it "
        f"draws the first 10 where they fall, and from t = {tr.t[switches[10]]:.4g} s on the "
        "faults only as they are at its frames, 152 ms of the run apart (a fault switching "
        "faster is not drawn as it ran)")
    assert set(tr.t[switches[:10]]) <= set(frames.times)
    assert not set(tr.t[switches[10:]]) & set(frames.times)
    monkeypatch.setattr(playback, "MAX_FRAMES", switches.size)  # exactly as many: all drawn
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # and no warning
        assert set(tr.t[switches]) <= set(playback._frames(robot, geoms, samples, 1 / 6.6).times)
    # the command's warning is a warning still (recorded here), and on the command line it
    # reads as the command's own, not as Python's file and line; 4 ms pulses for 6.5 s
    (tmp_path / "mine.py").write_text(
        "from puma_ftc import faults\nfrom puma_ftc.scenarios import get_scenario\n"
        "def flicker(duration=6.5, period=0.004):\n"
        "    return get_scenario('test2-nominal', duration=duration).replace(fault=faults."
        "Intermittent(U0=300.0, onset=0.1, period=period, duty=0.5, joints=(2,), n=3))\n")
    command = ["run", f"{tmp_path / 'mine.py'}:flicker", "--controller", "pid", "--html",
               str(tmp_path / "f.html"), "--speed", "6.6"]
    with pytest.warns(UserWarning, match="the faults start or stop at 704 samples between"):
        assert cli.main([*command[:-4], "--duration", "1.52", *command[-4:]]) == 0
    import subprocess
    import sys
    done = subprocess.run([sys.executable, "-m", "puma_ftc", *command], capture_output=True,
                          text=True, timeout=120, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert re.match(r"puma-ftc: warning: the faults start or stop at 3\d{3} samples between "
                    r"the clip's frames: it draws the first 3000 where they fall", done.stderr)
    assert "UserWarning" not in done.stderr


FAULT_SHOWN = """(t) => { viewer.animator.pause(); viewer.animator.seek(t);
    const links = viewer.scene_tree.children.meshcat.children.fault.children.visuals.children;
    return Object.keys(links).filter(k => links[k].object.visible).sort(); }"""


def test_a_fault_shorter_than_a_frame_shows_in_the_browser_while_it_lasts(browser, robot,
                                                                           tmp_path):
    """The 20 ms fault of joint 2 (1.005-1.025 s), played at speed 0.1: joint 2's links as
    the fault copy from its onset until it clears, and only then."""
    page = browser.new_page(viewport=VIEWPORT)
    page.goto(export_html(_pulse_run(), tmp_path / "pulse.html", robot, speed=0.1).as_uri())
    page.wait_for_function(READY, timeout=30_000)
    shown = {t: page.evaluate(FAULT_SHOWN, t) for t in (1.0, 1.004, 1.006, 1.024, 1.026)}
    page.close()
    assert shown == {1.0: [], 1.004: [], 1.006: ["link2_0", "link2_1"],
                     1.024: ["link2_0", "link2_1"], 1.026: []}


def test_the_page_says_what_each_colour_shows_in_any_window(browser, exported):
    page = browser.new_page(viewport=VIEWPORT)
    page.goto(exported.as_uri())
    page.wait_for_function(READY, timeout=30_000)
    text = page.inner_text("#puma-ftc-legend")
    for words in ("arm: measured q(t)", "desired qd(t)", "faulty actuator's link",
                  "payload m0(t) (steel)", "measured tool path", "desired tool path"):
        assert words in " ".join(text.split()), text
    for width, height in ((800, 600), (1800, 500), (600, 900), (360, 740)):
        page.set_viewport_size({"width": width, "height": height})
        page.evaluate(NEXT_FRAME)
        strip, *entries = page.evaluate(LEGEND_BOXES)
        assert len(entries) == len(playback_look.LEGEND_ENTRIES)
        # whole in the window, at its foot, centred; no entry cut (they wrap instead)
        assert 0 <= strip["left"] and strip["right"] <= width and strip["bottom"] <= height
        assert abs(strip["left"] + strip["right"] - width) <= 2
        assert strip["top"] > (0.8 if width >= height else 0.6) * height, (width, height)
        for e in entries:
            assert strip["left"] <= e["left"] and e["right"] <= strip["right"] + 0.5, (width, e)
    # its words are seen: dark pixels on its light ground (the swatches alone: 36)
    shot = _image(page)[int(strip["top"]) + 1:int(strip["bottom"]) - 1,
                        int(strip["left"]) + 1:int(strip["right"]) - 1]
    assert (shot @ [0.2126, 0.7152, 0.0722] < 0.2).sum() > 400
    # each swatch in the colour the scene draws it in (the ghost more opaque, on white)
    swatches = page.evaluate("""() => [...document.getElementById('puma-ftc-legend').children]
        .map(e => [e.innerText, e.querySelector('i') && getComputedStyle(e.querySelector('i'))
                   .backgroundColor])""")
    rgb = lambda c: [(c >> 16) & 255, (c >> 8) & 255, c & 255] if isinstance(c, int) \
        else [round(255 * x) for x in c[:3]]
    drawn = {"arm: measured": None, "desired qd": rgb(playback.GHOST_RGBA),
             "faulty actuator": rgb(playback.FAULT_RGBA), "payload": rgb(playback.PAYLOAD_COLOR),
             "measured tool path": rgb(playback.ACTUAL_COLOR),
             "desired tool path": rgb(playback.DESIRED_COLOR)}
    assert len(swatches) == len(drawn)
    for (words, shown), (start, color) in zip(swatches, drawn.items()):
        assert " ".join(words.split()).startswith(start), (words, start)
        assert (shown and [int(x) for x in re.findall(r"[\d.]+", shown)[:3]]) == color, words
    # each swatch big enough to see, the ghost's half opaque, the others opaque
    sizes = page.evaluate("""() => [...document.querySelectorAll('#puma-ftc-legend i')]
        .map(i => [i.getBoundingClientRect().width, i.getBoundingClientRect().height])""")
    assert len(sizes) == 5 and all(w >= 10 and h >= 2 for w, h in sizes), sizes
    alphas = [float(re.findall(r"[\d.]+", c)[3]) if c.startswith("rgba") else 1.0
              for _, c in swatches[1:]]
    assert alphas[0] >= 0.5 and alphas[1:] == [1.0] * 4, alphas
    # the mouse reaches the view through it (meshcat's orbit controls)
    assert page.evaluate("() => getComputedStyle(document.getElementById('puma-ftc-legend'))"
                         ".pointerEvents") == "none"
    # it is seen: its words change the pixels under it; and meshcat's controls, opened in a
    # small window, are drawn over it
    page.set_viewport_size({"width": 568, "height": 320})
    page.get_by_text("Open Controls").click()
    page.evaluate("() => viewer.animator.pause()")
    page.evaluate(NEXT_FRAME)
    strip, panel = page.evaluate("""() => [document.getElementById('puma-ftc-legend'),
        document.querySelector('.dg.main')].map(e => e.getBoundingClientRect().toJSON())""")
    shown = _image(page)
    page.evaluate("() => document.getElementById('puma-ftc-legend').style.visibility = 'hidden'")
    page.evaluate(NEXT_FRAME)
    changed = np.abs(shown - _image(page)).max(axis=-1) > 0.2
    rows, cols = np.nonzero(changed)
    assert changed.sum() > 500
    assert rows.min() >= strip["top"] - 1 and cols.min() >= strip["left"] - 1
    top, left = max(strip["top"], panel["top"]), max(strip["left"], panel["left"])
    bottom, right = min(strip["bottom"], panel["bottom"]), min(strip["right"], panel["right"])
    assert bottom - top > 20 and right - left > 100  # they overlap there, and the panel
    # (but its first 10 px, where its rows leave a margin) hides the legend
    assert not changed[int(top) + 1:int(bottom) - 1, int(left) + 10:int(right) - 1].any()
    page.close()


def _listed(html: str) -> list:
    """The legend entries ``html`` lists, by their words, in the order it lists them."""
    found = [(html.find(words), what) for what, words in playback_look.LEGEND_ENTRIES]
    return [what for at, what in sorted(found) if at >= 0]


ALL = [what for what, _ in playback_look.LEGEND_ENTRIES]


def test_the_legend_lists_only_what_the_run_draws(trace, robot, tmp_path, monkeypatch):
    """No red-link entry for a run in which no actuator is faulty, no ball's for one without
    a payload: every page listed all six. For the HTML page, play's own server and the
    CLI's viewer, whose server starts before the run."""
    runs = {name: run(name, "pid", options=SimOptions(duration=duration))
            for name, duration in (("test2-nofault", 0.3), ("test2-nominal", 0.3),
                                   ("test2-nopayload", 3.1))}  # its faults: at 2 and 3 s
    runs["test2"] = trace
    without = {"test2": [], "test2-nofault": ["fault"], "test2-nopayload": ["payload"],
               "test2-nominal": ["fault", "payload"]}
    for name, tr in runs.items():
        assert _listed(playback_look.legend_of(tr)) == [w for w in ALL if w not in without[name]]
    # a payload taken off before the end, a fault on the last joint only
    part = types.SimpleNamespace(payload=np.r_[np.zeros(5), 1.0, np.zeros(5)],
                                 fault_active=np.zeros((11, 3), bool))
    part.fault_active[7:9, 2] = True
    assert _listed(playback_look.legend_of(part)) == ALL
    part.fault_active[:], part.payload[:] = False, 0.0
    assert _listed(playback_look.legend_of(part)) == ["arm", "ghost", "actual", "desired"]
    assert _listed(playback_look.legend_html()) == ALL
    assert _listed(playback_look.legend_html(["desired", "arm"])) == ["arm", "desired"]
    assert _listed(playback_look.legend_html("fault")) == ["fault"]  # one name, not letters
    with pytest.raises(ValueError, match="no legend entry 'faults' .known: arm, ghost, fault"):
        playback_look.legend_html(["faults"])
    nominal = runs["test2-nominal"]
    page = export_html(nominal, tmp_path / "nominal.html", robot).read_text()
    assert _listed(page) == ["arm", "ghost", "actual", "desired"]
    with contextlib.redirect_stdout(io.StringIO()), play(nominal, robot, port=0) as own:
        assert _listed(page_of(own.url)) == ["arm", "ghost", "actual", "desired"]
    # the CLI's viewer: its server (cli_playback.serve) lists all, until watch knows the run
    from puma_ftc import cli_playback
    seen = []

    def look(tr, robot, server, **kwargs):  # instead of waiting for a browser
        seen.append(page_of(server.url))
        raise KeyboardInterrupt

    monkeypatch.setattr(playback, "play", look)
    server = cli_playback.serve(0)
    assert _listed(page_of(server.url)) == ALL
    with contextlib.redirect_stdout(io.StringIO()):
        assert cli_playback.watch(nominal, server, 1.0, False, robot) == 0
    assert [_listed(p) for p in seen] == [["arm", "ghost", "actual", "desired"]]


def test_a_servers_overlay_can_be_set_later():
    with MeshcatServer(port=0) as server:
        assert server.overlay == "" and "puma-ftc-legend" not in page_of(server.url)
        server.overlay = playback_look.legend_html()
        assert server.overlay == playback_look.legend_html()
        for path in ("", "index.html"):
            assert page_of(server.url + path).count('id="puma-ftc-legend"') == 1
        with pytest.raises(TypeError, match="overlay must be a str of HTML, got bytes"):
            server.overlay = b"<p>"
        assert server.overlay == playback_look.legend_html()  # unchanged, as the page
        assert page_of(server.url).count('id="puma-ftc-legend"') == 1
        server.overlay = ""
        assert "puma-ftc-legend" not in page_of(server.url)
    with pytest.raises(RuntimeError, match="is closed"):
        server.overlay = "<p>"


def test_the_clip_is_keyed_in_run_seconds_and_its_speed_sent_beside_it(trace, robot):
    """At --speed 2 the clip was keyed in page seconds (its keys halved), so meshcat's
    slider read half the run's time: the keys are the run's; the speed is options.timeScale,
    which every page of ours (the server's, however spelled; the HTML page) sets, once."""
    import umsgpack

    from puma_ftc import playback_html
    from puma_ftc.meshcat_server import TIME_SCALE_SCRIPT, VIEWER, with_time_scale

    samples = playback._checked(trace, robot)
    with MeshcatServer(port=0) as server:
        vis, geoms = playback._build_scene(server, robot, samples)
        playback._load_clip(vis, robot, geoms, samples, 30.0, play=True, speed=2.0)
        stored = [base64.b64decode(b) for b in playback_html._COMMAND.findall(vis.static_html())]
        command, = (umsgpack.unpackb(c) for c in stored
                    if c.startswith(playback_html._SET_ANIMATION))
        for path in ("", "index.html", "%69ndex.html"):
            page = page_of(server.url + path)
            assert page.count(TIME_SCALE_SCRIPT) == 1
            assert page.index(TIME_SCALE_SCRIPT) < page.index(VIEWER)
    assert command["type"] == "set_animation"
    assert command["options"] == {"play": True, "repetitions": 1, "timeScale": 2.0}
    clip = command["animations"][0]["clip"]
    end = max(t["keys"][-1]["time"] for t in clip["tracks"]) / clip["fps"]
    assert end == pytest.approx(trace.t[-1] - trace.t[0])  # the run's seconds, not half
    for page in ("<body><script>var viewer = 1;</script></body>", VIEWER + VIEWER):
        with pytest.raises(RuntimeError, match="cannot set its playback speed"):
            with_time_scale(page)


def test_a_playback_servers_page_carries_the_legend_and_a_plain_servers_does_not(trace, robot):
    with playback.new_server(0) as ours, MeshcatServer(port=0) as plain:
        # the page however spelled (meshcat's file without the legend, by the files' route)
        for path in ("", "index.html", "./index.html", "%69ndex.html", "js/../index.html", "."):
            page = page_of(ours.url + path)
            assert page.count('id="puma-ftc-legend"') == 1 and "MeshCat.Viewer" in page
            # first in the body: meshcat's controls, drawn after it, go over it
            assert page.index("<body>") < page.index('id="puma-ftc-legend"') \
                < page.index('id="meshcat-pane"')
            assert "puma-ftc-legend" not in page_of(plain.url + path)
            head = NO_PROXY.open(urllib.request.Request(ours.url + path, method="HEAD"),
                                 timeout=5)
            assert head.status == 200 and head.read() == b""
            assert int(head.headers["Content-Length"]) == len(page.encode())
            assert "no-store" in head.headers["Cache-Control"]
            assert "Etag" not in head.headers  # by either route (HEAD's was of no body)
        assert NO_PROXY.open(ours.url + "main.min.js", timeout=5).read().startswith(b"/*")
    from puma_ftc import cli_playback
    with cli_playback.serve(0) as served:  # run --meshcat's and play's server
        assert "puma-ftc-legend" in page_of(served.url)
    with contextlib.redirect_stdout(io.StringIO()), play(trace, robot, port=0) as own:
        assert "puma-ftc-legend" in page_of(own.url)  # play's own server
    with pytest.raises(TypeError, match="overlay must be a str of HTML, got bytes"):
        MeshcatServer(port=0, overlay=b"<p>")
    for page in ("<html><p>no body</p></html>", "<head><script>'<body>'</script></head>"):
        with pytest.raises(RuntimeError, match="no <body> before its scripts"):
            overlaid(page, "<b>x</b>")
    assert overlaid("<body>a</body>", "") == "<body>a</body>"
    assert overlaid('<BODY class="x">a<script>"<body>"</script></body>', "<b>") \
        == '<BODY class="x">\n<b>a<script>"<body>"</script></body>'
