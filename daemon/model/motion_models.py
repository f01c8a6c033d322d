"""The motion models: from a drone's track to its predicted path.

Motion models (`[model] motion`):

- "constant-velocity": the paper's: straight on at the current velocity.
- "constant-acceleration": the estimated acceleration along the track and vertically
  goes on for `manoeuvre_s`, then the speed holds (a drone braking to a stop stays
  stopped); no turn.
- "coordinated-turn": the estimated turn rate goes on for the whole look-ahead at a
  constant speed (a drone circling an airframe goes on circling).
- "manoeuvre": both.
- any of these + "+intent": where the autopilot claims a target (daemon.tracking.intent) and
  the claim is plausible, the path goes there instead: turning towards it at
  TURN_ACCEL_MPS2, straight to it, then (a stop) braking at `brake_mps2` to stop on
  it, or (a waypoint flown through) on along the mission's next waypoints where they are
  known (read, or a circle of waypoints told from the last ones), else on as the motion
  model says.

A manoeuvre enters a kinematic prediction only where the motion estimator
(daemon.tracking.motion) both believes the drone is manoeuvring and the acceleration stands out
of its own noise: otherwise the path is straight (GPS noise must not bend predictions).

A claim is plausible while the drone behaves as it implies: for a stop, the drone
heads for the target (within STOP_HEADING_DEG) and can still stop on it (it would
need no more than STOP_MARGIN × brake_mps2 to stop within ARRIVE_M of it); for a
waypoint, the drone is not flying away from it (within FLY_TO_HEADING_DEG) and not
about to pass it (FLY_TO_MIN_S). The moment it is not, the kinematic path is used,
at that very scan.

Every path is a daemon.model.paths.Paths; daemon.model.pipeline tests each pair's
relative path, exact and conservative, and keeps constant velocity's predictions as the
alert levels say (alerts.levels).
"""

from __future__ import annotations

import dataclasses
import math

from daemon.model import paths
from daemon.model.kinematics import STILL, turn_and_along
from daemon.model.kinematics import angle_between as _angle
from daemon.model.motions import kinematic, uses_intent

MANOEUVRE_P = 0.5  # the estimator's manoeuvre probability from which a manoeuvre counts
SIGNIFICANT_Z = 1.0  # ... and its acceleration must stand this many sigmas out of noise
ALONG_OVER_ACROSS = 1.0  # "manoeuvre": the speed changes only where it dominates the turn
TURN_S = math.inf  # how long a kinematic turn goes on
SUSTAINED_TURN = 0.5  # turned before at this share of the mean turn rate or more: a circle
SLOW_MPS = 0.5  # slower than this a drone has no course of its own
SET_OFF_MPS = 0.3  # in AUTO, moving off towards its waypoint this fast: setting off
TURN_ACCEL_MPS2 = 2.5  # how hard a drone turns towards a new target (ArduCopter's WPNAV_ACCEL)
STOP_HEADING_DEG = 30.0
CRUISE_GAP_MPS = 0.3  # slower than its cruise by more: it has slowed (a corner)
TURN_TO_STOP_DEG = 90.0  # on its mission: a stop this far off its course is turned to
REVERSAL_DEG = 150.0  # a mission corner sharper than this: the copter stops, then turns
VERTICAL_ACCEL_MPS2 = 1.0  # ArduCopter's WPNAV_ACCEL_Z (100 cm/s²): a mission's climb
SLOW_CLIMB_MPS = 0.5  # climbing slower than this, a drone flies level
SLOW_DESCENT_MPS = 0.05  # landing: descending slower than this is not descending yet
STOP_MARGIN = 1.5
SPEED_OVER_PLAN = 1.2  # faster than the mission's speed by this: not flying the plan
ARRIVE_M = 1.0
STOP_ARRIVE_M = 2.0  # this close to a stop a drone may head anywhere: PX4 stops 1 m past
FLY_TO_HEADING_DEG = 120.0
FLY_TO_MIN_S = 1.5  # a waypoint closer than this flight time (or FLY_TO_MIN_M) says little
FLY_TO_MIN_M = 3.0
STREAM_FOLLOW_M = 5.0  # a drone farther than this from its streamed setpoint: not following
STREAM_SPEED_GAP_MPS = 1.5  # ... or this far from its velocity, unless on its course:
STREAM_COURSE_DEG = 15.0  # flying within this of the stream's course (speeding up, slowing)
# A circle of waypoints told from the last ones (no mission read, daemon.tracking.intent):
# past the first of its next waypoints the drone is not about to pass, this many more;
# then on at their corners' mean rate. At most POLYGON_MAX_POINTS in all.
POLYGON_CORNERS = 3
POLYGON_MAX_POINTS = 40
FOREVER = math.inf
_REVERSAL_RAD = math.radians(REVERSAL_DEG)


# --- one drone's path, as phases ---------------------------------------------------------


def _merge(along: list, turn: list) -> list:
    """Horizontal phases (duration, along-track accel, turn rate) from two piecewise
    profiles [(duration, value), ...] whose last entries last for ever."""
    if len(along) == 1:  # one steady speed (the common case): the turn's phases
        va = along[0][1]
        return [(d, va, w) for d, w in turn[:-1] if d > 0] + [(0.0, va, turn[-1][1])]
    if len(turn) == 1:  # ... or one steady turn: the speed's phases
        vw = turn[0][1]
        return [(d, a, vw) for d, a in along[:-1] if d > 0] + [(0.0, along[-1][1], vw)]
    out, a, w = [], list(along), list(turn)
    while True:
        (da, va), (dw, vw) = a[0], w[0]
        if len(a) == 1 and len(w) == 1:
            out.append((0.0, va, vw))
            return out
        d = min(da, dw)
        if d > 0:
            out.append((d, va, vw))
        a[0], w[0] = (da - d, va), (dw - d, vw)
        if a[0][0] <= 0 and len(a) > 1:
            a.pop(0)
        if w[0][0] <= 0 and len(w) > 1:
            w.pop(0)


