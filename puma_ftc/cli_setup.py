"""What ``puma-ftc run`` and ``puma-ftc compare`` (:mod:`puma_ftc.cli_commands`) both
check first (``--out``, ``--seed``, the scenario's name, the nominal model), the scenario
and robots they set up, and the conditions they record."""

from __future__ import annotations

import contextlib
from pathlib import Path

from .cli_util import check_not_another_commands, check_writable, load_controller
from .scenario_args import pairs_text


def _check_scenario_name(name: str) -> str:
    """``name``, if it is a PUMA scenario's, another robot's generic scenario's or a file's
    of one's own (``FILE.py:NAME``, checked when it is loaded); else a ValueError listing
    them."""
    from . import generic_scenarios
    from .scenarios import SCENARIOS

    if name.endswith(".py") and ":" not in name:  # the file alone
        from .own_files import own_attribute
        own_attribute(name, "scenario", kind="scenario")  # ValueError naming its scenarios
    if name not in generic_scenarios.REGISTRY and name not in SCENARIOS and ":" not in name:
        import difflib
        near = difflib.get_close_matches(name, [*SCENARIOS, *generic_scenarios.REGISTRY], 1)
        hint = f" (did you mean {near[0]}?)" if near else ""
        raise ValueError(f"unknown scenario {name!r}{hint}; known: the PUMA's "
                         f"{', '.join(SCENARIOS)}; "
                         f"other robots' {', '.join(generic_scenarios.REGISTRY)}; or one of "
                         "your own, FILE.py:NAME")
    return name


_SET_BY_NAME = "the scenario's name sets it (test1, test1-nofault, -nopayload, -nominal)"
BUILT_IN_SET = {"fault": _SET_BY_NAME, "payload": _SET_BY_NAME, "duration": "--duration"}
"""The arguments of a PUMA scenario's function that ``--scenario-arg`` does not give."""
GENERIC_SET = {"robot": "the scenario's name sets it", "kind": "the scenario's name sets it",
               "fault": "the scenario's name sets it", "payload": "the scenario's name sets it",
               "name": "the scenario's name sets it", "duration": "--duration",
               "fault_basis": "its values are words, which --scenario-arg does not pass "
                              "(puma_ftc.generic_scenarios.scenario_for takes them)"}
"""Those of :func:`puma_ftc.generic_scenarios.scenario_for`, another robot's."""


def _puma_scenario(args):
    """The PUMA's scenario ``args.scenario`` names, sized to ``--duration``, built with
    ``--scenario-arg`` and checked at ``--rate``: a built-in
    (:func:`scenarios.checked_scenario`) or one of one's own (:func:`own_files.own_scenario`)."""
    from .own_files import own_scenario
    from .scenario_args import keyword_arguments
    from .scenarios import SCENARIOS, checked_scenario

    pairs = getattr(args, "scenario_arg", None)
    if ":" in args.scenario:
        return own_scenario(args.scenario, "scenario", args.duration, args.rate, pairs)
    factory, fault, payload = SCENARIOS[args.scenario]
    kwargs = keyword_arguments(pairs, factory, factory.__name__, BUILT_IN_SET)
    with scenario_args_named(args):  # what the arguments make; then the run's checks
        factory(fault=fault, payload=payload, **kwargs)
    scenario = checked_scenario(args.scenario, args.duration, args.rate, kwargs)
    if kwargs.get("tf", 0) > scenario.duration:  # given: the motion would be cut
        raise ValueError(f"--scenario-arg tf = {kwargs['tf']:g} s: the cycloids end after "
                         f"the run ({scenario.duration:g} s), which never reaches q_d(t_f); "
                         f"give --duration {kwargs['tf']:g} or more, or a smaller tf")
    return scenario


@contextlib.contextmanager
def scenario_args_named(args):
    """A ValueError or TypeError raised inside (the scenario's function, called with the
    arguments), with ``--scenario-arg`` given in the parsed ``args``, as a ValueError that
    adds what the scenario was built with (a list of the wrong length said only
    "per-joint arrays have mismatched lengths")."""
    try:
        yield
    except (ValueError, TypeError) as exc:
        if not getattr(args, "scenario_arg", None):
            raise
        given = pairs_text(args.scenario_arg)
        raise ValueError(f"{exc} ({args.scenario} built with --scenario-arg {given})") from exc


