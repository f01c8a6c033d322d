"""One advisory per drone under a warning: the least disturbing candidate manoeuvre that
resolves every threat it has, coordinated within each pair, kept while it resolves.

- Candidates, in the order of `Settings.prefer` (default stop, climb, descend, turn,
  slow), each action's targets from the least change up: heights every height_step_m up
  (down) from half a step away to max_height_change_m, not below floor_m; courses every
  course_step_deg either way up to 180°; speeds every speed_step_mps down.
- Coordinated: the drones are advised one after another; a drone whose own path already
  resolves its threats, given the advice the others got, is told to `continue`;
  otherwise it never gets the vertical sense of a drone it is warned about that was
  advised to climb or descend, and its candidates are tested against the others'
  advised paths. Which drone of a group warned about each other goes first is the
  order that disturbs least, where the group is new to advice (_Job._cost: every drone
  resolved, then the manoeuvres' places in the order of preference; ties by name): a
  drone climbing past a hovering one is told to stop its climb, not the hovering one to
  climb out of its way.
- Kept: an advisory given at the last scan is held while it still resolves, tested with
  what is left of the operator's reaction since it was first given, against the other
  drones then advised afresh (a drone told to continue may now be told to manoeuvre
  too: the advice already given stands and the other adds to it, as TCAS does);
  replacing one that no longer resolves is a reversal. Heights are on the grid of
  height_step_m above the drone's home (not the drone's height plus steps), so that a
  kept climb keeps its height and the operator is told a whole number of metres of the
  altitude its ground station shows.
- Where nothing resolves: action "none", and `fallback`, the candidate that keeps the
  most separation (meeting no zone where one does not); searched again every
  NONE_RETRY_S.

Bands (DAIDALUS' sense) for each advised drone: the conflict-free and conflicting ranges
of course (compass deg), horizontal speed (m/s), vertical speed (m/s) and height (ENU m),
each sample tested as a candidate is.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from daemon.guidance.conflicts import (
    Tested,
    against_drones,
    knots_of,
    test_candidates,
    turns_either_way,
)
from daemon.guidance.manoeuvres import Candidate, Limits, candidate_paths, compass_deg
from daemon.model import paths, pipeline
from daemon.model.em import Volume

PREFER = ("stop", "climb", "descend", "turn", "slow")
# Nothing resolved: the candidates are searched again this often (s), not every scan (a
# search tests every candidate; the situation it failed in changes little within a second).
NONE_RETRY_S = 1.0
VERTICAL = {"climb": 1, "descend": -1}
# A drone told to continue flies its work, which may turn: the first candidate that also
# resolves were it to turn either way at these radii is preferred (curvature every
# 1/60 m⁻¹ up to 1/10: about 5 m apart 25 m along, the size of the conflict volume).
# A stop on the circle of a drone flying it the other way (predicted straight on, its
# track too young to show the circle) was advised and met it there (issue 38's study: 27
# of its 34 misses).
TURN_RADII_M = tuple(60.0 / k for k in range(1, 7))


@dataclass(frozen=True)
class Settings:
    """How guidance searches (SI): the operator's reaction_s, the order of preference, the
    grids of targets, the lowest height it advises (ENU m) and whether bands are worked
    out."""

    reaction_s: float = 1.5
    prefer: tuple[str, ...] = PREFER
    height_step_m: float = 1.0
    max_height_change_m: float = 10.0
    course_step_deg: float = 10.0
    speed_step_mps: float = 0.5
    vertical_step_mps: float = 0.5
    floor_m: float = 0.5
    bands: bool = True


@dataclass(frozen=True)
class Advisory:
    """What one drone is advised: its candidate (action "none" where nothing resolves, and
    fallback then the candidate keeping the most separation), whether it resolves, whether
    it replaced an advisory that no longer did (reversal), and its bands: per dimension
    ("course_deg", "speed_mps", "vertical_speed_mps", "height_m") a list of
    (from, to, "free" | "conflict")."""

    drone: str
    candidate: Candidate
    resolves: bool
    reversal: bool = False
    fallback: Candidate | None = None
    bands: dict = field(default_factory=dict)
    since_s: float = 0.0  # when it was first given: the operator's reaction began then
    searched_s: float = 0.0  # when its candidates were last searched

    @property
    def action(self) -> str:
        return self.candidate.action


@dataclass(frozen=True)
class Situation:
    """A scan's drones as guidance takes them: names, pos_m and vel_mps (ENU, per drone),
    predicted (their paths, daemon.model.paths; None: straight on), the conflict volume,
    the level look-aheads, each drone's share of the margins (N, 4) or None, the zones."""

    names: list[str]
    pos_m: list
    vel_mps: list
    predicted: paths.Paths | None
    volume: Volume
    looks: pipeline.Looks
    margins: list | np.ndarray | None = None
    zone_set: pipeline.ZoneSet | None = None
    # The margins an advisory already given is kept by (hysteresis: without the buffer a
    # new one is chosen with); None: the same margins.
    keep_margins: list | np.ndarray | None = None
    # Each drone's home's ENU height (m), the zero of the altitude its ground station
    # shows; None (or a drone's None): the origin's height.
    homes_m: list | None = None

    def paths_of(self) -> paths.Paths:
        return self.predicted if self.predicted is not None else paths.constant_velocity(
            self.pos_m, self.vel_mps)


