"""What a run records (meta, descriptions, CSV columns), its metrics and the files of
one's own at their edges (each test fails on a mutant of run_record, trace, metrics or
own_files that the suite let through, in a mutation audit of 2026-12-18)."""

import dataclasses
import sys

import numpy as np
import pytest

from puma_ftc import metrics
from puma_ftc.cli_util import load_controller
from puma_ftc.controllers import PID
from puma_ftc.metrics import indices, recovery_time
from puma_ftc.own_files import own_attribute, own_scenario
from puma_ftc.robot import load_puma
from puma_ftc.run_record import describe
from puma_ftc.scenarios import get_scenario
from puma_ftc.simulate import SimOptions, simulate


@dataclasses.dataclass
class _Part:
    values: object = None


def test_arrays_of_up_to_64_numbers_are_described_in_full():
    assert describe(_Part(np.arange(64.0))) == f"_Part(values={np.arange(64.0).tolist()!r})"
    assert describe(_Part(np.arange(65.0))).startswith("_Part(values=array(shape=(65,), sha256=")
    assert describe(_Part(list(range(64)))).startswith("_Part(values=[0, 1, 2")


def test_numpy_scalars_are_described_by_their_value():
    assert describe(_Part(np.float64(1.5))) == "_Part(values=1.5)"
    assert describe(_Part((np.int64(2), 0.5))) == "_Part(values=(2, 0.5))"


def test_the_meta_records_the_duration_run_and_both_noise_levels():
    """Without options.duration the run's duration is the scenario's (not None); noise_q
    and noise_dq are recorded each as given."""
    from puma_ftc.controllers import PID
    from puma_ftc.robot import load_puma
    from puma_ftc.scenarios import get_scenario
    from puma_ftc.simulate import SimOptions, simulate
    sc = get_scenario("test2-nofault", duration=0.05)
    meta = simulate(load_puma(), PID(), sc, SimOptions(noise_q=1e-4, noise_dq=2e-3, seed=1)).meta
    assert meta["duration"] == 0.05
    assert meta["noise_q"] == 1e-4 and meta["noise_dq"] == 2e-3


def test_a_description_of_2000_characters_is_kept_whole():
    whole = _Part("x" * 1984)  # "_Part(values='...')": 16 + 1984 characters
    assert describe(whole) == f"_Part(values={'x' * 1984!r})" and len(describe(whole)) == 2000
    assert describe(_Part("x" * 1985)).startswith("_Part(<2001 characters>, sha256=")


def test_csv_columns_are_in_the_documented_order(tmp_path):
    tr = simulate(load_puma(), PID(), get_scenario("test2-nofault"), SimOptions(duration=0.01))
    header = tr.to_csv(tmp_path / "t.csv").read_text().splitlines()[0].split(",")
    names = ["t"] + [f"{k}{i}" for k in ("q", "dq", "q_ref", "dq_ref", "u_cmd", "u_applied")
                     for i in (1, 2, 3)] + ["payload", "fault1", "fault2", "fault3"]
    # then what the file left out before: q̈_d and the diagnostics (PID's: its integral)
    assert header == names + ["ddq_ref1", "ddq_ref2", "ddq_ref3", "integral1", "integral2",
                              "integral3"]
    one = dataclasses.replace(tr, diagnostics={"gain": np.arange(tr.t.size) * 0.5})
    path = one.to_csv(tmp_path / "one.csv")
    assert path.read_text().splitlines()[0].split(",")[-1] == "gain"  # one number a sample
    assert np.array_equal(np.loadtxt(path, delimiter=",", skiprows=1)[:, -1],
                          np.arange(tr.t.size) * 0.5)
    # diagnostics named as signals (a fault estimate "fault", a "q") take a prefix, not the
    # signals' column names twice; a comma in a name is quoted, not a column more
    T = tr.t.size
    odd = dataclasses.replace(tr, diagnostics={"fault": np.ones((T, 3)), "t": np.ones(T),
                                               "a,b": np.ones((T, 3, 2))})
    import csv
    with open(odd.to_csv(tmp_path / "odd.csv"), newline="") as f:
        header, first = next(csv.reader(f)), next(csv.reader(f))
    assert header[len(names) + 3:] == ["diagnostic.fault1", "diagnostic.fault2",
                                       "diagnostic.fault3", "diagnostic.t"] + [
        f"a,b{i}" for i in range(1, 7)]
    assert len(set(header)) == len(header) == len(first)
    # two diagnostics whose columns would share a name: refused, nothing written (a user
    # trial: "q1" and "diagnostic.q1" both became diagnostic.q1)
    for clash in ({"q1": np.ones(T), "diagnostic.q1": np.ones(T)},
                  {"a": np.ones((T, 11)), "a1": np.ones(T)}):
        with pytest.raises(ValueError, match="would repeat .* in the CSV header"):
            dataclasses.replace(tr, diagnostics=clash).to_csv(tmp_path / "clash.csv")
        assert not (tmp_path / "clash.csv").exists()


