"""Fly a scenario on real ArduCopter SITL, with the daemon wired the way a site would.

One SITL autopilot per drone (its own instance, sysid, working directory, and
home from the scenario's site and the drone's home offset), flown by a MAVSDK
ground station per drone (sitl_scenarios.ground_station). Each ground station's
link is recorded (sitl_scenarios.relay): that tlog is what its operator received.

Topologies (`topology`):

- "second-port": the ground station on the autopilot's SERIAL0, the daemon on
  SERIAL1 (`tcp:127.0.0.1:5762+10·N`); ArduPilot forwards the daemon's
  STATUSTEXT to the ground station.
- "router": every autopilot's SERIAL0 into one mavlink-routerd; the daemon is
  one UDP endpoint carrying all drones (the [[drones]] share one url, told apart
  by sysid); each operator's ground station is an endpoint filtered to its
  own drone's sysid (AllowSrcSysOut).
- "mavproxy": one MAVProxy per drone on SERIAL0, with the daemon and the ground
  station on two --out ports.
- "mavproxy-gcs": MAVProxy as the operator's ground station on SERIAL0, with uav-stca's
  module loaded (`module load uav_stca`, alerts/mavproxy_module.py), the daemon on SERIAL1;
  the MAVSDK ground station that flies the mission on one of MAVProxy's --outs. What
  MAVProxy's console prints is kept, each line with when it came (`consoles`).

Faults (`faults`): `Fault("kill", drone, at_s, down_s)` kills that drone's
autopilot mid-flight and restarts it (same parameters: a reboot);
`Fault("cut", drone, at_s, down_s)` cuts the daemon's link to it while it flies
on. at_s counts from the first warning the daemon raises (or from the start of
the missions when `after="start"`).
"""

from __future__ import annotations

import asyncio
import logging
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import pymap3d

from daemon.mav.dialect import mavlink
from daemon.offline.player import free_udp_port
from sitl_scenarios.ardupilot import Autopilot, Home, Router, find_router, free_instances
from sitl_scenarios.follow import Follower
from sitl_scenarios.ground_station import Rendezvous, fly
from sitl_scenarios.live_daemon import LiveDaemon
from sitl_scenarios.mission import mission_items
from sitl_scenarios.px4 import Px4Autopilot
from sitl_scenarios.relay import TcpRelay, UdpRelay
from sitl_scenarios.scenario import Scenario, daemon_doc

log = logging.getLogger("uav_stca.sitl_flight")

TOPOLOGIES = ("second-port", "router", "mavproxy", "mavproxy-gcs")
OPERATORS = ("ignore", "follow")  # the operators fly their missions, or follow the advice
VEHICLES = ("ardupilot", "px4", "mixed")
DAEMON_COMPID = 196
POSITION_RATE_HZ = 10.0
LINGER_S = 6.0  # after the last mission ends: the daemon's clear reaches the operators


@dataclass(frozen=True)
class Fault:
    kind: str  # "kill" (the autopilot dies and restarts) or "cut" (the daemon's link dies)
    drone: str
    at_s: float
    down_s: float
    after: str = "warning"  # "warning": from the daemon's first warning; "start": missions


def mavproxy_path() -> str | None:
    found = shutil.which("mavproxy.py") or str(Path(sys.executable).parent / "mavproxy.py")
    return found if Path(found).exists() else None


