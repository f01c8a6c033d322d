"""The alert engine's hysteresis: one encounter raises once and clears once."""

import pytest

from alerts.engine import CAUTION, NONE, WARNING, AlertEngine, PairDetails, PairObservation
from alerts.geometry import bearing_deg, clock_position, relative
from alerts.threats import Threat
from daemon.config import AlertsConfig

KEY = Threat.pair("alpha", "bravo")
DETAILS = PairDetails(5.0, 40.0, 0.0, 1.0, 0.0, 5.0, {})


def obs(level, inside=False):
    return PairObservation(level, inside, DETAILS)


def run(levels, dt=0.25, **cfg):
    """Feed one candidate level per scan; return [(time, event, level, change/reason)]."""
    engine = AlertEngine(AlertsConfig(**cfg))
    out = []
    for k, lv in enumerate(levels):
        inside = lv == "inside"
        level = WARNING if inside else lv
        observations = {KEY: obs(level, inside)} if level != NONE else {}
        for e in engine.update(k * dt, observations):
            out.append((k, e.event, e.level, e.change or e.reason))
    return out, engine


def test_single_scan_blip_does_not_raise():
    events, _ = run([0, 0, WARNING, 0, 0, 0, 0], raise_scans=2, window_scans=3)
    assert events == []


def test_two_of_three_raise_then_hold_then_clear_once():
    levels = [0, WARNING, 0, WARNING] + [WARNING] * 10 + [0] * 20
    events, engine = run(levels, raise_scans=2, window_scans=3, hold_s=2.0)
    assert events == [(3, "alert", "warning", "raised"), (22, "clear", "warning", "resolved")]
    assert engine.active() == {}


def test_flicker_in_the_prediction_does_not_flicker_the_alert():
    levels = [WARNING, WARNING] + [0, WARNING] * 20 + [0] * 20
    events, _ = run(levels, raise_scans=2, window_scans=3, hold_s=1.0)
    assert [e[1] for e in events] == ["alert", "clear"]


def test_caution_then_escalation_then_clear():
    levels = [CAUTION] * 8 + [WARNING] * 8 + [0] * 20
    events, _ = run(levels, raise_scans=2, window_scans=3, hold_s=2.0)
    assert events == [(1, "alert", "caution", "raised"), (9, "alert", "warning", "escalated"),
                      (24, "clear", "warning", "resolved")]


def test_downgrade_waits_for_the_hold():
    levels = [WARNING] * 4 + [CAUTION] * 20 + [0] * 20
    events, _ = run(levels, raise_scans=2, window_scans=3, hold_s=2.0)
    # Warning last seen at scan 3 (0.75 s): lowered at the first scan after 2.75 s.
    assert events[1] == (12, "alert", "caution", "downgraded")
    assert events[2][1:] == ("clear", "caution", "resolved")


def test_separation_already_lost_raises_at_once():
    events, _ = run([0, "inside", "inside"], raise_scans=3, window_scans=3)
    assert events[0] == (1, "alert", "warning", "raised")


def test_lost_track_ends_the_alert_explicitly():
    engine = AlertEngine(AlertsConfig(raise_scans=1, window_scans=1))
    engine.update(0.0, {KEY: obs(WARNING)})
    events = engine.update(0.25, {}, unavailable={KEY})
    assert [(e.event, e.reason) for e in events] == [("clear", "track_lost")]
    assert engine.active() == {}


@pytest.mark.parametrize("own,other,expected", [
    ((0, 0, 0), (0, 10, 0), 0.0), ((0, 0, 0), (10, 0, 0), 90.0),
    ((0, 0, 0), (0, -10, 0), 180.0), ((0, 0, 0), (-10, 0, 0), 270.0)])
def test_bearing(own, other, expected):
    assert bearing_deg(own, other) == pytest.approx(expected)


def test_clock_position_relative_to_heading():
    assert clock_position(90.0, 0.0) == 3
    assert clock_position(0.0, 0.0) == 12
    assert clock_position(0.0, 90.0) == 9
    assert clock_position(100.0, 40.0) == 2


def test_relative_uses_course_when_no_heading():
    r = relative((0, 0, 5), None, (0, 5, 0), (10, 10, 7))  # flying north
    assert r.clock == 2 and r.altitude_difference_m == pytest.approx(2.0)
    hover = relative((0, 0, 5), None, (0, 0, 0), (10, 10, 7))
    assert hover.clock is None and hover.bearing_deg == pytest.approx(45.0)


def test_a_reload_lowering_raise_scans_does_not_raise_a_pair_seen_no_more():
    # One call pending (1 of 2), then a SIGHUP reload to raise_scans = 1 and the pair is
    # not observed in the next scan: it used to be raised there, reading the details of
    # an observation that did not exist (AttributeError, a failed scan).
    engine = AlertEngine(AlertsConfig(raise_scans=2, window_scans=3))
    assert engine.update(0.0, {KEY: obs(WARNING)}) == []
    engine.config = AlertsConfig(raise_scans=1, window_scans=3)
    assert engine.update(0.25, {}) == []
    (event,) = engine.update(0.5, {KEY: obs(WARNING)})
    assert (event.event, event.level, event.details) == ("alert", "warning", DETAILS)


def test_a_pairs_relative_views_read_as_the_eager_ones():
    """Each drone's view of the other, worked out when read (alerts.geometry.Relatives),
    reads as the dict of both views that the details held before."""
    from alerts.geometry import Relatives, relative

    a = ("alpha", (0.0, 0.0, 10.0), 90.0, (3.0, 0.0, 0.0))
    b = ("bravo", (30.0, 40.0, 12.0), None, (0.0, 0.0, 0.0))
    views = Relatives(a, b)
    assert views == {"alpha": relative(*a[1:], b[1]), "bravo": relative(*b[1:], a[1])}
    assert views["alpha"].clock == 10 and views["bravo"].clock is None
    assert sorted(views) == ["alpha", "bravo"] and len(views) == 2


def run_held(calls, dt=0.25, **cfg):
    """Feed (level, holds) per scan; return [(scan, event, level, change/reason)]."""
    engine = AlertEngine(AlertsConfig(**cfg))
    out = []
    for k, (level, holds) in enumerate(calls):
        observations = {KEY: PairObservation(level, False, DETAILS, holds)}
        for e in engine.update(k * dt, observations):
            out.append((k, e.event, e.level, e.change or e.reason))
    return out


def test_a_warning_still_called_for_by_the_hold_is_not_lowered():
    # A curved prediction stops calling for the warning while constant velocity still
    # foresees the conflict: the warning stays up until neither does.
    calls = [(WARNING, NONE)] * 4 + [(CAUTION, WARNING)] * 20 + [(NONE, NONE)] * 20
    events = run_held(calls, raise_scans=2, window_scans=3, hold_s=2.0)
    assert events == [(1, "alert", "warning", "raised"), (32, "clear", "warning", "resolved")]


def test_the_hold_raises_nothing():
    calls = [(NONE, WARNING)] * 10 + [(CAUTION, WARNING)] * 10
    events = run_held(calls, raise_scans=2, window_scans=3, hold_s=2.0)
    assert events == [(11, "alert", "caution", "raised")]  # not a warning
