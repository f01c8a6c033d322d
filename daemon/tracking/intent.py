"""Intent: where a drone's autopilot says it is going, read passively from its telemetry.

ArduCopter streams, unasked beyond the usual data streams (decoded at the edge into
daemon.tracking.observations types):
- HEARTBEAT: the flight mode (custom_mode: 3 AUTO, 4 GUIDED);
- POSITION_TARGET_GLOBAL_INT: the position controller's destination in AUTO and
  GUIDED (lat/lon 1e-7 deg, alt m in coordinate_frame; type_mask bits 0-2 clear when
  the position is set);
- NAV_CONTROLLER_OUTPUT: target_bearing (deg) and wp_dist (m, horizontal) to it;
- MISSION_CURRENT: seq and total (on the last item, seq == total).

PX4 streams HEARTBEAT (its main and sub mode), POSITION_TARGET_GLOBAL_INT (1 Hz on a
ground station's link, 10 Hz on an Onboard one; not in Offboard; its navigator's current
waypoint, always with the velocity setpoint of the moment) and MISSION_CURRENT (on
the last item, seq == total - 1), and no NAV_CONTROLLER_OUTPUT on a multicopter. Each
autopilot's modes are read as the project's (daemon.autopilots.Mode: PX4's Hold as GUIDED,
its Offboard flown as GUIDED is), and the rules below are the same.

A claim is a target and whether the drone stops there: in GUIDED it does (a guided
position target is a stop, unless it carries a velocity too: a trajectory streamed by a
companion or script, SET_POSITION_TARGET_*, followed and never a place to stop); in AUTO
at the mission's last item and, where the mission was read (`[[drones]] mission = true`,
daemon.mav.plan), at an item it holds at (a waypoint with a hold time, a loiter, a land);
any other AUTO waypoint may be flown through, so it only tells where the drone heads.
Where the mission was not read, an AUTO waypoint's claim still says where next when the
last three waypoints make two legs of about one length with a gentle corner (a circle
flown as a polygon of waypoints, the hangar's inspection round): the claim goes on round
that polygon (`Claim.polygon`). Any other mode, an autopilot other than ArduPilot's
copter firmware or PX4 on a multicopter, or a target older than MAX_AGE_S: no claim.
daemon.model.motion_models decides whether a claim is plausible.

The tracker feeds one IntentState per track; the conversion to ENU needs the site
origin and the track's current position and height above home (see Tracker).
"""

from __future__ import annotations

import math
from collections import deque

from daemon.autopilots import ARDUPILOT, GENERIC, PX4, SETPOINT_MODES, Mode, Profile, profile_for
from daemon.autopilots.ardupilot import (  # noqa: F401 (named here too)
    COPTER_AUTO,
    COPTER_GUIDED,
    COPTER_LAND,
    WPNAV_SPEED_DN_MPS,
    WPNAV_SPEED_UP_MPS,
)
from daemon.autopilots.base import COPTER_TYPES  # noqa: F401
from daemon.autopilots.px4 import (  # noqa: F401
    PX4_MAIN_AUTO,
    PX4_MAIN_OFFBOARD,
    PX4_Z_V_AUTO_DN_MPS,
    PX4_Z_V_AUTO_UP_MPS,
    px4_main_mode,
)
from daemon.model.inputs import Claim  # noqa: F401 (the tracker builds it; named here too)
from daemon.model.kinematics import angle_between
from daemon.tracking.observations import PositionTarget

# The autopilots' own numbers live in daemon.autopilots (named here as tests and tools
# have imported them from here).
MAV_AUTOPILOT_ARDUPILOTMEGA, MAV_AUTOPILOT_PX4 = ARDUPILOT.autopilot, PX4.autopilot
# Mission commands (MAV_CMD): those that move the drone, and those it stops at.
NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TURNS, NAV_LOITER_TIME, NAV_LAND = 16, 17, 18, 19, 21
DO_CHANGE_SPEED = 178  # param1 speed type (0 air, 1 ground), param2 m/s
NAV_TAKEOFF = 22
NAV_COMMANDS = {NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TURNS, NAV_LOITER_TIME, NAV_LAND,
                NAV_TAKEOFF, 82}  # ... and SPLINE_WAYPOINT
