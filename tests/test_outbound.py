"""The output edge: a notice's words become the MAVLink an operator's ground station
shows (STATUSTEXT severity and 50-character chunks, COLLISION threat levels)."""

from alerts.operator import Notice
from daemon.mav.outbound import collision_message, statustext_messages


def notice(text: str, severity: str = "critical", kind: str = "alert",
           level: str = "warning") -> Notice:
    return Notice("alpha", "bravo", kind, level, text, severity, None)


def test_a_warning_pops_up_as_critical_and_a_caution_shows_as_a_warning():
    (critical,) = statustext_messages(notice("CONFLICT bravo 4s 12m"), 7)
    (warning,) = statustext_messages(notice("CAUTION bravo 12s 40m", "warning"), 7)
    assert (critical.severity, warning.severity) == (2, 4)  # MAV_SEVERITY_CRITICAL, _WARNING
    assert (critical.id, critical.chunk_seq) == (0, 0)  # fits in one: no chunk id


def test_a_long_text_goes_out_in_50_character_chunks_sharing_an_id():
    text = "CONFLICT " + "x" * 95
    msgs = statustext_messages(notice(text), 42)
    assert [m.chunk_seq for m in msgs] == [0, 1, 2]
    assert {m.id for m in msgs} == {42}
    assert b"".join(m.text.encode() if isinstance(m.text, str) else m.text
                    for m in msgs).decode() == text


def test_collision_threat_follows_the_alert_level_and_a_clear_is_no_threat():
    assert collision_message(notice("x"), 2).threat_level == 2
    assert collision_message(notice("x", level="caution"), 2).threat_level == 1
    assert collision_message(notice("x", kind="clear"), 2).threat_level == 0


def test_its_own_traffic_reports_sent_back_in_a_storm_are_warned_once_a_minute(caplog):
    """PX4 passes each ADSB_VEHICLE it gets on, once (how the operator sees the daemon's
    traffic report on the second port): counted, no warning. Two PX4s behind one router
    pass each other's on for ever (1 300 a second seen on PX4 SITL): warned once a
    minute, with what to do. Another address (a real ADS-B receiver's traffic) is no echo."""
    import logging
    import queue

    from daemon.config import DroneConfig
    from daemon.mav.dialect import mavlink
    from daemon.mav.links import Link
    from daemon.mav.outbound import ICAO_BASE

    link = Link(DroneConfig(name="alpha", url="udpin:127.0.0.1:1"), queue.Queue(), lambda: 0.0)
    autopilot, reader = mavlink.MAVLink(None, 1, 1), mavlink.MAVLink(None, 250, 196)

    def hear(msg, t):
        link._handle(reader.parse_char(msg.pack(autopilot)), t)

    for t in (0.0, 1.0, 2.0):  # the link locks onto the autopilot
        hear(mavlink.MAVLink_heartbeat_message(2, 12, 0, 3, 4, 3), t)

    def report(icao):
        return mavlink.MAVLink_adsb_vehicle_message(icao, 0, 0, 0, 0, 0, 0, 0, b"bravo", 14,
                                                    0, 0, 0)

    with caplog.at_level(logging.WARNING, logger="uav_stca.links"):
        for k in range(5):
            hear(report(ICAO_BASE + 1), 3.0 + k)
        hear(report(0x40621D), 9.0)
        assert link.counts["adsb_echo"] == 5 and not warnings(caplog)
        for k in range(9000):  # 100 a second for 90 s
            hear(report(ICAO_BASE + 1), 10.0 + k / 100)
    assert link.counts["adsb_echo_storm"] == 2  # at 10.2 s and a minute later
    assert len(warnings(caplog)) == 2 and "routing loop" in warnings(caplog)[0]


def warnings(caplog) -> list[str]:
    return [r.getMessage() for r in caplog.records
            if r.name == "uav_stca.links" and r.levelno >= 30]
