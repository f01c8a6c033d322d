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

Closed loop (the second table): the same encounters flown again by operators who follow
the advice as it comes (ClosedLoop): per class, the conflicts whose drones were kept apart,
the reversals (and the encounters with one), the pairs advised the same vertical sense, and
the manoeuvres flown per encounter that manoeuvred.

    python bench/alerting_study.py --guidance 40 [--classes c,d,...]
"""

from __future__ import annotations

import copy
import math
import multiprocessing

import alerting_study as study_mod
import encounters
import numpy as np

from daemon.mav.units import Plot
from daemon.model import em
from daemon.offline import followed, truth
from daemon.scan_guidance import guidance_settings
from daemon.settings.schema import AlertsConfig, GuidanceConfig

VOLUME = em.Ellipsoid(study_mod.A_M, study_mod.C_M)
GROUND_M = AlertsConfig().ground_height_m  # a drone this low and slow is parked


def _track(times, pos_m) -> truth.Track:
    """A flown path (times s, ENU m) as evaluate's truth takes it."""
    return truth.Track(times, pos_m, times, pos_m[:, 2].copy())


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


NAMES = ("a", "b")


class ClosedLoop:
    """Operators who follow the advice as it comes (run_encounter's follower). A drone told
    a manoeuvre other than the one it flies (`continue`: it carries on; `none`: the best it
    is given) flies it from its true state at that scan, after the advisory's reaction_s,
    within its limits (daemon.offline.followed, as evaluate flies it), and holds it to the
    end of the encounter (no return to its path at the CLEAR). Its telemetry from then on is
    of that flight: its plots, and once it reacts, its autopilot in GUIDED (ArduCopter)
    reporting the manoeuvre's end as its position target (a turn or slow: the velocity
    streamed); its mission's messages stop."""

    def __init__(self, flown, noise_m: float, rng: np.random.Generator):
        self.flown, self.noise_m, self.rng = flown, noise_m, rng
        self.pos, self.vel = flown.truth_pos.copy(), flown.truth_vel.copy()
        self.flying: dict[int, tuple] = {}  # drone -> the manoeuvre it flies (its targets)
        self.told: list[tuple[int, dict]] = []  # at the last scan: (drone, advisory)
        self.manoeuvres = 0

    def seen(self, result):
        for e in result.events:
            for a in e.advisories or ():
                if a["action"] == "none":
                    if not a.get("fallback"):
                        continue
                    a = {**a, **a["fallback"]}  # noqa: PLW2901 - the best it is given
                if a["action"] == "continue":
                    continue
                d = NAMES.index(a["drone"])
                key = (a["action"], a.get("height_m"), a.get("course_deg"), a.get("speed_mps"))
                if self.flying.get(d) != key:
                    self.flying[d] = key
                    self.told.append((d, a))

    def replan(self, rest: list, t_s: float) -> list:
        """What is yet to come of the telemetry (run_encounter's items) with each drone told
        a new manoeuvre at the scan of t_s flying it."""
        if not self.told:
            return rest
        told, self.told = self.told, []
        times = self.flown.truth_t
        for d, a in told:
            self.pos[d] = followed.followed_track(_track(times, self.pos[d]), a, t_s).pos_m
            self.vel[d] = np.gradient(self.pos[d], times, axis=0)
            acts_s = t_s + float(a["reaction_s"])
            rest = [x for x in rest if x[1] != NAMES[d]
                    or not (isinstance(x[2], Plot) or x[0] > acts_s)]
            rest += study_mod.drone_plots(self.flown, d, self.noise_m, self.rng, since_s=t_s,
                                          truth_pos=self.pos[d], truth_vel=self.vel[d])
            rest += self._intent(d, a["action"] in ("turn", "slow"), acts_s)
            self.manoeuvres += 1
        return sorted(rest, key=lambda x: x[0])

    def _intent(self, d: int, streamed: bool, from_s: float) -> list:
        """Drone d's HEARTBEAT (GUIDED) a second and POSITION_TARGET_GLOBAL_INT at
        INTENT_HZ from from_s: its manoeuvre's end, or, streamed, where it is with the
        velocity it flies."""
        times, out = self.flown.truth_t, []
        per_heartbeat = int(round(study_mod.INTENT_HZ))
        for n, k in enumerate(study_mod.sampled(times, study_mod.INTENT_HZ, self.rng).tolist()):
            at = float(times[k]) + float(self.rng.uniform(0.03, 0.08))
            if times[k] <= from_s:
                continue
            if n % per_heartbeat == 0:
                out.append((at, NAMES[d], study_mod._heartbeat(4, streamed, False)))
            target = self.pos[d][k] if streamed else self.pos[d][-1]
            vel = self.vel[d][k] if streamed else (0.0, 0.0, 0.0)
            out.append((at, NAMES[d], study_mod.position_target(at, target, vel, streamed)))
        return out