class _Kinematic:
    """A drone's kinematic prediction: speed, course, climb and profiles."""

    def __init__(self, state, model: str, manoeuvre_s: float):
        ve, vn, vu = state.vel_mps
        self.speed, self.course, self.climb = math.hypot(ve, vn), math.atan2(vn, ve), vu
        self.along = [(FOREVER, 0.0)]
        self.turn = [(FOREVER, 0.0)]
        self.vertical = [(FOREVER, 0.0)]
        # Its straight line on is as likely as the path (Paths.straight_too): a lone
        # turn (not on a circle) it may end any moment, or a guess past a waypoint or speed.
        self.straight_too = False
        m = state.motion or STILL
        if model == "constant-velocity" or m.manoeuvre_p < MANOEUVRE_P:
            return
        ah = math.hypot(m.accel_mps2[0], m.accel_mps2[1])
        sigma_h = math.hypot(m.accel_sigma_mps2[0], m.accel_sigma_mps2[1])
        mean = m.mean_vel_mps or state.vel_mps
        # Slow now after braking (the acceleration against where it was going): stopped.
        stopped = self.speed < SLOW_MPS and (
            mean[0] * m.accel_mps2[0] + mean[1] * m.accel_mps2[1] < 0)
        if ah > SIGNIFICANT_Z * sigma_h and not stopped:
            omega, a = turn_and_along(state.vel_mps, m.accel_mps2, m.mean_speed_mps)
            omega = _milder_turn(omega, m.turn_memory_rps, m.turn_before_rps, m.turn_share)
            if self.speed < SLOW_MPS:  # starting to move: the course is the acceleration's
                self.course = math.atan2(m.accel_mps2[1], m.accel_mps2[0])
            # In "manoeuvre" a drone turns or changes speed, whichever dominates: a turn
            # flown through waypoints changes the speed a little at every corner, and
            # carrying that on for manoeuvre_s would bend nothing but raise warnings.
            across = abs(omega) * self.speed
            if model in ("coordinated-turn", "manoeuvre"):
                self.straight_too = omega != 0.0 and _lone(m.turn_memory_rps,
                                                          m.turn_before_rps)
                self.turn = [(TURN_S, omega), (FOREVER, 0.0)] if TURN_S < FOREVER else \
                    [(FOREVER, omega)]
            speeding = model == "constant-acceleration" or (
                model == "manoeuvre" and abs(a) >= ALONG_OVER_ACROSS * across)
            if speeding and a != 0:
                # Braking lasts until the drone stops, at most manoeuvre_s.
                lasts = min(manoeuvre_s, self.speed / -a) if a < 0 else manoeuvre_s
                self.along = [(lasts, a), (FOREVER, 0.0)]
        az, sigma_z = m.accel_mps2[2], m.accel_sigma_mps2[2]
        if model in ("constant-acceleration", "manoeuvre") and abs(az) > SIGNIFICANT_Z * sigma_z:
            # Braking a climb or descent (against the current or the recent vertical
            # speed) ends at a hover: never carried on past it into the other direction.
            if vu * az < 0:
                lasts = min(manoeuvre_s, vu / -az)
            else:
                lasts = 0.0 if mean[2] * az < 0 else manoeuvre_s
            if lasts > 0:
                self.vertical = [(lasts, az), (FOREVER, 0.0)]


def _milder_turn(omega: float, memory_rps: float | None, before_rps: float | None,
                 share: float = 1.0) -> float:
    """The turn rate to carry on. On a circle (the drone already turned the same way
    before the recent window, at SUSTAINED_TURN of the memory's mean rate or more:
    Motion's turn_before_rps and turn_memory_rps), the milder of the recent rate and the
    memory's, 0 where they turn opposite ways: a circle flown through a coarse polygon
    of waypoints turns hard at each corner and not at all between them, and the
    corner's rate, carried on, bent the path into the other drone's circle. Elsewhere
    (a lone turn: it did not turn before; or no memory yet): the recent rate, the
    window's rate at the share its last moments still show (Motion.turn_share): a lone
    corner flown, the drone straight on its new leg, the window's average had gone on
    bending the path for a second or two, away from the other drone it now flew at."""
    if memory_rps is None or before_rps is None or not _on_a_circle(memory_rps, before_rps):
        return omega * share
    if omega * memory_rps <= 0:
        return 0.0
    return math.copysign(min(abs(omega), abs(memory_rps)), omega)


def _on_a_circle(memory_rps: float, before_rps: float) -> bool:
    """Whether the drone turned the same way before the recent window too, at
    SUSTAINED_TURN of the memory's mean rate or more (Motion's turn_before_rps and
    turn_memory_rps): a circle, not a lone turn."""
    return before_rps * memory_rps > 0 and abs(before_rps) >= SUSTAINED_TURN * abs(memory_rps)


def _lone(memory_rps: float | None, before_rps: float | None) -> bool:
    """Whether the turn memory shows a lone turn (known, and not a circle): one the drone
    may end at any moment. A track too young to tell (no memory yet) is not called
    lone: a drone first heard circling is more likely to circle on."""
    return memory_rps is not None and before_rps is not None and \
        not _on_a_circle(memory_rps, before_rps)


