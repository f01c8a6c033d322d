"""What was actually flown, measured from a recording: for judging alerts.

Each drone's track is its autopilot's positions in its tlog: the simulator's
truth (SIM_STATE) when every tlog of the encounter carries it (SITL), else the
telemetry (GLOBAL_POSITION_INT, no-fix samples left out). Positions go to ENU
about one origin (the first drone's first position) on the host time line (the
tlog timestamps), linearly interpolated between samples, never across a gap
longer than MAX_GAP_S (a lost link, a reboot: nothing is invented there).

For a pair, the relative track is piecewise linear on the union of both drones'
sample times, so the first entry into the volume is solved exactly per piece
(daemon.model.em), and the closest approach relative to the volume (the minimum of
the normalised distance, < 1 inside) is found per piece by golden-section
search: the normalised distance is convex along a straight piece for both
shapes. Pure functions over numpy arrays; `tracks_of` reads the recordings.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np
import pymap3d

from daemon.autopilots import profile_for
from daemon.mav import tlog
from daemon.mav.dialect import mavlink
from daemon.model import em, zones
from daemon.tracking.origin import EARTH_M_PER_DEG, NULL_ISLAND_M
from daemon.tracking.takeoff import GROUND_SPEED_MPS  # as the scan's: slower, and low, is parked

SIM_STATE = mavlink.MAVLINK_MSG_ID_SIM_STATE
GLOBAL_POSITION_INT = mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
HEARTBEAT = mavlink.MAVLINK_MSG_ID_HEARTBEAT
MAX_GAP_S = 1.0  # samples further apart are not joined: the track has a hole there
GOLDEN_STEPS = 60  # golden-section iterations per piece: 0.618**60 ~ 3e-13 of its length


@dataclass(frozen=True)
class Track:
    """One drone's flown positions: time_s (unix, host time line, ascending) and
    pos_m (ENU about the encounter's origin), shape (N,) and (N, 3); and its height
    above home (m) as its autopilot reports it (GLOBAL_POSITION_INT relative_alt),
    at height_time_s: what tells a drone parked on the ground; land_time_s, landing:
    at each of its autopilot's HEARTBEATs, whether it was landing (its landing mode)."""

    time_s: np.ndarray
    pos_m: np.ndarray
    height_time_s: np.ndarray
    height_m: np.ndarray
    land_time_s: np.ndarray = field(default_factory=lambda: np.empty(0))
    landing: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=bool))

    def height_at(self, t: np.ndarray) -> np.ndarray:
        if len(self.height_time_s) == 0:
            return np.full(len(t), np.inf)  # unknown: not on the ground
        return np.interp(t, self.height_time_s, self.height_m)

    def landing_at(self, t: np.ndarray) -> np.ndarray:
        """Whether the last HEARTBEAT before each time said it was landing."""
        k = np.searchsorted(self.land_time_s, t, side="right") - 1
        return (k >= 0) & self.landing[np.maximum(k, 0)] if len(self.landing) else \
            np.zeros(len(t), dtype=bool)


@dataclass(frozen=True)
class PairTruth:
    """What a pair flew. Times unix s; None where there is none.

    entries: (first entry, exit) of each stay inside the volume, in order.
    cpa_*: at the minimum normalised distance (cpa_normalized < 1: inside; for the
    ellipsoid sqrt((h/a)² + (v/c)²), for the cylinder max(h/HM, v/VM)).
    """

    entries: tuple[tuple[float, float], ...]
    cpa_time_s: float | None
    cpa_horizontal_m: float | None
    cpa_vertical_m: float | None
    cpa_normalized: float | None

    @property
    def first_entry_s(self) -> float | None:
        return self.entries[0][0] if self.entries else None


def _decode_autopilot(rec, source, kind: int):
    ix = rec.index
    mine = ix.msgid == kind
    if source.locked:
        mine &= (ix.sysid == source.sysid) & (ix.compid == source.compid)
    return tlog.decode(ix, np.flatnonzero(mine), kind, Counter())


def heights(rec, source) -> tuple[np.ndarray, np.ndarray]:
    """(time_s, height above home m) of the autopilot's GLOBAL_POSITION_INT with a fix."""
    fields, rows = _decode_autopilot(rec, source, GLOBAL_POSITION_INT)
    fix = _fixed(fields["lat"], fields["lon"])
    return rec.times_s(rows)[fix], fields["relative_alt"][fix] / 1000.0


