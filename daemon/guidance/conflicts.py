"""Candidate paths of one drone tested against every threat it has: the other drones'
predicted paths and the site's zones, by the model's exact pipeline (ENU, SI).

A candidate resolves when no other drone comes within the conflict volume (grown by the
error margins, as for alerts) over the caution look-ahead, nor after it, both drones
flown straight on from where they are at its end (BEYOND_S), and the drone enters no
zone (leaves no keep-in zone) over the warning look-ahead. Its clearance is
the least normalised separation at the closest approach to any other drone over it (1 on
the volume's surface, larger outside), for choosing the manoeuvre that keeps the most
where none resolves.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from daemon.model import em, paths, pipeline
from daemon.model.em import Volume

BEYOND_S = 60.0  # past the look-ahead: both drones flown straight on from its end this long


@dataclass(frozen=True)
class Tested:
    """Per candidate (K,): whether it meets another drone, whether it meets a zone (the
    zones' indices it meets, per candidate), and its clearance to the other drones."""

    meets_drone: np.ndarray
    zones_met: tuple[frozenset, ...]
    clearance: np.ndarray

    @property
    def resolves(self) -> np.ndarray:
        return ~self.meets_drone & np.array([not z for z in self.zones_met], dtype=bool)


def test_candidates(candidates: paths.Paths, others_knots, volume: Volume,
                    looks: pipeline.Looks, margins_mine=None, margins_others=None,
                    zone_set: pipeline.ZoneSet | None = None, reaction_s: float = 0.0,
                    name: str | None = None, candidate_knots=None) -> Tested:
    """candidates: one drone's candidate paths (K rows); others_knots: the other drones'
    knots and bends at looks.knot_times_s (knots_of: M rows, their predicted or advised
    manoeuvres), or None; margins_mine: the drone's share of the error margins
    (horizontal m, vertical m, horizontal m/s, vertical m/s), margins_others: each other
    drone's (M, 4), or None; zone_set: the site's zones, the drone's name for its own (its
    autopilot's fence); candidate_knots: the candidates' knots_of, where already made."""
    k = len(candidates.speed_mps)
    meets = np.zeros(k, dtype=bool)
    clearance = np.full(k, np.inf)
    if others_knots is not None and len(others_knots[0]):
        mine = candidate_knots or knots_of(candidates, looks.knot_times_s)
        meets, clearance = against_drones(mine, others_knots, volume, looks, margins_mine,
                                          margins_others)
    zones_met: list[set] = [set() for _ in range(k)]
    if zone_set is not None and len(zone_set):
        pos = candidates.pos_m
        vel = _velocities(candidates)
        shares = None if margins_mine is None else _margins([margins_mine] * k)
        for o in pipeline.predict_zones(pos, vel, candidates, zone_set, reaction_s, shares,
                                        names=[name or ""] * k):
            if o.by_level[-1].conflict:
                zones_met[o.drone].add(o.zone)
    return Tested(meets, tuple(frozenset(z) for z in zones_met), clearance)


def against_drones(candidate_knots, others_knots, volume, looks, margins_mine,
                   margins_others):
    """(meets (K,), clearance (K,)): every candidate against every other drone, the
    pipeline's polyline test over the caution look-ahead, then straight on from where
    both are at its end for BEYOND_S more: a stop that only delays the meeting past the
    look-ahead (the other drone flying on into the hover) resolves nothing."""
    (c_at, c_bends), (o_at, o_bends) = candidate_knots, others_knots
    k, m = len(c_at), len(o_at)
    times = looks.knot_times_s
    c, o = np.repeat(np.arange(k), m), np.tile(np.arange(m), k)
    shares = None
    if margins_mine is not None or margins_others is not None:
        mine = np.asarray(margins_mine or (0.0, 0.0, 0.0, 0.0), dtype=float)
        theirs = (np.asarray(margins_others, dtype=float).reshape(m, 4)
                  if margins_others is not None else np.zeros((m, 4)))
        # Each pair's margin: the sum of its two drones' shares (em.Margins.for_pairs).
        shares = _margins(mine + theirs[o])
    rel = o_at[o] - c_at[c]
    whole = pipeline.relative_predictions(
        times, rel, (o_bends[0][o], o_bends[1][o]), (c_bends[0][c], c_bends[1][c]), volume,
        looks, shares)[0]  # the least urgent level: the whole look-ahead
    end_vel = (rel[:, -1] - rel[:, -2]) / (times[-1] - times[-2])
    end_volume = volume if shares is None else volume.inflated(
        np.add(shares.horizontal_m, np.multiply(shares.horizontal_mps, times[-1])),
        np.add(shares.vertical_m, np.multiply(shares.vertical_mps, times[-1])))
    beyond = em.predict(rel[:, -1], end_vel, end_volume, BEYOND_S)
    meets = (np.asarray(whole.conflict, dtype=bool) | np.asarray(beyond.conflict, dtype=bool))
    norm = np.minimum(
        _normalised(volume, np.asarray(whole.cpa_horizontal_m),
                    np.asarray(whole.cpa_vertical_m)),
        _normalised(volume, np.asarray(beyond.cpa_horizontal_m),
                    np.asarray(beyond.cpa_vertical_m)))
    return meets.reshape(k, m).any(axis=1), norm.reshape(k, m).min(axis=1)


def turns_either_way(p: paths.Paths, radii_m) -> paths.Paths:
    """Each row of p flown from its start at its present speed, turning either way at
    each radius of radii_m (m) for ever, its height as p predicts: rows (N · R · 2), p's
    row by row, each row's radii in order, left (counterclockwise) then right."""
    n, r = len(p.speed_mps), len(radii_m)
    rows = np.repeat(np.arange(n), 2 * r)
    taken = paths.take(p, rows)
    curvature = np.tile(np.repeat(1.0 / np.asarray(radii_m, dtype=float), 2)
                        * np.tile([1.0, -1.0], r), n)
    return dataclasses.replace(
        taken, phase_s=np.full((len(rows), 1), np.inf), accel_mps2=np.zeros((len(rows), 1)),
        turn_rps=(taken.speed_mps * curvature)[:, None],
        straight_too=np.zeros(len(rows), dtype=bool))


def knots_of(p: paths.Paths, times):
    """(knots (N, T, 3), (piece accelerations, velocity changes) (N, T - 1) each)."""
    starts, at = paths.starts_and_knots(p, times)
    return at, paths.piece_bends(p, times, starts)


def _normalised(volume: Volume, horizontal_m, vertical_m) -> np.ndarray:
    """Separation in units of the volume's size: hypot(h / H, v / V), H and V its
    horizontal and vertical semi-sizes."""
    size_h, size_v = em.sizes_m(volume)
    return np.hypot(horizontal_m / size_h, vertical_m / size_v)


def _margins(rows) -> em.Margins:
    arr = np.asarray(rows, dtype=float).reshape(-1, 4)
    return em.Margins(arr[:, 0], arr[:, 1], arr[:, 2], arr[:, 3])


def _velocities(p: paths.Paths) -> np.ndarray:
    """Each path's velocity now (ENU m/s)."""
    return np.stack([p.speed_mps * np.cos(p.course_rad), p.speed_mps * np.sin(p.course_rad),
                     p.climb_mps], axis=1)
