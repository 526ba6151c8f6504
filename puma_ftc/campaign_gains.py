"""A campaign spec's [gains]: per-controller grids of gain values, checked as the runs will
use them (each combination built into its controller and reset) and made canonical."""

from __future__ import annotations

import functools
import itertools
from dataclasses import fields

from .campaign_build import DEFAULT_ROBOT
from .campaign_values import SpecError, axis_values, check_keys
from .controllers import DEFAULT_GAINS, controller_gains


def _reset(ctrl, gains, rate, robot):
    """Build controller ``ctrl`` with the gains ``gains`` ({field: value}) for preset
    ``robot`` and reset it for its joints at ``rate`` Hz: what every run will do first.
    On another robot the gain rule's gains it replaces are those of the robot's default
    scenario and exact model (the rows' own scenarios and models are checked with the
    rows, ``campaign_checks._check_other_robots_controllers``)."""
    from .campaign_build import n_joints
    from .campaign_controllers import build_controller

    row = {"controller": ctrl, **{f"gains.{ctrl}.{k}": v for k, v in gains.items()}}
    if robot == DEFAULT_ROBOT:  # the PUMA's defaults, its nominal model loaded once
        build_controller(row, _nominal_puma).reset(_nominal_puma().nv, 1.0 / rate)
    else:
        build_controller({**row, "robot": robot}, rate=rate).reset(n_joints(robot), 1.0 / rate)


@functools.lru_cache(maxsize=1)
def _nominal_puma():
    """One nominal PUMA for the checks (the controllers built from it are discarded)."""
    from .robot import load_puma

    return load_puma()


def gain_axes(table, own=()) -> dict:
    """{controller: {field: [values]}} of the spec's [gains], each value as written (not yet
    checked); SpecError for what is not one table of a controller's gain fields each, or
    a table of a controller of one's own (a name in ``own``: its gains are its file's)."""
    if not isinstance(table, dict):
        raise SpecError("[gains] must hold one table per controller, e.g. [gains.aft2bc]")
    out = {}
    for ctrl, axes in table.items():
        if ctrl in own:
            raise SpecError(f"[gains.{ctrl}]: {ctrl!r} is a controller of your own "
                            "([controllers]); its gains are set in its file: give each gain "
                            "set an entry of its own (e.g. a function per set)")
        if ctrl not in DEFAULT_GAINS:
            raise SpecError(f"[gains.{ctrl}]: no gains for {ctrl!r}; known: "
                            f"{', '.join(DEFAULT_GAINS)}")
        check_keys(axes, [f.name for f in fields(DEFAULT_GAINS[ctrl])], f"[gains.{ctrl}]")
        out[ctrl] = {name: axis_values(f"{ctrl}.{name}", value, "gains")
                     if isinstance(value, (list, dict)) else [value]
                     for name, value in axes.items()}
    return out


def check_gains(given: dict, *, rate: float = 1000.0, robots=(DEFAULT_ROBOT,)) -> dict:
    """``given`` (from :func:`gain_axes`) checked and made canonical: {controller:
    {"gains.<controller>.<field>": [values]}}. Each combination of values, as the runs
    will cross them, is checked by the controller's gains class and by building and
    resetting the controller at ``rate`` Hz on each of ``robots`` (presets; on another
    robot than the PUMA, only a controller with a gain rule, the rows checking the
    others): one gain may bound another (the RFNTSM's k_max >= k0), so a value is
    checked beside the others it runs with, not beside the defaults (about 1.4 ms per
    AFT2BC combination on the PUMA)."""
    from .gains import RULED

    out = {}
    for ctrl, axes in given.items():  # their number is capped by the spec's run count
        on = [r for r in robots if r == DEFAULT_ROBOT or ctrl in RULED]
        for combo in itertools.product(*axes.values()):
            gains = dict(zip(axes, combo))
            robot = DEFAULT_ROBOT
            try:
                controller_gains(ctrl, gains)  # exactly as build_controller will
                for robot in on:  # per-joint lengths, sets, ... (reset checks)
                    _reset(ctrl, gains, rate, robot)
            except (ValueError, TypeError) as exc:
                shown = ", ".join(f"{k} = {v!r}" for k, v in gains.items())
                where = "" if robot == DEFAULT_ROBOT else f" (on {robot})"
                raise SpecError(f"[gains.{ctrl}] {shown}{where}: {exc}") from None
        out[ctrl] = {}
        for name, values in axes.items():
            values = [_canonical_gain(v, getattr(DEFAULT_GAINS[ctrl], name)) for v in values]
            repeated = [v for i, v in enumerate(values) if v in values[:i]]
            if repeated:
                raise SpecError(f"[gains.{ctrl}] {name} lists {repeated[0]!r} twice (a per-joint "
                                f"gain is a nested list: {name} = [[10.0, 10.0, 12.0]])")
            out[ctrl][f"gains.{ctrl}.{name}"] = values
    return out


def _canonical_gain(value, default):
    """A checked gain as a row holds it, so that one gain has one key however it is
    spelled (400 and 400.0): bools as they are, numbers as floats (ints where the field
    is one, e.g. ``n_sets``), lists (per joint, a sigma pair) element by element."""
    if isinstance(value, bool):
        return value
    if isinstance(value, list):
        return [_canonical_gain(v, None) for v in value]
    if isinstance(default, int) and not isinstance(default, bool):
        return int(value)
    return float(value)
