"""The alert engine: predictions in, graded alert events out, without flicker.

Levels (alerts.levels, one table): "caution" (conflict predicted within the caution
look-ahead) and "warning" (within the warning look-ahead p, or separation already lost).
Hysteresis in the manner of DAIDALUS: a level is raised when at least
`raise_scans` of the last `window_scans` scans call for it (at once when the
pair is already inside the volume), and lowered or cleared only when no scan
has called for it for `hold_s`. So one encounter raises once and clears once.
A scan may also hold a level without calling for it (PairObservation.holds): the scan
holds a warning the paper's constant-velocity prediction still foresees within the
warning look-ahead, so a motion model's curve that bends away for a moment (a turn rate
between corner and leg) cannot lower a warning while the straight line still meets.

One engine for every kind of threat (alerts.threats: a pair of drones, a drone and a
zone), keyed by threat. Pure: the scan loop passes the time and what each threat looks
like now.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Mapping
from collections.abc import Set as AbstractSet
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, ClassVar, Protocol

from alerts import levels
from alerts.threats import PAIR, ZONE, Threat


class AlertRules(Protocol):
    """What the engine is told (daemon.config.AlertsConfig is one): a level is raised
    when raise_scans of the last window_scans scans call for it, and lowered or
    cleared after hold_s (s) without a call."""

    @property
    def raise_scans(self) -> int: ...

    @property
    def window_scans(self) -> int: ...

    @property
    def hold_s(self) -> float: ...


LEVELS = levels.NAMES
NONE, CAUTION, WARNING = 0, levels.CAUTION.rank, levels.WARNING.rank


@dataclass(frozen=True)
class PairDetails:
    """What an alert says about a pair, at the scan that produced it.

    time_to_conflict_s: until the volume is entered (0 = already inside), or None.
    horizontal_m, vertical_m: separation now. cpa_*: at the closest point of
    approach within the look-ahead, t_cpa_s from now. relative: per drone name,
    an alerts.geometry.Relative for the other drone.
    """

    kind: ClassVar[str] = PAIR
    time_to_conflict_s: float | None
    horizontal_m: float
    vertical_m: float
    cpa_horizontal_m: float
    cpa_vertical_m: float
    t_cpa_s: float
    relative: Mapping  # drone name -> Relative


@dataclass(frozen=True)
class ZoneDetails:
    """What an alert says about a drone and a zone, at the scan that produced it.

    time_to_entry_s: until the drone enters the zone (a keep-in zone: leaves it; 0 =
    already), or None; height_m: the drone's height above the origin now; where: worked
    out when first read (most scans' details are never shown), the distance (m) from the
    drone to the zone's nearest point now (0 inside) and where that point is, as an
    alerts.geometry.Relative seen from the drone.
    """

    kind: ClassVar[str] = ZONE
    zone: str
    zone_kind: str
    time_to_entry_s: float | None
    height_m: float
    face: str | None = None  # a keep-in zone: the face it is left by ("ceiling", "east wall")
    where: Callable[[], tuple[float, Any]] = field(repr=False, compare=False,
                                                    default=lambda: (0.0, None))

    @cached_property
    def _where(self) -> tuple[float, Any]:
        return self.where()

    @property
    def distance_m(self) -> float:
        return self._where[0]

    @property
    def relative(self):
        return self._where[1]


Details = PairDetails | ZoneDetails
"""What an alert says of its threat, one type per kind (its `kind`: alerts.threats)."""


@dataclass(frozen=True)
class Observation:
    """One threat at one scan: the level the prediction calls for, whether separation
    is lost now (inside the volume, or the zone entered), and details; holds: a level
    this scan keeps up if it is up (it cannot raise it), or 0."""

    level: int
    inside: bool
    details: Details
    holds: int = NONE


PairObservation = Observation  # the name it had when only pairs were observed


@dataclass(frozen=True)
class AlertEvent:
    """event: "alert" | "clear" | "track_lost" | "track_restored" | "zone_active" |
    "zone_inactive" (a zone with periods begins or ends applying; no drones).

    A zone alert names one drone and the zone (zone, zone_kind); a pair alert two drones.

    For alerts, change is "raised", "escalated", "downgraded" or "updated" (a warning's
    advice changed); for clears,
    reason is "resolved" or "track_lost" (the alert ends because a drone of the
    pair is no longer tracked).
    """

    event: str
    time_s: float
    drones: tuple[str, ...]
    level: str | None = None
    change: str | None = None
    reason: str | None = None
    details: Details | None = None
    zone: str | None = None  # a zone alert: the zone's name (drones: the one drone)
    zone_kind: str | None = None
    # A warning's resolution advice (daemon.scan_guidance): one mapping per drone of the
    # threat, as the events carry it; a change of advice while the warning stays up is an
    # alert with change "updated".
    advisories: tuple = ()

    @property
    def threat(self) -> Threat:
        """The threat an alert or a clear is about (alerts.threats)."""
        return Threat(self.drones, self.zone, self.zone_kind)


@dataclass
class _ThreatState:
    level: int
    history: deque
    last_seen_s: dict = field(default_factory=dict)


class AlertEngine:
    """One alert engine for every threat: state per Threat (alerts.threats)."""

    def __init__(self, config: AlertRules):
        self.config = config
        self._threats: dict[Threat, _ThreatState] = {}

    @property
    def idle(self) -> bool:
        """No alert up, and none on its way up (no threat with a scan that called for one)."""
        return not self._threats

    def active(self) -> dict[Threat, str]:
        """Threats with an alert up, and its level name."""
        return {k: LEVELS[s.level] for k, s in self._threats.items() if s.level > NONE}

    def update(self, now_s: float, observations: Mapping[Threat, Observation],
               unavailable: AbstractSet[Threat] = frozenset()) -> list[AlertEvent]:
        """Advance one scan. observations: every threat predicted this scan (one absent is
        taken as no conflict); unavailable: threats with a lost track. The events come in
        the threats' order (Threat.sort_key: every pair's, then every zone's)."""
        events = []
        for key in sorted(set(observations) | set(self._threats), key=Threat.sort_key):
            if key in unavailable:
                state = self._threats.pop(key, None)
                if state is not None and state.level > NONE:
                    events.append(_event("clear", now_s, key, LEVELS[state.level],
                                         reason="track_lost"))
                continue
            obs = observations.get(key)
            event = self._step(now_s, key, obs)
            if event is not None:
                events.append(event)
        return events

    def _step(self, now_s: float, key: Threat, obs: Observation | None) -> AlertEvent | None:
        cfg = self.config
        level = obs.level if obs is not None else NONE
        state = self._threats.get(key)
        if state is None:
            if level == NONE:
                return None
            state = self._threats[key] = _ThreatState(NONE, deque(maxlen=cfg.window_scans))
        state.history.append(level)
        for lv in range(CAUTION, level + 1):
            state.last_seen_s[lv] = now_s
        if obs is not None:
            for lv in range(level + 1, min(obs.holds, state.level) + 1):
                state.last_seen_s[lv] = now_s

        target = NONE
        for lv in (WARNING, CAUTION):
            if sum(h >= lv for h in state.history) >= cfg.raise_scans:
                target = lv
                break
        if obs is not None and obs.inside:
            target = WARNING
        if target > state.level and obs is not None:  # raised by what this scan saw
            change = "raised" if state.level == NONE else "escalated"
            state.level = target
            return _event("alert", now_s, key, LEVELS[target], change=change,
                          details=obs.details)

        if state.level == NONE:  # pending: keep the history while it has any call
            if not any(state.history):
                del self._threats[key]
            return None
        held = NONE
        for lv in range(state.level, NONE, -1):
            if now_s - state.last_seen_s.get(lv, -float("inf")) <= cfg.hold_s:
                held = lv
                break
        details = obs.details if obs is not None else None
        if held == NONE:
            del self._threats[key]
            return _event("clear", now_s, key, LEVELS[state.level], reason="resolved",
                          details=details)
        if held < state.level:
            state.level = held
            return _event("alert", now_s, key, LEVELS[held], change="downgraded",
                          details=details)
        return None


def _event(event: str, now_s: float, threat: Threat, level: str, **fields) -> AlertEvent:
    """An alert or a clear of the threat: its drones, and its zone where it has one."""
    return AlertEvent(event, now_s, threat.drones, level, zone=threat.zone,
                      zone_kind=threat.zone_kind, **fields)
