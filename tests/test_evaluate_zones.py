"""`uav-stca evaluate --config SITE.toml` judges each drone against each site zone on the
recorded SITL head-on flight: a pillar across the drones' route is entered and warned
before; a mast well off the route is quiet; a folder may hold one drone's tlog."""

import json
import shutil
import subprocess
import sys
from pathlib import Path
from xml.etree import ElementTree

ROOT = Path(__file__).resolve().parent.parent
HEAD_ON = ROOT / "sitl_scenarios" / "recorded" / "a_head_on_same_alt"
SITE = ROOT / "tests" / "data" / "head_on_zones.toml"  # a pillar on the route, a mast off it


def evaluate(folder: Path, site: Path, *extra):
    proc = subprocess.run([sys.executable, "-m", "daemon.cli", "evaluate", "--json",
                           "--config", str(site), str(folder), *extra],
                          capture_output=True, text=True, cwd=ROOT, timeout=300)
    rows = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    return proc, rows


def test_each_drone_is_judged_against_each_zone(tmp_path):
    site = SITE
    junit = tmp_path / "junit.xml"
    proc, rows = evaluate(HEAD_ON, site, "--junit", str(junit))
    assert proc.returncode in (0, 1), proc.stderr[-2000:]
    zones = {(r["drones"][0], r["zone"]): r for r in rows if "zone" in r}
    assert set(zones) == {(d, z) for d in ("drone1", "drone2") for z in ("pillar", "mast")}
    for drone in ("drone1", "drone2"):
        pillar, mast = zones[(drone, "pillar")], zones[(drone, "mast")]
        assert pillar["verdict"] in ("hit", "late"), pillar
        assert pillar["flown_min_clearance_m"] < 0 and pillar["first_entry_unix_s"] is not None
        assert pillar["warning_lead_s"] is not None and pillar["warning_lead_s"] > 0
        assert mast["verdict"] == "quiet" and mast["flown_min_clearance_m"] > 20
    summary = rows[-1]
    assert summary["event"] == "summary" and summary["pairs"] == 1
    assert summary["drone_zone_pairs"] == 4
    cases = ElementTree.parse(junit).getroot().findall("testcase")
    assert {c.get("name") for c in cases} >= {"drone1 / zone pillar", "drone2 / zone mast"}


def test_a_folder_with_one_drones_tlog_is_judged_against_the_zones(tmp_path):
    site = SITE
    alone = tmp_path / "drone1_alone"
    alone.mkdir()
    shutil.copy(HEAD_ON / "drone1.tlog", alone / "drone1.tlog")
    proc, rows = evaluate(alone, site)
    assert proc.returncode in (0, 1), proc.stderr[-2000:]
    assert [(r["drones"], r["zone"]) for r in rows if "zone" in r] == [
        (["drone1"], "pillar"), (["drone1"], "mast")]
    # Without zones, one tlog is still no encounter.
    plain = tmp_path / "plain.toml"
    plain.write_text("")
    proc, _ = evaluate(alone, plain)
    assert proc.returncode == 2 and "at least two" in proc.stderr


RECORDED = ROOT / "sitl_scenarios" / "recorded"


