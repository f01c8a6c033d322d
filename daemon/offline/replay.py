"""Replay of MAVLink tlogs through the same scan loop the live service runs.

Each tlog is one drone's link as a ground station recorded it: an 8-byte
big-endian microsecond timestamp before every raw frame (a file may hold several
vehicles: daemon.offline.drones says which drone is which). The tlogs are merged
by timestamp and scans run at start + k·t0 in tlog time, so a replay gives the
alerts the site would have seen, deterministically. Scans with nothing to do (no drone
tracked, no alert up or pending) are skipped, so a gap of hours between two recordings
costs nothing.
"""

from __future__ import annotations

import logging
import math
import mmap
import os
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from alerts.engine import AlertEvent
from daemon.autopilots import profile_for
from daemon.config import Config
from daemon.mav import mission_watch, tlog
from daemon.mav.decode import (
    COLUMN_DECODERS,
    COMMANDS,
    GLOBAL_POSITION_INT,
    HEARTBEAT,
    INTENT_COLUMN_DECODERS,
    PX4_LOCAL_DECODERS,
)
from daemon.mav.dialect import mavlink
from daemon.mav.source import SourceFilter
from daemon.model.motions import uses_intent
from daemon.offline import drones as drones_mod
from daemon.offline.batches import DeferredScans
from daemon.offline.drones import (  # noqa: F401 (the replay API: drones as the CLI gives them)
    DroneLog,
    TlogError,
    parse_drone_args,
)
from daemon.scan import ScanLoop, ScanResult
from daemon.service.events import summary_dict
from daemon.service.sinks import CallbackSink, Sink, wants_paths
from daemon.tracking.geodesy import BatchEnu
from daemon.tracking.tracker import REJECT_REASONS

log = logging.getLogger("uav_stca.replay")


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
    for a position target without a position), as a live link hands it on. A file several
    drones share is framed once; each drone's recording then holds its autopilot's
    records only (`shared`)."""

    drone: DroneLog
    index: tlog.Index
    rows: np.ndarray
    kinds: np.ndarray
    items: list
    bad: int  # decoded frames dropped for a bad CRC
    decoded_ids: tuple[int, ...] = tuple(msgid for msgid, _ in COLUMN_DECODERS)
    shared: bool = False  # the file holds other drones of this replay too

    @property
    def shift_s(self) -> float:
        return self.drone.shift_s

    def times_s(self, rows: np.ndarray) -> np.ndarray:
        """The (shifted) tlog times of records."""
        return self.index.time_s[rows] + self.drone.shift_s

    def span_s(self) -> tuple[float, float] | None:
        """The file's first and last record time (shifted), None for an empty file."""
        ix = self.index
        if not len(ix):
            return None
        return float(ix.time_s[0]) + self.shift_s, float(ix.time_s[-1]) + self.shift_s

    def own(self) -> np.ndarray | None:
        """The records of this drone's autopilot (a shared file), or None: all of them."""
        if not self.shared:
            return None
        ix, d = self.index, self.drone
        mine = ix.sysid == d.sysid
        if d.compid is not None:
            mine &= ix.compid == d.compid
        return mine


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


def index_tlog(path: str, counts: Counter) -> tlog.Index:
    """Frame one tlog; bad records counted, a damaged start said on stderr."""
    ix = tlog.index(map_tlog(path), counts)
    if ix.head_skipped_bytes:
        log.warning("%s: %d bytes before its first record skipped (a damaged or zeroed "
                    "start; counted as one bad_frame)", path, ix.head_skipped_bytes)
    return ix


def load_recordings(drones: list[DroneLog], counts: Counter, decoders=COLUMN_DECODERS,
                    configured=(), align: str | None = None,
                    shifts: dict[str, float] | None = None) -> list[Recording]:
    """Frame each tlog once and decode what replay uses, for the drones they hold
    (daemon.offline.drones: a [[drones]] entry of `configured` selects a drone's sysid;
    a file of several vehicles splits into one drone each); bad records counted. align,
    shifts: --align and --shift. With the intent messages, the missions the link carried
    too (a PlanReport where one became whole, from its autopilot's record), as the
    daemon's own read would have given."""
    indexes: dict[str, tlog.Index] = {}
    for d in drones:
        if d.path not in indexes:
            indexes[d.path] = index_tlog(d.path, counts)
    found = drones_mod.resolve(drones_mod.with_configured_ids(drones, configured), indexes,
                               counts)
    found = drones_mod.aligned(found, indexes, align, shifts or {})
    per_file = Counter(d.path for d in found)
    plans: dict[str, list] = {}
    return [_recording(d, indexes[d.path], counts, decoders, per_file[d.path] > 1, plans)
            for d in found]


