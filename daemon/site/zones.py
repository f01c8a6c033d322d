"""The site's zones as the scan predicts against them: each `[[zones]]` entry and the
safe height (`[site] min_height_m`) as a model shape (daemon.model.zones) in the local
ENU frame (m), with its kind, margin and look-aheads resolved."""

from __future__ import annotations

from dataclasses import dataclass

from daemon.config import Config, ZoneConfig, zone_vertices_m
from daemon.model import zones

LOW = "low"  # the kind of the safe-height zone
SAFE_HEIGHT = "safe height"  # ... and its name


@dataclass(frozen=True)
class SiteZone:
    """One zone: name, kind ("obstacle", "restricted", "keep-in", "low"), its shape,
    margin_m (m: widens obstacles, narrows keep-in zones), and its warning and caution
    look-aheads (s)."""

    name: str
    kind: str
    shape: zones.Shape
    margin_m: float
    lookahead_s: float
    caution_lookahead_s: float

    @property
    def keep_in(self) -> bool:
        return self.kind == "keep-in"


def site_zones(config: Config) -> tuple[SiteZone, ...]:
    """Every zone that raises alerts (not "area"), then the safe height when set."""
    out = []
    warning_s, caution_s = config.model.lookahead_s, config.alerts.caution_lookahead_s
    for z in config.zones:
        if z.kind == "area":
            continue
        look = z.lookahead_s if z.lookahead_s is not None else warning_s
        caution = z.caution_lookahead_s if z.caution_lookahead_s is not None else max(
            caution_s, look)
        out.append(SiteZone(z.name, z.kind, shape_of(z, config), z.margin_m, look, caution))
    if config.site.min_height_m > 0:
        out.append(SiteZone(SAFE_HEIGHT, LOW, zones.Floor(config.site.min_height_m), 0.0,
                            warning_s, caution_s))
    return tuple(out)


def shape_of(z: ZoneConfig, config: Config) -> zones.Shape:
    """A validated zone's shape in the local frame."""
    if z.shape == "box":
        assert z.center_m is not None and z.size_m is not None
        return zones.Box(tuple(z.center_m), tuple(z.size_m), z.heading_deg)  # type: ignore[arg-type]
    assert z.lower_m is not None and z.upper_m is not None
    if z.shape == "cylinder":
        assert z.center_m is not None and z.radius_m is not None
        return zones.Cylinder(tuple(z.center_m), z.radius_m, z.lower_m, z.upper_m)  # type: ignore[arg-type]
    return zones.Prism(zone_vertices_m(z, config), z.lower_m, z.upper_m)
