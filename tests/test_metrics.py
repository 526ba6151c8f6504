"""Identities for puma_ftc.metrics: indices of analytic signals, recovery, table."""

import inspect
import re

import numpy as np
import pytest

from puma_ftc import metrics


def test_indices_of_exponential_error():
    t = np.linspace(0.0, 10.0, 20001)
    e = np.exp(-t)[:, None]
    u = np.full_like(e, 3.0)
    m = metrics.indices(t, e, u)
    assert m["IAE"][0] == pytest.approx(1 - np.exp(-10), abs=1e-6)             # Eq. (53)
    assert m["ISE"][0] == pytest.approx((1 - np.exp(-20)) / 2, abs=1e-6)       # Eq. (54)
    assert m["IATE"][0] == pytest.approx(1 - 11 * np.exp(-10), abs=1e-6)       # Eq. (55)
    assert m["ISV"][0] == pytest.approx(9.0 * 10.0, rel=1e-12)                 # Eq. (56)
    assert m["max_abs_u"][0] == 3.0
    assert m["chattering"][0] == 0.0


def test_indices_are_per_joint_and_sign_blind():
    t = np.linspace(0.0, 2.0, 4001)
    e = np.column_stack([np.sin(np.pi * t), -np.sin(np.pi * t), np.zeros_like(t)])
    u = np.column_stack([t, -2 * t, np.ones_like(t)])
    m = metrics.indices(t, e, u)
    np.testing.assert_allclose(m["IAE"], [4 / np.pi, 4 / np.pi, 0.0], atol=1e-6)
    np.testing.assert_allclose(m["ISE"], [1.0, 1.0, 0.0], atol=1e-6)
    # int_0^2 t |sin(pi t)| dt = 4 / pi
    np.testing.assert_allclose(m["IATE"], [4 / np.pi, 4 / np.pi, 0.0], atol=1e-6)
    np.testing.assert_allclose(m["ISV"], [8 / 3, 32 / 3, 2.0], rtol=1e-6)
    np.testing.assert_allclose(m["max_abs_u"], [2.0, 4.0, 1.0])


def test_chattering_of_square_wave():
    t = np.arange(0.0, 4.0, 0.01)
    u = np.where(np.floor(t / 0.5) % 2 == 0, 1.0, -1.0)  # +-1 N m, 8 half periods
    m = metrics.indices(t, np.zeros_like(t), u)
    assert m["chattering"][0] == pytest.approx(7 * 2.0)
    assert m["max_abs_u"][0] == 1.0


def synthetic_fault_response(onset=5.0, settle=2.0):
    """|e| = 1e-4 before the onset, a 0.1 rad bump that decays linearly to zero
    over ``settle`` seconds, then 1e-4 again."""
    t = np.round(np.arange(0.0, 10.0, 1e-3), 9)
    e = np.full_like(t, 1e-4)
    bump = (t >= onset) & (t < onset + settle)
    e[bump] = 0.1 * (1 - (t[bump] - onset) / settle)
    return t, e


def test_recovery_time_with_explicit_band():
    t, e = synthetic_fault_response()
    m = metrics.indices(t, e, np.zeros_like(e), fault_onset=5.0, band=0.01)
    # |e| <= 0.01 once 0.1 (1 - s/2) <= 0.01, i.e. s >= 1.8 s.
    assert m["recovery_time"][0] == pytest.approx(1.8, abs=2e-3)
    assert m["post_fault_peak"][0] == pytest.approx(0.1)
    assert m["band"][0] == 0.01


def test_iae_after_fault_is_the_tail_of_the_iae():
    t, e = synthetic_fault_response()
    e2 = np.column_stack([e, 2 * e, e])
    m = metrics.indices(t, e2, np.zeros_like(e2), fault_onset=[5.0, 5.0, np.inf])
    # The bump is a triangle of area 0.1 rad s; then 1e-4 rad from 7 s to the last sample.
    tail = 0.5 * 0.1 * 2.0 + 1e-4 * (t[-1] - 7.0)
    assert m["IAE_after_fault"][:2] == pytest.approx([tail, 2 * tail], rel=1e-6)
    assert np.isnan(m["IAE_after_fault"][2])
    before = metrics.indices(t[t <= 5.0], e[t <= 5.0], np.zeros(int((t <= 5.0).sum())))
    assert m["IAE_after_fault"][0] + before["IAE"][0] == pytest.approx(m["IAE"][0], rel=1e-12)
    # An onset between samples counts from the first sample at or after it.
    late = metrics.indices(t, e, np.zeros_like(e), fault_onset=5.0005)
    assert late["IAE_after_fault"][0] == pytest.approx(
        metrics.indices(t[t >= 5.001], e[t >= 5.001], np.zeros(int((t >= 5.001).sum())))["IAE"][0])


