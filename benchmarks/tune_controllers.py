"""The tuning protocol behind every controller's default gains: the same effort for all.

For each controller, a multiplicative pattern search over its main gains (``SEARCHED``,
at most four each), starting from its previous defaults: every round tries each gain
×f and ×1/f, and each pair of gains moved in opposite directions (×f, ×1/f), and keeps
the best admissible improvement; when nothing improves, f goes from 2 to √2, then the
search stops; no round starts after ``BUDGET`` runs (a soft limit: the last round may take
it to ~120). Every run is Test 1 on the Pinocchio plant at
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

Run: ``python benchmarks/tune_controllers.py [--no-initial-bound] [--on-test2]
[--model-error[=S,A]] [--noise[=SQ,SDQ]] [--tv-bound=B] [--fast-reference] [names...]``
(both cores; ~1 min per controller). Prints each accepted step and the chosen gains.
Sensitivity variants:
``--no-initial-bound``
(``NO_INITIAL_BOUND``): only the bounds after 0.5 s, as the issue states them;
``--on-test2``: the objective and every check on Test 2 (payload-free check on
``test2-nominal``, the 20 kg margin on Test 2), Test 1 then run as the check;
``--model-error=S,A``: in every run the model-based controllers get a wrong nominal model,
:func:`puma_ftc.robot.with_model_error` with links' inertial parameters ×S and motor
inertias ×A (plain ``--model-error``: ``MODEL_ERROR``); ``--noise=SQ,SDQ``: every run with
Gaussian measurement noise of σ_q = SQ rad and σ_q̇ = SDQ rad/s (plain ``--noise``:
``NOISE``), one fixed realisation, and the smoothness bound after 0.5 s raised to
``NOISY_SMOOTHNESS_BOUND`` (the noise-free one cannot hold under noise); ``--tv-bound=B``
sets that bound to B N·m (with or without noise); ``--fast-reference``: every Test 1 run
(the objective, the payload-free check on ``test1-nominal``, the 20 kg margin) follows
Eq. (50) at ω = 8π/5 rad/s (``reference.OMEGA_EQ50_ALT``) instead of 8/(5π); Test 2 (its own
cycloid) is unchanged. ``--start=FILE``: start from the gains of a gains file (a previous
run's ``--write``) instead of ``START``; ``--write=FILE``: write the chosen gains as a gains
file for ``puma-ftc compare --gains``.
"""

from __future__ import annotations

import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from puma_ftc import metrics
from puma_ftc.compare import load_gains
from puma_ftc.controllers import CONTROLLERS, make_controller
from puma_ftc.payloads import RampPayload
from puma_ftc.reference import OMEGA_EQ50_ALT
from puma_ftc.robot import load_puma, with_model_error
from puma_ftc.scenarios import get_scenario
from puma_ftc.simulate import SimOptions, SimulationDiverged, simulate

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
# ``--model-error``: (scale, armature_scale) of :func:`puma_ftc.robot.with_model_error` for
# the nominal model: every link's mass and inertia 20 % low and no armature (the URDF
# alone, as a designer who skipped the actuators' data would have it).
MODEL_ERROR = (0.8, 0.0)
# ``--noise``: Gaussian measurement noise (σ_q [rad], σ_q̇ [rad/s]) in every run, one fixed
# realisation (seed NOISE_SEED) for all. The smoothness bound of 2000 N·m cannot hold under
# noise (the noise alone, through a velocity gain K, gives a total variation of about
# 1.13 K σ_q̇ per sample, 24 500 samples after 0.5 s), so ``--noise`` replaces it with
# NOISY_SMOOTHNESS_BOUND, or with ``--tv-bound=B``.
NOISE = (1e-4, 1e-2)
NOISE_SEED = 0
NOISY_SMOOTHNESS_BOUND = 3e5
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


def smoothness_bounds(tv):
    """Bounds entries for a smoothness bound of ``tv`` N·m after 0.5 s: the payload-free
    check's whole-run bound keeps the noise-free allowance for the initial transient on top
    (``WHOLE_RUN_SMOOTHNESS_BOUND - SMOOTHNESS_BOUND``)."""
    return {"tv_late": tv, "tv_run": tv + WHOLE_RUN_SMOOTHNESS_BOUND - SMOOTHNESS_BOUND}


def nominal_model(model_error=None):
    """The nominal PUMA for model-based controllers: exact, or with ``model_error`` =
    (scale, armature_scale) as :func:`puma_ftc.robot.with_model_error` takes them."""
    robot = load_puma()
    return robot if model_error is None else with_model_error(robot, *model_error)


