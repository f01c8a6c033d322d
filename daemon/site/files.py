"""Zone files a site already has, read into `[[zones]]` tables (dicts with the same keys),
which the configuration then checks as it checks its own zones:

- EUROCAE ED-318 (GeoJSON FeatureCollection of UASZone features) and plain GeoJSON (RFC
  7946): Polygon (with holes), MultiPolygon, GeometryCollection (each member its own shape
  and layer) and Point with a circle extent (`"extent": {"subType": "Circle", "radius":
  m}`); each geometry's vertical `layer` (`lower`, `upper`, `lowerReference`/
  `upperReference` AGL or AMSL, `uom` m or ft; an upper limit of 99999 or none: no upper
  limit). Without a layer (plain GeoJSON) a zone spans every height.
- EUROCAE ED-269 (`UASZoneList`, or `features` of UASZoneVersion): each zone's `geometry`
  volumes (`horizontalProjection` Polygon or Circle, `lowerLimit`/`upperLimit` with their
  vertical references, `uomDimensions` M or FT; a null upper limit: none).
- QGroundControl `.plan` files: the geofence's polygons and circles; an inclusion fence
  is a keep-in zone, an exclusion fence a restricted one.
- QGC WPL 110 fence files (MAVProxy, Mission Planner), read by pymavlink's own fence
  loader, and the older list of "lat lon" lines in degrees (MAVProxy's `fence save`, older
  Mission Planner: the return point, the vertices, the first vertex again): an inclusion
  polygon, a keep-in zone.
- KML (Google Earth, what QGroundControl imports): each Placemark's polygons (holes from
  innerBoundaryIs) with the altitude mode they carry: clampToGround (the default) spans
  every height, relativeToGround from the ground to the ring's highest altitude,
  absolute to that altitude above mean sea level.

A feature's kind is its property `uav_stca_kind` (obstacle, restricted, keep-in, info),
else from its ED-318 `type` / ED-269 `restriction`: PROHIBITED restricted;
REQ_AUTHORIZATION and CONDITIONAL restricted unless its identifier is one of `[site]
authorised_zones`; NO_RESTRICTION and USPACE info (drawn, no warning); else restricted.
Names come from the `en` text of a name given in several languages (else the first text,
else the identifier); repeated names within a file are parts of one zone to the operator
(`group`), told apart by identifier. ED-318 `limitedApplicability` and ED-269
`applicability` become the zone's periods (daemon.site.applicability).

Heights come out in metres above the site origin: AGL as given (the origin is on the
ground), AMSL less the origin's altitude. ED-318's WGS84 reference needs a geoid model.
A feature that cannot be used is skipped with one line naming the file, the feature, its
identifier and the problem; features farther than `[site] zone_radius_m` from the site
origin are dropped and counted (a national dataset loads only what is near the site).
Only a file that cannot be read at all is a ZoneFileError.
"""

from __future__ import annotations

import json
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree

from daemon.site import applicability

UNBOUNDED_M = (-1000.0, 10000.0)  # the heights of a zone given without any: all of them
ED318_NO_UPPER_M = 99999.0  # ED-318's upper limit for "none"
FT_M = 0.3048
KINDS = ("obstacle", "restricted", "keep-in", "info")
AUTHORISATION_TYPES = {"REQ_AUTHORIZATION", "REQ_AUTHORISATION", "CONDITIONAL"}
NO_WARNING_TYPES = {"NO_RESTRICTION", "USPACE"}
EARTH_M_PER_DEG = 111_320.0

# MAV_CMD fence items (common.xml), as pymavlink's loader gives them.
POLYGON_INCLUSION, POLYGON_EXCLUSION = 5001, 5002
CIRCLE_INCLUSION, CIRCLE_EXCLUSION = 5003, 5004
RETURN_POINT = 5000
NAV_WAYPOINT = 16  # MAV_CMD_NAV_WAYPOINT: home, first in a mission-style file


class ZoneFileError(ValueError):
    """A zone file that cannot be used: the message names the file."""


class _Skip(ValueError):
    """One feature that cannot be used: the message says why."""


