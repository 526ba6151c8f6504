"""The tuning protocol behind every controller's default gains: the same effort for all.

For each controller, a multiplicative pattern search over its main gains (``SEARCHED``,
at most four each), starting from its previous defaults: every round tries each gain
×f and ×1/f, and each pair of gains moved in opposite directions (×f, ×1/f), and keeps
the best admissible improvement; when nothing improves, f goes from 2 to √2, then the
search stops; at most ``BUDGET`` runs. Every run is Test 1 on the Pinocchio plant at
1 kHz; an accepted step must also be admissible on Test 1 without payload and fault
(gains that only work with the payload's extra inertia are refused). Admissible means, identically for every
controller: no divergence, |u| ≤ 3000 N·m over the whole run and ≤ 1500 N·m after the first
0.5 s (the torque bound: the initial-error transient may use twice the steady bound), and a
total variation of u ≤ 2000 N·m per joint after 0.5 s (the smoothness bound; the print's
"the control torques is smooth"). On the payload-free check run (below) the whole-run total
variation must also stay ≤ 10⁴ N·m per joint: gains tuned with the payload's inertia can
ring without it. An accepted step must also run Test 1 with the payload ramp starting at
20 kg (twice the paper's) without diverging: a stability margin, not a performance target. The objective is the total IAE (sum over the joints).
Test 2 is then run with the chosen gains as a check; it is not tuned on.

Run: ``python benchmarks/tune_controllers.py [--no-initial-bound] [--on-test2] [names...]``
(both cores; ~1 min per controller). Prints each accepted step and the chosen gains.
Two sensitivity variants: ``--no-initial-bound`` (``NO_INITIAL_BOUND``): only the bounds
after 0.5 s, as the issue states them; ``--on-test2``: the objective and every check on
Test 2 (payload-free check on ``test2-nominal``, the 20 kg margin on Test 2), Test 1 then
run as the check.
"""

from __future__ import annotations

import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from puma_ftc import metrics
from puma_ftc.controllers import CONTROLLERS, make_controller
from puma_ftc.payloads import RampPayload
from puma_ftc.robot import load_puma
from puma_ftc.scenarios import get_scenario
from puma_ftc.simulate import SimulationDiverged, simulate

TORQUE_BOUND = 1500.0
PEAK_TORQUE_BOUND = 3000.0
SMOOTHNESS_BOUND = 2000.0
WHOLE_RUN_SMOOTHNESS_BOUND = 1e4
BUDGET = 100
BOUNDS = {"peak": PEAK_TORQUE_BOUND, "late": TORQUE_BOUND, "tv_late": SMOOTHNESS_BOUND,
          "tv_run": WHOLE_RUN_SMOOTHNESS_BOUND}
# ``--no-initial-bound``: the sensitivity variant that constrains only what the issue states
# (|u| <= 1.5 kN m and the smoothness after 0.5 s): no cap on the initial-error transient,
# and the payload-free check's whole-run total variation (which a tall initial spike
# exceeds) is not applied.
NO_INITIAL_BOUND = {"peak": np.inf, "tv_run": np.inf}
SEARCHED = {
    "aft2bc": ("c1", "c2", "gamma", "e1_scale"),
    "aft1bc": ("c1", "c2", "gamma", "e1_scale"),
    "pid": ("kp", "ki", "kd"),
    "ctc": ("kp", "kd"),
    "backstepping": ("c1", "c2"),
    "smc": ("lam", "k", "phi"),
    "rfntsm": ("k2", "phi", "gamma", "k_max"),
    "asofntsm": ("k2", "phi", "alpha0", "eps"),
}


def evaluate(name, changes, scenario="test1", whole_run_tv=False, bounds=None):
    """(total IAE or inf if inadmissible, reason, metrics) of one run; ``bounds``
    overrides entries of :data:`BOUNDS`."""
    b = {**BOUNDS, **(bounds or {})}
    try:
        c = make_controller(name, load_puma(), changes)
        tr = simulate(load_puma(), c, get_scenario(scenario))
    except (SimulationDiverged, ValueError) as exc:
        return np.inf, str(exc)[:70], None
    m = metrics.of_trace(tr)
    late = tr.t > 0.5
    peak = float(np.abs(tr.u_cmd[late]).max())
    tv = float(np.abs(np.diff(tr.u_cmd[late], axis=0)).sum(axis=0).max())
    first = float(np.abs(tr.u_cmd).max())
    if first > b["peak"]:
        return np.inf, f"|u| {first:.0f} N m", m
    if peak > b["late"]:
        return np.inf, f"|u| {peak:.0f} N m after 0.5 s", m
    if tv > b["tv_late"]:
        return np.inf, f"TV(u) {tv:.0f} N m after 0.5 s", m
    tv_all = float(m["chattering"].max())
    if whole_run_tv and tv_all > b["tv_run"]:
        return np.inf, f"TV(u) {tv_all:.0f} N m over the run", m
    return float(m["IAE"].sum()), f"|u| {peak:.0f}, TV {tv:.0f}", m


