"""The site origin when [site] gives none (daemon.tracking.origin): from an autopilot's own
origin or home, else from a fix that can be believed; never from a pre-GPS plot near 0/0,
never across the EKF's altitude datum step, on the ground below a drone first heard in the
air; what waits for it is placed when it comes."""

import logging
from collections import Counter

import pytest

from daemon.config import Config, SiteConfig, config_from_dict
from daemon.mav.units import origin_report, plot_from_global_position_int
from daemon.offline.replay import DroneLog, replay
from daemon.scan import ScanLoop
from daemon.tracking.observations import FenceReport, GpsAccuracy
from daemon.tracking.origin import near_null_island
from daemon.tracking.tracker import Tracker
from tests import others_tlogs as others
from tests.mavlink_fixtures import ORIGIN, gpi

T0 = 1_797_000_000.0


def plot(t_s, msl_m=None, **kw):
    """A plot at an ENU offset; msl_m: its MSL altitude instead (an EKF without its datum
    reports heights about 0 m MSL, its height above home unchanged)."""
    msg = gpi(t_s * 1000, **kw)
    if msl_m is not None:
        msg.alt = round(msl_m * 1000)
    return plot_from_global_position_int(msg)


def gps(fix_type=3, alt_m=ORIGIN[2]):
    return GpsAccuracy(1.0, 1.5, 0.3, None, None, fix_type, alt_m)


def test_a_fix_within_a_kilometre_of_0_0_is_no_fix():
    assert near_null_island(0.0, 0.0) and near_null_island(0.005, -0.005)
    assert not near_null_island(0.01, 0.0) and not near_null_island(*ORIGIN[:2])


def test_an_ekf_creeping_from_0_0_is_no_fix_and_never_the_origin():
    """An autopilot without GPS reports lat/lon creeping away from 0/0: the origin was set
    there and every real position after it was rejected as 14 950 km away."""
    tr = Tracker(["a"], Config())
    for k in range(20):
        assert tr.add_plot("a", plot(1 + k / 10, lat_lon=(k + 1, -(k + 1))), T0 + k / 10) \
            == "no_fix"
    for k in range(5):
        tr.add_plot("a", plot(3 + k / 10, east_m=k * 0.1), T0 + 2 + k / 10)
    assert tr.origin is not None and tr.rejected == Counter(no_fix=20)
    assert tr.origin.lat_deg == pytest.approx(ORIGIN[0], abs=1e-6)


def test_one_drones_pre_gps_plots_do_not_set_the_origin_for_the_others():
    tr = Tracker(["a", "b"], Config())
    for k in range(5):
        tr.add_plot("a", plot(1 + k / 10, lat_lon=(3 * k + 1, 2)), T0 + k / 10)
        tr.add_plot("b", plot(1 + k / 10, east_m=40.0), T0 + k / 10 + 0.01)
    assert tr.origin.source == "b's first settled fix"
    for k in range(3):
        assert tr.add_plot("a", plot(2 + k / 10, east_m=-10.0), T0 + 1 + k / 10) is None
    assert tr.tracks["a"].plots == 3 and tr.rejected == Counter(no_fix=5)


def test_the_origin_waits_for_a_3d_fix_whose_altitude_agrees():
    """Before its EKF origin is set an ArduPilot reports heights about 0 m MSL while its
    GPS says 584 m: an origin there put every later plot 584 m up, rejected as jumps."""
    tr = Tracker(["a"], Config())
    tr.add_accuracy("a", gps(fix_type=1, alt_m=None))
    for k in range(5):
        tr.add_plot("a", plot(1 + k / 10, up_m=0.0, msl_m=0.02), T0 + k / 10)
    assert tr.origin is None
    tr.add_accuracy("a", gps(fix_type=3))
    for k in range(5):
        tr.add_plot("a", plot(2 + k / 10, up_m=0.0, msl_m=0.02), T0 + 1 + k / 10)
    assert tr.origin is None  # a 3-D fix, but 584 m above the plots
    for k in range(5):
        tr.add_plot("a", plot(3 + k / 10, up_m=0.0), T0 + 2 + k / 10)
    assert tr.origin.alt_msl_m == pytest.approx(ORIGIN[2], abs=0.01)
    assert tr.rejected["jump"] == 0


def test_a_drone_first_heard_in_the_air_keeps_the_ground_below_it():
    """Live without [site]'s origin, a drone already flying set the origin 6 m up."""
    tr = Tracker(["a"], Config())
    for k in range(3):
        tr.add_plot("a", plot(1 + k / 10, up_m=6.0), T0 + k / 10)
    assert tr.origin.alt_msl_m == pytest.approx(ORIGIN[2], abs=0.01)
    assert tr.states(T0 + 0.2)[0].pos_m[2] == pytest.approx(6.0, abs=0.05)


def test_the_autopilots_own_origin_or_home_is_the_origin_at_once():
    tr = Tracker(["a"], Config())
    tr.add_origin_report("a", origin_report("HOME_POSITION", 0, 0, 0))  # not a place
    assert tr.origin is None
    tr.add_origin_report("a", origin_report("HOME_POSITION", round(ORIGIN[0] * 1e7),
                                            round(ORIGIN[1] * 1e7), round(ORIGIN[2] * 1000)))
    assert tr.origin.source == "a's HOME_POSITION"
    assert tr.add_plot("a", plot(1.0, east_m=5.0, up_m=2.0), T0) is None
    assert tr.states(T0)[0].pos_m == pytest.approx((5.0, 0.0, 2.0), abs=0.05)


