"""Intent from telemetry: which messages make a claim, in which frame, and what is refused."""

import dataclasses
import math

import pytest

from daemon.config import Config, ModelConfig, SiteConfig
from daemon.mav.decode import decode
from daemon.mav.units import plot_from_global_position_int
from daemon.tracking.tracker import Tracker
from tests.mavlink_fixtures import (
    COPTER_AUTO,
    COPTER_GUIDED,
    ORIGIN,
    gpi,
    heartbeat_mode,
    mission_current,
    nav_controller,
    position_target,
)

SITE = SiteConfig(*ORIGIN)


def tracker(motion="constant-velocity+intent", altitude_source="msl"):
    cfg = Config(site=dataclasses.replace(SITE, altitude_source=altitude_source),
                 model=ModelConfig(motion=motion))
    tr = Tracker(["a"], cfg)
    tr.add_plot("a", plot_from_global_position_int(gpi(1000, east_m=0, north_m=0, up_m=6)), 1.0)
    return tr


def claim(tr, now=1.5):
    return next(s for s in tr.states(now) if s.name == "a").claim


def test_guided_target_is_a_stop_in_site_enu():
    tr = tracker()
    tr.add_intent("a", decode(heartbeat_mode(COPTER_GUIDED)), 1.0)
    assert tr.add_intent("a", decode(position_target(20.0, -5.0, 8.0)), 1.2) is None
    c = claim(tr)
    assert c.stop
    assert c.target_m == pytest.approx((20.0, -5.0, 8.0), abs=0.02)


def test_auto_waypoint_is_flown_through_unless_it_is_the_last():
    tr = tracker()
    tr.add_intent("a", decode(heartbeat_mode(COPTER_AUTO)), 1.0)
    tr.add_intent("a", decode(mission_current(2, 4)), 1.0)
    tr.add_intent("a", decode(position_target(20.0, 0.0, 6.0)), 1.2)
    assert not claim(tr).stop
    tr.add_intent("a", decode(mission_current(4, 4)), 1.3)
    assert claim(tr).stop


@pytest.mark.parametrize("frame", [3, 6])
def test_relative_altitude_frames_are_placed_above_home(frame):
    tr = tracker()
    tr.add_intent("a", decode(heartbeat_mode(COPTER_GUIDED)), 1.0)
    tr.add_intent("a", decode(position_target(0.0, 10.0, 12.0, frame=frame)), 1.2)
    assert claim(tr).target_m == pytest.approx((0.0, 10.0, 12.0), abs=0.02)


def test_terrain_frame_gives_only_the_horizontal_target():
    tr = tracker()
    tr.add_intent("a", decode(heartbeat_mode(COPTER_GUIDED)), 1.0)
    tr.add_intent("a", decode(position_target(0.0, 10.0, 12.0, frame=11)), 1.2)
    target = claim(tr).target_m
    assert target[:2] == pytest.approx((0.0, 10.0), abs=0.02) and target[2] is None


def test_nav_controller_output_points_at_a_horizontal_target():
    tr = tracker()
    tr.add_intent("a", decode(heartbeat_mode(COPTER_AUTO)), 1.0)
    tr.add_intent("a", decode(nav_controller(90, 30)), 1.2)  # 30 m east
    target = claim(tr).target_m
    assert target[:2] == pytest.approx((30.0, 0.0), abs=0.05) and target[2] is None


def test_the_position_target_is_preferred_to_the_bearing():
    tr = tracker()
    tr.add_intent("a", decode(heartbeat_mode(COPTER_AUTO)), 1.0)
    tr.add_intent("a", decode(nav_controller(90, 30)), 1.2)
    tr.add_intent("a", decode(position_target(0.0, 25.0, 6.0)), 1.2)
    assert claim(tr).target_m[:2] == pytest.approx((0.0, 25.0), abs=0.02)


def claim_after(heartbeat):
    """The claim after a heartbeat and then a position target 20 m east."""
    tr = tracker()
    tr.add_intent("a", decode(heartbeat), 1.0)
    tr.add_intent("a", decode(position_target(20.0, 0.0, 6.0)), 1.2)
    return claim(tr)


