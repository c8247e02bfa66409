"""Rescaling an inflow over one beat (lineanalog.time.inflow), on synthetic waveforms with answers known by hand."""

from __future__ import annotations

import numpy as np
import pytest

from lineanalog.errors import LineanalogError
from lineanalog.time.inflow import (
    SYSTOLE_END,
    ejection_phases,
    inflow_summary,
    rescale_inflow,
    resolve_beat,
    weissler_ejection_time,
)

ML, L_PER_MIN = 1e-6, 1e-3 / 60
# Tolerances are rounding, each with its count of roundings beside it (ε = 2.2e-16; worst case, the values of order
# 1 and without cancellation unless said): a trapezoid over n intervals is 3n + (n - 1) ε.  abs=0 throughout: flows
# of 1e-6 m³/s are below the reach of approx's default abs=1e-12, which had made the stated rel meaningless for
# them (1.4e-8 relative).
# A triangle of ejection (0 -> 500 ml/s at 0.1 s -> 0 at 0.3 s), a backflow dip, then a flat diastole to 1 s:
# SV = 0.5 * 0.3 * 500 - 0.5 * 0.1 * 20 = 74 ml at 60 bpm.
T = np.array([0.0, 0.1, 0.3, 0.35, 0.4, 0.7, 1.0])
Q = np.array([0.0, 500.0, 0.0, -20.0, 0.0, 0.0, 0.0]) * ML
EJECTION = 0.1 + 0.99 * 0.2  # the fall crosses 1 % of the peak (5 ml/s) 99 % of the way from 0.1 to 0.3 s


def test_summary_of_a_triangle():
    s = inflow_summary(T, Q)
    assert s.period == 1.0 and s.heart_rate_bpm == 60.0
    # trapezoid over 6 intervals: 3 roundings each + 5 adds = 23 ε = 5.1e-15 worst case (cancellation 76/74 ≈ 1);
    # was rel=1e-15 (4.5 ε), below that worst case; measured 0-1 ε; 1e-14 leaves 2x
    assert s.stroke_volume == pytest.approx(74 * ML, rel=1e-14, abs=0)
    assert s.mean_flow == pytest.approx(74 * ML, rel=1e-14, abs=0)  # the same sum / period 1.0 (exact)
    assert s.cardiac_output_l_per_min == pytest.approx(74 * 60 / 1000, rel=1e-14, abs=0)  # same, + 2 roundings
    p = ejection_phases(T, Q)
    # one linear interpolation (~4 roundings) against EJECTION's 2: 6 ε = 1.3e-15 worst; measured 1 ε; 4e-15 = 3x
    assert p.peak == 0.1 and p.ejection_end == pytest.approx(EJECTION, rel=4e-15, abs=0)
    assert p.systole_end == pytest.approx(EJECTION * 309 / 282, rel=4e-15, abs=0)  # the same, times 309/282: +4 ε


def test_weissler():
    assert weissler_ejection_time(73, 82) == pytest.approx(0.266, rel=1e-15, abs=0)  # 0.266 + 0 - 0: exact
    # 6 roundings in the rule, 2 in the reference, all on values ≈ 0.27 (no cancellation): 8 ε = 1.8e-15; measured 0
    assert weissler_ejection_time(83, 92) == pytest.approx(0.266 - 0.009 + 0.011, rel=4e-15, abs=0)


@pytest.mark.parametrize("method", ["stretch", "pwdb"])
@pytest.mark.parametrize("t0", [0.0, 0.25])
@pytest.mark.parametrize("sv_ml, bpm", [(74, 90), (50, 60), (100, 45), (80, 120)])
def test_period_stroke_volume_and_mean_flow_are_as_asked(method, t0, sv_ml, bpm):
    out = rescale_inflow(T + t0, Q, stroke_volume=sv_ml * ML, heart_rate=bpm / 60, method=method)
    assert out.t[0] == t0
    if t0 == 0.0:
        assert out.t[-1] == 60 / bpm  # exactly: the last row is set to the period
    assert out.after.period == pytest.approx(60 / bpm, rel=1e-15, abs=0)  # t[-1] - t[0], 2-3 roundings; measured 0
    # the flow is scaled by sv / trapezoid(old) and summed again: 2 trapezoids of <= 8 intervals (31 ε each) + 2 =
    # 64 ε = 1.4e-14 worst case, above the 1e-14 this had; measured <= 1 ε; 3e-14 leaves 2x
    assert np.trapezoid(out.q, out.t) == pytest.approx(sv_ml * ML, rel=3e-14, abs=0)
    assert out.after.mean_flow == pytest.approx(sv_ml * ML * bpm / 60, rel=3e-14, abs=0)  # the same sum / period
    assert np.all(np.diff(out.t) > 0)
    assert out.before == inflow_summary(T + t0, Q)


