"""Alerting study: thousands of random two-drone encounters through the real
tracker, scan loop and alert engine, varying the look-ahead p, the scan
interval t0, the velocity estimator and the GPS noise, one at a time around
the shipped defaults.

Encounters: two drones at hangar speeds (1-8 m/s), random headings, a planned
closest approach spread around the 5 m / 2 m ellipsoid (0-15 m horizontal,
0-5 m vertical) 25 s in. Half fly at constant velocity; half start from a
hover 8-20 s before the closest approach and accelerate (2-3 m/s^2), as the
SITL head-on did. Truth is the simulated trajectory at 100 Hz (the flown
closest approach, not the planned one). Each drone sends GLOBAL_POSITION_INT at
10 Hz with Gaussian position noise (horizontal and vertical sigma = the noise
setting) and velocity noise (0.1 m/s), delayed 30-80 ms.

Counted per setting:
- missed: truth inside the volume, no warning raised before the closest approach;
- false: a warning where the flown closest approach stays outside the volume;
- lead: closest-approach time minus the warning's (and the caution's), in s.

    python bench/alerting_study.py [--encounters N] [--plot bench/alerting_study.png]

With --guidance N, instead: N encounters of each class of bench/encounters.py with the
default model and guidance on (bench/guidance_study.py): per class, the conflicts advised,
the share resolved if the first warning's advice is followed (and of the resolvable ones:
where any single candidate manoeuvre resolves), reversals, pairs advised the same vertical
sense, and the mean disturbance of the advised manoeuvres:

    python bench/alerting_study.py --guidance 40 [--classes c,d,...]

With --takeoff N, instead: N take-offs under a hangar's ceiling (a keep-in box) per motion
model: GUIDED from the floor at 1-3 m/s (ArduCopter's climb, braking at 1 m/s² to stop)
to a take-off height of 2-6 m, the ceiling 2-10 m above it; the ground station's
MAV_CMD_NAV_TAKEOFF heard in half of them (as a tlog holds it), else the site's own take-off
height known ([site] takeoff_height_m set to it) in half of the rest, else unknown (the
default, 5 m); in one of five the drone climbs on through the ceiling instead. Counted:
ceiling warnings (and cautions) of the take-offs that stop below it, by the ceiling's
clearance; and of the climbs on, missed and the warning's lead before the exit:

    python bench/alerting_study.py --takeoff 200 [--models a,b,...]

With --motion N, instead: N encounters of each manoeuvring class of bench/encounters.py
(circles, turn-ins, accelerations, stops short, climbs past; the drones send their
intent as ArduPilot does) per motion model (--models, default every one of
daemon.model.motions.MOTIONS with the default estimator; "manoeuvre+intent:imm" picks the
estimator, "manoeuvre:reaction_s=2" a [model] key, "manoeuvre+intent:mission" has each
drone's mission read, as `[[drones]] mission = true` does: a drone flying its legs in AUTO
sends the mission and MISSION_CURRENT too; ":px4" has the drones report as PX4 does):

    python bench/alerting_study.py --motion 80 [--models a,b,...] [--classes c,d,...]

Also counted there: warnings lowered and raised again before the closest approach, and of
those the ones lowered while the drones still converged (issue 18's defect; lowering a
warning between two approaches of crossing circles is right).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import multiprocessing
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pymap3d

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import encounters  # noqa: E402

from daemon.config import TrackerConfig, config_from_dict  # noqa: E402
from daemon.mav.decode import decode  # noqa: E402
from daemon.mav.dialect import mavlink  # noqa: E402
from daemon.mav.units import Plot  # noqa: E402
from daemon.model.motions import MOTIONS  # noqa: E402
from daemon.offline.batches import DeferredScans  # noqa: E402
from daemon.scan import ScanLoop  # noqa: E402
from daemon.tracking.observations import PlanReport  # noqa: E402

SITE = (-35.3632, 149.1652, 584.0)
VERTICAL = ("climb", "descend")
A_M, C_M = 5.0, 2.0
T_CPA_S, DURATION_S, RATE_HZ, TRUTH_HZ = 25.0, 35.0, 10.0, 100.0
DEFAULTS = {"p": 10.0, "t0": 0.25, "estimator": "filtered", "noise": 0.3}
SETTINGS = ([("p", v) for v in (6.0, 10.0, 15.0, 20.0)]
            + [("t0", v) for v in (0.5, 1.0)]
            + [("estimator", v) for v in ("difference", "reported")]
            + [("noise", v) for v in (0.1, 1.0)])


@dataclass
class Encounter:
    truth_t: np.ndarray  # (K,)
    truth_pos: np.ndarray  # (2, K, 3) ENU m
    truth_vel: np.ndarray  # (2, K, 3)


def make_encounter(rng: np.random.Generator) -> Encounter:
    t = np.arange(0.0, DURATION_S, 1.0 / TRUTH_HZ)
    speeds = rng.uniform(1.0, 8.0, 2)
    headings = rng.uniform(0, 2 * np.pi, 2)
    vel = np.stack([np.array([s * np.sin(h), s * np.cos(h), 0.0])
                    for s, h in zip(speeds, headings)])
    vel[:, 2] = rng.choice([0.0, 0.0, 0.0, 1.0], 2) * rng.uniform(-1.0, 1.0, 2)
    miss_h, miss_v = rng.uniform(0.0, 15.0), rng.uniform(0.0, 5.0)
    rel_v = vel[1] - vel[0]
    horiz = rel_v[:2] / (np.linalg.norm(rel_v[:2]) + 1e-9)
    offset = np.array([-horiz[1] * miss_h, horiz[0] * miss_h, miss_v])  # across the track
    at_cpa = np.array([[0.0, 0.0, 8.0], [0.0, 0.0, 8.0] + offset])
    pos = np.empty((2, t.size, 3))
    vels = np.empty((2, t.size, 3))
    accelerating = rng.random() < 0.5
    for d in range(2):
        if accelerating:  # hover, then accelerate along the track to its speed
            accel = rng.uniform(2.0, 3.0)
            t_go = T_CPA_S - rng.uniform(8.0, 20.0)
            speed_t = np.clip((t - t_go) * accel, 0.0, speeds[d]) / speeds[d]
            # distance along the track, relative to the point reached at T_CPA_S
            along = np.cumsum(speed_t) / TRUTH_HZ
            along -= np.interp(T_CPA_S, t, along)
            pos[d] = at_cpa[d] + along[:, None] * vel[d]
            vels[d] = speed_t[:, None] * vel[d]
        else:
            pos[d] = at_cpa[d] + (t - T_CPA_S)[:, None] * vel[d]
            vels[d] = np.broadcast_to(vel[d], (t.size, 3))
    return Encounter(t, pos, vels)


def truth_of(enc: Encounter):
    rel = enc.truth_pos[1] - enc.truth_pos[0]
    k = int(np.argmin(np.linalg.norm(rel, axis=1)))
    h, v = float(np.hypot(rel[k, 0], rel[k, 1])), float(abs(rel[k, 2]))
    inside = (np.hypot(rel[:, 0], rel[:, 1]) / A_M) ** 2 + (rel[:, 2] / C_M) ** 2 <= 1.0
    return {"t_cpa": float(enc.truth_t[k]), "h": h, "v": v, "conflict": bool(inside.any())}


def run_encounter(enc: Encounter, setting: dict, rng: np.random.Generator,
                  follower=None) -> dict:
    """The encounter's telemetry through the real scan loop: the first caution and warning,
    each warning's (raised, lowered), the first advice, reversals. follower (closed loop,
    bench/guidance_study.py): told each scan's events at once, it may replace what is yet
    to come of a drone's telemetry (follower.replan(rest, scan_t) -> rest)."""
    config = config_from_dict({
        "model": {"horizontal_m": A_M, "vertical_m": C_M, "lookahead_s": setting["p"],
                  "motion": setting.get("motion", "constant-velocity"),
                  **setting.get("model_extra", {})},
        "alerts": {"caution_lookahead_s": max(20.0, setting["p"])},
        "scan": {"interval_s": setting["t0"]},
        "tracker": {"velocity": setting["estimator"],
                    "motion_estimator": setting.get("motion_estimator",
                                                    TrackerConfig().motion_estimator)},
        "site": {"origin_lat_deg": SITE[0], "origin_lon_deg": SITE[1],
                 "origin_alt_m": SITE[2]},
    })
    loop = ScanLoop(["a", "b"], config, draw_paths=False)
    plots = []
    px4 = setting.get("autopilot") == "px4"
    for d in range(2):
        plots += drone_plots(enc, d, setting["noise"], rng, px4)
    if getattr(enc, "target", None) is not None:
        plots += intent_messages(enc, rng, px4)
        plots += mission_messages(enc, rng, setting.get("mission", False), px4)
    plots.sort(key=lambda item: item[0])
    first: dict = {"warning": None, "caution": None, "warnings_s": [], "advice": None,
                   "reversals": 0, "same_sense": 0}
    warned = first["warnings_s"]  # each warning's (raised, lowered or None)

    def seen(result):  # a scan's events, in scan order
        scan_t = result.time_s
        for e in result.events:
            if e.event == "alert" and e.advisories:  # guidance (issue 38)
                if first["advice"] is None:
                    first["advice"] = (scan_t, e.advisories)
                first["reversals"] += sum(bool(a["reversal"]) for a in e.advisories)
                senses = [a["action"] for a in e.advisories if a["action"] in VERTICAL]
                first["same_sense"] += len(senses) != len(set(senses))
            if e.event == "alert" and e.level == "warning" and (not warned or warned[-1][1]
                                                                 is not None):
                warned.append((scan_t, None))
            elif warned and warned[-1][1] is None and (e.event == "clear" or (
                    e.event == "alert" and e.level != "warning")):
                warned[-1] = (warned[-1][0], scan_t)
            if e.event == "alert" and first.get(e.level) is None:
                first[e.level] = scan_t

    def told(result):
        seen(result)
        if follower is not None:
            follower.seen(result)

    # Predicted in batches, as replay does (the same answer); one by one in a closed loop.
    scans = DeferredScans(loop, told, **({} if follower is None else {"size": 1}))
    scan_t, i = setting["t0"], 0
    while scan_t < enc.truth_t[-1]:
        while i < len(plots) and plots[i][0] <= scan_t:
            arrival, name, item = plots[i]
            scans.feed(name, item if isinstance(item, (Plot, PlanReport)) else decode(item),
                       arrival)
            i += 1
        scans.scan(scan_t)
        if follower is not None:
            plots[i:] = follower.replan(plots[i:], scan_t)
        scan_t += setting["t0"]
    scans.flush()
    # Each warning raised again after one was lowered: (lowered, raised again).
    first["rewarned_s"] = [(lowered, raised) for (_, lowered), (raised, _) in
                           zip(warned, warned[1:])]
    return first


