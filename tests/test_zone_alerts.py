"""Site zones as an operator meets them: a warning before the drone hits the aircraft on
the stand, leaves the hangar through its ceiling, or sinks below the safe height; none for
a pass well clear, a landing at home or a commanded LAND; only to that drone's operator."""

import pytest

from alerts.operator import OperatorNotifier
from daemon.config import ConfigError, config_from_dict
from daemon.mav.decode import decode
from daemon.scan import ScanLoop
from daemon.service.events import event_to_dict
from tests.mavlink_fixtures import ORIGIN, gpi, heartbeat_mode

SITE = {"origin_lat_deg": ORIGIN[0], "origin_lon_deg": ORIGIN[1], "origin_alt_m": ORIGIN[2]}
FUSELAGE = {"name": "fuselage", "kind": "obstacle", "shape": "box", "center_m": [0.0, 0.0, 2.0],
            "size_m": [30.0, 4.0, 4.0], "heading_deg": 90.0, "margin_m": 1.0}
HANGAR = {"name": "hangar", "kind": "keep-in", "shape": "box", "center_m": [0.0, 0.0, 7.5],
          "size_m": [80.0, 60.0, 15.0], "margin_m": 1.0}
MOTIONS = ["constant-velocity", "manoeuvre+intent"]


def fly(legs, zones, motion, site=None, seconds=None, mode=None):
    """One drone 'alpha' (and a far, parked 'bravo') flown along legs: [(duration s,
    start (e, n, u), velocity (e, n, u))]. Returns (events, notices) of every scan."""
    config = config_from_dict({"site": {**SITE, **(site or {})}, "zones": zones,
                               "model": {"motion": motion}})
    loop = ScanLoop(["alpha", "bravo"], config)
    notifier = OperatorNotifier(config.output, loop.names, config.site.min_height_m or None)
    events, notices = [], []
    t, k = 0.0, 0
    for duration, start, vel in legs:
        steps = round(duration * 10)
        for s in range(steps):
            tt = t + s / 10
            pos = [start[i] + vel[i] * s / 10 for i in range(3)]
            loop.feed("alpha", decode(gpi(1000 * tt + 1000, *pos, vel_enu=vel)), tt)
            loop.feed("bravo", decode(gpi(1000 * tt + 1000, 300.0, 300.0, 0.0)), tt)
            if mode is not None and s % 10 == 0:
                loop.feed("alpha", decode(heartbeat_mode(mode)), tt)
            k += 1
            if k % 2 == 0:
                result = loop.scan(tt + 0.01)
                events += [e for e in result.events if e.zone is not None]
                notices += notifier.notices(result.time_s, result.events, result.alerts_up())
        t += duration
    return events, notices


@pytest.mark.parametrize("motion", MOTIONS)
def test_a_drone_flying_at_the_fuselage_is_warned_before_it_reaches_it(motion):
    # From 30 m south, north at 3 m/s at 2 m: reaches the box (2 m half width + 1 m
    # margin) after 27 m, 9 s.
    events, notices = fly([(12.0, (5.0, -30.0, 2.0), (0.0, 3.0, 0.0))], [FUSELAGE], motion)
    warnings = [e for e in events if e.event == "alert" and e.level == "warning"]
    assert warnings, "no warning before the drone hit the fuselage"
    first = warnings[0]
    assert first.drones == ("alpha",) and first.zone == "fuselage"
    assert first.time_s <= 9.0 - 3.0, "warned less than 3 s before entry"
    row = event_to_dict(first)
    assert row["zone"] == "fuselage" and row["zone_kind"] == "obstacle"
    assert row["drones"] == ["alpha"] and row["time_to_entry_s"] > 0
    texts = [n.text for n in notices if n.kind == "alert"]
    assert all(n.drone == "alpha" for n in notices), "another operator was told"
    assert any(t.startswith("OBSTACLE fuselage ") and "o'clock" in t for t in texts), texts
    assert all(len(n.text) <= 50 for n in notices)


@pytest.mark.parametrize("motion", MOTIONS)
def test_a_pass_alongside_the_fuselage_is_quiet(motion):
    # East along the fuselage 7 m to its north side (2 m half width + 1 m margin: 4 m clear).
    events, _ = fly([(20.0, (-30.0, 7.0, 2.0), (3.0, 0.0, 0.0))], [FUSELAGE], motion)
    assert [e for e in events if e.event == "alert"] == []


