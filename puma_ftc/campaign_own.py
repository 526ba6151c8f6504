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
(an instance in the file is deep-copied), so a row's numbers do not depend on the rows a
worker ran before it. A row's key hashes NAME and the file's bytes (not its path): moving
the file resumes the table, editing it runs its rows again. The modules the file imports
are not hashed.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path

from .campaign_values import SpecError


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
    name of one's own may not take. SpecError naming the entry for a value that is not
    ``"FILE.py:NAME"``, a missing file or NAME, a file that fails to import, or a name
    taken."""
    from .cli_util import own_attribute
    from .controllers import NominalModelController

    if not isinstance(table, dict):
        raise SpecError("[controllers] must be a table of name = \"FILE.py:NAME\"")
    out = {}
    for name, value in table.items():
        where = f"[controllers] {name}"
        if name in builtin:
            raise SpecError(f"{where}: {name!r} is a built-in controller; give yours "
                            "another name")
        if not isinstance(value, str):
            raise SpecError(f"{where} = {value!r}: must be a string \"FILE.py:NAME\"")
        path, sep, attribute = value.rpartition(":")
        file = (base / path).resolve()
        try:  # a bad form is reported as written
            module, attribute, obj = own_attribute(
                f"{file}:{attribute}" if sep and path and attribute else value, where)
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
    return copy.deepcopy(controller) if controller is obj else controller



def _attribute(own: OwnController):
    """(module, NAME, object) of ``own``'s file as it is now; RuntimeError unless its bytes
    are those the spec's keys hash."""
    from .cli_util import own_attribute

    module, attribute, obj = own_attribute(own.source, f"[controllers] {own.name}")
    if module.__puma_ftc_sha256__ != own.digest:
        raise RuntimeError(f"[controllers] {own.name}: {own.file} is not the file the spec's "
                           "keys hash (it changed after the spec was read); rerun the "
                           "campaign to run its rows with the file as it is now")
    return module, attribute, obj


def write_sources(own: dict, out: Path) -> list:
    """Copy the file of each controller of ``own`` ({name: OwnController}), as its rows
    run it, to ``out/controllers/<name>-<first 12 digits of its SHA-256>.py`` (an edited
    file gets a copy of its own beside the old one); the paths. RuntimeError if a file
    changed after the spec was read."""
    from ._files import write_atomically

    paths = []
    for entry in own.values():
        source = _attribute(entry)[0].__puma_ftc_source__
        path = out / "controllers" / f"{entry.name}-{entry.digest[:12]}.py"
        paths.append(write_atomically(path, lambda f: f.write(source), binary=True))
    return paths