@pytest.mark.parametrize("mode", [0, 2, 5, 6, 9, 16, 17])  # stabilize, althold, loiter, ...
def test_other_modes_claim_nothing(mode):
    assert claim_after(heartbeat_mode(mode)) is None


def test_a_mode_change_forgets_the_old_target():
    tr = tracker()
    tr.add_intent("a", decode(heartbeat_mode(COPTER_AUTO)), 1.0)
    tr.add_intent("a", decode(position_target(20.0, 0.0, 6.0)), 1.2)
    tr.add_intent("a", decode(heartbeat_mode(COPTER_GUIDED)), 1.3)
    assert claim(tr) is None


def test_other_autopilots_and_vehicles_claim_nothing():
    # PX4's custom_mode 3 is no mode of its own (main mode 0): ArduCopter's numbers mean
    # nothing there.
    assert claim_after(heartbeat_mode(COPTER_AUTO, autopilot=12)) is None
    assert claim_after(heartbeat_mode(COPTER_AUTO, mav_type=1)) is None  # a plane: other modes
    assert claim_after(heartbeat_mode(COPTER_AUTO)) is not None  # an ArduPilot copter does


def test_a_stale_claim_is_dropped():
    tr = tracker()
    tr.add_intent("a", decode(heartbeat_mode(COPTER_GUIDED)), 1.0)
    tr.add_intent("a", decode(position_target(20.0, 0.0, 6.0)), 1.2)
    assert claim(tr, now=3.1) is not None
    assert claim(tr, now=3.3) is None


def test_a_velocity_target_is_no_destination():
    tr = tracker()
    tr.add_intent("a", decode(heartbeat_mode(COPTER_GUIDED)), 1.0)
    velocity_target = decode(position_target(20.0, 0.0, 6.0, type_mask=0xFFC7))
    assert tr.add_intent("a", velocity_target, 1.2) is None
    assert claim(tr) is None
    assert tr.rejected["bad_intent"] == 0


@pytest.mark.parametrize("msg", [
    position_target(5000.0, 0.0, 6.0),  # 5 km away: not a target at this site
    position_target(0.0, 0.0, 6.0, origin=(0.0, 0.0, 0.0)),  # lat = lon = 0
    nav_controller(90, 5000),
])
def test_impossible_targets_are_counted_and_ignored(msg, caplog):
    tr = tracker()
    tr.add_intent("a", decode(heartbeat_mode(COPTER_GUIDED)), 1.0)
    assert tr.add_intent("a", decode(msg), 1.2) == "bad_intent"
    assert tr.rejected["bad_intent"] == 1
    assert claim(tr) is None
    assert "intent ignored (bad_intent" in caplog.text


def test_a_bad_latitude_is_refused():
    tr = tracker()
    tr.add_intent("a", decode(heartbeat_mode(COPTER_GUIDED)), 1.0)
    msg = position_target(20.0, 0.0, 6.0)
    msg.lat_int = 91 * 10**7
    assert tr.add_intent("a", decode(msg), 1.2) == "bad_intent"


def test_no_claims_without_an_intent_model():
    tr = tracker(motion="constant-velocity")
    tr.add_intent("a", decode(heartbeat_mode(COPTER_GUIDED)), 1.0)
    tr.add_intent("a", decode(position_target(20.0, 0.0, 6.0)), 1.2)
    assert claim(tr) is None


def test_targets_before_the_first_fix_wait():
    cfg = Config(site=SITE, model=ModelConfig(motion="constant-velocity+intent"))
    tr = Tracker(["a"], cfg)
    tr.add_intent("a", decode(heartbeat_mode(COPTER_GUIDED)), 1.0)
    assert tr.add_intent("a", decode(position_target(20.0, 0.0, 6.0)), 1.2) is None
    assert tr.rejected["bad_intent"] == 0


