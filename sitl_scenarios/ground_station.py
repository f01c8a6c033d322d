"""A ground station flying a real ArduPilot or PX4 autopilot with MAVSDK, as an operator's
ground station would: ask for telemetry (ArduPilot), upload the route as a mission, wait
for the EKF's position (ArduPilot) or the health checks (PX4), arm, start the mission
(AUTO; PX4's Mission mode), and land at its end.

PX4 streams by the link's mode (its GCS link: GLOBAL_POSITION_INT, attitude, local
position and targets at about 50 Hz each, 366 messages/s); the ground station asks, for
its own link only, GLOBAL_POSITION_INT at 10 Hz as on ArduPilot and the other 50 Hz
streams at 2 Hz (SET_MESSAGE_INTERVAL), so that its tlog stays the size of an ArduPilot
flight's. PX4 has no SIM_STATE: a PX4 flight's closest approach is the telemetry's.

Stream rates: like Mission Planner or QGroundControl on ArduPilot, the ground
station asks for every stream (REQUEST_DATA_STREAM, 2 Hz) and GLOBAL_POSITION_INT
at 10 Hz (SET_MESSAGE_INTERVAL). It also asks for SIM_STATE at 10 Hz, the
simulator's truth, which the runner measures the closest approach from (a real
drone has no SIM_STATE; the daemon never uses it).
"""

from __future__ import annotations

import asyncio
import json
import logging
import time

from sitl_scenarios.scenario import DronePlan

log = logging.getLogger("uav_stca.gcs")

MAV_CMD_SET_MESSAGE_INTERVAL = 511
MSG_GLOBAL_POSITION_INT, MSG_SIM_STATE = 33, 108
# PX4's 50 Hz streams on a GCS link: ATTITUDE, ATTITUDE_QUATERNION, LOCAL_POSITION_NED,
# SERVO_OUTPUT_RAW, ATTITUDE_TARGET, POSITION_TARGET_LOCAL_NED.
PX4_FAST_STREAMS = (30, 31, 32, 36, 83, 85)
PX4_FAST_HZ = 2
MAV_DATA_STREAM_ALL = 0
EKF_POS_HORIZ_ABS, EKF_CONST_POS_MODE = 0x10, 0x80
ALL_STREAMS_HZ = 2
POSITION_HZ = 10


class Rendezvous:
    """Every ground station waits here until all are ready (so the drones start
    together, as the scenario's start delays assume)."""

    def __init__(self, parties: int):
        self.parties = parties
        self.arrived = 0
        self.event = asyncio.Event()

    async def wait(self):
        self.arrived += 1
        if self.arrived >= self.parties:
            self.event.set()
        await self.event.wait()


async def retry(what: str, call, attempts: int, pause_s: float = 1.0):
    """await call() until it returns, at most `attempts` times, pause_s seconds apart;
    the last failure is raised as a RuntimeError naming `what`."""
    for attempt in range(attempts):
        try:
            return await call()
        except Exception as exc:  # MAVSDK raises its own error per plugin
            if attempt == attempts - 1:
                raise RuntimeError(f"{what} failed {attempts} times: {exc}") from exc
            await asyncio.sleep(pause_s)


async def _system_with_sysid(mavsdk, sysid: int, timeout_s: float):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        for system in await mavsdk.get_systems():
            if await system.get_system_id() == sysid and await system.has_autopilot():
                return system
        await asyncio.sleep(0.2)
    raise RuntimeError(f"no autopilot with sysid {sysid} heard within {timeout_s:.0f} s")


async def request_streams(direct, sysid: int):
    """What a ground station asks an ArduPilot vehicle for on its link."""
    from mavsdk.plugins.mavlink_direct import MavlinkMessage

    await direct.send_message(MavlinkMessage("REQUEST_DATA_STREAM", 0, 0, sysid, 1, json.dumps(
        {"target_system": sysid, "target_component": 1, "req_stream_id": MAV_DATA_STREAM_ALL,
         "req_message_rate": ALL_STREAMS_HZ, "start_stop": 1})))
    for msg_id in (MSG_GLOBAL_POSITION_INT, MSG_SIM_STATE):
        await _set_interval(direct, sysid, msg_id, POSITION_HZ)


async def _set_interval(direct, sysid: int, msg_id: int, hz: float):
    from mavsdk.plugins.mavlink_direct import MavlinkMessage

    await direct.send_command(MavlinkMessage("COMMAND_LONG", 0, 0, sysid, 1, json.dumps(
        {"target_system": sysid, "target_component": 1,
         "command": MAV_CMD_SET_MESSAGE_INTERVAL, "confirmation": 0, "param1": msg_id,
         "param2": 1e6 / hz, "param3": 0, "param4": 0, "param5": 0, "param6": 0,
         "param7": 0})))