@dataclass(frozen=True)
class SiteFrame:
    """What reading a zone file needs of the site: its origin (lat, lon deg, alt m MSL;
    None when not known yet), the radius (m) beyond which features are dropped, and the
    identifiers of the zones it is authorised to fly in."""

    origin: tuple[float, float, float] | None = None
    radius_m: float = 5000.0
    authorised: frozenset = frozenset()


@dataclass
class ZoneFile:
    """What one file gave: its format, its features, the zone tables read, the features
    skipped (one line each) and how many were dropped beyond the site's radius."""

    path: Path
    format: str
    features: int = 0
    tables: list[dict] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    beyond: int = 0
    zones: list = field(default_factory=list)  # the tables checked: ZoneConfig (daemon.config)


def read_zone_file(path, site: SiteFrame = SiteFrame()) -> ZoneFile:
    """The zones of one file, placed for the site (its origin, radius, authorisations)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise ZoneFileError(f"{p}: cannot read ({getattr(exc, 'strerror', None) or exc})"
                            ) from exc
    first = text.lstrip().split("\n", 1)[0].strip() if text.strip() else ""
    if first.startswith("QGC WPL"):
        return _fence_file(p)
    if _is_point_list(first):
        return _point_list(p, text)
    if first.startswith("<"):
        return _kml(p, text, site)
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ZoneFileError(f"{p}: not JSON ({exc.msg} at line {exc.lineno}), nor KML, nor a "
                            "QGC WPL fence file") from exc
    if isinstance(doc, dict) and doc.get("fileType") == "Plan":
        return _plan_file(p, doc)
    if isinstance(doc, dict) and isinstance(doc.get("UASZoneList"), list):
        return _ed269(p, doc["UASZoneList"], site)
    if isinstance(doc, dict) and doc.get("type") in ("FeatureCollection", "Feature"):
        return _geojson(p, doc, site)
    if isinstance(doc, dict) and isinstance(doc.get("features"), list) and all(
            isinstance(f, dict) and "horizontalProjection" in str(f.get("geometry"))
            for f in doc["features"][:1]):
        return _ed269(p, doc["features"], site)
    raise ZoneFileError(f"{p}: neither GeoJSON / ED-318, ED-269, KML, nor a QGroundControl "
                        ".plan")


# --- what every feature-based format shares ----------------------------------------------------


def _text(value) -> str | None:
    """A name as authorities give it: a string, or a list of {text, lang}: the English one,
    else the first."""
    if isinstance(value, str):
        return value.strip() or None
    if isinstance(value, list):
        texts = [t for t in value if isinstance(t, dict) and isinstance(t.get("text"), str)
                 and t["text"].strip()]
        english = [t for t in texts if str(t.get("lang", "")).lower().startswith("en")]
        chosen = (english or texts)[:1]
        return chosen[0]["text"].strip() if chosen else None
    return None


def _kind_of(where: str, props: dict, identifier: str | None, site: SiteFrame) -> str:
    """The zone kind a feature's properties give (module docstring)."""
    if "uav_stca_kind" in props:
        kind = props["uav_stca_kind"]
        if kind not in KINDS:
            raise _Skip(f"uav_stca_kind = {kind!r}: must be one of {', '.join(KINDS)}")
        return kind
    kind = str(props.get("restriction") or props.get("type") or "").upper()
    if kind in AUTHORISATION_TYPES:
        return "info" if identifier is not None and identifier in site.authorised \
            else "restricted"
    if kind in NO_WARNING_TYPES:
        return "info"
    return "restricted"


def _add(out: ZoneFile, name: str, identifier, kind: str, periods, shapes: list[dict],
         site: SiteFrame):
    """A feature's shapes as zone tables (NAME, NAME 2, ...), unless all lie beyond the
    site's radius (then counted)."""
    near = [s for s in shapes if _near(s, site)]
    if not near:
        out.beyond += 1
        return
    for n, shape in enumerate(shapes):
        if shape not in near:
            continue
        table = {"name": name if n == 0 else f"{name} {n + 1}", "kind": kind, **shape}
        if identifier is not None:
            table["identifier"] = identifier if len(shapes) == 1 else f"{identifier}/{n + 1}"
        if periods is not None:
            table["applicability"] = periods
        out.tables.append(table)


