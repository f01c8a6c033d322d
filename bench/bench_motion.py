"""Cost of the motion models, against constant velocity measured in the same run.

    python bench/bench_motion.py [--drones 10] [--scans 400] [--rounds 3] [--waypoints]

N drones circle one airframe (radii 8-30 m, both ways, 2-5 m/s) in AUTO, sending
GLOBAL_POSITION_INT at 10 Hz and their waypoint targets at 5 Hz: a target 30° ahead that
moves with the drone (issue 16's measure: every message a new waypoint, so every drone's
path is rounded along a new polygon every scan), or with --waypoints fixed waypoints every
30° round the circle, the next one ahead (an AUTO mission as flown); the scan loop runs
every t0 = 0.25 s. Reported per motion model: the mean cost of one scan (ms), its
ratio to constant velocity's, and its share of t0; and the cost of feeding one plot
to the tracker (the motion estimator's share). Not part of the test run.
"""

from __future__ import annotations

import argparse
import logging
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from daemon.config import config_from_dict  # noqa: E402
from daemon.mav.decode import decode  # noqa: E402
from daemon.model.motions import MOTIONS  # noqa: E402
from daemon.scan import ScanLoop  # noqa: E402
from tests.mavlink_fixtures import ORIGIN, gpi, heartbeat_mode, position_target  # noqa: E402

T0_S = 0.25


def flights(n: int, seconds: float, seed: int = 1, fixed: bool = False):
    """Per drone: (times, positions, velocities, targets) at 10 Hz on its circle; the
    target 30° ahead, or (fixed) the next of the waypoints every 30° round it."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, seconds, 0.1)
    out = []
    for _ in range(n):
        r, v = rng.uniform(8, 30), rng.uniform(2, 5) * rng.choice([-1, 1])
        phase = rng.uniform(0, 2 * math.pi)
        a = phase + v / r * t
        pos = np.column_stack([r * np.cos(a), r * np.sin(a), np.full_like(t, 6.0)])
        vel = np.column_stack([-v * np.sin(a), v * np.cos(a), np.zeros_like(t)])
        step = math.radians(30)
        if not fixed:
            ahead = a + math.copysign(step, v)
        elif v > 0:
            ahead = (np.floor(a / step) + 1) * step
        else:
            ahead = (np.ceil(a / step) - 1) * step
        target = np.column_stack([r * np.cos(ahead), r * np.sin(ahead), np.full_like(t, 6.0)])
        out.append((t, pos, vel, target))
    return out


def messages_of(n: int, scans: int, fixed: bool = False):
    """The flights' messages, (time s, kind 0 plot / 1 other, drone name, message) in
    time order: made once, fed to every model."""
    names = [f"d{k}" for k in range(n)]
    seconds = scans * T0_S + 1.0
    plan = flights(n, seconds, fixed=fixed)
    messages = []
    for name, (t, pos, vel, target) in zip(names, plan):
        for k in range(len(t)):
            messages.append((t[k], 0, name, gpi(1000 * t[k] + 1000, *pos[k],
                                                  vel_enu=tuple(vel[k]))))
            if k % 10 == 0:
                messages.append((t[k], 1, name, heartbeat_mode(3)))
            if k % 2 == 0:
                messages.append((t[k], 1, name, position_target(*target[k])))
    messages.sort(key=lambda m: (m[0], m[1]))
    return names, messages


def run(motion: str, names, messages, scans: int):
    """Mean cost (s) of one scan and of feeding one plot, with this motion model."""
    config = config_from_dict({"model": {"motion": motion},
                               "site": {"origin_lat_deg": ORIGIN[0], "origin_lon_deg": ORIGIN[1],
                                        "origin_alt_m": ORIGIN[2]}})
    loop = ScanLoop(names, config)
    feed_s = scan_s = 0.0
    plots = 0
    i = 0
    for s in range(1, scans + 1):
        now = s * T0_S
        start = time.perf_counter()
        while i < len(messages) and messages[i][0] <= now:
            _, kind, name, msg = messages[i]
            loop.feed(name, decode(msg), messages[i][0] + 0.05)
            plots += kind == 0
            i += 1
        middle = time.perf_counter()
        loop.scan(now + 0.05)
        scan_s += time.perf_counter() - middle
        feed_s += middle - start
    return scan_s / scans, feed_s / max(plots, 1)


def in_rounds(cases, measure, rounds: int) -> list[dict]:
    """Per round, {case: measure(case)} for every case, each round in another order, so
    that a machine that slows down during the run (seen here: shared cores) weighs on
    every case alike; take ratios within a round, then the median over rounds."""
    cases = list(cases)
    return [{c: measure(c) for c in cases[r % len(cases):] + cases[:r % len(cases)]}
            for r in range(rounds)]


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--drones", type=int, default=10)
    parser.add_argument("--scans", type=int, default=400)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--waypoints", action="store_true",
                        help="fixed waypoints every 30° instead of a target moving ahead")
    args = parser.parse_args()
    logging.disable(logging.WARNING)
    names, messages = messages_of(args.drones, args.scans, args.waypoints)
    rounds = in_rounds(MOTIONS, lambda m: run(m, names, messages, args.scans), args.rounds)
    targets = "fixed waypoints every 30°" if args.waypoints else "a target moving 30° ahead"
    print(f"{args.drones} drones, {args.scans} scans, t0 = {T0_S} s, {targets}, median of "
          f"{args.rounds} rounds\n")
    print("| motion | scan (ms) | × constant velocity | share of t0 | plot fed (µs) "
          "| × constant velocity |")
    print("|---|---:|---:|---:|---:|---:|")
    for motion in MOTIONS:
        scan_s = statistics.median(r[motion][0] for r in rounds)
        plot_s = statistics.median(r[motion][1] for r in rounds)
        scan_x = statistics.median(r[motion][0] / r["constant-velocity"][0] for r in rounds)
        plot_x = statistics.median(r[motion][1] / r["constant-velocity"][1] for r in rounds)
        print(f"| {motion} | {scan_s * 1e3:.2f} | {scan_x:.2f} | "
              f"{scan_s / T0_S:.2%} | {plot_s * 1e6:.0f} | {plot_x:.2f} |")


if __name__ == "__main__":
    main()
