"""Where a campaign's tasks run: local processes (default) or a Dask cluster.

A :class:`Task` is a list of rows that run together: one lock-step batch
(:func:`puma_ftc.batch.simulate_batch`, for controllers with a batch mode) or a few single
runs (:func:`puma_ftc.simulate.simulate` on the Pinocchio plant, for the model-based
rivals). :func:`run_task` is a pure function of the task, so any executor may run it
anywhere puma_ftc is installed, and the results do not depend on where it ran.

Executors only run tasks and hand back results as they finish; the campaign (the one
process that writes the table) appends them.
"""

from __future__ import annotations

import multiprocessing
import os
import socket
import threading
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass

from . import metrics
from .campaign_build import args_of, build_scenario, robot_of, run_duration, sim_options
from .campaign_controllers import build_controller, fresh_robot


@dataclass(frozen=True)
class Task:
    """``kind``: "batch" or "single"; ``runs``: ((key, params), ...); ``options``: the spec's
    [options]; ``plant``: "closed-form" or "pinocchio"; ``cost``: estimated run time [µs]
    (the cost model of :func:`campaign.plan`, for order); ``own``: the controllers of one's
    own its rows run (:class:`campaign_own.OwnController`, whose files each worker
    imports); ``scenarios``: the scenarios of one's own they run
    (:class:`campaign_own.OwnScenario`)."""

    kind: str
    runs: tuple
    options: dict
    plant: str
    cost: float
    own: tuple = ()
    scenarios: tuple = ()


def run_task(task: Task) -> list[dict]:
    """Run a task; one result per row: key, status ("ok"/"diverged"), message, plant,
    metrics ({index: list per joint}, empty if diverged), wall_s, worker, finished_at."""
    worker = f"{socket.gethostname()}:{os.getpid()}"
    if task.kind == "batch":
        return _run_batch(task, worker)
    return [_run_single(key, params, task, worker) for key, params in task.runs]


def _row(key, status, message, plant, m, wall, worker):
    return {"key": key, "status": status, "message": message, "plant": plant,
            "metrics": {k: [float(x) for x in v] for k, v in (m or {}).items()},
            "wall_s": wall, "worker": worker, "finished_at": time.time()}


def _run_batch(task, worker):
    from .batch import simulate_batch

    params = [p for _, p in task.runs]
    mine = {o.name: o for o in task.scenarios}
    duration = run_duration(params[0], task.options, mine)
    scenarios = [build_scenario(p, duration, mine) for p in params]
    options = [sim_options(p, task.options) for p in params]
    try:
        result = simulate_batch(scenarios, build_controller(params[0]), options)  # the PUMA's
    except Exception as exc:
        entries = _whose(exc, list(mine.values()))
        if not entries:
            raise
        raise RuntimeError(_own_failure(entries, None, exc, len(params),
                                        args_of(params[0]))) from None
    wall = result.wall / len(params)
    return [_row(key, status, msg, "closed-form", m, wall, worker)
            for (key, _), status, msg, m in zip(task.runs, result.status, result.messages,
                                               result.metrics)]


def _run_single(key, params, task, worker):
    from .plant import ClosedFormPlant, PinocchioPlant
    from .simulate import SimulationDiverged, simulate

    t0 = time.perf_counter()
    scenarios = {o.name: o for o in task.scenarios}
    scenario = build_scenario(params, run_duration(params, task.options, scenarios), scenarios)
    plant = (PinocchioPlant(fresh_robot(robot_of(params))) if task.plant == "pinocchio"
             else ClosedFormPlant())
    own = {o.name: o for o in task.own}  # a build that fails names its entry itself
    controller = build_controller(params, rate=task.options.get("rate", 1000.0), own=own,
                                  scenarios=scenarios)
    try:
        trace = simulate(plant, controller, scenario, sim_options(params, task.options))
    except SimulationDiverged as exc:
        return _row(key, "diverged", str(exc), plant.name, None, time.perf_counter() - t0, worker)
    except Exception as exc:
        mine = _whose(exc, [scenarios.get(params["scenario"])], own.get(params["controller"]))
        if not mine:
            raise
        # not chained: the user's exception may not pickle back from a worker process
        raise RuntimeError(_own_failure(mine, params, exc)) from None
    return _row(key, "ok", "", plant.name, metrics.of_trace(trace), time.perf_counter() - t0,
                worker)


#: puma_ftc's modules that check or evaluate a scenario's parts (reference, payload,
#: fault): an error raised there, outside any file of one's own, is the scenario's.
SCENARIO_PARTS = ("reference.py", "payloads.py", "faults.py", "_fault_base.py",
                  "batch_inputs.py", "scenarios.py")


def _whose(exc, scenarios, controller=None) -> list:
    """The entries in whose code ``exc`` was raised (the last such frame;
    :func:`campaign_own.in_code_of`: the file or its folder's modules) among the rows'
    scenarios of one's own ``scenarios`` (OwnScenario or None) and their controller of
    one's own ``controller`` (an OwnController or None): more than one if they share that
    code (the frame does not tell whose it is). Else, for an error raised in puma_ftc's
    checks of a scenario's parts (:data:`SCENARIO_PARTS`: a reference's sample of the
    wrong shape), the scenarios; else ``[controller]``; [] if there is none."""
    import traceback
    from pathlib import Path

    from .campaign_own import in_code_of

    frames = traceback.extract_tb(exc.__traceback__)
    mine = [e for e in (controller, *scenarios) if e is not None]
    for frame in reversed(frames):
        found = [e for e in mine if in_code_of(frame.filename, e)]
        if found:
            return found
    parts = [e for e in scenarios if e is not None]
    last = Path(frames[-1].filename) if frames else None
    if parts and last is not None and last.parent == Path(__file__).resolve().parent \
            and last.name in SCENARIO_PARTS:
        return parts
    return [controller] if controller is not None else []