@pytest.mark.parametrize("motion", MOTIONS)
def test_a_climb_towards_the_ceiling_is_warned_before_the_drone_leaves_the_hangar(motion):
    events, notices = fly([(10.0, (0.0, 0.0, 4.0), (0.0, 0.0, 1.0))], [HANGAR], motion)
    warnings = [e for e in events if e.event == "alert" and e.level == "warning"]
    assert warnings and warnings[0].zone == "hangar" and warnings[0].zone_kind == "keep-in"
    assert warnings[0].time_s <= 10.0 - 3.0  # the ceiling less 1 m: 14 m, reached at 10 s
    assert any(n.text.startswith("KEEP-IN hangar ceiling ") for n in notices), \
        [n.text for n in notices]


@pytest.mark.parametrize("vel, face", [((4.0, 0.0, 0.0), "east wall"),
                                       ((0.0, -4.0, 0.0), "south wall"),
                                       ((0.0, 0.0, 1.5), "ceiling")])
def test_a_keep_in_notice_names_the_face_the_drone_will_leave_by(vel, face):
    # The hangar: 80 m along north, 60 m along east: 30 m to the east wall, 40 m to the
    # south wall, 10 m below its ceiling less the margin.
    events, notices = fly([(30.0, (0.0, 0.0, 4.0), vel)], [HANGAR], "constant-velocity")
    texts = [n.text for n in notices if n.text.startswith("KEEP-IN")]
    assert texts and all(t.startswith(f"KEEP-IN hangar {face} ") for t in texts), texts


def descent(start_e: float):
    """On the ground at (start_e, 0), climb to 6 m, hover, fly 20 m east, sink at 1 m/s."""
    return [(3.0, (start_e, 0.0, 0.0), (0.0, 0.0, 0.0)),
            (6.0, (start_e, 0.0, 0.0), (0.0, 0.0, 1.0)),
            (2.0, (start_e, 0.0, 6.0), (0.0, 0.0, 0.0)),
            (5.0, (start_e, 0.0, 6.0), (4.0, 0.0, 0.0)),
            (2.0, (start_e + 20.0, 0.0, 6.0), (0.0, 0.0, 0.0)),
            (8.0, (start_e + 20.0, 0.0, 6.0), (0.0, 0.0, -0.6))]


def test_sinking_below_the_safe_height_away_from_home_is_warned():
    events, notices = fly(descent(0.0), [], "constant-velocity", {"min_height_m": 2.0})
    lows = [e for e in events if e.event == "alert" and e.zone_kind == "low"]
    assert lows and lows[0].level == "warning"
    assert lows[0].time_s < 18.0 + (6.0 - 2.0) / 0.6, "warned after the drone sank below"
    assert any(n.text.startswith("LOW 2.0m in ") for n in notices)


