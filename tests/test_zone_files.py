"""Zone files a site already has ([site] zones_files): GeoJSON / ED-318, QGroundControl
.plan geofences and QGC WPL 110 fence files become zones; a bad file is refused, naming
the file and the feature, and `uav-stca check-config` exits 2."""

import json
import math
import subprocess
import sys
from pathlib import Path

import pymap3d
import pytest

from daemon.config import ConfigError, config_from_dict, load_config
from daemon.site.zones import site_zones
from tests.mavlink_fixtures import ORIGIN

ROOT = Path(__file__).resolve().parent.parent
SITE = {"origin_lat_deg": ORIGIN[0], "origin_lon_deg": ORIGIN[1], "origin_alt_m": ORIGIN[2]}


def lat_lon(east_m, north_m):
    lat, lon, _ = pymap3d.enu2geodetic(east_m, north_m, 0.0, *ORIGIN)
    return float(lat), float(lon)


def ring_lon_lat(points_m):
    ring = [[lat_lon(e, n)[1], lat_lon(e, n)[0]] for e, n in points_m]
    return ring + ring[:1]


def geojson(features):
    return {"type": "FeatureCollection", "features": features}


def test_ed318_zones_with_layers_and_a_circle(tmp_path):
    square = [(20, 20), (30, 20), (30, 30), (20, 30)]
    doc = geojson([
        {"type": "Feature", "properties": {"name": "paint bay"},
         "geometry": {"type": "Polygon", "coordinates": [ring_lon_lat(square)],
                      "layer": {"lower": 0, "lowerReference": "AGL", "upper": 30,
                                "upperReference": "AGL", "uom": "ft"}}},
        {"type": "Feature", "properties": {"name": "mast", "uav_stca_kind": "obstacle"},
         "geometry": {"type": "Point", "coordinates": list(lat_lon(-10, 5))[::-1],
                      "extent": {"subType": "Circle", "radius": 2.5},
                      "layer": {"lower": ORIGIN[2], "lowerReference": "AMSL",
                                "upper": ORIGIN[2] + 12, "upperReference": "AMSL"}}}])
    (tmp_path / "site.geojson").write_text(json.dumps(doc))
    (tmp_path / "site.toml").write_text(
        "[site]\n" + "".join(f"{k} = {v}\n" for k, v in SITE.items())
        + 'zones_files = ["site.geojson"]\n')
    zones = {z.name: z for z in site_zones(load_config(tmp_path / "site.toml"))}
    bay, mast = zones["paint bay"], zones["mast"]
    assert bay.kind == "restricted" and math.isclose(bay.shape.upper_m, 30 * 0.3048)
    assert all(math.isclose(a, b, abs_tol=0.01) for v, w in zip(bay.shape.vertices_m, square)
               for a, b in zip(v, w))
    assert mast.kind == "obstacle" and mast.shape.radius_m == 2.5
    assert math.isclose(mast.shape.upper_m, 12.0) and math.isclose(mast.shape.lower_m, 0.0)
    assert math.isclose(mast.shape.center_m[0], -10, abs_tol=0.01)


def test_qgc_plan_geofence_inclusion_is_keep_in_and_exclusion_restricted(tmp_path):
    corners = [(-40, -30), (40, -30), (40, 30), (-40, 30)]
    plan = {"fileType": "Plan", "version": 1, "geoFence": {"version": 2, "polygons": [
        {"inclusion": True, "version": 1, "polygon": [list(lat_lon(e, n)) for e, n in corners]}],
        "circles": [{"inclusion": False, "version": 1,
                     "circle": {"center": list(lat_lon(5, 5)), "radius": 4.0}}]}}
    (tmp_path / "hangar.plan").write_text(json.dumps(plan))
    config = config_from_dict({"site": {**SITE, "zones_files": ["hangar.plan"]}}, tmp_path)
    kinds = {z.name: z.kind for z in site_zones(config)}
    assert kinds == {"hangar polygon 1": "keep-in", "hangar circle 1": "restricted"}


def test_qgc_wpl_fence_file_through_pymavlinks_loader(tmp_path):
    corners = [(-40, -30), (40, -30), (40, 30), (-40, 30)]
    lines = ["QGC WPL 110"]
    home = lat_lon(0, 0)
    lines.append(f"0\t0\t0\t5000\t0\t0\t0\t0\t{home[0]:.8f}\t{home[1]:.8f}\t0\t1")
    for k, (e, n) in enumerate(corners, start=1):
        la, lo = lat_lon(e, n)
        lines.append(f"{k}\t0\t0\t5001\t4\t0\t0\t0\t{la:.8f}\t{lo:.8f}\t0\t1")
    la, lo = lat_lon(10, 0)
    lines.append(f"5\t0\t0\t5004\t3.0\t0\t0\t0\t{la:.8f}\t{lo:.8f}\t0\t1")
    (tmp_path / "fence.txt").write_text("\n".join(lines) + "\n")
    config = config_from_dict({"site": {**SITE, "zones_files": ["fence.txt"]}}, tmp_path)
    zones = {z.name: z for z in site_zones(config)}
    assert set(zones) == {"fence polygon 1", "fence circle 1"}
    assert zones["fence polygon 1"].kind == "keep-in"
    assert zones["fence circle 1"].kind == "restricted"
    assert math.isclose(zones["fence circle 1"].shape.radius_m, 3.0)


@pytest.mark.parametrize("name,content,needle", [
    ("missing.geojson", None, "missing.geojson: cannot read"),
    ("broken.geojson", "{not json", "broken.geojson: not JSON"),
    ("line.geojson", json.dumps(geojson([{"type": "Feature", "properties": {"name": "taxiway"},
                                          "geometry": {"type": "LineString",
                                                       "coordinates": [[149.1, -35.3],
                                                                       [149.2, -35.3]]}}])),
     "line.geojson: feature 0 ('taxiway'): LineString is not a supported zone geometry"),
    ("wgs.geojson", json.dumps(geojson([{"type": "Feature", "properties": {"name": "z"},
                                         "geometry": {"type": "Polygon", "coordinates": [
                                             ring_lon_lat([(0, 0), (5, 0), (5, 5)])],
                                             "layer": {"lower": 0, "upper": 5,
                                                       "lowerReference": "WGS84",
                                                       "upperReference": "WGS84"}}}])),
     "wgs.geojson: feature 0 ('z'): lowerReference = 'WGS84'"),
])
def test_a_bad_zone_file_is_refused_naming_the_file_and_the_feature(tmp_path, name, content,
                                                                    needle):
    if content is not None:
        (tmp_path / name).write_text(content)
    with pytest.raises(ConfigError) as err:
        config_from_dict({"site": {**SITE, "zones_files": [name]}}, tmp_path)
    assert any(needle in p for p in err.value.problems), err.value.problems


def test_check_config_exits_2_on_an_unsupported_geometry(tmp_path):
    (tmp_path / "line.geojson").write_text(json.dumps(geojson([
        {"type": "Feature", "properties": {"name": "taxiway"},
         "geometry": {"type": "LineString", "coordinates": [[149.1, -35.3], [149.2, -35.3]]}}])))
    (tmp_path / "site.toml").write_text('[site]\nzones_files = ["line.geojson"]\n')
    proc = subprocess.run([sys.executable, "-m", "daemon.cli", "check-config",
                           str(tmp_path / "site.toml")], capture_output=True, text=True,
                          cwd=ROOT)
    assert proc.returncode == 2
    assert "line.geojson: feature 0 ('taxiway'): LineString" in proc.stderr + proc.stdout
