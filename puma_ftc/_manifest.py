"""Which files a command wrote into its ``--out`` folder, so that the next one there
replaces those and no other.

``compare --out`` (:func:`compare_report.write_report`), ``run --out`` and a campaign keep
:data:`NAME` beside their files: ``{"command": "compare", "files": ["table.md",
"traces/pid.npz", ...]}``, the paths relative to the folder with ``/``. The next command
of the same kind there removes the listed files it does not write again (a figure of
another test, a trace of a run that now diverged), and only those: a file of one's own in
the folder, whatever its name, is in no list. A command writes the list as it starts (the
earlier call's files, none in a fresh folder), with each file it writes added, and as it
ends with its own files only (:class:`Writing`): a call that fails, is interrupted or
killed leaves a list of the earlier files and those it wrote, and the next call replaces
both. A folder without a list (written before there was one, or whose list was deleted) is
known by the names of its files, as each command documents.
"""

from __future__ import annotations

import json
from pathlib import Path

from ._files import write_text_atomically

NAME = ".puma-ftc-files.json"
"""The list's file name in an ``--out`` folder (a dot file: ``ls -a`` shows it)."""


def command_of(out) -> str | None:
    """The command whose list is in the folder ``out`` (``"compare"``, ``"run"``,
    ``"campaign"``), None if it holds no readable list."""
    record = _read(Path(out))
    return record["command"] if record is not None else None


def listed(out, command: str) -> list[Path] | None:
    """The files of the list in ``out`` that exist now, if ``command`` wrote it: None if
    there is no readable list, or another command's. A name that would lead outside
    ``out`` (absolute, ``..``; an edited list) or is not a plain relative path is not
    taken, nor the list itself."""
    out = Path(out)
    record = _read(out)
    if record is None or record["command"] != command:
        return None
    root = out.resolve()
    return [out / name for name in record["files"] if _plain(name) and _inside(out / name, root)]


def _inside(path: Path, root: Path) -> bool:
    """Whether ``path`` is a file whose real place is below ``root`` (a listed name through
    a symbolic link to another folder is not the folder's); False where the name cannot be
    looked up (too long, ...)."""
    try:
        return path.is_file() and path.resolve().is_relative_to(root)
    except OSError:
        return False


class Writing:
    """The list of one call of ``command`` into ``out``, whose earlier files (as listed,
    or known by name) are ``earlier``. Written as it is made (those files), again at each
    :meth:`add` (those and the files written so far: a call that fails, is interrupted or
    killed leaves a list the next call goes by), and by :meth:`done`."""

    def __init__(self, out, command: str, earlier):
        self.out, self.command = Path(out), command
        self.earlier, self.written = list(earlier), []
        write(self.out, command, self.earlier)  # a fresh folder: an empty list, its own

    def add(self, path):
        """Note ``path`` as written by this call (once it is), in the list too; returns it."""
        self.add_all([path])
        return path

    def add_all(self, paths) -> None:
        """:meth:`add` of each of ``paths``, the list written once."""
        self.written += [Path(p) for p in paths]
        write(self.out, self.command, [*self.earlier, *self.written])

    def done(self) -> list[Path]:
        """After a success: remove the earlier files not written again, list the written
        ones; returns those removed (sorted)."""
        removed = sorted(set(self.earlier) - set(self.written))
        for old in removed:
            old.unlink(missing_ok=True)
        write(self.out, self.command, self.written)
        return removed


def write(out, command: str, paths) -> Path:
    """The list of ``command`` in ``out``: ``paths`` (files in ``out``, as written there),
    relative to it; returns its path."""
    out = Path(out)
    names = sorted({Path(p).relative_to(out).as_posix() for p in paths})
    return write_text_atomically(out / NAME, json.dumps(
        {"command": command, "files": names}, indent=1) + "\n")


def _read(out: Path) -> dict | None:
    try:
        record = json.loads((out / NAME).read_text(encoding="utf-8"))
    except (OSError, ValueError):  # none, unreadable, not UTF-8, not JSON
        return None
    if not (isinstance(record, dict) and isinstance(record.get("command"), str)
            and isinstance(record.get("files"), list)):
        return None
    return record


def _plain(name) -> bool:
    """Whether ``name`` is a relative path of plain parts below the folder (no ``/`` first,
    no ``.``, ``..`` or empty part), and not the list."""
    if not isinstance(name, str) or name == NAME:
        return False
    return all(part not in ("", ".", "..") for part in name.split("/"))
