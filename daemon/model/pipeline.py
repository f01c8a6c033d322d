"""The pair pipeline: from every drone's predicted path to every pair's graded prediction.

One pipeline for every motion model (ENU, metres, seconds):

1. `candidates`: the pairs (i, j) that could come within the volume over the caution
   look-ahead, and those with an alert up.
2. Constant velocity's prediction of each pair, straight on (the paper's, exact): for
   straight paths that is the answer.
3. For curved paths, each pair's relative path as a polyline, each piece solved exactly
   in a volume grown by how far the curve can stray from its chord
   (daemon.model.em.predict_polyline_graded), so a curve that enters is never missed.
4. Per level (alerts.levels), the curve's prediction, or constant velocity's where only
   it foresees a conflict within the level's constant-velocity look-ahead (its earlier
   entry where both do): no motion model delays an imminent warning, nor drops a caution.
   A pair with a drone in a turn it may end at any moment (Paths.straight_too: a lone
   turn read from its track alone), flying through a waypoint to no known next one
   with too young a track to know its turn, or speeding up to a speed nobody told (the
   mission's, a stream's, the cruise it slowed from), takes constant velocity's warning over the
   whole warning look-ahead: the path guessed is no surer than the straight line. So does
   a pair whose curve foresees the conflict too, by EDGE_S past the warning look-ahead:
   the two disagree only on when, at the edge, by less than a curve's error there.

The results are typed: one `Outlook` per threat, holding a `PairPrediction` per level of
the level table (alerts.levels). A threat against a zone (`predict_zones`) is a "pair" of
a drone and a fixed volume: the same steps, with the drone's own path (straight on, and
curved where its model curves it) against the zone's shape (daemon.model.zones), the same
per-level rule and the same Outlook.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np

from daemon.model import em, paths, zones
from daemon.model.em import Volume

WARNING_PIECES = 20  # polyline pieces over the warning look-ahead
CAUTION_PIECES = 10  # ... and over the rest of the caution look-ahead
PRUNE_SLACK_M = 1e-6  # bounding boxes meet a little early: rounding never prunes a touch
EDGE_S = 2.0  # a curve's entry this far past the warning look-ahead agrees with the line's
# Curved paths: up to this many drones every pair is predicted (the polyline test of a few
# pairs is cheaper than pruning them); above, the pairs that cannot meet are pruned first
# (a site of several hangars: most of its pairs are far apart).
ALL_PAIRS_UP_TO = 16


class PairPrediction(NamedTuple):
    """One pair at one look-ahead: conflict predicted; t_in_s, t_out_s when it is (s from
    now, NaN without); the closest approach within the look-ahead, t_cpa_s from now,
    horizontal and vertical (m)."""

    conflict: bool
    t_in_s: float
    t_out_s: float
    t_cpa_s: float
    cpa_horizontal_m: float
    cpa_vertical_m: float


@dataclass(frozen=True)
class Outlook:
    """What one scan predicts of one threat: a pair of drones (subject (i, j), indices
    into the scan's tracks, i < j: `pair`) or a drone against a zone (subject (drone,
    zone), indices into the scan's tracks and zones: `drone`, `zone`).

    by_level: one prediction per level of the level table (alerts.levels.TABLE, least
    urgent first, whose ranks count from 1: `at(level)`); inside: separation is lost
    now (inside the volume, the zone entered or, keep-in, left); straight_warning (a
    pair): whether constant velocity foresees a conflict within the warning look-ahead
    (the paper's own warning, which holds one that is up: see alerts.engine); point_m (a
    keep-in zone): the point (ENU m) where the path leaves the zone at the least urgent
    level foreseeing the exit."""

    subject: tuple[int, int]
    by_level: tuple[PairPrediction, ...]
    inside: bool
    straight_warning: bool = False
    point_m: tuple[float, float, float] | None = None

    def at(self, level) -> PairPrediction:
        """The prediction at one level of the table (an alerts.levels.Level: the model
        knows it by its rank only, as it knows nothing of the alerts)."""
        return self.by_level[level.rank - 1]

    pair = property(lambda self: self.subject)
    drone = property(lambda self: self.subject[0])
    zone = property(lambda self: self.subject[1])
    # Shorthands for the table's two levels today, caution and warning (tests read them).
    caution = property(lambda self: self.by_level[0])
    warning = property(lambda self: self.by_level[1])


PairOutlook = ZoneOutlook = Outlook  # the names the pairs' and the zones' outlooks had


@dataclass(frozen=True)
class ScanOutlook:
    """All a scan's pipeline predicts: each candidate pair's outlook and, where the paths
    were curved, each drone's predicted position (N, T, 3) at knot_times_s (T,) from now
    (None when every path was straight on)."""

    pairs: list[Outlook]
    knot_times_s: np.ndarray | None = None
    knots_m: np.ndarray | None = None


@dataclass(frozen=True)
class Looks:
    """A scan's look-aheads (s), made from the level table's two levels today (caution,
    warning: daemon.config.level_settings) and iterated as `levels`: caution_s, warning_s,
    and reaction_s, the warning's constant-velocity look-ahead, which must not exceed
    warning_s."""

    caution_s: float
    warning_s: float
    reaction_s: float

    @cached_property
    def levels(self) -> tuple[tuple[float, float], ...]:
        """Per level of the table, least urgent first: (how far the level looks ahead,
        within how long constant velocity's own prediction raises it whatever a curve
        predicts)."""
        return ((self.caution_s, self.caution_s), (self.warning_s, self.reaction_s))

    @cached_property
    def knot_times_s(self) -> np.ndarray:
        """The polyline's knots (knot_times), once per configuration, not per scan."""
        return knot_times(self.warning_s, self.caution_s)


