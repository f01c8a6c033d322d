"""Reading an autopilot's mission (daemon.mav.plan), read-only, against a scripted
autopilot: the whole mission and its WPNAV_* parameters; from a hostile one (endless
counts, items out of order, silence, garbage), a read that ends, in bounded time and
memory, with the reason; and what the plan tells the intent claims: a waypoint the drone
holds at is a stop."""

import math
import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from daemon.mav import plan
from daemon.mav.decode import decode
from daemon.mav.dialect import mavlink
from daemon.tracking import intent
from daemon.tracking.observations import PlanReport
from tests.mavlink_fixtures import COPTER_AUTO, heartbeat_mode, mission_current, position_target
from tests.mission_autopilot import Autopilot as ScriptedAutopilot
from tests.mission_autopilot import run, wire
from tests.test_intent import claim, tracker

WAYPOINT, TAKEOFF, CHANGE_SPEED, LOITER_TIME = 16, 22, 178, 19
# ArduPilot's: home, take-off, a speed change, waypoints (the second held 5 s), a loiter.
MISSION = [(WAYPOINT, 0.0, -35.3632, 149.1652, 0.0), (TAKEOFF, 0.0, 0.0, 0.0, 5.0),
           (CHANGE_SPEED, 1.0, 0.0, 0.0, 0.0), (WAYPOINT, 0.0, -35.3630, 149.1652, 5.0),
           (WAYPOINT, 5.0, -35.3630, 149.1656, 5.0), (WAYPOINT, 0.0, -35.3634, 149.1656, 5.0),
           (LOITER_TIME, 10.0, -35.3634, 149.1652, 5.0), (WAYPOINT, 0.0, -35.3632, 149.1652,
                                                          5.0)]
PARAMS = {"WPNAV_SPEED": 500.0, "WPNAV_ACCEL": 250.0, "WPNAV_SPEED_UP": 250.0,
          "WPNAV_SPEED_DN": 150.0, "WPNAV_RADIUS": 200.0, "PILOT_TKOFF_ALT": 0.0,
          "LOIT_BRK_ACCEL": 250.0, "WPNAV_ACCEL_Z": 100.0}


def Autopilot(items, params, mischief=None):
    """The scripted autopilot (tests.mission_autopilot) answering for its mission."""
    return ScriptedAutopilot(items, params, mischief, random.Random(3), plan.MISSION)


def test_the_whole_mission_and_its_parameters_are_read():
    read, _, _ = run(Autopilot(MISSION, PARAMS))
    assert read.done, read.reason
    assert [item[0] for item in read.items] == list(range(len(MISSION)))
    assert [item[1] for item in read.items] == [m[0] for m in MISSION]
    held = read.items[4]
    assert held[3] == 5.0 and held[7:9] == pytest.approx((-35.3630, 149.1656))
    assert held[9] == 5.0
    assert read.params == PARAMS


def test_the_reader_only_asks():
    autopilot = Autopilot(MISSION, PARAMS)
    run(autopilot)
    assert set(autopilot.sent) <= {"MISSION_REQUEST_LIST", "MISSION_REQUEST_INT",
                                   "MISSION_ACK", "PARAM_REQUEST_READ"}


def test_an_autopilot_without_the_wpnav_parameters_gives_the_mission_alone():
    read, seconds, _ = run(Autopilot(MISSION, {}))
    assert read.done and len(read.items) == len(MISSION) and read.params == {}
    assert seconds < plan.DEADLINE_S


@pytest.mark.parametrize("mischief,needle", [
    ("endless", "MISSION_COUNT 65535: more than 1024 mission items"),
    ("silence", "no answer for MISSION_COUNT after 3 requests"),
    ("no_position", "mission item 0: (123.0, 149.1652) is not a position"),
    ("denied", "the autopilot refused the read (MISSION_ACK type"),
])
def test_a_hostile_autopilot_ends_the_read_with_the_reason(mischief, needle):
    read, seconds, sent = run(Autopilot(MISSION, PARAMS, mischief))
    assert read.failed and needle in read.reason
    assert seconds <= plan.DEADLINE_S + 1 and sent < 50


def test_items_out_of_order_are_asked_for_again():
    read, _, _ = run(Autopilot(MISSION, PARAMS, "out_of_order"))
    assert read.done, read.reason
    assert [item[0] for item in read.items] == list(range(len(MISSION)))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ACK",
                                           "PARAM_VALUE"]),
                          st.integers(0, 70000), st.integers(0, 70000),
                          st.floats(allow_nan=True, allow_infinity=True, width=32),
                          st.integers(-2**31, 2**31 - 1)), max_size=400))
def test_any_stream_of_answers_costs_bounded_memory_and_ends(answers):
    read = plan.PlanRead(1, 1)
    read.start(0.0)
    for k, (kind, a, b, f, x) in enumerate(answers):
        now = k * 0.05
        if kind == "MISSION_COUNT":
            msg = mavlink.MAVLink_mission_count_message(250, 196, a % 65536, b % 3)
        elif kind == "MISSION_ITEM_INT":
            msg = mavlink.MAVLink_mission_item_int_message(
                250, 196, a % 65536, b % 30, b % 65536, 0, 1, f, f, 0, 0, x, x, f, b % 3)
        elif kind == "MISSION_ACK":
            msg = mavlink.MAVLink_mission_ack_message(250, 196, a % 256, b % 3)
        else:
            msg = mavlink.MAVLink_param_value_message(b"WPNAV_SPEED", f, 9, 5, 0)
        read.on_message(wire(msg), now)
        read.tick(now)
        assert len(read.items) <= plan.MAX_ITEMS
    read.tick(plan.DEADLINE_S + 1)
    assert read.done or read.failed


def _items():
    read, _, _ = run(Autopilot(MISSION, PARAMS))
    return tuple(read.items)


def test_the_plan_stops_at_held_waypoints_loiters_and_its_last_item():
    assert intent.plan_stops(_items()) == {4, 6, 7}
    assert intent.plan_stops(()) == frozenset()


