"""A campaign spec's [scenarios] and [args]: scenarios of one's own, from Python files, and
the keyword arguments their rows call a function of them with.

    [scenarios]
    wobble = "my_scenarios.py:scenario"                 # FILE.py:NAME

    [args.wobble]                                       # scenario(size=...), its rows only
    size = [75.0, 150.0]

NAME is a :class:`~puma_ftc.scenarios.Scenario`, or a function returning one, as
``puma-ftc run FILE.py:NAME`` takes it (:func:`own_files.build_scenario_attribute`), called
once per process with each combination of its [args]; each row runs a copy
(:func:`campaign_build.build_scenario`), with the row's parameters applied as to a
built-in base. Entries, keys and copies in ``OUT/scenarios/`` as for [controllers]
(:mod:`puma_ftc.campaign_own`, which holds what the two share).
"""

from __future__ import annotations

import copy
import functools
import itertools
import json
from pathlib import Path

from .campaign_own import OwnScenario, _attribute, _entries, _named, _theirs, failure
from .campaign_values import SpecError
from .scenario_args import canonical_value, keyword_default, value_kind


def parse_scenarios(table, base: Path, builtin, args=None,
                    duration=None) -> tuple[dict, dict]:
    """({name: :class:`OwnScenario`}, {name: {"args.<name>.<argument>": [values]}}) of a
    spec's [scenarios] table ``table`` and [args] table ``args`` (:func:`parse_args`);
    relative files from folder ``base``; ``builtin``: the built-in base scenarios' names.
    Each is built (:func:`own_base`) with each combination of its arguments and checked
    (:func:`_check_scenario`, over its run: its own duration, or ``duration`` if longer, the
    spec's [options] duration). SpecError naming the entry as :func:`_entries` says, or as
    those checks do."""
    out = {}
    for name, file, attribute, module, _ in _entries(table, OwnScenario, base, builtin):
        out[name] = OwnScenario(name, file, attribute, module.__puma_ftc_sha256__)
    axes = parse_args(args or {}, out)
    for name, entry in out.items():
        given = axes.get(name, {})
        prefix = f"args.{name}."  # a name may hold dots itself
        for combo in itertools.product(*given.values()):
            _check_scenario(entry, json.dumps({k[len(prefix):]: v for k, v in
                                               zip(given, combo)}, sort_keys=True), duration)
    return out, axes


def _check_scenario(entry: OwnScenario, args: str, duration=None) -> None:
    """``entry``'s scenario called with ``args`` (JSON) built (:func:`own_base`), copied as
    each row will be, and the copy's reference's first sample checked, and its ``evaluate``
    (if it has one) against ``sample`` at 17 times over its duration (or ``duration`` [s] if
    that is longer: the runs' [options] duration); SpecError naming the entry (and ``args``)
    if NAME gives no Scenario, one that copy.deepcopy cannot copy, or one that fails a
    check."""
    import numpy as np

    from .reference import check_evaluate, checked_sample

    try:
        scenario = own_base(entry, args)
        try:
            scenario = copy.deepcopy(scenario)
        except Exception as exc:
            raise ValueError(f"{_named(entry)} ({entry.source}): each row runs a copy of "
                             f"the scenario, and copying it failed: {type(exc).__name__}: "
                             f"{exc} (copy.deepcopy must copy its reference, fault and "
                             "payload: keep a generator or an open file out of them)") from exc
        checked_sample(scenario.reference, scenario.reference.sample(0.0), scenario.n, 0.0)
        # the batched loop runs evaluate, simulate sample: at 17 times of its run
        span = max(scenario.duration, duration or 0.0)
        check_evaluate(scenario.reference, np.linspace(0.0, span, 17))
    except Exception as exc:
        if not _theirs(exc, entry):
            raise
        text = failure(entry, exc)  # a build names its arguments itself
        raise SpecError(text + (f" (with [args.{entry.name}] {args})" if args != "{}"
                                and args not in text else "")) from exc


