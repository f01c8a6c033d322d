"""Predicted paths of drones over the look-ahead: where each drone will be, in closed form.

A path starts at a drone's position with a horizontal speed and course and then flies
horizontal phases, each with a constant along-track acceleration (m/s²) and a constant
turn rate ω (rad/s, counterclockwise seen from above, ENU); independently, its height
follows vertical phases of constant vertical acceleration. The last phase of each lasts
for ever. Constant velocity is the path of one phase with no acceleration and no turn.
The position along such a path is elementary, phase by phase:

    x + i·y = z0 + ∫ (v + a·s)·exp(i(θ + ω·s)) ds

(a power series where ω·τ is small and the closed form cancels).

`knots` gives each drone's positions at the knot times of a polyline; `chord_bound` the
largest distance of the relative path from its chord over a piece (Δ²/8 times the
largest acceleration: the error bound of linear interpolation, valid because every
path's velocity is continuous), which daemon.model.em grows each piece's volume by, so that
the polyline test is conservative.

Pure functions over numpy arrays: one row per drone.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

SERIES_BELOW = 0.05  # |ω·τ| under this: the power series (8 terms) instead of the closed form
# The series' coefficients (8 terms): 1 / (n! (n + 1)) and 1 / (n! (n + 2)).
_SERIES_V = tuple(1.0 / (math.factorial(n) * (n + 1)) for n in range(8))
_SERIES_A = tuple(1.0 / (math.factorial(n) * (n + 2)) for n in range(8))


@dataclass(frozen=True)
class Paths:
    """Predicted paths of N drones, ENU, SI.

    pos_m (N, 3): start; speed_mps, course_rad (N,): horizontal speed and direction of
    travel (math angle: 0 = east, π/2 = north); climb_mps (N,): vertical speed.
    Horizontal phases (N, P): phase_s durations (the last one's is ignored: it lasts),
    accel_mps2 along the track, turn_rps. Vertical phases (N, Q): climb_phase_s and
    climb_accel_mps2, likewise. straight_too (N,) bool: the path bends by a turn the drone
    may end at any moment (read from its track alone, not a circle), is guessed past a
    waypoint, or speeds up to a speed nobody told (daemon.model.motion_models): its
    straight line on is as likely, and a warning takes both (daemon.model.pipeline).
    level_line (N,) bool, or None for none: the drone's climb stops (a take-off, at its
    height), so its straight line on is flown level, not climbing on (constant velocity's
    prediction of it, in the pipeline).
    """

    pos_m: np.ndarray
    speed_mps: np.ndarray
    course_rad: np.ndarray
    climb_mps: np.ndarray
    phase_s: np.ndarray
    accel_mps2: np.ndarray
    turn_rps: np.ndarray
    climb_phase_s: np.ndarray
    climb_accel_mps2: np.ndarray
    straight_too: np.ndarray
    level_line: np.ndarray | None = None


def take(p: Paths, rows) -> Paths:
    """The paths of some drones: rows, an index array or a slice of p's rows."""
    taken: dict[str, Any] = {}
    for f in dataclasses.fields(Paths):
        value = getattr(p, f.name)
        taken[f.name] = value if value is None else np.asarray(value)[rows]
    return Paths(**taken)


def line_velocities(vel_mps, p: Paths | None):
    """The velocities constant velocity's straight lines take (vel_mps, per drone): level
    where the drone's climb stops (Paths.level_line); vel_mps itself where none does."""
    if p is None or p.level_line is None or not p.level_line.any():
        return vel_mps
    return [(v[0], v[1], 0.0) if level else v for v, level in zip(vel_mps, p.level_line.tolist())]


def constant_velocity(pos_m, vel_mps) -> Paths:
    """The paper's prediction as Paths: straight on at the current velocity."""
    pos = np.asarray(pos_m, dtype=float).reshape(-1, 3)
    vel = np.asarray(vel_mps, dtype=float).reshape(-1, 3)
    zeros = np.zeros((len(pos), 1))
    return Paths(pos, np.hypot(vel[:, 0], vel[:, 1]), np.arctan2(vel[:, 1], vel[:, 0]),
                 vel[:, 2].copy(), zeros, zeros, zeros, zeros, zeros,
                 np.zeros(len(pos), dtype=bool))


