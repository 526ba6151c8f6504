"""Cost of the paper's fuzzy basis W(x) (Eqs. 22/25) on the controller's hot path.

One controller step evaluates W for 3 joints, each with 2 inputs (e1, de1) x 5 IT2 sets
= 25 rules; the budget is 30 µs per step from Python. Also timed: the buffered form
AFT2BC's step calls (``Basis._evaluator``), the batched form over many simulations, and
type reduction of a 25-rule IT2 system for comparison.

Run: ``PYTHONPATH=. python benchmarks/bench_fuzzy.py``. Prints the best of several
timeit repeats, in µs.
"""

import timeit

import numpy as np

from puma_ftc.fuzzy import Basis, IT2System, RuleGrid

N_JOINTS = 3
N_SIMS = 1000
BUDGET_US = 30.0


def best_us(fn, number, repeat=7, per=1):
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number / per * 1e6


def main():
    rng = np.random.default_rng(0)
    rows = []
    for label, grid in (("certain mean", RuleGrid.uniform()),
                        ("uncertain mean", RuleGrid.uniform(spread=0.05))):
        basis = Basis(grid)
        joints = rng.uniform(-1.2, 1.2, (N_JOINTS, 2))
        per_joint = [row.copy() for row in joints]
        sims = rng.uniform(-1.2, 1.2, (N_SIMS, N_JOINTS, 2))
        rows += [
            (f"{label}: W(x) one call, one joint", best_us(lambda: basis(per_joint[0]), 20000)),
            (f"{label}: W(x) {N_JOINTS} calls (one step)",
             best_us(lambda: [basis(x) for x in per_joint], 10000)),
            (f"{label}: W batch ({N_JOINTS}, 2) (one step)",
             best_us(lambda: basis.batch(joints), 20000)),
            (f"{label}: W in the controller's buffers ({N_JOINTS}, 2) (one step)",
             best_us(basis._evaluator(joints.copy()), 20000)),
            (f"{label}: W batch ({N_SIMS}, {N_JOINTS}, 2), per step",
             best_us(lambda: basis.batch(sims), 50, per=N_SIMS)),
        ]
    grid = RuleGrid.uniform()
    c_left = rng.uniform(-1, 1, grid.n_rules)
    system = IT2System(grid, c_left, c_left + 0.2)
    x = np.array([0.3, -0.4])
    for method in ("km", "ekm", "nt", "bruteforce"):
        rows.append((f"IT2System.output, 25 rules, {method}",
                     best_us(lambda: system.output(x, method), 2000)))
    width = max(len(name) for name, _ in rows)
    print(f"{'case':<{width}}  µs (best of 7)   [budget per step: {BUDGET_US:.0f} µs]")
    for name, us in rows:
        print(f"{name:<{width}}  {us:9.2f}")


if __name__ == "__main__":
    main()
