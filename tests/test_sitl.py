"""Real autopilots in the loop: scenarios flown on ArduCopter SITL by MAVSDK ground
stations, with the live daemon wired as a site would wire it, and what each
operator's ground station received, read from its own tlog.

The flights run as `python -m sitl_scenarios run ... --vehicles ardupilot --check`,
three at a time, all started when the first test here needs one. Skipped, saying
how to get one, where no ArduCopter SITL is found.
"""

import json
import subprocess
import sys

import pytest

from sitl_scenarios.delivery import received_traffic
from tests.sitl_helpers import PX4, ROOT, ROUTER, Flights, needs_px4, needs_router, needs_sitl

pytestmark = [needs_sitl, pytest.mark.sitl]

TRAFFIC = str(ROOT / "tests" / "data" / "collision_adsb.toml")  # COLLISION, ADSB_VEHICLE on
FLIGHTS = {
    "head_on-second-port": ["head_on", "--topology", "second-port", "--daemon-config", TRAFFIC],
    "head_on-router": ["head_on", "--topology", "router", "--daemon-config", TRAFFIC],
    "parallel_15m-second-port": ["parallel_15m", "--topology", "second-port"],
    "head_on-mavproxy": ["head_on", "--topology", "mavproxy"],
    "crossing_same_alt-kill": ["crossing_same_alt", "--fault", "kill:drone2:1:3"],
    "head_on-cut": ["head_on", "--fault", "cut:drone2:0:4"],
    "stop_short_8m-second-port": ["stop_short_8m", "--topology", "second-port"],
    "circling_concentric-second-port": ["circling_concentric", "--topology", "second-port"],
    "zones_crossing-second-port": ["zones_crossing", "--topology", "second-port"],
    "zones_stop_short-second-port": ["zones_stop_short", "--topology", "second-port"],
    "lane_corner-second-port": ["lane_corner", "--topology", "second-port"],
    "hover_head_on-second-port": ["hover_head_on", "--topology", "second-port"],
    "head_on-follow": ["head_on", "--topology", "second-port", "--operators", "follow"],
    "head_on-mavproxy-gcs": ["head_on", "--topology", "mavproxy-gcs"],
}
# With the mission read live, the warning of the descent below the safe height (raised
# 10-12 s ahead from the mission's vertical leg) dropped to a caution once as the drone
# arrived above the descent, and came back 2-3 s before the entry (2 of 3 flights): the
# mission was dropped within passing distance of the waypoint above the descent. Fixed
# (4b5f18a: 3 of 3 flights held the warning); still tolerated as a known failure, only
# when it is the one problem, until more CI runs confirm it (issue 18's item 4).
KNOWN_SAFE_HEIGHT_REWARN = ("the safe-height warning, read from the mission, drops once "
                            "before the descent (issue 18, item 4: stable warnings)")

# PX4 SITL (../shared/sitl/px4), one PX4 flight at a time beside the ArduPilot ones.
PX4_FLIGHTS = {
    "head_on-px4-second-port": ["head_on", "--vehicles", "px4", "--topology", "second-port",
                                "--daemon-config", TRAFFIC],
    "head_on-px4-router": ["head_on", "--vehicles", "px4", "--topology", "router",
                           "--daemon-config", TRAFFIC],
    "head_on-mixed-second-port": ["head_on", "--vehicles", "mixed", "--topology", "second-port"],
    "crossing_same_alt-px4-kill": ["crossing_same_alt", "--vehicles", "px4", "--fault",
                                   "kill:drone2:1:3"],
    "head_on-px4-cut": ["head_on", "--vehicles", "px4", "--fault", "cut:drone2:0:4"],
    "head_on-px4-identity-daemon": ["head_on", "--vehicles", "px4", "--identity", "daemon"],
    "head_on-px4-follow": ["head_on", "--vehicles", "px4", "--operators", "follow"],
}
if PX4 is not None:
    FLIGHTS.update(PX4_FLIGHTS)
if ROUTER is None:
    del FLIGHTS["head_on-router"]
    FLIGHTS.pop("head_on-px4-router", None)


@pytest.fixture(scope="module")
def flights(tmp_path_factory):
    f = Flights(FLIGHTS, tmp_path_factory.mktemp("sitl")).start()
    yield f
    f.stop()


