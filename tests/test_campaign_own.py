"""Campaigns with controllers of one's own ([controllers] name = "FILE.py:NAME"): a row runs
exactly what simulate() gives that controller, every row with a fresh one; keys follow the
file's bytes, not its path; what cannot run is refused before anything runs, naming it."""

import json
import shutil

import numpy as np
import pytest

from puma_ftc import metrics
from puma_ftc.campaign import main, read_results, run_campaign
from puma_ftc.campaign_build import build_scenario, sim_options
from puma_ftc.campaign_spec import SpecError, load_spec, parse_spec
from puma_ftc.controllers import Controller
from puma_ftc.executors import LocalExecutor, Task, run_task
from puma_ftc.plant import PinocchioPlant
from puma_ftc.robot import load_puma, with_model_error
from puma_ftc.robots import load
from puma_ftc.simulate import simulate

from own_files_helpers import assert_metrics_equal, run_as_module, run_rows

MINE = '''
import numpy as np
from puma_ftc.controllers import Controller, NominalModelController


class PD(Controller):
    name = "pd"

    def step(self, t, q, dq, qd, dqd, ddqd):
        return 3000.0 * (qd - q) + 300.0 * (dqd - dq)


class Leaky(Controller):
    """Its step count is set in __init__ alone: a second run would start where one ended."""
    name = "leaky"

    def __init__(self):
        self.k = 0

    def step(self, t, q, dq, qd, dqd, ddqd):
        self.k += 1
        return 3000.0 * (qd - q) + 300.0 * (dqd - dq) + 0.05 * self.k


LEAKY = Leaky()
SHARED = Leaky()


def shared():
    return SHARED


class GravityPD(NominalModelController):
    name = "gpd"

    def step(self, t, q, dq, qd, dqd, ddqd):
        e, de = self._errors(q, dq, qd, dqd)
        return 300.0 * e + 30.0 * de + self.inverse_dynamics(q, 0 * dq, 0 * dq)


def make_pd():
    return PD()


def needs_an_argument(gain):
    return PD()


class BrokenReset(PD):
    def reset(self, n, dt):
        raise RuntimeError("this controller cannot start")


class BadResetValue(PD):
    def reset(self, n, dt):
        raise ValueError("bad reset value")


class WrongShape(PD):
    def step(self, t, q, dq, qd, dqd, ddqd):
        return np.zeros(4)


class NoReturn(PD):
    def step(self, t, q, dq, qd, dqd, ddqd):
        pass


class FailsLater(PD):
    def step(self, t, q, dq, qd, dqd, ddqd):
        if t > 0.1:
            raise ZeroDivisionError("boom in step")
        return super().step(t, q, dq, qd, dqd, ddqd)


class Locked(PD):
    def __init__(self):
        import threading
        self.lock = threading.Lock()


LOCKED = Locked()
'''
OPTIONS = {"duration": 0.4}


class PDLike(Controller):
    """kp (q_d - q) + 300 (q̇_d - q̇) with kp = ``gain``: the files' P, written here."""
    gain = 0.0

    def step(self, t, q, dq, qd, dqd, ddqd):
        return self.gain * (qd - q) + 300.0 * (dqd - dq)


@pytest.fixture
def mine(tmp_path):
    """A folder holding mine.py (the controllers above)."""
    (tmp_path / "mine.py").write_text(MINE)
    return tmp_path


def _spec(folder, controllers, **sections):
    data = {"controllers": controllers, "options": OPTIONS,
            "fixed": {"fault.kind": "none", **sections.pop("fixed", {})}, **sections}
    return parse_spec(data, base=folder)


def _expected(controller, params, robot=None):
    plant = PinocchioPlant(robot or load_puma())
    trace = simulate(plant, controller, build_scenario(params, OPTIONS["duration"]),
                     sim_options(params, OPTIONS))
    return metrics.of_trace(trace)


def test_a_row_equals_simulate_with_that_controller_on_the_puma_and_another_robot(mine):
    module = run_as_module(mine / "mine.py", "mine_in_test")
    for robot, load_robot, scenario in ((None, load_puma, "test1"),
                                        ("ur5-3dof", lambda: load("ur5-3dof"), "sinusoid")):
        fixed = {"scenario": scenario, **({"robot": robot} if robot else {})}
        spec = _spec(mine, {"pd": "mine.py:PD", "made": "mine.py:make_pd"},
                     fixed=fixed, grid={"controller": ["pd", "made", "pid"]})
        rows = run_rows(spec)
        assert [p["controller"] for p, _ in rows] == ["pd", "made", "pid"]
        for params, got in rows[:2]:  # a class and a factory alike
            assert_metrics_equal(got, _expected(module.PD(), params, load_robot()), params)
        assert not np.array_equal(rows[0][1]["IAE"], rows[2][1]["IAE"])  # not the PID's


