"""The table of a campaign, ``OUT/results.csv``: its columns, the file (header written
atomically, rows appended and fsynced, a torn last line cut off on open), one run's row,
and reading it back typed (:func:`read_results`), with ``results.parquet`` beside it when
pyarrow is installed. :mod:`puma_ftc.campaign` runs the campaign that writes it.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
from pathlib import Path

from ._files import write_text_atomically
from .campaign_spec import METRICS, PARAMS, Spec, SpecError

METRIC_KEYS = METRICS
RESULTS = "results.csv"
TAIL = ("wall_s", "worker", "finished_at")


def param_columns(spec: Spec) -> list[str]:
    """Table columns of the parameters of ``spec`` (a :class:`Spec`): vectors as name_1 …
    name_n."""
    cols = []
    for name in spec.params():
        if name in PARAMS and PARAMS[name].kind == "vector":
            cols += [f"{name}_{j + 1}" for j in range(spec.n_joints)]
        else:
            cols.append(name)
    return cols


def columns(spec: Spec) -> list[str]:
    """Every column of the results table of ``spec``, in order."""
    metric_cols = [f"{k}_{j + 1}" for k in METRIC_KEYS for j in range(spec.n_joints)]
    return ["key", "run", *param_columns(spec), "plant", "status", "message", *metric_cols, *TAIL]


class ResultsFile:
    """``results.csv`` at ``path`` with columns ``cols``: header written atomically (if the
    file is new); rows appended and fsynced in blocks; on open, a torn last line (a kill
    mid-write) is cut off and the header is checked (SpecError unless it holds the columns
    ``cols``, in any order: ``self.cols`` is then the file's order, which new rows follow).
    ``rows``: the complete rows, as dicts of strings."""

    def __init__(self, path: Path, cols: list[str]):
        self.path, self.cols = path, cols
        if not path.exists():
            write_text_atomically(path, _csv_line(cols))
        self._repair()
        with open(path, newline="") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header is None or sorted(header) != sorted(cols):
                new = [c for c in cols if c not in (header or [])]
                gone = [c for c in header or [] if c not in cols]
                changed = "; ".join(part for part in (
                    f"this spec adds {', '.join(new)}" if new else "",
                    f"the table has {', '.join(gone)}, this spec not" if gone else "") if part)
                joints = [sum(bool(re.fullmatch(r"IAE_\d+", c)) for c in names)
                          for names in (header or [], cols)]
                why = (f"the table's rows have {joints[0]} joints, this spec's robots "
                       f"{joints[1]}" if joints[0] != joints[1] and min(joints) > 0 else
                       "the parameters set, or the table's metrics (a file from an older "
                       "puma-ftc), differ")
                raise SpecError(f"{path} has other columns than this spec ({changed or 'none'}"
                                f"): {why}; use another --out")
            self.cols = header  # the same columns in another order (axes reordered): the file's
            self.rows = [dict(zip(header, r)) for r in reader if len(r) == len(header)]

    def _repair(self):
        data = self.path.read_bytes()
        if data and not data.endswith(b"\n"):
            with open(self.path, "r+b") as f:
                f.truncate(data.rfind(b"\n") + 1)
                f.flush()
                os.fsync(f.fileno())

    def append(self, rows: list[dict]) -> None:
        """Append ``rows`` (dicts by column, missing ones empty; floats by ``repr``, lists as
        JSON) in one write, fsync, and add them to ``self.rows``."""
        text = "".join(_csv_line([_cell(r.get(c, "")) for c in self.cols]) for r in rows)
        with open(self.path, "a", newline="") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        self.rows += [{c: _cell(r.get(c, "")) for c in self.cols} for r in rows]


def _csv_line(values) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(values)
    return buf.getvalue()


def _cell(x) -> str:
    if isinstance(x, float):
        return repr(x)
    if isinstance(x, list):
        return json.dumps(x)
    return "" if x is None else str(x).replace("\n", " ")  # one line per row, always


def _table_row(run, result) -> dict:
    row = {"key": run.key, "run": run.index}
    for name, value in run.params.items():
        if isinstance(value, list) and name in PARAMS and PARAMS[name].kind == "vector":
            row.update({f"{name}_{j + 1}": float(x) for j, x in enumerate(value)})
        else:
            row[name] = value
    row.update({k: result[k] for k in ("plant", "status", "message", *TAIL)})
    for key in METRIC_KEYS:
        values = result["metrics"].get(key, [math.nan] * 3)
        row.update({f"{key}_{j + 1}": float(v) for j, v in enumerate(values)})
    return row


def read_results(out, spec: Spec | str | Path | dict | None = None) -> list[dict]:
    """``out/results.csv`` as dicts with numbers as floats (parameters, metrics, times),
    except ``run``, the integer parameters (``seed``) and the arguments of a scenario of
    one's own whose default is an int (``args.<name>.<argument>``, written without a point)
    as ints (a seed past 2**53 read as a float is another seed), and True/False as bools
    (gains such as the backstepping's ``cross_term``); with ``spec`` (a :class:`Spec`, a
    path or a dict, as :func:`run_campaign` takes it), only its runs, in spec order, ``run``
    their index in it (the file keeps the index in the spec that wrote each row): those the
    table has, so fewer than ``len(spec.runs())`` while some are not done (or have a new
    key: a file of one's own edited since); :func:`run_campaign` runs those."""
    if spec is not None and not isinstance(spec, Spec):  # 'str' object has no attribute 'runs'
        from .campaign_spec import load_spec, parse_spec
        spec = parse_spec(spec) if isinstance(spec, dict) else load_spec(spec)
    text_cols = {"key", "plant", "status", "message", "worker"} | {
        name for name, p in PARAMS.items() if p.kind in ("str", "joints")}
    int_cols = {"run"} | {name for name, p in PARAMS.items() if p.kind == "int"}
    with open(Path(out) / RESULTS, newline="") as f:
        reader = csv.DictReader(f)
        rows = [r for r in reader if None not in r.values()]
    typed = []
    for r in rows:
        row = {}
        for k, v in r.items():
            if k in text_cols or v == "":
                row[k] = v
            elif v.startswith("["):
                row[k] = json.loads(v)
            elif v in ("True", "False"):
                row[k] = v == "True"
            elif (k in int_cols or k.startswith("args.")) and v.lstrip("-").isdigit():
                row[k] = int(v)
            else:
                row[k] = float(v)
        typed.append(row)
    if spec is not None:
        keys = {run.key: run.index for run in spec.runs()}
        typed = sorted(({**r, "run": keys[r["key"]]} for r in typed if r["key"] in keys),
                       key=lambda r: r["run"])
    return typed


def _write_parquet(out: Path, spec: Spec) -> None:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return
    cols = parquet_columns(read_results(out, spec))
    tmp = out / ".results.parquet.tmp"
    pq.write_table(pa.table(cols), tmp)
    os.replace(tmp, out / "results.parquet")


def parquet_columns(rows: list[dict]) -> dict:
    """The columns of ``rows`` (as :func:`read_results` gives them) as parquet takes them:
    one type per column, so a column holding a list anywhere (a per-joint gain beside a
    plain one, ``kp = [8000.0, [8000.0, 8000.0, 9000.0]]``) has every cell as JSON text;
    empty cells are None."""
    cols = {c: [r.get(c) for r in rows] for c in (rows[0] if rows else {})}
    for name, values in cols.items():
        as_json = any(isinstance(v, list) for v in values)
        cols[name] = [None if v == "" else json.dumps(v) if as_json else v for v in values]
    return cols
