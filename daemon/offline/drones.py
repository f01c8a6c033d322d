"""Which drone of which tlog is which, before a replay: names, sysids, time shifts.

A drone is given as NAME=FILE (or FILE, named after its stem). A `[[drones]]` entry of the
configuration with that name selects its autopilot's sysid (and compid) in the file, so
one file may be given under several names. Without one, a file in which several vehicles'
autopilots heartbeat and send positions (MIN_BEATS and MIN_POSITIONS at least: one stray
frame is not a vehicle) becomes one drone per vehicle, named NAME-SYSID
(a swarm log, a router's log, one ground station flying two drones). A drone whose file
has one vehicle listens as a live link would (daemon.mav.source); where that would never
lock (heartbeats at another pace than a 1 Hz autopilot's: a SITL at another speed-up, a
slow simulation), the file's own record is the evidence and the drone takes its vehicle
from the start. Two names for the same vehicle of the same file are refused.

Time: a drone may be shifted (--shift NAME=SECONDS), and --align first-fix shifts each
later file so that its first fix comes when the first file's does.
"""

from __future__ import annotations

import logging
import os
from collections import Counter
from dataclasses import dataclass, replace
from datetime import datetime, timezone

import numpy as np

from daemon.mav import source, tlog
from daemon.mav.dialect import mavlink
from daemon.tracking.origin import EARTH_M_PER_DEG, NULL_ISLAND_M

log = logging.getLogger("uav_stca.replay")

ALIGNS = ("first-fix",)


class TlogError(ValueError):
    """A file that cannot be replayed; the message is one line for the user."""


@dataclass(frozen=True)
class DroneLog:
    """One drone of a replay: its name, its tlog, its autopilot's ids in it (None: the
    first autopilot heard), and a shift of its tlog's clock (s)."""

    name: str
    path: str
    sysid: int | None = None
    compid: int | None = None
    shift_s: float = 0.0


def parse_drone_args(items: list[str]) -> list[DroneLog]:
    """NAME=FILE or FILE (named after the file's stem) -> DroneLog list."""
    drones = []
    for item in items:
        name, sep, path = item.partition("=")
        if not sep:
            path, name = item, os.path.splitext(os.path.basename(item))[0]
        if not name or not path:
            raise TlogError(f"{item!r}: expected NAME=FILE.tlog or FILE.tlog")
        drones.append(DroneLog(name, path))
    _unique_names(drones)
    return drones


def _unique_names(drones: list[DroneLog]):
    names = [d.name for d in drones]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise TlogError(f"drone name {dup[0]!r} given twice; name them: NAME=FILE.tlog (one "
                        "file may be given under two names when a [[drones]] entry of --config "
                        "gives each its sysid)")


def with_configured_ids(drones: list[DroneLog], configured) -> list[DroneLog]:
    """Each drone with the sysid and compid of the `[[drones]]` entry of its name."""
    by_name = {d.name: d for d in configured}
    out = []
    for d in drones:
        entry = by_name.get(d.name)
        if entry is not None and entry.sysid is not None:
            d = replace(d, sysid=entry.sysid, compid=entry.compid)
        out.append(d)
    return out


def resolve(drones: list[DroneLog], indexes: dict[str, tlog.Index], counts: Counter
            ) -> list[DroneLog]:
    """The drones of the replay: a file of several vehicles given once without ids split
    into one drone per vehicle; a drone a live link would never lock given its vehicle;
    TlogError for two names of one vehicle of one file."""
    out: list[DroneLog] = []
    by_path: dict[str, list[DroneLog]] = {}
    for d in drones:
        by_path.setdefault(d.path, []).append(d)
    for d in drones:
        group = by_path[d.path]
        ix = indexes[d.path]
        vehicles = source.tlog_vehicles(ix, Counter())
        if d.sysid is None and len(group) == 1 and len(flying(vehicles)) >= 2:
            split = [DroneLog(f"{d.name}-{v.sysid}", d.path, v.sysid, v.compid, d.shift_s)
                     for v in flying(vehicles)]
            log.info("%s: %d vehicles in %s: %s", d.name, len(split), d.path,
                     ", ".join(f"{s.name} (sysid {s.sysid} compid {s.compid})" for s in split))
            out += split
            continue
        if d.sysid is None and source.live_lock(ix, Counter()) is None:
            main = _main_vehicle(vehicles, ix)
            if main is not None:
                log.info("%s: its autopilot's heartbeats never came 0.5-3 s apart in %s; "
                         "listening to sysid %d compid %d, the vehicle the file holds",
                         d.name, d.path, *main)
                d = replace(d, sysid=main[0], compid=main[1])
        out.append(d)
    _unique_names(out)
    _one_name_per_vehicle(out, indexes)
    return out


MIN_BEATS, MIN_POSITIONS = 3, 10  # a vehicle of a file; fewer is a stray or a forgery


