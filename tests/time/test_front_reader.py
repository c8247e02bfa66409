"""The front reader on signals whose fronts are known exactly: the reading does not depend on the record's length,
later fronts are found and read, and readings that cannot be made are refused rather than returned.

Every tolerance is derived from the signal: the reading rule fits a Hann-weighted straight line behind the front and
evaluates it at the interpolated arrival t_a, so on a sampled jump its error is the slope behind the jump times
|t_a − t_jump| (at most one sample), plus the line's residual on the curvature, 0.109 |y''| Δ² for a window Δ
(the intercept of a Hann-weighted line fitted to u² over [0, Δ] is −0.217 Δ²).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import cumulative_simpson
from scipy.special import airy

from lineanalog.time.fronts import (
    DEFAULT_RISE_TIMES,
    NO_FRONT,
    RINGING_NOT_SETTLED,
    WINDOW_OFF_RECORD,
    FrontNotFound,
    FrontUnreadable,
    airy_reading_bias,
    find_front,
    find_fronts,
)

DT = 1e-3  # s, the sample spacing of the synthetic records
EPS = np.finfo(float).eps
CURVATURE = 0.109  # |intercept| / Δ² of the Hann-weighted line fitted to u²/2 over [0, Δ]


def step_then_slow_rise(t):
    """A unit step at t = 1 followed by a slow rise of one more: y = 1 + (1 − exp(−(t − 1))) for t ≥ 1, 0 before."""
    return np.where(t >= 1.0, 2.0 - np.exp(-(t - 1.0)), 0.0)


@pytest.mark.parametrize("t_end", [2.0, 3.0, 5.0, 10.0, 30.0])
def test_a_step_then_a_slow_rise_reads_the_step_at_every_record_length(t_end):
    """The jump is 1 whatever the record's length.  Before the reader sized its window from the record's extreme
    this read 0.9993 on a record to t = 3 and 1.885 on one to t = 10 (the window grew with the slow rise)."""
    t = np.arange(0.0, t_end + 0.5 * DT, DT)
    front = find_front(t, step_then_slow_rise(t), before=0.0)
    # the window is ten rise times, the rise one sample (the jump falls between two samples).  The reader's sample
    # interval comes from times up to t_end, rounded by ε t_end each: 2 ε t_end / DT relative (measured 350 ε t_end,
    # 2.3e-12 at t_end = 30; 1e-9 had been set)
    interval = 2 * EPS * t_end / DT
    assert front.rise_time == pytest.approx(DT, rel=interval, abs=0)
    assert front.window == pytest.approx(10 * DT, rel=interval, abs=0)
    # slope 1 behind the jump times |t_a − 1| ≤ DT, plus the curvature residual (y'' = −1 at the jump)
    assert abs(front.amplitude - 1.0) <= DT * 1.0 + CURVATURE * front.window ** 2
    assert abs(front.arrival - 1.0) <= DT
    # and the same reading, to rounding, at every length: only the record near the front is used
    reference = find_front(np.arange(0.0, 2.0 + 0.5 * DT, DT), step_then_slow_rise(np.arange(0.0, 2.0005, DT)),
                           before=0.0)
    # (the times' rounding, ε t_end, moves the arrival and, through the slope 1 behind the jump, the amplitude:
    # 4 ε t_end; measured 1.5ε at t_end = 10; 1e-12 had been set)
    assert front.amplitude == pytest.approx(reference.amplitude, rel=4 * EPS * t_end, abs=0)
    assert front.arrival == pytest.approx(reference.arrival, rel=4 * EPS * t_end, abs=0)


def test_two_steps_with_a_drift_are_both_found_and_read():
    """y = (1 + 0.2 (t − 1)) H(t − 1) + 0.5 H(t − 3): a step of 1 at t = 1 and of 0.5 at t = 3 on a linear drift.
    The line fits are exact on the linear pieces, so the second amplitude is 0.5 to rounding and the first is
    1 − 0.2 |t_a − 1| (the drift extrapolated back to the arrival, at most one sample)."""
    t = np.arange(0.0, 5.0 + 0.5 * DT, DT)
    y = np.where(t >= 1.0, 1.0 + 0.2 * (t - 1.0), 0.0) + np.where(t >= 3.0, 0.5, 0.0)
    fronts = find_fronts(t, y, before=0.0)
    assert [f.status for f in fronts] == ["ok", "ok"]
    first, second = fronts
    assert abs(first.amplitude - 1.0) <= 0.2 * DT and abs(first.arrival - 1.0) <= DT
    assert second.amplitude == pytest.approx(0.5, rel=1e-9)  # 1e-9: rounding in the least-squares fits
    assert abs(second.arrival - 3.0) <= DT
    assert second.before == pytest.approx(1.0 + 0.2 * (second.arrival - 1.0), rel=1e-9)  # the fits, as above
    # a threshold above the second step leaves the first alone
    assert len(find_fronts(t, y, before=0.0, threshold=0.6)) == 1


def _airy_front(zeta):
    """∫_{−ζ}^{∞} Ai: the front of a dispersive ladder (1/3 at ζ = 0, overshoot 27 %, ringing behind)."""
    grid = np.linspace(-30.0, 400.0, 430001)
    values = cumulative_simpson(airy(-grid)[0], dx=grid[1] - grid[0], initial=0.0)
    return np.interp(zeta, grid, values)


def test_two_ringing_fronts_are_read_to_the_airy_bias():
    """Two Airy-integral fronts, +2 at 50 ms (W = 1 ms) and −0.6 at 250 ms (W = 1.5 ms), with ringing behind each:
    both are read to their Airy reading bias, and the second carries at most the first one's ringing envelope at
    the start of its own window (π^{−1/2} ζ^{−3/4} × 2, unaveraged; the Hann average makes it far smaller)."""
    t = np.arange(0.0, 0.45, 2e-5)
    w1, w2 = 1e-3, 1.5e-3
    y = 2.0 * _airy_front((t - 0.05) / w1) - 0.6 * _airy_front((t - 0.25) / w2)
    fronts = find_fronts(t, y, before=0.0)
    assert [f.status for f in fronts] == ["ok", "ok"]
    first, second = fronts
    bias = airy_reading_bias(DEFAULT_RISE_TIMES)
    # 2e-4: the sampling (20 µs on a front 1 ms wide) and the far tail of the first front's ringing
    assert first.amplitude == pytest.approx(2.0 * (1 + bias), rel=2e-4)
    assert abs(first.arrival - 0.05) < 0.02 * w1
    zeta = (second.arrival - second.window - 0.05) / w1
    ringing = 2.0 * np.pi ** -0.5 * zeta ** -0.75
    assert abs(second.amplitude + 0.6 * (1 + bias)) <= ringing
    # the ringing moves the crossing by at most its envelope over the front's slope there, 0.6 Ai(0) / W2
    assert abs(second.arrival - 0.25) <= ringing / (0.6 * airy(0.0)[0] / w2)


def test_the_airy_reading_bias_falls_like_the_cube_of_the_window():
    """The rule's own error on the ladder's front: +0.7 % at ten rise times, eight times less at twenty."""
    # 0.0069 to its two figures, half a unit of the last (measured 0.006895).  The ratio is the leading term's
    # 2³ = 8, moved by the next term of the bias: 7.67 at 10/20, 7.86 at 20/40, tending to 8 as it should; 5 %
    # holds the measured 4.1 % (no closed form of the next term: a measured spread, not a derivation)
    assert airy_reading_bias(10) == pytest.approx(0.0069, abs=5e-5)
    assert airy_reading_bias(10) / airy_reading_bias(20) == pytest.approx(8.0, rel=0.05)
    assert airy_reading_bias(6) < 0.03  # the shortest window reported by default


def test_readings_that_cannot_be_made_are_refused():
    """No front, a window that runs off the record, a front still rising at its end, a window cut below six
    rise times: each raises with its reason, and the refused reading is kept as provisional."""
    t = np.arange(0.0, 2.0, DT)
    with pytest.raises(FrontNotFound, match="does not move") as flat:
        find_front(t, np.zeros_like(t), before=0.0)
    assert flat.value.reason == NO_FRONT
    y = step_then_slow_rise(t)
    with pytest.raises(FrontUnreadable) as cut:  # the step at 1 s and a 10 ms window on a record ending 5 ms later
        find_front(t[t <= 1.005], y[t <= 1.005], before=0.0)
    assert cut.value.reason == WINDOW_OFF_RECORD
    with pytest.raises(FrontUnreadable) as ramp:  # a ramp has no level behind it before the record ends
        find_front(t, np.maximum(t - 0.5, 0.0), before=0.0)
    assert ramp.value.reason == WINDOW_OFF_RECORD
    tr = np.arange(0.0, 0.2, 2e-5)
    ringing = _airy_front((tr - 0.05) / 1e-3)
    with pytest.raises(FrontUnreadable) as short:  # a reflected front due 8 ms after: four rise times
        find_front(tr, ringing, before=0.0, max_window=8e-3)
    assert short.value.reason == RINGING_NOT_SETTLED
    provisional = short.value.front
    # the window is max_window itself (observed exact)
    assert provisional.status == RINGING_NOT_SETTLED and provisional.window == pytest.approx(8e-3, rel=EPS, abs=0)
    assert provisional.amplitude > 1.05  # what it would have reported: the overshoot, several per cent high
    # a window given in seconds is the caller's choice (a refinement study): read, not refused
    assert find_front(tr, ringing, before=0.0, window=8e-3).status == "ok"
    with pytest.raises(FrontUnreadable, match="at least 4 needed") as periods:
        find_front(tr, ringing, before=0.0, ringing_period=5e-3, max_window=15e-3)
    assert periods.value.reason == RINGING_NOT_SETTLED
