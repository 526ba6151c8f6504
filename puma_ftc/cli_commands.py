"""``puma-ftc run`` and ``puma-ftc compare``: what they run and write, after
:mod:`puma_ftc.cli` has parsed their arguments (what both check first, the scenario they
set up and the conditions they record: :mod:`puma_ftc.cli_setup`)."""

from __future__ import annotations

import json
import sys
import textwrap
import time
from dataclasses import replace
from pathlib import Path

from . import _manifest
from ._notes import add_note
from .cli_playback import check_playback, serve, watch, write_html
from .cli_setup import (_check_armature_scale, _check_out, _check_scenario_name, _check_seed,
                        _compare_setup, _conditions, _generic_scenario, _model_error,
                        _nominal, _own_controllers, _own_scenario_note, _puma_scenario,
                        _scenario_line)
from .cli_util import CompareProgress, ProgressBar, _write_json, load_controller


def run_command(args) -> int:
    """``puma-ftc run`` with the parsed arguments ``args``: its exit status (0; the
    viewer's with --meshcat). A run that diverges raises :class:`SimulationDiverged` once
    its part up to the last sample before is written (--out, --html) and, with --meshcat,
    played until Ctrl-C."""
    from . import generic_scenarios
    from .plant import make_plant
    from .simulate import SimOptions, SimulationDiverged, simulate

    for flag, what in (("csv", "trace.csv"), ("figures", "the figures")):
        if getattr(args, flag) and not args.out:
            raise ValueError(f"--{flag} writes {what} into --out: give --out DIR")
    _check_out(args.out, RUN_FILES, "run")
    _check_seed(args)
    check_playback(args, live=args.meshcat)
    options = SimOptions(rate=args.rate, substeps=args.substeps, duration=args.duration,
                         seed=args.seed or 0, noise_q=args.noise_q, noise_dq=args.noise_dq,
                         torque_limit=args.torque_limit)
    _check_scenario_name(args.scenario)
    if args.scenario in generic_scenarios.REGISTRY:
        generic_scenarios.check_plant(args.scenario, args.plant)
    robot, controller, scenario, notes = _run_setup(args)
    plant = make_plant(args.plant, robot)
    server = serve(args.port) if args.meshcat else None  # a taken port before the run
    try:
        try:
            trace = simulate(plant, controller, scenario, options, progress=ProgressBar())
        except SimulationDiverged as exc:
            _report_diverged(args, exc, scenario, controller, plant, notes)
            if server is not None and exc.trace is not None and exc.trace.t.size >= 2:
                print(f"puma-ftc: the run diverged at t = {exc.t:.4f} s; the viewer plays it "
                      f"up to t = {exc.trace.t[-1]:g} s, its last sample before (on Ctrl-C: "
                      "the error, exit status 2)", file=sys.stderr, flush=True)
                watch(exc.trace, server, args.speed, args.open)  # until Ctrl-C; closes it
                server = None
            raise
        _report(args, trace, scenario, controller, plant, notes)
    except BaseException:
        if server is not None:
            server.close()
        raise
    if server is not None:
        return watch(trace, server, args.speed, args.open)
    return 0


