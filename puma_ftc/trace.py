"""The record of one simulated run, and its files (.npz, .csv).

All arrays share the first axis: one row per controller sample t_k = k/rate, k = 0…N
(the last row is at the end of the run). Joint arrays have shape (N + 1, n).
"""

from __future__ import annotations

import csv
import io
import json
import zipfile
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._files import write_atomically

ARRAYS = ("t", "q", "dq", "q_ref", "dq_ref", "ddq_ref", "u_cmd", "u_applied", "payload",
          "fault_active")


def _same(a, b) -> bool:
    """Equal arrays, NaN equal to NaN (diagnostics rows before a controller's first
    sample are NaN, and a trace must equal itself)."""
    a, b = np.asarray(a), np.asarray(b)
    return np.array_equal(a, b, equal_nan=a.dtype.kind in "fc" and b.dtype.kind in "fc")


@dataclass
class Trace:
    """t [s]; q, q_ref [rad]; dq, dq_ref [rad/s]; ddq_ref [rad/s²]; u_cmd (controller
    output) and u_applied (after saturation and fault) [N·m]; payload m0 [kg];
    fault_active (bool per joint); diagnostics: controller states by name; meta: run
    settings (JSON-serialisable). q and dq are the plant's true state: with measurement
    noise (``SimOptions.noise_q``, ``noise_dq``) the controller saw them noisy, and the
    metrics, from ``error``, measure the true tracking."""

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    q_ref: np.ndarray
    dq_ref: np.ndarray
    ddq_ref: np.ndarray
    u_cmd: np.ndarray
    u_applied: np.ndarray
    payload: np.ndarray
    fault_active: np.ndarray
    diagnostics: dict[str, np.ndarray] = field(default_factory=dict)
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        """Arrays as numpy arrays (no copy of what already is one), checked as :meth:`load`
        checks a file's: ValueError naming every shape otherwise (a trace built by hand with
        a short q failed later, in the metrics, with numpy's broadcast error)."""
        for key in ARRAYS:
            setattr(self, key, np.asarray(getattr(self, key)))
        if not isinstance(self.diagnostics, dict) or not isinstance(self.meta, dict):
            raise ValueError("a trace's diagnostics and meta must be dicts")
        _check_shapes({key: getattr(self, key) for key in ARRAYS}, self.diagnostics)

    @property
    def error(self) -> np.ndarray:
        """Tracking error e1 = q_d − q (Eq. 8), rad."""
        return self.q_ref - self.q

    @property
    def n(self) -> int:
        """The number of joints (columns of q); the samples are ``len(t)``."""
        return self.q.shape[1]

    def __repr__(self) -> str:
        """What the run is, in one line (the dataclass's printed every array)."""
        what = " | ".join(str(self.meta[k]) for k in ("scenario", "controller") if k in self.meta)
        span = f"{self.t[0]:g}-{self.t[-1]:g} s" if self.t.size else "no samples"
        diag = f", diagnostics {', '.join(self.diagnostics)}" if self.diagnostics else ""
        at = self.meta.get("diverged")
        at = at.get("t") if isinstance(at, dict) else None  # a meta of any JSON: never raise
        gone = f", diverged at {at:g} s" if isinstance(at, (int, float)) else ""
        return (f"<Trace {what or 'of a run'}: {self.t.size} samples, {span}, {self.n} "
                f"joints{diag}{gone}>")

    def __eq__(self, other) -> bool:
        if not isinstance(other, Trace):
            return NotImplemented
        same = all(_same(getattr(self, k), getattr(other, k)) for k in ARRAYS)
        return (same and self.meta == other.meta and self.diagnostics.keys() == other.diagnostics.keys()
                and all(_same(v, other.diagnostics[k]) for k, v in self.diagnostics.items()))

    def save(self, path: str | Path) -> Path:
        """Write ``path`` atomically (a crash mid-write leaves any old file intact) and
        return where: ``.npz`` is appended unless the name ends in it (``run_0.5`` →
        ``run_0.5.npz``), and an existing directory gets ``trace.npz`` in it, as
        :meth:`load` reads them. ``meta`` goes through JSON: tuples come back as lists, numpy
        numbers and arrays as Python numbers and lists, and dict keys as strings (TypeError,
        nothing written, for what JSON cannot hold). A ``.csv`` name is refused
        (:meth:`to_csv` writes those), and so, with nothing written, is an array of Python
        objects (ragged diagnostics) or arrays that do not fit together (a diagnostic
        without one row per sample), which :meth:`load` could not read back."""
        if Path(path).suffix.lower() == ".csv":
            raise ValueError(f"{path}: Trace.save writes .npz; a CSV export is Trace.to_csv")
        path = _npz_path(path)
        arrays = {k: getattr(self, k) for k in ARRAYS}
        arrays.update({f"diag/{k}": v for k, v in self.diagnostics.items()})
        objects = [k for k, v in arrays.items() if np.asarray(v).dtype.kind == "O"]
        if objects:
            raise ValueError(f"trace array(s) {objects} hold Python objects (ragged or mixed "
                             "values?), which a .npz trace cannot hold readably: nothing written")
        _check_shapes(arrays, self.diagnostics)  # what load would refuse: nothing written
        arrays["meta"] = np.array(json.dumps(self.meta, default=_json_value))
        return write_atomically(path, lambda f: np.savez(f, **arrays), binary=True)

    @classmethod
    def load(cls, path: str | Path) -> "Trace":
        """Read a trace written by :meth:`save` from ``path``, named as :meth:`save` names
        it (a directory means its ``trace.npz``). Raises FileNotFoundError if there is no
        such file (a ``compare`` report's directory: it says where its traces are, or that
        ``--traces`` writes them), ValueError if it is not a readable trace (damaged, another
        kind of file, a CSV export, an array or its metadata missing or malformed)."""
        path = Path(path)
        if path.suffix.lower() == ".csv":
            raise ValueError(f"{path} is a CSV file (a Trace.to_csv export, or a campaign's "
                             "results.csv), which cannot be read back as a trace; load the "
                             ".npz trace")
        given, path = path, _npz_path(path)
        if not path.is_file():
            if given.is_file():  # README.md, metrics.json: not a trace, nor beside one
                raise ValueError(f"{given} is neither a run directory nor a .npz trace")
            if not given.exists() and given != path:  # "nope" was read as nope.npz
                raise FileNotFoundError(f"no trace at {given}: no such run directory, nor a "
                                        f"file {path}")
            raise FileNotFoundError(f"no trace file at {path}{_report_hint(given)}")
        if not zipfile.is_zipfile(path):  # numpy would take it for a pickle and say so
            raise ValueError(f"{path} is not a readable puma-ftc trace: not a .npz (zip) file")
        try:
            with np.load(path, allow_pickle=False) as z:
                missing = [k for k in ARRAYS if k not in z.files]
                if missing:
                    raise ValueError(f"missing {missing}")
                kw = {k: z[k] for k in ARRAYS}
                diag = {k[5:]: z[k] for k in z.files if k.startswith("diag/")}
                meta = json.loads(str(z["meta"])) if "meta" in z.files else {}
            if not isinstance(meta, dict):
                raise ValueError(f"its metadata is a {type(meta).__name__}, not a JSON object")
            return cls(**kw, diagnostics=diag, meta=meta)  # which checks the shapes
        except (ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:
            if isinstance(exc, FileNotFoundError):
                raise
            raise ValueError(f"{path} is not a readable puma-ftc trace: {exc}") from None

    def to_csv(self, path: str | Path) -> Path:
        """Write ``path`` (CSV, header line, no suffix added) with one row per sample:
        t, q1…qn, dq1…dqn, q_ref1…, dq_ref1…, u_cmd1…, u_applied1…, payload,
        fault1…faultn (fault_active as 0/1), ddq_ref1…ddq_refn, then each diagnostic
        (``eps_hat1``…, its values flattened in C order; its name alone for a diagnostic of
        shape (samples,); ``diagnostic.q1``… for one whose columns a signal's names
        already take), 10 significant digits; a header name with a comma or a quote is
        quoted as CSV; ValueError, nothing written, if two columns would have one name (a
        diagnostic ``a`` of 11 values beside one called ``a1``). Returns the path. An
        export for other tools, not a file format: it has no reader and leaves out the
        meta (:meth:`save` keeps everything)."""
        path = Path(path)
        cols, names = [self.t[:, None]], ["t"]
        for key in ("q", "dq", "q_ref", "dq_ref", "u_cmd", "u_applied"):
            cols.append(getattr(self, key))
            names += [f"{key}{i + 1}" for i in range(self.n)]
        cols.append(self.payload[:, None])
        names.append("payload")
        cols.append(self.fault_active.astype(float))
        names += [f"fault{i + 1}" for i in range(self.n)]
        cols.append(self.ddq_ref)  # after the columns the file had before it
        names += [f"ddq_ref{i + 1}" for i in range(self.n)]
        signals = set(names)
        for key, value in self.diagnostics.items():
            one = np.ndim(value) == 1  # one number a sample: the name alone
            value = np.asarray(value, dtype=float).reshape(self.t.size, -1)
            own = [key] if one else [f"{key}{i + 1}" for i in range(value.shape[1])]
            cols.append(value)
            names += [f"diagnostic.{c}" for c in own] if signals & set(own) else own
        repeated = sorted(n for n, count in Counter(names).items() if count > 1)
        if repeated:  # {"q1": ..., "diagnostic.q1": ...}, or "a" of 11 beside "a1"
            raise ValueError(f"the diagnostics' columns would repeat {repeated} in the CSV "
                             "header (a reader would take one for the other): rename one")
        table = np.hstack(cols)
        header = io.StringIO()
        csv.writer(header, lineterminator="").writerow(names)
        return write_atomically(path, lambda f: np.savetxt(
            f, table, delimiter=",", header=header.getvalue(), comments="", fmt="%.10g"))


def check_is_trace(trace, name: str = "trace") -> None:
    """TypeError, naming the argument ``name``, unless ``trace`` looks like a :class:`Trace`
    (has its ``t``, ``q`` and ``meta``): a path or None reached an attribute deep inside
    before ('str' object has no attribute 'meta')."""
    if not all(hasattr(trace, a) for a in ("t", "q", "meta")):
        path = " (a saved run: Trace.load(path))" if isinstance(trace, (str, Path)) else ""
        raise TypeError(f"{name} must be a Trace, got {type(trace).__name__}{path}")


def _check_shapes(arrays: dict, diagnostics: dict) -> None:
    """ValueError unless ``arrays`` (by name, :data:`ARRAYS`) have one row per sample of t,
    the joint arrays one column per joint and payload none, and each of ``diagnostics``
    one row per sample too."""
    rows = np.shape(arrays["t"])
    joints = {np.shape(arrays[k])[1:] for k in ARRAYS if k not in ("t", "payload")}
    if len(rows) != 1 or not rows[0] or np.shape(arrays["payload"]) != rows or \
            len(joints) != 1 or len(next(iter(joints))) != 1 or not next(iter(joints))[0] or \
            any(np.shape(arrays[k])[:1] != rows for k in ARRAYS):
        shapes = ", ".join(f"{k} {np.shape(arrays[k])}" for k in ARRAYS)
        raise ValueError(f"its arrays do not fit together (one row per sample of t, at least "
                         f"one, one column per joint): {shapes}")
    short = {k: np.shape(v) for k, v in diagnostics.items() if np.shape(v)[:1] != rows}
    if short:
        raise ValueError(f"its diagnostics need one row per sample of t {rows}: {short}")


def _json_value(x):
    """numpy scalars and arrays in ``meta`` as the Python numbers and lists they hold."""
    if isinstance(x, (np.generic, np.ndarray)):
        return x.tolist()
    raise TypeError(f"trace meta holds a {type(x).__name__}, which JSON cannot store: {x!r}")


def _report_hint(directory: Path) -> str:
    """For a ``compare`` report's directory: where its traces are, or how to write them;
    for another directory of traces (a report's ``traces``), which they are."""
    if not (directory / "table.md").is_file():
        here = sorted(p.name for p in directory.glob("*.npz")) if directory.is_dir() else []
        return f"; the traces in {directory}: {', '.join(here)}" if here else ""
    traces = sorted(p.name for p in (directory / "traces").glob("*.npz"))
    if traces:
        return (f"; {directory} is a compare report: play one of its traces, in "
                f"{directory / 'traces'}: {', '.join(traces)}")
    return (f"; {directory} is a compare report without traces: puma-ftc compare --traces "
            f"(or write_report(..., save_traces=True)) writes them, as "
            f"{directory}/traces/<controller>.npz")


def _npz_path(path) -> Path:
    """Where :meth:`Trace.save` writes and :meth:`Trace.load` reads ``path``: an existing
    directory's ``trace.npz``, else ``path`` with ``.npz`` appended unless it ends in it."""
    path = Path(path)
    if path.is_dir():
        return path / "trace.npz"
    return path if path.suffix.lower() == ".npz" else path.with_name(path.name + ".npz")