# The take-off height an autopilot climbs to when nobody says: ArduCopter's PILOT_TKOFF_ALT
# (cm, a pilot's take-off in LOITER or ALT_HOLD), PX4's MIS_TAKEOFF_ALT (m).
TAKEOFF_PARAMS = (("PILOT_TKOFF_ALT", 0.01), ("MIS_TAKEOFF_ALT", 1.0))
STOP_COMMANDS = {NAV_LOITER_UNLIM, NAV_LOITER_TURNS, NAV_LOITER_TIME, NAV_LAND}
MAX_NEXT = 8  # the mission's next waypoints a claim carries
MAX_AGE_S = 2.0  # ArduPilot sends these at 2-4 Hz: older than this, the claim is stale
MAX_RANGE_M = 1000.0  # a target farther than this from the drone is not a target here
STREAM_TURN_S = 1.0  # a streamed setpoint's turn rate: its course change over this long
MIN_STREAM_MPS = 0.5  # a setpoint slower than this has no course to turn
# A circle flown as a polygon of waypoints (the hangar's inspection round), told from the
# mission's targets alone where the mission was not read: the last three waypoints with
# legs of about one length and a gentle corner between them.
POLYGON_MIN_LEG_M = 1.0  # a target this close to the last one is the same waypoint
POLYGON_LEG_RATIO = 0.25  # two legs differing by more than this share: not one polygon
POLYGON_MAX_TURN_DEG = 45.0  # a sharper corner: lanes, a turn-in, not a circle
POLYGON_MIN_TURN_DEG = 1.0  # a gentler one: a straight line of waypoints
# A survey's lane, then its cross leg at about a right angle, told from the last three AUTO
# targets without the mission: the next leg is the lane flown back, as long (a lawnmower's
# next lane; a rectangle flown round an airframe turns there too, the same way).
LANE_RATIO = 2.0  # the lane at least this many times as long as the cross leg
LANE_CORNER_DEG = 15.0  # ... and the corner between them within this of a right angle
# In AUTO a copter hovers only at a mission item (a waypoint, its take-off): where it
# hovers as its first waypoint is claimed is the item before it.
HOVER_MPS = 0.5  # slower than this (horizontally), a drone hovers
# ... but a hover closer than this to the waypoint is not noted: its GPS error (a few
# decimetres) would turn a fine polygon's corner told from it by a good part of itself.
HOVER_MIN_LEG_M = 5.0
FRAMES_MSL = {0, 5}  # MAV_FRAME_GLOBAL, GLOBAL_INT: alt above mean sea level
FRAMES_RELATIVE = {3, 6}  # GLOBAL_RELATIVE_ALT(_INT): alt above home


