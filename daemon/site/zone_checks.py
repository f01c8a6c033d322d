"""Zones checked as the site needs them: each zone's geometry (the keys its shape takes,
sizes, polygons simple, degrees only with an origin, within reach of the tracker), the
`[[zones]]` of a configuration, one zone table (a drone's fence), and the zones of `[site]
zones_files` read and checked feature by feature. Each problem names the zone and the key.
"""

from __future__ import annotations

import dataclasses
import math
from collections import Counter
from pathlib import Path

from daemon.settings.checks import Rule, build
from daemon.settings.schema import SHAPE_KEYS, Config, ConfigError, SiteConfig, ZoneConfig
from daemon.site.files import SiteFrame, ZoneFileError, read_zone_file
from daemon.site.geometry import ring_m, zone_center_m


def file_zones(site: SiteConfig, base_dir, problems: list[str], taken=frozenset()
               ) -> tuple[list, list]:
    """(the zones of [site] zones_files, what each file gave). Each zone is checked as a
    [[zones]] table is; a feature that fails is skipped with its line in the file's
    report, not a problem: only a file that cannot be read, or gives nothing usable, is."""
    lat, lon, alt = site.origin_lat_deg, site.origin_lon_deg, site.origin_alt_m
    origin = None if lat is None or lon is None or alt is None else (lat, lon, alt)
    frame = SiteFrame(origin, site.zone_radius_m, frozenset(site.authorised_zones))
    probe = Config(site=site)  # the origin, for checking degrees
    files = []
    for name in site.zones_files:
        path = Path(base_dir or ".") / name
        try:
            read = read_zone_file(path, frame)
        except ZoneFileError as exc:
            problems.append(f"[site] zones_files: {exc}")
            continue
        kept = []
        for table in read.tables:
            where = f"{path}: zone {table.get('name')!r}"
            found: list[str] = []
            zone = build(ZoneConfig, where, table, found, internal=True)
            if zone is not None and not found:
                found = [f"{where} {p}" for p in _zone_geometry(zone, probe, waits=True)]
            if found:
                read.skipped.append("; ".join(found))
            else:
                kept.append(zone)
        if not kept and not read.beyond:  # every zone far from the site is not a problem
            why = read.skipped[0] if read.skipped else "no zones in it"
            problems.append(f"[site] zones_files: {path}: nothing usable ({why})")
        read.zones = kept
        files.append(read)
    _named_apart(files, taken)
    return [z for read in files for z in read.zones], files


def _named_apart(files, taken):
    """Zones of different files with one name, or named as one of [[zones]] (taken): each
    named with its file, "NAME (file)", keeping the name as its group (what operators
    read)."""
    names = Counter(z.name for read in files for z in read.zones)
    names.update({name: 2 for name in taken})
    for read in files:
        read.zones = [z if names[z.name] < 2 else dataclasses.replace(
            z, name=f"{z.name} ({read.path.name})", group=z.group or z.name)
            for z in read.zones]


def zone_from_table(table: dict, config: Config, where: str) -> ZoneConfig:
    """One zone table (as `[[zones]]`), checked as the configuration checks its zones;
    ConfigError naming `where` and the key."""
    problems: list[str] = []
    zone = build(ZoneConfig, f"{where}: zone {table.get('name')!r}", table, problems)
    if zone is not None:
        problems += [f"{where}: zone {zone.name!r} {p}" for p in _zone_geometry(zone, config)]
    if problems or zone is None:
        raise ConfigError(problems or [f"{where}: not a zone"])
    return zone