def knot_times(warning_s: float, caution_s: float) -> np.ndarray:
    """Polyline knots from 0 to the caution look-ahead, the warning look-ahead among them."""
    near = np.linspace(0.0, warning_s, WARNING_PIECES + 1)
    if caution_s <= warning_s:
        return near
    return np.concatenate([near, np.linspace(warning_s, caution_s, CAUTION_PIECES + 1)[1:]])


def predict_pairs(pos_m, vel_mps, drone_paths: paths.Paths | None, volume: Volume, looks: Looks,
                  active=(), margins: em.Margins | None = None) -> ScanOutlook:
    """Every candidate pair's outlook. pos_m, vel_mps: per drone (east, north, up) now;
    drone_paths: their predicted paths (daemon.model.motion_models), None when every drone
    flies straight on (constant velocity); active: pairs (i, j) to predict whatever the
    candidate test says (an alert is up); margins: each drone's share of the error
    margins, or None."""
    straight = drone_paths is None or paths.straight(drone_paths)
    if straight:  # constant velocity's test is the answer (reaction_s <= warning_s)
        pairs = candidates(pos_m, vel_mps, None, looks, volume, active, margins)
        if not pairs:
            return ScanOutlook([])
        per_level = straight_predictions(
            pos_m, vel_mps, volume, [look_s for look_s, _ in looks.levels], pairs, margins)
        return ScanOutlook([Outlook(p, by_level, _inside(by_level[-1]), by_level[-1].conflict)
                            for p, by_level in zip(pairs, zip(*per_level))])
    assert drone_paths is not None  # not straight
    vel_mps = paths.line_velocities(vel_mps, drone_paths)
    times = looks.knot_times_s
    starts, at = paths.starts_and_knots(drone_paths, times)  # at: (N, T, 3)
    n = len(pos_m)
    if n <= ALL_PAIRS_UP_TO:  # the polyline test is cheaper than pruning few pairs
        pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    else:
        pairs = candidates(pos_m, vel_mps, (drone_paths, starts, at), looks, volume, active,
                           margins)
    if not pairs:
        return ScanOutlook([], times, at)
    return ScanOutlook(_curved_outlooks(pos_m, vel_mps, drone_paths, starts, at, pairs, pairs,
                                        volume, looks, margins), times, at)