def _zone_rows(folder: Path, *extra):
    proc = subprocess.run([sys.executable, "-m", "daemon.cli", "evaluate", "--json",
                           str(folder), *extra],
                          capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert proc.returncode in (0, 1), proc.stderr[-2000:]
    return proc, {r["zone"]: r for r in map(json.loads, proc.stdout.splitlines())
                  if "zone" in r}


def test_a_folder_carrying_its_own_site_is_judged_against_its_zones_without_config():
    """The zones_crossing recording (one drone, real SITL) with its site.toml: the paint
    bay entered twice and warned before each entry, the fuselage passed 13 m clear and
    quiet, the descent below the safe height away from home warned (within the lead its
    expected.toml states), the landing at home not counted as sinking."""
    proc, zones = _zone_rows(RECORDED / "zones_crossing")
    assert proc.returncode == 0, proc.stdout[-2000:]
    assert zones["paint bay"]["verdict"] == "hit" and zones["paint bay"]["entries"] == 2
    assert zones["fuselage"]["verdict"] == "quiet"
    assert zones["fuselage"]["flown_min_clearance_m"] > 12
    low = zones["safe height"]
    assert low["verdict"] == "hit" and low["entries"] == 1 and low["warnings"] == 1


def test_a_landing_its_operator_commanded_away_from_home_is_not_sinking_in_the_truth():
    """zones_stop_short: the drone stops 4.6 m short of the fuselage by its mission, then
    its operator lands it there (LAND). The daemon is quiet, and the truth does not count
    the LAND descent below the safe height as an entry (it did: 'missed')."""
    proc, zones = _zone_rows(RECORDED / "zones_stop_short")
    assert zones["safe height"]["verdict"] == "quiet" and zones["safe height"]["entries"] == 0
    assert zones["fuselage"]["verdict"] == "quiet"
    assert 3.0 < zones["fuselage"]["flown_min_clearance_m"] < 6.0


def test_stopping_short_of_the_fuselage_by_plan_is_quiet_where_constant_velocity_warns():
    _, cv = _zone_rows(RECORDED / "zones_stop_short", "--config",
                       str(ROOT / "tests" / "data" / "constant_velocity.toml"))
    assert cv["fuselage"]["verdict"] in ("nuisance", "near"), cv["fuselage"]
    assert cv["fuselage"]["warnings"] >= 1


def test_a_bad_site_file_in_a_folder_exits_2_naming_it(tmp_path):
    folder = tmp_path / "enc"
    folder.mkdir()
    shutil.copy(RECORDED / "zones_crossing" / "drone1.tlog", folder)
    (folder / "site.toml").write_text('[[zones]]\nname = "x"\nkind = "obstacle"\n'
                                      'shape = "cylinder"\ncenter_m = [0, 0]\nradius_m = -1\n'
                                      'lower_m = 0\nupper_m = 5\n')
    proc = subprocess.run([sys.executable, "-m", "daemon.cli", "evaluate", str(folder)],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 2
    assert "site.toml" in proc.stderr and "radius_m" in proc.stderr


PX4_AUTO_LAND = (6 << 24) | (4 << 16)  # PX4's custom_mode: main mode AUTO, sub mode LAND
PX4_AUTO_LOITER = (3 << 24) | (4 << 16)


def _fly_out_and_land(t):
    """On the ground at home until 5 s, up to 6 m by 10 s, 30 m east by 20 s, hovering,
    then down at 1 m/s from 22 s to the ground there (ENU m, m/s)."""
    if t < 5:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    if t < 10:
        return (0.0, 0.0, 1.2 * (t - 5)), (0.0, 0.0, 1.2)
    if t < 20:
        return (3.0 * (t - 10), 0.0, 6.0), (3.0, 0.0, 0.0)
    if t < 22:
        return (30.0, 0.0, 6.0), (0.0, 0.0, 0.0)
    if t < 28:
        return (30.0, 0.0, 6.0 - (t - 22)), (0.0, 0.0, -1.0)
    return (30.0, 0.0, 0.0), (0.0, 0.0, 0.0)


def _px4_safe_height_row(folder, flight, duration_s: float, modes) -> dict:
    """evaluate's safe-height row of one PX4 copter flying flight (t -> position, velocity)
    in AUTO.LOITER with its mode changes (from s, custom_mode), a 3 m safe height."""
    from tests import others_tlogs as others
    from tests.mavlink_fixtures import ORIGIN

    folder.mkdir()
    v = others.Vehicle(flight, duration_s=duration_s, autopilot=12, mode=PX4_AUTO_LOITER,
                       modes=modes)
    others.write(folder / "drone1.tlog", [v], 1_797_000_000.0)
    (folder / "site.toml").write_text(
        f"[site]\norigin_lat_deg = {ORIGIN[0]}\norigin_lon_deg = {ORIGIN[1]}\n"
        f"origin_alt_m = {ORIGIN[2]}\nmin_height_m = 3.0\n")
    return _zone_rows(folder)[1]["safe height"]


def test_a_px4_landing_away_from_home_is_judged_as_the_scan_judges_it(tmp_path):
    """A PX4 copter lands 30 m from home in its Land mode: the scan takes that for a
    landing (no safe-height alert), and the truth must too. It took only ArduPilot's LAND
    for one, so evaluate called the quiet daemon 'missed'."""
    low = _px4_safe_height_row(tmp_path / "px4_lands_out", _fly_out_and_land, 35.0,
                               ((21.0, PX4_AUTO_LAND),))
    assert low["warnings"] == 0, low  # the scan: a landing
    assert low["verdict"] == "quiet" and low["entries"] == 0, low


def _land_out_then_drift(t):
    """_fly_out_and_land, and on the ground there from 28 s, its altitude estimate rising
    1.2 m over 6 s after it disarms at 30 s (PX4 SITL's, flown followed on 2026-12-25)."""
    if t < 30:
        return _fly_out_and_land(t)
    rise = min(t - 30.0, 6.0) * 0.2
    return (30.0, 0.0, rise), (0.0, 0.0, 0.2 if t < 36 else 0.0)


def test_a_drone_landed_away_from_home_is_not_sinking_where_it_landed(tmp_path):
    """A PX4 copter lands 30 m from home in Land, disarms (back to Loiter) and sits there
    while its altitude estimate drifts 1.2 m up: still landed where it was seen on the
    ground, not sinking below the safe height, in the scan and in the truth. Both called
    it sinking (the scan warned LOW on the ground, evaluate: missed)."""
    low = _px4_safe_height_row(tmp_path / "px4_lands_out_drifts", _land_out_then_drift, 45.0,
                               ((21.0, PX4_AUTO_LAND), (30.0, PX4_AUTO_LOITER)))
    assert low["warnings"] == 0 and low["verdict"] == "quiet" and low["entries"] == 0, low
