"""Replay's deferred scans (daemon.offline.batches.DeferredScans): scans begun as the tlog
is read and finished in batches, their pairs predicted in one call, must give every scan
exactly what scanning it at its time gives, alerts, tracks, events and all."""

from __future__ import annotations

import dataclasses
import math

import pytest

from daemon.config import config_from_dict
from daemon.mav.decode import decode
from daemon.offline.batches import DeferredScans
from daemon.scan import ScanLoop
from daemon.tracking.observations import PlanReport
from tests.mavlink_fixtures import ORIGIN, gpi, heartbeat_mode, position_target

HOVER_S, END_S, T0_S = 5.0, 40.0, 0.25


def _flight(centre_east_m: float, turn: int):
    """(time s, observation) of a drone hovering at (centre, -10 m) for HOVER_S, then
    circling the centre at 10 m and 3 m/s (turn +1: counterclockwise), GUIDED, its
    target 30° ahead on the circle."""
    out = []
    for k in range(int(END_S * 10)):
        t = k / 10
        a = -math.pi / 2 + turn * max(t - HOVER_S, 0.0) * 0.3
        speed = 0.0 if t < HOVER_S else 3.0
        east, north = centre_east_m + 10 * math.cos(a), 10 * math.sin(a)
        vel = (-turn * speed * math.sin(a), turn * speed * math.cos(a), 0.0)
        out.append((t, gpi(1000 * t + 1000, east, north, 6.0, vel_enu=vel)))
        if k % 10 == 0:
            out.append((t, heartbeat_mode(4)))
        if k % 2 == 0 and t >= HOVER_S:
            ahead = a + turn * math.radians(30)
            out.append((t, position_target(centre_east_m + 10 * math.cos(ahead),
                                           10 * math.sin(ahead), 6.0)))
    return [(t, decode(msg)) for t, msg in out]


def _messages():
    """Two drones 3 m apart (an alert up while their paths are straight), then circling
    apart both ways and meeting again; a mission read that failed, midway."""
    merged = [(t, "a", obs) for t, obs in _flight(0.0, 1)]
    merged += [(t, "b", obs) for t, obs in _flight(3.0, -1)]
    merged.append((20.0, "a", PlanReport((), (), "timed out")))
    return sorted(merged, key=lambda m: m[0])


def _view(result):
    """What a scan shows, with the pairs' details as numbers (not the objects that
    work out each drone's view of the other on demand)."""
    pairs = [(p.drones, p.level, p.predicted,
              [getattr(p.details, f.name) for f in dataclasses.fields(p.details)
               if f.name != "relative"]) for p in result.pairs]
    return repr((result.time_s, result.tracks, pairs, result.unavailable, result.events,
                 result.zones, result.fences, result.plans))


# A crate by the circles' far side, and the hangar the drones must stay in.
ZONES = [{"name": "crate", "kind": "obstacle", "shape": "box", "center_m": [1.5, 13.0, 6.0],
          "size_m": [3.0, 2.0, 3.0], "margin_m": 0.5},
         {"name": "hangar", "kind": "keep-in", "shape": "box", "center_m": [1.5, 0.0, 7.5],
          "size_m": [30.0, 26.0, 15.0], "margin_m": 0.5}]


def _run(batch: int | None, zones=()):
    config = config_from_dict({"site": {"origin_lat_deg": ORIGIN[0],
                                        "origin_lon_deg": ORIGIN[1],
                                        "origin_alt_m": ORIGIN[2]}, "zones": list(zones)})
    loop = ScanLoop(["a", "b"], config, draw_paths=False)
    results, batched = [], []
    scans = DeferredScans(loop, results.append, batch) if batch else None
    if scans is not None:
        predict = scans.predict

        def counted(begun):
            out = predict(begun)
            batched.extend(p is not None and p.outlooks is not None for p in out)
            return out

        scans.predict = counted
    k = 1
    for t, name, obs in _messages():
        while t >= k * T0_S:
            if scans is None:
                results.append(loop.scan(k * T0_S))
            else:
                scans.scan(k * T0_S)
            k += 1
        (scans or loop).feed(name, obs, t)
    if scans is not None:
        scans.flush()
    return [_view(r) for r in results], batched, loop


@pytest.mark.parametrize("zones", [(), ZONES], ids=["pairs", "pairs and zones"])
def test_deferred_scans_are_the_scans_one_by_one(zones):
    alone, _, loop = _run(None, zones)
    together, batched, deferred_loop = _run(7, zones)
    assert len(together) == len(alone) == loop.scans
    for k, (got, want) in enumerate(zip(together, alone)):
        assert got == want, f"scan {k + 1} differs"
    # The flight is what it means to be: an alert up, scans both batched and not.
    assert loop.alerts >= 2 and deferred_loop.alerts == loop.alerts
    assert any(batched) and not all(batched)
    assert "timed out" in together[-1]
    if zones:  # the zones' scan reads the batch's paths: the crate was alerted
        assert any("zone='crate'" in v and "event='alert'" in v for v in together)


def test_a_loop_that_draws_its_paths_finishes_each_scan_as_it_begins():
    """Drawing paths (a replay shown on the dashboard, paced in real time), the loop
    predicts scan by scan: nothing is gained by holding scans back, and a paced display
    must get each scan at its time, not 256 at once."""
    config = config_from_dict({"site": {"origin_lat_deg": ORIGIN[0],
                                        "origin_lon_deg": ORIGIN[1],
                                        "origin_alt_m": ORIGIN[2]}})
    loop = ScanLoop(["a", "b"], config, draw_paths=True)
    results: list = []
    scans = DeferredScans(loop, results.append)
    for k in range(1, 5):
        scans.scan(k * T0_S)
        assert len(results) == k