def test_recovery_time_default_band_is_floored():
    t, e = synthetic_fault_response()
    m = metrics.indices(t, e, np.zeros_like(e), fault_onset=5.0)
    assert m["band"][0] == metrics.MIN_BAND  # 2 x 1e-4 < 1e-3
    assert m["recovery_time"][0] == pytest.approx(2.0 * (1 - 0.01), abs=2e-3)


def test_default_band_uses_pre_fault_error():
    t, e = synthetic_fault_response()
    e[(t >= 4.5) & (t < 5.0)] = 0.004  # inside the last second before the fault
    e[t < 3.9] = 0.05                  # outside it: ignored
    m = metrics.indices(t, e, np.zeros_like(e), fault_onset=5.0)
    assert m["band"][0] == pytest.approx(0.008)


def test_every_joints_default_band_is_of_the_error_before_the_runs_first_fault():
    """Test 2's joint 3 faults 1 s after joints 1 and 2: its window was [2, 3) s, where the
    others' faults already moved it (on a saturated arm, a band of 5.7 rad and a recovery
    of 0 s for a joint that peaked at 1.5 rad and ended 0.8 rad off)."""
    t = np.arange(0.0, 5.0 + 1e-9, 1e-3)
    e = np.full((t.size, 2), 2e-3)
    e[(t >= 2.0) & (t < 3.0), 1] = 1.0     # joint 2, moved by joint 1's fault at 2 s
    e[(t >= 3.0) & (t < 3.5), 1] = 0.5     # then its own fault at 3 s, recovered at 3.5 s
    m = metrics.indices(t, e, np.zeros_like(e), fault_onset=[2.0, 3.0])
    assert list(m["band"]) == [4e-3, 4e-3]  # both of [1, 2) s, not joint 2's [2, 3) s
    assert m["recovery_time"][1] == pytest.approx(0.5)  # not 0: the 1 rad band held it
    # as default_band for the first onset, which is what a joint alone still gets
    assert m["band"][1] == metrics.default_band(t, np.abs(e[:, 1]), 2.0)
    alone = metrics.indices(t, e[:, 1], np.zeros(t.size), fault_onset=3.0)
    assert alone["band"][0] == 2.0  # one joint, one onset: the second before it


def test_the_pre_fault_window_is_the_last_second_before_the_onset():
    """An error just outside the window (from 3.9 to 4.0 s, the window starting at 4.0 s)
    must not count: a window of 1.05 s passed every test."""
    t, e = synthetic_fault_response()
    e[(t >= 4.5) & (t < 5.0)] = 0.004
    e[(t >= 3.9) & (t < 4.0)] = 0.05
    m = metrics.indices(t, e, np.zeros_like(e), fault_onset=5.0)
    assert m["band"][0] == pytest.approx(0.008)
    e[t == 4.0] = 0.05  # its first sample, exactly 1 s before: inside (0.995 s, or > for >=,
    assert metrics.indices(t, e, np.zeros_like(e), fault_onset=5.0)["band"][0] == 0.1  # passed)


def test_iate_weights_by_absolute_time():
    """Eq. (55): int t |e| dt with t the time itself, as a trace's t (which may start
    elsewhere than 0): every other test started at t = 0."""
    t = np.linspace(1.0, 2.0, 1001)
    m = metrics.indices(t, np.ones(t.size), np.zeros(t.size))
    assert m["IATE"][0] == pytest.approx(1.5, rel=1e-12)  # int_1^2 t dt, not int_0^1
    assert m["IAE"][0] == pytest.approx(1.0, rel=1e-12)


def test_an_onset_in_the_last_sample_interval_has_no_tail_to_integrate():
    m = metrics.indices([0.0, 1.0, 2.0], np.ones(3), np.zeros(3), fault_onset=1.5)
    assert m["IAE_after_fault"][0] == 0.0 and m["post_fault_peak"][0] == 1.0


def test_the_one_joint_functions_refuse_what_indices_refuses():
    """recovery_time and default_band called directly: a signed e 'never left the band'
    (0 s), reversed times gave a negative recovery, an (N, 3) |e| its largest joint's band."""
    t = np.linspace(0.0, 1.0, 11)
    for call, message in (
            (lambda: metrics.recovery_time(t, -np.ones(11), 0.5, 1e-3), "abs_e must be |e|"),
            (lambda: metrics.recovery_time(t[::-1], np.ones(11), 0.5, 1e-3), "strictly increasing"),
            (lambda: metrics.default_band(t, np.ones((11, 3)), 0.5), "one joint's |e| at the 11"),
            (lambda: metrics.default_band(t, np.ones(11), np.nan), "onset must be a number"),
            (lambda: metrics.recovery_time(t, np.ones(10), 0.5, 0.1), "one joint's |e|"),
            (lambda: metrics.recovery_time(t, np.ones(11), 0.5, "0.1"), "band must be")):
        with pytest.raises(ValueError, match=re.escape(message)):
            call()
    assert metrics.recovery_time(list(t), [1.0] * 11, 0.5, 0.1) == np.inf  # lists are arrays


