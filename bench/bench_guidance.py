"""What resolution guidance costs a scan: 10 drones, 3 warnings up, against t0.

    python bench/bench_guidance.py [--rounds 5]

The site: three pairs flying head-on at each other at 1 m/s each, 60 m apart at the start,
on lanes 30 m apart, 6 m up, and four drones hovering 100 m away; GLOBAL_POSITION_INT at
10 Hz, HEARTBEAT at 1 Hz; the scan loop every t0 = 0.25 s with the default model. The scans
timed are those with all three warnings up. In the same round the same messages are
scanned with `[guidance] enabled = false`; reported: both scans' mean cost (ms), guidance's
own cost as a share of t0 (the target: at most 5 %), and the ratio (median over rounds).
Not part of the test run.
"""

from __future__ import annotations

import argparse
import logging
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from daemon.config import config_from_dict  # noqa: E402
from daemon.mav.decode import decode  # noqa: E402
from daemon.scan import ScanLoop  # noqa: E402
from tests.mavlink_fixtures import ORIGIN, gpi, heartbeat_mode  # noqa: E402

T0_S = 0.25
SECONDS = 34.0


def site_messages():
    """(names, decoded messages in time order as (time s, drone, observation))."""
    drones = []
    for lane in range(3):
        y = 30.0 * lane
        drones.append((f"w{lane}", (-30.0, y, 6.0), (1.0, 0.0, 0.0)))
        drones.append((f"e{lane}", (30.0, y, 6.0), (-1.0, 0.0, 0.0)))
    drones += [(f"h{k}", (100.0 + 20.0 * k, 0.0, 6.0), (0.0, 0.0, 0.0)) for k in range(4)]
    out = []
    for k in range(int(SECONDS * 10)):
        t = k * 0.1
        for name, pos, vel in drones:
            at = tuple(p + v * t for p, v in zip(pos, vel))
            out.append((t, name, decode(gpi(1000 * t + 1000, *at, vel_enu=vel))))
            if k % 10 == 0:
                out.append((t, name, decode(heartbeat_mode(3))))
    return [d[0] for d in drones], out


def run(enabled: bool, names, messages) -> float:
    """The mean cost (s) of the scans with three warnings up."""
    config = config_from_dict({"guidance": {"enabled": enabled},
                               "site": {"origin_lat_deg": ORIGIN[0], "origin_lon_deg": ORIGIN[1],
                                        "origin_alt_m": ORIGIN[2]}})
    loop = ScanLoop(names, config, draw_paths=False)
    costs, i = [], 0
    for s in range(1, int(SECONDS / T0_S)):
        now = s * T0_S
        while i < len(messages) and messages[i][0] <= now:
            t, name, obs = messages[i]
            loop.feed(name, obs, t + 0.05)
            i += 1
        start = time.perf_counter()
        loop.scan(now + 0.05)
        cost = time.perf_counter() - start
        if sum(level == "warning" for level in loop.active_alerts().values()) == 3:
            costs.append(cost)
    assert costs, "no scan had three warnings up"
    return statistics.fmean(costs)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    logging.disable(logging.WARNING)
    names, messages = site_messages()
    rounds = []
    for r in range(args.rounds):
        order = (True, False) if r % 2 == 0 else (False, True)
        rounds.append({enabled: run(enabled, names, messages) for enabled in order})
    on = statistics.median(r[True] for r in rounds)
    off = statistics.median(r[False] for r in rounds)
    share = statistics.median((r[True] - r[False]) / T0_S for r in rounds)
    ratio = statistics.median(r[True] / r[False] for r in rounds)
    print(f"10 drones, 3 warnings up, t0 = {T0_S} s, median of {args.rounds} rounds\n")
    print("| scan with guidance (ms) | without (ms) | guidance's share of t0 | ratio |")
    print("|---:|---:|---:|---:|")
    print(f"| {on * 1e3:.2f} | {off * 1e3:.2f} | {share:.1%} | {ratio:.2f} |")


if __name__ == "__main__":
    main()
