"""Replay of MAVLink tlogs through the same scan loop the live service runs.

Each tlog is one drone's link as a ground station recorded it: an 8-byte
big-endian microsecond timestamp before every raw frame. The tlogs are merged
by timestamp and scans run at start + k·t0 in tlog time, so a replay gives the
alerts the site would have seen, deterministically.
"""

from __future__ import annotations

import heapq
import logging
import os
import struct
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass

from alerts.engine import AlertEvent
from daemon.config import Config
from daemon.events import summary_dict
from daemon.mavlink_io import mavutil
from daemon.scan import ScanLoop, ScanResult
from daemon.source import SourceFilter

log = logging.getLogger("uav_stca.replay")

EARLIEST_US = 946_684_800 * 10**6  # 2000-01-01
LATEST_US = 4_102_444_800 * 10**6  # 2100-01-01
MAX_FORWARD_JUMP_S = 86_400.0  # a tlog timestamp leaping further ahead is corrupt


class TlogError(ValueError):
    """A file that cannot be replayed; the message is one line for the user."""


@dataclass(frozen=True)
class DroneLog:
    name: str
    path: str
    sysid: int | None = None
    compid: int | None = None


def check_tlog(path: str) -> None:
    """Raise TlogError unless the file starts like a tlog (timestamp, then a frame)."""
    try:
        with open(path, "rb") as f:
            head = f.read(9)
    except OSError as exc:
        raise TlogError(f"{path}: cannot read ({exc.strerror or exc})") from exc
    if len(head) < 9:
        raise TlogError(f"{path}: not a tlog (too short to hold one timestamped frame)")
    (t_us,) = struct.unpack(">Q", head[:8])
    if not EARLIEST_US <= t_us <= LATEST_US or head[8] not in (0xFE, 0xFD):
        raise TlogError(f"{path}: not a tlog (no microsecond timestamp followed by a "
                        "MAVLink frame at its start)")


def read_tlog(path: str, counts: Counter, bytes_read: dict | None = None
              ) -> Iterator[tuple[float, object]]:
    """(tlog time in unix s, message) for each frame, in file order.

    Corrupt frames are counted as bad_frame; timestamps that go backwards or
    leap more than a day ahead are counted (clock_backwards, bad_timestamp) and
    their messages dropped. bytes_read[path], if given, follows the position.
    """
    mlog = mavutil.mavlogfile(path, robust_parsing=True)
    last = None
    try:
        while True:
            if bytes_read is not None:
                bytes_read[path] = mlog.f.tell()
            msg = mlog.recv_msg()
            if msg is None:
                return
            if msg.get_type() == "BAD_DATA":
                counts["bad_frame"] += 1
                continue
            t = msg._timestamp
            if last is not None and t < last:
                counts["clock_backwards"] += 1
                continue
            if last is not None and t - last > MAX_FORWARD_JUMP_S:
                counts["bad_timestamp"] += 1
                continue
            last = t
            yield t, msg
    finally:
        mlog.close()


def replay(drones: list[DroneLog], config: Config,
           on_scan: Callable[[ScanResult], None] | None = None,
           on_event: Callable[[AlertEvent], None] | None = None,
           on_progress: Callable[[int], None] | None = None) -> dict:
    """Run the tlogs through a ScanLoop; returns the summary (replay schema).

    on_event gets every event as it happens, on_scan every scan's snapshot,
    on_progress the bytes read so far of all tlogs (every 2000 messages).
    """
    for d in drones:
        check_tlog(d.path)
    loop = ScanLoop([d.name for d in drones], config)
    filters = {d.name: SourceFilter(d.sysid, d.compid, d.name) for d in drones}
    frame_counts: Counter = Counter()
    ignored: Counter = Counter()
    bytes_read: dict = {}
    streams = [_tagged(i, d, frame_counts, bytes_read) for i, d in enumerate(drones)]
    interval = config.scan.interval_s
    start = None
    k = 1
    messages = 0
    for t, _, name, msg in heapq.merge(*streams, key=lambda item: (item[0], item[1])):
        if start is None:
            start = t
        while t >= start + k * interval:
            _run_scan(loop, start + k * interval, on_scan, on_event)
            k += 1
        messages += 1
        if on_progress is not None and messages % 2000 == 0:
            on_progress(sum(bytes_read.values()))
        if filters[name].accepts(msg, t):
            loop.on_message(name, msg, t)
        else:
            ignored[filters[name].ignore_reason] += 1
    if start is not None:
        _run_scan(loop, start + k * interval, on_scan, on_event)
    rejected = loop.rejected + frame_counts
    return summary_dict(messages, loop.positions, rejected, ignored, loop.alerts,
                        loop.engine.active())


def _tagged(index: int, drone: DroneLog, counts: Counter, bytes_read: dict):
    for t, msg in read_tlog(drone.path, counts, bytes_read):
        yield t, index, drone.name, msg


def _run_scan(loop: ScanLoop, now_s: float, on_scan, on_event):
    result = loop.scan(now_s)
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
