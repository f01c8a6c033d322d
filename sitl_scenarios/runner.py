"""Fly a scenario as ground stations would, record one tlog per drone link,
measure the closest approach, and (with check) run the live daemon on it.

`--vehicles sim`: each drone is a SimVehicle (a MAVSDK autopilot server
component with a kinematic model). The runner's MAVSDK client per drone
connects, uploads the route as a mission (MissionRaw: TAKEOFF, DO_CHANGE_SPEED,
WAYPOINTs), arms after the start delay, starts the mission and waits for its
end. Each vehicle also sends its telemetry to a recorder (the tlog) and, when
checking, to the live daemon.
"""

from __future__ import annotations

import asyncio
import json
import logging
import os
import shutil
import socket
import struct
import threading
import time
from pathlib import Path

import pymap3d

from sitl_scenarios.measure import check_outcome, closest_approach, warning_lead_s
from sitl_scenarios.player import free_udp_port
from sitl_scenarios.scenario import Scenario
from sitl_scenarios.sim_vehicle import (
    MAV_CMD_DO_CHANGE_SPEED,
    MAV_CMD_NAV_TAKEOFF,
    MAV_CMD_NAV_WAYPOINT,
    MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    SimOptions,
    SimVehicle,
)

log = logging.getLogger("uav_stca.runner")
LINGER_S = 4.0  # after the last mission ends: the daemon's clear, the recorder's tail


class NoSitl(Exception):
    """The requested SITL is not installed here."""



class Recorder:
    """A ground station's tlog of one link: 8-byte big-endian µs, then the frame."""

    def __init__(self, path: Path, port: int):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.sock.settimeout(0.1)
        self.file = open(path, "wb")
        self._stop = threading.Event()
        self.frames = 0
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        while not self._stop.is_set():
            try:
                data = self.sock.recv(65535)
            except (TimeoutError, OSError):
                continue
            # One datagram holds whole frames (MAVSDK sends one message per datagram).
            self.file.write(struct.pack(">Q", int(time.time() * 1e6)) + data)
            self.frames += 1

    def close(self):
        self._stop.set()
        self.thread.join(2)
        self.sock.close()
        self.file.close()


def mission_items(plan, site):
    """The route as MissionRaw items: takeoff, speed, waypoints (hold in param1)."""
    from mavsdk.plugins.mission_raw import MissionItem

    def item(seq, command, p1=0.0, p2=0.0, lat=0, lon=0, z=0.0):
        return MissionItem(seq, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, command, 1 if seq == 0 else 0,
                           1, p1, p2, 0.0, float("nan"), lat, lon, z, 0)

    items = [item(0, MAV_CMD_NAV_TAKEOFF, z=plan.route[0].height_m),
             item(1, MAV_CMD_DO_CHANGE_SPEED, 1.0, plan.speed_mps)]
    for w in plan.route:
        lat, lon, _ = pymap3d.enu2geodetic(w.east_m, w.north_m, 0.0, *site)
        items.append(item(len(items), MAV_CMD_NAV_WAYPOINT, w.hold_s,
                          lat=round(lat * 1e7), lon=round(lon * 1e7), z=w.height_m))
    return items


async def _ground_station(plan, site, port: int, timeout_s: float, vehicle: SimVehicle):
    """Fly one drone as a ground station would, with MAVSDK."""
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync

    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        await mavsdk.add_any_connection(f"udpout://127.0.0.1:{port}")
        system = await mavsdk.first_autopilot(30.0)
        if system is None:
            raise RuntimeError(f"{plan.name}: no autopilot heard on udp port {port}")
        mission = MissionRawAsync(system)
        await _upload(mission, mission_items(plan, site))
        await asyncio.sleep(plan.start_delay_s)
        await ActionAsync(system).arm()
        await mission.start_mission()
        for _ in range(5):  # a lost command on a loaded machine: ask again
            await asyncio.sleep(1.0)
            if vehicle.flying_mission:
                break
            await mission.start_mission()
        log.info("%s: mission started", plan.name)
        await asyncio.wait_for(vehicle.mission_done.wait(), timeout_s)
        log.info("%s: mission done", plan.name)
    finally:
        mavsdk.destroy()


async def _upload(mission, items, attempts: int = 10):
    """Upload, retrying while the client has not yet learnt the autopilot's
    capabilities (MAVSDK answers INT_MESSAGES_NOT_SUPPORTED until AUTOPILOT_VERSION)."""
    from mavsdk.plugins.mission_raw import MissionRawError

    for attempt in range(attempts):
        try:
            return await mission.upload_mission(items)
        except MissionRawError as exc:
            if attempt == attempts - 1 or "INT_MESSAGES_NOT_SUPPORTED" not in str(exc):
                raise
            await asyncio.sleep(0.5)


