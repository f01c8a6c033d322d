"""From tracks to predicted paths, and from paths to the pair predictions a scan needs.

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
  it, or (a waypoint flown through) on as the motion model says.

A manoeuvre enters a kinematic prediction only where the motion estimator
(daemon.tracking.motion) both believes the drone is manoeuvring and the acceleration stands out
of its own noise: otherwise the path is straight (GPS noise must not bend predictions).

A claim is plausible while the drone behaves as it implies: for a stop, the drone
heads for the target (within STOP_HEADING_DEG) and can still stop on it (it would
need no more than STOP_MARGIN × brake_mps2 to stop within ARRIVE_M of it); for a
waypoint, the drone is not flying away from it (within FLY_TO_HEADING_DEG) and not
about to pass it (FLY_TO_MIN_S). The moment it is not, the kinematic path is used,
at that very scan.

Every path is a daemon.model.paths.Paths; a pair's relative path is tested by
daemon.model.em.predict_polyline, exact and conservative. Whatever the model, two things
never change: a warning the constant-velocity model gives with less than
`reaction_s` to go is raised (no model may delay an imminent warning), and the
caution look-ahead keeps constant velocity's cautions (a heads-up is cheap).
"""

from __future__ import annotations

import math

import numpy as np

from daemon.model import em, paths
from daemon.model.kinematics import STILL, turn_and_along
from daemon.model.motions import KINEMATIC, MOTIONS, kinematic, uses_intent, uses_motion  # noqa: F401

MANOEUVRE_P = 0.5  # the estimator's manoeuvre probability from which a manoeuvre counts
SIGNIFICANT_Z = 1.0  # ... and its acceleration must stand this many sigmas out of noise
ALONG_OVER_ACROSS = 1.0  # "manoeuvre": the speed changes only where it dominates the turn
TURN_S = math.inf  # how long a kinematic turn goes on
SLOW_MPS = 0.5  # slower than this a drone has no course of its own
TURN_ACCEL_MPS2 = 2.5  # how hard a drone turns towards a new target (ArduCopter's WPNAV_ACCEL)
STOP_HEADING_DEG = 30.0
STOP_MARGIN = 1.5
ARRIVE_M = 1.0
FLY_TO_HEADING_DEG = 120.0
FLY_TO_MIN_S = 1.5  # a waypoint closer than this flight time (or FLY_TO_MIN_M) says little
FLY_TO_MIN_M = 3.0
WARNING_PIECES = 20  # polyline pieces over the warning look-ahead
CAUTION_PIECES = 10  # ... and over the rest of the caution look-ahead
FOREVER = math.inf


def knot_times(warning_s: float, caution_s: float) -> np.ndarray:
    """Polyline knots from 0 to the caution look-ahead, the warning look-ahead among them."""
    near = np.linspace(0.0, warning_s, WARNING_PIECES + 1)
    if caution_s <= warning_s:
        return near
    return np.concatenate([near, np.linspace(warning_s, caution_s, CAUTION_PIECES + 1)[1:]])


# --- one drone's path, as phases ---------------------------------------------------------


def _merge(along: list, turn: list) -> list:
    """Horizontal phases (duration, along-track accel, turn rate) from two piecewise
    profiles [(duration, value), ...] whose last entries last for ever."""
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
            if self.speed < SLOW_MPS:  # starting to move: the course is the acceleration's
                self.course = math.atan2(m.accel_mps2[1], m.accel_mps2[0])
            # In "manoeuvre" a drone turns or changes speed, whichever dominates: a turn
            # flown through waypoints changes the speed a little at every corner, and
            # carrying that on for manoeuvre_s would bend nothing but raise warnings.
            across = abs(omega) * self.speed
            if model in ("coordinated-turn", "manoeuvre"):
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


def _angle(a: float, b: float) -> float:
    """a - b wrapped to (-π, π]."""
    return (a - b + math.pi) % (2 * math.pi) - math.pi