# Where each search starts: the defaults before this protocol existed (hand-tuned), so that
# rerunning the script reproduces the current defaults.
START = {
    "aft2bc": {"c1": 10.0, "c2": 600.0, "gamma": 8e4, "e1_scale": 0.1},
    "aft1bc": {"c1": 10.0, "c2": 600.0, "gamma": 8e4, "e1_scale": 0.1},
    "pid": {"kp": 8000.0, "ki": 64000.0, "kd": 400.0},
    "ctc": {"kp": 800.0, "kd": 80.0},
    "backstepping": {"c1": 40.0, "c2": 200.0},
    "smc": {"lam": 150.0, "k": 2200.0, "phi": 1.3},
    "rfntsm": {"k2": 0.005, "phi": 0.006, "gamma": 4e6, "k_max": 1600.0},
    "asofntsm": {"k2": 0.0039, "phi": 0.001, "alpha0": 1e4, "eps": 1.0},
}


def survives_heavy_payload(name, changes, mass=20.0, scenario="test1"):
    """``scenario`` with its payload ramp starting at ``mass`` kg runs to the end."""
    c = make_controller(name, load_puma(), changes)
    scenario = get_scenario(scenario)
    scenario = scenario.replace(payload=RampPayload(mass, 2.0, 0.0, scenario.duration))
    try:
        simulate(load_puma(), c, scenario)
    except SimulationDiverged:
        return False
    return True


def _moves(best, keys, f):
    single = [{**best, k: best[k] * g} for k in keys for g in (f, 1 / f)]
    pairs = [{**best, a: best[a] * f, b: best[b] / f} for a in keys for b in keys if a != b]
    return single + pairs


def tune(name, pool, bounds=None, scenario="test1"):
    keys = list(SEARCHED[name])
    best = dict(START[name])
    check = "test2" if scenario == "test1" else "test1"
    best_cost, why, _ = evaluate(name, best, scenario, bounds=bounds)
    runs, f = 1, 2.0
    print(f"\n{name}: start {best} -> {best_cost:.4f} ({why})", flush=True)
    while runs < BUDGET:
        cands = _moves(best, keys, f)
        results = list(pool.map(evaluate, [name] * len(cands), cands, [scenario] * len(cands),
                                [False] * len(cands), [bounds] * len(cands)))
        runs += len(cands)
        ranked = sorted(((r[0], i) for i, r in enumerate(results) if r[0] < best_cost))
        accepted = None
        for cost, i in ranked[:3]:
            runs += 1
            if (np.isfinite(evaluate(name, cands[i], f"{scenario}-nominal", True, bounds)[0])
                    and survives_heavy_payload(name, cands[i], scenario=scenario)):
                accepted = (cost, cands[i], results[i][1])
                break
        if accepted is None:
            if f > 1.5:
                f = np.sqrt(2.0)
                continue
            break
        best_cost, best, why = accepted
        print(f"  {runs:3d} runs: {_short(best)} -> {best_cost:.4f} ({why})", flush=True)
    _, why2, m2 = evaluate(name, best, check, bounds=bounds)
    _, _, m1 = evaluate(name, best, scenario, bounds=bounds)
    print(f"  chosen after {runs} runs: {_short(best)}; {scenario} total IAE {best_cost:.4g}, "
          f"per joint {np.array2string(m1['IAE'], precision=4)}; {check}: "
          + (f"IAE {np.array2string(m2['IAE'], precision=4)} ({why2})" if m2 is not None
             else why2), flush=True)
    return best


def _short(gains):
    return {k: float(f"{v:.4g}") for k, v in gains.items()}


def main(args):
    bounds = NO_INITIAL_BOUND if "--no-initial-bound" in args else None
    scenario = "test2" if "--on-test2" in args else "test1"
    names = [a for a in args if not a.startswith("--")] or [n for n in SEARCHED if n in CONTROLLERS]
    unknown = [n for n in names if n not in SEARCHED]
    if unknown:
        raise SystemExit(f"unknown controller(s) {unknown}; known: {', '.join(SEARCHED)}")
    with ProcessPoolExecutor(2) as pool:
        chosen = {n: tune(n, pool, bounds, scenario) for n in names}
    print("\nchosen gains:")
    for n, g in chosen.items():
        print(f"  {n}: {g}")


if __name__ == "__main__":
    main(sys.argv[1:])
