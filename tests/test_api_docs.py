"""Package-wide API hygiene (python-control's habit): every public function, class and
method of every public ``puma_ftc`` module has a docstring that names each of its
parameters, and every callable taking ``**kwargs`` refuses a keyword it does not know.

"Public" means defined in a module without a leading underscore, under a name without
one (``__call__`` included). A method without a docstring of its own inherits its base
class's (``inspect.getdoc``), so the controllers' ``step`` is documented once, in the
protocol. A constructor's parameters may be named in the class docstring or in
``__init__``'s; a dataclass's fields in the class docstring.
"""

import ast
import dataclasses
import importlib
import inspect
import operator
import pkgutil
import re
from pathlib import Path

import pytest

import puma_ftc


def public_modules():
    for info in pkgutil.walk_packages(puma_ftc.__path__, "puma_ftc."):
        if not any(part.startswith("_") for part in info.name.split(".")):
            yield importlib.import_module(info.name)


def public_api():
    """(qualified name, callable or None, names to document, docstring) of every public
    function, class and method; the callable is the one whose signature gave the names
    (None for a dataclass, whose fields are the names, or a class without ``__init__``)."""
    for mod in public_modules():
        for name, obj in vars(mod).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != mod.__name__:
                continue
            qual = f"{mod.__name__}.{name}"
            if inspect.isfunction(obj):
                yield qual, obj, _params(obj), inspect.getdoc(obj) or ""
            elif inspect.isclass(obj):
                doc, init = inspect.getdoc(obj) or "", None
                if dataclasses.is_dataclass(obj):
                    names = [f.name for f in dataclasses.fields(obj)
                             if f.init and not f.name.startswith("_")]
                elif "__init__" in vars(obj) and not _is_protocol(obj):
                    init, names = obj.__init__, _params(obj.__init__)
                    doc += "\n" + (inspect.getdoc(obj.__init__) or "")
                else:
                    names = []
                yield qual, init, names, doc
                for attr, member in vars(obj).items():
                    func = getattr(member, "__func__", member)
                    public = not attr.startswith("_") or attr == "__call__"
                    if public and inspect.isfunction(func):
                        method_doc = inspect.getdoc(getattr(obj, attr)) or ""
                        yield f"{qual}.{attr}", func, _params(func), method_doc


def _is_protocol(cls):
    return bool(getattr(cls, "_is_protocol", False))


def _params(func):
    return [p for p in inspect.signature(func).parameters if p not in ("self", "cls")]


API = list(public_api())


def test_the_scan_sees_the_package():
    names = {q for q, _, _, _ in API}
    assert len(API) > 250
    for q in ("puma_ftc.simulate.simulate", "puma_ftc.controllers.aft2bc.AFT2BC.step",
              "puma_ftc.fuzzy_basis.Basis.batch", "puma_ftc.payloads.RampPayload.__call__"):
        assert q in names, q


def test_every_public_callable_has_a_docstring():
    missing = [q for q, _, _, doc in API if not doc.strip()]
    assert not missing, f"no docstring: {missing}"


def test_every_public_parameter_is_named_in_its_docstring():
    missing = [f"{q}({p})" for q, _, names, doc in API if doc.strip()
               for p in names if not re.search(rf"\b{re.escape(p)}\b", doc)]
    assert not missing, f"{len(missing)} undocumented parameters: {missing}"


VAR_KEYWORD_CALLS = {
    "puma_ftc.fuzzy.RuleGrid.uniform": lambda **kw: puma_ftc.fuzzy.RuleGrid.uniform(**kw),
    "puma_ftc.scenarios.Scenario.replace":
        lambda **kw: puma_ftc.scenarios.get_scenario("test1").replace(**kw),
    "puma_ftc.scenarios.get_scenario": lambda **kw: puma_ftc.scenarios.get_scenario("test1", **kw),
    "puma_ftc.generic_scenarios.get":
        lambda **kw: puma_ftc.generic_scenarios.get("double_pendulum", **kw),
    "puma_ftc.generic_scenarios.setup":
        lambda **kw: puma_ftc.generic_scenarios.setup("double_pendulum", **kw),
}


def test_every_var_keyword_callable_is_exercised_here():
    var_keyword = {q for q, func, _, _ in API if func is not None and any(
        p.kind is p.VAR_KEYWORD for p in inspect.signature(func).parameters.values())}
    assert var_keyword == set(VAR_KEYWORD_CALLS)


@pytest.mark.parametrize("qualname", sorted(VAR_KEYWORD_CALLS))
def test_unknown_keywords_are_refused(qualname):
    with pytest.raises((TypeError, ValueError), match="no_such_option"):
        VAR_KEYWORD_CALLS[qualname](no_such_option=1.0)


def test_names_that_moved_still_import_from_their_old_modules():
    from puma_ftc import campaign_build, campaign_controllers, cli, cli_commands, fuzzy_system
    from puma_ftc import type_reduction

    assert type_reduction.IT2System is fuzzy_system.IT2System
    assert type_reduction.set_centroid is fuzzy_system.set_centroid
    for name in campaign_build._MOVED:
        assert getattr(campaign_build, name) is getattr(campaign_controllers, name)
    assert cli.RUN_FILES is cli_commands.RUN_FILES
    from puma_ftc import playback, playback_html
    for name in playback._MOVED:
        assert getattr(playback, name) is getattr(playback_html, name)
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        campaign_build.nope


def _message_names():
    """(file, line, name) of each dotted ``puma_ftc.…`` name in the package's string
    literals other than docstrings: what its messages tell a user to call."""
    root = Path(puma_ftc.__file__).parent
    for path in sorted(root.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        docs = {id(node.value) for node in ast.walk(tree)  # docstrings, attribute docs too
                if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant)}
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) \
                    and id(node) not in docs:
                for name in re.findall(r"puma_ftc(?:\.[A-Za-z_]\w*)+", node.value):
                    yield path.name, node.lineno, name


def test_names_in_messages_resolve_as_spelled():
    """A message's ``puma_ftc.x.y`` works as ``import puma_ftc; puma_ftc.x.y``, every module
    imported: the package's re-exports shadow two modules (``puma_ftc.simulate`` is the
    function), so ``puma_ftc.simulate.simulate`` and ``puma_ftc.simulate.run``, which four
    messages of batch and simulate said, fail."""
    list(public_modules())
    names = list(_message_names())
    assert {"puma_ftc.run", "puma_ftc.simulate", "puma_ftc.gains.suggested_gains"} <= \
        {name for _, _, name in names}
    broken = []
    for file, line, name in names:
        try:
            operator.attrgetter(name.removeprefix("puma_ftc."))(puma_ftc)
        except AttributeError:
            broken.append(f"{file}:{line}: {name}")
    assert not broken, broken
