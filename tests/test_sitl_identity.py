"""Which identity reaches which ground station, on real autopilots.

Two ArduCopter SITL instances parked 3 m apart (ground filter off, so the pair is
"separation lost" at once: no flight needed).

Router: both go into one mavlink-routerd. Two live daemons are endpoints of it,
one with identity "vehicle", one with identity "daemon" (sysid 250), each
carrying both drones on its one shared url. Observers are endpoints too: one
unfiltered, one allowed only sysid 1 (AllowSrcSysOut = 1), one allowed sysid 1
and 250, and a MAVSDK ground station (unfiltered) that reports the status texts
it shows per vehicle.

Second port: a daemon with identity "daemon" on each autopilot's SERIAL1, a
ground station on each SERIAL0.
"""

from __future__ import annotations

import asyncio
import tempfile
import threading
import time
from pathlib import Path

import pymap3d
import pytest

from daemon.mav.dialect import mavlink, mavutil
from daemon.offline.player import free_udp_port
from sitl_scenarios.ardupilot import Autopilot, Home, Router, free_instances
from sitl_scenarios.live_daemon import LiveDaemon
from tests.sitl_helpers import ARDUCOPTER, ROUTER, needs_router, needs_sitl

pytestmark = [needs_sitl, pytest.mark.sitl]

SITE = (-35.3632, 149.1652, 584.0)
FILTERS = {"all": None, "only1": "1", "only1_250": "1,250"}
TIMEOUT_S = 90.0


def conf(autopilots, ports: dict[str, int]) -> str:
    lines = ["[General]", "TcpServerPort = 0", "ReportStats = false", ""]
    for ap in autopilots:
        lines += [f"[TcpEndpoint ap{ap.sysid}]", "Address = 127.0.0.1",
                  f"Port = {ap.serial0_port}", "RetryTimeout = 1", ""]
    for name, port in ports.items():
        lines += [f"[UdpEndpoint {name}]", "Mode = Normal", "Address = 127.0.0.1",
                  f"Port = {port}"]
        if FILTERS.get(name):
            lines.append(f"AllowSrcSysOut = {FILTERS[name]}")
        lines.append("")
    return "\n".join(lines)


def daemon_doc(port: int, identity: str) -> dict:
    url = f"udpin:127.0.0.1:{port}"
    return {"scan": {"interval_s": 0.25}, "alerts": {"ground_height_m": 0},
            "output": {"identity": identity},
            "drones": [{"name": "drone1", "url": url, "sysid": 1, "position_rate_hz": 10},
                       {"name": "drone2", "url": url, "sysid": 2, "position_rate_hz": 10}]}


class Observer(threading.Thread):
    """A raw ground station: heartbeats as a GCS and keeps every daemon STATUSTEXT as
    (src sysid, text's first two words)."""

    def __init__(self, url: str, sysid: int):
        super().__init__(daemon=True)
        self.conn = mavutil.mavlink_connection(url, source_system=sysid)
        self.got: set[tuple[int, str]] = set()
        self.stop = threading.Event()

    def run(self):
        beat = mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS,
                                                 mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3)
        last = 0.0
        while not self.stop.is_set():
            if time.time() - last > 1.0:
                self.conn.mav.send(beat)
                last = time.time()
            msg = self.conn.recv_match(type="STATUSTEXT", blocking=True, timeout=0.2)
            if (msg is not None and msg.get_srcComponent() == 196
                    and msg.text.startswith("CONFLICT")):  # not the advice after it
                self.got.add((msg.get_srcSystem(), " ".join(msg.text.split()[:2])))


async def mavsdk_vehicle_texts(port: int, until) -> dict[int, set[str]]:
    """What a MAVSDK ground station shows as each system's status texts."""
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    shown: dict[int, set[str]] = {}
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))

    async def watch(system, sysid):
        async for st in TelemetryAsync(system).subscribe_status_text():
            if st.text.startswith("CONFLICT"):
                shown.setdefault(sysid, set()).add(" ".join(st.text.split()[:2]))

    tasks, seen = [], set()
    try:
        await mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        end = time.monotonic() + TIMEOUT_S
        while time.monotonic() < end and not until(shown):
            for system in await mavsdk.get_systems():
                sysid = await system.get_system_id()
                if sysid not in seen:
                    seen.add(sysid)
                    tasks.append(asyncio.create_task(watch(system, sysid)))
            await asyncio.sleep(0.5)
    finally:
        for t in tasks:
            t.cancel()
        mavsdk.destroy()
    return shown