def test_plots_held_for_the_origin_are_taken_in_order_once_it_comes():
    tr = Tracker(["a", "b"], Config(tracker=Config().tracker))
    tr.add_plot("a", plot(1.0, east_m=1.0), T0)
    tr.add_plot("b", plot(1.0, east_m=9.0), T0 + 0.01)
    assert tr.states(T0)[0].status == "waiting"
    tr.add_origin_report("b", origin_report("GPS_GLOBAL_ORIGIN", round(ORIGIN[0] * 1e7),
                                            round(ORIGIN[1] * 1e7), round(ORIGIN[2] * 1000)))
    a, b = tr.states(T0 + 0.01)
    assert a.status == b.status == "ok"
    assert a.pos_m[0] == pytest.approx(1.0, abs=0.05) and b.pos_m[0] == pytest.approx(9.0, abs=0.05)


def test_a_gps_that_never_has_a_3d_fix_gives_an_origin_after_ten_settled_seconds(caplog):
    """A hangar flown on other positioning: the GPS says no fix, the EKF's plots are good."""
    tr = Tracker(["a"], Config())
    tr.add_accuracy("a", gps(fix_type=0, alt_m=None))
    with caplog.at_level(logging.WARNING):
        for k in range(120):
            tr.add_plot("a", plot(1 + k / 10, east_m=0.01 * k), T0 + k / 10)
    assert tr.origin is not None and "no 3-D GPS fix" in tr.origin.source
    assert "site origin from a's first settled fix (no 3-D GPS fix)" in caplog.text


def test_a_drone_far_from_the_origin_is_told_how_far_and_where_the_origin_came_from(caplog):
    tr = Tracker(["a", "b"], Config())
    for k in range(3):
        tr.add_plot("a", plot(1 + k / 10), T0 + k / 10)
    with caplog.at_level(logging.WARNING):
        tr.add_plot("b", plot(1.0, lat_lon=(473_977_000, 85_456_000)), T0 + 1)  # Zurich
    assert tr.rejected["out_of_range"] == 1
    assert "km from the site origin (a's first settled fix), beyond [tracker] max_range_m " \
        "50.0 km" in caplog.text


def test_an_altitude_datum_step_restarts_the_track_instead_of_20_s_of_jumps(caplog):
    tr = Tracker(["a"], Config(site=SiteConfig(*ORIGIN)))
    for k in range(10):  # heights about 0 m MSL, 584 m below the configured origin
        tr.add_plot("a", plot(1 + k / 10, up_m=0.0, msl_m=0.02), T0 + k / 10)
    with caplog.at_level(logging.WARNING):
        for k in range(10):
            assert tr.add_plot("a", plot(2 + k / 10, up_m=0.0), T0 + 1 + k / 10) is None
    assert tr.rejected["jump"] == 0 and "home altitude moved by +584.0 m" in caplog.text
    assert tr.states(T0 + 1.9)[0].pos_m[2] == pytest.approx(0.0, abs=0.1)


def test_a_fence_read_before_the_origin_is_placed_the_moment_it_is_known():
    """Flown on ArduCopter SITL through an exclusion circle 12 s after the daemon started,
    the drone breached its fence with no warning: the fence read before the origin was
    'not used' until the next poll 30 s later."""
    config = config_from_dict({"drones": [{"name": "a"}]})
    loop = ScanLoop(["a"], config)
    circle = (5004, 10.0, ORIGIN[0], ORIGIN[1])  # an exclusion circle of 10 m
    loop.feed("a", FenceReport((circle,), (), None), T0)
    assert loop.fence_status["a"] == "waiting for the site origin"
    for k in range(3):
        loop.feed("a", plot(1 + k / 10, east_m=60.0 - k, up_m=10.0, vel_enu=(-10, 0, 0)),
                  T0 + k / 10)
    assert loop.fence_status["a"] == "1 zones"
    events = [e for k in range(1, 8) for e in loop.scan(T0 + 0.2 + k * 0.25).events]
    assert any(e.event == "alert" and e.zone == "a circle 1" for e in events), events


def test_replay_of_a_log_with_pre_gps_creep_and_the_datum_step(tmp_path, caplog):
    """As a SITL on a slow machine logs it: no fix and 0/0 creep for 8 s, then heights
    about 0 m MSL until its EKF origin is set at 15 s, then the site's altitude."""
    v = others.Vehicle(others.line((0, 0, 0), (0.5, 0, 0)), gps_fix_s=8.0, datum_s=15.0,
                       duration_s=30.0)
    path = others.write(tmp_path / "a.tlog", [v], T0)
    with caplog.at_level(logging.INFO, logger="uav_stca"):
        summary = replay([DroneLog("a", str(path))], Config())
    assert summary["rejected"].keys() <= {"no_fix"}, summary
    assert "site origin from a's first settled fix: -35.36" in caplog.text
    assert "584." in caplog.text.split("site origin from")[1].split("\n")[0]