def zone_checks(config: Config) -> list[str]:
    """Each [[zones]] zone's geometry: the keys its shape needs and no others, sizes
    positive, lower below upper, polygons simple with 3 or more vertices and holes inside
    (shapely), degrees only with a site origin, and every zone within [tracker]
    max_range_m of the origin (zones_files' zones were checked as they were read). Names
    unique: a zone file's zone named as one of [[zones]] is named with its file."""
    problems = []
    names = [z.name for z in config.zones]
    for name in sorted({n for n in names if names.count(n) > 1}):
        problems.append(f"[[zones]] name = {name!r}: names must be unique")
    for z in config.zones:
        problems += [f"[[zones]] {z.name!r} {p}" for p in _zone_geometry(z, config)]
        if (z.caution_lookahead_s is not None and z.lookahead_s is None
                and z.caution_lookahead_s < config.model.lookahead_s):
            problems.append(
                f"[[zones]] {z.name!r} caution_lookahead_s = {z.caution_lookahead_s}: must be "
                f">= its warning look-ahead, here [model] lookahead_s "
                f"({config.model.lookahead_s}): a caution comes before the warning")
    return problems


ZONE_RULES = (
    Rule("`[[zones]]`: names unique; each shape takes its own keys only (box: `center_m`, "
         "`size_m`, `heading_deg`; cylinder: `center_m`, `radius_m`, `lower_m`, `upper_m`; "
         "polygon: `vertices_m` or `vertices_deg`, `holes_m` or `holes_deg` with them, "
         "`lower_m`, `upper_m`); sizes and radius > 0; `lower_m` < `upper_m`; a polygon has "
         "3 or more vertices and is simple, its holes inside it; `vertices_deg` needs the "
         "site origin; every zone within `[tracker] max_range_m`; a zone's "
         "`caution_lookahead_s` at least its warning look-ahead (its `lookahead_s`, else "
         "`[model] lookahead_s`)", zone_checks),
)
# How [site] zones_files are read (file_zones), for the reference beside the rules.
FILES_NOTE = ("`[site] zones_files`: each zone checked as a `[[zones]]` one; a feature that "
              "fails is skipped (check-config lists it), a file with nothing usable is a "
              "problem; zones in degrees without a site origin wait for it; a zone named as "
              "another file's or a `[[zones]]` one is named with its file")


def _zone_geometry(z: ZoneConfig, config: Config, waits: bool = False) -> list[str]:
    """What is wrong with a zone's geometry (none: []). waits: a zone in degrees may wait
    for the site origin (a zone file's): without one it is checked about itself."""
    need = SHAPE_KEYS[z.shape]
    given = {k for k in ("center_m", "center_deg", "size_m", "radius_m", "lower_m", "upper_m",
                         "vertices_m", "vertices_deg", "holes_m", "holes_deg")
             if getattr(z, k) is not None}
    if z.heading_deg != 0.0:
        given.add("heading_deg")
    out = [f"{k}: does not apply to shape {z.shape!r} (its keys: {', '.join(need)})"
           for k in sorted(given - set(need))]
    required = {"box": ("center_m", "size_m"), "cylinder": ("radius_m", "lower_m", "upper_m"),
                "polygon": ("lower_m", "upper_m")}[z.shape]
    out += [f"{k}: required for shape {z.shape!r}" for k in required if getattr(z, k) is None]
    if out:
        return out
    if z.shape == "box":
        assert z.center_m is not None and z.size_m is not None  # required above
        if not _flat(z.center_m, 3):
            out.append(f"center_m = {list(z.center_m)}: must be [east, north, up] (m)")
        if not _flat(z.size_m, 3) or min(z.size_m) <= 0:
            out.append(f"size_m = {list(z.size_m)}: must be [length, width, height], each > 0 m")
        reach = math.hypot(*z.center_m[:2]) if _flat(z.center_m, 3) else 0.0
    elif z.shape == "cylinder":
        reach = 0.0
        if (z.center_m is None) == (z.center_deg is None):
            out.append("give center_m or center_deg (one of them)")
        elif z.center_m is not None and not _flat(z.center_m, 2):
            out.append(f"center_m = {list(z.center_m)}: must be [east, north] (m)")
        elif z.center_deg is not None and not (_flat(z.center_deg, 2) and -90 <= z.center_deg[0]
                                               <= 90 and -180 <= z.center_deg[1] <= 180):
            out.append(f"center_deg = {list(z.center_deg)}: must be [lat, lon] in degrees")
        elif z.center_deg is not None and config.site.origin_lat_deg is None:
            if not waits:
                out.append("center_deg: needs the site origin ([site] origin_lat_deg, "
                           "origin_lon_deg, origin_alt_m) to place degrees in the local frame")
        else:
            reach = math.hypot(*zone_center_m(z, config))
        if z.radius_m is not None and z.radius_m <= 0:
            out.append(f"radius_m = {z.radius_m}: must be > 0 m")
    else:
        reach, polygon_problems = _polygon_checks(z, config, waits)
        out += polygon_problems
    if z.lower_m is not None and z.upper_m is not None and z.lower_m >= z.upper_m:
        out.append(f"lower_m = {z.lower_m}: must be below upper_m ({z.upper_m})")
    if (z.lookahead_s is not None and z.caution_lookahead_s is not None
            and z.caution_lookahead_s < z.lookahead_s):
        out.append(f"caution_lookahead_s = {z.caution_lookahead_s}: must be >= lookahead_s "
                   f"({z.lookahead_s})")
    if reach > config.tracker.max_range_m:
        out.append(f"is {reach:.0f} m from the site origin: beyond [tracker] max_range_m "
                   f"({config.tracker.max_range_m:g}), where no drone is tracked")
    return out


