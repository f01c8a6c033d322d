"""The scan loop: every t0, tracks -> EM model -> alert engine.

`ScanLoop` owns a Tracker and one AlertEngine, for every threat (alerts.threats: the
pairs of drones, and each drone against the zones: daemon.scan_zones), and is driven
from outside:
`feed` with each observation (daemon.tracking.observations) and its arrival time, `scan` at each
scan instant. No clock is read here, so replay (tlog time) and the live
service (wall time) run exactly the same code.
"""

from __future__ import annotations

import logging
import math
from collections import Counter
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from alerts import hold, levels
from alerts.engine import (
    LEVELS,
    NONE,
    WARNING,
    AlertEngine,
    AlertEvent,
    Details,
    Observation,
    PairDetails,
)
from alerts.geometry import Relatives
from alerts.operator import alerts_up
from alerts.threats import Threat
from daemon.config import Config, level_settings
from daemon.model import em, motion_models, paths, pipeline
from daemon.model.motions import uses_intent
from daemon.model.pipeline import Outlook, PairPrediction
from daemon.scan_guidance import GuidanceScan
from daemon.scan_zones import ZoneScan, ZoneView, zone_views
from daemon.site.placement import ZonePlacement
from daemon.tracking.geodesy import SiteOrigin, plot_to_enu
from daemon.tracking.ground import Homes, on_ground, parked
from daemon.tracking.intent import plan_status
from daemon.tracking.observations import (
    INTENT_TYPES,
    FenceReport,
    GpsAccuracy,
    ModeReport,
    OriginReport,
    PlanReport,
    Plot,
)
from daemon.tracking.tracker import STATUS_LOST, STATUS_OK, Tracker, TrackState

log = logging.getLogger("uav_stca.scan")

DETAIL_ALL_PAIRS_UP_TO = 64  # below this many candidate pairs, detail every pair for display


@dataclass(frozen=True)
class PairView:
    """A pair as the dashboard shows it: the alert level up, and the details."""

    drones: tuple[str, str]
    level: str
    predicted: str
    details: PairDetails
    threat: Threat  # its key (alerts.threats): the pair of drones


@dataclass(frozen=True)
class ScanResult:
    """Everything one scan knows: an immutable snapshot for sinks and display."""

    time_s: float
    tracks: tuple[TrackState, ...]
    pairs: tuple[PairView, ...]
    unavailable: tuple[tuple[str, str], ...]
    events: tuple[AlertEvent, ...]
    # Per drone with a predicted path (a motion model other than constant velocity):
    # (name, ENU (east, north) points over the warning look-ahead), for the plan view.
    paths_m: tuple[tuple[str, tuple[tuple[float, float], ...]], ...] = ()
    zones: tuple[ZoneView, ...] = ()  # drones against the site's zones, alerts up first
    fences: tuple[tuple[str, str], ...] = ()  # (drone, what became of its fence's last read)
    plans: tuple[tuple[str, str], ...] = ()  # (drone, what became of its mission's last read)
    origin: SiteOrigin | None = None  # the site origin of the ENU frame, None until known

    def alerts_up(self) -> dict[Threat, tuple[str, Details]]:
        """Every threat with an alert up after the scan (pairs, then drones against zones):
        its level and its details at this scan."""
        return alerts_up(self.pairs + self.zones)


@dataclass(frozen=True)
class ScanStart:
    """A scan begun (ScanLoop.begin_scan): its time, the tracks' events (lost,
    restored), every track's state at now_s, those tracked (ok), whether each of those
    is on the ground, and each as the pipeline predicts it (one on the ground: still)."""

    now_s: float
    events: tuple[AlertEvent, ...]
    states: tuple[TrackState, ...]
    ok: tuple[TrackState, ...]
    grounded: tuple[bool, ...]
    predicted: tuple[TrackState, ...]


@dataclass(frozen=True)
class ScanPrediction:
    """What replay's batches (daemon.offline.batches.predict_scans) made of a begun scan:
    its pairs' outlooks (None: the scan predicts them itself) and its drones' paths, rows
    of the paths made of every scan predicted with it (taken when asked: most scans never
    ask)."""

    outlooks: list[Outlook] | None
    made: paths.Paths
    rows: slice
    straight: bool  # every path of the scan a straight line at constant velocity

    @cached_property
    def paths(self) -> paths.Paths:
        return paths.take(self.made, self.rows)


def volume_from_config(config: Config):
    m = config.model
    if m.shape == "cylinder":
        return em.Cylinder(m.horizontal_m, m.vertical_m)
    return em.Ellipsoid(m.horizontal_m, m.vertical_m)


