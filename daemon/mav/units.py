"""MAVLink fields to SI units, once, at the edge.

GLOBAL_POSITION_INT: lat/lon in 1e-7 deg, alt (MSL) and relative_alt in mm,
vx/vy/vz in cm/s in NED (vx north, vy east, vz down), hdg in cdeg (65535 =
unknown), time_boot_ms in ms. GPS_RAW_INT: h_acc/v_acc in mm, vel_acc in mm/s
(0 = not sent), eph/epv as dilution x 100 (65535 = unknown), alt in mm MSL.
GPS_GLOBAL_ORIGIN and HOME_POSITION: latitude/longitude in 1e-7 deg, altitude in mm MSL.
Everything after this module is metres, seconds, m/s, degrees and ENU.
"""

from __future__ import annotations

import numpy as np

from daemon.tracking.observations import GpsAccuracy, OriginReport, Plot

UINT16_UNKNOWN = 65535


GLOBAL_POSITION_INT_FIELDS = ("time_boot_ms", "lat", "lon", "alt", "relative_alt", "vx", "vy",
                              "vz", "hdg")
GPS_RAW_INT_ACCURACY_FIELDS = ("h_acc", "v_acc", "vel_acc", "eph", "epv", "fix_type", "alt")


def plot_from_global_position_int(msg) -> Plot:
    """Convert a GLOBAL_POSITION_INT message (pymavlink object or anything with
    its field names) to a `Plot`. NED cm/s becomes ENU m/s: east = vy, north =
    vx, up = -vz."""
    return plot_from_fields(*(getattr(msg, f) for f in GLOBAL_POSITION_INT_FIELDS))


def plot_from_fields(time_boot_ms: int, lat: int, lon: int, alt: int, relative_alt: int,
                     vx: int, vy: int, vz: int, hdg: int) -> Plot:
    """GLOBAL_POSITION_INT's fields as sent (integers, MAVLink units) to a `Plot`."""
    return Plot(
        time_boot_s=time_boot_ms / 1000.0,
        lat_deg=lat * 1e-7,
        lon_deg=lon * 1e-7,
        alt_msl_m=alt / 1000.0,
        alt_rel_m=relative_alt / 1000.0,
        vel_enu_mps=(vy / 100.0, vx / 100.0, -vz / 100.0),
        heading_deg=None if hdg == UINT16_UNKNOWN else hdg / 100.0,
        raw_lat=lat,
        raw_lon=lon,
    )


def plots_from_columns(fields) -> list[Plot]:
    """Plots of many GLOBAL_POSITION_INT payloads decoded into arrays (daemon.mav.tlog):
    plot_from_fields' arithmetic, on arrays (the same IEEE operations on the same
    integers, so the same floats)."""
    ints = {f: fields[f].astype(np.int64) for f in GLOBAL_POSITION_INT_FIELDS}
    heading = [None if h == UINT16_UNKNOWN else h / 100.0 for h in ints["hdg"].tolist()]
    vel = zip((ints["vy"] / 100.0).tolist(), (ints["vx"] / 100.0).tolist(),
              (-ints["vz"] / 100.0).tolist())
    return list(map(Plot._make, zip(
        (ints["time_boot_ms"] / 1000.0).tolist(), (ints["lat"] * 1e-7).tolist(),
        (ints["lon"] * 1e-7).tolist(), (ints["alt"] / 1000.0).tolist(),
        (ints["relative_alt"] / 1000.0).tolist(), vel, heading,
        ints["lat"].tolist(), ints["lon"].tolist())))


def accuracy_from_gps_raw_int(msg) -> GpsAccuracy:
    """Convert GPS_RAW_INT's accuracy fields (mm, mm/s, dilution x 100), its fix type and
    its altitude (mm MSL) to SI. h_acc, v_acc and vel_acc are MAVLink 2 extensions: absent
    means not sent."""
    return accuracy_from_fields(getattr(msg, "h_acc", 0), getattr(msg, "v_acc", 0),
                                getattr(msg, "vel_acc", 0), getattr(msg, "eph", UINT16_UNKNOWN),
                                getattr(msg, "epv", UINT16_UNKNOWN), msg.fix_type, msg.alt)


def accuracy_from_fields(h_acc: int, v_acc: int, vel_acc: int, eph: int, epv: int,
                         fix_type: int | None = None, alt: int | None = None) -> GpsAccuracy:
    """GPS_RAW_INT's accuracy fields as sent to a `GpsAccuracy` (0 / max = not sent); with
    its fix type and altitude (mm MSL; 0 with no fix is not an altitude)."""

    def mm(value):
        value = value or 0
        return value / 1000.0 if 0 < value < 0xFFFFFFFF else None

    def dop(value):
        return value / 100.0 if 0 < value < UINT16_UNKNOWN else None

    alt_m = alt / 1000.0 if alt is not None and (alt or (fix_type or 0) >= 2) else None
    return GpsAccuracy(mm(h_acc), mm(v_acc), mm(vel_acc), dop(eph), dop(epv), fix_type, alt_m)


def accuracies_from_columns(fields) -> list[GpsAccuracy]:
    """GpsAccuracy of many GPS_RAW_INT payloads decoded into arrays (daemon.mav.tlog)."""
    columns = [fields[f].astype(np.int64).tolist() for f in GPS_RAW_INT_ACCURACY_FIELDS]
    return [accuracy_from_fields(*row) for row in zip(*columns)]


def origin_report(what: str, latitude: int, longitude: int, altitude: int) -> OriginReport:
    """GPS_GLOBAL_ORIGIN's or HOME_POSITION's place (1e-7 deg, mm MSL) in degrees and m."""
    return OriginReport(what, latitude * 1e-7, longitude * 1e-7, altitude / 1000.0)


def origin_reports_from_columns(what: str, fields) -> list[OriginReport]:
    """origin_report of many payloads decoded into arrays (daemon.mav.tlog)."""
    columns = [fields[f].astype(np.int64).tolist() for f in ("latitude", "longitude",
                                                              "altitude")]
    return [origin_report(what, *row) for row in zip(*columns)]
