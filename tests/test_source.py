"""Which sender on a link is the drone's autopilot."""

from daemon.mav.dialect import mavlink
from daemon.mav.source import SourceFilter
from tests.mavlink_fixtures import heartbeat


def beat(sysid, compid=1, kind=None):
    msg = heartbeat() if kind is None else mavlink.MAVLink_heartbeat_message(
        kind, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)
    msg._header = mavlink.MAVLink_header(msg.id, srcSystem=sysid, srcComponent=compid)
    return msg


def test_an_autopilot_beating_at_1hz_locks_the_link_after_two_regular_gaps():
    f = SourceFilter()
    assert [f.accepts(beat(1), t) for t in (0.0, 1.0)] == [False, False]
    assert f.accepts(beat(1), 2.0) and (f.sysid, f.compid) == (1, 1)


def test_a_stranger_flooding_heartbeats_at_10hz_never_locks_the_link():
    f = SourceFilter()
    for k in range(100):
        f.accepts(beat(99), k / 10)
    assert not f.locked
    for t in (10.0, 11.0, 12.0):  # the real autopilot, at its pace, among the flood
        f.accepts(beat(1), t)
        f.accepts(beat(99), t + 0.05)
    assert (f.sysid, f.compid) == (1, 1)


def test_a_ground_station_or_companion_never_locks_the_link():
    f = SourceFilter()
    for t in range(5):
        f.accepts(beat(255, 190, kind=mavlink.MAV_TYPE_GCS), float(t))
        f.accepts(beat(1, 196, kind=mavlink.MAV_TYPE_ONBOARD_CONTROLLER), float(t))
    assert not f.locked and f.ignore_reason == "before_lock"


def test_a_configured_sysid_locks_only_that_system():
    f = SourceFilter(sysid=2)
    for t in range(4):
        f.accepts(beat(1), float(t))
    assert not f.locked
    for t in range(4, 7):
        f.accepts(beat(2), float(t))
    assert (f.sysid, f.compid) == (2, 1) and f.ignore_reason == "other_source"


def test_a_flood_of_heartbeats_from_thousands_of_ids_cannot_keep_the_autopilot_out():
    f = SourceFilter()
    k = 0
    for step in range(3000):  # 3 s at 1000 fake vehicles per second, each id new
        t = step / 1000
        k += 1
        f.accepts(beat(2 + k % 250, 1 + (k // 250) % 250), t)
        if step % 1000 == 0:
            f.accepts(beat(1), t)  # the autopilot at 0, 1 and 2 s
    assert (f.sysid, f.compid) == (1, 1)


def test_log_lines_name_the_drone_or_start_with_what_happened(caplog):
    # Found by a new user: a filter without a name logged ": listening to ...".
    caplog.set_level("INFO", logger="uav_stca.source")
    for name in ("", "alpha"):
        f = SourceFilter(name=name)
        for t in (0.0, 1.0, 2.0):
            f.accepts(beat(2), t)
    assert [r.getMessage() for r in caplog.records] == [
        "listening to the autopilot sysid 2 compid 1",
        "alpha: listening to the autopilot sysid 2 compid 1"]


def test_an_autopilot_sending_its_heartbeats_in_bursts_locks_the_link():
    """A PX4 (or a radio) sending three heartbeats within 5 ms every 2 s was never locked:
    each burst broke the pace, and nothing was tracked, silently."""
    f = SourceFilter()
    for t in (0.0, 2.0, 4.0):
        for d in (0.0, 0.002, 0.004):
            f.accepts(beat(1), t + d)
    assert (f.sysid, f.compid) == (1, 1)


def test_a_flood_in_one_long_burst_never_locks_the_link():
    f = SourceFilter()
    for k in range(1000):  # 100 Hz for 10 s: one burst that never ends
        f.accepts(beat(99), k / 100)
    for k in range(300):  # then pauses of 1 s between floods of 1 s
        f.accepts(beat(98), 20 + (k // 100) * 2 + (k % 100) / 100)
    assert not f.locked