def test_a_held_waypoint_in_the_middle_of_the_mission_is_a_stop_once_the_mission_is_read():
    """In AUTO at item 4 (a waypoint held 5 s, not the last): without the mission read it
    may be flown through; with it, the drone is claimed to stop there."""
    tr = tracker()
    tr.add_intent("a", decode(heartbeat_mode(COPTER_AUTO)), 1.0)
    tr.add_intent("a", decode(mission_current(4, 7)), 1.0)
    tr.add_intent("a", decode(position_target(20.0, 0.0, 6.0)), 1.2)
    assert not claim(tr).stop
    tr.add_intent("a", PlanReport(_items(), tuple(PARAMS.items()), None), 1.3)
    assert claim(tr).stop
    tr.add_intent("a", decode(mission_current(5, 7)), 1.4)  # on to the next leg
    assert not claim(tr).stop
    # A mission that could not be read tells nothing.
    tr.add_intent("a", decode(mission_current(4, 7)), 1.45)
    tr.add_intent("a", PlanReport((), (), "no answer for MISSION_COUNT"), 1.45)
    assert not claim(tr).stop


def test_nan_params_are_unchanged_not_garbage():
    items = [(WAYPOINT, math.nan, -35.3632, 149.1652, 5.0)]
    read, _, _ = run(Autopilot(items, PARAMS))
    assert read.done and math.isnan(read.items[0][3])


def test_the_planned_speed_is_the_last_speed_change_before_the_item_else_wpnav_speed():
    state = intent.IntentState()
    items = _items()  # a speed change to 0.0 m/s type 1 at seq 2 is no speed: left out
    with_change = items[:3] + ((3, CHANGE_SPEED, 3, 1.0, 4.0, -1.0, 0.0, 0.0, 0.0, 0.0),) \
        + items[4:]
    state.on_plan(with_change, tuple(PARAMS.items()))
    state.on_mission_current(2, 7)
    assert state.planned_speed_mps() == 5.0  # WPNAV_SPEED 500 cm/s, before the change
    state.on_mission_current(5, 7)
    assert state.planned_speed_mps() == 4.0
    state.on_plan((), ())
    assert state.planned_speed_mps() is None


PX4_PARAMS = {"MPC_XY_CRUISE": 4.0, "MPC_ACC_HOR": 3.0, "MPC_Z_V_AUTO_UP": 3.0,
              "MPC_Z_V_AUTO_DN": 1.0, "NAV_ACC_RAD": 2.0}


def test_a_px4s_mission_is_read_with_its_own_parameters_in_metres_per_second():
    """PX4 has no WPNAV_*: its mission's cruise, climb and descent speeds are MPC_XY_CRUISE
    and MPC_Z_V_AUTO_UP / _DN, already in m/s (WPNAV_* are in cm/s)."""
    px4 = plan.read_for(mavlink.MAV_AUTOPILOT_PX4)
    assert px4 is plan.Px4PlanRead
    assert plan.read_for(mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA) is plan.PlanRead
    assert plan.read_for(None) is plan.PlanRead
    read, seconds, _ = run(Autopilot(MISSION[1:], {**PX4_PARAMS, **PARAMS}), make=px4)
    assert read.done and read.params == PX4_PARAMS  # PX4's asked for, not WPNAV_*
    assert seconds < 5.0
    state = intent.IntentState()
    state.on_plan(read.items, tuple(read.params.items()))
    state.on_mission_current(2, len(read.items))
    assert state.planned_speed_mps() == 4.0
    assert (state.climb_mps, state.descent_mps) == (3.0, 1.0)


def test_unread_vertical_speeds_are_the_autopilots_own_defaults():
    """Where the parameters were not read, the climb and descent speeds are the
    autopilot's defaults: ArduCopter's WPNAV_SPEED_UP / _DN (2.5 / 1.5 m/s), PX4's
    MPC_Z_V_AUTO_UP / _DN (3.0 / 1.5 m/s, as the PX4 SITL reports them). A PX4 used to
    be given ArduCopter's 2.5 m/s, and a climb speeding up in its mission was predicted
    at most at that."""
    ardupilot, px4 = intent.IntentState(), intent.IntentState()
    ardupilot.on_heartbeat(mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, mavlink.MAV_TYPE_QUADROTOR, 3)
    px4.on_heartbeat(mavlink.MAV_AUTOPILOT_PX4, mavlink.MAV_TYPE_QUADROTOR, 4 << 16 | 4 << 24)
    assert (ardupilot.climb_mps, ardupilot.descent_mps) == (2.5, 1.5)
    assert (px4.climb_mps, px4.descent_mps) == (3.0, 1.5)
    px4.on_plan(MISSION[1:], (("MPC_Z_V_AUTO_UP", 2.0),))
    assert (px4.climb_mps, px4.descent_mps) == (2.0, 1.5)  # read; the other unread


def _path_speeds(max_speed_mps):
    """A drone at 3 m/s, speeding up at 2 m/s² towards a waypoint 80 m east in AUTO: its
    predicted speeds over 10 s (the manoeuvre+intent model)."""
    import numpy as np

    from daemon.model import motion_models, paths
    from daemon.model.inputs import DroneState
    from daemon.model.kinematics import Motion

    speeding = Motion((2.0, 0.0, 0.0), (0.1, 0.1, 0.1), 1.0, 0.0, (3.0, 0.0, 0.0))
    claim_ = intent.Claim((80.0, 0.0, 5.0), False, 0.0, max_speed_mps)
    d = DroneState(pos_m=(0.0, 0.0, 5.0), vel_mps=(3.0, 0.0, 0.0), motion=speeding,
                        claim=claim_)
    p, used = motion_models.drone_paths([d], "manoeuvre+intent", 3.0)
    assert used == [True]
    east = paths.knots(p, np.linspace(0.0, 10.0, 101))[0, :, 0]
    return np.diff(east) / 0.1


def test_a_speed_up_in_auto_is_capped_at_the_missions_speed():
    assert _path_speeds(None).max() > 8.0  # carried on for manoeuvre_s: 3 + 2 x 3 m/s
    assert _path_speeds(5.0).max() <= 5.0 + 1e-6
    assert _path_speeds(5.0).max() > 4.9  # ... up to it
    assert _path_speeds(2.0).max() > 8.0  # already faster than the plan: not flying it


