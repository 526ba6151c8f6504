"""What a run records beside its sampled arrays: the trace's metadata (:func:`run_meta`:
what ran, on what, under which settings, each scenario part described by :func:`describe`)
and the controller's diagnostics of every sample (:class:`DiagnosticsRecord`), for
:func:`puma_ftc.simulate.simulate` and each run of :func:`puma_ftc.batch.simulate_batch`
alike."""

from __future__ import annotations

import dataclasses
import hashlib
from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from ._numbers import real_array

if TYPE_CHECKING:
    from .simulate import SimOptions

_IN_FULL = 64
"""Arrays of up to this many numbers are described in full; longer ones (a waypoint table
of one's own) by shape and digest, so the meta of every trace stays small."""
_TEXT_BUDGET = 2000  # characters of one part's description, beyond which it is digested


def run_meta(plant, controller_name: str, scenario, options, duration, onsets,
             units=None) -> dict:
    """The trace metadata of one run (:func:`puma_ftc.simulate.simulate`, and each of a
    batch) of the controller named ``controller_name`` on ``plant`` through ``scenario``
    under ``options`` for ``duration`` s, its fault's per-joint ``onsets`` [s]: the names of the
    scenario, controller, plant and robot (the plant's ``robot``, or its ``robot_name``;
    None if it has neither), what the plant's ``meta()`` adds (the closed form's errata and
    parameters), the scenario's reference, payload and fault by :func:`describe` (a
    scenario changed by ``replace`` keeps its name), the run's settings and measurement;
    and ``diagnostic_units``, the ``units`` of its recorded diagnostics (those the
    controller declares, :attr:`puma_ftc.controllers.Controller.diagnostic_units`, checked
    by :func:`diagnostic_units` before the run: :meth:`DiagnosticsRecord.recorded_units`),
    if there are any."""
    robot = getattr(plant, "robot", None)
    name = robot.name if robot is not None else getattr(plant, "robot_name", None)
    return {"scenario": scenario.name, "controller": controller_name, "plant": plant.name,
            "robot": name,
            **({"robot_load": robot.load_args()} if hasattr(robot, "load_args") else {}),
            **(plant.meta() if callable(getattr(plant, "meta", None)) else {}),
            **{part: describe(getattr(scenario, part)) for part in ("reference", "payload", "fault")},
            "rate": options.rate, "substeps": options.substeps, "duration": duration,
            "seed": options.seed, "fault_onsets": [float(x) for x in onsets],
            **measurement_meta(options, plant.nv),
            **({"diagnostic_units": dict(units)} if units else {})}


def diagnostic_units(units) -> dict:
    """``units`` (a controller's ``diagnostic_units``: a mapping, or None for none) as a
    dict {name: unit} of strings; ValueError for anything else, naming what it got."""
    if units is None:
        return {}
    if not isinstance(units, Mapping) or not all(
            isinstance(k, str) and isinstance(v, str) for k, v in units.items()):
        raise ValueError(f"a controller's diagnostic_units must be a dict of strings "
                         f"{{diagnostic name: unit}}, got {units!r}")
    return dict(units)


def describe(part) -> str:
    """A scenario part as a trace records it: a dataclass (the built-in references,
    payloads and faults) as ``Name(field=value, ...)`` with every parameter (numeric arrays
    and sequences of up to 64 numbers as lists, longer ones as
    ``array(shape=..., sha256=...)`` of their values, floats as repr gives them, other
    sequences and object arrays element by element), else its class name (a repr of another
    object may hold its address, which would make two equal runs differ); fields of other
    types by their class name. A description longer than 2000 characters is given as
    ``Name(<N characters>, sha256=...)`` of it, so equal parts still read alike and
    different ones differ."""
    text = _part_text(part)
    if len(text) <= _TEXT_BUDGET:
        return text
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    return f"{type(part).__qualname__}(<{len(text)} characters>, sha256={digest})"


def _part_text(part) -> str:
    if not dataclasses.is_dataclass(part) or isinstance(part, type):
        return type(part).__qualname__
    fields = ", ".join(f"{f.name}={_value_text(getattr(part, f.name))}"
                       for f in dataclasses.fields(part) if f.repr)
    return f"{type(part).__qualname__}({fields})"


