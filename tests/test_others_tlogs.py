"""Flights as others record them (tests/others_tlogs.py): several vehicles in one tlog, the
same tlog under two names, heartbeats at another pace, tlogs recorded apart, damaged starts,
and a user told what was tracked and why nothing was."""

import json
import sys

import pytest

from daemon.cli import main
from daemon.config import Config
from daemon.offline.replay import DroneLog, replay
from tests import others_tlogs as others

T0 = 1_797_000_000.0
DAY = 86_400.0


def run(capsys, *argv):
    code = main([*map(str, argv)])
    out = capsys.readouterr()
    return code, out.out, out.err


def lines(out):
    return [json.loads(line) for line in out.splitlines()]


def head_on(sysids=(1, 2), **kw):
    """Two vehicles flying at each other at 5 m/s, 10 m up, closest at 12 s."""
    return [others.Vehicle(others.line((-60, 0, 10), (5, 0, 0)), sysid=sysids[0], **kw),
            others.Vehicle(others.line((60, 1, 10), (-5, 0, 0)), sysid=sysids[1], **kw)]


def alerts(events, pair=None):
    return [e for e in events if e["event"] == "alert"
            and (pair is None or tuple(e["drones"]) == pair)]


def test_a_tlog_of_two_vehicles_is_two_drones_named_stem_sysid(tmp_path, capsys):
    """A ground station flying two drones logs both in one file: replay tracked whichever
    heartbeats settled first and ignored the other."""
    path = others.write(tmp_path / "swarm.tlog", head_on(duration_s=24), T0)
    code, out, err = run(capsys, "replay", path, "--json")
    assert code == 0, err
    events = lines(out)
    assert alerts(events, ("swarm-1", "swarm-2"))
    drones = events[-1]["drones"]
    assert [(d["name"], d["sysid"], d["compid"]) for d in drones] == [("swarm-1", 1, 1),
                                                                      ("swarm-2", 2, 1)]
    assert all(d["positions_accepted"] == d["positions_received"] == 240 for d in drones)
    assert events[-1]["ignored"] == {"other_source": 25}  # the ground station's heartbeats


def test_a_config_selects_each_named_drones_sysid_in_one_file(tmp_path, capsys):
    """docs/guide/replay.md said --config's [[drones]] sysid/compid are used: they were not."""
    path = others.write(tmp_path / "gcs.tlog", head_on((3, 7), duration_s=24), T0)
    config = tmp_path / "site.toml"
    config.write_text('[[drones]]\nname = "alpha"\nsysid = 7\n\n'
                      '[[drones]]\nname = "bravo"\nsysid = 3\n')
    code, out, err = run(capsys, "replay", f"alpha={path}", f"bravo={path}", "--config", config,
                         "--json")
    assert code == 0, err
    events = lines(out)
    assert alerts(events, ("alpha", "bravo"))
    assert [(d["name"], d["sysid"]) for d in events[-1]["drones"]] == [("alpha", 7),
                                                                       ("bravo", 3)]


def test_the_same_vehicle_under_two_names_is_refused_naming_both(tmp_path, capsys):
    """`a=X.tlog b=X.tlog` raised a WARNING between a drone and itself, 0.0 m, exit 0."""
    path = others.write(tmp_path / "one.tlog", head_on(duration_s=24)[:1], T0)
    code, out, err = run(capsys, "replay", f"a={path}", f"b={path}")
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert "a and b are the same vehicle (sysid 1 compid 1)" in err
    code, _, err = run(capsys, "replay", path, path)
    assert code == 2 and "given twice" in err


@pytest.mark.parametrize("beat", ["burst", "fast"])
def test_heartbeats_at_another_pace_still_track_the_vehicle(tmp_path, capsys, beat):
    """A PX4 sending its heartbeats in bursts, a SITL at speed-up 5: nothing was tracked,
    '0 positions ... rejected: none', exit 0, nothing on stderr even with -vv."""
    a, b = head_on(duration_s=24, beat=beat)
    pa = others.write(tmp_path / "a.tlog", [a], T0)
    pb = others.write(tmp_path / "b.tlog", [b], T0 + 0.02)
    code, out, err = run(capsys, "replay", pa, pb, "--json")
    assert code == 0, err
    events = lines(out)
    assert alerts(events, ("a", "b"))
    # Bursts lock as a live link would (after three, 4 s in); another pace from the start.
    least = 190 if beat == "burst" else 240
    assert all(d["positions_accepted"] >= least for d in events[-1]["drones"])


