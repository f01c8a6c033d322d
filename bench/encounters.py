"""Random two-drone encounters of each manoeuvring class, flown by the kinematic
multicopter of sitl_scenarios.kinematics (speed and acceleration limits, slowing to
stop at a stop waypoint, flying through the others, and stopping at an AUTO mission's
last waypoint as ArduCopter does), for the alerting study.

Each drone flies a list of legs: (target ENU m, speed m/s, stop: bool, hold s). While a
leg is flown, the drone's intent is that leg's target, as an autopilot reports it:
ArduPilot's NAV_CONTROLLER_OUTPUT (the target waypoint, in AUTO) or, for a stop,
POSITION_TARGET_GLOBAL_INT (a GUIDED position target).

Classes (name: what; conflict or not by the random draw):
- straight: constant velocity on random headings, the closest approach 0-15 m / 0-5 m;
- accelerating: as straight, both starting from a hover 8-20 s before;
- circle-opposite: both circle one airframe in opposite directions, radii 0-3 m apart;
- circle-concentric: circles about one centre, radii 6-14 m apart (safe);
- circle-crossing: two circles through one point, passing it up to 8 s apart;
- turn-in: one flies straight; the other flies a leg, then turns 60-120° at a
  waypoint into the first one's path;
- decel-stop: one hovers, the other approaches at 3-6 m/s and stops 1-12 m short;
- climb-past: one hovers, the other climbs past it 1-9 m beside.

Issue 36:
- setpoint-circles: concentric circles flown by streamed setpoints over radii 5-30 m (6-20 m
  apart: safe) at 2-6 m/s, either sense each;
- lane-corner: in AUTO, one drone east along a lane; the other south to a corner waypoint,
  then west along a lane 6-12 m beside the first one's (safe), passing it;
- hover-head-on: one drone hovers, then accelerates at 1.5-2.5 m/s² into a head-on with
  the other, flying at it at 2-6 m/s (a miss of 0-3 m: conflicts).

Mission-flown and setpoint-streamed (issue 18):
- polygon-opposite, polygon-concentric: circle-opposite and circle-concentric flown as
  coarser waypoint polygons, 15-45° between waypoints (ArduCopter cuts each corner);
- survey-lanes: two drones survey side by side, three 25-40 m lanes each (AUTO
  waypoints, the turns between lanes flown through), their inner lanes 2-14 m apart,
  each starting up to 6 s apart from either end;
- setpoint-opposite, setpoint-concentric: the circles flown in GUIDED by a companion's
  stream of position + velocity setpoints moving round the circle (as orbit scripts do),
  the drone following its moving setpoint; the autopilot reports the setpoint with
  its velocity (Encounter.target_vel).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from sitl_scenarios.kinematics import Kinematic, corner_cut_m, step  # noqa: E402

TRUTH_HZ = 50.0
DURATION_S = 45.0
# New classes go at the end: each class's encounters are drawn from its own index.
CLASSES = ("straight", "accelerating", "circle-opposite", "circle-concentric", "circle-crossing",
           "turn-in", "decel-stop", "climb-past", "polygon-opposite", "polygon-concentric",
           "survey-lanes", "setpoint-opposite", "setpoint-concentric",
           "setpoint-circles", "lane-corner", "hover-head-on")
TURNING = ("circle-opposite", "circle-concentric", "circle-crossing", "turn-in")
MISSION_AND_SETPOINT = ("polygon-opposite", "polygon-concentric", "survey-lanes",
                        "setpoint-opposite", "setpoint-concentric", "setpoint-circles",
                        "lane-corner")
ACCELERATING = ("accelerating", "decel-stop", "climb-past", "hover-head-on")
MAX_ACCEL = 2.5  # m/s², as ArduCopter's WPNAV_ACCEL default


@dataclass
class Leg:
    target: tuple[float, float, float]
    speed: float
    stop: bool = False
    hold_s: float = 0.0


@dataclass
class Flight:
    """One drone: start position and legs; start_s: when it starts its first leg."""

    start: tuple[float, float, float]
    legs: list[Leg]
    start_s: float = 0.0
    initial_vel: tuple[float, float, float] = (0.0, 0.0, 0.0)
    # A streamed setpoint instead of legs: time (s) -> (position, velocity), ENU.
    setpoint: object = None
    accel_mps2: float = 2.5  # how hard it accelerates (ArduCopter's WPNAV_ACCEL default)


SETPOINT_GAIN = 1.0  # a setpoint follower closes its position error at this rate (1/s)


def follow(st: Kinematic, sp, sv, dt: float):
    """One step of following a position + velocity setpoint as a position controller does:
    the setpoint's velocity fed forward plus SETPOINT_GAIN times the position error, the
    change of velocity limited by the drone's acceleration."""
    want = sv + SETPOINT_GAIN * (sp - np.asarray(st.pos_m))
    dv = want - np.asarray(st.vel_mps)
    limit = st.max_accel_mps2 * dt
    if np.linalg.norm(dv) > limit:
        dv *= limit / np.linalg.norm(dv)
    new = np.asarray(st.vel_mps) + dv
    st.pos_m = list(np.asarray(st.pos_m) + (np.asarray(st.vel_mps) + new) / 2 * dt)
    st.vel_mps = list(new)


