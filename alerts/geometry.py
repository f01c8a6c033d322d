"""Where the other drone is, as an operator needs it to look the right way.

Positions ENU (m). Bearings are degrees clockwise from true north; the clock
position is relative to the drone's heading (12 = dead ahead, 3 = right).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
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


class Relatives(Mapping):
    """Per drone name, where the other drone of a pair is (a Relative), worked out when
    read. a, b: (name, ENU position m, heading deg or None, ENU velocity m/s or None).
    A scan details every pair for display, but reads these only for an alert: working
    out both views of every pair cost a 10-drone scan a fifth of its time."""

    def __init__(self, a, b):
        self._drones = {a[0]: (a, b), b[0]: (b, a)}
        self._views: dict[str, Relative] = {}

    def __getitem__(self, name: str) -> Relative:
        if name not in self._views:
            (_, pos, heading, vel), (_, other_pos, _, _) = self._drones[name]
            self._views[name] = relative(pos, heading, vel, other_pos)
        return self._views[name]

    def __iter__(self):
        return iter(self._drones)

    def __len__(self) -> int:
        return len(self._drones)

    def __repr__(self) -> str:
        return repr(dict(self))