def _near(shape: dict, site: SiteFrame) -> bool:
    """Whether any of the shape comes within the site's radius of its origin (a bounding
    box, flat about the origin: generous, never dropping a zone that is near)."""
    if site.origin is None or not math.isfinite(site.radius_m):
        return True
    lat0, lon0, _ = site.origin
    if shape["shape"] == "cylinder":
        lat, lon = shape["center_deg"]
        pts, grow = [(lat, lon)], shape["radius_m"]
    else:
        pts, grow = shape["vertices_deg"], 0.0
    lats = [p[0] for p in pts]
    lons = [p[1] for p in pts]
    scale = math.cos(math.radians(lat0))
    dn = max(min(lats) - lat0, 0.0, lat0 - max(lats)) * EARTH_M_PER_DEG
    de = max(min(lons) - lon0, 0.0, lon0 - max(lons)) * EARTH_M_PER_DEG * scale
    return math.hypot(dn, de) - grow <= site.radius_m * 1.01 + 10.0


def _unique_names(out: ZoneFile):
    """Names repeated within the file (an authority's parts of one area): each made unique
    by its identifier (else a number), the name kept as the zone's group."""
    names = [t["name"] for t in out.tables]
    repeated = {n for n in names if names.count(n) > 1}
    seen: dict[str, int] = {}
    for t in out.tables:
        if t["name"] in repeated:
            group = t["name"]
            seen[group] = seen.get(group, 0) + 1
            tag = t.get("identifier") or f"#{seen[group]}"
            t["group"] = group
            t["name"] = f"{group} [{tag}]"
    names = [t["name"] for t in out.tables]
    for k, t in enumerate(out.tables):  # identifiers repeated too: number them
        if names.count(t["name"]) > 1:
            t["name"] = f"{t['name']} #{names[:k].count(t['name']) + 1}"


def _number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _as_number(x):
    """A number, or a string holding one (ED-269 files give "0")."""
    if isinstance(x, str):
        try:
            x = float(x)
        except ValueError:
            return None
    return float(x) if _number(x) else None


def _lon_lat(c) -> tuple[float, float]:
    if not (isinstance(c, (list, tuple)) and len(c) >= 2 and _number(c[0]) and _number(c[1])
            and -180 <= c[0] <= 180 and -90 <= c[1] <= 90):
        raise _Skip(f"{c!r} is not a [longitude, latitude] position")
    return float(c[0]), float(c[1])


def _ring(coords) -> list[list[float]]:
    """A GeoJSON ring ([lon, lat], ..., closed) as [[lat, lon], ...], not closed."""
    if not isinstance(coords, list):
        raise _Skip("a ring must be a list of positions")
    ring = [_lon_lat(c) for c in coords]
    if len(ring) > 1 and ring[0] == ring[-1]:
        ring = ring[:-1]  # GeoJSON closes its rings
    return [[lat, lon] for lon, lat in ring]


def _polygon(rings) -> dict:
    if not isinstance(rings, list) or not rings or not isinstance(rings[0], list):
        raise _Skip("a Polygon's coordinates must be a list of rings")
    shape = {"shape": "polygon", "vertices_deg": _ring(rings[0])}
    if len(rings) > 1:
        shape["holes_deg"] = [_ring(r) for r in rings[1:]]
    return shape


def _heights(lower: float | None, lower_ref: str, upper: float | None, upper_ref: str,
             scale: float, site: SiteFrame) -> dict:
    """lower_m, upper_m above the site origin; None: unbounded that way."""
    out = {}
    for end, value, ref, unbounded in (("lower", lower, lower_ref, UNBOUNDED_M[0]),
                                       ("upper", upper, upper_ref, UNBOUNDED_M[1])):
        if value is None:
            out[f"{end}_m"] = unbounded
            continue
        ref = ref.upper()
        metres = value * scale
        if ref == "AGL":
            out[f"{end}_m"] = metres
        elif ref == "AMSL":
            if site.origin is None:
                raise _Skip(f"{end} is AMSL; the site origin's altitude ([site] "
                            "origin_alt_m) is needed to place it")
            out[f"{end}_m"] = metres - site.origin[2]
        else:
            raise _Skip(f"{end}Reference = {ref!r}: give AGL or AMSL (WGS84 heights need a "
                        "geoid model)")
    out["upper_m"] = min(out["upper_m"], UNBOUNDED_M[1])
    out["lower_m"] = max(out["lower_m"], UNBOUNDED_M[0])
    if out["lower_m"] >= out["upper_m"]:
        raise _Skip(f"lower limit {out['lower_m']:g} m is not below the upper {out['upper_m']:g} m")
    return out