def load_recording(drone: DroneLog, counts: Counter, decoders=COLUMN_DECODERS) -> Recording:
    """One drone's tlog, alone (load_recordings for a whole replay)."""
    return _recording(drone, index_tlog(drone.path, counts), counts, decoders, False, {})


def _recording(drone: DroneLog, ix: tlog.Index, counts: Counter, decoders, shared: bool,
               plans: dict) -> Recording:
    rec = Recording(drone, ix, np.empty(0, np.int64), np.empty(0, np.int64), [], 0,
                    shared=shared)
    mine = rec.own()
    before = counts["bad_frame"]
    rows, kinds, items = [], [], []
    intent = decoders is INTENT_COLUMN_DECODERS
    todo, decoded = list(decoders), []
    while todo:
        msgid, convert = todo.pop(0)
        decoded.append(msgid)
        wanted = ix.msgid == msgid
        if mine is not None and msgid not in COMMANDS:  # a command comes from another
            wanted &= mine
        fields, good = tlog.decode(ix, np.flatnonzero(wanted), msgid, counts)
        rows.append(good)
        kinds.append(np.full(len(good), msgid))
        items += convert(fields)
        if intent and msgid == HEARTBEAT and any(profile_for(r.autopilot).local_frame
                                                 for r in items):
            todo += PX4_LOCAL_DECODERS  # a PX4's Offboard target, in its local frame
    if intent:
        if drone.path not in plans:
            plans[drone.path] = mission_watch.plans_in_tlog(ix, counts)
        whole = plans[drone.path]
        if shared:
            whole = [p for p in whole if p[1][0] == drone.sysid and (
                drone.compid is None or p[1][1] == drone.compid)]
        rows.append(np.array([row for row, _, _ in whole], dtype=np.int64))
        kinds.append(np.full(len(whole), PLAN))
        items += [report for _, _, report in whole]
    rows_a, kinds_a = np.concatenate(rows), np.concatenate(kinds)
    order = np.argsort(rows_a, kind="stable")
    rec.rows, rec.kinds = rows_a[order], kinds_a[order]
    rec.items = [items[k] for k in order.tolist()]
    rec.bad, rec.decoded_ids = counts["bad_frame"] - before, tuple(decoded)
    return rec


