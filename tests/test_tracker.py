"""The tracker: every rejection reason, time alignment, reboot, staleness."""

import dataclasses

import pytest

from daemon.config import Config, SiteConfig, TrackerConfig
from daemon.mav.units import plot_from_global_position_int
from daemon.tracking.tracker import Tracker
from tests.mavlink_fixtures import ORIGIN, gpi

SITE = SiteConfig(*ORIGIN)


def make(names=("a",), **tracker):
    cfg = Config(site=SITE, tracker=dataclasses.replace(TrackerConfig(), **tracker))
    return Tracker(list(names), cfg)


def feed(tr, name, t_boot_s, arrival_s, **kw):
    return tr.add_plot(name, plot_from_global_position_int(gpi(t_boot_s * 1000, **kw)), arrival_s)


def state(tr, name, now):
    return next(s for s in tr.states(now) if s.name == name)


def test_accepts_a_plot_and_places_it_in_site_enu():
    tr = make()
    assert feed(tr, "a", 10.0, 1000.0, east_m=12.0, north_m=-3.0, up_m=5.0) is None
    s = state(tr, "a", 1000.0)
    assert s.status == "ok"
    assert s.pos_m == pytest.approx((12.0, -3.0, 5.0), abs=0.02)


def test_no_fix_is_rejected():
    tr = make()
    assert feed(tr, "a", 1.0, 1.0, lat_lon=(0, 0)) == "no_fix"
    assert tr.rejected["no_fix"] == 1
    assert state(tr, "a", 1.0).status == "waiting"


@pytest.mark.parametrize("field,value", [("lat", 91 * 10**7), ("lat", -2**31),
                                          ("lon", 181 * 10**7)])
def test_impossible_coordinates_are_rejected(field, value):
    tr = make()
    msg = gpi(1000, east_m=0)
    setattr(msg, field, value)
    assert tr.add_plot("a", plot_from_global_position_int(msg), 1.0) == "out_of_range"


def test_impossible_altitude_and_speed_are_rejected():
    tr = make()
    msg = gpi(1000)
    msg.alt = -1_000_000_000  # -1e6 m
    assert tr.add_plot("a", plot_from_global_position_int(msg), 1.0) == "out_of_range"
    assert feed(tr, "a", 1.0, 1.0, vel_enu=(200.0, 0, 0)) == "out_of_range"
    # 60 km from the configured site origin is not at this site.
    assert feed(tr, "a", 1.0, 1.0, east_m=60_000.0) == "out_of_range"
    assert tr.rejected["out_of_range"] == 3


def test_duplicate_and_out_of_order():
    tr = make()
    assert feed(tr, "a", 10.0, 100.0) is None
    assert feed(tr, "a", 10.0, 100.1) == "duplicate"
    assert feed(tr, "a", 10.2, 100.2) is None
    assert feed(tr, "a", 10.1, 100.3) == "out_of_order"
    assert dict(tr.rejected) == {"duplicate": 1, "out_of_order": 1}


def test_implausible_jump_is_rejected():
    tr = make(max_speed_mps=30.0, jump_tolerance_m=2.0, velocity="reported")
    assert feed(tr, "a", 10.0, 100.0, east_m=0.0) is None
    # 100 m in 0.1 s: a GPS glitch, not a drone.
    assert feed(tr, "a", 10.1, 100.1, east_m=100.0) == "jump"
    assert feed(tr, "a", 10.2, 100.2, east_m=0.5) is None
    assert state(tr, "a", 100.2).pos_m[0] == pytest.approx(0.5, abs=0.02)


def test_reboot_resets_the_track():
    tr = make()
    for k in range(5):
        assert feed(tr, "a", 500.0 + k * 0.1, 100.0 + k * 0.1, east_m=k) is None
    # time_boot_ms back to 3 s: the autopilot rebooted.
    assert feed(tr, "a", 3.0, 101.0, east_m=6.0) == "reboot"
    # The next plot starts a new time base; the drone is where it can have flown.
    assert feed(tr, "a", 3.1, 101.1, east_m=6.0) is None
    assert state(tr, "a", 101.1).pos_m[0] == pytest.approx(6.0, abs=0.02)
    assert tr.rejected["reboot"] == 1