def test_never_recovered_and_never_left():
    t = np.linspace(0.0, 10.0, 1001)
    e = np.column_stack([np.where(t >= 5.0, 0.5, 0.0), np.full_like(t, 1e-4), np.ones_like(t)])
    m = metrics.indices(t, e, np.zeros_like(e), fault_onset=[5.0, 5.0, np.inf])
    assert m["recovery_time"][0] == np.inf
    assert m["recovery_time"][1] == 0.0
    assert np.isnan(m["recovery_time"][2]) and np.isnan(m["post_fault_peak"][2])


def test_a_band_returned_for_a_healthy_joint_can_be_given_back():
    t = np.linspace(0.0, 3.0, 301)
    e = np.column_stack([np.where(t >= 1.0, 0.01, 0.0), np.zeros_like(t)])
    m = metrics.indices(t, e, np.zeros_like(e), fault_onset=[1.0, np.inf])
    assert np.isnan(m["band"][1])
    again = metrics.indices(t, e, np.zeros_like(e), fault_onset=[1.0, np.inf], band=m["band"])
    np.testing.assert_array_equal(again["recovery_time"], m["recovery_time"])
    assert np.isnan(metrics.recovery_time(t, e[:, 0], 5.0, 1e-3))  # no sample after it
    assert np.isnan(metrics.recovery_time(t, e[:, 0], np.inf, 1e-3))
    for band in (np.nan, -1e-3):  # NaN was "always in the band": 0 s
        with pytest.raises(ValueError, match="band must be a non-negative number"):
            metrics.recovery_time(t, e[:, 0], 1.0, band)
    # an onset between samples, in the band throughout: 0, as the docstring now says
    assert metrics.recovery_time(t, np.full_like(t, 1e-5), 1.005, 1e-3) == 0.0


def test_streaming_indices_refuse_onsets_outside_the_record():
    from puma_ftc.batch_metrics import StreamingIndices
    for bad in (3.0, 5.0, -0.1, -np.inf, np.nan):
        with pytest.raises(ValueError, match="must lie in the record"):
            StreamingIndices(100.0, 301, np.array([[bad, np.inf]]), np.array([True]))
    StreamingIndices(100.0, 301, np.array([[0.0, np.inf]]), np.array([True]))


def test_recovery_time_ignores_a_late_glitch_only_if_it_ends():
    t, e = synthetic_fault_response()
    e[(t >= 8.0) & (t < 8.5)] = 0.5
    m = metrics.indices(t, e, np.zeros_like(e), fault_onset=5.0, band=0.01)
    assert m["recovery_time"][0] == pytest.approx(3.5, abs=2e-3)


@pytest.mark.parametrize("args, kwargs, message", [
    (([0.0, 1.0, 1.0], np.zeros(3), np.zeros(3)), {}, "strictly increasing"),
    (([0.0, 2.0, 1.0], np.zeros(3), np.zeros(3)), {}, "strictly increasing"),
    (([0.0], np.zeros(1), np.zeros(1)), {}, "at least 2"),
    ((np.zeros((3, 1)), np.zeros(3), np.zeros(3)), {}, "1-D"),
    (([0.0, 1.0, 2.0], np.zeros((2, 3)), np.zeros((3, 3))), {}, "shape"),
    (([0.0, 1.0, 2.0], np.zeros((3, 2)), np.zeros((3, 3))), {}, "same shape"),
    (([0.0, 1.0, 2.0], [0.0, np.nan, 0.0], np.zeros(3)), {}, "finite"),
    (([0.0, 1.0, 2.0], np.zeros(3), np.zeros(3)), {"fault_onset": 5.0}, "fault_onset"),
    (([0.0, 1.0, 2.0], np.zeros(3), np.zeros(3)), {"fault_onset": -np.inf}, "fault_onset"),
    (([0.0, 1.0, 2.0], np.zeros(3), np.zeros(3)), {"fault_onset": 1.0, "band": -1.0}, "band"),
    (([0.0, 1.0, 2.0], np.zeros(3), np.zeros(3)), {"fault_onset": 1.0, "band": 0.0}, "band"),
    (([0.0, 1.0, 2.0], np.zeros(3), np.zeros(3)), {"fault_onset": 2.0}, "fault_onset"),
    (([0.0, 1.0, 2.0], np.zeros(3), np.zeros(3)), {"band": 0.1}, "fault_onset"),
    (([0.0, 1.0, 2.0], np.zeros((3, 2)), np.zeros((3, 2))), {"fault_onset": [1.0] * 3}, "n = 2"),
])
def test_bad_input_is_rejected(args, kwargs, message):
    with pytest.raises(ValueError, match=message):
        metrics.indices(*args, **kwargs)