def test_a_drone_in_land_is_predicted_down_to_its_home_height_and_no_further():
    """tail_climb's end: a drone landing (ArduCopter LAND) at 0.5 m/s, 1 m above home.
    The path stops on the ground; straight on (as before), it went on 4 m into the floor,
    and a drone descending 3 m above it at the same rate never closed in: its entry into
    the volume, when the lower one touched down, was warned 1.7 s ahead."""
    import numpy as np

    from daemon.model import motion_models, paths

    tr = Tracker(["a"], Config(site=SITE, model=ModelConfig(motion="manoeuvre+intent")))
    tr.add_intent("a", decode(heartbeat_mode(9)), 0.9)  # LAND
    for k in range(11):
        up = 2.0 - 0.05 * k
        tr.add_plot("a", plot_from_global_position_int(
            gpi(1000 + 100 * k, up_m=up, vel_enu=(0.0, 0.0, -0.5))), 1.0 + 0.1 * k)
    state = next(s for s in tr.states(2.0) if s.name == "a")
    assert state.floor_m == pytest.approx(0.0, abs=0.05)
    p, _ = motion_models.drone_paths([state], "manoeuvre+intent", 3.0)
    at = paths.knots(p, np.linspace(0.0, 10.0, 101))[0]
    assert at[:, 2].min() > -0.1 and abs(at[-1, 2]) < 0.1
    assert at[10, 2] == pytest.approx(state.pos_m[2] - 0.5, abs=0.1)  # descending until then


def test_only_land_has_a_floor():
    tr = tracker("manoeuvre+intent")
    tr.add_intent("a", decode(heartbeat_mode(COPTER_AUTO)), 1.0)
    assert next(s for s in tr.states(1.5) if s.name == "a").floor_m is None


def px4_mode(main, sub=0):
    """A PX4 HEARTBEAT's custom_mode: main mode in bits 16-23, sub mode in 24-31."""
    return heartbeat_mode(main << 16 | sub << 24, autopilot=12)


PX4_MISSION, PX4_HOLD, PX4_LAND = px4_mode(4, 4), px4_mode(4, 3), px4_mode(4, 6)


def test_px4_mission_mode_claims_as_auto_and_stops_on_its_last_item():
    """PX4 in Mission flies as ArduCopter in AUTO: its position target is where it heads,
    a stop on the mission's last item, which PX4's MISSION_CURRENT gives as total - 1
    (it counts no home item)."""
    assert claim_after(PX4_MISSION).stop is False
    tr = tracker()
    tr.add_intent("a", decode(PX4_MISSION), 1.0)
    tr.add_intent("a", decode(mission_current(1, 3)), 1.1)
    tr.add_intent("a", decode(position_target(20.0, 0.0, 6.0)), 1.2)
    assert claim(tr).stop is False
    tr.add_intent("a", decode(mission_current(2, 3)), 1.3)
    assert claim(tr).stop is True


def test_px4_hold_is_a_stop_at_its_target_as_guided():
    """Hold also flies a DO_REPOSITION to its target and stops there."""
    c = claim_after(PX4_HOLD)
    assert c.stop and c.target_m == pytest.approx((20.0, 0.0, 6.0), abs=0.02)


@pytest.mark.parametrize("main,sub", [(4, 2), (4, 5), (6, 0), (2, 0), (3, 0), (1, 0)])
def test_px4_takeoff_return_offboard_and_manual_modes_claim_nothing(main, sub):
    """With a global target (Offboard, main mode 6, claims only its local one: below)."""
    assert claim_after(px4_mode(main, sub)) is None


def test_px4_land_has_a_floor():
    tr = tracker("manoeuvre+intent")
    tr.add_intent("a", decode(PX4_LAND), 1.0)
    assert next(s for s in tr.states(1.5) if s.name == "a").floor_m == pytest.approx(
        0.0, abs=0.05)



def test_px4s_target_with_its_velocity_setpoint_is_still_a_stop():
    """PX4 sends its navigator's waypoint with the velocity setpoint of the moment
    (type_mask 0) in every mode: no setpoint stream, so its last item is a stop (the
    stream rule made every PX4 target a fly-through: stop_short_8m on PX4 warned)."""
    def last_item_claim(heartbeat):
        tr = tracker()
        tr.add_intent("a", decode(heartbeat), 1.0)
        tr.add_intent("a", decode(mission_current(2 if heartbeat is PX4_MISSION else 3, 3)),
                      1.1)
        target = position_target(20.0, 0.0, 6.0, type_mask=0)
        target.vx, target.vy = 0.0, 4.9  # north, east (NED): heading for it at 4.9 m/s
        tr.add_intent("a", decode(target), 1.2)
        return claim(tr)

    assert last_item_claim(PX4_MISSION).stop is True
    assert last_item_claim(heartbeat_mode(COPTER_AUTO)).stop is False  # ArduPilot: a stream