def _value_text(v) -> str:
    numeric = real_array(v) if isinstance(v, (np.ndarray, tuple, list)) else None
    if numeric is not None and numeric.size > _IN_FULL:
        digest = hashlib.sha256(np.ascontiguousarray(numeric).tobytes()).hexdigest()[:16]
        return f"array(shape={numeric.shape}, sha256={digest})"
    if isinstance(v, np.ndarray):
        return _value_text(v.tolist()) if numeric is None else repr(v.tolist())
    if isinstance(v, (tuple, list)):
        inner = ", ".join(_value_text(x) for x in v)
        return f"({inner}{',' if len(v) == 1 else ''})" if isinstance(v, tuple) else f"[{inner}]"
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return _part_text(v)
    if isinstance(v, (bool, int, float, str, type(None), np.number, np.bool_)):
        return repr(v.item() if isinstance(v, (np.number, np.bool_)) else v)
    return type(v).__qualname__  # a callable, say: no address


def measurement_meta(options: SimOptions, n: int) -> dict:
    """The trace metadata of ``options`` that change what the plant got or the controller
    saw, for ``n`` joints: the noise σ's and the actuator saturation (per joint, N·m;
    None: off)."""
    limit = options.torque_limit
    return {"noise_q": np.asarray(options.noise_q, float).tolist(),
            "noise_dq": np.asarray(options.noise_dq, float).tolist(),
            "torque_limit": None if limit is None else
            np.broadcast_to(np.asarray(limit, float), (n,)).tolist()}


class DiagnosticsRecord:
    """The controller's ``diagnostics()`` of every sample of a run (or of a batch, whose
    diagnostics have a leading axis of runs): ``arrays[key]`` of shape (rows,) + the
    shape of the first sample's, NaN in the rows before the first sample that had any;
    None until then. :meth:`record` refuses, naming the sample, a non-dict, changed keys or
    shapes, and values that are not real numbers; with ``batch`` = B, values without a
    leading axis of B runs (a run's trace takes its row of that axis). ``units``: the
    controller's checked ``diagnostic_units``, of which :meth:`recorded_units` keeps those
    of the diagnostics the run returned."""

    def __init__(self, rows: int, batch: int | None = None, units=None):
        self.rows, self.batch, self.arrays = rows, batch, None
        self.units = dict(units or {})

    def recorded_units(self) -> dict:
        """The units of the diagnostics recorded: a name the controller declares a unit for
        but does not return (a typo, or a subclass's diagnostics of its own) is left out of
        the trace's meta, and the figure reads "[?]" for what has none."""
        return {k: v for k, v in self.units.items() if k in (self.arrays or {})}

    def record(self, k: int, diag) -> None:
        """Row ``k`` of what ``diagnostics()`` returned, ``diag``."""
        if self.arrays is None and (diag is None or isinstance(diag, dict) and not diag):
            return  # none yet (an array's truth value would raise numpy's ambiguity error)
        if not isinstance(diag, dict):
            raise TypeError(f"controller diagnostics() must return a dict of arrays, got "
                            f"{type(diag).__name__} at sample {k}")
        if self.arrays is None:  # rows before the first diagnostics stay NaN
            flat = [key for key, val in diag.items() if self.batch is not None
                    and np.shape(val)[:1] != (self.batch,)]
            if flat:  # a trace would take the wrong numbers, or fail after the run
                raise ValueError(f"controller diagnostic(s) {flat} in a batch of {self.batch} "
                                 f"runs have shape {[np.shape(diag[key]) for key in flat]}: "
                                 f"give each a leading axis of the {self.batch} runs")
            self.arrays = {key: np.full((self.rows,) + np.shape(val), np.nan)
                           for key, val in diag.items()}
            self._rows = {key: (row, row.shape[1:]) for key, row in self.arrays.items()}
        if diag.keys() != self.arrays.keys():
            raise ValueError(f"controller diagnostics changed keys at sample {k}: "
                             f"{sorted(diag)}, first {sorted(self.arrays)}")
        for key, val in diag.items():
            row, shape = self._rows[key]
            a = val if type(val) is np.ndarray else np.asarray(val)
            if a.shape != shape:
                raise ValueError(f"controller diagnostic {key!r} changed shape at sample "
                                 f"{k}: {a.shape}, first {shape}")
            if a.dtype.kind not in "biuf":  # None would be stored as NaN
                raise ValueError(f"controller diagnostic {key!r} must be real numbers, got "
                                 f"{val!r} at sample {k}")
            row[k] = a