def drone_margins(config: Config, tracks: list[TrackState]) -> em.Margins | None:
    """Each drone's share of the error margins (paper eq. 3), or None when off.

    z-scores of the track's 1-sigma position (including staleness growth) and
    velocity uncertainty, plus the configured deviation rate.
    """
    mc = config.margins
    if not mc.enabled:
        return None
    z = mc.z
    return em.Margins(
        horizontal_m=np.array([z * t.pos_sigma_h_m for t in tracks]),
        vertical_m=np.array([z * t.pos_sigma_v_m for t in tracks]),
        horizontal_mps=np.array([z * t.vel_sigma_mps + mc.deviation_h_mps for t in tracks]),
        vertical_mps=np.array([z * t.vel_sigma_mps + mc.deviation_v_mps for t in tracks]),
    )


class ScanLoop:
    def __init__(self, names: list[str], config: Config, to_enu=plot_to_enu,
                 draw_paths: bool = True):
        """draw_paths: put each scan's predicted paths in its ScanResult (for the
        dashboard's plan view); a replay nobody watches saves the work."""
        self.names = list(names)
        self.draw_paths = draw_paths
        self.config = config
        self.tracker = Tracker(self.names, config, to_enu)
        self.engine = AlertEngine(config.alerts)
        self.volume = volume_from_config(config)
        self.looks = looks(config)
        self.plan_status: dict[str, str] = {}  # each drone's mission read (daemon.mav.plan)
        self.homes = Homes()  # each drone's (daemon.tracking.ground)
        self.placement = ZonePlacement(
            config, lambda: self.tracker.origin,
            lambda name: self.homes.home_of(name, self.tracker.origin))
        self.zone_scan = ZoneScan(self.placement, self.homes)
        self.guidance = GuidanceScan()  # each warned drone's advice (daemon.scan_guidance)
        self._scan_paths: tuple[list[str], paths.Paths | None] = ([], None)  # this scan's
        self.positions = 0
        self.positions_by: Counter = Counter()  # per drone
        self.tracked_scans: Counter = Counter()  # per drone: scans with its track ok
        self.alerts = 0
        self.scans = 0
        self._paths_m: tuple = ()  # the last scan's predicted paths, for ScanResult
        self.degraded = False  # over the scan budget: constant velocity (service.budget)

    def reconfigure(self, config: Config):
        """Take a new configuration (model, alerting, tracker limits), keeping the
        tracks and any alert up. The drone names must be the same."""
        self.config = config
        self.tracker.reconfigure(config)
        self.engine.config = config.alerts
        self.volume = volume_from_config(config)
        self.looks = looks(config)
        self.placement.reconfigure(config)

    def _on_plan(self, name: str, report: PlanReport):
        """A drone's mission, read from its autopilot: its stops shape the intent claims
        (daemon.tracking.intent); one that could not be read says why."""
        self.plan_status[name] = plan_status(report)
        log.log(logging.WARNING if report.reason else logging.INFO, "%s's mission: %s", name,
                self.plan_status[name])
        if self.uses_intent:
            self.tracker.add_intent(name, report, 0.0)

    # The zones, as placed (daemon.site.placement).
    zones = property(lambda self: self.placement.zones)
    zone_set = property(lambda self: self.placement.zone_set)
    areas = property(lambda self: self.placement.areas)
    fence_status = property(lambda self: self.placement.fence_status)
    zone_labels = property(lambda self: self.placement.zone_labels)

    @property
    def rejected(self) -> Counter:
        return self.tracker.rejected

    def feed(self, name: str, obs, arrival_s: float) -> str | None:
        """Feed one observation of the drone's autopilot (daemon.tracking.observations, decoded at
        the MAVLink edge; None is ignored); returns a rejection reason."""
        kind = type(obs)
        if kind is Plot:
            self.positions += 1
            self.positions_by[name] += 1
            reason = self.tracker.add_plot(name, obs, arrival_s)
            if self.placement.waiting and self.tracker.origin is not None:
                self.placement.origin_known()
            return reason
        if kind is GpsAccuracy:
            self.tracker.add_accuracy(name, obs)
        elif kind is OriginReport:
            if obs.what == "HOME_POSITION":
                self.homes.report(name, obs)
            self.tracker.add_origin_report(name, obs)
            if self.placement.waiting and self.tracker.origin is not None:
                self.placement.origin_known()
        elif kind is FenceReport:
            self.placement.on_fence(name, obs)
        elif kind is PlanReport:
            self._on_plan(name, obs)
        elif kind in INTENT_TYPES and (self.uses_intent or kind is ModeReport):
            return self.tracker.add_intent(name, obs, arrival_s)  # modes: LAND is no low
        return None

    @property
    def motion(self) -> str:
        """The motion model the scans predict with: [model] motion, or constant velocity
        while the loop is `degraded` (the service's scans over their budget)."""
        return "constant-velocity" if self.degraded else self.config.model.motion

    @property
    def uses_intent(self) -> bool:
        return uses_intent(self.config.model.motion)

    def heard(self, name: str) -> bool:
        """Whether the drone has a track yet (a position taken from its autopilot)."""
        track = self.tracker.tracks.get(name)
        return track is not None and track.pos_m is not None

    def origin(self):
        """The site origin of the local ENU frame (daemon.tracking.geodesy.SiteOrigin), or None
        before the first fix fixed it."""
        return self.tracker.origin

    def idle(self) -> bool:
        """Whether a scan now would do nothing: no drone tracked, no alert up or pending.
        Replay skips such scans (a gap between recordings)."""
        return (self.engine.idle
                and not any(t.status == STATUS_OK for t in self.tracker.tracks.values()))

    def active_alerts(self) -> dict[tuple[str, ...], str]:
        """Pairs with an alert up, and its level; then (drone, zone name) with one up
        (Threat.key)."""
        active = self.engine.active()
        return {t.key: active[t] for t in sorted(active, key=Threat.sort_key)}

    def scan(self, now_s: float) -> ScanResult:
        """Predict every pair at now_s and advance the alert engine."""
        return self.finish_scan(self.begin_scan(now_s))

    def begin_scan(self, now_s: float) -> ScanStart:
        """A scan's first half, the tracks' (their status, each propagated to now_s);
        finish_scan predicts and alerts. Replay begins scans as it reads and finishes
        them in batches (daemon.offline.batches): in between, only the tracker may be fed."""
        self.scans += 1
        events = [AlertEvent(kind, now_s, (name,)) for kind, name in
                  self.tracker.update_status(now_s)]
        states = self.tracker.states(now_s)
        ok = [s for s in states if s.status == STATUS_OK]
        self.tracked_scans.update(s.name for s in ok)
        grounded = [on_ground(t, self.config.alerts.ground_height_m) for t in ok]
        return ScanStart(now_s, tuple(events), tuple(states), tuple(ok), tuple(grounded),
                         tuple(parked(t) if g else t for t, g in zip(ok, grounded)))

    def finish_scan(self, begun: ScanStart, predicted: ScanPrediction | None = None
                    ) -> ScanResult:
        """A begun scan's second half: every pair predicted (or as replay's batches
        predicted it) and graded, the alert engine advanced, the zones scanned."""
        now_s, states, ok = begun.now_s, begun.states, list(begun.ok)
        lost = {s.name for s in states if s.status == STATUS_LOST}
        lost_pairs = _pairs_with(self.names, lost)
        observations = self._observe(begun, predicted)
        if len(ok) < 2:
            self._scan_paths = ([], None)  # no pair predicted: no paths of this scan
        zone_events, zone_observations = self.zone_scan.observe(
            now_s, ok, begun.grounded, self.config,
            self._paths_of if self.motion != "constant-velocity" else None,
            lambda tracks: drone_margins(self.config, tracks))
        alert_events = self.engine.update(now_s, {**observations, **zone_observations},
                                          lost_pairs | self.zone_scan.unavailable(lost))
        self.alerts += sum(e.event == "alert" for e in alert_events)
        # The tracks' events, the pairs', the zones' applying or not, the zones' alerts.
        split = next((k for k, e in enumerate(alert_events) if e.zone is not None),
                     len(alert_events))
        events = (list(begun.events) + alert_events[:split] + zone_events
                  + alert_events[split:])
        active = self.engine.active()
        events = self.guidance.advise(
            now_s, events, active, {**observations, **zone_observations},
            list(begun.predicted), self.config, self.volume, self.looks, self.zone_set,
            self._paths_of if self.motion != "constant-velocity" else None,
            lambda tracks: drone_margins(self.config, tracks))
        pairs = tuple(
            PairView((key.drones[0], key.drones[1]), active.get(key, LEVELS[NONE]),
                     LEVELS[obs.level], _pair_details(obs.details), key)
            for key, obs in sorted(observations.items(), key=lambda kv: kv[0].drones)
        )
        drawn, self._paths_m = self._paths_m, ()
        unavailable = tuple(sorted((t.drones[0], t.drones[1]) for t in lost_pairs))
        return ScanResult(now_s, states, pairs, unavailable,
                          tuple(events), drawn, zone_views(zone_observations, active),
                          tuple(sorted(self.fence_status.items())),
                          tuple(sorted(self.plan_status.items())), self.tracker.origin)

    def _paths_of(self, tracks: list[TrackState]) -> paths.Paths:
        """The motion model's paths of these tracks: the pair pipeline's of this scan
        where it made them (the same tracks, the same model), else made now."""
        names, made = self._scan_paths
        if made is not None and all(t.name in names for t in tracks):
            return paths.take(made, np.array([names.index(t.name) for t in tracks]))
        mc = self.config.model
        return motion_models.drone_paths(tracks, self.motion, mc.manoeuvre_s, mc.brake_mps2,
                                         self.looks.warning_s)[0]

    def _observe(self, begun: ScanStart, predicted: ScanPrediction | None = None
                 ) -> dict[Threat, Observation]:
        """Each pair of tracked drones that could conflict (and each with an alert up),
        graded by the level table (alerts.levels) from the pair pipeline's outlook."""
        ok, grounded = begun.ok, begun.grounded
        if len(ok) < 2:
            return {}
        up = {t.drones: level for t, level in self.engine.active().items() if t.zone is None}
        if predicted is not None and predicted.outlooks is not None:
            self._scan_paths = (([t.name for t in ok], predicted.paths) if len(self.zone_set)
                                else ([], None))  # only the zones' scan reads them
            outlooks = predicted.outlooks
        elif predicted is not None and predicted.straight:  # its candidates read the alerts
            outlooks = self._predict(list(begun.predicted), up,
                                     predicted.paths if len(self.zone_set) else None,
                                     straight=True)
        else:
            outlooks = self._predict(list(begun.predicted), up,
                                     None if predicted is None else predicted.paths)
        detail_all = len(outlooks) <= DETAIL_ALL_PAIRS_UP_TO
        out = {}
        for o in outlooks:
            i, j = o.subject
            parked = grounded[i] and grounded[j]  # two drones on the ground cannot collide
            level = NONE if parked else grade(o)
            names = (ok[i].name, ok[j].name)
            if level == NONE and not detail_all and names not in up:
                continue
            # A warning up holds while constant velocity still foresees the conflict,
            # or while the drones still close on each other (alerts.hold).
            holds = not parked and (o.straight_warning or (
                up.get(names) == LEVELS[WARNING]
                and _holds(ok[i], ok[j], o.at(levels.WARNING), self.volume)))
            out[Threat(names)] = Observation(level, o.inside and not parked,
                                       _details(ok[i], ok[j], o.at(levels.CAUTION)),
                                       WARNING if holds else NONE)
        return out

    def _predict(self, ok: list[TrackState], up, made: paths.Paths | None = None,
                 straight: bool = False) -> list[Outlook]:
        """The pipeline's outlook of every candidate pair of `ok`, and of those with an
        alert up (up: their names) although pruned, along the paths the motion model predicts (made:
        those paths, where already made; straight: they are known to be straight lines,
        predicted as constant velocity's, and made only where the zones read them)."""
        mc = self.config.model
        index = {t.name: i for i, t in enumerate(ok)}
        active = [(index[a], index[b]) for a, b in up if a in index and b in index]
        pos, vel = [t.pos_m for t in ok], [t.vel_mps for t in ok]
        drone_paths = made  # constant velocity: None, every drone straight on
        if self.motion != "constant-velocity" and drone_paths is None and not straight:
            drone_paths, _ = motion_models.drone_paths(ok, self.motion, mc.manoeuvre_s,
                                                       mc.brake_mps2, self.looks.warning_s)
        self._scan_paths = ([t.name for t in ok], drone_paths)
        margins = drone_margins(self.config, ok)
        out = pipeline.predict_pairs(pos, vel, None if straight else drone_paths, self.volume,
                                     self.looks, active, margins)
        if self.draw_paths and drone_paths is not None:
            self._paths_m = _drawn(ok, drone_paths, out, mc.lookahead_s)
        graded = self.placement.graded_pairs(pos, mc.reaction_s)
        if not graded:
            return out.pairs
        return _in_areas(out.pairs, graded, pos, vel, drone_paths, self.volume, margins)