def _intent_path(state, k: _Kinematic, brake_mps2: float) -> bool:
    """Replace k's horizontal (and for a stop with a height, vertical) profiles by the
    path to the drone's claimed target, if the claim is plausible; True if it was."""
    claim = state.claim
    if claim is None:
        return False
    x, y, z = state.pos_m
    tx, ty, tz = claim.target_m
    dist = math.hypot(tx - x, ty - y)
    bearing = math.atan2(ty - y, tx - x)
    off = abs(_angle(bearing, k.course)) if k.speed >= SLOW_MPS else 0.0
    _speed_up_only_to(k, dist)
    if claim.stop:
        # Position control and GPS put a stopping drone within ARRIVE_M of its target.
        need = k.speed * k.speed / (2 * (dist + ARRIVE_M))
        heading_off = off > math.radians(STOP_HEADING_DEG) and dist > ARRIVE_M
        if heading_off or need > STOP_MARGIN * brake_mps2:
            return False
        k.course = bearing
        exact = k.speed * k.speed / (2 * dist) if dist > 0 else 0.0  # to stop right on it
        k.along = _stop_profile(k.speed, k.along, dist, max(brake_mps2, exact))
        k.turn = [(FOREVER, 0.0)]
        if tz is not None:
            k.vertical = _stop_vertical(k.climb, tz - z, brake_mps2)
        return True
    if off > math.radians(FLY_TO_HEADING_DEG) or dist < max(FLY_TO_MIN_M, FLY_TO_MIN_S * k.speed):
        return False  # flying away from it, or about to pass it: where next is unknown
    speed = max(k.speed, SLOW_MPS)
    turning = _angle(bearing, k.course) if k.speed >= SLOW_MPS else 0.0
    omega = math.copysign(TURN_ACCEL_MPS2 / speed, turning)
    turn_s = abs(turning) / abs(omega) if turning else 0.0
    straight_s = max(dist / speed - turn_s, 0.0)
    if k.speed < SLOW_MPS:
        k.course = bearing
    after = k.turn[-1][1]  # past the waypoint: on as the motion model says
    k.turn = [(turn_s, omega), (straight_s, 0.0), (FOREVER, after)]
    return True


