"""When a zone applies: ED-318 `limitedApplicability` and ED-269 `applicability`, read once
into plain numbers, and asked at any unix time (the tlog's clock in replay, the wall clock
live).

A zone's periods are a tuple of Period; none (None) means always. A period applies between
its start and end (unix s; None: open that way) and, where it has a schedule, only on the
days and hours one of its daily periods gives. A daily time carries its own zone ("Z",
"+01:00"; none: UTC): its day and hours are that zone's. A daily period bounded by a
daylight event (sunrise, sunset, civil twilight) is taken as the whole day: a zone is
rather active too long than not at all. ED-269's `permanent: "YES"` applies always.
"""

from __future__ import annotations

import re
from datetime import datetime, timezone
from typing import NamedTuple

DAYS = ("MON", "TUE", "WED", "THU", "FRI", "SAT", "SUN")
DAY_S = 86_400.0


class BadPeriod(ValueError):
    """A period that cannot be read; the message says which field."""


class Daily(NamedTuple):
    """Days (0 Monday .. 6 Sunday; all seven for ANY), hours from start_s to end_s of the
    day (s since midnight; end_s < start_s: past midnight), in a zone offset_s east of UTC."""

    days: frozenset
    start_s: float
    end_s: float
    offset_s: float


class Period(NamedTuple):
    start_unix_s: float | None
    end_unix_s: float | None
    daily: tuple  # Daily, ...; empty: all day, every day


def applies(periods, unix_s: float) -> bool:
    """Whether a zone with these periods (None: always) applies at unix_s."""
    if periods is None:
        return True
    return any(_period_applies(p, unix_s) for p in periods)


def _period_applies(p: Period, t: float) -> bool:
    if p.start_unix_s is not None and t < p.start_unix_s:
        return False
    if p.end_unix_s is not None and t > p.end_unix_s:
        return False
    return not p.daily or any(_daily_applies(d, t) for d in p.daily)


def _daily_applies(d: Daily, t: float) -> bool:
    local = t + d.offset_s
    second = local % DAY_S
    day = (int(local // DAY_S) + 3) % 7  # 1970-01-01 was a Thursday (3)
    if d.start_s <= d.end_s:
        return day in d.days and d.start_s <= second <= d.end_s
    # Past midnight: from start_s on its day, or up to end_s on the day after.
    return (day in d.days and second >= d.start_s) or \
        ((day - 1) % 7 in d.days and second <= d.end_s)


# --- reading ---------------------------------------------------------------------------------


def from_ed318(value) -> tuple | None:
    """ED-318 limitedApplicability (a list of TimePeriod) as periods; None: always."""
    if value in (None, []):
        return None
    if not isinstance(value, list):
        raise BadPeriod("limitedApplicability must be a list of time periods")
    return tuple(_period(p, "limitedApplicability", ("schedule",)) for p in value)


def from_ed269(value) -> tuple | None:
    """ED-269 applicability (a list of ApplicableTimePeriod) as periods; None: always (none
    given, or one of them permanent)."""
    if value in (None, []):
        return None
    if not isinstance(value, list):
        raise BadPeriod("applicability must be a list of time periods")
    if any(isinstance(p, dict) and str(p.get("permanent", "")).upper() == "YES"
           for p in value):
        return None
    return tuple(_period(p, "applicability", ("schedule", "dailyPeriod")) for p in value)


def _period(p, where: str, schedule_keys) -> Period:
    if not isinstance(p, dict):
        raise BadPeriod(f"{where}: a time period must be an object")
    start = _instant(p.get("startDateTime"), f"{where} startDateTime")
    end = _instant(p.get("endDateTime"), f"{where} endDateTime")
    daily = []
    for key in schedule_keys:
        for d in p.get(key) or []:
            entry = _daily(d, f"{where} {key}")
            if entry is not None:
                daily.append(entry)
    return Period(start, end, tuple(daily))


def _instant(value, where: str) -> float | None:
    if value in (None, ""):
        return None
    if not isinstance(value, str):
        raise BadPeriod(f"{where} = {value!r}: must be an ISO 8601 date and time")
    text = value.strip()
    if text.endswith(("Z", "z")):
        text = text[:-1] + "+00:00"
    try:
        moment = datetime.fromisoformat(text)
    except ValueError as exc:
        raise BadPeriod(f"{where} = {value!r}: must be an ISO 8601 date and time") from exc
    if moment.tzinfo is None:
        moment = moment.replace(tzinfo=timezone.utc)
    return moment.timestamp()


_TIME = re.compile(r"^(\d{1,2}):(\d{2})(?::(\d{2})(?:\.\d+)?)?\s*(Z|[+-]\d{2}:?\d{2})?$",
                   re.IGNORECASE)


def _time_of_day(value, where: str) -> tuple[float, float]:
    """("08:00:00Z", "10:00+01:00", ...) -> (s since midnight, the zone's offset s)."""
    m = _TIME.match(value.strip()) if isinstance(value, str) else None
    if m is None:
        raise BadPeriod(f"{where} = {value!r}: must be a time of day, hh:mm[:ss][Z|+hh:mm]")
    hours, minutes, seconds, zone = int(m[1]), int(m[2]), int(m[3] or 0), m[4]
    offset = 0.0
    if zone and zone.upper() != "Z":
        sign = -1 if zone[0] == "-" else 1
        digits = zone[1:].replace(":", "")
        offset = sign * (int(digits[:2]) * 3600 + int(digits[2:]) * 60)
    return min(hours * 3600 + minutes * 60 + seconds, DAY_S), offset


def _daily(d, where: str) -> Daily | None:
    """One daily period; None for an empty one (ED-269 files give `day: []` with null times
    beside a permanent YES)."""
    if not isinstance(d, dict):
        raise BadPeriod(f"{where}: a daily period must be an object")
    days = d.get("day") or []
    if not isinstance(days, list) or not all(isinstance(x, str) for x in days):
        raise BadPeriod(f"{where} day = {days!r}: must be a list of MON..SUN or ANY")
    names = {x.upper() for x in days}
    unknown = names - set(DAYS) - {"ANY"}
    if unknown:
        raise BadPeriod(f"{where} day: {sorted(unknown)[0]!r} is not MON..SUN or ANY")
    if not names and d.get("startTime") is None and d.get("endTime") is None:
        return None
    which = frozenset(range(7)) if "ANY" in names or not names else frozenset(
        DAYS.index(x) for x in names)
    if d.get("startEvent") or d.get("endEvent"):  # sunrise, sunset: the whole day
        return Daily(which, 0.0, DAY_S, 0.0)
    start, offset = (0.0, 0.0) if d.get("startTime") is None else _time_of_day(
        d["startTime"], f"{where} startTime")
    end, end_offset = (DAY_S, offset) if d.get("endTime") is None else _time_of_day(
        d["endTime"], f"{where} endTime")
    if end_offset != offset:
        end = (end - end_offset + offset) % DAY_S
    if end == 0.0 and start > 0.0:
        end = DAY_S  # "24:00" written as "00:00"
    return Daily(which, start, end, offset)
