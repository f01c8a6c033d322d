"""Each scan's resolution guidance (daemon.guidance): for the drones under a warning, one
advisory each, carried by the warning events (raised, escalated) as `advisories`, and an
"alert" event with change "updated" when a drone's advisory changes while its warning
stays up. The scan loop calls `advise` after its alert engine has stepped."""

from __future__ import annotations

import dataclasses
import logging

import numpy as np

from alerts.engine import LEVELS, WARNING, AlertEvent, Observation
from alerts.threats import Threat
from daemon.config import Config
from daemon.guidance import advice
from daemon.guidance.limits import limits_for
from daemon.guidance.manoeuvres import Candidate, Limits, candidate_paths
from daemon.model import paths, pipeline
from daemon.model.motion_models import SLOW_CLIMB_MPS
from daemon.tracking.tracker import TrackState

log = logging.getLogger("uav_stca.scan")
WARNED = LEVELS[WARNING]


class GuidanceScan:
    """The advisories of the last scan (kept while they resolve: hysteresis) and how many
    were reversed."""

    def __init__(self):
        self.previous: dict[str, advice.Advisory] = {}
        self.reversals = 0
        self._at: dict = {}  # each drone's position at this scan (ENU m)
        self._limits: dict[str, Limits] = {}  # each drone's, at this scan
        self._homes: dict[str, float | None] = {}  # each drone's home's ENU height (m)

    def advise(self, now_s: float, events: list[AlertEvent], active: dict[Threat, str],
               observations: dict[Threat, Observation], ok: list[TrackState],
               config: Config, volume, looks: pipeline.Looks, zone_set: pipeline.ZoneSet,
               paths_of, margins_of) -> list[AlertEvent]:
        """events with the warnings' advisories, and the "updated" ones. ok: the tracks
        the scan predicted; paths_of(tracks) their predicted paths (None: straight on),
        margins_of(tracks) each one's share of the error margins (em.Margins or None)."""
        gc = config.guidance
        warned = sorted((t for t, level in active.items() if level == WARNED),
                        key=Threat.sort_key)
        if not gc.enabled or not warned:
            self.previous = {}
            return events
        index = {t.name: i for i, t in enumerate(ok)}
        self._at = {t.name: t.pos_m for t in ok}
        self._limits = {t.name: limits_for(t.profile, t.params) for t in ok}
        self._homes = {t.name: t.home_up_m for t in ok}
        pairs = [(index[t.drones[0]], index[t.drones[1]]) for t in warned
                 if t.zone is None and all(d in index for d in t.drones)]
        zoned = [index[t.drones[0]] for t in warned if t.zone is not None
                 and t.drones[0] in index]
        margins = margins_of(ok)
        shares = np.array(pipeline.drone_shares(margins, len(ok)), dtype=float)
        level = [held_height(t) for t in ok]
        situation = advice.Situation(
            [t.name for t in ok], [t.pos_m for t in ok], [t.vel_mps for t in level],
            None if paths_of is None else paths_of(level), volume, looks,
            None if margins is None and gc.buffer_m == 0 else _buffered(shares, gc.buffer_m),
            zone_set if len(zone_set) else None, shares, [t.home_up_m for t in ok])
        settings = guidance_settings(gc)
        now = advice.advise(situation, pairs, zoned, self._limits, settings, self.previous, now_s)
        changed = {n for n, a in now.items()
                   if n in self.previous and self.previous[n].candidate != a.candidate}
        self.reversals += sum(a.reversal for a in now.values())
        self.previous = now
        raised = [e for e in events if _warned(e)]
        told = {e.threat for e in raised}
        updated = [t for t in warned if t not in told and t in observations
                   and any(d in changed for d in t.drones)]
        if gc.bands:  # worked out only for what is told (each scan's advice needs none)
            shown = {d for e in raised for d in e.drones} | {d for t in updated
                                                             for d in t.drones}
            now = advice.with_bands(situation, now, sorted(shown), self._limits, settings,
                                     now_s)
        out = [dataclasses.replace(e, advisories=self._of(e.drones, now, gc.reaction_s))
               if _warned(e) else e for e in events]
        out += [AlertEvent("alert", now_s, t.drones, WARNED, "updated", None,
                           observations[t].details, t.zone, t.zone_kind,
                           self._of(t.drones, now, gc.reaction_s)) for t in updated]
        return out

    def _of(self, drones, now: dict[str, advice.Advisory], reaction_s: float) -> tuple:
        return tuple(advisory_dict(now[d], reaction_s, self._at.get(d), self._limits.get(d),
                                   self._homes.get(d)) for d in drones if d in now)


