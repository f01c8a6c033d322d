"""Replay of MAVLink tlogs through the same scan loop the live service runs.

Each tlog is one drone's link as a ground station recorded it: an 8-byte
big-endian microsecond timestamp before every raw frame. The tlogs are merged
by timestamp and scans run at start + k·t0 in tlog time, so a replay gives the
alerts the site would have seen, deterministically.
"""

from __future__ import annotations

import logging
import mmap
import os
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from alerts.engine import AlertEvent
from daemon.config import Config
from daemon.mav import mission_watch, tlog
from daemon.mav.decode import (
    COLUMN_DECODERS,
    GLOBAL_POSITION_INT,
    HEARTBEAT,
    INTENT_COLUMN_DECODERS,
    PX4_LOCAL_DECODERS,
)
from daemon.mav.dialect import mavlink
from daemon.mav.source import SourceFilter
from daemon.model.motions import uses_intent
from daemon.scan import DeferredScans, ScanLoop, ScanResult
from daemon.service.events import summary_dict
from daemon.tracking.geodesy import BatchEnu

log = logging.getLogger("uav_stca.replay")

PX4 = mavlink.MAV_AUTOPILOT_PX4


class TlogError(ValueError):
    """A file that cannot be replayed; the message is one line for the user."""


@dataclass(frozen=True)
class DroneLog:
    name: str
    path: str
    sysid: int | None = None
    compid: int | None = None


def check_tlog(path: str) -> None:
    """Raise TlogError unless the file holds a tlog record (a microsecond timestamp, then a
    whole MAVLink frame, then another record) in its first megabyte after any zeros a
    logger wrote ahead; damage before it is skipped when the file is read."""
    data = map_tlog(path)
    try:
        if len(data) < 9:
            raise TlogError(f"{path}: not a tlog (too short to hold one timestamped frame)")
        if tlog.first_record(data) is None:
            raise TlogError(f"{path}: not a tlog (no microsecond timestamp followed by a "
                            "MAVLink frame in its first megabyte)")
    finally:
        if hasattr(data, "close"):
            data.close()


def decoders_for(config: Config):
    """What replay decodes of a tlog (daemon.mav.decode): the intent messages too when the
    motion model reads them."""
    return INTENT_COLUMN_DECODERS if uses_intent(config.model.motion) else COLUMN_DECODERS


@dataclass
class Recording:
    """One drone's tlog, framed (daemon.mav.tlog.Index), with the messages the tracker and
    the source filter use decoded: at record numbers `rows` (ascending), each with its
    message id in `kinds` and in `items` what it decodes to (daemon.tracking.observations; None
    for a position target without a position), as a live link hands it on."""

    drone: DroneLog
    index: tlog.Index
    rows: np.ndarray
    kinds: np.ndarray
    items: list
    bad: int  # decoded frames dropped for a bad CRC
    decoded_ids: tuple[int, ...] = tuple(msgid for msgid, _ in COLUMN_DECODERS)


def map_tlog(path: str):
    """The file's bytes, memory-mapped (b"" when empty); TlogError if unreadable."""
    try:
        with open(path, "rb") as f:
            if os.fstat(f.fileno()).st_size == 0:
                return b""
            return mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
    except OSError as exc:
        raise TlogError(f"{path}: cannot read ({exc.strerror or exc})") from exc


PLAN = -1  # a Recording's kind for a mission seen whole on the link (mission_watch)