def test_a_landing_drone_is_predicted_to_hold_its_place_horizontally():
    import numpy as np

    from daemon.model import motion_models, paths

    tr = Tracker(["a"], Config(site=SITE, model=ModelConfig(motion="manoeuvre+intent")))
    tr.add_intent("a", decode(PX4_LAND), 0.9)
    for k in range(11):
        tr.add_plot("a", plot_from_global_position_int(
            gpi(1000 + 100 * k, east_m=0.04 * k, up_m=3.0 - 0.05 * k,
                vel_enu=(0.4, 0.0, -0.5))), 1.0 + 0.1 * k)
    state = next(s for s in tr.states(2.0) if s.name == "a")
    p, _ = motion_models.drone_paths([state], "manoeuvre+intent", 3.0)
    at = paths.knots(p, np.linspace(0.0, 10.0, 101))[0]
    assert np.abs(at[:, 0] - state.pos_m[0]).max() < 0.1  # no 4 m drift east


# --- PX4 in Offboard: its target in its local frame ----------------------------------------

PX4_OFFBOARD = px4_mode(6)


def _local_position(time_boot_ms, north_m, east_m, down_m):
    from daemon.mav.dialect import mavlink
    return mavlink.MAVLink_local_position_ned_message(time_boot_ms, north_m, east_m, down_m,
                                                      0, 0, 0)


def _local_target(north_m, east_m, down_m, vel_ned=None, frame=1, time_boot_ms=0):
    from daemon.mav.dialect import mavlink
    mask = 0xFDF8 if vel_ned is None else 0
    vn, ve, vd = vel_ned or (0.0, 0.0, 0.0)
    return mavlink.MAVLink_position_target_local_ned_message(
        time_boot_ms, frame, mask, north_m, east_m, down_m, vn, ve, vd, 0, 0, 0, 0, 0)


def test_local_targets_and_positions_are_decoded_ned_to_enu():
    t = decode(_local_target(13.0, 8.0, -8.0, vel_ned=(1.0, 2.0, -0.5)))
    assert (t.north_m, t.east_m, t.down_m) == (13.0, 8.0, -8.0)
    assert t.moving and t.vel_mps == pytest.approx((2.0, 1.0, 0.5))
    assert decode(_local_target(13.0, 8.0, -8.0, frame=8)) is None  # body frame: no place
    p = decode(_local_position(1500, 3.0, -2.0, -6.0))
    assert p.time_boot_s == 1.5 and (p.north_m, p.east_m, p.down_m) == (3.0, -2.0, -6.0)


def offboard_tracker():
    """A PX4 in Offboard at ENU (0, 0, 6) (its plot at time_boot 1.0 s); its local frame's
    origin at ENU (2, -3, 0)."""
    tr = tracker()
    tr.add_intent("a", decode(PX4_OFFBOARD), 1.0)
    tr.add_intent("a", decode(_local_position(1000, 3.0, -2.0, -6.0)), 1.05)
    return tr


def test_a_px4_in_offboard_claims_its_local_target_placed_by_its_local_frame():
    """PX4 in Offboard sends no global target, only POSITION_TARGET_LOCAL_NED: placed by
    the local position of the same time_boot as a plot, it is a stop (as a GUIDED target),
    even with the velocity setpoint of the moment PX4 sends with it (type_mask 0: on PX4
    SITL, flying to a fixed setpoint); a target that itself moves is a trajectory being
    followed (a script streaming position and velocity), not a stop."""
    tr = offboard_tracker()
    tr.add_intent("a", decode(_local_target(13.0, 8.0, -8.0)), 1.2)
    c = claim(tr)
    assert c.stop and c.target_m == pytest.approx((10.0, 10.0, 8.0), abs=0.02)
    for k, t in enumerate((1.3, 1.4)):  # the same place, PX4's velocity of the moment
        tr.add_intent("a", decode(_local_target(13.0, 8.0, -8.0, vel_ned=(3.0, 0.0, 0.0),
                                                time_boot_ms=1300 + 100 * k)), t)
    assert claim(tr).stop
    for k, t in enumerate((1.5, 1.6)):  # moving north at 3 m/s
        tr.add_intent("a", decode(_local_target(13.0 + 0.3 * k, 8.0, -8.0,
                                                vel_ned=(3.0, 0.0, 0.0),
                                                time_boot_ms=1500 + 100 * k)), t)
    c = claim(tr)
    assert not c.stop and c.target_m == pytest.approx((10.0, 10.3, 8.0), abs=0.02)


