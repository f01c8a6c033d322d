"""Zones' geometry in the site's local frame: where a zone given in degrees lies in metres
(east, north) about the site origin, through the project's geodesy (daemon.site.geodesy).
"""

from __future__ import annotations

from daemon.settings.schema import Config, ZoneConfig
from daemon.site.geodesy import SiteOrigin, geodetic_to_enu


def ring_m(ring, config: Config) -> tuple[tuple[float, float], ...]:
    """A ring of [lat, lon] (deg) in the local frame (east, north m)."""
    return tuple(_east_north(lat, lon, config) for lat, lon in ring)


def zone_vertices_m(z: ZoneConfig, config: Config) -> tuple[tuple[float, float], ...]:
    """A polygon zone's vertices (east, north) in the local frame (m)."""
    if z.vertices_m is not None:
        return z.vertices_m
    return ring_m(z.vertices_deg, config)


def zone_holes_m(z: ZoneConfig, config: Config) -> tuple:
    """A polygon zone's holes, each a ring (east, north) in the local frame (m)."""
    if z.holes_m is not None:
        return z.holes_m
    return tuple(ring_m(ring, config) for ring in z.holes_deg or ())


def needs_origin(z: ZoneConfig) -> bool:
    """Whether a zone is given in degrees (placed once the site origin is known)."""
    return z.vertices_deg is not None or z.center_deg is not None


def zone_center_m(z: ZoneConfig, config: Config) -> tuple[float, float]:
    """A cylinder zone's axis (east, north) in the local frame (m)."""
    if z.center_m is not None:
        return (z.center_m[0], z.center_m[1])
    assert z.center_deg is not None  # checked: one of the two
    return _east_north(z.center_deg[0], z.center_deg[1], config)


def _east_north(lat: float, lon: float, config: Config) -> tuple[float, float]:
    """(east, north) m of a point at the origin's height, about [site]'s origin."""
    site = config.site
    assert (site.origin_lat_deg is not None and site.origin_lon_deg is not None
            and site.origin_alt_m is not None)  # checked before any zone in degrees is placed
    origin = SiteOrigin(site.origin_lat_deg, site.origin_lon_deg, site.origin_alt_m)
    e, n, _ = geodetic_to_enu(lat, lon, site.origin_alt_m, origin)
    return (float(e), float(n))
