"""Every controller on the same scenario: the paper's Table 1 and Figures 3-11.

``compare(scenario)`` runs each named controller (default: all registered) on a fresh
plant with the same options; ``write_report(out, ...)`` writes ``table.md``, ``table.csv``
and the figures (and, asked, every trace). A controller whose run diverges is reported as
such, not dropped.
"""

from __future__ import annotations

import csv
import functools
import re
import textwrap
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

from . import metrics, plots
from ._files import write_atomically, write_text_atomically
from .metrics import UNITS  # noqa: F401  (re-exported: compare.UNITS was its first home)
from ._toml import tomllib
from .controllers import (CONTROLLERS, Controller, NominalModelController, controller_gains,
                          make_controller)
from .gains import RULED, reference_configurations
from .gains import make_controller as ruled_controller
from .robot import Robot, load_puma, with_model_error
from .scenarios import PUMA_NAME, Scenario, get_scenario
from .simulate import SimOptions, SimulationDiverged, check_options, simulate

TABLE_ROWS = ("IAE", "ISE", "IATE", "ISV", "IAE_after_fault", "post_fault_peak", "recovery_time",
              "band", "max_abs_u", "chattering")
# Figure numbers of the paper for each test: payload, tracking, errors, torques.
FIGURES = {"test1": (3, 4, 5, 6), "test2": (7, 8, 9, 10)}
_FIGURE_KINDS = ("payload", "tracking", "errors", "torques")
# A controller's name as the file name of its trace (write_report(save_traces=True)).
_FILE_NAME = re.compile(r"[A-Za-z0-9_+-][A-Za-z0-9_.+-]*")