def test_a_nominal_model_controller_gets_the_rows_wrong_model(mine):
    module = run_as_module(mine / "mine.py", "mine_in_test")
    spec = _spec(mine, {"gpd": "mine.py:GravityPD"},
                 fixed={"controller": "gpd"}, grid={"model.scale": [1.0, 0.5]})
    (exact, got_exact), (wrong, got_wrong) = run_rows(spec)
    assert_metrics_equal(got_exact, _expected(module.GravityPD(load_puma()), exact), "exact")
    assert_metrics_equal(got_wrong, _expected(module.GravityPD(with_model_error(load_puma(), 0.5, 1.0)),
                                       wrong), "wrong")
    assert not np.array_equal(got_exact["IAE"], got_wrong["IAE"])
    with pytest.raises(SpecError, match="model.scale is set but no run uses it"):
        _spec(mine, {"pd": "mine.py:PD"}, fixed={"controller": "pd", "model.scale": 0.5})


@pytest.mark.parametrize("attribute", ["LEAKY", "shared"])
def test_every_row_gets_a_fresh_controller_an_instance_in_the_file_too(mine, tmp_path,
                                                                      attribute):
    """A Leaky's step count lives in __init__: reused, the second row would start from the
    first's count (its bias 0.05 N m a step higher), and the rows would depend on the
    order a worker runs them in; so for an instance, and for a function returning one."""
    spec = _spec(mine, {"leaky": f"mine.py:{attribute}"}, fixed={"controller": "leaky"},
                 grid={"payload.profile": ["paper", "none"]})
    res = run_campaign(spec, tmp_path / "out", LocalExecutor(1), progress=False, plot=False)
    assert res.ran == 2 and not res.errors
    rows = read_results(tmp_path / "out", spec)
    module = run_as_module(mine / "mine.py", "mine_in_test")
    for run, row in zip(spec.runs(), rows):
        expected = _expected(module.Leaky(), run.params)
        np.testing.assert_array_equal([row[f"IAE_{j}"] for j in (1, 2, 3)], expected["IAE"])


def test_keys_follow_the_files_bytes_and_name_not_its_path(mine, tmp_path):
    grid = {"controller": ["pd", "pid"]}
    first = {r.params["controller"]: r.key for r in _spec(mine, {"pd": "mine.py:PD"},
                                                          grid=grid).runs()}
    moved = tmp_path / "elsewhere"
    moved.mkdir()
    shutil.copy(mine / "mine.py", moved / "mine.py")
    again = {r.params["controller"]: r.key for r in _spec(moved, {"pd": "mine.py:PD"},
                                                          grid=grid).runs()}
    assert again == first  # moved: resumes
    other = {r.params["controller"]: r.key for r in _spec(mine, {"pd": "mine.py:make_pd"},
                                                          grid=grid).runs()}
    assert other["pd"] != first["pd"] and other["pid"] == first["pid"]
    (mine / "mine.py").write_text(MINE + "\n# edited\n")
    edited = {r.params["controller"]: r.key for r in _spec(mine, {"pd": "mine.py:PD"},
                                                           grid=grid).runs()}
    assert edited["pd"] != first["pd"] and edited["pid"] == first["pid"]


def test_a_file_edited_after_the_spec_was_read_is_not_run_under_the_old_key(mine):
    spec = _spec(mine, {"pd": "mine.py:PD"}, fixed={"controller": "pd"})
    (run,) = spec.runs()
    (mine / "mine.py").write_text(MINE.replace("3000.0", "2000.0"))
    with pytest.raises(RuntimeError, match="changed after the spec was read"):
        run_task(Task("single", ((run.key, run.params),), spec.options, "pinocchio", 0.0,
                      tuple(spec.controllers.values())))


