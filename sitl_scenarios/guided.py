"""GUIDED flights on real ArduCopter SITL, flown as a companion or a ground station flies
them with pymavlink (not as a mission): a take-off to a height (MAV_CMD_NAV_TAKEOFF), and
circles flown by streamed position + velocity setpoints (SET_POSITION_TARGET_GLOBAL_INT,
as orbit scripts do). Each drone's ground-station link is recorded (sitl_scenarios.relay:
both directions, MAVProxy-style), so the tlogs hold the take-off command and the stream as
the autopilot reported them.

    python -m sitl_scenarios.guided takeoff DIR [--height-m 4] [--climb-mps 1.5] [--climb-on-m 20]
    python -m sitl_scenarios.guided circles DIR [--r1 8 --v1 3 --r2 20 --v2 -4]

takeoff: one drone takes off to --height-m at WPNAV_SPEED_UP --climb-mps and hovers 10 s.
circles: two drones take off to 8 m on their circles about one centre and fly them, a
positive speed counterclockwise, for --seconds. DIR gets drone1.tlog (drone2.tlog).
"""

from __future__ import annotations

import argparse
import math
import threading
import time
from pathlib import Path

import pymap3d

from daemon.mav.dialect import mavlink, mavutil
from sitl_scenarios.ardupilot import Autopilot, Home, find_arducopter, free_instances
from sitl_scenarios.relay import TcpRelay

HOME = Home(-35.3632621, 149.1652374, 584.0)
GUIDED = 4
POS_VEL_MASK = 0b0000_1100_0000  # position and velocity set; acceleration, yaw ignored
POS_MASK = 0b0000_1111_1000  # the position alone
# The intent messages, asked for as the daemon's link asks (daemon.service.live)
INTENT_IDS = (mavlink.MAVLINK_MSG_ID_POSITION_TARGET_GLOBAL_INT,
              mavlink.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT, mavlink.MAVLINK_MSG_ID_MISSION_CURRENT)
INTENT_HZ = 2.0


class GuidedDrone:
    """One SITL copter and its recorded ground-station link, flown in GUIDED."""

    def __init__(self, binary: str, instance: int, sysid: int, home_enu_m, folder: Path,
                 name: str):
        lat, lon, _ = pymap3d.enu2geodetic(*home_enu_m, 0.0, HOME.lat_deg, HOME.lon_deg,
                                           HOME.alt_msl_m)
        self.home_m = home_enu_m
        self.sysid = sysid
        self.autopilot = Autopilot(binary, instance, sysid,
                                   Home(float(lat), float(lon), HOME.alt_msl_m),
                                   folder / f"{name}-sitl").start()
        self.relay = TcpRelay(("127.0.0.1", self.autopilot.serial0_port),
                              folder / f"{name}.tlog").start()
        self.gcs = mavutil.mavlink_connection(f"tcp:127.0.0.1:{self.relay.port}",
                                              source_system=255, source_component=190)
        self._stop = threading.Event()
        self._beat = threading.Thread(target=self._heartbeats, daemon=True)

    def _heartbeats(self):
        while not self._stop.wait(1.0):
            self.gcs.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID,
                                        0, 0, 0)

    def command(self, command: int, *params, timeout_s: float = 3.0) -> bool:
        self.gcs.mav.command_long_send(self.sysid, 1, command, 0,
                                       *(list(params) + [0] * (7 - len(params))))
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            ack = self.gcs.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.5)
            if ack is not None and ack.command == command:
                return ack.result == mavlink.MAV_RESULT_ACCEPTED
        return False

    def param(self, name: str, value: float):
        self.gcs.mav.param_set_send(self.sysid, 1, name.encode(), value,
                                    mavlink.MAV_PARAM_TYPE_REAL32)
        self.gcs.recv_match(type="PARAM_VALUE", blocking=True, timeout=3)

    def ready(self, timeout_s: float = 120.0):
        """Heard, streaming (all at 2 Hz, positions at 10 Hz, as a ground station asks), and
        with a GPS position."""
        assert self.gcs.wait_heartbeat(timeout=30) is not None
        self._beat.start()
        self.gcs.mav.request_data_stream_send(self.sysid, 1, mavlink.MAV_DATA_STREAM_ALL, 2, 1)
        self.gcs.mav.request_data_stream_send(self.sysid, 1, mavlink.MAV_DATA_STREAM_POSITION,
                                              10, 1)
        for msgid in INTENT_IDS:  # as the daemon asks for them (intent_rate_hz)
            self.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, msgid, 1e6 / INTENT_HZ)
        # The simulator's truth, for `uav-stca evaluate` (as the scenarios' ground stations)
        self.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_SIM_STATE,
                     1e5)
        self.wait("GLOBAL_POSITION_INT", lambda m: m.lat != 0, timeout_s)

    def wait(self, kind: str, test, timeout_s: float):
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            msg = self.gcs.recv_match(type=kind, blocking=True, timeout=0.5)
            if msg is not None and test(msg):
                return msg
        raise RuntimeError(f"no {kind} as waited for within {timeout_s} s")

    def take_off(self, height_m: float, timeout_s: float = 90.0):
        """GUIDED, armed (asked again until it arms), MAV_CMD_NAV_TAKEOFF to height_m."""
        end = time.monotonic() + timeout_s
        while True:
            self.gcs.mav.set_mode_send(self.sysid, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                                       GUIDED)
            if self.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1):
                break
            if time.monotonic() > end:
                raise RuntimeError("the copter would not arm")
            time.sleep(1)
        assert self.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, height_m)

    def drain(self, seconds: float):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.gcs.recv_match(blocking=True, timeout=0.2)

    def setpoint(self, enu_m, vel_enu_mps, t_ms: int, position_only: bool = False):
        lat, lon, _ = pymap3d.enu2geodetic(*enu_m[:2], 0.0, HOME.lat_deg, HOME.lon_deg,
                                           HOME.alt_msl_m)
        ve, vn, vu = vel_enu_mps
        self.gcs.mav.set_position_target_global_int_send(
            t_ms, self.sysid, 1, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            POS_MASK if position_only else POS_VEL_MASK,
            round(float(lat) * 1e7), round(float(lon) * 1e7), float(enu_m[2]), vn, ve, -vu,
            0, 0, 0, 0, 0)

    def close(self):
        self._stop.set()
        try:
            self.command(mavlink.MAV_CMD_NAV_LAND, timeout_s=1.0)
        except Exception:  # noqa: BLE001 - closing: whatever state the link is in
            pass
        self.relay.stop()
        self.autopilot.stop()


