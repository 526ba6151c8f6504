"""The ``puma-ftc`` command: its parser, and ``main``; ``run`` and ``compare`` are in
:mod:`puma_ftc.cli_commands`."""

from __future__ import annotations

import argparse
import difflib
import sys
import warnings

# RUN_FILES re-exported: cli was its home
from ._notes import print_notes
from .cli_commands import RUN_FILES, compare_command, run_command  # noqa: F401
from .cli_playback import add_playback_args, play_command
from .cli_util import (PipeTolerantStdout, _nonnegative_float, _nonnegative_int,
                       _positive_float, _positive_int, clear_line)
from .scenario_args import parse_assignment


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


def _campaign(args) -> int:
    from .campaign import run_args

    return run_args(args)


def _model_error_args(p, other_robots: bool = False):
    also = " (on other robots also of the gains rule)" if other_robots else ""
    p.add_argument("--model-scale", type=_positive_float, default=1.0,
                   help=f"nominal model of the model-based controllers{also}: every link's "
                        "mass and inertia times this (default 1, exact)")
    p.add_argument("--armature-scale", type=_nonnegative_float, default=1.0,
                   help="and the joint armature (model.armature; on the PUMA "
                        "[0.31, 2.78, 0.83] kg m^2, the other presets have none) times this "
                        "(default 1; 0: none)")


def _torque_limit_arg(p):
    p.add_argument("--torque-limit", type=_positive_float, default=None,
                   help="actuator saturation: the commanded torque clipped to +-this, N m, "
                        "before the fault (default: none)")


def _scenario_arg(p):
    p.add_argument("--scenario-arg", action="append", type=parse_assignment, default=None,
                   metavar="KEY=VALUE",
                   help="a keyword argument of the function that builds the scenario "
                        "(repeatable): test1's omega (5.026548245743669 = 8 pi/5, Eq. (50)'s "
                        "other reading), test2's tf and qf_deg ([36, -40, 35]), either's "
                        "payload_steps (4: a staircase of 4 levels, not the ramp), another "
                        "robot's (puma_ftc.generic_scenarios.scenario_for: amplitude, "
                        "omega, fault_size, ...), a FILE.py:NAME function's own; VALUE a "
                        "number, true or false, or a list [a, b, c]")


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
    from . import __version__

    ap = argparse.ArgumentParser(prog="puma-ftc", description="Fault-tolerant control of the PUMA 560 (AFT2BC)")
    ap.add_argument("--version", action="version", version=f"puma-ftc {__version__}")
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
    ap.commands = sub.choices  # {name: parser}, for the errors of a subcommand's arguments
    return ap


#: What a flag of another command means in this one, where the two differ.
_INSTEAD = {("run", "--no-plot"): "run writes figures only with --figures",
            ("compare", "--figures"): "compare writes its figures unless --no-plot",
            ("run", "--controllers"): "run takes one --controller"}


def _unrecognized(ap, command, extra, argv) -> str:
    """The error for the arguments ``extra`` that ``command`` does not know: each flag among
    them that another command has is named with those commands (``--no-plot``, given to
    run: compare's and campaign's), and what stands for it here, if anything, else the
    nearest of this command's own (``--scenario_arg``: ``--scenario-arg``); not one given
    after ``--`` in ``argv`` (there it is not read as a flag)."""
    notes, flags = [], argv[:argv.index("--")] if "--" in argv else argv
    for flag in dict.fromkeys(a.split("=")[0] for a in extra if a.startswith("--")
                              and a in flags):
        others = [name for name, parser in ap.commands.items() if name != command
                  and flag in parser._option_string_actions]
        own = [o for o in ap.commands[command]._option_string_actions if o.startswith("--")]
        near = difflib.get_close_matches(flag, own, 1, cutoff=0.8)
        if others:
            instead = _INSTEAD.get((command, flag))
            notes.append(f"{flag} is an option of {', '.join(others)}, not of {command}"
                         + (f": {instead}" if instead else ""))
        elif near:  # --scenario_arg, --scenario-args
            notes.append(f"{flag}: did you mean {near[0]}?")
    return f"unrecognized arguments: {' '.join(extra)}" + (f" ({'; '.join(notes)})"
                                                          if notes else "")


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
    run.add_argument("--gains", default=None, metavar="FILE",
                     help="TOML file of gains replacing the controller's defaults (its table "
                          "of the file, as compare --gains: examples/gains/*.toml)")
    _scenario_arg(run)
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
    run.set_defaults(func=run_command)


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
    cmp_.add_argument("--no-plot", action="store_true",
                      help="skip the PNG figures: only the tables (and --traces) into --out; "
                           "an earlier report's figures there go with its other files")
    cmp_.add_argument("--controllers", default=None,
                      help=f"comma-separated subset of: {', '.join(CONTROLLERS)} (default "
                           f"all; on other robots {', '.join(RULED)}); the controllers of "
                           "--add run whether named here or not")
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
    _scenario_arg(cmp_)
    _noise_args(cmp_)
    _torque_limit_arg(cmp_)
    _model_error_args(cmp_, other_robots=True)
    cmp_.set_defaults(func=compare_command)


