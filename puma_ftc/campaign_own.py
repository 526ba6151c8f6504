"""A campaign spec's [controllers] and [scenarios]: controllers and scenarios of one's own,
from Python files, by name.

    [controllers]
    pd_bias = "my_controllers.py:PDPlusAdaptiveBias"   # FILE.py:NAME

    [grid]
    controller = ["aft2bc", "pid", "pd_bias"]

NAME is what ``puma-ftc compare --add FILE.py:NAME`` takes (:func:`cli_util.load_controller`):
a Controller instance, a Controller class of no arguments, a ``NominalModelController``
class (built with the row's nominal robot, which ``model.scale`` and
``model.armature_scale`` make wrong), or a function of no arguments returning one. A
relative FILE is found from the spec file's folder. Every row builds its own controller
(an instance in the file, or what a function returns, is deep-copied), so a row's numbers
do not depend on the rows a worker ran before it. A row's key hashes NAME and the file's
bytes (not its path): moving the file resumes the table, editing it runs its rows again.
The modules the file imports are not hashed.

    [scenarios]
    wobble = "my_scenarios.py:scenario"                 # FILE.py:NAME

    [grid]
    scenario = ["test1", "wobble"]

NAME is what ``puma-ftc run FILE.py:NAME`` takes (:func:`own_files.own_scenario`): a
:class:`~puma_ftc.scenarios.Scenario`, or a function of no arguments returning one,
called once per process; each row runs a copy (:func:`campaign_build.build_scenario`),
with the row's parameters applied as to a built-in base. It runs on any robot preset of as
many joints whose name its meta does not contradict. Keys, copies in ``OUT/scenarios/`` and
files as for [controllers].
"""

from __future__ import annotations

import copy
import functools
import itertools
import json
import re
from dataclasses import dataclass
from pathlib import Path

from .campaign_values import SpecError

#: A name of one's own: the table's controller column, a figure's title and a file name in
#: OUT/controllers/, so no path separators, nothing empty or hidden.
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]{0,63}")


@dataclass(frozen=True)
class OwnController:
    """One entry of [controllers]: the rows' controller ``name``, ``file`` (absolute) and
    ``attribute`` (NAME in it), ``digest`` (SHA-256 of the file's bytes when the spec was
    read) and ``model_based`` (NAME is a NominalModelController class: it gets the row's
    nominal model)."""

    name: str
    file: str
    attribute: str
    digest: str
    model_based: bool

    @property
    def source(self) -> str:
        """``FILE.py:NAME``, FILE absolute."""
        return f"{self.file}:{self.attribute}"

    def reads(self, name: str, robot: str) -> bool:
        """Whether its rows on preset ``robot`` read ``model.scale`` or
        ``model.armature_scale`` (``name``): a NominalModelController class's do (no gain
        rule sizes it, on any robot), the armature's where the robot's model has one."""
        from .campaign_build import has_armature
        return self.model_based and (name == "model.scale" or has_armature(robot))


@dataclass(frozen=True)
class OwnScenario:
    """One entry of [scenarios]: the rows' scenario ``name``, ``file`` (absolute),
    ``attribute`` (NAME in it) and ``digest`` (SHA-256 of the file's bytes when the spec
    was read)."""

    name: str
    file: str
    attribute: str
    digest: str

    @property
    def source(self) -> str:
        """``FILE.py:NAME``, FILE absolute."""
        return f"{self.file}:{self.attribute}"


#: The section of each kind of entry, and the folder of OUT its files are copied to.
SECTION = {OwnController: "controllers", OwnScenario: "scenarios"}
#: The table's column that names an entry of each kind.
COLUMN = {OwnController: "controller", OwnScenario: "scenario"}


