"""Longer link fuzz: valid positions delivered under a flood of hostile datagrams.

A vehicle sends GLOBAL_POSITION_INT at 10 Hz (and HEARTBEAT at 1 Hz) to a UDP
port for --seconds; a flood (tests/hostile.py: random bytes, truncated,
bit-flipped, bad-CRC MAVLink 1 and 2 frames, absurd values, strangers) hits the
same port at each rate. Counted: the vehicle's positions that reach the daemon's
inbox through uav-stca's Link (one datagram parsed at a time), and, for
comparison, through pymavlink's default connection (one byte stream across
datagrams), each against the positions sent. Any crash is a failure.

    python bench/fuzz_links.py [--seconds 10] [--rates 0,200,1000,5000]
"""

from __future__ import annotations

import argparse
import queue
import socket
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from daemon.config import DroneConfig  # noqa: E402
from daemon.mav.dialect import mavlink, mavutil  # noqa: E402
from daemon.mav.links import Link  # noqa: E402
from daemon.offline.player import free_udp_port  # noqa: E402
from tests.hostile import Flood, Hostile, gpi, heartbeat  # noqa: E402


def vehicle(port: int, seconds: float) -> int:
    enc = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sent, start = 0, time.time()
    for k in range(int(seconds * 10)):
        delay = start + k / 10 - time.time()
        if delay > 0:
            time.sleep(delay)
        if k % 10 == 0:
            sock.sendto(heartbeat().pack(enc), ("127.0.0.1", port))
        sock.sendto(gpi(boot_ms=1000 + k * 100).pack(enc), ("127.0.0.1", port))
        sent += 1
    sock.close()
    return sent


def through_link(rate: float, seconds: float) -> tuple[int, int, dict]:
    port = free_udp_port()
    inbox: queue.Queue = queue.Queue()
    drone = DroneConfig(name="d", url=f"udpin:127.0.0.1:{port}", sysid=1, compid=1)
    link = Link(drone, inbox, time.time)
    link.start()
    time.sleep(0.3)
    flood = Flood(("127.0.0.1", port), _hostile(), rate).start() if rate else None
    sent = vehicle(port, seconds)
    time.sleep(0.3)
    if flood:
        flood.stop()
    link.stop()
    got = 0
    while not inbox.empty():
        _, msg, _ = inbox.get()
        if msg.get_type() == "GLOBAL_POSITION_INT" and msg.lat == -353632000:
            got += 1
    return sent, got, dict(link.counts)


def through_default_pymavlink(rate: float, seconds: float) -> tuple[int, int]:
    port = free_udp_port()
    conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", robust_parsing=True)
    got = [0]
    stop = threading.Event()

    def read():
        while not stop.is_set():
            msg = conn.recv_match(blocking=True, timeout=0.1)
            if (msg is not None and msg.get_type() == "GLOBAL_POSITION_INT"
                    and msg.get_srcSystem() == 1 and msg.lat == -353632000):
                got[0] += 1

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    flood = Flood(("127.0.0.1", port), _hostile(), rate).start() if rate else None
    sent = vehicle(port, seconds)
    time.sleep(0.3)
    if flood:
        flood.stop()
    stop.set()
    reader.join(2)
    conn.close()
    return sent, got[0]


def _hostile():
    h = Hostile(sysid=1, near=(-350000000, 1490000000, 590000), seed=3)
    h.kinds.remove(h.badly_signed)  # unsigned link: a spoof with the right ids is not garbage
    return h


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--rates", default="0,200,1000,5000")
    args = parser.parse_args()
    print("| flood (datagrams/s) | positions sent | via uav-stca Link | via pymavlink default "
          "parsing | Link: bad_frame, other_source |")
    print("|---:|---:|---:|---:|---|")
    for rate in (float(r) for r in args.rates.split(",")):
        sent, got, counts = through_link(rate, args.seconds)
        sent2, got2 = through_default_pymavlink(rate, args.seconds)
        print(f"| {rate:.0f} | {sent} | {got} ({got / sent:.0%}) | {got2} of {sent2} "
              f"({got2 / sent2:.0%}) | {counts.get('bad_frame', 0)}, "
              f"{counts.get('other_source', 0)} |", flush=True)


if __name__ == "__main__":
    main()