def takeoff(folder: Path, height_m: float, climb_mps: float, hover_s: float = 10.0,
            climb_on_m: float | None = None):
    """climb_on_m: after the take-off, a position target that high above home at once (a
    climb on, through whatever ceiling is in between)."""
    binary = find_arducopter()
    drone = GuidedDrone(binary, free_instances(1)[0], 1, (0.0, 0.0), folder, "drone1")
    try:
        drone.ready()
        drone.param("WPNAV_SPEED_UP", climb_mps * 100)
        drone.take_off(height_m)
        drone.wait("GLOBAL_POSITION_INT", lambda m: m.relative_alt > (height_m - 0.2) * 1000, 60)
        if climb_on_m is not None:
            drone.setpoint((0.0, 0.0, climb_on_m), (0.0, 0.0, 0.0), 0, position_only=True)
            drone.wait("GLOBAL_POSITION_INT",
                       lambda m: m.relative_alt > (climb_on_m - 0.5) * 1000, 60)
        drone.drain(hover_s)
    finally:
        drone.close()


def circles(folder: Path, rings, seconds: float, height_m: float = 8.0,
            position_only: bool = False, lead_s: float = 0.0):
    """rings: (radius m, speed m/s: + counterclockwise) per drone, about (0, 0);
    position_only: position targets alone (no velocity), lead_s ahead of where the drone
    should be (a companion streaming a moving target)."""
    binary = find_arducopter()
    instances = free_instances(len(rings))
    drones = [GuidedDrone(binary, instances[k], k + 1, (r, 0.0), folder, f"drone{k + 1}")
              for k, (r, _) in enumerate(rings)]
    try:
        for d in drones:
            d.ready()
        for d in drones:
            d.take_off(height_m)
        for d in drones:
            d.wait("GLOBAL_POSITION_INT", lambda m: m.relative_alt > (height_m - 0.3) * 1000, 60)
        start = time.monotonic()
        while time.monotonic() - start < seconds:
            t = time.monotonic() - start
            for d, (r, v) in zip(drones, rings):
                a = v * (t + lead_s) / r  # each starts at bearing east (angle 0), on its circle
                pos = (r * math.cos(a), r * math.sin(a), height_m)
                vel = (-v * math.sin(a), v * math.cos(a), 0.0)
                d.setpoint(pos, vel, int(t * 1000), position_only)
                while d.gcs.recv_match(blocking=False) is not None:
                    pass
            time.sleep(0.1)
    finally:
        for d in drones:
            d.close()


def main():
    parser = argparse.ArgumentParser(prog="python -m sitl_scenarios.guided")
    parser.add_argument("flight", choices=["takeoff", "circles"])
    parser.add_argument("folder")
    parser.add_argument("--height-m", type=float, default=4.0)
    parser.add_argument("--climb-mps", type=float, default=1.5)
    parser.add_argument("--r1", type=float, default=8.0)
    parser.add_argument("--v1", type=float, default=3.0)
    parser.add_argument("--r2", type=float, default=20.0)
    parser.add_argument("--v2", type=float, default=-4.0)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--climb-on-m", type=float, default=None,
                        help="takeoff: then climb on to this height above home at once")
    parser.add_argument("--position-only", action="store_true",
                        help="circles: stream position targets alone (no velocity)")
    parser.add_argument("--lead-s", type=float, default=0.0,
                        help="circles: each target this far ahead of the drone's place (s)")
    args = parser.parse_args()
    folder = Path(args.folder)
    folder.mkdir(parents=True, exist_ok=True)
    if args.flight == "takeoff":
        takeoff(folder, args.height_m, args.climb_mps, climb_on_m=args.climb_on_m)
    else:
        circles(folder, [(args.r1, args.v1), (args.r2, args.v2)], args.seconds,
                position_only=args.position_only, lead_s=args.lead_s)


if __name__ == "__main__":
    main()
