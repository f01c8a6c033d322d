"""The measured closest approach of two recorded drones, and the check of a
scenario's expected outcome against the daemon's events.

Closest approach: the positions of both tlogs (tlog receive times, MSL
altitude, no-fix samples left out) to ENU about the first drone's first fix,
linearly interpolated onto a common 10 ms grid over the overlap; horizontal
and vertical distance at the minimum 3-D distance (as scenario.json does).
Truth is the simulator's own state (SIM_STATE) when both tlogs have it (real
SITL), else the telemetry (GLOBAL_POSITION_INT), and the result says which.
"""

from __future__ import annotations

import numpy as np
import pymap3d

from daemon.offline.player import autopilot_messages

GRID_S = 0.01


def positions(path: str, kind: str = "GLOBAL_POSITION_INT") -> np.ndarray:
    """(t, lat, lon, alt_msl) rows of the link's autopilot, from GLOBAL_POSITION_INT
    or SIM_STATE (the simulator's truth: lat_int/lon_int in 1e-7 deg, alt in m)."""
    rows = []
    for t, msg in autopilot_messages(path):
        if msg.get_type() != kind:
            continue
        if kind == "SIM_STATE":
            if msg.lat_int or msg.lon_int:
                rows.append((t, msg.lat_int / 1e7, msg.lon_int / 1e7, msg.alt))
        elif msg.lat or msg.lon:
            rows.append((t, msg.lat / 1e7, msg.lon / 1e7, msg.alt / 1e3))
    return np.array(rows, dtype=float).reshape(-1, 4)


def closest_approach(path_a: str, path_b: str) -> dict | None:
    """The closest approach from the simulator's truth where both tlogs carry it
    (with the telemetry's beside it), else from the telemetry."""
    telemetry = _closest(positions(path_a), positions(path_b))
    truth = _closest(positions(path_a, "SIM_STATE"), positions(path_b, "SIM_STATE"))
    if truth is None:
        return None if telemetry is None else dict(telemetry, truth="telemetry")
    return dict(truth, truth="sim_state", telemetry=telemetry)


def _closest(a: np.ndarray, b: np.ndarray) -> dict | None:
    if len(a) < 2 or len(b) < 2:
        return None
    start, end = max(a[0, 0], b[0, 0]), min(a[-1, 0], b[-1, 0])
    if end <= start:
        return None
    grid = np.arange(start, end, GRID_S)
    origin = a[0, 1:]
    enu = []
    for rows in (a, b):
        e, n, u = pymap3d.geodetic2enu(rows[:, 1], rows[:, 2], rows[:, 3], *origin)
        enu.append(np.stack([np.interp(grid, rows[:, 0], c) for c in (e, n, u)], axis=1))
    rel = enu[1] - enu[0]
    dist = np.linalg.norm(rel, axis=1)
    k = int(np.argmin(dist))
    return {"time_unix": float(grid[k]), "distance_3d_m": float(dist[k]),
            "horizontal_m": float(np.hypot(rel[k, 0], rel[k, 1])),
            "vertical_m": float(abs(rel[k, 2]))}


def check_outcome(expected, events: list[dict], cpa: dict, pair: tuple[str, str]) -> list[str]:
    """What did not go as the scenario expects (empty: all as expected).

    events: the replay schema's dicts (time_unix_s on the same clock as cpa's).
    """
    problems = []
    inside = (cpa["horizontal_m"] / expected.horizontal_m) ** 2 + \
        (cpa["vertical_m"] / expected.vertical_m) ** 2 <= 1.0
    if expected.conflict is not None and inside != expected.conflict:
        problems.append(f"flown closest approach {cpa['horizontal_m']:.2f} m / "
                        f"{cpa['vertical_m']:.2f} m is {'inside' if inside else 'outside'} the "
                        f"volume; the scenario expects {'a' if expected.conflict else 'no'} "
                        f"conflict")
    warnings = _warnings(events, pair)
    if expected.warning and not warnings:
        problems.append("no warning raised")
    if not expected.warning and warnings:
        problems.append(f"{len(warnings)} warning(s) raised where none is expected")
    if expected.warning and warnings:
        lead = warning_lead_s(events, cpa, pair)
        if lead < expected.min_lead_s:
            problems.append(f"warning only {lead:.1f} s before the closest approach "
                            f"(at least {expected.min_lead_s:g} s expected)")
    return problems


