"""Performance indices on sampled signals (Section 5 of the paper).

For each joint i, with tracking error e_i(t) [rad] and control torque u_i(t) [N m]
sampled at times t_0 < t_1 < ... < t_{N-1} [s]::

    IAE  = int |e_i| dt        Eq. (53)   [rad s]
    ISE  = int e_i^2 dt        Eq. (54)   [rad^2 s]
    IATE = int t |e_i| dt      Eq. (55)   [rad s^2]
    ISV  = int u_i^2 dt        Eq. (56)   [N^2 m^2 s]

The integrals run over the sampled span [t_0, t_{N-1}] by the trapezoidal rule;
t is the absolute time, so IATE weights errors by the time since t = 0 s (not
since t_0). The paper prints the equations for joint 1; we apply them per joint.
"""

from __future__ import annotations

import numpy as np

from ._numbers import is_real
from .trace import check_is_trace

#: Window before the run's first fault [s] used for the default recovery band.
PRE_FAULT_WINDOW = 1.0
#: Floor of the default recovery band [rad].
MIN_BAND = 1e-3


def _trapezoid(t: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Trapezoidal integral of f (N, n) over t (N,), per column."""
    dt = np.diff(t)[:, None]
    return 0.5 * np.sum((f[1:] + f[:-1]) * dt, axis=0)


def _signals(t, e, u) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Checked copies: t (N,) strictly increasing, e and u (N, n), all finite."""
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"t must be a 1-D array of at least 2 times, got shape {t.shape}")
    if not np.all(np.isfinite(t)):
        raise ValueError("t must be finite")
    if np.any(np.diff(t) <= 0.0):
        k = int(np.argmax(np.diff(t) <= 0.0))
        raise ValueError(f"t must be strictly increasing; "
                         f"t[{k}] = {t[k]}, t[{k + 1}] = {t[k + 1]}")
    out = []
    for name, x in (("e", e), ("u", u)):
        x = np.asarray(x, dtype=float)
        if x.ndim == 1:
            x = x[:, None]
        if x.ndim != 2 or x.shape[0] != t.size:
            raise ValueError(f"{name} must have shape (len(t), n) = ({t.size}, n), "
                             f"got {x.shape}")
        if not np.all(np.isfinite(x)):
            raise ValueError(f"{name} must be finite")
        out.append(x)
    if out[0].shape != out[1].shape:
        raise ValueError(f"e and u must have the same shape, "
                         f"got {out[0].shape} and {out[1].shape}")
    return t, out[0], out[1]


def _per_joint(name: str, value, n: int) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.ndim != 1 or arr.size not in (1, n):
        raise ValueError(f"{name} must be a scalar or have n = {n} entries, got shape {arr.shape}")
    return np.broadcast_to(arr, (n,)).copy()


def _joint_record(t, abs_e, onset):
    """(t, abs_e, onset) of one joint checked as :func:`default_band` and
    :func:`recovery_time` take them: ValueError unless t is 1-D, strictly increasing and
    finite, abs_e as long and finite and >= 0 (|e|, not e), and onset a number."""
    t, abs_e = np.asarray(t, dtype=float), np.asarray(abs_e, dtype=float)
    if t.ndim != 1 or np.any(np.diff(t) <= 0) or not np.isfinite(t).all():
        raise ValueError(f"t must be a 1-D, finite, strictly increasing array of times, got "
                         f"shape {t.shape}")
    if abs_e.shape != t.shape:
        raise ValueError(f"abs_e must be one joint's |e| at the {t.size} times, got shape "
                         f"{abs_e.shape}")
    if not np.isfinite(abs_e).all() or np.any(abs_e < 0):
        raise ValueError("abs_e must be |e|: finite and >= 0 (take np.abs of the error)")
    if not is_real(onset) or np.isnan(onset):
        raise ValueError(f"onset must be a number of seconds, got {onset!r}")
    return t, abs_e, float(onset)