def parked_pair(work: Path) -> list[Autopilot]:
    autopilots = []
    for k, instance in enumerate(free_instances(2)):
        lat, lon, alt = pymap3d.enu2geodetic(3.0 * k, 0.0, 0.0, *SITE)
        autopilots.append(Autopilot(ARDUCOPTER, instance, k + 1,
                                    Home(float(lat), float(lon), float(alt)),
                                    work / f"drone{k + 1}"))
    return autopilots


def wait_until(predicate, timeout_s: float = TIMEOUT_S) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.2)
    return False


@needs_router
def test_which_identity_reaches_which_router_endpoint():
    work = Path(tempfile.mkdtemp(prefix="uav-stca-identity-"))
    autopilots = parked_pair(work)
    ports = {n: free_udp_port() for n in ("vehicle", "daemon", *FILTERS, "mavsdk")}
    observers = {n: Observer(f"udpin:127.0.0.1:{ports[n]}", 200 + i)
                 for i, n in enumerate(FILTERS)}
    router = daemons = None
    try:
        for ap in autopilots:
            ap.start()
        router = Router(ROUTER, conf(autopilots, ports), work).start()
        for o in observers.values():
            o.start()
        daemons = [LiveDaemon(daemon_doc(ports["vehicle"], "vehicle")),
                   LiveDaemon(daemon_doc(ports["daemon"], "daemon"))]
        everything = {(1, "CONFLICT drone2"), (2, "CONFLICT drone1"),
                      (250, "CONFLICT drone2"), (250, "CONFLICT drone1")}
        shown = asyncio.run(mavsdk_vehicle_texts(
            ports["mavsdk"], lambda s: len(s.get(1, ())) and len(s.get(2, ()))
            and len(s.get(250, ())) == 2 and observers["all"].got >= everything))
        time.sleep(1.0)
    finally:
        for o in observers.values():
            o.stop.set()
        for d in daemons or ():
            d.stop()
        if router is not None:
            router.stop()
        for ap in autopilots:
            ap.stop()

    # Unfiltered, an endpoint gets every operator's text, of both identities.
    assert observers["all"].got >= everything
    # Filtered to drone1's sysid, it gets exactly drone1's operator's text, as drone1:
    # identity "vehicle" is what lets a router give each operator their own alert.
    assert observers["only1"].got == {(1, "CONFLICT drone2")}
    # Identity "daemon" texts carry no drone: letting sysid 250 through hands operator 1
    # the text meant for operator 2 as well.
    assert observers["only1_250"].got == {(1, "CONFLICT drone2"), (250, "CONFLICT drone2"),
                                          (250, "CONFLICT drone1")}
    # A ground station shows identity "vehicle" texts among that vehicle's messages, and
    # identity "daemon" texts as a separate system 250.
    assert shown[1] == {"CONFLICT drone2"} and shown[2] == {"CONFLICT drone1"}
    assert shown[250] == {"CONFLICT drone1", "CONFLICT drone2"}


def test_identity_daemon_on_the_second_port_reaches_the_ground_station_as_another_system():
    work = Path(tempfile.mkdtemp(prefix="uav-stca-identity-"))
    autopilots = parked_pair(work)
    observers, daemon = [], None
    try:
        for ap in autopilots:
            ap.start()
        # Ground stations first: an autopilot boots once its SERIAL0 is connected.
        observers = [Observer(f"tcp:127.0.0.1:{ap.serial0_port}", 245) for ap in autopilots]
        for o in observers:
            o.start()
        doc = {"scan": {"interval_s": 0.25}, "alerts": {"ground_height_m": 0},
               "output": {"identity": "daemon"},
               "drones": [{"name": f"drone{ap.sysid}", "url": f"tcp:127.0.0.1:{ap.serial1_port}",
                           "sysid": ap.sysid, "position_rate_hz": 10} for ap in autopilots]}
        daemon = LiveDaemon(doc)
        assert wait_until(lambda: all(o.got for o in observers)), "no alert arrived"
        time.sleep(1.0)
    finally:
        for o in observers:
            o.stop.set()
        if daemon is not None:
            daemon.stop()
        for ap in autopilots:
            ap.stop()
    # ArduPilot forwards it from SERIAL1 to SERIAL0 as sent: from sysid 250, each
    # operator only their own (each daemon link is one drone's own autopilot port).
    assert observers[0].got == {(250, "CONFLICT drone2")}
    assert observers[1].got == {(250, "CONFLICT drone1")}
