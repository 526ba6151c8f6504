"""The playback parts of the ``puma-ftc`` command (``play``, and ``run`` with ``--meshcat`` or
``--html``): their flags and checks, the robot a trace ran on, and the live viewer."""

from __future__ import annotations

import math
import time

from .cli_util import _port, _positive_float, check_writable
from .trace_robot import robot_of


def add_playback_args(p):
    """--port, --speed and --open on the subcommand parser ``p`` (``run``, ``play``)."""
    p.add_argument("--port", type=_port, default=None,
                   help="Meshcat web port on 127.0.0.1 (default 7000; 0: any free)")
    p.add_argument("--speed", type=_positive_float, default=None,
                   help="playback speed, trace s per wall s, of the live viewer or the "
                        "--html page (default 1; their time slider counts trace s, and "
                        "their timeScale, the speed, can change it)")
    p.add_argument("--open", action="store_true", help="open the viewer in the default browser")


def check_playback(args, live: bool) -> None:
    """Before anything runs, on the parsed ``args``: --html names a writable .html file (not
    the run's own files), --port and --open only with a ``live`` viewer, --speed only with
    some playback; ``args.speed`` is then set (default 1)."""
    if args.html is not None:
        from .playback_html import check_html_path
        check_html_path(args.html, "--html")
        check_writable(args.html, "--html", directory=False)
    if not live:
        given = [f for f, v in (("--port", args.port is not None), ("--open", args.open)) if v]
        if given:
            raise ValueError(f"{' and '.join(given)} {'serves' if len(given) == 1 else 'serve'}"
                             " a live viewer, which this command does not start (run "
                             "--meshcat; play without --html)")
        if args.speed is not None and args.html is None:
            raise ValueError("--speed sets the playback of --meshcat or --html: give one")
    if args.speed is not None:
        from .playback import check_speed
        check_speed(args.speed)
    args.speed = 1.0 if args.speed is None else args.speed


def serve(port):
    """A Meshcat server on 127.0.0.1 at ``port`` (None: 7000; 0: any free), its page
    showing the colour legend (every entry; :func:`watch` lists the run's)."""
    from .playback import new_server

    return new_server(port)


def watch(trace, server, speed, open_browser, robot=None) -> int:
    """On ``server`` (a running MeshcatServer, closed here): play ``trace`` at ``speed``
    (trace s per wall s) once a browser connects (``open_browser``: open one), keep serving
    until Ctrl-C; returns 0. ``robot``: the trace's (None: :func:`robot_of`)."""
    from .playback import play
    from .playback_look import legend_of

    try:
        with server:
            server.overlay = legend_of(trace)  # the run is known now (serve could not know it)
            print(f"Meshcat viewer: {server.url} (Ctrl-C to quit)", flush=True)
            play(trace, robot_of(trace) if robot is None else robot, speed=speed,
                 server=server, open_browser=open_browser, wait=math.inf)
            print("playing in the viewer (replay it from Open Controls > Animations)", flush=True)
            while True:
                time.sleep(1.0)
    except KeyboardInterrupt:
        return 0


def write_html(trace, path, speed) -> None:
    """``trace`` as one self-contained HTML page at ``path``, played at ``speed``, on the
    robot it ran on; prints the path."""
    from .playback_html import export_html

    print(f"wrote {export_html(trace, path, robot_of(trace), speed=speed)}")


def play_command(args) -> int:
    """``puma-ftc play``: the trace in ``args.run_dir`` as an HTML page (``--html``) or in
    a live viewer."""
    from .trace import Trace

    check_playback(args, live=args.html is None)
    trace = Trace.load(args.run_dir)
    if args.html:
        write_html(trace, args.html, args.speed)
        return 0
    from .playback import check_playable

    robot = robot_of(trace)
    check_playable(trace, robot, args.speed)  # before a server starts and prints its URL
    return watch(trace, serve(args.port), args.speed, args.open, robot)
