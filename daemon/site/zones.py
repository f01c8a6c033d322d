"""The site's zones as the scan predicts against them: each `[[zones]]` entry and the
safe height (`[site] min_height_m`) as a model shape (daemon.model.zones) in the local
ENU frame (m), with its kind, margin and look-aheads resolved."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from daemon.model import zones
from daemon.settings.schema import Config, ConfigError, ZoneConfig
from daemon.site import applicability
from daemon.site.geometry import needs_origin, zone_center_m, zone_holes_m, zone_vertices_m
from daemon.site.zone_checks import zone_from_table

LOW = "low"  # the kind of the safe-height zone
SAFE_HEIGHT = "safe height"  # ... and its name


@dataclass(frozen=True)
class SiteZone:
    """One zone: name, kind ("obstacle", "restricted", "keep-in", "low"), its shape,
    margin_m (m: widens obstacles, narrows keep-in zones), and its warning and caution
    look-aheads (s); group: the name operators see (parts of one zone share it);
    identifier: an authority's; periods: when it applies (daemon.site.applicability;
    None: always)."""

    name: str
    kind: str
    shape: zones.Shape
    margin_m: float
    lookahead_s: float
    caution_lookahead_s: float
    drone: str | None = None  # an autopilot's own fence: that drone's alone
    group: str | None = None
    identifier: str | None = None
    periods: tuple | None = None

    @property
    def keep_in(self) -> bool:
        return self.kind == "keep-in"

    @property
    def shown_as(self) -> str:
        return self.group or self.name

    def applies_at(self, unix_s: float) -> bool:
        return applicability.applies(self.periods, unix_s)


SILENT_KINDS = ("area", "info")  # zones that raise no alert of their own


def placeable(z: ZoneConfig, config: Config) -> bool:
    """Whether a zone can be placed in the local frame now: one in degrees needs the site
    origin (a zone file's waits for it), and lies within [site] zone_radius_m of it."""
    if not needs_origin(z):
        return True
    if config.site.origin_lat_deg is None:
        return False
    if z in config.zones:
        return True
    return _distance_m(z, config) <= config.site.zone_radius_m


def _distance_m(z: ZoneConfig, config: Config) -> float:
    """How far (m, horizontally) a zone's nearest point is from the site origin (0 inside)."""
    if z.shape == "box":
        return 0.0  # a box is given in metres: never waits
    shape = shape_of(z, config)
    assert isinstance(shape, (zones.Column, zones.Prism))  # the shapes given in degrees
    at = np.array([[0.0, 0.0, (shape.lower_m + shape.upper_m) / 2.0]])
    return max(float(zones.signed_distance_m(shape, at)[0]), 0.0)


def site_zones(config: Config) -> tuple[SiteZone, ...]:
    """Every zone that raises alerts (not "area" nor "info"), then the safe height when set;
    zones in degrees only once there is a site origin to place them about."""
    out = []
    for z in config.all_zones:
        if z.kind in SILENT_KINDS or not placeable(z, config):
            continue
        shape = shape_of(z, config)
        if z.kind == "keep-in":
            shape = open_floor(shape)
        out.append(SiteZone(z.name, z.kind, shape, z.margin_m, *_looks(z, config),
                            group=z.group, identifier=z.identifier, periods=z.applicability))
    if config.site.min_height_m > 0:
        out.append(SiteZone(SAFE_HEIGHT, LOW, zones.Floor(config.site.min_height_m), 0.0,
                            config.model.lookahead_s, config.alerts.caution_lookahead_s))
    return tuple(out)


def _looks(z: ZoneConfig, config: Config) -> tuple[float, float]:
    """A zone's (warning, caution) look-aheads (s): its own, else the pairs' ones."""
    look = z.lookahead_s if z.lookahead_s is not None else config.model.lookahead_s
    caution = (z.caution_lookahead_s if z.caution_lookahead_s is not None
               else max(config.alerts.caution_lookahead_s, look))
    return look, caution


FLOOR_BELOW_M = -1000.0  # a keep-in zone's floor, moved out of the way


def open_floor(shape: zones.Shape) -> zones.Shape:
    """A keep-in zone without its floor: drones take off from the hangar's floor and land
    on it, and cannot leave through it (sinking too low is the safe height's to warn of);
    its walls and ceiling stay."""
    if isinstance(shape, zones.Box):
        top = shape.center_m[2] + shape.size_m[2] / 2.0
        return zones.Box((shape.center_m[0], shape.center_m[1], (top + FLOOR_BELOW_M) / 2.0),
                         (shape.size_m[0], shape.size_m[1], top - FLOOR_BELOW_M),
                         shape.heading_deg)
    if isinstance(shape, (zones.Column, zones.Prism)):
        return dataclasses.replace(shape, lower_m=min(shape.lower_m, FLOOR_BELOW_M))
    return shape


def area_zones(config: Config) -> tuple[SiteZone, ...]:
    """The `area` zones: places whose pairs take the area's own look-aheads."""
    return tuple(SiteZone(z.name, z.kind, shape_of(z, config), 0.0, *_looks(z, config))
                 for z in config.all_zones if z.kind == "area" and placeable(z, config))


def drawn_zones(config: Config) -> tuple[SiteZone, ...]:
    """Every zone the dashboard draws: the alerting ones and the silent (area, info)."""
    silent = tuple(SiteZone(z.name, z.kind, shape_of(z, config), 0.0, *_looks(z, config),
                            group=z.group, identifier=z.identifier, periods=z.applicability)
                   for z in config.all_zones if z.kind == "info" and placeable(z, config))
    return site_zones(config) + area_zones(config) + silent


def fence_zones(drone: str, tables, params: dict, config: Config,
                home_m: tuple[float, float, float] | None):
    """A drone's own fence (daemon.mav.fence, as zone tables in degrees, and its FENCE_*
    parameters) as that drone's zones: (zones, problems). config: with the site origin
    (the tracker's, where the file gives none); home_m: the drone's home (ENU m), for
    ArduPilot's circle fence about home and its ceiling FENCE_ALT_MAX above it."""
    out, problems = [], []
    look, caution = config.model.lookahead_s, config.alerts.caution_lookahead_s
    margin = 0.0  # the site's [margins] apply; the autopilot's FENCE_MARGIN is its own
    for table in tables:
        try:
            z = zone_from_table(table, config, where=f"{drone}'s fence")
        except ConfigError as exc:
            problems += exc.problems
            continue
        out.append(SiteZone(z.name, z.kind, shape_of(z, config), margin, look, caution, drone))
    kind = int(params.get("FENCE_TYPE", 0))
    circle = bool(kind & 2) and params.get("FENCE_RADIUS", 0.0) > 0
    ceiling = bool(kind & 1) and params.get("FENCE_ALT_MAX", 0.0) > 0
    if circle or ceiling:
        if home_m is None:
            problems.append(f"{drone}'s fence: its circle and ceiling are about home, not yet "
                            "seen (the drone on the ground)")
        else:
            radius = params["FENCE_RADIUS"] if circle else config.tracker.max_range_m
            upper = home_m[2] + params["FENCE_ALT_MAX"] if ceiling else 1e4
            out.append(SiteZone(f"{drone} fence {'circle' if circle else 'ceiling'}", "keep-in",
                                zones.Column((home_m[0], home_m[1]), radius, -1e3, upper),
                                margin, look, caution, drone))
    return tuple(out), problems


def shape_of(z: ZoneConfig, config: Config) -> zones.Shape:
    """A validated zone's shape in the local frame."""
    if z.shape == "box":
        assert z.center_m is not None and z.size_m is not None
        (e, n, u), (length, width, height) = z.center_m, z.size_m
        return zones.Box((e, n, u), (length, width, height), z.heading_deg)
    assert z.lower_m is not None and z.upper_m is not None
    if z.shape == "cylinder":
        assert z.radius_m is not None
        return zones.Column(zone_center_m(z, config), z.radius_m, z.lower_m, z.upper_m)
    return zones.Prism(zone_vertices_m(z, config), z.lower_m, z.upper_m,
                       zone_holes_m(z, config))


def outline_m(shape: zones.Shape, arc_points: int = 36) -> tuple[tuple[float, float], ...]:
    """The zone's outline seen from above, (east, north) m, closed (the first point
    again at the end); none for the safe height (it is everywhere)."""
    if isinstance(shape, zones.Floor):
        return ()
    if isinstance(shape, zones.Column):
        cx, cy = shape.center_m
        return tuple((cx + shape.radius_m * math.cos(2 * math.pi * k / arc_points),
                      cy + shape.radius_m * math.sin(2 * math.pi * k / arc_points))
                     for k in range(arc_points + 1))
    if isinstance(shape, zones.Box):
        h = math.radians(shape.heading_deg)
        along, across = (math.sin(h), math.cos(h)), (math.cos(h), -math.sin(h))
        half_l, half_w = shape.size_m[0] / 2, shape.size_m[1] / 2
        cx, cy = shape.center_m[0], shape.center_m[1]
        corners = [(cx + a * half_l * along[0] + b * half_w * across[0],
                    cy + a * half_l * along[1] + b * half_w * across[1])
                   for a, b in ((1, 1), (1, -1), (-1, -1), (-1, 1))]
        return tuple(corners + corners[:1])
    vertices = list(shape.vertices_m)
    return tuple(vertices + vertices[:1])


LABEL_ROOM = 26  # characters a zone's name may take in a STATUSTEXT before it is shortened


def zone_labels(zones_: tuple[SiteZone, ...]) -> dict[str, str]:
    """Each zone's name as operators read it: its group (parts of one zone share it),
    shortened where it would not fit a STATUSTEXT to the shortest unambiguous form, the
    authority's identifier of the zone (or of all its parts), where that is unique and
    shorter."""
    groups: dict[str, list[SiteZone]] = {}
    for z in zones_:
        groups.setdefault(z.shown_as, []).append(z)
    taken = set(groups)
    out = {}
    for label, members in groups.items():
        shown = label
        ids = {z.identifier.split("/")[0] for z in members if z.identifier}
        if len(label) > LABEL_ROOM and len(ids) == 1:
            short = ids.pop()
            if short not in taken and len(short) < len(label):
                shown = short
                taken.add(short)
        for z in members:
            out[z.name] = shown
    return out