def _entries(table, entry_class, base: Path, builtin):
    """(name, file, NAME, module, object) of each entry of the spec's table of
    ``entry_class``'s entries (:data:`SECTION`: [controllers] of :class:`OwnController`,
    [scenarios] of :class:`OwnScenario`), ``table``, files relative to folder ``base``; ``builtin``: the built-in names, which
    an entry may not take (in any case: ``PID`` beside ``pid`` would read as one).
    SpecError naming the entry for a name :data:`NAME_PATTERN` does not match, a value that
    is not ``"FILE.py:NAME"``, a missing file or NAME, a file that fails to import, or a
    name taken."""
    from .own_files import own_attribute

    section, kind = SECTION[entry_class], COLUMN[entry_class]
    if not isinstance(table, dict):
        raise SpecError(f"[{section}] must be a table of name = \"FILE.py:NAME\"")
    names = []
    for name, value in table.items():
        where = f"[{section}] {name}"
        if not NAME_PATTERN.fullmatch(name):
            raise SpecError(f"[{section}] {name!r}: a name is 1 to 64 letters, digits and "
                            "_ . + - (starting with a letter or digit): it names the table's "
                            f"rows and a file in OUT/{section}/")
        taken = [b for b in (*builtin, *names) if b.lower() == name.lower()]
        if taken:
            whose = f"the built-in {kind}" if taken[0] in builtin else "the entry"
            raise SpecError(f"{where}: {name!r} is {whose} {taken[0]!r} (names differ in more "
                            "than case: they name files too); give yours another name")
        if isinstance(value, dict):  # pd.bias = "..." is a table pd holding bias
            raise SpecError(f"{where} is a table ({', '.join(value)} = ...): quote a name with "
                            f"a dot in it, \"{name}.{next(iter(value), '')}\" = \"FILE.py:NAME\"")
        if not isinstance(value, str):
            raise SpecError(f"{where} = {value!r}: must be a string \"FILE.py:NAME\"")
        path, sep, attribute = value.rpartition(":")
        file = (base / path).resolve()
        whole = sep and path and attribute
        try:  # a bad form is reported as written, a file also as found
            module, attribute, obj = own_attribute(
                f"{file}:{attribute}" if whole else value,
                f"{where} = {value!r}, as" if whole else where, kind)
        except ValueError as exc:
            raise SpecError(str(exc)) from None
        names.append(name)
        yield name, str(file), attribute, module, obj


def parse_controllers(table, base: Path, builtin) -> dict:
    """{name: :class:`OwnController`} of a spec's [controllers] table ``table``; relative
    files from folder ``base``; ``builtin``: the registered controller names. SpecError
    naming the entry as :func:`_entries` says."""
    from .controllers import NominalModelController

    out = {}
    for name, file, attribute, module, obj in _entries(table, OwnController, base, builtin):
        model_based = isinstance(obj, type) and issubclass(obj, NominalModelController)
        out[name] = OwnController(name, file, attribute, module.__puma_ftc_sha256__,
                                  model_based)
    return out


def parse_scenarios(table, base: Path, builtin, args=None,
                    duration=None) -> tuple[dict, dict]:
    """({name: :class:`OwnScenario`}, {name: {"args.<name>.<argument>": [values]}}) of a
    spec's [scenarios] table ``table`` and [args] table ``args`` (:func:`parse_args`);
    relative files from folder ``base``; ``builtin``: the built-in base scenarios' names.
    Each is built (:func:`own_base`) with each combination of its arguments and checked
    (:func:`_check_scenario`, over its run: its own duration, or ``duration`` if longer,
    the spec's [options] duration). SpecError naming the entry as :func:`_entries` says, or as
    those checks do."""
    out = {}
    for name, file, attribute, module, _ in _entries(table, OwnScenario, base, builtin):
        out[name] = OwnScenario(name, file, attribute, module.__puma_ftc_sha256__)
    axes = parse_args(args or {}, out)
    for name, entry in out.items():
        given = axes.get(name, {})
        for combo in itertools.product(*given.values()):
            _check_scenario(entry, json.dumps({k.split(".", 2)[2]: v for k, v in
                                               zip(given, combo)}, sort_keys=True), duration)
    return out, axes


