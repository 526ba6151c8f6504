"""Python files of one's own, as modules: ``FILE.py:NAME`` found, imported and built into
a controller, for ``puma-ftc compare --add`` and ``run --controller``
(:func:`cli_util.load_controller`) and a campaign's [controllers]
(:mod:`puma_ftc.campaign_own`).

A file is run once per process while its bytes stay the same, from the bytes it is hashed
by (a campaign's keys name them), with its folder on ``sys.path`` so that it can import
its neighbours; each file gets its own neighbours.
"""

from __future__ import annotations

import sys
from pathlib import Path


def own_attribute(spec: str, flag: str = "--add", kind: str = "controller"):
    """(the module, NAME, the object) of ``FILE.py:NAME`` as :func:`cli_util.load_controller`
    (``kind`` "controller") or :func:`own_scenario` (``kind`` "scenario") finds them, not
    yet built; the module's ``__puma_ftc_sha256__`` is the SHA-256 of the bytes it ran.
    ValueError naming ``flag`` and ``spec`` for a bad form, a missing file or name (listing
    the file's controllers, or scenarios, and functions), or a file that fails to import."""
    from .controllers import Controller
    from .scenarios import Scenario

    made, example = {"controller": (Controller, "custom_controller.py:PDPlusAdaptiveBias"),
                     "scenario": (Scenario, "custom_scenario.py:scenario")}[kind]
    path, sep, name = spec.rpartition(":")
    if not sep and Path(spec).is_file():  # the file alone: name what it holds
        found = _candidates(_own_module(f"{flag} {spec!r}", Path(spec)), made)
        raise ValueError(f"{flag} {spec!r}: give FILE.py:NAME, NAME one of the file's "
                         f"{kind}s and functions: {', '.join(found) or 'none'}")
    if not sep or not path or not name:
        raise ValueError(f"{flag} {spec!r}: give FILE.py:NAME, e.g. examples/{example}")
    file = Path(path)
    if not file.is_file():
        raise ValueError(f"{flag} {spec!r}: no file {file}")
    module = _own_module(f"{flag} {spec!r}", file)
    if not hasattr(module, name):
        raise ValueError(f"{flag} {spec!r}: {file} has no {name!r}; its {kind}s: "
                         f"{', '.join(_candidates(module, made)) or 'none'}")
    return module, name, getattr(module, name)


def _candidates(module, made) -> list[str]:
    """The names in ``module`` that may be a controller or scenario (``made``: the class):
    its instances, and the classes (subclasses of it) and functions the file defines but
    ``main``, a script's command line by convention (the examples' parse ``sys.argv``)."""
    return sorted(k for k, v in vars(module).items() if isinstance(v, made) or (
        callable(v) and getattr(v, "__module__", None) == module.__name__ and k != "main"
        and (not isinstance(v, type) or issubclass(v, made))))


def _exited(given: str, name: str, exc: SystemExit, what: str) -> ValueError:
    """The error for a function of one's own that exited (``sys.exit``, argparse) where it
    was to return ``what``: a file's command line, not a builder."""
    return ValueError(f"{given}: {name}() exited (SystemExit {exc.code}) instead of "
                      f"returning {what}: is it the file's command line?")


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
    except SystemExit as exc:
        raise _exited(given, name, exc, "a Controller") from exc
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
    folder = file.resolve().parent
    _forget_neighbours(folder)
    before = set(sys.modules)
    sys.modules[module_name] = module  # dataclasses and pickling look classes up there
    sys.path.insert(0, str(folder))
    # its neighbours from their sources as they are now: no directory listing cached
    # before, and no bytecode written (a neighbour rewritten within the same second to the
    # same size would pass a .pyc's mtime-and-size check and run as it was)
    importlib.invalidate_caches()
    writes, sys.dont_write_bytecode = sys.dont_write_bytecode, True
    try:
        exec(compile(source, str(file), "exec"), module.__dict__)
    except Exception as exc:
        sys.modules.pop(module_name, None)
        raise ValueError(f"{given}: importing {file} failed: "
                         f"{type(exc).__name__}: {exc}") from exc
    finally:
        sys.dont_write_bytecode = writes
        sys.path.remove(str(folder))
    module.__puma_ftc_neighbours__ = tuple(
        name for name in sys.modules if name not in before and "." not in name
        and _is_neighbour(sys.modules[name], name, folder))
    return module


def _is_neighbour(module, name: str, folder: Path) -> bool:
    """Whether ``module`` (called ``name``) is ``folder``'s ``name.py`` or package
    ``name/``, by its path as found on ``sys.path`` (a symlink counts where the link is,
    not where it points)."""
    where = getattr(module, "__file__", None)
    return bool(where) and Path(where) in (folder / f"{name}.py", folder / name / "__init__.py")


def _forget_neighbours(folder: Path) -> None:
    """Drop from ``sys.modules`` each module that a file of one's own imported from its own
    folder (``__puma_ftc_neighbours__``: a ``helpers.py`` beside it) and that a file in
    ``folder`` would import from there too: so that a file runs with its own neighbours,
    as they are now, not with another folder's ``helpers.py`` of the same name, nor with
    the one it imported before it was edited. Nothing else is dropped (what was imported
    before, by the package, a script or a notebook, stays); the classes built before keep
    the modules they were built with."""
    for own in [m for n, m in sys.modules.items() if n.startswith("puma_ftc_own_")]:
        for name in getattr(own, "__puma_ftc_neighbours__", ()):
            if (folder / f"{name}.py").is_file() or (folder / name / "__init__.py").is_file():
                for sub in [n for n in sys.modules if n == name or n.startswith(name + ".")]:
                    del sys.modules[sub]


