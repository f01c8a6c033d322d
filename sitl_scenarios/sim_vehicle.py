"""A simulated drone as a MAVSDK server component: `--vehicles sim`.

Each SimVehicle is one MAVSDK instance of type AUTOPILOT with the action,
mission_raw and mavlink_direct server plugins, so a ground station (here the
runner's MAVSDK client) flies it as it would a real autopilot: upload a
mission, arm, start it. A kinematic model (sitl_scenarios.kinematics) flies
the mission; the vehicle publishes HEARTBEAT (MAVSDK's own) and
GLOBAL_POSITION_INT at rate_hz on every connection, optionally with GPS noise
and dropouts.

GLOBAL_POSITION_INT goes out through mavlink_direct with the vehicle's own
time_boot_ms: MAVSDK 4.1's telemetry_server sends time_boot_ms = 0, which no
real autopilot does and which would defeat the daemon's per-drone timing.
"""

from __future__ import annotations

import asyncio
import json
import logging
import math
import random
import time
from dataclasses import dataclass

import pymap3d

from sitl_scenarios.kinematics import Kinematic, corner_cut_m, step

log = logging.getLogger("uav_stca.sim")

MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_TAKEOFF, MAV_CMD_DO_CHANGE_SPEED = 16, 22, 178
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6
TICK_S = 0.02  # the kinematic model's step


@dataclass
class SimOptions:
    rate_hz: float = 10.0
    gps_noise_m: float = 0.0
    dropout_per_s: float = 0.0  # chance per second that the GPS goes quiet
    dropout_s: float = 2.0
    max_speed_mps: float = 12.0
    max_accel_mps2: float = 3.0
    seed: int = 0