def _run_setup(args):
    """(robot, controller, scenario, notes) of ``puma-ftc run``: a controller of one's own
    (FILE.py:NAME) on the scenario's robot, a built-in one on another robot's scenario
    (its gains from the gains rule), or on the PUMA; ``notes``: the conditions of the run."""
    from . import generic_scenarios
    from .controllers import make_controller
    from .robot import load_puma
    from .robots import load

    own_controller = ":" in args.controller or args.controller.endswith(".py")
    if args.gains and own_controller:
        raise ValueError(f"--gains replaces a built-in controller's gains; {args.controller} "
                         "is one of your own (set its gains in its file)")
    if own_controller:  # FILE.py:NAME, one of one's own
        robot, scenario, nominal = _compare_setup(args)
        robot = load_puma() if robot is None else robot
        controller = load_controller(args.controller, nominal, "--controller")
        notes = [*_conditions(args, [], own=[controller]),
                 f"Controller of one's own: {controller.name} (`{args.controller}`).",
                 *_own_scenario_note(args, scenario)]
    elif args.scenario in generic_scenarios.REGISTRY:
        error = (args.model_scale, args.armature_scale) if _model_error(args) else None
        gains = _run_gains(args, lambda: load(generic_scenarios.REGISTRY[args.scenario][0]))
        kwargs = _generic_scenario(args)[2]  # built once to check them (setup builds again)
        robot, controller, scenario = generic_scenarios.setup(
            args.scenario, args.controller, rate=args.rate, model_error=error, gains=gains,
            **kwargs)
        _check_armature_scale(args, robot)  # the plant: the preset, as its nominal model is
        notes = _conditions(args, [args.controller], gains_rule=True)
    else:
        scenario = _puma_scenario(args)
        robot, nominal = load_puma(), _nominal(args)
        controller = make_controller(args.controller, nominal=nominal,
                                     gains=_run_gains(args, lambda: nominal))
        notes = _conditions(args, [args.controller]) + _own_scenario_note(args, scenario)
    return robot, controller, scenario, [*_scenario_line(scenario), *notes]


def _gains_file(path, robot) -> dict:
    """:func:`compare.load_gains` of ``path`` on ``robot``; a file that cannot be read is a
    ValueError naming ``--gains`` (it printed only ``[Errno 2] No such file or directory:
    'x.toml'``)."""
    from .compare import load_gains

    try:
        return load_gains(path, robot)
    except OSError as exc:
        raise ValueError(f"--gains {path}: {exc.strerror or exc}") from None
    except ValueError as exc:  # its messages name the file; the flag, here
        raise ValueError(f"--gains: {exc}") from None


def _run_gains(args, robot) -> dict | None:
    """``run --gains``: the table of ``args.controller`` in the file (checked on the robot
    ``robot()`` gives, :func:`compare.load_gains`: loaded only with the flag), None without
    the flag; ValueError if the file has none."""
    if not args.gains:
        return None
    tables = _gains_file(args.gains, robot())
    if args.controller not in tables:
        raise ValueError(f"--gains {args.gains}: no [{args.controller}] table (it holds "
                         f"{', '.join(f'[{k}]' for k in tables) or 'none'})")
    return tables[args.controller]


def _report_diverged(args, exc, scenario, controller, plant, notes) -> None:
    """``run --out``/``--html`` of a run that diverged: what it recorded up to its last
    sample before (``exc.trace``), written as a run's files are, its metrics of that part,
    so that what led there can be looked at; a note on ``exc`` says where, or why nothing
    was written (fewer than the two samples a trace's metrics and playback need, or a
    failure writing them, which must not hide the divergence)."""
    if not (args.out or args.html):
        return
    rows = 0 if exc.trace is None else exc.trace.t.size
    if rows < 2:
        add_note(exc, f"(nothing written to {_targets(args)}: {rows} sample(s) recorded "
                      "before the divergence, fewer than the 2 a run's files need)")
        return
    last = exc.trace.t[-1]
    notes = [*notes, f"Diverged: the run up to t = {last:g} s, its last sample before the "
                     f"divergence ({exc})."]
    try:
        _report(args, exc.trace, scenario, controller, plant, notes)
    except (ValueError, OSError, RuntimeError) as failed:
        add_note(exc, f"(the run up to the divergence could not be written: {failed})")
        for note in getattr(failed, "__notes__", ()):  # what --out holds now
            add_note(exc, note)
        return
    add_note(exc, f"(the run up to t = {last:g} s, its last sample before the divergence, "
                  f"is written to {_targets(args)})")


def _targets(args) -> str:
    return " and ".join(str(p) for p in (args.out, args.html) if p)