def test_the_command_runs_it_on_two_workers_and_keeps_the_code_it_ran(mine, tmp_path, capsys):
    spec_file = mine / "spec.toml"
    spec_file.write_text('[controllers]\npd = "mine.py:PD"\n\n[options]\nduration = 0.4\n\n'
                         '[fixed]\n"fault.kind" = "none"\n\n'
                         '[grid]\ncontroller = ["pd", "aft2bc"]\n'
                         '"payload.profile" = ["paper", "none"]\n')
    out = tmp_path / "out"
    assert main([str(spec_file), "--out", str(out), "--dry-run"]) == 0
    digest = load_spec(spec_file).controllers["pd"].digest
    first, *own = capsys.readouterr().out.splitlines()
    assert "4 runs" in first
    assert own == [f"  [controllers] pd = {mine / 'mine.py'}:PD (sha256 {digest[:12]})"]
    assert main([str(spec_file), "--out", str(out), "--workers", "2", "--quiet",
                 "--no-plot"]) == 0
    rows = read_results(out, load_spec(spec_file))
    assert sorted(r["controller"] for r in rows) == ["aft2bc", "aft2bc", "pd", "pd"]
    assert all(r["status"] == "ok" for r in rows)
    copy = out / "controllers" / f"pd-{load_spec(spec_file).controllers['pd'].digest[:12]}.py"
    assert copy.read_bytes() == (mine / "mine.py").read_bytes()
    index = json.loads((out / "controllers" / "rows.json").read_text())
    assert index == {r["key"]: copy.name for r in rows if r["controller"] == "pd"}
    assert main([str(spec_file), "--out", str(out), "--quiet", "--no-plot"]) == 0
    assert "0 now, 4 already done" in capsys.readouterr().out
    (mine / "mine.py").write_text(MINE + "# edited\n")  # its rows again, a copy beside
    assert main([str(spec_file), "--out", str(out), "--quiet", "--no-plot"]) == 0
    assert "2 now, 2 already done" in capsys.readouterr().out
    edited = f"pd-{load_spec(spec_file).controllers['pd'].digest[:12]}.py"
    assert sorted(p.name for p in (out / "controllers").glob("*.py")) == sorted([copy.name,
                                                                                 edited])
    again = json.loads((out / "controllers" / "rows.json").read_text())
    assert {k: v for k, v in again.items() if k in index} == index  # the old rows' kept
    assert sorted(again.values()).count(edited) == 2 and len(again) == 4


@pytest.mark.parametrize("controllers, sections, message", [
    ({"pid": "mine.py:PD"}, {}, "'pid' is the built-in controller 'pid' (names differ"),
    ({"PID": "mine.py:PD"}, {}, "'PID' is the built-in controller 'pid'"),
    ({"": "mine.py:PD"}, {}, "[controllers] '': a name is 1 to 64 letters"),
    ({"../esc": "mine.py:PD"}, {}, "[controllers] '../esc': a name is"),
    ({"pd/bias": "mine.py:PD"}, {}, "[controllers] 'pd/bias': a name is"),
    ({"pd": 3}, {}, "[controllers] pd = 3: must be a string"),
    ({"pd": "mine.py"}, {}, "give FILE.py:NAME"),
    ({"pd": "nothere.py:PD"}, {}, "no file"),
    ({"pd": "mine.py:Nope"}, {}, "has no 'Nope'; its controllers: BadResetValue, BrokenReset,"
                                 " FailsLater, GravityPD, LEAKY, LOCKED, Leaky, Locked, NoReturn,"
                                 " PD, SHARED, WrongShape, make_pd, needs_an_argument, shared"),
    ({"pd": "mine.py:np"}, {"fixed": {"controller": "pd"}}, "np is not a Controller"),
    ({"pd": "mine.py:needs_an_argument"}, {"fixed": {"controller": "pd"}},
     "building needs_an_argument failed: TypeError"),
    ({"pd": "mine.py:BrokenReset"}, {"fixed": {"controller": "pd"}},
     "BrokenReset): RuntimeError: this controller cannot start (in its build, reset or "
     "first step)"),
    ({"pd": "mine.py:PD", "PD": "mine.py:PD"}, {"grid": {"controller": ["pd", "PD"]}},
     "[controllers] PD: 'PD' is the entry 'pd' (names differ in more than case"),
    ({"pd": {"bias": "mine.py:PD"}}, {}, 'quote a name with a dot in it, "pd.bias" = '),
    ({"pd": "mine.py"}, {}, "[controllers] pd 'mine.py': give FILE.py:NAME"),
    ({"pd": "mine.py:BadResetValue"}, {"fixed": {"controller": "pd"}},
     "[controllers] pd (" ),
    ({"pd": "mine.py:WrongShape"}, {"fixed": {"controller": "pd"}},
     "returned torque of shape (4,) at t = 0.0000 s, expected (3,)"),
    ({"pd": "mine.py:NoReturn"}, {"fixed": {"controller": "pd"}}, "returned None at t = 0"),
    ({"pd": "mine.py:LOCKED"}, {"fixed": {"controller": "pd"}},
     "each row runs a copy of the controller an instance or a function gives, and copying "
     "it failed: TypeError"),
    ({"pd": "mine.py:PD"}, {"campaign": {"draws": 1, "seed": 0},
                            "random": {"controller": {"choice": ["pd", "pid"]}}},
     None),
    ({"pd": "mine.py:PD"}, {"fixed": {"controller": "pid"}},
     "[controllers] pd is set but no run uses it"),
    ({"pd": "mine.py:PD"}, {"fixed": {"controller": "pd"}, "gains": {"pd": {"kp": 1.0}}},
     "[gains.pd]: 'pd' is a controller of your own"),
    ({}, {"fixed": {"controller": "pd"}}, "asofntsm, or a controller of your own named in "
                                          "[controllers]"),
])
def test_what_cannot_run_is_refused_before_anything_runs(mine, controllers, sections, message):
    if message is None:  # a [random] choice that no draw picked: found by a seed that does not
        for seed in range(20):
            sections["campaign"]["seed"] = seed
            try:
                _spec(mine, controllers, **sections)
            except SpecError as exc:
                assert "no draw of [random] controller picked it in 1" in str(exc)
                return
        pytest.fail("every seed drew pd")
    with pytest.raises(SpecError) as info:
        _spec(mine, controllers, **sections)
    assert message in str(info.value)
    assert "[controllers]" in str(info.value)  # the entry named


