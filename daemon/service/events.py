"""Events as JSON objects (one per line) and as readable lines.

The JSON schema is the product's interface (docs/reference/events.md); replay
and the live service print the same objects. Floats are rounded to mm / ms so
that the same input always gives byte-identical output.
"""

from __future__ import annotations

import json
import math
from datetime import datetime, timezone

from alerts.engine import AlertEvent, PairDetails, ZoneDetails
from alerts.threats import PAIR, ZONE


def _r(x, digits=3):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return None
    return round(x, digits) + 0.0  # + 0.0 turns -0.0 into 0.0


def event_to_dict(event: AlertEvent) -> dict:
    out = {"event": event.event, "level": event.level, "drones": list(event.drones),
           "time_unix_s": _r(event.time_s)}
    if event.change is not None:
        out["change"] = event.change
    if event.reason is not None:
        out["reason"] = event.reason
    out.update(FIELDS[event.threat.kind](event))
    if event.advisories:
        out["advisories"] = [dict(a) for a in event.advisories]
    return out


def _pair_fields(event: AlertEvent) -> dict:
    """A pair's alert or clear: the separation now, the closest approach and where each
    drone sees the other (nulls without details; nothing for a track's event)."""
    d = event.details
    if isinstance(d, PairDetails):
        return dict(
            time_to_conflict_s=_r(d.time_to_conflict_s) if event.event == "alert" else None,
            horizontal_m=_r(d.horizontal_m),
            vertical_m=_r(d.vertical_m),
            cpa_horizontal_m=_r(d.cpa_horizontal_m),
            cpa_vertical_m=_r(d.cpa_vertical_m),
            t_cpa_s=_r(d.t_cpa_s),
            relative={
                name: {"bearing_deg": _r(r.bearing_deg, 1), "clock": r.clock,
                       "altitude_difference_m": _r(r.altitude_difference_m)}
                for name, r in d.relative.items()
            },
        )
    if event.event in ("alert", "clear"):
        return dict(time_to_conflict_s=None, horizontal_m=None, vertical_m=None,
                    cpa_horizontal_m=None, cpa_vertical_m=None)
    return {}


def _zone_fields(event: AlertEvent) -> dict:
    """A zone's alert or clear (or its beginning or ending to apply): the zone, the time
    to its entry, the distance to it and the drone's height now (nulls without details)."""
    d = event.details
    out = dict(zone=event.zone, zone_kind=event.zone_kind, time_to_entry_s=None,
               distance_m=None, height_m=None)
    if isinstance(d, ZoneDetails):
        out.update(time_to_entry_s=_r(d.time_to_entry_s) if event.event == "alert" else None,
                   distance_m=_r(d.distance_m), height_m=_r(d.height_m))
    return out


FIELDS = {PAIR: _pair_fields, ZONE: _zone_fields}  # each kind of threat's (alerts.threats)


def to_json(obj: dict) -> str:
    return json.dumps(obj, separators=(", ", ": "), allow_nan=False)


def _clock(time_s: float) -> str:
    return datetime.fromtimestamp(time_s, tz=timezone.utc).strftime("%H:%M:%S.%f")[:-3] + "Z"


def event_to_text(event: AlertEvent) -> str:
    """One readable line, e.g.
    01:28:43.250Z  WARNING  raised   drone1 / drone2  conflict in 10.1 s, now 62.3 m / 0.1 m, ..."""
    who = " / ".join(event.drones)
    head = f"{_clock(event.time_s)}  "
    if event.event in ("track_lost", "track_restored"):
        return head + f"{event.event.upper().replace('_', ' '):<19} {who}"
    if event.event in ("zone_active", "zone_inactive"):
        now = "applies from now" if event.event == "zone_active" else \
            "does not apply now (outside its periods)"
        return head + f"{event.event.upper().replace('_', ' '):<19} {event.zone_kind} " \
            f"{event.zone!r} {now}"
    if event.event == "alert":
        tag = f"{(event.level or '').upper():<8} {event.change:<10}"
    else:
        tag = f"{'CLEAR':<8} {event.reason:<10}"
    return head + f"{tag} {who}" + WORDS[event.threat.kind](event)


def _pair_words(event: AlertEvent) -> str:
    d = event.details
    if not isinstance(d, PairDetails):
        return ""
    line = ""
    if event.event == "alert" and d.time_to_conflict_s is not None:
        line += (" separation lost" if d.time_to_conflict_s == 0
                 else f"  conflict in {d.time_to_conflict_s:.1f} s")
    return line + (f", now {d.horizontal_m:.1f} m horizontal / {d.vertical_m:.1f} m vertical"
                   f", closest {d.cpa_horizontal_m:.1f} m / {d.cpa_vertical_m:.1f} m"
                   f" in {d.t_cpa_s:.1f} s")


def _zone_words(event: AlertEvent) -> str:
    d = event.details
    line = f"  {event.zone_kind} {event.zone!r}"
    if isinstance(d, ZoneDetails):
        if event.event == "alert" and d.time_to_entry_s is not None:
            line += (" reached" if d.time_to_entry_s == 0
                     else f"  {'exit' if d.zone_kind == 'keep-in' else 'entry'} in "
                     f"{d.time_to_entry_s:.1f} s")
        line += f", now {d.distance_m:.1f} m away at {d.height_m:.1f} m height"
    return line


WORDS = {PAIR: _pair_words, ZONE: _zone_words}


def summary_dict(messages: int, positions: int, rejected: dict, ignored: dict, alerts: int,
                 active: dict) -> dict:
    return {
        "event": "summary",
        "messages": messages,
        "positions": positions,
        "rejected": dict(sorted(rejected.items())),
        "ignored": dict(sorted(ignored.items())),
        "alerts": alerts,
        "active_at_end": [{"drones": list(k), "level": v} for k, v in sorted(active.items())],
    }