def _intent_path(state, k: _Kinematic, brake_mps2: float) -> bool:
    """Replace k's horizontal (and for a stop with a height, vertical) profiles by the
    path to the drone's claimed target, if the claim is plausible; True if it was."""
    claim = state.claim
    if claim is None:
        return False
    if claim.stream_vel_mps is not None:
        return _along_the_stream(state, k, claim)
    x, y, z = state.pos_m
    tx, ty, tz = claim.target_m
    dist = math.hypot(tx - x, ty - y)
    bearing = math.atan2(ty - y, tx - x)
    off = abs(_angle(bearing, k.course)) if k.speed >= SLOW_MPS else 0.0
    if claim.auto and not claim.stop:
        _speed_up_to_plan(k, claim.max_speed_mps, off)
    _speed_up_only_to(k, dist)
    _speed_up_capped(k, claim.max_speed_mps)
    if claim.auto:
        _climb_capped(k, claim.climb_mps, claim.descent_mps)
    if claim.stop:
        return _stop_at(state, k, claim, brake_mps2)
    then = claim.then_m  # the next waypoints: the read mission's, or a polygon's
    if claim.polygon is not None and not then:
        then = _round_the_polygon(k, (x, y), claim)
    passing = _passing(k.speed, dist)
    if passing and _vertical_next(claim):  # it stops there, then climbs or descends
        passing = False
        if dist <= STOP_ARRIVE_M:  # arriving: its heading says nothing
            off = 0.0
    elif passing and then:  # about to pass it, and the mission says where next
        j = 0
        while passing and j < len(then):  # (waypoints closer than that: past them too)
            tx, ty, _ = then[j]
            dist = math.hypot(tx - x, ty - y)
            passing = _passing(k.speed, dist)
            j += 1
        bearing = math.atan2(ty - y, tx - x)
        claim = dataclasses.replace(claim, target_m=then[j - 1], then_m=then[j:])
        then = claim.then_m
        if passing and claim.then_stop and not then:
            # Close to the mission's stop as well (dense waypoints before it): a drone
            # does not fly past its stop, it stops there.
            return _stop_at(state, k, dataclasses.replace(claim, stop=True, then_stop=False),
                            brake_mps2)
        off = abs(_angle(bearing, k.course)) if k.speed >= SLOW_MPS else 0.0
    if off > math.radians(FLY_TO_HEADING_DEG) or passing:
        return False  # flying away from it, or about to pass it: where next is unknown
    if then or claim.then_stop:  # (then_stop alone: the next is the mission's stop)
        _along_the_mission(k, (x, y, z), claim, brake_mps2, state.motion, then)
        return True
    after = k.turn[-1][1]  # past the waypoint: on as the motion model says
    _back_to_cruise(k, state.motion, claim.max_speed_mps)
    speed, turn_s, omega, straight_m, _ = _turn_onto(k, (x, y), (tx, ty))
    k.turn = [(turn_s, omega), (straight_m / speed, 0.0), (FOREVER, after)]
    return True


def _round_the_polygon(k: _Kinematic, here, claim) -> tuple:
    """The next waypoints of the polygon the claim's target ends (Claim.polygon: a circle
    flown as waypoints, told from the last ones), each leg turned as its last corner
    turned, at the target's height: up to the first the drone at here (east, north m) is
    not about to pass (_passing), then POLYGON_CORNERS more."""
    turn, leg, course = claim.polygon
    px, py, pz = claim.target_m
    x, y = here
    out: list = []
    near = _passing(k.speed, math.hypot(px - x, py - y))
    ahead = 0
    while ahead < POLYGON_CORNERS and len(out) < POLYGON_MAX_POINTS:
        course += turn
        px, py = px + leg * math.cos(course), py + leg * math.sin(course)
        out.append((px, py, pz))
        if near:
            near = _passing(k.speed, math.hypot(px - x, py - y))
        else:
            ahead += 1
    return tuple(out)


def _next_unknown(state) -> bool:
    """Whether the drone flies through an AUTO waypoint to no known next one (no mission
    read, no polygon told from its waypoints) with too young a track to know its own turn
    (no turn memory), or is about to pass it (_passing: the claim is dropped and the
    path past it guessed from the track): its path past the waypoint is a guess, no surer
    than the straight line on, so a warning takes both (Paths.straight_too). Two drones
    just set off round a circle of waypoints, opposite ways, one of them told as a polygon
    and the other not yet, were warned up to 1.5 s after constant velocity (issue 18: 17
    of the study's 80 coarse polygons flown so, 3 with the young track's rule; 5 more
    false warnings of 1040 encounters). The one left, the drone about to pass its first
    corner, was warned a second late (1 more false warning)."""
    c = state.claim
    if c is None or not c.auto or c.stop or c.then_m or c.polygon is not None \
            or c.stream_vel_mps is not None:
        return False
    m = state.motion
    if m is None or m.turn_memory_rps is None:
        return True
    (x, y, _), (tx, ty, _) = state.pos_m, c.target_m
    return _passing(math.hypot(state.vel_mps[0], state.vel_mps[1]), math.hypot(tx - x, ty - y))


def _speeds_up_to_unknown(state, k: _Kinematic, claimed: bool,
                          lookahead_s: float | None) -> bool:
    """Whether the path carries a speed-up on (the track's acceleration, for manoeuvre_s)
    to a speed nobody told (the read mission's speed, a streamed setpoint's velocity: a
    claim that shaped the path with one of these tells it; a drone slower than it cruised
    at of late speeds back up to that, Motion.cruise_mps): the drone may be at its speed
    already, so its straight line on is as likely, and a warning takes both
    (Paths.straight_too). Where the path stops (a claimed stop, a mission's end), only
    while the straight line over lookahead_s (s; None: never) stays short of the stop:
    past it, the line is not a way the drone flies. A drone setting
    off from a hover at 2.5 m/s² towards its last waypoint 40 m away, to fly at 1 m/s, was
    predicted at 3.5 m/s, past the other drone's track in front of it, and its warning
    came 0.75 s after constant velocity's (issue 18: the study's accelerating 35)."""
    lasts, a = k.along[0]
    if a <= 0 or lasts <= 0:
        return False
    m, c = state.motion, state.claim
    if m is not None and m.cruise_mps is not None and _slowed_from(m.cruise_mps, k.speed):
        return False  # back up to the speed it cruised at (out of a corner): known
    if claimed and c is not None and (c.max_speed_mps is not None
                                      or c.stream_vel_mps is not None):
        return False
    stop_m = _stop_distance(k.speed, k.along)
    if stop_m is None:
        return True
    return lookahead_s is not None and k.speed * lookahead_s < stop_m