def landing(rec, source) -> tuple[np.ndarray, np.ndarray]:
    """(time_s, landing) at each HEARTBEAT of the autopilot: in its landing mode by its
    autopilot's rule (daemon.autopilots: ArduCopter's LAND, PX4's Land), as the scan reads it."""
    fields, rows = _decode_autopilot(rec, source, HEARTBEAT)
    landing = [_landing_mode(int(a), int(t), int(m)) for a, t, m in
               zip(fields["autopilot"], fields["type"], fields["custom_mode"])]
    return rec.times_s(rows), np.array(landing, dtype=bool)


def _landing_mode(autopilot: int, mav_type: int, custom_mode: int) -> bool:
    profile = profile_for(autopilot)
    return profile.landing(profile.mode(mav_type, custom_mode))


def _fixed(lat_e7: np.ndarray, lon_e7: np.ndarray) -> np.ndarray:
    """Which samples are a position: not within NULL_ISLAND_M of 0/0 (where an EKF with no
    GPS reports 0/0, or a position creeping from it), as the tracker judges them."""
    degrees = np.hypot(lat_e7 * 1e-7, lon_e7 * 1e-7)
    return degrees * EARTH_M_PER_DEG >= NULL_ISLAND_M


def samples(rec, source, kind: int) -> tuple[np.ndarray, np.ndarray]:
    """(time_s, (lat deg, lon deg, alt m MSL) rows) of the autopilot's GLOBAL_POSITION_INT
    or SIM_STATE in a replay.Recording; source: its SourceFilter after the replay."""
    fields, rows = _decode_autopilot(rec, source, kind)
    if kind == SIM_STATE:
        lat, lon, alt = fields["lat_int"] * 1e-7, fields["lon_int"] * 1e-7, fields["alt"]
        fix = _fixed(fields["lat_int"], fields["lon_int"])
    else:
        lat, lon, alt = fields["lat"] * 1e-7, fields["lon"] * 1e-7, fields["alt"] / 1000.0
        fix = _fixed(fields["lat"], fields["lon"])
    geo = np.column_stack([lat, lon, alt.astype(float)])[fix]
    return rec.times_s(rows)[fix], geo


def tracks_of(recordings, sources, origin=None) -> tuple[str, dict[str, Track]]:
    """("sim_state" or "telemetry", drone name -> Track) for an encounter's recordings
    (replay.Recording) and their source filters after the replay. origin: (lat, lon, alt
    MSL) of the ENU frame, the site's (zones are placed in it); default the first sample."""
    kind, truth = SIM_STATE, "sim_state"
    raw = {r.drone.name: samples(r, sources[r.drone.name], SIM_STATE) for r in recordings}
    if any(len(t) < 2 for t, _ in raw.values()):
        kind, truth = GLOBAL_POSITION_INT, "telemetry"
        raw = {r.drone.name: samples(r, sources[r.drone.name], kind) for r in recordings}
    if origin is None:
        origin = next((geo[0] for _, geo in raw.values() if len(geo)), None)
    tracks = {}
    for rec in recordings:
        name = rec.drone.name
        t, geo = raw[name]
        ht, hm = heights(rec, sources[name])
        lt, land = landing(rec, sources[name])
        if len(t) and origin is not None:
            order = np.argsort(t, kind="stable")
            e, n, u = pymap3d.geodetic2enu(geo[order, 0], geo[order, 1], geo[order, 2], *origin)
            tracks[name] = Track(t[order], np.column_stack([e, n, u]), ht, hm, lt, land)
        else:
            tracks[name] = Track(np.empty(0), np.empty((0, 3)), ht, hm, lt, land)
    return truth, tracks


