"""The motion estimators (daemon.tracking.motion) on velocities with known acceleration."""

import math

import numpy as np
import pytest

from daemon.model.kinematics import turn_and_along
from daemon.tracking.motion import (
    ESTIMATORS,
    STILL,
    WindowFilter,
    make_motion_filter,
)


def feed(est, accel, seconds=6.0, noise=0.05, rate_hz=10.0, seed=1, v0=(2.0, 0.0, 0.0)):
    rng = np.random.default_rng(seed)
    m = STILL
    for k in range(int(seconds * rate_hz)):
        t = 500.0 + k / rate_hz
        v = [v0[i] + accel[i] * (t - 500.0) + rng.normal(0, noise) for i in range(3)]
        m = est.update(t, tuple(v), 0.1)
    return m


@pytest.mark.parametrize("kind", ESTIMATORS)
def test_a_steady_acceleration_is_found(kind):
    m = feed(make_motion_filter(kind), (0.8, -0.4, 0.5))
    # The IMM mixes in its straight-flight model's zero: it lags (measured: docs/design/).
    assert m.accel_mps2 == pytest.approx((0.8, -0.4, 0.5), abs=0.15 if kind == "window" else 0.3)
    assert m.manoeuvre_p > 0.9


@pytest.mark.parametrize("kind", ESTIMATORS)
def test_straight_steady_flight_is_not_a_manoeuvre(kind):
    est = make_motion_filter(kind)
    ps = []
    rng_seed = 3
    for seed in range(rng_seed, rng_seed + 5):
        ps.append(feed(est, (0.0, 0.0, 0.0), seed=seed).manoeuvre_p)
    assert np.median(ps) < 0.5


def test_a_late_or_repeated_velocity_changes_nothing():
    est = WindowFilter()
    m = feed(est, (1.0, 0.0, 0.0))
    assert est.update(500.0, (50.0, 50.0, 50.0), 0.1) == m


def test_the_window_forgets_what_is_older_than_it():
    est = WindowFilter()
    feed(est, (2.0, 0.0, 0.0), seconds=3.0)
    for k in range(40):  # then steady at the reached speed
        m = est.update(503.0 + k * 0.1, (8.0, 0.0, 0.0), 0.1)
    assert abs(m.accel_mps2[0]) < 1e-6


def test_an_unknown_estimator_is_refused():
    with pytest.raises(ValueError, match="imm"):
        make_motion_filter("kalman")


@pytest.mark.parametrize("vel,accel,turn,along", [
    ((4.0, 0.0, 0.0), (0.0, 1.0, 0.0), 0.25, 0.0),   # east, pulled north: left turn
    ((4.0, 0.0, 0.0), (0.0, -1.0, 0.0), -0.25, 0.0),  # right turn
    ((0.0, 3.0, 0.0), (0.0, -1.5, 0.0), 0.0, -1.5),   # north, braking
    ((0.1, 0.0, 0.0), (2.0, 0.0, 0.0), 0.0, 2.0),     # too slow for a course: no turn
])
def test_turn_and_along(vel, accel, turn, along):
    got_turn, got_along = turn_and_along(vel, accel)
    assert got_turn == pytest.approx(turn) and got_along == pytest.approx(along)


def test_a_circle_is_found_as_a_turn_rate():
    """4 m/s on a 15 m circle: ω = v / r = 0.267 rad/s, counterclockwise."""
    est = WindowFilter()
    v, r = 4.0, 15.0
    m = STILL
    for k in range(60):
        t = k / 10
        a = v / r * t
        m = est.update(t, (-v * math.sin(a), v * math.cos(a), 0.0), 0.1)
    vel = (-v * math.sin(5.9 * v / r), v * math.cos(5.9 * v / r), 0.0)
    assert turn_and_along(vel, m.accel_mps2)[0] == pytest.approx(v / r, rel=0.05)


def test_the_end_of_an_acceleration_is_seen_within_half_a_second():
    """2.5 m/s² for 3 s, then the cruise speed held (a multicopter reaching its waypoint
    speed). Half a second later the estimate has let go of the acceleration: before,
    the 2 s slope still said 2.3 m/s², and the manoeuvre model sped the drone up past
    its cruise speed into a warning for a crossing 8.5 m apart (crossing_miss_12m)."""
    est = WindowFilter()
    m = STILL
    for k in range(30):
        m = est.update(k * 0.1, (0.0, 0.5 + 2.5 * k * 0.1, 0.0), 0.1)
    assert m.accel_mps2[1] == pytest.approx(2.5, abs=0.2)  # still found while it lasts
    for k in range(30, 36):
        m = est.update(k * 0.1, (0.0, 0.5 + 2.5 * 3.0, 0.0), 0.1)
    assert abs(m.accel_mps2[1]) < 0.8