def predict_scans(pos_m, vel_mps, drone_paths: paths.Paths, sizes: list[int], volume: Volume,
                  looks: Looks) -> list[list[Outlook] | None]:
    """predict_pairs of several scans at once, without margins or alerts up (replay
    predicts its scans in batches: one call instead of one per scan). Scan k is
    sizes[k] consecutive rows of pos_m, vel_mps and drone_paths (the motion model's
    paths of all scans' drones at once). Per scan, its pairs' outlooks, indexed within
    the scan, the same numbers as predict_pairs gives the scan alone (every function on
    the way treats each drone's row, and each pair's, apart); None for a scan whose
    answer depends on more (paths all straight: the candidate test prunes, and the pairs
    with an alert up are predicted whatever it says; more than ALL_PAIRS_UP_TO drones):
    predict it alone."""
    bounds = np.cumsum([0, *sizes]).tolist()
    bent = paths.bent_rows(drone_paths)
    vel_mps = paths.line_velocities(vel_mps, drone_paths)
    rows: list[int] = []
    pairs: list[tuple[int, int]] = []
    local: list[tuple[int, int]] = []
    taken: list[tuple[int, int]] = []  # (scan, its number of pairs)
    for k, (lo, hi) in enumerate(zip(bounds[:-1], bounds[1:])):
        n = hi - lo
        if n < 2 or n > ALL_PAIRS_UP_TO or not any(bent[lo:hi]):
            continue
        first = len(rows)
        rows.extend(range(lo, hi))
        scan_pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
        pairs += [(first + i, first + j) for i, j in scan_pairs]
        local += scan_pairs
        taken.append((k, len(scan_pairs)))
    out: list[list[Outlook] | None] = [None] * len(sizes)
    if not taken:
        return out
    index = np.array(rows)
    chosen = paths.take(drone_paths, index)
    pos, vel = [pos_m[r] for r in rows], [vel_mps[r] for r in rows]  # as given: floats stay
    starts, at = paths.starts_and_knots(chosen, looks.knot_times_s)
    outlooks = _curved_outlooks(pos, vel, chosen, starts, at, pairs, local, volume, looks)
    done = 0
    for k, count in taken:
        out[k] = outlooks[done:done + count]
        done += count
    return out


def _curved_outlooks(pos_m, vel_mps, drone_paths: paths.Paths, starts, at, pairs, labels,
                     volume, looks: Looks, margins: em.Margins | None = None
                     ) -> list[Outlook]:
    """Each pair's outlook along curved paths (steps 2-4 of the module's docstring):
    pairs (i, j) index the drones' rows, labels are the outlooks' own pair indices;
    starts, at: the paths' phase_starts and knots at looks.knot_times_s. Worked out in
    arrays, one per field and level, and made into outlooks at the end."""
    idx = np.array(pairs, dtype=np.intp).reshape(-1, 2)
    windows = sorted({w for level in looks.levels for w in level})
    entries = dict(zip(windows, straight_entries(pos_m, vel_mps, volume, windows, pairs,
                                                 margins, idx)))
    curves = curve_predictions(drone_paths, looks.knot_times_s, starts, at, idx, volume,
                               looks, margins)
    straight_too = drone_paths.straight_too[idx].any(axis=1)
    by_level = []
    for (look_s, line_s), curve in zip(looks.levels, curves):
        line = entries[line_s]
        if line_s < look_s:  # the straight line's entry over the whole look-ahead where
            warns = _line_warns(straight_too, curves[0].t_in_s, look_s)  # it is as likely
            line = tuple(np.where(warns, w, r) for w, r in zip(entries[look_s], line))
        by_level.append(rows_of(_either(curve, line)))
    first, last = entries[looks.levels[0][0]], entries[looks.levels[-1][0]]
    inside = (first[0] & (first[1] == 0.0)).tolist()  # inside: exact
    return list(map(Outlook, labels, zip(*by_level), inside, last[0].tolist()))


def _line_warns(straight_too, curve_entry_s, warning_s: float) -> np.ndarray:
    """Where a warning takes the straight line's entry over the whole warning look-ahead
    (s), not only within reaction_s: a drone whose straight line on is as likely
    (Paths.straight_too, per threat), or a curve entering (s; NaN: never) by EDGE_S
    past the look-ahead."""
    return np.asarray(straight_too) | (curve_entry_s <= warning_s + EDGE_S)