def _stop_distance(speed: float, along: list) -> float | None:
    """How far along its track (m) an along-track profile [(duration s, acceleration
    m/s²), ..., (ever, 0)] from speed (m/s) stops the drone; None if it flies on."""
    gone = 0.0
    for d, a in along[:-1]:
        gone += speed * d + a * d * d / 2
        speed += a * d
    return gone if speed <= 1e-6 else None


def _stop_at(state, k: _Kinematic, claim, brake_mps2: float) -> bool:
    """k's profiles to stop at the claim's target (a stop), if the drone can and heads
    for it; True if it was (as _intent_path)."""
    x, y, z = state.pos_m
    tx, ty, tz = claim.target_m
    dist = math.hypot(tx - x, ty - y)
    bearing = math.atan2(ty - y, tx - x)
    off = abs(_angle(bearing, k.course)) if k.speed >= SLOW_MPS else 0.0
    # Position control and GPS put a stopping drone within ARRIVE_M of its target.
    need = k.speed * k.speed / (2 * (dist + ARRIVE_M))
    heading_off = off > math.radians(STOP_HEADING_DEG) and dist > STOP_ARRIVE_M
    if need > STOP_MARGIN * brake_mps2:
        return False
    if heading_off and claim.auto and off <= math.radians(TURN_TO_STOP_DEG) and \
            not _passing(k.speed, dist):
        # Its mission's next item, just after a corner: it turns towards it and stops
        # (in AUTO, read or not: the mission's last item, a stop of the read mission).
        _along_the_mission(k, (x, y, z), dataclasses.replace(claim, then_m=(), then_stop=True),
                           brake_mps2, state.motion)
        return True
    if heading_off:
        return False
    k.course = bearing
    if claim.auto:  # slowed by the corner before this leg: back up to cruise first
        _back_to_cruise(k, state.motion, claim.max_speed_mps)
        _speed_up_to_plan(k, claim.max_speed_mps, off)  # setting off: up to the plan's
    exact = k.speed * k.speed / (2 * dist) if dist > 0 else 0.0  # to stop right on it
    k.along = _stop_profile(k.speed, k.along, dist, max(brake_mps2, exact))
    k.turn = [(FOREVER, 0.0)]
    if tz is not None:
        k.vertical = _stop_vertical(k.climb, tz - z, brake_mps2)
        _straight_down_to(k, dist, tz - z, claim)
    return True


def _along_the_stream(state, k: _Kinematic, claim) -> bool:
    """A drone following a streamed setpoint (GUIDED, a companion's or script's stream of
    position + velocity targets) flies on as the setpoint moves: from its own course, at
    the setpoint's speed (reached at TURN_ACCEL_MPS2) and turn rate (the stream's course
    change: daemon.tracking.intent). Plausible while the drone keeps to its setpoint:
    within STREAM_FOLLOW_M of it and STREAM_SPEED_GAP_MPS of its velocity; else the
    kinematic path, that scan."""
    (ve, vn, _), (sx, sy, _) = claim.stream_vel_mps, claim.target_m
    gap = math.hypot(ve - state.vel_mps[0], vn - state.vel_mps[1])
    speed = math.hypot(ve, vn)
    if math.hypot(sx - state.pos_m[0], sy - state.pos_m[1]) > STREAM_FOLLOW_M:
        return False
    if gap > STREAM_SPEED_GAP_MPS and not _on_its_course(k, math.atan2(vn, ve)):
        return False
    change = speed - k.speed
    k.along = ([(abs(change) / TURN_ACCEL_MPS2, math.copysign(TURN_ACCEL_MPS2, change)),
                (FOREVER, 0.0)] if abs(change) > CRUISE_GAP_MPS else [(FOREVER, 0.0)])
    k.turn = [(FOREVER, claim.stream_turn_rps)]
    return True


def _on_its_course(k: _Kinematic, stream_course: float) -> bool:
    """Flying the stream's course (within STREAM_COURSE_DEG), at whatever speed: a drone
    whose setpoint has just set off (an orbit script starting) speeds up after it, then
    flies faster than it for a while to close the distance; it follows it all the same."""
    return k.speed >= SLOW_MPS and \
        abs(_angle(stream_course, k.course)) <= math.radians(STREAM_COURSE_DEG)


def _back_to_cruise(k: _Kinematic, motion, planned_mps: float | None):
    """Slower now than it cruised at of late (a corner flown: a multicopter slows in a
    sharp turn) and heading for its next target: it speeds back up to that speed (at
    most the mission's), at TURN_ACCEL_MPS2. Without this the drone was predicted on at
    its slowest, reaching the other's path seconds late, just when the other was there."""
    if motion is None or motion.cruise_mps is None or k.along != [(FOREVER, 0.0)]:
        return
    cruise = motion.cruise_mps if planned_mps is None else min(motion.cruise_mps, planned_mps)
    if _slowed_from(cruise, k.speed) and k.speed >= SLOW_MPS:
        k.along = [((cruise - k.speed) / TURN_ACCEL_MPS2, TURN_ACCEL_MPS2), (FOREVER, 0.0)]


def _slowed_from(cruise_mps: float, speed_mps: float) -> bool:
    """Whether a drone at speed_mps is slower than the speed it cruised at by more than
    CRUISE_GAP_MPS: it has slowed (a corner), and speeds back up to that cruise."""
    return cruise_mps > speed_mps + CRUISE_GAP_MPS