@dataclass
class Encounter:
    kind: str
    t: np.ndarray  # (K,) s
    pos: np.ndarray  # (2, K, 3) ENU m
    vel: np.ndarray  # (2, K, 3) m/s
    target: np.ndarray  # (2, K, 3): the leg's target (intent), NaN while holding still
    stop: np.ndarray  # (2, K) bool: that target is a stop
    extra: dict = field(default_factory=dict)
    target_vel: np.ndarray | None = None  # (2, K, 3): a streamed setpoint's velocity, or NaN
    leg: np.ndarray | None = None  # (2, K) int: the leg flown (its index), -1 when none
    legs: tuple = ()  # per drone, its Flight's legs (the mission it flies in AUTO)


def fly(f: Flight, t: np.ndarray):
    dt = t[1] - t[0]
    st = Kinematic(list(f.start), list(f.initial_vel), 12.0, f.accel_mps2)
    pos, vel = np.empty((t.size, 3)), np.empty((t.size, 3))
    target = np.full((t.size, 3), np.nan)
    target_vel = np.full((t.size, 3), np.nan)
    stop = np.zeros(t.size, dtype=bool)
    flown = np.full(t.size, -1)
    leg, hold_until = 0, None
    cuts = corner_cuts(f)
    mission = in_auto(f.legs)
    for k, now in enumerate(t):
        if f.setpoint is not None:
            sp, sv = (np.asarray(x, dtype=float) for x in f.setpoint(now))
            target[k], target_vel[k] = sp, sv
            follow(st, sp, sv, dt)
        elif now >= f.start_s and leg < len(f.legs):
            g = f.legs[leg]
            target[k], stop[k], flown[k] = g.target, g.stop, leg
            # ArduCopter stops at its mission's last waypoint (no next one to fly on to).
            last = mission and leg == len(f.legs) - 1
            arrived = step(st, list(g.target), g.speed, dt, g.stop or last, cuts[leg])
            if arrived and hold_until is None:
                hold_until = now + g.hold_s
            if hold_until is not None and now >= hold_until:
                hold_until, leg = None, leg + 1
        elif leg >= len(f.legs) or now < f.start_s:
            if now < f.start_s and any(f.initial_vel):  # flying in before the legs
                st.pos_m = [p + v * dt for p, v in zip(st.pos_m, st.vel_mps)]
            else:
                step(st, list(st.pos_m), 0.0, dt)  # hold: brake to a stop
        pos[k], vel[k] = st.pos_m, st.vel_mps
    return pos, vel, target, stop, target_vel, flown


def in_auto(legs) -> bool:
    """Whether a drone flies its legs as an AUTO mission: legs, none of them a stop (the
    study flies a stop as a GUIDED position target)."""
    return bool(legs) and not any(g.stop for g in legs)


def corner_cuts(f: Flight) -> list[float]:
    """Per leg, how close to its target the drone turns onto the next one: ArduCopter's
    corner (sitl_scenarios.kinematics.corner_cut_m) where the next leg follows a waypoint
    flown through; else 0 (step's own arrival)."""
    points = [f.start] + [g.target for g in f.legs]
    return [corner_cut_m(points[j], g.target, points[j + 2], g.speed, MAX_ACCEL)
            if not g.stop and j + 1 < len(f.legs) else 0.0 for j, g in enumerate(f.legs)]


