"""`uav-stca demo`: the live daemon on two simulated drones, no hardware.

Two vehicles play the recorded ArduPilot SITL head-on encounter shipped with
the package (daemon/offline/data/demo_head_on: the autopilots' frames around the closest
approach of sitl_scenarios/recorded/a_head_on_same_alt) as live MAVLink over
loopback UDP, at recorded pace, each from its own socket as an autopilot's
telemetry port would. The daemon is the real one (`uav-stca run`'s Service):
links, tracker, scan loop, alert engine, STATUSTEXT back to each "vehicle".
The site has an aircraft parked on the stand (AIRCRAFT below): drone1, after take-off,
heads for its nose and is warned of the obstacle before it turns away; then about 25 s of
approach, a caution and a warning of the pair, the pass, the clear.
"""

from __future__ import annotations

import json
import threading
from pathlib import Path

from daemon.config import config_from_dict
from daemon.offline.player import TlogPlayer, autopilot_frames, free_udp_port

ENCOUNTER = Path(__file__).resolve().parent / "data" / "demo_head_on"
BEFORE_CPA_S, AFTER_CPA_S = 25.0, 8.0
LINGER_S = 2.0  # after the players finish: let the last scans and the clear go out



# The recording's site (drone1's home, on the ground) and an aircraft parked on the stand
# beside it: its nose 4 m west and 7 m north of that home, as high as the drones fly (5 m);
# drone1, climbing away from home, heads for it.
SITE = {"origin_lat_deg": -35.3632113, "origin_lon_deg": 149.1648533, "origin_alt_m": 584.04,
        "min_height_m": 1.5}
AIRCRAFT = {"name": "aircraft", "kind": "obstacle", "shape": "box", "center_m": [-22.0, 9.0, 2.5],
            "size_m": [36.0, 4.0, 5.0], "heading_deg": 90.0, "margin_m": 1.0}


def demo_config(ports: list[int]):
    return config_from_dict({
        "site": SITE,
        "zones": [AIRCRAFT],
        "scan": {"interval_s": 0.25},
        "output": {"collision": True, "adsb_vehicle": True},
        "drones": [{"name": f"drone{i + 1}", "url": f"udpin:127.0.0.1:{port}"}
                   for i, port in enumerate(ports)],
    })


def head_on_cpa_unix() -> float:
    """When the recorded head-on encounter's drones were closest (tlog time)."""
    return json.loads((ENCOUNTER / "encounter.json").read_text())["closest_approach_unix_s"]


def players(ports: list[int], before_s: float = BEFORE_CPA_S, after_s: float = AFTER_CPA_S):
    """Two TlogPlayers of the head-on encounter, from before_s before its closest
    approach to after_s after (within the 30 s before and 10 s after shipped), sending
    to the given loopback ports, in step."""
    cpa = head_on_cpa_unix()
    start = cpa - before_s
    return [TlogPlayer(autopilot_frames(str(ENCOUNTER / f"drone{i + 1}.tlog"), start,
                                        cpa + after_s),
                       ("127.0.0.1", port), tlog_origin=start)
            for i, port in enumerate(ports)]


def run_demo(service_factory, duration_s: float | None) -> int:
    """Start the players and the service; stop when the encounter is over (or
    after duration_s). service_factory(config) -> Service."""
    ports = [free_udp_port(), free_udp_port()]
    service = service_factory(demo_config(ports))
    vehicles = players(ports)

    def stop_when_played():
        for v in vehicles:
            v.done.wait()
        if not service.wait_stop(LINGER_S):
            service.request_stop()

    for v in vehicles:
        v.start()
    threading.Thread(target=stop_when_played, daemon=True).start()
    try:
        return service.run(duration_s=duration_s)
    finally:
        for v in vehicles:
            v.stop()