def load_recording(drone: DroneLog, counts: Counter, decoders=COLUMN_DECODERS) -> Recording:
    """Frame the drone's tlog and decode what replay uses; bad records counted. With the
    intent messages, the missions the link carried too (a PlanReport where one became
    whole, from its autopilot's record), as the daemon's own read would have given."""
    ix = tlog.index(map_tlog(drone.path), counts)
    if ix.head_skipped_bytes:
        log.warning("%s: %d bytes before its first record skipped (a damaged or zeroed "
                    "start; counted as one bad_frame)", drone.path, ix.head_skipped_bytes)
    before = counts["bad_frame"]
    rows, kinds, items = [], [], []
    intent = decoders is INTENT_COLUMN_DECODERS
    todo, decoded = list(decoders), []
    while todo:
        msgid, convert = todo.pop(0)
        decoded.append(msgid)
        fields, good = tlog.decode(ix, np.flatnonzero(ix.msgid == msgid), msgid, counts)
        rows.append(good)
        kinds.append(np.full(len(good), msgid))
        items += convert(fields)
        if intent and msgid == HEARTBEAT and any(r.autopilot == PX4 for r in items):
            todo += PX4_LOCAL_DECODERS  # a PX4's Offboard target, in its local frame
    if intent:
        plans = mission_watch.plans_in_tlog(ix, counts)
        rows.append(np.array([row for row, _, _ in plans], dtype=np.int64))
        kinds.append(np.full(len(plans), PLAN))
        items += [report for _, _, report in plans]
    rows, kinds = np.concatenate(rows), np.concatenate(kinds)
    order = np.argsort(rows, kind="stable")
    return Recording(drone, ix, rows[order], kinds[order], [items[k] for k in order.tolist()],
                     counts["bad_frame"] - before, tuple(decoded))


def replay(drones: list[DroneLog], config: Config,
           on_scan: Callable[[ScanResult], None] | None = None,
           on_event: Callable[[AlertEvent], None] | None = None,
           on_progress: Callable[[int], None] | None = None, phase_s: float = 0.0) -> dict:
    """Run the tlogs through a ScanLoop; returns the summary (replay schema).

    on_event gets every event as it happens, on_scan every scan's snapshot,
    on_progress the bytes read so far of all tlogs (every 2000 messages).

    Scans run at start + phase_s + k·t0 (start: the first record of any tlog) up to
    the last record and once more after it, each before the first message at or after
    its time, as if every record were read in time order: the frames the tracker does
    not read change no state, so only the decoded ones are stepped through, and the
    others are counted at the end (who sent them, and whether before the lock).
    phase_s (0 <= phase_s < t0) shifts the scans against the plots: a live daemon's
    scans fall anywhere between them, and a prediction can depend on where.
    """
    for d in drones:
        check_tlog(d.path)
    counts: Counter = Counter()
    recordings = [load_recording(d, counts, decoders_for(config)) for d in drones]
    return replay_recordings(recordings, config, counts, on_scan, on_event, on_progress,
                             phase_s)[0]


def replay_recordings(recordings: list[Recording], config: Config, counts: Counter,
                      on_scan=None, on_event=None, on_progress=None, phase_s: float = 0.0
                      ) -> tuple[dict, dict[str, SourceFilter]]:
    """`replay` of recordings already loaded (counts: what loading them counted);
    returns (summary, each drone's source filter: which sender was its autopilot)."""
    if not 0.0 <= phase_s < config.scan.interval_s:
        raise ValueError(f"phase_s = {phase_s}: must be in [0, the scan interval "
                         f"{config.scan.interval_s})")
    drones = [r.drone for r in recordings]
    plots = [item for r in recordings for kind, item in zip(r.kinds.tolist(), r.items)
             if kind == GLOBAL_POSITION_INT]
    loop = ScanLoop([d.name for d in drones], config, to_enu=BatchEnu(plots),
                    draw_paths=on_scan is not None)
    scans = DeferredScans(loop, lambda result: _emit(result, on_scan, on_event))
    filters = {d.name: SourceFilter(d.sysid, d.compid, d.name) for d in drones}
    locked_at = {d.name: -1 if filters[d.name].locked else None for d in drones}
    ignored: Counter = Counter()
    interval = config.scan.interval_s
    spans = [(float(r.index.time_s[0]), float(r.index.time_s[-1])) for r in recordings
             if len(r.index)]
    start = min(s[0] for s in spans) + phase_s if spans else None
    k = 1
    done_bytes = [0] * len(recordings)
    names = [d.name for d in drones]
    sources = [filters[name] for name in names]
    early: dict[str, tuple] = {}
    for n, (t, i, row, kind, item, sysid, compid) in enumerate(_merged(recordings)):
        while t >= start + k * interval:
            scans.scan(start + k * interval)
            k += 1
        name, source = names[i], sources[i]
        if kind == PLAN and not source.locked:
            early[name] = (item, sysid, compid)  # uploaded before the link locked
            continue
        if kind == HEARTBEAT:
            was_locked = source.locked
            accepted = source.accepts_heartbeat(sysid, compid, item.vehicle, t)
            if source.locked and not was_locked:
                locked_at[name] = row
                _feed_early_plan(scans, name, source, early.pop(name, None), t)
        else:
            accepted = source.accepts_source(sysid, compid)
        if accepted:
            scans.feed(name, item, t)
        else:
            ignored[source.ignore_reason] += 1
        if on_progress is not None and n % 2000 == 1999:
            ix = recordings[i].index
            done_bytes[i] = int(ix.start[row] + ix.length[row])
            on_progress(sum(done_bytes))
    if start is not None:
        end = max(s[1] for s in spans)
        while end >= start + k * interval:
            scans.scan(start + k * interval)
            k += 1
        scans.scan(start + k * interval)
    scans.flush()
    for rec in recordings:
        ignored += _not_decoded_ignored(rec, filters[rec.drone.name], locked_at[rec.drone.name])
    messages = sum(len(r.index) - r.bad for r in recordings)
    rejected = loop.rejected + counts
    return summary_dict(messages, loop.positions, rejected, ignored, loop.alerts,
                        loop.active_alerts()), filters


