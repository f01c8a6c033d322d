"""Where the site's local ENU frame is anchored when `[site]` gives no origin.

An autopilot says where its own frame is (GPS_GLOBAL_ORIGIN, its EKF origin; HOME_POSITION,
where it armed): the first of these from any drone is the origin. Without one, the origin
is a drone's own fix once that fix can be believed:

- never a fix within NULL_ISLAND_M of (0, 0): an EKF with no GPS yet reports a position
  creeping away from 0/0, not exactly 0/0;
- backed by its GPS: the latest GPS_RAW_INT (where the drone sends one) has a 3-D fix and
  an altitude within GPS_ALTITUDE_AGREES_M of the plot's (an EKF whose origin is not set
  yet reports heights about 0 m MSL, then steps to the site's altitude when it is set);
- settled: SETTLE_PLOTS plots in a row, each within flying reach of the last (the jump
  test) and with one home altitude (altitude less height above home) within SETTLE_HOME_M.

Where the drone's GPS never reports a 3-D fix (a hangar flown on other positioning), plots
settled for UNBACKED_SETTLE_S are taken, and a warning says so. The origin's altitude is
the ground's: the drone's home altitude (MSL less its height above home), so that a drone
first heard in the air does not lift the ground to its own height. Pure: fed observations,
it answers; the tracker holds the plots back until an origin is known.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

from daemon.tracking.geodesy import SiteOrigin

NULL_ISLAND_M = 1000.0  # a fix this close to lat = lon = 0 is a position not yet known
EARTH_M_PER_DEG = 111_320.0  # metres per degree of latitude (and of longitude at 0/0)
GPS_3D_FIX = 3  # GPS_RAW_INT fix_type: 3-D or better (DGPS, RTK)
GPS_ALTITUDE_AGREES_M = 50.0
SETTLE_PLOTS = 3
SETTLE_HOME_M = 1.0
UNBACKED_SETTLE_S = 10.0


def near_null_island(lat_deg: float, lon_deg: float) -> bool:
    """Within NULL_ISLAND_M of lat = lon = 0 (where the sphere is flat enough to say so)."""
    return math.hypot(lat_deg, lon_deg) * EARTH_M_PER_DEG < NULL_ISLAND_M


@dataclass(frozen=True)
class GpsFix:
    """What a GPS_RAW_INT says of the fix: its fix_type and altitude (m MSL, None unsent)."""

    fix_type: int
    alt_msl_m: float | None


@dataclass
class _Settling:
    plots: deque = field(default_factory=lambda: deque(maxlen=SETTLE_PLOTS))
    since_s: float | None = None  # arrival of the first plot of the run
    gps: GpsFix | None = None


class OriginFinder:
    """Decides the site origin from what the drones report; `origin` is None until then.

    max_speed_mps, jump_tolerance_m: the tracker's jump test (what a drone can fly)."""

    def __init__(self, max_speed_mps: float, jump_tolerance_m: float):
        self.max_speed_mps = max_speed_mps
        self.jump_tolerance_m = jump_tolerance_m
        self.origin: SiteOrigin | None = None
        self.unbacked = False  # the origin came from a fix no GPS backed
        self._drones: dict[str, _Settling] = {}

    def gps(self, name: str, fix: GpsFix):
        self._settling(name).gps = fix

    def reported(self, name: str, what: str, lat_deg: float, lon_deg: float, alt_msl_m: float
                 ) -> SiteOrigin | None:
        """An autopilot's own origin or home (what: "GPS_GLOBAL_ORIGIN", "HOME_POSITION"):
        the origin if none is known yet and it is a real place."""
        if self.origin is None and _real_place(lat_deg, lon_deg, alt_msl_m):
            self.origin = SiteOrigin(lat_deg, lon_deg, alt_msl_m, f"{name}'s {what}")
        return self.origin

    def plot(self, name: str, plot, arrival_s: float) -> SiteOrigin | None:
        """A plot of the drone (daemon.tracking.observations.Plot, not near 0/0): the origin
        once this drone's fixes are settled, else None."""
        if self.origin is not None:
            return self.origin
        s = self._settling(name)
        if s.plots and not self._follows(s.plots[-1], plot):
            s.plots.clear()
        if not s.plots:
            s.since_s = arrival_s
        s.plots.append((plot, arrival_s))
        if len(s.plots) < SETTLE_PLOTS:
            return None
        backed = s.gps is None or (s.gps.fix_type >= GPS_3D_FIX and (
            s.gps.alt_msl_m is None or abs(s.gps.alt_msl_m - plot.alt_msl_m)
            <= GPS_ALTITUDE_AGREES_M))
        if not backed:
            no_fix = s.gps is not None and s.gps.fix_type < GPS_3D_FIX
            settled = s.since_s is not None and arrival_s - s.since_s >= UNBACKED_SETTLE_S
            if not (no_fix and settled):
                return None
            self.unbacked = True
        first = s.plots[0][0]
        how = "first settled fix" + (" (no 3-D GPS fix)" if self.unbacked else "")
        self.origin = SiteOrigin(first.lat_deg, first.lon_deg,
                                 first.alt_msl_m - first.alt_rel_m, f"{name}'s {how}")
        return self.origin

    def _settling(self, name: str) -> _Settling:
        return self._drones.setdefault(name, _Settling())

    def _follows(self, last, plot) -> bool:
        """Whether the plot is within flying reach of the last one, on the same home."""
        before, t_before = last
        dt = max(plot.time_boot_s - before.time_boot_s, 0.0)
        north = (plot.lat_deg - before.lat_deg) * EARTH_M_PER_DEG
        east = (plot.lon_deg - before.lon_deg) * EARTH_M_PER_DEG * math.cos(
            math.radians(plot.lat_deg))
        up = plot.alt_msl_m - before.alt_msl_m
        reach = self.max_speed_mps * dt + self.jump_tolerance_m
        home_step = abs((plot.alt_msl_m - plot.alt_rel_m) - (before.alt_msl_m - before.alt_rel_m))
        return math.sqrt(north * north + east * east + up * up) <= reach and \
            home_step <= SETTLE_HOME_M


def _real_place(lat_deg: float, lon_deg: float, alt_msl_m: float) -> bool:
    return (all(math.isfinite(x) for x in (lat_deg, lon_deg, alt_msl_m))
            and abs(lat_deg) <= 90 and abs(lon_deg) <= 180 and -500 <= alt_msl_m <= 9000
            and not near_null_island(lat_deg, lon_deg))