# --- GeoJSON / ED-318 ---------------------------------------------------------------------------


def _geojson(path: Path, doc: dict, site: SiteFrame) -> ZoneFile:
    features = doc.get("features") if doc["type"] == "FeatureCollection" else [doc]
    if not isinstance(features, list):
        raise ZoneFileError(f"{path}: 'features' must be a list")
    ed318 = any(isinstance(f, dict) and isinstance(f.get("properties"), dict)
                and "zoneAuthority" in f["properties"] for f in features)
    out = ZoneFile(path, "ED-318" if ed318 else "GeoJSON", len(features))
    for k, feature in enumerate(features):
        props = (feature.get("properties") if isinstance(feature, dict) else None) or {}
        identifier = props.get("identifier") if isinstance(props, dict) else None
        identifier = str(identifier) if identifier not in (None, "") else (
            str(feature["id"]) if isinstance(feature, dict) and feature.get("id") not in
            (None, "") else None)
        name = (_text(props.get("name")) if isinstance(props, dict) else None) or identifier \
            or f"{path.stem} {k + 1}"
        try:
            if not isinstance(feature, dict) or not isinstance(feature.get("geometry"), dict):
                raise _Skip("not a GeoJSON Feature with a geometry")
            if not isinstance(props, dict):
                raise _Skip("'properties' must be an object")
            kind = _kind_of(path.name, props, identifier, site)
            periods = applicability.from_ed318(props.get("limitedApplicability"))
            shapes = [{**shape, **_layer(layer, site)}
                      for shape, layer in _geometry_shapes(feature["geometry"])]
        except (_Skip, applicability.BadPeriod) as exc:
            out.skipped.append(_skip_line(path, k, name, identifier, exc))
            continue
        _add(out, name, identifier, kind, periods, shapes, site)
    _unique_names(out)
    return out


def _skip_line(path: Path, k: int, name: str, identifier, exc) -> str:
    ident = f", identifier {identifier!r}" if identifier is not None and identifier != name else ""
    return f"{path}: feature {k} ({name!r}{ident}): {exc}"


def _geometry_shapes(geometry: dict, layer=None) -> list[tuple[dict, dict | None]]:
    """(shape keys, the vertical layer that applies) of each shape of a geometry."""
    kind, coords = geometry.get("type"), geometry.get("coordinates")
    layer = geometry.get("layer", layer)
    if kind == "Polygon":
        return [(_polygon(coords), layer)]
    if kind == "MultiPolygon" and isinstance(coords, list):
        return [(_polygon(c), layer) for c in coords]
    if kind == "GeometryCollection":
        members = geometry.get("geometries")
        if not isinstance(members, list) or not members:
            raise _Skip("a GeometryCollection needs a list of 'geometries'")
        return [part for m in members if isinstance(m, dict)
                for part in _geometry_shapes(m, layer)]
    if kind == "Point":
        extent = geometry.get("extent") or {}
        if extent.get("subType") == "Circle" and _number(extent.get("radius")) \
                and extent["radius"] > 0:
            lon, lat = _lon_lat(coords)
            return [({"shape": "cylinder", "center_deg": [lat, lon],
                      "radius_m": float(extent["radius"])}, layer)]
        raise _Skip("a Point is a zone only with a circle extent (ED-318 'extent': "
                    "{'subType': 'Circle', 'radius': m})")
    raise _Skip(f"{kind} is not a supported zone geometry (Polygon, MultiPolygon, "
                "GeometryCollection, Point with a circle extent)")