def test_a_drone_holding_at_a_mid_mission_waypoint_short_of_another_is_not_warned_for():
    """b flies its mission in AUTO at hovering a from 45 m west; item 4, a waypoint held
    5 s 9 m short of a (not the mission's last), stops it. Without its mission read, that
    waypoint may be flown through, and the default model warns; with it, b is known to
    stop there: no warning. Constant velocity warns either way."""
    from tests.flown import Drone, Leg, closest, config, fly

    def drones(plan_read):
        report = PlanReport(_items(), tuple(PARAMS.items()), None) if plan_read else None
        return [Drone("a", (0.0, 0.0, 6.0)),
                Drone("b", (-45.0, 0.0, 6.0), [Leg((-9.0, 0.0, 6.0), 5.0, True, seq=4,
                                                   total=7, auto=True)],
                      start_s=2.0, plan=report)]

    unread, _, track, times = fly(drones(False), config("manoeuvre+intent"), 30.0)
    read, caution, _, _ = fly(drones(True), config("manoeuvre+intent"), 30.0)
    cv, _, _, _ = fly(drones(True), config("constant-velocity"), 30.0)
    assert closest(track, times, "a", "b")[1] > 1.5  # it did stop outside the volume
    assert unread is not None and cv is not None
    assert read is None


def test_a_streamed_setpoint_that_carries_a_velocity_is_never_a_stop():
    """GUIDED, a position target with its velocity set (an orbit or follow script streaming
    SET_POSITION_TARGET_GLOBAL_INT): a trajectory the drone follows, not a place it stops
    at; the same target without a velocity (ArduCopter's own, 0xFDF8) is a stop."""
    from tests.mavlink_fixtures import COPTER_GUIDED

    tr = tracker()
    tr.add_intent("a", decode(heartbeat_mode(COPTER_GUIDED)), 1.0)
    tr.add_intent("a", decode(position_target(20.0, 0.0, 6.0)), 1.2)
    assert claim(tr).stop
    moving = position_target(20.0, 0.0, 6.0, type_mask=0xFC00 | 0b111000000)  # pos + vel
    moving.vx, moving.vy = 3.0, -1.0
    tr.add_intent("a", decode(moving), 1.3)
    c = claim(tr)
    assert c is not None and not c.stop
    still = position_target(20.0, 0.0, 6.0, type_mask=0xFC00 | 0b111000000)  # vel set, zero
    tr.add_intent("a", decode(still), 1.4)
    assert claim(tr).stop


def test_a_nav_controller_output_with_no_waypoint_distance_is_no_stop_where_the_drone_is():
    """Measured on ArduCopter 4.5 SITL: while a script streams position+velocity setpoints
    in GUIDED, the autopilot sends no POSITION_TARGET_GLOBAL_INT and NAV_CONTROLLER_OUTPUT
    says wp_dist 0. That was read as a GUIDED stop right where the drone is (a plausible
    one at 2 m/s), bending its path to a halt while it flew on; now it claims nothing."""
    from tests.mavlink_fixtures import COPTER_GUIDED, nav_controller

    tr = tracker()
    tr.add_intent("a", decode(heartbeat_mode(COPTER_GUIDED)), 1.0)
    tr.add_intent("a", decode(nav_controller(90.0, 20)), 1.1)
    assert claim(tr) is not None and claim(tr).stop  # a guided waypoint 20 m east
    tr.add_intent("a", decode(nav_controller(90.0, 0)), 1.2)
    assert claim(tr) is None


def _mission_at(points_enu, stop_last=True):
    """PlanReport items for waypoints at ENU points (MSL frame, the fixtures' origin)."""
    import pymap3d

    from tests.mavlink_fixtures import ORIGIN

    items = [(0, WAYPOINT, 0, 0.0, 0.0, 0.0, 0.0, ORIGIN[0], ORIGIN[1], ORIGIN[2])]
    for seq, (e, n, u) in enumerate(points_enu, start=1):
        lat, lon, alt = pymap3d.enu2geodetic(e, n, u, *ORIGIN)
        items.append((seq, WAYPOINT, 0, 0.0, 0.0, 0.0, 0.0, float(lat), float(lon),
                      float(alt)))
    return PlanReport(tuple(items), tuple(PARAMS.items()), None)


def test_a_drone_turning_at_its_missions_corner_is_not_predicted_straight_on_into_another():
    """b flies its mission in AUTO, east along a leg to a corner at (30, 0), then north;
    a hovers 12 m past the corner, on the leg's line. Without the mission read the leg's
    end is flown through and then straight on (the warning: a is on that line); with it,
    the path turns north at the corner, as b does: no warning."""
    from tests.flown import Drone, Leg, closest, config, fly

    def drones(plan_read):
        legs = [Leg((30.0, 0.0, 6.0), 5.0, False, seq=1, total=2, auto=True),
                Leg((30.0, 30.0, 6.0), 5.0, True, seq=2, total=2, auto=True)]
        return [Drone("a", (42.0, 0.0, 6.0)),
                Drone("b", (-30.0, 0.0, 6.0), legs, start_s=2.0,
                      plan=_mission_at([(30.0, 0.0, 6.0), (30.0, 30.0, 6.0)])
                      if plan_read else None)]

    unread, _, track, times = fly(drones(False), config("manoeuvre+intent"), 30.0)
    read, _, _, _ = fly(drones(True), config("manoeuvre+intent"), 30.0)
    assert closest(track, times, "a", "b")[1] > 1.5  # b turned well clear of a
    assert unread is not None
    assert read is None


def test_the_path_along_the_mission_passes_its_next_waypoints():
    """The predicted path (manoeuvre+intent) of a drone at 5 m/s heading for a waypoint
    20 m east, then one 20 m north of it, then a stop 20 m west of that: it rounds each
    corner within a few metres of the waypoint and stops at the last."""
    import numpy as np

    from daemon.model import motion_models, paths
    from daemon.model.inputs import DroneState

    claim_ = intent.Claim((20.0, 0.0, 5.0), False, 0.0, None,
                          ((20.0, 20.0, 5.0), (0.0, 20.0, 5.0)), True)
    d = DroneState(pos_m=(0.0, 0.0, 5.0), vel_mps=(5.0, 0.0, 0.0), motion=None,
                        claim=claim_)
    p, used = motion_models.drone_paths([d], "manoeuvre+intent", 3.0)
    assert used == [True]
    at = paths.knots(p, np.linspace(0.0, 20.0, 401))[0]
    for corner in ((20.0, 0.0), (20.0, 20.0)):
        # The fillet of radius v² / a = 10 m passes 4.1 m inside a right-angled corner.
        assert np.hypot(at[:, 0] - corner[0], at[:, 1] - corner[1]).min() < 4.5
    assert np.hypot(at[-1, 0] - 0.0, at[-1, 1] - 20.0) < 1.5  # stopped at the last
    assert np.hypot(*(at[-1, :2] - at[-20, :2])) < 0.1