async def request_px4_rates(direct, sysid: int):
    """A PX4 GCS link's rates for this ground station's link (module docstring)."""
    await _set_interval(direct, sysid, MSG_GLOBAL_POSITION_INT, POSITION_HZ)
    for msg_id in PX4_FAST_STREAMS:
        await _set_interval(direct, sysid, msg_id, PX4_FAST_HZ)


async def wait_for_position(direct, timeout_s: float):
    """Until the EKF has an absolute horizontal position (arming and AUTO need it)."""
    async def ready():
        async for msg in direct.subscribe_message("EKF_STATUS_REPORT"):
            flags = json.loads(msg.fields_json)["flags"]
            if flags & EKF_POS_HORIZ_ABS and not flags & EKF_CONST_POS_MODE:
                return
    await asyncio.wait_for(ready(), timeout_s)


async def wait_for_health(telemetry, timeout_s: float):
    """Until PX4's health checks pass (arming is refused before)."""
    async def ready():
        async for ok in telemetry.subscribe_health_all_ok():
            if ok:
                return
    await asyncio.wait_for(ready(), timeout_s)


async def fly(plan: DronePlan, items, url: str, rendezvous: Rendezvous, *,
              boot_timeout_s: float = 120.0, flight_timeout_s: float = 120.0,
              on_mission_done=None, autopilot: str = "ardupilot", follower=None):
    """Fly one drone's scenario route on its autopilot ("ardupilot" or "px4"), reached at
    url (MAVSDK form); with a follower (sitl_scenarios.follow.Follower), its operator
    follows the daemon's advice as it comes."""
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        await mavsdk.add_any_connection(url)
        system = await _system_with_sysid(mavsdk, plan.sysid, boot_timeout_s)
        direct = MavlinkDirectAsync(system)
        mission, action = MissionRawAsync(system), ActionAsync(system)
        telemetry = TelemetryAsync(system)
        if autopilot == "ardupilot":
            await retry(f"{plan.name}: stream requests",
                         lambda: request_streams(direct, plan.sysid), 10)
        else:
            await retry(f"{plan.name}: stream rates",
                         lambda: request_px4_rates(direct, plan.sysid), 10)
        await retry(f"{plan.name}: mission upload", lambda: mission.upload_mission(items), 20)
        if autopilot == "ardupilot":
            await wait_for_position(direct, boot_timeout_s)
        else:
            await wait_for_health(telemetry, boot_timeout_s)
        log.info("%s: autopilot has a position; mission of %d items uploaded", plan.name,
                 len(items))
        await rendezvous.wait()
        await asyncio.sleep(plan.start_delay_s)
        # A few seconds after the EKF's position, the pre-arm checks may still refuse.
        await retry(f"{plan.name}: arm", action.arm, 30)
        await retry(f"{plan.name}: mission start", mission.start_mission, 10)
        log.info("%s: mission started", plan.name)
        end = time.monotonic() + flight_timeout_s
        operator = None
        if follower is not None:
            from sitl_scenarios.follow import Operator

            operator = Operator(direct, plan.sysid, autopilot, follower)
        checked = 0.0
        while True:
            if time.monotonic() - checked >= 0.5:
                checked = time.monotonic()
                if await mission.is_mission_finished():
                    break
            if time.monotonic() > end:
                raise RuntimeError(f"{plan.name}: mission not finished in {flight_timeout_s} s")
            if operator is not None:
                await operator.step(plan.name)
                if operator.left_mission:
                    break
            await asyncio.sleep(0.1 if operator is not None else 0.5)
        log.info("%s: %s; landing", plan.name,
                 "mission left" if operator is not None and operator.left_mission
                 else "mission done")
        if on_mission_done is not None:
            on_mission_done(plan.name)
        await retry(f"{plan.name}: land", action.land, 5)
        await _wait_disarmed(telemetry, 40.0)
    finally:
        mavsdk.destroy()


async def _wait_disarmed(telemetry, timeout_s: float):
    async def disarmed():
        async for armed in telemetry.subscribe_armed():
            if not armed:
                return
    try:
        await asyncio.wait_for(disarmed(), timeout_s)
    except asyncio.TimeoutError:
        log.warning("not disarmed %.0f s after landing was commanded", timeout_s)
