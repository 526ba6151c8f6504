"""The indices of :func:`puma_ftc.metrics.indices`, accumulated chunk by chunk over a batch.

A batch of B runs of N samples does not keep its error and torque histories (B·N·n
numbers each); it hands them to :class:`StreamingIndices` in chunks of samples
(axes: sample, run, joint) and gets at the end, per run, the dictionary that
``metrics.of_trace`` would return for the full trace: the same integrals, the IAE after
the fault included (trapezoidal rule on t_k = k / rate, summed chunk by chunk, so they differ
from the one-shot sums only by rounding) and the same maxima, post-fault peak, default
band and recovery time (exact: the band's window, before the run's first onset, is
complete before the first sample at or after any joint's onset).
"""

from __future__ import annotations

import numpy as np

from .metrics import MIN_BAND, PRE_FAULT_WINDOW
from .simulate import sample_times

INTEGRALS = ("IAE", "ISE", "IATE", "ISV")
FAULT_KEYS = ("post_fault_peak", "recovery_time", "IAE_after_fault", "band")


class StreamingIndices:
    """Indices of B runs of ``rows`` samples each, sampled at ``rate`` [Hz], fed with
    :meth:`update`.

    ``onsets`` (B, n): per-run, per-joint fault onset [s] (np.inf: healthy joint);
    ``faulty`` (B,) bool: whether the run reports the fault indices (``of_trace`` does
    when its fault has any finite onset). ValueError for an onset outside the record
    [0, t_last) other than np.inf, as :func:`metrics.indices` refuses it.
    """

    def __init__(self, rate: float, rows: int, onsets: np.ndarray, faulty: np.ndarray):
        self.rate, self.rows = rate, rows
        self.onsets = np.asarray(onsets, float)
        end = sample_times(rows - 1, rate)
        bad = ~((self.onsets == np.inf) | ((self.onsets >= 0.0) & (self.onsets < end)))
        if bad.any():
            raise ValueError(f"fault onsets {self.onsets[bad]} must lie in the record "
                             f"[0, {end}) s (np.inf for a joint without fault)")
        self.faulty = np.asarray(faulty, bool)
        shape = self.onsets.shape
        self._sums = {k: np.zeros(shape) for k in INTEGRALS}
        self._max_u = np.zeros(shape)
        self._chatter = np.zeros(shape)
        self._track_fault = bool(np.isfinite(self.onsets).any())
        self._pre = np.zeros(shape)
        # the default band's window ends at each run's first onset, on every joint
        self._first = self.onsets.min(axis=-1, keepdims=True) if shape[-1] else self.onsets
        self._peak = np.full(shape, -np.inf)
        self._last_out = np.full(shape, -1, dtype=np.int64)
        self._iae_after = np.zeros(shape)  # twice the trapezoid sum over t_k >= onset
        self._prev = None  # (t, integrands, u) of the last sample seen

    def update(self, k0: int, e: np.ndarray, u: np.ndarray) -> None:
        """Samples k0 … k0 + C − 1: tracking error ``e`` and torque ``u``, (C, B, n)."""
        k = np.arange(k0, k0 + e.shape[0])
        t = sample_times(k, self.rate)
        abs_e = np.abs(e)
        f = {"IAE": abs_e, "ISE": e * e, "IATE": t[:, None, None] * abs_e, "ISV": u * u}
        w = np.diff(t)[:, None, None]
        for key, fk in f.items():
            self._sums[key] += np.add.reduce((fk[1:] + fk[:-1]) * w, axis=0)
        np.maximum(self._max_u, np.abs(u).max(axis=0), out=self._max_u)
        self._chatter += np.abs(np.diff(u, axis=0)).sum(axis=0)
        if self._prev is not None:  # the trapezoid between the last chunk and this one
            t_prev, f_prev, u_prev = self._prev
            for key, fk in f.items():
                self._sums[key] += (fk[0] + f_prev[key]) * (t[0] - t_prev)
            self._chatter += np.abs(u[0] - u_prev)
        if self._track_fault:
            self._fault_update(k, t[:, None, None], abs_e)
            if self._prev is not None:
                t_prev, f_prev, _ = self._prev
                self._iae_after += np.where(t_prev >= self.onsets,
                                            (abs_e[0] + f_prev["IAE"]) * (t[0] - t_prev), 0.0)
        self._prev = (t[-1], {key: fk[-1].copy() for key, fk in f.items()}, u[-1].copy())

    def _fault_update(self, k, t, abs_e):
        onset, first = self.onsets, self._first
        window = (t >= first - PRE_FAULT_WINDOW) & (t < first)
        if window.any():
            np.maximum(self._pre, np.where(window, abs_e, 0.0).max(axis=0), out=self._pre)
        after = t >= onset
        if after.any():
            np.maximum(self._peak, np.where(after, abs_e, -np.inf).max(axis=0), out=self._peak)
            pairs = np.where(after[:-1], (abs_e[1:] + abs_e[:-1]) * np.diff(t, axis=0), 0.0)
            self._iae_after += np.add.reduce(pairs, axis=0)
            band = np.maximum(2.0 * self._pre, MIN_BAND)
            outside = after & (abs_e > band)
            last = np.where(outside, k[:, None, None], -1).max(axis=0)
            np.maximum(self._last_out, last, out=self._last_out)

    def result(self, b: int) -> dict[str, np.ndarray]:
        """The indices of run ``b`` (arrays of shape (n,)), as ``metrics.of_trace``."""
        out = {key: 0.5 * self._sums[key][b] for key in INTEGRALS}
        out["max_abs_u"] = self._max_u[b].copy()
        out["chattering"] = self._chatter[b].copy()
        if self.faulty[b]:
            onset = self.onsets[b]
            finite = np.isfinite(onset)
            last = self._last_out[b]
            t_after = sample_times(last + 1, self.rate)
            recovery = np.where(last < 0, 0.0,
                                np.where(last == self.rows - 1, np.inf, t_after - onset))
            out["post_fault_peak"] = np.where(finite, self._peak[b], np.nan)
            out["recovery_time"] = np.where(finite, recovery, np.nan)
            out["IAE_after_fault"] = np.where(finite, 0.5 * self._iae_after[b], np.nan)
            out["band"] = np.where(finite, np.maximum(2.0 * self._pre[b], MIN_BAND), np.nan)
        return out
