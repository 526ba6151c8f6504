"""Keyword arguments of the function that builds a scenario: ``--scenario-arg KEY=VALUE``
of ``puma-ftc run`` and ``compare`` (:func:`parse_assignment`, :func:`keyword_arguments`),
and a campaign's ``[args.<scenario>]`` (:mod:`puma_ftc.campaign_own_scenarios`), checked
alike: an argument the function takes by name, a value that is a number, a boolean or a
list of numbers (:func:`canonical_value`).

The paper's ambiguities are one flag away so: ``--scenario-arg omega=5.026548245743669``
runs Test 1 at the other reading of Eq. (50)'s frequency (8π/5 rad/s), ``--scenario-arg
tf=4`` and ``--scenario-arg "qf_deg=[30, -40, 35]"`` move Test 2's cycloids, and
``--scenario-arg payload_steps=4`` makes either test's payload a staircase (Figs. 3 and 7,
which our copy of the paper lacks).
"""

from __future__ import annotations

import argparse
import inspect
import math

from ._toml import tomllib


def parse_assignment(text: str) -> tuple[str, object]:
    """``text``, ``KEY=VALUE`` (the argparse type of ``--scenario-arg``), as (KEY, VALUE),
    VALUE read as a TOML value: 5.03, 4, true, [30, -40, 35]; ArgumentTypeError for
    anything else."""
    key, sep, value = str(text).partition("=")
    key, value = key.strip(), value.strip()
    if sep and key.replace("-", "_").isidentifier() and not key.isidentifier():
        raise argparse.ArgumentTypeError(f"KEY is a Python name: {key.replace('-', '_')}, "
                                         f"not {key}")
    if not sep or not key.isidentifier() or not value or "\n" in value:
        raise argparse.ArgumentTypeError(f"must be KEY=VALUE, e.g. omega=5.0265, got {text!r}")
    try:
        return key, tomllib.loads(f"value = {value}")["value"]
    except tomllib.TOMLDecodeError:
        if value.startswith("[") and value.endswith(","):  # qf_deg=[30, -40, 35] unquoted
            raise argparse.ArgumentTypeError(
                f"{key}={value}: the shell split the list at its spaces: quote it, "
                f"\"{key}=[a, b, c]\", or write it without spaces, {key}=[a,b,c]") from None
        raise argparse.ArgumentTypeError(
            f"{key}={value}: the value must be a number, true or false, or a list of numbers "
            "such as [30, -40, 35]") from None


def pairs_text(pairs, sep: str = "=") -> str:
    """The (KEY, VALUE) ``pairs`` as a message or a conditions line says them: ``KEY=VALUE``
    (``sep`` between), comma-separated."""
    return ", ".join(f"{k}{sep}{v!r}" for k, v in pairs)


def keyword_default(fn, arg: str, where: str, name: str, error=ValueError, exclude=None):
    """The default of ``fn``'s keyword argument ``arg`` (None where it has none), or
    ``error`` starting with ``where``: for an argument ``fn`` (``name`` in the message)
    does not take by name, or one of ``exclude`` ({argument: what sets it instead})."""
    if exclude and arg in exclude:
        raise error(f"{where}: {arg} is not given this way: {exclude[arg]}")
    try:
        accepted = inspect.signature(fn).parameters
    except (TypeError, ValueError):  # a builtin without a signature
        accepted = {}
    param = accepted.get(arg)
    anything = any(p.kind == p.VAR_KEYWORD for p in accepted.values())
    if not anything and (param is None or param.kind in (param.POSITIONAL_ONLY,
                                                        param.VAR_POSITIONAL)):
        takes = [k for k, p in accepted.items() if p.kind in (p.POSITIONAL_OR_KEYWORD,
                                                              p.KEYWORD_ONLY)
                 and k not in (exclude or {})]
        raise error(f"{where}: {name}() takes no argument {arg!r} (it takes "
                    f"{', '.join(takes) or 'none by name'})")
    return None if param is None or param.default is param.empty else param.default


def value_kind(value) -> str:
    """The kind of a canonical argument ``value``: "booleans", "numbers" or "lists"."""
    return "lists" if isinstance(value, list) else (
        "booleans" if isinstance(value, bool) else "numbers")


def canonical_value(value, default, where: str, error=ValueError):
    """An argument as a row holds it (one value, one key): a boolean as it is (where the
    function's ``default`` is one, or there is none); a number as an int where ``default``
    is an int, else a float; a list of numbers element by element, as ints if every one
    is written as one (joint numbers), else as floats. ``error`` for a string, a table, a
    number that is not finite, a boolean for a number or a number for a boolean, a list
    holding a boolean or another list, a number not whole where the default is an int."""
    if isinstance(value, bool) or isinstance(default, bool):
        if not (isinstance(value, bool) and (default is None or isinstance(default, bool))):
            raise error(f"{where} = {value!r}: its default is {default!r}, so it must be "
                        f"{'a boolean' if isinstance(default, bool) else 'a number'}")
        return value
    if isinstance(value, list):
        if any(isinstance(v, (bool, list)) for v in value):
            raise error(f"{where} = {value!r}: a list value holds numbers only")
        whole = all(isinstance(v, int) for v in value)
        return [canonical_value(v, 0 if whole else None, f"{where}[{i}]", error)
                for i, v in enumerate(value)]
    if not isinstance(value, (int, float)):
        raise error(f"{where} = {value!r}: an argument is a number, a boolean or a list of "
                    "numbers (a function of one's own can make anything else of one)")
    try:
        finite = math.isfinite(float(value))
    except OverflowError:  # an int beyond any float
        finite = False
    if not finite:
        raise error(f"{where} = {value!r}: must be finite")
    if isinstance(default, int) and not isinstance(default, bool):
        if float(value) != int(value):
            raise error(f"{where} = {value!r}: must be a whole number (its default is "
                        f"{default})")
        return int(value)
    return float(value)


def keyword_arguments(pairs, fn, name: str, exclude=None, flag: str = "--scenario-arg") -> dict:
    """The (KEY, VALUE) ``pairs`` of ``flag`` (:func:`parse_assignment`) as the keyword
    arguments of ``fn`` (``name`` in messages), each checked (:func:`keyword_default`, with
    ``exclude``; :func:`canonical_value`); ValueError naming ``flag`` for a key given twice
    too, and for a number where the default is a list or tuple."""
    out = {}
    for key, value in pairs or ():
        where = f"{flag} {key}"
        if key in out:
            raise ValueError(f"{where}: given twice")
        default = keyword_default(fn, key, where, name, exclude=exclude)
        if isinstance(default, (list, tuple)) and not isinstance(value, list):
            raise ValueError(f"{where} = {value!r}: its default is a sequence ({default!r}): "
                             f"give a list, {key}=[...]")
        out[key] = canonical_value(value, default, where)
    return out