def test_a_local_target_is_not_used_unplaced_or_outside_offboard():
    tr = tracker()
    tr.add_intent("a", decode(PX4_OFFBOARD), 1.0)
    tr.add_intent("a", decode(_local_position(1040, 3.0, -2.0, -6.0)), 1.05)  # no plot then
    tr.add_intent("a", decode(_local_target(13.0, 8.0, -8.0)), 1.2)
    assert claim(tr) is None
    tr = offboard_tracker()
    tr.add_intent("a", decode(PX4_HOLD), 1.1)  # Hold reports its target globally
    tr.add_intent("a", decode(_local_target(13.0, 8.0, -8.0)), 1.2)
    assert claim(tr) is None
    tr.add_intent("a", decode(position_target(20.0, 0.0, 6.0)), 1.3)
    assert claim(tr).target_m == pytest.approx((20.0, 0.0, 6.0), abs=0.02)


def test_a_global_target_in_offboard_is_not_used():
    """PX4 sends none in Offboard; one that came would be its navigator's, from before."""
    tr = offboard_tracker()
    tr.add_intent("a", decode(position_target(20.0, 0.0, 6.0)), 1.2)
    assert claim(tr) is None


def test_the_local_frame_is_tied_when_the_local_position_comes_before_its_plot():
    """On PX4 SITL's API link the local position came before the plot of the same
    time_boot 83 times in 89: the plot that follows ties them."""
    tr = tracker()
    tr.add_intent("a", decode(PX4_OFFBOARD), 1.0)
    tr.add_intent("a", decode(_local_position(1100, 3.0, -2.0, -6.0)), 1.05)
    tr.add_intent("a", decode(_local_target(13.0, 8.0, -8.0)), 1.06)
    assert claim(tr) is None  # not yet placed
    tr.add_plot("a", plot_from_global_position_int(gpi(1100, east_m=0, north_m=0, up_m=6)), 1.1)
    tr.add_intent("a", decode(_local_target(13.0, 8.0, -8.0)), 1.2)
    assert claim(tr).target_m == pytest.approx((10.0, 10.0, 8.0), abs=0.02)


def test_targets_are_placed_alike_however_many_were_seen_and_memory_stays_bounded():
    """A target's ENU position is remembered (autopilots repeat it several times a
    second); an autopilot sending endless different targets must not grow that memory,
    and a target placed again after it was forgotten lands where it did."""
    from daemon.tracking.targets import TARGETS_KEPT

    tr = tracker()
    tr.add_intent("a", decode(heartbeat_mode(COPTER_GUIDED)), 1.0)
    tr.add_intent("a", decode(position_target(20.0, -5.0, 8.0)), 1.2)
    first = claim(tr).target_m
    for k in range(TARGETS_KEPT + 50):
        tr.add_intent("a", decode(position_target(0.01 * k, 3.0, 8.0)), 1.2)
        assert len(tr.targets.cache) <= TARGETS_KEPT
    tr.add_intent("a", decode(position_target(20.0, -5.0, 8.0)), 1.3)
    assert claim(tr).target_m == first


def _auto_targets(tr, points, t0=1.0, step_s=0.5):
    tr.add_intent("a", decode(heartbeat_mode(COPTER_AUTO)), t0)
    tr.add_intent("a", decode(mission_current(2, 40)), t0)
    for k, (e, n) in enumerate(points):
        tr.add_intent("a", decode(position_target(e, n, 6.0)), t0 + 0.1 + k * step_s)
    return t0 + 0.1 + (len(points) - 1) * step_s


