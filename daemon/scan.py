"""The scan loop: every t0, tracks -> EM model -> alert engine.

`ScanLoop` owns a Tracker and an AlertEngine and is driven from outside:
`on_message` with each telemetry message and its arrival time, `scan` at each
scan instant. No clock is read here, so replay (tlog time) and the live
service (wall time) run exactly the same code.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

import numpy as np

from alerts.engine import (
    CAUTION,
    LEVELS,
    NONE,
    WARNING,
    AlertEngine,
    AlertEvent,
    PairDetails,
    PairObservation,
)
from alerts.geometry import relative
from daemon import em
from daemon.config import Config
from daemon.mavlink_units import accuracy_from_gps_raw_int, plot_from_global_position_int
from daemon.tracker import STATUS_LOST, STATUS_OK, Tracker, TrackState

DETAIL_ALL_PAIRS_UP_TO = 64  # below this many candidate pairs, detail every pair for display


@dataclass(frozen=True)
class PairView:
    """A pair as the dashboard shows it: the alert level up, and the details."""

    drones: tuple[str, str]
    level: str
    predicted: str
    details: PairDetails


@dataclass(frozen=True)
class ScanResult:
    """Everything one scan knows: an immutable snapshot for sinks and display."""

    time_s: float
    tracks: tuple[TrackState, ...]
    pairs: tuple[PairView, ...]
    unavailable: tuple[tuple[str, str], ...]
    events: tuple[AlertEvent, ...]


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
    def __init__(self, names: list[str], config: Config):
        self.names = list(names)
        self.config = config
        self.tracker = Tracker(self.names, config)
        self.engine = AlertEngine(config.alerts)
        self.volume = volume_from_config(config)
        self.positions = 0
        self.alerts = 0
        self.scans = 0

    def reconfigure(self, config: Config):
        """Take a new configuration (model, alerting, tracker limits), keeping the
        tracks and any alert up. The drone names must be the same."""
        self.config = config
        self.tracker.config = config
        for track in self.tracker.tracks.values():
            track.config = config
        self.engine.config = config.alerts
        self.volume = volume_from_config(config)

    @property
    def rejected(self) -> Counter:
        return self.tracker.rejected

    def on_message(self, name: str, msg, arrival_s: float) -> str | None:
        """Feed one message from the drone's autopilot; returns a rejection reason."""
        kind = msg.get_type()
        if kind == "GLOBAL_POSITION_INT":
            self.positions += 1
            return self.tracker.add_plot(name, plot_from_global_position_int(msg), arrival_s)
        if kind == "GPS_RAW_INT":
            self.tracker.add_accuracy(name, accuracy_from_gps_raw_int(msg))
        return None

    def scan(self, now_s: float) -> ScanResult:
        """Predict every pair at now_s and advance the alert engine."""
        self.scans += 1
        events = [AlertEvent(kind, now_s, (name,)) for kind, name in
                  self.tracker.update_status(now_s)]
        states = self.tracker.states(now_s)
        ok = [s for s in states if s.status == STATUS_OK]
        lost = {s.name for s in states if s.status == STATUS_LOST}
        unavailable = {
            (a, b) for i, a in enumerate(self.names) for b in self.names[i + 1:]
            if a in lost or b in lost
        }
        observations = self._observe(ok)
        alert_events = self.engine.update(now_s, observations, unavailable)
        self.alerts += sum(e.event == "alert" for e in alert_events)
        events += alert_events
        active = self.engine.active()
        pairs = tuple(
            PairView(key, active.get(key, LEVELS[NONE]), LEVELS[obs.level], obs.details)
            for key, obs in sorted(observations.items())
        )
        return ScanResult(now_s, tuple(states), pairs, tuple(sorted(unavailable)),
                          tuple(events))

    def _observe(self, ok: list[TrackState]) -> dict[tuple[str, str], PairObservation]:
        if len(ok) < 2:
            return {}
        pos = np.array([t.pos_m for t in ok])
        vel = np.array([t.vel_mps for t in ok])
        margins = drone_margins(self.config, ok)
        caution_s = self.config.alerts.caution_lookahead_s
        warning_s = self.config.model.lookahead_s
        pairs, caution = em.predict_pairs(pos, vel, self.volume, caution_s, margins)
        index = {t.name: i for i, t in enumerate(ok)}
        known = {(ok[i].name, ok[j].name) for i, j in pairs.tolist()}
        extra = [(index[a], index[b]) for a, b in self.engine.active()
                 if a in index and b in index and (a, b) not in known]
        if extra:  # an alert up on a pair pruned as unable to meet: still report it
            extra_pairs = np.array(extra, dtype=np.intp)
            extra_pred = em.predict(pos[extra_pairs[:, 1]] - pos[extra_pairs[:, 0]],
                                    vel[extra_pairs[:, 1]] - vel[extra_pairs[:, 0]],
                                    self.volume, caution_s, _pair_margins(margins, extra_pairs))
            pairs = np.concatenate([pairs, extra_pairs])
            caution = _concat(caution, extra_pred)
        rel_pos = pos[pairs[:, 1]] - pos[pairs[:, 0]]
        rel_vel = vel[pairs[:, 1]] - vel[pairs[:, 0]]
        warning = em.predict(rel_pos, rel_vel, self.volume, warning_s,
                             _pair_margins(margins, pairs))
        level = np.where(warning.conflict, WARNING, np.where(caution.conflict, CAUTION, NONE))
        grounded = np.array([on_ground(t, self.config.alerts.ground_height_m) for t in ok])
        parked = grounded[pairs[:, 0]] & grounded[pairs[:, 1]]
        level = np.where(parked, NONE, level)  # two drones on the ground cannot collide
        inside = warning.conflict & (warning.t_in_s == 0.0) & ~parked
        active = self.engine.active()
        detail_all = len(pairs) <= DETAIL_ALL_PAIRS_UP_TO
        out = {}
        for k, (i, j) in enumerate(pairs.tolist()):
            key = (ok[i].name, ok[j].name)
            if level[k] == NONE and not detail_all and key not in active:
                continue
            out[key] = PairObservation(int(level[k]), bool(inside[k]),
                                       _details(ok[i], ok[j], rel_pos[k], caution, k))
        return out


