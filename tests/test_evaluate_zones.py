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
