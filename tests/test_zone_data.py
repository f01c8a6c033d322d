"""Zone data as authorities publish it and the fence files people keep (daemon.site.files):
ED-318 and ED-269 as authorities lay them out, holes, layered collections, repeated names,
time applicability, a national dataset pruned to the site, the old MAVProxy point list, KML;
a bad feature skipped with one line, and check-config saying what a file gave."""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from alerts.engine import AlertEvent, ZoneDetails
from alerts.operator import OperatorNotifier
from daemon.config import ConfigError, OutputConfig, config_from_dict, load_config
from daemon.offline.replay import DroneLog, replay
from daemon.site.zones import site_zones, zone_labels
from tests import others_tlogs as others
from tests import published_zones as pub

ROOT = Path(__file__).resolve().parent.parent
SITE = {"origin_lat_deg": pub.BERN[0], "origin_lon_deg": pub.BERN[1],
        "origin_alt_m": pub.BERN[2]}
T0 = 1_797_000_000.0  # 2026-12-11 14:40 UTC, a Friday


def site_with(tmp_path, docs, **site):
    """A site configuration (origin at BERN) with these zone files ({name: doc})."""
    for name, doc in docs.items():
        path = tmp_path / name
        path.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    toml = tmp_path / "site.toml"
    extra = "".join(f"{k} = {json.dumps(v)}\n" for k, v in site.items())
    toml.write_text("[site]\n" + "".join(f"{k} = {v}\n" for k, v in SITE.items()) + extra
                    + f"zones_files = {json.dumps(list(docs))}\n")
    return toml


def zones_of(toml):
    return {z.name: z for z in site_zones(load_config(toml))}


