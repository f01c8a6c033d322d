"""What each operator is told, in their own ground station.

Pure: from each scan's events and active alerts, decide which messages go to
which drone's link, worded for that drone's operator, e.g.
`CONFLICT bravo 4s 12m 2 o'clock 2m above`. Repeats every `repeat_s` while an
alert is up, a clear naming the other drone when it ends, at most `max_per_s`
messages per link per second (level changes first). The daemon only informs:
nothing here commands a drone.
"""

from __future__ import annotations

import dataclasses
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

from alerts import levels
from alerts.engine import AlertEvent, Details, PairDetails, ZoneDetails
from alerts.threats import ZONE, Threat


class NoticeRules(Protocol):
    """What the notifier is told (daemon.config.OutputConfig is one): repeat an active
    alert every repeat_s (s), at most max_per_s messages per link per second."""

    repeat_s: float
    max_per_s: int

# How urgent a notice is, in words (alerts.levels); the output edge (daemon.mav.outbound)
# maps them to MAVLink's MAV_SEVERITY.
SEVERITY = {level.name: level.severity for level in levels.TABLE}
PREFIX = {level.name: level.prefix for level in levels.TABLE}
RANK = {level.name: level.rank for level in levels.TABLE}


@dataclass(frozen=True)
class Notice:
    """One message for one drone's operator, about another drone.

    kind: "alert", "repeat", "clear", "advise" (a warning's advice, daemon.guidance),
    "track_lost" or "track_restored"; level
    the alert's level; severity "critical" or "warning" (alerts.operator.SEVERITY);
    details the pair's at that scan (None without a pair).
    """

    drone: str
    other: str
    kind: str
    level: str
    text: str
    severity: str
    details: Details | None


class ThreatView(Protocol):
    """A threat as a scan shows it (daemon.scan.PairView, daemon.scan_zones.ZoneView)."""

    @property
    def threat(self) -> Threat: ...

    @property
    def level(self) -> str: ...

    @property
    def details(self) -> Details: ...


def alerts_up(views: Sequence[ThreatView]) -> dict[Threat, tuple[str, Details]]:
    """Each threat of a scan's views with an alert up: its level and its details now, as
    OperatorNotifier.notices takes them."""
    return {v.threat: (v.level, v.details) for v in views if v.level in RANK}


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


ZONE_PREFIX = {"obstacle": "OBSTACLE", "restricted": "ZONE", "keep-in": "KEEP-IN",
               "low": "LOW"}
TEXT_LIMIT = 50  # characters of one STATUSTEXT


def zone_alert_text(details: ZoneDetails, safe_height_m: float | None = None) -> str:
    """`OBSTACLE fuselage 4s 6m 2 o'clock`, `ZONE paint bay 5s`, `KEEP-IN hangar ceiling 3s`,
    `LOW 1.2m in 3s` (below the safe height in 3 s): within one STATUSTEXT, the zone's
    name shortened where it must be."""
    ttc = details.time_to_entry_s
    when = "NOW" if ttc is not None and ttc <= 0 else f"{ttc:.0f}s" if ttc is not None else ""
    kind = details.zone_kind
    if kind == "low":
        floor = f"{safe_height_m:.1f}m" if safe_height_m is not None else "safe height"
        return f"LOW {floor} NOW" if when == "NOW" else f"LOW {floor} in {when}".strip()
    tail = [when]
    if kind == "obstacle":
        tail.append(f"{details.distance_m:.0f}m")
        rel = details.relative
        if rel is not None and details.distance_m > 0:
            tail.append(_direction(rel))
    if kind == "keep-in" and details.face:
        tail.insert(0, details.face)  # KEEP-IN hangar ceiling 3s
    rest = " ".join(p for p in tail if p)
    room = TEXT_LIMIT - len(ZONE_PREFIX[kind]) - len(rest) - 2
    name = details.zone if len(details.zone) <= room else details.zone[:max(room - 1, 1)] + "~"
    return " ".join(p for p in (ZONE_PREFIX[kind], name, rest) if p)


def advice_text(advisory: Mapping) -> str:
    """A drone's advice (an advisory as the events carry it: daemon.scan_guidance), e.g.
    `ADVISE CLIMB TO 9m`, `ADVISE TURN 090`, `ADVISE CONTINUE`; where nothing resolves,
    `NO RESOLUTION, BEST SLOW TO 1.0m/s` (the manoeuvre keeping the most separation).
    Heights are above the drone's home, the altitude its operator's ground station shows
    (height_above_home_m; height_m, above the site origin, in advisories without it)."""
    if advisory["action"] == "none":
        best = advisory.get("fallback")
        return "NO RESOLUTION" + (f", BEST {_manoeuvre(best)}" if best else "")
    return "ADVISE " + _manoeuvre(advisory)


