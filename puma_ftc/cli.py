"""The ``puma-ftc`` command."""

from __future__ import annotations

import argparse
import sys
import textwrap
import time
from dataclasses import replace
from pathlib import Path

from .cli_playback import (add_playback_args, check_playback, play_command, serve, watch,
                           write_html)
from .cli_util import (ProgressBar, _nonnegative_float, _nonnegative_int,
                       _positive_float, _positive_int, _write_json, check_writable,
                       load_controller)


def _check_dynamics(args) -> int:
    from .checks import compare, format_report
    from .robot import load_puma

    robot = load_puma(args.urdf)
    worst = compare(robot, n=args.n, seed=args.seed)
    print(format_report(worst, args.n, args.seed))
    bad = {k: v for k, v in worst.items() if k.startswith("pin_vs") and not v <= args.tol}
    if bad:
        print(f"\nFAIL: {len(bad)} quantities differ by more than {args.tol:g}", file=sys.stderr)
        return 1
    print(f"\nOK: Pinocchio equals the corrected closed form to {args.tol:g}")
    return 0


def _run(args) -> int:
    from . import generic_scenarios
    from .controllers import make_controller
    from .plant import make_plant
    from .robot import load_puma
    from .simulate import SimOptions, simulate

    for flag, what in (("csv", "trace.csv"), ("figures", "the figures")):
        if getattr(args, flag) and not args.out:
            raise ValueError(f"--{flag} writes {what} into --out: give --out DIR")
    _check_out(args.out, RUN_FILES, other=("table.md", "compare"))
    _check_seed(args)
    check_playback(args, live=args.meshcat)
    options = SimOptions(rate=args.rate, substeps=args.substeps, duration=args.duration,
                         seed=args.seed or 0, noise_q=args.noise_q, noise_dq=args.noise_dq,
                         torque_limit=args.torque_limit)
    _check_scenario_name(args.scenario)
    if args.scenario in generic_scenarios.REGISTRY and args.plant != "pinocchio":
        raise ValueError(f"{args.scenario} runs on the pinocchio plant only "
                         "(the closed form is the PUMA's)")
    if ":" in args.controller:  # FILE.py:NAME, a controller of one's own
        robot, scenario, nominal = _compare_setup(args)
        robot = load_puma() if robot is None else robot
        controller = load_controller(args.controller, nominal, "--controller")
        notes = [*_conditions(args, [], own=[controller]),
                 f"Controller of one's own: {controller.name} (`{args.controller}`).",
                 *_own_scenario_note(args, scenario)]
    elif args.scenario in generic_scenarios.REGISTRY:
        sized = {"duration": args.duration} if args.duration else {}  # onsets scale with it
        error = (args.model_scale, args.armature_scale) if _model_error(args) else None
        robot, controller, scenario = generic_scenarios.setup(
            args.scenario, args.controller, rate=args.rate, model_error=error, **sized)
        notes = _conditions(args, [args.controller], gains_rule=True)
    else:
        scenario = _puma_scenario(args)
        robot = load_puma()
        controller = make_controller(args.controller, nominal=_nominal(args))
        notes = _conditions(args, [args.controller]) + _own_scenario_note(args, scenario)
    plant = make_plant(args.plant, robot)
    server = serve(args.port) if args.meshcat else None  # a taken port before the run
    try:
        trace = simulate(plant, controller, scenario, options, progress=ProgressBar())
        _report(args, trace, scenario, controller, plant, notes)
    except BaseException:
        if server is not None:
            server.close()
        raise
    if server is not None:
        return watch(trace, server, args.speed, args.open)
    return 0


def _report(args, trace, scenario, controller, plant, notes) -> None:
    """``run``'s output after the simulation: the metrics, --out and --html."""
    from . import metrics
    from .compare import notes_text

    m = metrics.of_trace(trace)
    print(f"{scenario.name} with {controller.name} on the {plant.name} plant, "
          f"{trace.t[-1]:g} s at {args.rate:g} Hz\n")
    print(notes_text(notes), end="")
    print(metrics.format_table(m, units=metrics.UNITS))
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
"""The files ``run --out`` may write; a run removes those of an earlier one it does not
rewrite (a trace.csv or figures of another controller)."""


