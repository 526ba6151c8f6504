"""Runs shared by several test modules.

Every registered controller with its default gains on Test 1 and Test 2 is what
``puma-ftc compare`` runs, and what ``test_compare``, ``test_aft2bc``, ``test_rivals`` and
``test_ranking_sensitivity`` check: the command runs once per session (about 30 s of the
suite on a calm machine) and its saved traces serve the others. The price: running one of
those modules alone pays for the whole comparison (16 runs and the figures) first.

The suite runs on two pytest-xdist workers (``pyproject.toml``); ``-n 0`` runs it in one
process.
"""

import pytest

from puma_ftc import cli
from puma_ftc.controllers import CONTROLLERS
from puma_ftc.trace import Trace


@pytest.fixture(scope="session")
def compare_report(tmp_path_factory):
    """``{test: directory}`` of ``puma-ftc compare TEST --out DIR --traces`` for Test 1
    and Test 2."""
    out = {}
    for name in ("test1", "test2"):
        d = tmp_path_factory.mktemp(name)
        assert cli.main(["compare", name, "--out", str(d), "--traces"]) == 0
        out[name] = d
    return out


@pytest.fixture(scope="session")
def default_runs(compare_report):
    """``{(controller, test): Trace}``: every registered controller with its default
    gains (the model-based ones on the exact nominal PUMA) on a fresh PUMA, Test 1 and
    Test 2, as ``compare`` saved them."""
    return {(c, test): Trace.load(d / "traces" / f"{c}.npz")
            for test, d in compare_report.items() for c in CONTROLLERS}


@pytest.fixture
def terminal():
    """A text stream (io.StringIO) that says it is a terminal, where a progress line is
    redrawn."""
    import io

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    return Terminal()


@pytest.fixture
def hold_lock():
    """``hold_lock(path)``: another process holding the campaign lock ``path`` (an
    exclusive fcntl lock, as a running campaign holds ``OUT/.lock``) until the test ends."""
    import subprocess
    import sys

    pytest.importorskip("fcntl")
    holders = []

    def hold(path):
        holder = subprocess.Popen(
            [sys.executable, "-c", "import fcntl, sys, time; f = open(sys.argv[1], 'w'); "
             "fcntl.lockf(f, fcntl.LOCK_EX); print('locked', flush=True); time.sleep(60)",
             str(path)], stdout=subprocess.PIPE, text=True)
        holders.append(holder)
        assert holder.stdout.readline().strip() == "locked"

    yield hold
    for holder in holders:
        holder.kill()
        holder.wait()


def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist (``-n 2 --dist loadgroup``, as ``pyproject.toml`` sets it) every test
    that reads :func:`compare_report` runs on one worker, so that the comparison is made
    once, and the other tests of a module run together on one worker, so that its
    module-scoped runs are made once. The comparison's group is the first to start
    (``test_aft2bc`` comes first) and the longest."""
    for item in items:
        group = "compare" if "compare_report" in item.fixturenames else item.module.__name__
        item.add_marker(pytest.mark.xdist_group(group))