def drone_plots(enc, d: int, noise_m: float, rng, px4: bool = False, since_s: float = -1.0,
                truth_pos=None, truth_vel=None) -> list:
    """Drone d's GLOBAL_POSITION_INT plots (and PX4's LOCAL_POSITION_NED) of its truth at
    RATE_HZ, with noise_m of position noise and 0.1 m/s of velocity noise, each delayed
    30-80 ms: (arrival s, name, item); only of truth times after since_s; truth_pos and
    truth_vel (K, 3): another truth of it (default enc's)."""
    name = ("a", "b")[d]
    pos_m = enc.truth_pos[d] if truth_pos is None else truth_pos
    vel_mps = enc.truth_vel[d] if truth_vel is None else truth_vel
    idx = sampled(enc.truth_t, RATE_HZ, rng)
    idx = idx[enc.truth_t[idx] > since_s]
    noise = rng.normal(0.0, noise_m, (idx.size, 3))
    p = pos_m[idx] + noise
    lat, lon, alt = pymap3d.enu2geodetic(p[:, 0], p[:, 1], p[:, 2], *SITE)
    vel = vel_mps[idx] + rng.normal(0.0, 0.1, (idx.size, 3))
    latency = rng.uniform(0.03, 0.08, idx.size)
    out = []
    for k in range(idx.size):
        t = enc.truth_t[idx[k]]
        plot = Plot(100.0 + t, float(lat[k]), float(lon[k]), float(alt[k]), float(p[k, 2]),
                    tuple(float(x) for x in vel[k]), None, round(lat[k] * 1e7),
                    round(lon[k] * 1e7))
        out.append((t + latency[k], name, plot))
        if px4:  # and its local position, of the same estimate (the same time_boot)
            n_m, e_m, d_m = _px4_local(enc, d, p[k])
            out.append((t + latency[k], name, mavlink.MAVLink_local_position_ned_message(
                round((100.0 + t) * 1000), n_m, e_m, d_m, 0.0, 0.0, 0.0)))
    return out


