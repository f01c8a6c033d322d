"""The mission seen on the wire (daemon.mav.mission_watch): a ground station's upload or
download of the mission, as a listener on the link (replay of its tlog) sees it."""

import logging
import struct
from collections import Counter
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

from daemon.config import config_from_dict
from daemon.mav import tlog
from daemon.mav.dialect import mavlink
from daemon.mav.mission_watch import MAX_TRANSFERS, MissionWatch, plans_in_tlog
from daemon.mav.plan import MAX_ITEMS
from daemon.offline.replay import DroneLog, map_tlog, replay

ROOT = Path(__file__).resolve().parent.parent
CIRCLING = ROOT / "sitl_scenarios" / "recorded" / "circling_concentric"
GCS, AUTOPILOT = (245, 190), (1, 1)
MISSION = mavlink.MAV_MISSION_TYPE_MISSION
LAT, LON = -35.3632, 149.1652


def count(to, n, mission_type=MISSION):
    return mavlink.MAVLink_mission_count_message(*to, n, mission_type)


def item(to, seq, lat=LAT, lon=LON, z=6.0, command=16, mission_type=MISSION):
    return mavlink.MAVLink_mission_item_int_message(
        *to, seq, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, command, 0, 1, 0, 0, 0, 0,
        round(lat * 1e7), round(lon * 1e7 + seq * 100), z, mission_type)


def ack(to, result=mavlink.MAV_MISSION_ACCEPTED):
    return mavlink.MAVLink_mission_ack_message(*to, result, MISSION)


def param(name, value):
    return mavlink.MAVLink_param_value_message(name.encode(), value,
                                               mavlink.MAV_PARAM_TYPE_REAL32, 1, 0)


def upload(n, result=mavlink.MAV_MISSION_ACCEPTED):
    """(sender, message) of a ground station's upload of n waypoints to the autopilot."""
    return ([(GCS, count(AUTOPILOT, n))] + [(GCS, item(AUTOPILOT, s)) for s in range(n)]
            + [(AUTOPILOT, ack(GCS, result))])


def watch(messages, w=None):
    w = w or MissionWatch()
    return w, [seen for sender, msg in messages
               if (seen := w.feed(msg.get_type(), msg, sender)) is not None]


def test_an_accepted_upload_is_the_autopilots_mission():
    _, seen = watch(upload(3))
    assert len(seen) == 1
    owner, report = seen[0]
    assert owner == AUTOPILOT and report.reason is None
    assert [i[0] for i in report.items] == [0, 1, 2]
    assert report.items[1][7:] == (LAT, round(LON * 1e7 + 100) / 1e7, 6.0)


def test_a_refused_upload_is_no_mission_and_the_retry_is():
    # circling_concentric's recording: ArduPilot refused the first upload (NO_SPACE).
    _, seen = watch(upload(3, mavlink.MAV_MISSION_NO_SPACE) + upload(4))
    assert [len(r.items) for _, r in seen] == [4]


def test_an_ack_before_every_item_was_seen_is_no_mission():
    messages = upload(3)
    del messages[2]  # item 1 lost on the way to the listener
    assert watch(messages)[1] == []


def test_a_download_is_the_senders_mission():
    messages = ([(GCS, mavlink.MAVLink_mission_request_list_message(*AUTOPILOT, MISSION)),
                 (AUTOPILOT, count(GCS, 2))]
                + [(AUTOPILOT, item(GCS, s)) for s in range(2)])
    _, seen = watch(messages)
    assert [(owner, len(r.items)) for owner, r in seen] == [(AUTOPILOT, 2)]


def test_a_fence_upload_is_not_a_mission():
    fence = mavlink.MAV_MISSION_TYPE_FENCE
    messages = ([(GCS, count(AUTOPILOT, 1, fence)), (GCS, item(AUTOPILOT, 0, mission_type=fence)),
                 (AUTOPILOT, mavlink.MAVLink_mission_ack_message(*GCS, 0, fence))])
    assert watch(messages)[1] == []