def _write_run(out: Path, trace, m, notes, csv: bool, figures: bool) -> None:
    """``run --out``: the trace, metrics.json (meta, conditions, metrics), and optionally
    trace.csv and the figures; then the earlier run's files of :data:`RUN_FILES` that
    were not rewritten are removed."""
    from . import metrics

    stale = {out / name for name in RUN_FILES if (out / name).is_file()}
    trace = replace(trace, meta={**trace.meta, "conditions": list(notes)})  # as compare's
    written = [trace.save(out / "trace.npz"), out / "metrics.json"]
    _write_json(out / "metrics.json", {"meta": trace.meta, "conditions": notes,
                                       "metrics": metrics.to_jsonable(m)})
    if csv:
        written.append(trace.to_csv(out / "trace.csv"))
    if figures:
        from .plots import run_figures
        written += run_figures(trace, out)
    for old in stale - set(written):
        old.unlink(missing_ok=True)
    print(f"\nwrote {out}/trace.npz, {out}/metrics.json" + (f", {out}/trace.csv" if csv else "")
          + (f", the figures in {out}" if figures else ""))


def _compare(args) -> int:
    from .compare import (check_trace_names, compare, default_controllers, load_gains,
                          markdown, notes_text, report_names, table, write_report)
    from .gains import RULED
    from .metrics import LEGEND
    from .simulate import SimOptions

    _check_out(args.out, report_names(), other=("metrics.json", "run"))
    _check_seed(args)
    if args.traces and not args.out:
        raise ValueError("--traces writes into the --out directory: give --out DIR")
    if args.traces and (Path(args.out) / "traces").exists() \
            and not (Path(args.out) / "traces").is_dir():
        raise ValueError(f"--out {args.out}: traces is a file, where --traces writes a "
                         "directory")
    controllers = None
    if args.controllers is not None:
        controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
        if not controllers:
            raise ValueError(f"--controllers names no controller: {args.controllers!r}")
    options = SimOptions(rate=args.rate, duration=args.duration, seed=args.seed or 0,
                         noise_q=args.noise_q, noise_dq=args.noise_dq,
                         torque_limit=args.torque_limit)
    robot, scenario, nominal = _compare_setup(args)  # nominal: also the gains' check's robot
    own = _own_controllers(args, nominal)
    gains, skipped = load_gains(args.gains, nominal) if args.gains else None, []
    run = controllers if controllers is not None or robot is None else RULED  # names run
    if gains and run is not None:  # a file of every controller's gains, a subset run
        skipped = sorted(set(gains) - set(run))
        gains = {k: v for k, v in gains.items() if k in run}
    notes = _conditions(args, controllers, gains_rule=robot is not None, gains_used=bool(gains),
                        own=own) + _own_scenario_note(args, scenario)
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
                               robot=robot, proposed=args.proposed)
    if not traces:
        raise ValueError("every controller diverged: " + "; ".join(
            f"{name}: {msg}" for name, msg in failures.items()))
    print(f"{args.scenario}: {len(traces)} controller{'s' * (len(traces) != 1)} in "
          f"{time.perf_counter() - t0:.1f} s\n")
    print(notes_text(notes), end="")
    print(markdown(table(traces), failures))
    print(textwrap.fill(LEGEND, 90) + "\n")
    if args.out:
        own_scenario = ":" in args.scenario  # no paper figure numbers, whatever its name
        written = write_report(args.out, scenario.name if own_scenario else args.scenario,
                               traces, failures, notes=notes,
                               paper_figures=False if own_scenario else None,
                               save_traces=args.traces, proposed=args.proposed)
        print(f"wrote {len(written)} files to {args.out}")
    return 0


