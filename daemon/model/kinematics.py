"""A drone's motion state as the motion models read it (ENU, SI), and the split of a
horizontal acceleration into a turn rate and a change of speed.

daemon.tracking.motion estimates the state from a track; daemon.model.motion_models turns it
into a predicted path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

Vec = tuple[float, float, float]
MIN_SPEED_MPS = 0.5  # slower than this, a course (and a turn rate) means little


@dataclass(frozen=True)
class Motion:
    """A drone's estimated manoeuvre (ENU, SI). accel_mps2 and accel_sigma_mps2 per axis;
    manoeuvre_p: the probability it is accelerating or turning (not flying straight
    and level at a steady speed)."""

    accel_mps2: Vec
    accel_sigma_mps2: Vec
    manoeuvre_p: float
    mean_speed_mps: float | None = None  # horizontal, over the window the accel is from
    mean_vel_mps: Vec | None = None  # ENU, over the last second or two: where it was going
    cruise_mps: float | None = None  # the highest horizontal speed held of late (CRUISE_S)
    turn_memory_rps: float | None = None  # the mean turn rate over the last few seconds
    turn_before_rps: float | None = None  # ... over those before the acceleration's window
    turn_share: float = 1.0  # the share (0-1) of the accel's turn its last moments still show


STILL = Motion((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0)


def angle_between(a: float, b: float) -> float:
    """a - b (rad) wrapped to [-π, π): how far course a is turned from course b."""
    return (a - b + math.pi) % (2 * math.pi) - math.pi


def turn_and_along(vel_mps: Vec, accel_mps2: Vec,
                   mean_speed_mps: float | None = None) -> tuple[float, float]:
    """(turn rate rad/s, counterclockwise seen from above; acceleration along the track
    m/s²) from a horizontal velocity and acceleration: a coordinated turn's
    acceleration is across the track, ω = a_across / speed. Given the mean speed over
    the window the acceleration was fitted on, the curvature a_across / mean² is what
    is kept, ω = curvature × speed: a drone slowing into each corner of a waypoint
    circle then still flies the circle's radius. Below MIN_SPEED_MPS the turn rate is
    0 and the along-track acceleration is the horizontal one's size."""
    ve, vn = vel_mps[0], vel_mps[1]
    ae, an = accel_mps2[0], accel_mps2[1]
    speed = math.hypot(ve, vn)
    if speed < MIN_SPEED_MPS:
        return 0.0, math.hypot(ae, an)
    along = (ae * ve + an * vn) / speed
    across = (an * ve - ae * vn) / speed  # positive: to the left, counterclockwise
    if mean_speed_mps is not None and mean_speed_mps >= MIN_SPEED_MPS:
        return across * speed / mean_speed_mps**2, along
    return across / speed, along