class _LinkAutopilot:
    """An ArduCopter as a link hears it: heartbeats and MISSION_CURRENT from 1/1 (MAVLink 2,
    or 1), and the mission read's answers (tests' Autopilot)."""

    def __init__(self, v1: bool = False):
        self.mav = mavlink.MAVLink(None, 1, 1)
        self.v1 = v1
        self.answers = Autopilot(MISSION, PARAMS)

    def frame(self, msg):
        return mavlink.MAVLink(None, 250, 196).parse_char(
            msg.pack(self.mav, force_mavlink1=self.v1))


def _link_and_beats(v1=False):
    import queue

    from daemon.config import DroneConfig
    from daemon.mav.links import Link

    link = Link(DroneConfig(name="alpha", url="udpin:127.0.0.1:1", mission=True,
                            mission_poll_s=10.0), queue.Queue(), lambda: 0.0)
    ap = _LinkAutopilot(v1)
    beat = mavlink.MAVLink_heartbeat_message(2, 3, 0, 3, 4, 3)
    for t in (0.0, 1.0, 2.0):
        link._handle(ap.frame(beat), t)
    return link, ap


def _sent(link):
    out = []
    while not link.writer.outbox.empty():
        out.append(link.writer.outbox.get_nowait()[0])
    return out


def _serve(link, ap, now):
    """Answer what the link asked until it asks nothing more (the read ends)."""
    for _ in range(100):
        asked = _sent(link)
        if not asked:
            return
        for msg in asked:
            for reply in ap.answers.answer(wire(msg)):
                link._handle(ap.frame(reply), now)


def test_the_link_reads_the_mission_at_lock_and_again_when_mission_current_moves_past_it():
    link, ap = _link_and_beats()
    _serve(link, ap, 2.0)
    reports = [obs for _, obs, _ in list(link.inbox.queue) if isinstance(obs, PlanReport)]
    assert len(reports) == 1 and reports[0].reason is None
    assert len(reports[0].items) == len(MISSION) and link.counts["mission_reads"] == 1
    # MISSION_CURRENT at an item the read had: nothing; at one it did not: read again, but
    # not sooner than 2 s after the last read.
    link._handle(ap.frame(mavlink.MAVLink_mission_current_message(3, 7, 3, 1)), 2.5)
    assert not _sent(link)
    link._handle(ap.frame(mavlink.MAVLink_mission_current_message(12, 13, 3, 1)), 3.0)
    assert not _sent(link)
    link._handle(ap.frame(mavlink.MAVLink_mission_current_message(12, 13, 3, 1)), 4.1)
    assert [m.get_type() for m in _sent(link)] == ["MISSION_REQUEST_LIST"]


def test_a_mavlink_1_link_says_why_once_per_poll_not_at_every_mission_current():
    link, ap = _link_and_beats(v1=True)
    reports = [obs for _, obs, _ in list(link.inbox.queue) if isinstance(obs, PlanReport)]
    assert len(reports) == 1 and "MAVLink 1" in reports[0].reason
    for k in range(20):  # MISSION_CURRENT at 2 Hz for 10 s: no read, no new report
        link._handle(ap.frame(mavlink.MAVLink_mission_current_message(5, 7, 3, 1)),
                     2.0 + k * 0.45)
    reports = [obs for _, obs, _ in list(link.inbox.queue) if isinstance(obs, PlanReport)]
    assert len(reports) == 1 and link.counts["mission_unreadable"] == 1


def _mission_path(here, vel, target, then, then_stop=False, seconds=20.0):
    import numpy as np

    from daemon.model import motion_models, paths
    from daemon.model.inputs import DroneState

    claim_ = intent.Claim(target, False, 0.0, None, tuple(then), then_stop)
    d = DroneState(pos_m=here, vel_mps=vel, motion=None, claim=claim_)
    p, used = motion_models.drone_paths([d], "manoeuvre+intent", 3.0)
    return used[0], paths.knots(p, np.linspace(0.0, seconds, 201))[0]


def test_a_mission_that_turns_back_at_a_waypoint_stops_there_first():
    """Out and back (zones_crossing's route): the path does not fly on past the far
    waypoint, nor round it as a corner; it stops at it."""
    import numpy as np

    used, at = _mission_path((0.0, 0.0, 5.0), (5.0, 0.0, 0.0), (40.0, 0.0, 5.0),
                             [(0.0, 0.0, 5.0)])
    assert used and at[:, 0].max() < 40.5
    assert np.hypot(at[-1, 0] - 40.0, at[-1, 1]) < 1.5


def test_passing_the_last_waypoint_but_one_the_path_stops_at_the_missions_last():
    """circling_concentric's end: 1 m short of a waypoint (flown through), the mission's
    last (a stop) 5 m on. The path turns to the last and stops on it; it used to be
    flown past it and on along the estimated turn (a warning against the other drone
    circling outside: the recording replayed to a false warning)."""
    import numpy as np

    used, at = _mission_path((0.0, 0.0, 5.0), (1.7, -1.7, 0.0), (0.7, -0.7, 5.0),
                             [(2.0, -5.0, 5.0)], then_stop=True)
    assert used
    assert np.hypot(at[-1, 0] - 2.0, at[-1, 1] + 5.0) < 1.5
    assert np.hypot(at[:, 0] - 2.0, at[:, 1] + 5.0).min() < 1.5
    assert at[:, 1].min() > -6.5  # not flown on past it


