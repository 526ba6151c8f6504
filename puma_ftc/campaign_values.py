"""Values in a campaign spec: one parameter's value, a grid axis, a random distribution.

Each function returns the canonical value (the one hashed into a row's key) or raises
:class:`SpecError` with a message that names the key.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from decimal import Decimal

import numpy as np

from ._numbers import is_finite
from .campaign_build import PARAMS

DISTRIBUTIONS = ("uniform", "normal", "loguniform", "integers", "choice")
MAX_RUNS = 1_000_000
"""Most runs a spec may ask for (a typo such as draws = 1000000000 would otherwise fill the
memory before anything runs; a million 25 s Test 1 runs take from a day and a half, batched,
to two weeks, one by one, on two cores)."""
MAX_AXIS = 100_000
"""Most values a range or linspace axis may expand to (a typo such as a step of 1e-9 would
otherwise fill the memory before anything runs)."""


def _is_number(x) -> bool:
    """A finite int or float as TOML gives them, not a bool (TOML's true is not 1 here),
    and not an integer too large for a float (:func:`puma_ftc._numbers.is_finite`)."""
    return isinstance(x, (int, float)) and is_finite(x)


class SpecError(ValueError):
    """A campaign spec that cannot run; the message names the key."""


def unknown(what, name, allowed, where) -> SpecError:
    """The SpecError for an unknown ``name`` (``what``: "key", "parameter", ...) found in
    ``where`` (the place named in the message), with the closest of the known names
    ``allowed`` and the list of them."""
    hint = difflib.get_close_matches(name, list(allowed), n=1)
    return SpecError(f"unknown {what} {name!r} in {where}"
                     + (f" (did you mean {hint[0]!r}?)" if hint else "")
                     + f"; known: {', '.join(allowed)}")


def check_keys(table, allowed, where):
    """SpecError unless ``table`` is a table whose keys are all in ``allowed``; ``where``:
    the place named in the messages, as written there (``"[campaign]"``, ``"the top
    level"``)."""
    if not isinstance(table, dict):
        raise SpecError(f"{where} must be a table")
    for key in table:
        if key not in allowed:
            raise unknown("key", key, allowed, where)


def param_of(name, where):
    """The :class:`campaign_build.Param` of parameter ``name``, or SpecError naming the
    section ``where`` (without brackets)."""
    if name not in PARAMS:
        raise unknown("parameter", name, PARAMS, f"[{where}]")
    return PARAMS[name]


def canonical(name, value, where, param=None, n: int = 3):
    """The canonical value of parameter ``name`` set to ``value`` in section ``where``, or
    SpecError naming it. ``param``: its :class:`campaign_build.Param` (default: looked up
    by ``name``); ``n``: the number of joints of the runs (the PUMA's 3 by default).
    Numbers become float or int (finite unless the parameter allows inf, and passing its
    check), joints the sorted string "1,3", vectors a list of ``n`` floats (a number is
    repeated)."""
    p = param or param_of(name, where)
    bad = f"[{where}] {name} = {value!r}"
    if p.kind in ("float", "int"):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SpecError(f"{bad}: must be a number")
        if not _is_number(value) and not (isinstance(value, float) and math.isinf(value)):
            raise SpecError(f"{bad}: must be finite")  # NaN, or an int past the floats
        if p.kind == "int" and not float(value).is_integer():
            raise SpecError(f"{bad}: must be an integer")
        value = int(value) if p.kind == "int" else float(value)
        if math.isnan(value) or (math.isinf(value) and not p.allow_inf):
            raise SpecError(f"{bad}: must be finite")
        msg = p.check(value) if p.check else None
        if msg:
            raise SpecError(f"{bad}: {msg}")
        return value
    if p.kind == "str":
        if not isinstance(value, str) or value not in p.choices:
            raise SpecError(f"{bad}: must be one of {', '.join(p.choices)}{p.hint}")
        return value
    if p.kind == "joints":
        joints = [value] if isinstance(value, int) else value
        if (not isinstance(joints, list) or not joints or
                not all(isinstance(j, int) and not isinstance(j, bool) and 1 <= j <= n
                        for j in joints)):
            raise SpecError(f"{bad}: must be a joint number or a list of them, 1 ... {n}")
        return ",".join(str(j) for j in sorted(set(joints)))
    vec = [value] * n if isinstance(value, (int, float)) else value
    if not isinstance(vec, list) or len(vec) != n or not all(map(_is_number, vec)):
        raise SpecError(f"{bad}: must be a finite number or a list of {n} of them")
    return [float(x) for x in vec]


def _decimal(x) -> Decimal:
    """The number ``x`` as the decimal it was written as (its shortest repr): 0.1 is 1/10."""
    return Decimal(repr(x))


def _number(d: Decimal, args):
    """A range value computed in decimals, as a float (an int if every argument is one,
    as np.arange gives)."""
    return int(d) if all(isinstance(a, int) for a in args) else float(d)


def axis_values(name, value, where):
    """The values of grid axis ``name`` in section ``where``: ``value`` is a list (as is),
    {range = [start, stop, step]} (start + i step, stop excluded) or {linspace = [a, b,
    num]} (num values from a to b, both ends); SpecError if it is none of these or empty.
    Ranges and linspaces are computed in decimal arithmetic on the numbers as written, then
    rounded once to floats: {range = [1.0, 1.3, 0.1]} is 1.0, 1.1, 1.2 (as np.arange it
    would be 1.0, 1.1, 1.2000000000000002, 1.3000000000000003), the values a list of them
    gives. The values are not yet canonical."""
    if isinstance(value, dict):
        (kind, args), = value.items() if len(value) == 1 else [(None, None)]
        if kind not in ("range", "linspace") or not isinstance(args, list) or len(args) != 3:
            raise SpecError(f"[{where}] {name} = {value!r}: use a list, {{range = [start, stop, "
                            f"step]}} or {{linspace = [first, last, num]}}")
        if kind == "range":
            if not all(map(_is_number, args)):
                raise SpecError(f"[{where}] {name}: range needs [start, stop, step] finite "
                                f"numbers, got {args!r}")
            start, stop, step = (_decimal(a) for a in args)
            if step == 0:
                raise SpecError(f"[{where}] {name}: range step must not be 0")
            count = max(math.ceil((stop - start) / step), 0)
        else:
            if not (_is_number(args[0]) and _is_number(args[1])):
                raise SpecError(f"[{where}] {name}: linspace needs finite first and last "
                                f"numbers, got {args!r}")
            if not isinstance(args[2], int) or isinstance(args[2], bool):
                raise SpecError(f"[{where}] {name}: linspace num must be an integer")
            count = args[2]
        if count > MAX_AXIS:
            shown = f"{Decimal(count).normalize():.3g}"  # 1e+12, not 1000000000000
            raise SpecError(f"[{where}] {name}: {kind} {args} gives {shown} values, more than "
                            f"{MAX_AXIS}")
        if kind == "range":
            values = [_number(start + i * step, args) for i in range(count)]
        else:
            first, last = _decimal(args[0]), _decimal(args[1])
            values = [float(first + (last - first) * i / (count - 1)) if count > 1
                      else float(first) for i in range(max(count, 0))]
    elif isinstance(value, list):
        values = value
    else:
        raise SpecError(f"[{where}] {name} = {value!r}: a grid axis is a list of values "
                        "(put single values in [fixed])")
    if not values:
        raise SpecError(f"[{where}] {name}: empty range, no values")
    return values


@dataclass(frozen=True)
class Distribution:
    """A seeded random draw of parameter ``name``. ``kind``: one of :data:`DISTRIBUTIONS`;
    ``args``: (low, high) for "uniform", "loguniform" and "integers" (high excluded),
    (mean, std) for "normal", the canonical values for "choice" (with ``per_joint``: the
    numbers to pick from, one pick per joint); ``per_joint``: draw one number per joint
    (vector parameters) instead of one for all; ``n``: the number of joints."""

    name: str
    kind: str
    args: tuple
    per_joint: bool
    n: int = 3

    def draw(self, rng):
        """One value drawn with ``rng`` (a ``numpy.random.Generator``): a number, a choice,
        or a list of ``n`` of them if ``per_joint``; not yet canonical."""
        size = self.n if self.per_joint else None
        if self.kind == "choice":
            i = rng.integers(len(self.args), size=size)
            return [self.args[j] for j in i] if size else self.args[int(i)]
        lo, hi = self.args
        x = {"uniform": lambda: rng.uniform(lo, hi, size),
             "normal": lambda: rng.normal(lo, hi, size),
             "loguniform": lambda: np.exp(rng.uniform(np.log(lo), np.log(hi), size)),
             "integers": lambda: rng.integers(lo, hi, size)}[self.kind]()
        return np.asarray(x).tolist()


def distribution(name, value, n: int = 3, param=None):
    """The checked :class:`Distribution` of ``[random] name = value``; ``value`` is a table
    with exactly one of :data:`DISTRIBUTIONS` (a list of arguments) and optionally
    ``per_joint``; ``n``: the number of joints; ``param``: the parameter's
    :class:`campaign_build.Param` (default: looked up by ``name``). The bounds of a scalar
    parameter's non-normal draw must be valid values; SpecError otherwise."""
    p = param or param_of(name, "random")
    where = f"[random] {name}"
    if not isinstance(value, dict):
        raise SpecError(f"{where} = {value!r}: must be a table such as {{uniform = [lo, hi]}}")
    check_keys(value, (*DISTRIBUTIONS, "per_joint"), where)
    kinds = [k for k in value if k in DISTRIBUTIONS]
    if len(kinds) != 1:
        raise SpecError(f"{where}: give exactly one of {', '.join(DISTRIBUTIONS)}")
    kind, args = kinds[0], value[kinds[0]]
    per_joint = value.get("per_joint", False)
    if not isinstance(per_joint, bool):
        raise SpecError(f"{where}: per_joint must be true or false, got {per_joint!r}")
    if per_joint and p.kind != "vector":
        raise SpecError(f"{where}: per_joint only applies to q0_offset_deg and dq0")
    if not isinstance(args, list) or not args:
        raise SpecError(f"{where}: {kind} needs a non-empty list")
    if p.kind == "str" and kind != "choice":
        raise SpecError(f"{where}: {kind} draws numbers; draw {name} with "
                        f"choice = [...] of {', '.join(p.choices)}")
    if kind != "choice":
        if len(args) != 2 or not all(map(_is_number, args)):
            raise SpecError(f"{where}: {kind} needs [low, high] finite numbers")
        if kind == "integers" and not all(not isinstance(a, bool) and float(a).is_integer()
                                          and -2**63 <= a < 2**63 for a in args):
            raise SpecError(f"{where}: integers needs [low, high] whole numbers within "
                            f"±2^63, got {args!r}")
        lo, hi = args
        empty = {"uniform": hi <= lo, "loguniform": not 0 < lo < hi, "integers": hi <= lo,
                 "normal": hi <= 0}[kind]
        if empty:
            raise SpecError(f"{where}: empty range {kind} {args}"
                            + (" (std must be > 0)" if kind == "normal" else ""))
        if kind != "normal" and p.kind != "vector":  # the bounds must be valid values
            canonical(name, lo, "random", p, n)
            canonical(name, hi if kind != "integers" else hi - 1, "random", p, n)
    elif per_joint:  # one of the numbers for each joint, made canonical once drawn
        if not all(isinstance(a, (int, float)) and not isinstance(a, bool) for a in args):
            raise SpecError(f"{where}: choice with per_joint picks one number per joint; "
                            f"give a list of numbers, got {args!r}")
        args = [float(a) for a in args]
    else:
        args = [canonical(name, a, "random", p, n) for a in args]
    return Distribution(name, kind, tuple(args), bool(per_joint), n)