def _vertical_next(claim) -> bool:
    """The mission's next item straight above or below the claimed target (a vertical
    leg): passing the target, the drone stops on it and climbs or descends, as the
    mission says; the next item is no waypoint ahead to fly on to."""
    if not claim.then_m:
        return False
    (tx, ty, tz), (nx, ny, nz) = claim.target_m, claim.then_m[0]
    return (math.hypot(nx - tx, ny - ty) <= ARRIVE_M and tz is not None and nz is not None
            and abs(nz - tz) > ARRIVE_M)


def _passing(speed_mps: float, dist: float) -> bool:
    """About to pass a waypoint dist (m) ahead at speed_mps (horizontal): closer than
    FLY_TO_MIN_S of flight, or FLY_TO_MIN_M (it then says little of where the drone goes
    next)."""
    return dist < max(FLY_TO_MIN_M, FLY_TO_MIN_S * speed_mps)


def _turn_towards(k: _Kinematic, bearing: float) -> tuple[float, float, float]:
    """(speed m/s, duration s, rate rad/s) of k's turn onto bearing at TURN_ACCEL_MPS2; a
    drone too slow to have a course of its own takes the bearing at once (no turn)."""
    speed = max(k.speed, SLOW_MPS)
    turning = _angle(bearing, k.course) if k.speed >= SLOW_MPS else 0.0
    omega = math.copysign(TURN_ACCEL_MPS2 / speed, turning)
    turn_s = abs(turning) / abs(omega) if turning else 0.0
    if k.speed < SLOW_MPS:
        k.course = bearing
    return speed, turn_s, omega


def _turn_onto(k: _Kinematic, here, target) -> tuple[float, float, float, float, float]:
    """k's turn at TURN_ACCEL_MPS2 onto the line that reaches target (east, north m) from
    here, as a copter turning towards a waypoint ends up flying: (speed m/s, turn s, rate
    rad/s, the straight line's length to the target m, its course rad). The line is
    tangent to the turn's circle; turning onto the bearing of the moment instead put the
    line beside the target by up to the turn's radius (a survey's last leg, 27 m long,
    entered 76° off: 5 m beside its end, into the next lane's drone). A target inside
    the turn's circle: the bearing's turn, the line from where it ends."""
    bearing = math.atan2(target[1] - here[1], target[0] - here[0])
    dist = math.hypot(target[0] - here[0], target[1] - here[1])
    speed, turn_s, omega = _turn_towards(k, bearing)
    if not turn_s:
        return speed, 0.0, omega, dist, bearing
    r = speed / abs(omega)
    side = math.copysign(1.0, omega)  # + left (counterclockwise), - right
    cx = here[0] - side * r * math.sin(k.course)
    cy = here[1] + side * r * math.cos(k.course)
    d = math.hypot(target[0] - cx, target[1] - cy)
    if d <= r:  # inside the circle: no tangent
        return speed, turn_s, omega, max(dist - speed * turn_s, 0.0), bearing
    # The tangent point seen from the circle's centre, and the course there.
    beta = math.atan2(target[1] - cy, target[0] - cx)
    course = beta - side * math.acos(r / d) + side * math.pi / 2
    turning = (course - k.course) % (2 * math.pi) if side > 0 else \
        (k.course - course) % (2 * math.pi)
    if turning > 1.5 * math.pi:  # a hair the other way (rounding, a target dead ahead)
        turning = 0.0
    return speed, turning / abs(omega), omega, math.sqrt(d * d - r * r), course


def _along_the_mission(k: _Kinematic, here, claim, brake_mps2: float, motion=None,
                       then=None):
    """k's horizontal profiles along the mission: a turn towards the target (as a lone
    target's), then each leg to the next waypoints, its corners rounded as a turn at
    TURN_ACCEL_MPS2 (the radius v²/a, less where the legs are short: a fillet tangent to
    both legs, so the path cuts the corner inside, as ArduCopter's does), at the drone's
    speed; ending in a stop on the last if the mission stops there (braking at
    brake_mps2), else straight on. A single leg to a stop is flown back up to cruise
    first (_back_to_cruise: the drone slowed in the corner before it), where no corner
    ahead is timed at the drone's speed. Heights: as the motion model says. then: the
    next waypoints after the claim's target (None: the claim's then_m)."""
    speed, turn_s, omega, straight_m, course = _turn_onto(k, here[:2], claim.target_m[:2])
    then = claim.then_m if then is None else then
    points = [claim.target_m] + list(then)
    # The turn, then the line to the target; then the legs between waypoints.
    legs = [(straight_m + speed * turn_s, course)] + [
        (math.hypot(b[0] - a[0], b[1] - a[1]), math.atan2(b[1] - a[1], b[0] - a[0]))
        for a, b in zip(points, points[1:])]
    rise = None
    if any(length <= ARRIVE_M for length, _ in legs):  # (a vertical leg, or repeats)
        legs, rise = _up_to_a_vertical_leg(legs, [here[2]] + [p[2] for p in points])
        legs = [leg for j, leg in enumerate(legs) if j == 0 or leg[0] > ARRIVE_M]
    stops = claim.then_stop or rise is not None
    turns = [_angle(b[1], a[1]) for a, b in zip(legs, legs[1:])]  # at each corner
    for j, theta in enumerate(turns):
        if abs(theta) > _REVERSAL_RAD:
            legs, stops = legs[:j + 1], True  # it turns back there: a copter stops first
            break
    profile = [(turn_s, omega)]
    radius = speed * speed / TURN_ACCEL_MPS2
    cut_in = max(speed * turn_s, 0.0)  # the first leg's length the turn towards it takes
    last = len(legs) - 1
    halve = claim.polygon is not None and not stops
    for j, (length, _) in enumerate(legs):
        cut_out, arc = 0.0, None
        if j < last:
            theta = turns[j]
            half = math.tan(abs(theta) / 2.0)
            if abs(theta) > 1e-3:
                cut_out = min(radius * half, length / 2.0, legs[j + 1][0] / 2.0)
                r = cut_out / half if cut_out > 0.1 else radius  # short legs: turn at it
                cut_out = min(cut_out, r * half)
                arc = (r * abs(theta) / speed, math.copysign(speed / r, theta))
        if j == last and halve:
            # A polygon's last leg known, turned on at the mean rate from its middle (where
            # the leg runs as the circle does), not from its end: a chord's end is half a
            # corner off the circle's course, and that half corner made the path drift
            # off it by a metre in 10 s (10° waypoints 15 m round).
            length /= 2.0
        profile.append((max(length - cut_in - cut_out, 0.0) / speed, 0.0))
        if arc is not None:
            profile.append(arc)
        cut_in = cut_out
    profile.append((FOREVER, 0.0 if stops else _mean_turn_rps(profile[1:])))
    k.turn = profile
    k.along = [(FOREVER, 0.0)]
    if stops:
        total = sum(d * speed for d, _ in profile[:-1])  # the path's length to the stop
        if len(legs) == 1:
            _back_to_cruise(k, motion, claim.max_speed_mps)
        k.along = _stop_profile(k.speed, k.along, total, brake_mps2)
    if rise is not None:
        there_s = sum(d for d, _ in k.along[:-1])  # when it stops below (above) the next
        vertical = _climb_profile(k.climb, there_s, rise,
                                  claim.climb_mps if rise > 0 else claim.descent_mps)
        if vertical is not None:
            k.vertical = vertical