def _pairs_with(names: list[str], lost: set[str]) -> set[Threat]:
    """The pairs (in names' order) with a drone among lost."""
    if not lost:  # most scans: no need to walk every pair of the site
        return set()
    return {Threat.pair(a, b) for i, a in enumerate(names) for b in names[i + 1:]
            if a in lost or b in lost}


def _in_areas(outlooks: list[Outlook], graded: dict[pipeline.Looks, set], pos, vel,
              drone_paths, volume, margins) -> list[Outlook]:
    """The outlooks with the pairs in an `area` zone predicted again under its own
    look-aheads (graded: ZonePlacement.graded_pairs); a pair those prune has none."""
    pairs = {o.pair: o for o in outlooks}
    for looks, chosen in graded.items():
        again = pipeline.predict_pairs(pos, vel, drone_paths, volume, looks, sorted(chosen),
                                       margins)
        for o in again.pairs:
            if o.pair in chosen:
                pairs[o.pair] = o
        for pair in chosen - {o.pair for o in again.pairs}:
            pairs.pop(pair, None)  # pruned under the area's look-aheads: no conflict
    return [pairs[p] for p in sorted(pairs)]


def _drawn(ok: list[TrackState], drone_paths, out: pipeline.ScanOutlook, lookahead_s: float):
    """Each drone's predicted path over the warning look-ahead as PATH_POINTS (east,
    north) points, for the plan view: the pipeline's own knots where it computed them."""
    times = np.linspace(0.0, lookahead_s, PATH_POINTS)
    if (out.knots_m is not None and out.knot_times_s is not None
            and np.array_equal(out.knot_times_s[:PATH_POINTS], times)):
        at = out.knots_m[:, :PATH_POINTS]
    else:
        at = paths.knots(drone_paths, times)
    rounded = at[:, :, :2].round(2).tolist()  # one call for every drone
    return tuple((t.name, tuple(map(tuple, xy))) for t, xy in zip(ok, rounded))