def warning_lead_s(events: list[dict], cpa: dict, pair) -> float | None:
    """Closest-approach time minus the pair's first warning (s), or None."""
    warnings = _warnings(events, pair)
    return cpa["time_unix"] - warnings[0]["time_unix_s"] if warnings else None


def _warnings(events: list[dict], pair) -> list[dict]:
    return [e for e in events if e.get("event") == "alert" and e.get("level") == "warning"
            and tuple(e.get("drones", ())) == tuple(pair)]


# --- a drone against the site's zones ----------------------------------------------------


def zone_outcome(scenario, record_dir, events: list[dict] | None = None
                 ) -> tuple[list[str], list[dict]]:
    """Each drone against each of the scenario's zones, judged as `uav-stca evaluate`
    judges (daemon.offline.evaluate: the flown path, SIM_STATE where recorded, against the
    zone widened by its margin), then against the scenario's [[expected.zones]]; any other
    drone-zone pair must be quiet or warned before its entry. events: the live daemon's
    (None: the recording replayed). Returns (problems, evaluate's JSON rows)."""
    from pathlib import Path

    from daemon.config import config_from_dict
    from daemon.offline.evaluate import Encounter, ZoneResult, evaluate_encounter
    from sitl_scenarios.scenario import daemon_doc

    folder = Path(record_dir)
    tlogs = tuple(folder / f"{d.name}.tlog" for d in scenario.drones)
    results = [r for r in evaluate_encounter(Encounter(folder, tlogs, {}),
                                             config_from_dict(daemon_doc(scenario)),
                                             min_lead_s=0.0, events=events)
               if isinstance(r, ZoneResult)]
    by_key = {(r.zone, r.drones[0]): r for r in results}
    problems = []
    for x in scenario.zone_expected:
        r = by_key[(x.zone, x.drone)]
        what = f"{x.drone} / {x.zone}: {_zone_verdict(r)}"
        if x.resolved:
            if r.entries:
                problems.append(f"{what}; followed, the advice is expected to keep it out")
            elif not r.warnings:
                problems.append(f"{what}; a warning is expected")
        elif x.warning and r.verdict != "hit":
            problems.append(f"{what}; a warning before the entry is expected")
        elif x.warning and r.warning_lead_s < x.min_lead_s:
            problems.append(f"{what}; at least {x.min_lead_s:g} s expected")
        elif not x.warning and r.verdict != "quiet":
            problems.append(f"{what}; no warning is expected")
        if x.max_warnings is not None and r.warnings > x.max_warnings:
            problems.append(f"{x.drone} / {x.zone}: {r.warnings} warnings, at most "
                            f"{x.max_warnings} expected")
    stated = {(x.zone, x.drone) for x in scenario.zone_expected}
    for key, r in by_key.items():
        if key not in stated and r.verdict not in ("hit", "quiet"):
            problems.append(f"{key[1]} / {key[0]}: {_zone_verdict(r)}")
    return problems, [r.to_dict() for r in results]


def _zone_verdict(r) -> str:
    if r.verdict == "hit":
        return f"warned {r.warning_lead_s:.1f} s before the entry"
    if r.verdict in ("late", "missed"):
        return f"{r.verdict} (entered; {r.warnings} warning(s))"
    if r.verdict == "quiet":
        return "quiet" + ("" if r.flown_min_clearance_m is None
                          else f", {r.flown_min_clearance_m:.1f} m clear")
    return (f"{r.warnings} warning(s) ({r.verdict}) though it stayed "
            f"{r.flown_min_clearance_m:.1f} m clear")
