"""Helpers the tests of campaigns with files of one's own share
(``test_campaign_own.py``, ``test_campaign_own_scenarios.py``)."""

import importlib.util

import numpy as np

from puma_ftc.executors import Task, run_task


def run_as_module(path, name):
    """``path`` run as a module called ``name``, apart from the campaign's import of it."""
    loader = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(loader)
    loader.loader.exec_module(module)
    return module


def run_rows(spec, plant="pinocchio"):
    """[(params, metrics)] of each row of ``spec`` run one by one in this process on
    ``plant``, each task given the row's controller of one's own and the spec's scenarios
    of one's own, as the campaign's plan gives them."""
    out = []
    for run in spec.runs():
        own = tuple(o for n, o in spec.controllers.items() if n == run.params["controller"])
        (row,) = run_task(Task("single", ((run.key, run.params),), spec.options, plant, 0.0,
                               own, tuple(spec.scenarios.values())))
        assert row["status"] == "ok", row["message"]
        out.append((run.params, row["metrics"]))
    return out


def assert_metrics_equal(got, expected, what):
    """Every index of ``expected`` (metrics.of_trace) array-equal in ``got``."""
    for key, value in expected.items():
        np.testing.assert_array_equal(got[key], value, err_msg=f"{what} {key}")
