"""On the ground, taking off and landing: a track's ground and home policy.

A drone below `[alerts] ground_height_m` above its home and (nearly) still is parked: no
zone alert, predicted where it stands. Its home is its autopilot's HOME_POSITION where it
sent one, else where it was first seen parked. Below the safe height it is taking off or
landing, not sinking, in its autopilot's landing mode or within `[site] home_radius_m` of
where it was first or last seen parked (a drone landed away from home sits where it landed:
PX4 SITL's altitude estimate rose 1.2 m there after it disarmed, out of its Land mode).
Positions ENU (m) about the site origin.
"""

from __future__ import annotations

import dataclasses
import math

from daemon.tracking.geodesy import plot_to_enu
from daemon.tracking.observations import OriginReport, Plot
from daemon.tracking.takeoff import GROUND_SPEED_MPS  # one number, both rules
from daemon.tracking.tracker import TrackState

Point = tuple[float, float, float]


def on_ground(track: TrackState, ground_height_m: float) -> bool:
    """Below ground_height_m above its home and (nearly) still: parked, not flying."""
    if ground_height_m <= 0 or track.height_above_home_m is None or track.vel_mps is None:
        return False
    speed = math.sqrt(sum(v * v for v in track.vel_mps))
    return track.height_above_home_m < ground_height_m and speed < GROUND_SPEED_MPS


def parked(track: TrackState) -> TrackState:
    """A drone on the ground, predicted where it is: what velocity it reports there is
    its GPS's (PX4 SITL's reports up to 0.4 m/s on the ground after landing), not a course."""
    return dataclasses.replace(track, vel_mps=(0.0, 0.0, 0.0), motion=None, claim=None)


class Homes:
    """Each drone's home: its autopilot's HOME_POSITION, or where it was seen parked."""

    def __init__(self):
        self._seen_m: dict[str, Point] = {}  # where each was first seen on the ground here
        self._last_m: dict[str, Point] = {}  # ... and where it was last seen on it
        self._reports: dict[str, OriginReport] = {}  # each autopilot's HOME_POSITION

    def report(self, name: str, report: OriginReport):
        """An autopilot's HOME_POSITION."""
        self._reports[name] = report

    def seen_parked(self, track: TrackState):
        """The drone is on the ground now (on_ground): remembers where, the first time as
        its home, and as the last place it was on the ground."""
        if track.pos_m is None:
            return
        self._seen_m.setdefault(track.name, track.pos_m)
        self._last_m[track.name] = track.pos_m

    def home_of(self, name: str, origin) -> Point | None:
        """The drone's home (ENU m about origin, a daemon.tracking.geodesy.SiteOrigin or
        None before it is known): its HOME_POSITION where it sent one, else where it was
        seen parked."""
        report = self._reports.get(name)
        if report is not None and origin is not None:
            point = Plot(0.0, report.lat_deg, report.lon_deg, report.alt_msl_m, 0.0,
                         (0.0, 0.0, 0.0), None, 0, 0)
            return plot_to_enu(point, origin, "msl")
        return self._seen_m.get(name)

    def landing(self, track: TrackState, home_radius_m: float) -> bool:
        """Below the safe height is taking off or landing, not sinking: in its landing mode
        (the autopilot profile's rule), or within home_radius_m of where it was first or
        last seen parked."""
        if track.landing:
            return True
        if track.pos_m is None:
            return False
        x, y = track.pos_m[0], track.pos_m[1]
        return any(p is not None and math.hypot(x - p[0], y - p[1]) <= home_radius_m
                   for p in (self._seen_m.get(track.name), self._last_m.get(track.name)))