def default_band(t: np.ndarray, abs_e: np.ndarray, onset: float) -> float:
    """Recovery band for one joint [rad]: twice the largest |e| over the last
    :data:`PRE_FAULT_WINDOW` s before ``onset``, and at least :data:`MIN_BAND`.

    Each run gets the band of its own pre-fault error, so two controllers' recovery times
    are in bands of different widths; and for a fault within a second of the start the
    window holds the start-up transient (a band of 0.6 rad for Test 1's initial error, in
    which recovery is 0 s), and for a fault at the first sample it is empty (the 1 mrad
    floor). Give ``band`` to :func:`indices` (or ``metrics.of_trace``, ``compare.table``)
    for one band. :func:`indices` passes, for every joint, the run's first onset on any
    joint: the joints are coupled, and after one joint's fault another's error already
    carries it (Test 2's joint 3, whose fault starts 1 s after the others'; a saturated
    arm that had already fallen gave joint 3 a band of 5.7 rad and a recovery of 0 s). So a
    fault at the first sample on one joint gives every joint the 1 mrad floor.

    Parameters
    ----------
    t : array (N,)
        Sample times [s].
    abs_e : array (N,)
        |e| of the joint [rad].
    onset : float
        Fault onset [s] (of a run with several: the first).

    ValueError unless ``t`` is 1-D, finite and strictly increasing, ``abs_e`` as long, finite
    and >= 0 (|e|: a signed e would pass as "inside the band"), and ``onset`` a number.
    """
    return _default_band(*_joint_record(t, abs_e, onset))


def _default_band(t, abs_e, onset) -> float:
    """:func:`default_band` of inputs already checked (as :func:`indices` has them)."""
    window = (t >= onset - PRE_FAULT_WINDOW) & (t < onset)
    pre = float(np.max(abs_e[window])) if np.any(window) else 0.0
    return max(2.0 * pre, MIN_BAND)


def recovery_time(t: np.ndarray, abs_e: np.ndarray, onset: float, band: float) -> float:
    """Time [s] from ``onset`` until |e| enters the band |e| <= ``band`` for good.

    Resolved to the samples: if some sample t_k >= onset lies outside the band, it is
    t_j - onset for the sample t_j after the last such one (np.inf if that is the last
    sample of the record); 0 if |e| never leaves the band at or after the onset (even for
    an onset between two samples); NaN if no sample lies at or after the onset (no fault
    acted in the record). "For good" can only mean "until the end of the record".
    ValueError for a ``band`` that is NaN or negative (where a sample follows the onset),
    and for ``t``, ``abs_e`` or ``onset`` as :func:`default_band` refuses them.

    Parameters
    ----------
    t : array (N,)
        Sample times [s].
    abs_e : array (N,)
        |e| of the joint [rad].
    onset : float
        Fault onset [s].
    band : float
        Half-width of the band [rad].
    """
    t, abs_e, onset = _joint_record(t, abs_e, onset)
    # (a NaN band compared False everywhere: always "in the band")
    if (t >= onset).any() and not (is_real(band) and band >= 0):
        raise ValueError(f"band must be a non-negative number of radians, got {band!r}")
    return _recovery_time(t, abs_e, onset, band)


def _recovery_time(t, abs_e, onset, band) -> float:
    """:func:`recovery_time` of inputs already checked (as :func:`indices` has them)."""
    after = t >= onset
    if not after.any():
        return np.nan
    outside = np.flatnonzero(after & (abs_e > band))
    if outside.size == 0:
        return 0.0
    last = outside[-1]
    if last == t.size - 1:
        return np.inf
    return float(t[last + 1] - onset)


