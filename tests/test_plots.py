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


def test_errors_show_every_run_after_the_transient_and_around_the_fault(traces):
    """The zoom was three times the proposed controller's error, drawn over the others: a
    rival with a far smaller error (asofntsm) lay hidden under its line, and the recovery
    was a spike one pixel wide in a 0.5-25 s panel."""
    fig = plots.errors(traces, "errors")
    whole, log, onset = np.array(fig.axes).reshape(3, 3).T
    t_end = traces["aft2bc"].t[-1]
    for j in range(3):
        assert whole[j].get_ylabel() == f"q_d{j + 1} − q{j + 1} [deg]"  # not the paper's e2
        assert log[j].get_yscale() == "log" and log[j].get_xlim() == (plots.ZOOM_FROM, t_end)
        lo, hi = log[j].get_ylim()
        peaks, smallest = [], []
        for tr in traces.values():
            after = np.degrees(np.abs(tr.error[tr.t >= plots.ZOOM_FROM, j]))
            peaks.append(after.max())
            smallest.append(after[after > 0].min())
        assert hi == pytest.approx(1.5 * max(peaks))
        assert lo == pytest.approx(max(min(smallest), 1e-6 * max(peaks)) / 1.5)
        assert min(peaks) > lo  # every run's error shows, ctc's 1e-3 of pid's too
        assert onset[j].get_xlim() == pytest.approx((11.8, 13.0))  # the fault at 12 s
        # the runs within WINDOW_SPAN of the proposed one's peak there fit; the others
        # (ctc's 4.9 deg against aft2bc's 0.6 on joint 1) are named, not drawn to scale
        lo, hi = onset[j].get_ylim()
        window = {name: np.degrees(tr.error[(tr.t >= 11.8) & (tr.t <= 13.0), j])
                  for name, tr in traces.items()}
        cap = plots.WINDOW_SPAN * np.abs(window["aft2bc"]).max()
        off = [name for name, e in window.items() if np.abs(e).max() > cap]
        for name, e in window.items():
            if name not in off:
                assert lo < e.min() and e.max() < hi, name
        assert [t.get_text() for t in onset[j].texts] == (
            [f"off scale: {', '.join(off)}"] if off else [])
        if j == 0:
            assert off == ["ctc"]  # the case the cap is for
            assert onset[j].texts[0].get_bbox_patch() is not None  # over the lines, legible
        # in the log panel the rivals are thin, under the first (a noisy band hid it)
        lines = {ln.get_label(): ln for ln in log[j].get_lines()}
        assert lines["aft2bc"].get_zorder() > lines["pid"].get_zorder()
        assert lines["pid"].get_linewidth() < lines["aft2bc"].get_linewidth()
    # the first trace on top of the others, each in its own colour; one legend, under the
    # panels, naming the fault onset
    lines = whole[0].get_lines()
    assert lines[0].get_label() == "aft2bc" and lines[0].get_zorder() > lines[1].get_zorder()
    assert {ln.get_label(): ln.get_color() for ln in lines[:3]} == {
        "aft2bc": "C0", "pid": "C2", "ctc": "C3"}
    assert all(ax.get_legend() is None for ax in fig.axes) and len(fig.legends) == 1
    assert "fault onset" in [t.get_text() for t in fig.legends[0].get_texts()]
    _close(fig)


def test_errors_without_a_fault_have_no_onset_panels(traces):
    from dataclasses import replace
    tr = replace(traces["pid"], meta={**traces["pid"].meta, "fault_onsets": []})
    fig = plots.errors({"pid": tr})
    assert len(fig.axes) == 6 and fig.axes[1].get_yscale() == "log"
    _close(fig)


