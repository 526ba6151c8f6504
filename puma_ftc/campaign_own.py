"""A campaign spec's [controllers]: controllers of one's own, from Python files, by name.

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


def parse_controllers(table, base: Path, builtin) -> dict:
    """{name: :class:`OwnController`} of a spec's [controllers] table ``table``; relative
    files from folder ``base``; ``builtin``: the registered controller names, which a
    name of one's own may not take (in any case: ``PID`` beside ``pid`` would read as one).
    SpecError naming the entry for a name :data:`NAME_PATTERN` does not match, a value that
    is not ``"FILE.py:NAME"``, a missing file or NAME, a file that fails to import, or a
    name taken."""
    from .cli_util import own_attribute
    from .controllers import NominalModelController

    if not isinstance(table, dict):
        raise SpecError("[controllers] must be a table of name = \"FILE.py:NAME\"")
    out = {}
    for name, value in table.items():
        where = f"[controllers] {name}"
        if not NAME_PATTERN.fullmatch(name):
            raise SpecError(f"[controllers] {name!r}: a name is 1 to 64 letters, digits and "
                            "_ . + - (starting with a letter or digit): it names the table's "
                            "rows and a file in OUT/controllers/")
        taken = [b for b in builtin if b.lower() == name.lower()]
        if taken:
            raise SpecError(f"{where}: {name!r} is the built-in controller {taken[0]!r}; "
                            "give yours another name")
        if not isinstance(value, str):
            raise SpecError(f"{where} = {value!r}: must be a string \"FILE.py:NAME\"")
        path, sep, attribute = value.rpartition(":")
        file = (base / path).resolve()
        try:  # a bad form is reported as written, a file also as found
            module, attribute, obj = own_attribute(
                f"{file}:{attribute}" if sep and path and attribute else value,
                f"{where} = {value!r}, as")
        except ValueError as exc:
            raise SpecError(str(exc)) from None
        model_based = isinstance(obj, type) and issubclass(obj, NominalModelController)
        out[name] = OwnController(name, str(file), attribute, module.__puma_ftc_sha256__,
                                  model_based)
    return out


def build_own(own: OwnController, nominal):
    """A fresh controller of ``own`` for one row, with the nominal robot ``nominal`` (used
    by a NominalModelController class only). The file is run once per process while its
    bytes stay the same; RuntimeError if they are not those the spec's keys hash (the file
    was edited after the spec was read: its rows run again when the campaign is rerun)."""
    from .cli_util import build_attribute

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


def first_step(controller, scenario) -> None:
    """``controller`` (reset) takes its first step, at t = 0 from ``scenario``'s initial
    state, and its torque is checked as :func:`simulate.simulate` checks it: the errors a
    run would meet at once (a step that raises, returns None or the wrong shape) come
    before any run. A torque that is not finite is left to the run (a diverged row)."""
    import numpy as np

    from .simulate import SimulationDiverged, _check_torque

    q0 = np.asarray(scenario.q0, float)
    dq0 = np.zeros_like(q0) if scenario.dq0 is None else np.asarray(scenario.dq0, float)
    ref = scenario.reference.sample(0.0)
    try:
        _check_torque(controller.step(0.0, q0.copy(), dq0.copy(), *map(np.array, ref)),
                      len(q0), controller, 0.0, q0, dq0, ref)
    except SimulationDiverged:
        pass


def _attribute(own: OwnController):
    """(module, NAME, object) of ``own``'s file as it is now; RuntimeError unless its bytes
    are those the spec's keys hash."""
    from .cli_util import own_attribute

    module, attribute, obj = own_attribute(own.source, f"[controllers] {own.name}")
    if module.__puma_ftc_sha256__ != own.digest:
        raise RuntimeError(f"[controllers] {own.name}: {own.file} is not the file the spec's "
                           "keys hash (it changed after the spec was read); read the spec "
                           "again and rerun (puma-ftc campaign does; from Python, load_spec) "
                           "to run its rows with the file as it is now")
    return module, attribute, obj


ROWS = "rows.json"  # in OUT/controllers/: which copy each row of one's own ran


def write_sources(own: dict, runs, out: Path) -> list:
    """Copy the file of each controller of ``own`` ({name: OwnController}), as its rows
    run it, to ``out/controllers/<name>-<first 12 digits of its SHA-256>.py`` (an edited
    file gets a copy of its own beside the old one), and add to ``out/controllers/rows.json``
    ({row key: that copy's name}) the rows of ``runs`` (:class:`campaign_spec.Run`) that run
    one; the paths written. RuntimeError if a file changed after the spec was read."""
    from ._files import write_atomically, write_text_atomically

    if not own:
        return []
    paths, copies = [], {}
    for entry in own.values():
        source = _attribute(entry)[0].__puma_ftc_source__
        path = out / "controllers" / f"{entry.name}-{entry.digest[:12]}.py"
        paths.append(write_atomically(path, lambda f: f.write(source), binary=True))
        copies[entry.name] = path.name
    index = out / "controllers" / ROWS
    rows = json.loads(index.read_text()) if index.exists() else {}
    rows.update({r.key: copies[r.params["controller"]] for r in runs
                 if r.params["controller"] in copies})
    paths.append(write_text_atomically(index, json.dumps(rows, indent=1, sort_keys=True) + "\n"))
    return paths
