"""The checks of a campaign spec's expanded rows, before anything runs (what
:func:`campaign_spec.parse_spec` calls last): every row's scenario built and validated, its
parameters used, its controller able to run on its robot, no two rows alike."""

from __future__ import annotations

import json

from .campaign_build import DEFAULT_ROBOT, PARAMS, robot_of
from .campaign_own import check_own, check_used
from .campaign_values import SpecError
from .controllers import CONTROLLERS


def check_runs(spec) -> None:
    """Cross-checks on the expanded rows of ``spec`` (a :class:`campaign_spec.Spec`): onsets
    inside the run, used parameters, unique rows; each row's scenario built and validated,
    and its controller on another robot built; SpecError naming the first row that fails."""
    from .campaign_build import base_scenario, build_scenario, fault_kind, run_duration
    from .simulate import sample_count
    runs = spec.runs()
    _check_ruled(runs, spec.controllers)
    used = set()
    for run in runs:
        p = run.params
        try:  # the PUMA's scenarios are the PUMA's alone; one's own fits the robot
            base_scenario(p, spec.scenarios)
        except ValueError as exc:
            raise SpecError(f"run {run.index} ({_short(p)}): {exc}") from None
        kind, profile = fault_kind(p, spec.scenarios), p.get("payload.profile", "paper")
        mine = spec.controllers.get(p["controller"])
        for name in p:
            param = PARAMS.get(name)
            if mine is not None and name.startswith("model."):  # no gain rule reads it
                if mine.reads(name, robot_of(p)):
                    used.add(name)
                continue
            users = param.used_by if param else ()
            if param and param.used_if and not param.used_if(p):
                continue
            if not users or kind in users or profile in users or p["controller"] in users:
                used.add(name)
        duration = run_duration(p, spec.options, spec.scenarios)
        try:  # a whole number of samples: the scenario's own duration too
            sample_count(duration, spec.options.get("rate", 1000.0))
        except ValueError as exc:
            raise SpecError(f"run {run.index} ({_short(p)}): {exc}") from None
        onset = p.get("fault.onset")
        if onset is not None and kind != "none" and onset >= duration:
            raise SpecError(f"run {run.index} ({_short(p)}): fault.onset = {onset} s lies "
                            f"outside the run (duration {duration} s)")
        try:
            build_scenario(p, duration, spec.scenarios).validate(
                duration, spec.options.get("rate", 1000.0))
        except Exception as exc:
            _refuse(run, exc, spec)
    check_used(spec.scenarios, runs, spec)
    check_own(spec.controllers, runs, spec, _short)
    _check_other_robots_controllers(runs, spec)
    controllers = {r.params["controller"] for r in runs}
    for ctrl in spec.gains:
        if ctrl not in controllers:
            raise SpecError(f"[gains.{ctrl}] is set but no run uses controller {ctrl!r}")
    unused = [k for k in spec.params() if k not in used]
    if unused:
        param = PARAMS[unused[0]]
        applies = param.used_when or ", ".join(param.used_by)
        raise SpecError(f"{unused[0]} is set but no run uses it (it applies to {applies})")
    first = {}
    for run in runs:
        other = first.setdefault(run.key, run)
        if other is not run:
            raise SpecError(f"runs {other.index} and {run.index} have the same parameters "
                            f"({_short(run.params)}): a grid axis or a [random] draw repeats "
                            "a value")


def _refuse(run, exc, spec) -> None:
    """SpecError for row ``run`` of ``spec`` whose check raised ``exc``: an error raised in
    the code of the row's scenario of one's own (its payload's validate, its reference
    sampled by a gain rule; :func:`campaign_own.raised_in`) naming that entry and the
    error's type; else a ValueError or TypeError with its message; any other error
    propagates (puma_ftc's own)."""
    from .campaign_own import failure, raised_in

    where = f"run {run.index} ({_short(run.params)})"
    mine = spec.scenarios.get(run.params["scenario"])
    if mine is not None and raised_in(exc, mine):
        raise SpecError(f"{where}: {failure(mine, exc)}") from exc
    if isinstance(exc, (ValueError, TypeError)):
        raise SpecError(f"{where}: {exc}") from None
    raise exc


def _check_ruled(runs, own) -> None:
    """SpecError naming at once every controller without a gain rule that the rows run on
    another robot than the PUMA, and those robots (the rivals' gains are tuned on the PUMA
    alone); the controllers of one's own (names in ``own``) are their author's to size."""
    from .gains import RULED
    bad = [run for run in runs if robot_of(run.params) != DEFAULT_ROBOT
           and run.params["controller"] not in RULED and run.params["controller"] not in own]
    if bad:
        controllers = dict.fromkeys(r.params["controller"] for r in bad)
        robots = dict.fromkeys(r.params["robot"] for r in bad)
        raise SpecError(f"controller(s) {', '.join(controllers)} have no gain rule for "
                        f"{', '.join(robots)} (their gains are tuned on the PUMA alone; e.g. "
                        f"run {bad[0].index}); on another robot a campaign runs "
                        f"{', '.join(RULED)}: drop the others, or keep them to "
                        "robot = \"puma\" in a campaign of their own")


def _check_other_robots_controllers(runs, spec) -> None:
    """Build and reset each distinct built-in controller the rows on another robot than
    the PUMA run (robot, base scenario, controller, model error, gains), as the runs will:
    its gain rule's gains come from that scenario and model, which [gains]'s own check
    does not see (``spec``: the spec whose rows they are). SpecError naming the first row
    whose controller fails (and the entry of its scenario of one's own, if the failure is
    in that file)."""
    from .campaign_build import n_joints
    from .campaign_controllers import build_controller
    rate, seen = spec.options.get("rate", 1000.0), set()
    for run in runs:
        p = run.params
        if robot_of(p) == DEFAULT_ROBOT or p["controller"] not in CONTROLLERS:
            continue
        what = json.dumps({k: v for k, v in p.items() if k.startswith(("gains.", "model.", "args."))
                           or k in ("robot", "scenario", "controller")}, sort_keys=True)
        if what in seen:
            continue
        seen.add(what)
        try:
            build_controller(p, rate=rate, scenarios=spec.scenarios).reset(
                n_joints(p["robot"]), 1.0 / rate)
        except Exception as exc:
            _refuse(run, exc, spec)


def _short(params):
    return ", ".join(f"{k}={v}" for k, v in params.items())