def test_a_controller_keeps_its_colour_whichever_runs_first(traces):
    """With --proposed pd+bias first, every controller took the next colour of the cycle:
    aft2bc orange in one figure, blue in the next."""
    assert plots.colours(["mine", "pid", "other", "aft2bc"]) == {
        "mine": "C8", "pid": "C2", "other": "C9", "aft2bc": "C0"}
    many = plots.colours([f"own{k}" for k in range(12)]).values()  # a ninth: the first again
    assert len(set(many)) == 8 and not set(many) & set(plots.COLOURS.values())
    swapped = {"ctc": traces["ctc"], "aft2bc": traces["aft2bc"]}
    for fig in (plots.tracking(swapped), plots.errors(swapped)):
        colour = {ln.get_label(): ln.get_color() for ln in fig.axes[0].get_lines()}
        assert colour["aft2bc"] == "C0" and colour["ctc"] == "C3"
        _close(fig)
    fig = plots.index_histogram({name: {"IAE": np.ones(3)} for name in ("mine", "aft2bc")},
                                indices=("IAE",))
    bars = {c.get_label(): c.patches[0].get_facecolor() for c in fig.axes[0].containers}
    assert bars["aft2bc"] == matplotlib.colors.to_rgba("C0")
    assert bars["mine"] == matplotlib.colors.to_rgba("C8")
    _close(fig)


def test_the_legend_names_a_fault_onset_marked_only_on_a_later_joint(traces):
    from dataclasses import replace
    tr = traces["aft2bc"]
    tr = replace(tr, meta={**tr.meta, "fault_onsets": [math.inf, 12.0, math.inf]})
    for fig in (plots.tracking({"aft2bc": tr}), plots.errors({"aft2bc": tr}), plots.torques(tr)):
        assert [t.get_text() for t in fig.legends[0].get_texts()].count("fault onset") == 1
        _close(fig)


def test_tracking_draws_the_reference_over_every_line(traces):
    fig = plots.tracking(traces)
    for ax in fig.axes:
        ref = [ln for ln in ax.get_lines() if ln.get_label() == "reference"][0]
        assert ref.get_zorder() > max(ln.get_zorder() for ln in ax.get_lines() if ln is not ref)
    _close(fig)


def test_the_torque_figure_draws_the_torque_limit_of_the_run():
    """With --torque-limit nothing marked the bound that the commanded torque is clipped to."""
    sc = get_scenario("test1-nofault", duration=0.6)
    limited = simulate(load_puma(), make_controller("pid"), sc,
                       SimOptions(torque_limit=(300.0, 400.0, 500.0)))
    fig = plots.torques(limited)
    for j, bound in enumerate((300.0, 400.0, 500.0)):
        for ax in fig.axes[2 * j:2 * j + 2]:  # the whole run and its zoom
            drawn = sorted(ln.get_ydata()[0] for ln in ax.get_lines()
                           if ln.get_label() == "torque limit")
            assert drawn == [-bound, bound]
    _close(fig)
    free = plots.torques(simulate(load_puma(), make_controller("pid"), sc))
    assert not [ln for ax in free.axes for ln in ax.get_lines()
                if ln.get_label() == "torque limit"]
    _close(free)


def test_torque_zoom_spans_the_torque_after_the_transient(traces):
    tr = traces["aft2bc"]
    fig = plots.torques(tr)
    after = tr.t >= plots.ZOOM_FROM
    for j, ax in enumerate(fig.axes[1::2]):
        lo, hi = ax.get_ylim()
        both = np.r_[tr.u_cmd[after, j], tr.u_applied[after, j]]
        assert lo < both.min() and hi > both.max()
        assert hi - lo < 1.3 * (both.max() - both.min()) + 2.0  # not the start-up spike's scale
    # where they agree (before the fault) both show: the applied torque dashed, on top (it
    # was translucent, and the two blended into a colour the legend did not have)
    cmd, applied = fig.axes[0].get_lines()[:2]
    assert applied.get_linestyle() == "--" and applied.get_zorder() > cmd.get_zorder()
    assert applied.get_alpha() is None and applied.get_color() != cmd.get_color()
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
    fig = plots.errors({"pid": tr})  # one column, the whole run
    assert len(fig.axes) == 3 and "no zoom" in fig.axes[0].get_title()
    _close(fig)
    fig = plots.torques(tr)
    assert "no zoom" in fig.axes[1].get_title()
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
    assert fig._suptitle.get_text() == "sweep-1: IAE over the sweep (a colour scale per panel)"
    assert fig.axes[0].get_xlabel() == "fault.scale [×]"
    assert fig.axes[0].get_ylabel() == "fault.onset [s]"
    assert fig.axes[-1].get_ylabel() == "IAE [rad·s], sum over joints (median)"
    _close(fig)
    rows.append({**rows[0], "recovery_time_1": 0.0, "recovery_time_2": 0.0,
                 "recovery_time_3": 0.0})  # never left the band: not a recovery at 0 s
    fig = _recovery(rows, [("pid", None)], "sweep-1")
    box, bars = fig.axes[:2]
    assert box.get_title() == "sweep-1: recovery after the fault onset"
    assert box.get_ylim()[0] == 0.0  # no negative times
    drawn = [y for ln in box.get_lines() for y in ln.get_ydata()]
    assert drawn and set(drawn) == {0.2}  # the box of the 0.2 s run only, not of the 0 s one
    counts = {c.get_label(): [p.get_height() for p in c.patches] for c in bars.containers}
    assert counts == {"recovered": [1.0], "never left the band": [1.0],
                      "never recovered": [1.0], "diverged": [1.0]}
    assert [t.get_text() for t in bars.texts] == ["1"] * 4
    assert bars.get_xticklabels()[0].get_text() == "pid\n(+1 without a fault)"
    _close(fig)
    fig = _recovery(rows[:1], [("pid", None)], "sweep-1")  # one run: ticks at 0.2 runs
    ticks = fig.axes[1].get_yticks()
    assert ticks.size and np.array_equal(ticks, np.round(ticks))  # counts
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
    assert ax.get_ylabel() == "integral [rad·s]"  # PID's diagnostic_units, from the meta
    assert pid.meta["diagnostic_units"] == {"integral": "rad·s"}
    assert not any("[?]" in t.get_text() for t in ax.texts)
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


