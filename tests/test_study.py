"""The alerting study's manoeuvring classes (bench/alerting_study.py --motion), a few
encounters each, as a regression guard on what the study measured: with the mission read,
the default model warns falsely far less than constant velocity on mission-flown circles
and surveys, and misses nothing (docs/studies/manoeuvring.md)."""

import logging
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "bench"))

import alerting_study  # noqa: E402

ENCOUNTERS = 40
SEED = 2026  # the study's own: the same encounters as its table


def _class(kind: str, model: str) -> dict:
    logging.disable(logging.WARNING)  # the tracker's rejections are counted, not printed
    try:
        return alerting_study.summarise(alerting_study.motion_one((kind, model, ENCOUNTERS,
                                                                   SEED)))
    finally:
        logging.disable(logging.NOTSET)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["circle-concentric", "polygon-concentric", "survey-lanes"])
def test_with_the_mission_read_the_default_warns_falsely_a_third_as_often_as_the_paper(kind):
    """Found by the study once its drones streamed MISSION_CURRENT and had their missions
    read (2026-12-18): on circles of 10° waypoints the path left the circle, and a turn onto
    a survey's last leg ended beside it. Over 80 encounters each (circle-concentric,
    polygon-concentric, survey-lanes): 3, 4 and 7 false warnings against constant
    velocity's 35, 29 and 46. Here 40 each, at most a third of constant velocity's: the model
    before the fixes fails it on circle-concentric (9 against 19), the one before the last
    fix (a turn ending on the line to its target) on survey-lanes (10 against 24)."""
    default = _class(kind, "manoeuvre+intent:mission")
    paper = _class(kind, "constant-velocity")
    assert default["missed"] == 0
    assert default["false"] * 3 <= paper["false"], (default["false"], paper["false"])


def test_the_study_drones_report_as_px4_does_with_px4():
    """":px4" (issue 18 item 5): the study's drones send what a PX4 sends: its autopilot
    and modes in the HEARTBEAT, its mission without ArduPilot's home item (MISSION_CURRENT
    counting from 0), its MPC_* parameters, and in Offboard its target in its local frame."""
    import encounters
    import numpy as np

    def flown(kind):
        e = encounters.make(kind, rng)
        return alerting_study.Flown(e.t, e.pos, e.vel, e.target, e.stop, e.target_vel,
                                    e.leg, e.legs)

    rng = np.random.default_rng([SEED, 1])
    enc = flown("polygon-concentric")
    for px4 in (False, True):
        msgs = alerting_study.mission_messages(enc, np.random.default_rng(1), True, px4)
        plans = [m for _, _, m in msgs if isinstance(m, alerting_study.PlanReport)]
        current = [m.seq for _, name, m in msgs if name == "a" and hasattr(m, "seq")]
        seqs = [item[0] for item in plans[0].items]
        legs = len(enc.legs[0])
        assert seqs == (list(range(legs)) if px4 else list(range(legs + 1)))
        assert {"MPC_XY_CRUISE" if px4 else "WPNAV_SPEED"} <= dict(plans[0].params).keys()
        assert min(current) == (0 if px4 else 1) and max(current) <= legs - (1 if px4 else 0)
    streamed = flown("setpoint-concentric")
    for px4 in (False, True):
        msgs = alerting_study.intent_messages(streamed, np.random.default_rng(1), px4)
        beats = {m.autopilot for _, _, m in msgs if m.get_type() == "HEARTBEAT"}
        kinds = {m.get_type() for _, _, m in msgs} - {"HEARTBEAT"}
        assert beats == ({12} if px4 else {3})
        # PX4 in Offboard sends its target in its local frame only
        assert kinds == ({"POSITION_TARGET_LOCAL_NED"} if px4 else {"POSITION_TARGET_GLOBAL_INT"})


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["circle-opposite", "polygon-opposite"])
def test_circles_of_waypoints_flown_opposite_are_warned_no_later_than_the_paper(kind):
    """Issue 18 (never later than the paper), without the mission read (the default): two
    drones just set off round one airframe on waypoint circles, opposite ways, were
    predicted straight on past their next waypoint (too young a track to know its turn),
    off the circle by metres, and the warning came 0.5-1.5 s after constant velocity's (11
    and 11 of the study's 80 circles of 10° and polygons of 15-45°, 2026-12-18). Going on
    round the polygon the last three waypoints make, 2 and 17 (one drone told, the other
    not yet); and taking the straight line too where a young track's next waypoint is not
    known, 0 and 3; with the polygon told from the corner a drone set off from and the
    straight line at a waypoint about to be passed (2026-12-22), 0 and 0. Here the first
    40 encounters: 3 and 7 later after the polygon alone (circle-opposite: 3 before it), 0
    and 1 before the corner set off from, none now."""
    rows = alerting_study.motion_one((kind, "manoeuvre+intent", ENCOUNTERS, SEED))
    paper = alerting_study.motion_one((kind, "constant-velocity", ENCOUNTERS, SEED))
    assert alerting_study.summarise(rows)["missed"] == 0
    assert alerting_study.later_than_cv(rows, paper, alerting_study.DEFAULTS["t0"]) == 0


