"""Operators who follow the advice in SITL (`--operators follow`, issue 38): what their
ground stations read in the daemon's texts and what they fly. The flights themselves are
in tests/test_sitl.py."""

import math

import pytest

from alerts.operator import advice_text
from daemon.mav.dialect import mavlink
from sitl_scenarios.follow import Advice, Fix, Follower, advice_in, stop_point, velocity_for
from sitl_scenarios.runner import followed_scenario
from sitl_scenarios.scenario import load_scenario


@pytest.mark.parametrize("advisory, advice", [
    ({"action": "stop"}, Advice("stop")),
    ({"action": "continue"}, Advice("continue")),
    ({"action": "climb", "height_m": 8.6}, Advice("climb", height_m=9.0)),
    ({"action": "descend", "height_m": 3.0}, Advice("descend", height_m=3.0)),
    ({"action": "turn", "course_deg": 90.0}, Advice("turn", course_deg=90.0)),
    ({"action": "slow", "speed_mps": 1.5}, Advice("slow", speed_mps=1.5)),
    ({"action": "none", "fallback": {"action": "turn", "course_deg": 270.0}},
     Advice("turn", course_deg=270.0)),
])
def test_an_operator_reads_each_advice_the_daemon_writes(advisory, advice):
    assert advice_in(advice_text(advisory)) == advice
    # appended to the warning's text, as it is where 50 characters allow
    assert advice_in(f"CONFLICT drone2 6s 56m 12 o'clock level {advice_text(advisory)}") \
        == advice


def test_texts_without_advice_are_not_advice():
    assert advice_in("CONFLICT drone2 6s 56m 12 o'clock level") is None
    assert advice_in("NO RESOLUTION") is None
    assert advice_in("CLEAR drone2 3m apart") is None


def statustext(text, sysid, compid):
    msg = mavlink.MAVLink_statustext_message(mavlink.MAV_SEVERITY_CRITICAL, text.encode())
    frame = msg.pack(mavlink.MAVLink(None, sysid, compid))
    return mavlink.MAVLink(None).parse_char(frame)


def test_the_operator_takes_advice_and_clears_only_from_the_daemon():
    f = Follower(sysid=1)
    f.on_message("in", statustext("ADVISE STOP", 1, 1))  # the autopilot's own: not advice
    f.on_message("out", statustext("ADVISE STOP", 1, 196))  # its own ground station's
    assert f.take() is None
    f.on_message("in", statustext("CONFLICT drone2 7s 69m 2 o'clock level", 1, 196))
    f.on_message("in", statustext("ADVISE CLIMB TO 8m", 1, 196))
    f.on_message("in", statustext("CLEAR drone2 3m apart", 250, 190))  # identity daemon
    assert f.take() == Advice("climb", height_m=8.0)
    assert f.take() == "clear"
    assert f.take() is None
    assert [text for _, text in f.told][1] == "ADVISE CLIMB TO 8m"


def test_a_zones_clear_is_told_from_a_pairs():
    """At a pair's CLEAR the operator flies the mission again; at a zone's it leaves the
    mission (the leg flies into the zone) and lands where it holds."""
    f = Follower(sysid=1)
    for text in ("OBSTACLE fuselage 10s 38m 2 o'clock ADVISE STOP", "CLEAR fuselage",
                 "CLEAR drone2 30m apart", "CLEAR LOW", "CLEAR drone2: no longer tracked"):
        f.on_message("in", statustext(text, 1, 196))
    assert [f.take() for _ in range(5)] == [Advice("stop"), "zone clear", "clear",
                                            "zone clear", "clear"]


def test_an_operator_following_a_zones_advice_leaves_the_mission_at_its_clear():
    import asyncio

    from sitl_scenarios.follow import Operator

    f = Follower(sysid=1)
    f.fix = Fix(-35.0, 149.0, 4.0, 588.0, 0.0, 0.0)
    op = Operator(None, 1, "ardupilot", f)  # sends nothing on a zone's clear
    op.following = Advice("stop")
    f.on_message("in", statustext("CLEAR drone2 30m apart", 1, 196))
    asyncio.run(op.step("drone1"))  # the pair's clear: the mission again (None refuses it)
    assert not op.left_mission and f.acted[-1][1] == "mission"
    op.following = Advice("stop")
    f.on_message("in", statustext("CLEAR fuselage", 1, 196))
    asyncio.run(op.step("drone1"))
    assert op.left_mission and op.following is None and f.acted[-1][1] == "leave mission"


def test_a_stop_is_held_where_braking_ends():
    fix = Fix(-35.0, 149.0, 5.0, 589.0, vn_mps=0.0, ve_mps=5.0)  # east at 5 m/s
    lat, lon = stop_point(fix, brake_mps2=2.5)
    east_m = (lon - 149.0) * 111_320.0 * math.cos(math.radians(-35.0))
    assert lat == pytest.approx(-35.0) and east_m == pytest.approx(5.0, abs=0.01)
    still = Fix(-35.0, 149.0, 5.0, 589.0, 0.0, 0.05)
    assert stop_point(still) == (-35.0, 149.0)


def test_a_turn_keeps_the_speed_and_a_slow_keeps_the_course():
    fix = Fix(-35.0, 149.0, 5.0, 589.0, vn_mps=3.0, ve_mps=4.0)  # 5 m/s
    vn, ve = velocity_for(Advice("turn", course_deg=90.0), fix)
    assert (vn, ve) == pytest.approx((0.0, 5.0), abs=1e-9)
    vn, ve = velocity_for(Advice("slow", speed_mps=1.0), fix)
    assert (vn, ve) == pytest.approx((0.6, 0.8))


def test_followed_a_conflict_is_expected_resolved_and_still_warned():
    s = followed_scenario(load_scenario("head_on"))
    assert s.expected.conflict is False and s.expected.warning
    safe = load_scenario("parallel_15m")
    assert followed_scenario(safe) == safe
    zones = followed_scenario(load_scenario("zones_crossing")).zone_expected
    assert [(x.zone, x.resolved) for x in zones] == [
        ("paint bay", True), ("fuselage", False), ("safe height", True)]


def test_following_is_refused_on_the_sim_vehicles(capsys):
    from sitl_scenarios.__main__ import main

    assert main(["run", "head_on", "--operators", "follow"]) == 2
    assert "need real SITL" in capsys.readouterr().err