def from_phases(pos_m, speed_mps, course_rad, climb_mps, horizontal, vertical,
                straight_too=None, level_line=None) -> Paths:
    """Paths from per-drone phase lists: horizontal[n] a list of (duration s, along-track
    acceleration m/s², turn rate rad/s), vertical[n] of (duration s, acceleration m/s²);
    an empty list is one steady phase. Shorter lists are padded with steady phases of
    no duration (which change nothing). straight_too: per drone (Paths), None for none."""
    n = len(speed_mps)
    hp = max([len(h) for h in horizontal] + [1])
    vp = max([len(v) for v in vertical] + [1])
    # From flat lists of floats: twice as fast as numpy reading the nested lists.
    h = np.array([x for rows in horizontal for phase in _padded(rows, hp, (0.0, 0.0, 0.0))
                  for x in phase], dtype=float).reshape(n, hp, 3)
    v = np.array([x for rows in vertical for phase in _padded(rows, vp, (0.0, 0.0))
                  for x in phase], dtype=float).reshape(n, vp, 2)
    return Paths(np.asarray(pos_m, dtype=float).reshape(-1, 3),
                 np.asarray(speed_mps, dtype=float), np.asarray(course_rad, dtype=float),
                 np.asarray(climb_mps, dtype=float), h[..., 0], h[..., 1], h[..., 2],
                 v[..., 0], v[..., 1],
                 np.zeros(n, dtype=bool) if straight_too is None
                 else np.asarray(straight_too, dtype=bool),
                 None if level_line is None else np.asarray(level_line, dtype=bool))


def _padded(rows, length: int, steady: tuple) -> list:
    """A drone's phases padded to length with steady phases of no duration: before its
    last phase, which lasts for ever (none: one steady phase)."""
    rows = list(rows) or [steady]
    return rows[:-1] + [steady] * (length - len(rows)) + rows[-1:]


def _arc(speed, accel, course, turn, tau):
    """∫0^τ (v + a s) e^{i(θ + ω s)} ds for arrays of one shape (complex), element by
    element: an element's result depends on its own inputs only, not on what else is in
    the arrays (so that a drone's path is the same whichever drones it is predicted with)."""
    line = speed * tau + accel * tau * tau / 2  # no turn: a straight line
    if not turn.any():  # no turn anywhere (the common case)
        return np.exp(1j * course) * line
    x = turn * tau
    small = np.abs(x) < SERIES_BELOW
    safe = np.where(small, 1.0, turn)
    e = np.exp(1j * x)
    arc = ((speed + accel * tau) * e - speed) / (1j * safe) + accel * (e - 1) / safe**2
    series = small & (turn != 0)  # (no turn at all: the line, below)
    if series.any():
        # The power series, by Horner in ix = iωτ, on those elements alone:
        # τ·(v·Σ (ix)^n / (n!(n+1)) + aτ·Σ (ix)^n / (n!(n+2))).
        ix = 1j * x[series]
        along, accel_part = _SERIES_V[-1], _SERIES_A[-1]
        for cv, ca in zip(_SERIES_V[-2::-1], _SERIES_A[-2::-1]):
            along, accel_part = along * ix + cv, accel_part * ix + ca
        t = tau[series]
        arc[series] = t * (speed[series] * along + accel[series] * t * accel_part)
    return np.exp(1j * course) * np.where(turn == 0, line, arc)


def phase_starts(p: Paths):
    """Per drone and horizontal phase: start time, speed, course, complex offset (pass
    to knots and piece_bends when both are wanted of one Paths: computed once; or take
    both from starts_and_knots)."""
    start_t, start_v, start_c = _phase_lines(p)
    d, a, w = p.phase_s, p.accel_mps2, p.turn_rps
    offsets = _arc(start_v[:, :-1], a[:, :-1], start_c[:, :-1], w[:, :-1], d[:, :-1])
    return start_t, start_v, start_c, _running(np.zeros(len(d), dtype=complex), offsets)


def _running(first, steps):
    """first, first + steps[..., 0], ... added in phase order along the last axis:
    (..., P) from (...,) and (..., P - 1)."""
    return np.add.accumulate(np.concatenate([first[..., None], steps], axis=-1), axis=-1)


def _phase_lines(p: Paths):
    """Per drone and horizontal phase (N, P): start time, speed and course (the offset
    is phase_starts' work)."""
    d, a, w = p.phase_s[:, :-1], p.accel_mps2[:, :-1], p.turn_rps[:, :-1]
    first = np.stack([np.zeros(len(d)), p.speed_mps, p.course_rad]).astype(float)
    running = _running(first, np.stack([d, a * d, w * d]))  # (3, N, P): the three at once
    return running[0], running[1], running[2]


