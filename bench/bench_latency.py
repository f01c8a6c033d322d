"""Alert latency, live: from the arrival of the GLOBAL_POSITION_INT that makes a warning
to its STATUSTEXT leaving the daemon's socket.

    python bench/bench_latency.py [--drones 10,100] [--seconds 120]

The site: pairs of drones 60 m apart flying head-on at each other along east (from 40 m
apart, 5 m/s each: they meet after 4 s), flying on 4 s, hovering 6 s (the warning clears),
then back: one warning per pair every 14 s. The pairs start at staggered times. The drones
are simulated in a separate process (one UDP socket each, GLOBAL_POSITION_INT at 10 Hz,
HEARTBEAT at 1 Hz); the daemon is the real Service with its real links, in this process.

Measured per warning raised: the newest plot of either drone of the pair taken in by the
scan that raised it (its arrival, the link's clock) to the first CONFLICT STATUSTEXT for
that pair written to the socket (LinkWriter.write returning), on the service's
clock. Reported: count, p50, p99, worst (ms), and p99 against t0 + 20 ms. Not part of the
test run.
"""

from __future__ import annotations

import argparse
import multiprocessing
import socket
import statistics
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from daemon.config import config_from_dict  # noqa: E402
from daemon.mav.link_writer import LinkWriter  # noqa: E402
from daemon.offline.player import free_udp_port  # noqa: E402
from daemon.service.live import Service  # noqa: E402
from daemon.service.sinks import CallbackSink  # noqa: E402
from daemon.tracking.observations import Plot  # noqa: E402

RATE_HZ = 10.0
SPEED_MPS = 5.0
HALF_GAP_M = 20.0  # each drone starts this far from the meeting point
FLY_S = 2 * HALF_GAP_M / SPEED_MPS  # to the other's start
HOVER_S = 6.0
PAIR_SPACING_M = 60.0
HEIGHT_M = 10.0


def east_of(t: float, sign: float) -> tuple[float, float]:
    """(east m, east speed m/s) of a drone starting at -sign*HALF_GAP_M, flying at the
    other side, hovering, flying back, t s into its pair's cycle."""
    cycle = 2 * (FLY_S + HOVER_S)
    t %= cycle
    legs = [(FLY_S, 1.0), (HOVER_S, 0.0), (FLY_S, -1.0), (HOVER_S, 0.0)]
    east = -sign * HALF_GAP_M
    for length, direction in legs:
        v = sign * direction * SPEED_MPS
        if t < length:
            return east + v * t, v
        east += v * length
        t -= length
    return east, 0.0


def fly(ports: list[int], seconds: float, ready) -> None:
    """The simulated drones, in their own process: drone k is pair k // 2, sign by k % 2."""
    from daemon.mav.dialect import mavlink
    from tests.mavlink_fixtures import gpi, heartbeat

    socks, encoders = [], []
    for k in range(len(ports)):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", 0))
        s.setblocking(False)
        socks.append(s)
        encoders.append(mavlink.MAVLink(None, srcSystem=k + 1, srcComponent=1))
    ready.wait()
    start = time.monotonic()
    tick = 0
    while tick / RATE_HZ < seconds:
        t = tick / RATE_HZ
        delay = start + t - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        for k, port in enumerate(ports):
            pair, sign = k // 2, (1.0 if k % 2 == 0 else -1.0)
            stagger_s = (pair * 1.3) % (2 * (FLY_S + HOVER_S))
            east, v = east_of(t + stagger_s, sign) if t >= 3.0 else (-sign * HALF_GAP_M, 0.0)
            north = PAIR_SPACING_M * pair
            frames = []
            if tick % int(RATE_HZ) == 0:
                frames.append(heartbeat().pack(encoders[k]))
            frames.append(gpi(1000 * (100 + t), east, north, HEIGHT_M, vel_enu=(v, 0.0, 0.0))
                          .pack(encoders[k]))
            for frame in frames:
                try:
                    socks[k].sendto(frame, ("127.0.0.1", port))
                except BlockingIOError:
                    pass
        tick += 1