def compare(scenario: Scenario | str, controllers=None, options: SimOptions = SimOptions(),
            proposed: str | None = None, gains=None, nominal=None, robot=None):
    """Run ``controllers`` (names, default all registered, or :class:`Controller`
    instances of your own, mixed freely) on ``scenario`` (a :class:`Scenario`, or the
    name of one of :data:`~puma_ftc.scenarios.SCENARIOS` or of
    :data:`puma_ftc.generic_scenarios.REGISTRY`), all with the same ``options``;
    ``proposed`` (a name among them; default ``"aft2bc"`` if it is run) runs first.
    An instance is run as given (simulate resets it) under its ``name``, which must not
    repeat another's. ``gains``: ``{controller: {field: value}}`` replacing some default
    gains of named controllers (for example from :func:`load_gains`); every named
    controller must be among those run. ``nominal``: the :class:`~puma_ftc.robot.Robot`
    whose model the named model-based controllers are given (each takes its own copy; default
    the exact robot without payload); a wrong one from
    :func:`~puma_ftc.robot.with_model_error` measures what the exact model is worth. An
    instance keeps the model it was built with (a model-based one of yours,
    :class:`~puma_ftc.controllers.NominalModelController`, given ``nominal`` here is
    warned about: build it from the same robot).

    The robot: the PUMA (a fresh :func:`~puma_ftc.robot.load_puma` for each run, and
    each named controller with its default gains, tuned on the PUMA), unless ``robot``
    (a :class:`~puma_ftc.robot.Robot`, such as one of :func:`puma_ftc.robots.load`) or the
    scenario's ``meta`` names another: ``meta["robot_load"]``, how
    :func:`~puma_ftc.generic_scenarios.scenario_for` records the robot it was made for (that
    robot is loaded), else ``meta["robot"]``, a :data:`puma_ftc.robots.PRESETS` name (the
    preset is loaded). On another robot every run
    is on that one robot (:func:`simulate` restores its payload after each), and each
    named controller gets :func:`puma_ftc.gains.suggested_gains` for ``nominal`` over 51
    configurations of the reference, at ``options.rate``, as
    :func:`puma_ftc.generic_scenarios.setup` gives them, then ``gains`` replaces some of
    those; only the controllers with a gain rule, :data:`puma_ftc.gains.RULED`, can be
    named there (the default is those).

    Returns ``(traces, failures)``: ``{name: Trace}`` and ``{name: message}`` for runs that
    diverged. ValueError, before any run, for ``options`` that are not a
    :class:`SimOptions`, a scenario whose fault or payload does not fit the run, an unknown
    or empty list of controllers (one name alone is a list of one), an instance without a
    string name, a repeated name, a ``proposed`` not among them, gains a
    controller refuses (of the wrong length, say), a controller without a gain rule named
    for another robot, a scenario for another robot than ``robot`` or for that robot loaded
    otherwise (or, without ``robot``, for a robot neither recorded nor a preset), a
    scenario or ``nominal`` for another number of joints; a warning for a ``nominal`` of
    another robot.
    """
    check_options(options)
    scenario, robot = _scenario_and_robot(scenario, robot)
    on_puma = robot is None or robot.name in _PUMA
    given, names = _controllers_to_run(controllers, on_puma, robot)
    _check_proposed(proposed, names)
    gains = dict(gains or {})
    by_name = [c for c in given if isinstance(c, str)]  # instances take no gains
    unused = [c for c in gains if c not in by_name]
    if unused:
        raise ValueError(f"gains for {unused}, which this comparison does not run by name "
                         f"({', '.join(names)})")
    if nominal is not None:
        _check_nominal(nominal, scenario, PUMA_NAME if robot is None else robot.name)
        own = [c.name for c in given if isinstance(c, NominalModelController)
               and not c.model == nominal.model]  # one built from this nominal: no news
        if own:
            warnings.warn(f"nominal reaches the named controllers only: {own} keep the model "
                          "they were built with (build them from the same nominal robot)",
                          stacklevel=2)
    # a fault or payload wrong for the run is the scenario's, not the first controller's
    scenario.validate(options.duration or scenario.duration, options.rate)
    build = _builder(scenario, robot, on_puma, nominal, gains, options.rate)
    built = {name: c if isinstance(c, Controller) else build(c) for name, c in zip(names, given)}
    for name in gains:  # a gain of the wrong length fails here, not after the runs before it
        built[name].reset(len(scenario.q0), 1.0 / options.rate)
    first = "aft2bc" if proposed is None else proposed
    names.sort(key=lambda c: c != first)
    traces, failures = {}, {}
    for name in names:
        try:
            plant = load_puma() if robot is None else robot
            traces[name] = simulate(plant, built[name], scenario, options)
        except SimulationDiverged as exc:
            failures[name] = str(exc)
        except Exception as exc:  # a fault of the code: raised, saying whose run it was
            if hasattr(exc, "add_note"):  # Python 3.11
                exc.add_note(f"(compare: while running controller {name!r}; run to the end: "
                             f"{', '.join(traces) or 'none'}; diverged: "
                             f"{', '.join(failures) or 'none'})")
            raise
    return traces, failures


_PUMA = (PUMA_NAME, "puma")  # the PUMA's names in a scenario's and a robot's meta


def default_controllers(on_puma: bool = True) -> list[str]:
    """The controllers :func:`compare` runs when given none: every registered one on the
    PUMA (``on_puma``), those with a gain rule (:data:`puma_ftc.gains.RULED`) on another
    robot, in the registry's order."""
    return list(CONTROLLERS) if on_puma else [c for c in CONTROLLERS if c in RULED]


def check_trace_names(names) -> None:
    """ValueError unless every controller name of ``names`` can name a trace file
    (``traces/<name>.npz``: letters, digits and _ . + -, not starting with a dot) and no
    two differ only in case (one file on a case-insensitive file system)."""
    bad = [n for n in names if not _FILE_NAME.fullmatch(n)]
    if bad:
        raise ValueError(f"controller name(s) {bad} cannot name a trace file (letters, "
                         "digits and _ . + - only, not starting with a dot)")
    folded = [n for n in names if [m.lower() for m in names].count(n.lower()) > 1]
    if folded:
        raise ValueError(f"controller names {folded} differ only in case: their trace "
                         "files would overwrite each other")