def _mean_turn_rps(profile: list) -> float:
    """The mean turn rate (rad/s) of a mission's corners, from a turn profile
    [(duration s, rate), ...] of legs and corners: from a corner's start to the last
    one's (whole corner-and-leg cycles; 0 with fewer than two corners). Past the last
    waypoint the claim knows of (intent.MAX_NEXT, not the mission's end: that is a stop)
    the mission turns on as its known corners did: going straight on there took a drone
    on a waypoint circle off it, into the other drone's circle."""
    corners = [j for j, (_, w) in enumerate(profile) if w != 0]
    if len(corners) < 2:
        return 0.0
    # From the second corner on where there are three: the first is where the path
    # joins the mission from the drone's own course, no corner of the mission's.
    span = profile[corners[1 if len(corners) > 2 else 0]:corners[-1]]
    return sum([d * w for d, w in span]) / sum([d for d, _ in span])


def _straight_down_to(k: _Kinematic, dist: float, rise: float, claim):
    """Level, heading for a stop below (or above) it: the drone descends (climbs) to it
    from now, at up to WPNAV_SPEED_DN (_UP), not only once the descent shows in the
    track (ArduCopter flies the leg as a line; descending at once is the earlier of the
    two). Without this the path stayed level for the scans between MISSION_CURRENT moving
    to the stop below and the descent showing, and a warning of the descent dropped and
    came back (zones_crossing, flown live: 2 warnings where 1 was expected)."""
    if k.vertical != [(FOREVER, 0.0)] or abs(rise) <= ARRIVE_M:
        return
    vertical = _climb_profile(k.climb, 0.0, rise,
                              claim.climb_mps if rise > 0 else claim.descent_mps)
    if vertical is not None:
        k.vertical = vertical


def _up_to_a_vertical_leg(legs: list, heights: list) -> tuple[list, float | None]:
    """The legs (length m, course) up to the first vertical one (shorter than ARRIVE_M
    and rising or falling more than that, heights[j] -> heights[j + 1], m; None where
    unknown), and that leg's rise (m; None without one): ArduCopter stops there, then
    climbs or descends straight up or down."""
    for j, (length, _) in enumerate(legs):
        below, above = heights[j], heights[j + 1]
        if length <= ARRIVE_M and below is not None and above is not None \
                and abs(above - below) > ARRIVE_M:
            return legs[:max(j, 1)], above - below
    return legs, None


def _climb_profile(climb: float, wait_s: float, rise: float, speed_mps: float):
    """Vertical profile: level for wait_s, then rise (m, + up) at up to speed_mps with
    VERTICAL_ACCEL_MPS2, stopping there; None if the drone climbs or descends now (it is
    not flying level to the leg: as the motion model says) unless it is there already."""
    if wait_s > 0.5 and abs(climb) > SLOW_CLIMB_MPS:
        return None
    up, a = math.copysign(1.0, rise), VERTICAL_ACCEL_MPS2
    c, height = climb * up, abs(rise)  # the climb towards it now, the way to go
    if wait_s > 0.5:
        c = 0.0  # level until there (within SLOW_CLIMB_MPS)
    top = min(speed_mps, math.sqrt(a * height + c * c / 2.0))
    if top <= c:  # too fast to stop short of it: braking is all
        return [(wait_s, 0.0), (c / a, -up * a), (FOREVER, 0.0)]
    gone = (top * top - c * c) / (2 * a) + top * top / (2 * a)
    cruise = max(height - gone, 0.0) / top
    return [(wait_s, -climb / wait_s if wait_s > 0.5 else 0.0), ((top - c) / a, up * a),
            (cruise, 0.0), (top / a, -up * a), (FOREVER, 0.0)]


def _speed_up_only_to(k: _Kinematic, dist: float):
    """A drone speeding up towards a waypoint closer than its acceleration would carry
    it does not go on speeding up in a straight line past it (it turns there, or
    stops): its speed is held instead. Only intent tells a take-off towards a far
    waypoint from the first leg of a circle flown through near ones."""
    (lasts, a), *_ = k.along
    if a > 0 and k.speed * lasts + a * lasts * lasts / 2 > dist:
        k.along = [(FOREVER, 0.0)]