def closed_loop_row(enc, setting: dict, noise_rng, seed: int) -> dict:
    """The encounter flown by operators who follow the advice as it comes (seed: of the
    noise of the telemetry replanned)."""
    loop = ClosedLoop(study_mod.flown_of(enc), setting["noise"], np.random.default_rng(seed))
    first = study_mod.fly(enc, setting, noise_rng, loop)
    return {"kept_apart": _clear(_track(enc.t, loop.pos[0]), _track(enc.t, loop.pos[1])),
            "reversals": first["reversals"],
            "same_sense": first["same_sense"], "manoeuvres": loop.manoeuvres}


def guidance_one(args) -> list[dict]:
    kind, n, seed = args
    setting = dict(study_mod.DEFAULTS, **study_mod.model_setting("manoeuvre+intent"))
    settings = guidance_settings(GuidanceConfig())
    out = []
    for enc, noise_rng in study_mod.class_encounters(kind, n, seed):
        flown = study_mod.flown_truth(enc)
        loop_noise = copy.deepcopy(noise_rng)  # closed loop: the same telemetry noise
        first = study_mod.fly(enc, setting, noise_rng)
        row = {"conflict": flown["conflict"], "reversals": first["reversals"],
               "same_sense": first["same_sense"], "advised": False}
        advice = first["advice"]
        if flown["conflict"] and advice is not None and advice[0] < flown["t_cpa"]:
            t_s, advisories = advice
            tracks = {"a": _track(enc.t, enc.pos[0]), "b": _track(enc.t, enc.pos[1])}
            event = {"time_unix_s": t_s, "advisories": [dict(a) for a in advisories]}
            moved = followed.followed_tracks(tracks, event)
            row.update(advised=True, resolved=_clear(moved["a"], moved["b"]))
            row["resolvable"] = row["resolved"] or followed.resolvable(
                tracks, event, ("a", "b"), _clear, settings)
            row["disturbances"] = [x for a in advisories
                                   if (x := disturbance(a, tracks[a["drone"]], t_s))]
            row["actions"] = [a["action"] for a in advisories]
        # Closed loop: as flown open until the first advice; without advice, the same.
        row["closed"] = (closed_loop_row(enc, setting, loop_noise, len(out)) if advice else
                         {"kept_apart": not flown["conflict"], "reversals": 0,
                          "same_sense": 0, "manoeuvres": 0})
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


def print_closed_loop(table: dict):
    """The second table: the encounters flown by operators who follow the advice."""
    print("| class | encounters | conflicts | conflicts kept apart | reversals (encounters "
          "with one) | same vertical sense | manoeuvres per encounter that manoeuvred |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    every: list[dict] = []
    for kind, rows in list(table.items()) + [("all", None)]:
        rows = every if rows is None else rows
        if kind != "all":
            every += rows
        closed = [r["closed"] for r in rows]
        conflicts = [r["closed"] for r in rows if r["conflict"]]
        advised = [c for c in closed if c["manoeuvres"]]
        per = (f"{np.mean([c['manoeuvres'] for c in advised]):.1f}" if advised else "-")
        print(f"| {kind} | {len(rows)} | {len(conflicts)} | "
              f"{_share(sum(c['kept_apart'] for c in conflicts), len(conflicts))} | "
              f"{sum(c['reversals'] for c in closed)} "
              f"({sum(c['reversals'] > 0 for c in closed)}) | "
              f"{sum(c['same_sense'] for c in closed)} | {per} |")
