"""Does the ranking depend on the rivals' exact model? AFT2BC against the rivals when the
model-based controllers get a wrong nominal model, or the measurements are noisy.

AFT2BC and PID use no model; the boundary-layer SMC, the RFNTSM and the ASOFNTSM compute
their equivalent control on a nominal model, by default the exact arm (every link and the
joint armature). Each condition below runs Test 1 and Test 2 with
:func:`puma_ftc.compare.compare` and prints, per controller, the IAE per joint and whether
the run meets the tuning protocol's bounds (|u| <= 3000 N·m over the run, <= 1500 N·m and a
total variation of u <= 2000 N·m per joint after 0.5 s; ``tune_controllers.py``), so that a
rival that only wins by chattering or by a torque spike is marked. Conditions: the nominal model from
:func:`puma_ftc.robot.with_model_error` (links ×S, armature ×A) with the default
gains, the same with the gains the protocol re-tuned under that error
(``examples/gains/model_error*.toml``, from ``tune_controllers.py --model-error=S,A``), and
measurement noise on the exact model.

Run: ``python benchmarks/ranking_under_model_error.py`` (both cores, ~1 min). Prints one
Markdown table per test; its last column names the joints on which AFT2BC's IAE is below
that of every rival that meets the bounds (rivals outside them are not counted, as in the
protocol; with noise every controller's torque exceeds the smoothness bound, which was set
for noise-free runs, so those rows compare nothing: ``ranking_under_noise.py`` compares
controllers tuned under the noise).
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import NamedTuple

import numpy as np

from tune_controllers import PEAK_TORQUE_BOUND, SMOOTHNESS_BOUND, TORQUE_BOUND, torque_figures

from puma_ftc import metrics
from puma_ftc.compare import compare, load_gains
from puma_ftc.robot import load_puma, with_model_error
from puma_ftc.simulate import SimOptions

GAINS = Path(__file__).resolve().parents[1] / "examples" / "gains"
NAMES = ("aft2bc", "asofntsm", "smc", "rfntsm", "pid")


class Condition(NamedTuple):
    """One row: the rivals' nominal model (links ×``scale``, armature ×``armature``),
    the gains (a file in examples/gains, or None: the defaults), the measurement noise
    (σ [rad], [rad/s], ``seed``) and the smoothness bound the row is judged by [N·m]."""

    label: str
    scale: float = 1.0
    armature: float = 1.0
    gains_file: str | None = None
    noise_q: float = 0.0
    noise_dq: float = 0.0
    tv_bound: float = SMOOTHNESS_BOUND
    seed: int = 0


CONDITIONS = [
    Condition("exact model (defaults)"),
    Condition("links ×0.8", 0.8),
    Condition("links ×1.2", 1.2),
    Condition("no armature (URDF alone)", 1.0, 0.0),
    Condition("no armature, re-tuned", 1.0, 0.0, "model_error_no_armature.toml"),
    Condition("links ×0.8, no armature", 0.8, 0.0),
    Condition("links ×0.8, no armature, re-tuned", 0.8, 0.0, "model_error.toml"),
    Condition("noise 1e-4 rad, 1e-2 rad/s", noise_q=1e-4, noise_dq=1e-2),
]


def run(args):
    """``{name: (IAE per joint, admissible, reason)}`` of one (:class:`Condition`, test)."""
    c, test = args
    gains = load_gains(GAINS / c.gains_file) if c.gains_file else None
    nominal = with_model_error(load_puma(), c.scale, c.armature)
    options = SimOptions(noise_q=c.noise_q, noise_dq=c.noise_dq, seed=c.seed)
    traces, failures = compare(test, NAMES, options, gains=gains, nominal=nominal)
    out = {name: (None, False, msg[:40]) for name, msg in failures.items()}
    for name, tr in traces.items():
        why = outside_bounds(tr, c.tv_bound)
        out[name] = (metrics.of_trace(tr)["IAE"], not why, why)
    return out


def outside_bounds(tr, tv_bound=SMOOTHNESS_BOUND) -> str:
    """Which of the protocol's bounds the run ``tr`` breaks, and by how much ("" if none):
    |u| over the run, |u| after 0.5 s ("late"), and the total variation after 0.5 s
    against ``tv_bound`` [N·m]."""
    first, peak, tv = torque_figures(tr)
    why = [f"|u| {first / 1e3:.1f}k" if first > PEAK_TORQUE_BOUND else "",
           f"|u| {peak / 1e3:.1f}k late" if peak > TORQUE_BOUND else "",
           f"TV {tv / 1e3:.0f}k" if tv > tv_bound else ""]
    return ", ".join(w for w in why if w)


def main(conditions=CONDITIONS, units=(("test1", 1e-3), ("test2", 1e-5))):
    """Run every (condition, test) on both cores and print one Markdown table per test."""
    jobs = [(c, test) for test, _ in units for c in conditions]
    with ProcessPoolExecutor(2) as pool:
        results = dict(zip(((c.label, t) for c, t in jobs), pool.map(run, jobs)))
    for test, unit in units:
        print(f"\n{test}: IAE per joint [{unit:g} rad·s]; * = outside the protocol's bounds "
              "(which one, and by how much)\n")
        print("| condition | " + " | ".join(NAMES) + " | AFT2BC below every admissible "
              "rival on joints |")
        print("|---|" + "---|" * (len(NAMES) + 1))
        for c in conditions:
            row = results[c.label, test]
            cells = []
            for name in NAMES:
                iae, ok, why = row[name]
                cells.append("diverged" if iae is None else
                             " / ".join(f"{x / unit:.3g}" for x in iae) + ("" if ok else f" *{why}"))
            rivals = [row[n][0] for n in NAMES[1:] if row[n][0] is not None and row[n][1]]
            if row["aft2bc"][0] is None or not row["aft2bc"][1] or not rivals:
                joints = "— (no admissible pair)"
            else:
                wins = np.all([row["aft2bc"][0] < r for r in rivals], axis=0)
                joints = ", ".join(str(j + 1) for j in np.flatnonzero(wins)) or "none"
            print(f"| {c.label} | " + " | ".join(cells) + f" | {joints} |")


if __name__ == "__main__":
    main()
