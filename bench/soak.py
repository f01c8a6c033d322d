"""Soak: one simulated hour of 10 drones at 50 Hz through the real pipeline,
accelerated (no sleeping): MAVLink frames packed and parsed per datagram, the
link's source filter, tracker, scan loop, alert engine, operator notices packed
as STATUSTEXT, and the event file. Drones patrol random waypoints in a 60 m x
60 m hangar at 2-4 m/s, 4-8 m up, so pairs meet again and again.

Reports RSS over time (growth after a 10-minute warm-up must stay under 5 %),
that every raised alert has its clear or is still active at the end, and that
the event file holds every event.

    python bench/soak.py [--minutes 60] [--drones 10] [--rate-hz 50]
"""

from __future__ import annotations

import argparse
import json
import os
import random
import sys
import tempfile
import time
from pathlib import Path

import pymap3d

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from alerts.operator import OperatorNotifier  # noqa: E402
from daemon.config import config_from_dict  # noqa: E402
from daemon.mav.decode import decode  # noqa: E402
from daemon.mav.dialect import mavlink  # noqa: E402
from daemon.mav.links import parse_datagram  # noqa: E402
from daemon.mav.outbound import statustext_messages  # noqa: E402
from daemon.mav.source import SourceFilter  # noqa: E402
from daemon.scan import ScanLoop  # noqa: E402
from daemon.service.eventlog import EventLog  # noqa: E402
from daemon.service.events import event_to_dict  # noqa: E402

SITE = (-35.3632, 149.1652, 584.0)
SCAN_S = 0.25


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


class Patrol:
    """A drone flying from random waypoint to random waypoint."""

    def __init__(self, rng: random.Random):
        self.rng = rng
        self.pos = [rng.uniform(-30, 30), rng.uniform(-30, 30), rng.uniform(4, 8)]
        self.speed = rng.uniform(2, 4)
        self._new_target()

    def _new_target(self):
        self.target = [self.rng.uniform(-30, 30), self.rng.uniform(-30, 30),
                       self.rng.uniform(4, 8)]

    def step(self, dt):
        d = [t - p for t, p in zip(self.target, self.pos)]
        dist = sum(x * x for x in d) ** 0.5
        if dist < 0.5:
            self._new_target()
            return [0.0, 0.0, 0.0]
        vel = [x / dist * self.speed for x in d]
        self.pos = [p + v * dt for p, v in zip(self.pos, vel)]
        return vel


def soak(minutes: float, drones: int, rate_hz: float, seed: int = 1, events_path=None,
         on_sample=None) -> dict:
    names = [f"d{i:02d}" for i in range(drones)]
    config = config_from_dict({"scan": {"interval_s": SCAN_S},
                               "site": {"origin_lat_deg": SITE[0], "origin_lon_deg": SITE[1],
                                        "origin_alt_m": SITE[2]}})
    loop = ScanLoop(names, config)
    notifier = OperatorNotifier(config.output, names)
    eventlog = EventLog(events_path)
    rng = random.Random(seed)
    patrols = [Patrol(rng) for _ in names]
    senders = [mavlink.MAVLink(None, srcSystem=i + 1, srcComponent=1) for i in range(drones)]
    parsers = [mavlink.MAVLink(None) for _ in names]
    for p in parsers:
        p.robust_parsing = True
    filters = [SourceFilter(i + 1, 1, n) for i, n in enumerate(names)]
    out = mavlink.MAVLink(None, srcSystem=250, srcComponent=196)
    heartbeat = mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_QUADROTOR,
                                                  mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 4, 3)
    dt = 1.0 / rate_hz
    steps = int(minutes * 60 * rate_hz)
    next_scan = SCAN_S
    raised = cleared = emitted = statustexts = 0
    open_alerts: set = set()
    samples = []
    started = time.perf_counter()
    for k in range(steps):
        t = k * dt
        for i, patrol in enumerate(patrols):
            vel = patrol.step(dt)
            lat, lon, alt = pymap3d.enu2geodetic(*patrol.pos, *SITE)
            msg = mavlink.MAVLink_global_position_int_message(
                int((100 + t) * 1000), round(lat * 1e7), round(lon * 1e7), round(alt * 1000),
                round(patrol.pos[2] * 1000), round(vel[1] * 100), round(vel[0] * 100),
                round(-vel[2] * 100), 65535)
            frames = [msg.pack(senders[i])]
            if k % int(rate_hz) == 0:
                frames.append(heartbeat.pack(senders[i]))
            for frame in frames:
                for m in parse_datagram(parsers[i], frame):
                    if filters[i].accepts(m, t):
                        loop.feed(names[i], decode(m), t + 0.02)
        if t + dt >= next_scan - 1e-9:
            result = loop.scan(next_scan)
            next_scan += SCAN_S
            for event in result.events:
                record = event_to_dict(event)
                eventlog.write(record)
                emitted += 1
                key = tuple(event.drones)
                if event.event == "alert" and event.change == "raised":
                    raised += 1
                    open_alerts.add(key)
                elif event.event == "clear":
                    cleared += 1
                    open_alerts.discard(key)
            for notice in notifier.notices(result.time_s, result.events, result.alerts_up()):
                statustexts += len([m.pack(out) for m in statustext_messages(notice, 1)])
        if k % int(rate_hz * 300) == 0:  # every 5 simulated minutes
            sample = (t / 60.0, rss_mb())
            samples.append(sample)
            if on_sample:
                on_sample(sample)
    eventlog.close()
    active_end = set(loop.active_alerts())
    return {"simulated_min": minutes, "drones": drones, "rate_hz": rate_hz,
            "positions": loop.positions, "scans": loop.scans, "alerts_raised": raised,
            "clears": cleared, "active_at_end": sorted(active_end),
            "unmatched": sorted(open_alerts - active_end), "events": emitted,
            "events_written": eventlog.written, "event_failures": eventlog.failures,
            "statustext_frames": statustexts, "rejected": dict(loop.rejected),
            "rss_samples_mb": samples, "wall_s": time.perf_counter() - started}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--minutes", type=float, default=60.0)
    parser.add_argument("--drones", type=int, default=10)
    parser.add_argument("--rate-hz", type=float, default=50.0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "events.jsonl")
        result = soak(args.minutes, args.drones, args.rate_hz, events_path=path,
                      on_sample=lambda s: print(f"  {s[0]:5.1f} min  RSS {s[1]:.1f} MB",
                                                flush=True))
        with open(path) as f:
            lines = sum(1 for _ in f)
    samples = result.pop("rss_samples_mb")
    warm = [mb for minute, mb in samples if minute >= 10.0]
    growth = (warm[-1] / warm[0] - 1) * 100 if len(warm) >= 2 else float("nan")
    print(json.dumps({**result, "event_file_lines": lines}, indent=1))
    print(f"RSS after warm-up: {warm[0]:.1f} MB -> {warm[-1]:.1f} MB ({growth:+.2f} %)"
          if warm else "run longer than 10 minutes for the RSS figure")
    print(f"real time: {result['simulated_min'] * 60 / result['wall_s']:.1f}x")


if __name__ == "__main__":
    main()