def held_height(track: TrackState) -> TrackState:
    """The track as guidance flies it: a drone drifting up or down slower than
    SLOW_CLIMB_MPS holds its height (position control does; the drift is noise in the
    climb rate), unless it is taking off or landing. Found in the closed-loop study: a
    drone told to continue, level at 6 m with 0.15 m/s of noise in its climb rate, was
    carried on to 9 m over the 20 s guidance looks ahead, so the other's climb to 9 m no
    longer resolved and was replaced (a reversal) though the drones never came closer
    than 3 m vertically."""
    vel = track.vel_mps
    if (vel is None or not vel[2] or abs(vel[2]) >= SLOW_CLIMB_MPS or track.landing
            or track.takeoff_m is not None):
        return track
    return dataclasses.replace(track, vel_mps=(vel[0], vel[1], 0.0))


def guidance_settings(gc) -> advice.Settings:
    """How guidance searches, from the `[guidance]` section (daemon.config.GuidanceConfig)."""
    return advice.Settings(gc.reaction_s, tuple(gc.prefer), gc.height_step_m,
                           gc.max_height_change_m, gc.course_step_deg, gc.speed_step_mps,
                           floor_m=gc.floor_m, bands=gc.bands)


def _warned(e: AlertEvent) -> bool:
    """A warning raised or escalated: the events that carry advice."""
    return e.event == "alert" and e.level == WARNED and e.change in ("raised", "escalated")


def _buffered(shares: np.ndarray, buffer_m: float) -> np.ndarray:
    """Each drone's share of the margins (rows of pipeline.drone_shares) with half the
    buffer added to its horizontal and vertical metres: a pair's margin is the sum of its
    two drones' shares, so the pair keeps the whole buffer; a drone against a zone, half."""
    rows = shares.copy()
    rows[:, :2] += buffer_m / 2
    return rows


def advisory_dict(a: advice.Advisory, reaction_s: float, from_m=None,
                  limits: Limits | None = None, home_m: float | None = None) -> dict:
    """An advisory as the events carry it (docs/reference/events.md); from_m: where the
    drone was when advised (ENU m); limits: what it was advised to fly at (default Limits());
    home_m: the ENU height of the drone's home (None: the origin's)."""
    out = {"drone": a.drone, "action": a.action, **_target(a.candidate, home_m),
           "reaction_s": reaction_s, "resolves": a.resolves, "reversal": a.reversal,
           "from_m": None if from_m is None else [round(float(x), 2) for x in from_m],
           "limits": {k: round(float(v), 3)
                      for k, v in dataclasses.asdict(limits or Limits()).items()},
           "bands": {k: [[round(lo, 2), round(hi, 2), v] for lo, hi, v in runs]
                     for k, runs in a.bands.items()}}
    if a.fallback is not None:
        out["fallback"] = {"action": a.fallback.action, **_target(a.fallback, home_m)}
    return out


def _target(c: Candidate, home_m: float | None = None) -> dict:
    """A candidate's target: height_m (ENU), height_above_home_m (what the operator's
    ground station shows as altitude: the text's), course_deg, speed_mps."""
    def r(x):
        return None if x is None else round(float(x), 2)

    above = None if c.height_m is None else c.height_m - (home_m or 0.0)
    return {"height_m": r(c.height_m), "height_above_home_m": r(above),
            "course_deg": r(c.course_deg), "speed_mps": r(c.speed_mps)}


def limits_of(advisory: dict) -> Limits:
    """The limits an advisory (as the events carry it) was worked out with; Limits() for
    one that carries none (events written before advisories carried them)."""
    return Limits(**advisory["limits"]) if advisory.get("limits") else Limits()


def advised_path_m(advisory: dict, pos_m, vel_mps, since_s: float, lookahead_s: float,
                   points: int = 21) -> tuple[tuple[float, float], ...]:
    """An advisory (as the events carry it) flown from pos_m with vel_mps (ENU m, m/s):
    (east, north) m at `points` times over lookahead_s, what is left of its reaction_s
    since_s after it was given first; () for `continue` or `none`."""
    if advisory["action"] in ("continue", "none"):
        return ()
    c = Candidate(advisory["action"], advisory.get("height_m"), advisory.get("course_deg"),
                  advisory.get("speed_mps"))
    limits = limits_of(advisory)
    reaction = max(0.0, float(advisory.get("reaction_s", 0.0)) - max(0.0, since_s))
    times = [lookahead_s * k / (points - 1) for k in range(points)]
    at = paths.knots(candidate_paths(pos_m, vel_mps, [c], limits, reaction), times)[0]
    return tuple((float(x), float(y)) for x, y, _ in at)