def torque_figures(tr):
    """(max |u| over the run, max |u| after 0.5 s, the largest joint's total variation of u
    after 0.5 s) of trace ``tr`` [N·m]: what the bounds are checked on."""
    late = tr.t > 0.5
    return (float(np.abs(tr.u_cmd).max()), float(np.abs(tr.u_cmd[late]).max()),
            float(np.abs(np.diff(tr.u_cmd[late], axis=0)).sum(axis=0).max()))


def sim_options(noise=None):
    """The runs' :class:`SimOptions`: noise-free, or ``noise`` = (σ_q [rad], σ_q̇ [rad/s])
    of Gaussian measurement noise with seed :data:`NOISE_SEED` (the same realisation for
    every controller and every run)."""
    if noise is None:
        return SimOptions()
    return SimOptions(noise_q=noise[0], noise_dq=noise[1], seed=NOISE_SEED)


def scenario_of(name, omega=None):
    """Scenario ``name``, a Test 1 one with Eq. (50) at ``omega`` rad/s (None: the default
    reading); Test 2 has its own cycloid and no ω."""
    if omega is None or not name.startswith("test1"):
        return get_scenario(name)
    return get_scenario(name, omega=omega)


def evaluate(name, changes, scenario="test1", whole_run_tv=False, bounds=None,
             model_error=None, noise=None, omega=None):
    """(total IAE or inf if inadmissible, reason, metrics, excess) of one run: ``excess``
    is the largest ratio of a checked quantity to its bound (admissible: <= 1; inf if the
    run diverged). ``bounds`` overrides entries of :data:`BOUNDS`; ``model_error`` as for
    :func:`nominal_model`; ``noise`` as for :func:`sim_options`; ``omega`` as for
    :func:`scenario_of`."""
    b = {**BOUNDS, **(bounds or {})}
    try:
        c = make_controller(name, nominal_model(model_error), changes)
        tr = simulate(load_puma(), c, scenario_of(scenario, omega), sim_options(noise))
    except (SimulationDiverged, ValueError) as exc:
        return np.inf, str(exc)[:70], None, np.inf
    m = metrics.of_trace(tr)
    first, peak, tv = torque_figures(tr)
    tv_all = float(m["chattering"].max())
    checks = [(first, b["peak"], f"|u| {first:.0f} N m"),
              (peak, b["late"], f"|u| {peak:.0f} N m after 0.5 s"),
              (tv, b["tv_late"], f"TV(u) {tv:.0f} N m after 0.5 s")]
    if whole_run_tv:
        checks.append((tv_all, b["tv_run"], f"TV(u) {tv_all:.0f} N m over the run"))
    excess = max(value / bound for value, bound, _ in checks)
    for value, bound, why in checks:
        if value > bound:
            return np.inf, why, m, excess
    return float(m["IAE"].sum()), f"|u| {peak:.0f}, TV {tv:.0f}", m, excess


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


def survives_heavy_payload(name, changes, mass=20.0, scenario="test1", model_error=None,
                           noise=None, omega=None):
    """``scenario`` with its payload ramp starting at ``mass`` kg runs to the end."""
    c = make_controller(name, nominal_model(model_error), changes)
    scenario = scenario_of(scenario, omega)
    scenario = scenario.replace(payload=RampPayload(mass, 2.0, 0.0, scenario.duration))
    try:
        simulate(load_puma(), c, scenario, sim_options(noise))
    except SimulationDiverged:
        return False
    return True


def _moves(best, keys, f):
    single = [{**best, k: best[k] * g} for k in keys for g in (f, 1 / f)]
    pairs = [{**best, a: best[a] * f, b: best[b] / f} for a in keys for b in keys if a != b]
    return single + pairs


def _rank(result):
    """Sort key of an :func:`evaluate` result: admissible runs by IAE, before every
    inadmissible one; inadmissible runs by how far they exceed the bounds."""
    cost, _, _, excess = result
    return (cost, 0.0) if np.isfinite(cost) else (np.inf, excess)


