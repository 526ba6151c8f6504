"""Your own trajectory, fault and payload in one file, run against the built-in controllers.

A minimum-jerk move (rest to rest), a sinusoidal torque disturbance on joint 2 from 3 s,
and a payload picked up at 1 s and dropped at 6 s, on the PUMA of the paper.

Run: python examples/custom_scenario.py [--duration 8] [--out DIR], or with every
controller from the command line: puma-ftc compare examples/custom_scenario.py:scenario
--out DIR (its --duration is passed to scenario(duration=...))
(with --out: the report of `puma-ftc compare`, table.md, table.csv and figures; a scenario
of one's own has no paper figure numbers: payload.png, tracking.png, errors.png, torques.png,
adaptive_states.png (AFT2BC's ε̂ and |θ|, AFT2BC being the proposed controller here), and
indices.png, the histogram of indices, as the paper's Figure 11).
"""

import argparse
from dataclasses import dataclass

import numpy as np

import puma_ftc
from puma_ftc import faults, reference
from puma_ftc.compare import compare, table, write_report
from puma_ftc.scenarios import Scenario


@dataclass(frozen=True)
class MinimumJerk:
    """q_d(t) = q0 + (qf − q0) s(τ), s = 10τ³ − 15τ⁴ + 6τ⁵, τ = t / T (held after T): the
    reference protocol is ``n`` and ``sample(t)``, which the loops call at each sample
    (``evaluate``, many times at once, is optional: ``reference.check`` compares the two)."""

    q0: np.ndarray
    qf: np.ndarray
    T: float

    @property
    def n(self):
        return len(self.q0)

    def sample(self, t):
        tau = min(max(t / self.T, 0.0), 1.0)
        s = tau**3 * (10 - 15 * tau + 6 * tau**2)
        ds = 30 * tau**2 * (1 - tau) ** 2 / self.T
        dds = 60 * tau * (1 - tau) * (1 - 2 * tau) / self.T**2
        d = np.asarray(self.qf) - np.asarray(self.q0)
        return np.asarray(self.q0) + d * s, d * ds, d * dds

    def evaluate(self, t):
        rows = [self.sample(ti) for ti in np.atleast_1d(t)]
        return tuple(np.array(col) for col in zip(*rows))


def scenario(duration=8.0, wobble=150.0):
    """The move (30-40 deg per joint in 4 s), the disturbance (``wobble`` N m, a campaign's
    [args] may sweep it) and the payload, as a Scenario of ``duration`` s."""
    move = MinimumJerk(q0=np.radians([0.0, -20.0, 30.0]), qf=np.radians([40.0, 10.0, -10.0]),
                       T=4.0)
    reference.check(move, duration)  # derivatives and shapes, before anything runs
    disturbance = faults.CallableFault(  # joints=(1,): the second joint (faults number
        # joints from 0, as arrays do; tables and messages count from 1: "joint 2")
        lambda t, u: u + wobble * np.sin(2 * np.pi * 0.5 * t), onset=3.0, joints=(1,), n=3)
    carried = faults.CallablePayload(lambda t: 5.0 if 1.0 <= t < 6.0 else 0.0)
    return Scenario(name="min-jerk", reference=move, payload=carried, fault=disturbance,
                    q0=move.q0, duration=duration,
                    description=f"minimum-jerk move, {wobble:g} N m wobble on joint 2, 5 kg "
                                "carried")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=8.0)
    ap.add_argument("--out", default=None, help="write the comparison report here")
    args = ap.parse_args(argv)
    if not 3.0 < args.duration < 1e6:  # the wobble starts at 3 s; reference.check's own
        ap.error(f"--duration must be more than 3 s (the disturbance starts at 3 s) and "
                 f"less than 1e6 s, got {args.duration:g}")  # message speaks of its step h
    traces, failures = compare(scenario(args.duration), ["aft2bc", "pid", "asofntsm"],
                               puma_ftc.SimOptions())
    results = table(traces)
    for name, m in results.items():
        print(f"{name:>8}: IAE per joint {np.round(m['IAE'], 5)}  "
              f"after the fault {np.round(m['IAE_after_fault'], 5)}")
    if args.out:
        for path in write_report(args.out, "min-jerk", traces, failures):
            print("wrote", path)
    return results


if __name__ == "__main__":
    main()