def test_the_wpnav_parameters_go_with_the_mission_and_a_change_reports_it_again():
    w, seen = watch([(AUTOPILOT, param("WPNAV_SPEED", 500.0)),
                     (AUTOPILOT, param("INS_GYR_ID", 1.0))] + upload(2))
    assert dict(seen[0][1].params) == {"WPNAV_SPEED": 500.0}
    _, again = watch([(AUTOPILOT, param("WPNAV_SPEED", 500.0)),
                      (AUTOPILOT, param("WPNAV_SPEED", 300.0))], w)
    assert [dict(r.params) for _, r in again] == [{"WPNAV_SPEED": 300.0}]


def test_bad_input_is_counted_and_gives_no_mission():
    counts: Counter = Counter()
    w = MissionWatch(counts)
    messages = ([(GCS, count(AUTOPILOT, 70_000 % 65536)), (GCS, count(AUTOPILOT, 2)),
                 (GCS, item(AUTOPILOT, 0, lat=123.0)), (GCS, item(AUTOPILOT, 1)),
                 (AUTOPILOT, ack(GCS))])
    assert watch(messages, w)[1] == []
    assert counts["bad_mission_item"] == 2  # the count beyond MAX_ITEMS, the latitude


def _message(kind, to, n):
    if kind == "count":
        return count(to, n)
    if kind == "item":
        return item(to, n % 2000)
    if kind == "ack":
        return ack(to, n % 16)
    if kind == "param":
        return param("WPNAV_SPEED", n)
    return mavlink.MAVLink_mission_request_list_message(*to, 0)


KINDS = st.sampled_from(["count", "item", "ack", "list", "param"])
PARTIES = st.sampled_from([GCS, AUTOPILOT, (2, 1), (250, 196)])


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(KINDS, PARTIES, PARTIES, st.integers(0, 65535)), max_size=300))
def test_any_stream_costs_bounded_memory_and_never_raises(stream):
    w = MissionWatch()
    for kind, sender, to, n in stream:
        msg = _message(kind, to, n)
        w.feed(msg.get_type(), msg, sender)
        assert len(w._transfers) <= MAX_TRANSFERS
        assert all(len(t.items) <= min(t.count, MAX_ITEMS) for t in w._transfers.values())


def _tlog(path: Path, messages, t0_s=1_797_000_000.0):
    out = bytearray()
    for k, (sender, msg) in enumerate(messages):
        out += struct.pack(">Q", int((t0_s + k * 0.01) * 1e6))
        out += msg.pack(mavlink.MAVLink(None, *sender))
    path.write_bytes(bytes(out))


def test_a_tlog_gives_each_whole_mission_at_the_record_that_made_it_whole(tmp_path):
    _tlog(tmp_path / "a.tlog", upload(2, mavlink.MAV_MISSION_DENIED) + upload(3))
    counts: Counter = Counter()
    found = plans_in_tlog(tlog.index(map_tlog(str(tmp_path / "a.tlog")), counts), counts)
    assert [(row, owner, len(r.items)) for row, owner, r in found] == [(8, AUTOPILOT, 3)]


def test_replay_learns_the_mission_uploaded_before_the_link_locked(caplog):
    """circling_concentric's ground stations uploaded their missions before the first
    HEARTBEAT that locked each link: replay gives each drone its plan once locked."""
    config = config_from_dict({"model": {"motion": "manoeuvre+intent"}})
    with caplog.at_level(logging.INFO, logger="uav_stca"):
        replay([DroneLog(n, str(CIRCLING / f"{n}.tlog")) for n in ("drone1", "drone2")], config)
    said = [r.getMessage() for r in caplog.records if "'s mission:" in r.getMessage()]
    assert said == ["drone1's mission: 19 items, stops at 18",
                    "drone2's mission: 19 items, stops at 18"]


def test_a_px4s_mpc_parameters_go_with_its_mission_too():
    _, seen = watch([(AUTOPILOT, param("MPC_XY_CRUISE", 4.0)),
                     (AUTOPILOT, param("MPC_Z_V_AUTO_UP", 3.0)),
                     (AUTOPILOT, param("MPC_XY_P", 0.95))] + upload(2))
    assert dict(seen[0][1].params) == {"MPC_XY_CRUISE": 4.0, "MPC_Z_V_AUTO_UP": 3.0}