class Latency:
    """The bench's instruments on the real service: plots' arrivals, warnings raised,
    CONFLICT texts written."""

    def __init__(self, service: Service):
        self.service = service
        self.arrival: dict[str, float] = {}
        self.made: dict[tuple[str, str], float] = {}  # pair -> newest plot at its raise
        self.samples_s: list[float] = []
        self.lock = threading.Lock()
        feed = service.loop.feed

        def timed_feed(name, obs, arrival_s):
            if isinstance(obs, Plot):
                self.arrival[name] = arrival_s
            return feed(name, obs, arrival_s)

        service.loop.feed = timed_feed
        service.add_sink(CallbackSink(on_event=self.on_event))

    def on_event(self, event):
        if (event.event == "alert" and event.level == "warning"
                and event.change in ("raised", "escalated") and event.zone is None):
            a, b = event.drones
            with self.lock:
                self.made[(a, b)] = max(self.arrival.get(a, 0.0), self.arrival.get(b, 0.0))

    def written(self, text: str, drone: str | None):
        if not text.startswith("CONFLICT ") or drone is None:
            return
        other = text.split()[1]
        key = tuple(sorted((drone, other)))
        with self.lock:
            made = self.made.pop(key, None)  # the first of the pair's two texts
        if made is not None:
            self.samples_s.append(self.service.clock() - made)


def run(n: int, seconds: float) -> list[float]:
    ports = [free_udp_port() for _ in range(n)]
    doc = {"drones": [{"name": f"d{k}", "url": f"udpin:127.0.0.1:{p}", "sysid": k + 1}
                      for k, p in enumerate(ports)],
           "model": {"motion": "manoeuvre+intent"}}
    service = Service(config_from_dict(doc))
    probe = Latency(service)
    write = LinkWriter.write

    def timed_write(writer, msg, drone, as_daemon=False):
        write(writer, msg, drone, as_daemon)
        if msg.get_type() == "STATUSTEXT":
            text = msg.text if isinstance(msg.text, str) else msg.text.decode(errors="replace")
            probe.written(text, drone)

    LinkWriter.write = timed_write  # type: ignore[method-assign]
    ready = multiprocessing.Event()
    drones = multiprocessing.Process(target=fly, args=(ports, seconds, ready), daemon=True)
    drones.start()
    thread = threading.Thread(target=service.run, daemon=True)
    try:
        thread.start()
        time.sleep(1.0)  # the links open their sockets
        ready.set()
        drones.join(seconds + 30)
    finally:
        service.request_stop()
        thread.join(10)
        LinkWriter.write = write  # type: ignore[method-assign]
    return probe.samples_s


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(q * (len(ordered) - 1))))]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--drones", default="10,100")
    parser.add_argument("--seconds", type=float, default=120.0)
    args = parser.parse_args(argv)
    t0_ms = 250.0
    print(f"pairs head-on every {2 * (FLY_S + HOVER_S) / 2:.0f} s, {args.seconds:.0f} s live, "
          f"t0 = {t0_ms:.0f} ms, GLOBAL_POSITION_INT at {RATE_HZ:.0f} Hz\n")
    print("| drones | warnings | p50 (ms) | p99 (ms) | worst (ms) | p99 <= t0 + 20 ms |")
    print("|---:|---:|---:|---:|---:|---|")
    for n in (int(x) for x in args.drones.split(",")):
        samples = [s * 1e3 for s in run(n, args.seconds)]
        if not samples:
            print(f"| {n} | 0 | - | - | - | no warning measured |")
            continue
        p99 = percentile(samples, 0.99)
        print(f"| {n} | {len(samples)} | {statistics.median(samples):.0f} | {p99:.0f} | "
              f"{max(samples):.0f} | {'yes' if p99 <= t0_ms + 20 else 'no'} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
