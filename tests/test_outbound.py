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