def _fault_indices(t, abs_e, fault_onset, band) -> dict[str, np.ndarray]:
    n = abs_e.shape[1]
    onset = _per_joint("fault_onset", fault_onset, n)
    finite = np.isfinite(onset)
    if np.any(np.isnan(onset) | (onset == -np.inf)) or \
            np.any(finite & ((onset < t[0]) | (onset >= t[-1]))):
        raise ValueError(f"fault_onset {onset} must lie in the record [{t[0]}, {t[-1]}) s "
                         "(np.inf for a joint without fault)")
    if band is None:  # the window before the run's first fault, on every joint
        first = onset[finite].min() if finite.any() else np.inf
        bands = np.array([_default_band(t, abs_e[:, j], first) if finite[j] else np.nan
                          for j in range(n)])
    else:  # checked where it is used: a joint without fault has none (NaN, as returned)
        bands = _per_joint("band", band, n)
        if not np.all(np.isfinite(bands[finite]) & (bands[finite] > 0.0)):
            raise ValueError(f"band must be finite and > 0 rad on the faulty joints, got {bands}")
    peak = np.full(n, np.nan)
    recovery = np.full(n, np.nan)
    iae_after = np.full(n, np.nan)
    for j in np.flatnonzero(finite):
        after = t >= onset[j]
        peak[j] = np.max(abs_e[after, j])
        recovery[j] = _recovery_time(t, abs_e[:, j], onset[j], bands[j])
        iae_after[j] = _trapezoid(t[after], abs_e[after, j:j + 1])[0] if after.sum() > 1 else 0.0
    return {"post_fault_peak": peak, "recovery_time": recovery, "IAE_after_fault": iae_after,
            "band": bands}


UNITS = {"IAE": "rad·s", "IAE_after_fault": "rad·s", "ISE": "rad²·s", "IATE": "rad·s²",
         "ISV": "N²·m²·s", "post_fault_peak": "rad", "recovery_time": "s", "max_abs_u": "N·m",
         "chattering": "N·m", "band": "rad"}
"""The unit of each index of :func:`indices`."""

LEGEND = ("ISV, max_abs_u and chattering are of the commanded torque (the controller's "
          "output, before saturation and the fault); chattering is its total variation, "
          "the sum of |u(k+1) - u(k)| over the samples. recovery_time: from the fault's onset "
          "until |e| stays inside band for good (inf: not by the end; 0: it never left the "
          "band); band: twice the largest "
          "|e| over the last second before the run's first fault onset, at least 1 mrad, "
          "unless given (a fault within a second of the start has the start-up transient in "
          "that window). -: none (a joint without a fault has no index of the fault; nan in "
          "the files).")
"""One paragraph explaining the indices of :func:`of_trace` that are not self-evident."""


def indices(t, e, u, fault_onset=None, band=None) -> dict[str, np.ndarray]:
    """Performance indices per joint, each an array of shape (n,).

    Always: ``IAE`` (Eq. (53)), ``ISE`` (Eq. (54)), ``IATE`` (Eq. (55)), ``ISV``
    (Eq. (56)), ``max_abs_u`` = max |u| [N m], and ``chattering`` = the total
    variation sum_k |u[k+1] - u[k]| [N m] (grows with the sample rate for a
    noisy torque, so compare runs at the same rate).

    With ``fault_onset``: ``post_fault_peak`` = max |e| for t >= onset [rad],
    ``recovery_time`` [s] (see :func:`recovery_time`), ``IAE_after_fault`` = the IAE
    over the samples t >= onset [rad s] (the fault-tolerance share of the IAE: for a fault
    after the start-up, the initial-error transient is excluded) and the ``band`` [rad]
    used. Joints whose
    onset is np.inf get NaN for the first three, and for ``band`` unless it was given.

    Parameters
    ----------
    t : array (N,)
        Strictly increasing sample times [s], N >= 2.
    e : array (N, n)
        Tracking error q_d - q [rad] (a 1-D array is one joint).
    u : array (N, n)
        Torque [N m], commanded or applied (the caller chooses), same shape as e.
    fault_onset : float or array (n,), optional
        Fault onset(s) [s] inside [t[0], t[-1]); np.inf for a healthy joint.
    band : float or array (n,), optional
        Recovery band [rad], > 0. Default per joint: :func:`default_band`, i.e.
        2 x max |e| over the last second before the first finite onset (of any joint),
        floored at 1e-3 rad.
    """
    t, e, u = _signals(t, e, u)
    abs_e = np.abs(e)
    out = {
        "IAE": _trapezoid(t, abs_e),
        "ISE": _trapezoid(t, e**2),
        "IATE": _trapezoid(t, t[:, None] * abs_e),
        "ISV": _trapezoid(t, u**2),
        "max_abs_u": np.max(np.abs(u), axis=0),
        "chattering": np.sum(np.abs(np.diff(u, axis=0)), axis=0),
    }
    if fault_onset is not None:
        out.update(_fault_indices(t, abs_e, fault_onset, band))
    elif band is not None:
        raise ValueError("band is only used together with fault_onset")
    return out


