"""Small parts of the command line shared by :mod:`puma_ftc.cli` and the campaign command
(:mod:`puma_ftc.campaign`): argument types, the check of output paths before anything
runs, the progress bar, and atomic JSON files."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

from ._files import write_text_atomically


def check_writable(path, flag: str, directory: bool) -> None:
    """Refuse, before anything runs, a ``flag`` path that cannot be written: a directory
    (``directory``, made with its parents when written) or a file (its parent directory
    made likewise)."""
    if path is None:
        return
    p = Path(path)
    if p.exists() and p.is_dir() != directory:
        raise ValueError(f"{flag} {path}: exists and is "
                         + ("not a directory" if directory else "a directory"))
    if p.is_file() and not os.access(p, os.W_OK):
        raise ValueError(f"{flag} {path}: exists and is not writable")
    ancestor = p if directory else p.parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise ValueError(f"{flag} {path}: {ancestor} is not a directory")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise ValueError(f"{flag} {path}: {ancestor} is not writable")


def _write_json(path: Path, obj) -> None:
    write_text_atomically(path, json.dumps(obj, indent=2, allow_nan=False,
                                           default=_json_default) + "\n")


def _json_default(x):
    v = float(x)
    return v if math.isfinite(v) else None


class ProgressBar:
    """A one-line progress bar on ``stream`` (default ``sys.stderr``), shown only once
    ``delay`` s of wall time (default 2) have passed since it was made."""

    def __init__(self, delay: float = 2.0, stream=None):
        self.delay, self.stream = delay, stream or sys.stderr
        self.start = time.perf_counter()
        self.shown = False

    def __call__(self, k: int, total: int) -> None:
        """Show ``k`` of ``total`` samples done (the ``progress`` callback of ``simulate``);
        ends the line once ``k >= total``."""
        elapsed = time.perf_counter() - self.start
        if elapsed < self.delay and not self.shown:
            return
        self.shown = True
        frac = k / total if total > 0 else 1.0
        bar = "#" * int(30 * frac)
        self.stream.write(f"\r[{bar:<30}] {100 * frac:5.1f} % {elapsed:6.1f} s")
        if k >= total:
            self.stream.write("\n")
        self.stream.flush()


def _nonnegative_int(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got {text}")
    return value


def _parsed(text: str, kind, what: str):
    """``kind(text)``, or argparse's error saying ``what`` was expected (argparse itself
    would name the function: "invalid _positive_float value: 'abc'")."""
    try:
        return kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be {what}, got {text!r}") from None


def _positive_int(text: str) -> int:
    value = _parsed(text, int, "a positive integer")
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text}")
    return value


def _positive_float(text: str) -> float:
    value = _parsed(text, float, "a positive number")
    if not 0 < value < math.inf:
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
    return value


def _nonnegative_float(text: str) -> float:
    value = _parsed(text, float, "a non-negative number")
    if not 0 <= value < math.inf:
        raise argparse.ArgumentTypeError(f"must be a non-negative number, got {text}")
    return value


def _port(text: str) -> int:
    value = _parsed(text, int, "a TCP port, 0 to 65535")
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"must be a TCP port, 0 to 65535, got {text}")
    return value


def load_controller(spec: str, nominal, flag: str = "--add"):
    """The controller ``FILE.py:NAME`` names (``--add`` of ``puma-ftc compare``,
    ``--controller`` of ``run``): NAME in the Python file FILE, imported once per process as
    a module of its own (with FILE's folder on ``sys.path`` while it runs, so that it can
    import its neighbours), is a :class:`~puma_ftc.controllers.Controller` instance (used
    as it is), a subclass of :class:`~puma_ftc.controllers.NominalModelController` (built
    as ``NAME(nominal)``, with the comparison's nominal robot), another Controller
    subclass (``NAME()``), or a function of no arguments returning a Controller.
    ValueError, naming ``flag`` (the command-line option it came from) and ``spec``, for a
    missing file or name, a file that fails to import, a build that fails, or what is none
    of these."""
    _, name, obj = own_attribute(spec, flag)
    return build_attribute(f"{flag} {spec!r}", name, obj, nominal)


def own_attribute(spec: str, flag: str = "--add"):
    """(the module, NAME, the object) of ``FILE.py:NAME`` as :func:`load_controller` finds
    them, not yet built; the module's ``__puma_ftc_sha256__`` is the SHA-256 of the bytes
    it ran. ValueError naming ``flag`` and ``spec`` for a bad form, a missing file or name,
    or a file that fails to import."""
    from .controllers import Controller

    path, sep, name = spec.rpartition(":")
    if not sep or not path or not name:
        raise ValueError(f"{flag} {spec!r}: give FILE.py:NAME, e.g. "
                         "examples/custom_controller.py:PDPlusAdaptiveBias")
    file = Path(path)
    if not file.is_file():
        raise ValueError(f"{flag} {spec!r}: no file {file}")
    module = _own_module(f"{flag} {spec!r}", file)
    if not hasattr(module, name):
        found = sorted(k for k, v in vars(module).items() if isinstance(v, Controller) or (
            callable(v) and getattr(v, "__module__", None) == module.__name__
            and (not isinstance(v, type) or issubclass(v, Controller))))  # classes, factories
        raise ValueError(f"{flag} {spec!r}: {file} has no {name!r}; its controllers: "
                         f"{', '.join(found) or 'none'}")
    return module, name, getattr(module, name)


def build_attribute(given: str, name: str, obj, nominal):
    """The Controller ``obj`` (attribute ``name`` of a file of one's own) gives: itself if it
    is one, ``obj(nominal)`` for a NominalModelController class, ``obj()`` for another
    Controller class or a function; ValueError starting with ``given`` (the option and its
    value) if that fails or gives no Controller."""
    from .controllers import Controller, NominalModelController

    try:
        if isinstance(obj, type) and issubclass(obj, NominalModelController):
            obj = obj(nominal)
        elif isinstance(obj, type) and issubclass(obj, Controller):
            obj = obj()
        elif callable(obj) and not isinstance(obj, (Controller, type)):
            obj = obj()
    except Exception as exc:
        raise ValueError(f"{given}: building {name} failed: {type(exc).__name__}: {exc} "
                         "(a class takes no arguments, a NominalModelController class the "
                         "nominal robot alone; else give a function of no arguments)") from exc
    if not isinstance(obj, Controller):
        raise ValueError(f"{given}: {name} is not a Controller, a Controller class or a "
                         f"function returning one (got {type(obj).__name__})")
    return obj


def _own_module(given: str, file: Path):
    """The Python file ``file`` as a module, run once per process while its bytes stay the
    same (a second ``--add`` of it gets the same module, so that its classes are one and
    picklable; a file edited since is run again). The module's ``__puma_ftc_sha256__`` and
    ``__puma_ftc_source__`` are the SHA-256 and the bytes it ran. ``given`` (the option and
    its value) starts an error's message."""
    import hashlib
    import importlib.util

    where = str(file.resolve())
    module_name = f"puma_ftc_own_{hashlib.sha1(where.encode()).hexdigest()[:12]}"
    source = file.read_bytes()  # hashed and run alike: a campaign's keys name this text
    digest = hashlib.sha256(source).hexdigest()
    known = sys.modules.get(module_name)
    if known is not None and known.__puma_ftc_sha256__ == digest:
        return known
    loader = importlib.util.spec_from_file_location(module_name, file)
    if loader is None or loader.loader is None:
        raise ValueError(f"{given}: {file} is not a Python file")
    module = importlib.util.module_from_spec(loader)
    module.__puma_ftc_sha256__, module.__puma_ftc_source__ = digest, source
    _forget_neighbours(file.resolve().parent)
    sys.modules[module_name] = module  # dataclasses and pickling look classes up there
    sys.path.insert(0, str(file.resolve().parent))
    try:
        exec(compile(source, str(file), "exec"), module.__dict__)
    except Exception as exc:
        sys.modules.pop(module_name, None)
        raise ValueError(f"{given}: importing {file} failed: "
                         f"{type(exc).__name__}: {exc}") from exc
    finally:
        sys.path.remove(str(file.resolve().parent))
    return module


def _forget_neighbours(folder: Path) -> None:
    """Drop from ``sys.modules`` each module a file in ``folder`` would import from there
    (a neighbour ``foo.py`` or package ``foo/``) that an earlier file of one's own imported
    from its own folder (this one or another): so that a file runs with its own neighbours
    as they are now, not with another folder's ``helpers.py`` of the same name, nor with
    the one it imported before it was edited. The classes built before keep the modules
    they were built with; installed packages and the standard library are never dropped."""
    own = {name: m for name, m in sys.modules.items() if name.startswith("puma_ftc_own_")}
    folders = {Path(m.__file__).resolve().parent for m in own.values()
               if getattr(m, "__file__", None)} | {folder}
    for name in [n for n in sys.modules if "." not in n]:
        where = getattr(sys.modules[name], "__file__", None)
        if not where or not ((folder / f"{name}.py").is_file()
                             or (folder / name / "__init__.py").is_file()):
            continue
        where = Path(where).resolve()
        if any(where in (d / f"{name}.py", d / name / "__init__.py") for d in folders):
            for sub in [n for n in sys.modules if n == name or n.startswith(name + ".")]:
                del sys.modules[sub]