def candidates(pos_m, vel_mps, curved: tuple[paths.Paths, tuple, np.ndarray] | None,
               looks: Looks,
               volume, active=(), margins: em.Margins | None = None) -> list[tuple[int, int]]:
    """The pairs (i < j) that could come within the volume over the caution look-ahead,
    then those in `active` not among them. Straight paths (curved None): the
    straight-line candidate test (daemon.model.em.candidate_pairs). Curved: (paths, their
    phase_starts, their knots (N, T, 3) at looks.knot_times_s); each drone's box over the
    caution look-ahead (its knots, grown by its chord bound, and its straight line at
    vel_mps, constant velocity's, which the outlook tests too): a pair whose boxes stay
    further apart than the volume reaches cannot meet, along its paths nor those lines."""
    n = len(pos_m)
    if n < 2:
        return []
    caution_s = looks.caution_s
    if curved is None and margins is None and n * (n - 1) // 2 <= em.SCALAR_PAIRS_UP_TO:
        pairs = em.candidates_few(pos_m, vel_mps, caution_s, volume.reach_m())
    else:
        pos = np.asarray(pos_m, dtype=float)
        vel = np.asarray(vel_mps, dtype=float)
        reach = volume.reach_m()
        if margins is not None:
            reach += 2.0 * margins.max_reach_m(caution_s)
        if curved is None:
            pairs = [tuple(p) for p in em.candidate_pairs(pos, vel, caution_s, reach).tolist()]
        else:
            pairs = _boxes_meeting(_curved_boxes(pos, vel, *curved, looks), reach)
    known = set(pairs)
    return pairs + [p for p in active if p not in known]


def _curved_boxes(pos, vel, drone_paths: paths.Paths, starts, at, looks: Looks) -> np.ndarray:
    """(N, 2, 3): each drone's lowest and highest east, north, up over the caution
    look-ahead, along its path (the knots at, grown by the chord bound of its acceleration:
    the path strays no further from the polyline) and along its straight line at vel."""
    times = looks.knot_times_s
    bound = paths.largest_accel(drone_paths, starts) * np.diff(times).max() ** 2 / 8.0
    end = pos + times[-1] * vel
    lo = np.minimum(np.minimum(at.min(axis=1) - bound[:, None], pos), end)
    hi = np.maximum(np.maximum(at.max(axis=1) + bound[:, None], pos), end)
    return np.stack([lo, hi], axis=1)


def _boxes_meeting(boxes: np.ndarray, reach_m: float) -> list[tuple[int, int]]:
    """The pairs (i < j) whose boxes come within reach_m of each other on every axis."""
    lo, hi = boxes[:, 0], boxes[:, 1]
    slack = reach_m * (1 + 1e-9) + PRUNE_SLACK_M
    apart = ((lo[:, None, :] - hi[None, :, :] > slack)
             | (lo[None, :, :] - hi[:, None, :] > slack)).any(axis=2)
    i, j = np.nonzero(np.triu(~apart, k=1))
    return list(zip(i.tolist(), j.tolist()))


def straight_predictions(pos_m, vel_mps, volume: Volume, windows, pairs,
                         margins: em.Margins | None = None) -> list[list[PairPrediction]]:
    """Constant velocity's prediction of each pair, per look-ahead in windows: on plain
    floats for a few pairs without margins (the same numbers, daemon.model.em_scalar),
    vectorised otherwise."""
    if margins is None and len(pairs) <= em.SCALAR_PAIRS_UP_TO:
        graded = em.predict_pairs_few(pos_m, vel_mps, volume, windows, pairs)[1]
        return [[PairPrediction._make(row) for row in rows] for rows in graded]
    rel_pos, rel_vel, pair_margins = _relative(pos_m, vel_mps, pairs, margins)
    graded = em.predict_graded(rel_pos, rel_vel, volume, windows, pair_margins)
    return [rows_of(g) for g in graded]