def test_each_heat_map_has_its_own_colour_scale():
    """One scale over every panel gave five controllers the same dark colour, ctc's 6.7
    rad·s setting it."""
    rows = [{"controller": c, "status": "ok", "fault.scale": s, "IAE_1": v}
            for c, values in (("pid", (0.05, 0.1)), ("ctc", (5.0, 6.7)))
            for s, v in zip((1.0, 2.0), values)]
    fig = _heatmaps(rows, [("pid", None), ("ctc", None)], "fault.scale", None, "IAE")
    pid, ctc = (ax.images[0].norm for ax in fig.axes if ax.images)
    assert (pid.vmin, pid.vmax) == (0.05, 0.1) and (ctc.vmin, ctc.vmax) == (5.0, 6.7)
    assert [t.get_text() for t in fig.axes[0].get_yticklabels()] == ["all"]
    bars = [ax for ax in fig.axes if not ax.images]  # the colour bars: each with its unit
    assert [ax.get_ylabel() for ax in bars] == ["IAE [rad·s], sum over joints (median)"] * 2
    assert fig.axes[0].get_ylabel() == "(no y axis)"
    _close(fig)


def test_a_diagnostic_without_a_declared_unit_says_so(traces):
    """A controller of one's own drew "bias" on an axis with no unit at all."""
    from dataclasses import replace

    pid = traces["pid"]
    bare = replace(pid, meta={k: v for k, v in pid.meta.items() if k != "diagnostic_units"})
    fig = plots.diagnostics(bare)
    assert fig.axes[0].get_ylabel() == "integral [?]"
    assert any("[?]: no unit declared" in t.get_text() for t in fig.axes[0].texts)
    _close(fig)


def test_a_run_records_the_units_its_controller_declares():
    from puma_ftc.controllers import Controller
    from puma_ftc.run_record import diagnostic_units

    class Mine(Controller):
        diagnostic_units = {"b": "N·m"}

        def step(self, t, q, dq, qd, dqd, ddqd):
            return np.zeros(3)

        def diagnostics(self):
            return {"b": np.zeros(3)}

    opts = SimOptions(duration=0.01)
    tr = simulate(load_puma(), Mine(), get_scenario("test1-nofault"), opts)
    assert tr.meta["diagnostic_units"] == {"b": "N·m"}
    tr = simulate(load_puma(), make_controller("ctc", load_puma()), get_scenario("test1-nofault"),
                  opts)
    assert "diagnostic_units" not in tr.meta  # none declared: the meta as before
    with pytest.raises(ValueError, match="diagnostic_units must be a dict of strings"):
        diagnostic_units({"b": 1.0})
    assert diagnostic_units(None) == {} and diagnostic_units(Controller.diagnostic_units) == {}