def _controllers_to_run(controllers, on_puma: bool, robot):
    """(the controllers of :func:`compare`, names and instances, as a list; their names):
    ``controllers`` as given (one name or instance alone is a list of one), by default
    every registered one, on another robot than the PUMA (``on_puma`` False, ``robot``)
    those with a gain rule. ValueError for none, an unknown name, a name without a gain
    rule on another robot, or a name given twice."""
    if isinstance(controllers, (str, Controller)):  # one: not its letters ('p', 'i', 'd')
        controllers = [controllers]
    given = default_controllers(on_puma) if controllers is None else list(controllers)
    if not given:
        raise ValueError("no controller to compare (controllers is empty)")
    unknown = [c for c in given if not isinstance(c, Controller) and c not in CONTROLLERS]
    if unknown:
        raise ValueError(f"unknown controller(s) {unknown}; known: {', '.join(CONTROLLERS)} "
                         "(from Python, also a Controller instance)")
    unruled = [c for c in given if not on_puma and isinstance(c, str) and c not in RULED]
    if unruled:
        raise ValueError(f"controller(s) {unruled} have gains for the PUMA alone, no rule "
                         f"that sizes them to {robot.name!r}; those with one: "
                         f"{', '.join(RULED)} (puma_ftc.gains.suggested_gains); from "
                         "Python, also an instance with gains of your own")
    names = [c.name if isinstance(c, Controller) else c for c in given]
    unnamed = [type(c).__name__ for c, n in zip(given, names) if not (isinstance(n, str) and n)]
    if unnamed:
        raise ValueError(f"controller(s) of class {unnamed} have no name (a name = '...' "
                         "string of the class or instance labels its runs and files)")
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ValueError(f"controller name(s) {repeated} given twice")
    return given, names


def _builder(scenario, robot, on_puma: bool, nominal, gains: dict, rate: float):
    """A function of a controller's name building it for :func:`compare`: on the PUMA
    with its default gains and ``nominal`` (default a fresh PUMA), on another ``robot``
    with the gain rule's gains for ``nominal`` (default a payload-free copy of ``robot``)
    over 51 configurations of ``scenario``'s reference at ``rate`` Hz; ``gains``
    ({name: {field: value}}) replacing some."""
    if on_puma:
        nominal = load_puma() if nominal is None else nominal
        return lambda c: make_controller(c, nominal, gains.get(c))
    nominal = with_model_error(robot) if nominal is None else nominal  # payload-free
    # the configurations once, and only if a named controller asks for them
    q_path = functools.cache(lambda: reference_configurations(scenario))
    return lambda c: ruled_controller(c, nominal, q=q_path(), rate=rate, gains=gains.get(c))


def _scenario_and_robot(scenario, robot):
    """``(scenario, robot)`` as :func:`compare` runs them: the scenario by name or as
    given; the robot given, that of the scenario's preset, or None for the PUMA."""
    from . import generic_scenarios, robots
    from .generic_scenarios import robot_signature

    if isinstance(scenario, str):
        if scenario in generic_scenarios.REGISTRY:
            preset, scenario = generic_scenarios.get(scenario)
            robot = preset if robot is None else robot
        else:
            scenario = get_scenario(scenario)
    if not isinstance(scenario, Scenario):
        raise ValueError(f"scenario must be a Scenario or a scenario's name, got "
                         f"{type(scenario).__name__}")
    meant = scenario.meta.get("robot")
    made = scenario.meta.get("robot_load")  # how scenario_for's robot was loaded
    if robot is None:
        if meant is None or meant in _PUMA:
            return scenario, None
        if made is None and meant not in robots.PRESETS:
            raise ValueError(f"scenario {scenario.name!r} is for robot {meant!r}, which is not "
                             f"a preset ({', '.join(robots.PRESETS)}): give robot=, the robot "
                             "it was made for")
        try:  # the robot it was made for: a preset, or as it was loaded
            robot = robots.load(meant) if made is None else robots.load(**made)
        except (ValueError, TypeError, OSError) as exc:
            raise ValueError(f"cannot load robot {meant!r} as scenario {scenario.name!r} "
                             f"records it ({exc}): give robot=, the robot it was made for") \
                from None
    if not isinstance(robot, Robot):
        raise ValueError(f"robot must be a puma_ftc Robot (robots.load, load_puma), got "
                         f"{type(robot).__name__}")
    if meant is not None and meant != robot.name and not {meant, robot.name} <= set(_PUMA):
        raise ValueError(f"scenario {scenario.name!r} is for robot {meant!r}, not for the "
                         f"robot given, {robot.name!r}")
    if made is not None and hasattr(robot, "load_args") and robot_signature(robot) != made:
        raise ValueError(f"scenario {scenario.name!r} was made for {meant!r} loaded as "
                         f"{made}, not as the robot given, {robot_signature(robot)}")
    if scenario.n != robot.nv:
        raise ValueError(f"scenario {scenario.name!r} has {scenario.n} joints, robot "
                         f"{robot.name!r} {robot.nv}")
    return scenario, robot