def test_a_climb_straight_up_at_the_next_waypoint_is_predicted_after_the_arrival():
    """tail_climb: level at 2 m towards a waypoint 6 m east, then straight up to 14 m
    there (the mission's last). The path stops below it and climbs at WPNAV_SPEED_UP
    (2.5 m/s) to 14 m, where it stops; it used to stay at 2 m (the vertical leg was
    dropped as a repeated waypoint): the conflict with a drone hovering at 8 m beside
    the climb was warned only once the climb had begun."""
    import numpy as np

    used, at = _mission_path((0.0, 0.0, 2.0), (2.0, 0.0, 0.0), (6.0, 0.0, 2.0),
                             [(6.0, 0.0, 14.0)], then_stop=True, seconds=20.0)
    assert used
    assert np.hypot(at[-1, 0] - 6.0, at[-1, 1]) < 1.5  # stopped below the climb
    times = np.linspace(0.0, 20.0, 201)
    assert abs(at[-1, 2] - 14.0) < 0.5 and at[:, 2].max() < 14.5
    level = times < 3.0  # flying the 6 m at 2 m/s: not yet climbing
    assert np.abs(at[level, 2] - 2.0).max() < 0.2
    reached_8 = times[np.argmax(at[:, 2] >= 8.0)]
    assert 4.0 < reached_8 < 10.0  # 6 m up at up to 2.5 m/s after about 3.5 s level


def test_a_descent_straight_down_at_the_next_waypoint_is_predicted_at_wpnav_speed_dn():
    """zones_crossing's descent below the safe height: at 5 m/s towards a waypoint 20 m
    east at 5 m, then down to 1 m there (a hold). The path stops there and descends at
    up to 1.5 m/s: below 2 m about 7.5 s on (4 s level, 1.6 s braking, 2.6 s down)."""
    import numpy as np

    used, at = _mission_path((0.0, 0.0, 5.0), (5.0, 0.0, 0.0), (20.0, 0.0, 5.0),
                             [(20.0, 0.0, 1.0)], then_stop=True, seconds=15.0)
    assert used
    times = np.linspace(0.0, 15.0, 201)
    assert abs(at[-1, 2] - 1.0) < 0.3 and at[:, 2].min() > 0.7
    assert np.abs(at[times < 4.0, 2] - 5.0).max() < 0.2
    assert 6.0 < times[np.argmax(at[:, 2] <= 2.0)] < 10.0


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.floats(-60, 60), st.floats(-60, 60)), min_size=1, max_size=8),
       st.floats(0.0, 12.0), st.booleans())
def test_any_mission_gives_a_finite_path_without_raising(points, speed, stop):
    """Repeated waypoints, hairpins, short and long legs, any speed: a path, never an
    exception in the scan (the daemon must not crash on a mission it read)."""
    import numpy as np

    target, *then = [(e, n, 5.0) for e, n in points]
    used, at = _mission_path((0.0, 0.0, 5.0), (speed, 0.0, 0.0), target, then, stop)
    assert np.isfinite(at).all()


def test_a_drone_just_past_its_stop_still_stops_there():
    """PX4 stops about 1 m past a waypoint (its acceptance radius), drifting on at
    0.6 m/s: within 2 m of its stop the claim holds and the path stops; it used to be
    dropped for the straight line on (stop_short_8m on PX4: a warning 7.5 m short)."""
    import numpy as np

    from daemon.model import motion_models, paths
    from daemon.model.inputs import DroneState

    claim_ = intent.Claim((0.0, 0.0, 6.0), True, 0.0)
    d = DroneState(pos_m=(1.1, 0.0, 6.0), vel_mps=(0.6, 0.0, 0.0), motion=None,
                        claim=claim_)
    p, used = motion_models.drone_paths([d], "manoeuvre+intent", 3.0)
    at = paths.knots(p, np.linspace(0.0, 20.0, 201))[0]
    assert used == [True] and at[:, 0].max() < 2.0


def test_arrived_above_a_stop_below_the_path_goes_straight_down_now():
    """zones_crossing flown live: at the waypoint above the descent, MISSION_CURRENT moves
    to the stop 4 m below while the drone is still level: the path descends at once (at
    WPNAV_SPEED_DN); it stayed level until the descent showed in the track, and the
    safe-height warning dropped for 0.5 s and came back (2 warnings where 1 was expected)."""
    import numpy as np

    from daemon.model import motion_models, paths
    from daemon.model.inputs import DroneState

    claim_ = intent.Claim((0.5, 0.0, 1.0), True, 0.0)
    d = DroneState(pos_m=(0.0, 0.0, 5.0), vel_mps=(0.3, 0.0, 0.0), motion=None,
                        claim=claim_)
    p, used = motion_models.drone_paths([d], "manoeuvre+intent", 3.0)
    at = paths.knots(p, np.linspace(0.0, 10.0, 101))[0]
    assert used == [True]
    assert at[30, 2] < 2.5 and abs(at[-1, 2] - 1.0) < 0.3  # below 2.5 m within 3 s


def test_within_passing_distance_of_a_waypoint_above_a_descent_the_mission_still_counts():
    """zones_crossing, 7 m before the waypoint above its descent at 4.7 m/s (closer than
    1.5 s of flight): the mission's next item is straight below it, no waypoint ahead to
    fly on to, so the path still stops there and descends. The claim used to be dropped
    for those 2.5 s (the path level and straight on), and flown live the safe-height
    warning dropped to a caution and came back."""
    import numpy as np

    times = np.linspace(0.0, 10.0, 201)
    for here, speed in (((38.1, 0.0, 5.0), 4.7), ((43.6, 0.0, 5.0), 2.6),
                        ((44.9, 0.0, 4.9), 1.1)):
        used, at = _mission_path(here, (speed, 0.0, 0.0), (45.0, 0.0, 5.0),
                                 [(45.0, 0.0, 1.0)], then_stop=True, seconds=10.0)
        assert used, here
        assert at[:, 0].max() < 46.0  # stops there
        assert times[np.argmax(at[:, 2] <= 2.0)] < 6.0, here  # and goes down