def _layer(layer, site: SiteFrame) -> dict:
    """lower_m, upper_m above the site origin from an ED-318 vertical layer."""
    if layer is None:
        return {"lower_m": UNBOUNDED_M[0], "upper_m": UNBOUNDED_M[1]}
    if not isinstance(layer, dict):
        raise _Skip("'layer' must be an object")
    scale = {"m": 1.0, "ft": FT_M}.get(str(layer.get("uom", "m")).lower())
    if scale is None:
        raise _Skip(f"layer uom = {layer.get('uom')!r}: must be m or ft")
    lower, upper = layer.get("lower"), layer.get("upper")
    for end, value in (("lower", lower), ("upper", upper)):
        if value is not None and not _number(value):
            raise _Skip(f"layer {end} = {value!r}: must be a number")
    if upper is not None and upper >= ED318_NO_UPPER_M:
        upper = None  # ED-318's "no upper limit"
    return _heights(lower, str(layer.get("lowerReference", "AGL")), upper,
                    str(layer.get("upperReference", "AGL")), scale, site)


# --- ED-269 ------------------------------------------------------------------------------------


def _ed269(path: Path, zones: list, site: SiteFrame) -> ZoneFile:
    out = ZoneFile(path, "ED-269", len(zones))
    for k, zone in enumerate(zones):
        zone = zone if isinstance(zone, dict) else {}
        identifier = str(zone["identifier"]) if zone.get("identifier") not in (None, "") \
            else None
        name = _text(zone.get("name")) or identifier or f"{path.stem} {k + 1}"
        try:
            kind = _kind_of(path.name, zone, identifier, site)
            periods = applicability.from_ed269(zone.get("applicability"))
            volumes = zone.get("geometry")
            if not isinstance(volumes, list) or not volumes:
                raise _Skip("'geometry' must be a list of airspace volumes")
            shapes = [_volume(v, site) for v in volumes]
        except (_Skip, applicability.BadPeriod) as exc:
            out.skipped.append(_skip_line(path, k, name, identifier, exc))
            continue
        _add(out, name, identifier, kind, periods, shapes, site)
    _unique_names(out)
    return out


def _volume(volume, site: SiteFrame) -> dict:
    """One ED-269 UASZoneAirspaceVolume as shape keys with its heights."""
    if not isinstance(volume, dict):
        raise _Skip("an airspace volume must be an object")
    scale = {"M": 1.0, "FT": FT_M}.get(str(volume.get("uomDimensions", "M")).upper())
    if scale is None:
        raise _Skip(f"uomDimensions = {volume.get('uomDimensions')!r}: must be M or FT")
    projection = volume.get("horizontalProjection")
    if not isinstance(projection, dict):
        raise _Skip("a volume needs a 'horizontalProjection'")
    kind = projection.get("type")
    if kind == "Polygon":
        shape = _polygon(projection.get("coordinates"))
    elif kind == "Circle":
        radius = _as_number(projection.get("radius"))
        if radius is None or radius <= 0:
            raise _Skip("a Circle needs a 'radius' > 0")
        lon, lat = _lon_lat(projection.get("center"))
        shape = {"shape": "cylinder", "center_deg": [lat, lon], "radius_m": radius * scale}
    else:
        raise _Skip(f"horizontalProjection type {kind!r}: must be Polygon or Circle")
    limits = []
    for end in ("lower", "upper"):
        raw = volume.get(f"{end}Limit")
        value = None if raw in (None, "") else _as_number(raw)
        if raw not in (None, "") and value is None:
            raise _Skip(f"{end}Limit = {raw!r}: must be a number (or null: no limit)")
        limits.append(value)
    return {**shape, **_heights(limits[0], str(volume.get("lowerVerticalReference", "AGL")),
                                limits[1], str(volume.get("upperVerticalReference", "AGL")),
                                scale, site)}


# --- KML -----------------------------------------------------------------------------------------