class IntentState:
    """The latest intent messages of one drone, combined into a Claim on demand; and, where
    its mission was read (daemon.mav.plan), the items of it that the drone stops at."""

    def __init__(self):
        self.profile: Profile = GENERIC  # its autopilot's (daemon.autopilots), by HEARTBEAT
        self.mode: Mode | None = None  # its flight mode, where its profile reads them
        self.mission_last = False
        self.mission_seq: int | None = None
        self.plan_stops: frozenset[int] = frozenset()  # seqs of the read mission's stops
        self.plan_speeds: tuple[tuple[int, float], ...] = ()  # (seq, m/s) of speed changes
        self.wpnav_speed_mps: float | None = None  # WPNAV_SPEED, MPC_XY_CRUISE (m/s)
        # The vertical speeds read with the mission (m/s), None where not read: climb_mps
        # and descent_mps are then the autopilot's defaults.
        self.read_climb_mps: float | None = None
        self.read_descent_mps: float | None = None
        self.plan_items: tuple = ()  # the read mission's items, to be placed in ENU
        self.params: tuple[tuple[str, float], ...] = ()  # (name, value) read with the mission
        self.plan_points: tuple[tuple[int, tuple[float, float, float | None]], ...] = ()
        self.target: tuple[tuple[float, float, float | None], float] | None = None
        self.target_moving = False  # the target carries a velocity: a trajectory, no stop
        self.stream: deque = deque(maxlen=64)  # (arrival s, course, velocity) of a stream
        self.bearing: tuple[tuple[float, float, float | None], float] | None = None
        self.waypoints: deque = deque(maxlen=3)  # (east, north) m of the last AUTO targets
        # Where a take-off climbs to: (altitude m, MAV_FRAME or None) of the last take-off
        # command to the autopilot, of the read mission's NAV_TAKEOFF, and the height above
        # home its take-off parameter gives (m); None where unknown (daemon.tracking.tracker
        # places them).
        self.takeoff_command: tuple[float, int | None] | None = None
        self.plan_takeoff: tuple[float, int] | None = None
        self.takeoff_param_m: float | None = None

    @property
    def px4(self) -> bool:
        """The autopilot is PX4."""
        return self.profile is PX4

    @property
    def offboard(self) -> bool:
        """In Offboard: the target is reported only in the autopilot's local frame."""
        return self.mode is Mode.OFFBOARD

    def on_heartbeat(self, autopilot: int, mav_type: int, custom_mode: int):
        self.profile = profile_for(autopilot)
        mode = self.profile.mode(mav_type, custom_mode)
        if mode != self.mode:
            self.target = self.bearing = None  # a new mode: old targets mean nothing
            self.stream.clear()
            self.waypoints.clear()
        self.mode = mode

    def on_takeoff(self, alt_m: float, frame: int | None):
        """A take-off command to the autopilot (daemon.tracking.observations.TakeoffCommand);
        NaN (the autopilot's default) is not a height."""
        if math.isfinite(alt_m):
            self.takeoff_command = (alt_m, frame)

    def on_mission_current(self, seq: int, total: int):
        # ArduPilot's total leaves out its home (item 0), PX4's does not: on the last
        # item seq is total there, total - 1 here.
        last = total - 1 if self.profile.mission_total_has_home else total
        self.mission_last = 0 < total < 0xFFFF and seq >= last
        self.mission_seq = seq

    def on_plan(self, items, params=()):
        """The mission as read from the autopilot (PlanReport items and (name, value)
        parameters; () when unread)."""
        self.plan_stops = plan_stops(items)
        self.plan_items = tuple(items)
        self.plan_points = ()  # placed by the tracker (daemon.tracking.tracker) once it can
        self.plan_speeds = tuple((item[0], item[4]) for item in items
                                 if item[1] == DO_CHANGE_SPEED and item[3] in (0.0, 1.0)
                                 and math.isfinite(item[4]) and item[4] > 0)
        values = dict(params)
        self.params = tuple(sorted(values.items()))
        takeoffs = [(item[9], item[2]) for item in items if item[1] == NAV_TAKEOFF]
        self.plan_takeoff = takeoffs[0] if takeoffs else None
        for name, to_m in TAKEOFF_PARAMS:
            value = values.get(name)
            if value is not None and value > 0:
                self.takeoff_param_m = value * to_m
        cruise = plan_speed_mps(values, "cruise")
        self.wpnav_speed_mps = cruise if items else None
        self.read_climb_mps = plan_speed_mps(values, "climb")
        self.read_descent_mps = plan_speed_mps(values, "descent")

    @property
    def climb_mps(self) -> float:
        """The speed the mission climbs at (m/s): WPNAV_SPEED_UP (PX4: MPC_Z_V_AUTO_UP)."""
        return self._read_or(self.read_climb_mps, self.profile.climb_mps)

    @property
    def descent_mps(self) -> float:
        """The speed the mission descends at (m/s): WPNAV_SPEED_DN (MPC_Z_V_AUTO_DN)."""
        return self._read_or(self.read_descent_mps, self.profile.descent_mps)

    @staticmethod
    def _read_or(read: float | None, default: float) -> float:
        """A speed as read with the mission, else this autopilot's default (m/s)."""
        return read if read is not None else default

    def planned_speed_mps(self) -> float | None:
        """The horizontal speed the mission flies the current item at: the last speed
        change before it, else WPNAV_SPEED; None without a read mission."""
        if self.mission_seq is None:
            return None
        before = [v for seq, v in self.plan_speeds if seq <= self.mission_seq]
        return before[-1] if before else self.wpnav_speed_mps

    def on_target(self, target_m, arrival_s: float, moving: bool = False, vel_mps=None,
                  hover_m=None):
        """A position target in ENU (z None if its altitude frame is not usable); moving:
        it carries a velocity (vel_mps, ENU m/s: a setpoint stream the drone follows), so
        it is no stop. hover_m: where the drone hovers now (east, north m), None if it
        does not: in AUTO, the mission item before the first waypoint claimed."""
        self.target = (target_m, arrival_s)
        self.target_moving = moving
        if self.mode is Mode.AUTO and not moving:
            if hover_m is not None and not self.waypoints:
                self._set_off_from(hover_m, target_m)
            self._waypoint(target_m[:2])
        stream = self.stream
        if not moving or vel_mps is None or math.hypot(vel_mps[0], vel_mps[1]) < MIN_STREAM_MPS:
            stream.clear()
            return
        if stream and arrival_s <= stream[-1][0]:
            return  # out of order: the stream's turn rate is read forwards only
        stream.append((arrival_s, math.atan2(vel_mps[1], vel_mps[0]), tuple(vel_mps)))
        while len(stream) > 2 and arrival_s - stream[1][0] >= STREAM_TURN_S:
            stream.popleft()

    def _waypoint(self, point):
        """Note an AUTO target (east, north m), where it is another than the last noted."""
        last = self.waypoints[-1] if self.waypoints else None
        if last is None or math.hypot(point[0] - last[0], point[1] - last[1]) > POLYGON_MIN_LEG_M:
            self.waypoints.append(tuple(point))

    def _set_off_from(self, here, target_m):
        """Note where the drone hovered as its first waypoint was claimed (here, east and
        north m): the mission item it set off from (a polygon's corner, its take-off), so
        that a circle of waypoints is told at its first corner, not its second. Two drones
        set off round a coarse polygon opposite ways, the one whose polygon was not told
        yet was predicted straight on past its first corner, and their conflict warned of
        up to 3 s after constant velocity's warning (issue 18)."""
        if math.hypot(target_m[0] - here[0], target_m[1] - here[1]) >= HOVER_MIN_LEG_M:
            self.waypoints.append((float(here[0]), float(here[1])))

    def polygon(self) -> tuple[float, float] | None:
        """(corner turn rad, counterclockwise; last leg m) where the last three AUTO
        targets make two legs of about one length (POLYGON_LEG_RATIO) with a corner of
        POLYGON_MIN_TURN_DEG to POLYGON_MAX_TURN_DEG between them: a circle flown as a
        polygon of waypoints, read without its mission. None otherwise."""
        legs = self._last_two_legs()
        if legs is None:
            return None
        first, last, turn = legs
        if abs(first - last) > POLYGON_LEG_RATIO * max(first, last):
            return None
        if not POLYGON_MIN_TURN_DEG <= math.degrees(abs(turn)) <= POLYGON_MAX_TURN_DEG:
            return None
        return turn, last

    def lane_back(self) -> tuple[float, float] | None:
        """The waypoint (east, north m) after the last noted, where the last three AUTO
        targets make a lane and a cross leg at about a right angle (LANE_RATIO,
        LANE_CORNER_DEG): the lane flown back, as long, from the cross leg's end. None
        otherwise."""
        legs = self._last_two_legs()
        if legs is None:
            return None
        lane, cross, turn = legs
        if lane < LANE_RATIO * cross or abs(abs(math.degrees(turn)) - 90.0) > LANE_CORNER_DEG:
            return None
        (ax, ay), (bx, by), (cx, cy) = self.waypoints
        return cx - (bx - ax), cy - (by - ay)

    def _last_two_legs(self) -> tuple[float, float, float] | None:
        """The legs between the last three waypoints noted: (first m, last m, the corner's
        turn rad, counterclockwise); None with fewer than three."""
        if len(self.waypoints) < 3:
            return None
        (ax, ay), (bx, by), (cx, cy) = self.waypoints
        turn = angle_between(math.atan2(cy - by, cx - bx), math.atan2(by - ay, bx - ax))
        return math.hypot(bx - ax, by - ay), math.hypot(cx - bx, cy - by), turn

    def stream_turn_rps(self) -> float:
        """The streamed setpoint's course change over about STREAM_TURN_S (rad/s)."""
        if len(self.stream) < 2:
            return 0.0
        (t0, c0, _), (t1, c1, _) = self.stream[0], self.stream[-1]
        if t1 - t0 < 0.5 * STREAM_TURN_S:
            return 0.0
        return angle_between(c1, c0) / (t1 - t0)

    def on_nav_controller(self, target_m, arrival_s: float):
        """The waypoint NAV_CONTROLLER_OUTPUT points at, in ENU (z None); None: it points
        at none (wp_dist 0)."""
        self.bearing = None if target_m is None else (target_m, arrival_s)

    def claim(self, now_s: float) -> Claim | None:
        guided = self.mode in SETPOINT_MODES
        if not (guided or self.mode is Mode.AUTO):
            return None
        stop = (guided or self.mission_last
                or (self.mission_seq is not None and self.mission_seq in self.plan_stops))
        auto = self.mode is Mode.AUTO
        speed = self.planned_speed_mps() if auto else None
        then, then_stop = self.next_points() if auto and not stop else ((), False)
        on_plan = auto and bool(self.plan_points)
        for found in (self.target, self.bearing):  # the 3D target first
            if found is not None and now_s - found[1] <= MAX_AGE_S:
                if auto and not (stop or then):
                    then = self._lane_back_of(found)
                moving = found is self.target and self.target_moving
                streamed = moving and guided and bool(self.stream)
                polygon = self._polygon_of(found) if auto and not (stop or then) else None
                return Claim(found[0], stop and not moving, found[1], speed, then, then_stop,
                             on_plan, self.climb_mps, self.descent_mps,
                             self.stream[-1][2] if streamed else None,
                             self.stream_turn_rps() if streamed else 0.0, auto, polygon)
        return None

    def _lane_back_of(self, found) -> tuple:
        """Claim.then_m without the mission: the lane flown back (IntentState.lane_back)
        after the claimed target, at its height, where the target is the cross leg's end
        (the last waypoint noted); () otherwise."""
        back = self.lane_back() if self._ends_last_waypoint(found) else None
        if back is None:
            return ()
        return ((back[0], back[1], found[0][2]),)

    def _ends_last_waypoint(self, found) -> bool:
        """Whether the claimed target is the 3D one, no setpoint, at the last waypoint
        noted: the end of the legs polygon() and lane_back() read."""
        if (self.target is None or found is not self.target or self.target_moving
                or not self.waypoints):
            return False
        (x, y), (wx, wy) = found[0][:2], self.waypoints[-1]
        return math.hypot(x - wx, y - wy) <= POLYGON_MIN_LEG_M

    def _polygon_of(self, found) -> tuple[float, float, float] | None:
        """Claim.polygon: the polygon (IntentState.polygon) whose last corner the claimed
        target ends, with the course of its leg to the target; None where there is none
        (only the 3D target, the last waypoint noted, ends one)."""
        poly = self.polygon() if self._ends_last_waypoint(found) else None
        if poly is None:
            return None
        (x, y), (bx, by) = found[0][:2], self.waypoints[-2]
        return poly[0], poly[1], math.atan2(y - by, x - bx)

    def next_points(self) -> tuple[tuple, bool]:
        """The placed positions of the mission's navigation items after the current one, up
        to (and with) the first the drone stops at, at most MAX_NEXT; and whether it ends
        at such a stop. ((), False) without a placed plan or past an item with no place."""
        if self.mission_seq is None or not self.plan_points:
            return (), False
        out: list[tuple[float, float, float | None]] = []
        for seq, point in self.plan_points:
            if seq <= self.mission_seq:
                continue
            if point is None or len(out) >= MAX_NEXT:
                return tuple(out), False
            out.append(point)
            if seq in self.plan_stops:
                return tuple(out), True
        return tuple(out), False


