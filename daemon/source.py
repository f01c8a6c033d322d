"""Which messages on a link come from the drone's autopilot.

A link carries more than the autopilot: a ground station's own frames (a tlog
records them, sysid 255), companions, gimbals, or a stray vehicle. Telemetry is
taken only from the configured sysid/compid, or else from the first vehicle
that sends a HEARTBEAT (not a ground station, not an autopilot-less
component); everything else is counted and ignored.
"""

from __future__ import annotations

from daemon.mavlink_io import mavlink

NOT_VEHICLES = {
    mavlink.MAV_TYPE_GCS,
    mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
    mavlink.MAV_TYPE_GIMBAL,
    mavlink.MAV_TYPE_ADSB,
    mavlink.MAV_TYPE_CAMERA,
}


class SourceFilter:
    """Locks onto one autopilot per link. `accepts(msg)` says whether to use it."""

    def __init__(self, sysid: int | None = None, compid: int | None = None):
        self.sysid = sysid
        self.compid = compid

    @property
    def locked(self) -> bool:
        return self.sysid is not None and self.compid is not None

    def accepts(self, msg) -> bool:
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if not self.locked and msg.get_type() == "HEARTBEAT" and self._is_vehicle(msg):
            if self.sysid is None or self.sysid == src[0]:
                if self.compid is None or self.compid == src[1]:
                    self.sysid, self.compid = src
        return self.locked and src == (self.sysid, self.compid)

    @staticmethod
    def _is_vehicle(msg) -> bool:
        return msg.type not in NOT_VEHICLES and msg.autopilot != mavlink.MAV_AUTOPILOT_INVALID
