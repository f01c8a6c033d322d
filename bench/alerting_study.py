"""Alerting study: thousands of random two-drone encounters through the real
tracker, scan loop and alert engine, varying the look-ahead p, the scan
interval t0, the velocity estimator and the GPS noise, one at a time around
the shipped defaults.

Encounters: two drones at hangar speeds (1-8 m/s), random headings, a planned
closest approach spread around the 5 m / 2 m ellipsoid (0-15 m horizontal,
0-5 m vertical) 25 s in. Half fly at constant velocity; half start from a
hover 8-20 s before the closest approach and accelerate (2-3 m/s^2), as the
SITL head-on did. Truth is the simulated trajectory at 100 Hz (the flown
closest approach, not the planned one). Each drone sends GLOBAL_POSITION_INT at
10 Hz with Gaussian position noise (horizontal and vertical sigma = the noise
setting) and velocity noise (0.1 m/s), delayed 30-80 ms.

Counted per setting:
- missed: truth inside the volume, no warning raised before the closest approach;
- false: a warning where the flown closest approach stays outside the volume;
- lead: closest-approach time minus the warning's (and the caution's), in s.

    python bench/alerting_study.py [--encounters N] [--plot bench/alerting_study.png]
"""

from __future__ import annotations

import argparse
import logging
import multiprocessing
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pymap3d

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from daemon.config import config_from_dict  # noqa: E402
from daemon.mavlink_units import Plot  # noqa: E402
from daemon.scan import ScanLoop  # noqa: E402

SITE = (-35.3632, 149.1652, 584.0)
A_M, C_M = 5.0, 2.0
T_CPA_S, DURATION_S, RATE_HZ, TRUTH_HZ = 25.0, 35.0, 10.0, 100.0
DEFAULTS = {"p": 10.0, "t0": 0.25, "estimator": "filtered", "noise": 0.3}
SETTINGS = ([("p", v) for v in (6.0, 10.0, 15.0, 20.0)]
            + [("t0", v) for v in (0.5, 1.0)]
            + [("estimator", v) for v in ("difference", "reported")]
            + [("noise", v) for v in (0.1, 1.0)])


@dataclass
class Encounter:
    truth_t: np.ndarray  # (K,)
    truth_pos: np.ndarray  # (2, K, 3) ENU m
    truth_vel: np.ndarray  # (2, K, 3)


def make_encounter(rng: np.random.Generator) -> Encounter:
    t = np.arange(0.0, DURATION_S, 1.0 / TRUTH_HZ)
    speeds = rng.uniform(1.0, 8.0, 2)
    headings = rng.uniform(0, 2 * np.pi, 2)
    vel = np.stack([np.array([s * np.sin(h), s * np.cos(h), 0.0])
                    for s, h in zip(speeds, headings)])
    vel[:, 2] = rng.choice([0.0, 0.0, 0.0, 1.0], 2) * rng.uniform(-1.0, 1.0, 2)
    miss_h, miss_v = rng.uniform(0.0, 15.0), rng.uniform(0.0, 5.0)
    rel_v = vel[1] - vel[0]
    horiz = rel_v[:2] / (np.linalg.norm(rel_v[:2]) + 1e-9)
    offset = np.array([-horiz[1] * miss_h, horiz[0] * miss_h, miss_v])  # across the track
    at_cpa = np.array([[0.0, 0.0, 8.0], [0.0, 0.0, 8.0] + offset])
    pos = np.empty((2, t.size, 3))
    vels = np.empty((2, t.size, 3))
    accelerating = rng.random() < 0.5
    for d in range(2):
        if accelerating:  # hover, then accelerate along the track to its speed
            accel = rng.uniform(2.0, 3.0)
            t_go = T_CPA_S - rng.uniform(8.0, 20.0)
            speed_t = np.clip((t - t_go) * accel, 0.0, speeds[d]) / speeds[d]
            # distance along the track, relative to the point reached at T_CPA_S
            along = np.cumsum(speed_t) / TRUTH_HZ
            along -= np.interp(T_CPA_S, t, along)
            pos[d] = at_cpa[d] + along[:, None] * vel[d]
            vels[d] = speed_t[:, None] * vel[d]
        else:
            pos[d] = at_cpa[d] + (t - T_CPA_S)[:, None] * vel[d]
            vels[d] = np.broadcast_to(vel[d], (t.size, 3))
    return Encounter(t, pos, vels)


def truth_of(enc: Encounter):
    rel = enc.truth_pos[1] - enc.truth_pos[0]
    k = int(np.argmin(np.linalg.norm(rel, axis=1)))
    h, v = float(np.hypot(rel[k, 0], rel[k, 1])), float(abs(rel[k, 2]))
    inside = (np.hypot(rel[:, 0], rel[:, 1]) / A_M) ** 2 + (rel[:, 2] / C_M) ** 2 <= 1.0
    return {"t_cpa": float(enc.truth_t[k]), "h": h, "v": v, "conflict": bool(inside.any())}


