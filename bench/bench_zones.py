"""Cost of site zones: a scan of N drones against Z zones, as ratios to a pairs-only scan
measured in the same run.

    python bench/bench_zones.py [--drones 10] [--scans 400] [--rounds 3]

The drones of bench/bench_motion.py (circling one airframe in AUTO, 10 Hz positions, the
default manoeuvre+intent model, t0 = 0.25 s) on a site of 100 zones (boxes, cylinders,
polygons, a keep-in hangar) within 60 m, and of 1000 zones over 600 m (a large site: most
far from every drone, so pruned). Reported: the mean cost of one scan (ms), its ratio to
the pairs-only scan, its share of t0, the zones' own share (the scan less the pairs-only
scan of the same round), and the drone-zone tests the bounding boxes left of
N x Z. Rounds of every case, each in another order; medians. Not part of the test run.
"""

from __future__ import annotations

import argparse
import logging
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_motion import T0_S, in_rounds, messages_of  # noqa: E402

from daemon.config import config_from_dict  # noqa: E402
from daemon.mav.decode import decode  # noqa: E402
from daemon.model import pipeline  # noqa: E402
from daemon.scan import ScanLoop  # noqa: E402
from tests.mavlink_fixtures import ORIGIN  # noqa: E402

SITE = {"origin_lat_deg": ORIGIN[0], "origin_lon_deg": ORIGIN[1], "origin_alt_m": ORIGIN[2]}


def site_zones(count: int, spread_m: float, seed: int = 2) -> list[dict]:
    """count zones scattered over +-spread_m: a third each boxes, cylinders, polygons; the
    first is the hangar (keep-in)."""
    rng = np.random.default_rng(seed)
    out = [{"name": "hangar", "kind": "keep-in", "shape": "box", "center_m": [0.0, 0.0, 10.0],
            "size_m": [2 * spread_m + 40, 2 * spread_m + 40, 20.0], "margin_m": 1.0}]
    for k in range(1, count):
        e, n = (float(x) for x in rng.uniform(-spread_m, spread_m, 2))
        kind = ("obstacle", "restricted")[k % 2]
        if k % 3 == 0:
            out.append({"name": f"z{k}", "kind": kind, "shape": "box", "center_m": [e, n, 2.0],
                        "size_m": [float(rng.uniform(2, 20)), float(rng.uniform(2, 6)), 4.0],
                        "heading_deg": float(rng.uniform(0, 180)), "margin_m": 1.0})
        elif k % 3 == 1:
            out.append({"name": f"z{k}", "kind": kind, "shape": "cylinder", "center_m": [e, n],
                        "radius_m": float(rng.uniform(0.5, 3)), "lower_m": 0.0,
                        "upper_m": float(rng.uniform(3, 12)), "margin_m": 1.0})
        else:
            r = float(rng.uniform(2, 6))
            a = np.sort(rng.uniform(0, 2 * np.pi, 5))
            out.append({"name": f"z{k}", "kind": kind, "shape": "polygon",
                        "vertices_m": [[e + r * float(np.cos(t)), n + r * float(np.sin(t))]
                                       for t in a],
                        "lower_m": 0.0, "upper_m": 8.0, "margin_m": 0.5})
    return out


def run(zones: list[dict], names, messages, scans: int):
    """Mean cost (s) of one scan, and the mean drone-zone tests per scan."""
    config = config_from_dict({"site": SITE, "zones": zones})
    loop = ScanLoop(names, config)
    tested = [0]
    reaching = pipeline._drones_reaching

    def counting(*a, **k):
        mask = reaching(*a, **k)
        tested[0] += int(mask.sum())
        return mask

    pipeline._drones_reaching = counting
    try:
        scan_s, i = 0.0, 0
        for s in range(1, scans + 1):
            now = s * T0_S
            while i < len(messages) and messages[i][0] <= now:
                _, _, name, msg = messages[i]
                loop.feed(name, decode(msg), messages[i][0] + 0.05)
                i += 1
            start = time.perf_counter()
            loop.scan(now + 0.05)
            scan_s += time.perf_counter() - start
    finally:
        pipeline._drones_reaching = reaching
    return scan_s / scans, tested[0] / scans


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--drones", type=int, default=10)
    parser.add_argument("--scans", type=int, default=400)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    logging.disable(logging.WARNING)
    names, messages = messages_of(args.drones, args.scans)
    cases = {"pairs only": [], "100 zones within 60 m": site_zones(100, 60.0),
             "1000 zones over 600 m": site_zones(1000, 600.0)}
    labels = list(cases)
    rounds = in_rounds(labels, lambda c: run(cases[c], names, messages, args.scans),
                       args.rounds)
    print(f"{args.drones} drones, default model, {args.scans} scans, t0 = {T0_S} s, median of "
          f"{args.rounds} rounds\n")
    print("| site | scan (ms) | × pairs only | share of t0 | zones' own share of t0 | "
          "drone-zone tests per scan |")
    print("|---|---:|---:|---:|---:|---:|")
    for c in labels:
        scan_s = statistics.median(r[c][0] for r in rounds)
        ratio = statistics.median(r[c][0] / r["pairs only"][0] for r in rounds)
        own_s = statistics.median(r[c][0] - r["pairs only"][0] for r in rounds)
        tested = statistics.median(r[c][1] for r in rounds)
        of = args.drones * len(cases[c])
        print(f"| {c} | {scan_s * 1e3:.2f} | {ratio:.2f} | {scan_s / T0_S:.2%} | "
              f"{own_s / T0_S:.2%} | {tested:.0f} of {of} |")


if __name__ == "__main__":
    main()