def _check_scenario_name(name: str) -> str:
    """``name``, if it is a PUMA scenario's, another robot's generic scenario's or a file's
    of one's own (``FILE.py:NAME``, checked when it is loaded); else a ValueError listing
    them."""
    from . import generic_scenarios
    from .scenarios import SCENARIOS

    if name not in generic_scenarios.REGISTRY and name not in SCENARIOS and ":" not in name:
        raise ValueError(f"unknown scenario {name!r}; known: the PUMA's {', '.join(SCENARIOS)}; "
                         f"other robots' {', '.join(generic_scenarios.REGISTRY)}; or one of "
                         "your own, FILE.py:NAME")
    return name


def _puma_scenario(args):
    """The PUMA's scenario ``args.scenario`` names, sized to ``--duration`` and checked at
    ``--rate``: a built-in (:func:`scenarios.checked_scenario`) or one of one's own
    (:func:`own_files.own_scenario`)."""
    from .own_files import own_scenario
    from .scenarios import checked_scenario

    if ":" in args.scenario:
        return own_scenario(args.scenario, "scenario", args.duration, args.rate)
    return checked_scenario(args.scenario, args.duration, args.rate)


def _own_scenario_note(args, scenario) -> list[str]:
    """The conditions line of a scenario of one's own (none for a built-in)."""
    if ":" not in args.scenario:
        return []
    return [f"Scenario of one's own: {scenario.name} (`{args.scenario}`), "
            f"{scenario.duration:g} s."]


def _compare_setup(args):
    """``compare``'s (robot, scenario, nominal robot): for the PUMA's scenarios, built-in or
    one's own (:func:`_puma_scenario`), (None, the scenario, :func:`_nominal`); for another
    robot's generic scenario its preset, the scenario (sized to ``--duration``), and a
    payload-free copy of the preset, wrong as the model-error options say (the gains
    rule's model too)."""
    from . import generic_scenarios
    from .robot import with_model_error
    from .robots import load
    from .scenarios import SCENARIOS

    name = _check_scenario_name(args.scenario)
    if name in SCENARIOS or ":" in name:
        return None, _puma_scenario(args), _nominal(args)
    sized = {"duration": args.duration} if args.duration else {}  # onsets scale with it
    robot, scenario = generic_scenarios.get(name, **sized)
    nominal = load(generic_scenarios.REGISTRY[name][0])
    if _model_error(args):
        nominal = with_model_error(nominal, args.model_scale, args.armature_scale)
    return robot, scenario, nominal


def _campaign(args) -> int:
    from .campaign import run_args

    return run_args(args)


def _check_out(out, names, other) -> None:
    """Before anything runs: ``--out`` can be written, none of the command's file ``names``
    there is a directory, and it does not hold the output of the ``other`` command
    (``(its file, its name)``), whose files would mix with this one's."""
    check_writable(out, "--out", directory=True)
    if out is None:
        return
    for name in names:
        path = Path(out) / name
        if path.is_dir():
            raise ValueError(f"--out {out}: {path} is a directory, where this command "
                             "writes a file")
    if (Path(out) / other[0]).is_file():
        raise ValueError(f"--out {out} holds the output of `puma-ftc {other[1]}` "
                         f"({other[0]}): choose another directory")


def _check_seed(args) -> None:
    """``--seed`` seeds the measurement noise: refused without it (it would change nothing)."""
    if args.seed is not None and not (args.noise_q or args.noise_dq):
        raise ValueError("--seed seeds the measurement noise: give --noise-q or --noise-dq "
                         "too (without noise it changes nothing)")


def _model_error(args) -> bool:
    """Whether ``--model-scale`` or ``--armature-scale`` asks for a wrong nominal model."""
    return args.model_scale != 1.0 or args.armature_scale != 1.0


def _nominal(args):
    """The nominal PUMA of the model-based controllers: exact, or the one the model-error
    options describe (:func:`puma_ftc.robot.with_model_error`)."""
    from .robot import load_puma, with_model_error

    robot = load_puma()
    if not _model_error(args):
        return robot
    return with_model_error(robot, args.model_scale, args.armature_scale)


