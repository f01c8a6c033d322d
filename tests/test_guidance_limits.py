"""Guidance's limits per drone (issue 38): what each drone flies an advised manoeuvre at is
its autopilot's parameters where they were read with its mission, else its autopilot
profile's defaults (ArduCopter's, PX4's)."""

import json
import math
from pathlib import Path

import pytest

from daemon.autopilots import ARDUPILOT, GENERIC, PX4
from daemon.cli import main
from daemon.guidance.advice import advise
from daemon.guidance.limits import limits_for
from daemon.guidance.manoeuvres import Candidate, Limits
from daemon.mav.decode import decode
from daemon.mav.dialect import mavlink
from daemon.tracking.observations import PlanReport
from tests.mavlink_fixtures import COPTER_AUTO, heartbeat_mode
from tests.test_guidance import crossing, flown, min_normalised, straight_on_conflicts
from tests.test_intent import tracker

RECORDED = Path(__file__).resolve().parent.parent / "sitl_scenarios" / "recorded"


def test_each_autopilot_is_advised_at_its_own_defaults_where_nothing_was_read():
    assert limits_for(ARDUPILOT) == Limits()  # ArduCopter's LOIT_BRK_ACCEL, WPNAV_*
    assert limits_for(GENERIC) == Limits()
    px4 = limits_for(PX4)  # the PX4 SITL's MPC_* defaults
    assert (px4.brake_mps2, px4.climb_mps, px4.descent_mps, px4.vertical_accel_mps2,
            px4.turn_accel_mps2) == (3.0, 3.0, 1.5, 3.0, 3.0)


def test_parameters_read_set_the_limits_in_si_units():
    ardupilot = limits_for(ARDUPILOT, (("LOIT_BRK_ACCEL", 100.0), ("WPNAV_SPEED_UP", 150.0),
                                       ("WPNAV_SPEED_DN", 80.0), ("WPNAV_ACCEL_Z", 50.0),
                                       ("WPNAV_ACCEL", 400.0), ("WPNAV_SPEED", 900.0)))
    assert ardupilot == Limits(brake_mps2=1.0, climb_mps=1.5, descent_mps=0.8,
                               vertical_accel_mps2=0.5, turn_accel_mps2=4.0)
    px4 = limits_for(PX4, (("MPC_ACC_HOR", 2.0), ("MPC_Z_V_AUTO_UP", 1.0)))
    assert (px4.brake_mps2, px4.turn_accel_mps2, px4.climb_mps) == (2.0, 2.0, 1.0)
    # A PX4 name means nothing to ArduPilot's profile, and the other way round.
    assert limits_for(ARDUPILOT, (("MPC_ACC_HOR", 9.0),)) == Limits()
    assert limits_for(PX4, (("LOIT_BRK_ACCEL", 900.0),)) == limits_for(PX4)


@pytest.mark.parametrize("bad", [0.0, -250.0, math.nan, math.inf])
def test_a_parameter_that_is_not_a_positive_number_leaves_the_default(bad):
    assert limits_for(ARDUPILOT, (("LOIT_BRK_ACCEL", bad),)).brake_mps2 == 2.5


def test_the_tracker_hands_guidance_the_autopilot_and_the_parameters_read():
    tr = tracker()
    tr.add_intent("a", decode(heartbeat_mode(COPTER_AUTO)), 1.0)
    tr.add_intent("a", PlanReport((), (("LOIT_BRK_ACCEL", 120.0),), None), 1.1)
    state = next(s for s in tr.states(1.5) if s.name == "a")
    assert state.profile is ARDUPILOT
    assert limits_for(state.profile, state.params).brake_mps2 == pytest.approx(1.2)
    tr.add_intent("a", decode(heartbeat_mode(0, autopilot=mavlink.MAV_AUTOPILOT_PX4)), 2.0)
    state = next(s for s in tr.states(2.5) if s.name == "a")
    assert state.profile is PX4


def test_a_drone_that_brakes_softly_is_not_told_to_stop_where_a_hard_braker_would_be():
    """Crossing at 2 m/s: at ArduCopter's default braking a stops short of b's path; at
    LOIT_BRK_ACCEL 10 cm/s² it would coast into the crossing (brute force: flown by a
    controller written apart), so it is advised something else."""
    s = crossing()
    assert straight_on_conflicts(s)
    assert advise(s, [(0, 1)], [], {})["a"].action == "stop"
    soft = limits_for(ARDUPILOT, (("LOIT_BRK_ACCEL", 10.0),))
    _, coasted = flown(s.pos_m[0], s.vel_mps[0], Candidate("stop"), limits=soft, until_s=25.0)
    _, b_on = flown(s.pos_m[1], s.vel_mps[1], Candidate("slow", speed_mps=2.0), until_s=25.0)
    assert min_normalised(coasted, b_on) < 1.0
    out = advise(s, [(0, 1)], [], {"a": soft})
    assert out["a"].action != "stop" and all(a.resolves for a in out.values())


def replay_advisories(capsys, folder):
    assert main(["replay", f"drone1={folder / 'drone1.tlog'}",
                 f"drone2={folder / 'drone2.tlog'}", "--json"]) == 0
    events = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    return [a for e in events if e.get("advisories") for a in e["advisories"]]


@pytest.mark.parametrize("folder, brake", [("a_head_on_same_alt", 2.5), ("px4_head_on", 3.0)])
def test_each_recordings_advice_carries_the_limits_of_its_autopilot(capsys, folder, brake):
    advisories = replay_advisories(capsys, RECORDED / folder)
    assert advisories and all(a["limits"]["brake_mps2"] == brake for a in advisories)
