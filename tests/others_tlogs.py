"""Tlogs as other people's ground stations record them, made by the tests.

A `Vehicle` is one autopilot's traffic as a ground station logs it: its HEARTBEAT (at 1 Hz,
or in bursts, or at a SITL speed-up's pace), GPS_RAW_INT (no fix, then a 3-D fix), and
GLOBAL_POSITION_INT at 10 Hz: before the GPS fix an EKF without an origin reports a
position creeping away from 0/0 at about 0 m MSL, and, where asked, the EKF's datum step
(heights about 0 m MSL until its origin is set, then the site's); GPS_GLOBAL_ORIGIN and
HOME_POSITION once it has one; ATTITUDE at 10 Hz (what a real tlog is mostly made of).
`write` interleaves the ground station's own HEARTBEAT (sysid 255) and any number of
vehicles into one file, as a ground station flying several drones, a router or a swarm
log does. Positions come from `track(t) -> ((east, north, up), (ve, vn, vu))` in ENU
metres about ORIGIN.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import pymap3d

from daemon.mav.dialect import mavlink
from tests.mavlink_fixtures import ORIGIN, TlogWriter

GCS = (255, 190)


def still(east=0.0, north=0.0, up=0.0):
    return lambda t: ((east, north, up), (0.0, 0.0, 0.0))


def line(start, vel):
    return lambda t: (tuple(s + v * t for s, v in zip(start, vel)), tuple(vel))


@dataclass
class Vehicle:
    """One autopilot's traffic over [0, duration_s] (s after the log starts)."""

    track: object = field(default_factory=still)
    sysid: int = 1
    compid: int = 1
    duration_s: float = 60.0
    gps_fix_s: float = 0.0  # until then: no GPS fix, the position creeps from 0/0
    datum_s: float | None = None  # until then (after the fix): heights about 0 m MSL
    origin_msg_s: float | None = None  # GPS_GLOBAL_ORIGIN and HOME_POSITION sent then
    beat: str = "1hz"  # "1hz", "burst" (three within 5 ms, every 2 s), "fast" (0.2 s)
    gps_raw: bool = True
    positions: bool = True
    mav_type: int = mavlink.MAV_TYPE_QUADROTOR
    autopilot: int = mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    boot_s: float = 30.0  # its clock at the log's start
    origin: tuple = ORIGIN
    mode: int = 5  # ArduCopter's custom_mode (5 LOITER, 4 GUIDED, 3 AUTO)
    modes: tuple = ()  # ((from s, custom_mode), ...): the mode changed then

    def mode_at(self, t: float) -> int:
        return ([m for since, m in self.modes if since <= t] or [self.mode])[-1]

    def heartbeat_times(self):
        if self.beat == "burst":
            return [t + d for t in frange(0.3, self.duration_s, 2.0) for d in (0, 0.002, 0.004)]
        step = {"1hz": 1.0, "fast": 0.2}[self.beat]
        return list(frange(0.3, self.duration_s, step))

    def messages(self):
        """(time s, message) of everything it sends, in time order."""
        out = [(t, mavlink.MAVLink_heartbeat_message(
            self.mav_type, self.autopilot, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
            self.mode_at(t), mavlink.MAV_STATE_ACTIVE, 3)) for t in self.heartbeat_times()]
        for k, t in enumerate(frange(0.05, self.duration_s, 0.1)):
            out.append((t, mavlink.MAVLink_attitude_message(
                int((self.boot_s + t) * 1000), 0.01, -0.02, 1.5, 0.0, 0.0, 0.0)))
            if self.positions:
                out.append((t + 0.01, self.position(t)))
            if self.gps_raw and k % 2 == 0:
                out.append((t + 0.02, self.gps(t)))
        if self.origin_msg_s is not None:
            lat, lon, alt = (round(self.origin[0] * 1e7), round(self.origin[1] * 1e7),
                             round(self.origin[2] * 1000))
            out.append((self.origin_msg_s, mavlink.MAVLink_gps_global_origin_message(
                lat, lon, alt)))
            out.append((self.origin_msg_s + 0.01, mavlink.MAVLink_home_position_message(
                lat, lon, alt, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0)))
        return sorted(out, key=lambda m: m[0])

    def geodetic(self, t):
        (e, n, u), vel = self.track(t)
        lat, lon, alt = pymap3d.enu2geodetic(e, n, u, *self.origin)
        return lat, lon, alt, u, vel

    def position(self, t):
        lat, lon, alt, up, (ve, vn, vu) = self.geodetic(t)
        if t < self.gps_fix_s:  # an EKF with no origin: creeping from 0/0, heights ~0 m
            creep = 1e-7 * (1 + int(t * 10))  # a few cm per plot
            lat, lon, alt, up = creep, -creep, 0.05 + up, up
        elif self.datum_s is not None and t < self.datum_s:
            alt = up + 0.02  # heights about 0 m MSL: the EKF's datum not set yet
        return mavlink.MAVLink_global_position_int_message(
            int((self.boot_s + t) * 1000), round(lat * 1e7), round(lon * 1e7),
            round(alt * 1000), round(up * 1000), round(vn * 100), round(ve * 100),
            round(-vu * 100), 65535)

    def gps(self, t):
        lat, lon, alt, _, _ = self.geodetic(t)
        fixed = t >= self.gps_fix_s
        return mavlink.MAVLink_gps_raw_int_message(
            int((self.boot_s + t) * 1e6), 3 if fixed else 1, round(lat * 1e7) if fixed else 0,
            round(lon * 1e7) if fixed else 0, round(alt * 1000) if fixed else 0,
            121 if fixed else 9999, 200 if fixed else 9999, 0, 0, 10 if fixed else 0)


