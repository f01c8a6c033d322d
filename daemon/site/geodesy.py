"""Geodetic (WGS-84) to the site's local ENU frame: the site origin and the one conversion
the project makes (pymap3d does the ellipsoid maths). Zones in degrees are placed through it
(daemon.site.geometry), drones' plots too (daemon.tracking.geodesy, which adds which
altitude is a drone's height)."""

from __future__ import annotations

from dataclasses import dataclass, field

import pymap3d


@dataclass(frozen=True)
class SiteOrigin:
    """Origin of the local ENU frame: latitude, longitude (deg), altitude MSL (m); source:
    where it came from, for messages ("[site] origin", "drone1's HOME_POSITION", ...)."""

    lat_deg: float
    lon_deg: float
    alt_msl_m: float
    source: str = field(default="", compare=False)


def geodetic_to_enu(lat_deg, lon_deg, height_m, origin: SiteOrigin):
    """(east, north, up) in metres of a geodetic point relative to the origin.

    Accepts floats or numpy arrays (pymap3d broadcasts).
    """
    return pymap3d.geodetic2enu(
        lat_deg, lon_deg, height_m, origin.lat_deg, origin.lon_deg, origin.alt_msl_m
    )
