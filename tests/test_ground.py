"""Drones parked side by side in the hangar are not a conflict; a drone flying
into a parked one is."""

from daemon.config import config_from_dict
from daemon.mav.units import plot_from_global_position_int
from daemon.scan import ScanLoop
from tests.mavlink_fixtures import ORIGIN, gpi

SITE = {"origin_lat_deg": ORIGIN[0], "origin_lon_deg": ORIGIN[1], "origin_alt_m": ORIGIN[2]}


def run(a, b, seconds=6.0, **alerts):
    """a, b: functions t -> (east, north, up, (ve, vn, vu)). Returns the alert events."""
    loop = ScanLoop(["a", "b"], config_from_dict({"site": SITE, "alerts": alerts}))
    events = []
    for k in range(int(seconds * 10)):
        t = k / 10
        for name, where in (("a", a), ("b", b)):
            e, n, u, vel = where(t)
            msg = gpi((100 + t) * 1000, east_m=e, north_m=n, up_m=u, vel_enu=vel)
            loop.tracker.add_plot(name, plot_from_global_position_int(msg), t)
        if k % 2 == 1:
            events += [e for e in loop.scan(t).events if e.event == "alert"]
    return events


def parked(east):
    return lambda t: (east, 0.0, 0.1, (0.0, 0.0, 0.0))


def test_two_drones_parked_3m_apart_raise_nothing():
    assert run(parked(0.0), parked(3.0)) == []


def test_the_ground_rule_can_be_turned_off():
    assert [e.level for e in run(parked(0.0), parked(3.0), ground_height_m=0.0)] == ["warning"]


def test_a_drone_flying_into_a_parked_one_is_warned():
    def flying(t):
        return (30.0 - 5.0 * t, 0.0, 0.3, (-5.0, 0.0, 0.0))  # low, but moving
    events = run(parked(0.0), flying)
    assert events and events[0].level == "warning"


def test_two_drones_hovering_low_and_close_are_warned():
    def hover(east):
        return lambda t: (east, 0.0, 1.0, (0.0, 0.0, 0.0))  # 1 m up: flying
    assert [e.level for e in run(hover(0.0), hover(3.0))] == ["warning"]


def test_a_parked_drone_whose_gps_drifts_is_predicted_where_it_is():
    """PX4 SITL after landing: the parked drone's position drifts at 0.4 m/s towards a
    drone hovering 7 m away at 1 m. The drift is no course: no warning (it was one)."""
    def drifting(t):
        return (0.4 * t, 0.0, 0.1, (0.4, 0.0, 0.0))

    def hovering(t):
        return (7.0, 0.0, 1.0, (0.0, 0.0, 0.0))

    warnings = [e for e in run(drifting, hovering, seconds=4.0)
                if e.level == "warning"]
    assert warnings == []
