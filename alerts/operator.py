"""What each operator is told, in their own ground station.

Pure: from each scan's events and active alerts, decide which messages go to
which drone's link, worded for that drone's operator, e.g.
`CONFLICT bravo 4s 12m 2 o'clock 2m above`. Repeats every `repeat_s` while an
alert is up, a clear naming the other drone when it ends, at most `max_per_s`
messages per link per second (level changes first). The daemon only informs:
nothing here commands a drone.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

from alerts import levels
from alerts.engine import AlertEvent, PairDetails


class NoticeRules(Protocol):
    """What the notifier is told (daemon.config.OutputConfig is one): repeat an active
    alert every repeat_s (s), at most max_per_s messages per link per second."""

    repeat_s: float
    max_per_s: int

# How urgent a notice is, in words (alerts.levels); the output edge (daemon.mav.outbound)
# maps them to MAVLink's MAV_SEVERITY.
SEVERITY = {level.name: level.severity for level in levels.TABLE}
PREFIX = {level.name: level.prefix for level in levels.TABLE}


@dataclass(frozen=True)
class Notice:
    """One message for one drone's operator, about another drone.

    kind: "alert", "repeat", "clear", "track_lost" or "track_restored"; level
    the alert's level; severity "critical" or "warning" (alerts.operator.SEVERITY);
    details the pair's at that scan (None without a pair).
    """

    drone: str
    other: str
    kind: str
    level: str
    text: str
    severity: str
    details: PairDetails | None


def _direction(rel) -> str:
    if rel.clock is not None:
        return f"{rel.clock} o'clock"
    return f"brg {round(rel.bearing_deg) % 360:03d}"


def _altitude(rel) -> str:
    dz = rel.altitude_difference_m
    if abs(dz) < 0.5:
        return "level"
    return f"{abs(dz):.0f}m {'above' if dz > 0 else 'below'}"


def alert_text(level: str, other: str, details: PairDetails, me: str) -> str:
    """`CONFLICT bravo 4s 12m 2 o'clock 2m above`: other drone, time to conflict
    ("NOW" when separation is lost), distance now, where to look, height."""
    rel = details.relative[me]
    ttc = details.time_to_conflict_s
    when = "NOW" if ttc is not None and ttc <= 0 else f"{ttc:.0f}s" if ttc is not None else ""
    parts = [PREFIX[level], other, when, f"{rel.distance_m:.0f}m", _direction(rel),
             _altitude(rel)]
    return " ".join(p for p in parts if p)


def clear_text(other: str, details: PairDetails | None, me: str, reason: str) -> str:
    if reason == "track_lost" or details is None:
        return f"CLEAR {other}: no longer tracked"
    return f"CLEAR {other} {details.relative[me].distance_m:.0f}m apart"


class OperatorNotifier:
    """Turns scans into Notices, with repeats and a per-link rate limit."""

    def __init__(self, config: NoticeRules, names: Sequence[str] = ()):
        self.config = config
        self.names = list(names)
        self._last_sent: dict[tuple[str, str], float] = {}
        self._sent_times: dict[str, deque] = {}
        self.dropped = 0

    def notices(self, now_s: float, events: tuple[AlertEvent, ...],
                active: dict[tuple[str, str], tuple[str, PairDetails]]) -> list[Notice]:
        """events: this scan's; active: pair -> (level, current details) of every
        alert still up after the scan."""
        urgent, repeats = [], []
        changed = set()
        for ev in events:
            if ev.event in ("track_lost", "track_restored"):
                urgent += self._track_notices(ev)
                continue
            if ev.event not in ("alert", "clear") or len(ev.drones) != 2:
                continue
            changed.add(ev.drones)
            if ev.reason == "track_lost":  # told by the track_lost notice of this scan
                for me, other in (ev.drones, ev.drones[::-1]):
                    self._last_sent.pop((me, other), None)
                continue
            for me, other in (ev.drones, ev.drones[::-1]):
                urgent.append(self._notice(ev, me, other))
        for pair, (level, details) in sorted(active.items()):
            if pair in changed:
                continue
            for me, other in (pair, pair[::-1]):
                if now_s - self._last_sent.get((me, other), -1e18) >= self.config.repeat_s:
                    text = alert_text(level, other, details, me)
                    repeats.append(Notice(me, other, "repeat", level, text, SEVERITY[level],
                                          details))
        out = []
        for notice in urgent + repeats:
            if self._allow(notice.drone, now_s):
                out.append(notice)
                if notice.kind in ("alert", "repeat"):
                    self._last_sent[(notice.drone, notice.other)] = now_s
                else:
                    self._last_sent.pop((notice.drone, notice.other), None)
            else:
                self.dropped += 1
        return out

    def _track_notices(self, ev: AlertEvent) -> list[Notice]:
        """Every other operator hears that a drone is no longer (or again) watched:
        while it is lost, nothing protects them from it."""
        (lost,) = ev.drones
        text = (f"STCA: {lost} not tracked, no alerts for it" if ev.event == "track_lost"
                else f"STCA: {lost} tracked again")
        return [Notice(me, lost, ev.event, "caution", text, "warning", None)
                for me in self.names if me != lost]

    def _notice(self, ev: AlertEvent, me: str, other: str) -> Notice:
        level = ev.level or "caution"  # every alert and clear of a pair names its level
        if ev.event == "alert":
            assert ev.details is not None, "an alert carries its pair's details (AlertEngine)"
            return Notice(me, other, "alert", level, alert_text(level, other, ev.details, me),
                          SEVERITY[level], ev.details)
        return Notice(me, other, "clear", level,
                      clear_text(other, ev.details, me, ev.reason or "resolved"),
                      "warning", ev.details)

    def _allow(self, drone: str, now_s: float) -> bool:
        window = self._sent_times.setdefault(drone, deque())
        while window and now_s - window[0] >= 1.0:
            window.popleft()
        if len(window) >= self.config.max_per_s:
            return False
        window.append(now_s)
        return True