def tune(name, pool, bounds=None, scenario="test1", model_error=None, noise=None, start=None,
         omega=None):
    """The pattern search (module docstring) for controller ``name`` on ``scenario`` with
    two workers from ``pool``, from :data:`START` updated with ``start`` (``{name: gains}``,
    or None), Test 1 at ``omega`` (:func:`scenario_of`); returns ``(chosen gains, whether
    they are admissible)``. From an inadmissible start (which a wrong nominal model, noise or
    the fast reference can make) the same moves first reduce the excess over the bounds
    (:func:`_rank`), without the payload-free and 20 kg checks, until a step is admissible."""
    keys = list(SEARCHED[name])
    best = {**START[name], **{k: np.asarray(v, float) if isinstance(v, list) else v
                              for k, v in (start or {}).get(name, {}).items()}}
    check = "test2" if scenario == "test1" else "test1"
    start = evaluate(name, best, scenario, bounds=bounds, model_error=model_error, noise=noise,
                     omega=omega)
    best_key, why = _rank(start), start[1]
    runs, f = 1, 2.0
    print(f"\n{name}: start {best} -> {start[0]:.4f} ({why})", flush=True)
    while runs < BUDGET:
        cands = _moves(best, keys, f)
        k = len(cands)
        results = list(pool.map(evaluate, [name] * k, cands, [scenario] * k, [False] * k,
                                [bounds] * k, [model_error] * k, [noise] * k, [omega] * k))
        runs += len(cands)
        ranked = sorted((_rank(r), i) for i, r in enumerate(results) if _rank(r) < best_key)
        accepted, checked = None, 0
        for key, i in ranked:  # admissible ones first, then by excess
            if not np.isfinite(key[0]):  # still inadmissible: closer to the bounds is enough
                accepted = (key, cands[i], results[i][1])
                break
            if checked == 3:  # at most three admissible candidates are checked per round
                continue
            checked += 1
            runs += 1
            if (np.isfinite(evaluate(name, cands[i], f"{scenario}-nominal", True, bounds,
                                     model_error, noise, omega)[0])
                    and survives_heavy_payload(name, cands[i], scenario=scenario,
                                               model_error=model_error, noise=noise,
                                               omega=omega)):
                accepted = (key, cands[i], results[i][1])
                break
        if accepted is None:
            if f > 1.5:
                f = np.sqrt(2.0)
                continue
            break
        best_key, best, why = accepted
        shown = f"{best_key[0]:.4f}" if np.isfinite(best_key[0]) else f"excess {best_key[1]:.3g}"
        print(f"  {runs:3d} runs: {_short(best)} -> {shown} ({why})", flush=True)
    best_cost = best_key[0]
    if not np.isfinite(best_cost):
        print(f"  WARNING: {name}: no admissible gains found in {runs} runs; the closest "
              f"(excess {best_key[1]:.3g} over the bounds: {why}) are {_short(best)}",
              flush=True)
        return best, False
    _, why2, m2, _ = evaluate(name, best, check, bounds=bounds, model_error=model_error,
                              noise=noise, omega=omega)
    _, _, m1, _ = evaluate(name, best, scenario, bounds=bounds, model_error=model_error,
                           noise=noise, omega=omega)
    print(f"  chosen after {runs} runs: {_short(best)}; {scenario} total IAE {best_cost:.4g}, "
          f"per joint {np.array2string(m1['IAE'], precision=4)}; {check}: "
          + (f"IAE {np.array2string(m2['IAE'], precision=4)} ({why2})" if m2 is not None
             else why2), flush=True)
    return best, True


def _short(gains):
    return {k: float(f"{v:.4g}") if np.ndim(v) == 0 else [float(f"{x:.4g}") for x in v]
            for k, v in gains.items()}


def _numbers(arg, count):
    """The ``count`` comma-separated numbers after the ``=`` of option ``arg``."""
    try:
        values = tuple(float(x) for x in arg.split("=", 1)[1].split(","))
    except ValueError as exc:
        raise SystemExit(f"{arg.split('=')[0]}: {exc} (got {arg!r})") from None
    if len(values) != count:
        raise SystemExit(f"{arg.split('=')[0]} takes {count} number(s), got {arg!r}")
    return values