def encounter(kind: str, flights: tuple[Flight, Flight], **extra) -> Encounter:
    t = np.arange(0.0, DURATION_S, 1.0 / TRUTH_HZ)
    parts = [fly(f, t) for f in flights]
    streamed = any(f.setpoint is not None for f in flights)
    return Encounter(kind, t, *(np.stack([p[n] for p in parts]) for n in range(4)), extra,
                     np.stack([p[4] for p in parts]) if streamed else None,
                     np.stack([p[5] for p in parts]), tuple(f.legs for f in flights))


def _dir(h):
    return np.array([math.sin(h), math.cos(h), 0.0])


def straight(rng, accelerating=False) -> Encounter:
    t_cpa = 25.0
    speeds = rng.uniform(1.0, 8.0, 2)
    heads = rng.uniform(0, 2 * math.pi, 2)
    vel = [speeds[d] * _dir(heads[d]) for d in range(2)]
    rel = vel[1] - vel[0]
    across = np.array([-rel[1], rel[0], 0.0]) / (np.linalg.norm(rel[:2]) + 1e-9)
    at_cpa = [np.array([0.0, 0.0, 8.0]),
              np.array([0.0, 0.0, 8.0]) + across * rng.uniform(0, 15) + [0, 0, rng.uniform(0, 5)]]
    flights = []
    for d in range(2):
        if accelerating:
            lead = rng.uniform(8.0, 20.0)  # starts from a hover this long before the CPA
            # Accelerating at MAX_ACCEL to speed: the drone is behind a constant-velocity
            # drone by v²/(2a); start that much further back so it meets as planned.
            catch_up = speeds[d] ** 2 / (2 * MAX_ACCEL)
            start = at_cpa[d] - _dir(heads[d]) * (speeds[d] * lead + catch_up)
            end = at_cpa[d] + _dir(heads[d]) * speeds[d] * 30
            flights.append(Flight(tuple(start), [Leg(tuple(end), speeds[d])],
                                  start_s=t_cpa - lead - speeds[d] / MAX_ACCEL))
        else:
            start = at_cpa[d] - vel[d] * t_cpa
            end = at_cpa[d] + vel[d] * 30
            flights.append(Flight(tuple(start), [Leg(tuple(end), speeds[d])],
                                  initial_vel=tuple(vel[d])))
    return encounter("accelerating" if accelerating else "straight", tuple(flights))


def circle_legs(centre, radius, height, start_deg, clockwise, speed, degrees, step_deg=10.0):
    sign = 1 if clockwise else -1
    legs = []
    for k in range(1, int(degrees / step_deg) + 1):
        b = math.radians(start_deg + sign * step_deg * k)
        legs.append(Leg((centre[0] + radius * math.sin(b), centre[1] + radius * math.cos(b),
                         height), speed))
    return legs


def on_circle(centre, radius, height, deg):
    b = math.radians(deg)
    return (centre[0] + radius * math.sin(b), centre[1] + radius * math.cos(b), height)


def circle_opposite(rng, step_deg=10.0, kind="circle-opposite") -> Encounter:
    r = rng.uniform(10, 20)
    gap = rng.uniform(0, 3)
    v = rng.uniform(2, 5, 2)
    meet = rng.uniform(0, 360)
    # Each flies 60-140° to the meeting point, starting that far round it (so they
    # start 80-240° apart round the circle, not on top of each other).
    arcs = rng.uniform(60, 140, 2)
    flights = []
    for d, (radius, cw) in enumerate(((r, True), (r + gap, False))):
        start_deg = meet - arcs[d] if cw else meet + arcs[d]
        legs = circle_legs((0, 0), radius, 6.0, start_deg, cw, v[d], arcs[d] + 90, step_deg)
        flights.append(Flight(on_circle((0, 0), radius, 6.0, start_deg), legs,
                              start_s=rng.uniform(2, 4) if d else 2.0))
    return encounter(kind, tuple(flights))


def circle_concentric(rng, step_deg=10.0, kind="circle-concentric") -> Encounter:
    r = rng.uniform(8, 14)
    gap = rng.uniform(6, 14)
    v = rng.uniform(2, 5, 2)
    same = rng.random() < 0.5
    flights = []
    for d, radius in enumerate((r, r + gap)):
        cw = True if same or d == 0 else False
        start = rng.uniform(0, 360)
        legs = circle_legs((0, 0), radius, 6.0, start, cw, v[d], 400, step_deg)
        flights.append(Flight(on_circle((0, 0), radius, 6.0, start), legs, start_s=2.0))
    return encounter(kind, tuple(flights))