def test_slowed_by_a_corner_a_drone_heading_for_its_next_waypoint_speeds_back_up():
    """The alerting study's turn-in: a drone that cruised at 3.4 m/s slows to 1.6 m/s in a
    100° turn towards its next waypoint, 40 m on. Its path speeds back up to 3.4 m/s; it
    used to go on at 1.6 m/s, reaching the other drone's path seconds late, just when the
    other was there (9 of the class's false warnings, constant velocity's 4)."""
    import numpy as np

    from daemon.model import motion_models, paths
    from daemon.model.inputs import DroneState
    from daemon.model.kinematics import Motion

    def path(cruise):
        motion = Motion((0.0, 0.0, 0.0), (0.1, 0.1, 0.1), 0.0, 2.4, (1.0, 2.0, 0.0), cruise)
        d = DroneState(pos_m=(0.0, 0.0, 6.0), vel_mps=(0.0, 1.6, 0.0), motion=motion,
                            claim=intent.Claim((0.0, 40.0, 6.0), False, 0.0))
        p, used = motion_models.drone_paths([d], "manoeuvre+intent", 3.0)
        return used[0], paths.knots(p, np.array([6.0]))[0][0]

    used, at = path(3.4)
    assert used and 15.0 < at[1] < 3.4 * 6.0  # speeding up at 2.5 m/s² to 3.4 m/s
    assert abs(path(None)[1][1] - 1.6 * 6.0) < 0.1  # no cruise known: on at its speed
    assert abs(path(1.7)[1][1] - 1.6 * 6.0) < 0.1  # not slowed: on at its speed


def _on_a_waypoint_circle(radius_m, speed_mps, known, seconds):
    """A drone flying a circle of 10° waypoints anticlockwise, on one of them now (bearing
    -130° from the centre), its claim the next one and known - 1 after it (the mission
    read, in AUTO): how far (m) its predicted path strays from the circle over `seconds`,
    and whether the claim shaped it."""
    import numpy as np

    from daemon.model import motion_models, paths
    from daemon.model.inputs import DroneState

    bearings = np.radians(np.arange(-130.0, 50.0, 10.0))
    points = [(radius_m * math.cos(b), radius_m * math.sin(b), 6.0) for b in bearings]
    here, (target, *then) = points[0], points[1:1 + known]
    course = bearings[0] + math.pi / 2
    claim_ = intent.Claim(target, False, 0.0, speed_mps, tuple(then), on_plan=True,
                          auto=True)
    d = DroneState(pos_m=here, vel_mps=(speed_mps * math.cos(course),
                                             speed_mps * math.sin(course), 0.0),
                        motion=None, claim=claim_)
    p, used = motion_models.drone_paths([d], "manoeuvre+intent", 3.0)
    at = paths.knots(p, np.linspace(0.0, seconds, int(seconds * 10) + 1))[0]
    return float(np.abs(np.hypot(at[:, 0], at[:, 1]) - radius_m).max()), used[0]


def test_on_a_dense_waypoint_circle_the_path_follows_the_waypoints_after_those_it_passes():
    """A 10 m circle flown as 10° waypoints (1.7 m apart) at 2.7 m/s: the drone is about to
    pass its target (1.6 m ahead) and the next one (3.4 m): the path goes on along the
    first one it is not about to pass. It used to look one waypoint ahead only, drop the
    claim when that one was close too, and fly straight off the circle (the study's
    circle-concentric with the mission read: 22 false warnings where 10 without it)."""
    off_m, used = _on_a_waypoint_circle(10.0, 2.7, 9, 4.0)
    assert used and off_m < 0.8  # on the circle


def test_past_the_waypoints_it_knows_of_the_path_turns_on_as_the_mission_did():
    """The claim carries the mission's next intent.MAX_NEXT waypoints: on a 10° circle of
    12 m at 4.9 m/s that is 3.5 s of flight. Past them the path went straight on, off the
    circle into the other drone's (circle-concentric, mission read: 38 false warnings
    in 80); it turns on at the known legs' mean rate."""
    off_m, used = _on_a_waypoint_circle(12.0, 4.9, 1 + intent.MAX_NEXT, 10.0)
    # On the circle for 10 s (straight on past the known waypoints: 6 m off it by then).
    assert used and off_m < 1.5


def test_a_drone_entering_a_leg_far_off_its_heading_is_predicted_to_reach_its_end():
    """The study's survey-lanes, mission read: out of a lane's end at 3.9 m/s, the last
    leg (27 m, to a stop) starts 76° off the drone's heading. The path turns onto the
    line that reaches the stop (tangent to its turn at 2.5 m/s²); it turned onto the
    bearing of the moment and flew beside it, stopping 5 m off, in the next lane, where
    the other survey was (a warning for lanes 10.7 m apart). A waypoint flown through,
    likewise: the path passes it."""
    import numpy as np

    from daemon.model import motion_models, paths
    from daemon.model.inputs import DroneState

    for stop in (True, False):
        claim_ = intent.Claim((-4.1, 0.0, 6.0), stop, 0.0, 4.7, on_plan=stop, auto=True)
        d = DroneState(pos_m=(-8.4, 26.8, 6.0), vel_mps=(3.9, -0.34, 0.0), motion=None,
                            claim=claim_)
        p, used = motion_models.drone_paths([d], "manoeuvre+intent", 3.0)
        at = paths.knots(p, np.linspace(0.0, 12.0, 241))[0]
        assert used == [True]
        assert np.hypot(at[:, 0] + 4.1, at[:, 1]).min() < 0.3, stop  # it gets there
        assert at[:, 0].max() < 0.0, stop  # never out by the turn's radius (6.1 m)


@settings(max_examples=300, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(1.0, 6.0), st.floats(-2.0, 2.0),
       st.floats(5.0, 80.0))
def test_a_turn_onto_a_waypoint_ends_on_the_line_through_it(course, speed, off, dist):
    """Any waypoint up to 115° off the drone's course, outside its turn's circle: the
    path turns at most that far plus a quarter turn and then passes within 0.3 m of it
    (a rounding the other way once made a turn of nearly a full circle possible)."""
    import numpy as np

    from daemon.model import motion_models, paths
    from daemon.model.inputs import DroneState

    bearing = course + off
    target = (dist * math.cos(bearing), dist * math.sin(bearing), 6.0)
    r = speed * speed / motion_models.TURN_ACCEL_MPS2
    side = math.copysign(1.0, off)
    centre = (-side * r * math.sin(course), side * r * math.cos(course))
    if math.hypot(target[0] - centre[0], target[1] - centre[1]) < r + 0.5:
        return  # inside the turn's circle (or nearly): no line through it
    claim_ = intent.Claim(target, False, 0.0, auto=True)
    d = DroneState(pos_m=(0.0, 0.0, 6.0), vel_mps=(speed * math.cos(course),
                                                        speed * math.sin(course), 0.0),
                        motion=None, claim=claim_)
    p, used = motion_models.drone_paths([d], "manoeuvre+intent", 3.0)
    if not used[0]:
        return  # about to pass it (within 1.5 s or 3 m)
    assert abs(p.turn_rps[0, 0]) * p.phase_s[0, 0] <= abs(off) + math.pi / 2 + 1e-6
    at = paths.knots(p, np.linspace(0.0, 2 * dist / speed + 5.0, 2001))[0]
    assert np.hypot(at[:, 0] - target[0], at[:, 1] - target[1]).min() < 0.3