def sampled(truth_t: np.ndarray, hz: float, rng) -> np.ndarray:
    """The indices into truth_t (s, evenly spaced) of a message sent at hz, from a random
    phase."""
    step = int(round(1.0 / (truth_t[1] - truth_t[0]) / hz))
    return np.arange(rng.integers(0, step), truth_t.size, step)


INTENT_HZ = 4.0  # ArduCopter's NAV_CONTROLLER_OUTPUT / POSITION_TARGET_GLOBAL_INT rate
MISSION_CURRENT_HZ = 2.0  # ... and its MISSION_CURRENT (measured on SITL)
PX4_MISSION_CURRENT_HZ = 1.0  # PX4's (../shared/sitl/px4/README.md)
# PX4's custom_mode (main mode << 16 | sub mode << 24) where ArduCopter flies AUTO, GUIDED
# to a stop (PX4: Hold flying a DO_REPOSITION) and a setpoint stream (PX4: Offboard).
PX4_MISSION, PX4_LOITER, PX4_OFFBOARD = 4 << 16 | 4 << 24, 4 << 16 | 3 << 24, 6 << 16


def intent_messages(enc, rng, px4: bool = False) -> list:
    """What an ArduCopter streams of its intent while flying enc: a HEARTBEAT a second
    (GUIDED while flying to a stop, AUTO for a waypoint flown through) and
    POSITION_TARGET_GLOBAL_INT at INTENT_HZ, each delayed like the plots. With px4, as a
    PX4 does: its autopilot and modes in the HEARTBEAT (AUTO.MISSION, AUTO.LOITER,
    OFFBOARD) and in Offboard its target as POSITION_TARGET_LOCAL_NED in its local frame
    (PX4 sends no global one there; the plots come with LOCAL_POSITION_NED to place it)."""
    out = []
    per_heartbeat = int(round(INTENT_HZ))
    for d, name in enumerate(("a", "b")):
        for n, k in enumerate(sampled(enc.truth_t, INTENT_HZ, rng).tolist()):
            t = float(enc.truth_t[k]) + float(rng.uniform(0.03, 0.08))
            target = enc.target[d, k]
            streamed = enc.target_vel is not None and not np.isnan(enc.target_vel[d, k]).any()
            mode = 4 if enc.stop[d, k] or streamed else 3
            if n % per_heartbeat == 0:
                out.append((t, name, _heartbeat(mode, streamed, px4)))
            if np.isnan(target).any():
                continue
            # A streamed setpoint is reported with its velocity (NED), type_mask saying so.
            ve, vn, vu = enc.target_vel[d, k] if streamed else (0.0, 0.0, 0.0)
            if px4 and streamed:  # in Offboard, in PX4's local frame only
                n_m, e_m, d_m = _px4_local(enc, d, target)
                out.append((t, name, mavlink.MAVLink_position_target_local_ned_message(
                    int(1000 * t), 1, 0xFDC0, n_m, e_m, d_m, float(vn), float(ve),
                    float(-vu), 0, 0, 0, 0, 0)))
                continue
            out.append((t, name, position_target(t, target, (ve, vn, vu), streamed)))
    return out


