"""A Meshcat server that listens on 127.0.0.1 only, in a thread of this process.

meshcat-python 0.3.2's ``ZMQWebSocketBridge`` serves its web page on all interfaces (its
``host`` argument changes only the zmq side) and silently moves to the next port when one
is taken. :class:`MeshcatServer` reuses the bridge's logic with both sockets bound to
loopback, raises :class:`PortInUseError` naming a taken port, and shuts down cleanly
(``Visualizer.close()`` raises AttributeError in 0.3.2, so client sockets are closed here).

It answers only requests addressed to a loopback name (the ``Host`` header 127.0.0.1,
localhost or [::1], any port): a page elsewhere that rebinds its own domain name to
127.0.0.1 (DNS rebinding) would otherwise read the scene, since the browser then counts the
page and the server as one origin. Others get 403 (tornado itself answers some malformed
Hosts, and a doubled one, with 400).

Its pages play an animation at the rate a :class:`TimedSetAnimation` asks (meshcat 0.3.2
has no such option): :data:`TIME_SCALE_SCRIPT`.
"""

from __future__ import annotations

import asyncio
import contextlib
import errno
import io
import os
import re
import threading
import time
from pathlib import Path

import meshcat
import numpy as np
import zmq
from meshcat.commands import SetAnimation
from meshcat.servers.tree import SceneTree, walk
from meshcat.servers.zmqserver import (VIEWER_HTML, VIEWER_ROOT, StaticFileHandlerNoCache,
                                       WebSocketHandler, ZMQWebSocketBridge)
from tornado import httpserver, ioloop, netutil, web
from tornado.websocket import WebSocketClosedError
from zmq.eventloop.zmqstream import ZMQStream

LOOPBACK = "127.0.0.1"
DEFAULT_PORT = 7000  # meshcat's own default web port


class PortInUseError(OSError):
    """A port the Meshcat server was asked to use is taken (it never moves to another):
    ``errno`` EADDRINUSE, ``strerror`` the message, which ``str()`` gives alone."""

    def __str__(self) -> str:  # not OSError's "[Errno 98] ..."
        return str(self.strerror)


def _raise_bind_error(exc, port, what: str):
    if exc.errno == errno.EADDRINUSE:
        raise PortInUseError(errno.EADDRINUSE, f"{what} port {port} on {LOOPBACK} is already in "
                             "use; choose another (0 picks any free port)") from exc
    raise exc


def _write(websocket, pool, message) -> None:
    """Send ``message`` to ``websocket``, dropping it from ``pool`` if it has closed."""
    try:
        future = websocket.write_message(message, binary=True)
    except WebSocketClosedError:
        pool.discard(websocket)
        return
    if future is not None:  # tornado >= 5: a write that fails later drops it too
        future.add_done_callback(lambda f: f.exception() and pool.discard(websocket))


LOOPBACK_NAMES = frozenset({"127.0.0.1", "localhost", "[::1]"})
"""The ``Host`` names the server answers (with any port)."""


class _LoopbackOnly:
    """A handler mixin: answer 403, saying why, unless the request was addressed to a
    loopback name (DNS rebinding); nothing is logged (a page elsewhere could fill the
    terminal). Before anything else: for the websocket, before the handshake."""

    def prepare(self):
        if self.request.host_name not in LOOPBACK_NAMES:
            self.set_status(403)
            self.set_header("Content-Type", "text/plain; charset=UTF-8")
            self.finish("puma-ftc's Meshcat server answers only requests addressed to "
                        "127.0.0.1, localhost or [::1]\n")  # not the Host: no echo


NO_CACHE = "no-store, no-cache, must-revalidate, max-age=0"  # meshcat's static files' too


def _send_page(handler, bridge, include_body: bool = True) -> None:
    """meshcat's page with the server's overlay (``bridge.page``, read per request: the
    overlay can change), never cached; the body only if ``include_body`` (not for HEAD)."""
    page = bridge.page.encode("utf-8")
    handler.set_header("Content-Type", "text/html; charset=UTF-8")
    handler.set_header("Content-Length", len(page))
    handler.set_header("Cache-Control", NO_CACHE)
    if include_body:
        handler.write(page)


class _Page(_LoopbackOnly, web.RequestHandler):
    """meshcat's page, with the server's overlay (GET and HEAD), never cached."""

    def initialize(self, bridge):
        self.bridge = bridge

    def head(self):
        _send_page(self, self.bridge, include_body=False)

    def get(self):
        _send_page(self, self.bridge)

    def compute_etag(self):
        return None  # never cached; and HEAD's would be of an empty body, not the page's