def test_bad_diagnostic_units_are_refused_before_the_run_single_and_batched():
    """Checked when the run's meta was made: after a whole run."""
    from puma_ftc.batch import simulate_batch
    from puma_ftc.controllers import PID

    class Bad(PID):
        diagnostic_units = {"integral": None}

        def step(self, t, q, dq, qd, dqd, ddqd):
            raise RuntimeError("stepped")  # what a check after the start would meet first

    sc = get_scenario("test1-nofault")
    with pytest.raises(ValueError, match=r"got \{'integral': None\}"):
        simulate(load_puma(), Bad(), sc, SimOptions(duration=0.01))
    with pytest.raises(ValueError, match=r"got \{'integral': None\}"):
        simulate_batch([sc, sc], Bad(), SimOptions(duration=0.01))


def test_the_rivals_and_aft2bc_declare_the_units_of_what_they_record():
    from puma_ftc.controllers import CONTROLLERS

    for name in CONTROLLERS:
        c = make_controller(name, load_puma())
        c.reset(3, 1e-3)
        c.step(0.0, *(np.zeros(3),) * 5)
        assert set(c.diagnostic_units) == set(c.diagnostics()), name


def test_errors_window_each_joint_on_its_own_onset(traces):
    """Test 2's joints fail at different times; a joint without a fault is windowed on the
    first onset, marked there in grey."""
    from dataclasses import replace
    tr = traces["aft2bc"]
    tr = replace(tr, meta={**tr.meta, "fault_onsets": [12.0, 12.5, math.inf]})
    fig = plots.errors({"aft2bc": tr})
    onset = np.array(fig.axes).reshape(3, 3)[:, 2]
    assert [ax.get_xlim() for ax in onset] == [pytest.approx(w) for w in (
        (11.8, 13.0), (12.3, 13.0), (11.8, 13.0))]  # the run ends at 13 s
    marks = [[ln.get_xdata()[0] for ln in ax.lines if ln.get_linestyle() == ":"]
             for ax in onset]
    assert marks == [[12.0], [12.5], [12.0]]
    _close(fig)


def test_errors_of_a_joint_with_no_finite_error_after_the_transient_still_draw(traces, tmp_path):
    from dataclasses import replace
    tr = traces["pid"]
    q = tr.q.copy()
    q[:, 1] = np.nan
    fig = plots.errors({"pid": replace(tr, q=q)})
    assert fig.axes[4].get_yscale() == "linear"  # joint 2's |error| panel: nothing to log
    plots.save(fig, tmp_path / "e.png")  # a log scale of no positive value raised here


def test_diagnostics_of_a_meta_with_units_that_are_no_dict_read_unknown(traces):
    from dataclasses import replace
    pid = traces["pid"]
    fig = plots.diagnostics(replace(pid, meta={**pid.meta, "diagnostic_units": "rad"}))
    assert fig.axes[0].get_ylabel() == "integral [?]"
    _close(fig)




def test_units_only_of_the_diagnostics_a_run_returned_are_recorded():
    """A typo in diagnostic_units (or a subclass returning diagnostics of its own under its
    parent's units) was recorded as it was: the meta named a diagnostic the trace lacks."""
    from puma_ftc.batch import simulate_batch
    from puma_ftc.controllers import PID

    class Typo(PID):
        diagnostic_units = {"intgral": "rad·s", "integral": "rad·s"}

    class Own(PID):  # inherits PID's units, returns another diagnostic
        def diagnostics(self):
            return {"gain": np.ones(self.integral.shape)}

    sc, opts = get_scenario("test1-nofault"), SimOptions(duration=0.01)
    assert simulate(load_puma(), Typo(), sc, opts).meta["diagnostic_units"] == {
        "integral": "rad·s"}
    (tr, _) = simulate_batch([sc, sc], Typo(), opts, traces=True).traces
    assert tr.meta["diagnostic_units"] == {"integral": "rad·s"}
    own = simulate(load_puma(), Own(), sc, opts)
    assert "diagnostic_units" not in own.meta and list(own.diagnostics) == ["gain"]
    fig = plots.diagnostics(own)
    assert fig.axes[0].get_ylabel() == "gain [?]"
    _close(fig)