def _relative(a: Track, b: Track, ground_height_m: float = 0.0):
    """b - a on the union of both sample times where both tracks exist, as pieces:
    (start time, duration, relative position at start, relative velocity). Left out:
    pieces across a hole in either track, and pieces where both drones are parked on
    the ground (below ground_height_m above home and slower than GROUND_SPEED_MPS, as
    the daemon's alerts.ground_height_m rule: two parked drones cannot collide)."""
    if len(a.time_s) < 2 or len(b.time_s) < 2:
        return (np.empty(0),) * 4
    lo, hi = max(a.time_s[0], b.time_s[0]), min(a.time_s[-1], b.time_s[-1])
    knots = np.union1d(a.time_s, b.time_s)
    knots = knots[(knots >= lo) & (knots <= hi)]
    if len(knots) < 2:
        return (np.empty(0),) * 4
    pos = [np.column_stack([np.interp(knots, tr.time_s, tr.pos_m[:, k]) for k in range(3)])
           for tr in (a, b)]
    rel = pos[1] - pos[0]
    start, dur = knots[:-1], np.diff(knots)
    keep = dur > 0
    parked = np.ones(len(start), dtype=bool) if ground_height_m > 0 else np.zeros(
        len(start), dtype=bool)
    for tr, p in zip((a, b), pos):
        gaps = np.diff(tr.time_s)
        k = np.searchsorted(tr.time_s, start, side="right") - 1  # the sample at or before
        keep &= gaps[np.clip(k, 0, len(gaps) - 1)] <= MAX_GAP_S  # no hole across the piece
        if ground_height_m > 0:
            with np.errstate(divide="ignore", invalid="ignore"):
                speed = np.linalg.norm(np.diff(p, axis=0), axis=1) / dur
            parked &= (tr.height_at(start) < ground_height_m) & (speed < GROUND_SPEED_MPS)
    keep &= ~parked
    return start[keep], dur[keep], rel[:-1][keep], (np.diff(rel, axis=0) / dur[:, None])[keep]


def normalized(volume, rel_m: np.ndarray) -> np.ndarray:
    """Normalised distance of relative positions (..., 3) to the volume (< 1 inside)."""
    h = np.hypot(rel_m[..., 0], rel_m[..., 1])
    v = np.abs(rel_m[..., 2])
    if isinstance(volume, em.Cylinder):
        return np.maximum(h / volume.radius_m, v / volume.half_height_m)
    return np.sqrt((h / volume.horizontal_m) ** 2 + (v / volume.vertical_m) ** 2)


def pair_truth(a: Track, b: Track, volume, ground_height_m: float = 0.0) -> PairTruth:
    """Entries into the volume and the closest approach of b relative to a (both
    parked on the ground: left out, see _relative)."""
    start, dur, rel, vel = _relative(a, b, ground_height_m)
    if len(start) == 0:
        return PairTruth((), None, None, None, None)
    entries = _entries(start, dur, rel, vel, volume)
    # Golden-section search for the minimum along each piece (convex there).
    ratio = (math.sqrt(5) - 1) / 2
    lo, hi = np.zeros(len(dur)), dur.copy()
    for _ in range(GOLDEN_STEPS):
        x1, x2 = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
        f1 = normalized(volume, rel + vel * x1[:, None])
        f2 = normalized(volume, rel + vel * x2[:, None])
        lower = f1 <= f2
        hi = np.where(lower, x2, hi)
        lo = np.where(lower, lo, x1)
    t_best = (lo + hi) / 2
    candidates = np.concatenate([t_best, np.zeros(len(dur)), dur])
    pieces = np.concatenate([np.arange(len(dur))] * 3)
    at = rel[pieces] + vel[pieces] * candidates[:, None]
    dist = normalized(volume, at)
    k = int(np.argmin(dist))
    return PairTruth(entries, float(start[pieces[k]] + candidates[k]),
                     float(np.hypot(at[k, 0], at[k, 1])), float(abs(at[k, 2])), float(dist[k]))


def _entries(start, dur, rel, vel, volume) -> tuple[tuple[float, float], ...]:
    """(entry, exit) times of each stay inside the volume, joined across pieces."""
    out: list[list[float]] = []
    for begin, length, s, v in zip(*_chunks(start, dur, rel, vel)):
        # One look-ahead per piece: scale time so that every piece lasts 1.
        p = em.predict(s, v * length[:, None], volume, 1.0)
        for t0, d, hit, t_in, t_out in zip(begin.tolist(), length.tolist(),
                                           p.conflict.tolist(), p.t_in_s.tolist(),
                                           p.t_out_s.tolist()):
            if not hit:
                continue
            enter, leave = t0 + t_in * d, t0 + t_out * d
            if out and enter <= out[-1][1] + 1e-9:
                out[-1][1] = max(out[-1][1], leave)
            else:
                out.append([enter, leave])
    return tuple((e, x) for e, x in out)