def _check_scenario(entry: OwnScenario, args: str, duration=None) -> None:
    """``entry``'s scenario called with ``args`` (JSON) built (:func:`own_base`), copied as
    each row will be, and the copy's reference's first sample checked, and its
    ``evaluate`` (if it has one) against ``sample`` at 17 times over its duration (or
    ``duration`` [s] if that is longer: the runs' [options] duration); SpecError naming the entry
    (and ``args``) if NAME gives no Scenario, one that copy.deepcopy cannot copy, or one
    that fails a check."""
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
        raise SpecError(failure(entry, exc) + (f" (with [args.{entry.name}] {args})"
                                               if args != "{}" else "")) from exc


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
    numbers, booleans or lists of numbers (a list value is a nested list); a number is an
    int where the function's default for it is one, else a float. SpecError naming the
    table for anything else, an argument the function does not take, or a value listed
    twice."""
    import inspect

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
        try:
            accepted = inspect.signature(obj).parameters
        except (TypeError, ValueError):
            accepted = {}
        anything = any(p.kind == p.VAR_KEYWORD for p in accepted.values())
        axes = {}
        for arg, value in given.items():
            param = accepted.get(arg)
            if not anything and (param is None or param.kind in (param.POSITIONAL_ONLY,
                                                                param.VAR_POSITIONAL)):
                takes = [k for k, p in accepted.items() if p.kind in (
                    p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]
                raise SpecError(f"{where} {arg}: {attribute}() takes no argument {arg!r} "
                                f"(it takes {', '.join(takes) or 'none by name'})")
            default = None if param is None else param.default
            values = axis_values(f"args.{name}.{arg}", value, "args") \
                if isinstance(value, (list, dict)) else [value]
            values = [_canonical_arg(v, default, f"{where} {arg}") for v in values]
            repeated = [v for i, v in enumerate(values) if v in values[:i]]
            if repeated:
                raise SpecError(f"{where} {arg} lists {repeated[0]!r} twice (a list value is a "
                                f"nested list: {arg} = [[1.0, 2.0, 3.0]])")
            axes[f"args.{name}.{arg}"] = values
        combos = 1
        for values in axes.values():
            combos *= len(values)
        if combos > MAX_RUNS:
            raise SpecError(f"{where}: {combos:.3g} combinations of arguments, more than "
                            f"{MAX_RUNS:,} runs")
        out[name] = axes
    return out


def _canonical_arg(value, default, where):
    """An argument as a row holds it (one value, one key): bools as they are, numbers as
    ints where ``default`` is an int, else floats, lists element by element; SpecError
    for a string, a table or a number that is not finite."""
    import math

    if isinstance(value, bool):
        return value
    if isinstance(value, list):
        return [_canonical_arg(v, None, where) for v in value]
    if not isinstance(value, (int, float)):
        raise SpecError(f"{where} = {value!r}: an argument is a number, a boolean or a list of "
                        "numbers (for another value, give each its own entry or function)")
    if not math.isfinite(float(value)):
        raise SpecError(f"{where} = {value!r}: must be finite")
    if isinstance(default, int) and not isinstance(default, bool):
        if float(value) != int(value):
            raise SpecError(f"{where} = {value!r}: must be a whole number (its default is "
                            f"{default})")
        return int(value)
    return float(value)


def build_own(own: OwnController, nominal):
    """A fresh controller of ``own`` for one row, with the nominal robot ``nominal`` (used
    by a NominalModelController class only). The file is run once per process while its
    bytes stay the same; RuntimeError if they are not those the spec's keys hash (the file
    was edited after the spec was read: its rows run again when the campaign is rerun);
    ValueError naming the entry if the build fails, or gives no Controller, or if the
    copy of an instance (or of what a function returns) fails."""
    from .own_files import build_attribute

    given = f"[controllers] {own.name} = {own.source!r}"
    _, attribute, obj = _attribute(own)
    controller = build_attribute(given, attribute, obj, nominal)
    if isinstance(obj, type):  # a class builds a new one
        return controller
    try:  # an instance, or what a function returns, may be shared: each row its own copy
        return copy.deepcopy(controller)
    except Exception as exc:
        raise ValueError(f"{given}: each row runs a copy of the controller an instance or a "
                         f"function gives, and copying it failed: {type(exc).__name__}: {exc} "
                         "(give a class, or a function that builds a new one each call, and "
                         "whose result copy.deepcopy can copy)") from exc


def check_own(own: dict, runs, spec, short) -> None:
    """The checks of ``spec``'s [controllers] ``own`` ({name: OwnController}) on its rows
    ``runs``: each entry some row uses (SpecError, saying so when a [random] draw could
    have picked it), and each distinct controller of theirs (robot, base scenario,
    controller, model error) built, reset and taking its first step (:func:`first_step`)
    as its runs will: SpecError naming the first row (as ``short(params)`` shows it) and
    the entry. An error that is not the file's (raised outside it, and neither a
    ValueError, a TypeError nor one naming the entry) is puma_ftc's and propagates."""
    from .campaign_build import build_controller, build_scenario, n_joints, robot_of, run_duration

    check_used(own, runs, spec)
    rate, seen = spec.options.get("rate", 1000.0), set()
    for run in runs:
        p, mine = run.params, own.get(run.params["controller"])
        what = json.dumps({k: v for k, v in p.items() if k.startswith("model.")
                           or k in ("robot", "scenario", "controller")}, sort_keys=True)
        if mine is None or what in seen:
            continue
        seen.add(what)
        scenario = build_scenario(p, run_duration(p, spec.options, spec.scenarios),
                                  spec.scenarios)  # checked before
        try:
            controller = build_controller(p, rate=rate, own=own, scenarios=spec.scenarios)
            controller.reset(n_joints(robot_of(p)), 1.0 / rate)
            first_step(controller, scenario)
        except Exception as exc:
            if not _theirs(exc, mine):
                raise
            raise SpecError(f"run {run.index} ({short(p)}): {failure(mine, exc)} (in its "
                            "build, reset or first step)") from exc


def check_used(own: dict, runs, spec) -> None:
    """SpecError for an entry of ``own`` (the spec's [controllers] or [scenarios]) that no
    row of ``runs`` uses, saying so when a [random] draw could have picked it."""
    for name, entry in own.items():
        column = COLUMN[type(entry)]
        if all(r.params[column] != name for r in runs):
            drawn = column in spec.random and name in spec.random[column].args
            raise SpecError(f"{_named(entry)} is set but no run uses it " + (
                f"(no draw of [random] {column} picked it in {spec.draws} draw(s); more draws, or "
                "put it in [grid])" if drawn else
                f"(name it in {column}, in [fixed], [grid] or [random])"))