GROUND_SPEED_MPS = 1.0  # slower than this, below ground_height_m: on the ground


def on_ground(track: TrackState, ground_height_m: float) -> bool:
    """Below ground_height_m above its home and (nearly) still: parked, not flying."""
    if ground_height_m <= 0 or track.height_above_home_m is None or track.vel_mps is None:
        return False
    speed = math.sqrt(sum(v * v for v in track.vel_mps))
    return track.height_above_home_m < ground_height_m and speed < GROUND_SPEED_MPS


def _pair_margins(margins: em.Margins | None, pairs: np.ndarray) -> em.Margins | None:
    return None if margins is None else margins.for_pairs(pairs)


def _concat(a: em.Prediction, b: em.Prediction) -> em.Prediction:
    return em.Prediction(*(np.concatenate([getattr(a, f), getattr(b, f)]) for f in (
        "conflict", "t_in_s", "t_out_s", "t_cpa_s", "cpa_horizontal_m", "cpa_vertical_m")))


def _details(a: TrackState, b: TrackState, rel_pos, pred: em.Prediction, k: int) -> PairDetails:
    t_in = pred.t_in_s[k]
    return PairDetails(
        time_to_conflict_s=None if np.isnan(t_in) else float(t_in),
        horizontal_m=float(np.hypot(rel_pos[0], rel_pos[1])),
        vertical_m=float(abs(rel_pos[2])),
        cpa_horizontal_m=float(pred.cpa_horizontal_m[k]),
        cpa_vertical_m=float(pred.cpa_vertical_m[k]),
        t_cpa_s=float(pred.t_cpa_s[k]),
        relative={
            a.name: relative(a.pos_m, a.heading_deg, a.vel_mps, b.pos_m),
            b.name: relative(b.pos_m, b.heading_deg, b.vel_mps, a.pos_m),
        },
    )