def test_a_drone_whose_positions_are_all_rejected_is_named_on_stderr(tmp_path, capsys):
    blind = others.Vehicle(duration_s=10, gps_fix_s=99)  # no GPS for the whole flight
    path = others.write(tmp_path / "indoor.tlog", [blind], T0)
    code, out, err = run(capsys, "replay", path)
    assert code == 0
    assert ("indoor: nothing tracked: its tlog has 100 GLOBAL_POSITION_INT (100 from sysid 1 "
            "compid 1), 77 received from its autopilot, none accepted: 77 rejected as "
            "no_fix (within 1 km of lat = lon = 0") in err  # 23 came before the link locked
    assert "drone indoor: sysid 1 compid 1, 0 of 77 positions accepted" in out


def test_a_px4_log_with_only_local_positions_says_so(tmp_path, capsys):
    from daemon.mav.dialect import mavlink
    from tests.mavlink_fixtures import TlogWriter

    with TlogWriter(tmp_path / "px4.tlog") as w:
        for k in range(50):
            if k % 10 == 0:
                w.write(T0 + k / 10, mavlink.MAVLink_heartbeat_message(
                    2, mavlink.MAV_AUTOPILOT_PX4, 0, 0, 4, 3))
            w.write(T0 + k / 10 + 0.01, mavlink.MAVLink_local_position_ned_message(
                k * 100, k * 0.1, 0, -5, 1, 0, 0))
    code, _, err = run(capsys, "replay", tmp_path / "px4.tlog")
    assert code == 0
    assert "px4: nothing tracked: its tlog has no GLOBAL_POSITION_INT, only 50 " \
        "LOCAL_POSITION_NED" in err


def test_one_drone_and_no_zones_says_once_there_is_nothing_to_compare(tmp_path, capsys):
    path = others.write(tmp_path / "solo.tlog", head_on(duration_s=10)[:1], T0)
    code, out, err = run(capsys, "replay", path)
    assert code == 0 and err.count("nothing to compare it with") == 1
    assert "0 alerts" in out.splitlines()[-1]


def test_tlogs_recorded_apart_are_said_at_once_and_the_gap_costs_nothing(tmp_path, caplog):
    """A pair recorded 219 days apart: replay scanned every empty scan of the gap (half an
    hour), its progress bar at 0 %, and nothing said why."""
    a, b = head_on(duration_s=20)
    pa = others.write(tmp_path / "a.tlog", [a], T0)
    pb = others.write(tmp_path / "b.tlog", [b], T0 + 219 * DAY)
    scans = []
    with caplog.at_level("WARNING"):
        summary = replay([DroneLog("a", str(pa)), DroneLog("b", str(pb))], Config(),
                         on_scan=scans.append)
    assert "the tlogs' time ranges do not overlap (a.tlog 2026-12-11 14:40:00 to 14:40:20 " \
        "UTC, b.tlog 2027-07-18 14:40:00 to 14:40:20 UTC)" in caplog.text
    assert "--align first-fix" in caplog.text
    assert len(scans) < 500  # 40 s flown in all: 160 scans, not 75 million
    assert summary["alerts"] == 0


def test_align_first_fix_and_shift_fly_two_recordings_together(tmp_path, capsys):
    a, b = head_on(duration_s=24)
    pa = others.write(tmp_path / "a.tlog", [a], T0)
    pb = others.write(tmp_path / "b.tlog", [b], T0 + 3 * DAY + 0.5)
    code, out, err = run(capsys, "replay", pa, pb, "--align", "first-fix", "--json")
    assert code == 0, err
    assert alerts(lines(out), ("a", "b"))
    code, out, err = run(capsys, "replay", pa, pb, "--shift", f"b={-3 * DAY - 0.5}", "--json")
    assert code == 0 and alerts(lines(out), ("a", "b"))
    code, _, err = run(capsys, "replay", pa, pb, "--shift", "c=5")
    assert code == 2 and "--shift c=...: no drone of that name" in err