def advise(s: Situation, warned_pairs, warned_zones, limits: dict[str, Limits],
           settings: Settings = Settings(), previous: dict[str, Advisory] | None = None,
           now_s: float = 0.0) -> dict[str, Advisory]:
    """An advisory for every drone of a warning: warned_pairs, pairs (i, j) of indices
    into s's drones with a warning up; warned_zones, drones (indices) with a zone warning
    up; limits per drone name (missing: Limits()); previous: the last scan's advisories;
    now_s: the scan's time (s, the clock previous' since_s are on).

    First the advice given is held: each drone advised a manoeuvre last scan keeps it, the
    others are advised against it, and it stands if it still resolves against what they
    are then advised. Else (or with nothing held) the drones are advised afresh; a group of
    drones warned about each other and new to advice in the order that disturbs least
    (_Job._cost)."""
    previous = previous or {}
    warned = sorted({d for pair in warned_pairs for d in pair} | set(warned_zones),
                    key=lambda d: s.names[d])
    job = _Job(s, warned_pairs, limits, settings, previous, now_s, _Plan.of(s))
    held = [d for d in warned if _manoeuvre(previous.get(s.names[d]))]
    if held:
        out = job.advised(_groups(warned, warned_pairs), held)
        if out is not None:
            return out
    out = job.advised(_groups(warned, warned_pairs), [])
    assert out is not None  # nothing held: nothing to fail
    return out


def _manoeuvre(a: Advisory | None) -> bool:
    """Whether a is advice to manoeuvre (not continue, not none)."""
    return a is not None and a.action not in ("continue", "none")


def _groups(warned: list[int], warned_pairs) -> list[list[int]]:
    """The warned drones in groups warned about each other (through any chain of pairs),
    each in the order of warned, the groups in the order of their first drones."""
    group = {d: {d} for d in warned}
    for a, b in warned_pairs:
        if group[a] is not group[b]:
            merged = group[a] | group[b]
            for d in merged:
                group[d] = merged
    out: list[list[int]] = []
    for d in warned:
        if not any(d in g for g in out):
            out.append([o for o in warned if o in group[d]])
    return out


