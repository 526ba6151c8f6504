"""Figures: what each panel shows, its scale and labels (the figures' pixels are checked
in test_compare and test_campaign; here the matplotlib objects behind them)."""

import math

import matplotlib
import numpy as np
import pytest

from puma_ftc import plots
from puma_ftc.campaign_plot import _heatmaps, _recovery
from puma_ftc.controllers import make_controller
from puma_ftc.robot import load_puma
from puma_ftc.scenarios import get_scenario
from puma_ftc.simulate import SimOptions, simulate


@pytest.fixture(scope="module")
def traces():
    sc, opts = get_scenario("test1"), SimOptions(duration=13.0)
    return {name: simulate(load_puma(), make_controller(name, load_puma()), sc, opts)
            for name in ("aft2bc", "pid", "ctc")}


def _close(fig):
    matplotlib.pyplot.close(fig)


def test_errors_zoom_after_the_transient_on_the_proposed_controller(traces):
    fig = plots.errors(traces, "errors")
    left, right = fig.axes[0::2], fig.axes[1::2]
    first = traces["aft2bc"]
    after = first.t >= plots.ZOOM_FROM
    for j, ax in enumerate(right):
        assert ax.get_xlim() == (plots.ZOOM_FROM, first.t[-1])
        peak = np.degrees(np.abs(first.error[after, j]).max())
        assert ax.get_ylim() == pytest.approx((-3 * peak, 3 * peak))
        assert left[j].get_ylabel() == f"q_d{j + 1} − q{j + 1} [deg]"  # not the paper's e2
    # the first trace on top of the others; one legend, under the panels
    lines = left[0].get_lines()
    assert lines[0].get_label() == "aft2bc" and lines[0].get_zorder() > lines[1].get_zorder()
    assert all(ax.get_legend() is None for ax in fig.axes) and len(fig.legends) == 1
    _close(fig)


def test_tracking_draws_the_reference_over_every_line(traces):
    fig = plots.tracking(traces)
    for ax in fig.axes:
        ref = [ln for ln in ax.get_lines() if ln.get_label() == "reference"][0]
        assert ref.get_zorder() > max(ln.get_zorder() for ln in ax.get_lines() if ln is not ref)
    _close(fig)


def test_torque_zoom_spans_the_torque_after_the_transient(traces):
    tr = traces["aft2bc"]
    fig = plots.torques(tr)
    after = tr.t >= plots.ZOOM_FROM
    for j, ax in enumerate(fig.axes[1::2]):
        lo, hi = ax.get_ylim()
        both = np.r_[tr.u_cmd[after, j], tr.u_applied[after, j]]
        assert lo < both.min() and hi > both.max()
        assert hi - lo < 1.3 * (both.max() - both.min()) + 2.0  # not the start-up spike's scale
    _close(fig)


def test_index_histogram_is_linear_from_zero_unless_the_values_span_decades():
    table = {"a": {"IAE": np.array([0.01, 0.02, 0.03]), "ISV": np.array([1.5e6, 2.7e6, 1.4e6])},
             "b": {"IAE": np.array([1.0, 2.0, 4.0]), "ISV": np.array([1.6e6, 2.6e6, 1.5e6])}}
    fig = plots.index_histogram(table, indices=("IAE", "ISV"))
    iae, isv = fig.axes[:2]
    assert iae.get_yscale() == "log"  # 0.01 ... 4
    assert isv.get_yscale() == "linear" and isv.get_ylim()[0] == 0.0
    assert iae.get_title() == "IAE [rad·s]" and isv.get_title() == "ISV [N²·m²·s]"  # metrics.UNITS
    assert [ax.get_visible() for ax in fig.axes[:4]] == [True, True, False, False]
    _close(fig)
    table["a"]["IAE_after_fault"] = table["b"]["IAE_after_fault"] = np.ones(3)
    fig = plots.index_histogram(table, indices=("IAE_after_fault",))
    assert fig.axes[0].get_title() == "IAE_after_fault [rad·s]"
    _close(fig)
    with pytest.raises(ValueError, match="one to four indices"):
        plots.index_histogram(table, indices=("IAE", "ISV", "IAE", "ISV", "IAE"))


def test_a_run_shorter_than_the_zoom_says_it_has_no_zoom():
    tr = simulate(load_puma(), make_controller("pid"), get_scenario("test1-nofault"),
                  SimOptions(duration=0.3))
    for fig in (plots.errors({"pid": tr}), plots.torques(tr)):
        right = fig.axes[1]
        assert "no zoom" in right.get_title()
        _close(fig)


def test_adaptive_states_mark_the_fault(traces):
    fig = plots.adaptive_states(traces["aft2bc"])
    for ax in fig.axes:
        assert any(ln.get_label() == "fault onset" and ln.get_xdata()[0] == 12.0
                   for ln in ax.get_lines())
    _close(fig)


