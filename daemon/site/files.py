"""Zone files a site already has, read into `[[zones]]` tables (dicts with the same keys),
which the configuration then checks as it checks its own zones:

- GeoJSON (RFC 7946), and the EUROCAE ED-318 zone format built on it: a FeatureCollection
  of Polygon, MultiPolygon, or Point features with a circle extent
  (`"extent": {"subType": "Circle", "radius": m}`), each geometry's vertical `layer`
  (`lower`, `upper`, `lowerReference`/`upperReference` AGL or AMSL, `uom` m or ft).
  Without a layer (plain GeoJSON) a zone spans every height. A feature's kind is its
  property `uav_stca_kind` (obstacle, restricted, keep-in), else restricted.
- QGroundControl `.plan` files: the geofence's polygons and circles; an inclusion fence
  is a keep-in zone, an exclusion fence a restricted one.
- QGC WPL 110 fence files (MAVProxy, Mission Planner), and the older list of lat/lon
  points, read by pymavlink's own fence loader: polygon and circle fence items as above.

Heights come out in metres above the site origin: AGL as given (the origin is on the
ground), AMSL less the origin's altitude. ED-318's WGS84 reference needs a geoid model
and is refused. Every problem is a ZoneFileError naming the file and the feature.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

UNBOUNDED_M = (-1000.0, 10000.0)  # the heights of a zone given without any: all of them
FT_M = 0.3048
KINDS = ("obstacle", "restricted", "keep-in")

# MAV_CMD fence items (common.xml), as pymavlink's loader gives them.
POLYGON_INCLUSION, POLYGON_EXCLUSION = 5001, 5002
CIRCLE_INCLUSION, CIRCLE_EXCLUSION = 5003, 5004
RETURN_POINT = 5000


class ZoneFileError(ValueError):
    """A zone file that cannot be used: the message names the file and the feature."""


def read_zone_file(path, origin_alt_m: float | None) -> list[dict]:
    """The zones of one file, as `[[zones]]` tables. origin_alt_m: the site origin's
    altitude (m MSL), for AMSL heights; None when the site has no origin."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ZoneFileError(f"{p}: cannot read ({getattr(exc, 'strerror', None) or exc})"
                            ) from exc
    first = text.lstrip().split("\n", 1)[0].strip() if text.strip() else ""
    if first.startswith("QGC WPL") or _is_point_list(first):
        return _fence_file(p)
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ZoneFileError(f"{p}: not JSON ({exc.msg} at line {exc.lineno}), nor a QGC WPL "
                            "fence file") from exc
    if isinstance(doc, dict) and doc.get("fileType") == "Plan":
        return _plan_file(p, doc)
    if isinstance(doc, dict) and doc.get("type") in ("FeatureCollection", "Feature"):
        return _geojson(p, doc, origin_alt_m)
    raise ZoneFileError(f"{p}: neither a GeoJSON FeatureCollection nor a QGroundControl .plan")


# --- GeoJSON / ED-318 ----------------------------------------------------------------------


def _geojson(path: Path, doc: dict, origin_alt_m: float | None) -> list[dict]:
    features = doc.get("features") if doc["type"] == "FeatureCollection" else [doc]
    if not isinstance(features, list):
        raise ZoneFileError(f"{path}: 'features' must be a list")
    out = []
    for k, feature in enumerate(features):
        if not isinstance(feature, dict) or not isinstance(feature.get("geometry"), dict):
            raise ZoneFileError(f"{path}: feature {k}: not a GeoJSON Feature with a geometry")
        props = feature.get("properties") or {}
        name = str(props.get("name") or feature.get("id") or f"{path.stem} {k + 1}")
        where = f"{path}: feature {k} ({name!r})"
        kind = props.get("uav_stca_kind", "restricted")
        if kind not in KINDS:
            raise ZoneFileError(f"{where}: uav_stca_kind = {kind!r}: must be one of "
                                f"{', '.join(KINDS)}")
        geometry = feature["geometry"]
        lower, upper = _layer(where, geometry.get("layer"), origin_alt_m)
        base = {"kind": kind, "lower_m": lower, "upper_m": upper}
        for n, shape in enumerate(_shapes(where, geometry)):
            zone_name = name if n == 0 else f"{name} {n + 1}"
            out.append({"name": zone_name, **base, **shape})
    return out


