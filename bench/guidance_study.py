"""Guidance study (issue 38): the advice of the first warning, judged as if followed, on
the manoeuvring encounters of bench/encounters.py flown through the real tracker, scan loop,
alert engine and guidance (bench/alerting_study.py's run_encounter, the default model,
guidance on as shipped).

Per class: the conflicts advised (a warning with advice came before the flown closest
approach); of them, resolved if followed (each advised drone's flown path until the advice,
then the advised manoeuvre from its flown state then, after its reaction_s, within its
limits: daemon.offline.followed, as `uav-stca evaluate` judges) and resolvable (any single
candidate manoeuvre of one drone resolves, the other flying on as flown); misguided (two
drones and no zones: nothing else to lead into, so always 0 here); reversals (and the
encounters with one) and pairs advised the same vertical sense, counted in every warning
event, of drones that do not follow the advice (they fly their class's paths: a kept advice
is tested again from where they are, and fails as they fly on), so an upper bound of what
following operators would see; and the mean disturbance
of the advised manoeuvres (a climb's or descent's height change, a turn's course change, a
slow's or a stop's speed change).

    python bench/alerting_study.py --guidance 40 [--classes c,d,...]
"""

from __future__ import annotations

import math
import multiprocessing

import alerting_study as study_mod
import encounters
import numpy as np

from daemon.model import em
from daemon.offline import followed, truth
from daemon.scan_guidance import guidance_settings
from daemon.settings.schema import AlertsConfig, GuidanceConfig

VOLUME = em.Ellipsoid(study_mod.A_M, study_mod.C_M)
GROUND_M = AlertsConfig().ground_height_m  # a drone this low and slow is parked


def _track(enc, d: int) -> truth.Track:
    return truth.Track(enc.t, enc.pos[d], enc.t, enc.pos[d][:, 2].copy())


def _clear(a: truth.Track, b: truth.Track) -> bool:
    return not truth.pair_truth(a, b, VOLUME, GROUND_M).entries


def disturbance(advisory: dict, track: truth.Track, t_s: float) -> tuple[str, float] | None:
    """(what, how much) an advised manoeuvre changes: height m, course deg, speed m/s."""
    action = advisory["action"]
    if action in ("continue", "none"):
        return None
    k = min(int(np.searchsorted(track.time_s, t_s)), len(track.time_s) - 2)
    vel = (track.pos_m[k + 1] - track.pos_m[k]) / (track.time_s[k + 1] - track.time_s[k])
    speed = float(math.hypot(vel[0], vel[1]))
    if action in ("climb", "descend"):
        return "height_m", abs(advisory["height_m"] - advisory["from_m"][2])
    if action == "turn":
        course = math.degrees(math.atan2(vel[0], vel[1])) % 360.0
        return "course_deg", abs((advisory["course_deg"] - course + 180.0) % 360.0 - 180.0)
    return "speed_mps", speed - (advisory.get("speed_mps") or 0.0)


def guidance_one(args) -> list[dict]:
    kind, n, seed = args
    setting = dict(study_mod.DEFAULTS, **study_mod.model_setting("manoeuvre+intent"))
    settings = guidance_settings(GuidanceConfig())
    out = []
    for enc, noise_rng in study_mod.class_encounters(kind, n, seed):
        flown = study_mod.flown_truth(enc)
        first = study_mod.fly(enc, setting, noise_rng)
        row = {"conflict": flown["conflict"], "reversals": first["reversals"],
               "same_sense": first["same_sense"], "advised": False}
        advice = first["advice"]
        if flown["conflict"] and advice is not None and advice[0] < flown["t_cpa"]:
            t_s, advisories = advice
            tracks = {"a": _track(enc, 0), "b": _track(enc, 1)}
            event = {"time_unix_s": t_s, "advisories": [dict(a) for a in advisories]}
            moved = followed.followed_tracks(tracks, event)
            row.update(advised=True, resolved=_clear(moved["a"], moved["b"]))
            row["resolvable"] = row["resolved"] or followed.resolvable(
                tracks, event, ("a", "b"), _clear, settings)
            row["disturbances"] = [x for a in advisories
                                   if (x := disturbance(a, tracks[a["drone"]], t_s))]
            row["actions"] = [a["action"] for a in advisories]
        out.append(row)
    return out


def study(n: int, seed: int, classes=encounters.CLASSES) -> dict:
    jobs = [(kind, n, seed) for kind in classes]
    with multiprocessing.Pool() as pool:
        return dict(zip(classes, pool.map(guidance_one, jobs)))


def summarise(rows: list[dict]) -> dict:
    advised = [r for r in rows if r["advised"]]
    resolvable = [r for r in advised if r["resolvable"]]
    by_what: dict[str, list[float]] = {}
    for r in advised:
        for what, amount in r["disturbances"]:
            by_what.setdefault(what, []).append(amount)
    return {"encounters": len(rows), "conflicts": sum(r["conflict"] for r in rows),
            "advised": len(advised), "resolved": sum(r["resolved"] for r in advised),
            "resolvable": len(resolvable),
            "resolved_of_resolvable": sum(r["resolved"] for r in resolvable),
            "reversals": sum(r["reversals"] for r in rows),
            "reversed": sum(r["reversals"] > 0 for r in rows),
            "same_sense": sum(r["same_sense"] for r in rows),
            "disturbance": {k: float(np.mean(v)) for k, v in by_what.items()}}


def _share(part: int, whole: int) -> str:
    return f"{part}/{whole} ({100 * part / whole:.0f} %)" if whole else "-"


def print_table(table: dict):
    print("| class | encounters | conflicts | advised | resolved if followed | of the "
          "resolvable | misguided | reversals (encounters with one) | same vertical sense | "
          "mean disturbance |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    every = []
    for kind, rows in list(table.items()) + [("all", None)]:
        rows = every if rows is None else rows
        if kind != "all":
            every += rows
        s = summarise(rows)
        units = {"height_m": "height {:.1f} m", "course_deg": "course {:.0f}°",
                 "speed_mps": "speed {:.1f} m/s"}
        moved = ", ".join(units[what].format(v)
                          for what, v in sorted(s["disturbance"].items())) or "-"
        print(f"| {kind} | {s['encounters']} | {s['conflicts']} | {s['advised']} | "
              f"{_share(s['resolved'], s['advised'])} | "
              f"{_share(s['resolved_of_resolvable'], s['resolvable'])} | 0 | "
              f"{s['reversals']} ({s['reversed']}) | {s['same_sense']} | {moved} |")