def test_campaign_figures_carry_the_name_units_and_how_many_runs_recovered():
    rows = [{"controller": "pid", "status": st, "fault.onset": 5.0, "fault.scale": s,
             "IAE_1": v, "IAE_2": v, "IAE_3": v, "recovery_time_1": r,
             "recovery_time_2": 0.1, "recovery_time_3": 0.1}
            for s, st, v, r in ((1.0, "ok", 0.1, 0.2), (2.0, "ok", 0.2, math.inf),
                                (3.0, "diverged", math.nan, math.nan), (0.0, "ok", 0.1, math.nan))]
    rows[3].update(recovery_time_2=math.nan, recovery_time_3=math.nan)  # no fault: no recovery
    fig = _heatmaps(rows, [("pid", None)], "fault.scale", "fault.onset", "IAE", "sweep-1")
    assert fig._suptitle.get_text() == "sweep-1: IAE over the sweep"
    assert fig.axes[0].get_xlabel() == "fault.scale [×]"
    assert fig.axes[0].get_ylabel() == "fault.onset [s]"
    assert fig.axes[-1].get_ylabel() == "IAE [rad·s], sum over joints (median)"
    _close(fig)
    fig = _recovery(rows, [("pid", None)], "sweep-1")
    (note,) = [t.get_text() for t in fig.axes[0].texts]
    assert note == "1/3 recover\n1 never\n1 div.\n1 no fault"
    assert fig.axes[0].get_title() == "sweep-1: recovery after the fault onset"
    _close(fig)


def test_run_figures_name_the_scenario_and_controller(traces, tmp_path, monkeypatch):
    """`run --figures` titled its figures "Control input" and so on, whatever had run."""
    titles, save = [], plots.save
    def title(fig):  # the figure's title, or (one panel) its axes' title
        return fig._suptitle.get_text() if fig._suptitle else fig.axes[0].get_title()

    monkeypatch.setattr(plots, "save", lambda fig, path: titles.append(
        (path.name, title(fig))) or save(fig, path))
    tr = traces["aft2bc"]
    plots.run_figures(tr, tmp_path)
    assert len(titles) == 5 and all(t.endswith(f"({tr.meta['scenario']}, aft2bc)")
                                    for _, t in titles), titles
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(name for name, _ in titles)


def test_a_controller_without_adaptive_states_gets_its_diagnostics_drawn(traces, tmp_path):
    from dataclasses import replace

    pid = traces["pid"]  # its diagnostics: the integral of e1, one column per joint
    written = plots.run_figures(pid, tmp_path)
    assert tmp_path / "diagnostics.png" in written
    assert not (tmp_path / "adaptive_states.png").exists()
    fig = plots.diagnostics(pid, "d")
    (ax,) = fig.axes  # one panel: PID has one diagnostic
    assert ax.get_ylabel() == "integral"
    for j, line in enumerate(ax.get_lines()[:3]):  # one line per joint, the values themselves
        assert line.get_label() == f"joint {j + 1}"
        np.testing.assert_array_equal(line.get_ydata(), pid.diagnostics["integral"][:, j])
    onset = [ln for ln in ax.get_lines() if ln.get_label() == "fault onset"]
    assert onset and onset[0].get_xdata()[0] == 12.0
    _close(fig)
    stem, fig = plots.controller_figure(pid, " (x)")
    assert stem == "diagnostics" and fig._suptitle.get_text() == "Controller diagnostics (x)"
    _close(fig)
    stem, fig = plots.controller_figure(traces["aft2bc"])
    assert stem == "adaptive_states"  # AFT2BC's own figure, not its five diagnostics
    _close(fig)
    matrices = replace(pid, diagnostics={"M": np.zeros((len(pid.t), 3, 3))})
    assert plots.plotted_diagnostics(matrices) == [] and plots.controller_figure(matrices) is None
    assert plots.controller_figure(traces["ctc"]) is None  # it has none
    with pytest.raises(ValueError, match="has no diagnostics to draw"):
        plots.diagnostics(traces["ctc"])


def test_the_diagnostics_figure_shows_the_whole_run_and_says_what_it_leaves_out(traces):
    from dataclasses import replace

    pid = traces["pid"]
    rows = len(pid.t)
    late = np.full((rows, 3), np.nan)
    late[50:] = 1.0  # diagnostics from the 51st sample on
    odd = replace(pid, diagnostics={"late": late, "empty": np.zeros((rows, 0)),
                                    "M": np.zeros((rows, 3, 3))})
    assert plots.plotted_diagnostics(odd) == ["late"]
    fig = plots.diagnostics(odd)
    assert fig.axes[0].get_xlim() == (pid.t[0], pid.t[-1])
    assert any("not drawn: empty, M" in t.get_text() for t in fig.texts + fig.axes[0].texts)
    _close(fig)