def check_config(*argv):
    proc = subprocess.run([sys.executable, "-m", "daemon.cli", "check-config", *map(str, argv)],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    return proc.returncode, proc.stdout, proc.stderr


def test_ed318_as_an_authority_publishes_it(tmp_path):
    """Names as lists of {text, lang} came out as a Python repr; 99999 m (no upper limit)
    was out of range, reported twice; the type was ignored: a zone restricting nothing
    warned."""
    doc = pub.collection([
        pub.ed318_zone("LSZB001", "LSZB Bern-Belp", pub.polygon(pub.square(0, 0, 300))),
        pub.ed318_zone("LSZB002", "Bern CTR", pub.polygon(pub.square(800, 0, 200)),
                       "REQ_AUTHORIZATION"),
        pub.ed318_zone("LSZB003", "Aare", pub.polygon(pub.square(-800, 0, 200)),
                       "NO_RESTRICTION"),
        pub.ed318_zone("LSZB004", "Gurten", pub.polygon(pub.square(0, 900, 200)),
                       "CONDITIONAL")])
    toml = site_with(tmp_path, {"ch.json": doc}, authorised_zones=["LSZB004"])
    config = load_config(toml)
    kinds = {z.name: z.kind for z in config.file_zones}
    assert kinds == {"LSZB Bern-Belp": "restricted", "Bern CTR": "restricted",
                     "Aare": "info", "Gurten": "info"}
    bern = next(z for z in site_zones(config) if z.name == "LSZB Bern-Belp")
    assert bern.shape.upper_m == 10000.0 and bern.identifier == "LSZB001"
    assert {z.name for z in site_zones(config)} == {"LSZB Bern-Belp", "Bern CTR"}


def test_ed269_as_an_authority_publishes_it(tmp_path):
    """ED-269 (UASZoneList, limits as strings, a null upper limit) was not read at all."""
    doc = pub.ed269_list([
        pub.ed269_zone("LSXX", "LSXX City Sample", pub.square(0, 0, 150)),
        pub.ed269_zone("LSYY", "Prohibited", pub.square(600, 0, 100), "PROHIBITED",
                       lower="0", upper="120"),
        pub.ed269_zone("LSZZ", "Free", pub.square(-600, 0, 100), "NO_RESTRICTION")])
    toml = site_with(tmp_path, {"ch269.json": doc})
    zones = zones_of(toml)
    assert set(zones) == {"LSXX City Sample", "Prohibited"}
    assert zones["LSXX City Sample"].kind == "restricted"  # REQ_AUTHORISATION, not authorised
    assert zones["LSXX City Sample"].shape.upper_m == 10000.0
    assert zones["Prohibited"].shape.upper_m == 120.0


def test_a_holed_polygon_is_not_restricted_in_its_hole(tmp_path):
    """36 polygons of the Swiss set have holes (a canton with its airport cut out): the whole
    file was refused at the first. A drone flown in the hole raises nothing; into the ring,
    a warning."""
    doc = pub.collection([pub.ed318_zone("CH-1", "Canton", pub.polygon(
        pub.square(0, 0, 400), [pub.square(0, 0, 150)]))])
    toml = site_with(tmp_path, {"canton.json": doc})
    config = load_config(toml)
    (canton,) = site_zones(config)
    assert len(canton.shape.holes_m) == 1

    def flown(start, vel, name):
        v = others.Vehicle(others.line(start, vel), duration_s=24, origin=pub.BERN)
        path = others.write(tmp_path / f"{name}.tlog", [v], T0)
        events = []
        replay([DroneLog(name, str(path))], config,
               on_event=lambda e: events.append(e))
        return [e for e in events if e.event == "alert" and e.zone == "Canton"]

    assert flown((-120, 0, 30), (4, 0, 0), "inhole") == []  # 24 s within the hole
    into_ring = flown((-120, 0, 30), (0, 12, 0), "out")  # north, out of it into the ring
    assert any(e.level == "warning" for e in into_ring)


def test_a_geometry_collection_is_one_zone_in_layers(tmp_path):
    """The EUROCAE example collection (one zone in two layers) was refused, and the plain
    circle in the same file lost with it."""
    layered = {"type": "GeometryCollection", "geometries": [
        pub.polygon(pub.square(0, 0, 300), lower=50, upper=150),
        pub.polygon(pub.square(0, 0, 100), lower=0, upper=50)]}
    doc = pub.collection([pub.ed318_zone("NFZ6547", "LFPG-2", layered, "REQ_AUTHORIZATION"),
                          pub.ed318_zone("ABC1234", "Fictitious circle",
                                         pub.circle(1000, 0, 350, lower=50, upper=150))])
    zones = zones_of(site_with(tmp_path, {"ed318.json": doc}))
    assert set(zones) == {"LFPG-2", "LFPG-2 2", "Fictitious circle"}
    assert (zones["LFPG-2"].shape.lower_m, zones["LFPG-2"].shape.upper_m) == (50, 150)
    assert (zones["LFPG-2 2"].shape.lower_m, zones["LFPG-2 2"].shape.upper_m) == (0, 50)
    assert zones["Fictitious circle"].shape.radius_m == 350


def test_repeated_names_are_parts_of_one_zone_to_the_operator(tmp_path):
    """Authorities repeat a name over the parts of one area: 101 duplicate-name errors. The
    parts are told apart by identifier in events; the operator hears one ZONE alert."""
    doc = pub.collection([pub.ed318_zone("CTR-1", "Bern CTR", pub.polygon(pub.square(0, 0, 100))),
                          pub.ed318_zone("CTR-2", "Bern CTR",
                                         pub.polygon(pub.square(250, 0, 100)))])
    zones = site_zones(load_config(site_with(tmp_path, {"ctr.json": doc})))
    assert [z.name for z in zones] == ["Bern CTR [CTR-1]", "Bern CTR [CTR-2]"]
    assert {z.shown_as for z in zones} == {"Bern CTR"}
    notifier = OperatorNotifier(OutputConfig(max_per_s=50), ["a"], None, zone_labels(zones))

    def event(kind, zone, level="warning"):
        details = ZoneDetails(zone, "restricted", 4.0, 30.0)
        return AlertEvent(kind, T0, ("a",), level, "raised" if kind == "alert" else None,
                          "resolved" if kind == "clear" else None, details, zone, "restricted")

    first = notifier.notices(T0, (event("alert", "Bern CTR [CTR-1]"),), {})
    second = notifier.notices(T0 + 1, (event("alert", "Bern CTR [CTR-2]"),), {})
    one_clear = notifier.notices(T0 + 2, (event("clear", "Bern CTR [CTR-1]"),), {})
    last_clear = notifier.notices(T0 + 3, (event("clear", "Bern CTR [CTR-2]"),), {})
    assert [n.text for n in first] == ["ZONE Bern CTR 4s"]
    assert second == [] and one_clear == []
    assert [n.text for n in last_clear] == ["CLEAR Bern CTR"]


def test_a_long_name_reads_as_its_identifier_in_statustext():
    from daemon.model.zones import Floor
    from daemon.site.zones import SiteZone

    long = SiteZone("Kontrollzone Flughafen Bern-Belp Teil Nord", "restricted", Floor(0), 0,
                    10, 20, identifier="LSZB-N")
    short = SiteZone("Aare", "restricted", Floor(0), 0, 10, 20, identifier="CH-AARE")
    assert zone_labels((long, short)) == {long.name: "LSZB-N", "Aare": "Aare"}


def test_a_bad_feature_is_skipped_with_one_line_and_check_config_says_what_a_file_gave(
        tmp_path):
    """One bad feature refused the whole file, and only the first problem was named."""
    doc = pub.collection([
        pub.ed318_zone("OK-1", "Good", pub.polygon(pub.square(0, 0, 100))),
        pub.ed318_zone("BAD-1", "Line", {"type": "LineString", "coordinates": [
            pub.lon_lat(0, 0), pub.lon_lat(50, 0)]}),
        pub.ed318_zone("BAD-2", "Bowtie", pub.polygon([(0, 0), (100, 100), (100, 0),
                                                       (0, 100)])),
        pub.ed318_zone("FAR-1", "Zurich", pub.polygon(pub.square(90_000, 60_000, 500)))])
    toml = site_with(tmp_path, {"mixed.json": doc})
    code, out, err = check_config(toml)
    assert code == 0, err
    assert "mixed.json (ED-318): 4 features: 1 zones loaded (1 restricted), 2 skipped, 1 " \
        "beyond [site] zone_radius_m 5000 m of the origin" in out
    skipped = [line for line in out.splitlines() if line.startswith("  skipped:")]
    assert len(skipped) == 2
    assert "feature 1 ('Line', identifier 'BAD-1'): LineString is not a supported" in skipped[0]
    assert "'Bowtie' vertices_deg: the polygon is not simple" in skipped[1]
    code, _, err = check_config(toml, "--strict")
    assert code == 2 and "2 features of zone files skipped" in err
    code, out, _ = check_config(toml, "--list")
    assert "Good" in out and "OK-1" in out and "restricted" in out


def test_a_file_that_yields_nothing_usable_is_refused(tmp_path):
    doc = pub.collection([pub.ed318_zone("BAD-1", "Line", {"type": "LineString",
                                                           "coordinates": [[7.4, 46.9]]})])
    with pytest.raises(ConfigError) as err:
        load_config(site_with(tmp_path, {"bad.json": doc}))
    assert any("bad.json: nothing usable" in p for p in err.value.problems)


def test_a_zone_named_alike_in_two_files_is_named_with_its_file(tmp_path):
    a = pub.collection([pub.ed318_zone("A-1", "Hangar", pub.polygon(pub.square(0, 0, 50)))])
    b = pub.collection([pub.ed318_zone("B-1", "Hangar", pub.polygon(pub.square(200, 0, 50)))])
    names = set(zones_of(site_with(tmp_path, {"a.json": a, "b.json": b})))
    assert names == {"Hangar (a.json)", "Hangar (b.json)"}


def test_time_applicability_is_honoured_on_the_tlogs_clock(tmp_path):
    """Time-limited zones were always active. Flown at 14:40 UTC on a Friday: a zone that
    applies on weekdays 08:00-12:00 UTC raises nothing and says it does not apply; one that
    applies on Fridays from 14:00 warns."""
    periods_morning = [{"startDateTime": "2026-01-01T00:00:00Z",
                        "endDateTime": "2027-01-01T00:00:00Z",
                        "schedule": [{"day": ["MON", "TUE", "WED", "THU", "FRI"],
                                      "startTime": "08:00:00Z", "endTime": "12:00:00Z"}]}]
    periods_friday = [{"schedule": [{"day": ["FRI"], "startTime": "15:00:00+01:00",
                                     "endTime": "18:00:00+01:00"}]}]
    doc = pub.collection([
        pub.ed318_zone("M-1", "Morning", pub.polygon(pub.square(60, 0, 20)),
                       periods=periods_morning),
        pub.ed318_zone("F-1", "Friday", pub.polygon(pub.square(60, 60, 20)),
                       periods=periods_friday)])
    config = load_config(site_with(tmp_path, {"timed.json": doc}))
    a = others.Vehicle(others.line((0, 0, 20), (5, 0, 0)), duration_s=20, origin=pub.BERN)
    b = others.Vehicle(others.line((0, 60, 20), (5, 0, 0)), sysid=2, duration_s=20,
                       origin=pub.BERN)
    path = others.write(tmp_path / "pair.tlog", [a, b], T0)
    events = []
    replay([DroneLog("pair", str(path))], config, on_event=events.append)
    zone_alerts = {e.zone for e in events if e.event == "alert"}
    assert zone_alerts == {"Friday"}
    assert [(e.event, e.zone) for e in events if e.event.startswith("zone_")] == [
        ("zone_inactive", "Morning")]


def test_zones_in_degrees_wait_for_the_origin_and_are_placed_when_it_comes(tmp_path):
    doc = pub.collection([pub.ed318_zone("X-1", "Mast", pub.circle(60, 0, 10, upper=100))])
    (tmp_path / "mast.json").write_text(json.dumps(doc))
    config = config_from_dict({"site": {"zones_files": ["mast.json"]}}, tmp_path)
    assert site_zones(config) == ()  # no origin yet: nothing placed
    v = others.Vehicle(others.line((0, 0, 20), (5, 0, 0)), duration_s=20, origin=pub.BERN)
    path = others.write(tmp_path / "a.tlog", [v], T0)
    events = []
    replay([DroneLog("a", str(path))], config, on_event=events.append)
    assert any(e.event == "alert" and e.zone == "Mast" for e in events)


def test_a_national_dataset_loads_what_is_near_the_site(tmp_path):
    doc = pub.national(3000)
    toml = site_with(tmp_path, {"national.json": doc})
    config = load_config(toml)
    (read,) = config.zone_files
    assert read.features == 3000 and read.beyond >= 2900
    assert 35 <= len(read.zones) <= 45 and not read.skipped


def test_the_old_mavproxy_point_list_is_read_in_degrees(tmp_path):
    """MAVProxy's `fence save` writes "lat<TAB>lon" lines: the return point, the vertices,
    the first vertex again. Both real ones were refused as 1e-7 degrees."""
    corners = [pub.lon_lat(e, n) for e, n in pub.square(0, 0, 80)]
    lines = [f"{pub.BERN[0]:f}\t{pub.BERN[1]:f}"] + [f"{lat:f}\t{lon:f}" for lon, lat in
                                                      corners + corners[:1]]
    (tmp_path / "fence.txt").write_text("\n".join(lines) + "\n")
    (zone,) = site_zones(config_from_dict({"site": {**SITE, "zones_files": ["fence.txt"]}},
                                          tmp_path))
    assert zone.name == "fence polygon 1" and zone.kind == "keep-in"
    assert max(abs(c) for v in zone.shape.vertices_m for c in v) == pytest.approx(80, abs=0.5)


KML = """<?xml version="1.0" encoding="UTF-8"?>
<kml xmlns="http://www.opengis.net/kml/2.2">
<Document><name>site</name>
<Placemark><name>Paint shop</name>
<Polygon><extrude>1</extrude><altitudeMode>relativeToGround</altitudeMode>
<outerBoundaryIs><LinearRing><coordinates>{outer}</coordinates></LinearRing></outerBoundaryIs>
<innerBoundaryIs><LinearRing><coordinates>{inner}</coordinates></LinearRing></innerBoundaryIs>
</Polygon></Placemark>
<Placemark><name>Apron</name>
<Polygon><outerBoundaryIs><LinearRing><coordinates>{apron}</coordinates></LinearRing>
</outerBoundaryIs></Polygon></Placemark>
<Placemark><name>Tower</name>
<Polygon><altitudeMode>absolute</altitudeMode><outerBoundaryIs><LinearRing>
<coordinates>{tower}</coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark>
</Document></kml>
"""


def test_kml_polygons_with_their_altitude_modes(tmp_path):
    def coords(points_m, alt):
        return " ".join(f"{lon},{lat},{alt}" for lon, lat in pub.ring(points_m))

    text = KML.format(outer=coords(pub.square(0, 0, 50), 25),
                      inner=coords(pub.square(0, 0, 10), 25),
                      apron=coords(pub.square(200, 0, 50), 0),
                      tower=coords(pub.square(-200, 0, 10), pub.BERN[2] + 40))
    zones = zones_of(site_with(tmp_path, {"site.kml": text}))
    assert zones["Paint shop"].shape.upper_m == pytest.approx(25)
    assert len(zones["Paint shop"].shape.holes_m) == 1
    assert zones["Apron"].shape.upper_m == 10000.0  # clampToGround: every height
    assert zones["Tower"].shape.upper_m == pytest.approx(40)  # absolute, above the origin


def test_each_problem_is_reported_once(tmp_path):
    doc = pub.collection([pub.ed318_zone("BAD-1", "Inverted", pub.polygon(
        pub.square(0, 0, 50), lower=100, upper=50)), pub.ed318_zone("OK", "Fine", pub.polygon(
            pub.square(300, 0, 50)))])
    code, out, _ = check_config(site_with(tmp_path, {"x.json": doc}))
    assert code == 0 and out.count("Inverted") == 1


def test_periods_read_and_asked():
    from daemon.site import applicability as ap

    periods = ap.from_ed318([{"startDateTime": "2026-12-01T00:00:00+01:00",
                              "schedule": [{"day": ["SAT", "SUN"], "startTime": "22:00Z",
                                            "endTime": "02:00Z"}]}])
    saturday_23h = 1_797_116_400.0  # 2026-12-12 (Saturday) 23:00 UTC
    assert ap.applies(periods, saturday_23h)
    assert ap.applies(periods, saturday_23h + 2 * 3600)  # Sunday 01:00, past midnight
    assert not ap.applies(periods, saturday_23h - 10 * 3600)  # Saturday 13:00
    assert not ap.applies(periods, 1_764_547_200.0)  # 2025-12-01: before it starts
    assert ap.from_ed269([{"permanent": "YES"}]) is None and ap.applies(None, 0.0)
    with pytest.raises(ap.BadPeriod, match="startTime = '25h'"):
        ap.from_ed318([{"schedule": [{"day": ["ANY"], "startTime": "25h"}]}])
    assert math.isclose(ap._time_of_day("08:30:00.00Z", "t")[0], 8.5 * 3600)


def test_a_file_zone_named_as_a_site_zone_is_named_with_its_file(tmp_path):
    a = pub.collection([pub.ed318_zone("A-1", "Hangar", pub.polygon(pub.square(0, 0, 50)))])
    (tmp_path / "a.json").write_text(json.dumps(a))
    config = config_from_dict({"site": {**SITE, "zones_files": ["a.json"]}, "zones": [
        {"name": "Hangar", "kind": "keep-in", "shape": "box", "center_m": [0, 0, 5],
         "size_m": [80, 60, 10]}]}, tmp_path)
    assert [z.name for z in config.all_zones] == ["Hangar", "Hangar (a.json)"]


def test_a_mission_planner_wpl_fence_with_crlf_line_ends(tmp_path):
    """Mission Planner writes QGC WPL 110 with CRLF line ends, fence items 5001-5004 mixed."""
    corners = [pub.lon_lat(e, n) for e, n in pub.square(0, 0, 60)]
    lines = ["QGC WPL 110", f"0\t1\t0\t16\t0\t0\t0\t0\t{pub.BERN[0]:.8f}\t{pub.BERN[1]:.8f}\t"
             f"{pub.BERN[2]:.6f}\t1"]
    for k, (lon, lat) in enumerate(corners, start=1):
        lines.append(f"{k}\t0\t0\t5002\t4.000000\t0\t0\t0\t{lat:.8f}\t{lon:.8f}\t0.000000\t1")
    lon, lat = pub.lon_lat(100, 0)
    lines.append(f"5\t0\t0\t5003\t30.000000\t0\t0\t0\t{lat:.8f}\t{lon:.8f}\t0.000000\t1")
    (tmp_path / "mp.waypoints").write_bytes(("\r\n".join(lines) + "\r\n").encode())
    zones = {z.name: z for z in site_zones(config_from_dict(
        {"site": {**SITE, "zones_files": ["mp.waypoints"]}}, tmp_path))}
    assert zones["mp polygon 1"].kind == "restricted" and zones["mp circle 1"].kind == "keep-in"
    assert zones["mp circle 1"].shape.radius_m == 30.0


def test_a_zone_warning_dropped_to_a_caution_is_cleared_once():
    """uav-stca demo: the operator got CLEAR aircraft when the warning dropped to a caution
    (a downgrade has no details: it was worded as a clear), and again when it cleared."""
    notifier = OperatorNotifier(OutputConfig(max_per_s=50), ["drone1"])
    details = ZoneDetails("aircraft", "obstacle", 1.0, 5.0)
    texts = []
    for t, kind, level, change, d in ((0, "alert", "caution", "raised", details),
                                      (3, "alert", "warning", "escalated", details),
                                      (6, "alert", "caution", "downgraded", None),
                                      (7, "clear", "caution", None, None)):
        ev = AlertEvent(kind, T0 + t, ("drone1",), level, change,
                        "resolved" if kind == "clear" else None, d, "aircraft", "obstacle")
        texts += [n.text for n in notifier.notices(T0 + t, (ev,), {})]
    assert [x for x in texts if x.startswith("CLEAR")] == ["CLEAR aircraft"]
    assert texts[-1] == "CLEAR aircraft" and len(texts) == 3