def flying(vehicles: list[source.TlogVehicle]) -> list[source.TlogVehicle]:
    """The vehicles that flew in the file (heartbeats and positions, MIN_BEATS and
    MIN_POSITIONS at least), one per sysid (its compid with the most positions)."""
    best: dict[int, source.TlogVehicle] = {}
    for v in vehicles:
        if v.beats < MIN_BEATS or v.positions < MIN_POSITIONS:
            continue
        if v.sysid not in best or v.positions > best[v.sysid].positions:
            best[v.sysid] = v
    return sorted(best.values(), key=lambda v: v.first_row)


def _main_vehicle(vehicles, ix) -> tuple[int, int] | None:
    """The vehicle a file is about: the one that sent the most positions of those that
    heartbeat; without heartbeats, the one sender of positions (None if several)."""
    flown = flying(vehicles)
    if flown:
        v = max(flown, key=lambda v: v.positions)
        return v.sysid, v.compid
    gpi = ix.msgid == mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
    senders = {(int(s), int(c)) for s, c in zip(ix.sysid[gpi], ix.compid[gpi])}
    return senders.pop() if len(senders) == 1 else None


def _one_name_per_vehicle(drones: list[DroneLog], indexes):
    """TlogError when two drones are the same vehicle (or the same unlocked link) of the
    same file."""
    seen: list[tuple[str, tuple | None, str]] = []
    for d in drones:
        vehicle = (d.sysid, d.compid) if d.sysid is not None else source.live_lock(
            indexes[d.path], Counter())
        path = os.path.realpath(d.path)
        for other_path, other, name in seen:
            same = other_path == path and (other == vehicle or (
                other is not None and vehicle is not None and other[0] == vehicle[0]
                and None in (other[1], vehicle[1])))
            if same:
                what = (f"the same vehicle (sysid {vehicle[0]} compid {vehicle[1]})"
                        if vehicle else "the same link")
                raise TlogError(f"{name} and {d.name} are {what} of {d.path}; give each "
                                "its own sysid in a [[drones]] entry of --config")
        seen.append((path, vehicle, d.name))


def time_ranges(indexes: dict[str, tlog.Index]) -> dict[str, tuple[float, float]]:
    """Each file's first and last record time (unix s); files with no record left out."""
    return {p: (float(ix.time_s[0]), float(ix.time_s[-1])) for p, ix in indexes.items()
            if len(ix)}


def overlap(ranges: list[tuple[float, float]]) -> bool:
    """Whether the time ranges have a time in common."""
    return not ranges or max(a for a, _ in ranges) <= min(b for _, b in ranges)


def describe_ranges(drones: list[DroneLog], ranges: dict[str, tuple[float, float]]) -> str:
    """'a.tlog 2026-12-01 10:00:00-10:20:00 UTC, ...' for a message."""
    def stamp(t: float, date: bool) -> str:
        return datetime.fromtimestamp(t, tz=timezone.utc).strftime(
            "%Y-%m-%d %H:%M:%S" if date else "%H:%M:%S")

    seen, parts = set(), []
    for d in drones:
        if d.path in ranges and d.path not in seen:
            seen.add(d.path)
            a, b = (t + d.shift_s for t in ranges[d.path])
            parts.append(f"{os.path.basename(d.path)} {stamp(a, True)} to "
                         f"{stamp(b, int(a // 86400) != int(b // 86400))} UTC")
    return ", ".join(parts)


def first_fix_s(ix: tlog.Index, sysid: int | None, compid: int | None) -> float | None:
    """The time of the file's first GLOBAL_POSITION_INT with a position (not near 0/0)
    from the drone's autopilot (any sender where it is not known)."""
    rows = ix.msgid == mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
    if sysid is not None:
        rows &= ix.sysid == sysid
        if compid is not None:
            rows &= ix.compid == compid
    fields, good = tlog.decode(ix, np.flatnonzero(rows), mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
                               Counter())
    away = np.hypot(fields["lat"] * 1e-7, fields["lon"] * 1e-7) * EARTH_M_PER_DEG
    fixed = good[away >= NULL_ISLAND_M]
    return float(ix.time_s[fixed[0]]) if len(fixed) else None


def aligned(drones: list[DroneLog], indexes, how: str | None,
            shifts: dict[str, float]) -> list[DroneLog]:
    """The drones with their shifts: --align first-fix (each later file shifted so that its
    first fix comes at the first file's), then each --shift NAME=SECONDS on top."""
    unknown = sorted(set(shifts) - {d.name for d in drones})
    if unknown:
        raise TlogError(f"--shift {unknown[0]}=...: no drone of that name (drones: "
                        f"{', '.join(d.name for d in drones)})")
    out = list(drones)
    if how == "first-fix" and drones:
        fixes: dict[str, float] = {}
        for d in drones:
            if d.path not in fixes:
                fix = first_fix_s(indexes[d.path], d.sysid, d.compid)
                if fix is None:
                    raise TlogError(f"--align first-fix: {d.path} holds no position to "
                                    "align by")
                fixes[d.path] = fix
        first = fixes[drones[0].path]
        out = [replace(d, shift_s=first - fixes[d.path]) for d in drones]
    return [replace(d, shift_s=d.shift_s + shifts.get(d.name, 0.0)) for d in out]