def _manoeuvre(a: Mapping) -> str:
    action = a["action"]
    if action in ("climb", "descend"):
        above = a.get("height_above_home_m")
        return f"{action.upper()} TO {a['height_m'] if above is None else above:.0f}m"
    if action == "turn":
        return f"TURN {round(a['course_deg']) % 360:03d}"
    if action == "slow":
        return f"SLOW TO {a['speed_mps']:.1f}m/s"
    return action.upper()


BAND_WORDS = (("course_deg", "course", "°"), ("speed_mps", "speed", " m/s"),
              ("vertical_speed_mps", "climb", " m/s"), ("height_m", "height", " m"))


def bands_text(advisory: Mapping) -> str:
    """An advisory's conflict-free bands in words, e.g. `course 090-180°; height 9-15 m`
    (the dashboard's and the report's)."""
    out = []
    bands = advisory.get("bands") or {}
    for key, word, unit in BAND_WORDS:
        if key not in bands:
            continue
        free = [(lo, hi) for lo, hi, verdict in bands[key] if verdict == "free"]
        ranges = ", ".join(f"{lo:03.0f}-{hi:03.0f}" if key == "course_deg" else
                           f"{lo:g}-{hi:g}" for lo, hi in free)
        out.append(f"{word} {ranges}{unit}" if free else f"{word} none")
    return "; ".join(out)


def zone_clear_text(zone: str, kind: str | None, reason: str) -> str:
    what = "LOW" if kind == "low" else zone[:TEXT_LIMIT - 22]
    if reason == "track_lost":
        return f"CLEAR {what}: no longer tracked"
    return f"CLEAR {what}"


