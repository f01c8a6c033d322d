"""Does the dashboard slow the scan loop? Scan time with and without it.

Replays the recorded head-on encounter's messages through a ScanLoop (messages
pre-read, so no file I/O is timed) and times each scan: alone, and with the
dashboard's snapshot update in the scan thread plus a renderer thread drawing
the full 200x60 screen, as rich Live does at 4 Hz. Ratios against the baseline
measured in the same run. Replay runs far faster than real time, so the
renderer redraws back to back, not at 4 Hz: an upper bound on its cost.

    python bench/bench_dashboard.py
"""

from __future__ import annotations

import statistics
import threading
import time
from pathlib import Path

from rich.console import Console

from daemon.config import Config
from daemon.dashboard import DashboardState, render
from daemon.mav.decode import decode
from daemon.offline.player import autopilot_messages
from daemon.scan import ScanLoop

ROOT = Path(__file__).resolve().parent.parent
FOLDER = ROOT / "sitl_scenarios" / "recorded" / "a_head_on_same_alt"


def messages():
    """(time, drone, message) of both autopilots, in time order."""
    out = [(t, name, msg) for name in ("drone1", "drone2")
           for t, msg in autopilot_messages(str(FOLDER / f"{name}.tlog"))]
    out.sort(key=lambda item: item[0])
    return out


class Renderer:
    """Redraws the 200x60 dashboard from the latest snapshot until stopped."""

    def __init__(self, state, stop):
        self.state, self.stop, self.times = state, stop, []

    def run(self):
        with open("/dev/null", "w") as sink:
            console = Console(width=200, height=60, file=sink)
            while not self.stop.wait(0.001):
                if self.state.snapshot is not None:
                    t0 = time.perf_counter()
                    console.print(render(self.state.snapshot, 200, 60))
                    self.times.append(time.perf_counter() - t0)


def run(msgs, config, with_dashboard: bool, repeats: int = 3):
    times, renders = [], []
    for _ in range(repeats):
        loop = ScanLoop(["drone1", "drone2"], config)
        state = DashboardState(config)
        stop = threading.Event()
        renderer = Renderer(state, stop)
        thread = threading.Thread(target=renderer.run, daemon=True)
        if with_dashboard:
            thread.start()
        start, k = msgs[0][0], 1
        interval = config.scan.interval_s
        for t, name, msg in msgs:
            while t >= start + k * interval:
                t0 = time.perf_counter()
                result = loop.scan(start + k * interval)
                if with_dashboard:
                    state.update(result)
                times.append(time.perf_counter() - t0)
                k += 1
                if with_dashboard:
                    time.sleep(0.0005)  # let the renderer run as it would between scans
            loop.feed(name, decode(msg), t)
        stop.set()
        if with_dashboard:
            thread.join(1)
        renders += renderer.times
    return times, renders


def main():
    config = Config()
    msgs = messages()
    base, _ = run(msgs, config, False)
    dash, renders = run(msgs, config, True)
    b50, d50 = statistics.median(base), statistics.median(dash)
    b99 = statistics.quantiles(base, n=100)[98]
    d99 = statistics.quantiles(dash, n=100)[98]
    print(f"scans: {len(base)} without, {len(dash)} with the dashboard")
    print(f"scan time median: {b50 * 1e3:.3f} ms without, {d50 * 1e3:.3f} ms with "
          f"(ratio {d50 / b50:.2f})")
    print(f"scan time p99:    {b99 * 1e3:.3f} ms without, {d99 * 1e3:.3f} ms with "
          f"(ratio {d99 / b99:.2f})")
    if renders:
        print(f"one 200x60 redraw: median {statistics.median(renders) * 1e3:.1f} ms "
              f"({len(renders)} redraws), on its own thread")
    print(f"scan interval t0 = {config.scan.interval_s * 1e3:.0f} ms")


if __name__ == "__main__":
    main()