def format_table(metrics: dict, names=None, fmt: str = "{:.4g}", units=None) -> str:
    """A Markdown table of ``metrics``: one row per index, one column per joint.

    Parameters
    ----------
    metrics : dict[str, array (n,)]
        For example the result of :func:`indices`; rows keep the dict's order.
    names : sequence of str, optional
        Column headers, default "joint 1" ... "joint n".
    fmt : str
        Format of each number, default ``"{:.4g}"``.
    units : dict[str, str], optional
        Units by index, shown as "IAE [rad·s]" (e.g. :data:`UNITS`); indices without one
        keep their bare name.

    NaN (an index a joint does not have: the post-fault ones without a fault) is shown as
    "-", as in :func:`puma_ftc.compare.markdown`.
    """
    if not metrics:
        raise ValueError("metrics is empty")
    rows = {k: np.atleast_1d(np.asarray(v, dtype=float)) for k, v in metrics.items()}
    sizes = {k: v.shape for k, v in rows.items()}
    if any(v.ndim != 1 for v in rows.values()) or len(set(sizes.values())) != 1:
        raise ValueError(f"every metric must be a 1-D array of the same length, got {sizes}")
    n = next(iter(rows.values())).size
    if isinstance(names, str):  # "abc" would name three columns a, b, c
        raise ValueError(f"names must be a sequence of column names, got the string {names!r}")
    names = [f"joint {j + 1}" for j in range(n)] if names is None else [str(s) for s in names]
    if len(names) != n:
        raise ValueError(f"{len(names)} column names for {n} joints")
    lines = ["| index | " + " | ".join(names) + " |",
             "|---|" + "---:|" * n]
    for key, values in rows.items():
        label = f"{key} [{units[key]}]" if units and key in units else key
        cells = ("-" if np.isnan(v) else fmt.format(v) for v in values)  # as compare's
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def of_trace(trace, band=None) -> dict[str, np.ndarray]:
    """:func:`indices` of a simulated run: e = q_d − q, u = the commanded torque (the
    controller's output, Eq. (56)), fault onsets per joint from ``trace.meta``. Of a run
    cut short by a divergence (``trace.meta["diverged"]``), a fault due at or after its last
    sample never acted in it: that joint's indices of the fault are NaN, as a healthy
    joint's (they raised, and ``run --out`` wrote nothing of a run that diverged before its
    fault). TypeError for a ``trace`` that is not one (a path: ``Trace.load(path)``).

    Parameters
    ----------
    trace : puma_ftc.trace.Trace
        The run.
    band : float or array (n,), optional
        Recovery band [rad], as for :func:`indices`; ignored when the trace has no
        finite fault onset.
    """
    check_is_trace(trace)
    onsets = np.asarray(trace.meta.get("fault_onsets", []), dtype=float)
    faulty = onsets.size > 0 and bool(np.any(np.isfinite(onsets)))
    if faulty and isinstance(trace.meta.get("diverged"), dict) and trace.t.size:
        onsets = np.where(onsets >= trace.t[-1], np.inf, onsets)
    return indices(trace.t, trace.error, trace.u_cmd,
                   fault_onset=onsets if faulty else None, band=band if faulty else None)


def to_jsonable(metrics: dict) -> dict[str, list]:
    """Metrics as plain lists for strict JSON. Non-finite numbers are the strings ``"inf"``
    (for example never recovered), ``"-inf"`` and ``"nan"`` (for example no fault on this
    joint), which ``float()`` and ``np.asarray(values, dtype=float)`` read back.

    Parameters
    ----------
    metrics : dict[str, array (n,)]
        For example the result of :func:`indices`; scalars become one-element lists.
    """
    return {k: [float(x) if np.isfinite(x) else str(float(x)) for x in np.atleast_1d(v)]
            for k, v in metrics.items()}