def parse(args):
    """``(names, options for tune)`` from the command line (module docstring)."""
    flags = {"--no-initial-bound", "--on-test2", "--model-error", "--noise", "--fast-reference"}
    valued = ("--model-error=", "--noise=", "--tv-bound=", "--start=", "--write=")
    bad = [a for a in args if a.startswith("--") and a not in flags
           and not a.startswith(valued)]
    if bad:
        raise SystemExit(f"unknown option(s) {bad}; known: {', '.join(sorted(flags))} "
                         "(--model-error=S,A, --noise=SQ,SDQ, --tv-bound=B, --start=FILE, "
                         "--write=FILE)")
    bounds = dict(NO_INITIAL_BOUND) if "--no-initial-bound" in args else {}
    opts = {"scenario": "test2" if "--on-test2" in args else "test1",
            "model_error": None, "noise": None, "start": None,
            "omega": OMEGA_EQ50_ALT if "--fast-reference" in args else None}
    for a in args:
        if a == "--model-error":
            opts["model_error"] = MODEL_ERROR
        elif a.startswith("--model-error="):
            opts["model_error"] = _numbers(a, 2)
            try:
                with_model_error(load_puma(), *opts["model_error"])  # bad factors before the pool
            except ValueError as exc:
                raise SystemExit(f"--model-error=S,A: {exc} (got {a!r})") from None
        elif a.startswith("--start="):
            try:
                opts["start"] = load_gains(a.split("=", 1)[1])
            except (OSError, ValueError) as exc:
                raise SystemExit(f"--start: {exc}") from None
        elif a.startswith("--write="):  # checked now, not after the whole search
            target = Path(a.split("=", 1)[1])
            if not target.name or not target.parent.is_dir():
                raise SystemExit(f"--write: no directory for {str(target)!r}")
        elif a == "--noise":
            opts["noise"] = NOISE
        elif a.startswith("--noise="):
            opts["noise"] = _numbers(a, 2)
            try:
                sim_options(opts["noise"])
            except ValueError as exc:
                raise SystemExit(f"--noise=SQ,SDQ: {exc} (got {a!r})") from None
    tv = [_numbers(a, 1)[0] for a in args if a.startswith("--tv-bound=")]
    if opts["noise"] is not None and not tv:
        tv = [NOISY_SMOOTHNESS_BOUND]
    if tv:
        if not tv[-1] > 0:
            raise SystemExit(f"--tv-bound must be positive, got {tv[-1]:g}")
        bounds = {**smoothness_bounds(tv[-1]), **bounds}  # --no-initial-bound's inf stays
    opts["bounds"] = bounds or None
    names = [a for a in args if not a.startswith("--")] or [n for n in SEARCHED if n in CONTROLLERS]
    unknown = [n for n in names if n not in SEARCHED]
    if unknown:
        raise SystemExit(f"unknown controller(s) {unknown}; known: {', '.join(SEARCHED)}")
    return names, opts


def gains_toml(chosen, command):
    """The TOML text of ``chosen`` (``{name: (gains, admissible)}`` from :func:`tune`), for
    ``puma-ftc compare --gains`` and ``--start``; a header names ``command`` and any
    controller for which no admissible gains were found."""
    lines = ["# Gains chosen by the tuning protocol:", f"#   python {command}"]
    failed = [n for n, (_, ok) in chosen.items() if not ok]
    if failed:
        lines.append(f"# NOT admissible (the search's closest gains): {', '.join(failed)}")
    for name, (gains, _) in chosen.items():
        lines += ["", f"[{name}]"] + [
            f"{k} = [{', '.join(repr(float(x)) for x in v)}]" if np.ndim(v) else
            f"{k} = {float(v)!r}" for k, v in gains.items()]
    return "\n".join(lines) + "\n"


def main(args):
    names, opts = parse(args)
    write = [a.split("=", 1)[1] for a in args if a.startswith("--write=")]
    if opts["model_error"] is not None:
        print("nominal model: links x{:g}, armature x{:g}".format(*opts["model_error"]))
    if opts["noise"] is not None:
        print("measurement noise: sigma_q {:g} rad, sigma_dq {:g} rad/s, seed {}".format(
            *opts["noise"], NOISE_SEED))
    if opts["omega"] is not None:
        print(f"Test 1 reference: Eq. (50) at omega = {opts['omega']:.4g} rad/s")
    if opts["bounds"]:
        print(f"bounds changed: {opts['bounds']}")
    with ProcessPoolExecutor(2) as pool:
        chosen = {n: tune(n, pool, **opts) for n in names}
    print("\nchosen gains:")
    for n, (g, ok) in chosen.items():
        print(f"  {n}: {_short(g)}" + ("" if ok else "  (not admissible)"))
    if write:
        Path(write[-1]).write_text(gains_toml(chosen, " ".join(["benchmarks/tune_controllers.py",
                                                                *args])))
        print(f"wrote {write[-1]}")


if __name__ == "__main__":
    main(sys.argv[1:])