def knots(p: Paths, times_s, starts=None) -> np.ndarray:
    """Each drone's predicted ENU position (N, T, 3) at times_s (T,), from 0."""
    times = np.asarray(times_s, dtype=float)
    start_t, start_v, start_c, start_z = starts or phase_starts(p)
    rows, phase, tau = _knot_phases(start_t, times)
    z = start_z[rows, phase] + _arc(start_v[rows, phase], p.accel_mps2[rows, phase],
                                    start_c[rows, phase], p.turn_rps[rows, phase], tau)
    return _positions(p, times, z)


def starts_and_knots(p: Paths, times_s):
    """(phase_starts(p), knots(p, times_s, ...)), the same numbers, with one call of the
    arc integral for the phases' offsets and the knots together (half the numpy calls
    of the two apart: this runs every scan)."""
    times = np.asarray(times_s, dtype=float)
    start_t, start_v, start_c = _phase_lines(p)
    rows, phase, tau = _knot_phases(start_t, times)
    k = p.phase_s.shape[1] - 1  # phases with an offset to the next one

    def both(x):  # the phases' values, then the knots'
        return np.concatenate([x[:, :k], x[rows, phase]], axis=1)

    arcs = _arc(both(start_v), both(p.accel_mps2), both(start_c), both(p.turn_rps),
                np.concatenate([p.phase_s[:, :k], tau], axis=1))
    start_z = _running(np.zeros(len(start_t), dtype=complex), arcs[:, :k])
    at = _positions(p, times, start_z[rows, phase] + arcs[:, k:])
    return (start_t, start_v, start_c, start_z), at


def _knot_phases(start_t, times):
    """Per drone and time, the phase it falls in (the last one that has started: a phase
    of no duration is skipped by the next one starting at the same time) and the time
    into it: (rows (N, 1) to index with, phase (N, T), tau (N, T))."""
    phase = (times[None, :, None] >= start_t[:, None, 1:]).sum(axis=2)  # (N, T)
    rows = np.arange(len(start_t))[:, None]
    return rows, phase, times[None, :] - start_t[rows, phase]


def _positions(p: Paths, times, z) -> np.ndarray:
    """ENU positions (N, T, 3): the start plus the horizontal offsets z (complex, N x T)
    and the height gained by times."""
    out = np.empty((len(z), len(times), 3))
    out[..., 0] = p.pos_m[:, 0:1] + z.real
    out[..., 1] = p.pos_m[:, 1:2] + z.imag
    out[..., 2] = p.pos_m[:, 2:3] + _heights(p, times)
    return out


def _heights(p: Paths, times: np.ndarray) -> np.ndarray:
    """Height gained (N, T) at times: the vertical phases summed."""
    n, phases = p.climb_phase_s.shape
    up = np.zeros((n, len(times)))
    t0, v0 = np.zeros(n), p.climb_mps.astype(float)
    for k in range(phases):
        last = k == phases - 1
        d, a = p.climb_phase_s[:, k], p.climb_accel_mps2[:, k]
        tau = np.maximum(times[None, :] - t0[:, None], 0.0)
        if not last:
            tau = np.minimum(tau, d[:, None])
        up += v0[:, None] * tau + a[:, None] * tau * tau / 2
        t0, v0 = t0 + d, v0 + a * d
    return up


def straight(p: Paths) -> bool:
    """Whether every path is a straight line at constant velocity (no acceleration, no
    turn, no climb rate change): then the straight-line test is the polyline's."""
    return not _bent(p).any()


def bent_rows(p: Paths) -> list[bool]:
    """Per drone, whether its path is not a straight line at constant velocity (as
    `straight` tells of them all)."""
    return _bent(p).tolist()


def _bent(p: Paths) -> np.ndarray:
    """(N,) bool: the path accelerates, turns or changes its climb rate in some phase."""
    return np.asarray(p.accel_mps2.any(axis=1) | p.turn_rps.any(axis=1)
                      | p.climb_accel_mps2.any(axis=1))


def velocities(p: Paths) -> np.ndarray:
    """(N, 3) ENU velocity at the start of each path."""
    return np.column_stack([p.speed_mps * np.cos(p.course_rad),
                            p.speed_mps * np.sin(p.course_rad), p.climb_mps])