def _report(args, trace, scenario, controller, plant, notes) -> None:
    """``run``'s output after the simulation: the metrics, --out and --html."""
    from . import metrics
    from .compare import TABLE_ROWS, notes_text

    m = metrics.of_trace(trace)
    print(f"{scenario.name} with {controller.name} on the {plant.name} plant, "
          f"{trace.t[-1]:g} s at {args.rate:g} Hz\n")
    print(notes_text(notes), end="")
    shown = {k: m[k] for k in TABLE_ROWS if k in m} | m  # in compare's order, then the rest
    print(metrics.format_table(shown, units=metrics.UNITS))
    print("\n" + textwrap.fill(metrics.LEGEND, 90))
    if args.torque_limit is not None:
        applied = abs(trace.u_applied).max(axis=0)
        print("max |u| applied (saturated, then the fault) [N·m]: "
              + ", ".join(f"{x:.4g}" for x in applied))
    if args.out:
        _write_run(Path(args.out), trace, m, notes, args.csv, args.figures)
    if args.html:
        write_html(trace, args.html, args.speed)


RUN_FILES = ("trace.npz", "metrics.json", "trace.csv", "payload.png", "tracking.png",
             "errors.png", "torques.png", "adaptive_states.png", "diagnostics.png")
"""The files ``run --out`` may write; a run removes those of an earlier one there (those
its list names, :data:`_manifest.NAME`; in a folder without one, known by its metrics.json,
these names) it does not rewrite (a trace.csv or figures of another controller)."""


def _write_run(out: Path, trace, m, notes, csv: bool, figures: bool) -> None:
    """``run --out``: the earlier run's files are removed (those of its list,
    :data:`_manifest.NAME`; without one, those of :data:`RUN_FILES` if ``out`` holds an
    earlier run: its metrics.json, with a run's keys), then the trace, metrics.json (meta,
    conditions, metrics), and optionally trace.csv and the figures are written, and the
    list of this one's (:class:`_manifest.Writing`)."""
    from . import metrics

    stale = _manifest.listed(out, "run")
    if stale is None:  # no list: an earlier run is known by its metrics.json, its files by name
        earlier = _is_run_record(out / "metrics.json")
        stale = [out / name for name in RUN_FILES if earlier and (out / name).is_file()]
    files = _manifest.Writing(out, "run", stale)
    trace = replace(trace, meta={**trace.meta, "conditions": list(notes)})  # as compare's
    with files.replacing("run"):  # removed first: a run stopped midway mixes no two
        trace.save(files.add(out / "trace.npz"))  # listed as it is about to be written
        _write_json(files.add(out / "metrics.json"), {"meta": trace.meta, "conditions": notes,
                                                      "metrics": metrics.to_jsonable(m)})
        if csv:
            trace.to_csv(files.add(out / "trace.csv"))
        if figures:
            from .plots import run_figures
            run_figures(trace, out, writing=files.add)
    files.done()
    print(f"\nwrote {out}/trace.npz, {out}/metrics.json" + (f", {out}/trace.csv" if csv else "")
          + (f", the figures in {out}" if figures else "") + _removed(out, files.earlier))