def assert_warned_both_operators_then_cleared(result, adsb_forwarded: bool):
    cpa = result["closest_approach"]
    assert cpa["truth"] == "sim_state" and cpa["horizontal_m"] < 2.0
    stations = result["delivery"]["ground_stations"]
    for me, other, sysid in (("drone1", "drone2", 1), ("drone2", "drone1", 2)):
        got = stations[me]
        # CONFLICT at CRITICAL, from the drone's own sysid and the daemon's compid,
        # forwarded to the operator's ground station before the closest approach.
        assert got["conflict_text"].startswith(f"CONFLICT {other} ")
        assert got["conflict_lead_s"] >= 4.0
        assert [sysid, 196] in got["from"]
        assert got["clear_text"].startswith(f"CLEAR {other} ")
        # With collision and adsb_vehicle on: COLLISION reaches the operator both ways;
        # ArduPilot (4.5) does not forward ADSB_VEHICLE from one of its ports to another.
        assert got["traffic"]["COLLISION"] > 0
        assert (got["traffic"]["ADSB_VEHICLE"] > 0) == adsb_forwarded


def test_head_on_second_port_both_ground_stations_get_the_conflict_and_the_clear(flights):
    code, out, result = flights.result("head_on-second-port")
    assert code == 0, out
    assert "head_on (live, ardupilot, second-port): as expected" in out
    assert_warned_both_operators_then_cleared(result, adsb_forwarded=False)


@needs_router
def test_head_on_through_mavlink_router_both_ground_stations_get_the_conflict_and_the_clear(
        flights):
    code, out, result = flights.result("head_on-router")
    assert code == 0, out
    assert "head_on (live, ardupilot, router): as expected" in out
    assert_warned_both_operators_then_cleared(result, adsb_forwarded=True)
    # Each operator's endpoint is filtered to its drone's sysid: only its own alerts.
    for me in ("drone1", "drone2"):
        assert result["delivery"]["ground_stations"][me]["from"] == [[int(me[-1]), 196]]


def assert_no_warning_at_either_ground_station(result):
    assert not [e for e in result["live"]["events"] if e["event"] == "alert"
                and e["level"] == "warning"]
    for got in result["delivery"]["ground_stations"].values():
        assert got["conflict_text"] is None


def test_a_safe_encounter_on_real_sitl_raises_no_warning_at_either_ground_station(flights):
    code, out, result = flights.result("parallel_15m-second-port")
    assert code == 0, out
    assert_no_warning_at_either_ground_station(result)
    assert result["closest_approach"]["horizontal_m"] > 12.0