class SimVehicle:
    """One drone. Site origin (lat, lon, alt MSL) defines ENU; home is ENU (e, n)."""

    def __init__(self, sysid: int, site, home_en_m, connections: list[str],
                 options: SimOptions | None = None):
        self.sysid = sysid
        self.site = site
        self.home = (home_en_m[0], home_en_m[1], 0.0)
        self.connections = connections
        self.options = options or SimOptions()
        self.state = Kinematic(list(self.home), [0.0, 0.0, 0.0], self.options.max_speed_mps,
                               self.options.max_accel_mps2)
        self.random = random.Random(self.options.seed * 1000 + sysid)
        self.mission: list = []
        self.armed = False
        self.flying_mission = False
        self.mission_done = asyncio.Event()
        self.boot_wall = time.time()
        self._quiet_until = 0.0

    async def run(self, stop: asyncio.Event):
        from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
        from mavsdk.asyncio.plugins.action_server import ActionServerAsync
        from mavsdk.asyncio.plugins.mavlink_direct_server import MavlinkDirectServerAsync
        from mavsdk.asyncio.plugins.mission_raw_server import MissionRawServerAsync
        from mavsdk.plugins.action_server import AllowableFlightModes

        cfg = Configuration.create_with_component_type(ComponentType.AUTOPILOT)
        cfg.system_id = self.sysid
        mavsdk = Mavsdk(cfg)
        try:
            server = await mavsdk.server_component()
            self.action = ActionServerAsync(server)
            self.missions = MissionRawServerAsync(server)
            self.direct = MavlinkDirectServerAsync(server)
            await self.action.set_armable(True, True)
            await self.action.set_disarmable(True, True)
            await self.action.set_allow_takeoff(True)
            await self.action.set_allowable_flight_modes(
                AllowableFlightModes(True, True, True, True, True, True, True))
            tasks = [asyncio.create_task(coro) for coro in (
                self._on_arm(), self._on_mode(), self._on_mission())]
            # Subscribe before anyone can hear the vehicle: a mission uploaded before
            # the subscription exists would be lost.
            await asyncio.sleep(0.2)
            for url in self.connections:
                await mavsdk.add_any_connection(url)
            try:
                await self._fly(stop)
            finally:
                for task in tasks:
                    task.cancel()
                await asyncio.gather(*tasks, return_exceptions=True)
        finally:
            mavsdk.destroy()

    # --- what the ground station asks ------------------------------------------

    async def _on_arm(self):
        async for _result, request in self.action.subscribe_arm_disarm():
            armed = bool(request.arm)
            if armed != self.armed:  # set_armed_state re-announces: act on changes only
                self.armed = armed
                await self.action.set_armed_state(armed)

    async def _on_mode(self):
        from mavsdk.plugins.action_server import FlightMode

        async for _result, mode in self.action.subscribe_flight_mode_change():
            if mode == FlightMode.MISSION and self.mission:
                self.flying_mission = True

    async def _on_mission(self):
        async for _result, plan in self.missions.subscribe_incoming_mission():
            self.mission = list(plan.mission_items)
            log.info("sysid %d: mission of %d items", self.sysid, len(self.mission))

    # --- flying ---------------------------------------------------------------------

    async def _fly(self, stop: asyncio.Event):
        index, speed, hold_until = 0, 5.0, None
        leg_from = list(self.state.pos_m)  # where the leg flown now began
        cut = (None, 0.0)  # ((index, speed) it is for, corner_cut_m): once per leg
        next_send = time.monotonic()
        last = time.monotonic()
        while not stop.is_set():
            now = time.monotonic()
            dt, last = now - last, now
            if self.armed and self.flying_mission and index < len(self.mission):
                item = self.mission[index]
                if item.command == MAV_CMD_DO_CHANGE_SPEED:
                    speed = item.param2 if item.param2 > 0 else speed
                    index = await self._complete(index)
                    continue
                target = self._target(item)
                if cut[0] != (index, speed):
                    cut = ((index, speed), self._corner_cut_m(index, leg_from, target, speed))
                arrived = step(self.state, target, speed, dt, self._stops_at(index), cut[1])
                if arrived and hold_until is None:
                    hold_until = now + (item.param1 if item.command == MAV_CMD_NAV_WAYPOINT
                                        else 0.0)
                if hold_until is not None and now >= hold_until:
                    hold_until, leg_from = None, target
                    index = await self._complete(index)
            elif self.armed:
                step(self.state, self.state.pos_m, 0.0, dt)  # hover: brake to a stop
            if index >= len(self.mission) and self.flying_mission:
                self.mission_done.set()
            if now >= next_send:
                next_send += 1.0 / self.options.rate_hz
                await self._send_position()
            await asyncio.sleep(TICK_S)

    def _corner_cut_m(self, index: int, leg_from, target, speed: float) -> float:
        """How close to the waypoint flown through at index the drone turns onto the
        next leg, as ArduCopter rounds the corner (kinematics.corner_cut_m)."""
        after = next((item for item in self.mission[index + 1:]
                      if item.command == MAV_CMD_NAV_WAYPOINT), None)
        if after is None:
            return 0.0
        return corner_cut_m(leg_from, target, self._target(after), speed,
                            self.state.max_accel_mps2)

    def _stops_at(self, index: int) -> bool:
        """Stop at the last waypoint, a takeoff and a hold; fly through the others."""
        item = self.mission[index]
        if item.command != MAV_CMD_NAV_WAYPOINT or item.param1 > 0:
            return True
        return not any(later.command == MAV_CMD_NAV_WAYPOINT
                       for later in self.mission[index + 1:])

    async def _complete(self, index: int) -> int:
        try:
            await self.missions.set_current_item_complete()
        except Exception as exc:  # the ground station may have gone; keep flying
            log.debug("sysid %d: set_current_item_complete: %s", self.sysid, exc)
        return index + 1

    def _target(self, item) -> list[float]:
        if item.command == MAV_CMD_NAV_TAKEOFF:
            return [self.state.pos_m[0], self.state.pos_m[1], float(item.z)]
        e, n, _ = pymap3d.geodetic2enu(item.x / 1e7, item.y / 1e7, self.site[2],
                                       *self.site)
        return [e, n, float(item.z)]

    async def _send_position(self):
        from mavsdk.plugins.mavlink_direct_server import MavlinkMessage

        now = time.time()
        opt = self.options
        if now < self._quiet_until:
            return
        if opt.dropout_per_s and self.random.random() < opt.dropout_per_s / opt.rate_hz:
            self._quiet_until = now + opt.dropout_s
            return
        noise = [self.random.gauss(0, opt.gps_noise_m) for _ in range(3)] if opt.gps_noise_m \
            else [0.0, 0.0, 0.0]
        e, n, u = (p + dn for p, dn in zip(self.state.pos_m, noise))
        lat, lon, alt = pymap3d.enu2geodetic(e, n, u, *self.site)
        ve, vn, vu = self.state.vel_mps
        fields = {
            "time_boot_ms": int((now - self.boot_wall) * 1000) + 1000,
            "lat": round(lat * 1e7), "lon": round(lon * 1e7),
            "alt": round(alt * 1000), "relative_alt": round(u * 1000),
            "vx": round(vn * 100), "vy": round(ve * 100), "vz": round(-vu * 100),
            "hdg": round(math.degrees(math.atan2(ve, vn)) % 360 * 100)
            if math.hypot(ve, vn) > 0.3 else 65535,
        }
        try:
            await self.direct.send_message(MavlinkMessage(
                "GLOBAL_POSITION_INT", self.sysid, 1, 0, 0, json.dumps(fields)))
        except Exception as exc:
            log.warning("sysid %d: position not sent: %s", self.sysid, exc)