def _feed_early_plan(scans: DeferredScans, name: str, source: SourceFilter, early, t: float):
    """A mission the link carried before it locked onto its autopilot: the plan of
    that autopilot, if it is the one the link locked onto."""
    if early is not None and source.accepts_source(early[1], early[2]):
        scans.feed(name, early[0], t)


def _merged(recordings: list[Recording]):
    """(time, recording number, record number, kind, item, sysid, compid) of every
    decoded message of all recordings, by time, then recording order, then file
    order (as heapq.merge would)."""
    times = np.concatenate([r.index.time_s[r.rows] for r in recordings])
    which = np.concatenate([np.full(len(r.rows), i) for i, r in enumerate(recordings)])
    local = np.concatenate([np.arange(len(r.rows)) for r in recordings])
    order = np.lexsort((local, which, times))
    rows = np.concatenate([r.rows for r in recordings])
    sysid = np.concatenate([r.index.sysid[r.rows] for r in recordings])
    compid = np.concatenate([r.index.compid[r.rows] for r in recordings])
    kinds = np.concatenate([r.kinds for r in recordings])
    items = [item for r in recordings for item in r.items]
    return zip(times[order].tolist(), which[order].tolist(), rows[order].tolist(),
               kinds[order].tolist(), [items[j] for j in order.tolist()],
               sysid[order].tolist(), compid[order].tolist())


def _not_decoded_ignored(rec: Recording, source: SourceFilter, locked_at: int | None) -> Counter:
    """How the records not decoded would have been counted: before the link's lock
    (the record number of the HEARTBEAT that locked it), or after it from another
    sender than the autopilot."""
    ix = rec.index
    other = np.ones(len(ix), dtype=bool)
    other[rec.rows] = False
    for msgid in rec.decoded_ids:  # decodable frames dropped for a bad CRC were counted
        other &= ix.msgid != msgid
    numbers = np.arange(len(ix))
    before = other if locked_at is None else other & (numbers < locked_at)
    after = other & ~before
    if source.locked:
        after &= (ix.sysid != source.sysid) | (ix.compid != source.compid)
    out = Counter()
    if before.any():
        out["before_lock"] = int(before.sum())
    if after.any():
        out["other_source"] = int(after.sum())
    return out


def _emit(result: ScanResult, on_scan, on_event):
    if on_scan is not None:
        on_scan(result)
    if on_event is not None:
        for event in result.events:
            on_event(event)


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
    names = [d.name for d in drones]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise TlogError(f"drone name {dup[0]!r} given twice; name them: NAME=FILE.tlog")
    return drones