def polygon(rng, concentric: bool) -> Encounter:
    """A circle class flown as a coarser waypoint polygon: 15-45° a side."""
    step_deg = float(rng.uniform(15, 45))
    if concentric:
        return circle_concentric(rng, step_deg, "polygon-concentric")
    return circle_opposite(rng, step_deg, "polygon-opposite")


def survey_lanes(rng) -> Encounter:
    """Two lawnmower surveys side by side, each flying its three lanes from the outer one
    in: their inner lanes gap_m apart (x = -gap/2 and +gap/2), lanes spacing_m apart."""
    gap, spacing, length = rng.uniform(2, 14), rng.uniform(8, 12), rng.uniform(25, 40)
    v = rng.uniform(3, 5, 2)
    flights = []
    for d, side in enumerate((-1.0, 1.0)):
        xs = [side * (gap / 2 + k * spacing) for k in (2, 1, 0)]
        north = rng.random() < 0.5  # the first lane flown northwards, else southwards
        ends = (0.0, length) if north else (length, 0.0)
        points = []
        for k, x in enumerate(xs):
            a, b = ends if k % 2 == 0 else ends[::-1]
            points += [(x, a, 6.0), (x, b, 6.0)]
        heading = 1.0 if north else -1.0
        late_s = rng.uniform(0, 6) if d else 0.0
        # Flying in along its first lane, reaching its start late_s later than the other.
        start = (xs[0], ends[0] - heading * (5.0 + v[d] * late_s), 6.0)
        flights.append(Flight(start, [Leg(p, v[d]) for p in points], start_s=late_s,
                              initial_vel=(0.0, heading * v[d], 0.0)))
    return encounter("survey-lanes", tuple(flights), gap_m=gap)


def setpoint_circle(centre, radius, height, start_deg, clockwise, speed, start_s,
                    degrees=math.inf):
    """A setpoint streamed round a circle (bearing start_deg at start_s, then moving at
    speed for `degrees`): time -> (position, velocity), ENU; still before and after."""
    sign = 1 if clockwise else -1
    end_s = start_s + math.radians(degrees) * radius / speed

    def at(now):
        flown = speed * (min(max(now, start_s), end_s) - start_s) / radius
        b = math.radians(start_deg + sign * math.degrees(flown))
        pos = (centre[0] + radius * math.sin(b), centre[1] + radius * math.cos(b), height)
        moving = speed if start_s <= now < end_s else 0.0
        vel = (sign * moving * math.cos(b), -sign * moving * math.sin(b), 0.0)
        return pos, vel
    return at


def setpoint_opposite(rng) -> Encounter:
    """circle-opposite flown by streamed setpoints (the drones already circling)."""
    r, gap, v = rng.uniform(10, 20), rng.uniform(0, 3), rng.uniform(2, 5, 2)
    meet, arcs = rng.uniform(0, 360), rng.uniform(60, 140, 2)
    flights = []
    for d, (radius, cw) in enumerate(((r, True), (r + gap, False))):
        t_meet = 25.0  # both reach the meeting point then (and fly on 90° past it)
        start_s = t_meet - math.radians(arcs[d]) * radius / v[d]
        start_deg = meet - arcs[d] if cw else meet + arcs[d]
        sp = setpoint_circle((0, 0), radius, 6.0, start_deg, cw, v[d], start_s, arcs[d] + 90)
        pos, vel = sp(0.0)
        flights.append(Flight(pos, [], initial_vel=vel, setpoint=sp))
    return encounter("setpoint-opposite", tuple(flights))


def setpoint_concentric(rng) -> Encounter:
    """circle-concentric flown by streamed setpoints (radii 6-14 m apart: safe)."""
    r, gap, v = rng.uniform(8, 14), rng.uniform(6, 14), rng.uniform(2, 5, 2)
    same = rng.random() < 0.5
    flights = []
    for d, radius in enumerate((r, r + gap)):
        cw = True if same or d == 0 else False
        sp = setpoint_circle((0, 0), radius, 6.0, rng.uniform(0, 360), cw, v[d], 0.0)
        pos, vel = sp(0.0)
        flights.append(Flight(pos, [], initial_vel=vel, setpoint=sp))
    return encounter("setpoint-concentric", tuple(flights))


