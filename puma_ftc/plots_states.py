"""Figures of a controller's own states, from a run's diagnostics: AFT2BC's adaptive
states (ε̂ and ‖θ‖, Eqs. 26, 28) and any controller's diagnostics, in the units it declares
(matplotlib, Agg); re-exported by :mod:`puma_ftc.plots`, their documented home."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def has_adaptive_states(trace) -> bool:
    """Whether ``trace`` has AFT2BC's adaptive states for :func:`adaptive_states`: the
    diagnostics ``eps_hat`` and ``theta_norm``, each one column per joint (a controller of
    one's own may name a diagnostic ``eps_hat`` too)."""
    d, shape = trace.diagnostics, np.shape(trace.q)
    return all(key in d and np.shape(d[key]) == shape for key in ("eps_hat", "theta_norm"))


def adaptive_states(trace, title="Adaptive states"):
    """ε̂(t) (Eq. 28) and ‖θ‖ per joint (Eq. 26) of the AFT2BC-like run ``trace``, with its
    fault onsets, under ``title``; ValueError unless :func:`has_adaptive_states`."""
    d = trace.diagnostics
    if not has_adaptive_states(trace):
        raise ValueError(f"trace of {trace.meta.get('controller')!r} has no adaptive states "
                         f"(eps_hat and theta_norm per joint; diagnostics: "
                         f"{ {k: np.shape(v) for k, v in d.items()} })")
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8.0, 4.6))
    fig.suptitle(title)
    for j in range(trace.n):
        axes[0].plot(trace.t, d["eps_hat"][:, j], label=f"joint {j + 1}")
        axes[1].plot(trace.t, d["theta_norm"][:, j], label=f"joint {j + 1}")
    for ax in axes:
        _mark_onsets(ax, trace)
    axes[0].set_ylabel("ε̂ [N·m]")
    axes[1].set_ylabel("‖θ‖ [N·m]")
    axes[1].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return fig


#: At most this many diagnostics in :func:`diagnostics`, and columns in one of them.
MAX_DIAGNOSTICS, MAX_COLUMNS = 8, 12


def plotted_diagnostics(trace) -> list[str]:
    """The names of ``trace``'s diagnostics :func:`diagnostics` draws, in the trace's
    order: one value or a row of at most :data:`MAX_COLUMNS` per sample (not a matrix per
    sample), at most :data:`MAX_DIAGNOSTICS` of them."""
    rows = len(trace.t)
    names = [k for k, v in trace.diagnostics.items()
             if np.ndim(v) in (1, 2) and np.shape(v)[0] == rows
             and (np.ndim(v) == 1 or 1 <= np.shape(v)[1] <= MAX_COLUMNS)]
    return names[:MAX_DIAGNOSTICS]


def diagnostics(trace, title="Controller diagnostics"):
    """The diagnostics of the run ``trace`` of a controller of any kind (its sliding
    variables, adaptive gains, integrals, ...: :func:`plotted_diagnostics`), one panel each
    against time, a line per joint (or per column), with the fault onsets, under
    ``title``; those left out are named under the panels. Each panel is labelled by its
    name and the unit the controller declares for it (its ``diagnostic_units``, recorded
    in the trace's meta), or "[?]". ValueError if there is none to draw."""
    names = plotted_diagnostics(trace)
    if not names:
        raise ValueError(f"trace of {trace.meta.get('controller')!r} has no diagnostics to "
                         f"draw (one value or row per sample; it has "
                         f"{ {k: np.shape(v) for k, v in trace.diagnostics.items()} })")
    fig, axes = plt.subplots(len(names), 1, sharex=True, squeeze=False, layout="constrained",
                             figsize=(8.0, 1.2 + 1.7 * len(names)))
    fig.suptitle(title)
    units = trace.meta.get("diagnostic_units")
    units = units if isinstance(units, dict) else {}  # a hand-made meta: no units
    for ax, name in zip(axes[:, 0], names):
        values = np.asarray(trace.diagnostics[name], float).reshape(len(trace.t), -1)
        for j in range(values.shape[1]):
            label = f"joint {j + 1}" if values.shape[1] == trace.n else f"[{j}]"
            ax.plot(trace.t, values[:, j], label=label if values.shape[1] > 1 else None)
        _mark_onsets(ax, trace)
        ax.set_ylabel(f"{name} [{units.get(name, '?')}]")
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    axes[-1, 0].set_xlim(trace.t[0], trace.t[-1])  # NaN rows before the first: still from 0
    axes[-1, 0].set_xlabel("time [s]")
    left = [k for k in trace.diagnostics if k not in names]
    notes = [f"not drawn: {', '.join(left)} (matrices, over {MAX_COLUMNS} columns or past "
             f"the first {MAX_DIAGNOSTICS})"] if left else []
    if any(name not in units for name in names):
        notes.append("[?]: no unit declared (the controller's diagnostic_units)")
    if notes:
        axes[-1, 0].annotate("\n".join(notes), (0, 0), xycoords="figure fraction",
                             xytext=(4, 4), textcoords="offset points", fontsize=7)
    return fig


def _mark_onsets(ax, trace) -> None:
    """The fault onsets of ``trace`` (its meta's ``fault_onsets``) as dotted lines on
    ``ax``, the first labelled "fault onset"."""
    onsets = sorted({float(x) for x in trace.meta.get("fault_onsets", []) if np.isfinite(x)})
    for k, onset in enumerate(onsets):
        ax.axvline(onset, color="0.35", lw=0.9, ls=":", zorder=1,
                   label="fault onset" if k == 0 else None)


def controller_figure(trace, title_suffix: str = "") -> tuple[str, object] | None:
    """(file stem, figure) of the controller states of the run ``trace``:
    ``adaptive_states`` for an AFT2BC-like run (:func:`has_adaptive_states`), else
    ``diagnostics`` if it has some to draw (:func:`plotted_diagnostics`), else None; the
    title is "Adaptive states" or "Controller diagnostics" followed by ``title_suffix``."""
    if has_adaptive_states(trace):
        return "adaptive_states", adaptive_states(trace, f"Adaptive states{title_suffix}")
    if plotted_diagnostics(trace):
        return "diagnostics", diagnostics(trace, f"Controller diagnostics{title_suffix}")
    return None
