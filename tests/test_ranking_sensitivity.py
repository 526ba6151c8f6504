"""Does the AFT2BC-vs-rivals ranking depend on the protocol's cap on the initial torque?

The default gains come from ``benchmarks/tune_controllers.py`` with |u| <= 3 kN·m over the
whole run (and a payload-free whole-run smoothness check). Its ``--no-initial-bound``
variant keeps only the bounds after 0.5 s that the issue states. The gains it chose (same
starting points, same budget) are ``examples/gains/no_initial_bound.toml``. Measured on the
Pinocchio plant at 1 kHz, IAE per joint [rad·s]:

    Test 1  aft2bc 0.0060 0.0074 0.0049 (max |u| 28.9 kN·m at the start)
            pid 0.0095 0.0128 0.0071 (38.4 kN·m) | asofntsm 0.0230 0.0276 0.0090 (2.7 kN·m)
    Test 2  aft2bc 0.99e-4 1.45e-4 1.70e-4 | asofntsm 0.86e-4 0.99e-4 1.04e-4

So without the cap AFT2BC has the lowest Test 1 IAE, bought with a 29 kN·m spike; on
Test 2 the adaptive second-order FNTSM still wins on every joint. Test 1's transient holds
AFT2BC's gains down, so the variant ``--on-test2`` tunes each controller on Test 2 itself
(``examples/gains/on_test2.toml``, same start, same budget): Test 2 IAE [1e-5 rad·s]
aft2bc 5.07 7.41 8.82, asofntsm 1.12 1.58 1.70, and the ASOFNTSM wins again. The
acceptance line "lower IAE than every rival on every joint of Test 1 and Test 2" fails
under all three.

The rivals compute on the exact nominal model. ``tune_controllers.py --model-error`` gives
them every link's mass and inertia 20 % low and no armature (what a designer working
from the URDF alone, with a rough identification, would have). With their defaults the
ASOFNTSM then chatters past the smoothness bound; re-tuned by the same protocol
(``examples/gains/model_error.toml``) it is smooth again, and IAE per joint:

    Test 1  aft2bc 0.0321 0.0314 0.0320 | asofntsm 0.0174 0.0226 0.0108
    Test 2  aft2bc 4.56e-4 6.12e-4 8.67e-4 | asofntsm 5.56e-4 7.31e-4 8.03e-4

among the model errors tried, the one condition where AFT2BC beats the re-tuned ASOFNTSM
on any joint (joints 1-2 of Test 2); Test 1 still goes to the ASOFNTSM
(``benchmarks/ranking_under_model_error.py``). Under measurement noise, every controller
re-tuned for it with a raised smoothness bound B (``examples/gains/noise_tv*.toml``,
``benchmarks/ranking_under_noise.py``), the ASOFNTSM still wins every joint of Test 1. At
the other reading of Eq. (50)'s frequency, re-tuned there (``fast_reference_tv5e4.toml``),
the boundary-layer SMC wins every joint of Test 1.
"""

from pathlib import Path

import numpy as np
import pytest

from puma_ftc import metrics
from puma_ftc.compare import load_gains
from puma_ftc.controllers import DEFAULT_GAINS, make_controller
from puma_ftc.robot import load_puma, with_model_error
from puma_ftc.scenarios import get_scenario
from puma_ftc.simulate import SimOptions, simulate

ROOT = Path(__file__).resolve().parents[1]
# The gains each variant of the protocol chose, as shipped for `puma-ftc compare --gains`.
UNCAPPED = load_gains(ROOT / "examples" / "gains" / "no_initial_bound.toml")
ON_TEST2 = load_gains(ROOT / "examples" / "gains" / "on_test2.toml")
MODEL_ERROR = load_gains(ROOT / "examples" / "gains" / "model_error.toml")
NOISY = {b: load_gains(ROOT / "examples" / "gains" / f"noise_tv{b}.toml") for b in ("1e5", "3e5")}
# tune_controllers.py --noise (NOISE, NOISE_SEED), restated: tests do not import benchmarks
NOISE = SimOptions(noise_q=1e-4, noise_dq=1e-2, seed=0)


def _run(name, test, gains=UNCAPPED, options=SimOptions()):
    c = make_controller(name, load_puma(), gains[name])
    return simulate(load_puma(), c, get_scenario(test), options)


@pytest.fixture(scope="module")
def runs():
    out = {(n, "test1"): _run(n, "test1") for n in ("aft2bc", "asofntsm", "pid")}
    out.update({(n, "test2"): _run(n, "test2") for n in ("aft2bc", "asofntsm")})
    return out


def test_without_the_cap_aft2bc_wins_test1_with_a_huge_initial_spike(runs):
    iae = {n: metrics.of_trace(runs[n, "test1"])["IAE"] for n in ("aft2bc", "asofntsm", "pid")}
    for rival in ("asofntsm", "pid"):
        assert np.all(iae["aft2bc"] < 0.8 * iae[rival]), rival
    tr = runs["aft2bc", "test1"]
    assert np.abs(tr.u_cmd).max() > 20000.0  # ~10x the 3 kN·m the default protocol allows
    assert np.abs(tr.u_cmd[tr.t > 0.5]).max() <= 1500.0  # the bound the issue states holds


def test_test2_ranking_does_not_depend_on_the_cap(runs):
    aft = runs["aft2bc", "test2"]
    aso = runs["asofntsm", "test2"]
    for tr in (aft, aso):
        assert np.abs(tr.u_cmd).max() < 500.0  # no torque bound is anywhere near active
    assert np.all(metrics.of_trace(aso)["IAE"] < 0.95 * metrics.of_trace(aft)["IAE"])


