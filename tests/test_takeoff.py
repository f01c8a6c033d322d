"""Take-offs as the autopilot flies them (issue 36): the climb from the ground ends at the
take-off height (the ground station's MAV_CMD_NAV_TAKEOFF in the tlog, the mission's
NAV_TAKEOFF, PILOT_TKOFF_ALT / MIS_TAKEOFF_ALT, else [site] takeoff_height_m), so a take-off
under the hangar's ceiling raises nothing; a drone that climbs on through it is still
warned."""

import json

import pytest

from daemon.config import config_from_dict
from daemon.offline.replay import DroneLog, replay
from tests import others_tlogs as others
from tests.mavlink_fixtures import ORIGIN

T0 = 1_797_000_000.0
SITE = {"origin_lat_deg": ORIGIN[0], "origin_lon_deg": ORIGIN[1], "origin_alt_m": ORIGIN[2]}
HANGAR = {"name": "hangar", "kind": "keep-in", "shape": "box", "center_m": [0.0, 0.0, 6.0],
          "size_m": [80.0, 60.0, 12.0]}


def zone_alerts(tmp_path, track, extra=(), motion=None, **site):
    v = others.Vehicle(track, duration_s=30.0, mode=4)  # GUIDED
    path = others.write(tmp_path / "a.tlog", [v], T0, extra=extra)
    doc = {"site": {**SITE, **site}, "zones": [HANGAR]}
    if motion:
        doc["model"] = {"motion": motion}
    events = []
    replay([DroneLog("a", str(path))], config_from_dict(doc), on_event=events.append)
    return [e for e in events if e.event == "alert" and e.zone == "hangar"]


@pytest.mark.parametrize("commanded", [True, False])
def test_a_take_off_under_the_ceiling_raises_nothing(tmp_path, commanded):
    """GUIDED, from the floor to 4 m under a 12 m ceiling at 1.5 m/s: every take-off warned
    of the ceiling at 0.8 m ('6.3 s' to the exit), on real ArduCopter SITL too."""
    extra = [others.takeoff_command(4.8, 4.0)] if commanded else []  # else: to 5 m
    assert zone_alerts(tmp_path, others.climb(4.0), extra) == []


def test_constant_velocity_warns_of_the_same_take_off(tmp_path):
    alerts = zone_alerts(tmp_path, others.climb(4.0), [others.takeoff_command(4.8, 4.0)],
                         motion="constant-velocity")
    assert "warning" in [e.level for e in alerts]


def test_a_drone_climbing_on_through_the_ceiling_is_warned_before_it_leaves(tmp_path):
    alerts = zone_alerts(tmp_path, others.climb(4.0, then_mps=1.5),
                         [others.takeoff_command(4.8, 4.0)])
    warned = [e for e in alerts if e.level == "warning"]
    exit_s = T0 + 5.0 + 1.5 + (12.0 - 1.125) / 1.5  # on the ground 5 s, the ramp, then 1.5 m/s
    assert warned and exit_s - warned[0].time_s > 5.0


def test_the_take_off_height_comes_from_the_command_the_mission_or_the_site(tmp_path):
    """A take-off to 9 m under a 12 m ceiling, its command in the tlog: quiet; without it
    (the site's default 5 m) the climb past 5 m is a climb on, warned of the ceiling."""
    climb = others.climb(9.0)
    assert zone_alerts(tmp_path, climb, [others.takeoff_command(4.8, 9.0)]) == []
    assert zone_alerts(tmp_path, climb) != []
    assert zone_alerts(tmp_path, climb, takeoff_height_m=9.0) == []


def test_a_take_off_past_the_sites_default_height_is_not_held_as_a_climb_on(tmp_path):
    """A take-off to 7 m nobody told (the site's default is 5 m): the climb past 5 m may be
    warned of (it could climb on), but once it brakes it is a take-off ending there, no
    caution after (there was one, until the climb stopped)."""
    assert [e.level for e in zone_alerts(tmp_path, others.climb(7.0))] == ["warning"]


def test_takeoff_height_m_is_checked(tmp_path):
    from daemon.config import ConfigError

    with pytest.raises(ConfigError, match=r"takeoff_height_m = 0.1: must be a number in "
                                          r"\[0.5, 100\]"):
        config_from_dict({"site": {"takeoff_height_m": 0.1}})
    json.dumps(HANGAR)