def position_target(t_s: float, target_enu_m, vel_enu_mps, streamed: bool):
    """ArduCopter's POSITION_TARGET_GLOBAL_INT at t_s: a position (ENU m about the site),
    or, streamed, a position with its velocity (ENU m/s; sent NED), type_mask saying so."""
    ve, vn, vu = vel_enu_mps
    lat, lon, alt = pymap3d.enu2geodetic(*target_enu_m, *SITE)
    return mavlink.MAVLink_position_target_global_int_message(
        int(1000 * t_s), 0, 0xFDC0 if streamed else 0xFDF8, round(float(lat) * 1e7),
        round(float(lon) * 1e7), float(alt), float(vn), float(ve), float(-vu), 0, 0, 0, 0, 0)


def _px4_local(enc, d: int, enu_m) -> tuple[float, float, float]:
    """An ENU point (m, about the site) in drone d's PX4 local frame (NED m about where its
    estimator started: the ground below its first position)."""
    e0, n0, _ = enc.truth_pos[d, 0]
    e, n, u = (float(x) for x in enu_m)
    return n - float(n0), e - float(e0), -u


def _heartbeat(copter_mode: int, streamed: bool, px4: bool):
    """A quadrotor's HEARTBEAT in ArduCopter's mode (3 AUTO, 4 GUIDED), or PX4's like it."""
    if not px4:
        return mavlink.MAVLink_heartbeat_message(2, 3, 217, copter_mode, 4, 3)
    mode = PX4_OFFBOARD if streamed else PX4_LOITER if copter_mode == 4 else PX4_MISSION
    return mavlink.MAVLink_heartbeat_message(2, 12, 157, mode, 4, 3)


def mission_messages(enc, rng, read: bool, px4: bool = False) -> list:
    """What a drone flying its legs as an AUTO mission streams of it: MISSION_CURRENT (the
    leg flown: seq = leg + 1, total = legs, as ArduPilot counts) at MISSION_CURRENT_HZ,
    delayed like the plots; and where the mission is read (`[[drones]] mission = true`) the
    mission as the daemon's read gives it (a PlanReport at the start: home, then one
    NAV_WAYPOINT per leg, MSL; WPNAV_* as the legs fly). With px4, as a PX4 holds and
    reports it: no home item (seq = leg), MISSION_CURRENT at PX4_MISSION_CURRENT_HZ, and its
    MPC_* / NAV_ACC_RAD parameters (PX4's defaults, the cruise speed as the legs fly)."""
    out = []
    first = 0 if px4 else 1
    for d, name in enumerate(("a", "b")):
        legs = enc.legs[d]
        if not encounters.in_auto(legs):
            continue
        items = [] if px4 else [(0, 16, 0, 0.0, 0.0, 0.0, 0.0, *SITE)]
        for seq, g in enumerate(legs, start=first):
            lat, lon, alt = pymap3d.enu2geodetic(*g.target, *SITE)
            items.append((seq, 16, 0, 0.0, 0.0, 0.0, 0.0, float(lat), float(lon), float(alt)))
        params = ((("MPC_XY_CRUISE", legs[0].speed), ("MPC_ACC_HOR", 3.0),
                   ("MPC_Z_V_AUTO_UP", 3.0), ("MPC_Z_V_AUTO_DN", 1.5), ("NAV_ACC_RAD", 2.0))
                  if px4 else
                  (("WPNAV_SPEED", legs[0].speed * 100.0), ("WPNAV_ACCEL", 250.0),
                   ("WPNAV_SPEED_UP", 250.0), ("WPNAV_SPEED_DN", 150.0),
                   ("WPNAV_RADIUS", 200.0)))
        delay = float(rng.uniform(0.03, 0.08))  # drawn either way: the same noise after it
        if read:
            out.append((delay, name, PlanReport(tuple(items), params, None)))
        hz = PX4_MISSION_CURRENT_HZ if px4 else MISSION_CURRENT_HZ
        for k in sampled(enc.truth_t, hz, rng).tolist():
            if enc.leg[d, k] >= 0:
                t = float(enc.truth_t[k]) + float(rng.uniform(0.03, 0.08))
                out.append((t, name, mavlink.MAVLink_mission_current_message(
                    int(enc.leg[d, k]) + first, len(legs))))
    return out


