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
REVERSAL_DEG = 150.0  # a corner sharper than this: the copter flies to the waypoint first


@dataclass
class Kinematic:
    pos_m: list[float]
    vel_mps: list[float]
    max_speed_mps: float = 12.0
    max_accel_mps2: float = 3.0


def corner_cut_m(before_m, corner_m, after_m, speed_mps: float, accel_mps2: float) -> float:
    """How far (m) before a waypoint flown through (corner_m, between the legs from before_m
    and on to after_m, ENU) a copter starts its turn onto the next leg, as ArduCopter's
    waypoint navigation rounds a corner: a turn of radius v²/a tangent to both legs
    starts r·tan(θ/2) before the corner (θ the course change), at most half of either
    leg; at least PASS_RADIUS_M."""
    legs = [(b[0] - a[0], b[1] - a[1]) for a, b in ((before_m, corner_m), (corner_m, after_m))]
    lengths = [math.hypot(*leg) for leg in legs]
    if min(lengths) < 1e-6:
        return PASS_RADIUS_M
    cos = (legs[0][0] * legs[1][0] + legs[0][1] * legs[1][1]) / (lengths[0] * lengths[1])
    theta = math.acos(max(-1.0, min(1.0, cos)))
    if theta >= math.radians(REVERSAL_DEG):  # nearly turning back
        return PASS_RADIUS_M
    cut = speed_mps * speed_mps / accel_mps2 * math.tan(theta / 2.0)
    return max(PASS_RADIUS_M, min(cut, lengths[0] / 2.0, lengths[1] / 2.0))


def step(state: Kinematic, target_m, speed_mps: float, dt_s: float,
         stop_at_target: bool = True, turn_within_m: float = 0.0) -> bool:
    """Advance state by dt_s towards target_m (ENU). Stopping: slow down to
    arrive, True once there and slow. Flying through: full speed, True within
    PASS_RADIUS_M, or within turn_within_m horizontally (where the turn onto the next
    leg starts: corner_cut_m)."""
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
        return remaining < PASS_RADIUS_M or \
            math.dist(target_m[:2], state.pos_m[:2]) < turn_within_m
    return remaining < ARRIVED_M and math.sqrt(sum(v * v for v in new_vel)) < 1.0
