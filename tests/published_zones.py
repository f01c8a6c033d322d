"""Zone files in the structure authorities and tools publish them, made by the tests.

`ed318_zone` builds one ED-318 UASZone feature (names in several languages, its type, its
layers, its limitedApplicability) as the Swiss FOCA test set and the EUROCAE examples are
laid out; `ed269_zone` one ED-269 UASZoneVersion as the Swiss ED-269 sample is
(`UASZoneList`, string limits, a null upper limit); `national` a whole dataset of many
zones around a country, with holes, repeated names and "no upper limit". Positions are
given in ENU metres about an origin and written as the files write them (GeoJSON
[lon, lat]).
"""

from __future__ import annotations

import json
import math
import random

import pymap3d

BERN = (46.9140, 7.4990, 510.0)  # a site inside Switzerland (lat, lon, alt m MSL)


def lon_lat(east_m, north_m, origin=BERN):
    lat, lon, _ = pymap3d.enu2geodetic(east_m, north_m, 0.0, *origin)
    return [round(float(lon), 7), round(float(lat), 7)]


def ring(points_m, origin=BERN):
    """A closed GeoJSON ring from (east, north) m."""
    pts = [lon_lat(e, n, origin) for e, n in points_m]
    return pts + pts[:1]


def square(cx, cy, half):
    return [(cx - half, cy - half), (cx + half, cy - half), (cx + half, cy + half),
            (cx - half, cy + half)]


def texts(name):
    """A name as ED-318 gives it: the same text in the country's languages and English."""
    return [{"text": f"{name}", "lang": "de-CH"}, {"text": f"{name} (fr)", "lang": "fr-CH"},
            {"text": f"{name} (it)", "lang": "it-CH"}, {"text": f"{name}", "lang": "en-GB"}]


def layer(lower=0, upper=99999, ref="AGL", uom="m"):
    return {"upper": upper, "upperReference": ref, "lower": lower, "lowerReference": ref,
            "uom": uom}


def ed318_zone(identifier, name, geometry, type_="PROHIBITED", periods=None):
    props = {"identifier": identifier, "country": "CHE", "name": texts(name), "type": type_,
             "variant": "COMMON", "reason": ["AIR_TRAFFIC"],
             "zoneAuthority": [{"name": [{"text": "BAZL", "lang": "de-CH"}],
                                "purpose": "AUTHORIZATION", "email": "drones@bazl.admin.ch"}]}
    if periods is not None:
        props["limitedApplicability"] = periods
    return {"type": "Feature", "geometry": geometry, "properties": props}


def polygon(outer_m, holes_m=(), origin=BERN, **lay):
    return {"type": "Polygon", "coordinates": [ring(outer_m, origin)]
            + [ring(h, origin) for h in holes_m], "layer": layer(**lay)}


def circle(cx, cy, radius_m, origin=BERN, **lay):
    return {"type": "Point", "coordinates": lon_lat(cx, cy, origin), "extent": {
        "subType": "Circle", "radius": radius_m}, "layer": layer(**lay)}


def collection(features):
    return {"type": "FeatureCollection", "name": "Test data of the UAS Geozones",
            "metadata": {"validFrom": "2016-09-15T00:00:00+02:00",
                         "provider": [{"text": "FOCA", "lang": "en-GB"}],
                         "issued": "2025-03-13T13:58:00+01:00"},
            "features": features}


def ed269_zone(identifier, name, outer_m, restriction="REQ_AUTHORISATION", lower="0",
               upper=None, applicability=None):
    return {"identifier": identifier, "country": "CHE", "name": name, "type": "COMMON",
            "restriction": restriction, "restrictionConditions": "RST02",
            "reason": ["AIR_TRAFFIC"], "message": "MSG01",
            "applicability": applicability or [{"permanent": "YES", "startDateTime": None,
                                                "endDateTime": None, "dailyPeriod": [
                                                    {"day": [], "startTime": None,
                                                     "endTime": None}]}],
            "zoneAuthority": [{"name": name, "service": "Supervisor", "email": "a@b.ch"}],
            "geometry": [{"uomDimensions": "M", "lowerLimit": lower,
                          "lowerVerticalReference": "AGL", "upperLimit": upper,
                          "upperVerticalReference": "AGL",
                          "horizontalProjection": {"type": "Polygon",
                                                   "coordinates": [ring(outer_m)]}}]}


def ed269_list(zones):
    return {"formatVersion": "1.0.0", "createdAt": "2022-11-30T14:50:33Z",
            "UASZoneList": zones}


def national(n_zones: int, seed: int = 1, spread_m: float = 150_000.0, near: int = 40,
             origin=BERN):
    """An ED-318 dataset of n_zones around a country: `near` of them within 4 km of the
    origin (BERN; some with holes, some sharing a name), the rest spread over `spread_m`; a
    tenth REQ_AUTHORIZATION, a twentieth NO_RESTRICTION, most with no upper limit."""
    rng = random.Random(seed)
    features = []
    for k in range(n_zones):
        if k < near:
            r, a = rng.uniform(300, 4000), rng.uniform(0, 2 * math.pi)
        else:
            r, a = rng.uniform(8000, spread_m), rng.uniform(0, 2 * math.pi)
        cx, cy = r * math.cos(a), r * math.sin(a)
        half = rng.uniform(40, 400)
        holes = [square(cx, cy, half / 4)] if k % 7 == 0 else []
        type_ = ("REQ_AUTHORIZATION" if k % 10 == 3 else "NO_RESTRICTION" if k % 20 == 7
                 else "PROHIBITED")
        name = f"Zone {k // 2}" if k % 9 == 0 else f"Zone {k}"  # repeated names among them
        geometry = (circle(cx, cy, half, origin=origin) if k % 5 == 4
                    else polygon(square(cx, cy, half), holes, upper=99999 if k % 3 else 150,
                                 origin=origin))
        features.append(ed318_zone(f"CH{k:05d}", name, geometry, type_))
    return collection(features)


def write(path, doc):
    path.write_text(json.dumps(doc, indent=1))
    return path