def study_one(args) -> list[dict]:
    key, value, n, seed = args
    setting = dict(DEFAULTS, **{key: value})
    rng = np.random.default_rng(seed)  # the same encounters for every setting
    out = []
    for _ in range(n):
        enc = make_encounter(rng)
        truth = truth_of(enc)
        first = run_encounter(enc, setting, np.random.default_rng(rng.integers(1 << 32)))
        out.append({**truth, "warning": first["warning"], "caution": first["caution"]})
    return out


def q(xs, k) -> float:
    return float(np.percentile(xs, k)) if xs else float("nan")


def summarise(rows: list[dict]) -> dict:
    conflicts = [r for r in rows if r["conflict"]]
    safe = [r for r in rows if not r["conflict"]]
    missed = [r for r in conflicts if r["warning"] is None or r["warning"] >= r["t_cpa"]]
    false = [r for r in safe if r["warning"] is not None]
    near = [r for r in false if (r["h"] / A_M) ** 2 + (r["v"] / C_M) ** 2 <= 4.0]
    lead = [r["t_cpa"] - r["warning"] for r in conflicts if r not in missed]
    # The lead of the warning the drones entered under (raised, not lowered before
    # entry): `lead` counts from a model's first warning, one it may have lowered again
    # long before the conflict came.
    held = [r["t_cpa"] - r["up_at_entry"] for r in conflicts
            if r.get("up_at_entry") is not None]
    lead_c = [r["t_cpa"] - min(x for x in (r["caution"], r["warning"]) if x is not None)
              for r in conflicts if r["caution"] is not None or r["warning"] is not None]
    # Issue 18's defect: a warning lowered and raised again before the closest approach;
    # and of those, lowered while the drones still converged (not between two approaches).
    rewarned = [r for r in rows if r.get("rewarned", 0) > 0]
    converging = [r for r in rows if r.get("rewarned_converging", 0) > 0]
    return {"encounters": len(rows), "conflicts": len(conflicts), "missed": len(missed),
            "false": len(false), "false_near": len(near), "safe": len(safe),
            "rewarned": len(rewarned), "rewarned_converging": len(converging),
            "lead_median": q(lead, 50), "lead_p10": q(lead, 10),
            "held_lead_median": q(held, 50),
            "caution_lead_median": q(lead_c, 50), "leads": lead}


# --- manoeuvring encounters, per motion model -----------------------------------------

MOTION_MODELS = MOTIONS  # every motion model, with the default estimator


@dataclass
class Flown:
    """An encounters.Encounter as run_encounter reads it."""

    truth_t: np.ndarray
    truth_pos: np.ndarray
    truth_vel: np.ndarray
    target: np.ndarray | None = None  # (2, K, 3) the leg's target, NaN when none
    stop: np.ndarray | None = None  # (2, K) whether that target is a stop
    target_vel: np.ndarray | None = None  # (2, K, 3) a streamed setpoint's velocity, or NaN
    leg: np.ndarray | None = None  # (2, K) the leg flown, -1 when none
    legs: tuple = ()  # per drone, the legs it flies (its mission in AUTO)


def flown_truth(enc) -> dict:
    """Closest approach relative to the volume (normalised distance), when, and whether
    the volume was entered."""
    rel = enc.pos[1] - enc.pos[0]
    norm = np.sqrt((np.hypot(rel[:, 0], rel[:, 1]) / A_M) ** 2 + (rel[:, 2] / C_M) ** 2)
    k = int(np.argmin(norm))
    inside = np.flatnonzero(norm <= 1.0)
    return {"t_cpa": float(enc.t[k]), "h": float(np.hypot(rel[k, 0], rel[k, 1])),
            "v": float(abs(rel[k, 2])), "norm": float(norm[k]), "conflict": bool(norm[k] <= 1.0),
            "t_entry": float(enc.t[inside[0]]) if len(inside) else None}


_CHANGED: dict = {}  # module constants a model spec changed: (module, name) -> default


def model_setting(spec: str) -> dict:
    """A study model: "motion[:estimator][:key=value...]", e.g. "manoeuvre:window"; a key
    module.NAME sets a constant of daemon.module for this model only (exploring)."""
    for (module, name), value in _CHANGED.items():  # undo the last model's constants
        setattr(importlib.import_module(f"daemon.{module}"), name, value)
    motion, *rest = spec.split(":")
    out = {"motion": motion, "model_extra": {}}
    for part in rest:
        if part == "mission":  # the mission read: a PlanReport and MISSION_CURRENT sent
            out["mission"] = True
        elif part == "px4":  # the drones report as PX4 does (modes, mission numbering)
            out["autopilot"] = "px4"
        elif "=" in part:
            key, value = part.split("=", 1)
            if "." in key:  # exploring: a module constant, e.g. tracking.motion.WINDOW_S=2
                module, name = key.rsplit(".", 1)
                mod = importlib.import_module(f"daemon.{module}")
                _CHANGED.setdefault((module, name), getattr(mod, name))
                setattr(mod, name, float(value))
            else:
                out["model_extra"][key] = float(value)
        else:
            out["motion_estimator"] = part
    return out


