"""The motion estimators (daemon.tracking.motion) on velocities with known acceleration."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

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


def polygon_velocities(speed_mps=3.0, corner_deg=30.0, side_s=2.0, corner_s=0.4, seconds=12.0):
    """A circle flown through waypoints: side_s straight, then corner_deg turned in
    corner_s, over and over (10 Hz velocities, ENU)."""
    course, out = 0.0, []
    rate = math.radians(corner_deg) / corner_s
    for k in range(int(seconds * 10)):
        t = k / 10
        if (t % (side_s + corner_s)) >= side_s:
            course += rate / 10
        out.append((t, (speed_mps * math.cos(course), speed_mps * math.sin(course), 0.0)))
    return out


def test_the_mean_turn_rate_of_a_waypoint_polygon_is_the_circles():
    """30° every 2.4 s is 0.218 rad/s on average, whether the last plot is on a side or
    in a corner (where the 2 s window's rate is up to twice that, and 0 on a side);
    within a third (the 6 s memory holds two or three corners, or parts of them)."""
    est = WindowFilter()
    mean_rps = math.radians(30.0) / 2.4
    rates = []
    for t, v in polygon_velocities():
        m = est.update(t, v, 0.1)
        if t >= 7.0:
            rates.append(m.turn_memory_rps)
    assert all(0.67 * mean_rps <= r <= 1.33 * mean_rps for r in rates)


def test_no_mean_turn_rate_before_the_memory_is_filled_or_when_slow():
    est = WindowFilter()
    m = STILL
    for t, v in polygon_velocities(seconds=3.0):
        m = est.update(t, v, 0.1)
    assert m.turn_memory_rps is None  # 3 s of a 6 s memory
    for k in range(70):  # hovering: no course
        m = est.update(3.0 + k / 10, (0.1, 0.0, 0.0), 0.1)
    assert m.turn_memory_rps is None


def test_a_course_turned_through_the_wrap_is_unwrapped():
    """Clockwise through west (course ±π): the mean rate is -0.2 rad/s, not a jump of 2π."""
    est = WindowFilter()
    m = STILL
    for k in range(80):
        course = 3.6 - 0.2 * (k / 10)  # clockwise from 3.6 rad (atan2: -2.68) through π
        m = est.update(k / 10, (3.0 * math.cos(course), 3.0 * math.sin(course), 0.0), 0.1)
    assert m.turn_memory_rps == pytest.approx(-0.2, rel=0.01)


def test_a_turn_beginning_keeps_its_rate_and_a_polygons_corner_takes_the_mean():
    """The motion model carries on the milder of the recent and the mean turn rate only on
    a circle (the drone turned the same way before the recent window too): a lone turn
    beginning after straight flight (a turn-in at a waypoint) keeps its own rate."""
    from daemon.model.kinematics import turn_and_along
    from daemon.model.motion_models import _milder_turn

    est = WindowFilter()
    course, m = 0.0, STILL
    for k in range(100):  # 8 s straight, then 2 s turning at 0.5 rad/s
        t = k / 10
        course += 0.05 if t >= 8.0 else 0.0
        m = est.update(t, (3.0 * math.cos(course), 3.0 * math.sin(course), 0.0), 0.1)
    vel = (3.0 * math.cos(course), 3.0 * math.sin(course), 0.0)
    omega = turn_and_along(vel, m.accel_mps2, m.mean_speed_mps)[0]
    assert abs(m.turn_before_rps) < 0.01 and m.turn_memory_rps > 0.1
    assert _milder_turn(omega, m.turn_memory_rps, m.turn_before_rps) == omega

    est = WindowFilter()
    peak = (0.0, None)  # the hardest recent rate of the last corners, and its Motion
    for t, v in polygon_velocities():
        m = est.update(t, v, 0.1)
        omega = turn_and_along(v, m.accel_mps2, m.mean_speed_mps)[0]
        if t >= 7.0 and omega > peak[0]:
            peak = (omega, m)
    omega, m = peak
    assert omega > 1.3 * m.turn_memory_rps
    assert _milder_turn(omega, m.turn_memory_rps, m.turn_before_rps) == m.turn_memory_rps


def test_a_lone_corner_flown_is_not_carried_on_once_the_drone_flies_straight():
    """8 s east, 90° left in 1.8 s (a waypoint's corner), then straight north: half a
    second after the corner the 2 s window still holds most of its turn, but its last
    moments do not (turn_share), and the motion model carries no turn on; in the
    corner, the window's rate."""
    from daemon.model.kinematics import turn_and_along
    from daemon.model.motion_models import _milder_turn

    est = WindowFilter()
    course, m, seen = 0.0, STILL, {}
    for k in range(110):
        t = k / 10
        course = min(max(t - 8.0, 0.0) / 1.8, 1.0) * math.pi / 2
        vel = (4.0 * math.cos(course), 4.0 * math.sin(course), 0.0)
        m = est.update(t, vel, 0.1)
        omega = turn_and_along(vel, m.accel_mps2, m.mean_speed_mps)[0]
        seen[k] = (omega, _milder_turn(omega, m.turn_memory_rps, m.turn_before_rps,
                                        m.turn_share))
    in_corner, after = seen[95], seen[103]  # at 9.5 s, and 0.5 s after the corner
    assert in_corner[1] == pytest.approx(in_corner[0], rel=0.05) and in_corner[0] > 0.4
    assert after[0] > 0.3  # the window's rate, lagging
    assert abs(after[1]) < 0.05


@given(st.lists(st.floats(0.05, 0.6), min_size=2, max_size=120),
       st.floats(-0.8, 0.8), st.sampled_from([0.5, 2.0, 3.0]))
def test_the_turn_rate_before_a_while_ago_is_the_rate_up_to_the_last_sample_that_old(
        gaps, turn_rps, before_s):
    from daemon.tracking.motion import TURN_MEMORY_S, _CourseMemory

    memory = _CourseMemory(TURN_MEMORY_S)
    t, course = 100.0, 0.3
    for gap in gaps:
        t += gap
        course += turn_rps * gap
        memory.add(t, (3.0 * math.cos(course), 3.0 * math.sin(course), 0.0))
    samples = list(memory._turned)
    t0, a0 = samples[0]
    limit = samples[-1][0] - before_s
    older = [s for s in samples if s[0] <= limit]
    t1, a1 = older[-1] if older else (t0, a0)
    expected = (None if t1 - t0 < 0.75 * (TURN_MEMORY_S - before_s)
                else (a1 - a0) / (t1 - t0))
    assert memory.turn_rps(before_s=before_s) == expected