class _LoopbackFiles(_LoopbackOnly, StaticFileHandlerNoCache):
    """meshcat's files; its page, however the path spells it (``./index.html``,
    ``%69ndex.html``, ``js/../``), as :class:`_Page` serves it: with the overlay."""

    def initialize(self, bridge, **kwargs):
        super().initialize(**kwargs)
        self.bridge, self._page = bridge, False

    def get(self, path, include_body=True):
        root = os.path.abspath(self.root)
        if os.path.abspath(os.path.join(root, path)) in (root, os.path.join(root, VIEWER_HTML)):
            self._page = True
            return _send_page(self, self.bridge, include_body)
        return super().get(path, include_body)

    def compute_etag(self):
        return None if self._page else super().compute_etag()  # the page: no file's ETag


_BODY = re.compile(r"<body\b[^>]*>", re.I)


def _page_with(overlay) -> str:
    """meshcat's page with ``overlay`` and :data:`TIME_SCALE_SCRIPT`; TypeError unless
    ``overlay`` is a str."""
    if not isinstance(overlay, str):
        raise TypeError(f"overlay must be a str of HTML, got {type(overlay).__name__}")
    page = Path(VIEWER_ROOT, VIEWER_HTML).read_text(encoding="utf-8")
    return overlaid(with_time_scale(page), overlay)


VIEWER = 'var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));'
"""The line of meshcat's pages (the server's and ``static_html()``'s) that makes the viewer."""

TIME_SCALE_SCRIPT = """try {  // puma-ftc: set_animation's options.timeScale (clip s per s)
    const load = MeshCat.Viewer.prototype.set_animation;
    MeshCat.Viewer.prototype.set_animation = function (animations, options) {
        load.call(this, animations, options);
        const scale = (options || {}).timeScale, animator = this.animator;
        if (typeof scale !== "number" || !(scale > 0)) return;
        animator.mixer.timeScale = scale;  // the mixer load() made; its control shows it,
        const folder = (animator.folder.__folders || {})["default"];  // to 3 digits at least
        const step = Math.min(0.01, Number(`1e${Math.floor(Math.log10(scale)) - 2}`));
        for (const c of folder ? folder.__controllers : [])
            if (c.property === "timeScale") c.step(step).updateDisplay();
    };
} catch (e) { console.error("puma-ftc: playback speed unavailable", e); }"""
"""Script run before the viewer is made: a ``set_animation`` command whose options hold a
positive ``timeScale`` plays its clip at that rate (three.js's ``AnimationMixer.timeScale``,
which meshcat's Animations folder shows and lets one change, in steps fine enough to show
three digits of it: meshcat's own step of 0.01 showed 0.125 as 0.13, and 0.004 as 0).
meshcat 0.3.2 ignores the option; with it, a clip's times stay the run's own, and so do the
folder's time slider and its ``time`` (playback at ``--speed 2`` keyed in page seconds read
half the run's time). A script that failed would leave the page without its viewer: it
logs the error and plays at meshcat's own rate."""


class TimedSetAnimation(SetAnimation):
    """meshcat's ``set_animation`` command of ``animation`` (a meshcat Animation, started at
    once if ``play``) with ``options.timeScale``: a page of :class:`MeshcatServer` (or one
    given :func:`with_time_scale`) plays the clip ``time_scale`` of its seconds per second
    (:data:`TIME_SCALE_SCRIPT`); send it with ``Visualizer.window.send``."""

    __slots__ = ["time_scale"]

    def __init__(self, animation, play: bool, time_scale: float):
        super().__init__(animation, play=play)
        self.time_scale = time_scale

    def lower(self) -> dict:
        """The command as meshcat sends it (msgpack'd), ``options`` with ``timeScale``."""
        command = super().lower()
        command["options"]["timeScale"] = self.time_scale
        return command


def with_time_scale(page: str) -> str:
    """``page`` (meshcat's HTML) with :data:`TIME_SCALE_SCRIPT` run just before its viewer is
    made (:data:`VIEWER`); RuntimeError unless the page makes it exactly once."""
    if page.count(VIEWER) != 1:
        raise RuntimeError("meshcat's page does not make its viewer as meshcat 0.3.2 does: "
                           "cannot set its playback speed")
    return page.replace(VIEWER, f"{TIME_SCALE_SCRIPT}\n{VIEWER}")