async def _fly_sim(scenario: Scenario, gcs_ports, rec_ports, daemon_ports, rate_hz=None):
    stop = asyncio.Event()
    vehicles = []
    for k, plan in enumerate(scenario.drones):
        conns = [f"udpin://127.0.0.1:{gcs_ports[k]}", f"udpout://127.0.0.1:{rec_ports[k]}"]
        if daemon_ports:
            conns.append(f"udpout://127.0.0.1:{daemon_ports[k]}")
        options = SimOptions(rate_hz=rate_hz or plan.rate_hz, gps_noise_m=plan.gps_noise_m,
                             dropout_per_s=plan.dropout_per_s, dropout_s=plan.dropout_s)
        vehicles.append(SimVehicle(plan.sysid, scenario.site, plan.home_en_m, conns, options))
    runs = [asyncio.create_task(v.run(stop)) for v in vehicles]
    try:
        await asyncio.gather(*(
            _ground_station(plan, scenario.site, gcs_ports[k], scenario.duration_s, vehicles[k])
            for k, plan in enumerate(scenario.drones)))
        await asyncio.sleep(LINGER_S)
    finally:
        stop.set()
        await asyncio.gather(*runs, return_exceptions=True)


def find_sitl(vehicles: str, sitl_binary: str | None) -> str:
    """The SITL binary for ardupilot / px4, or NoSitl with what to do."""
    if vehicles == "ardupilot":
        path = sitl_binary or os.environ.get("ARDUPILOT_SITL") or shutil.which("arducopter")
        what = "ArduPilot SITL (arducopter): give --sitl-binary PATH or set $ARDUPILOT_SITL"
    else:
        path = sitl_binary or os.environ.get("PX4_SITL") or shutil.which("px4")
        what = "PX4 SITL (px4): give --sitl-binary PATH or set $PX4_SITL"
    if not path or not Path(path).exists():
        raise NoSitl(f"{what}; none is installed here")
    return path


def run_scenario(scenario: Scenario, record_dir: Path, vehicles: str = "sim",
                 check: bool = False, sitl_binary: str | None = None,
                 rate_hz: float | None = None) -> dict:
    """Fly it, record it, measure it; with check, the live daemon listens and its
    events are checked against the expected outcome. Returns the result dict."""
    if vehicles == "sim":
        try:
            import mavsdk  # noqa: F401
        except ImportError as exc:
            raise NoSitl("--vehicles sim needs MAVSDK: pip install 'uav-stca[sim]'") from exc
    else:
        find_sitl(vehicles, sitl_binary)
        raise NoSitl(f"--vehicles {vehicles}: flying real SITL from this runner is not "
                     "implemented yet; record with the SITL's own tools and use `replay-check`")
    record_dir.mkdir(parents=True, exist_ok=True)
    n = len(scenario.drones)
    gcs_ports = [free_udp_port() for _ in range(n)]
    rec_ports = [free_udp_port() for _ in range(n)]
    daemon_ports = [free_udp_port() for _ in range(n)] if check else None
    recorders = [Recorder(record_dir / f"{p.name}.tlog", rec_ports[k])
                 for k, p in enumerate(scenario.drones)]
    daemon = _LiveDaemon(scenario, daemon_ports) if check else None
    try:
        asyncio.run(_fly_sim(scenario, gcs_ports, rec_ports, daemon_ports, rate_hz))
    finally:
        for r in recorders:
            r.close()
        if daemon is not None:
            daemon.stop()
    names = [p.name for p in scenario.drones]
    cpa = closest_approach(str(record_dir / f"{names[0]}.tlog"),
                           str(record_dir / f"{names[1]}.tlog"))
    result = {"scenario": scenario.name, "vehicles": vehicles, "closest_approach": cpa,
              "tlogs": [f"{name}.tlog" for name in names]}
    if daemon is not None:
        pair = tuple(names[:2])
        result["live"] = {
            "events": daemon.events,
            "problems": check_outcome(scenario.expected, daemon.events, cpa, pair)
            if cpa else ["no closest approach measured: the recording is empty"],
            "warning_lead_s": warning_lead_s(daemon.events, cpa, pair) if cpa else None}
    (record_dir / "closest_approach.json").write_text(json.dumps(
        {k: v for k, v in result.items() if k != "live"}, indent=1) + "\n")
    return result


class _LiveDaemon:
    """The real live service, in this process, listening on one UDP port per drone."""

    def __init__(self, scenario: Scenario, ports):
        from daemon.config import config_from_dict
        from daemon.service import Service

        doc = {"scan": {"interval_s": 0.25},
               "model": {"horizontal_m": scenario.expected.horizontal_m,
                         "vertical_m": scenario.expected.vertical_m},
               "drones": [{"name": p.name, "url": f"udpin:127.0.0.1:{ports[k]}",
                           "sysid": p.sysid}
                          for k, p in enumerate(scenario.drones)]}
        self.events: list[dict] = []
        self.service = Service(config_from_dict(doc), json_out=self)
        self.thread = threading.Thread(target=self.service.run, daemon=True)
        self.thread.start()

    def write(self, text: str):  # json_out: one JSON line per event
        for line in text.splitlines():
            if line.strip():
                self.events.append(json.loads(line))

    def flush(self):
        pass

    def stop(self):
        self.service.request_stop()
        self.thread.join(10)