def looks(config: Config) -> pipeline.Looks:
    """The scan's look-aheads (s): the level table resolved against the configuration
    (daemon.config.level_settings), the caution's, the warning's and the warning's
    constant-velocity rule's."""
    caution, warning = level_settings(config)
    return pipeline.Looks(caution.lookahead_s, warning.lookahead_s, warning.constant_velocity_s)


grade = levels.grade  # the most urgent level an outlook foresees (alerts.levels)


PATH_POINTS = 21  # points of a drawn predicted path
def _pair_details(d: Details) -> PairDetails:
    assert isinstance(d, PairDetails), "a pair's"
    return d


def _pos(t: TrackState) -> tuple[float, float, float]:
    assert t.pos_m is not None, "a tracked drone's"
    return t.pos_m


def _vel(t: TrackState) -> tuple[float, float, float]:
    assert t.vel_mps is not None, "a tracked drone's"
    return t.vel_mps


def _scales(volume) -> tuple[float, float]:
    """The volume's horizontal size (m), and what heights are multiplied by to measure
    separation as the volume does (its horizontal size over its vertical)."""
    size_h, size_v = em.sizes_m(volume)
    return float(size_h), float(size_h) / float(size_v)


def _holds(a: TrackState, b: TrackState, warning: PairPrediction, volume) -> bool:
    """Whether the pair's warning up holds (alerts.hold), from its relative state and
    the warning look-ahead's closest approach."""
    size_h, up_scale = _scales(volume)
    rel = [q - p for p, q in zip(_pos(a), _pos(b))]
    dv = [w - v for v, w in zip(_vel(a), _vel(b))]
    return hold.holds_warning(rel, dv, warning.t_cpa_s, warning.cpa_horizontal_m,
                              warning.cpa_vertical_m, size_h, up_scale)


def _details(a: TrackState, b: TrackState, caution: PairPrediction) -> PairDetails:
    """A pair's details from its caution-look-ahead prediction."""
    rel = [q - p for p, q in zip(_pos(a), _pos(b))]
    return PairDetails(
        time_to_conflict_s=None if math.isnan(caution.t_in_s) else caution.t_in_s,
        horizontal_m=math.hypot(rel[0], rel[1]),
        vertical_m=abs(rel[2]),
        cpa_horizontal_m=caution.cpa_horizontal_m,
        cpa_vertical_m=caution.cpa_vertical_m,
        t_cpa_s=caution.t_cpa_s,
        relative=Relatives((a.name, a.pos_m, a.heading_deg, a.vel_mps),
                           (b.name, b.pos_m, b.heading_deg, b.vel_mps)),
    )

