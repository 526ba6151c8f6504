"""Figures of a campaign table (matplotlib, Agg, PNG into the out dir).

``sweep_<metric>.png``: one heat map per controller of the metric summed over the joints
(for recovery_time: the slowest joint), over two swept parameters (the spec's ``[plot]
x``/``y``, default the first two swept grid axes); each cell is the median over every other
parameter and draw; diverged runs are left out and counted in the cell, runs that never
recover are kept (as infinitely slow) and counted. ``recovery_time.png``: a box plot per
controller of the slowest joint's recovery time over the runs that recover, with how many
of its faulty runs did (the others never recovered or diverged; runs without a fault are
counted apart). Runs on several robots (the ``robot`` parameter) get a heat map and a box
per controller and robot, unless the robot is a heat map's axis. Titles start with the
campaign's name; axes and colour bars carry units.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .campaign_spec import PARAMS, plot_axes  # noqa: E402
from .metrics import UNITS  # noqa: E402
from .plots import save as _save  # noqa: E402  (whole or not at all)


def _unit_of(param):
    """``param`` with its unit, from the "[...]" of its doc (``"fault.onset [s]"``), or
    "×" for the scale factors."""
    doc = PARAMS[param].doc if param in PARAMS else ""
    if "[" in doc and doc.rstrip().endswith("]"):
        return f"{param} {doc[doc.rindex('['):]}"
    return f"{param} [×]" if param.endswith("scale") else param


def _levels(rows, name):
    """The values of ``name`` over ``rows``: numbers ascending, then the others in order of
    appearance, then "" (rows that do not set it: another controller than a gain's)."""
    values = list(dict.fromkeys(r.get(name) for r in rows))
    unset = [v for v in values if v in ("", None)]
    numbers = sorted(v for v in values if isinstance(v, float))
    return numbers + [v for v in values if not isinstance(v, float) and v not in unset] + unset


def _label(value):
    """A tick label of a level of :func:`_levels`."""
    if isinstance(value, float):
        return f"{value:g}"
    return "unset" if value in ("", None) else str(value)


def _total(row, metric):
    prefix = f"{metric}_"  # metric_1 ... metric_n, one per joint (not IAE_after_fault_1)
    vals = [v for k, v in row.items() if k.startswith(prefix) and k[len(prefix):].isdigit()]
    vals = [v for v in vals if isinstance(v, float) and not np.isnan(v)]
    if not vals or row.get("status") != "ok":
        return np.nan
    return max(vals) if metric == "recovery_time" else sum(vals)


def plot_campaign(rows, out, cfg: dict, grid: dict, name: str = "campaign") -> list[Path]:
    """Write the figures of ``rows`` (typed, as :func:`campaign.read_results`) into the
    directory ``out``; return their paths. ``cfg``: the spec's [plot] (``x``, ``y``,
    ``metric``, default "IAE"); ``grid``: the spec's [grid] ({parameter: values}), whose
    first two swept scalar axes other than ``controller`` (one heat map per controller)
    are the default ``x`` and ``y`` (no ``x``: no heat map); ``name``: the campaign's
    name, which starts the titles. ``recovery_time.png`` only if some run has a fault
    (or diverged): else it would be an empty box plot. Figures of an earlier spec in
    ``out`` that these rows do not draw are removed."""
    out = Path(out)
    metric = cfg.get("metric", "IAE")
    x, y = plot_axes(grid, cfg)
    written = []
    if x is not None:
        written.append(_save(_heatmaps(rows, _groups(rows, (x, y)), x, y, metric, name),
                             out / f"sweep_{metric}.png"))
    if any(r["status"] != "ok" or not np.isnan(_total(r, "recovery_time")) for r in rows):
        written.append(_save(_recovery(rows, _groups(rows, ()), name), out / "recovery_time.png"))
    for old in {*out.glob("sweep_*.png"), out / "recovery_time.png"} - set(written):
        old.unlink(missing_ok=True)  # an earlier spec's figure, which this one does not draw
    return written


def _groups(rows, axes) -> list[tuple]:
    """The (controller, robot) panels of ``rows``: robot None (every robot pooled) unless
    the rows are of several robots and ``robot`` is none of ``axes``; the pairs no row has
    are left out."""
    controllers, robots = _levels(rows, "controller"), _levels(rows, "robot")
    if len(robots) < 2 or "robot" in axes:
        return [(c, None) for c in controllers]
    have = {(r["controller"], r.get("robot")) for r in rows}
    return [(c, rb) for rb in robots for c in controllers if (c, rb) in have]


def _in(row, group) -> bool:
    ctrl, robot = group
    return row["controller"] == ctrl and (robot is None or row.get("robot") == robot)


def _title(group) -> str:
    ctrl, robot = group
    return ctrl if robot is None else f"{ctrl}\n{_label(robot)}"


def _heatmaps(rows, groups, x, y, metric, name="campaign"):
    xs, ys = _levels(rows, x), (_levels(rows, y) if y else [None])
    cells = np.full((len(groups), len(ys), len(xs)), np.nan)
    diverged, never = np.zeros(cells.shape, int), np.zeros(cells.shape, int)
    for c, group in enumerate(groups):
        for i, yv in enumerate(ys):
            for j, xv in enumerate(xs):
                sel = [r for r in rows if _in(r, group) and r.get(x) == xv
                       and (y is None or r.get(y) == yv)]
                vals = [_total(r, metric) for r in sel]
                diverged[c, i, j] = sum(r["status"] != "ok" for r in sel)
                never[c, i, j] = sum(np.isposinf(v) for v in vals)  # never recovered
                kept = [v for v in vals if not np.isnan(v)]
                cells[c, i, j] = np.median(kept) if kept else np.nan
    panel = max(2.6, 1.0 * len(xs))  # room for each cell's label
    fig, axes = plt.subplots(1, len(groups), figsize=(2.2 + panel * len(groups), 3.4),
                             squeeze=False, sharey=True)
    finite = cells[np.isfinite(cells)]
    vmin, vmax = (finite.min(), finite.max()) if finite.size else (0.0, 1.0)
    norm = matplotlib.colors.LogNorm(vmin, vmax) if vmin > 0 and vmax / vmin > 20 else None
    for c, ax in enumerate(axes[0]):
        # cells with no finite value (every run diverged) in light grey, under black text
        cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.85")
        shown = np.where(np.isfinite(cells[c]), cells[c], np.nan)  # inf: grey too
        im = ax.imshow(shown, origin="lower", aspect="auto", cmap=cmap, norm=norm,
                       **({} if norm else {"vmin": vmin, "vmax": vmax}))
        for i in range(len(ys)):
            for j in range(len(xs)):
                v = cells[c, i, j]
                text = "-" if np.isnan(v) else "never" if np.isinf(v) else f"{v:.3g}"
                if never[c, i, j]:
                    text += f"\n{never[c, i, j]} never"
                if diverged[c, i, j]:
                    text += f"\n{diverged[c, i, j]} div."
                light = not np.isfinite(cells[c, i, j]) or im.norm(cells[c, i, j]) > 0.6
                ax.text(j, i, text, ha="center", va="center", fontsize=7,
                        color="k" if light else "w")
        ax.set_title(_title(groups[c]), fontsize=9)
        ax.set_xticks(range(len(xs)), [_label(v) for v in xs])
        ax.set_xlabel(_unit_of(x))
        ax.set_yticks(range(len(ys)), ["" if v is None and y is None else _label(v)
                                       for v in ys])
    if y:
        axes[0][0].set_ylabel(_unit_of(y))
    over = "slowest joint" if metric == "recovery_time" else "sum over joints"
    unit = UNITS.get(metric, "")
    fig.colorbar(im, ax=axes[0].tolist(),
                 label=f"{metric}{f' [{unit}]' if unit else ''}, {over} (median)")
    split = any(robot is not None for _, robot in groups)  # two-line panel titles
    fig.suptitle(f"{name}: {metric} over the sweep", y=1.06 if split else 0.98)
    return fig


def _recovery(rows, groups, name="campaign"):
    fig, ax = plt.subplots(figsize=(1.5 + 1.3 * len(groups), 3.4))
    data, notes = [], []
    for group in groups:
        mine = [r for r in rows if _in(r, group)]
        vals = [_total(r, "recovery_time") for r in mine]
        data.append([v for v in vals if np.isfinite(v)])
        never = sum(np.isinf(v) for v in vals)
        div = sum(r["status"] != "ok" for r in mine)
        healthy = sum(r["status"] == "ok" and np.isnan(v) for r, v in zip(mine, vals))
        notes.append(f"{len(data[-1])}/{len(mine) - healthy} recover"  # of the faulty runs
                     + (f"\n{never} never" if never else "") + (f"\n{div} div." if div else "")
                     + (f"\n{healthy} no fault" if healthy else ""))
    ax.boxplot([d if d else [np.nan] for d in data], showfliers=True)
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi + 0.3 * (hi - lo))  # room for the counts above the boxes
    ax.set_xticks(range(1, len(groups) + 1), [_title(g) for g in groups])
    for i, note in enumerate(notes):
        ax.annotate(note, (i + 1, 1.0), xycoords=("data", "axes fraction"), ha="center",
                    va="top", fontsize=7)
    ax.set(ylabel="recovery time, slowest joint [s]\n(runs that recover)",
           title=f"{name}: recovery after the fault onset")
    ax.grid(alpha=0.3, axis="y")
    return fig