def test_a_band_given_as_an_array_is_copied_not_aliased():
    t = np.linspace(0.0, 2.0, 201)
    e = np.column_stack([0.01 * np.ones_like(t), 0.02 * np.ones_like(t)])
    band = np.array([0.1, 0.2])
    onset = np.array([1.0, 1.0])
    out = indices(t, e, e, fault_onset=onset, band=band)
    band[0], onset[0] = 9.0, 1.5
    assert list(out["band"]) == [0.1, 0.2]
    out["band"][1] = 0.3  # a result of one's own to change (a read-only view raised)
    scalar = indices(t, e, e, fault_onset=1.0, band=0.05)
    scalar["band"][0] = 1.0


def test_a_band_of_zero_is_a_band():
    """band = 0 is allowed (docstring: refused only NaN or negative): any error after the
    onset lies outside it."""
    t = np.array([0.0, 1.0, 2.0, 3.0])
    assert recovery_time(t, np.array([0.0, 1.0, 0.0, 0.0]), 0.5, 0.0) == 1.5
    assert recovery_time(t, np.zeros(4), 0.5, 0.0) == 0.0


def _saturated_trace():
    from puma_ftc.controllers import PID
    from puma_ftc.robot import load_puma
    from puma_ftc.scenarios import get_scenario
    from puma_ftc.simulate import SimOptions, simulate
    return simulate(load_puma(), PID(), get_scenario("test2-nofault"),
                    SimOptions(duration=0.1, torque_limit=5.0))


def test_of_trace_takes_the_commanded_torque_and_ignores_a_band_without_a_fault():
    tr = _saturated_trace()
    assert not np.array_equal(tr.u_cmd, tr.u_applied)  # the limit bit
    m = metrics.of_trace(tr)
    expected = indices(tr.t, tr.q_ref - tr.q, tr.u_cmd)
    for key in ("ISV", "max_abs_u", "chattering"):
        np.testing.assert_array_equal(m[key], expected[key], err_msg=key)
    with_band = metrics.of_trace(tr, band=1e-3)  # no fault: the band is ignored, not refused
    assert "band" not in with_band and with_band.keys() == m.keys()


CONTROLLER = ("from puma_ftc.controllers import Controller\n\n"
              "class P(Controller):\n    name = 'p'\n"
              "    def step(self, t, q, dq, qd, dqd, ddqd):\n"
              "        return {kp} * (qd - q)\n")


def test_a_spec_without_a_file_part_is_a_bad_form():
    for spec in (":P", "P", "file.py:"):
        with pytest.raises(ValueError, match="give FILE.py:NAME, e.g. examples/custom_controller"):
            own_attribute(spec, "--add")


def test_a_file_that_failed_to_import_fails_again_not_half_imported(tmp_path):
    """A failed import leaves no module behind: the same bytes loaded again fail again
    (the half-run module, with its classes defined before the error, was returned)."""
    bad = tmp_path / "bad.py"
    bad.write_text(CONTROLLER.format(kp=100.0) + "raise RuntimeError('broken at the end')\n")
    for _ in range(2):
        with pytest.raises(ValueError, match="importing .*bad.py failed: RuntimeError"):
            load_controller(f"{bad}:P", None)