def up_at(warnings_s: list, t_s: float | None) -> float | None:
    """When the warning up at t_s (s) was raised, of warnings_s [(raised, lowered or
    None), ...]; None if none was up then (or t_s is None)."""
    if t_s is None:
        return None
    for raised, lowered in warnings_s:
        if raised <= t_s and (lowered is None or lowered > t_s):
            return raised
    return None


def converging(enc, from_s: float, to_s: float) -> bool:
    """Whether the drones' distance (relative to the volume, as flown_truth) kept
    shrinking from from_s to to_s: never more than 2 % above the least it had reached
    (GPS-free truth; the slack ignores the flat bottom of a turn)."""
    rel = enc.pos[1] - enc.pos[0]
    norm = np.sqrt((np.hypot(rel[:, 0], rel[:, 1]) / A_M) ** 2 + (rel[:, 2] / C_M) ** 2)
    d = norm[(enc.t >= from_s) & (enc.t <= to_s)]
    return bool(d.size) and bool(np.all(d <= np.minimum.accumulate(d) * 1.02))


def class_encounters(kind: str, n: int, seed: int):
    """The class's first n encounters, each with the generator of its telemetry's noise:
    the same for every model."""
    rng = np.random.default_rng([seed, encounters.CLASSES.index(kind)])
    for _ in range(n):
        enc = encounters.make(kind, rng)
        yield enc, np.random.default_rng(rng.integers(1 << 32))


def flown_of(enc) -> Flown:
    """A class encounter (encounters.make) as run_encounter reads it."""
    return Flown(enc.t, enc.pos, enc.vel, enc.target, enc.stop, enc.target_vel, enc.leg,
                 enc.legs)


def fly(enc, setting: dict, noise_rng, follower=None) -> dict:
    """run_encounter on a class encounter (encounters.make)."""
    return run_encounter(flown_of(enc), setting, noise_rng, follower)


def motion_one(args) -> list[dict]:
    kind, model, n, seed = args
    setting = dict(DEFAULTS, **model_setting(model))
    out = []
    for enc, noise_rng in class_encounters(kind, n, seed):
        truth = flown_truth(enc)
        first = fly(enc, setting, noise_rng)
        out.append({**truth, "warning": first["warning"], "caution": first["caution"],
                    "up_at_entry": up_at(first["warnings_s"], truth["t_entry"]),
                    "rewarned": sum(t < truth["t_cpa"] for _, t in first["rewarned_s"]),
                    "rewarned_converging": sum(
                        t < truth["t_cpa"] and converging(enc, lowered, t)
                        for lowered, t in first["rewarned_s"])})
    return out


def motion_study(n: int, seed: int, models=MOTION_MODELS, classes=encounters.CLASSES):
    jobs = [(kind, model, n, seed) for model in models for kind in classes]
    with multiprocessing.Pool() as pool:
        results = pool.map(motion_one, jobs)
    table = {}
    for (kind, model, _, _), rows in zip(jobs, results):
        table[(kind, model)] = rows
    return table


CV = "constant-velocity"


def later_than_cv(rows: list[dict], cv_rows: list[dict] | None, scan_s: float) -> int:
    """Of the conflicts (the same encounters, in the same order, as cv_rows) the ones
    where the warning up when the drones entered the volume was raised more than one scan
    after constant velocity's, or none was up where constant velocity's was (issue 18:
    never later than the paper). -1 without constant velocity's rows."""
    if cv_rows is None:
        return -1
    late = 0
    for r, cv in zip(rows, cv_rows):
        if r["conflict"] and cv["up_at_entry"] is not None:
            late += r["up_at_entry"] is None or r["up_at_entry"] > cv["up_at_entry"] + \
                scan_s + 1e-9
    return late


