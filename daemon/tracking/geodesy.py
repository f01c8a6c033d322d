"""Geodetic (WGS-84) to the site's local ENU frame, for drones' plots.

pymap3d does the ellipsoid maths (through daemon.site.geodesy, the project's one
conversion); this module fixes which altitude is a drone's height. Heights: with
`altitude_source = "msl"` the drone's MSL altitude is used as the height and the origin's
MSL altitude as the origin height (the geoid's offset from the ellipsoid is the same for
both across a site, so it cancels); with "relative" the height is origin altitude plus the
drone's altitude above its home, which is right when all homes share one floor.
"""

from __future__ import annotations

import numpy as np

from daemon.site.geodesy import SiteOrigin, geodetic_to_enu
from daemon.tracking.observations import Plot

__all__ = ["ALTITUDE_SOURCES", "BatchEnu", "SiteOrigin", "geodetic_to_enu", "plot_height_m",
           "plot_to_enu"]

ALTITUDE_SOURCES = ("msl", "relative")


def plot_height_m(plot: Plot, origin: SiteOrigin, altitude_source: str) -> float:
    """The height (m) of the plot on the same scale as origin.alt_msl_m."""
    if altitude_source == "msl":
        return plot.alt_msl_m
    if altitude_source == "relative":
        return origin.alt_msl_m + plot.alt_rel_m
    raise ValueError(f"altitude_source must be one of {ALTITUDE_SOURCES}, got {altitude_source!r}")


def plot_to_enu(plot: Plot, origin: SiteOrigin, altitude_source: str) -> tuple[float, float, float]:
    """ENU position (m) of a plot about the site origin."""
    e, n, u = geodetic_to_enu(
        plot.lat_deg, plot.lon_deg, plot_height_m(plot, origin, altitude_source), origin
    )
    return float(e), float(n), float(u)


class BatchEnu:
    """`plot_to_enu` for a known list of plots (a replay's), converted all at once.

    pymap3d costs a few microseconds of overhead per call; over a whole tlog that is
    most of a replay. Called like plot_to_enu: a plot of the list, about the origin it
    was last converted for, is looked up; the first time an origin comes a second
    time, the whole list is converted for it in one vectorised call (the tracker asks
    about one provisional origin per track start, which is not worth a batch). Any
    other plot is converted on its own. Results are the same as plot_to_enu's.
    """

    def __init__(self, plots: list[Plot]):
        self._row = {id(p): k for k, p in enumerate(plots)}
        self._plots = plots  # keeps the ids valid
        self._lat = np.array([p.lat_deg for p in plots])
        self._lon = np.array([p.lon_deg for p in plots])
        self._msl = np.array([p.alt_msl_m for p in plots])
        self._rel = np.array([p.alt_rel_m for p in plots])
        self._key: tuple[SiteOrigin, str] | None = None
        self._seen: tuple[SiteOrigin, str] | None = None
        self._enu: list[tuple[float, float, float]] = []

    def __call__(self, plot: Plot, origin: SiteOrigin, altitude_source: str):
        row = self._row.get(id(plot))
        key = (origin, altitude_source)
        if row is not None and key != self._key and key == self._seen:
            self._convert(origin, altitude_source)
        if row is None or key != self._key:
            self._seen = key
            return plot_to_enu(plot, origin, altitude_source)
        return self._enu[row]

    def _convert(self, origin: SiteOrigin, altitude_source: str):
        if altitude_source == "msl":
            height = self._msl
        elif altitude_source == "relative":
            height = origin.alt_msl_m + self._rel
        else:
            raise ValueError(f"altitude_source must be one of {ALTITUDE_SOURCES}, "
                             f"got {altitude_source!r}")
        e, n, u = geodetic_to_enu(self._lat, self._lon, height, origin)
        self._enu = list(zip(e.tolist(), n.tolist(), u.tolist()))
        self._key = (origin, altitude_source)
