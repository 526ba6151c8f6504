"""Write your own controller in ~30 lines and compare it with the paper's AFT2BC.

Run: python examples/custom_controller.py [--scenario test1] [--duration 25] [--out DIR]
(with --out: the report of `puma-ftc compare`, table.md, table.csv and figures, its own
controller proposed: first in the table, its torques and diagnostics drawn), or without a
script of your own: puma-ftc compare test1 --controllers aft2bc
--add examples/custom_controller.py:PDPlusAdaptiveBias --proposed pd+bias --out DIR
"""

import argparse

import numpy as np

from puma_ftc.compare import compare, table, write_report
from puma_ftc.controllers import Controller
from puma_ftc.scenarios import checked_scenario


class PDPlusAdaptiveBias(Controller):
    """u = Kp e + Kd ė + b̂, with b̂̇ = γ (ė + λ e): a PD with an adaptive bias per joint."""

    name = "pd+bias"
    diagnostic_units = {"bias": "N·m"}  # optional: the diagnostics figure's axis labels

    def __init__(self, kp=3000.0, kd=300.0, gamma=20000.0, lam=10.0):
        self.kp, self.kd, self.gamma, self.lam = kp, kd, gamma, lam

    def reset(self, n, dt):
        super().reset(n, dt)  # sets self.n and self.dt
        self.bias = np.zeros(n)

    def step(self, t, q, dq, qd, dqd, ddqd):
        e, de = qd - q, dqd - dq
        u = self.kp * e + self.kd * de + self.bias
        self.bias += self.dt * self.gamma * (de + self.lam * e)
        return u

    def diagnostics(self):
        return {"bias": self.bias}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="test1")
    ap.add_argument("--duration", type=float, default=None)
    ap.add_argument("--out", default=None, help="write the comparison report here")
    args = ap.parse_args(argv)
    try:  # as `puma-ftc compare`: the scenario sized to the run (its payload ramp spans
        scenario = checked_scenario(args.scenario, args.duration)  # it), checked first
    except ValueError as exc:
        ap.error(str(exc))
    # an instance runs beside registered controllers named as strings
    traces, failures = compare(scenario, [PDPlusAdaptiveBias(), "aft2bc"], proposed="pd+bias")
    results = table(traces)
    for name, m in results.items():
        print(f"{name:>8}: IAE per joint {np.round(m['IAE'], 4)}  max|u| {np.round(m['max_abs_u'], 0)}")
    if args.out:
        for path in write_report(args.out, args.scenario, traces, failures, proposed="pd+bias"):
            print("wrote", path)
    return results


if __name__ == "__main__":
    main()
