"""Which velocity estimator to ship: measured on the recorded SITL encounters.

    python bench/velocity_estimators.py [SCENARIO_DIR ...]

For each estimator (difference, reported, filtered) it reports
1. velocity error against the simulator's truth (SIM_STATE, which the product
   never reads as an input): RMS and 95th percentile of |v_est - v_true|, over
   the encounter window of each scenario (scenario.json times), both drones;
2. the alerting outcome of a replay with the acceptance volume (ellipsoid
   5 m / 2 m, p = 10 s): warning lead time before the measured closest approach
   for conflict scenarios, and warnings raised on safe ones (false alerts).
Prints a markdown table for docs/design/telemetry-to-alerts.md.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from pathlib import Path

from daemon.config import Config
from daemon.mav.dialect import mavutil
from daemon.mav.source import SourceFilter
from daemon.mav.units import plot_from_global_position_int
from daemon.offline.replay import DroneLog, replay
from daemon.tracking.tracker import Tracker

ROOT = Path(__file__).resolve().parent.parent / "sitl_scenarios" / "recorded"
ESTIMATORS = ("difference", "reported", "filtered")


def velocity_errors(tlog: Path, estimator: str, window: tuple[float, float]) -> list[float]:
    config = dataclasses.replace(Config(), tracker=dataclasses.replace(
        Config().tracker, velocity=estimator))
    tracker = Tracker(["d"], config)
    source = SourceFilter()
    truth = []  # (time, (ve, vn, vu))
    estimates = []
    mlog = mavutil.mavlogfile(str(tlog))
    while (msg := mlog.recv_msg()) is not None:
        if msg.get_type() == "BAD_DATA" or not source.accepts(msg, msg._timestamp):
            continue
        t = msg._timestamp
        if msg.get_type() == "SIM_STATE":
            truth.append((t, (msg.ve, msg.vn, -msg.vd)))
        elif msg.get_type() == "GLOBAL_POSITION_INT":
            plot = plot_from_global_position_int(msg)
            if tracker.add_plot("d", plot, t) is None and window[0] <= t <= window[1]:
                estimates.append((t, tracker.tracks["d"].vel_mps))
    errors = []
    j = 0
    for t, v in estimates:
        while j + 1 < len(truth) and abs(truth[j + 1][0] - t) <= abs(truth[j][0] - t):
            j += 1
        if truth and abs(truth[j][0] - t) < 0.06:
            errors.append(math.dist(v, truth[j][1]))
    return errors


def percentile(values, q):
    s = sorted(values)
    return s[min(len(s) - 1, int(q * len(s)))]


def alert_outcome(folder: Path, estimator: str):
    scenario = json.loads((folder / "scenario.json").read_text())
    base = Config()
    config = dataclasses.replace(base, tracker=dataclasses.replace(base.tracker,
                                                                   velocity=estimator))
    events = []
    replay([DroneLog("drone1", str(folder / "drone1.tlog")),
            DroneLog("drone2", str(folder / "drone2.tlog"))], config, on_event=events.append)
    warnings = [e for e in events if e.event == "alert" and e.level == "warning"]
    conflict = scenario["expected"].startswith("conflict")
    cpa_t = scenario["closest_approach"]["time_unix"]
    lead = cpa_t - warnings[0].time_s if warnings else None
    return conflict, lead, len(warnings)


def main(folders):
    rows = []
    for est in ESTIMATORS:
        errors, leads, false_alerts, missed = [], [], 0, 0
        for folder in folders:
            scenario = json.loads((folder / "scenario.json").read_text())
            window = (scenario["times"]["encounter_start_unix"],
                      scenario["times"]["encounter_end_unix"])
            for drone in ("drone1", "drone2"):
                errors += velocity_errors(folder / f"{drone}.tlog", est, window)
            conflict, lead, n_warn = alert_outcome(folder, est)
            if conflict:
                if lead is None or lead <= 0:
                    missed += 1
                else:
                    leads.append(f"{folder.name[0]} {lead:.1f}")
            elif n_warn:
                false_alerts += n_warn
        rms = math.sqrt(sum(e * e for e in errors) / len(errors))
        rows.append((est, len(errors), rms, percentile(errors, 0.95), max(errors),
                     ", ".join(leads), missed, false_alerts))
    print("| estimator | samples | RMS error | 95 % | max | warning lead before CPA (s) "
          "| missed | false warnings |")
    print("|---|---:|---:|---:|---:|---|---:|---:|")
    for est, n, rms, p95, worst, leads, missed, false in rows:
        print(f"| {est} | {n} | {rms:.3f} m/s | {p95:.3f} m/s | {worst:.3f} m/s | {leads} "
              f"| {missed} | {false} |")


if __name__ == "__main__":
    given = [Path(p) for p in sys.argv[1:]] or sorted(p for p in ROOT.iterdir() if p.is_dir())
    main(given)