# The parameters that set a mission's cruise, climb and descent speeds, and their unit in
# m/s: ArduCopter's WPNAV_* (cm/s), PX4's MPC_* (m/s).
PLAN_SPEED_PARAMS = {
    "cruise": (("WPNAV_SPEED", 0.01), ("MPC_XY_CRUISE", 1.0)),
    "climb": (("WPNAV_SPEED_UP", 0.01), ("MPC_Z_V_AUTO_UP", 1.0)),
    "descent": (("WPNAV_SPEED_DN", 0.01), ("MPC_Z_V_AUTO_DN", 1.0)),
}


def plan_speed_mps(values: dict, role: str) -> float | None:
    """The mission's cruise, climb or descent speed (m/s) from the parameters read
    (PLAN_SPEED_PARAMS), or None where none is read (or one is not positive)."""
    for name, to_mps in PLAN_SPEED_PARAMS[role]:
        value = values.get(name)
        if value is not None and value > 0:
            return value * to_mps
    return None


def plan_status(report) -> str:
    """What became of a drone's mission read (a PlanReport), in words: its items and the
    ones it stops at, or why it is not used."""
    if report.reason is not None:
        return f"not used: {report.reason}"
    stops = sorted(plan_stops(report.items))
    return f"{len(report.items)} items, stops at {', '.join(map(str, stops)) or 'none'}"