@functools.lru_cache(maxsize=256)
def own_base(own: OwnScenario, args: str = "{}"):
    """The Scenario of ``own``: NAME itself, or what NAME(**args) returns (``args``: the
    keyword arguments of a row, JSON, from the spec's [args.<name>]), built once per process
    (:func:`campaign_build.build_scenario` copies it for each row, and the checks of a
    spec run on copies, so this one is never run); RuntimeError if the file's bytes are
    not those the spec's keys hash, ValueError naming the entry if NAME is neither a
    Scenario nor a function returning one, or if it raises
    (:func:`own_files.build_scenario_attribute`)."""
    from .own_files import build_scenario_attribute

    _, attribute, obj = _attribute(own)
    kwargs = json.loads(args)
    given = f"{_named(own)} = {own.source!r}" + (f" with {args}" if kwargs else "")
    return build_scenario_attribute(given, attribute, obj, kwargs or None)


def parse_args(table, scenarios: dict) -> dict:
    """{name: {"args.<name>.<argument>": [canonical values]}} of a spec's [args] table
    ``table``: for an entry of ``scenarios`` whose NAME is a function, the keyword
    arguments its rows call it with, each a value or a list of them (an axis crossed with
    that scenario's rows only, as [gains.<controller>] with a controller's). Values are
    numbers, booleans or lists of numbers (a list value is a nested list), one kind per
    argument (:func:`puma_ftc.scenario_args.canonical_value`). SpecError naming the table
    for anything else, an argument the function does not take, a flat list for an argument
    whose default is a list or tuple, or a value listed twice."""

    from .campaign_values import MAX_RUNS, axis_values

    if not isinstance(table, dict) or not all(isinstance(v, dict) for v in table.values()):
        raise SpecError("[args] must hold one table per scenario of [scenarios], e.g. "
                        "[args.mine] with T = [2.0, 4.0]")
    out = {}
    for name, given in table.items():
        where = f"[args.{name}]"
        if name not in scenarios:
            raise SpecError(f"{where}: {name!r} is not a scenario of [scenarios] (known: "
                            f"{', '.join(scenarios) or 'none'}); the built-in scenarios take "
                            "no arguments")
        _, attribute, obj = _attribute(scenarios[name])
        if not callable(obj) or isinstance(obj, type):
            raise SpecError(f"{where}: {attribute} is not a function, so it takes no arguments")
        axes = {}
        for arg, value in given.items():
            default = keyword_default(obj, arg, f"{where} {arg}", attribute, SpecError)
            if isinstance(default, (list, tuple)) and isinstance(value, list) and value \
                    and not any(isinstance(v, list) for v in value):
                raise SpecError(f"{where} {arg} = {value!r}: its default is a sequence "
                                f"({default!r}), so a list value is a nested list: {arg} = "
                                f"[{value!r}] (a flat list is an axis of single numbers)")
            values = axis_values(arg, value, f"args.{name}") \
                if isinstance(value, (list, dict)) else [value]
            values = [canonical_value(v, default, f"{where} {arg}", SpecError) for v in values]
            kinds = {value_kind(v) for v in values}
            if len(kinds) > 1:
                raise SpecError(f"{where} {arg} = {value!r}: mixes {' and '.join(sorted(kinds))}"
                                " (a table column holds one kind)")
            repeated = [v for i, v in enumerate(values)
                        if any(json.dumps(v) == json.dumps(w) for w in values[:i])]
            if repeated:
                raise SpecError(f"{where} {arg} lists {repeated[0]!r} twice (a list value is a "
                                f"nested list: {arg} = [[1.0, 2.0, 3.0]])")
            axes[f"args.{name}.{arg}"] = values
        combos = 1
        for values in axes.values():
            combos *= len(values)
        if combos > MAX_RUNS:
            raise SpecError(f"{where}: {combos:,} combinations of arguments, more than the "
                            f"{MAX_RUNS:,} runs a spec may ask for")
        out[name] = axes
    return out