def run_encounter(enc: Encounter, setting: dict, rng: np.random.Generator) -> dict:
    config = config_from_dict({
        "model": {"horizontal_m": A_M, "vertical_m": C_M, "lookahead_s": setting["p"]},
        "alerts": {"caution_lookahead_s": max(20.0, setting["p"])},
        "scan": {"interval_s": setting["t0"]},
        "tracker": {"velocity": setting["estimator"]},
        "site": {"origin_lat_deg": SITE[0], "origin_lon_deg": SITE[1],
                 "origin_alt_m": SITE[2]},
    })
    loop = ScanLoop(["a", "b"], config)
    step = int(TRUTH_HZ / RATE_HZ)
    plots = []
    for d, name in enumerate(("a", "b")):
        phase = rng.integers(0, step)
        idx = np.arange(phase, enc.truth_t.size, step)
        noise = rng.normal(0.0, setting["noise"], (idx.size, 3))
        p = enc.truth_pos[d, idx] + noise
        lat, lon, alt = pymap3d.enu2geodetic(p[:, 0], p[:, 1], p[:, 2], *SITE)
        vel = enc.truth_vel[d, idx] + rng.normal(0.0, 0.1, (idx.size, 3))
        latency = rng.uniform(0.03, 0.08, idx.size)
        for k in range(idx.size):
            t = enc.truth_t[idx[k]]
            plot = Plot(100.0 + t, float(lat[k]), float(lon[k]), float(alt[k]), float(p[k, 2]),
                        tuple(float(x) for x in vel[k]), None, round(lat[k] * 1e7),
                        round(lon[k] * 1e7))
            plots.append((t + latency[k], name, plot))
    plots.sort(key=lambda item: item[0])
    first = {"warning": None, "caution": None}
    scan_t, i = setting["t0"], 0
    while scan_t < DURATION_S:
        while i < len(plots) and plots[i][0] <= scan_t:
            loop.tracker.add_plot(plots[i][1], plots[i][2], plots[i][0])
            i += 1
        for e in loop.scan(scan_t).events:
            if e.event == "alert" and first.get(e.level) is None:
                first[e.level] = scan_t
        scan_t += setting["t0"]
    return first


def study_one(args) -> list[dict]:
    key, value, n, seed = args
    setting = dict(DEFAULTS, **{key: value})
    rng = np.random.default_rng(seed)  # the same encounters for every setting
    out = []
    for _ in range(n):
        enc = make_encounter(rng)
        truth = truth_of(enc)
        first = run_encounter(enc, setting, np.random.default_rng(rng.integers(1 << 32)))
        out.append({**truth, "warning": first["warning"], "caution": first["caution"]})
    return out


def q(xs, k) -> float:
    return float(np.percentile(xs, k)) if xs else float("nan")


def summarise(rows: list[dict]) -> dict:
    conflicts = [r for r in rows if r["conflict"]]
    safe = [r for r in rows if not r["conflict"]]
    missed = [r for r in conflicts if r["warning"] is None or r["warning"] >= r["t_cpa"]]
    false = [r for r in safe if r["warning"] is not None]
    near = [r for r in false if (r["h"] / A_M) ** 2 + (r["v"] / C_M) ** 2 <= 4.0]
    lead = [r["t_cpa"] - r["warning"] for r in conflicts if r not in missed]
    lead_c = [r["t_cpa"] - min(x for x in (r["caution"], r["warning"]) if x is not None)
              for r in conflicts if r["caution"] is not None or r["warning"] is not None]
    return {"encounters": len(rows), "conflicts": len(conflicts), "missed": len(missed),
            "false": len(false), "false_near": len(near), "safe": len(safe),
            "lead_median": q(lead, 50), "lead_p10": q(lead, 10),
            "caution_lead_median": q(lead_c, 50), "leads": lead}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--encounters", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--plot", default=None, help="write the lead-time plot (PNG)")
    args = parser.parse_args()
    logging.disable(logging.WARNING)  # rejections are counted by the tracker, not printed
    jobs = [(key, value, args.encounters, args.seed) for key, value in SETTINGS]
    with multiprocessing.Pool() as pool:
        results = pool.map(study_one, jobs)
    print(f"{args.encounters} encounters per setting; defaults p = {DEFAULTS['p']:g} s, "
          f"t0 = {DEFAULTS['t0']:g} s, {DEFAULTS['estimator']}, noise {DEFAULTS['noise']:g} m")
    print("| setting | conflicts | missed | false (of which near) | warning lead median / p10 (s)"
          " | caution lead median (s) |")
    print("|---|---:|---:|---:|---:|---:|")
    summaries = []
    for (key, value), rows in zip(SETTINGS, results):
        s = summarise(rows)
        summaries.append(((key, value), s))
        mark = " (default)" if DEFAULTS[key] == value else ""
        print(f"| {key} = {value}{mark} | {s['conflicts']} | {s['missed']} | "
              f"{s['false']} ({s['false_near']}) | {s['lead_median']:.1f} / {s['lead_p10']:.1f} |"
              f" {s['caution_lead_median']:.1f} |")
    if args.plot:
        plot(summaries, args.plot)


def plot(summaries, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 4))
    labels = [f"{k}={v}" for (k, v), _ in summaries]
    ax.boxplot([s["leads"] for _, s in summaries], showfliers=False)
    ax.set_xticks(range(1, len(labels) + 1), labels, rotation=30, ha="right")
    for y, name in ((18, "FLARM level 1"), (13, "FLARM level 2"), (8, "FLARM level 3")):
        ax.axhline(y, linestyle=":", color="grey")
        ax.text(len(labels) + 0.6, y, name, va="center", fontsize=8)
    ax.set_ylabel("warning lead before closest approach (s)")
    ax.set_title("uav-stca alerting study: warning lead time, conflicts only")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    print(f"plot: {path}")


if __name__ == "__main__":
    main()