def _on_circle(radius_m, degrees):
    return [(radius_m * math.cos(math.radians(d)), radius_m * math.sin(math.radians(d)))
            for d in degrees]


def test_waypoints_of_a_circle_flown_as_a_polygon_are_told_without_the_mission():
    """Issue 18: without the mission read, a drone just set off on a circle of 10°
    waypoints was predicted straight on past its next waypoint, off the circle by metres
    within seconds, and warned later than constant velocity. Three waypoints of one
    polygon (equal legs, a gentle corner) tell it: its corner, leg and last course."""
    tr = tracker()
    now = _auto_targets(tr, _on_circle(15.0, [0, 10, 20]))
    c = claim(tr, now + 0.1)
    assert not c.stop and c.then_m == ()
    turn, leg, course = c.polygon
    assert math.degrees(turn) == pytest.approx(10.0, abs=0.1)  # counterclockwise
    assert leg == pytest.approx(2 * 15.0 * math.sin(math.radians(5)), abs=0.02)
    assert math.degrees(course) == pytest.approx(105.0, abs=0.2)  # the chord 10° -> 20°
    tr.add_intent("a", decode(position_target(*_on_circle(15.0, [10])[0], 6.0)), now + 0.2)
    assert claim(tr, now + 0.3).polygon is None  # back to an earlier one: no polygon ends there


def _set_off(vel_enu, at_deg=0.0, radius_m=15.0):
    """A drone at the polygon corner at_deg of a circle of 30° waypoints (legs of 7.8 m)
    with velocity vel_enu (ENU m/s) as AUTO claims the next two corners of it."""
    cfg = Config(site=SITE, model=ModelConfig(motion="constant-velocity+intent"))
    tr = Tracker(["a"], cfg)
    (e, n), = _on_circle(radius_m, [at_deg])
    for k in range(5):  # half a second of plots there
        tr.add_plot("a", plot_from_global_position_int(
            gpi(1000 + 100 * k, east_m=e, north_m=n, up_m=6, vel_enu=vel_enu)), 1.0 + 0.1 * k)
    return tr, _auto_targets(tr, _on_circle(radius_m, [at_deg + 30, at_deg + 60]), t0=1.5)


def test_a_polygon_set_off_on_from_a_hover_is_told_at_its_first_corner():
    """In AUTO a copter hovers only at a mission item: where it hovered as its first
    waypoint was claimed is the corner it set off from, so a circle of waypoints is told
    from that and the next two corners, at the first corner (issue 18: a drone whose
    polygon was told one corner late was predicted straight on past it, and a conflict of
    two drones circling opposite ways was warned of 3 s after constant velocity)."""
    tr, now = _set_off((0.0, 0.0, 0.0))
    turn, leg, _ = claim(tr, now + 0.1).polygon
    assert math.degrees(turn) == pytest.approx(30.0, abs=1.0)
    assert leg == pytest.approx(2 * 15.0 * math.sin(math.radians(15)), abs=0.05)


def test_a_drone_flying_as_its_first_waypoint_is_claimed_sets_off_from_no_corner():
    """Flying (it was heard first mid-leg, or came from GUIDED), where it is says nothing
    of the mission's items: two waypoints are one leg, no polygon yet."""
    tr, now = _set_off((-1.0, 3.0, 0.0))
    assert claim(tr, now + 0.1).polygon is None


def test_a_hover_near_the_first_waypoint_is_not_taken_for_a_corner():
    """A hover closer than HOVER_MIN_LEG_M to the waypoint is not noted: its GPS error
    would turn the corner told from it by a good part of a fine polygon's (10° waypoints,
    legs of 2.6 m)."""
    cfg = Config(site=SITE, model=ModelConfig(motion="constant-velocity+intent"))
    tr = Tracker(["a"], cfg)
    (e, n), = _on_circle(15.0, [0])
    tr.add_plot("a", plot_from_global_position_int(gpi(1000, east_m=e, north_m=n, up_m=6)), 1.0)
    now = _auto_targets(tr, _on_circle(15.0, [10, 20]), t0=1.5)
    assert claim(tr, now + 0.1).polygon is None


