"""Writing a file whole or not at all: to a temporary name in its folder, fsynced, given
the mode the umask gives a new file, then renamed over the old one. Traces and their CSV
export, HTML pages, figures (plots.save), compare's tables, run's metrics.json and the
campaign's header, conditions and spec copy use it. And where the package itself lives
(:data:`PACKAGE_DIR`), which tells its own code from one's own."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


PACKAGE_DIR = Path(__file__).resolve().parent
"""puma_ftc's own folder: a frame of a traceback there is not code of one's own."""


def file_mode() -> int:
    """The mode a new file gets under this process's umask (0o666 & ~umask): for files
    written to a temporary name first, whose mode would be 0o600. Read from /proc where
    Linux has it (setting the umask to read it would, for that moment, unmask the files
    other threads create)."""
    try:
        with open("/proc/self/status") as f:
            mask = next(int(line.split()[1], 8) for line in f if line.startswith("Umask:"))
    except (OSError, StopIteration, ValueError, IndexError):
        mask = os.umask(0)
        os.umask(mask)
    return 0o666 & ~mask


def write_atomically(path, write, binary: bool = False) -> Path:
    """Create or replace ``path`` with what ``write(f)`` writes to ``f``, an open file
    (bytes with ``binary``, else UTF-8 text): a failure, or a crash, leaves any old file
    intact and no temporary file behind. Creates the folder; returns ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with (os.fdopen(fd, "wb") if binary else
              os.fdopen(fd, "w", encoding="utf-8", newline="")) as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, file_mode())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_text_atomically(path, text: str) -> Path:
    """:func:`write_atomically` of the string ``text``."""
    return write_atomically(path, lambda f: f.write(text))