def _own_controllers(args, nominal) -> list:
    """The controllers of ``--add`` (:func:`load_controller`, built with ``nominal``);
    ValueError for one whose name is a registered controller's (its column would read as
    the package's) or repeats another's."""
    from .controllers import CONTROLLERS

    own = [load_controller(spec, nominal) for spec in args.add or ()]
    for c, spec in zip(own, args.add or ()):
        if c.name in CONTROLLERS:
            raise ValueError(f"--add {spec!r}: its name {c.name!r} is a built-in controller's; "
                             "give it another (name = '...' in its class)")
    names = [c.name for c in own]
    if len(set(names)) < len(names):
        raise ValueError(f"--add: controllers of one's own named alike ({', '.join(names)}): "
                         "give each its own name (name = '...'; the base's is 'controller')")
    return own


def _conditions(args, controllers, gains_rule: bool = False, gains_used: bool = True,
                own=()) -> list[str]:
    """What a run or comparison of ``controllers`` (names; None: all) and of ``own`` (the
    controllers of one's own) ran under, where it is not the default, one line each.
    ``gains_rule``: the gains come from the nominal robot too (another robot's generic
    scenario), so a model error reaches every controller; ``gains_used``: whether any
    table of ``--gains`` reached a controller run."""
    from .controllers import CONTROLLERS, REGISTRY, NominalModelController

    lines = []
    if gains_rule:
        from .generic_scenarios import REGISTRY as GENERIC

        lines.append(f"Robot {GENERIC[args.scenario][0]}: gains from the gains rule "
                     "(puma_ftc.gains.suggested_gains) for its payload-free nominal model, "
                     "not the PUMA's tuning.")
    if getattr(args, "gains", None) and gains_used:
        lines.append(f"Gains replaced from `{args.gains}`.")
    if _model_error(args):
        error = (f"link inertial parameters ×{args.model_scale:g}, "
                 f"joint armature ×{args.armature_scale:g}")
        if gains_rule:
            lines.append(f"Nominal model of the gains rule and of a model-based controller: "
                         f"{error}.")
        else:
            named = CONTROLLERS if controllers is None else controllers
            used = any(REGISTRY[c][2] for c in named if c in REGISTRY) \
                or any(isinstance(c, NominalModelController) for c in own)
            lines.append(f"Nominal model of the model-based controllers: {error}"
                         + ("." if used else " (no model-based controller ran)."))
    if args.rate != 1000.0 or getattr(args, "substeps", 1) != 1:
        lines.append(f"Controller rate {args.rate:g} Hz, {getattr(args, 'substeps', 1)} RK4 "
                     "step(s) per sample (default 1000 Hz, 1).")
    if args.duration is not None:
        lines.append(f"Duration {args.duration:g} s (set by --duration).")
    if args.noise_q or args.noise_dq:
        lines.append(f"Measurement noise: σ_q = {args.noise_q:g} rad, "
                     f"σ_q̇ = {args.noise_dq:g} rad/s, seed {args.seed or 0}.")
    if getattr(args, "torque_limit", None) is not None:
        lines.append(f"Actuator saturation: the commanded torque clipped to "
                     f"±{args.torque_limit:g} N·m, before the fault; the indices of u are of "
                     "the commanded torque.")
    return lines


def _model_error_args(p, other_robots: bool = False):
    also = " (on other robots also of the gains rule)" if other_robots else ""
    p.add_argument("--model-scale", type=_positive_float, default=1.0,
                   help=f"nominal model of the model-based controllers{also}: every link's "
                        "mass and inertia times this (default 1, exact)")
    p.add_argument("--armature-scale", type=_nonnegative_float, default=1.0,
                   help="and the joint armature (model.armature; on the PUMA "
                        "[0.31, 2.78, 0.83] kg m^2) times this (default 1; 0: none)")


def _torque_limit_arg(p):
    p.add_argument("--torque-limit", type=_positive_float, default=None,
                   help="actuator saturation: the commanded torque clipped to +-this, N m, "
                        "before the fault (default: none)")