def replay(drones: list[DroneLog], config: Config,
           on_scan: Callable[[ScanResult], None] | None = None,
           on_event: Callable[[AlertEvent], None] | None = None,
           on_progress: Callable[[int], None] | None = None, phase_s: float = 0.0,
           align: str | None = None, shifts: dict[str, float] | None = None,
           sinks: Sequence[Sink] = ()) -> dict:
    """Run the tlogs through a ScanLoop; returns the summary (replay schema).

    sinks (daemon.service.sinks, as the live service takes them) get every scan's snapshot
    and every event, and are closed at the end; on_scan(result) (every scan's snapshot)
    and on_event(event) (every event as it happens) are functions as a sink; on_progress
    gets the bytes read so far of all tlogs (every 2000 messages). The configuration's
    [[drones]] select each named drone's sysid; align ("first-fix") and shifts ({name: s})
    move the tlogs' clocks (daemon.offline.drones).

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
    recordings = load_recordings(drones, counts, decoders_for(config), config.drones, align,
                                 shifts)
    return replay_recordings(recordings, config, counts, on_scan, on_event, on_progress,
                             phase_s, sinks)[0]


def replay_recordings(recordings: list[Recording], config: Config, counts: Counter,
                      on_scan=None, on_event=None, on_progress=None, phase_s: float = 0.0,
                      sinks: Sequence[Sink] = ()) -> tuple[dict, dict[str, SourceFilter]]:
    """`replay` of recordings already loaded (counts: what loading them counted);
    returns (summary, each drone's source filter: which sender was its autopilot)."""
    outputs = [*sinks]
    if on_scan is not None or on_event is not None:
        outputs.append(CallbackSink(None if on_scan is None else lambda r, links: on_scan(r),
                                    on_event, wants_paths=on_scan is not None))
    try:
        return _replay(recordings, config, counts, outputs, on_progress, phase_s)
    finally:
        for sink in outputs:
            sink.close()


def _replay(recordings, config, counts, outputs, on_progress, phase_s):
    if not 0.0 <= phase_s < config.scan.interval_s:
        raise ValueError(f"phase_s = {phase_s}: must be in [0, the scan interval "
                         f"{config.scan.interval_s})")
    drones = [r.drone for r in recordings]
    plots = [item for r in recordings for kind, item in zip(r.kinds.tolist(), r.items)
             if kind == GLOBAL_POSITION_INT]
    loop = ScanLoop([d.name for d in drones], config, to_enu=BatchEnu(plots),
                    draw_paths=wants_paths(outputs))
    scans = DeferredScans(loop, lambda result: _emit(result, outputs))
    siblings = {id(r.index): [q.drone.sysid for q in recordings if q.index is r.index]
                for r in recordings}
    filters = {r.drone.name: SourceFilter(r.drone.sysid, r.drone.compid, r.drone.name,
                                          siblings[id(r.index)]) for r in recordings}
    locked_at = {d.name: -1 if filters[d.name].locked else None for d in drones}
    ignored: Counter = Counter()
    interval = config.scan.interval_s
    spans = [span for r in recordings if (span := r.span_s()) is not None]
    _say_when_apart(recordings)
    if len(drones) == 1 and not loop.zones:
        log.warning("%s: one drone and no zones: nothing to compare it with (give another "
                    "drone's tlog, or site zones with --config)", drones[0].name)
    start = min(s[0] for s in spans) + phase_s if spans else None
    k = 1
    done_bytes = [0] * len(recordings)
    names = [d.name for d in drones]
    sources = [filters[name] for name in names]
    early: dict[str, tuple] = {}
    for n, (t, i, row, kind, item, sysid, compid) in enumerate(_merged(recordings)):
        if t >= start + k * interval and loop.idle():
            k = max(k, math.ceil((t - start) / interval))  # nothing to scan: skip ahead
        while t >= start + k * interval:
            scans.scan(start + k * interval)
            k += 1
            if t >= start + k * interval and loop.idle():
                k = max(k, math.ceil((t - start) / interval))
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
        elif kind in COMMANDS:  # a ground station's command, to this drone's autopilot
            accepted = item is not None and source.locked and item.target_system == source.sysid
            if not accepted and recordings[i].shared:
                continue  # counted once for the file (_not_decoded_ignored)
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
            if end >= start + k * interval and loop.idle():
                k = max(k, math.ceil((end - start) / interval))
        scans.scan(start + k * interval)
    scans.flush()
    files: dict[int, list[Recording]] = {}
    for rec in recordings:
        files.setdefault(id(rec.index), []).append(rec)
    for group in files.values():
        ignored += _not_decoded_ignored(group, filters, locked_at)
    messages = sum(len(g[0].index) - sum(r.bad for r in g) for g in files.values())
    rejected = loop.rejected + counts
    per_drone = [_drone_row(r, filters[r.drone.name], loop, interval) for r in recordings]
    for rec, row in zip(recordings, per_drone):
        _say_if_blind(rec, row, loop)
    summary = summary_dict(messages, loop.positions, rejected, ignored, loop.alerts,
                           loop.active_alerts())
    summary["positions_accepted"] = loop.tracker.accepted
    summary["drones"] = per_drone
    return summary, filters


def _say_when_apart(recordings: list[Recording]):
    """Say at once when the tlogs have no time in common: replaying them together
    compares nothing (each file's range, and what aligns them)."""
    spans = {r.drone.path: r.span_s() for r in recordings}
    ranges = [s for s in spans.values() if s is not None]
    if len({r.drone.path for r in recordings}) < 2 or drones_mod.overlap(ranges):
        return
    unshifted = {p: (s[0] - r.shift_s, s[1] - r.shift_s) for r in recordings
                 if (p := r.drone.path) and (s := spans[p]) is not None}
    log.warning("the tlogs' time ranges do not overlap (%s): no two drones were flown at "
                "the same time; --align first-fix or --shift NAME=SECONDS puts them together",
                drones_mod.describe_ranges([r.drone for r in recordings], unshifted))


def _drone_row(rec: Recording, source: SourceFilter, loop: ScanLoop, interval_s: float
               ) -> dict:
    """A drone's line of the summary: its name, autopilot, positions, and how long it was
    tracked (s: the scans that had its track)."""
    name = rec.drone.name
    return {"name": name, "sysid": source.sysid, "compid": source.compid,
            "positions_received": loop.positions_by[name],
            "positions_accepted": loop.tracker.tracks[name].plots,
            "tracked_s": round(loop.tracked_scans[name] * interval_s, 3)}


def _say_if_blind(rec: Recording, row: dict, loop: ScanLoop):
    """A drone whose tlog holds positions but of which none was accepted: say on stderr
    which drone, what it heard, how many positions came and why none was taken."""
    if row["positions_accepted"]:
        return
    ix = rec.index
    gpi = ix.msgid == GLOBAL_POSITION_INT
    mine = rec.own()
    if mine is not None:
        gpi &= mine
    senders = Counter(zip(ix.sysid[gpi].tolist(), ix.compid[gpi].tolist()))
    local = int((ix.msgid == mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED).sum())
    name = rec.drone.name
    if not senders:
        what = (f"only {local} LOCAL_POSITION_NED (a local frame: not placed without a "
                "global position)" if local else "no position message at all (the ground "
                "station did not ask for them, or did not log them)")
        log.warning("%s: nothing tracked: its tlog has no GLOBAL_POSITION_INT, %s", name, what)
        return
    heard = ", ".join(f"{n} from sysid {s} compid {c}" for (s, c), n in senders.most_common(3))
    if row["sysid"] is None:
        why = "its link never locked onto an autopilot (no vehicle HEARTBEAT from them)"
    elif row["positions_received"] == 0:
        why = (f"they are not from the autopilot it listens to (sysid {row['sysid']} compid "
               f"{row['compid']}); a [[drones]] entry of --config selects a sysid")
    else:
        track = loop.tracker.tracks[name]
        if track.pending:
            why = f"{len(track.pending)} held for a site origin that never came"
        else:
            reason, n = max(track.rejected_by.items(), key=lambda kv: kv[1])
            why = f"{n} rejected as {reason} ({REJECT_REASONS[reason]})"
    log.warning("%s: nothing tracked: its tlog has %d GLOBAL_POSITION_INT (%s), %d received "
                "from its autopilot, none accepted: %s", name, sum(senders.values()), heard,
                row["positions_received"], why)


def _feed_early_plan(scans: DeferredScans, name: str, source: SourceFilter, early, t: float):
    """A mission the link carried before it locked onto its autopilot: the plan of
    that autopilot, if it is the one the link locked onto."""
    if early is not None and source.accepts_source(early[1], early[2]):
        scans.feed(name, early[0], t)


def _merged(recordings: list[Recording]):
    """(time, recording number, record number, kind, item, sysid, compid) of every
    decoded message of all recordings, by time, then recording order, then file
    order (as heapq.merge would)."""
    times = np.concatenate([r.times_s(r.rows) for r in recordings])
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


def _not_decoded_ignored(group: list[Recording], filters: dict[str, SourceFilter],
                         locked_at: dict[str, int | None]) -> Counter:
    """How the records of one file not decoded would have been counted: before the link's
    lock (the record number of the HEARTBEAT that locked it), or after it from another
    sender than the autopilot. A file several drones share: the records of none of them."""
    rec = group[0]
    ix = rec.index
    out: Counter = Counter()
    if len(group) > 1:  # each drone decoded its own autopilot's records only
        other = np.ones(len(ix), dtype=bool)
        for r in group:
            mine = r.own()
            if mine is not None:  # a shared file: each has its own records
                other &= ~mine
        if other.any():
            out["other_source"] = int(other.sum())
        return out
    other = np.ones(len(ix), dtype=bool)
    other[rec.rows] = False
    for msgid in rec.decoded_ids:  # decodable frames dropped for a bad CRC were counted
        other &= ix.msgid != msgid
    source, lock = filters[rec.drone.name], locked_at[rec.drone.name]
    numbers = np.arange(len(ix))
    before = other if lock is None else other & (numbers < lock)
    after = other & ~before
    if source.locked:
        after &= (ix.sysid != source.sysid) | (ix.compid != source.compid)
    if before.any():
        out["before_lock"] = int(before.sum())
    if after.any():
        out["other_source"] = int(after.sum())
    return out


def _emit(result: ScanResult, outputs):
    for sink in outputs:
        sink.on_scan(result, ())
    for event in result.events:
        for sink in outputs:
            sink.on_event(event)
