"""A campaign spec's [controllers]: controllers of one's own, from Python files, by name;
and what they share with the scenarios of one's own of [scenarios]
(:mod:`puma_ftc.campaign_own_scenarios`): entries, names, errors, copies in OUT.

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
"""

from __future__ import annotations

import copy
import json
import re
from dataclasses import dataclass
from pathlib import Path

from ._files import PACKAGE_DIR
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
    [scenarios] of :class:`OwnScenario`), ``table``, files relative to folder ``base``;
    ``builtin``: the built-in names, which an entry may not take (in any case: ``PID``
    beside ``pid`` would read as one). SpecError naming the entry for a name
    :data:`NAME_PATTERN` does not match, a value that is not ``"FILE.py:NAME"``, a missing
    file or NAME, a file that fails to import, or a name taken."""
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
    from .campaign_build import build_scenario, n_joints, robot_of, run_duration
    from .campaign_controllers import build_controller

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
    return where.is_relative_to(folder) and not where.is_relative_to(PACKAGE_DIR)


def raised_in(exc, own) -> bool:
    """Whether a frame of ``exc``'s traceback is in the code of ``own`` (:func:`in_code_of`)."""
    import traceback

    return any(in_code_of(f.filename, own) for f in traceback.extract_tb(exc.__traceback__))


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
