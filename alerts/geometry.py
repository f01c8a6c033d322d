"""Where the other drone is, as an operator needs it to look the right way.

Positions ENU (m). Bearings are degrees clockwise from true north; the clock
position is relative to the drone's heading (12 = dead ahead, 3 = right).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

MIN_TRACK_SPEED_MPS = 1.0  # below this a course over ground says nothing about heading


@dataclass(frozen=True)
class Relative:
    """The other drone as seen from one drone."""

    bearing_deg: float
    clock: int | None
    altitude_difference_m: float  # other minus own: positive means the other is above
    distance_m: float


def bearing_deg(from_m, to_m) -> float:
    """True bearing (deg, 0..360) from one ENU position to another."""
    return math.degrees(math.atan2(to_m[0] - from_m[0], to_m[1] - from_m[1])) % 360.0


def clock_position(bearing: float, heading: float) -> int:
    """Clock position 1..12 of a bearing seen from a heading (both deg)."""
    hour = round(((bearing - heading) % 360.0) / 30.0) % 12
    return 12 if hour == 0 else hour


def facing_deg(heading_deg: float | None, vel_mps) -> float | None:
    """The drone's heading if it reports one, else its course when it moves."""
    if heading_deg is not None:
        return heading_deg
    if vel_mps is not None and math.hypot(vel_mps[0], vel_mps[1]) >= MIN_TRACK_SPEED_MPS:
        return math.degrees(math.atan2(vel_mps[0], vel_mps[1])) % 360.0
    return None


def relative(own_pos_m, own_heading_deg, own_vel_mps, other_pos_m) -> Relative:
    b = bearing_deg(own_pos_m, other_pos_m)
    facing = facing_deg(own_heading_deg, own_vel_mps)
    return Relative(
        bearing_deg=b,
        clock=None if facing is None else clock_position(b, facing),
        altitude_difference_m=other_pos_m[2] - own_pos_m[2],
        distance_m=math.dist(own_pos_m, other_pos_m),
    )