def test_a_fake_reboot_cannot_teleport_a_track():
    """A forged frame with time_boot_ms 0 restarts the clock; the next forged frame
    100 m away 0.2 s later is still physics-checked, against arrival time."""
    tr = make(max_speed_mps=30.0, velocity="reported")
    for k in range(5):
        feed(tr, "a", 500.0 + k * 0.1, 100.0 + k * 0.1, east_m=k)
    assert feed(tr, "a", 0.0, 100.5, east_m=4.0) == "reboot"
    assert feed(tr, "a", 9.0, 100.6, east_m=104.0) == "jump"
    assert feed(tr, "a", 500.6, 100.7, east_m=4.5) is None  # the real autopilot
    assert state(tr, "a", 100.7).pos_m[0] == pytest.approx(4.5, abs=0.02)


def test_time_boot_running_ahead_of_real_time_is_rejected():
    """A forged frame with time_boot_ms near UINT32 max would otherwise make every
    later genuine plot look 'old', and dodge the jump check with a huge dt."""
    tr = make(velocity="reported")
    feed(tr, "a", 500.0, 100.0, east_m=0.0)
    assert feed(tr, "a", 4294967.0, 100.1, east_m=90.0) == "time_jump"
    assert feed(tr, "a", 500.1, 100.1, east_m=0.5) is None
    # A radio that held plots back and then bursts them is not a time jump.
    assert feed(tr, "a", 504.0, 100.3, east_m=10.0) is None
    assert tr.rejected["time_jump"] == 1


def test_scan_between_a_reboot_and_the_next_plot():
    # Regression: the reset left an "ok" track without arrival time; the scan crashed.
    tr = make()
    feed(tr, "a", 500.0, 100.0, east_m=1.0, vel_enu=(0, 0, 0))
    assert feed(tr, "a", 3.0, 100.1, east_m=1.0) == "reboot"
    assert tr.update_status(100.2) == []
    s = state(tr, "a", 100.2)
    assert s.status == "ok" and s.pos_m[0] == pytest.approx(1.0, abs=0.02)


def test_stale_track_is_lost_then_restored():
    tr = make(stale_after_s=3.0)
    feed(tr, "a", 10.0, 100.0)
    assert tr.update_status(102.9) == []
    assert tr.update_status(103.1) == [("track_lost", "a")]
    assert state(tr, "a", 103.1).status == "lost"
    assert tr.update_status(104.0) == []  # reported once
    # A plot after the loss restores it, as far away as the drone can have flown since
    # (5 s at up to 30 m/s), but not further.
    assert feed(tr, "a", 15.0, 105.0, east_m=300.0) == "jump"
    assert feed(tr, "a", 15.0, 105.0, east_m=140.0) is None
    assert tr.update_status(105.1) == [("track_restored", "a")]
    assert state(tr, "a", 105.1).status == "ok"


def test_asynchronous_plots_are_propagated_to_the_scan_instant():
    # Two drones, each at 10 m/s east, sampled at different instants.
    tr = make(("a", "b"))
    for k in range(5):
        t = k * 0.1
        feed(tr, "a", 50.0 + t, 1000.0 + t + 0.02, east_m=10 * t, vel_enu=(10, 0, 0))
        feed(tr, "b", 7.0 + t + 0.07, 1000.0 + t + 0.07 + 0.02, east_m=10 * (t + 0.07),
             north_m=5, vel_enu=(10, 0, 0))
    now = 1000.5
    a, b = state(tr, "a", now), state(tr, "b", now)
    # Both propagated to t = 0.5 - 0.02 s of latency: the same east coordinate.
    assert a.pos_m[0] == pytest.approx(b.pos_m[0], abs=0.03)
    assert a.pos_m[0] == pytest.approx(10 * 0.48, abs=0.05)
    assert a.age_s == pytest.approx(0.08, abs=0.005)  # last plot arrived 1000.42


