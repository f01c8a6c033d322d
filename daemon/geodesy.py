"""Geodetic (WGS-84) to the site's local ENU frame.

pymap3d does the ellipsoid maths; this module only fixes the site origin and
which altitude is used. Heights: with `altitude_source = "msl"` the drone's MSL
altitude is used as the height and the origin's MSL altitude as the origin
height (the geoid's offset from the ellipsoid is the same for both across a
site, so it cancels); with "relative" the height is origin altitude plus the
drone's altitude above its home, which is right when all homes share one floor.
"""

from __future__ import annotations

from dataclasses import dataclass

import pymap3d

from daemon.mavlink_units import Plot

ALTITUDE_SOURCES = ("msl", "relative")


@dataclass(frozen=True)
class SiteOrigin:
    """Origin of the local ENU frame: latitude, longitude (deg), altitude MSL (m)."""

    lat_deg: float
    lon_deg: float
    alt_msl_m: float


def plot_height_m(plot: Plot, origin: SiteOrigin, altitude_source: str) -> float:
    """The height (m) of the plot on the same scale as origin.alt_msl_m."""
    if altitude_source == "msl":
        return plot.alt_msl_m
    if altitude_source == "relative":
        return origin.alt_msl_m + plot.alt_rel_m
    raise ValueError(f"altitude_source must be one of {ALTITUDE_SOURCES}, got {altitude_source!r}")


def geodetic_to_enu(lat_deg, lon_deg, height_m, origin: SiteOrigin):
    """(east, north, up) in metres of a geodetic point relative to the origin.

    Accepts floats or numpy arrays (pymap3d broadcasts).
    """
    return pymap3d.geodetic2enu(
        lat_deg, lon_deg, height_m, origin.lat_deg, origin.lon_deg, origin.alt_msl_m
    )


def plot_to_enu(plot: Plot, origin: SiteOrigin, altitude_source: str) -> tuple[float, float, float]:
    """ENU position (m) of a plot about the site origin."""
    e, n, u = geodetic_to_enu(
        plot.lat_deg, plot.lon_deg, plot_height_m(plot, origin, altitude_source), origin
    )
    return float(e), float(n), float(u)


def origin_from_plot(plot: Plot, altitude_source: str) -> SiteOrigin:
    """A site origin at a plot (the first valid fix, when none is configured).

    With relative altitudes the origin is at the drone's home height, so that
    ENU up equals height above home.
    """
    alt = plot.alt_msl_m if altitude_source == "msl" else plot.alt_msl_m - plot.alt_rel_m
    return SiteOrigin(plot.lat_deg, plot.lon_deg, alt)