@pytest.mark.slow
def test_without_the_mission_a_surveys_next_lane_is_told_and_warned_falsely_far_less():
    """Issue 18, the default (no mission read): a survey drone at the end of its cross leg
    was predicted on past it into the next survey's lane: 40 false warnings of the study's
    80 survey lanes (constant velocity 46), 20 of these 40 (constant velocity 25). With the
    lane flown back told from the lane and its cross leg (2026-12-22): 4 of 80, 3 of 40.
    Here: at most a third of constant velocity's, none missed."""
    default = _class("survey-lanes", "manoeuvre+intent")
    paper = _class("survey-lanes", "constant-velocity")
    assert default["missed"] == 0
    assert default["false"] * 3 <= paper["false"], (default["false"], paper["false"])


@pytest.mark.slow
def test_drones_setting_off_from_a_hover_are_warned_no_later_than_the_paper():
    """Issue 18 (never later than the paper), the default: a drone setting off from a
    hover at 2.5 m/s² to fly at 1 m/s was predicted to go on speeding up, past the other
    drone's track in front of it, and the warning came 0.75 s after constant velocity's
    (the study's accelerating 35, 1 of its 10 conflicts, 2026-12-22). Its straight line
    on is as likely where no speed was told (motion_models._speeds_up_to_unknown)."""
    rows = alerting_study.motion_one(("accelerating", "manoeuvre+intent", ENCOUNTERS, SEED))
    paper = alerting_study.motion_one(("accelerating", "constant-velocity", ENCOUNTERS, SEED))
    assert alerting_study.summarise(rows)["missed"] == 0
    assert alerting_study.later_than_cv(rows, paper, alerting_study.DEFAULTS["t0"]) == 0


def test_the_study_tells_the_lead_of_the_warning_the_drones_entered_under():
    """A model that warned early, lowered the warning and raised it again just before
    the conflict is credited by the first-warning lead with its early warning; the
    lead of the warning up at entry says what the operator had (survey-lanes: constant
    velocity 13.6 s by its first warnings, 4.6 s by those up at entry, 2026-12-22)."""
    rows = [{"conflict": True, "warning": 10.0, "up_at_entry": 20.0, "t_cpa": 25.0,
             "caution": None, "h": 1.0, "v": 0.0},
            {"conflict": True, "warning": 18.0, "up_at_entry": 18.0, "t_cpa": 25.0,
             "caution": None, "h": 1.0, "v": 0.0}]
    s = alerting_study.summarise(rows)
    assert s["lead_median"] == 11.0  # (15 + 7) / 2
    assert s["held_lead_median"] == 6.0  # (5 + 7) / 2


def test_the_guidance_study_advises_without_the_same_vertical_sense_and_resolves_head_ons():
    """bench/alerting_study.py --guidance (issue 38), a few encounters: a hover-head-on's
    first advice, followed, resolves each of them; no pair is advised the same vertical
    sense; a resolved conflict is resolvable (docs/studies/alerting.md)."""
    import guidance_study

    logging.disable(logging.WARNING)
    try:
        rows = guidance_study.guidance_one(("hover-head-on", 6, SEED))
    finally:
        logging.disable(logging.NOTSET)
    s = guidance_study.summarise(rows)
    assert s["advised"] == s["conflicts"] == 6 and s["resolved"] == 6
    assert s["same_sense"] == 0 and s["resolvable"] == 6
    assert set(s["disturbance"]) == {"height_m"} and 1.0 <= s["disturbance"]["height_m"] <= 10