def _flat(value, n: int) -> bool:
    return (isinstance(value, tuple) and len(value) == n
            and all(isinstance(x, float) for x in value))


def _polygon_checks(z: ZoneConfig, config: Config, waits: bool = False
                    ) -> tuple[float, list[str]]:
    """(the furthest vertex from the origin (m), problems) of a polygon zone."""
    from shapely.geometry import Polygon  # validity of simple polygons, not by hand

    key = "vertices_m" if z.vertices_m is not None else "vertices_deg"
    if (z.vertices_m is None) == (z.vertices_deg is None):
        return 0.0, ["give vertices_m or vertices_deg (one of them)"]
    holes_key = "holes_m" if key == "vertices_m" else "holes_deg"
    wrong = "holes_deg" if key == "vertices_m" else "holes_m"
    if getattr(z, wrong) is not None:
        return 0.0, [f"{wrong}: give {holes_key} with {key}"]
    rings = [getattr(z, key)] + list(getattr(z, holes_key) or ())
    for ring in rings:
        if not all(isinstance(v, tuple) and len(v) == 2 and all(isinstance(c, float) for c in v)
                   for v in ring):
            return 0.0, [f"{key if ring is rings[0] else holes_key}: must be a list of "
                         "[a, b] pairs"]
        if len(set(ring)) < 3:
            what = "a polygon" if ring is rings[0] else "a hole"
            return 0.0, [f"{key if ring is rings[0] else holes_key}: {len(set(ring))} "
                         f"distinct vertices; {what} needs at least 3"]
    provisional = False
    if key == "vertices_deg":
        bad = [v for ring in rings for v in ring
               if not (-90 <= v[0] <= 90 and -180 <= v[1] <= 180)]
        if bad:
            return 0.0, [f"{key}: {list(bad[0])} is not a [lat, lon] in degrees"]
        if config.site.origin_lat_deg is None:
            if not waits:
                return 0.0, ["vertices_deg: needs the site origin ([site] origin_lat_deg, "
                             "origin_lon_deg, origin_alt_m) to place degrees in the local "
                             "frame"]
            first = rings[0][0]  # checked about itself until the origin is known
            config = dataclasses.replace(config, site=dataclasses.replace(
                config.site, origin_lat_deg=first[0], origin_lon_deg=first[1],
                origin_alt_m=0.0))
            provisional = True
        rings = [ring_m(ring, config) for ring in rings]
    poly = Polygon(rings[0], rings[1:])
    if not poly.is_valid or poly.area <= 0:
        what = "with its holes is not valid (an edge crosses, or a hole is not inside)" \
            if len(rings) > 1 else "is not simple (its edges cross or touch)"
        return 0.0, [f"{key}: the polygon {what}"]
    if provisional:
        return 0.0, []  # its distance from the site is known once the origin is
    return max(math.hypot(*v) for v in rings[0]), []