def overlaid(page: str, overlay: str) -> str:
    """``page`` (meshcat's HTML) with ``overlay`` (HTML) first in its body, so that what
    meshcat draws later (its controls) is drawn over it; RuntimeError if the page has no
    ``<body>`` before its first script (not laid out as meshcat 0.3.2 writes it: a
    ``<body`` inside a script is not the tag)."""
    if not overlay:
        return page
    body = _BODY.search(page)
    script = page.lower().find("<script")
    if body is None or 0 <= script < body.start():
        raise RuntimeError("meshcat's page has no <body> before its scripts (meshcat 0.3.2 "
                           "writes one): cannot add to it")
    return page[:body.end()] + "\n" + overlay + page[body.end():]


class _QuietWebSocket(_LoopbackOnly, WebSocketHandler):
    """meshcat's websocket, without a print per open and close."""

    def open(self):
        self.bridge.websocket_pool.add(self)
        self.bridge.send_scene(self)

    def on_close(self):
        self.bridge.websocket_pool.discard(self)


class _LoopbackBridge(ZMQWebSocketBridge):
    """meshcat's zmq-to-websocket bridge (scene tree, commands, ``get_scene``) on sockets we
    bound to 127.0.0.1: its ``__init__``, which listens on all interfaces, is skipped."""

    def __init__(self, zmq_socket, zmq_url: str, web_url: str, page: str):  # no super().__init__()
        self.page = page
        self.host, self.websocket_pool, self.tree = LOOPBACK, set(), SceneTree()
        self.app, self.ioloop = self.make_app(), ioloop.IOLoop.current()
        self.zmq_socket, self.zmq_url, self.web_url = zmq_socket, zmq_url, web_url
        self.zmq_stream = ZMQStream(zmq_socket)
        self.zmq_stream.on_recv(self.handle_zmq)

    def send_scene(self, websocket):
        """The scene to a browser that connects, animations last: meshcat sends each node's
        animation with it, root first, so the clip (stored at /meshcat) would start before
        the objects it animates exist (see :mod:`puma_ftc.playback`)."""
        animations = []
        for node in walk(self.tree):
            for message in (node.object, *node.properties, node.transform):
                if message is not None:
                    _write(websocket, self.websocket_pool, message)
            if node.animation is not None:
                animations.append(node.animation)
        for message in animations:
            _write(websocket, self.websocket_pool, message)

    def forward_to_websockets(self, frames):
        """Forward a command to every open browser; a closed one is dropped, not raised
        about (closing a tab printed thousands of WebSocketClosedError tracebacks)."""
        _cmd, _path, data = frames
        for websocket in list(self.websocket_pool):
            _write(websocket, self.websocket_pool, data)

    def make_app(self):
        return web.Application([
            (r"/static/(?:index\.html)?", _Page, {"bridge": self}),
            (r"/static/(.*)", _LoopbackFiles,
             {"path": VIEWER_ROOT, "default_filename": VIEWER_HTML, "bridge": self}),
            (r"/", _QuietWebSocket, {"bridge": self})], log_function=lambda handler: None)


def _checked_port(port, name: str) -> int:
    """``port`` if it is an int (not a bool) in 0 ... 65535 (0: any free one)."""
    if isinstance(port, (bool, np.bool_)) or not isinstance(port, (int, np.integer)) \
            or not 0 <= port <= 65535:
        raise ValueError(f"{name} must be an integer in 0 ... 65535 (0: any free one), "
                         f"got {port!r}")
    return int(port)


