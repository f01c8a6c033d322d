"""What a site's zones came to, in lines for a person: per zone file what it gave (zones by
kind, features skipped and why, features beyond the site's radius), and each zone listed
(`uav-stca check-config --list`)."""

from __future__ import annotations

import math
from collections import Counter

from daemon.settings.schema import Config
from daemon.site.files import UNBOUNDED_M as UNBOUNDED
from daemon.site.geometry import needs_origin
from daemon.site.zones import shape_of


def zone_file_lines(config: Config) -> list[str]:
    """One line per zone file of [site] zones_files, then one per feature skipped."""
    out = []
    for read in config.zone_files:
        kinds = Counter(z.kind for z in read.zones)
        by_kind = ", ".join(f"{n} {k}" for k, n in sorted(kinds.items()))
        line = (f"{read.path} ({read.format}): {read.features} features: {len(read.zones)} "
                "zones loaded" + (f" ({by_kind})" if by_kind else ""))
        if read.skipped:
            line += f", {len(read.skipped)} skipped"
        if read.beyond:
            line += (f", {read.beyond} beyond [site] zone_radius_m "
                     f"{config.site.zone_radius_m:g} m of the origin")
        out.append(line)
        out += [f"  skipped: {s}" for s in read.skipped]
    return out


def zone_list(config: Config) -> list[str]:
    """Each zone of the site: name, identifier, kind, shape, heights, distance from the
    origin (m; "waits" where it is in degrees and the site has no origin yet)."""
    rows = [("name", "identifier", "kind", "shape", "heights m", "from origin m")]
    for z in config.all_zones:
        heights = _heights(z)
        if needs_origin(z) and config.site.origin_lat_deg is None:
            away = "waits for the origin"
        else:
            away = f"{_distance(z, config):.0f}"
        shape = z.shape + (f" with {len(z.holes_deg or z.holes_m or ())} holes"
                           if z.holes_deg or z.holes_m else "")
        rows.append((z.name, z.identifier or "-", z.kind, shape, heights, away))
    widths = [max(len(r[k]) for r in rows) for k in range(len(rows[0]))]
    return ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]


def _heights(z) -> str:
    if z.shape == "box":
        bottom = z.center_m[2] - z.size_m[2] / 2
        return f"{bottom:g} to {bottom + z.size_m[2]:g}"
    lower = "ground-" if z.lower_m <= UNBOUNDED[0] else f"{z.lower_m:g}"
    upper = "unlimited" if z.upper_m >= UNBOUNDED[1] else f"{z.upper_m:g}"
    return f"{lower} to {upper}"


def _distance(z, config: Config) -> float:
    """The zone's nearest point from the origin, horizontally (m; 0 inside)."""
    import numpy as np

    from daemon.model import zones

    shape = shape_of(z, config)
    mid = ((shape.lower_m + shape.upper_m) / 2.0 if isinstance(shape, (zones.Column, zones.Prism))
           else shape.center_m[2] if isinstance(shape, zones.Box) else 0.0)
    d = float(zones.signed_distance_m(shape, np.array([0.0, 0.0, mid])))
    return max(d, 0.0) if math.isfinite(d) else d