def router_conf(autopilots, daemon_port: int | None, gcs_ports: dict[int, int],
                filter_gcs: bool = True, extra_sysids=(), gcs_server: bool = False) -> str:
    """mavlink-routerd's configuration: every autopilot's SERIAL0 as a TCP client
    endpoint (ArduPilot) or its GCS link as a UDP one (PX4), the daemon as one UDP
    endpoint, each operator's ground station as a UDP endpoint allowed only its own
    drone's messages (and extra_sysids'); gcs_server: the ground stations' endpoints
    listen on gcs_ports for them to talk first (PX4 streams to a ground station only
    once one has talked to it, and the router talks only to pass a message on)."""
    lines = ["[General]", "TcpServerPort = 0", "ReportStats = false", ""]
    for ap in autopilots:
        if ap.kind == "px4":
            # No ADSB_VEHICLE into a PX4: it takes one as traffic and sends it on, the
            # router hands that to the other PX4, which sends it back: a storm (measured
            # 1 300 a second and growing within 50 s of the daemon's first report).
            lines += [f"[UdpEndpoint autopilot{ap.sysid}]", "Mode = Normal",
                      "Address = 127.0.0.1", f"Port = {ap.gcs_port}",
                      f"BlockMsgIdOut = {mavlink.MAVLINK_MSG_ID_ADSB_VEHICLE}", ""]
            continue
        lines += [f"[TcpEndpoint autopilot{ap.sysid}]", "Address = 127.0.0.1",
                  f"Port = {ap.serial0_port}", "RetryTimeout = 1", ""]
    if daemon_port is not None:
        lines += ["[UdpEndpoint daemon]", "Mode = Normal", "Address = 127.0.0.1",
                  f"Port = {daemon_port}", ""]
    for sysid, port in gcs_ports.items():
        lines += [f"[UdpEndpoint gcs{sysid}]", f"Mode = {'Server' if gcs_server else 'Normal'}",
                  "Address = 127.0.0.1", f"Port = {port}"]
        if filter_gcs:
            lines.append("AllowSrcSysOut = " + ",".join(str(s) for s in (sysid, *extra_sysids)))
        lines.append("")
    return "\n".join(lines)


def _read_lines(stream, into: list):
    """Each line of a process's output, with when it came (unix s), until it ends."""
    for line in stream:
        into.append((time.time(), line.rstrip("\n")))


def autopilot_kinds(vehicles: str, n: int) -> list[str]:
    """Each drone's autopilot: all ArduPilot, all PX4, or "mixed": the first ArduPilot and
    the others PX4."""
    if vehicles == "mixed":
        return ["ardupilot"] + ["px4"] * (n - 1)
    return [vehicles] * n