def _kml(path: Path, text: str, site: SiteFrame) -> ZoneFile:
    try:
        root = ElementTree.fromstring(text)
    except ElementTree.ParseError as exc:
        raise ZoneFileError(f"{path}: not KML ({exc})") from exc
    if _tag(root) != "kml" and not any(_tag(e) == "Placemark" for e in root.iter()):
        raise ZoneFileError(f"{path}: an XML file, but not KML (no <kml> or <Placemark>)")
    marks = [e for e in root.iter() if _tag(e) == "Placemark"]
    out = ZoneFile(path, "KML", len(marks))
    for k, mark in enumerate(marks):
        name = (_child_text(mark, "name") or f"{path.stem} {k + 1}").strip()
        try:
            polygons = [e for e in mark.iter() if _tag(e) == "Polygon"]
            if not polygons:
                raise _Skip("no Polygon (a KML zone is a Placemark's polygon)")
            shapes = [_kml_polygon(p, site) for p in polygons]
        except _Skip as exc:
            out.skipped.append(_skip_line(path, k, name, None, exc))
            continue
        _add(out, name, None, "restricted", None, shapes, site)
    _unique_names(out)
    return out


def _tag(element) -> str:
    return element.tag.rsplit("}", 1)[-1]


def _child_text(element, tag: str) -> str | None:
    for child in element:
        if _tag(child) == tag:
            return child.text
    return None


def _kml_ring(boundary) -> tuple[list[list[float]], list[float]]:
    """A boundary's LinearRing as [[lat, lon], ...] (not closed) and its altitudes."""
    text = next((e.text for e in boundary.iter() if _tag(e) == "coordinates"), None) or ""
    points, alts = [], []
    for item in text.split():
        parts = item.split(",")
        try:
            lon, lat = float(parts[0]), float(parts[1])
            alt = float(parts[2]) if len(parts) > 2 else 0.0
        except (ValueError, IndexError) as exc:
            raise _Skip(f"coordinates {item!r}: expected lon,lat[,alt]") from exc
        if not (-180 <= lon <= 180 and -90 <= lat <= 90):
            raise _Skip(f"coordinates {item!r}: not a longitude, latitude")
        points.append([lat, lon])
        alts.append(alt)
    if len(points) > 1 and points[0] == points[-1]:
        points, alts = points[:-1], alts[:-1]
    return points, alts


def _kml_polygon(polygon, site: SiteFrame) -> dict:
    outer = [e for e in polygon if _tag(e) == "outerBoundaryIs"]
    if not outer:
        raise _Skip("a Polygon without an outerBoundaryIs")
    vertices, alts = _kml_ring(outer[0])
    holes = [_kml_ring(e)[0] for e in polygon if _tag(e) == "innerBoundaryIs"]
    shape = {"shape": "polygon", "vertices_deg": vertices}
    if holes:
        shape["holes_deg"] = holes
    mode = (_child_text(polygon, "altitudeMode") or "clampToGround").strip()
    top = max(alts) if alts else 0.0
    if mode in ("clampToGround", "clampToSeaFloor") or top <= 0:
        return {**shape, "lower_m": UNBOUNDED_M[0], "upper_m": UNBOUNDED_M[1]}
    if mode in ("relativeToGround", "relativeToSeaFloor"):
        return {**shape, **_heights(None, "AGL", top, "AGL", 1.0, site)}
    if mode == "absolute":
        return {**shape, **_heights(None, "AGL", top, "AMSL", 1.0, site)}
    raise _Skip(f"altitudeMode {mode!r}: clampToGround, relativeToGround or absolute")


# --- QGroundControl .plan --------------------------------------------------------------------