def straight_entries(pos_m, vel_mps, volume: Volume, windows, pairs,
                     margins: em.Margins | None = None, idx=None) -> list[tuple[np.ndarray, ...]]:
    """Constant velocity's entry of each pair, per look-ahead in windows: (conflict,
    t_in_s, t_out_s) arrays (K,), as straight_predictions gives them, without the
    closest approach (where the curve's is the one reported). idx: the pairs as an
    index array (K, 2), where the caller has it."""
    if margins is None and len(pairs) <= em.SCALAR_PAIRS_UP_TO:
        few = em.entries_few(pos_m, vel_mps, volume, windows, pairs)
        return [(np.array([e[0] for e in rows], dtype=bool),
                 np.array([e[1] for e in rows], dtype=float),
                 np.array([e[2] for e in rows], dtype=float)) for rows in few]
    rel_pos, rel_vel, pair_margins = _relative(pos_m, vel_mps, pairs, margins, idx)
    return em.entries_graded(rel_pos, rel_vel, volume, windows, pair_margins)


def _relative(pos_m, vel_mps, pairs, margins: em.Margins | None, idx=None):
    """Each pair's (i, j) relative position and velocity (j's less i's, (K, 3)) and its
    share of the margins (None without), for the vectorised straight-line test (idx:
    the pairs as an index array, where the caller has it)."""
    pos, vel = np.asarray(pos_m, dtype=float), np.asarray(vel_mps, dtype=float)
    idx = np.array(pairs, dtype=np.intp) if idx is None else idx
    return (pos[idx[:, 1]] - pos[idx[:, 0]], vel[idx[:, 1]] - vel[idx[:, 0]],
            None if margins is None else margins.for_pairs(idx))


def curve_predictions(drone_paths: paths.Paths, times, starts, at, idx, volume: Volume,
                      looks: Looks, margins: em.Margins | None = None
                      ) -> tuple[em.Prediction, ...]:
    """Each pair's prediction along its relative path, per level of looks.levels (a less
    urgent level looking at least as far as a more urgent one): a polyline through the
    paths' knots `at` (N, T, 3) at `times` (from knot_times; starts:
    paths.phase_starts), each piece's volume grown by the chord bound
    of the two drones' accelerations over it (daemon.model.paths). idx: the pairs (i, j),
    an index array (K, 2)."""
    accel, change = paths.piece_bends(drone_paths, times, starts)  # (N, K) each
    i, j = idx[:, 0], idx[:, 1]
    return relative_predictions(times, at[j] - at[i], (accel[j], change[j]),
                                (accel[i], change[i]), volume, looks,
                                None if margins is None else margins.for_pairs(idx))


def relative_predictions(times, rel_knots_m, bends_m, bends_l, volume: Volume, looks: Looks,
                         pair_margins: em.Margins | None = None) -> tuple[em.Prediction, ...]:
    """Per level of looks.levels, the predictions of relative paths M - L given as knots
    (K pairs, T knots at times, 3) and each drone's bends per piece ((accel, velocity
    change), (K, T - 1) each: paths.piece_bends of M's and of L's rows)."""
    deviation = paths.chord_bound(bends_m[0], bends_l[0], np.diff(times), bends_m[1],
                                  bends_l[1])
    looks_s = [look_s for look_s, _ in looks.levels]
    windows = [max(looks_s[k:]) for k in range(len(looks_s))]  # the first: times[-1]
    return tuple(em.predict_polyline_graded(times, rel_knots_m, deviation, volume, windows,
                                            pair_margins))


def rows_of(p: em.Prediction) -> list[PairPrediction]:
    """A vectorised Prediction as one PairPrediction per pair, in plain floats."""
    return list(map(PairPrediction, p.conflict.astype(bool).tolist(), p.t_in_s.tolist(),
                    p.t_out_s.tolist(), p.t_cpa_s.tolist(), p.cpa_horizontal_m.tolist(),
                    p.cpa_vertical_m.tolist()))


def _either(curve: em.Prediction, cv: tuple[np.ndarray, ...]) -> em.Prediction:
    """The curve's prediction, or constant velocity's entry (conflict, t_in_s, t_out_s
    arrays) where only it foresees a conflict (its earlier entry where both do), pair by
    pair: the entry from constant velocity, the closest approach from the curve."""
    cv_conflict, cv_in, cv_out = cv
    curve_conflict = curve.conflict.astype(bool)
    with np.errstate(invalid="ignore"):  # NaN entry times where there is no conflict
        take = cv_conflict & (~curve_conflict | (cv_in < curve.t_in_s))
    return em.Prediction(curve_conflict | take, np.where(take, cv_in, curve.t_in_s),
                         np.where(take, cv_out, curve.t_out_s), curve.t_cpa_s,
                         curve.cpa_horizontal_m, curve.cpa_vertical_m)


