"""MAVLink fields to SI units, once, at the edge.

GLOBAL_POSITION_INT: lat/lon in 1e-7 deg, alt (MSL) and relative_alt in mm,
vx/vy/vz in cm/s in NED (vx north, vy east, vz down), hdg in cdeg (65535 =
unknown), time_boot_ms in ms. GPS_RAW_INT: h_acc/v_acc in mm, vel_acc in mm/s
(0 = not sent), eph/epv as dilution x 100 (65535 = unknown).
Everything after this module is metres, seconds, m/s, degrees and ENU.
"""

from __future__ import annotations

from dataclasses import dataclass

UINT16_UNKNOWN = 65535


@dataclass(frozen=True)
class Plot:
    """One position report of one drone, in SI units.

    time_boot_s: the autopilot's own clock (s since boot).
    lat_deg, lon_deg: WGS-84; alt_msl_m: altitude above mean sea level (m);
    alt_rel_m: altitude above home (m).
    vel_enu_mps: reported velocity (east, north, up) in m/s.
    heading_deg: 0..360 clockwise from north, or None when unknown.
    raw_lat, raw_lon: the integers as sent (lat = lon = 0 means no fix).
    """

    time_boot_s: float
    lat_deg: float
    lon_deg: float
    alt_msl_m: float
    alt_rel_m: float
    vel_enu_mps: tuple[float, float, float]
    heading_deg: float | None
    raw_lat: int
    raw_lon: int


def plot_from_global_position_int(msg) -> Plot:
    """Convert a GLOBAL_POSITION_INT message (pymavlink object or anything with
    its field names) to a `Plot`. NED cm/s becomes ENU m/s: east = vy, north =
    vx, up = -vz."""
    hdg = msg.hdg
    return Plot(
        time_boot_s=msg.time_boot_ms / 1000.0,
        lat_deg=msg.lat * 1e-7,
        lon_deg=msg.lon * 1e-7,
        alt_msl_m=msg.alt / 1000.0,
        alt_rel_m=msg.relative_alt / 1000.0,
        vel_enu_mps=(msg.vy / 100.0, msg.vx / 100.0, -msg.vz / 100.0),
        heading_deg=None if hdg == UINT16_UNKNOWN else hdg / 100.0,
        raw_lat=msg.lat,
        raw_lon=msg.lon,
    )


@dataclass(frozen=True)
class GpsAccuracy:
    """1-sigma accuracy the GPS reports, or None for what it does not send.

    horizontal_m, vertical_m: position; speed_mps: velocity. hdop, vdop: the
    dilutions (unitless), used with a configured range error when the
    accuracies are missing.
    """

    horizontal_m: float | None
    vertical_m: float | None
    speed_mps: float | None
    hdop: float | None
    vdop: float | None


def accuracy_from_gps_raw_int(msg) -> GpsAccuracy:
    """Convert GPS_RAW_INT's accuracy fields (mm, mm/s, dilution x 100) to SI."""

    def mm(name):
        value = getattr(msg, name, 0) or 0
        return value / 1000.0 if 0 < value < 0xFFFFFFFF else None

    def dop(name):
        value = getattr(msg, name, UINT16_UNKNOWN)
        return value / 100.0 if 0 < value < UINT16_UNKNOWN else None

    return GpsAccuracy(mm("h_acc"), mm("v_acc"), mm("vel_acc"), dop("eph"), dop("epv"))