def _check_nominal(nominal, scenario, plant: str) -> None:
    """ValueError for a ``nominal`` that is not a Robot of the scenario's joint count; a
    warning for one of another name than the ``plant``'s (a wrong model is made from the
    robot itself: robot.with_model_error keeps its name)."""
    if not isinstance(nominal, Robot):
        raise ValueError(f"nominal must be a puma_ftc Robot, got {type(nominal).__name__}")
    if nominal.nv != scenario.n:
        raise ValueError(f"nominal robot {nominal.name!r} has {nominal.nv} joints, scenario "
                         f"{scenario.name!r} {scenario.n}")
    if nominal.name != plant and not {nominal.name, plant} <= set(_PUMA):
        warnings.warn(f"nominal is robot {nominal.name!r}, the runs are on {plant!r}: the "
                      "model-based controllers (and on another robot than the PUMA, every "
                      "gain rule) get another robot's model", stacklevel=3)


def _check_proposed(proposed, names):
    """ValueError unless ``proposed`` is None or one of ``names``."""
    if proposed is not None and proposed not in names:
        raise ValueError(f"proposed controller {proposed!r} is not among those given "
                         f"({', '.join(map(str, names))})")


def load_gains(path, robot=None) -> dict:
    """``{controller: {field: value}}`` from the TOML file ``path``: one table per
    controller, e.g. ``[aft2bc]`` then ``c1 = 80.0`` (arrays are per-joint gains, or
    the gain's own pair such as AFT2BC's ``sigma``). ValueError naming the file and the
    table if it is not valid TOML, not tables of gains, names an unknown controller or
    gain, holds a value the gains refuse (:func:`controllers.controller_gains`) or, given
    a ``robot``, a value the controller refuses when a run on that robot resets it (a
    per-joint gain of another length, for example)."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: not valid TOML: {exc}") from None
    bad = [k for k, v in data.items() if not isinstance(v, dict)]
    if bad:
        raise ValueError(f"{path}: {bad} must be tables of gains, e.g. [aft2bc] c1 = 10.0")
    for name, table in data.items():
        try:
            controller_gains(name, table)  # unknown controllers and gains, bad values
            if robot is not None:  # what every run does first: lengths, sets, ...
                if not hasattr(robot, "nv"):
                    raise TypeError(f"robot must be a puma_ftc Robot, got {robot!r}")
                make_controller(name, robot, table).reset(robot.nv, 1e-3)
        except ValueError as exc:
            raise ValueError(f"{path}: [{name}]: {exc}") from None
    return data


def table(traces: dict, band=None) -> dict:
    """``{controller: metrics}``: :func:`metrics.of_trace` of each of ``traces``
    (``{name: Trace}``). ``band`` [rad] (a number or one per joint): the recovery band of
    every controller; default each run's own, :func:`metrics.default_band` (so that each
    recovers into a band of its own pre-fault error; give one band to compare recovery
    times in the same band, and for a fault within a second of the start, whose default
    window holds the start-up transient)."""
    return {name: metrics.of_trace(tr, band=band) for name, tr in traces.items()}


def markdown(tab: dict, failures: dict | None = None, rows=TABLE_ROWS) -> str:
    """Table 1 as Markdown: one row per (index, joint), one column per controller.

    ``tab``: ``{controller: metrics}`` as from :func:`table`; ``rows``: the index names
    shown, in order (those missing from the first controller's metrics are skipped);
    ``failures``: ``{controller: message}`` appended below the table (None: none).
    ValueError if ``tab`` is empty.
    """
    if not tab:
        raise ValueError("no controller to tabulate (every one diverged?)")
    rows = [rows] if isinstance(rows, str) else rows  # one index: not its letters
    names = list(tab)
    n = len(next(iter(tab.values()))["IAE"])
    lines = ["| index | joint | " + " | ".join(names) + " |", "|---|---|" + "---:|" * len(names)]
    for key in rows:
        if key not in next(iter(tab.values())):
            continue
        for j in range(n):
            cells = [_fmt(tab[c][key][j]) for c in names]
            lines.append(f"| {key} [{UNITS[key]}] | {j + 1} | " + " | ".join(cells) + " |")
    for name, msg in (failures or {}).items():
        lines.append(f"\n{name}: {msg}")
    return "\n".join(lines) + "\n"


def notes_text(notes) -> str:
    """``notes`` (lines of the conditions of a run; one string is one line) one per line,
    then a blank line; "" for none."""
    notes = [notes] if isinstance(notes, str) else list(notes)  # not one line per letter
    return "".join(f"{line}\n" for line in notes) + ("\n" if notes else "")


def _fmt(x) -> str:
    return "inf" if np.isinf(x) else ("-" if np.isnan(x) else f"{x:.4g}")


def write_csv(path: Path, tab: dict, failures: dict | None = None) -> Path:
    """Write ``tab`` (``{controller: metrics}``) to ``path`` as tidy CSV (controller,
    index, unit, joint, value, status; the indices of ``TABLE_ROWS``), atomically; returns
    ``path``. Each controller of ``failures`` (``{controller: message}``) has the same rows
    with the value nan and the status ``diverged`` (the message is in ``table.md``), the
    others the status ``ok``: a run that diverged is not dropped from the file."""
    first = next(iter(tab.values()), {})
    keys = [k for k in TABLE_ROWS if k in first]
    n = len(first.get("IAE", ()))

    def write(f):
        w = csv.writer(f)
        w.writerow(["controller", "index", "unit", "joint", "value", "status"])
        for name, m in tab.items():
            for key in TABLE_ROWS:
                if key in m:
                    for j, v in enumerate(m[key]):
                        w.writerow([name, key, UNITS[key], j + 1, repr(float(v)), "ok"])
        for name in failures or {}:
            for key in keys:
                for j in range(n):
                    w.writerow([name, key, UNITS[key], j + 1, "nan", "diverged"])

    return write_atomically(path, write)


def report_names() -> list[str]:
    """The names of the files :func:`write_report` may write in its ``out`` (besides
    ``traces/*.npz``): the tables and every test's figures."""
    names = {"table.md", "table.csv", "fig11_indices.png", "indices.png", "adaptive_states.png",
             "diagnostics.png"}
    for numbers in (*FIGURES.values(), _FIGURE_KINDS):
        names.update(_name(k, what) for k, what in zip(numbers, _FIGURE_KINDS))
    return sorted(names)


def report_files(out: str | Path) -> list[Path]:
    """The files of a :func:`write_report` in ``out`` as they are now (those of
    :func:`report_names`, and ``traces/*.npz``): what a new report there replaces."""
    out = Path(out)
    found = [out / name for name in report_names() if (out / name).is_file()]
    return found + sorted(p for p in (out / "traces").glob("*.npz") if p.is_file())


def write_report(out: str | Path, scenario_name: str, traces: dict, failures: dict,
                 proposed: str | None = None, notes=(), save_traces: bool = False,
                 band=None, paper_figures: bool | None = None) -> list[Path]:
    """``table.md``, ``table.csv`` and the figures of the paper for one test into ``out``.

    ``scenario_name`` titles the table and figures and picks the paper's figure numbers
    (``test1``, ``test2`` and their variants; ``paper_figures=False``: none, for a scenario
    of one's own whatever its name; True: the name must be one of those);
    ``table.md`` ends with :data:`metrics.LEGEND` (what the indices measure);
    ``traces`` (``{name: Trace}``) and ``failures`` (``{name: message}``) are as from
    :func:`compare`; the single-run figures (payload, torques, and the controller's adaptive
    states or diagnostics, :func:`plots.controller_figure`) show
    ``proposed`` (a name among ``traces`` or ``failures``, default ``"aft2bc"``), or the
    first trace if it diverged or was not run; ``notes``: lines written under the title of
    ``table.md`` (the conditions of the comparison); ``band``: as for :func:`table`.
    ``save_traces``: also each trace as ``out/traces/<name>.npz`` (:meth:`Trace.save`, with ``notes`` as
    ``meta["conditions"]``; ``puma-ftc play`` replays one; 4.7-7.7 MB each for Test 1). The files
    of an earlier report in ``out`` (:func:`report_files`) that this one does not write
    (another test's figures, a trace of a run that now diverged or was not asked for) are
    removed once the report is written, so that ``out`` holds one report; other files
    are left alone. Returns the paths written; ValueError, before
    anything is written, if ``traces`` is empty (every controller diverged), ``proposed``
    names neither a trace nor a failure or, with ``save_traces``, a name is not a plain file
    name or differs from another only in case.
    """
    out = Path(out)
    notes = [notes] if isinstance(notes, str) else list(notes)  # one string: one line
    if not traces:
        raise ValueError(f"every controller diverged: {failures}")
    _check_proposed(proposed, [*traces, *failures])
    if save_traces:
        check_trace_names(list(traces))
    out.mkdir(parents=True, exist_ok=True)
    stale = report_files(out)
    tab = table(traces, band)
    header = f"# {scenario_name}: performance indices\n\n" + notes_text(notes)
    legend = "\n" + textwrap.fill(metrics.LEGEND, 90) + "\n"
    written = [write_text_atomically(out / "table.md", header + markdown(tab, failures) + legend),
               write_csv(out / "table.csv", tab, failures)]
    if save_traces:  # before the figures: a figure that fails loses no run
        conditions = {"conditions": list(notes)}
        written += [replace(tr, meta={**tr.meta, **conditions}).save(out / "traces" / f"{name}.npz")
                    for name, tr in traces.items()]
    base = scenario_name.split("-")[0]
    if paper_figures and base not in FIGURES:
        raise ValueError(f"paper_figures=True: {scenario_name!r} is none of the paper's tests "
                         f"({', '.join(FIGURES)})")
    if paper_figures is False:
        base = None
    f_pay, f_track, f_err, f_u = FIGURES.get(base, ("payload", "tracking", "errors", "torques"))
    main = traces.get("aft2bc" if proposed is None else proposed, next(iter(traces.values())))
    figs = {
        _name(f_pay, "payload"): plots.payload(main, f"Payload variation ({scenario_name})"),
        _name(f_track, "tracking"): plots.tracking(traces, f"Joint angle tracking ({scenario_name})"),
        _name(f_err, "errors"): plots.errors(traces, f"Tracking errors ({scenario_name})"),
        _name(f_u, "torques"): plots.torques(main, f"Control input of {main.meta['controller']} ({scenario_name})"),
        _name(11 if base in FIGURES else None, "indices"):
            plots.index_histogram(tab, title=f"Performance indices ({scenario_name})"),
    }
    states = plots.controller_figure(main, f" of {main.meta['controller']} ({scenario_name})")
    if states is not None:
        figs[f"{states[0]}.png"] = states[1]
    written += [plots.save(fig, out / name) for name, fig in figs.items()]
    for old in set(stale) - set(written):  # an earlier report's, not this one's
        old.unlink(missing_ok=True)
    traces_dir = out / "traces"
    if traces_dir.is_dir() and not any(traces_dir.iterdir()):  # emptied above: not left
        traces_dir.rmdir()
    return written


def _name(number, what):
    return f"fig{number:02d}_{what}.png" if isinstance(number, int) else f"{what}.png"