def plan_stops(items) -> frozenset[int]:
    """The seqs of a mission's items (PlanReport items: seq, command, frame, param1, ...)
    where a copter stops: a waypoint with a hold time (param1 > 0 s), a loiter, a land,
    and the last navigation item (after it, the mission ends). Item 0 is ArduPilot's home."""
    nav = [item for item in items if item[0] > 0 and item[1] in NAV_COMMANDS]
    stops = {item[0] for item in nav
             if item[1] in STOP_COMMANDS or (item[1] == NAV_WAYPOINT and item[3] > 0)}
    if nav:
        stops.add(nav[-1][0])
    return frozenset(stops)


def target_from_bearing(pos_m, target_bearing_deg: float, wp_dist_m: float):
    """The horizontal target NAV_CONTROLLER_OUTPUT points at from the drone at pos_m
    (ENU m): bearing clockwise from north."""
    b = math.radians(target_bearing_deg)
    return (pos_m[0] + wp_dist_m * math.sin(b), pos_m[1] + wp_dist_m * math.cos(b), None)


def plausible_target(target: PositionTarget) -> bool:
    """Whether a position target's coordinates can be a place (not lat = lon = 0, the
    "no position" of a target never set, and an altitude within 20 km)."""
    lat, lon = target.lat_deg, target.lon_deg
    if not (-90 <= lat <= 90 and -180 <= lon <= 180) or (lat == 0 and lon == 0):
        return False
    return math.isfinite(target.alt_m) and abs(target.alt_m) <= 20_000