def _theirs(exc, own) -> bool:
    """Whether ``exc`` is the file's of ``own`` (an OwnController or OwnScenario) to mend:
    raised in its code (:func:`raised_in`), or about what it gave (a ValueError or
    TypeError, or a message naming the entry)."""
    return (isinstance(exc, (ValueError, TypeError)) or str(exc).startswith(_named(own))
            or raised_in(exc, own))


def in_code_of(filename: str, own) -> bool:
    """Whether ``filename`` (a frame's) is the code of ``own`` (an OwnController or
    OwnScenario): its file, or a module in its file's folder or below (the neighbours it
    imports), but not puma_ftc's own (a file of one's own at the root of a source
    checkout has the package below it)."""
    if filename == own.file:
        return True
    where, folder = Path(filename), Path(own.file).parent
    return where.is_relative_to(folder) and not where.is_relative_to(_PACKAGE)


def raised_in(exc, own) -> bool:
    """Whether a frame of ``exc``'s traceback is in the code of ``own`` (:func:`in_code_of`)."""
    import traceback

    return any(in_code_of(f.filename, own) for f in traceback.extract_tb(exc.__traceback__))


_PACKAGE = Path(__file__).resolve().parent  # puma_ftc itself


def _named(own) -> str:
    return f"[{SECTION[type(own)]}] {own.name}"


def failure(own, exc) -> str:
    """What the error ``exc`` of a controller or scenario of ``own`` says: its message,
    after the entry and the error's type unless it names the entry itself."""
    text = str(exc)
    if text.startswith(_named(own)):
        return text
    return f"{_named(own)} ({own.source}): {type(exc).__name__}: {text}"


def first_step(controller, scenario) -> None:
    """``controller`` (reset) takes its first step, at t = 0 from ``scenario``'s initial
    state, and its torque is checked as :func:`simulate.simulate` checks it: the errors a
    run would meet at once (a step that raises, returns None or the wrong shape) come
    before any run. A torque that is not finite is left to the run (a diverged row)."""
    import numpy as np

    from .simulate import SimulationDiverged, check_torque

    q0, dq0 = scenario.q0, scenario.dq0  # float arrays, dq0 zeros if not given (Scenario)
    ref = scenario.reference.sample(0.0)
    try:
        check_torque(controller.step(0.0, q0.copy(), dq0.copy(), *map(np.array, ref)),
                     len(q0), controller, 0.0, q0, dq0, ref)
    except SimulationDiverged:
        pass


def _attribute(own):
    """(module, NAME, object) of ``own``'s file (an OwnController's or OwnScenario's) as it
    is now; RuntimeError unless its bytes are those the spec's keys hash."""
    from .own_files import own_attribute

    module, attribute, obj = own_attribute(own.source, _named(own), COLUMN[type(own)])
    if module.__puma_ftc_sha256__ != own.digest:
        raise RuntimeError(f"{_named(own)}: {own.file} is not the file the spec's "
                           "keys hash (it changed after the spec was read); read the spec "
                           "again and rerun (puma-ftc campaign does; from Python, load_spec) "
                           "to run its rows with the file as it is now")
    return module, attribute, obj


ROWS = "rows.json"  # in OUT/controllers/ (OUT/scenarios/): the copy each row's key stands for


def write_sources(own: dict, runs, out: Path) -> list:
    """Copy the file of each controller (or each scenario) of ``own`` ({name:
    OwnController}, or {name: OwnScenario}), as its rows run it, to
    ``out/controllers/<name>-<first 12 digits of its SHA-256>.py`` (``out/scenarios/``; an
    edited file gets a copy of its own beside the old one), and add to ``rows.json`` there
    ({row key: that copy's name}) the rows of ``runs`` (:class:`campaign_spec.Run`) that run
    one; the paths written. RuntimeError if a file changed after the spec was read."""
    from ._files import write_atomically, write_text_atomically

    if not own:
        return []
    kind = type(next(iter(own.values())))
    section, column = SECTION[kind], COLUMN[kind]
    paths, copies = [], {}
    for entry in own.values():
        source = _attribute(entry)[0].__puma_ftc_source__
        path = out / section / f"{entry.name}-{entry.digest[:12]}.py"
        paths.append(write_atomically(path, lambda f: f.write(source), binary=True))
        copies[entry.name] = path.name
    index = out / section / ROWS
    rows = json.loads(index.read_text()) if index.exists() else {}
    rows.update({r.key: copies[r.params[column]] for r in runs if r.params[column] in copies})
    paths.append(write_text_atomically(index, json.dumps(rows, indent=1, sort_keys=True) + "\n"))
    return paths