def test_a_step_that_fails_in_a_run_names_the_entry_the_line_and_the_row(mine):
    spec = _spec(mine, {"late": "mine.py:FailsLater"}, fixed={"controller": "late"})
    (run,) = spec.runs()
    with pytest.raises(RuntimeError) as info:
        run_task(Task("single", ((run.key, run.params),), spec.options, "pinocchio", 0.0,
                      tuple(spec.controllers.values())))
    text = str(info.value)
    assert text.startswith(f"[controllers] late ({mine / 'mine.py'}:FailsLater): "
                           "ZeroDivisionError: boom in step (at ")
    assert f"{mine / 'mine.py'}:" in text and "in step); row scenario=test1, controller=late" \
        in text


@pytest.mark.parametrize("linked", [False, True])
def test_each_file_runs_with_its_own_neighbours_as_they_are_now(tmp_path, linked,
                                                                monkeypatch):
    """Two folders with a helpers.py of their own (a's a symlink, or not): each file imports
    its neighbour, not the one another file imported first; and a file edited runs with its
    neighbour as edited, even rewritten within the second to the same size, where Python
    writes bytecode (as it does unless PYTHONDONTWRITEBYTECODE is set) and its .pyc of the
    old text would pass the mtime-and-size check."""
    import sys
    monkeypatch.setattr(sys, "dont_write_bytecode", False)
    (tmp_path / "c").mkdir()
    for folder, kp in (("a", 3000.0), ("b", 800.0)):
        (tmp_path / folder).mkdir()
        if linked and folder == "a":
            (tmp_path / "c" / "real.py").write_text(f"KP = {kp}\n")
            (tmp_path / folder / "helpers.py").symlink_to(tmp_path / "c" / "real.py")
        else:
            (tmp_path / folder / "helpers.py").write_text(f"KP = {kp}\n")
        (tmp_path / folder / "mine.py").write_text(
            "import helpers\nfrom puma_ftc.controllers import Controller\n\n"
            "class P(Controller):\n    def step(self, t, q, dq, qd, dqd, ddqd):\n"
            "        return helpers.KP * (qd - q) + 300.0 * (dqd - dq)\n")
    expected = {}
    for kp in (3000.0, 800.0, 500.0):
        class P(PDLike):
            gain = kp
        expected[kp] = P
    spec = _spec(tmp_path, {"a": "a/mine.py:P", "b": "b/mine.py:P"},
                 grid={"controller": ["a", "b"]})
    (pa, got_a), (pb, got_b) = run_rows(spec)
    assert_metrics_equal(got_a, _expected(expected[3000.0](), pa), "a")
    assert_metrics_equal(got_b, _expected(expected[800.0](), pb), "b")
    (tmp_path / "b" / "helpers.py").write_text("KP = 500.0\n")
    (tmp_path / "b" / "mine.py").write_text((tmp_path / "b" / "mine.py").read_text() + "# ed\n")
    spec = _spec(tmp_path, {"b": "b/mine.py:P"}, fixed={"controller": "b"})
    ((pb, got_b),) = run_rows(spec)
    assert_metrics_equal(got_b, _expected(expected[500.0](), pb), "b edited")


def test_an_import_error_names_the_entry(mine):
    (mine / "bad.py").write_text("import not_a_module_anywhere\n")
    with pytest.raises(SpecError, match=r"\[controllers\] pd .*importing .*bad.py failed: "
                                        "ModuleNotFoundError"):
        _spec(mine, {"pd": "bad.py:X"}, fixed={"controller": "pd"})