def test_format_table():
    table = metrics.format_table({"IAE": np.array([0.5323, 0.2155]), "ISV": [1e5, np.inf]},
                                 names=["q1", "q2"])
    lines = table.splitlines()
    assert lines[0] == "| index | q1 | q2 |"
    assert lines[1] == "|---|---:|---:|"
    assert lines[2] == "| IAE | 0.5323 | 0.2155 |"
    assert lines[3] == "| ISV | 1e+05 | inf |"
    default = metrics.format_table({"IAE": [1.0, 2.0, 3.0]})
    assert default.splitlines()[0] == "| index | joint 1 | joint 2 | joint 3 |"
    with_units = metrics.format_table({"IAE": [1.0], "mine": [2.0]}, units=metrics.UNITS)
    assert with_units.splitlines()[2:] == ["| IAE [rad·s] | 1 |", "| mine | 2 |"]


@pytest.mark.parametrize("table, names, message", [
    ({"IAE": [1.0, 2.0], "ISE": [1.0]}, None, "same length"),
    ({"IAE": [1.0, 2.0]}, ["a"], "column names"),
    ({}, None, "empty"),
    ({"IAE": [1.0, 2.0, 3.0]}, "abc", "names must be a sequence of column names"),  # a, b, c
])
def test_format_table_errors(table, names, message):
    with pytest.raises(ValueError, match=message):
        metrics.format_table(table, names=names)


@pytest.mark.parametrize("fn", [metrics.indices, metrics.format_table, metrics.recovery_time,
                                metrics.default_band])
def test_every_parameter_is_documented(fn):
    doc = inspect.getdoc(fn)
    for name in inspect.signature(fn).parameters:
        documented = re.search(rf"^\*?(\w+, )*{name}(, \w+)* :", doc, re.MULTILINE)
        assert documented, f"{fn.__name__}: parameter {name!r} is not documented"


def test_on_the_band_counts_as_inside_and_two_samples_have_a_tail():
    """|e| = band is inside (|e| <= band): recovered at the sample after the last one
    strictly outside; an onset with exactly two samples at or after it integrates them
    (the trapezoid of |e| = 1 over 1 s, not 0)."""
    t = np.array([0.0, 1.0, 2.0, 3.0])
    assert metrics.recovery_time(t, np.array([0.0, 1.0, 0.5, 0.5]), 0.0, 0.5) == 2.0
    m = metrics.indices(np.array([0.0, 1.0, 2.0]), np.ones((3, 1)), np.zeros((3, 1)),
                        fault_onset=1.0)
    assert m["IAE_after_fault"][0] == 1.0


def test_chattering_and_post_fault_peak_of_hand_made_records():
    """Against hand-counted values (the batch test compares two implementations that
    could share a bug): u = 1, 0, 0, 0 varies by 1 in all; a pre-fault error larger than
    the post-fault one is not the post-fault peak."""
    t = np.arange(4.0)
    u = np.array([[1.0], [0.0], [0.0], [0.0]])
    assert metrics.indices(t, np.zeros((4, 1)), u)["chattering"][0] == 1.0
    e = np.array([[0.9], [0.1], [0.3], [0.2]])
    m = metrics.indices(t, e, np.zeros((4, 1)), fault_onset=1.0, band=0.25)
    assert m["post_fault_peak"][0] == 0.3 and m["recovery_time"][0] == 2.0


def test_a_path_or_none_where_a_trace_belongs_is_named():
    """export_html("run/trace.npz", ...) and metrics.of_trace(None) raised AttributeError
    ('str' object has no attribute 'meta') from deep inside."""
    from puma_ftc import playback
    from puma_ftc.playback_html import export_html
    for call in (lambda x: metrics.of_trace(x), lambda x: export_html(x, "never.html"),
                 lambda x: playback.play(x), lambda x: playback.check_playable(x)):
        for wrong, message in (("runs/a/trace.npz", r"got str \(a saved run: Trace.load\(path"),
                               (None, "got NoneType$")):
            with pytest.raises(TypeError, match="^trace must be a Trace, " + message):
                call(wrong)