def _shapes(where: str, geometry: dict) -> list[dict]:
    """The geometry as polygon or cylinder keys (vertices in degrees)."""
    kind, coords = geometry.get("type"), geometry.get("coordinates")
    if kind == "Polygon":
        return [_polygon(where, coords)]
    if kind == "MultiPolygon" and isinstance(coords, list):
        return [_polygon(where, c) for c in coords]
    if kind == "Point":
        extent = geometry.get("extent") or {}
        if extent.get("subType") == "Circle" and _number(extent.get("radius")):
            lon, lat = _lon_lat(where, coords)
            return [{"shape": "cylinder", "center_deg": (lat, lon),
                     "radius_m": float(extent["radius"])}]
        raise ZoneFileError(f"{where}: a Point is a zone only with a circle extent "
                            "(ED-318 'extent': {'subType': 'Circle', 'radius': m})")
    raise ZoneFileError(f"{where}: {kind} is not a supported zone geometry (Polygon, "
                        "MultiPolygon, Point with a circle extent)")


def _polygon(where: str, rings) -> dict:
    if not isinstance(rings, list) or not rings or not isinstance(rings[0], list):
        raise ZoneFileError(f"{where}: a Polygon's coordinates must be a list of rings")
    if len(rings) > 1:
        raise ZoneFileError(f"{where}: a Polygon with holes is not a supported zone geometry")
    ring = [_lon_lat(where, c) for c in rings[0]]
    if len(ring) > 1 and ring[0] == ring[-1]:
        ring = ring[:-1]  # GeoJSON closes its rings
    return {"shape": "polygon", "vertices_deg": [[lat, lon] for lon, lat in ring]}


def _lon_lat(where: str, c) -> tuple[float, float]:
    if not (isinstance(c, list) and len(c) >= 2 and _number(c[0]) and _number(c[1])
            and -180 <= c[0] <= 180 and -90 <= c[1] <= 90):
        raise ZoneFileError(f"{where}: {c!r} is not a [longitude, latitude] position")
    return float(c[0]), float(c[1])


def _number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _layer(where: str, layer, origin_alt_m: float | None) -> tuple[float, float]:
    """(lower_m, upper_m) above the site origin from an ED-318 vertical layer."""
    if layer is None:
        return UNBOUNDED_M
    if not isinstance(layer, dict) or not (_number(layer.get("lower"))
                                           and _number(layer.get("upper"))):
        raise ZoneFileError(f"{where}: 'layer' must give numbers 'lower' and 'upper'")
    scale = {"m": 1.0, "ft": FT_M}.get(str(layer.get("uom", "m")).lower())
    if scale is None:
        raise ZoneFileError(f"{where}: layer uom = {layer.get('uom')!r}: must be m or ft")
    out = []
    for end in ("lower", "upper"):
        ref = str(layer.get(f"{end}Reference", "AGL")).upper()
        value = float(layer[end]) * scale
        if ref == "AGL":
            out.append(value)
        elif ref == "AMSL":
            if origin_alt_m is None:
                raise ZoneFileError(f"{where}: {end} is AMSL; the site origin's altitude "
                                    "([site] origin_alt_m) is needed to place it")
            out.append(value - origin_alt_m)
        else:
            raise ZoneFileError(f"{where}: {end}Reference = {ref!r}: give AGL or AMSL "
                                "(WGS84 heights need a geoid model)")
    return out[0], out[1]


# --- QGroundControl .plan --------------------------------------------------------------------


