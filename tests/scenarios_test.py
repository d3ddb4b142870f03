import math

import numpy as np
import pytest

from controllers.interface import Measurement
from scenarios.base import ScenarioError
from scenarios.fishhook import Fishhook, RollRateFishhook, fishhook_amplitude_deg


def meas(t: float = 0.0, roll_rate: float = 0.0) -> Measurement:
    z = np.zeros(4)
    return Measurement(t, 22.0, 0.0, 0.0, 0.0, roll_rate, 0.0, 0.0, z, z, z)


# ---------------------------------------------------------------- fixed-timing fishhook


def test_fishhook_timing_points_match_spec():
    f = Fishhook()
    t0 = f.lead_in_s
    # SPEC §5 / paper Fig. 8: +221 deg reached at 221/720 s after the start at 720 deg/s
    t1 = t0 + 221.0 / 720.0
    # ... dwell 250 ms, then to -221 deg at 720 deg/s (442/720 s), hold 3 s
    t2 = t1 + 0.25
    t3 = t2 + 442.0 / 720.0
    t4 = t3 + 3.0
    # ... back to 0 at 45 deg/s (Fig. 8's label): 221/45 s
    t5 = t4 + 221.0 / 45.0
    times = np.array([0.0, t0, t1, t2, t3, t4, t5])
    np.testing.assert_allclose(f.handwheel_deg(times), [0, 0, 221, 221, -221, -221, 0], atol=1e-9)
    # halfway up the first ramp: 110.5 deg at 720 deg/s
    np.testing.assert_allclose(f.handwheel_deg(t0 + 110.5 / 720.0), 110.5, atol=1e-9)
    # the countersteer crosses zero at its midpoint
    np.testing.assert_allclose(f.handwheel_deg(t2 + 221.0 / 720.0), 0.0, atol=1e-9)
    np.testing.assert_allclose(f.handwheel(t1), math.radians(221.0))
    np.testing.assert_allclose(f.duration, t5 + f.tail_s)


def test_fishhook_slopes_are_720_dps():
    f = Fishhook(amplitude_deg=150.0)
    t = np.linspace(f.lead_in_s + 0.01, f.lead_in_s + 150 / 720 - 0.01, 5)
    rate = np.gradient(f.handwheel_deg(t), t)
    np.testing.assert_allclose(rate, 720.0, rtol=1e-9)  # SPEC §5: 720 deg/s


def test_fishhook_right_is_mirror_of_left():
    t = np.linspace(0, 12, 1201)
    left, right = Fishhook(direction="left"), Fishhook(direction="right")
    np.testing.assert_allclose(right.handwheel(t), -left.handwheel(t))
    assert left.handwheel(left.lead_in_s + 0.1) > 0  # left = positive first steer (ISO z up)


def test_fishhook_program_is_handwheel_and_duration_override():
    f = Fishhook(duration_s=4.0)
    prog = f.steer_program()
    for t in (0.0, 0.6, 1.2, 3.0):
        assert prog(t, None) == f.handwheel(t)
    assert f.duration == 4.0


def test_fishhook_amplitude_from_sis():
    # SPEC §5: 221 deg = 6.5 x 34 deg
    np.testing.assert_allclose(fishhook_amplitude_deg(34.0), 221.0)
    with pytest.raises(ScenarioError, match="positive"):
        fishhook_amplitude_deg(-3.0)


@pytest.mark.parametrize(
    "kw, word",
    [
        ({"amplitude_deg": -1.0}, "amplitude_deg must not be negative"),
        ({"amplitude_deg": float("nan")}, "amplitude_deg must be finite"),
        ({"direction": "up"}, "direction must be 'left' or 'right'"),
        ({"rate_dps": 0.0}, "rate_dps must be positive"),
        ({"duration_s": -2.0}, "duration_s must be positive"),
    ],
)
def test_fishhook_refuses_bad_options(kw, word):
    with pytest.raises(ScenarioError, match=word):
        Fishhook(**kw)


# ---------------------------------------------------------------- roll-rate-feedback fishhook


def run_rrf(sc: RollRateFishhook, roll_rate_of_t, dt: float = 0.01):
    prog = sc.steer_program()
    ts = np.arange(0.0, sc.duration, dt)
    out = np.array([prog(t, meas(t, roll_rate_of_t(t))) for t in ts])
    return ts, out, prog


def test_rrf_countersteers_when_roll_rate_falls_to_threshold():
    sc = RollRateFishhook(amplitude_deg=200.0)
    t1 = sc.first_steer_end_s
    # synthetic roll rate: rises then decays linearly through 1.5 deg/s at t1 + 0.4 s
    t_cross = t1 + 0.4

    def rr(t):
        return math.radians(1.5 + 10.0 * (t_cross - t)) if t > sc.lead_in_s else 0.0

    ts, hw, prog = run_rrf(sc, rr, dt=0.001)
    # first step at or after the crossing (1 ms steps)
    assert t_cross <= prog.countersteer_time <= t_cross + 0.0011
    tc = prog.countersteer_time
    # after the trigger: to -200 deg at 720 deg/s (NHTSA fishhook)
    np.testing.assert_allclose(sc.handwheel_deg(tc + 400 / 720, tc), -200.0, atol=1e-9)
    i = np.searchsorted(ts, tc + 0.1)
    np.testing.assert_allclose(np.degrees(hw[i]), 200.0 - 720.0 * (ts[i] - tc), atol=1e-6)


def test_rrf_dwell_bounds():
    sc = RollRateFishhook()
    t1 = sc.first_steer_end_s
    # roll rate already low: countersteer no sooner than the 250 ms minimum dwell
    _, _, prog = run_rrf(sc, lambda t: 0.0, dt=0.001)
    assert t1 + 0.25 <= prog.countersteer_time < t1 + 0.25 + 0.0011
    # roll rate stays high: countersteer at the 1 s maximum dwell
    _, _, prog = run_rrf(sc, lambda t: math.radians(20.0), dt=0.001)
    assert t1 + 1.0 <= prog.countersteer_time < t1 + 1.0 + 0.0011


def test_rrf_right_reads_roll_rate_with_sign():
    # right first steer: outward roll rate is negative (body leans left)
    sc = RollRateFishhook(direction="right")
    t1 = sc.first_steer_end_s
    _, hw, prog = run_rrf(sc, lambda t: math.radians(-20.0), dt=0.001)
    assert prog.countersteer_time >= t1 + 1.0 - 1e-9  # outward rate high: wait to the max
    assert hw.min() < 0 and np.argmin(hw) < np.argmax(hw)  # first steer negative


def test_rrf_programs_are_independent():
    sc = RollRateFishhook()
    a, b = sc.steer_program(), sc.steer_program()
    a(2.0, meas(2.0, 0.0))
    assert a.countersteer_time is not None and b.countersteer_time is None