def _chunks(start, dur, rel, vel, size: int = 100_000):
    """The pieces in chunks (bounded memory for long recordings)."""
    idx = range(0, len(start), size)
    return ([start[i:i + size] for i in idx], [dur[i:i + size] for i in idx],
            [rel[i:i + size] for i in idx], [vel[i:i + size] for i in idx])


# --- a drone against a zone -------------------------------------------------------------


@dataclass(frozen=True)
class ZoneTruth:
    """What one drone flew against one zone. entries: (entry, exit) of each stay inside the
    zone widened by its margin (a keep-in zone: outside it narrowed by its margin), unix s;
    min_clearance_m: the closest the flown path came to the zone itself (negative: inside;
    a keep-in zone: to its boundary from inside, negative: outside); None without a track.
    Samples on the ground are left out, and for the safe height those within home_radius_m
    of where the drone started (taking off and landing at home) and those in LAND mode
    (a landing its operator commanded), as the scan leaves them out. Entries are found at the
    samples (10 Hz: 0.5 m apart at 5 m/s), their times exactly on the piece before."""

    entries: tuple[tuple[float, float], ...]
    min_clearance_m: float | None


def _near_last_parked(track: Track, ground_height_m: float, home_radius_m: float
                      ) -> np.ndarray:
    """Per sample, whether the drone is within home_radius_m of where it was last on the
    ground (below ground_height_m and slower than GROUND_SPEED_MPS, as the scan's
    daemon.tracking.ground has it): taking off or landed there, not sinking."""
    t, pos = track.time_s, track.pos_m
    if ground_height_m <= 0:
        return np.zeros(len(t), dtype=bool)
    speed = np.zeros(len(t))
    speed[1:] = np.linalg.norm(np.diff(pos, axis=0), axis=1) / np.maximum(np.diff(t), 1e-9)
    parked = (track.height_at(t) < ground_height_m) & (speed < GROUND_SPEED_MPS)
    last = np.maximum.accumulate(np.where(parked, np.arange(len(t)), -1))
    near = np.hypot(pos[:, 0] - pos[np.maximum(last, 0), 0],
                    pos[:, 1] - pos[np.maximum(last, 0), 1]) <= home_radius_m
    return (last >= 0) & near


def zone_truth(track: Track, zone, ground_height_m: float, home_radius_m: float) -> ZoneTruth:
    t, pos = track.time_s, track.pos_m
    if len(t) < 2:
        return ZoneTruth((), None)
    flying = track.height_at(t) >= ground_height_m if ground_height_m > 0 else np.ones(len(t),
                                                                                       bool)
    if zone.kind == "low":
        flying &= np.hypot(pos[:, 0] - pos[0, 0], pos[:, 1] - pos[0, 1]) > home_radius_m
        flying &= ~track.landing_at(t)  # the operator's landing (LAND), wherever it is
        flying &= ~_near_last_parked(track, ground_height_m, home_radius_m)
    d = zones.signed_distance_m(zone.shape, pos)
    keep_in = zone.kind == "keep-in"
    clearance = -d if keep_in else d
    if not flying.any():
        return ZoneTruth((), None)
    bad = (clearance < zone.margin_m) & flying  # inside the widened zone, or out of keep-in
    stays: list[list[float]] = []
    for k in range(len(t)):
        if not bad[k]:
            continue
        if stays and stays[-1][1] >= t[k - 1] and bad[k - 1]:
            stays[-1][1] = t[k]
            continue
        enter = float(t[k])
        if k > 0 and flying[k - 1]:  # the crossing, exactly, on the piece before
            m = [zone.margin_m]
            cross = (zones.exit_time_s if keep_in else zones.entry_time_s)(
                zone.shape, t[k - 1:k + 1], pos[k - 1:k + 1], m, m)
            if not math.isnan(cross):
                enter = float(cross)
        stays.append([enter, float(t[k])])
    return ZoneTruth(tuple((a, b) for a, b in stays), float(clearance[flying].min()))