@dataclass
class _Job:
    """One scan's advising: the situation, the pairs warned, the limits and settings, the
    last scan's advisories, the scan's time and the plan before anyone is advised."""

    s: Situation
    warned_pairs: list
    limits: dict
    settings: Settings
    previous: dict
    now_s: float
    base: _Plan

    def advised(self, groups: list[list[int]], held: list[int]) -> dict | None:
        """Every warned drone's advisory, the held drones keeping theirs (None where one no
        longer resolves against what the others are then advised); the other drones of a
        group new to advice advised in the order that costs least (each one first, the
        rest after), of a group advised before in one order, by name."""
        s, plan, out, kept = self.s, self.base, {}, {}
        for d in held:
            before = self.previous[s.names[d]]
            kept[d] = _given_path(s, d, before, self.limits.get(s.names[d], Limits()),
                                  self.settings, self.now_s)
            plan = plan.replaced(d, kept[d][1])
            out[s.names[d]] = dataclasses.replace(before, bands={}, reversal=False)
        for group in groups:
            free = [d for d in group if d not in kept]
            new = not any(s.names[d] in self.previous for d in group)
            orders = ([[d] + [o for o in free if o != d] for d in free] if new else [free])
            tried = [self._in_order(order, plan, out) for order in orders]
            out, plan = (tried[0] if len(tried) == 1 else
                         min(tried, key=lambda t: self._cost(free, t[0])))
        for d, (row, knots) in kept.items():
            if not _test(s, d, row, plan, knots, keeping=True).resolves[0]:
                return None
        return out

    def _in_order(self, order: list[int], plan: _Plan, out: dict):
        """(advisories, plan) with the drones of order advised one after another."""
        out = dict(out)
        for d in order:
            advisory, knots = self._one(d, plan, out)
            out[self.s.names[d]] = advisory
            if knots is not None:
                plan = plan.replaced(d, knots)
        return out, plan

    def _one(self, d: int, plan: _Plan, out: dict):
        """(drone d's advisory, its manoeuvre's knots or None), given the advice so far: a
        drone whose own path resolves, a partner advised to manoeuvre, continues; else it
        is advised (_choose), never in the vertical sense of a partner advised one."""
        s, name = self.s, self.s.names[d]
        partners = [b if a == d else a for a, b in self.warned_pairs if d in (a, b)]
        advised = [out[s.names[p]] for p in partners if s.names[p] in out]
        before = self.previous.get(name)
        if any(a.action != "continue" for a in advised) and _own_resolves(s, d, plan):
            go_on = Candidate("continue")
            return Advisory(name, go_on, True, since_s=_since(before, go_on, self.now_s)), None
        banned = {VERTICAL[a.action] for a in advised if a.action in VERTICAL}
        turning = [p for p in partners if p not in plan.given and _may_turn(s, p)]
        return _choose(s, d, plan, self.limits.get(name, Limits()), self.settings, before,
                       banned, self.now_s, turning)

    def _cost(self, drones: list[int], out: dict) -> tuple[int, int]:
        """How much an outcome disturbs drones new to advice: (those left unresolved, the
        sum of the advised manoeuvres' places in the order of preference)."""
        names = [self.s.names[d] for d in drones]
        return (sum(not out[n].resolves for n in names),
                sum(self._rank(d, out[n]) for d, n in zip(drones, names)))

    def _rank(self, d: int, a: Advisory) -> int:
        """a's place in drone d's order of preference: continue 0, the first candidate 1."""
        if a.action == "continue":
            return 0
        cands = candidates_for(self.s, d, self.settings)
        return next((k + 1 for k, c in enumerate(cands) if _same(c, a.candidate)),
                    len(cands) + 1)


def _same(a: Candidate, b: Candidate) -> bool:
    """Whether two candidates are one manoeuvre (targets equal within a millimetre)."""
    def close(x, y):
        return (x is None) == (y is None) and (x is None or abs(x - y) < 1e-3)
    return (a.action == b.action and close(a.height_m, b.height_m)
            and close(a.course_deg, b.course_deg) and close(a.speed_mps, b.speed_mps))