def _generic_scenario(args):
    """Another robot's scenario ``args.scenario``: (robot, scenario, its keyword arguments:
    ``--duration``, with which its motion, move time and fault onsets scale, and
    ``--scenario-arg``'s)."""
    from . import generic_scenarios
    from .scenario_args import keyword_arguments

    sized = {"duration": args.duration} if args.duration else {}
    kwargs = {**sized, **keyword_arguments(getattr(args, "scenario_arg", None),
                                           generic_scenarios.scenario_for, "scenario_for",
                                           GENERIC_SET)}
    with scenario_args_named(args):
        return (*generic_scenarios.get(args.scenario, **kwargs), kwargs)


def _scenario_line(scenario) -> list[str]:
    """The first line of a run's or comparison's conditions: what the scenario is, its
    readings of the paper included (ω, the payload's shape, t_f: a report at the defaults
    said nothing of them), from its description (none if it has none)."""
    said = scenario.description.rstrip(". ")
    return [f"Scenario: {said}."] if said else []


def _own_scenario_note(args, scenario) -> list[str]:
    """The conditions lines of a scenario of one's own (none for a built-in): its name and
    duration, and, if its reference fails :func:`puma_ftc.reference.check` (q̇_d, q̈_d not
    the derivatives of q_d, say), a warning, printed too: the run goes on, as a reference
    with deliberate steps may."""
    import sys

    from .reference import check

    if ":" not in args.scenario:
        return []
    lines = [f"Scenario of one's own: {scenario.name} (`{args.scenario}`), "
             f"{scenario.duration:g} s."]
    try:
        check(scenario.reference, args.duration or scenario.duration)
    except ValueError as exc:
        lines.append(f"Warning: its reference fails puma_ftc.reference.check: {exc}; it ran "
                     "as given.")
        print(f"puma-ftc: warning: {lines[-1][len('Warning: '):]}", file=sys.stderr)
    return lines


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
    robot, scenario, _ = _generic_scenario(args)
    nominal = load(generic_scenarios.REGISTRY[name][0])
    _check_armature_scale(args, nominal)
    if _model_error(args):
        nominal = with_model_error(nominal, args.model_scale, args.armature_scale)
    return robot, scenario, nominal


def _check_armature_scale(args, robot) -> None:
    """``--armature-scale`` on a robot whose model has no joint armature (every preset but
    the PUMA's) would change nothing, though the notes would say the nominal model's
    armature was scaled: refused, as ``--seed`` without noise is."""
    if args.armature_scale != 1.0 and not robot.model.armature.any():
        raise ValueError(f"--armature-scale: the {robot.name} model has no joint armature "
                         "to scale (of the presets only the PUMA's has one): it would change "
                         "nothing")


def _check_out(out, names, command: str) -> None:
    """Before anything runs: ``--out`` can be written, none of the ``command``'s file
    ``names`` there is a directory, and it does not hold another command's output
    (:func:`cli_util.check_not_another_commands`), whose files would mix with this one's."""
    check_writable(out, "--out", directory=True)
    if out is None:
        return
    for name in names:
        path = Path(out) / name
        if path.is_dir():
            raise ValueError(f"--out {out}: {path} is a directory, where this command "
                             "writes a file")
    check_not_another_commands(out, command)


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
    if getattr(args, "scenario_arg", None):
        lines.append(f"Scenario built with {pairs_text(args.scenario_arg, ' = ')} (set by "
                     "--scenario-arg).")
    if args.noise_q or args.noise_dq:
        lines.append(f"Measurement noise: σ_q = {args.noise_q:g} rad, "
                     f"σ_q̇ = {args.noise_dq:g} rad/s, seed {args.seed or 0}.")
    if getattr(args, "torque_limit", None) is not None:
        lines.append(f"Actuator saturation: the commanded torque clipped to "
                     f"±{args.torque_limit:g} N·m, before the fault; the indices of u are of "
                     "the commanded torque.")
    return lines
