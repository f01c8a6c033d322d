"""A national zone dataset at a site: loading it, and a scan with it, as ratios to baselines
measured in the same run.

    python bench/bench_national.py [--zones 10000] [--drones 10] [--scans 400] [--rounds 3]

The dataset (tests/published_zones.national): an ED-318 FeatureCollection of --zones zones
over 150 km (polygons, some with holes, circles, repeated names, most with no upper limit,
a tenth REQ_AUTHORIZATION, a twentieth NO_RESTRICTION), 100 of them within 4 km of the
site. Loading: the configuration read with it as its one zone file (the features beyond
[site] zone_radius_m dropped before they are checked), against parsing the file's JSON
alone. Scanning: the drones of bench/bench_motion.py (circling one airframe in AUTO, the
default model, t0 = 0.25 s) with the dataset's zones near the site, against the same drones
on bench/bench_zones.py's site of 100 zones within 60 m. Issue 35's targets: 10 000 zones
load in under 2 s, and the scan costs no more than twice the 100-zone site's. Not part of
the test run.
"""

from __future__ import annotations

import argparse
import json
import logging
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_motion import in_rounds, messages_of  # noqa: E402
from bench_zones import SITE, run, site_zones  # noqa: E402

from daemon.config import config_from_dict  # noqa: E402
from tests import published_zones  # noqa: E402
from tests.mavlink_fixtures import ORIGIN  # noqa: E402


def load_s(folder: Path) -> tuple[float, float, int]:
    """(seconds to parse the file's JSON, seconds to load the configuration with it, zones
    loaded)."""
    path = folder / "national.json"
    start = time.perf_counter()
    json.loads(path.read_text())
    parse = time.perf_counter() - start
    start = time.perf_counter()
    config = config_from_dict({"site": {**SITE, "zones_files": [path.name]}}, folder)
    return parse, time.perf_counter() - start, len(config.file_zones)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--zones", type=int, default=10_000)
    parser.add_argument("--drones", type=int, default=10)
    parser.add_argument("--scans", type=int, default=400)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    logging.disable(logging.WARNING)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        doc = published_zones.national(args.zones, near=100, origin=ORIGIN)
        (folder / "national.json").write_text(json.dumps(doc))
        size_mb = (folder / "national.json").stat().st_size / 1e6
        loads = [load_s(folder) for _ in range(args.rounds)]
        config = config_from_dict({"site": {**SITE, "zones_files": ["national.json"]}}, folder)
    national = [_table(z) for z in config.file_zones]
    names, messages = messages_of(args.drones, args.scans)
    cases = {"100 zones within 60 m": site_zones(100, 60.0),
             f"national, {len(national)} zones near the site": national}
    labels = list(cases)
    rounds = in_rounds(labels, lambda c: run(cases[c], names, messages, args.scans),
                       args.rounds)
    parse = statistics.median(p for p, _, _ in loads)
    load = statistics.median(t for _, t, _ in loads)
    print(f"load: {args.zones} zones, {size_mb:.1f} MB, {loads[0][2]} near the site: "
          f"{load:.2f} s (target < 2 s), {load / parse:.2f}x parsing its JSON ({parse:.2f} s); "
          f"median of {args.rounds}\n")
    base = labels[0]
    print("| site | scan (ms) | × 100-zone site (target <= 2) | drone-zone tests per scan |")
    print("|---|---:|---:|---:|")
    for c in labels:
        scan_s = statistics.median(r[c][0] for r in rounds)
        ratio = statistics.median(r[c][0] / r[base][0] for r in rounds)
        tested = statistics.median(r[c][1] for r in rounds)
        print(f"| {c} | {scan_s * 1e3:.2f} | {ratio:.2f} | {tested:.0f} |")


def _table(z) -> dict:
    """A loaded zone as a [[zones]] table (for bench_zones.run)."""
    keys = ("name", "kind", "shape", "center_deg", "radius_m", "lower_m", "upper_m",
            "vertices_deg", "holes_deg", "margin_m")
    out = {}
    for k in keys:
        value = getattr(z, k)
        if value is not None:
            out[k] = [list(v) if isinstance(v, tuple) else v for v in value] \
                if isinstance(value, tuple) else value
    if "holes_deg" in out:
        out["holes_deg"] = [[list(p) for p in ring] for ring in z.holes_deg]
    return out


if __name__ == "__main__":
    main()