def _inside(straight) -> bool:
    """Inside the volume now: constant velocity's conflict starts at 0, at any look-ahead
    (exact: no polyline growth at t = 0). straight: its PairPrediction or entry
    (conflict, t_in_s, t_out_s)."""
    return bool(straight[0] and straight[1] == 0.0)


# --- drones against zones -----------------------------------------------------------------


class ZoneThreat(NamedTuple):
    """What the pipeline needs of a zone: its shape (daemon.model.zones), whether the
    drone must stay inside (keep-in) rather than out, the zone's margin (m) and its
    warning and caution look-aheads (s)."""

    shape: zones.Shape
    keep_in: bool
    margin_m: float
    warning_s: float
    caution_s: float
    drone: str | None = None  # one drone's own (its autopilot's fence), or every drone's


class ZoneSet:
    """The site's zones as the pipeline prunes them: each ZoneThreat, its bounding box
    (lo, hi (Z, 3) m) and its look-aheads grouped, made once per configuration."""

    def __init__(self, threats):
        self.threats = list(threats)
        boxes = [zones.bounds_m(t.shape) for t in self.threats]
        self.lo = np.array([b[0] for b in boxes]).reshape(-1, 3)
        self.hi = np.array([b[1] for b in boxes]).reshape(-1, 3)
        self.margin_m = np.array([t.margin_m for t in self.threats])
        self.keep_in = np.array([t.keep_in for t in self.threats], dtype=bool)
        self.drone = [t.drone for t in self.threats]
        self.table = zones.ShapeTable([t.shape for t in self.threats])
        self.has_own = any(d is not None for d in self.drone)
        # The zones by their look-ahead per level, least urgent first (caution, warning).
        self.groups: dict[tuple[float, float], np.ndarray] = {}
        for z, t in enumerate(self.threats):
            key = (max(t.caution_s, t.warning_s), t.warning_s)
            self.groups.setdefault(key, np.zeros(len(self.threats), dtype=bool))[z] = True

    def __len__(self) -> int:
        return len(self.threats)


def predict_zones(pos_m, vel_mps, drone_paths: paths.Paths | None, zone_set: ZoneSet,
                  reaction_s: float, margins: em.Margins | None = None, prune: bool = True,
                  names: list[str] | None = None) -> list[Outlook]:
    """Every drone against every zone it can reach within the zone's caution look-ahead.
    pos_m, vel_mps: per drone now (ENU); drone_paths as for predict_pairs (None:
    straight on); margins: each drone's own share of the error margins, or None. Per
    level, the curved path's entry or constant velocity's, the earlier (constant
    velocity's only within reaction_s for the warning): as for pairs.

    Pruned by bounding boxes (each drone's whole path, then each piece, widened by every
    margin, against each zone's) and solved for all remaining drone-zone tests of one
    shape kind at once (daemon.model.zones.entry_times_s); keep-in zones, never pruned,
    one by one. prune=False tests every drone against every zone along every piece (the
    same answer, slower: for tests). names: the drones' names, for zones of one drone
    only (ZoneThreat.drone)."""
    pos = np.asarray(pos_m, dtype=float).reshape(-1, 3)
    vel = np.asarray(paths.line_velocities(vel_mps, drone_paths), dtype=float).reshape(-1, 3)
    curved = drone_paths is not None and not paths.straight(drone_paths)
    rates = np.array(drone_shares(margins, len(pos)), dtype=float).reshape(-1, 4)
    out = []
    for (c, w), members in zone_set.groups.items():
        looks = Looks(c, w, min(reaction_s, w))
        line = (np.array([0.0, c]), np.stack([pos, pos + c * vel], axis=1),
                np.zeros((len(pos), 1)))
        curve = _curve_knots(drone_paths, looks) if curved else line
        reach = (_drones_reaching(zone_set, members, line, curve, rates, c) if prune
                 else np.broadcast_to(members[None, :], (len(pos), len(zone_set))))
        if zone_set.has_own:
            own = np.array([[d is None or (names is not None and d == name)
                             for d in zone_set.drone] for name in (names or [""] * len(pos))])
            reach = reach & own
        i, z = np.nonzero(reach)
        if not len(i):
            continue
        if curved:
            t_line, t_curve = _line_and_curve(zone_set, i, z, pos, vel, curve, rates, prune)
        else:
            t_line = t_curve = _entry_or_exit(zone_set, i, z, line, rates, prune)
        straight_too = drone_paths.straight_too[i] if drone_paths is not None and curved \
            else None
        found = _zone_outlooks(i, z, t_line, t_curve, looks, straight_too)
        out += [_with_exit_point(o, t_curve[k], pos, vel, curve)
                if zone_set.keep_in[o.zone] else o for k, o in found]
    out.sort(key=lambda o: (o.drone, o.zone))
    return out