def test_stretch_scales_every_time_and_the_flow_by_one_factor():
    out = rescale_inflow(T, Q, heart_rate=1.5, method="stretch")  # 90 bpm, SV kept
    np.testing.assert_allclose(out.t, T / 1.5, rtol=1e-15)  # one division each side: <= 1 ε = 2.2e-16 apart
    # Q times 1.5 / the ratio of two trapezoids (2 x 23 ε): 1e-14 = 45 ε; atol 1e-20 m³/s: the zero rows are exact
    np.testing.assert_allclose(out.q, Q * 1.5, rtol=1e-14, atol=1e-20)  # the time axis shrank by 1.5: Q up by 1.5
    assert out.ratio == 1.0 and out.phases_before is None


def test_pwdb_times_systole_by_weissler_and_diastole_takes_the_rest():
    """75 bpm from 60 bpm at SV 74 ml: r = LVET_W(75, 74) / LVET_W(60, 74) = 0.2554 / 0.2689, by hand."""
    out = rescale_inflow(T, Q, heart_rate=1.25)
    r = 0.2554 / 0.2689
    # two Weissler values (6 roundings each, condition 0.266/0.255 ≈ 1) and a division on each side: 15 ε = 3.3e-15;
    # was rel=1e-12, too loose to fail (measured 0.5 ε); 1e-14 leaves 3x
    assert out.ratio == pytest.approx(r, rel=1e-14, abs=0)
    # the ejection time of the result, found on it, follows the rule; the peak keeps its time and value's place
    # interpolation on the rescaled rows (~4 ε) of times moved by r (~3 ε) vs r * EJECTION (~18 ε): 25 ε = 5.6e-15;
    # was 1e-13 (measured 2 ε); 2e-14 leaves 3.5x
    assert out.phases_after.ejection_end == pytest.approx(r * EJECTION, rel=2e-14, abs=0)
    assert out.phases_after.peak == 0.1
    # rows: the originals and the two knots (end of ejection, end of systole), all moved, the flow times one factor
    t_s, t_s_new, period = SYSTOLE_END * EJECTION, SYSTOLE_END * r * EJECTION, 0.8
    assert out.t.size == T.size + 2
    factor = out.q[1] / Q[1]
    # the rows are Q times one factor (1 rounding); `factor` = q[1] / Q[1] carries 2 ε and Q * factor 1 more: 4 ε =
    # 9e-16; measured 0; 1e-14 leaves 11x; atol=0 as the zero rows stay exactly 0
    np.testing.assert_allclose(out.q[[0, 1, 3, 5, 6, 7, 8]], Q * factor, rtol=1e-14, atol=0)
    # knots at 0.298 s (end of ejection) and t_s = 0.3265 s (end of systole), either side of the 0.3 s row
    assert out.t[2] == pytest.approx(r * EJECTION, rel=1e-14, abs=0)
    assert out.t[4] == pytest.approx(t_s_new, rel=1e-14, abs=0)
    assert out.t[3] == pytest.approx(r * 0.3, rel=1e-14, abs=0)  # between the knots the times scale by r
    for k, old in ((5, 0.35), (6, 0.4), (7, 0.7)):  # diastole: linear from the end of systole to the end of the beat
        assert out.t[k] == pytest.approx(t_s_new + (old - t_s) * (period - t_s_new) / (1.0 - t_s), rel=1e-14, abs=0)
    assert out.t[8] == period
    assert np.trapezoid(out.q, out.t) == pytest.approx(74 * ML, rel=3e-14, abs=0)  # 2 trapezoids: 64 ε, as above