def _speed_up_to_plan(k: _Kinematic, plan_mps: float | None, off_rad: float):
    """A drone speeding up in AUTO towards its waypoint (heading within STOP_HEADING_DEG of
    it), or moving off towards it from a hover (SET_OFF_MPS to twice SLOW_MPS, before the
    track's acceleration shows), speeds up to its mission's speed (plan_mps: the read
    mission's), at WPNAV_ACCEL (TURN_ACCEL_MPS2) or as fast as the track shows, not only
    for manoeuvre_s: a drone setting off from a hover into a head-on was warned of no
    sooner than constant velocity warned of it (issue 36). Unknown where the mission was
    not read."""
    (lasts, a), *_ = k.along
    setting_off = SET_OFF_MPS <= k.speed < SLOW_MPS * 2  # moving off towards it: just began
    speeding = a > 0 and lasts > 0
    if plan_mps is None or not (speeding or setting_off) or \
            off_rad > math.radians(STOP_HEADING_DEG) or k.speed >= plan_mps - CRUISE_GAP_MPS:
        return
    a = max(a, TURN_ACCEL_MPS2)
    k.along = [((plan_mps - k.speed) / a, a), (FOREVER, 0.0)]


def _speed_up_capped(k: _Kinematic, max_speed_mps: float | None):
    """A drone speeding up in AUTO goes no faster than its mission's speed (the last
    DO_CHANGE_SPEED, else WPNAV_SPEED): the speed-up ends there. Not applied to a drone
    already faster than that by SPEED_OVER_PLAN: it is not flying as the plan says."""
    if max_speed_mps is None or k.speed > max_speed_mps * SPEED_OVER_PLAN:
        return
    (lasts, a), *_ = k.along
    if a > 0 and k.speed + a * lasts > max_speed_mps:
        k.along = _speed_up_ending_at(a, k.speed, max_speed_mps)


def _speed_up_ending_at(a: float, now_mps: float, cap_mps: float) -> list:
    """A speed-up at a m/s² (signed) from now_mps to cap_mps (both unsigned speeds) and
    held there: the (lasts s, m/s²) profile of _speed_up_capped and _climb_capped."""
    until = max(cap_mps - now_mps, 0.0) / abs(a)
    return [(until, a), (FOREVER, 0.0)] if until > 0 else [(FOREVER, 0.0)]


def _climb_capped(k: _Kinematic, climb_mps: float, descent_mps: float):
    """A drone speeding up its climb (descent) in AUTO climbs (descends) no faster than
    the mission's vertical speed, climb_mps (descent_mps) m/s (WPNAV_SPEED_UP / _DN,
    MPC_Z_V_AUTO_UP / _DN: Claim's, the autopilot's defaults where unread): the speed-up ends
    there, as _speed_up_capped's does. Carried on for manoeuvre_s, a climb at 1.5 m/s
    speeding up at 1 m/s² was predicted at 4.5 m/s, 20 m above the drone in 10 s. Braking
    towards a hover is left as it is; so is a drone faster than that by SPEED_OVER_PLAN
    (not flying as the plan says)."""
    (lasts, a), *_ = k.vertical
    if a == 0 or lasts <= 0 or k.climb * a < 0:
        return
    cap = climb_mps if a > 0 else descent_mps
    now = abs(k.climb)
    if now > cap * SPEED_OVER_PLAN or now + abs(a) * lasts <= cap:
        return
    k.vertical = _speed_up_ending_at(a, now, cap)


def _stop_profile(speed: float, along: list, dist: float, brake: float) -> list:
    """Along-track profile to stop dist ahead braking at `brake`: first the kinematic
    acceleration (if speeding up) for as long as it can still stop in time, then the
    speed held, then braking."""
    a, lasts = along[0][1], along[0][0]
    accel_s = 0.0
    if a > 0 and len(along) > 1:
        # Longest τ ≤ lasts with s(τ) + v(τ)²/(2b) ≤ dist, s = vτ + aτ²/2, v(τ) = v + aτ.
        qa, qb = a / 2 + a * a / (2 * brake), speed + speed * a / brake
        qc = speed * speed / (2 * brake) - dist
        if qc < 0:
            accel_s = min(lasts, (-qb + math.sqrt(qb * qb - 4 * qa * qc)) / (2 * qa))
    v1 = speed + max(a, 0.0) * accel_s
    gone = speed * accel_s + max(a, 0.0) * accel_s * accel_s / 2
    if v1 <= 0:
        return [(FOREVER, 0.0)]
    cruise = max(dist - gone - v1 * v1 / (2 * brake), 0.0) / v1
    head = [(accel_s, a)] if accel_s > 0 else []
    return head + [(min(cruise, 1e3), 0.0), (v1 / brake, -brake), (FOREVER, 0.0)]


def _stop_vertical(climb: float, rise: float, brake_mps2: float) -> list:
    """Vertical profile that brakes the climb to stop at the target height, when the
    drone climbs towards it; at the target height already (within ARRIVE_M) and
    drifting off it slower than SLOW_CLIMB_MPS, that height held (the drift braked at
    VERTICAL_ACCEL_MPS2); else the climb as it is."""
    if climb * rise > 0 and climb * climb / (2 * abs(rise)) <= STOP_MARGIN * brake_mps2:
        b = max(brake_mps2, climb * climb / (2 * abs(rise)))
        cruise = max(abs(rise) - climb * climb / (2 * b), 0.0) / abs(climb)
        return [(min(cruise, 1e3), 0.0), (abs(climb) / b, -math.copysign(b, climb)),
                (FOREVER, 0.0)]
    if climb and abs(rise) <= ARRIVE_M and abs(climb) < SLOW_CLIMB_MPS:
        # Position control holds the leg's height: a slow drift off it is GPS noise in
        # the climb rate. Carried on for one drone and braked for the other (climbing
        # towards its height), it parted two level drones by a metre in 10 s, and the
        # warning of their crossing came and went (issue 18).
        return [(abs(climb) / VERTICAL_ACCEL_MPS2,
                 -math.copysign(VERTICAL_ACCEL_MPS2, climb)), (FOREVER, 0.0)]
    return [(FOREVER, 0.0)]