class MeshcatServer(contextlib.AbstractContextManager):
    """A Meshcat server on 127.0.0.1 only, in a thread; ``url`` is its page. ``port``: web port
    (None: 7000, 0: any free one); ``zmq_port``: command port (None: any free one);
    ``overlay``: HTML put first in the page's body, under meshcat's controls (playback's
    colour legend; :func:`overlaid`), settable later (:attr:`overlay`). A taken port raises
    :class:`PortInUseError`, one that is not an integer in 0 ... 65535 a ValueError. Stop
    it with :meth:`close` or a ``with`` block."""

    def __init__(self, port: int | None = None, zmq_port: int | None = None, overlay: str = ""):
        port = DEFAULT_PORT if port is None else _checked_port(port, "port")
        zmq_port = None if zmq_port is None else _checked_port(zmq_port, "zmq_port")
        self._overlay, page = overlay, _page_with(overlay)
        try:
            sockets = netutil.bind_sockets(port, address=LOOPBACK)
        except OSError as exc:
            _raise_bind_error(exc, port, "web")
        self._context = zmq.Context()  # our own: term() in close() waits for libzmq's closing
        self._zmq = self._context.socket(zmq.REP)
        try:
            self._zmq.bind(f"tcp://{LOOPBACK}:{'*' if zmq_port is None else zmq_port}")
        except zmq.ZMQError as exc:
            self._zmq.close(linger=0)
            self._context.term()
            for sock in sockets:
                sock.close()
            _raise_bind_error(exc, zmq_port, "zmq")
        self.zmq_url = self._zmq.getsockopt_string(zmq.LAST_ENDPOINT)
        self.port = sockets[0].getsockname()[1]
        self.url = f"http://{LOOPBACK}:{self.port}/static/"
        self._clients, self._ready = [], threading.Event()
        self._start, self._abandoned, self._error = threading.Lock(), False, None
        self._thread = threading.Thread(target=self._serve, args=(sockets, page), daemon=True,
                                        name=f"meshcat-server-{self.port}")
        self._thread.start()
        self._ready.wait(timeout=self.START_TIMEOUT)
        with self._start:  # the thread either has started serving, or never will
            failed = self._error is not None or not self._ready.is_set()
            self._abandoned = failed
        if failed:
            self._zmq.close(linger=0)
            self._context.term()
            for sock in sockets:
                sock.close()
            why = f": {self._error!r}" if self._error is not None else \
                f" within {self.START_TIMEOUT:g} s"
            raise RuntimeError(f"the Meshcat server thread for {self.url} did not start{why}") \
                from self._error

    @property
    def overlay(self) -> str:
        """The HTML first in the page's body. Set it to change the page served from then on
        (a page already open keeps what it got): TypeError unless a str, RuntimeError once
        the server is closed."""
        return self._overlay

    @overlay.setter
    def overlay(self, html: str) -> None:
        self._check_open()
        self.bridge.page = _page_with(html)
        self._overlay = html

    START_TIMEOUT = 10.0
    """Seconds to wait for the server thread to start serving."""

    def _serve(self, web_sockets, page: str) -> None:
        """The server thread: set up, then serve until closed. It gives up untouched if the
        caller stopped waiting first, and hands a set-up error back to the caller."""
        with self._start:
            if self._abandoned:  # the caller timed out and closed the sockets
                return
            try:
                asyncio.set_event_loop(asyncio.new_event_loop())
                self._loop = ioloop.IOLoop.current()
                self.bridge = _LoopbackBridge(self._zmq, self.zmq_url, self.url, page)
                self._http = httpserver.HTTPServer(self.bridge.app)
                self._http.add_sockets(web_sockets)
            except Exception as exc:  # raised by the caller, not printed by the thread
                self._error = exc
                asyncio.get_event_loop().close()
                return
            finally:
                self._ready.set()
        self._loop.start()
        self._loop.close(all_fds=True)

    def _shutdown(self) -> None:
        self._http.stop()
        for ws in list(self.bridge.websocket_pool):
            ws.close()
        self.bridge.zmq_stream.close(linger=0)
        self._loop.stop()

    def visualizer(self) -> meshcat.Visualizer:
        """A ``meshcat.Visualizer`` talking to this server (closed with the server);
        RuntimeError once the server is closed (its requests would wait forever)."""
        self._check_open()
        with contextlib.redirect_stdout(io.StringIO()):  # ViewerWindow prints the URL
            vis = meshcat.Visualizer(zmq_url=self.zmq_url)
        self._clients.append(vis)
        return vis

    def wait_for_browser(self, timeout: float) -> bool:
        """Wait up to ``timeout`` s for a browser page; True if one is connected.
        RuntimeError once the server is closed."""
        self._check_open()
        end = time.monotonic() + timeout
        while not self.bridge.websocket_pool and time.monotonic() < end:
            time.sleep(0.05)
        return bool(self.bridge.websocket_pool)

    def _check_open(self) -> None:
        if self._thread is None:
            raise RuntimeError(f"the Meshcat server of {self.url} is closed")

    def close(self) -> None:
        """Stop serving: clients, browser connections, sockets and thread (idempotent)."""
        if self._thread is None:
            return
        for vis in self._clients:  # not vis.close(): AttributeError in meshcat 0.3.2
            vis.window.zmq_socket.close(linger=0)
        self._loop.add_callback(self._shutdown)
        self._thread.join(timeout=10)
        self._context.term()
        self._thread = None

    def __exit__(self, *exc) -> None:
        self.close()