def circle_crossing(rng) -> Encounter:
    r = rng.uniform(8, 15)
    v = rng.uniform(2, 5)
    sep = rng.uniform(0.8, 1.6) * r  # centres this far apart: the circles cross
    late_s = rng.uniform(-8, 8)
    cross = (0.0, math.sqrt(max(r * r - (sep / 2) ** 2, 0.0)))  # a crossing point
    centres = ((-sep / 2, 0.0), (sep / 2, 0.0))
    flights = []
    for d, c in enumerate(centres):
        deg = math.degrees(math.atan2(cross[0] - c[0], cross[1] - c[1]))
        cw = d == 0
        arc = 160.0
        start_deg = deg - arc if cw else deg + arc
        legs = circle_legs(c, r, 6.0, start_deg, cw, v, arc + 120)
        flights.append(Flight(on_circle(c, r, 6.0, start_deg), legs,
                              start_s=2.0 + (late_s if d else 0.0) + 4.0))
    return encounter("circle-crossing", tuple(flights))


def turn_in(rng) -> Encounter:
    v = rng.uniform(2, 5, 2)
    turn = math.radians(rng.uniform(60, 120)) * rng.choice([-1, 1])
    miss = rng.uniform(0, 12)
    t_meet = 25.0
    # Drone 0 flies east along y = 0; drone 1 flies a leg, turns at P, then aims at the
    # point where drone 0 will be when it gets there (plus a miss across).
    meet = np.array([0.0, 0.0, 6.0])
    h1 = math.pi / 2 + turn  # its heading after the turn (drone 0 heads east: pi/2)
    after = rng.uniform(15, 30)  # metres from the turn to the meeting point
    p_turn = meet + miss * _dir(h1 + math.pi / 2) - after * _dir(h1)
    before = rng.uniform(25, 40)
    h0 = h1 - turn  # before the turn
    start1 = p_turn - before * _dir(h0)
    end1 = p_turn + (after + 30) * _dir(h1)
    # Drone 1 reaches the meeting point at about (before + after) / v + turn slowing.
    t1 = (before + after) / v[1] + 2.0
    start0 = meet - np.array([v[0] * t_meet, 0, 0])
    flights = (Flight(tuple(start0), [Leg((60.0 + v[0] * 20, 0.0, 6.0), v[0])],
                      initial_vel=(v[0], 0.0, 0.0)),
               Flight(tuple(start1), [Leg(tuple(p_turn), v[1]), Leg(tuple(end1), v[1])],
                      start_s=max(t_meet - t1, 0.0)))
    return encounter("turn-in", flights)


def decel_stop(rng) -> Encounter:
    v = rng.uniform(3, 6)
    short = rng.uniform(1, 12)
    head = rng.uniform(0, 2 * math.pi)
    hover = np.array([0.0, 0.0, 6.0])
    start = hover - 45 * _dir(head)
    stop_at = hover - short * _dir(head)
    back = hover - (short + 15) * _dir(head)
    flights = (Flight(tuple(hover), [Leg(tuple(hover), 0.1, True, 60)]),
               Flight(tuple(start), [Leg(tuple(stop_at), v, True, 6.0), Leg(tuple(back), 2.0,
                                                                            True, 30)],
                      start_s=8.0))
    return encounter("decel-stop", flights, short_m=short)


def climb_past(rng) -> Encounter:
    offset = rng.uniform(1, 9)
    h = 8.0
    v = rng.uniform(1.5, 3.0)
    head = rng.uniform(0, 2 * math.pi)
    hover = np.array([0.0, 0.0, h])
    base = hover + offset * _dir(head)
    low, high = base + [0, 0, -6.0], base + [0, 0, 6.0]
    flights = (Flight(tuple(hover), [Leg(tuple(hover), 0.1, True, 60)]),
               Flight(tuple(low), [Leg(tuple(low), 1.0, True, rng.uniform(2, 8)),
                                   Leg(tuple(high), v, True, 20)], start_s=6.0))
    return encounter("climb-past", flights, offset_m=offset)


