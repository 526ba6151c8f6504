"""Where the time of one control step goes (Test 1, computed torque, Pinocchio plant).

Run: ``python benchmarks/bench_step_breakdown.py``. Times each piece of the loop body of
``simulate()`` in isolation (best of 5 × 20,000 calls; the reference and the payload,
evaluated for blocks of samples before the loop, per sample), then the whole loop per step.
"""

import itertools
import time
import timeit

import numpy as np
import pinocchio as pin

from puma_ftc.controllers import make_controller
from puma_ftc.robot import load_puma
from puma_ftc.scenarios import get_scenario
from puma_ftc.simulate import SimOptions, _rk4, check_torque, simulate


def us(fn, n=20_000):
    return min(timeit.repeat(fn, number=n, repeat=5)) / n * 1e6


def main():
    robot, nominal = load_puma(), load_puma()
    sc = get_scenario("test1")
    ctrl = make_controller("ctc", nominal)
    ctrl.reset(3, 1e-3)
    q, v, u = sc.q0.copy(), np.zeros(3), np.array([10.0, 50.0, 20.0])
    model, data = robot.model, robot.data
    f = lambda q, v, tau: pin.aba(model, data, q, v, tau)  # noqa: E731
    masses = itertools.cycle([9.0, 9.5])  # a changing mass, as on the Test 1 ramp
    ref = sc.reference.sample(1.0)
    t_block = np.arange(4096) / 1000.0
    parts = {
        "RK4 step (4 x pin.aba + arithmetic)": lambda: _rk4(f, q, v, u, 1e-3, 1),
        "  of which 4 x pin.aba": lambda: [f(q, v, u) for _ in range(4)],
        "controller.step (computed torque: 1 rnea)": lambda: ctrl.step(1.0, q, v, *ref),
        "robot.set_payload (a new mass)": lambda: robot.set_payload(next(masses)),
        "fault.apply (additive)": lambda: sc.fault.apply(13.0, u),
        "torque and speed checks": lambda: (check_torque(u, 3, ctrl, 1.0, q, v, ref),
                                            v.dot(v) < 1e4),
        "input copies (q, dq, q_d, dq_d, ddq_d)": lambda: [x.copy() for x in (q, v, *ref)],
    }
    before = {  # per sample, from one evaluate() of a 4096-sample block before the loop
        "reference (Eq. 50), evaluated in blocks": lambda: sc.reference.evaluate(t_block),
        "payload m0(t), evaluated in blocks": lambda: sc.payload.evaluate(t_block),
    }
    total = 0.0
    for name, fn in parts.items():
        t = us(fn)
        if not name.startswith("  "):
            total += t
        print(f"{name:<45} {t:7.2f} us")
    for name, fn in before.items():
        t = us(fn, n=200) / t_block.size
        total += t
        print(f"{name:<45} {t:7.2f} us")
    t0 = time.perf_counter()
    simulate(load_puma(), make_controller("ctc", load_puma()), sc, SimOptions())
    loop = (time.perf_counter() - t0) / 25_001 * 1e6
    print(f"{'sum of the pieces':<45} {total:7.2f} us")
    print(f"{'whole loop per step (25 s Test 1 run)':<45} {loop:7.2f} us  "
          f"(the rest: recording, diagnostics, Python loop overhead)")


if __name__ == "__main__":
    main()