def largest_accel(p: Paths, starts=None) -> np.ndarray:
    """An upper bound (m/s², per drone) of |d²p/dt²| anywhere on the path: along-track
    and centripetal (ω·v) horizontally, and the vertical acceleration (starts: as for
    knots)."""
    start_t, start_v, _, _ = starts or phase_starts(p)
    end_v = start_v + p.accel_mps2 * p.phase_s
    last = p.accel_mps2[:, -1] != 0  # a last phase that accelerates for ever: no bound
    speed = np.maximum(np.abs(start_v), np.abs(end_v))
    speed[:, -1] = np.where(last, np.inf, speed[:, -1])
    along = np.abs(p.accel_mps2).max(axis=1)
    with np.errstate(invalid="ignore"):
        centripetal = np.nan_to_num(np.abs(p.turn_rps) * speed, nan=0.0).max(axis=1)
    up = np.abs(p.climb_accel_mps2).max(axis=1)
    return np.sqrt(along**2 + centripetal**2 + up**2)


def piece_accel(p: Paths, times_s) -> np.ndarray:
    """An upper bound (m/s², per drone and piece between consecutive times_s, (N, K)) of
    |d²p/dt²| on that piece: as largest_accel, over the phases the piece overlaps."""
    return piece_bends(p, times_s)[0]


def piece_velocity_change(p: Paths, times_s) -> np.ndarray:
    """An upper bound (m/s, (N, K)) of how much the velocity changes within each piece:
    ∫|d²p/dt²| over it. A drone braking for 0.02 s of a 0.5 s piece bends it by that
    little, not by its peak deceleration over the whole piece."""
    return piece_bends(p, times_s)[1]


def piece_bends(p: Paths, times_s, starts=None):
    """(piece_accel, piece_velocity_change) at once, (N, K) each."""
    times = np.asarray(times_s, dtype=float)
    lo, hi = times[:-1], times[1:]
    start_t, start_v, _, _ = starts or phase_starts(p)
    end_t = start_t + p.phase_s
    end_t[:, -1] = np.inf
    # The speed a phase reaches by the end of the look-ahead at the latest.
    reach_t = np.minimum(end_t, times[-1]) - start_t
    speed = np.maximum(np.abs(start_v), np.abs(start_v + p.accel_mps2 * np.maximum(reach_t, 0)))
    horizontal = np.hypot(p.accel_mps2, p.turn_rps * speed)  # (N, P)
    h_peak, h_change = _over_pieces(start_t, end_t, p.phase_s, horizontal, lo, hi)
    if not p.climb_accel_mps2.any():  # level or steady climbs: nothing to add (the same)
        return h_peak, h_change
    v_start = np.zeros_like(p.climb_phase_s)
    v_start[:, 1:] = np.cumsum(p.climb_phase_s, axis=1)[:, :-1]
    v_end = v_start + p.climb_phase_s
    v_end[:, -1] = np.inf
    v_peak, v_change = _over_pieces(v_start, v_end, p.climb_phase_s,
                                    np.abs(p.climb_accel_mps2), lo, hi)
    return np.hypot(h_peak, v_peak), h_change + v_change


def _over_pieces(start_t, end_t, duration_s, accel, lo, hi):
    """Per drone and piece [lo, hi]: the largest accel of the phases under way in it
    (a last one lasts for ever; others only with a duration), and accel × the time each
    is under way in it, summed."""
    lasting = duration_s > 0
    lasting[:, -1] = True
    overlap = (np.minimum(end_t[:, :, None], hi[None, None, :])
               - np.maximum(start_t[:, :, None], lo[None, None, :]))  # (N, P, K)
    live = lasting[:, :, None] & (overlap > 0)
    peak = np.where(live, accel[:, :, None], 0.0).max(axis=1)
    change = np.where(live, accel[:, :, None] * overlap, 0.0).sum(axis=1)
    return peak, change


def chord_bound(accel_m, accel_l, piece_s, change_m=None, change_l=None) -> np.ndarray:
    """How far (m) the relative path M - L can be from its chord over pieces of piece_s,
    per pair and piece: Δ²/8 · (|a_M| + |a_L|), the accelerations per pair
    (largest_accel) or per pair and piece (piece_accel); and, given the velocity
    changes per piece (piece_velocity_change), at most Δ/4 · (ΔV_M + ΔV_L): a path's
    distance from its chord is Δ·s(1 - s) times the difference of its mean velocities
    before and after the point at s of the piece, which the change bounds."""
    piece_s = np.asarray(piece_s, dtype=float)
    total = np.add(accel_m, accel_l)
    if total.ndim == 1:
        total = total[:, None]
    bound = total * (np.square(piece_s) / 8.0)
    if change_m is not None:
        bound = np.minimum(bound, np.add(change_m, change_l) * (piece_s / 4.0))
    return bound
