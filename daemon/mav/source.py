"""Which messages on a link come from the drone's autopilot.

A link carries more than the autopilot: a ground station's own frames (a tlog
records them, sysid 255), companions, gimbals, a stray vehicle, or garbage
that happens to decode. Telemetry is taken only from the configured
sysid/compid, or else from the first source that behaves like a vehicle's
autopilot: a vehicle type, an autopilot, and HEARTBEATs from the same
sysid/compid at an autopilot's pace: two successive gaps of 0.5 to 3 s
(autopilots beat at 1 Hz; one stray or fuzzed frame, or a flood of heartbeats
from a stranger at 10 Hz, does not lock the link). Heartbeats that come in a burst
(each within BURST_GAP_S of the last, the burst over within MAX_BURST_S: a PX4 or a
radio that sends them several at once) count as one; a longer run of them is a flood.
Everything else is ignored, counted by the caller, and a second vehicle on a link is
reported once. `tlog_vehicles` lists the vehicles a whole tlog holds (replay judges a
recording by all of it).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from daemon.mav import tlog
from daemon.mav.dialect import mavlink

log = logging.getLogger("uav_stca.source")

NOT_VEHICLES = {
    mavlink.MAV_TYPE_GCS,
    mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
    mavlink.MAV_TYPE_GIMBAL,
    mavlink.MAV_TYPE_ADSB,
    mavlink.MAV_TYPE_CAMERA,
}
BEAT_GAP_S = (0.5, 3.0)
BEATS_TO_LOCK = 2  # successive heartbeat gaps in BEAT_GAP_S
BURST_GAP_S = 0.05  # a heartbeat this soon after the last is the same burst
MAX_BURST_S = 0.3  # ... and a burst lasting longer is a flood, not an autopilot
FORGET_ABOVE = 1000  # would-be autopilots remembered before the stale ones are forgotten


class SourceFilter:
    """Locks onto one autopilot per link. `accepts(msg, now_s)` says whether to use it."""

    def __init__(self, sysid: int | None = None, compid: int | None = None, name: str = "",
                 siblings=()):
        """siblings: sysids of the other drones on a shared link (not "a second vehicle")."""
        self.sysid = sysid
        self.compid = compid
        self.name = name
        self._prefix = f"{name}: " if name else ""
        self._siblings = set(siblings) - {sysid}
        # per sender: (first beat of its last burst, its last beat, gaps in pace so far)
        self._first_beat: dict[tuple[int, int], tuple[float, float, int]] = {}
        self._forget_above = FORGET_ABOVE
        self._reported: set[tuple[int, int]] = set()

    @property
    def locked(self) -> bool:
        return self.sysid is not None and self.compid is not None

    @property
    def ignore_reason(self) -> str:
        """Why a message not accepted was ignored: before the autopilot was heard
        regularly ("before_lock"), or from another sender ("other_source")."""
        return "other_source" if self.locked else "before_lock"

    def accepts(self, msg, now_s: float) -> bool:
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if msg.get_type() == "HEARTBEAT":
            return self.accepts_heartbeat(*src, is_vehicle(msg.type, msg.autopilot), now_s)
        return self.accepts_source(*src)

    def accepts_heartbeat(self, sysid: int, compid: int, vehicle: bool, now_s: float) -> bool:
        """A HEARTBEAT from sysid/compid, of a vehicle's autopilot (vehicle) or not."""
        src = (sysid, compid)
        if vehicle:
            if not self.locked:
                self._candidate(src, now_s)
            elif (src != (self.sysid, self.compid) and src not in self._reported
                    and src[0] not in self._siblings):
                self._reported.add(src)
                log.warning("%sa second vehicle (sysid %d, compid %d) on this link is "
                            "ignored; listening to sysid %d compid %d", self._prefix, *src,
                            self.sysid, self.compid)
        return self.locked and src == (self.sysid, self.compid)

    def accepts_source(self, sysid: int, compid: int) -> bool:
        """For a message that is not a HEARTBEAT, known only by its sender's ids (a
        tlog frame not decoded): the same answer `accepts` would give."""
        return self.locked and (sysid, compid) == (self.sysid, self.compid)

    def _candidate(self, src, now_s: float):
        if self.sysid is not None and src[0] != self.sysid:
            return
        if self.compid is not None and src[1] != self.compid:
            return
        seen = self._first_beat.get(src)
        in_pace, paced = False, 0
        if seen is not None:
            burst, last, paced = seen
            if 0 <= now_s - last < BURST_GAP_S:  # the same burst
                self._first_beat[src] = (burst, now_s,
                                         0 if now_s - burst > MAX_BURST_S else paced)
                return
            in_pace = (BEAT_GAP_S[0] <= now_s - burst <= BEAT_GAP_S[1]
                       and last - burst <= MAX_BURST_S)
        paced = paced + 1 if in_pace else 0
        if paced >= BEATS_TO_LOCK:
            self.sysid, self.compid = src
            self._first_beat.clear()
            log.info("%slistening to the autopilot sysid %d compid %d", self._prefix, *src)
            return
        self._first_beat[src] = (now_s, now_s, paced)
        if len(self._first_beat) > self._forget_above:
            self._forget_stale(now_s)

    def _forget_stale(self, now_s: float):
        """A flood of would-be vehicles: forget those not heard for longer than a beat
        gap. Never anything fresher, so an autopilot beating at 1 Hz keeps its place
        whatever the flood; the sysid x compid space bounds what is left (65025)."""
        self._first_beat = {src: v for src, v in self._first_beat.items()
                            if now_s - v[1] <= BEAT_GAP_S[1]}
        # Amortised: look again only once the dict has doubled.
        self._forget_above = max(FORGET_ABOVE, 2 * len(self._first_beat))