def _line_and_curve(zone_set: ZoneSet, i, z, pos, vel, curve, rates, prune: bool):
    """(straight line's, curve's) entry times per test, solved in one call: the line
    sampled at the curve's knot times (the same line; no chord bound) stacked under it."""
    times, at, dev = curve
    n = len(pos)
    line_at = pos[:, None, :] + times[None, :, None] * vel[:, None, :]
    both = (times, np.concatenate([line_at, at]), np.concatenate([np.zeros_like(dev), dev]))
    t = _entry_or_exit(zone_set, np.concatenate([i, i + n]), np.concatenate([z, z]), both,
                       np.concatenate([rates, rates]), prune)
    return t[:len(i)], t[len(i):]


def _zone_outlooks(i, z, t_line, t_curve, looks: Looks, straight_too
                   ) -> list[tuple[int, Outlook]]:
    """The tests that enter within a level's look-ahead, graded, every test at once: per
    level of looks the curve's entry within the level's look-ahead or the straight line's
    within its own (the whole look-ahead where _line_warns, given straight_too: per test,
    the drone's straight line on as likely; None: the paths are straight), the earlier.
    (test index, outlook) pairs."""
    by_level = []
    for look_s, line_s in looks.levels:
        line_look: float | np.ndarray = line_s
        if straight_too is not None and line_s < look_s:
            line_look = np.where(_line_warns(straight_too, t_curve, look_s), look_s, line_s)
        with np.errstate(invalid="ignore"):
            curve_hit = t_curve <= look_s
            line_hit = t_line <= line_look
        t = np.fmin(np.where(curve_hit, t_curve, np.nan), np.where(line_hit, t_line, np.nan))
        by_level.append((curve_hit | line_hit, t))
    nan = math.nan
    none = PairPrediction(False, nan, nan, nan, nan, nan)
    hit = np.logical_or.reduce([h for h, _ in by_level])
    return [(int(k), Outlook(
        (int(i[k]), int(z[k])),
        tuple(PairPrediction(True, float(t[k]), nan, nan, nan, nan) if h[k] else none
              for h, t in by_level),
        bool(t_line[k] == 0.0))) for k in np.flatnonzero(hit)]


def _with_exit_point(o: Outlook, t_curve: float, pos, vel, curve) -> Outlook:
    """o with the point where its path at the least urgent level foreseeing the exit (the
    curve's through its knots, when the curve's exit time t_curve is the one graded, else
    the straight line) leaves the zone."""
    t = next(p.t_in_s for p in o.by_level if p.conflict)
    times, at, _ = curve
    if t_curve == t and len(times) > 2:
        x, y, h = (float(np.interp(t, times, at[o.drone, :, axis])) for axis in range(3))
    else:
        x, y, h = (float(p + t * v) for p, v in zip(pos[o.drone], vel[o.drone]))
    return dataclasses.replace(o, point_m=(x, y, h))


def _grow(rates, times, dev):
    """Per drone and piece (N, K): the track's margins at the piece's end (horizontal,
    vertical) plus the chord bound dev (N, K)."""
    end = np.asarray(times[1:], dtype=float)[None, :]
    return (rates[:, 0:1] + rates[:, 2:3] * end + dev,
            rates[:, 1:2] + rates[:, 3:4] * end + dev)


