"""Candidate manoeuvres as predicted paths (ENU, SI), in daemon.model.paths' form.

Every candidate starts after reaction_s (the operator's reaction: until then the drone
flies straight on at its present velocity), then:

- `stop`: brakes along its track at brake_mps2 to a hover, and its climb or descent at
  vertical_accel_mps2 to none; holds there;
- `climb` / `descend` to height_m (ENU, above the site origin): brakes to a hover as
  `stop` does, and flies its height there at up to climb_mps / descent_mps, accelerating
  and braking at vertical_accel_mps2 (a climb or descent it was in is first stopped if it
  goes the other way);
- `turn` to course_deg (compass: 0 north, 90 east) at its present speed and climb, by the
  shorter way, at the turn rate its lateral acceleration allows (turn_accel_mps2 / speed,
  at most max_turn_rps);
- `slow` to speed_mps (horizontal), braking at brake_mps2, its climb unchanged;
- `continue`: the drone's own predicted path (not made here: the scan's);
- and, for the vertical-speed bands only, `vertical_speed`: its horizontal velocity kept,
  its climb changed to speed_mps (m/s, up; negative: a descent) at vertical_accel_mps2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from daemon.autopilots import ARDUPILOT
from daemon.model import paths

ACTIONS = ("stop", "climb", "descend", "turn", "slow", "continue")
STILL_MPS = 0.1  # slower than this a drone has no course to turn from


@dataclass(frozen=True)
class Limits:
    """What an autopilot flies a manoeuvre at (SI). The defaults are ArduCopter's, as its
    profile gives them (daemon.autopilots.ardupilot): LOIT_BRK_ACCEL 250 cm/s² (brake),
    WPNAV_SPEED_UP / _DN 250 / 150 cm/s (climb, descent), WPNAV_ACCEL_Z 100 cm/s² (vertical
    acceleration), WPNAV_ACCEL 250 cm/s² (the lateral acceleration of a turn), and at most
    90°/s of turn."""

    brake_mps2: float = ARDUPILOT.brake_mps2
    climb_mps: float = ARDUPILOT.climb_mps
    descent_mps: float = ARDUPILOT.descent_mps
    vertical_accel_mps2: float = ARDUPILOT.vertical_accel_mps2
    turn_accel_mps2: float = ARDUPILOT.turn_accel_mps2
    max_turn_rps: float = math.pi / 2


@dataclass(frozen=True)
class Candidate:
    """One manoeuvre: its action (ACTIONS) and its target: height_m (climb, descend; ENU
    m), course_deg (turn; compass degrees), speed_mps (slow; horizontal m/s)."""

    action: str
    height_m: float | None = None
    course_deg: float | None = None
    speed_mps: float | None = None


def candidate_paths(pos_m, vel_mps, candidates, limits: Limits, reaction_s: float
                    ) -> paths.Paths:
    """One drone's candidate manoeuvres as Paths, one row per candidate (none may be
    `continue`). pos_m, vel_mps: the drone now (ENU m, m/s)."""
    pos = tuple(float(x) for x in pos_m)
    vel = tuple(float(x) for x in vel_mps)
    speed, course = math.hypot(vel[0], vel[1]), math.atan2(vel[1], vel[0])
    horizontal, vertical = [], []
    for c in candidates:
        h, v = _phases(c, pos, vel, speed, course, limits, reaction_s)
        horizontal.append(h)
        vertical.append(v)
    n = len(candidates)
    return paths.from_phases([pos] * n, [speed] * n, [course] * n, [vel[2]] * n,
                             horizontal, vertical)


def _phases(c: Candidate, pos, vel, speed: float, course: float, limits: Limits,
            reaction_s: float) -> tuple[list, list]:
    """(horizontal phases, vertical phases) of one candidate, as paths.from_phases takes
    them: (duration s, along-track m/s², turn rad/s) and (duration s, m/s²)."""
    react_h, react_v = [(reaction_s, 0.0, 0.0)], [(reaction_s, 0.0)]
    climb = vel[2]
    if c.action == "stop":
        return react_h + _brake(speed, 0.0, limits), react_v + _level_off(climb, limits)
    if c.action in ("climb", "descend"):
        if c.height_m is None:
            raise ValueError(f"{c.action} needs height_m")
        rise = c.height_m - (pos[2] + climb * reaction_s)
        top = limits.climb_mps if rise >= 0 else limits.descent_mps
        return (react_h + _brake(speed, 0.0, limits),
                react_v + to_height(climb, rise, top, limits.vertical_accel_mps2))
    if c.action == "turn":
        if c.course_deg is None:
            raise ValueError("turn needs course_deg")
        return react_h + _turn(speed, course, c.course_deg, limits), react_v
    if c.action == "slow":
        if c.speed_mps is None or c.speed_mps < 0:
            raise ValueError("slow needs speed_mps >= 0")
        return react_h + _brake(speed, min(c.speed_mps, speed), limits), react_v
    if c.action == "vertical_speed":
        if c.speed_mps is None:
            raise ValueError("vertical_speed needs speed_mps")
        return react_h, react_v + _to_rate(climb, c.speed_mps, limits)
    raise ValueError(f"no path is made for {c.action!r} here (actions: {ACTIONS})")


def _brake(speed: float, to_mps: float, limits: Limits) -> list:
    """Braking along the track from speed to to_mps (m/s), then steady."""
    if speed <= to_mps:
        return [(0.0, 0.0, 0.0)]
    return [((speed - to_mps) / limits.brake_mps2, -limits.brake_mps2, 0.0), (0.0, 0.0, 0.0)]


def _to_rate(climb: float, rate_mps: float, limits: Limits) -> list:
    """A climb (m/s) changed to rate_mps at the vertical acceleration, then held."""
    if climb == rate_mps:
        return [(0.0, 0.0)]
    a = limits.vertical_accel_mps2
    return [(abs(rate_mps - climb) / a, math.copysign(a, rate_mps - climb)), (0.0, 0.0)]


def _level_off(climb: float, limits: Limits) -> list:
    """A climb or descent (m/s) brought to none at the vertical acceleration."""
    if climb == 0.0:
        return [(0.0, 0.0)]
    a = limits.vertical_accel_mps2
    return [(abs(climb) / a, -math.copysign(a, climb)), (0.0, 0.0)]


def to_height(climb: float, rise_m: float, top_mps: float, accel_mps2: float) -> list:
    """Vertical phases (duration s, m/s²) from a climb rate (m/s, up) to rest rise_m above
    (below: negative) where they start, at up to top_mps, accelerating and braking at
    accel_mps2: first any climb the wrong way stopped, then to top_mps or less (a
    triangle where the rise is too short), then braked to rest. A climb too fast to stop
    before the height stops past it."""
    a, out = accel_mps2, []
    s = 1.0 if rise_m >= 0 else -1.0
    if climb * s < 0:  # going the other way: stop first
        t = abs(climb) / a
        out.append((t, s * a))
        rise_m -= climb * t / 2
        climb = 0.0
    w = abs(climb)
    if w > top_mps:  # faster than the manoeuvre climbs: slow to it first
        t = (w - top_mps) / a
        out.append((t, -s * a))
        rise_m -= s * (w + top_mps) / 2 * t
        w = top_mps
    d = abs(rise_m)
    if w * w / (2 * a) >= d:  # cannot stop sooner: brake now
        return out + ([(w / a, -s * a)] if w > 0 else []) + [(0.0, 0.0)]
    peak = min(top_mps, math.sqrt(a * d + w * w / 2))
    t1, t3 = (peak - w) / a, peak / a
    cruise = (d - (peak * peak - w * w) / (2 * a) - peak * peak / (2 * a)) / peak
    return out + [(t1, s * a), (max(cruise, 0.0), 0.0), (t3, -s * a), (0.0, 0.0)]


def _turn(speed: float, course: float, course_deg: float, limits: Limits) -> list:
    """A turn at speed (m/s) from course (math angle, rad) to course_deg (compass), the
    shorter way, then straight on."""
    target = math.radians(90.0 - course_deg)
    delta = math.remainder(target - course, 2 * math.pi)
    if speed < STILL_MPS or delta == 0.0:
        return [(0.0, 0.0, 0.0)]
    rate = min(limits.turn_accel_mps2 / speed, limits.max_turn_rps)
    return [(abs(delta) / rate, 0.0, math.copysign(rate, delta)), (0.0, 0.0, 0.0)]


def compass_deg(course_rad: float) -> float:
    """A math angle (rad: 0 east, counterclockwise) as a compass course in [0, 360)."""
    return (90.0 - math.degrees(course_rad)) % 360.0