def _speed_up_only_to(k: _Kinematic, dist: float):
    """A drone speeding up towards a waypoint closer than its acceleration would carry
    it does not go on speeding up in a straight line past it (it turns there, or
    stops): its speed is held instead. Only intent tells a take-off towards a far
    waypoint from the first leg of a circle flown through near ones."""
    (lasts, a), *_ = k.along
    if a > 0 and k.speed * lasts + a * lasts * lasts / 2 > dist:
        k.along = [(FOREVER, 0.0)]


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
    drone climbs towards it; else the climb as it is, braked to a hover."""
    if climb * rise > 0 and climb * climb / (2 * abs(rise)) <= STOP_MARGIN * brake_mps2:
        b = max(brake_mps2, climb * climb / (2 * abs(rise)))
        cruise = max(abs(rise) - climb * climb / (2 * b), 0.0) / abs(climb)
        return [(min(cruise, 1e3), 0.0), (abs(climb) / b, -math.copysign(b, climb)),
                (FOREVER, 0.0)]
    return [(FOREVER, 0.0)]


def drone_paths(states, motion: str, manoeuvre_s: float, brake_mps2: float = 2.5
                ) -> tuple[paths.Paths, list[bool]]:
    """The predicted paths of tracks (daemon.tracking.tracker.TrackState, with `motion` and
    `claim`), and per track whether its claim shaped the path."""
    model = kinematic(motion)
    if model == "constant-velocity" and not uses_intent(motion):
        return (paths.constant_velocity([s.pos_m for s in states], [s.vel_mps for s in states]),
                [False] * len(states))
    kin = [_Kinematic(s, model, manoeuvre_s) for s in states]
    used = [uses_intent(motion) and _intent_path(s, k, brake_mps2) for s, k in zip(states, kin)]
    return paths.from_phases([s.pos_m for s in states], [k.speed for k in kin],
                             [k.course for k in kin], [k.climb for k in kin],
                             [_merge(k.along, k.turn) for k in kin],
                             [_vertical(k.vertical) for k in kin]), used


def _vertical(profile: list) -> list:
    return [(0.0 if d == FOREVER else d, a) for d, a in profile]


# --- pairs ------------------------------------------------------------------------------


def candidates(pos, drone_paths: paths.Paths, windows, volume, active,
               margins: em.Margins | None = None) -> list[tuple[int, int]]:
    """The pairs (i < j) whose predicted paths could bring them within the volume over the
    caution look-ahead, and those in `active`. Up to 128 drones every pair (the polyline
    test is cheap and tells); above, the straight-line candidate test widened by how far
    each path strays from its straight line (its knots' largest departure plus its chord
    bound): a pair can come no closer along its paths than that allows."""
    n = len(pos)
    if n < 2:
        return []
    if n <= 128:
        pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    else:
        caution_s = max(windows)
        times = knot_times(min(windows), caution_s)
        vel = paths.velocities(drone_paths)
        straight = np.asarray(pos, dtype=float)[:, None, :] + times[None, :, None] * vel[:, None]
        stray = np.linalg.norm(paths.knots(drone_paths, times) - straight, axis=2).max(axis=1)
        bound = paths.largest_accel(drone_paths) * np.diff(times).max() ** 2 / 8.0
        reach = em.grown(volume, 2.0 * float(bound.max())).reach_m() + 2.0 * float(stray.max())
        if margins is not None:
            reach += 2.0 * margins.max_reach_m(caution_s)
        found = em.candidate_pairs(np.asarray(pos, dtype=float), vel, caution_s, reach)
        pairs = [tuple(p) for p in found.tolist()]
    known = set(pairs)
    return pairs + [p for p in active if p not in known]


def pair_predictions(pos, vel, drone_paths: paths.Paths, pairs, volume, windows,
                     reaction_s: float, margins: em.Margins | None = None):
    """Per pair (i, j): for each look-ahead in windows (caution, warning), the tuple
    (conflict, t_in_s, t_out_s, t_cpa_s, cpa_horizontal_m, cpa_vertical_m) along the
    predicted paths, with constant velocity's cautions and its warnings within
    reaction_s kept; and whether the pair is inside the volume now. margins: each
    drone's share of the error margins (daemon.scan.drone_margins), or None."""
    caution_s, warning_s = windows
    if not pairs:
        return [[], []], []
    looks = (caution_s, warning_s, reaction_s)
    pair_margins = None if margins is None else margins.for_pairs(np.array(pairs, dtype=np.intp))
    cv = (em.predict_pairs_few(pos, vel, volume, looks, pairs)[1]
          if margins is None and len(pairs) <= em.SCALAR_PAIRS_UP_TO
          else _cv_graded(pos, vel, volume, looks, pairs, pair_margins))
    inside = [w[0] and w[1] == 0.0 for w in cv[1]]  # exact: no polyline growth at t = 0
    times = knot_times(warning_s, caution_s)
    if paths.straight(drone_paths):  # every path a straight line: constant velocity's test
        return [cv[0], [_either(w, r) for w, r in zip(cv[1], cv[2])]], inside
    starts = paths.phase_starts(drone_paths)
    at = paths.knots(drone_paths, times, starts)  # (N, T, 3)
    accel, change = paths.piece_bends(drone_paths, times, starts)  # (N, K) each
    i = np.array([p[0] for p in pairs])
    j = np.array([p[1] for p in pairs])
    rel = at[j] - at[i]
    deviation = paths.chord_bound(accel[j], accel[i], np.diff(times), change[j], change[i])
    curve_c, curve_w = em.predict_polyline_graded(times, rel, deviation, volume,
                                                  (times[-1], warning_s), pair_margins)
    caution, warning = [], []
    for k in range(len(pairs)):
        caution.append(_either(_row(curve_c, k), cv[0][k]))
        warning.append(_either(_row(curve_w, k), cv[2][k]))
    return [caution, warning], inside


def _row(p: em.Prediction, k: int) -> tuple:
    return (bool(p.conflict[k]), float(p.t_in_s[k]), float(p.t_out_s[k]), float(p.t_cpa_s[k]),
            float(p.cpa_horizontal_m[k]), float(p.cpa_vertical_m[k]))


def _either(curve: tuple, cv: tuple) -> tuple:
    """The curved prediction, or constant velocity's where only it foresees a conflict
    (its earlier entry where both do)."""
    if cv[0] and (not curve[0] or cv[1] < curve[1]):
        return cv[:3] + curve[3:]  # the entry from constant velocity, the CPA from the curve
    return curve


def _cv_graded(pos, vel, volume, windows, pairs, margins=None):
    pos, vel = np.asarray(pos, dtype=float), np.asarray(vel, dtype=float)
    idx = np.array(pairs, dtype=np.intp)
    graded = em.predict_graded(pos[idx[:, 1]] - pos[idx[:, 0]], vel[idx[:, 1]] - vel[idx[:, 0]],
                               volume, windows, margins)
    fields = ("conflict", "t_in_s", "t_out_s", "t_cpa_s", "cpa_horizontal_m", "cpa_vertical_m")
    return [list(zip(*(getattr(g, f).tolist() for f in fields))) for g in graded]