def drone_paths(states, motion: str, manoeuvre_s: float, brake_mps2: float = 2.5,
                lookahead_s: float | None = None) -> tuple[paths.Paths, list[bool]]:
    """The predicted paths of drones (daemon.model.inputs.DroneState's fields: the tracker's
    TrackState has them), and per drone whether its claim shaped the path. lookahead_s: the warning
    look-ahead (s), over which a speed-up to an unknown speed is not surer than the
    straight line on (_speeds_up_to_unknown)."""
    model = kinematic(motion)
    if model == "constant-velocity" and not uses_intent(motion):
        return (paths.constant_velocity([s.pos_m for s in states], [s.vel_mps for s in states]),
                [False] * len(states))
    kin = [_Kinematic(s, model, manoeuvre_s) for s in states]
    used = [uses_intent(motion) and _intent_path(s, k, brake_mps2) for s, k in zip(states, kin)]
    level = [False] * len(states)
    for n, (s, k, claimed) in enumerate(zip(states, kin, used)):
        if claimed:
            k.straight_too = False  # the claim, not the turn, shapes its path
        if _next_unknown(s) or _speeds_up_to_unknown(s, k, claimed, lookahead_s):
            k.straight_too = True  # its path is a guess: the straight line as likely
        takeoff = s.takeoff_m
        if uses_intent(motion) and takeoff is not None and _take_off(k, s.pos_m[2], takeoff):
            k.straight_too = False
            level[n] = True  # its climb stops: the straight line on is flown level
        floor = s.floor_m
        if uses_intent(motion) and floor is not None:
            k.straight_too = False
            # LAND descends where the drone is: ArduCopter and PX4 hold the horizontal
            # position (what drift there is, is position control's, not a course).
            k.along = [(k.speed / brake_mps2, -brake_mps2), (FOREVER, 0.0)]
            k.turn = [(FOREVER, 0.0)]
            k.vertical = _land_vertical(k.climb, s.pos_m[2] - floor, brake_mps2)
    return paths.from_phases([s.pos_m for s in states], [k.speed for k in kin],
                             [k.course for k in kin], [k.climb for k in kin],
                             [_merge(k.along, k.turn) for k in kin],
                             [_vertical(k.vertical) for k in kin],
                             [k.straight_too for k in kin], level if any(level) else None), used


def _take_off(k: _Kinematic, z_m: float, top_m: float) -> bool:
    """A drone taking off (TrackState.takeoff_m: the height top_m its climb stops at, ENU
    m; it is at z_m) climbs to that height and stops there, braking at up to
    VERTICAL_ACCEL_MPS2 (ArduCopter's take-off: WPNAV_ACCEL_Z), holding its horizontal
    position: a climb from the hangar's floor to 4 m under a 12 m ceiling, carried on,
    warned of the ceiling at every take-off. Only while it can still stop there (no more
    than STOP_MARGIN of that braking needed): a drone climbing on past it is predicted as
    the motion model says, at that scan. True if the path is the take-off's."""
    rise = top_m - z_m
    if k.climb <= SLOW_DESCENT_MPS:
        return False
    need = k.climb * k.climb / (2 * rise) if rise > 0 else math.inf
    if need > STOP_MARGIN * VERTICAL_ACCEL_MPS2:
        # Past its height (one nobody said: the site's), or too fast to stop there: a climb
        # that brakes all the same ends where its braking does (not after manoeuvre_s);
        # one that does not, climbs on.
        (lasts, az), *_ = k.vertical
        if az >= 0 or lasts <= 0:
            return False
        k.vertical = [(k.climb / -az, az), (FOREVER, 0.0)]
        _hold_place(k)
        return True
    b = max(VERTICAL_ACCEL_MPS2, need)
    cruise = max(rise - k.climb * k.climb / (2 * b), 0.0) / k.climb
    k.vertical = [(cruise, 0.0), (k.climb / b, -b), (FOREVER, 0.0)]
    _hold_place(k)
    return True


def _hold_place(k: _Kinematic):
    """A copter taking off holds its place: what drift it has is braked to a stop."""
    k.along = [(k.speed / VERTICAL_ACCEL_MPS2, -VERTICAL_ACCEL_MPS2), (FOREVER, 0.0)] \
        if k.speed > 0 else [(FOREVER, 0.0)]
    k.turn = [(FOREVER, 0.0)]


def _land_vertical(climb: float, height_m: float, brake_mps2: float) -> list:
    """A landing drone's vertical profile: its descent goes on to the ground height_m
    below and stops there (braking at brake_mps2 at the last), never through it; a drone
    not descending (yet): its climb as it is."""
    if climb >= -SLOW_DESCENT_MPS:
        return [(FOREVER, 0.0)]
    down = -climb
    if height_m <= 0:  # on the ground (or GPS says below it): it stops at once
        return [(down / brake_mps2, brake_mps2), (FOREVER, 0.0)]
    cruise = max(height_m - down * down / (2 * brake_mps2), 0.0) / down
    return [(cruise, 0.0), (down / brake_mps2, brake_mps2), (FOREVER, 0.0)]


def _vertical(profile: list) -> list:
    return [(0.0 if d == FOREVER else d, a) for d, a in profile]