def test_a_neighbour_package_is_its_folders_own(tmp_path):
    """A file's neighbour package (``gains/__init__.py`` beside it) is forgotten before a
    file of another folder with a package of the same name runs: each gets its own."""
    for folder, kp in (("a", 3000.0), ("b", 800.0)):
        (tmp_path / folder / "pkgkp").mkdir(parents=True)
        (tmp_path / folder / "pkgkp" / "__init__.py").write_text(f"KP = {kp}\n")
        (tmp_path / folder / "mine.py").write_text(
            "import pkgkp\n" + CONTROLLER.format(kp="pkgkp.KP") + f"# {folder}\n")
    try:
        a = load_controller(f"{tmp_path / 'a' / 'mine.py'}:P", None)
        b = load_controller(f"{tmp_path / 'b' / 'mine.py'}:P", None)
        assert sys.modules[type(a).__module__].pkgkp.KP == 3000.0
        assert sys.modules[type(b).__module__].pkgkp.KP == 800.0
    finally:
        sys.modules.pop("pkgkp", None)


def test_a_positional_only_duration_is_not_given_by_name(tmp_path):
    """``def f(duration=1.0, /)`` cannot take duration= by keyword: it is called without,
    and the duration replaces its scenario's (it failed with a TypeError)."""
    (tmp_path / "pos.py").write_text(
        "from puma_ftc.scenarios import test1\n\n"
        "def pos(duration=1.0, /):\n    return test1(fault=False, duration=duration)\n")
    sc = own_scenario(f"{tmp_path / 'pos.py'}:pos", "scenario", duration=0.5)
    assert sc.duration == 0.5


def test_diagnostics_returning_an_array_are_refused_by_name():
    """numpy's "truth value of an array ... is ambiguous" came first."""
    from puma_ftc.controllers import PID
    from puma_ftc.robot import load_puma
    from puma_ftc.scenarios import get_scenario
    from puma_ftc.simulate import SimOptions, simulate

    class ArrayDiagnostics(PID):
        name = "array-diagnostics"
        diagnostic_units = {}

        def diagnostics(self):
            return np.zeros(3)

    with pytest.raises(TypeError, match="must return a dict of arrays, got ndarray at sample 0"):
        simulate(load_puma(), ArrayDiagnostics(), get_scenario("test2-nofault"),
                 SimOptions(duration=0.01))


def test_numpy_bools_are_described_by_their_value():
    assert describe(_Part(np.True_)) == "_Part(values=True)"
    assert describe(_Part(np.True_)) != describe(_Part(np.False_))


def test_an_empty_mapping_of_diagnostics_is_none_yet_a_dict_subclass_too():
    """An OrderedDict() before the first diagnostics is "none yet", as {} is (the array
    fix first took only a plain dict for it)."""
    from collections import OrderedDict

    from puma_ftc.run_record import DiagnosticsRecord

    rec = DiagnosticsRecord(3)
    rec.record(0, OrderedDict())
    rec.record(1, OrderedDict(b=np.ones(2)))
    rec.record(2, OrderedDict(b=np.zeros(2)))
    assert np.isnan(rec.arrays["b"][0]).all() and rec.arrays["b"][1:].tolist() == [[1, 1], [0, 0]]


def test_a_trace_prints_as_one_line_saying_what_run_it_is():
    """print(trace) printed every array (a 25 s run: pages of numbers)."""
    from puma_ftc.controllers import make_controller
    from puma_ftc.trace import Trace

    tr = simulate(load_puma(), make_controller("aft2bc"), get_scenario("test1-nofault",
                                                                       duration=0.2))
    assert repr(tr) == str(tr) == ("<Trace test1-nofault | aft2bc: 201 samples, 0-0.2 s, 3 "
                                   "joints, diagnostics eps_hat, theta_norm, u_a, u_r, u_p>")
    assert tr.n == 3 and "joints" in type(tr).n.__doc__
    bare = Trace(**{k: getattr(tr, k) for k in ("t", "q", "dq", "q_ref", "dq_ref", "ddq_ref",
                                                 "u_cmd", "u_applied", "payload",
                                                 "fault_active")},
                 meta={"diverged": {"t": 0.201, "message": "m"}})
    assert repr(bare) == "<Trace of a run: 201 samples, 0-0.2 s, 3 joints, diverged at 0.201 s>"
    for odd in ({}, {"t": None}, {"t": "0.3"}, "yes"):  # a meta is any JSON: never raise
        bare.meta = {"diverged": odd}
        assert repr(bare) == "<Trace of a run: 201 samples, 0-0.2 s, 3 joints>"
