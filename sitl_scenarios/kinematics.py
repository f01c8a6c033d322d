"""A small kinematic multicopter: flies to a target at a speed, with limits.

Pure functions over ENU metres and seconds; the simulated vehicle and the
alerting study both use them. The model is a point mass whose velocity is
steered towards the velocity that reaches the target at the commanded speed,
limited by max_accel_mps2, slowing down to arrive (v^2 = 2 a d).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

ARRIVED_M = 0.5
PASS_RADIUS_M = 2.0  # a waypoint flown through counts as reached this close (as WPNAV_RADIUS)


@dataclass
class Kinematic:
    pos_m: list[float]
    vel_mps: list[float]
    max_speed_mps: float = 12.0
    max_accel_mps2: float = 3.0


def step(state: Kinematic, target_m, speed_mps: float, dt_s: float,
         stop_at_target: bool = True) -> bool:
    """Advance state by dt_s towards target_m (ENU). Stopping: slow down to
    arrive, True once there and slow. Flying through: full speed, True within
    PASS_RADIUS_M."""
    delta = [t - p for t, p in zip(target_m, state.pos_m)]
    dist = math.sqrt(sum(d * d for d in delta))
    speed = min(speed_mps, state.max_speed_mps)
    if stop_at_target:
        speed = min(speed, math.sqrt(2 * state.max_accel_mps2 * max(dist - ARRIVED_M / 2, 0.0)))
    want = [d / dist * speed for d in delta] if dist > 1e-9 else [0.0, 0.0, 0.0]
    dv = [w - v for w, v in zip(want, state.vel_mps)]
    dv_norm = math.sqrt(sum(d * d for d in dv))
    limit = state.max_accel_mps2 * dt_s
    if dv_norm > limit:
        dv = [d * limit / dv_norm for d in dv]
    new_vel = [v + d for v, d in zip(state.vel_mps, dv)]
    state.pos_m = [p + (v0 + v1) / 2 * dt_s
                   for p, v0, v1 in zip(state.pos_m, state.vel_mps, new_vel)]
    state.vel_mps = new_vel
    remaining = math.dist(target_m, state.pos_m)
    if not stop_at_target:
        return remaining < PASS_RADIUS_M
    return remaining < ARRIVED_M and math.sqrt(sum(v * v for v in new_vel)) < 1.0
