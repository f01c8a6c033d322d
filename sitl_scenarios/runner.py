"""Fly a scenario as ground stations would, record one tlog per drone link,
measure the closest approach, and (with check) run the live daemon on it.

`--vehicles sim`: each drone is a SimVehicle (a MAVSDK autopilot server
component with a kinematic model). The runner's MAVSDK client per drone
connects, uploads the route as a mission (MissionRaw: TAKEOFF, DO_CHANGE_SPEED,
WAYPOINTs), arms after the start delay, starts the mission and waits for its
end. Each vehicle also sends its telemetry to a recorder (the tlog) and, when
checking, to the live daemon.

`--vehicles ardupilot`: one real ArduCopter SITL per drone, the same mission
flown in AUTO by a MAVSDK ground station per drone, the daemon wired as a site
would (sitl_scenarios.sitl_flight); each tlog is what that drone's ground
station received, and the check includes what reached each operator
(sitl_scenarios.delivery). `--vehicles px4`: the same on PX4 SITL (its SIH quadrotor,
sitl_scenarios.px4), the daemon on PX4's API link; `mixed`: the first drone ArduPilot,
the others PX4.
"""

from __future__ import annotations

import asyncio
import dataclasses
import functools
import json
import logging
import socket
import struct
import threading
import time
from pathlib import Path

from daemon.offline.player import free_udp_port
from sitl_scenarios.ardupilot import NoSitl, find_arducopter
from sitl_scenarios.delivery import (
    delivery_problems,
    received_alerts,
    received_traffic,
    zone_delivery_problems,
)
from sitl_scenarios.ground_station import retry
from sitl_scenarios.live_daemon import SIM_SCAN_S, LiveDaemon, sim_daemon_doc
from sitl_scenarios.measure import (
    check_outcome,
    closest_approach,
    warning_lead_s,
    zone_outcome,
)
from sitl_scenarios.mission import mission_items
from sitl_scenarios.px4 import find_px4
from sitl_scenarios.scenario import Scenario, site_toml
from sitl_scenarios.sim_vehicle import SimOptions, SimVehicle

log = logging.getLogger("uav_stca.runner")
LINGER_S = 4.0  # after the last mission ends: the daemon's clear, the recorder's tail


class SkipScenario(Exception):
    """The scenario cannot be flown this way (its TOML says why)."""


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


class Starts:
    """When the first undelayed drone's mission started, so that a drone's start_delay_s
    counts from the others' motion, not from its own ground station's progress (on a loaded
    machine an arm or a mission start asked twice took the 3 s of crossing_miss_12m's delay
    and flew its 8.5 m miss at 4.8 m)."""

    def __init__(self):
        self._first = asyncio.Event()
        self._at = 0.0

    def started(self):
        if not self._first.is_set():
            self._at = time.monotonic()
            self._first.set()

    async def after_first(self, delay_s: float, timeout_s: float = 60.0):
        try:
            await asyncio.wait_for(self._first.wait(), timeout_s)
        except asyncio.TimeoutError:
            log.warning("no undelayed drone started in %.0f s; starting anyway", timeout_s)
            return
        await asyncio.sleep(max(0.0, self._at + delay_s - time.monotonic()))


async def _ground_station(plan, site, port: int, timeout_s: float, vehicle: SimVehicle,
                          starts: Starts, daemon=None):
    """Fly one drone as a ground station would, with MAVSDK; with the live daemon, only
    once it tracks the drone (as at a site, where it runs before anyone takes off: one
    first heard in the air below the safe height is told LOW)."""
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync

    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        await mavsdk.add_any_connection(f"udpout://127.0.0.1:{port}")
        system = await _first_autopilot(mavsdk, 30.0)
        if system is None:
            raise RuntimeError(f"{plan.name}: no autopilot heard on udp port {port}")
        mission = MissionRawAsync(system)
        await _upload(mission, mission_items(plan, site))
        if daemon is not None:
            await _until_heard(daemon, plan.name)
        await arm(ActionAsync(system), plan.name)
        if plan.start_delay_s > 0:
            await starts.after_first(plan.start_delay_s)
        start = functools.partial(retry, f"{plan.name}: mission start", mission.start_mission, 10)
        await start()
        for tick in range(50):  # a lost command on a loaded machine: ask again
            await asyncio.sleep(0.1)
            if vehicle.flying_mission:
                break
            if tick % 10 == 9:
                await start()
        if plan.start_delay_s == 0:
            starts.started()
        log.info("%s: mission started", plan.name)
        await asyncio.wait_for(vehicle.mission_done.wait(), timeout_s)
        log.info("%s: mission done", plan.name)
    finally:
        mavsdk.destroy()