def test_a_damaged_start_is_replayed(tmp_path, capsys):
    a, b = head_on(duration_s=24)
    pa = others.write(tmp_path / "a.tlog", [a], T0)
    pa.write_bytes(b"\x00" * 2_900_000 + pa.read_bytes())  # one public log starts like this
    pb = others.write(tmp_path / "b.tlog", [b], T0)
    code, out, err = run(capsys, "replay", pa, pb, "--json")
    assert code == 0 and alerts(lines(out), ("a", "b"))
    assert "2900000 bytes before its first record skipped" in err


def test_verbose_after_the_subcommand(tmp_path, capsys):
    path = others.write(tmp_path / "solo.tlog", head_on(duration_s=5)[:1], T0)
    code, _, err = run(capsys, "replay", path, "-v")
    assert code == 0 and "INFO" in err and "listening to the autopilot" in err


def test_report_without_matplotlib_fails_before_replaying(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib: ImportError
    code, out, err = run(capsys, "replay", tmp_path / "nope.tlog", "--report", "r.html")
    assert code == 2 and out == "" and "--report needs matplotlib" in err


# --- evaluate ----------------------------------------------------------------------------


def test_evaluate_judges_a_swarm_log_as_an_encounter(tmp_path, capsys):
    folder = tmp_path / "swarm"
    folder.mkdir()
    others.write(folder / "field.tlog", head_on(duration_s=24), T0)
    code, out, err = run(capsys, "evaluate", folder, "--json")
    rows = lines(out)
    assert code == 0, err
    assert rows[0]["drones"] == ["field-1", "field-2"] and rows[0]["verdict"] == "hit"


def test_evaluate_refuses_tlogs_with_no_time_in_common_unless_aligned(tmp_path, capsys):
    folder = tmp_path / "apart"
    folder.mkdir()
    a, b = head_on(duration_s=24)
    others.write(folder / "a.tlog", [a], T0)
    others.write(folder / "b.tlog", [b], T0 + 219 * DAY)
    code, out, err = run(capsys, "evaluate", folder)
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert f"{folder}: its tlogs have no time in common" in err and 'align = "first-fix"' in err
    (folder / "expected.toml").write_text('align = "first-fix"\n')
    code, out, err = run(capsys, "evaluate", folder, "--json")
    assert code == 0, err and lines(out)[0]["verdict"] == "hit"


def test_a_drone_never_tracked_is_untracked_and_fails_ci(tmp_path, capsys):
    """evaluate called a pair 'quiet; all good' when one of its drones was never tracked:
    a CI gate that passed on broken data."""
    folder = tmp_path / "blind"
    folder.mkdir()
    a, b = head_on(duration_s=24)
    b.gps_fix_s = 99.0  # bravo's GPS never fixes: every position near 0/0
    others.write(folder / "a.tlog", [a], T0)
    others.write(folder / "b.tlog", [b], T0)
    junit = tmp_path / "junit.xml"
    code, out, err = run(capsys, "evaluate", folder, "--json", "--junit", junit)
    rows = lines(out)
    assert code == 1 and rows[0]["verdict"] == "untracked" and not rows[-1]["passed"]
    assert rows[-1]["verdicts"]["untracked"] == 1
    assert '<failure type="untracked"' in junit.read_text()
    code, out, _ = run(capsys, "evaluate", folder)
    assert code == 1 and "all good" not in out and "untracked" in out


def test_the_live_service_names_a_drone_of_which_no_position_is_accepted(caplog):
    from daemon.config import config_from_dict
    from daemon.mav.units import plot_from_global_position_int
    from daemon.service.live import BLIND_CHECK_SCANS, Service
    from tests.mavlink_fixtures import gpi

    config = config_from_dict({"drones": [{"name": "a", "url": "udpin:127.0.0.1:9"}]})
    service = Service(config)
    for k in range(60):
        service.loop.feed("a", plot_from_global_position_int(gpi(1000 + k * 100,
                                                                 lat_lon=(k, k))), T0 + k / 10)
    with caplog.at_level("WARNING"):
        for _ in range(2 * BLIND_CHECK_SCANS):
            service._scan()
    assert caplog.text.count("a: nothing tracked: 60 positions") == 1
    assert "60 rejected as no_fix" in caplog.text