@dataclass(frozen=True)
class _Plan:
    """What each drone is taken to fly while the drones are advised one after another:
    its knots (N, T, 3) at the look-ahead's knot times and its bends per piece (accel,
    velocity change, (N, T - 1) each), from the predicted paths, a drone's row replaced
    once it is advised a manoeuvre."""

    at: np.ndarray
    accel: np.ndarray
    change: np.ndarray
    given: frozenset = frozenset()  # the drones whose rows are an advised manoeuvre

    @classmethod
    def of(cls, s: Situation) -> _Plan:
        at, (accel, change) = knots_of(s.paths_of(), s.looks.knot_times_s)
        return cls(at, accel, change)

    def rows(self, idx):
        """knots_of's form of some rows."""
        return self.at[idx], (self.accel[idx], self.change[idx])

    def replaced(self, d: int, knots) -> _Plan:
        """The plan with drone d flying the one path of knots (knots_of's form)."""
        at, accel, change = self.at.copy(), self.accel.copy(), self.change.copy()
        at[d], accel[d], change[d] = knots[0][0], knots[1][0][0], knots[1][1][0]
        return _Plan(at, accel, change, self.given | {d})


def _since(before: Advisory | None, chosen: Candidate, now_s: float) -> float:
    """When the advice chosen was first given: before's time if it is the same."""
    return before.since_s if before is not None and before.candidate == chosen else now_s


def _reaction_left(a: Advisory, settings: Settings, now_s: float) -> float:
    """What is left of the operator's reaction to an advisory first given at a.since_s."""
    return max(0.0, a.since_s + settings.reaction_s - now_s)


def _given_path(s: Situation, d: int, a: Advisory, limits: Limits, settings: Settings,
                now_s: float):
    """(Paths, knots_of) of drone d flying the manoeuvre it was advised in a, from now,
    after what is left of its operator's reaction."""
    row = candidate_paths(s.pos_m[d], s.vel_mps[d], [a.candidate], limits,
                          _reaction_left(a, settings, now_s))
    return row, knots_of(row, s.looks.knot_times_s)


def _own_resolves(s: Situation, d: int, plan: _Plan) -> bool:
    """Whether drone d's own predicted path resolves its threats, given the plan."""
    own = paths.take(s.paths_of(), [d])
    return bool(_test(s, d, own, plan, plan.rows([d])).resolves[0])


def _test(s: Situation, d: int, rows: paths.Paths, plan: _Plan, knots=None,
          keeping: bool = False) -> Tested:
    """rows (drone d's candidates; knots: their knots_of, where made) against the plan's
    other drones and the zones; keeping: an advisory given before, by the keep margins."""
    margins = s.keep_margins if keeping and s.keep_margins is not None else s.margins
    others = [o for o in range(len(s.names)) if o != d]
    return test_candidates(
        rows, plan.rows(np.asarray(others, dtype=np.intp)) if others else None, s.volume,
        s.looks, None if margins is None else tuple(margins[d]),
        None if margins is None else [tuple(margins[o]) for o in others],
        s.zone_set, s.looks.reaction_s, s.names[d], knots)


def _may_turn(s: Situation, d: int) -> bool:
    """Whether drone d's predicted path turns, or is a guess (Paths.straight_too)."""
    p = s.predicted
    return p is not None and bool(p.turn_rps[d].any() or p.straight_too[d])


def _meets_turns(s: Situation, d: int, turning, knots, rows) -> np.ndarray:
    """Per candidate of rows (indices into knots, drone d's candidates' knots_of): whether
    it meets a drone of turning (indices) turning either way from where it is now
    (conflicts.turns_either_way at TURN_RADII_M)."""
    fan = turns_either_way(paths.take(s.paths_of(), list(turning)), TURN_RADII_M)
    per = 2 * len(TURN_RADII_M)
    margins = None if s.margins is None else [tuple(s.margins[o]) for o in turning
                                              for _ in range(per)]
    mine = (knots[0][rows], (knots[1][0][rows], knots[1][1][rows]))
    return against_drones(mine, knots_of(fan, s.looks.knot_times_s), s.volume, s.looks,
                          None if s.margins is None else tuple(s.margins[d]), margins)[0]


def candidates_for(s: Situation, d: int, settings: Settings, banned=frozenset()
                   ) -> list[Candidate]:
    """Drone d's candidates in the order they are preferred (candidates_at)."""
    return candidates_at(s.pos_m[d], s.vel_mps[d], settings, banned, home_of(s, d))


def home_of(s: Situation, d: int) -> float:
    """Drone d's home's ENU height (m); 0, the origin's, where not known."""
    home = None if s.homes_m is None else s.homes_m[d]
    return 0.0 if home is None else float(home)


