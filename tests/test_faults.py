"""Fault injection: asymmetric rates, skewed autopilot clocks, the host's wall
clock stepping, a full disk under the event file. (Link loss and return, reboot,
strangers: tests/test_links.py; duplicates, reordering, GPS jumps:
tests/test_tracker.py; hostile floods: tests/test_hostile.py.)"""

import os
import time
from collections import Counter

import pytest

from daemon.config import config_from_dict
from daemon.mav.units import plot_from_global_position_int
from daemon.scan import ScanLoop
from daemon.service.live import SteadyClock
from tests.live_helpers import ServiceThread, head_on_pair
from tests.mavlink_fixtures import ORIGIN, gpi

SITE = {"origin_lat_deg": ORIGIN[0], "origin_lon_deg": ORIGIN[1], "origin_alt_m": ORIGIN[2]}


def head_on(rates_hz=(10.0, 10.0), boot0_s=(100.0, 100.0), duration_s=20.0, scan_s=0.25):
    """Two drones 100 m apart closing at 10 m/s (CPA 10 s in, 1 m miss), through a
    ScanLoop; returns the events. Each drone at its own rate and boot clock."""
    loop = ScanLoop(["a", "b"], config_from_dict({"site": SITE, "scan": {"interval_s": scan_s}}))
    plots = []
    for name, rate, boot0, x0, vx, y in (("a", rates_hz[0], boot0_s[0], -50.0, 5.0, 0.0),
                                         ("b", rates_hz[1], boot0_s[1], 50.0, -5.0, 1.0)):
        for k in range(int(duration_s * rate)):
            t = k / rate
            msg = gpi((boot0 + t) * 1000, east_m=x0 + vx * t, north_m=y, vel_enu=(vx, 0.0, 0.0))
            plots.append((t + 0.05, name, plot_from_global_position_int(msg)))
    plots.sort(key=lambda p: p[0])
    events, i, k = [], 0, 1
    while k * scan_s <= duration_s:
        while i < len(plots) and plots[i][0] <= k * scan_s:
            loop.tracker.add_plot(plots[i][1], plots[i][2], plots[i][0])
            i += 1
        events += loop.scan(k * scan_s).events
        k += 1
    return events


def summary(events):
    return [(e.event, e.level, e.change or e.reason, round(e.time_s, 3)) for e in events]


def test_one_drone_at_1hz_and_the_other_at_50hz_still_warns_in_time():
    events = head_on(rates_hz=(1.0, 50.0))
    kinds = [(e.event, e.level) for e in events]
    assert ("track_lost", None) not in kinds
    warning = next(e for e in events if e.event == "alert" and e.level == "warning")
    assert warning.time_s <= 10.0 - 8.0  # the look-ahead is 10 s; 1 Hz costs at most a plot
    assert [e.event for e in events].count("clear") == 1


def test_skewed_autopilot_clocks_change_nothing():
    # Drone a booted 100 s ago, drone b 13.7 hours ago: each clock is its own.
    assert summary(head_on(boot0_s=(100.0, 49_321.0))) == summary(head_on())


def test_the_scan_clock_does_not_step_with_the_wall_clock():
    wall = [1_800_000_000.0]
    mono = [5000.0]
    clock = SteadyClock(wall=lambda: wall[0], monotonic=lambda: mono[0])
    start = clock()
    mono[0] += 1.0
    wall[0] += 3600.0 + 1.0  # NTP steps the host an hour forward
    assert clock() - start == pytest.approx(1.0)  # tracks age by 1 s, not an hour
    assert clock.wall_offset() == pytest.approx(3600.0)  # events carry the new wall time
    wall[0] -= 7200.0  # and back
    mono[0] += 1.0
    assert clock() - start == pytest.approx(2.0)


@pytest.mark.slow
@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full")
def test_a_full_disk_under_the_event_file_does_not_stop_alerting():
    doc, a, b = head_on_pair(service={"events_file": "/dev/full"})
    with ServiceThread(doc) as st:
        a.start(), b.start()
        assert st.wait_for(lambda: any(e.event == "alert" for e in st.events()), 10)
        time.sleep(0.5)
        a.stop(), b.stop()
        assert st.service.eventlog.failures >= 1 and st.service.eventlog.written == 0
    assert any(t.startswith("CONFLICT bravo") for t in a.texts())
    assert any(t.startswith("CONFLICT alpha") for t in b.texts())


def head_on_through_the_service():
    """Two drones closing head-on through a running service, until its first alert;
    returns (the service, whether its loop was still running then, its links' statuses
    then)."""
    doc, a, b = head_on_pair()
    with ServiceThread(doc) as st:
        a.start(), b.start()
        assert st.wait_for(lambda: any(e.event == "alert" for e in st.events()), 15)
        a.stop(), b.stop()
        return st.service, st.thread.is_alive(), st.service.link_statuses()


@pytest.mark.slow
def test_a_bug_handling_one_message_neither_reconnects_the_link_nor_stops_the_service(
        monkeypatch, caplog):
    """A message whose handling raises (here: every other position's decoding) was taken
    for a dead link: reopened, met the same kind of message, reopened again, for ever.
    Now it is counted and logged, and the link and the service go on."""
    import daemon.mav.links

    real, calls = daemon.mav.links.decode, Counter()

    def flaky(msg):
        if msg.get_type() == "GLOBAL_POSITION_INT":
            # Counted per drone: one count over both links, with their messages taking
            # turns, once made every raise fall on one link (a flaky test).
            calls[msg.get_srcSystem()] += 1
            if calls[msg.get_srcSystem()] % 2:
                raise RuntimeError("a bug")
        return real(msg)

    monkeypatch.setattr(daemon.mav.links, "decode", flaky)
    _, _, links = head_on_through_the_service()
    assert len(links) == 2
    assert all(s.counts.get("internal_errors", 0) >= 1 for s in links)
    assert all(s.counts.get("link_failures", 0) == 0 for s in links)
    assert "the link goes on" in caplog.text


@pytest.mark.slow
def test_a_bug_feeding_the_scan_loop_does_not_stop_the_service(monkeypatch):
    from daemon.scan import ScanLoop as Loop

    real, calls = Loop.feed, [0]

    def flaky(self, name, obs, arrival_s):
        calls[0] += 1
        if calls[0] % 3 == 0:
            raise RuntimeError("a bug")
        return real(self, name, obs, arrival_s)

    monkeypatch.setattr(Loop, "feed", flaky)
    service, alive, _ = head_on_through_the_service()
    assert alive and service.internal_errors >= 1