def is_vehicle(mav_type: int, autopilot: int) -> bool:
    """A HEARTBEAT's type and autopilot: a vehicle's autopilot (not a GCS, companion, ...)."""
    return mav_type not in NOT_VEHICLES and autopilot != mavlink.MAV_AUTOPILOT_INVALID


@dataclass(frozen=True)
class TlogVehicle:
    """A vehicle's autopilot a tlog holds: its ids, its HEARTBEATs (how many, the record
    and time of the first), its GLOBAL_POSITION_INT records and its MAV_TYPE/MAV_AUTOPILOT."""

    sysid: int
    compid: int
    beats: int
    first_row: int
    first_time_s: float
    positions: int
    mav_type: int
    autopilot: int


def tlog_vehicles(ix, counts) -> list[TlogVehicle]:
    """Every sender of a tlog (daemon.mav.tlog.Index) whose HEARTBEATs say it is a
    vehicle's autopilot, in the order they were first heard; bad CRCs counted."""
    rows = np.flatnonzero(ix.msgid == mavlink.MAVLINK_MSG_ID_HEARTBEAT)
    fields, good = tlog.decode(ix, rows, mavlink.MAVLINK_MSG_ID_HEARTBEAT, counts)
    found: dict[tuple[int, int], list] = {}
    for row, mav_type, autopilot in zip(good.tolist(), fields["type"].tolist(),
                                        fields["autopilot"].tolist()):
        if not is_vehicle(mav_type, autopilot):
            continue
        src = (int(ix.sysid[row]), int(ix.compid[row]))
        entry = found.setdefault(src, [0, row, mav_type, autopilot])
        entry[0] += 1
    gpi = ix.msgid == mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
    out = []
    for (sysid, compid), (beats, first, mav_type, autopilot) in found.items():
        positions = int((gpi & (ix.sysid == sysid) & (ix.compid == compid)).sum())
        out.append(TlogVehicle(sysid, compid, beats, first, float(ix.time_s[first]), positions,
                               mav_type, autopilot))
    return sorted(out, key=lambda v: v.first_row)


def live_lock(ix, counts, sysid: int | None = None, compid: int | None = None
              ) -> tuple[int, int] | None:
    """The sender a live link's SourceFilter would have locked onto, reading the tlog's
    HEARTBEATs in time order (None: it never would)."""
    rows = np.flatnonzero(ix.msgid == mavlink.MAVLINK_MSG_ID_HEARTBEAT)
    fields, good = tlog.decode(ix, rows, mavlink.MAVLINK_MSG_ID_HEARTBEAT, counts)
    f = SourceFilter(sysid, compid)
    for row, mav_type, autopilot in zip(good.tolist(), fields["type"].tolist(),
                                        fields["autopilot"].tolist()):
        f.accepts_heartbeat(int(ix.sysid[row]), int(ix.compid[row]),
                            is_vehicle(mav_type, autopilot), float(ix.time_s[row]))
        if f.sysid is not None and f.compid is not None:  # locked
            return f.sysid, f.compid
    return None
