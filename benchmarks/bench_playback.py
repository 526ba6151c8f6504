"""Cost of playback: exporting the HTML file (time, size) for the PUMA's 25 s Test 1 and a
2 s run of each other preset robot, and ``play`` (scene and clip sent to a loopback server
with no browser attached).

Run: ``python benchmarks/bench_playback.py [--fps 30]``.
"""

import argparse
import tempfile
import time
from pathlib import Path

from puma_ftc import generic_scenarios, playback, robots
from puma_ftc.robot import load_puma
from puma_ftc.simulate import run, simulate


def _runs():
    yield "puma (test1, 25 s)", run("test1", "pid"), load_puma(with_geometry=True)
    for name in ("ur5-3dof", "panda-3dof", "double_pendulum"):
        robot, controller, scenario = generic_scenarios.setup(name, "pid", duration=2.0)
        yield f"{name} (2 s)", simulate(robot, controller, scenario), \
            robots.load(name, with_geometry=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--fps", type=float, default=30.0)
    args = ap.parse_args()
    for label, trace, robot in _runs():
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            path = playback.export_html(trace, Path(tmp) / "run.html", robot, fps=args.fps)
            wall, size = time.perf_counter() - t0, path.stat().st_size
        with playback.MeshcatServer(port=0) as server:
            t0 = time.perf_counter()
            playback.play(trace, robot, server=server, fps=args.fps)
            live = time.perf_counter() - t0
        print(f"{label:28s} export_html {wall:5.2f} s, {size / 1e6:5.1f} MB; "
              f"play (scene + clip) {live:5.2f} s")


if __name__ == "__main__":
    main()