def _noise_args(p):
    p.add_argument("--seed", type=_nonnegative_int, default=None,
                   help="measurement-noise seed, with --noise-q or --noise-dq (default 0)")
    p.add_argument("--noise-q", type=_nonnegative_float, default=0.0,
                   help="std of q measurement noise, rad (default 0: none)")
    p.add_argument("--noise-dq", type=_nonnegative_float, default=0.0,
                   help="std of dq measurement noise, rad/s (default 0: none)")


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``puma-ftc`` and its subcommands: check-dynamics, run, play, compare,
    campaign (each sets ``func``, the function that runs it)."""
    ap = argparse.ArgumentParser(prog="puma-ftc", description="Fault-tolerant control of the PUMA 560 (AFT2BC)")
    sub = ap.add_subparsers(dest="command", required=True)
    cd = sub.add_parser("check-dynamics", help="Pinocchio vs the paper's closed-form dynamics")
    cd.add_argument("-n", type=_positive_int, default=1000, help="number of random states (default 1000)")
    cd.add_argument("--seed", type=_nonnegative_int, default=0, help="random seed (default 0)")
    cd.add_argument("--tol", type=_positive_float, default=1e-10,
                    help="pass/fail bound on the largest absolute difference, in each "
                         "quantity's SI unit (default 1e-10)")
    cd.add_argument("--urdf", default=None, help="URDF path (default: the package's PUMA URDF, "
                                                  "urdf/puma560_3dof.urdf in the source tree); "
                                                  "its joints get the PUMA's identified "
                                                  "armature, as load_puma gives them")
    cd.set_defaults(func=_check_dynamics)

    _add_run(sub)

    pl = sub.add_parser("play", help="replay a saved run in Meshcat, or write it as HTML")
    pl.add_argument("run_dir", help="a run directory (with trace.npz) or a trace .npz")
    pl.add_argument("--html", metavar="PATH", default=None, help="write HTML instead of serving")
    add_playback_args(pl)
    pl.set_defaults(func=play_command)

    _add_compare(sub)

    from .campaign import add_arguments as campaign_arguments

    camp = sub.add_parser("campaign", help="many runs from a TOML spec (docs/campaigns.md): "
                                           "one CSV table and plots; rerun to resume")
    campaign_arguments(camp)
    camp.set_defaults(func=_campaign)
    return ap


def _add_run(sub) -> None:
    """The ``run`` subcommand."""
    from .controllers import CONTROLLERS
    from .gains import RULED
    from .generic_scenarios import REGISTRY as GENERIC
    from .scenarios import SCENARIOS

    run = sub.add_parser("run", help="simulate one scenario with one controller")
    run.add_argument("scenario", help=f"one of: {', '.join(SCENARIOS)}; on other robots "
                                      f"(puma_ftc.generic_scenarios): {', '.join(GENERIC)}; or "
                                      "one of your own on the PUMA, FILE.py:NAME (a Scenario, "
                                      "or a function returning one: "
                                      "examples/custom_scenario.py:scenario)")
    run.add_argument("--controller", default="pid",
                     help=f"one of: {', '.join(CONTROLLERS)} (default pid); on robots other "
                     f"than the PUMA one of: {', '.join(RULED)}; or one of your own, "
                     "FILE.py:NAME (as compare --add)")
    run.add_argument("--out", default=None, help="directory for trace.npz and metrics.json, made if missing; "
                                                  "an earlier run's files there that this one "
                                                  "does not write (trace.csv, figures) are "
                                                  "removed, others kept (default: none, only "
                                                  "the table is printed)")
    run.add_argument("--plant", default="pinocchio", choices=["pinocchio", "closed-form"],
                     help="plant backend (default pinocchio)")
    run.add_argument("--rate", type=_positive_float, default=1000.0,
                     help="controller rate, Hz (default 1000)")
    run.add_argument("--substeps", type=_positive_int, default=1, help="RK4 steps per sample (default 1)")
    run.add_argument("--duration", type=_positive_float, default=None,
                     help="seconds (default: the scenario's; the payload ramp spans the run; "
                          "on the PUMA fault onsets must lie inside it, so for short trials "
                          "use a -nofault scenario; another robot's scenario is rescaled to "
                          "the run: its motion, move time and fault onsets scale with it)")
    _noise_args(run)
    _model_error_args(run, other_robots=True)
    _torque_limit_arg(run)
    run.add_argument("--csv", action="store_true", help="also write trace.csv")
    run.add_argument("--figures", action="store_true",
                     help="also write payload, tracking, errors, torques (and adaptive_states, "
                          "or the controller's diagnostics) PNGs into --out")
    run.add_argument("--meshcat", action="store_true",
                     help="then play it in a Meshcat viewer on 127.0.0.1 (prints the URL)")
    run.add_argument("--html", metavar="PATH", default=None,
                     help="write one self-contained HTML animation")
    add_playback_args(run)
    run.set_defaults(func=_run)


def _add_compare(sub) -> None:
    """The ``compare`` subcommand."""
    from .controllers import CONTROLLERS
    from .gains import RULED
    from .scenarios import SCENARIOS

    cmp_ = sub.add_parser("compare", help="every controller on one scenario: Table 1 and the figures (test1: "
                               "Figures 3-6, 11; test2: 7-11)")
    cmp_.add_argument("scenario", help=f"one of: {', '.join(SCENARIOS)}; or another robot's "
                                       "(ur5-3dof, panda-3dof-cycloid, ...: "
                                       "puma_ftc.generic_scenarios), with the controllers "
                                       "that have a gain rule; or one of your own on the "
                                       "PUMA, FILE.py:NAME (as run)")
    cmp_.add_argument("--out", default=None, help="directory for table.md, table.csv and figures, made if "
                                                   "missing; an earlier report's files there "
                                                   "that this one does not write are removed, "
                                                   "others kept (default: none, only the table "
                                                   "is printed)")
    cmp_.add_argument("--traces", action="store_true",
                      help="also save every run as OUT/traces/<controller>.npz, for "
                           "`puma-ftc play` (4.7-7.7 MB each on Test 1)")
    cmp_.add_argument("--controllers", default=None,
                      help=f"comma-separated subset of: {', '.join(CONTROLLERS)} (default "
                           f"all; on other robots {', '.join(RULED)})")
    cmp_.add_argument("--rate", type=_positive_float, default=1000.0,
                      help="controller rate, Hz (default 1000)")
    cmp_.add_argument("--duration", type=_positive_float, default=None,
                      help="seconds (default: the scenario's; on the PUMA fault onsets must "
                           "lie inside it, other robots' scenarios are sized to it)")
    cmp_.add_argument("--gains", default=None, metavar="FILE",
                      help="TOML file of gains replacing defaults, one table per controller "
                           "(examples/gains/*.toml); with --controllers, the tables of the "
                           "others are skipped, and table.md says so")
    cmp_.add_argument("--add", action="append", metavar="FILE.py:NAME",
                      help="also run a controller of one's own: NAME in the Python file FILE "
                           "(a Controller instance or class, a NominalModelController class "
                           "built with the nominal robot, or a function returning one; "
                           "repeatable), e.g. examples/custom_controller.py:PDPlusAdaptiveBias")
    cmp_.add_argument("--proposed", default=None, metavar="NAME",
                      help="the controller run first and shown in the single-run figures "
                           "(torques, its adaptive states or diagnostics; default aft2bc if "
                           "it runs, else the first), by the name its table column has (a "
                           "controller of one's own: its name attribute, not the NAME of "
                           "--add)")
    _noise_args(cmp_)
    _torque_limit_arg(cmp_)
    _model_error_args(cmp_, other_robots=True)
    cmp_.set_defaults(func=_compare)


def main(argv=None) -> int:
    """``puma-ftc`` with arguments ``argv`` (None: ``sys.argv[1:]``): the subcommand's exit
    status, or 2 after printing a ValueError, OSError, RuntimeError or MemoryError, or 130
    after Ctrl-C."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, OSError, RuntimeError) as exc:
        print(f"puma-ftc: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C during a run: no traceback (a campaign says more)
        print("\npuma-ftc: interrupted", file=sys.stderr)
        return 130
    except MemoryError as exc:  # e.g. --rate 1e11: a run's trace does not fit in memory
        print(f"puma-ftc: error: out of memory ({str(exc) or 'no details'}); a shorter "
              "--duration or a lower --rate needs less", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