def setpoint_circles(rng) -> Encounter:
    """Concentric circles flown by streamed setpoints, radii 5-30 m and 6-20 m apart (safe),
    2-6 m/s (at most what a copter follows round its circle: 2 m/s² towards the centre),
    each either sense."""
    while True:
        r, gap = rng.uniform(5, 24), rng.uniform(6, 20)
        if r + gap <= 30:
            break
    v = np.minimum(rng.uniform(2, 6, 2), np.sqrt(2.0 * np.array([r, r + gap])))
    senses = rng.random(2) < 0.5
    flights = []
    for d, radius in enumerate((r, r + gap)):
        sp = setpoint_circle((0, 0), radius, 8.0, rng.uniform(0, 360), bool(senses[d]), v[d],
                             0.0)
        pos, vel = sp(0.0)
        flights.append(Flight(pos, [], initial_vel=vel, setpoint=sp))
    return encounter("setpoint-circles", tuple(flights), gap_m=gap)


def lane_corner(rng) -> Encounter:
    """AUTO at 2-5 m/s, 8 m up: drone 0 east along n = 0; drone 1 south along e = east_m to
    a corner waypoint at (east_m, gap), then west along n = gap, passing drone 0 gap m
    (6-12) apart, the two abeam 2-12 s after the corner."""
    v, gap, east = rng.uniform(2, 5), rng.uniform(6, 12), rng.uniform(5, 20)
    abeam_s = rng.uniform(2, 12)  # after drone 1's corner
    north_m = rng.uniform(25, 40)  # drone 1's southward leg
    t_corner = 4.0 + north_m / v
    t_abeam = t_corner + abeam_s
    x_abeam = east - v * abeam_s  # where drone 1 is then (westward from the corner)
    start0 = (x_abeam - v * t_abeam, 0.0, 8.0)
    f0 = Flight(start0, [Leg((x_abeam + 60.0, 0.0, 8.0), v), Leg((x_abeam + 61.0, 20.0, 8.0), v)],
                initial_vel=(v, 0.0, 0.0))
    f1 = Flight((east, gap + north_m, 8.0), [Leg((east, gap, 8.0), v),
                                             Leg((east - 120.0, gap, 8.0), v),
                                             Leg((east - 121.0, gap + 20.0, 8.0), v)],
                start_s=4.0, initial_vel=(0.0, -v, 0.0))
    return encounter("lane-corner", (f0, f1), gap_m=gap)


def hover_head_on(rng) -> Encounter:
    """One drone hovers, then accelerates at 1.5-2.5 m/s² to 3-6 m/s into a head-on with the
    other, which flies at it at 2-6 m/s; they meet 0-3 m apart, 25 s in."""
    v0, v1 = rng.uniform(3, 6), rng.uniform(2, 6)
    accel, head = rng.uniform(1.5, 2.5), rng.uniform(0, 2 * math.pi)
    miss = rng.uniform(0, 3)
    lead = rng.uniform(8.0, 16.0)  # the hovering drone sets off this long before they meet
    t_meet = 25.0
    meet = np.array([0.0, 0.0, 8.0])
    across = np.array([-math.cos(head), math.sin(head), 0.0])
    # Drone 0: hovers, sets off at t_meet - lead, reaching the meeting point at t_meet.
    ramp = v0 / accel  # s to its speed
    run = v0 * (lead - ramp) + v0 * ramp / 2  # metres flown by t_meet
    start0 = meet - _dir(head) * run
    f0 = Flight(tuple(start0), [Leg(tuple(meet + _dir(head) * 40), v0)], start_s=t_meet - lead,
                accel_mps2=accel)
    start1 = meet + across * miss + _dir(head) * v1 * t_meet
    f1 = Flight(tuple(start1), [Leg(tuple(start1 - _dir(head) * (v1 * t_meet + 40)), v1)],
                initial_vel=tuple(-_dir(head) * v1))
    flights = (f0, f1)
    # ArduCopter's WPNAV_ACCEL sets how hard it sets off: the hovering one's.
    return encounter("hover-head-on", flights, accel_mps2=accel)


MAKERS = {"straight": straight, "accelerating": lambda rng: straight(rng, True),
          "circle-opposite": circle_opposite, "circle-concentric": circle_concentric,
          "circle-crossing": circle_crossing, "turn-in": turn_in, "decel-stop": decel_stop,
          "climb-past": climb_past,
          "polygon-opposite": lambda rng: polygon(rng, False),
          "polygon-concentric": lambda rng: polygon(rng, True),
          "survey-lanes": survey_lanes, "setpoint-opposite": setpoint_opposite,
          "setpoint-concentric": setpoint_concentric, "setpoint-circles": setpoint_circles,
          "lane-corner": lane_corner, "hover-head-on": hover_head_on}


def make(kind: str, rng) -> Encounter:
    return MAKERS[kind](rng)
