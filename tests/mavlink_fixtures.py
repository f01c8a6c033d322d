"""Real MAVLink messages and tlogs for tests, built with pymavlink.

Geometry helpers place drones by ENU offsets (m) from a site origin using
pymap3d, so tests speak metres while the messages carry 1e-7 deg and mm.
"""

from __future__ import annotations

import struct

import pymap3d

from daemon.mav.dialect import mavlink

ORIGIN = (-35.3632, 149.1652, 584.0)  # lat, lon, alt MSL: the SITL site


def sender(sysid=1, compid=1):
    return mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)


def gpi(time_boot_ms, east_m=0.0, north_m=0.0, up_m=10.0, vel_enu=(0.0, 0.0, 0.0),
        hdg_cdeg=65535, origin=ORIGIN, lat_lon=None):
    """A GLOBAL_POSITION_INT at an ENU offset from the origin (or raw lat/lon ints)."""
    if lat_lon is None:
        lat, lon, alt = pymap3d.enu2geodetic(east_m, north_m, up_m, *origin)
        lat_i, lon_i = round(lat * 1e7), round(lon * 1e7)
    else:
        lat_i, lon_i = lat_lon
        alt = origin[2] + up_m
    ve, vn, vu = vel_enu
    return mavlink.MAVLink_global_position_int_message(
        int(time_boot_ms), lat_i, lon_i, round(alt * 1000), round(up_m * 1000),
        round(vn * 100), round(ve * 100), round(-vu * 100), hdg_cdeg)


def heartbeat(vehicle=True):
    if vehicle:
        return mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 0, 3)
    return mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)


def packed(msg, sysid=1, compid=1) -> bytes:
    """The frame bytes, with the header fields (src ids) a receiver sees."""
    return msg.pack(sender(sysid, compid))


def decoded(msg, sysid=1, compid=1):
    """The message as a receiver decodes it (with srcSystem/srcComponent)."""
    return mavlink.MAVLink(None).decode(bytearray(packed(msg, sysid, compid)))


class TlogWriter:
    """Writes a tlog: 8-byte big-endian microseconds, then the raw frame."""

    def __init__(self, path):
        self.f = open(path, "wb")

    def write(self, t_unix_s: float, msg, sysid=1, compid=1):
        self.f.write(struct.pack(">Q", round(t_unix_s * 1e6)) + packed(msg, sysid, compid))

    def raw(self, t_unix_s: float, data: bytes):
        self.f.write(struct.pack(">Q", round(t_unix_s * 1e6)) + data)

    def close(self):
        self.f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def straight_flight(path, t0_unix, start_enu, vel_enu, duration_s, rate_hz=10.0,
                    boot_offset_s=100.0, sysid=1, latency_s=0.01):
    """A tlog of a drone flying a straight line at constant velocity, with a
    HEARTBEAT at 1 Hz. Returns the path."""
    def track(t):
        return [s + v * t for s, v in zip(start_enu, vel_enu)], vel_enu

    return flight(path, t0_unix, track, duration_s, rate_hz, sysid,
                  boot_offset_s=boot_offset_s, latency_s=latency_s)


def sim_state(east_m=0.0, north_m=0.0, up_m=10.0, origin=ORIGIN):
    """A SIM_STATE (the simulator's truth) at an ENU offset from the origin."""
    lat, lon, alt = pymap3d.enu2geodetic(east_m, north_m, up_m, *origin)
    return mavlink.MAVLink_sim_state_message(
        1, 0, 0, 0, 0, 0, 0, 0, 0, -9.8, 0, 0, 0, lat, lon, alt, 0, 0, 0, 0, 0,
        round(lat * 1e7), round(lon * 1e7))


def flight(path, t0_unix, track, duration_s, rate_hz=10.0, sysid=1, truth=None,
           telemetry_until_s=None, boot_offset_s=100.0, latency_s=0.01):
    """A tlog of a drone along track(t) -> ((east, north, up), (ve, vn, vu)): HEARTBEAT at
    1 Hz, GLOBAL_POSITION_INT at rate_hz (until telemetry_until_s), and with truth(t) ->
    (east, north, up) also SIM_STATE, as SITL sends. Returns the path."""
    n = int(duration_s * rate_hz)
    with TlogWriter(path) as w:
        for k in range(n + 1):
            t = k / rate_hz
            if k % int(rate_hz) == 0:
                w.write(t0_unix + t, heartbeat(), sysid)
            pos, vel = track(t)
            if telemetry_until_s is None or t <= telemetry_until_s:
                w.write(t0_unix + t + latency_s,
                        gpi((boot_offset_s + t) * 1000, *pos, vel_enu=vel), sysid)
            if truth is not None:
                w.write(t0_unix + t + 0.01, sim_state(*truth(t)), sysid)
    return path


COPTER_AUTO, COPTER_GUIDED = 3, 4


def heartbeat_mode(custom_mode, autopilot=None, mav_type=None):
    """An ArduCopter HEARTBEAT in a flight mode (custom_mode: 3 AUTO, 4 GUIDED)."""
    return mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_QUADROTOR if mav_type is None else mav_type,
        mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA if autopilot is None else autopilot,
        mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode, mavlink.MAV_STATE_ACTIVE, 3)


def position_target(east_m, north_m, up_m, frame=0, type_mask=0xFDF8, origin=ORIGIN,
                    time_boot_ms=0):
    """POSITION_TARGET_GLOBAL_INT at an ENU offset; frame 0/5: alt MSL, 3/6: above home
    (home at the origin's altitude, as gpi puts it)."""
    lat, lon, alt = pymap3d.enu2geodetic(east_m, north_m, up_m, *origin)
    if frame in (3, 6):
        alt = up_m
    return mavlink.MAVLink_position_target_global_int_message(
        int(time_boot_ms), frame, type_mask, round(lat * 1e7), round(lon * 1e7), float(alt),
        0, 0, 0, 0, 0, 0, 0, 0)


def nav_controller(target_bearing_deg, wp_dist_m):
    return mavlink.MAVLink_nav_controller_output_message(
        0.0, 0.0, int(target_bearing_deg), int(target_bearing_deg), int(wp_dist_m), 0.0, 0.0, 0.0)


def mission_current(seq, total):
    return mavlink.MAVLink_mission_current_message(seq, total, 3, 1)