@pytest.mark.parametrize("points", [
    [(0.0, 0.0), (40.0, 0.0), (40.0, 8.0)],  # a survey's lane, then its short cross leg
    [(0.0, 0.0), (20.0, 0.0), (34.1, 14.1)],  # a turn-in at 45°, legs of 20 m and 20 m: ok
    [(0.0, 0.0), (20.0, 0.0), (30.0, 17.3)],  # a corner of 60°: not a circle
    [(0.0, 0.0), (20.0, 0.0), (40.0, 0.0)],  # straight on: no corner to go round
])
def test_lanes_sharp_corners_and_straight_lines_are_no_polygon(points):
    tr = tracker()
    now = _auto_targets(tr, points)
    c = claim(tr, now + 0.1)
    if points[2] == (34.1, 14.1):  # equal legs, 45°: the coarsest polygon taken
        assert c.polygon is not None
        return
    assert c.polygon is None
    if points[2] != (40.0, 8.0):  # (a lane and its cross leg: the lane back, below)
        assert c.then_m == ()


@pytest.mark.parametrize("points, back", [
    ([(0.0, 0.0), (40.0, 0.0), (40.0, 8.0)], (0.0, 8.0)),  # a lane east, its cross leg north
    ([(0.0, 30.0), (0.0, 0.0), (-10.0, 0.0)], (-10.0, 30.0)),  # south, then west (right)
    ([(0.0, 0.0), (20.0, 0.0), (20.0, 12.0)], None),  # the legs too alike: a box, a square
    ([(0.0, 0.0), (40.0, 0.0), (44.0, 7.0)], None),  # a corner of 60°: no lane's
    ([(0.0, 0.0), (8.0, 0.0), (8.0, 40.0)], None),  # a cross leg, then a lane: which way next?
])
def test_a_lane_and_its_cross_leg_tell_the_lane_back(points, back):
    """Issue 18: without the mission, a survey drone at the end of its cross leg was
    predicted on past it (straight, or round at its last corner's rate) into the next
    survey's lane, where it turned onto its own: most of the default's false warnings in
    the study's survey lanes. A lane, then a cross leg at about a right angle, tell the next
    leg: the lane flown back, as long (a lawnmower's; a rectangle round an airframe turns
    there the same way). After a cross leg and a lane, a lawnmower and a rectangle turn
    opposite ways: nothing is told."""
    tr = tracker()
    now = _auto_targets(tr, points)
    c = claim(tr, now + 0.1)
    if back is None:
        assert c.then_m == ()
        return
    (x, y, z), = c.then_m
    assert (x, y) == pytest.approx(back, abs=0.05) and z == pytest.approx(6.0, abs=0.05)
    assert not c.stop and not c.then_stop and not c.on_plan


def test_the_polygon_is_forgotten_at_a_mode_change_and_needs_its_own_three_waypoints():
    tr = tracker()
    points = _on_circle(15.0, [0, 10, 20, 30, 40])
    now = _auto_targets(tr, points[:2])
    assert claim(tr, now + 0.1).polygon is None  # two waypoints: one leg, no corner yet
    tr.add_intent("a", decode(heartbeat_mode(COPTER_GUIDED)), now + 0.2)
    tr.add_intent("a", decode(heartbeat_mode(COPTER_AUTO)), now + 0.3)
    tr.add_intent("a", decode(position_target(*points[2], 6.0)), now + 0.4)
    tr.add_intent("a", decode(position_target(*points[3], 6.0)), now + 0.9)
    assert claim(tr, now + 1.0).polygon is None
    tr.add_intent("a", decode(position_target(*points[4], 6.0)), now + 1.4)
    assert claim(tr, now + 1.5).polygon is not None


def test_a_repeated_target_is_the_same_waypoint():
    tr = tracker()
    points = _on_circle(15.0, [0, 0, 0, 10, 10, 20])
    now = _auto_targets(tr, points, step_s=0.25)
    assert claim(tr, now + 0.1).polygon is not None


def test_the_read_mission_takes_precedence_over_the_polygon():
    tr = tracker()
    now = _auto_targets(tr, _on_circle(15.0, [0, 10, 20]))
    tr.add_intent("a", decode(mission_current(40, 40)), now)  # its last item: a stop
    c = claim(tr, now + 0.1)
    assert c.stop and c.polygon is None and c.then_m == ()