def test_latency_jitter_does_not_move_the_plot_time():
    # Arrival jitters between 10 and 60 ms; the track timing follows the least delay.
    tr = make(velocity="reported")
    jitter = [0.01, 0.06, 0.03, 0.01, 0.05, 0.02]
    for k, j in enumerate(jitter):
        feed(tr, "a", 20.0 + k * 0.1, 500.0 + k * 0.1 + j, east_m=10 * k * 0.1,
             vel_enu=(10, 0, 0))
    s = state(tr, "a", 500.6)
    assert s.pos_m[0] == pytest.approx(10 * (0.6 - 0.01), abs=0.03)


@pytest.mark.parametrize("velocity", ["difference", "reported", "filtered"])
def test_every_estimator_finds_a_constant_velocity(velocity):
    tr = make(velocity=velocity)
    for k in range(40):
        t = k * 0.1
        feed(tr, "a", 30.0 + t, 200.0 + t, east_m=3 * t, north_m=-4 * t, vel_enu=(3, -4, 0))
    assert state(tr, "a", 203.9).vel_mps == pytest.approx((3, -4, 0), abs=0.05)


def test_difference_estimator_uses_the_autopilot_clock_not_arrival():
    tr = make(velocity="difference")
    feed(tr, "a", 10.0, 100.0, east_m=0.0)
    # Arrived 0.3 s later but sampled 0.1 s later: 1 m in 0.1 s is 10 m/s.
    feed(tr, "a", 10.1, 100.3, east_m=1.0)
    assert state(tr, "a", 100.3).vel_mps[0] == pytest.approx(10.0, abs=0.2)


def test_uncertainty_grows_with_age():
    tr = make(position_sigma_h_m=1.0, velocity_sigma_mps=0.5)
    feed(tr, "a", 10.0, 100.0)
    fresh, old = state(tr, "a", 100.0), state(tr, "a", 102.0)
    assert fresh.pos_sigma_h_m == pytest.approx(1.0)
    assert old.pos_sigma_h_m > fresh.pos_sigma_h_m + 2 * 0.5 - 1e-9


def test_first_settled_fix_sets_the_origin_when_none_is_configured():
    """The origin is the first of three plots in a row within reach of each other, on the
    ground below it (a drone first heard 10 m up does not lift the ground to its height);
    the plots are held until then and taken as if it had been known."""
    # The raw plot, not a filtered estimate: this test is about the origin.
    tr = Tracker(["a"], Config(tracker=TrackerConfig(velocity="reported")))
    feed(tr, "a", 1.0, 1.0, east_m=30.0, north_m=30.0)
    feed(tr, "a", 1.1, 1.1, east_m=31.0, north_m=30.0)
    assert tr.origin is None and state(tr, "a", 1.1).status == "waiting"
    feed(tr, "a", 1.2, 1.2, east_m=32.0, north_m=30.0)
    assert tr.origin is not None and tr.origin.source == "a's first settled fix"
    assert state(tr, "a", 1.2).pos_m == pytest.approx((2.0, 0, 10.0), abs=0.02)
    assert tr.tracks["a"].plots == 3 and tr.rejected == {}


def test_a_vehicle_whose_time_boot_ms_never_advances_is_timed_by_arrival():
    """MAVSDK's telemetry_server sends time_boot_ms = 0 in every GLOBAL_POSITION_INT."""
    tr = make(velocity="reported", stale_after_s=3.0)
    reasons = [feed(tr, "a", 0.0, 100.0 + k * 0.1, east_m=0.5 * k, vel_enu=(5.0, 0, 0))
               for k in range(40)]
    assert reasons[0] is None and set(reasons[1:12]) == {"frozen_clock"}
    assert reasons[-1] is None  # timed by arrival now
    assert tr.update_status(104.0) == []  # not lost
    assert state(tr, "a", 104.0).pos_m[0] == pytest.approx(0.5 * 39 + 5.0 * 0.1, abs=0.05)


def test_forged_frames_with_the_last_time_boot_do_not_change_the_timing():
    tr = make(velocity="reported")
    for k in range(30):  # a genuine 10 Hz stream, five forgeries after each plot
        t = 500.0 + k * 0.1
        assert feed(tr, "a", t, 100.0 + k * 0.1, east_m=0.1 * k) is None
        for j in range(5):
            feed(tr, "a", t, 100.0 + k * 0.1 + 0.01 * j, east_m=3.0)
    assert not tr.tracks["a"].clock_frozen