def own_scenario(spec: str, flag: str, duration: float | None = None, rate: float = 1000.0,
                 arguments=None):
    """The Scenario ``FILE.py:NAME`` names (the scenario argument of ``puma-ftc run`` and
    ``compare``): NAME is a :class:`~puma_ftc.scenarios.Scenario`, or a function returning
    one, called as ``NAME(duration=duration)`` if ``duration`` is given and it takes a
    ``duration`` (so the file decides what a longer run means, as ``test1(duration=)``
    does), else as ``NAME()``; a ``duration`` it does not take replaces the scenario's.
    ``arguments``: (KEY, VALUE) pairs of ``--scenario-arg``, more keyword arguments of the
    function (:func:`puma_ftc.scenario_args.keyword_arguments`; a Scenario takes none).
    Checked as the built-in scenarios are before anything runs: a whole number of samples
    at ``rate`` Hz, the fault and payload valid over the run, the reference's first sample,
    3 joints and no other robot named in its meta (the command line runs it on the PUMA).
    ValueError naming ``flag`` and ``spec``."""
    import inspect

    from .reference import checked_sample
    from .scenarios import PUMA_NAME, Scenario
    from .simulate import sample_count

    given = f"{flag} {spec!r}"
    _, name, obj = own_attribute(spec, flag, "scenario")
    takes = not isinstance(obj, Scenario) and callable(obj) and _takes_duration(inspect, obj)
    kwargs = {"duration": duration} if takes and duration is not None else {}
    if arguments:
        from .scenario_args import keyword_arguments, pairs_text
        if isinstance(obj, Scenario) or not callable(obj) or isinstance(obj, type):
            raise ValueError(f"--scenario-arg: {given}: {name} is not a function, so it takes "
                             "no arguments")
        kwargs.update(keyword_arguments(arguments, obj, name, {"duration": "--duration"}))
        given += f" with --scenario-arg {pairs_text(arguments)}"
    scenario = build_scenario_attribute(given, name, obj, kwargs or None)
    if duration is not None and not takes and scenario.duration != duration:
        # a function given it decides; here its parts keep their times (a payload ramp
        # over its own duration), which its description, written for that, does not say
        said = scenario.description.rstrip(". ")
        scenario = scenario.replace(duration=duration, description=said and (
            f"{said} (built for {scenario.duration:g} s and run for {duration:g} s: its "
            "parts keep their times)"))
    robot = scenario.meta.get("robot", PUMA_NAME)
    if scenario.n != 3 or robot != PUMA_NAME:
        what = (f"the scenario has {scenario.n} joints" if scenario.n != 3 else
                f"its meta names robot {robot!r}")
        raise ValueError(f"{given}: {what}; from the command line one's own scenario runs on "
                         "the PUMA (3 joints): for another robot use simulate() or "
                         "compare(..., robot=) from Python")
    try:
        sample_count(scenario.duration, rate)
        scenario.validate(scenario.duration, rate)
        checked_sample(scenario.reference, scenario.reference.sample(0.0), scenario.n, 0.0)
    except ValueError as exc:
        raise ValueError(f"{given}: {exc}") from None
    return scenario


def build_scenario_attribute(given: str, name: str, obj, kwargs=None):
    """The Scenario ``obj`` (attribute ``name`` of a file of one's own) gives: itself if it
    is one, else ``obj(**kwargs)`` for a function (``kwargs`` None: no arguments);
    ValueError starting with ``given`` (the option, or the entry, and its value) for a class
    or another object, a call that raises, or a result that is no Scenario."""
    from .scenarios import Scenario

    if isinstance(obj, Scenario):
        return obj
    if not callable(obj) or isinstance(obj, type):
        what = "a class" if isinstance(obj, type) else f"of type {type(obj).__name__}"
        raise ValueError(f"{given}: {name} is {what}, not a Scenario or a function "
                         "returning one; see examples/custom_scenario.py")
    try:
        scenario = obj(**(kwargs or {}))
    except SystemExit as exc:
        raise _exited(given, name, exc, "a Scenario") from exc
    except Exception as exc:
        raise ValueError(f"{given}: {name}() failed: {type(exc).__name__}: {exc}") from exc
    if not isinstance(scenario, Scenario):
        raise ValueError(f"{given}: {name} is not a Scenario or a function returning one (got "
                         f"{type(scenario).__name__}); see examples/custom_scenario.py")
    return scenario


def _takes_duration(inspect, fn) -> bool:
    """Whether ``fn`` takes a keyword ``duration`` (by name, or through ``**kwargs``)."""
    try:
        params = inspect.signature(fn).parameters.values()
    except (TypeError, ValueError):  # a builtin without a signature
        return False
    return any(p.name == "duration" and p.kind != p.POSITIONAL_ONLY
               or p.kind == p.VAR_KEYWORD for p in params)