def _own_failure(entries, params, exc, batch: int = 0, args: str = "{}") -> str:
    """What a row of a controller or scenario of one's own (``entries``: the OwnController
    or OwnScenario whose file ``exc`` was raised in, or those sharing that file) says: the
    entry, the row's parameters, the error, and the line of the file where it was raised
    (the last frame in that file, else the last one); ``params`` None: a lock-step batch of
    ``batch`` rows, whose scenario's arguments are ``args`` (JSON; a batch holds one
    combination)."""
    import traceback

    from .campaign_own import _named, failure, in_code_of

    own, *others = entries
    frames = traceback.extract_tb(exc.__traceback__)
    in_file = [f for f in frames if in_code_of(f.filename, own)] or frames[-1:]
    at = f" (at {in_file[-1].filename}:{in_file[-1].lineno}, in {in_file[-1].name})" \
        if in_file else ""
    if others:
        at += (f" (that code is also {', '.join(_named(o) for o in others)}'s, from the same "
               "folder: the error is in the code of one of them)")
    if params is None:
        called = f" with [args] {args}" if args != "{}" else ""
        return f"{failure(own, exc)}{at}; in a lock-step batch of {batch} row(s){called}"
    shown = ", ".join(f"{k}={v}" for k, v in params.items())
    return f"{failure(own, exc)}{at}; row {shown}"


def _exit_with(parent: int) -> None:
    """Pool initializer: end this worker once the campaign process ``parent`` is gone. A
    killed campaign (SIGTERM, SIGKILL) cannot shut its pool down, and a forked worker holds
    the task queue's write end itself, so it would wait for tasks forever."""
    def watch():
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="puma-ftc-parent-watch").start()


class LocalExecutor:
    """``workers`` processes on this machine (default: min(2, cores)); 1 runs in-process."""

    name = "local"

    def __init__(self, workers: int | None = None):
        self.workers = int(min(2, os.cpu_count() or 1) if workers is None else workers)
        if self.workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")

    def run(self, fn, tasks):
        """Yield (task, ``fn(task)``, None), or (task, None, exception) if it raised, for
        each of ``tasks`` as they finish. With more than one worker ``fn`` runs in a
        process pool (fork where available, else spawn), so it must be picklable."""
        if self.workers == 1:
            for task in tasks:
                try:
                    yield task, fn(task), None
                except Exception as exc:  # reported by the campaign, the others go on
                    yield task, None, exc
            return
        method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
        pool = ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context(method),
                                   initializer=_exit_with, initargs=(os.getpid(),))
        try:
            futures = {pool.submit(fn, task): task for task in tasks}
            for fut in as_completed(futures):
                exc = fut.exception()
                yield futures[fut], None if exc else fut.result(), exc
        finally:
            pool.shutdown(wait=True, cancel_futures=True)

    def close(self):
        """Nothing to release: the process pool lives only inside :meth:`run`."""


NO_SCHEDULER = "--executor dask needs --scheduler ADDRESS (e.g. tcp://host:8786)"


class DaskExecutor:
    """Tasks on a Dask distributed cluster: ``scheduler`` is its address
    ("tcp://host:8786") or a ``distributed.Client``. Every worker needs puma_ftc installed;
    run workers with one thread each (``dask worker ADDR --nthreads 1 --nworkers N``): the
    batched loop is numpy-bound and holds the GIL between calls."""

    name = "dask"

    def __init__(self, scheduler):
        try:
            from distributed import Client
        except ImportError:
            raise RuntimeError("--executor dask needs dask.distributed: "
                               "pip install 'puma-ftc[cluster]'") from None
        if scheduler is None:
            raise ValueError(NO_SCHEDULER)
        self._own = not isinstance(scheduler, Client)
        self.client = Client(scheduler, timeout=30) if self._own else scheduler

    @property
    def workers(self) -> int:
        """The cluster's worker threads now (at least 1): what a campaign plans its tasks
        for."""
        return max(1, sum(self.client.nthreads().values()))

    def run(self, fn, tasks):
        """Submit ``fn(task)`` for each of ``tasks`` to the cluster; yield (task, result,
        None), or (task, None, exception) if it raised, as they finish. Closing the generator
        cancels the tasks not yet done."""
        from distributed import as_completed as dask_completed

        futures = {}
        for task in tasks:
            futures[self.client.submit(fn, task, pure=False)] = task
        try:
            for fut in dask_completed(list(futures)):
                exc = fut.exception()
                yield futures[fut], None if exc else fut.result(), exc
        finally:
            self.client.cancel([f for f in futures if not f.done()])

    def close(self):
        """Close the client if this executor opened it (not one passed as ``scheduler``)."""
        if self._own:
            self.client.close()