def frange(start, stop, step):
    n = max(int(math.floor((stop - start) / step + 1e-9)) + 1, 0)
    return (start + k * step for k in range(n))


def takeoff_command(t_s: float, height_m: float, sysid: int = 1):
    """The ground station's MAV_CMD_NAV_TAKEOFF to sysid, as a record for write(extra=)."""
    return (t_s, *GCS, mavlink.MAVLink_command_long_message(
        sysid, 1, mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0, height_m))


def climb(height_m: float, climb_mps: float = 1.5, start_s: float = 5.0, accel_mps2=1.0,
          then_mps: float = 0.0, east=0.0, north=0.0):
    """A take-off as ArduCopter flies one: on the ground until start_s, up at accel_mps2 to
    climb_mps, braking at accel_mps2 to stop at height_m; then_mps: instead of stopping there,
    climb on at that speed (a drone that climbs on through the ceiling)."""
    if not then_mps:  # too low to reach climb_mps before braking: up, then straight down
        climb_mps = min(climb_mps, math.sqrt(accel_mps2 * height_m))
    brake_at = height_m - climb_mps ** 2 / (2 * accel_mps2)

    def at(t):
        dt = t - start_s
        if dt <= 0:
            return (east, north, 0.0), (0.0, 0.0, 0.0)
        ramp = climb_mps / accel_mps2
        if dt < ramp:
            return (east, north, accel_mps2 * dt * dt / 2), (0.0, 0.0, accel_mps2 * dt)
        z = climb_mps * ramp / 2 + climb_mps * (dt - ramp)
        if then_mps or z < brake_at:
            return (east, north, z), (0.0, 0.0, climb_mps)
        t_brake = (brake_at - climb_mps * ramp / 2) / climb_mps + ramp
        b = dt - t_brake
        if b >= climb_mps / accel_mps2:
            return (east, north, height_m), (0.0, 0.0, 0.0)
        return ((east, north, brake_at + climb_mps * b - accel_mps2 * b * b / 2),
                (0.0, 0.0, climb_mps - accel_mps2 * b))
    return at


def write(path, vehicles, t0_unix, gcs=True, extra=()):
    """One tlog of the ground station's own heartbeat and every vehicle's traffic; extra:
    more records (t s, sysid, compid, message), the ground station's commands."""
    records = [(t, v.sysid, v.compid, m) for v in vehicles for t, m in v.messages()]
    records += list(extra)
    if gcs:
        end = max((v.duration_s for v in vehicles), default=0.0)
        records += [(t, *GCS, mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))
            for t in frange(0.0, end, 1.0)]
    records.sort(key=lambda r: r[0])
    with TlogWriter(path) as w:
        for t, sysid, compid, msg in records:
            w.write(t0_unix + t, msg, sysid, compid)
    return path
