"""Motion estimators and motion models against the simulator's truth in the SITL tlogs.

For every recorded drone (sitl_scenarios/recorded/*/drone*.tlog), each estimator of
daemon.tracking.motion is fed the velocities GLOBAL_POSITION_INT reports, as the tracker does,
and compared with SIM_STATE (the simulator's own state, recorded on the same link):

- acceleration error (RMS, m/s², horizontal and vertical) against SIM_STATE's
  velocity differentiated over 0.2 s, while the drone flies (faster than 0.5 m/s or
  accelerating);
- turn-rate error (RMS, deg/s) where the drone flies faster than 1.5 m/s;
- prediction error of each kinematic motion model: how far (m, RMS and 95th
  percentile) the predicted position 2 s and 5 s ahead is from where SIM_STATE puts
  the drone then, from every plot while it flies.

    python bench/motion_estimators.py [--markdown]
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pymap3d

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from daemon.config import ModelConfig  # noqa: E402
from daemon.mav.dialect import mavutil  # noqa: E402
from daemon.model import kinematics, motion_models  # noqa: E402
from daemon.model.inputs import DroneState  # noqa: E402
from daemon.model.motions import KINEMATIC  # noqa: E402
from daemon.model.paths import knots  # noqa: E402
from daemon.tracking import motion  # noqa: E402

RECORDED = ROOT / "sitl_scenarios" / "recorded"
HORIZONS_S = (2.0, 5.0)
MANOEUVRE_S = ModelConfig().manoeuvre_s  # the default
VELOCITY_SIGMA_MPS = 0.3  # the tracker's default velocity_sigma_mps


@dataclass
class Flight:
    t_s: np.ndarray  # plots: host time (tlog)
    pos_m: np.ndarray  # (N, 3) ENU from the plots
    vel_mps: np.ndarray  # (N, 3) ENU reported
    boot_s: np.ndarray  # time_boot of each plot
    truth_t_s: np.ndarray
    truth_pos_m: np.ndarray
    truth_vel_mps: np.ndarray


def read(path: Path) -> Flight | None:
    log = mavutil.mavlink_connection(str(path))
    plots, truth = [], []
    while True:
        msg = log.recv_match(type=["GLOBAL_POSITION_INT", "SIM_STATE"])
        if msg is None:
            break
        if msg.get_type() == "GLOBAL_POSITION_INT" and msg.lat != 0:
            plots.append((log.timestamp, msg.time_boot_ms / 1e3, msg.lat * 1e-7, msg.lon * 1e-7,
                          msg.alt / 1e3, msg.vy / 100, msg.vx / 100, -msg.vz / 100))
        elif msg.get_type() == "SIM_STATE" and msg.lat_int != 0:
            truth.append((log.timestamp, msg.lat_int * 1e-7, msg.lon_int * 1e-7, msg.alt, msg.ve,
                          msg.vn, -msg.vd))
    if len(plots) < 20 or len(truth) < 20:
        return None
    p, s = np.array(plots), np.array(truth)
    origin = (p[0, 2], p[0, 3], p[0, 4])
    pos = np.column_stack(pymap3d.geodetic2enu(p[:, 2], p[:, 3], p[:, 4], *origin))
    tpos = np.column_stack(pymap3d.geodetic2enu(s[:, 1], s[:, 2], s[:, 3], *origin))
    return Flight(p[:, 0], pos, p[:, 5:8], p[:, 1], s[:, 0], tpos, s[:, 4:7])


def truth_accel(f: Flight, t: np.ndarray) -> np.ndarray:
    """SIM_STATE's velocity differentiated over 0.2 s about t."""
    def vel(at):
        return np.column_stack([np.interp(at, f.truth_t_s, f.truth_vel_mps[:, k])
                                for k in range(3)])
    return (vel(t + 0.1) - vel(t - 0.1)) / 0.2


def truth_at(f: Flight, t: np.ndarray) -> np.ndarray:
    return np.column_stack([np.interp(t, f.truth_t_s, f.truth_pos_m[:, k]) for k in range(3)])


def run(flights, kind: str):
    acc_err_h, acc_err_v, turn_err = [], [], []
    pred_err = {(m, h): [] for m in KINEMATIC for h in HORIZONS_S}
    for f in flights:
        est = motion.make_motion_filter(kind)
        ta = truth_accel(f, f.t_s)
        for k in range(len(f.t_s)):
            m = est.update(float(f.boot_s[k]), tuple(f.vel_mps[k]), VELOCITY_SIGMA_MPS)
            v, a = f.vel_mps[k], np.array(m.accel_mps2)
            speed = math.hypot(v[0], v[1])
            flying = speed > 0.5 or np.linalg.norm(ta[k]) > 0.5
            if not flying or f.t_s[k] + max(HORIZONS_S) > f.truth_t_s[-1]:
                continue
            acc_err_h.append(np.hypot(*(a[:2] - ta[k, :2])))
            acc_err_v.append(a[2] - ta[k, 2])
            if speed > 1.5:
                true_turn, _ = kinematics.turn_and_along(tuple(v), tuple(ta[k]))
                est_turn, _ = kinematics.turn_and_along(tuple(v), tuple(a))
                turn_err.append(math.degrees(est_turn - true_turn))
            state = DroneState(tuple(f.pos_m[k]), tuple(v), m)
            ahead = truth_at(f, f.t_s[k] + np.array(HORIZONS_S))
            for model in KINEMATIC:
                p, _ = motion_models.drone_paths([state], model, MANOEUVRE_S)
                at = knots(p, np.array(HORIZONS_S))[0]
                for h, e in zip(HORIZONS_S, np.linalg.norm(at - ahead, axis=1)):
                    pred_err[(model, h)].append(e)
    rms = lambda x: float(np.sqrt(np.mean(np.square(x)))) if len(x) else float("nan")  # noqa: E731
    return {"accel_h": rms(acc_err_h), "accel_v": rms(acc_err_v), "turn": rms(turn_err),
            "samples": len(acc_err_h),
            "prediction": {key: (rms(v), float(np.percentile(v, 95)) if v else float("nan"))
                           for key, v in pred_err.items()}}


def main():
    parser = argparse.ArgumentParser()
    parser.parse_args()
    flights = [f for path in sorted(RECORDED.glob("*/drone*.tlog")) if (f := read(path))]
    print(f"{len(flights)} recorded SITL flights, SIM_STATE as truth\n")
    print("| estimator | samples | accel RMS horizontal / vertical (m/s²) "
          "| turn rate RMS (deg/s) |")
    print("|---|---:|---:|---:|")
    results = {kind: run(flights, kind) for kind in motion.ESTIMATORS}
    for kind, r in results.items():
        print(f"| {kind} | {r['samples']} | {r['accel_h']:.2f} / {r['accel_v']:.2f} | "
              f"{r['turn']:.1f} |")
    print()
    heads = " | ".join(f"{h:.0f} s RMS / p95 (m)" for h in HORIZONS_S)
    print(f"| estimator | motion model | {heads} |")
    print("|---|---|" + "---:|" * len(HORIZONS_S))
    for kind, r in results.items():
        for model in KINEMATIC:
            cells = " | ".join("{:.2f} / {:.2f}".format(*r["prediction"][(model, h)])
                               for h in HORIZONS_S)
            print(f"| {kind} | {model} | {cells} |")


if __name__ == "__main__":
    main()
