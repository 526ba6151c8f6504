"""Figures of runs, in the paper's order (Figs. 3-11), with matplotlib (Agg, files only).

Every function takes traces (``{label: Trace}`` for comparisons), draws one figure, and
returns it; :func:`save` writes it as PNG. Angles are shown in degrees, torques in N·m,
time in s.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def _joint_axes(n, title, figsize=(8.0, 2.2)):
    fig, axes = plt.subplots(n, 1, sharex=True, figsize=(figsize[0], figsize[1] * n),
                             squeeze=False)
    axes = axes[:, 0]
    fig.suptitle(title)
    axes[-1].set_xlabel("time [s]")
    return fig, axes


def _mark_faults(ax, trace, j):
    onsets = np.asarray(trace.meta.get("fault_onsets", []), dtype=float)
    if onsets.size > j and np.isfinite(onsets[j]):
        ax.axvline(onsets[j], color="red", lw=0.8, ls=":", label="fault onset")


def payload(trace, title="Payload variation"):
    """Payload m0(t) [kg] of the run ``trace`` (a :class:`puma_ftc.trace.Trace`) against
    time, under ``title`` (Figs. 3 and 7)."""
    fig, ax = plt.subplots(figsize=(8.0, 2.6))
    ax.plot(trace.t, trace.payload, color="k")
    ax.set(xlabel="time [s]", ylabel="payload m0 [kg]", title=title)
    ax.grid(alpha=0.3)
    return fig


def tracking(traces: dict, title="Joint angle tracking"):
    """Reference and measured joint angles [deg], one panel per joint (Figs. 4 and 8).

    ``traces``: ``{label: Trace}``, one line per run; the reference and the fault onsets
    are drawn from the first. ``title``: the figure title.
    """
    first = next(iter(traces.values()))
    fig, axes = _joint_axes(first.n, title)
    for j, ax in enumerate(axes):
        ax.plot(first.t, np.degrees(first.q_ref[:, j]), "k--", lw=1.2, label="reference")
        for label, tr in traces.items():
            ax.plot(tr.t, np.degrees(tr.q[:, j]), lw=1.0, label=label)
        _mark_faults(ax, first, j)
        ax.set_ylabel(f"q{j + 1} [deg]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=4, loc="best")
    return fig


def errors(traces: dict, title="Joint angle tracking errors"):
    """Tracking errors e1 = q_d − q [deg], one panel per joint (Figs. 5 and 9).

    ``traces``: ``{label: Trace}``, one line per run; fault onsets from the first.
    ``title``: the figure title.
    """
    first = next(iter(traces.values()))
    fig, axes = _joint_axes(first.n, title)
    for j, ax in enumerate(axes):
        for label, tr in traces.items():
            ax.plot(tr.t, np.degrees(tr.error[:, j]), lw=1.0, label=label)
        _mark_faults(ax, first, j)
        ax.set_ylabel(f"e{j + 1} [deg]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=4, loc="best")
    return fig


def torques(trace, title="Control input"):
    """Commanded u and applied u_f torque [N·m] per joint of the run ``trace``, under
    ``title`` (Figs. 6 and 10)."""
    fig, axes = _joint_axes(trace.n, title)
    for j, ax in enumerate(axes):
        ax.plot(trace.t, trace.u_cmd[:, j], lw=1.0, label="commanded u")
        ax.plot(trace.t, trace.u_applied[:, j], lw=0.8, alpha=0.7, label="applied u_f")
        _mark_faults(ax, trace, j)
        ax.set_ylabel(f"u{j + 1} [N m]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="best")
    return fig


def adaptive_states(trace, title="Adaptive states"):
    """ε̂(t) (Eq. 28) and ‖θ‖ per joint (Eq. 26) of the AFT2BC-like run ``trace``, under
    ``title``; ValueError if its diagnostics have no ``eps_hat``."""
    d = trace.diagnostics
    if "eps_hat" not in d:
        raise ValueError(f"trace of {trace.meta.get('controller')!r} has no adaptive states "
                         f"(diagnostics: {sorted(d)})")
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8.0, 4.6))
    fig.suptitle(title)
    for j in range(trace.n):
        axes[0].plot(trace.t, d["eps_hat"][:, j], label=f"joint {j + 1}")
        axes[1].plot(trace.t, d["theta_norm"][:, j], label=f"joint {j + 1}")
    axes[0].set_ylabel("eps_hat [N m]")
    axes[1].set_ylabel("|theta| [N m]")
    axes[1].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return fig


def index_histogram(table: dict, indices=("IAE", "ISE", "IATE", "ISV"),
                    title="Performance indices"):
    """Bar chart per index, joints side by side, one bar group per controller (Fig. 11).

    ``table[controller][index]`` is a per-joint array (as from :func:`metrics.indices`);
    ``indices``: the index names drawn (up to four), one log-scale panel each; ``title``:
    the figure title.
    """
    names = list(table)
    n = len(np.atleast_1d(table[names[0]][indices[0]]))
    fig, axes = plt.subplots(2, 2, figsize=(10.0, 6.5))
    fig.suptitle(title)
    width = 0.8 / len(names)
    units = {"IAE": "rad s", "ISE": "rad² s", "IATE": "rad s²", "ISV": "N² m² s"}
    for ax, key in zip(axes.ravel(), indices):
        for i, name in enumerate(names):
            ax.bar(np.arange(n) + i * width, np.atleast_1d(table[name][key]), width, label=name)
        ax.set_xticks(np.arange(n) + 0.4 - width / 2, [f"joint {j + 1}" for j in range(n)])
        ax.set_yscale("log")
        ax.set_title(f"{key} [{units.get(key, '')}]")
        ax.grid(alpha=0.3, axis="y")
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    return fig


def save(fig, path: str | Path, dpi: int = 110) -> Path:
    """Write ``fig`` to ``path`` (the format from its suffix: .png, .pdf, .svg, ...) at
    ``dpi`` dots per inch (creating its folder), close it, and return ``path`` as a
    :class:`~pathlib.Path`."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return path


def run_figures(trace, out_dir: str | Path, prefix: str = "") -> list[Path]:
    """The figures of one run ``trace`` saved as ``out_dir/{prefix}{figure}.png`` with
    figure = payload, tracking, errors, torques and, for a trace with ε̂ (AFT2BC),
    adaptive; returns the paths written."""
    out = Path(out_dir)
    label = trace.meta.get("controller", "run")
    figs = {"payload": payload(trace), "tracking": tracking({label: trace}),
            "errors": errors({label: trace}), "torques": torques(trace)}
    if "eps_hat" in trace.diagnostics:
        figs["adaptive"] = adaptive_states(trace)
    return [save(fig, out / f"{prefix}{name}.png") for name, fig in figs.items()]
