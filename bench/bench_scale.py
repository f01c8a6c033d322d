"""A dense site's scan cost: 10, 30, 100 and 300 drones, against t0.

    python bench/bench_scale.py [--drones 10,30,100,300] [--scans 120] [--rounds 3]

The site: hangars 200 m apart on a grid, ten drones in each circling its airframe (radii
8-30 m, both ways, 2-5 m/s, 6 m up) in AUTO, the next waypoint every 30° round the circle
(bench/bench_motion.py's flights, one hangar each); GLOBAL_POSITION_INT at 10 Hz, HEARTBEAT
at 1 Hz, the target at 5 Hz. The scan loop runs every t0 = 0.25 s. Reported per number of
drones, for the default model and constant velocity: the mean cost of one scan (ms) and its
share of t0, the worst scan's, and the default's ratio to constant velocity's in the same
round (the median over rounds). Not part of the test run.
"""

from __future__ import annotations

import argparse
import functools
import logging
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_motion import T0_S, flights, in_rounds  # noqa: E402

from daemon.config import config_from_dict  # noqa: E402
from daemon.mav.decode import decode  # noqa: E402
from daemon.scan import ScanLoop  # noqa: E402
from tests.mavlink_fixtures import ORIGIN, gpi, heartbeat_mode, position_target  # noqa: E402

PER_HANGAR = 10
HANGAR_SPACING_M = 200.0
MODELS = ("manoeuvre+intent", "constant-velocity")


def site_messages(n: int, scans: int):
    """n drones in hangars of PER_HANGAR: (names, decoded messages in time order as
    (time s, drone, observation))."""
    names = [f"d{k}" for k in range(n)]
    seconds = scans * T0_S + 1.0
    hangars = (n + PER_HANGAR - 1) // PER_HANGAR
    side = int(np.ceil(np.sqrt(hangars)))
    out = []
    for h in range(hangars):
        centre = np.array([HANGAR_SPACING_M * (h % side), HANGAR_SPACING_M * (h // side), 0.0])
        members = names[h * PER_HANGAR:(h + 1) * PER_HANGAR]
        for name, (t, pos, vel, target) in zip(members, flights(len(members), seconds,
                                                                seed=h + 1, fixed=True)):
            pos, target = pos + centre, target + centre
            for k in range(len(t)):
                out.append((t[k], name, decode(gpi(1000 * t[k] + 1000, *pos[k],
                                                   vel_enu=tuple(vel[k])))))
                if k % 10 == 0:
                    out.append((t[k], name, decode(heartbeat_mode(3))))
                if k % 2 == 0:
                    out.append((t[k], name, decode(position_target(*target[k]))))
    out.sort(key=lambda m: m[0])
    return names, out


def run(motion: str, names, messages, scans: int) -> tuple[float, float]:
    """(mean, worst) cost (s) of one scan with this motion model."""
    config = config_from_dict({"model": {"motion": motion},
                               "site": {"origin_lat_deg": ORIGIN[0], "origin_lon_deg": ORIGIN[1],
                                        "origin_alt_m": ORIGIN[2]}})
    loop = ScanLoop(names, config, draw_paths=False)
    costs = []
    i = 0
    for s in range(1, scans + 1):
        now = s * T0_S
        while i < len(messages) and messages[i][0] <= now:
            t, name, obs = messages[i]
            loop.feed(name, obs, t + 0.05)
            i += 1
        start = time.perf_counter()
        loop.scan(now + 0.05)
        costs.append(time.perf_counter() - start)
    steady = costs[8:]  # past the first scans, while the tracks start
    return statistics.fmean(steady), max(steady)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--drones", default="10,30,100,300")
    parser.add_argument("--scans", type=int, default=120)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    logging.disable(logging.WARNING)
    print(f"hangars of {PER_HANGAR} drones {HANGAR_SPACING_M:.0f} m apart, {args.scans} scans, "
          f"t0 = {T0_S} s, median of {args.rounds} rounds\n")
    print("| drones | model | scan (ms) | share of t0 | worst scan (ms) | × constant velocity |")
    print("|---:|---|---:|---:|---:|---:|")
    for n in (int(x) for x in args.drones.split(",")):
        names, messages = site_messages(n, args.scans)
        site = functools.partial(run, names=names, messages=messages, scans=args.scans)
        rounds = in_rounds(MODELS, site, args.rounds)
        for motion in MODELS:
            mean_s = statistics.median(r[motion][0] for r in rounds)
            worst_s = statistics.median(r[motion][1] for r in rounds)
            ratio = statistics.median(r[motion][0] / r[MODELS[-1]][0] for r in rounds)
            print(f"| {n} | {motion} | {mean_s * 1e3:.2f} | {mean_s / T0_S:.1%} | "
                  f"{worst_s * 1e3:.1f} | {ratio:.2f} |", flush=True)


if __name__ == "__main__":
    main()