def _plan_file(path: Path, doc: dict) -> list[dict]:
    fence = doc.get("geoFence") or {}
    if not isinstance(fence, dict):
        raise ZoneFileError(f"{path}: 'geoFence' must be an object")
    out = []
    for k, item in enumerate(fence.get("polygons") or []):
        where = f"{path}: geoFence polygon {k}"
        points = item.get("polygon") if isinstance(item, dict) else None
        if not isinstance(points, list) or not all(
                isinstance(v, list) and len(v) >= 2 and _number(v[0]) and _number(v[1])
                for v in points):
            raise ZoneFileError(f"{where}: 'polygon' must be a list of [lat, lon]")
        out.append(_fence_zone(f"{path.stem} polygon {k + 1}", bool(item.get("inclusion", True)),
                               {"shape": "polygon",
                                "vertices_deg": [[float(v[0]), float(v[1])] for v in points]}))
    for k, item in enumerate(fence.get("circles") or []):
        where = f"{path}: geoFence circle {k}"
        circle = item.get("circle") if isinstance(item, dict) else None
        center = circle.get("center") if isinstance(circle, dict) else None
        if not (isinstance(center, list) and len(center) >= 2 and _number(center[0])
                and _number(center[1]) and _number(circle.get("radius"))):
            raise ZoneFileError(f"{where}: 'circle' must give 'center' [lat, lon] and 'radius'")
        out.append(_fence_zone(f"{path.stem} circle {k + 1}", bool(item.get("inclusion", True)),
                               {"shape": "cylinder", "center_deg": (float(center[0]),
                                                                    float(center[1])),
                                "radius_m": float(circle["radius"])}))
    return out


def _fence_zone(name: str, inclusion: bool, shape: dict) -> dict:
    lower, upper = UNBOUNDED_M
    return {"name": name, "kind": "keep-in" if inclusion else "restricted",
            "lower_m": lower, "upper_m": upper, **shape}


# --- QGC WPL 110 fence files (pymavlink's loader) --------------------------------------------


def _is_point_list(line: str) -> bool:
    parts = line.split()
    try:
        return len(parts) == 2 and all(float(x) is not None for x in parts)
    except ValueError:
        return False


def _fence_file(path: Path) -> list[dict]:
    os.environ.setdefault("MAVLINK20", "1")  # the fence loader needs MAVLink 2's items
    from pymavlink import mavwp  # its fence loader: QGC WPL 110 and the old point lists

    loader = mavwp.MissionItemProtocol_Fence()
    try:
        loader.load(str(path))
    except Exception as exc:  # pymavlink raises MAVWPError, MAVFenceError, ValueError...
        raise ZoneFileError(f"{path}: not a fence file pymavlink can read ({exc})") from exc
    items = [(w.command, w.param1, w.x, w.y) for w in (loader.wp(i)
                                                       for i in range(loader.count()))]
    return fence_items_to_zones(items, path.stem, str(path))


def fence_items_to_zones(items, prefix: str, where: str) -> list[dict]:
    """Fence mission items (command, param1, lat deg, lon deg) as zone tables: each run of
    polygon vertices (param1 = their count) one polygon, each circle (param1 = radius m)
    one cylinder; return points are not zones. Also what an autopilot's fence download
    gives."""
    out: list[dict] = []
    k = 0
    while k < len(items):
        command, p1, lat, lon = items[k]
        if command in (POLYGON_INCLUSION, POLYGON_EXCLUSION):
            count = int(p1)
            run = items[k:k + count]
            if count < 3 or len(run) < count or any(c != command for c, *_ in run):
                raise ZoneFileError(f"{where}: item {k}: a polygon of {count} vertices "
                                    f"needs {count} such items in a row")
            n = sum(1 for z in out if z["shape"] == "polygon") + 1
            out.append(_fence_zone(f"{prefix} polygon {n}", command == POLYGON_INCLUSION,
                                   {"shape": "polygon",
                                    "vertices_deg": [[float(a), float(b)] for _, _, a, b in run]}))
            k += count
        elif command in (CIRCLE_INCLUSION, CIRCLE_EXCLUSION):
            n = sum(1 for z in out if z["shape"] == "cylinder") + 1
            out.append(_fence_zone(f"{prefix} circle {n}", command == CIRCLE_INCLUSION,
                                   {"shape": "cylinder", "center_deg": (float(lat), float(lon)),
                                    "radius_m": float(p1)}))
            k += 1
        elif command == RETURN_POINT:
            k += 1
        else:
            raise ZoneFileError(f"{where}: item {k}: command {command} is not a fence item")
    return out