def test_pwdb_ejection_follows_the_stroke_volume_too():
    out = rescale_inflow(T, Q, stroke_volume=100 * ML)  # 60 bpm kept
    r = weissler_ejection_time(60, 100) / weissler_ejection_time(60, 74)
    assert out.after.period == 1.0
    assert out.phases_after.ejection_end == pytest.approx(r * EJECTION, rel=2e-14, abs=0)  # 25 ε, as above
    assert out.after.stroke_volume == pytest.approx(100 * ML, rel=3e-14, abs=0)  # 2 trapezoids: 64 ε, as above


@pytest.mark.parametrize("given, expected", [
    ({}, (74, 60)),
    ({"stroke_volume": 80 * ML}, (80, 60)),
    ({"heart_rate": 1.25}, (74, 75)),
    ({"cardiac_output": 6 * L_PER_MIN}, (100, 60)),
    ({"cardiac_output": 6 * L_PER_MIN, "heart_rate": 1.25}, (80, 75)),
    ({"cardiac_output": 6 * L_PER_MIN, "stroke_volume": 80 * ML}, (80, 75)),
    ({"stroke_volume": 80 * ML, "heart_rate": 1.25}, (80, 75)),
    ({"stroke_volume": 80 * ML, "heart_rate": 1.25, "cardiac_output": 6.02 * L_PER_MIN}, (80, 75)),  # 0.3 % off
], ids=["none", "sv", "hr", "co", "co-hr", "co-sv", "sv-hr", "all-three"])
def test_any_two_fix_the_third(given, expected):
    sv, hr = resolve_beat(inflow_summary(T, Q), **given)
    # the trapezoid (23 ε) and <= 4 products/quotients of the targets and ML (4 ε): 27 ε = 6e-15; measured <= 1 ε
    assert sv / ML == pytest.approx(expected[0], rel=1.5e-14, abs=0)
    assert hr * 60 == pytest.approx(expected[1], rel=1.5e-14, abs=0)  # the same operations for the rate


def test_three_that_disagree_are_one_clear_error():
    with pytest.raises(LineanalogError) as info:
        resolve_beat(inflow_summary(T, Q), stroke_volume=70 * ML, heart_rate=1.2, cardiac_output=6 * L_PER_MIN)
    message = str(info.value)
    for piece in ("stroke volume 70 ml", "heart rate 72 bpm", "5.04 l/min", "cardiac output 6 l/min",
                  "any two"):
        assert piece in message


@pytest.mark.parametrize("given, piece", [
    ({"stroke_volume": -5 * ML}, "the stroke volume must be a positive number, got -5 ml"),
    ({"heart_rate": 0.0}, "the heart rate must be a positive number, got 0 bpm"),
    ({"cardiac_output": float("nan")}, "the cardiac output must be a positive number"),
])
def test_targets_must_be_positive(given, piece):
    with pytest.raises(LineanalogError, match=piece):
        rescale_inflow(T, Q, **given)


def test_an_inflow_without_an_end_of_ejection_asks_for_the_stretch():
    """A carotid-like inflow: flow all through diastole, never near zero after the peak."""
    t = np.linspace(0.0, 1.0, 101)
    q = (5.0 + 8.0 * np.exp(-((t - 0.2) / 0.08) ** 2)) * ML
    with pytest.raises(LineanalogError, match="end of ejection cannot be found.*stretch method"):
        rescale_inflow(t, q, heart_rate=1.2)
    out = rescale_inflow(t, q, heart_rate=1.2, method="stretch")
    assert out.after.period == pytest.approx(1 / 1.2, rel=1e-15, abs=0)  # 1 / 1.2, 2 roundings: 1 ε; measured 0


def test_a_heart_rate_too_high_for_the_rule():
    with pytest.raises(LineanalogError, match="leaves no diastole"):
        rescale_inflow(T, Q, stroke_volume=200 * ML, heart_rate=160 / 60)  # systole 0.386 s of a 0.375 s beat
    with pytest.raises(LineanalogError, match="before the peak flow"):
        rescale_inflow(T, Q, stroke_volume=1 * ML, heart_rate=200 / 60)  # ejection by the rule shorter than 0.1 s


def test_a_beat_without_a_positive_volume_is_refused():
    with pytest.raises(LineanalogError, match="stroke volume is -"):
        rescale_inflow(T, -Q, heart_rate=1.2, method="stretch")
