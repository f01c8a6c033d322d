"""Benchmark of daemon.em against baselines measured in the same run.

    python bench/bench_em.py [--pairs 1000000] [--repeat 5]

Prints a markdown table: predictions per second of `predict` for 1e6 pairs
per shape, against (a) a straightforward vectorised numpy implementation of the
same quadratic and (b) a per-pair Python loop; and `predict_pairs` for fleets of
N drones against testing every pair. Ratios are ours / baseline (higher is
better for rates, lower for times). Not part of the test run.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import time

import numpy as np

from daemon.em import Cylinder, Ellipsoid, predict, predict_pairs


def plain_numpy(s, v, volume, p):
    """The textbook version: quadratic formula on (N, 3) arrays, no special care."""
    if isinstance(volume, Ellipsoid):
        scale = np.array([1.0, 1.0, volume.horizontal_m / volume.vertical_m])
        s2, v2 = s * scale, v * scale
        a = np.sum(v2 * v2, axis=1)
        b = 2 * np.sum(s2 * v2, axis=1)
        c = np.sum(s2 * s2, axis=1) - volume.horizontal_m**2
        d = b * b - 4 * a * c
        with np.errstate(all="ignore"):
            t1 = (-b - np.sqrt(d)) / (2 * a)
            t2 = (-b + np.sqrt(d)) / (2 * a)
        conflict = (d >= 0) & (t2 >= 0) & (t1 <= p)
    else:
        a = np.sum(v[:, :2] ** 2, axis=1)
        b = 2 * np.sum(s[:, :2] * v[:, :2], axis=1)
        c = np.sum(s[:, :2] ** 2, axis=1) - volume.radius_m**2
        d = b * b - 4 * a * c
        with np.errstate(all="ignore"):
            t1 = (-b - np.sqrt(d)) / (2 * a)
            t2 = (-b + np.sqrt(d)) / (2 * a)
            za = (-volume.half_height_m - s[:, 2]) / v[:, 2]
            zb = (volume.half_height_m - s[:, 2]) / v[:, 2]
        t1 = np.maximum(t1, np.minimum(za, zb))
        t2 = np.minimum(t2, np.maximum(za, zb))
        conflict = (d > 0) & (t1 < t2) & (t2 > 0) & (t1 < p)
    t_in = np.where(conflict, np.clip(t1, 0, p), np.nan)
    t_out = np.where(conflict, np.clip(t2, 0, p), np.nan)
    vv = np.sum(v * v, axis=1)
    t_cpa = np.clip(np.where(vv > 0, -np.sum(s * v, axis=1) / np.where(vv > 0, vv, 1), 0), 0, p)
    at = s + t_cpa[:, None] * v
    return conflict, t_in, t_out, t_cpa, np.hypot(at[:, 0], at[:, 1]), np.abs(at[:, 2])


def python_loop(s, v, volume, p):
    """One pair at a time in plain Python (the ellipsoid's quadratic)."""
    out = []
    a_h = volume.horizontal_m if isinstance(volume, Ellipsoid) else volume.radius_m
    c_v = volume.vertical_m if isinstance(volume, Ellipsoid) else volume.half_height_m
    k = a_h / c_v
    for (sx, sy, sz), (vx, vy, vz) in zip(s.tolist(), v.tolist()):
        sz, vz = sz * k, vz * k
        a = vx * vx + vy * vy + vz * vz
        b = 2 * (sx * vx + sy * vy + sz * vz)
        c = sx * sx + sy * sy + sz * sz - a_h * a_h
        d = b * b - 4 * a * c
        if a == 0 or d < 0:
            out.append(a == 0 and c <= 0)
            continue
        r = math.sqrt(d)
        t1, t2 = (-b - r) / (2 * a), (-b + r) / (2 * a)
        out.append(t2 >= 0 and t1 <= p)
    return out


def best_of(repeat, fn, *args):
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn(*args)
        best = min(best, time.perf_counter() - t0)
    return best


def bench_predict(n_pairs, repeat):
    rng = np.random.default_rng(1)
    s = rng.uniform(-100, 100, (n_pairs, 3))
    v = rng.uniform(-10, 10, (n_pairs, 3))
    loop_n = min(n_pairs, 20_000)
    rows = []
    for volume in (Ellipsoid(5.0, 2.0), Cylinder(5.0, 2.0)):
        ours = best_of(repeat, predict, s, v, volume, 10.0)
        plain = best_of(repeat, plain_numpy, s, v, volume, 10.0)
        loop = best_of(1, python_loop, s[:loop_n], v[:loop_n], volume, 10.0) * n_pairs / loop_n
        rows.append((type(volume).__name__, n_pairs / ours, n_pairs / plain, n_pairs / loop))
    return rows


def every_pair(pos, vel, volume):
    """Baseline for predict_pairs: no pruning, every one of the N(N-1)/2 pairs."""
    i, j = np.triu_indices(len(pos), k=1)
    return i, j, predict(pos[j] - pos[i], vel[j] - vel[i], volume, 10.0)


def bench_pairs(sizes, repeat):
    rng = np.random.default_rng(2)
    rows = []
    for n in sizes:
        # A site 8 m per drone wide: denser than any hangar, so pairs are found.
        side = 8.0 * math.sqrt(n) + 30
        pos = np.column_stack([rng.uniform(-side, side, (n, 2)), rng.uniform(2, 30, n)])
        vel = np.column_stack([rng.uniform(-6, 6, (n, 2)), rng.uniform(-1, 1, n)])
        volume = Ellipsoid(5.0, 2.0)
        ours = best_of(repeat, predict_pairs, pos, vel, volume, 10.0)

        reps = repeat if n <= 1000 else 1
        full = best_of(reps, every_pair, pos, vel, volume)
        pairs, pred = predict_pairs(pos, vel, volume, 10.0)
        i, j, ref = every_pair(pos, vel, volume)
        missed = len({(a, b) for a, b, c in zip(i, j, ref.conflict) if c}
                     - {tuple(p) for p, c in zip(pairs.tolist(), pred.conflict) if c})
        rows.append((n, len(i), len(pairs), int(ref.conflict.sum()), missed, ours, full))
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    print(f"machine: {platform.machine()} {platform.processor() or ''}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, numpy {np.__version__}")
    print(f"\n`predict`, {args.pairs:,} pairs, predictions per second (best of {args.repeat})\n")
    print("| shape | uav-stca | plain numpy | Python loop | vs numpy | vs loop |")
    print("|---|---:|---:|---:|---:|---:|")
    for name, ours, plain, loop in bench_predict(args.pairs, args.repeat):
        print(f"| {name} | {ours / 1e6:.1f} M/s | {plain / 1e6:.1f} M/s | {loop / 1e6:.2f} M/s "
              f"| {ours / plain:.2f}x | {ours / loop:.0f}x |")
    print("\n`predict_pairs` (ellipsoid 5 m / 2 m, p = 10 s), time per call\n")
    print("| drones | all pairs | candidates | conflicts | missed | uav-stca | every pair "
          "| ratio |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    for n, total, cand, conflicts, missed, ours, full in bench_pairs(
            [2, 10, 100, 1000, 5000], args.repeat):
        print(f"| {n} | {total:,} | {cand:,} | {conflicts} | {missed} | {ours * 1e3:.2f} ms "
              f"| {full * 1e3:.2f} ms | {ours / full:.3f} |")


if __name__ == "__main__":
    main()
