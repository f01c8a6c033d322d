"""The flown paths as if the operators had followed the first warning's advice: evaluate's
judge of guidance (issue 38). Each advised drone flies its recorded path until the advice,
then the advised manoeuvre from its recorded state then (daemon.guidance.manoeuvres:
after the advisory's reaction_s, within the limits it was advised with, which the advisory
carries); where nothing resolves, the best manoeuvre it names (`fallback`: `NO RESOLUTION,
BEST ...`, as an operator who follows flies it); a drone told to continue, or given
nothing at all, flies its recorded path. ENU m about the truth's origin, unix s."""

from __future__ import annotations

import dataclasses

import numpy as np

from daemon.guidance.advice import Settings, candidates_at
from daemon.guidance.manoeuvres import Candidate, Limits, candidate_paths
from daemon.model import paths
from daemon.offline.truth import Track
from daemon.scan_guidance import limits_of

FLOWN = ("continue", "none")  # advice that leaves the recorded path as it was
VELOCITY_SPAN_S = 0.5  # the recorded velocity at the advice: over this long either side


def first_advice(events: list[dict], drones: tuple[str, ...]) -> dict | None:
    """The first warning event of a threat (drones; a zone's: its zone too) that carries
    advice, or None."""
    for e in events:
        if (tuple(e.get("drones", ())) == drones and e.get("event") == "alert"
                and e.get("level") == "warning" and e.get("advisories")):
            return e
    return None


def followed_track(track: Track, advisory: dict, advised_s: float,
                   limits: Limits | None = None) -> Track:
    """track with advisory (an events' advisory; action none: its fallback) flown from
    advised_s (unix s) on, within limits (default: the advisory's own)."""
    if advisory["action"] == "none" and advisory.get("fallback"):
        advisory = {**advisory, "course_deg": None, "speed_mps": None, "height_m": None,
                    **advisory["fallback"]}
    if advisory["action"] in FLOWN or len(track.time_s) < 2:
        return track
    t = track.time_s
    pos0, vel0 = _state(track, advised_s)
    height = advisory.get("height_m")
    if height is not None and advisory.get("from_m") is not None:
        height = pos0[2] + (height - advisory["from_m"][2])  # the same climb, this frame
    candidate = Candidate(advisory["action"], height, advisory.get("course_deg"),
                          advisory.get("speed_mps"))
    later = t >= advised_s
    at = paths.knots(candidate_paths(pos0, vel0, [candidate], limits or limits_of(advisory),
                                     advisory["reaction_s"]), t[later] - advised_s)[0]
    pos = track.pos_m.copy()
    pos[later] = at
    rise = pos[:, 2] - track.pos_m[:, 2]  # the height above home moves with the climb
    heights = track.height_m + np.interp(track.height_time_s, t, rise) \
        if len(track.height_time_s) else track.height_m
    return dataclasses.replace(track, pos_m=pos, height_m=heights)


def _position(track: Track, t_s: float) -> np.ndarray:
    """The recorded position (ENU m) at t_s, interpolated."""
    return np.array([np.interp(t_s, track.time_s, track.pos_m[:, k]) for k in range(3)])


def _state(track: Track, t_s: float) -> tuple[np.ndarray, np.ndarray]:
    """The recorded position (ENU m) and velocity (m/s, over VELOCITY_SPAN_S either side)
    at t_s."""
    vel = (_position(track, t_s + VELOCITY_SPAN_S)
           - _position(track, t_s - VELOCITY_SPAN_S)) / (2 * VELOCITY_SPAN_S)
    return _position(track, t_s), vel


def followed_tracks(tracks: dict[str, Track], event: dict) -> dict[str, Track]:
    """Every drone's track with the advice of one warning event followed."""
    out = dict(tracks)
    for advisory in event.get("advisories", ()):
        name = advisory["drone"]
        if name in out:
            out[name] = followed_track(out[name], advisory, event["time_unix_s"])
    return out


def resolvable(tracks: dict[str, Track], event: dict, pair: tuple[str, ...], clear,
               settings: Settings) -> bool:
    """Whether any single manoeuvre resolves the threat: one drone of pair flies one of
    its candidates (daemon.guidance.advice.candidates_at, from its recorded state at the
    first warning's advice, after its reaction_s, within its limits), the other its
    recorded path. clear(*tracks of pair) -> bool: the threat is kept out of (a pair's
    volume, or with one drone, a zone)."""
    advisories = {a["drone"]: a for a in event.get("advisories", ())}
    t = event["time_unix_s"]
    for name in pair:
        track, advisory = tracks.get(name), advisories.get(name)
        if track is None or advisory is None or len(track.time_s) < 2:
            continue
        pos0, vel0 = _state(track, t)
        for c in candidates_at(pos0, vel0, settings):
            tried = {**advisory, "action": c.action, "height_m": c.height_m,
                     "course_deg": c.course_deg, "speed_mps": c.speed_mps,
                     "from_m": [float(x) for x in pos0]}
            moved = dict(tracks)
            moved[name] = followed_track(track, tried, t)
            if clear(*(moved[n] for n in pair)):
                return True
    return False