def _drones_reaching(zone_set: ZoneSet, members, line, curve, rates, caution_s) -> np.ndarray:
    """(N, Z): whether each drone's path (the bounding box of its straight segment and its
    curve, widened by its chord bound and margins) can meet each zone of the group (its
    bounding box widened by its margin); keep-in zones always."""
    pts = np.concatenate([line[1], curve[1]], axis=1)  # (N, T, 3)
    grow = (np.maximum(rates[:, 0] + rates[:, 2] * caution_s, rates[:, 1] + rates[:, 3]
                       * caution_s) + curve[2].max(axis=1))
    g = grow[:, None, None] + zone_set.margin_m[None, :, None] + PRUNE_SLACK_M
    meet = np.all((pts.min(axis=1)[:, None, :] - g <= zone_set.hi[None]) &
                  (pts.max(axis=1)[:, None, :] + g >= zone_set.lo[None]), axis=2)
    return (meet | zone_set.keep_in[None, :]) & members[None, :]


def _entry_or_exit(zone_set: ZoneSet, i, z, path, rates, prune: bool = True) -> np.ndarray:
    """Per drone-zone test (drone i[k], zone z[k]): when the drone's path (times, knots
    (N, T, 3), chord bound (N, K)) enters the zone (keep-in: leaves it), or NaN. Only the
    pieces whose widened bounding box meets the zone's are solved."""
    times, at, dev = path
    out = np.full(len(i), np.nan)
    if not len(i):
        return out
    gh, gv = _grow(rates, times, dev)  # (N, K)
    margin = zone_set.margin_m[z][:, None]
    gh, gv = gh[i] + margin, gv[i] + margin  # (M, K)
    p0, d = at[i, :-1], at[i, 1:] - at[i, :-1]  # (M, K, 3)
    g = np.maximum(gh, gv)[..., None] + PRUNE_SLACK_M
    live = np.all((np.minimum(p0, p0 + d) - g <= zone_set.hi[z][:, None]) &
                  (np.maximum(p0, p0 + d) + g >= zone_set.lo[z][:, None]), axis=2)
    if not prune:
        live = np.ones_like(live)
    keep_in = zone_set.keep_in[z]
    enter = np.flatnonzero(~keep_in & live.any(axis=1))
    if len(enter):
        t0 = np.broadcast_to(times[:-1], p0.shape[:2])
        t1 = np.broadcast_to(times[1:], p0.shape[:2])
        out[enter] = zones.table_entry_times_s(zone_set.table, z[enter], t0[enter],
                                               t1[enter], p0[enter], d[enter], gh[enter],
                                               gv[enter], live[enter])
    for zone in np.unique(z[keep_in]):
        shape = zone_set.threats[zone].shape
        rows = np.flatnonzero(z == zone)
        if isinstance(shape, (zones.Box, zones.Column)):
            # Convex: every knot deep enough inside, so every chord: no exit.
            deep = zones.contains(shape, at[i[rows]], -gh[rows].max(axis=1)[:, None],
                                  -gv[rows].max(axis=1)[:, None]).all(axis=1)
            rows = rows[~deep]
        for k in rows:
            out[k] = zones.exit_time_s(shape, times, at[i[k]], gh[k], gv[k])
    return out


def _curve_knots(drone_paths, looks: Looks):
    """(times (T,), every drone's knots (N, T, 3), its chord bound per piece (N, K))."""
    times = looks.knot_times_s
    starts, at = paths.starts_and_knots(drone_paths, times)
    accel, change = paths.piece_bends(drone_paths, times, starts)
    none = np.zeros_like(accel)
    dev = paths.chord_bound(accel, none, np.diff(times), change, none)
    return times, at, dev


def drone_shares(margins: em.Margins | None, n: int
                 ) -> list[tuple[float, float, float, float]]:
    """Per drone, its margins (horizontal m, vertical m, horizontal m/s, vertical m/s)."""
    if margins is None:
        return [(0.0, 0.0, 0.0, 0.0)] * n
    cols = [np.broadcast_to(np.asarray(x, dtype=float), (n,)) for x in (
        margins.horizontal_m, margins.vertical_m, margins.horizontal_mps, margins.vertical_mps)]
    return [tuple(float(c[i]) for c in cols) for i in range(n)]  # type: ignore[misc]