class SitlFlight:
    """Everything for one flight: autopilots, router / MAVProxy, relays, daemon."""

    def __init__(self, scenario: Scenario, record_dir: Path, binary: str | None, topology: str,
                 check: bool, router_binary: str | None = None, identity: str = "vehicle",
                 faults: tuple[Fault, ...] = (), daemon_doc_extra: dict | None = None,
                 vehicles: str = "ardupilot", px4_dir: Path | None = None,
                 operators: str = "ignore"):
        if topology not in TOPOLOGIES:
            raise ValueError(f"topology must be one of {TOPOLOGIES}, got {topology!r}")
        if vehicles not in VEHICLES:
            raise ValueError(f"vehicles must be one of {VEHICLES}, got {vehicles!r}")
        if vehicles != "ardupilot" and topology.startswith("mavproxy"):
            raise ValueError("--topology mavproxy is flown with ArduPilot only")
        if operators not in OPERATORS:
            raise ValueError(f"operators must be one of {OPERATORS}, got {operators!r}")
        self.vehicles = vehicles
        self.scenario = scenario
        # Operators who follow the daemon's advice (sitl_scenarios.follow): one per drone
        self.followers = {plan.name: Follower(plan.sysid) for plan in scenario.drones} \
            if operators == "follow" else {}
        self.record_dir = Path(record_dir)
        self.topology = topology
        self.check = check
        self.identity = identity
        self.faults = faults
        self.daemon_doc_extra = daemon_doc_extra or {}
        self.workdir = Path(tempfile.mkdtemp(prefix="uav-stca-flight-"))
        self.router_binary = find_router(router_binary) if topology == "router" else None
        kinds = autopilot_kinds(vehicles, len(scenario.drones))
        instances = free_instances(kinds.count("ardupilot")) if "ardupilot" in kinds else []
        self.autopilots: dict = {}
        for plan, kind in zip(scenario.drones, kinds):
            home, workdir = self._home(plan), self.workdir / plan.name
            if kind == "px4":
                self.autopilots[plan.name] = Px4Autopilot(px4_dir, plan.sysid, home, workdir,
                                                          name=plan.name)
            else:
                self.autopilots[plan.name] = Autopilot(binary, instances.pop(0), plan.sysid,
                                                       home, workdir, name=plan.name)
        self.relays: dict = {}
        self.daemon_relays: dict = {}
        self.procs: list = []
        self.router: Router | None = None
        self.daemon = None
        self.gcs_urls: dict[str, str] = {}
        self.fault_log: list[dict] = []
        self.missions_started_s: float | None = None
        self.consoles: dict[str, list[tuple[float, str]]] = {}  # MAVProxy's, mavproxy-gcs

    def _home(self, plan) -> Home:
        lat, lon, alt = pymap3d.enu2geodetic(plan.home_en_m[0], plan.home_en_m[1], 0.0,
                                             *self.scenario.site)
        return Home(float(lat), float(lon), float(alt), 0.0)

    # --- wiring ----------------------------------------------------------------

    def start(self):
        self.record_dir.mkdir(parents=True, exist_ok=True)
        for ap in self.autopilots.values():
            ap.start()
        getattr(self, "_wire_" + self.topology.replace("-", "_"))()
        for name, follower in self.followers.items():
            self.relays[name].tlog.listeners.append(follower.on_message)

    def _gcs_relay_udp(self, name: str) -> UdpRelay:
        gcs_port = free_udp_port()
        relay = UdpRelay(gcs_port, self.record_dir / f"{name}.tlog").start()
        self.relays[name] = relay
        self.gcs_urls[name] = f"udpin://127.0.0.1:{gcs_port}"
        return relay

    def _gcs_relay_server(self, name: str) -> int:
        """A ground station that talks first, to the router's server endpoint at the port
        returned (through a recording relay)."""
        port = free_udp_port()
        relay = UdpRelay(None, self.record_dir / f"{name}.tlog",
                         upstream=("127.0.0.1", port)).start()
        self.relays[name] = relay
        self.gcs_urls[name] = f"udpout://127.0.0.1:{relay.port}"
        return port

    def _wire_second_port(self):
        drones = []
        for name, ap in self.autopilots.items():
            if ap.kind == "px4":
                drones.append(self._wire_px4_second_port(name, ap))
                continue
            # The ground station first: SITL boots only once SERIAL0 is connected.
            relay = TcpRelay(("127.0.0.1", ap.serial0_port),
                             self.record_dir / f"{name}.tlog").start()
            self.relays[name] = relay
            self.gcs_urls[name] = f"tcpout://127.0.0.1:{relay.port}"
            port = ap.serial1_port
            if any(f.kind == "cut" and f.drone == name for f in self.faults):
                cut = TcpRelay(("127.0.0.1", ap.serial1_port),
                               self.workdir / f"daemon-{name}.tlog").start()
                self.daemon_relays[name] = cut
                port = cut.port
            drones.append({"name": name, "url": f"tcp:127.0.0.1:{port}", "sysid": ap.sysid,
                           "position_rate_hz": POSITION_RATE_HZ, "mission": True})
        self._start_daemon(drones)

    def _wire_px4_second_port(self, name: str, ap) -> dict:
        """PX4: the ground station on its GCS link (it talks first: PX4 answers the first
        sender), the daemon on its API link, where a companion or radio attaches (PX4
        sends there from start, and forwards the daemon's STATUSTEXT to the GCS link)."""
        relay = UdpRelay(None, self.record_dir / f"{name}.tlog",
                         upstream=("127.0.0.1", ap.gcs_port)).start()
        self.relays[name] = relay
        self.gcs_urls[name] = f"udpout://127.0.0.1:{relay.port}"
        port = ap.api_remote_port
        if any(f.kind == "cut" and f.drone == name for f in self.faults):
            # The API link's traffic through a relay that can go dead: PX4 sends to it
            # (it holds the API link's remote port), it hands on to the daemon.
            port = free_udp_port()
            self.daemon_relays[name] = UdpRelay(port, self.workdir / f"daemon-{name}.tlog",
                                                port=ap.api_remote_port).start()
        return {"name": name, "url": f"udpin:127.0.0.1:{port}", "sysid": ap.sysid,
                "mission": True}

    def _wire_router(self):
        daemon_port = free_udp_port()
        px4 = any(ap.kind == "px4" for ap in self.autopilots.values())
        gcs_ports = {ap.sysid: self._gcs_relay_server(name) if px4 else
                     self._gcs_relay_udp(name).port for name, ap in self.autopilots.items()}
        extra = (self.daemon_doc_extra.get("output", {}).get("sysid", 250),) \
            if self.identity == "daemon" else ()
        conf = router_conf(self.autopilots.values(), daemon_port if self.check else None,
                           gcs_ports, extra_sysids=extra, gcs_server=px4)
        self.router = Router(self.router_binary, conf, self.workdir).start()
        url = f"udpin:127.0.0.1:{daemon_port}"
        self._start_daemon([{"name": name, "url": url, "sysid": ap.sysid,
                             "position_rate_hz": POSITION_RATE_HZ, "mission": True}
                            for name, ap in self.autopilots.items()])

    def _wire_mavproxy(self):
        drones = []
        for name, ap in self.autopilots.items():
            daemon_port = free_udp_port()
            self._start_mavproxy(name, ap, [daemon_port, self._gcs_relay_udp(name).port],
                                 ["--daemon"], stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL)
            drones.append({"name": name, "url": f"udpin:127.0.0.1:{daemon_port}",
                           "sysid": ap.sysid, "mission": True})
        self._start_daemon(drones)

    def _wire_mavproxy_gcs(self):
        root = str(Path(__file__).resolve().parent.parent)  # uav_stca importable, installed or not
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(
            p for p in (root, os.environ.get("PYTHONPATH")) if p))
        drones = []
        for name, ap in self.autopilots.items():
            proc = self._start_mavproxy(
                name, ap, [self._gcs_relay_udp(name).port], ["--cmd=module load uav_stca"],
                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env, text=True,
                errors="replace")
            lines = self.consoles[name] = []
            threading.Thread(target=_read_lines, args=(proc.stdout, lines), daemon=True).start()
            drones.append({"name": name, "url": f"tcp:127.0.0.1:{ap.serial1_port}",
                           "sysid": ap.sysid, "position_rate_hz": POSITION_RATE_HZ,
                           "mission": True})
        self._start_daemon(drones)

    def _start_mavproxy(self, name: str, ap, out_ports, extra_args, **popen):
        """One MAVProxy on the autopilot's SERIAL0, an --out to each of out_ports, its state
        and tlog in the flight's workdir (mavproxy_tlog); popen: its output and env."""
        mavproxy = mavproxy_path()
        if mavproxy is None:
            raise RuntimeError("mavproxy.py not installed (pip install mavproxy)")
        state = self.workdir / f"mavproxy-{name}"
        state.mkdir()
        proc = subprocess.Popen(
            [sys.executable, mavproxy, f"--master=tcp:127.0.0.1:{ap.serial0_port}",
             *(f"--out=udpout:127.0.0.1:{port}" for port in out_ports), *extra_args,
             "--non-interactive", "--nowait", f"--logfile={state}/mavproxy.tlog",
             f"--state-basedir={state}", "--default-modules=link"],
            stdin=subprocess.DEVNULL, cwd=state, start_new_session=True, **popen)
        self.procs.append(proc)
        return proc

    def mavproxy_tlog(self, name: str) -> Path:
        return self.workdir / f"mavproxy-{name}" / "mavproxy.tlog"

    def _start_daemon(self, drones: list[dict]):
        if not self.check:
            return
        doc = {"scan": {"interval_s": 0.25}, **daemon_doc(self.scenario),
               "output": {"identity": self.identity}, "drones": drones}
        for section, table in self.daemon_doc_extra.items():
            doc.setdefault(section, {}).update(table)
        self.daemon = LiveDaemon(doc)

    # --- flying ----------------------------------------------------------------

    def fly(self, flight_timeout_s: float | None = None):
        asyncio.run(self._fly(flight_timeout_s or max(self.scenario.duration_s * 2, 90.0)))

    async def _fly(self, flight_timeout_s: float):

        rendezvous = Rendezvous(len(self.scenario.drones))
        aborted = {name: asyncio.Event() for name in self.autopilots}
        tasks = [asyncio.create_task(self._fault(f, aborted[f.drone])) for f in self.faults]
        started = asyncio.create_task(self._note_start(rendezvous))
        try:
            await asyncio.gather(*(
                self._fly_one(plan, self._items(plan), rendezvous, aborted[plan.name],
                              flight_timeout_s)
                for plan in self.scenario.drones))
            await asyncio.gather(*tasks)
            await asyncio.sleep(LINGER_S)
        finally:
            for t in tasks + [started]:
                t.cancel()

    def _items(self, plan):
        ardupilot = self.autopilots[plan.name].kind == "ardupilot"
        return mission_items(plan, self.scenario.site, home_item=ardupilot, px4=not ardupilot)

    async def _note_start(self, rendezvous: Rendezvous):
        await rendezvous.event.wait()
        self.missions_started_s = time.time()

    async def _fly_one(self, plan, items, rendezvous, aborted: asyncio.Event, timeout_s):
        flight = asyncio.create_task(fly(plan, items, self.gcs_urls[plan.name], rendezvous,
                                         flight_timeout_s=timeout_s,
                                         autopilot=self.autopilots[plan.name].kind,
                                         follower=self.followers.get(plan.name)))
        stop = asyncio.create_task(aborted.wait())
        done, _ = await asyncio.wait({flight, stop}, return_when=asyncio.FIRST_COMPLETED)
        if flight in done:
            stop.cancel()
            flight.result()  # raise what went wrong
            return
        flight.cancel()  # its autopilot died: this operator's flight is over
        await asyncio.gather(flight, return_exceptions=True)

    async def _fault(self, fault: Fault, aborted: asyncio.Event):
        t0 = await self._fault_origin(fault)
        await asyncio.sleep(max(0.0, t0 + fault.at_s - time.time()))
        record = {"kind": fault.kind, "drone": fault.drone, "down_unix_s": time.time()}
        if fault.kind == "kill":
            aborted.set()
            ap = self.autopilots[fault.drone]
            await asyncio.to_thread(ap.kill)
            await asyncio.sleep(fault.down_s)
            await asyncio.to_thread(ap.start)
        else:
            relay = self.daemon_relays[fault.drone]
            relay.cut()
            await asyncio.sleep(fault.down_s)
            relay.restore()
        record["up_unix_s"] = time.time()
        self.fault_log.append(record)
        log.info("fault: %s", record)

    async def _fault_origin(self, fault: Fault) -> float:
        while True:
            if fault.after == "start" and self.missions_started_s is not None:
                return self.missions_started_s
            if fault.after == "warning" and self.daemon is not None:
                warnings = [e for e in self.daemon.events if e.get("event") == "alert"
                            and e.get("level") == "warning"]
                if warnings:
                    return warnings[0]["time_unix_s"]
            await asyncio.sleep(0.1)

    # --- teardown --------------------------------------------------------------

    def stop(self):
        if self.daemon is not None:
            self.daemon.stop()
        for relay in list(self.relays.values()) + list(self.daemon_relays.values()):
            relay.stop()
        for proc in self.procs:
            proc.terminate()
        for proc in self.procs:
            try:
                proc.wait(5)
            except subprocess.TimeoutExpired:
                proc.kill()
        if self.router is not None:
            self.router.stop()
        for ap in self.autopilots.values():
            ap.stop()

    def cleanup(self):
        shutil.rmtree(self.workdir, ignore_errors=True)