class OperatorNotifier:
    """Turns scans into Notices, with repeats and a per-link rate limit."""

    def __init__(self, config: NoticeRules, names: Sequence[str] = (),
                 safe_height_m: float | None = None, labels: Mapping[str, str] | None = None):
        """safe_height_m: the site's, for LOW notices (None: not set); labels: each zone's
        name as operators read it (parts of one zone share one: their group, in its
        shortest unambiguous form), default the zone's own."""
        self.config = config
        self.names = list(names)
        self.safe_height_m = safe_height_m
        self.labels = labels if labels is not None else {}  # read at each notice: kept current
        self._last_sent: dict[tuple[str, str], float] = {}
        self._sent_times: dict[str, deque] = {}
        self._parts: dict[tuple[str, str], dict[str, int]] = {}  # (drone, label): part levels
        self.dropped = 0

    def _label(self, zone: str) -> str:
        return self.labels.get(zone, zone)

    def _zone_notice(self, ev: AlertEvent) -> Notice | None:
        """The notice of a zone's alert or clear, for its label: one alert however many of
        its parts are up (the first, or one more urgent), one clear when the last clears."""
        me, zone = ev.drones[0], ev.zone or ""
        label = self._label(zone)
        parts = self._parts.setdefault((me, label), {})
        was = max(parts.values(), default=0)
        if ev.event == "alert":
            parts[zone] = RANK[ev.level or "caution"]
        else:
            parts.pop(zone, None)
        now = max(parts.values(), default=0)
        if not parts:
            del self._parts[(me, label)]
        if (ev.event == "alert" and now <= was) or (ev.event == "clear" and parts):
            return None  # another part of it is up: told already
        details = ev.details if isinstance(ev.details, ZoneDetails) else None
        if details is not None and label != zone:
            details = dataclasses.replace(details, zone=label)
        if ev.event == "alert" and details is not None:
            text = zone_alert_text(details, self.safe_height_m)
        else:
            text = zone_clear_text(label, ev.zone_kind, ev.reason or "resolved")
        level = ev.level or "caution"
        if ev.event == "alert":
            return Notice(me, label, "alert", level, text, SEVERITY[level], details)
        return Notice(me, label, "clear", level, text, "warning", details)

    def notices(self, now_s: float, events: tuple[AlertEvent, ...],
                active: Mapping[Threat, tuple[str, Details]]) -> list[Notice]:
        """events: this scan's; active: every threat with an alert still up after the
        scan -> (level, its details now) (daemon.scan.ScanResult.alerts_up)."""
        urgent: list[Notice] = []
        changed: set[tuple[str, str, str]] = set()  # (kind, operator, what about)
        for ev in events:
            if ev.event in ("track_lost", "track_restored"):
                urgent += self._track_notices(ev)
            elif ev.event in ("alert", "clear") and ev.drones:
                threat = ev.threat
                changed.update((threat.kind, me, other) for me, other in self._told(threat))
                urgent += self._advised(ev, self._event_notices(ev))
        repeats, repeated = [], set()
        for threat, (level, details) in sorted(active.items(), key=lambda kv: (
                -RANK.get(kv[1][0], 0), kv[0].key)):
            for me, other in self._told(threat):
                said = (threat.kind, me, other)
                if said in changed or said in repeated:
                    continue  # its change told this scan, or another part of the zone's
                repeated.add(said)
                if now_s - self._last_sent.get((me, other), -1e18) >= self.config.repeat_s:
                    repeats.append(self._repeat(threat, me, other, level, details))
        out = []
        for notice in urgent + repeats:
            if self._allow(notice.drone, now_s):
                out.append(notice)
                if notice.kind in ("alert", "repeat"):
                    self._last_sent[(notice.drone, notice.other)] = now_s
                elif notice.kind != "advise":
                    self._last_sent.pop((notice.drone, notice.other), None)
            else:
                self.dropped += 1
        return out

    # What each kind of threat tells whom: the one place that asks a threat's kind.

    def _told(self, threat: Threat) -> list[tuple[str, str]]:
        """(operator, what they are told about) of a threat: a pair's two operators, each
        of the other drone; a zone's drone's operator, of the zone's label."""
        if threat.kind == ZONE:
            return [(threat.drones[0], self._label(threat.zone or ""))]
        a, b = threat.drones
        return [(a, b), (b, a)]

    def _event_notices(self, ev: AlertEvent) -> list[Notice]:
        """The notices of an alert or a clear."""
        if ev.threat.kind == ZONE:
            notice = self._zone_notice(ev)
            return [] if notice is None else [notice]
        if len(ev.drones) != 2:
            return []
        told = self._told(ev.threat)
        if ev.reason == "track_lost":  # told by the track_lost notice of this scan
            for said in told:
                self._last_sent.pop(said, None)
            return []
        return [self._notice(ev, me, other) for me, other in told]

    @staticmethod
    def _advised(ev: AlertEvent, notices: list[Notice]) -> list[Notice]:
        """An alert's notices with each operator's own advice (ev.advisories): appended
        where it fits the one STATUSTEXT, else a notice of its own after it; of an
        advice updated while the warning stays up, the advice alone."""
        if not ev.advisories:
            return notices
        advice = {a["drone"]: advice_text(a) for a in ev.advisories}
        out = []
        for n in notices:
            text = advice.get(n.drone)
            if text is None:
                out += [] if ev.change == "updated" else [n]
            elif ev.change == "updated":
                out.append(dataclasses.replace(n, kind="advise", text=text))
            elif len(n.text) + 1 + len(text) <= TEXT_LIMIT:
                out.append(dataclasses.replace(n, text=f"{n.text} {text}"))
            else:
                out += [n, dataclasses.replace(n, kind="advise", text=text)]
        return out

    def _repeat(self, threat: Threat, me: str, other: str, level: str,
                details: Details) -> Notice:
        """An alert still up, told again to one operator."""
        if isinstance(details, ZoneDetails):
            shown = dataclasses.replace(details, zone=other) if other != threat.zone \
                else details
            return Notice(me, other, "repeat", level,
                          zone_alert_text(shown, self.safe_height_m), SEVERITY[level], shown)
        return Notice(me, other, "repeat", level, alert_text(level, other, details, me),
                      SEVERITY[level], details)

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
            assert isinstance(ev.details, PairDetails), "an alert carries its pair's details"
            return Notice(me, other, "alert", level, alert_text(level, other, ev.details, me),
                          SEVERITY[level], ev.details)
        pair = ev.details if isinstance(ev.details, PairDetails) else None
        return Notice(me, other, "clear", level,
                      clear_text(other, pair, me, ev.reason or "resolved"), "warning", pair)

    def _allow(self, drone: str, now_s: float) -> bool:
        window = self._sent_times.setdefault(drone, deque())
        while window and now_s - window[0] >= 1.0:
            window.popleft()
        if len(window) >= self.config.max_per_s:
            return False
        window.append(now_s)
        return True