def test_a_planned_stop_short_of_the_other_drone_raises_no_warning_live_on_sitl(flights):
    """drone2 flies at hovering drone1 and stops 8 m short, its mission's last waypoint:
    the live daemon (default model) reads the intent ArduPilot streams and warns neither
    operator; constant velocity, replaying the same flight's tlogs, does warn."""
    code, out, result = flights.result("stop_short_8m-second-port")
    assert code == 0, out
    assert_no_warning_at_either_ground_station(result)
    assert result["closest_approach"]["horizontal_m"] > 6.0
    record = flights.out_dir / "stop_short_8m-second-port"
    cv = subprocess.run([sys.executable, "-m", "daemon.cli", "replay", "--json", "--config",
                         str(ROOT / "tests" / "data" / "constant_velocity.toml"),
                         f"drone1={record / 'drone1.tlog'}", f"drone2={record / 'drone2.tlog'}"],
                        capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert '"level": "warning"' in cv.stdout, cv.stdout + cv.stderr


def test_two_drones_circling_one_airframe_on_their_missions_raise_no_warning_live(flights):
    """circling_concentric on real SITL: waypoint circles 10 m and 18 m out, 7.8 m apart
    at the closest. The live daemon reads each drone's mission (the runner's drones have
    mission = true) and predicts along it: no warning at either operator, where the
    turn rate alone bent the predicted paths into each other."""
    code, out, result = flights.result("circling_concentric-second-port")
    assert code == 0, out
    assert result["live"]["plans"] == {"drone1": "19 items, stops at 18",
                                       "drone2": "19 items, stops at 18"}
    assert_no_warning_at_either_ground_station(result)
    assert 6.0 < result["closest_approach"]["horizontal_m"] < 10.0


def test_a_mission_corner_into_a_lane_beside_the_other_drone_raises_no_warning_live(flights):
    """lane_corner on real SITL (issue 36): drone2 flies south at drone1's lane, turns at
    its corner waypoint 8 m short of it and flies on beside it. The live daemon reads the
    mission: no warning at either operator (constant velocity warns)."""
    code, out, result = flights.result("lane_corner-second-port")
    assert code == 0, out
    assert_no_warning_at_either_ground_station(result)
    assert 5.0 < result["closest_approach"]["horizontal_m"] < 11.0


def test_a_head_on_out_of_a_hover_is_warned_to_both_operators_early(flights):
    """hover_head_on on real SITL (issue 36): drone2 hovers in drone1's path and sets off
    towards it at 5 m/s; both operators get the CONFLICT at least 5 s before the closest
    approach (replayed, the warning comes 6.6 s before entry)."""
    code, out, result = flights.result("hover_head_on-second-port")
    assert code == 0, out
    assert result["closest_approach"]["horizontal_m"] < 3.0
    for me, other in (("drone1", "drone2"), ("drone2", "drone1")):
        got = result["delivery"]["ground_stations"][me]
        assert got["conflict_text"].startswith(f"CONFLICT {other} ")
        assert got["conflict_lead_s"] >= 5.0


def test_mavproxy_hub_on_real_sitl_takes_the_alert_to_the_autopilot_not_to_another_out(
        flights):
    code, out, result = flights.result("head_on-mavproxy")
    assert code == 0, out
    for got in result["delivery"]["ground_stations"].values():
        assert got["reached_autopilot"] > 0  # MAVProxy passed it to its master...
        assert got["conflict_text"] is None  # ...which did not send it back that way


def test_autopilot_killed_mid_encounter_is_lost_then_restored_and_the_other_operator_told(
        flights):
    code, out, result = flights.result("crossing_same_alt-kill")
    assert code == 0, out
    events = result["live"]["events"]
    kinds = [(e["event"], e["drones"]) for e in events]
    lost = kinds.index(("track_lost", ["drone2"]))
    assert kinds.index(("track_restored", ["drone2"])) > lost
    ended = [e for e in events if e["event"] == "clear" and e.get("reason") == "track_lost"]
    assert ended and ended[0]["drones"] == ["drone1", "drone2"]
    # No stale alert: nothing is raised for the pair after the loss (the rebooted drone
    # is back on the ground at its home, far from the other).
    assert not [e for e in events[lost:] if e["event"] == "alert"]
    assert result["faults"][0]["kind"] == "kill"


def test_link_cut_while_flying_loses_the_track_and_alerts_again_once_it_is_back(flights):
    code, out, result = flights.result("head_on-cut")
    assert code == 0, out
    events = result["live"]["events"]
    kinds = [(e["event"], e["drones"], e.get("level")) for e in events]
    lost = kinds.index(("track_lost", ["drone2"], None))
    restored = kinds.index(("track_restored", ["drone2"], None))
    assert lost < restored
    # The encounter is still on when the link returns: a fresh warning, then the clear.
    after = [k for k in kinds[restored:] if k[0] in ("alert", "clear")]
    assert after[0] == ("alert", ["drone1", "drone2"], "warning")
    assert after[-1][0] == "clear"


def test_zone_scenarios_on_real_sitl_warn_before_each_entry_and_reach_the_operator(flights):
    """zones_crossing flown in AUTO: the paint bay (both ways) and the descent below the
    safe height away from home are warned before the entry, and the operator's ground
    station gets `ZONE paint bay ...` and `LOW ...` from the drone before it; the pass
    alongside the fuselage and the landing at home are quiet."""
    code, out, result = flights.result("zones_crossing-second-port")
    known = (code != 0 and out.count("NOT as expected") == 1
             and "drone1 / safe height: 2 warnings, at most 1 expected" in out)
    assert code == 0 or known, out
    rows = {r["zone"]: r for r in result["live"]["zones"]}
    assert rows["paint bay"]["verdict"] == "hit" and rows["paint bay"]["entries"] == 2
    assert rows["safe height"]["verdict"] == "hit"
    assert rows["fuselage"]["verdict"] == "quiet"
    got = result["delivery"]["zones"]
    assert got["drone1 / paint bay"]["text"].startswith("ZONE paint bay ")
    assert got["drone1 / paint bay"]["lead_s"] > 0
    assert got["drone1 / safe height"]["text"].startswith("LOW 2.0m ")
    assert got["drone1 / fuselage"]["text"] is None
    if known:  # the rest as expected; this one is issue 18's open item 4
        pytest.xfail(KNOWN_SAFE_HEIGHT_REWARN)
    assert rows["safe height"]["warnings"] == 1


def test_stopping_short_of_the_aircraft_by_plan_on_real_sitl_raises_no_warning(flights):
    """zones_stop_short: the mission's last waypoint 4 m short of the fuselage's margin,
    then LAND there, away from home: no warning of the fuselage nor of the safe height
    (the operator's landing); constant velocity, replaying the same flight, warns."""
    code, out, result = flights.result("zones_stop_short-second-port")
    assert code == 0, out
    rows = {r["zone"]: r for r in result["live"]["zones"]}
    assert rows["fuselage"]["verdict"] == "quiet" and rows["safe height"]["verdict"] == "quiet"
    assert rows["fuselage"]["flown_min_clearance_m"] < 6.0
    record = flights.out_dir / "zones_stop_short-second-port"
    cv = subprocess.run([sys.executable, "-m", "daemon.cli", "evaluate", "--json", "--config",
                         str(ROOT / "tests" / "data" / "constant_velocity.toml"), str(record)],
                        capture_output=True, text=True, cwd=ROOT, timeout=120)
    fuselage = [json.loads(line) for line in cv.stdout.splitlines()
                if '"zone": "fuselage"' in line]
    assert fuselage and fuselage[0]["verdict"] in ("nuisance", "near"), cv.stdout + cv.stderr


# --- PX4 ----------------------------------------------------------------------------


def assert_px4_operators_warned_then_cleared(result, sysids=(1, 2)):
    """As on ArduPilot: each operator's ground station gets CONFLICT from its own drone's
    sysid and the daemon's compid, forwarded by PX4 from the daemon's link, before the
    closest approach, then the CLEAR. PX4 has no SIM_STATE: the telemetry's closest
    approach."""
    cpa = result["closest_approach"]
    assert cpa["truth"] == "telemetry" and cpa["horizontal_m"] < 2.0
    stations = result["delivery"]["ground_stations"]
    for (me, other), sysid in zip((("drone1", "drone2"), ("drone2", "drone1")), sysids):
        got = stations[me]
        assert got["conflict_text"].startswith(f"CONFLICT {other} ")
        assert got["conflict_lead_s"] >= 4.0
        assert [sysid, 196] in got["from"]
        assert got["clear_text"].startswith(f"CLEAR {other} ")


@needs_px4
def test_head_on_on_px4_second_port_both_ground_stations_get_the_conflict_and_the_clear(
        flights):
    """The daemon on PX4's API link (where a companion attaches); PX4 forwards its
    STATUSTEXT to the GCS link, and COLLISION and ADSB_VEHICLE too (ArduPilot does not
    forward ADSB_VEHICLE). Both PX4 missions are read."""
    code, out, result = flights.result("head_on-px4-second-port")
    assert code == 0, out
    assert "head_on (live, px4, second-port): as expected" in out
    assert_px4_operators_warned_then_cleared(result)
    for got in result["delivery"]["ground_stations"].values():
        assert got["traffic"]["COLLISION"] > 0 and got["traffic"]["ADSB_VEHICLE"] > 0
    assert result["live"]["plans"] == {"drone1": "4 items, stops at 3",
                                       "drone2": "4 items, stops at 3"}


@needs_px4
@needs_router
def test_head_on_on_px4_through_mavlink_router_each_operator_gets_only_its_own(flights):
    code, out, result = flights.result("head_on-px4-router")
    assert code == 0, out
    assert "head_on (live, px4, router): as expected" in out
    assert_px4_operators_warned_then_cleared(result)
    for me in ("drone1", "drone2"):
        got = result["delivery"]["ground_stations"][me]
        assert got["from"] == [[int(me[-1]), 196]]
        assert got["traffic"]["COLLISION"] > 0 and got["traffic"]["ADSB_VEHICLE"] > 0
        # No traffic-report storm between the PX4s (the router blocks ADSB_VEHICLE into
        # them): once, their echoes of the daemon's 3 reports reached 1 300 a second.
        echoed = received_traffic(str(flights.out_dir / "head_on-px4-router" / f"{me}.tlog"),
                                  compid=1)["ADSB_VEHICLE"]
        assert echoed < 50, f"{me}'s ground station got {echoed} ADSB_VEHICLE from PX4"


@needs_px4
def test_head_on_with_one_ardupilot_and_one_px4_drone(flights):
    code, out, result = flights.result("head_on-mixed-second-port")
    assert code == 0, out
    assert "head_on (live, mixed, second-port): as expected" in out
    assert_px4_operators_warned_then_cleared(result)


def assert_lost_then_restored(flights, flight: str, fault: str):
    code, out, result = flights.result(flight)
    assert code == 0, out
    assert [f["kind"] for f in result["faults"]] == [fault]
    kinds = [e["event"] for e in result["live"]["events"]]
    assert "track_lost" in kinds and "track_restored" in kinds


@needs_px4
def test_a_px4_autopilot_killed_mid_encounter_and_restarted_is_lost_then_tracked_again(
        flights):
    """As on ArduPilot: the track is lost and restored, the other operator is told both
    (fault_problems, in the runner's check)."""
    assert_lost_then_restored(flights, "crossing_same_alt-px4-kill", "kill")


@needs_px4
def test_the_daemons_link_to_a_px4_cut_mid_encounter_is_lost_then_tracked_again(flights):
    assert_lost_then_restored(flights, "head_on-px4-cut", "cut")


@needs_px4
def test_on_px4_the_daemons_own_identity_reaches_each_operator_too(flights):
    """identity "daemon" (sysid 250): PX4 forwards another system's STATUSTEXT from its
    API link to the GCS link unchanged, so each operator gets it from 250/196."""
    code, out, result = flights.result("head_on-px4-identity-daemon")
    assert code == 0, out
    for me, other in (("drone1", "drone2"), ("drone2", "drone1")):
        got = result["delivery"]["ground_stations"][me]
        assert got["conflict_text"].startswith(f"CONFLICT {other} ")
        assert [250, 196] in got["from"]



def assert_followed_and_kept_apart(flights, followed: str, unfollowed: str):
    """The same head-on flown twice: without following, the drones enter each other's
    volume; with operators who follow the advice their ground stations received (one
    manoeuvres, the other continues), they stay outside it, still warned."""
    code, out, result = flights.result(followed)
    assert code == 0, out
    assert result["operators"] == "follow" and result["live"]["problems"] == []
    cpa = result["closest_approach"]
    assert (cpa["horizontal_m"] / 5.0) ** 2 + (cpa["vertical_m"] / 2.0) ** 2 > 1.0, cpa
    acted = {name: [what for _, what in f["acted"]] for name, f in result["followed"].items()}
    manoeuvred = [name for name, what in acted.items() if what]
    assert len(manoeuvred) == 1, acted  # the other was told to continue
    first_s, first = result["followed"][manoeuvred[0]]["acted"][0]
    assert first in ("stop", "climb", "descend", "turn", "slow") and first_s < cpa["time_unix"]
    told = [text for _, text in result["followed"][manoeuvred[0]]["told"]]
    assert any(f"ADVISE {first.upper()}" in text for text in told)
    _, _, alone = flights.result(unfollowed)
    flown = alone["closest_approach"]
    assert (flown["horizontal_m"] / 5.0) ** 2 + (flown["vertical_m"] / 2.0) ** 2 < 1.0, flown


def test_operators_who_follow_the_advice_keep_a_head_on_apart_on_ardupilot(flights):
    assert_followed_and_kept_apart(flights, "head_on-follow", "head_on-second-port")


@needs_px4
def test_operators_who_follow_the_advice_keep_a_head_on_apart_on_px4(flights):
    assert_followed_and_kept_apart(flights, "head_on-px4-follow", "head_on-px4-second-port")


def test_mavproxy_as_the_operators_ground_station_shows_the_conflict_and_the_clear_with_the_module(
        flights):
    """Issue 40: MAVProxy on SERIAL0 as each operator's ground station, `module load uav_stca`,
    the daemon on SERIAL1. MAVProxy's own console prints the CONFLICT for that drone before
    the closest approach and the CLEAR after it; of its own (the lines not the module's) it
    prints neither, as without the module (its link module prints a STATUSTEXT only from
    the autopilot's component)."""
    code, out, result = flights.result("head_on-mavproxy-gcs")
    assert code == 0, out
    cpa_s = result["closest_approach"]["time_unix"]
    for me, other in (("drone1", "drone2"), ("drone2", "drone1")):
        lines = result["consoles"][me]
        assert any("Loaded module uav_stca" in line for _, line in lines), lines[:20]
        conflict = [t for t, line in lines if f"uav-stca: CONFLICT {other} " in line]
        clear = [t for t, line in lines if f"uav-stca: CLEAR {other}" in line]
        assert conflict and conflict[0] < cpa_s - 3.0, (me, conflict, cpa_s)
        assert clear and clear[-1] > cpa_s
        plain = [line for _, line in lines if "uav-stca:" not in line]
        assert not any("CONFLICT" in line or f"CLEAR {other}" in line for line in plain)