def test_each_tuned_on_test2_the_asofntsm_still_wins_test2():
    aft = _run("aft2bc", "test2", ON_TEST2)
    aso = _run("asofntsm", "test2", ON_TEST2)
    for tr in (aft, aso):
        assert np.abs(tr.u_cmd).max() < 500.0
    # Measured: AFT2BC 4.5-5.2x the ASOFNTSM's IAE on every joint.
    assert np.all(3.0 * metrics.of_trace(aso)["IAE"] < metrics.of_trace(aft)["IAE"])


def _late(tr):
    """(max |u| [N·m], largest per-joint total variation of u [N·m]) after 0.5 s."""
    late = tr.t > 0.5
    return (np.abs(tr.u_cmd[late]).max(),
            np.abs(np.diff(tr.u_cmd[late], axis=0)).sum(axis=0).max())


def test_with_a_wrong_model_the_asofntsm_must_be_retuned_and_still_wins_test1(default_runs):
    def wrong(name, test, gains=None):
        c = make_controller(name, with_model_error(load_puma(), 0.8, 0.0), gains)
        return simulate(load_puma(), c, get_scenario(test))

    iae = {}
    for test in ("test1", "test2"):
        default = wrong("asofntsm", test)
        assert _late(default)[1] > 2000.0, test  # its defaults chatter past the bound
        retuned = wrong("asofntsm", test, MODEL_ERROR["asofntsm"])
        assert all(x <= b for x, b in zip(_late(retuned), (1500.0, 2000.0))), test
        aft = default_runs["aft2bc", test]  # AFT2BC is given no model (tests/conftest.py)
        iae[test] = metrics.of_trace(aft)["IAE"], metrics.of_trace(retuned)["IAE"]
    aft, aso = iae["test1"]
    assert np.all(aso < 0.8 * aft)  # measured 0.34-0.72x
    aft, aso = iae["test2"]
    assert np.all(aft[:2] < 0.9 * aso[:2]) and aso[2] < aft[2]  # measured 0.82, 0.84; 0.93


def test_under_noise_each_tuned_the_asofntsm_still_wins_test1():
    """Every controller tuned under the noise (tune_controllers.py --noise --tv-bound=B).
    Measured IAE on Test 1 [1e-3 rad·s], seed 0 (benchmarks/ranking_under_noise.py):
    B = 3e5: aft2bc 33.1 32.0 32.8 | asofntsm 21.7 26.4 14.0 | smc 218 255 210 |
    rfntsm 253 395 203 | pid 39.2 52.0 40.2; B = 1e5 (four budgets): aft2bc 28.0 33.9
    30.9 | asofntsm 25.3 27.4 24.2."""
    iae = {n: metrics.of_trace(_run(n, "test1", NOISY["3e5"], NOISE))["IAE"]
           for n in ("aft2bc", "asofntsm", "smc", "rfntsm", "pid")}
    assert np.all(iae["asofntsm"] < 0.9 * iae["aft2bc"])
    for rival in ("smc", "rfntsm", "pid"):
        assert np.all(iae["aft2bc"] < 0.9 * iae[rival]), rival
    # The shipped noisy gains of AFT2BC are its defaults (what the search found at 3e5:
    # there the noise-free initial-torque cap, not B, holds it; docs/reproduction.md).
    for k, v in NOISY["3e5"]["aft2bc"].items():  # the defaults print c2 = 300√2 rounded
        assert v == pytest.approx(getattr(DEFAULT_GAINS["aft2bc"], k), rel=1e-5), k
    aft, aso = (metrics.of_trace(_run(n, "test1", NOISY["1e5"], NOISE))["IAE"]
                for n in ("aft2bc", "asofntsm"))
    assert np.all(aso < 0.95 * aft)  # measured 0.78-0.90
    np.testing.assert_allclose(aft, [0.0280, 0.0339, 0.0309], rtol=0.03)


def test_at_the_other_reading_of_eq50_the_smcs_win_test1():
    """Test 1 at ω = 8π/5 (reference.OMEGA_EQ50_ALT), every controller tuned on it with the
    smoothness bound raised to 50 kN·m, twice what tracking this q_d takes at all
    (tune_controllers.py --fast-reference --tv-bound=50000). Measured IAE [1e-3 rad·s]
    (benchmarks/ranking_fast_reference.py): aft2bc 198 350 158 | smc 104 152 93 | rfntsm
    117 351 83 | pid 344 607 213; the ASOFNTSM (23 35 11) keeps a 5.7 kN·m initial peak."""
    from puma_ftc.reference import OMEGA_EQ50_ALT
    from puma_ftc.scenarios import test1

    gains = load_gains(ROOT / "examples" / "gains" / "fast_reference_tv5e4.toml")
    runs = {n: simulate(load_puma(), make_controller(n, load_puma(), gains[n]),
                        test1(omega=OMEGA_EQ50_ALT)) for n in ("aft2bc", "smc", "rfntsm")}
    iae = {n: metrics.of_trace(tr)["IAE"] for n, tr in runs.items()}
    for name, tr in runs.items():  # admissible: the protocol's torque bounds hold
        assert np.abs(tr.u_cmd).max() <= 3000.0 and _late(tr)[0] <= 1500.0, name
        assert _late(tr)[1] <= 5e4, name
    assert np.all(iae["smc"] < 0.7 * iae["aft2bc"])  # measured 0.43-0.59x
    ratio = iae["rfntsm"] / iae["aft2bc"]  # measured 0.59, 1.004, 0.53
    assert ratio[0] < 0.7 and ratio[2] < 0.7 and abs(ratio[1] - 1.0) < 0.02
