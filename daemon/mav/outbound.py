"""Notices to MAVLink messages, at the edge: STATUSTEXT (chunked past 50
characters), and optionally COLLISION and ADSB_VEHICLE so that a ground
station's map shows the other drone as traffic. Nothing here is a command.

alerts/ words a notice and grades it; the MAVLink numbers for those words
(MAV_SEVERITY, MAV_COLLISION_THREAT_LEVEL) and STATUSTEXT's framing rules are here."""

from __future__ import annotations

import math

import pymap3d

from alerts.engine import PairDetails
from alerts.operator import Notice
from daemon.mav.dialect import mavlink
from daemon.tracking.geodesy import SiteOrigin
from daemon.tracking.tracker import TrackState

ADSB_FLAGS = (mavlink.ADSB_FLAGS_VALID_COORDS | mavlink.ADSB_FLAGS_VALID_ALTITUDE
              | mavlink.ADSB_FLAGS_VALID_HEADING | mavlink.ADSB_FLAGS_VALID_VELOCITY
              | mavlink.ADSB_FLAGS_VALID_CALLSIGN)
ICAO_BASE = 0xF10000  # synthetic addresses for the site's drones, one per name index
STATUSTEXT_LEN = 50  # characters of text in one STATUSTEXT
# A notice's severity word -> MAV_SEVERITY: QGroundControl pops up <= ERROR (3),
# Mission Planner shows <= WARNING (4).
MAV_SEVERITY = {"critical": mavlink.MAV_SEVERITY_CRITICAL, "warning": mavlink.MAV_SEVERITY_WARNING}
# An alert level (None: cleared) -> MAV_COLLISION_THREAT_LEVEL.
THREAT = {"warning": mavlink.MAV_COLLISION_THREAT_LEVEL_HIGH,
          "caution": mavlink.MAV_COLLISION_THREAT_LEVEL_LOW,
          None: mavlink.MAV_COLLISION_THREAT_LEVEL_NONE}


def statustext_chunks(text: str, chunk_id: int) -> list[tuple[bytes, int, int]]:
    """(text, id, chunk_seq) for STATUSTEXT: one message with id 0 when it fits
    in 50 characters, else MAVLink 2 chunks sharing a non-zero id."""
    data = text.encode("ascii", "replace")
    if len(data) <= STATUSTEXT_LEN:
        return [(data, 0, 0)]
    chunks = [data[i:i + STATUSTEXT_LEN] for i in range(0, len(data), STATUSTEXT_LEN)]
    return [(c, chunk_id, seq) for seq, c in enumerate(chunks)]


def statustext_messages(notice: Notice, chunk_id: int) -> list:
    return [mavlink.MAVLink_statustext_message(MAV_SEVERITY[notice.severity], text, msg_id, seq)
            for text, msg_id, seq in statustext_chunks(notice.text, chunk_id)]


def collision_message(notice: Notice, other_id: int):
    """COLLISION (#247): action REPORT only, threat level by alert level, and the
    time / altitude / horizontal minimum deltas of the predicted approach."""
    d = notice.details if isinstance(notice.details, PairDetails) else None  # of a pair only
    level = None if notice.kind == "clear" else notice.level
    return mavlink.MAVLink_collision_message(
        mavlink.MAV_COLLISION_SRC_MAVLINK_GPS_GLOBAL_INT, other_id,
        mavlink.MAV_COLLISION_ACTION_REPORT, THREAT[level],
        d.t_cpa_s if d else 0.0, d.cpa_vertical_m if d else 0.0,
        d.cpa_horizontal_m if d else 0.0)


def adsb_vehicle_message(other: TrackState, other_index: int, origin: SiteOrigin):
    """ADSB_VEHICLE (#246) for the other drone: position, altitude, velocity,
    its name as callsign, emitter type UAV."""
    assert other.pos_m is not None and other.vel_mps is not None  # a tracked drone
    e, n, u = other.pos_m
    lat, lon, alt = pymap3d.enu2geodetic(e, n, u, origin.lat_deg, origin.lon_deg,
                                         origin.alt_msl_m)
    ve, vn, vu = other.vel_mps
    heading = math.degrees(math.atan2(ve, vn)) % 360.0
    callsign = other.name.encode("ascii", "replace")[:8]
    return mavlink.MAVLink_adsb_vehicle_message(
        ICAO_BASE + other_index, round(float(lat) * 1e7), round(float(lon) * 1e7),
        mavlink.ADSB_ALTITUDE_TYPE_GEOMETRIC, round(float(alt) * 1000),
        round(heading * 100) % 36000, min(round(math.hypot(ve, vn) * 100), 65535),
        max(-32768, min(32767, round(vu * 100))), callsign, mavlink.ADSB_EMITTER_TYPE_UAV,
        min(int(other.age_s or 0), 255), ADSB_FLAGS, 0)
