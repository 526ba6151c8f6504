"""The pattern search of benchmarks/tune_controllers.py on a toy objective (no simulation).

What it must do: from an admissible start never accept an inadmissible step (so the
feasibility phase cannot change a search that starts admissible, as every shipped default
did), and from an inadmissible start first walk towards the bounds, then minimise.
"""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "tune_controllers.py"


@pytest.fixture()
def tc(monkeypatch):
    spec = importlib.util.spec_from_file_location("tune_controllers", PATH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    monkeypatch.setitem(module.SEARCHED, "toy", ("x", "y"))
    return module


class SerialPool:
    """The one method of ProcessPoolExecutor that ``tune`` uses, in this process."""

    map = staticmethod(map)


def toy(lo, hi):
    """Admissible iff lo <= x <= hi; IAE smallest at x = 8, y = 1; excess = how far out."""
    def evaluate(name, changes, scenario="test1", whole_run_tv=False, bounds=None,
                 model_error=None, noise=None, omega=None):
        x, y = changes["x"], changes["y"]
        iae = (np.log2(x) - 3.0) ** 2 + np.log2(y) ** 2 + 1.0
        excess = max(lo / x, x / hi)
        m = {"IAE": np.array([iae])}
        if excess > 1.0:
            return np.inf, f"x = {x:g} out of bounds", m, excess
        return float(iae), "ok", m, excess
    return evaluate


def _search(tc, monkeypatch, start, lo, hi, evaluate=None, survives=None):
    accepted = []
    monkeypatch.setitem(tc.START, "toy", start)
    monkeypatch.setattr(tc, "evaluate", evaluate or toy(lo, hi))
    monkeypatch.setattr(tc, "survives_heavy_payload", survives or (lambda *a, **k: True))
    real_print = print

    def spy(*args, **kwargs):
        accepted.append(" ".join(map(str, args)))
        real_print(*args, **kwargs)
    monkeypatch.setattr("builtins.print", spy)
    best, admissible = tc.tune("toy", SerialPool())
    accepted.append(f"admissible: {admissible}")
    return best, accepted


def test_from_an_admissible_start_only_admissible_steps(tc, monkeypatch):
    # The unconstrained optimum x = 8 lies outside the bound x <= 4: the search must stop
    # on the bound, however small the excess of the steps beyond it.
    best, log = _search(tc, monkeypatch, {"x": 1.0, "y": 4.0}, lo=0.5, hi=4.0)
    assert best == {"x": 4.0, "y": 1.0}
    assert not any("excess" in line for line in log)


def test_from_an_inadmissible_start_it_walks_to_the_bounds_then_minimises(tc, monkeypatch):
    best, log = _search(tc, monkeypatch, {"x": 0.25, "y": 1.0}, lo=4.0, hi=64.0)
    assert best == {"x": 8.0, "y": 1.0} and log[-1] == "admissible: True"
    assert any("excess" in line for line in log)  # the feasibility phase ran


def test_no_admissible_point_is_reported_not_chosen_silently(tc, monkeypatch):
    best, log = _search(tc, monkeypatch, {"x": 1.0, "y": 1.0}, lo=4.0, hi=2.0)  # empty
    assert log[-1] == "admissible: False"
    assert any("WARNING: toy: no admissible gains" in line for line in log)
    assert not any("chosen after" in line for line in log)


def test_when_three_admissible_steps_fail_their_checks_the_closest_inadmissible_is_taken(
        tc, monkeypatch):
    """Four gains; admissible iff x >= 1; the excess also grows with |log2 y|. From
    x = 0.5, y = 2 the first round has four admissible moves (x doubled) and one
    inadmissible move with less excess (y halved). The 20 kg check refuses the first three
    admissible moves it is asked about: at most three are checked per round, so the search
    must take the inadmissible move, not check a fourth nor give up on the step size."""
    monkeypatch.setitem(tc.SEARCHED, "toy", ("x", "y", "z", "w"))

    def evaluate(name, changes, scenario="test1", whole_run_tv=False, bounds=None,
                 model_error=None, noise=None, omega=None):
        x, y = changes["x"], changes["y"]
        m = {"IAE": np.array([(np.log2(x) - 3.0) ** 2 + np.log2(y) ** 2 + 1.0])}
        if x < 1.0:
            return np.inf, "x < 1", m, (1.0 / x) * (1.0 + 0.1 * abs(np.log2(y)))
        return float(m["IAE"][0]), "ok", m, 1.0 / x

    refused = []

    def survives(name, changes, **kwargs):
        refused.append(changes)
        return len(refused) > 3

    _, log = _search(tc, monkeypatch, {"x": 0.5, "y": 2.0, "z": 1.0, "w": 1.0}, 0, 0,
                     evaluate, survives)
    steps = [line for line in log if " runs: " in line]
    assert "{'x': 0.5, 'y': 1.0, 'z': 1.0, 'w': 1.0} -> excess 2" in steps[0]
    assert len(refused) > 3 and all(c["x"] == 1.0 for c in refused[:3])


def test_noise_replaces_the_smoothness_bound_and_bad_options_are_refused(tc):
    names, opts = tc.parse(["--noise", "pid"])
    assert names == ["pid"] and opts["noise"] == tc.NOISE
    assert opts["bounds"]["tv_late"] == tc.NOISY_SMOOTHNESS_BOUND
    _, opts = tc.parse(["--noise=2e-4,0", "--tv-bound=1e5", "--no-initial-bound"])
    assert opts["noise"] == (2e-4, 0.0)
    assert opts["bounds"] == {"tv_late": 1e5, "tv_run": np.inf, "peak": np.inf}
    assert tc.parse([])[1] == {"scenario": "test1", "model_error": None, "noise": None,
                               "start": None, "omega": None, "bounds": None}
    for bad, why in ((["--noise=1,2,3"], "takes 2"), (["--noise=-1,0"], "non-negative"),
                     (["--tv-bound=0"], "positive"), (["--tv-bound=x"], "could not convert"),
                     (["--noisy"], "unknown option"), (["nope"], "unknown controller")):
        with pytest.raises(SystemExit, match=why):
            tc.parse(bad)
    # --fast-reference: Test 1 runs (objective and checks) at 8 pi / 5, Test 2 unchanged
    names, opts = tc.parse(["--fast-reference", "pid"])
    assert names == ["pid"] and opts["omega"] == tc.OMEGA_EQ50_ALT and opts["bounds"] is None
    for name in ("test1", "test1-nominal"):
        assert tc.scenario_of(name, opts["omega"]).meta["omega"] == tc.OMEGA_EQ50_ALT
        assert tc.scenario_of(name).meta["omega"] == tc.get_scenario(name).meta["omega"]
    assert tc.scenario_of("test2", opts["omega"]).meta == tc.get_scenario("test2").meta
    # the noise reaches the simulation options, one fixed realisation for every run
    o = tc.sim_options((1e-4, 1e-2))
    assert (o.noise_q, o.noise_dq, o.seed) == (1e-4, 1e-2, tc.NOISE_SEED)


def test_chosen_gains_round_trip_through_a_gains_file(tc, tmp_path, monkeypatch):
    """--write's file is what --start and ``puma-ftc compare --gains`` read, and the search
    starts from it."""
    chosen = {"aft2bc": ({"c1": 10.0, "c2": 424.26406871192853, "gamma": 1.6e5,
                          "e1_scale": 0.2}, True),
              "pid": ({"kp": 8000.0, "ki": 45254.8, "kd": [400.0, 300.0, 282.8]}, False)}
    path = tmp_path / "g.toml"
    path.write_text(tc.gains_toml(chosen, "benchmarks/tune_controllers.py --noise"))
    text = path.read_text()
    assert "--noise" in text and "NOT admissible (the search's closest gains): pid" in text
    _, opts = tc.parse([f"--start={path}", "pid"])
    assert opts["start"] == {"aft2bc": chosen["aft2bc"][0], "pid": chosen["pid"][0]}
    seen = []

    def evaluate(name, changes, *args, **kwargs):  # admissible everywhere, best at the start
        seen.append(dict(changes))
        kd = np.asarray(changes["kd"], float)
        cost = float(np.abs(np.log(kd / [400.0, 300.0, 282.8])).sum()) + 1.0
        return cost, "ok", {"IAE": np.array([cost])}, 0.5
    monkeypatch.setattr(tc, "evaluate", evaluate)
    monkeypatch.setattr(tc, "BUDGET", 10)
    best, ok = tc.tune("pid", SerialPool(), start=opts["start"])
    for k, v in chosen["pid"][0].items():  # the start, not START
        np.testing.assert_array_equal(seen[0][k], v)
    assert len(seen) > 1 and ok  # a round of moves on the per-joint kd ran
    np.testing.assert_allclose(best["kd"], [400.0, 300.0, 282.8])
    with pytest.raises(SystemExit, match="--start: .*not valid TOML"):
        (tmp_path / "bad.toml").write_text("[pid\n")
        tc.parse([f"--start={tmp_path / 'bad.toml'}"])
    for bad in ("--write=", f"--write={tmp_path / 'missing' / 'x.toml'}"):
        with pytest.raises(SystemExit, match="--write: no directory"):
            tc.parse([bad, "pid"])


def test_fast_reference_reaches_every_run_of_the_search(tc, monkeypatch):
    """--fast-reference's omega goes to the objective, the payload-free check, the 20 kg
    margin and the final runs alike (Test 2's check ignores it: scenario_of)."""
    seen = []
    base = toy(0.5, 4.0)

    def evaluate(name, changes, scenario="test1", whole_run_tv=False, bounds=None,
                 model_error=None, noise=None, omega=None):
        seen.append((scenario, omega))
        return base(name, changes)

    def survives(name, changes, **kwargs):
        seen.append(("20 kg", kwargs.get("omega")))
        return True
    monkeypatch.setitem(tc.START, "toy", {"x": 1.0, "y": 4.0})
    monkeypatch.setattr(tc, "evaluate", evaluate)
    monkeypatch.setattr(tc, "survives_heavy_payload", survives)
    tc.tune("toy", SerialPool(), omega=tc.OMEGA_EQ50_ALT)
    assert {s for s, _ in seen} == {"test1", "test1-nominal", "20 kg", "test2"}
    assert all(omega == tc.OMEGA_EQ50_ALT for _, omega in seen)