def _out_of_the_corner(claim_, cruise=3.9, seconds=(6.0, 30.0)):
    """The alerting study's turn-in with MISSION_CURRENT streamed: a drone that cruised at
    3.9 m/s comes out of its mission's last corner at 2.2 m/s, still turning (its course
    63° off the bearing to the mission's last item, 40 m north, where it stops). Whether
    the claim shaped its path, and its positions at `seconds`."""
    import numpy as np

    from daemon.model import motion_models, paths
    from daemon.model.inputs import DroneState
    from daemon.model.kinematics import Motion

    turning = Motion((-1.0, 2.0, 0.0), (0.1, 0.1, 0.1), 1.0, 2.4, (2.0, 0.5, 0.0), cruise)
    d = DroneState(pos_m=(0.0, 0.0, 6.0), vel_mps=(2.0, 1.0, 0.0), motion=turning,
                        claim=claim_)
    p, used = motion_models.drone_paths([d], "manoeuvre+intent", 3.0)
    return used[0], paths.knots(p, np.array(seconds))[0]


def test_out_of_its_missions_last_corner_a_drone_turns_onto_the_leg_and_stops_at_its_end():
    """In AUTO, the mission's last item is a stop (MISSION_CURRENT seq == total) whether or
    not the mission was read: just out of the corner, the drone turns onto the leg to it.
    Without the mission read, that claim was dropped for heading 63° off (as a GUIDED
    target would be), and the corner's turn rate carried on: the path circled back into
    the other drone's (the study's turn-in, MISSION_CURRENT streamed: 6 false warnings
    in 20 where constant velocity had none)."""
    used, at = _out_of_the_corner(intent.Claim((0.0, 40.0, 6.0), True, 0.0, auto=True))
    assert used
    assert math.dist(at[1][:2], (0.0, 40.0)) < 2.0  # stopped at the mission's last item
    # A GUIDED stop that far off the drone's heading is no claim (a new target, not yet
    # turned to): as before.
    assert not _out_of_the_corner(intent.Claim((0.0, 40.0, 6.0), True, 0.0))[0]


def test_out_of_its_missions_last_corner_a_drone_speeds_back_up_to_cruise():
    """... and flies the leg back up at its cruise speed (at most the mission's), not on
    at the corner's 2.2 m/s: predicted slow, it reached the other drone's path seconds
    late, just when the other was there."""
    for read in (False, True):
        claim_ = intent.Claim((0.0, 40.0, 6.0), True, 0.0, 3.9 if read else None,
                              on_plan=read, auto=True)
        used, at = _out_of_the_corner(claim_)
        assert used, read
        assert at[0][1] > 14.0, read  # north in 6 s: 2.2 m/s would be 13 m at most
    slow = intent.Claim((0.0, 40.0, 6.0), True, 0.0, 2.5, on_plan=True, auto=True)
    assert _out_of_the_corner(slow)[1][0][1] < 14.0  # the mission flies it at 2.5 m/s


def test_the_cruise_speed_is_the_highest_recent_speed_of_the_last_seconds():
    from daemon.tracking.motion import WindowFilter

    est = WindowFilter()
    for k in range(120):  # 4 s at 3.4 m/s, 1 s slowing to 1.5, then 7 s at 1.5
        t = k * 0.1
        speed = 3.4 if t < 4.0 else max(1.5, 3.4 - 1.9 * (t - 4.0))
        m = est.update(t, (0.0, speed, 0.0), 0.1)
        if t == pytest.approx(6.0):
            assert m.cruise_mps == pytest.approx(3.4, abs=0.05)
    assert m.cruise_mps == pytest.approx(1.5, abs=0.05)  # over 6 s on: what it flies now


def streamed(east_m, north_m, vel_enu):
    """ArduCopter-style POSITION_TARGET_GLOBAL_INT of a streamed setpoint: position and
    velocity set (NED in the message)."""
    msg = position_target(east_m, north_m, 6.0, type_mask=0xFC00 | 0b111000000)
    msg.vx, msg.vy, msg.vz = vel_enu[1], vel_enu[0], -vel_enu[2]
    return msg


def test_a_streamed_setpoints_velocity_is_decoded_to_enu_live_and_from_a_tlog(tmp_path):
    from collections import Counter

    import numpy as np

    from daemon.mav import tlog
    from daemon.mav.decode import position_targets
    from tests.mavlink_fixtures import TlogWriter

    msg = streamed(20.0, 0.0, (-1.0, 3.0, 0.5))  # west 1, north 3, up 0.5 m/s
    live = decode(msg)
    assert live.moving and live.vel_mps == pytest.approx((-1.0, 3.0, 0.5))
    assert decode(position_target(20.0, 0.0, 6.0)).vel_mps is None  # position only
    path = tmp_path / "stream.tlog"
    with TlogWriter(path) as w:
        w.write(1_797_000_000.0, msg)
    counts = Counter()
    ix = tlog.index(path.read_bytes(), counts)
    msgid = mavlink.MAVLINK_MSG_ID_POSITION_TARGET_GLOBAL_INT
    fields, _ = tlog.decode(ix, np.flatnonzero(ix.msgid == msgid), msgid, counts)
    (replayed,) = position_targets(fields)  # (alt as the float32 the frame carries)
    assert replayed.moving and replayed.vel_mps == live.vel_mps


def circle_stream(tr, name="a", radius_m=15.0, speed_mps=4.0, seconds=3.0, t0=1.0):
    """GUIDED, a setpoint streamed counterclockwise round a circle at 4 Hz."""
    from tests.mavlink_fixtures import COPTER_GUIDED

    tr.add_intent(name, decode(heartbeat_mode(COPTER_GUIDED)), t0)
    rate = speed_mps / radius_m
    for k in range(int(seconds * 4)):
        a = rate * k / 4
        vel = (-speed_mps * math.sin(a), speed_mps * math.cos(a), 0.0)
        tr.add_intent(name, decode(streamed(radius_m * math.cos(a), radius_m * math.sin(a),
                                            vel)), t0 + 0.1 + k / 4)
    return rate


