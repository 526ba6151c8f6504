"""Campaigns: many runs described as data, run fast, resumable, one tidy table.

    puma-ftc campaign spec.toml --out runs/campaign1      # or: python -m puma_ftc.campaign

A spec (TOML, :mod:`puma_ftc.campaign_spec`, ``docs/campaigns.md``) names a grid and/or
seeded random draws over the base scenario, fault, payload, initial state, noise, controller
and gains. Every run becomes one row of ``OUT/results.csv``: its key (a stable hash of its
parameters), the parameters, the status, every index of :func:`puma_ftc.metrics.indices`
per joint (``IAE_1`` …) and when and where it ran. Rows are appended and fsynced as each
task finishes, by this process only; a rerun reads the file, drops a torn last line, and
runs only the rows whose key is missing. Controllers with a batch mode run in lock-step
batches on the closed-form plant (:mod:`puma_ftc.batch`); the others one by one through
``simulate`` on the Pinocchio plant. Tasks go to local processes (:class:`LocalExecutor`,
default: both cores) or to a Dask cluster (:class:`DaskExecutor`).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from . import _manifest
from ._files import write_text_atomically
from ._notes import print_notes
from .campaign_build import DEFAULT_ROBOT, args_of, robot_of, row_fault, run_duration
from .campaign_controllers import is_batched
from .campaign_own import write_sources
from .campaign_spec import Spec, SpecError, load_spec, parse_spec
from .campaign_table import (  # noqa: F401  (the table's names, re-exported here)
    METRIC_KEYS, RESULTS, TAIL, ResultsFile, _table_row, columns, param_columns,
    read_results, _write_parquet)
from .cli_util import (_positive_int, check_not_another_commands, check_writable, is_terminal,
                       line_drawn, redraw)
from .executors import NO_SCHEDULER, DaskExecutor, LocalExecutor, Task, run_task

CONDITIONS = "conditions.json"  # the [options] and campaign.plant the rows ran under

#: Cost model for planning, µs per control step (measured, 2-core machine): a batch of B
#: costs BATCH_STEP + B·BATCH_RUN (B = 1: 580-690 µs; B = 32: 730-870), a single run on the
#: Pinocchio plant SINGLE_STEP (38-59 µs for pid and aft2bc).
BATCH_STEP, BATCH_RUN, SINGLE_STEP = 550.0, 5.0, 60.0
#: Runs per worker from which a lock-step batch beats single runs on Pinocchio: a batch of
#: m runs split over W workers costs W·BATCH_STEP + m·BATCH_RUN per step, single runs
#: m·SINGLE_STEP, in CPU and in wall time alike; so "auto" batches groups of at least
#: W·BATCH_MIN runs, in pieces of at least BATCH_MIN.
BATCH_MIN = math.ceil(BATCH_STEP / (SINGLE_STEP - BATCH_RUN))


def _group(params, spec):
    """The lock-step group of a row of ``spec`` (controller, gains, steps, and the name and
    arguments of its scenario of one's own or None), or None if its
    controller has no batch mode, its robot is not the PUMA, the spec's plant is
    "pinocchio", or its scenario is one's own whose fault has no batched form
    (:func:`batch_inputs.fault_stages`: a CallableFault)."""
    if not is_batched(params["controller"], robot_of(params)) or spec.plant == "pinocchio":
        return None
    own = (params["scenario"], args_of(params)) if params["scenario"] in spec.scenarios \
        else None  # with its arguments: a combination that fails fails its own rows only
    if own is not None and not _batchable(params, spec):
        return None
    gains = tuple((k, json.dumps(v)) for k, v in params.items() if k.startswith("gains."))
    steps = run_duration(params, spec.options, spec.scenarios) * spec.options.get("rate", 1000.0)
    return params["controller"], gains, steps, own


def _batchable(params, spec) -> bool:
    """Whether the fault of row ``params`` of ``spec`` has a batched form."""
    from .batch_inputs import fault_stages

    try:
        fault_stages(row_fault(params, spec.scenarios))
    except ValueError:
        return False
    return True


def plan(runs, spec: Spec, workers: int, batch: int | None = None) -> list[Task]:
    """Tasks for ``runs`` (:class:`Run` rows of ``spec``), longest first. Controllers with a
    batch mode run in lock-step groups (same controller, gains and run length) of at most
    ``batch`` runs (None: ``spec.batch``), a group split further only if it alone would
    keep one worker busy longer than the fair share (total cost / ``workers``); the other
    controllers, and every run if ``spec.plant`` is "pinocchio", run one per task. With
    "auto", a group whose size in the whole spec (done rows included, so that a resumed
    campaign plans its rows as an uninterrupted one would) is below ``workers`` ×
    :data:`BATCH_MIN` runs one per task on Pinocchio, and the fair-share split keeps
    pieces of at least BATCH_MIN (a ``batch`` below that is honoured)."""
    batch = batch or spec.batch
    size_in_spec = {}
    if spec.plant == "auto":
        for run in spec.runs():
            key = _group(run.params, spec)
            size_in_spec[key] = size_in_spec.get(key, 0) + 1
    groups, tasks = {}, []
    for run in runs:
        p, key = run.params, _group(run.params, spec)
        steps = run_duration(p, spec.options, spec.scenarios) * spec.options.get("rate", 1000.0)
        if key is not None and size_in_spec.get(key, math.inf) >= max(workers, 1) * BATCH_MIN:
            groups.setdefault(key, []).append(run)
        else:
            plant = "closed-form" if spec.plant == "closed-form" else "pinocchio"
            own = tuple(o for name, o in spec.controllers.items() if name == p["controller"])
            tasks.append(Task("single", ((run.key, p),), spec.options, plant, SINGLE_STEP * steps,
                              own, _scenarios([run], spec)))
    cost = {k: k[2] * (BATCH_STEP + BATCH_RUN * len(m)) for k, m in groups.items()}
    share = (sum(cost.values()) + sum(t.cost for t in tasks)) / max(workers, 1)
    for key, members in groups.items():
        fill = min(workers, len(members), math.ceil(cost[key] / share - 1e-9))
        if spec.plant == "auto":  # pieces below BATCH_MIN would be faster as single runs
            fill = min(fill, max(1, len(members) // BATCH_MIN))
        n_tasks = max(math.ceil(len(members) / batch), fill)
        size = math.ceil(len(members) / n_tasks)
        for i in range(0, len(members), size):
            part = members[i:i + size]
            tasks.append(Task("batch", tuple((r.key, r.params) for r in part), spec.options,
                              "closed-form", key[2] * (BATCH_STEP + BATCH_RUN * len(part)),
                              scenarios=_scenarios(part, spec)))
    return sorted(tasks, key=lambda t: -t.cost)


def _scenarios(runs, spec) -> tuple:
    """The entries of ``spec``'s [scenarios] that ``runs`` run."""
    names = {r.params["scenario"] for r in runs}
    return tuple(o for name, o in spec.scenarios.items() if name in names)


@dataclass
class CampaignResult:
    """``out``: the output directory; ``rows``: the table of the spec's runs (dicts of
    strings, in spec order, see :func:`read_results` for typed values); ``ran``/``skipped``:
    rows computed now / found done; ``errors``: messages of tasks that raised (their rows
    run again next time); ``wall``: wall time of the call [s]; ``figures``: the plots
    written (none with ``plot=False``, see :func:`campaign_plot.plot_campaign` for when
    each is drawn); ``removed``: the figures of an earlier call that this one removed (it
    did not draw them: the rows of another spec, or ``plot=False``)."""

    out: Path
    rows: list
    ran: int
    skipped: int
    errors: list
    wall: float
    figures: list = field(default_factory=list)
    removed: list = field(default_factory=list)


def run_campaign(spec, out, executor=None, *, progress: bool = True, plot: bool = True,
                 batch: int | None = None, stream=None) -> CampaignResult:
    """Run the rows of ``spec`` (a :class:`Spec`, a path or a dict) missing from
    ``out/results.csv``; return the table. ``executor``: :class:`LocalExecutor` (default)
    or :class:`DaskExecutor` (not closed here). ``progress``: draw a progress bar on
    ``stream`` (default ``sys.stderr``); ``plot``: write the figures
    (:func:`campaign_plot.plot_campaign`); the figures of an earlier call there are removed
    before this one draws its own (:func:`campaign_plot.figure_files`: in a folder with
    the list of the campaign's files, :data:`_manifest.NAME`, which ``out`` gets, a file of
    one's own stays whatever its name);
    ``batch``: max runs per lock-step batch (None: the spec's). RuntimeError if another
    campaign is running in ``out``."""
    t0 = time.perf_counter()
    if not isinstance(spec, Spec):
        spec = parse_spec(spec) if isinstance(spec, dict) else load_spec(spec)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with _lock(out):
        return _run(spec, out, executor, progress, plot, batch, stream, t0)


@contextlib.contextmanager
def _lock(out: Path):
    """One campaign process at a time per out dir (two would both append the missing rows).
    A POSIX record lock: owned by this process only (forked workers do not inherit it) and
    gone when it dies, so a killed campaign never blocks the rerun."""
    with open(out / ".lock", "w") as f:
        try:
            import fcntl
        except ImportError:  # not POSIX: no lock
            yield
            return
        try:
            fcntl.lockf(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise RuntimeError(f"another campaign is running in {out}") from None
        yield


def _has_rows(path: Path) -> bool:
    """Whether the table ``path`` holds a complete row (a first run interrupted, or whose
    every task failed, leaves the header alone)."""
    try:
        with open(path, newline="") as f:
            f.readline()
            return f.readline().endswith("\n")
    except FileNotFoundError:
        return False


def _conditions_of(spec, out: Path) -> tuple[Path, dict]:
    """``OUT/conditions.json`` and the conditions ``spec`` runs under; SpecError if the
    file records others: rows run under other [options] or another campaign.plant would sit
    beside this spec's with the same parameter columns, two experiments in one table. (A
    table from before the file existed adopts the spec's; without a table, nothing mixes.)"""
    path, now = out / CONDITIONS, {"options": spec.options, "plant": spec.plant}
    if not path.exists() or not _has_rows(out / RESULTS):
        return path, now
    before = json.loads(path.read_text())
    if before != now:
        was, new = before.get("options", {}), now["options"]
        changed = [f"{k}: {was.get(k, 'default')} -> {new.get(k, 'default')}"
                   for k in sorted({*was, *new}) if was.get(k) != new.get(k)]
        if before.get("plant") != now["plant"]:
            changed.append(f"plant: {before.get('plant')} -> {now['plant']}")
        raise SpecError(f"{out} holds rows run under other [options] or campaign.plant "
                        f"({', '.join(changed)}); they would mix with this spec's: use "
                        "another --out")
    return path, now


def _run(spec, out, executor, progress, plot, batch, stream, t0):
    from .campaign_plot import figure_files

    conditions, now = _conditions_of(spec, out)  # refuses other options or plant,
    figures_before = figure_files(out)  # before a table is written in a folder of one's own
    results = ResultsFile(out / RESULTS, columns(spec))  # then other columns: nothing written
    kept = [p for p in _manifest.listed(out, "campaign") or [] if p.suffix != ".png"]
    files = _manifest.Writing(out, "campaign", [*figures_before, *kept])
    files.add_all([*kept, out / RESULTS])  # an earlier call's table and code: listed, kept
    write_text_atomically(files.add(conditions), json.dumps(now, sort_keys=True) + "\n")
    write_text_atomically(files.add(out / "spec.toml"), spec.source)
    files.add_all([*write_sources(spec.controllers, spec.runs(), out),  # the code their
                   *write_sources(spec.scenarios, spec.runs(), out)])   # rows run
    done = {r["key"] for r in results.rows}
    runs = spec.runs()
    pending = [r for r in runs if r.key not in done]
    executor = executor or LocalExecutor()
    bar = _Progress(spec.name, len(runs), len(runs) - len(pending), stream or sys.stderr, progress)
    by_key = {r.key: r for r in runs}
    errors, ran = [], 0
    tasks = plan(pending, spec, getattr(executor, "workers", 2), batch)
    for task, rows, exc in executor.run(run_task, tasks):
        if exc is not None:
            errors.append(f"{len(task.runs)} run(s) of {task.runs[0][1]['controller']}: {exc!r}")
            continue
        results.append([_table_row(by_key[r["key"]], r) for r in rows])
        ran += len(rows)
        bar.update(len(rows), sum(r["status"] != "ok" for r in rows))
    bar.close()
    table = sorted(({**r, "run": str(by_key[r["key"]].index)} for r in results.rows
                    if r["key"] in by_key), key=lambda r: int(r["run"]))
    figures = []
    with files.replacing("campaign's figures", keep=kept):  # the earlier ones first
        if plot and table:
            from .campaign_plot import plot_campaign
            figures = plot_campaign(read_results(out, spec), out, spec.plot, spec.grid,
                                    spec.name, writing=files.add)
    _write_parquet(out, spec)
    if (out / "results.parquet").is_file():  # pyarrow is installed
        files.add(out / "results.parquet")
    removed = files.done()  # an earlier call's figures that this one does not draw
    return CampaignResult(out, table, ran, len(runs) - len(pending), errors,
                          time.perf_counter() - t0, figures, removed)


class _Progress:
    """``name: 12/48 runs (1 diverged) [#####     ] 25 % 10 s, ETA 30 s`` on one line of a
    terminal; on another stream (a log) such a line at each tenth of the runs."""

    def __init__(self, name, total, done, stream, enabled):
        self.name, self.total, self.done, self.stream = name, total, done, stream
        self.enabled, self.bad, self.new, self.start = enabled, 0, 0, time.perf_counter()
        self.tty, self.tenth = is_terminal(stream), -1  # off a terminal: the tenths written
        self.width = 0  # of the longest line drawn on a terminal
        self._draw()

    def update(self, n, bad):
        self.done += n
        self.new += n
        self.bad += bad
        self._draw()

    def _draw(self):
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.start
        frac = self.done / self.total if self.total else 1.0
        left = self.total - self.done
        eta = f", ETA {elapsed / self.new * left:.0f} s" if self.new and left else ""
        bad = f" ({self.bad} diverged)" if self.bad else ""
        line = (f"{self.name}: {self.done}/{self.total} runs{bad} "
                f"[{'#' * int(20 * frac):<20}] {100 * frac:3.0f} % {elapsed:.0f} s{eta}")
        if self.tty:  # padded: a shorter line (no ETA at the end) leaves no tail behind
            self.width = redraw(self.stream, line, self.width)
        elif int(10 * frac) > self.tenth:  # a log: a line each tenth (the first: -1)
            self.tenth = int(10 * frac)
            self.stream.write(line + "\n")
        self.stream.flush()

    def close(self):
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()
            line_drawn(self.stream, 0)


def add_arguments(ap: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the arguments of ``puma-ftc campaign`` to the parser ``ap``; return it."""
    ap.add_argument("spec", help="campaign spec (TOML), see docs/campaigns.md")
    ap.add_argument("--out", required=True, help="directory for results.csv and plots "
                                                 "(rerun with the same --out to resume)")
    ap.add_argument("--executor", choices=["local", "dask"], default="local",
                    help="local processes (default) or a Dask cluster")
    ap.add_argument("--workers", type=_positive_int, default=None,
                    help="local processes (default: min(2, cores); 1 = in this process)")
    ap.add_argument("--scheduler", default=None, help="Dask scheduler address, tcp://host:port")
    ap.add_argument("--batch", type=_positive_int, default=None, help="max runs per lock-step batch (default: the spec's "
                                                          "campaign.batch, 500)")
    ap.add_argument("--no-plot", action="store_true",
                    help="skip the PNG figures (an earlier call's there are removed)")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    ap.add_argument("--dry-run", action="store_true", help="check the spec, count runs, exit")
    return ap


def run_args(args) -> int:
    """``puma-ftc campaign`` with parsed ``args``."""
    if args.executor == "local" and args.scheduler is not None:
        raise ValueError("--scheduler is for --executor dask (a local campaign has none)")
    if args.executor == "dask" and args.scheduler is None:  # refused by --dry-run too
        raise ValueError(NO_SCHEDULER)
    if args.executor == "dask" and args.workers is not None:
        raise ValueError("--workers is for --executor local (a Dask campaign uses every "
                         "worker of the cluster)")
    spec = load_spec(args.spec)
    runs = spec.runs()
    check_writable(args.out, "--out", directory=True)
    check_not_another_commands(args.out, "campaign")
    if args.dry_run:
        robots = list(dict.fromkeys(robot_of(r.params) for r in runs))  # those drawn
        on = "" if robots == [DEFAULT_ROBOT] else f" on {', '.join(robots)}"
        print(f"{args.spec}: {len(runs)} runs{on}, parameters: {', '.join(spec.params())}")
        for own in spec.controllers.values():  # what the keys hash
            print(f"  [controllers] {own.name} = {own.source} (sha256 {own.digest[:12]}"
                  f"{', given the nominal model' if own.model_based else ''})")
        for own in spec.scenarios.values():
            print(f"  [scenarios] {own.name} = {own.source} (sha256 {own.digest[:12]})")
        return 0
    executor = DaskExecutor(args.scheduler) if args.executor == "dask" else \
        LocalExecutor(args.workers)
    try:
        res = run_campaign(spec, args.out, executor, progress=not args.quiet,
                           plot=not args.no_plot, batch=args.batch)
    except KeyboardInterrupt as exc:
        print(f"\ninterrupted: the rows in {Path(args.out) / RESULTS} are kept; run the same "
              "command again to finish", file=sys.stderr)
        print_notes(exc)  # of its figures, if it was drawing them
        return 130
    finally:
        executor.close()
    ok = sum(r["status"] == "ok" for r in res.rows)
    print(f"{spec.name}: {len(res.rows)}/{len(runs)} runs in {res.out / RESULTS} "
          f"({res.ran} now, {res.skipped} already done, {ok} ok, {len(res.rows) - ok} diverged) "
          f"in {res.wall:.1f} s")
    if not args.no_plot and res.rows:
        drawn = ", ".join(p.name for p in res.figures)
        print(f"figures: {drawn or 'none'}" + ("" if any(p.name.startswith("sweep_") for p in
              res.figures) else " (no heat map: the grid sweeps no scalar parameter besides "
              "controller; [plot] x names one)"))
    if res.removed:
        print(f"removed {len(res.removed)} figure{'s' * (len(res.removed) != 1)} of an "
              f"earlier call ({', '.join(p.name for p in res.removed)})")
    for msg, count in Counter(res.errors).items():  # a file edited mid-run: one message
        times = f" ({count} tasks)" if count > 1 else ""
        print(f"failed task (reruns next time){times}: {msg}", file=sys.stderr)
    return 1 if res.errors else 0


def main(argv=None) -> int:
    """``python -m puma_ftc.campaign`` with arguments ``argv`` (None: ``sys.argv[1:]``);
    the exit status of :func:`run_args`, or 2 after printing a ValueError (a bad spec
    included), OSError or RuntimeError."""
    ap = add_arguments(argparse.ArgumentParser(prog="puma-ftc campaign",
                                               description="run a campaign spec"))
    args = ap.parse_args(argv)
    try:
        return run_args(args)
    except (ValueError, OSError, RuntimeError) as exc:
        print(f"puma-ftc campaign: error: {exc}", file=sys.stderr)
        print_notes(exc)  # what its folder holds, as puma-ftc's
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