def _where(exc) -> str:
    """" (at FILE:LINE, in NAME)" of the innermost frame of ``exc``'s traceback in code of
    one's own (neither puma_ftc's nor an installed library's nor Python's: a controller or
    scenario from FILE.py), else "": the one line of a ValueError raised there told not
    where."""
    import sysconfig
    import traceback
    from pathlib import Path

    from ._files import PACKAGE_DIR

    paths = sysconfig.get_paths()  # the libraries' folders, not whole prefixes: a project
    installed = {Path(paths[k]).resolve() for k in ("stdlib", "platstdlib", "purelib",
                                                    "platlib") if k in paths}  # may be a venv
    for frame in reversed(traceback.extract_tb(exc.__traceback__)):
        where = Path(frame.filename).resolve()
        if frame.filename.startswith("<") or where.is_relative_to(PACKAGE_DIR) or any(
                where.is_relative_to(p) for p in installed):
            continue
        return f" (at {frame.filename}:{frame.lineno}, in {frame.name})"
    return ""


def _format_warning(message, category, filename, lineno, line=None) -> str:
    """A warning during a command, as the command's own: ``puma-ftc: warning: ...`` (not
    Python's file, line and source), on a line of its own where a progress line is up
    on stderr (:func:`cli_util.clear_line`). Python's handler still writes it (to stderr,
    if there is one), and ``catch_warnings(record=True)`` or ``pytest.warns`` still
    records it."""
    return f"{clear_line(sys.stderr)}puma-ftc: warning: {message}\n"


def main(argv=None) -> int:
    """``puma-ftc`` with arguments ``argv`` (None: ``sys.argv[1:]``): the subcommand's exit
    status, or 2 after printing a ValueError, OSError, RuntimeError or MemoryError, or 130
    after Ctrl-C."""
    ap = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    args, extra = ap.parse_known_args(argv)
    before = argv[:argv.index(args.command)] if extra else []  # the top level's arguments
    if any(a in before for a in extra):  # `puma-ftc --bogus run ...`: not run's to know
        ap.error(f"unrecognized arguments: {' '.join(a for a in extra if a in before)}")
    if extra:  # the subcommand's usage, not the top level's, and a word on a flag elsewhere
        ap.commands[args.command].error(_unrecognized(ap, args.command, extra, argv))
    real, wrapped = sys.stdout, None
    if real is not None and real is sys.__stdout__:  # not a test's capture
        sys.stdout = wrapped = PipeTolerantStdout(real)
    try:
        with warnings.catch_warnings():
            warnings.formatwarning = _format_warning
            return args.func(args)
    except (ValueError, OSError, RuntimeError) as exc:
        print(f"puma-ftc: error: {exc}{_where(exc)}", file=sys.stderr)
        print_notes(exc)
        return 2
    except KeyboardInterrupt as exc:  # Ctrl-C during a run: no traceback (a campaign says more)
        print("\npuma-ftc: interrupted", file=sys.stderr)
        print_notes(exc)  # what an --out folder holds now
        return 130
    except MemoryError as exc:  # e.g. --rate 1e11: a run's trace does not fit in memory
        print(f"puma-ftc: error: out of memory ({str(exc) or 'no details'}); a shorter "
              "--duration or a lower --rate needs less", file=sys.stderr)
        return 2
    finally:
        if wrapped is not None:
            wrapped.flush()  # what is still buffered, while a closed pipe is tolerated
            if sys.stdout is wrapped:  # not if code of one's own replaced it meanwhile
                sys.stdout = real


if __name__ == "__main__":
    raise SystemExit(main())