def test_taking_off_and_landing_at_home_and_a_commanded_land_are_not_low():
    # Up from home and straight down again at home:
    home = [(3.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), (6.0, (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
            (2.0, (0.0, 0.0, 6.0), (0.0, 0.0, 0.0)), (10.0, (0.0, 0.0, 6.0), (0.0, 0.0, -0.6))]
    events, _ = fly(home, [], "constant-velocity", {"min_height_m": 2.0})
    assert [e for e in events if e.event == "alert"] == []
    # Away from home, but in LAND (ArduCopter mode 9):
    events, _ = fly(descent(0.0), [], "constant-velocity", {"min_height_m": 2.0}, mode=9)
    assert [e for e in events if e.event == "alert"] == []


@pytest.mark.parametrize("zone,needle", [
    ({"name": "z", "shape": "polygon", "vertices_m": [[0, 0], [1, 0]], "lower_m": 0,
      "upper_m": 3}, "'z' vertices_m: 2 distinct vertices; a polygon needs at least 3"),
    ({"name": "z", "shape": "polygon", "vertices_m": [[0, 0], [10, 10], [10, 0], [0, 10]],
      "lower_m": 0, "upper_m": 3}, "'z' vertices_m: the polygon is not simple"),
    ({"name": "z", "shape": "cylinder", "center_m": [0, 0], "radius_m": 2, "lower_m": 4,
      "upper_m": 3}, "'z' lower_m = 4.0: must be below upper_m (3.0)"),
    ({"name": "z", "shape": "box", "center_m": [0, 0, 1], "size_m": [4, 0, 2]},
     "'z' size_m = [4.0, 0.0, 2.0]: must be [length, width, height], each > 0 m"),
    ({"name": "z", "shape": "cylinder", "center_m": [0, 0], "radius_m": 0, "lower_m": 0,
      "upper_m": 3}, "'z' radius_m = 0.0: must be > 0 m"),
    ({"name": "z", "shape": "box", "center_m": [60000, 0, 1], "size_m": [4, 4, 2]},
     "beyond [tracker] max_range_m"),
])
def test_check_config_names_the_zone_and_the_key(zone, needle):
    with pytest.raises(ConfigError) as err:
        config_from_dict({"site": SITE, "zones": [zone]})
    assert any(needle in p for p in err.value.problems), err.value.problems


def test_a_zones_caution_look_ahead_shorter_than_the_warning_it_takes_is_refused():
    # Its own caution look-ahead set, its warning look-ahead the pairs' (10 s): a caution
    # of 5 s would come after the warning. Was accepted (only a zone setting both was
    # checked) and silently taken as 10 s (the scan looks at least as far for a caution).
    zone = {**FUSELAGE, "caution_lookahead_s": 5.0}
    with pytest.raises(ConfigError) as err:
        config_from_dict({"site": SITE, "zones": [zone]})
    assert any("'fuselage' caution_lookahead_s = 5.0: must be >= its warning look-ahead, "
               "here [model] lookahead_s (10.0)" in p for p in err.value.problems)
    config_from_dict({"site": SITE, "zones": [{**zone, "lookahead_s": 4.0}]})  # both its own
    config_from_dict({"site": SITE, "zones": [zone], "model": {"lookahead_s": 5.0}})


def test_zone_names_are_unique_and_degrees_need_an_origin():
    with pytest.raises(ConfigError) as err:
        config_from_dict({"zones": [FUSELAGE, FUSELAGE, {
            "name": "bay", "shape": "polygon", "vertices_deg": [[1, 1], [1, 1.001], [1.001, 1]],
            "lower_m": 0, "upper_m": 5}]})
    problems = "\n".join(err.value.problems)
    assert "name = 'fuselage': names must be unique" in problems
    assert "'bay' vertices_deg: needs the site origin" in problems


def test_a_drones_own_fence_warns_that_drone_only():
    """alpha's autopilot has an exclusion circle ahead of it (read from its fence); bravo
    flies the same way through the same place but its autopilot has no fence there."""
    import pymap3d

    from daemon.site.files import CIRCLE_EXCLUSION
    from daemon.tracking.observations import FenceReport
    from tests.mavlink_fixtures import ORIGIN

    config = config_from_dict({"site": SITE})
    loop = ScanLoop(["alpha", "bravo"], config)
    lat, lon, _ = pymap3d.enu2geodetic(0.0, 20.0, 0.0, *ORIGIN)
    loop.feed("alpha", FenceReport(((CIRCLE_EXCLUSION, 4.0, lat, lon),),
                                   (("FENCE_ENABLE", 1.0), ("FENCE_TYPE", 4.0)), None), 0.0)
    assert "1 zones" in loop.fence_status["alpha"]
    events = []
    for k in range(60):
        t = k / 10
        for name, east in (("alpha", 0.0), ("bravo", 1.0)):
            loop.feed(name, decode(gpi(1000 + 100 * k, east, 3.0 * t, 5.0,
                                       vel_enu=(0.0, 3.0, 0.0))), t)
        if k % 2:
            events += [e for e in loop.scan(t + 0.01).events if e.zone is not None]
    alerts = [e for e in events if e.event == "alert"]
    assert alerts and {e.drones for e in alerts} == {("alpha",)}
    assert alerts[0].zone == "alpha circle 1" and alerts[0].zone_kind == "restricted"


def test_an_unreadable_fence_says_why_and_keeps_the_site_zones():
    from daemon.tracking.observations import FenceReport

    config = config_from_dict({"site": SITE, "zones": [FUSELAGE]})
    loop = ScanLoop(["alpha", "bravo"], config)
    loop.feed("alpha", FenceReport((), (), "no answer for MISSION_COUNT after 3 requests"), 0.0)
    assert loop.fence_status["alpha"] == "not used: no answer for MISSION_COUNT after 3 requests"
    assert [z.name for z in loop.zones] == ["fuselage"]


def head_on_first_alerts(zones, seconds=16.0):
    """Two drones closing head-on at 4 m/s each from 120 m: the time of the first caution
    and of the first warning of the pair."""
    config = config_from_dict({"site": SITE, "zones": zones,
                               "model": {"motion": "constant-velocity"}})
    loop = ScanLoop(["alpha", "bravo"], config)
    first = {}
    for k in range(int(seconds * 10)):
        t = k / 10
        loop.feed("alpha", decode(gpi(1000 + 100 * k, -60.0 + 4.0 * t, 0.0, 6.0,
                                      vel_enu=(4.0, 0.0, 0.0))), t)
        loop.feed("bravo", decode(gpi(1000 + 100 * k, 60.0 - 4.0 * t, 0.0, 6.0,
                                      vel_enu=(-4.0, 0.0, 0.0))), t)
        if k % 2:
            for e in loop.scan(t + 0.01).events:
                if e.event == "alert" and e.zone is None:
                    first.setdefault(e.level, t)
    return first


def test_pairs_inside_an_area_take_its_own_look_aheads():
    """The paper's graded look-ahead: in a busy bay (an `area` with 4 s / 6 s), the pair is
    warned later, within 4 s of entry, not 10 s; an area elsewhere changes nothing."""
    bay = {"name": "busy bay", "kind": "area", "shape": "box", "center_m": [0.0, 0.0, 5.0],
           "size_m": [200.0, 40.0, 20.0], "heading_deg": 90.0, "lookahead_s": 4.0,
           "caution_lookahead_s": 6.0}
    elsewhere = dict(bay, name="far bay", center_m=[0.0, 300.0, 5.0])
    plain = head_on_first_alerts([])
    graded = head_on_first_alerts([bay])
    assert head_on_first_alerts([elsewhere]) == plain
    entry_s = (120.0 - 5.0) / 8.0  # the ellipsoid's 5 m horizontal semi-axis, 8 m/s closing
    assert entry_s - plain["warning"] > 8.0
    assert 2.0 < entry_s - graded["warning"] <= 4.0 + 0.5
    assert entry_s - graded["caution"] <= 6.0 + 0.5


def test_taking_off_from_the_hangar_floor_is_no_keep_in_exit():
    """Found flying real SITL: a drone climbing off the floor of the hangar (a keep-in box
    from 0 m with a 1 m margin) was warned of leaving it, through its floor."""
    legs = [(3.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), (3.0, (0.0, 0.0, 0.0), (0.0, 0.0, 1.0))]
    events, _ = fly(legs, [HANGAR], "constant-velocity")
    # A caution of the ceiling, 13 s ahead at this climb, is right; a warning is not.
    assert [e for e in events if e.event == "alert" and e.level == "warning"] == []


def test_a_zone_alert_up_when_a_reload_removes_the_zone_clears_after_the_hold():
    # The pairs and the zones share one alert engine (alerts.threats): a zone alert whose
    # zone a reload took away is no longer observed, and ends as any alert does. With an
    # engine of the zones' own, stepped only while zones remained, it stayed up for ever.
    with_zone = config_from_dict({"site": SITE, "zones": [FUSELAGE]})
    without = config_from_dict({"site": SITE})
    loop = ScanLoop(["alpha", "bravo"], with_zone)
    events = []
    for k in range(100):  # north at 3 m/s from 30 m south of the fuselage, 5 s, then hover
        t = k / 10
        pos = (5.0, -30.0 + 3.0 * min(t, 5.0), 2.0)
        vel = (0.0, 3.0 if t < 5.0 else 0.0, 0.0)
        loop.feed("alpha", decode(gpi(1000 * t + 1000, *pos, vel_enu=vel)), t)
        loop.feed("bravo", decode(gpi(1000 * t + 1000, 300.0, 300.0, 0.0)), t)
        if k == 50:
            assert ("alpha", "fuselage") in loop.active_alerts()
            loop.reconfigure(without)
        if k % 2 == 0:
            events += loop.scan(t + 0.01).events
    clears = [e for e in events if e.event == "clear" and e.zone == "fuselage"]
    assert [e.reason for e in clears] == ["resolved"]
    assert clears[0].time_s <= 5.0 + without.alerts.hold_s + 0.5
    assert loop.active_alerts() == {}