async def arm(action, name: str, attempts: int = 10, pause_s: float = 1.0):
    """Arm through MAVSDK's action plugin, asking again when it fails: a loaded machine
    can hold the vehicle's heartbeats and acks past MAVSDK's own timeout (CI: arm()
    TIMEOUT after "Heartbeats from system 1 timed out")."""
    await retry(f"{name}: arm", action.arm, attempts, pause_s)


async def _until_heard(daemon, name: str, timeout_s: float = 20.0):
    """Wait until the daemon tracks the drone, and a scan more (it sees it parked)."""
    deadline = time.monotonic() + timeout_s
    while not daemon.heard(name):
        if time.monotonic() > deadline:
            log.warning("%s: the daemon does not track it after %.0f s; flying anyway",
                        name, timeout_s)
            return
        await asyncio.sleep(0.1)
    await asyncio.sleep(SIM_SCAN_S * 2)


async def _first_autopilot(mavsdk, timeout_s: float):
    """The first autopilot heard, or None after timeout_s. MAVSDK's own wait
    can miss an autopilot discovered while it starts (CI: "no autopilot heard" with
    the autopilot's discovery in MAVSDK's log), so wait in short turns and look at
    the systems already discovered between them."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        system = await mavsdk.first_autopilot(min(2.0, max(0.1, deadline - time.monotonic())))
        if system is not None:
            return system
        for known in await mavsdk.get_systems():
            if await known.has_autopilot():
                return known
    return None


async def _upload(mission, items, attempts: int = 10):
    """Upload, retrying while the client has not yet learnt the autopilot's
    capabilities (MAVSDK answers INT_MESSAGES_NOT_SUPPORTED until AUTOPILOT_VERSION)
    and when the transfer timed out."""
    from mavsdk.plugins.mission_raw import MissionRawError

    for attempt in range(attempts):
        try:
            return await mission.upload_mission(items)
        except MissionRawError as exc:
            retried = ("INT_MESSAGES_NOT_SUPPORTED", "TIMEOUT")  # TIMEOUT: a loaded machine
            if attempt == attempts - 1 or not any(word in str(exc) for word in retried):
                raise
            await asyncio.sleep(0.5)


async def _fly_sim(scenario: Scenario, gcs_ports, rec_ports, daemon_ports, rate_hz=None,
                   daemon=None):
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
    starts = Starts()
    if all(plan.start_delay_s > 0 for plan in scenario.drones):
        starts.started()  # every drone delayed: from now
    try:
        await asyncio.gather(*(
            _ground_station(plan, scenario.site, gcs_ports[k], scenario.duration_s, vehicles[k],
                            starts, daemon)
            for k, plan in enumerate(scenario.drones)))
        await asyncio.sleep(LINGER_S)
    finally:
        stop.set()
        await asyncio.gather(*runs, return_exceptions=True)


def run_scenario(scenario: Scenario, record_dir: Path, vehicles: str = "sim",
                 check: bool = False, sitl_binary: str | None = None,
                 rate_hz: float | None = None, topology: str | None = None,
                 router_binary: str | None = None, **sitl_options) -> dict:
    """Fly it, record it, measure it; with check, the live daemon listens and its
    events are checked against the expected outcome. Returns the result dict.

    vehicles "sim": MAVSDK-simulated vehicles; "ardupilot": real ArduCopter SITL
    wired as `topology` (sitl_scenarios.sitl_flight), default "second-port".
    """
    try:
        import mavsdk  # noqa: F401
    except ImportError as exc:
        raise NoSitl(f"--vehicles {vehicles} needs MAVSDK: pip install 'uav-stca[sim]'") from exc
    if vehicles in ("ardupilot", "px4", "mixed"):
        binary = find_arducopter(sitl_binary) if vehicles != "px4" else None
        px4_dir = sitl_options.pop("px4_dir", None)
        if vehicles != "ardupilot":
            sitl_options["px4_dir"] = find_px4(px4_dir)
        if scenario.sitl_skip:
            raise SkipScenario(f"{scenario.name}: not flown on real SITL: {scenario.sitl_skip}")
        return _run_sitl(scenario, Path(record_dir), vehicles, binary, check,
                         topology or "second-port", router_binary, **sitl_options)
    if scenario.sim_skip:
        raise SkipScenario(f"{scenario.name}: not flown on the sim vehicles: {scenario.sim_skip}")
    if topology not in (None, "direct"):
        raise ValueError("--topology applies to --vehicles ardupilot; sim vehicles send to the "
                         "daemon directly")
    record_dir.mkdir(parents=True, exist_ok=True)
    n = len(scenario.drones)
    gcs_ports = [free_udp_port() for _ in range(n)]
    rec_ports = [free_udp_port() for _ in range(n)]
    daemon_ports = [free_udp_port() for _ in range(n)] if check else None
    recorders = [Recorder(record_dir / f"{p.name}.tlog", rec_ports[k])
                 for k, p in enumerate(scenario.drones)]
    daemon = LiveDaemon(sim_daemon_doc(scenario, daemon_ports)) if check else None
    try:
        asyncio.run(_fly_sim(scenario, gcs_ports, rec_ports, daemon_ports, rate_hz, daemon))
    finally:
        for r in recorders:
            r.close()
        if daemon is not None:
            daemon.stop()
    return _result(scenario, record_dir, vehicles, daemon)


def _result(scenario: Scenario, record_dir: Path, vehicles: str, daemon, extra=None) -> dict:
    """Measure the recording, check the daemon's events (the pair's closest approach,
    each drone against each zone), write closest_approach.json."""
    names = [p.name for p in scenario.drones]
    pair = len(names) >= 2
    cpa = closest_approach(str(record_dir / f"{names[0]}.tlog"),
                           str(record_dir / f"{names[1]}.tlog")) if pair else None
    result = {"scenario": scenario.name, "vehicles": vehicles, "closest_approach": cpa,
              "tlogs": [f"{name}.tlog" for name in names], **(extra or {})}
    if daemon is not None:
        problems: list[str] = []
        if pair:
            problems = (check_outcome(scenario.expected, daemon.events, cpa, tuple(names[:2]))
                        if cpa else ["no closest approach measured: the recording is empty"])
        result["live"] = {
            "events": daemon.events, "problems": problems,
            "warning_lead_s": warning_lead_s(daemon.events, cpa, tuple(names[:2]))
            if cpa else None, "plans": daemon.plans}
        if scenario.has_zones:
            zone_problems, rows = zone_outcome(scenario, record_dir, daemon.events)
            result["live"]["problems"] += zone_problems
            result["live"]["zones"] = rows
    if scenario.has_zones:  # the recording carries its site, for uav-stca evaluate
        (record_dir / "site.toml").write_text(site_toml(scenario))
    (record_dir / "closest_approach.json").write_text(json.dumps(
        {k: v for k, v in result.items() if k not in ("live", "delivery")}, indent=1) + "\n")
    return result


def _run_sitl(scenario: Scenario, record_dir: Path, vehicles: str, binary: str | None,
              check: bool, topology: str, router_binary: str | None, **options) -> dict:
    from sitl_scenarios.sitl_flight import SitlFlight

    operators = options.get("operators", "ignore")
    if operators == "follow":  # followed, the advice keeps the drones apart
        scenario = followed_scenario(scenario)
    flight = SitlFlight(scenario, record_dir, binary, topology, check, router_binary,
                        vehicles=vehicles, **options)
    try:
        flight.start()
        flight.fly()
    finally:
        flight.stop()
    extra = {"topology": topology, "identity": flight.identity, "faults": flight.fault_log,
             "operators": operators}
    if flight.consoles:  # mavproxy-gcs: what each MAVProxy's console printed, and when
        extra["consoles"] = {name: list(lines) for name, lines in flight.consoles.items()}
    if flight.followers:
        extra["followed"] = {name: {"acted": f.acted, "told": f.told}
                             for name, f in flight.followers.items()}
    result = _result(scenario, record_dir, vehicles, flight.daemon, extra)
    if check and flight.faults:
        # A drone that dies or goes deaf mid-encounter does not fly the scenario: what
        # is checked is how the daemon and the other operators hear of it.
        result["live"]["problems"] = fault_problems(flight, result["live"]["events"],
                                                    record_dir)
    elif check and (result["closest_approach"] or scenario.has_zones):
        result["delivery"] = _delivery(scenario, record_dir, flight, result)
        result["live"]["problems"] += result["delivery"]["problems"]
    flight.cleanup()
    return result


def followed_scenario(scenario: Scenario) -> Scenario:
    """The scenario as flown by operators who follow the advice: a conflict it expects
    without them is expected to be resolved (the drones stay outside each other's volume),
    still warned of, and so is each zone it expects a warning of (the drone stays out); the
    lead is not judged (the closest approach moves)."""
    e = scenario.expected
    if e.conflict:
        e = dataclasses.replace(e, conflict=False, min_lead_s=0.0)
    zones = tuple(dataclasses.replace(x, resolved=True, min_lead_s=0.0) if x.warning else x
                  for x in scenario.zone_expected)
    return dataclasses.replace(scenario, expected=e, zone_expected=zones)


def fault_problems(flight, events: list[dict], record_dir: Path) -> list[str]:
    """For each injected fault: the track is lost after it and restored after the
    autopilot (or link) is back, an alert up at the loss ends with reason track_lost,
    and every other operator's ground station is told both (second-port and router)."""
    problems = []
    names = [p.name for p in flight.scenario.drones]
    if len(flight.fault_log) != len(flight.faults):
        problems.append(f"{len(flight.faults) - len(flight.fault_log)} fault(s) never "
                        "happened (no warning to count from?)")
    for f in flight.fault_log:
        drone, down, up = f["drone"], f["down_unix_s"], f["up_unix_s"]
        lost = [e for e in events if e["event"] == "track_lost" and e["drones"] == [drone]
                and e["time_unix_s"] >= down]
        restored = [e for e in events if e["event"] == "track_restored"
                    and e["drones"] == [drone] and e["time_unix_s"] >= up]
        if not lost:
            problems.append(f"{f['kind']} {drone}: no track_lost after the fault")
        if not restored:
            problems.append(f"{f['kind']} {drone}: no track_restored after it was back")
        if not lost:
            continue
        ended = [e for e in events if e["event"] == "clear" and drone in e["drones"]
                 and e.get("reason") == "track_lost" and e["time_unix_s"] >= down]
        active_before = any(e["event"] == "alert" and drone in e["drones"]
                            and e["time_unix_s"] < lost[0]["time_unix_s"] for e in events)
        if active_before and not ended:
            problems.append(f"{f['kind']} {drone}: the alert up at the loss did not end "
                            "with reason track_lost")
        if flight.topology == "mavproxy":
            continue
        for other in (n for n in names if n != drone):
            texts = [r.text for r in received_alerts(str(record_dir / f"{other}.tlog"))]
            for wanted in (f"STCA: {drone} not tracked", f"STCA: {drone} tracked again"):
                if not any(t.startswith(wanted) for t in texts):
                    problems.append(f"{other}'s ground station was not told {wanted!r}")
    return problems


def _delivery(scenario: Scenario, record_dir: Path, flight, result) -> dict:
    """What each operator's ground station received from the daemon."""
    names = [p.name for p in scenario.drones]
    received = {n: received_alerts(str(record_dir / f"{n}.tlog")) for n in names}
    daemon_sysid = flight.daemon.service.config.output.sysid
    sysids = {p.name: p.sysid if flight.identity == "vehicle" else daemon_sysid
              for p in scenario.drones}
    problems, summary, zone_summary = [], {}, {}
    if len(names) >= 2:
        others = {names[0]: names[1], names[1]: names[0]}
        problems, summary = delivery_problems(scenario.expected.warning, received, others,
                                              sysids, result["closest_approach"]["time_unix"])
        for n in names:
            summary[n]["traffic"] = received_traffic(str(record_dir / f"{n}.tlog"))
    if scenario.zone_expected:
        zone_problems, zone_summary = zone_delivery_problems(
            scenario.zone_expected, received, sysids, result["live"]["zones"])
        problems += zone_problems
    if flight.topology == "mavproxy" and len(names) >= 2:
        # MAVProxy sends what arrives on an --out only to its master (the autopilot),
        # which does not send it back on that link: the operators do not get it.
        # What is checked is that it reached the autopilot, through MAVProxy.
        problems = []
        for n in names:
            reached = received_alerts(str(flight.mavproxy_tlog(n)))
            summary[n]["reached_autopilot"] = sum(r.text.startswith("CONFLICT") for r in reached)
            if scenario.expected.warning and not summary[n]["reached_autopilot"]:
                problems.append(f"{n}: the daemon's CONFLICT never went through MAVProxy")
            if summary[n]["conflict_text"] is not None:
                problems.append(f"{n}'s ground station on another --out received "
                                f"{summary[n]['conflict_text']!r}: MAVProxy now forwards it")
    return {"problems": problems, "ground_stations": summary, "zones": zone_summary}