def compare_command(args) -> int:
    """``puma-ftc compare`` with the parsed arguments ``args``: its exit status (0)."""
    from .compare import (check_trace_names, compare, default_controllers, markdown,
                          notes_text, report_files, table, write_report)
    from .gains import RULED
    from .metrics import LEGEND
    from .simulate import SimOptions

    controllers = _compare_checks(args)
    options = SimOptions(rate=args.rate, duration=args.duration, seed=args.seed or 0,
                         noise_q=args.noise_q, noise_dq=args.noise_dq,
                         torque_limit=args.torque_limit)
    robot, scenario, nominal = _compare_setup(args)  # nominal: also the gains' check's robot
    own = _own_controllers(args, nominal)
    if controllers is not None and own:  # an --add controller named there too: run once
        controllers = [c for c in controllers if c not in {o.name for o in own}]
    gains, skipped = _gains_file(args.gains, nominal) if args.gains else None, []
    run = controllers if controllers is not None or robot is None else RULED  # names run
    if gains and run is not None:  # a file of every controller's gains, a subset run
        skipped = sorted(set(gains) - set(run))
        gains = {k: v for k, v in gains.items() if k in run}
    notes = [*_scenario_line(scenario), *_conditions(
        args, controllers, gains_rule=robot is not None, gains_used=bool(gains), own=own),
        *_own_scenario_note(args, scenario)]
    if skipped:
        why = "not in --controllers" if controllers is not None else "no gain rule on this robot"
        notes.append(f"Gains of {', '.join(skipped)} in `{args.gains}` not used ({why}).")
    if own:
        notes.append("Controllers of one's own: " + ", ".join(
            f"{c.name} (`{spec}`)" for c, spec in zip(own, args.add)) + ".")
        named = default_controllers(robot is None) if controllers is None else controllers
        controllers = [*named, *own]
        if args.traces:  # before the runs, not after them in write_report
            check_trace_names([c if isinstance(c, str) else c.name for c in controllers])
    t0 = time.perf_counter()
    traces, failures = compare(scenario, controllers, options, gains=gains, nominal=nominal,
                               robot=robot, proposed=args.proposed,
                               progress=CompareProgress(args.scenario))
    if not traces:
        raise ValueError("every controller diverged: " + "; ".join(
            f"{name}: {msg}" for name, msg in failures.items()))
    gone = f"; {len(failures)} more diverged ({', '.join(failures)})" if failures else ""
    print(f"{args.scenario}: {len(traces)} controller{'s' * (len(traces) != 1)} in "
          f"{time.perf_counter() - t0:.1f} s{gone}\n")
    print(notes_text(notes), end="")
    print(markdown(table(traces), failures))
    print(textwrap.fill(LEGEND, 90) + "\n")
    if args.out:
        own_scenario = ":" in args.scenario  # no paper figure numbers, whatever its name
        earlier = report_files(args.out)
        written = write_report(args.out, scenario.name if own_scenario else args.scenario,
                               traces, failures, notes=notes,
                               paper_figures=False if own_scenario else None,
                               save_traces=args.traces, proposed=args.proposed,
                               plot=not args.no_plot)
        print(f"wrote {len(written)} files to {args.out}" + _removed(args.out, earlier))
    return 0


def _is_run_record(path) -> bool:
    """Whether ``path`` is the metrics.json of a ``run --out`` (its meta, conditions and
    metrics), not another tool's."""
    try:
        with open(path, encoding="utf-8") as f:
            record = json.load(f)
    except (OSError, ValueError):
        return False
    return isinstance(record, dict) and {"meta", "conditions", "metrics"} <= record.keys()


def _removed(out, earlier) -> str:
    """``"; removed N files of the earlier one there (...)"`` for those of ``earlier``
    (paths in ``out``) that are gone now, else ``""``."""
    gone = [p for p in earlier if not p.exists()]
    if not gone:
        return ""
    names = ", ".join(str(p.relative_to(out)) for p in sorted(gone))
    return f"; removed {len(gone)} file{'s' * (len(gone) != 1)} of the earlier one there ({names})"


def _compare_checks(args) -> list | None:
    """The checks of ``puma-ftc compare``'s arguments that need no run, made before any
    (the --out directory, the seed, --traces and --no-plot without --out, a file where
    the traces go); returns the names of --controllers (None: not given)."""
    from .compare import report_names

    _check_out(args.out, report_names(), "compare")
    _check_seed(args)
    if args.traces and not args.out:
        raise ValueError("--traces writes into the --out directory: give --out DIR")
    if args.no_plot and not args.out:
        raise ValueError("--no-plot skips the figures of the --out directory: give --out DIR "
                         "(without it only the table is printed)")
    if args.traces and (Path(args.out) / "traces").exists() \
            and not (Path(args.out) / "traces").is_dir():
        raise ValueError(f"--out {args.out}: traces is a file, where --traces writes a "
                         "directory")
    if args.controllers is None:
        return None
    controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
    if not controllers:
        raise ValueError(f"--controllers names no controller: {args.controllers!r}")
    return controllers
