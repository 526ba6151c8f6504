"""The AFT2BC issue's three performance targets, measured.

1. One AFT2BC step for three joints from Python (target <= 30 µs): best of 7 repeats of
   20,000 steps on a state with errors inside the rule grid, the adaptive states live.
2. A whole 25 s Test 1 run with AFT2BC on the Pinocchio plant (target <= 3 s wall).
3. ``puma-ftc compare test1`` with every registered controller, report and figures
   included (target: well under a minute).

Run: ``python benchmarks/bench_aft2bc.py [--skip-compare]``.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import tempfile
import time
import timeit

import numpy as np

from puma_ftc import cli
from puma_ftc.controllers import AFT2BC, CONTROLLERS
from puma_ftc.robot import load_puma
from puma_ftc.scenarios import get_scenario
from puma_ftc.simulate import simulate


def step_us(repeat=7, number=20_000):
    c = AFT2BC()
    c.reset(3, 1e-3)
    q, dq = np.array([0.05, -0.1, 0.15]), np.array([0.2, -0.3, 0.1])
    z = np.zeros(3)
    for _ in range(1000):  # let θ and ε̂ grow off zero first
        c.step(0.0, q, dq, z, z, z)
    return min(timeit.repeat(lambda: c.step(0.0, q, dq, z, z, z), number=number,
                             repeat=repeat)) / number * 1e6


def test1_wall(repeat=3):
    walls = []
    for _ in range(repeat):
        plant, c = load_puma(), AFT2BC()
        t0 = time.perf_counter()
        simulate(plant, c, get_scenario("test1"))
        walls.append(time.perf_counter() - t0)
    return walls


def compare_wall():
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()):  # the CLI prints the table
            assert cli.main(["compare", "test1", "--out", out]) == 0
        return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--skip-compare", action="store_true")
    args = ap.parse_args()
    print(f"one AFT2BC step, 3 joints: {step_us():.1f} µs (target <= 30)")
    walls = test1_wall()
    print(f"Test 1 (25 s, 1 kHz, RK4) with AFT2BC on Pinocchio: best {min(walls):.2f} s wall "
          f"(runs {', '.join(f'{w:.2f}' for w in walls)}; target <= 3)")
    if not args.skip_compare:
        print(f"puma-ftc compare test1 ({len(CONTROLLERS)} controllers, table and figures): "
              f"{compare_wall():.1f} s wall (target well under 60)")


if __name__ == "__main__":
    main()