def _plan_file(path: Path, doc: dict) -> ZoneFile:
    fence = doc.get("geoFence") or {}
    if not isinstance(fence, dict):
        raise ZoneFileError(f"{path}: 'geoFence' must be an object")
    polygons, circles = fence.get("polygons") or [], fence.get("circles") or []
    out = ZoneFile(path, "QGC plan", len(polygons) + len(circles))
    for k, item in enumerate(polygons):
        points = item.get("polygon") if isinstance(item, dict) else None
        if not isinstance(points, list) or not all(
                isinstance(v, list) and len(v) >= 2 and _number(v[0]) and _number(v[1])
                for v in points):
            out.skipped.append(f"{path}: geoFence polygon {k}: 'polygon' must be a list of "
                               "[lat, lon]")
            continue
        out.tables.append(_fence_zone(f"{path.stem} polygon {k + 1}",
                                      bool(item.get("inclusion", True)),
                                      {"shape": "polygon", "vertices_deg":
                                       [[float(v[0]), float(v[1])] for v in points]}))
    for k, item in enumerate(circles):
        circle = item.get("circle") if isinstance(item, dict) else None
        center = circle.get("center") if isinstance(circle, dict) else None
        if not (isinstance(circle, dict) and isinstance(center, list) and len(center) >= 2
                and _number(center[0]) and _number(center[1])
                and _number(circle.get("radius"))):
            out.skipped.append(f"{path}: geoFence circle {k}: 'circle' must give 'center' "
                               "[lat, lon] and 'radius'")
            continue
        out.tables.append(_fence_zone(f"{path.stem} circle {k + 1}",
                                      bool(item.get("inclusion", True)),
                                      {"shape": "cylinder", "center_deg": [float(center[0]),
                                                                           float(center[1])],
                                       "radius_m": float(circle["radius"])}))
    return out


def _fence_zone(name: str, inclusion: bool, shape: dict) -> dict:
    lower, upper = UNBOUNDED_M
    return {"name": name, "kind": "keep-in" if inclusion else "restricted",
            "lower_m": lower, "upper_m": upper, **shape}


# --- fence files: QGC WPL 110 (pymavlink's loader) and the older point list ----------------


_POINT = re.compile(r"^\s*[-+]?[0-9.]+(?:[eE][-+]?\d+)?\s+[-+]?[0-9.]+(?:[eE][-+]?\d+)?\s*$")


def _is_point_list(line: str) -> bool:
    return bool(_POINT.match(line))


def _point_list(path: Path, text: str) -> ZoneFile:
    """MAVProxy's `fence save` / older Mission Planner: "lat lon" lines in degrees, the
    first the return point, then the polygon's vertices, the first of them again."""
    points = []
    for n, line in enumerate(text.splitlines(), start=1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        if not _is_point_list(line):
            raise ZoneFileError(f"{path}: line {n}: {line!r} is not 'lat lon'")
        lat, lon = (float(x) for x in line.split())
        if not (-90 <= lat <= 90 and -180 <= lon <= 180):
            raise ZoneFileError(f"{path}: line {n}: {lat:g} {lon:g} is not a latitude and "
                                "longitude in degrees")
        points.append([lat, lon])
    out = ZoneFile(path, "point list", 1)
    vertices = points[1:]
    if len(vertices) > 1 and vertices[0] == vertices[-1]:
        vertices = vertices[:-1]
    if len(vertices) < 3:
        out.skipped.append(f"{path}: {len(vertices)} vertices after the return point; a "
                           "polygon fence needs 3 or more")
        return out
    out.tables.append(_fence_zone(f"{path.stem} polygon 1", True,
                                  {"shape": "polygon", "vertices_deg": vertices}))
    return out


def _fence_file(path: Path) -> ZoneFile:
    os.environ.setdefault("MAVLINK20", "1")  # the fence loader needs MAVLink 2's items
    from pymavlink import mavwp  # its fence loader: QGC WPL 110

    loader = mavwp.MissionItemProtocol_Fence()
    try:
        loader.load(str(path))
    except Exception as exc:  # pymavlink raises MAVWPError, MAVFenceError, ValueError...
        raise ZoneFileError(f"{path}: not a fence file pymavlink can read ({exc})") from exc
    items = [(w.command, w.param1, w.x, w.y) for w in (loader.wp(i)
                                                       for i in range(loader.count()))]
    out = ZoneFile(path, "QGC WPL 110", len(items))
    try:
        out.tables = fence_items_to_zones(items, path.stem, str(path))
    except ZoneFileError as exc:
        out.skipped.append(str(exc))
    return out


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
        elif command == RETURN_POINT or (k == 0 and command == NAV_WAYPOINT):
            k += 1  # the return point; a file's first item may be home, as in a mission
        else:
            raise ZoneFileError(f"{where}: item {k}: command {command} is not a fence item")
    return out
