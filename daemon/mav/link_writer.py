"""A link's writing side: the outbox of messages for the drones' operators (and the
daemon's requests to the autopilots), drained by the link's writer thread, each message
framed as the drone's identity or the daemon's (`[output] identity`), signed where the link
has a key, and the daemon's own HEARTBEAT at 1 Hz. A full outbox or a link down is counted,
never raised: a send must never take the daemon down.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections import Counter
from collections.abc import Callable

from daemon.mav.dialect import mavlink
from daemon.mav.signing import signing_timestamp
from daemon.mav.source import SourceFilter

log = logging.getLogger("uav_stca.links")

HEARTBEAT_INTERVAL_S = 1.0
OUTBOX_SIZE = 256


class LinkWriter:
    """name: the link's; default_drone: whom a message without a drone is for; sources:
    each drone's SourceFilter (its identity, once heard); conn(): the link's connection or
    None while it is down; counts: the link's counters."""

    def __init__(self, name: str, default_drone: str, sources: dict[str, SourceFilter], *,
                 identity: str, daemon_sysid: int, daemon_compid: int, heartbeat_msg,
                 key: bytes | None, conn: Callable, counts: Counter):
        self.name, self.default_drone, self.sources = name, default_drone, sources
        self.identity, self.heartbeat_msg = identity, heartbeat_msg
        self._daemon_sysid = daemon_sysid
        self._conn, self.counts = conn, counts
        self.encoder = mavlink.MAVLink(None, srcSystem=daemon_sysid, srcComponent=daemon_compid)
        if key is not None:
            self.encoder.signing.secret_key = key
            self.encoder.signing.sign_outgoing = True
            self.encoder.signing.timestamp = signing_timestamp()
        self.outbox: queue.Queue = queue.Queue(maxsize=OUTBOX_SIZE)

    def send(self, msg, drone: str | None = None, as_daemon: bool = False) -> bool:
        """Queue a message for a drone's operator (None: the link's first drone);
        as_daemon: as the daemon's own sysid whatever the identity (a request the autopilot
        answers to its sender); False (and counted) when the queue is full."""
        try:
            self.outbox.put_nowait((msg, drone or self.default_drone, as_daemon))
            return True
        except queue.Full:
            self.counts["outbox_full"] += 1
            return False

    def loop(self, stop: threading.Event):
        """The writer thread: the outbox, and the HEARTBEAT when due, until stop."""
        next_heartbeat = 0.0
        while not stop.is_set():
            now = time.monotonic()
            if self.heartbeat_msg is not None and now >= next_heartbeat:
                self._heartbeat()
                next_heartbeat = now + HEARTBEAT_INTERVAL_S
            try:
                item = self.outbox.get(timeout=_outbox_wait_s(
                    next_heartbeat - now if self.heartbeat_msg is not None else None))
            except queue.Empty:
                continue
            if item is not None:
                self.write(*item)

    def _heartbeat(self):
        """The daemon's HEARTBEAT: once as the daemon, or as each drone's identity (so a
        router learns where each of them is)."""
        if self.identity == "daemon":
            self.write(self.heartbeat_msg, None)
            return
        for name in self.sources:
            self.write(self.heartbeat_msg, name)

    def write(self, msg, drone: str | None, as_daemon: bool = False):
        """Frame and write one message now (the writer thread's)."""
        conn = self._conn()
        if conn is None:
            self.counts["send_link_down"] += 1
            return
        if as_daemon:
            self.encoder.srcSystem = self._daemon_sysid
        elif self.identity == "vehicle":
            source = self.sources[drone or self.default_drone]
            if not source.locked:
                self.counts["send_before_autopilot_heard"] += 1
                return
            self.encoder.srcSystem = source.sysid
        try:
            buf = msg.pack(self.encoder)
            self.encoder.seq = (self.encoder.seq + 1) % 256
            conn.write(buf)
            self.counts["sent"] += 1
        except Exception as exc:  # a send must never take the daemon down
            self.counts["send_failed"] += 1
            log.warning("%s: send failed: %s", self.name, exc)


def _outbox_wait_s(to_heartbeat_s: float | None) -> float:
    """How long the writer waits for the outbox: until the next HEARTBEAT is due (none:
    None), at most 0.5 s so a stop is seen, and never 0 s: a writer that polled would
    spin, and through the GIL starve the reader (which then read half of a PX4's API
    link, and lost the answers to the daemon's mission and fence requests)."""
    if to_heartbeat_s is None:
        return 0.5
    return min(max(to_heartbeat_s, 0.001), 0.5)