def candidates_at(pos_m, vel_mps, settings: Settings, banned=frozenset(),
                  home_m: float = 0.0) -> list[Candidate]:
    """The candidates of a drone at pos_m with vel_mps (ENU m, m/s) in the order they are
    preferred (settings.prefer, each action's targets from the least change up), none of a
    banned vertical sense; heights on the grid of height_step_m above home_m (ENU m, the
    height of the drone's home)."""
    z = float(pos_m[2])
    vx, vy = float(vel_mps[0]), float(vel_mps[1])
    speed, course = math.hypot(vx, vy), compass_deg(math.atan2(vy, vx))
    steps = int(round(settings.max_height_change_m / settings.height_step_m))
    out: list[Candidate] = []
    for action in settings.prefer:
        if action in VERTICAL and VERTICAL[action] in banned:
            continue
        if action == "stop":
            out.append(Candidate("stop"))
        elif action in VERTICAL:
            # The first height at least half a step away: a climb of centimetres is a
            # stop told as a climb.
            sign, step = VERTICAL[action], settings.height_step_m
            nearest = (z - home_m + sign * step / 2) / step
            base = (math.floor if sign > 0 else math.ceil)(nearest) * step
            heights = [home_m + base + sign * k * step for k in range(1, steps + 1)]
            out += [Candidate(action, height_m=h) for h in heights if h >= settings.floor_m]
        elif action == "turn" and speed >= 0.1:
            n = int(180 // settings.course_step_deg)
            for k in range(1, n + 1):
                for sign in ((1,) if k * settings.course_step_deg >= 180 else (1, -1)):
                    c = (course + sign * k * settings.course_step_deg) % 360.0
                    out.append(Candidate("turn", course_deg=c))
        elif action == "slow":
            n = int(speed // settings.speed_step_mps)
            speeds = [speed - k * settings.speed_step_mps for k in range(1, n + 1)]
            out += [Candidate("slow", speed_mps=v) for v in speeds if v > 0]
    return out


def _choose(s: Situation, d: int, plan: _Plan, limits: Limits, settings: Settings,
            before: Advisory | None, banned, now_s: float, turning=()):
    """(drone d's advisory, the knots of its manoeuvre or None where it flies its own
    path): the advice kept while it resolves, else the first candidate that does."""
    name = s.names[d]
    kept = (before is not None and _manoeuvre(before)
            and not (before.action in VERTICAL and VERTICAL[before.action] in banned))
    if kept and before is not None:  # still resolving, with the reaction it has left
        row, knots = _given_path(s, d, before, limits, settings, now_s)
        if _test(s, d, row, plan, knots, keeping=True).resolves[0]:  # kept: no reversal now
            return dataclasses.replace(before, bands={}, reversal=False), knots
    if (before is not None and before.action == "none"
            and now_s - before.searched_s < NONE_RETRY_S - 1e-9):
        return dataclasses.replace(before, bands={}, reversal=False), None
    cands = [c for c in candidates_for(s, d, settings, banned)
             if before is None or c != before.candidate]
    if not cands:
        return Advisory(name, Candidate("none"), False, since_s=now_s, searched_s=now_s), None
    rows = candidate_paths(s.pos_m[d], s.vel_mps[d], cands, limits, settings.reaction_s)
    knots = knots_of(rows, s.looks.knot_times_s)
    tested = _test(s, d, rows, plan, knots)
    ok = np.flatnonzero(tested.resolves)
    if len(ok) > 1 and turning:  # the first that also resolves if they turn, where one does
        robust = ok[~_meets_turns(s, d, turning, knots, ok)]
        if len(robust):
            ok = robust
    reversal = kept
    if len(ok):
        k = int(ok[0])
        chosen = cands[k]
        return (Advisory(name, chosen, True, reversal, since_s=_since(before, chosen, now_s),
                         searched_s=now_s),
                (knots[0][k:k + 1], (knots[1][0][k:k + 1], knots[1][1][k:k + 1])))
    clear = np.where([not z for z in tested.zones_met], tested.clearance, -np.inf)
    if np.all(np.isneginf(clear)):
        clear = tested.clearance
    best = cands[int(np.argmax(clear))]
    none = Candidate("none")
    return Advisory(name, none, False, reversal, best, since_s=_since(before, none, now_s),
                    searched_s=now_s), None


def with_bands(s: Situation, advisories: dict[str, Advisory], names, limits: dict[str, Limits],
               settings: Settings = Settings(), now_s: float = 0.0) -> dict[str, Advisory]:
    """advisories with the bands of the drones named worked out, each against the others
    flying what they were advised (their predicted paths where they continue)."""
    if not any(name in advisories for name in names):
        return advisories  # none to work out: not even the plan
    plan = _Plan.of(s)
    for name, a in advisories.items():
        if _manoeuvre(a):
            d = s.names.index(name)
            plan = plan.replaced(d, _given_path(s, d, a, limits.get(name, Limits()), settings,
                                                now_s)[1])
    out = dict(advisories)
    for name in names:
        if name in out:
            d = s.names.index(name)
            out[name] = dataclasses.replace(out[name], bands=_bands(
                s, d, plan, limits.get(name, Limits()), settings))
    return out


def band_samples(s: Situation, d: int, limits: Limits, settings: Settings) -> dict:
    """Drone d's band dimensions: per key, (the samples, the candidate of each, the
    dimension's range (lo, hi), the step)."""
    z = float(s.pos_m[d][2])
    speed = math.hypot(float(s.vel_mps[d][0]), float(s.vel_mps[d][1]))
    grids = {
        "course_deg": (0.0, 360.0, settings.course_step_deg,
                       lambda v: Candidate("turn", course_deg=v)),
        "speed_mps": (0.0, max(speed, settings.speed_step_mps), settings.speed_step_mps,
                      lambda v: Candidate("slow", speed_mps=v)),
        "vertical_speed_mps": (-limits.descent_mps, limits.climb_mps,
                               settings.vertical_step_mps,
                               lambda v: Candidate("vertical_speed", speed_mps=v)),
        "height_m": (max(settings.floor_m, z - settings.max_height_change_m),
                     z + settings.max_height_change_m, settings.height_step_m,
                     lambda v: Candidate("climb" if v >= z else "descend", height_m=v)),
    }
    out = {}
    for key, (lo, hi, step, make) in grids.items():
        if key == "course_deg" and speed < 0.1:
            continue  # no course to turn from
        count = int(math.floor((hi - lo) / step + 1e-9)) + (0 if key == "course_deg" else 1)
        values = [min(hi, lo + k * step) for k in range(count)]  # hi: within 1e-9 steps
        out[key] = (values, [make(v) for v in values], (lo, hi), step)
    return out


def _bands(s: Situation, d: int, plan: _Plan, limits: Limits, settings: Settings) -> dict:
    """The bands of drone d: each dimension sampled on its grid (band_samples), each
    sample a candidate tested as any is, runs of one verdict joined, each run reaching
    half a step past its outer samples (within the dimension's range)."""
    out = {}
    for key, (values, cands, (lo, hi), step) in band_samples(s, d, limits, settings).items():
        rows = candidate_paths(s.pos_m[d], s.vel_mps[d], cands, limits, settings.reaction_s)
        free = _test(s, d, rows, plan).resolves
        out[key] = runs(values, free.tolist(), step, lo, hi)
    return out


def runs(values, free, step: float, lo: float, hi: float) -> list:
    """[from, to, "free" | "conflict"] for each run of one verdict over sorted samples,
    each run reaching half a step past its outer samples, within [lo, hi]."""
    out: list = []
    for v, ok in zip(values, free):
        verdict = "free" if ok else "conflict"
        if out and out[-1][2] == verdict:
            out[-1][1] = min(hi, v + step / 2)
        else:
            out.append([max(lo, v - step / 2), min(hi, v + step / 2), verdict])
    if out:
        out[0][0], out[-1][1] = lo, hi
    return out