def print_motion_table(table, models):
    print("| class | model | conflicts | missed | false (near) | warning lead median / p10 (s) "
          "| caution lead median (s) | warning lowered, raised again (while converging) "
          "| warning up at entry raised later than constant velocity's (> 1 scan) "
          "| that warning's lead median (s) |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    totals = {}
    classes = [k for k in encounters.CLASSES if (k, models[0]) in table]
    for kind in classes:
        for model in models:
            s = summarise(table[(kind, model)])
            late = later_than_cv(table[(kind, model)], table.get((kind, CV)), DEFAULTS["t0"])
            print(f"| {kind} | {model} | {s['conflicts']} | {s['missed']} | {s['false']} "
                  f"({s['false_near']}) | {s['lead_median']:.1f} / {s['lead_p10']:.1f} | "
                  f"{s['caution_lead_median']:.1f} | {s['rewarned']} "
                  f"({s['rewarned_converging']}) | {late if late >= 0 else ''} | "
                  f"{s['held_lead_median']:.1f} |")
    print()
    print("| model | encounters | conflicts | missed | false (near) | warning lead median / p10 "
          "(s) | turning p10 | accelerating p10 | mission & setpoint p10 | warning lowered, "
          "raised again (while converging) | warning at entry later than constant "
          "velocity's | that warning's lead median (s) |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")

    def p10(group, model):
        return summarise([r for k in group if k in classes for r in table[(k, model)]])[
            "lead_p10"]
    for model in models:
        rows = [r for kind in classes for r in table[(kind, model)]]
        s = summarise(rows)
        totals[model] = s
        late = sum(later_than_cv(table[(kind, model)], table.get((kind, CV)), DEFAULTS["t0"])
                   for kind in classes)
        print(f"| {model} | {s['encounters']} | {s['conflicts']} | {s['missed']} | "
              f"{s['false']} ({s['false_near']}) | {s['lead_median']:.1f} / {s['lead_p10']:.1f} "
              f"| {p10(encounters.TURNING, model):.1f} "
              f"| {p10(encounters.ACCELERATING, model):.1f} "
              f"| {p10(encounters.MISSION_AND_SETPOINT, model):.1f} | {s['rewarned']} "
              f"({s['rewarned_converging']}) | {late if late >= 0 else ''} | "
              f"{s['held_lead_median']:.1f} |")
    return totals


TAKEOFF_ACCEL_MPS2 = 1.0  # ArduCopter's take-off: WPNAV_ACCEL_Z


def takeoff_flight(rng):
    """One take-off: (track(t) -> (pos, vel) ENU, take-off height m, ceiling m, climbs on,
    commanded)."""
    from tests.others_tlogs import climb

    height, clearance = rng.uniform(2.0, 6.0), rng.uniform(2.0, 10.0)
    speed = rng.uniform(1.0, 3.0)
    on = rng.random() < 0.2
    track = climb(height, speed, start_s=3.0, accel_mps2=TAKEOFF_ACCEL_MPS2,
                  then_mps=speed if on else 0.0)
    told = rng.choice(["command", "site", "unknown"], p=[0.5, 0.25, 0.25])
    return track, height, height + clearance, on, str(told)


def run_takeoff(flight, motion: str, noise_rng) -> dict:
    """One take-off through the real tracker, scan loop and zone alerts: its ceiling alerts
    (the first warning's and caution's time), the exit's time (climbing on)."""
    from daemon.mav.units import plot_from_fields
    from daemon.tracking.observations import ModeReport, TakeoffCommand

    track, height, ceiling, on, told = flight
    commanded = told == "command"
    site = {"takeoff_height_m": round(height, 2)} if told == "site" else {}
    config = config_from_dict({
        "model": {"motion": motion},
        "site": {"origin_lat_deg": SITE[0], "origin_lon_deg": SITE[1], "origin_alt_m": SITE[2],
                 **site},
        "zones": [{"name": "hangar", "kind": "keep-in", "shape": "box",
                   "center_m": [0.0, 0.0, ceiling / 2], "size_m": [80.0, 60.0, ceiling]}]})
    loop = ScanLoop(["a"], config, draw_paths=False)
    first: dict = {"warning": None, "caution": None}
    end_s = 3.0 + (ceiling + 3.0) / 1.0 + 6.0
    feed: list = [(k * 1.0, ModeReport(True, 2, 3, 4)) for k in range(int(end_s) + 1)]
    if commanded:
        feed.append((2.5, TakeoffCommand(1, height, None)))
    for k in range(int(end_s * RATE_HZ)):
        t = k / RATE_HZ
        (e, n, u), (ve, vn, vu) = track(t)
        u_n = u + float(noise_rng.normal(0.0, 0.05))  # a barometer's noise
        lat, lon, alt = pymap3d.enu2geodetic(e, n, u_n, *SITE)
        feed.append((t + 0.05, plot_from_fields(
            int((100 + t) * 1000), round(lat * 1e7), round(lon * 1e7), round(alt * 1000),
            round(u_n * 1000), round(vn * 100), round(ve * 100), round(-vu * 100), 65535)))
    feed.sort(key=lambda x: x[0])
    i, scan_t = 0, 0.25
    while scan_t < end_s:
        while i < len(feed) and feed[i][0] <= scan_t:
            loop.feed("a", feed[i][1], feed[i][0])
            i += 1
        for e in loop.scan(scan_t).events:
            if e.event == "alert" and e.zone == "hangar" and first[e.level] is None:
                first[e.level] = scan_t
        scan_t += 0.25
    exit_s = None
    if on:
        t = np.arange(0.0, end_s, 0.01)
        z = np.array([track(x)[0][2] for x in t])
        exit_s = float(t[np.argmax(z > ceiling)]) if (z > ceiling).any() else None
    return {**first, "exit": exit_s, "clearance": ceiling - height, "on": on, "told": told}


def takeoff_one(args) -> list[dict]:
    model, n, seed = args
    rng = np.random.default_rng([seed, 99])
    out = []
    for _ in range(n):
        flight = takeoff_flight(rng)
        out.append(run_takeoff(flight, model, np.random.default_rng(rng.integers(1 << 32))))
    return out


def takeoff_study(n: int, seed: int, models) -> None:
    with multiprocessing.Pool() as pool:
        results = pool.map(takeoff_one, [(m, n, seed) for m in models])
    print("| model | take-offs stopping below | ceiling >= 3 m above: warned (cautioned) | "
          "2-3 m above: warned (cautioned) | climbs on through | missed | warning lead "
          "before the exit, median / p10 (s) |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for model, rows in zip(models, results):
        safe = [r for r in rows if not r["on"]]
        far = [r for r in safe if r["clearance"] >= 3.0]
        near = [r for r in safe if r["clearance"] < 3.0]
        on = [r for r in rows if r["on"] and r["exit"] is not None]
        missed = [r for r in on if r["warning"] is None or r["warning"] >= r["exit"]]
        leads = [r["exit"] - r["warning"] for r in on if r not in missed]

        def counted(group):
            warned = sum(r["warning"] is not None for r in group)
            cautioned = sum(r["caution"] is not None for r in group)
            return f"{warned} of {len(group)} ({cautioned})"
        print(f"| {model} | {len(safe)} | {counted(far)} | {counted(near)} | {len(on)} | "
              f"{len(missed)} | {q(leads, 50):.1f} / {q(leads, 10):.1f} |")
        for how, what in (("command", "the take-off command heard"),
                          ("site", "the site's take-off height"),
                          ("unknown", "the height unknown (5 m by default)")):
            mine = [r for r in safe if r["told"] == how]
            print(f"|   of which {what} | {len(mine)} | "
                  f"{counted([r for r in mine if r['clearance'] >= 3.0])} | "
                  f"{counted([r for r in mine if r['clearance'] < 3.0])} | | | |")


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--encounters", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--plot", default=None, help="write the lead-time plot (PNG)")
    parser.add_argument("--motion", type=int, default=0, metavar="N",
                        help="instead: N manoeuvring encounters of each class per motion model")
    parser.add_argument("--models", default=",".join(MOTION_MODELS),
                        help="with --motion: the motion models, comma-separated")
    parser.add_argument("--takeoff", type=int, default=0, metavar="N",
                        help="instead: N take-offs under a hangar's ceiling per motion model")
    parser.add_argument("--classes", default=",".join(encounters.CLASSES),
                        help="with --motion: the encounter classes, comma-separated")
    parser.add_argument("--guidance", type=int, default=0, metavar="N",
                        help="instead: N encounters of each class with guidance, the advice "
                        "judged as if followed")
    args = parser.parse_args()
    logging.disable(logging.WARNING)  # rejections are counted by the tracker, not printed
    if args.guidance:
        import guidance_study

        table = guidance_study.study(args.guidance, args.seed, args.classes.split(","))
        guidance_study.print_table(table)
        print()
        guidance_study.print_closed_loop(table)
        return
    if args.takeoff:
        takeoff_study(args.takeoff, args.seed, args.models.split(","))
        return
    if args.motion:
        models = args.models.split(",")
        classes = args.classes.split(",")
        unknown = sorted(set(classes) - set(encounters.CLASSES))
        if unknown:
            parser.error(f"--classes: unknown {', '.join(unknown)}; known: "
                         f"{', '.join(encounters.CLASSES)}")
        print_motion_table(motion_study(args.motion, args.seed, models, classes), models)
        return
    jobs = [(key, value, args.encounters, args.seed) for key, value in SETTINGS]
    with multiprocessing.Pool() as pool:
        results = pool.map(study_one, jobs)
    print(f"{args.encounters} encounters per setting; defaults p = {DEFAULTS['p']:g} s, "
          f"t0 = {DEFAULTS['t0']:g} s, {DEFAULTS['estimator']}, noise {DEFAULTS['noise']:g} m")
    print("| setting | conflicts | missed | false (of which near) | warning lead median / p10 (s)"
          " | caution lead median (s) |")
    print("|---|---:|---:|---:|---:|---:|")
    summaries = []
    for (key, value), rows in zip(SETTINGS, results):
        s = summarise(rows)
        summaries.append(((key, value), s))
        mark = " (default)" if DEFAULTS[key] == value else ""
        print(f"| {key} = {value}{mark} | {s['conflicts']} | {s['missed']} | "
              f"{s['false']} ({s['false_near']}) | {s['lead_median']:.1f} / {s['lead_p10']:.1f} |"
              f" {s['caution_lead_median']:.1f} |")
    if args.plot:
        plot(summaries, args.plot)


def plot(summaries, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 4))
    labels = [f"{k}={v}" for (k, v), _ in summaries]
    ax.boxplot([s["leads"] for _, s in summaries], showfliers=False)
    ax.set_xticks(range(1, len(labels) + 1), labels, rotation=30, ha="right")
    for y, name in ((18, "FLARM level 1"), (13, "FLARM level 2"), (8, "FLARM level 3")):
        ax.axhline(y, linestyle=":", color="grey")
        ax.text(len(labels) + 0.6, y, name, va="center", fontsize=8)
    ax.set_ylabel("warning lead before closest approach (s)")
    ax.set_title("uav-stca alerting study: warning lead time, conflicts only")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    print(f"plot: {path}")


if __name__ == "__main__":
    main()