def test_what_was_imported_before_from_the_files_folder_stays(tmp_path, monkeypatch):
    """A package beside the file (the package's own source tree, a notebook's library),
    imported before the file ran, is the one the file and everything else keep."""
    import sys
    (tmp_path / "fakepkg").mkdir()
    (tmp_path / "fakepkg" / "__init__.py").write_text("KP = 3000.0\n")
    (tmp_path / "mine.py").write_text(
        "import fakepkg\nfrom puma_ftc.controllers import Controller\n\n"
        "class P(Controller):\n    def step(self, t, q, dq, qd, dqd, ddqd):\n"
        "        return fakepkg.KP * (qd - q) + 300.0 * (dqd - dq)\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "fakepkg", raising=False)
    import fakepkg
    for edited in (False, True):  # and again once the file is edited
        if edited:
            (tmp_path / "mine.py").write_text((tmp_path / "mine.py").read_text() + "# ed\n")
        spec = _spec(tmp_path, {"p": "mine.py:P"}, fixed={"controller": "p"})
        assert sys.modules["fakepkg"] is fakepkg
    ((params, got),) = run_rows(spec)
    class P(PDLike):
        gain = 3000.0
    assert_metrics_equal(got, _expected(P(), params), "p")


def test_the_first_step_starts_from_the_rows_initial_state(mine):
    (mine / "moving.py").write_text(
        "from puma_ftc.controllers import Controller\n\n"
        "class AtRestOnly(Controller):\n    def step(self, t, q, dq, qd, dqd, ddqd):\n"
        "        if t == 0 and dq.any():\n            raise ValueError('moving at t = 0')\n"
        "        return 0 * q\n")
    _spec(mine, {"r": "moving.py:AtRestOnly"}, fixed={"controller": "r"})
    with pytest.raises(SpecError, match="moving at t = 0"):
        _spec(mine, {"r": "moving.py:AtRestOnly"}, fixed={"controller": "r", "dq0": 0.1})


def test_an_error_outside_the_file_is_puma_ftcs_not_the_entrys(mine):
    """A bug of puma-ftc met while checking a row of one's own is not reported as the
    file's failure (it propagates); one raised in the file, a ValueError or TypeError (what
    the file gave is wrong), or an error naming the entry, is."""
    from puma_ftc.campaign_own import _theirs
    from puma_ftc.own_files import own_attribute
    own = _spec(mine, {"pd": "mine.py:PD"}, fixed={"controller": "pd"}).controllers["pd"]
    try:
        {}.missing  # noqa: B018  (an AttributeError raised here, not in mine.py)
    except AttributeError as exc:
        assert not _theirs(exc, own)
    try:
        own_attribute(f"{own.file}:BrokenReset")[2]().reset(3, 0.001)
    except RuntimeError as exc:
        assert _theirs(exc, own)  # raised in the file
    assert _theirs(ValueError("bad"), own) and _theirs(TypeError("bad"), own)
    assert _theirs(RuntimeError("[controllers] pd: changed"), own)


def test_a_bug_of_puma_ftc_while_checking_propagates(mine, monkeypatch):
    from puma_ftc import campaign_own

    def broken(controller, scenario):  # as a mistake in first_step itself would
        return scenario.reference.sampl(0.0)
    monkeypatch.setattr(campaign_own, "first_step", broken)
    with pytest.raises(AttributeError, match="sampl"):
        _spec(mine, {"pd": "mine.py:PD"}, fixed={"controller": "pd"})


def test_identical_task_failures_are_printed_once_with_their_count(mine, tmp_path, capsys,
                                                                   monkeypatch):
    """A file edited mid-run fails every remaining task with one message: one line."""
    from puma_ftc import campaign
    spec_file = mine / "spec.toml"
    spec_file.write_text('[controllers]\npd = "mine.py:PD"\n[options]\nduration = 0.4\n'
                         '[fixed]\n"fault.kind" = "none"\ncontroller = "pd"\n')
    real = campaign.run_campaign

    def failing(*args, **kwargs):
        res = real(*args, **kwargs)
        res.errors[:] = ["1 run(s) of pd: A", "1 run(s) of pd: B", "1 run(s) of pd: A"]
        return res
    monkeypatch.setattr(campaign, "run_campaign", failing)
    assert main([str(spec_file), "--out", str(tmp_path / "o"), "--quiet", "--no-plot"]) == 1
    assert capsys.readouterr().err.splitlines() == [
        "failed task (reruns next time) (2 tasks): 1 run(s) of pd: A",
        "failed task (reruns next time): 1 run(s) of pd: B"]