def test_a_streamed_setpoint_claims_its_velocity_and_turn_rate():
    tr = tracker()
    rate = circle_stream(tr)
    c = claim(tr)
    assert not c.stop and c.stream_turn_rps == pytest.approx(rate, rel=0.02)
    assert math.hypot(*c.stream_vel_mps[:2]) == pytest.approx(4.0, rel=1e-4)
    from tests.mavlink_fixtures import COPTER_AUTO as AUTO

    tr.add_intent("a", decode(heartbeat_mode(AUTO)), 5.0)  # the script stopped: AUTO
    tr.add_intent("a", decode(position_target(20.0, 0.0, 6.0)), 5.1)
    assert claim(tr).stream_vel_mps is None


def test_a_drone_following_a_streamed_circle_is_predicted_along_it():
    """A drone on its setpoint, 4 m/s round a 15 m circle: predicted 5 s on where the
    setpoint circle takes it (within 1 m), where the straight line is 9 m off it; a drone
    5 m or more from its setpoint is not following it (the kinematic path instead)."""
    import numpy as np

    from daemon.model import motion_models, paths
    from daemon.model.inputs import DroneState

    tr = tracker()
    rate = circle_stream(tr)
    c = claim(tr)
    a = rate * 2.75  # the last setpoint's angle: the drone is on it
    here = (15.0 * math.cos(a), 15.0 * math.sin(a), 6.0)
    d = DroneState(pos_m=here, vel_mps=c.stream_vel_mps, motion=None, claim=c)
    p, used = motion_models.drone_paths([d], "manoeuvre+intent", 3.0)
    at = paths.knots(p, np.array([5.0]))[0][0]
    b = a + rate * 5.0
    assert used[0] and math.dist(at[:2], (15.0 * math.cos(b), 15.0 * math.sin(b))) < 1.0
    away = DroneState(pos_m=(here[0] + 5.5, here[1], 6.0), vel_mps=c.stream_vel_mps,
                           motion=None, claim=c)
    assert motion_models.drone_paths([away], "manoeuvre+intent", 3.0)[1] == [False]


def test_a_drone_speeding_up_after_its_setpoint_that_just_set_off_is_predicted_along_it():
    """An orbit script starting: the setpoint sets off at 4 m/s and the drone, 3 m behind
    it on its course, is still at 2 m/s (study, setpoint-opposite: the claim used to be
    dropped for the 2 m/s gap, and the kinematic path's turn the wrong way made the warning
    up at entry 2 scans later than constant velocity's). Predicted along the setpoint's
    circle, speeding up to its speed; a drone as far from the setpoint's velocity but
    flying 40 degrees off its course is not following it."""
    import numpy as np

    from daemon.model import motion_models, paths
    from daemon.model.inputs import DroneState

    tr = tracker()
    rate = circle_stream(tr)
    c = claim(tr)
    a = rate * 2.75 - 3.0 / 15.0  # 3 m behind the last setpoint, on the circle
    here = (15.0 * math.cos(a), 15.0 * math.sin(a), 6.0)
    slow = tuple(0.5 * v for v in c.stream_vel_mps)  # 2 m/s on the setpoint's course
    d = DroneState(pos_m=here, vel_mps=slow, motion=None, claim=c)
    p, used = motion_models.drone_paths([d], "manoeuvre+intent", 3.0)
    assert used[0] and p.turn_rps[0, -1] == pytest.approx(rate, rel=0.02)
    # 5 s on: 2.4 m speeding up to 4 m/s at 2.5 m/s², then 16.8 m, along the circle; the
    # path turns at the setpoint's rate from the slower speed, so it runs a little inside.
    at = paths.knots(p, np.array([5.0]))[0][0]
    b = a + 19.2 / 15.0
    on_circle = (15.0 * math.cos(b), 15.0 * math.sin(b))
    straight = (here[0] + 5.0 * slow[0], here[1] + 5.0 * slow[1])
    assert math.dist(at[:2], on_circle) < 5.0 < 9.0 < math.dist(straight, on_circle)
    off = math.radians(40.0)
    ve, vn = slow[0], slow[1]
    turned = (ve * math.cos(off) - vn * math.sin(off), ve * math.sin(off) + vn * math.cos(off),
              0.0)
    away = DroneState(pos_m=here, vel_mps=turned, motion=None, claim=c)
    assert motion_models.drone_paths([away], "manoeuvre+intent", 3.0)[1] == [False]


def test_close_to_its_missions_stop_past_dense_waypoints_a_drone_stops_there():
    """10° waypoints of a 9 m circle (1.6 m apart) at 4.5 m/s, the mission's stop (its last
    item) four waypoints on, 6.2 m away: the drone is about to pass all four (closer than
    1.5 s of flight). The path stops at the last one; the claim used to be dropped for having
    no waypoint left it was not about to pass, and the turn rate flew the path on round
    the circle into the other drone's (the study's circle-crossing with the mission read,
    the warning lowered and raised again while the drones converged: 5 -> 3)."""
    import numpy as np

    from daemon.model import motion_models, paths
    from daemon.model.inputs import DroneState

    bearings = np.radians(np.arange(-130.0, -80.0, 10.0))
    points = [(9.0 * math.cos(b), 9.0 * math.sin(b), 6.0) for b in bearings]
    here, target, *then = points[:5]
    course = bearings[0] + math.pi / 2
    claim_ = intent.Claim(target, False, 0.0, 4.5, tuple(then), then_stop=True,
                          on_plan=True, auto=True)
    d = DroneState(pos_m=here, vel_mps=(4.5 * math.cos(course), 4.5 * math.sin(course),
                                             0.0),
                        motion=None, claim=claim_)
    p, used = motion_models.drone_paths([d], "manoeuvre+intent", 3.0)
    at = paths.knots(p, np.array([3.0, 6.0]))[0]
    assert used[0]
    assert math.dist(at[0][:2], points[4][:2]) < 1.5 and np.allclose(at[0], at[1])
