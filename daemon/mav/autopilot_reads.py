"""Reading each drone's own fence and mission from its autopilot over its link, read-only
(daemon.mav.fence, daemon.mav.plan, one mission-protocol transfer at a time): started at
lock and every poll period, fed the autopilot's answers to the daemon, its requests sent as
the daemon; a finished read becomes a FenceReport or PlanReport for the tracker's inbox. A
MISSION_CURRENT pointing past the last read mission reads it again soon (ArduCopter
announces no change of plan). The link (daemon.mav.links) feeds every message of a drone
in through `on_message`.
"""

from __future__ import annotations

import logging
from collections import Counter
from collections.abc import Callable

from daemon.mav import fence, mission_protocol, plan
from daemon.mav.source import SourceFilter
from daemon.tracking.observations import FenceReport, PlanReport

log = logging.getLogger("uav_stca.links")

MISSION_REREAD_S = 2.0  # a mission read again for a MISSION_CURRENT past it: not sooner


class AutopilotReads:
    """drones: per kind ("fence", "mission") the drones to read and their poll period (s);
    sources: each drone's SourceFilter; autopilot: each drone's HEARTBEAT MAV_AUTOPILOT (the
    link's, kept current); send(msg, name, as_daemon=True) and put(name, report, arrival)
    the link's; counts: the link's counters."""

    def __init__(self, link_name: str, drones: dict[str, dict[str, float]],
                 sources: dict[str, SourceFilter], autopilot: dict[str, int],
                 daemon_sysid: int, send: Callable, put: Callable, counts: Counter):
        self.link_name, self.drones, self.sources = link_name, drones, sources
        self.autopilot, self._daemon_sysid = autopilot, daemon_sysid
        self.send, self.put, self.counts = send, put, counts
        self._under_way: dict[str, dict] = {"fence": {}, "mission": {}}
        self._next_s: dict[str, dict[str, float]] = {"fence": {}, "mission": {}}
        self._mission_seen: dict[str, tuple[tuple[int, ...], float]] = {}  # seqs, when

    def on_message(self, name: str, msg, kind: str, arrival: float):
        """A message of name's autopilot: advance its reads."""
        for what, drones in self.drones.items():
            if name in drones:
                if what == "mission" and kind == "MISSION_CURRENT":
                    self._mission_moved(name, msg)
                self._step(what, name, msg, kind, arrival)

    def _step(self, what: str, name: str, msg, kind: str, arrival: float):
        """Advance the reading of this drone's own fence or mission: start one at lock and
        every poll period, feed it the autopilot's answers to the daemon, send its requests
        as the daemon; a finished read goes to the inbox (FenceReport, PlanReport)."""
        read = self._under_way[what].get(name)
        if read is None:
            if (arrival < self._next_s[what].get(name, 0.0)
                    or not self.sources[name].locked):
                return
            if any(self._under_way[other].get(name) is not None for other in self._under_way):
                return  # one transfer at a time, as the mission protocol keeps one
            if msg.get_msgbuf()[:1] == b"\xfe":
                self._done(what, name, None, f"MAVLink 1 link: reading a {what} needs "
                                "MAVLink 2 (the mission protocol's mission_type)", arrival)
                return
            source = self.sources[name]
            make = (fence.read_for if what == "fence" else plan.read_for)(
                self.autopilot.get(name))
            assert source.sysid is not None and source.compid is not None  # heard from
            read = self._under_way[what][name] = make(source.sysid, source.compid)
            replies = read.start(arrival)
        else:
            replies = []
            to_daemon = getattr(msg, "target_system", self._daemon_sysid) == self._daemon_sysid
            if kind in mission_protocol.MESSAGES and to_daemon:
                replies = read.on_message(msg, arrival)
            replies += read.tick(arrival)
        for reply in replies:
            self.send(reply, name, as_daemon=True)
        if read.done or read.failed:
            self._done(what, name, read, read.reason if read.failed else None, arrival)

    def _mission_moved(self, name: str, msg):
        """MISSION_CURRENT: read the mission again soon (MISSION_REREAD_S after the last
        read, not in a loop) when it points at an item the last read did not have: the
        plan changed (ArduCopter announces no change of plan)."""
        read = self._mission_seen.get(name)
        if read is None or self._under_way["mission"].get(name) is not None:
            return
        seqs, done_s = read
        if msg.seq not in seqs:
            next_s = self._next_s["mission"]
            next_s[name] = min(next_s.get(name, 0.0), done_s + MISSION_REREAD_S)

    def _done(self, what: str, name: str, read, reason: str | None, arrival: float):
        self._under_way[what][name] = None
        self._next_s[what][name] = arrival + self.drones[what][name]
        if what == "fence" and reason is None and read is not None and not read.enabled:
            reason = "FENCE_ENABLE is 0: the autopilot's fence is off"
        self.counts[f"{what}_reads" if reason is None else f"{what}_unreadable"] += 1
        items = tuple(read.items) if read is not None and reason is None else ()
        if reason is None:
            log.info("%s: %s's %s read: %d items", self.link_name, name, what, len(items))
        else:
            log.warning("%s: %s's %s not used: %s", self.link_name, name, what, reason)
        if what == "mission" and reason is None:
            self._mission_seen[name] = (tuple(item[0] for item in items), arrival)
        elif what == "mission":  # failed: poll only (a MAVLink 1 link fails each time)
            self._mission_seen.pop(name, None)
        params = tuple(sorted(read.params.items())) if read is not None else ()
        report = (FenceReport if what == "fence" else PlanReport)(items, params, reason)
        self.put(name, report, arrival)
