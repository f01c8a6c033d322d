"""`uav-stca replay` on synthetic tlogs: bad input, sources, lost tracks, N drones."""

import json

import pytest

from daemon.cli import main
from tests.mavlink_fixtures import TlogWriter, gpi, heartbeat, straight_flight

T0 = 1_797_000_000.0


def run(capsys, *argv):
    code = main(["replay", *map(str, argv)])
    out = capsys.readouterr()
    return code, out.out, out.err


def events_of(out):
    return [json.loads(line) for line in out.splitlines()]


def head_on(tmp_path, names=("alpha", "bravo")):
    a = straight_flight(tmp_path / f"{names[0]}.tlog", T0, (-60, 0, 10), (5, 0, 0), 20)
    b = straight_flight(tmp_path / f"{names[1]}.tlog", T0 + 0.03, (60, 1, 10), (-5, 0, 0), 20,
                        boot_offset_s=37.0)
    return a, b


def test_bare_files_are_named_after_their_stem(tmp_path, capsys):
    a, b = head_on(tmp_path)
    code, out, err = run(capsys, a, b, "--json")
    assert code == 0, err
    events = events_of(out)
    alert = next(e for e in events if e["event"] == "alert")
    assert alert["drones"] == ["alpha", "bravo"]
    assert events[-1]["event"] == "summary" and events[-1]["alerts"] >= 1


def test_missing_file_exits_2_with_one_line(tmp_path, capsys):
    code, out, err = run(capsys, tmp_path / "nope.tlog", "--json")
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and "cannot read" in err


def test_not_a_tlog_exits_2(tmp_path, capsys):
    junk = tmp_path / "notes.tlog"
    junk.write_text("this is a text file, not a telemetry log\n")
    code, _, err = run(capsys, junk)
    assert code == 2 and "not a tlog" in err and len(err.strip().splitlines()) == 1


def test_bad_flag_exits_2_with_one_line(tmp_path, capsys):
    a, b = head_on(tmp_path)
    for argv in (["--lookahead-s", "-3"], ["--shape", "sphere"], ["--horizontal-m", "x"],
                 ["--no-such-flag"]):
        try:
            code = main(["replay", str(a), str(b), *argv])
        except SystemExit as exc:  # argparse's own refusal
            code = exc.code
        err = capsys.readouterr().err
        assert code == 2, argv
        assert len(err.strip().splitlines()) == 1, err


def test_out_of_range_flag_names_the_key(tmp_path, capsys):
    a, b = head_on(tmp_path)
    code, _, err = run(capsys, a, b, "--lookahead-s", "0.1")
    assert code == 2 and "[model] lookahead_s = 0.1" in err and "[0.5, 300]" in err


def test_duplicate_names_are_refused(tmp_path, capsys):
    a, _ = head_on(tmp_path)
    code, _, err = run(capsys, f"x={a}", f"x={a}")
    assert code == 2 and "given twice" in err


def test_corrupt_frames_and_other_sources_are_counted_not_used(tmp_path, capsys):
    a, b = head_on(tmp_path)
    noisy = tmp_path / "noisy.tlog"
    data = a.read_bytes()
    with TlogWriter(noisy) as w:
        w.f.write(data)
        # Garbage, a truncated frame, and a stray vehicle 3 m from alpha's track.
        w.raw(T0 + 21, b"\xfd\x09\x00\x00\x00\x01\x01" + b"\xff" * 5)
        w.raw(T0 + 21.1, bytes(range(40)))
        w.write(T0 + 21.2, heartbeat(), sysid=7)
        w.write(T0 + 21.3, gpi(1000, east_m=50, north_m=3), sysid=7)
        w.write(T0 + 21.4, heartbeat(vehicle=False), sysid=255)
    code, out, _ = run(capsys, f"alpha={noisy}", f"bravo={b}", "--json")
    assert code == 0
    summary = events_of(out)[-1]
    assert summary["rejected"].get("bad_frame", 0) >= 1
    assert summary["ignored"]["other_source"] >= 3


def test_a_silent_link_is_reported_lost_and_its_alert_ended(tmp_path, capsys):
    # bravo stops sending at 8 s, mid-encounter (alert up): lost after stale_after_s.
    a = straight_flight(tmp_path / "alpha.tlog", T0, (-40, 0, 10), (5, 0, 0), 20)
    b = straight_flight(tmp_path / "bravo.tlog", T0, (40, 0, 10), (-5, 0, 0), 3)
    code, out, _ = run(capsys, a, b, "--json")
    assert code == 0
    events = events_of(out)
    kinds = [(e["event"], e.get("reason")) for e in events[:-1]]
    assert ("track_lost", None) in kinds
    lost = next(e for e in events if e["event"] == "track_lost")
    assert lost["drones"] == ["bravo"]
    assert lost["time_unix_s"] == pytest.approx(T0 + 3 + 3.0, abs=0.4)
    assert ("clear", "track_lost") in kinds


def test_three_drones_every_pair(tmp_path, capsys):
    a = straight_flight(tmp_path / "a.tlog", T0, (-50, 0, 10), (5, 0, 0), 15)
    b = straight_flight(tmp_path / "b.tlog", T0, (50, 0, 10), (-5, 0, 0), 15)
    c = straight_flight(tmp_path / "c.tlog", T0, (0, -50, 10), (0, 5, 0), 15)
    code, out, _ = run(capsys, a, b, c, "--json")
    assert code == 0
    pairs = {tuple(e["drones"]) for e in events_of(out) if e["event"] == "alert"}
    assert pairs == {("a", "b"), ("a", "c"), ("b", "c")}


def test_readable_output(tmp_path, capsys):
    a, b = head_on(tmp_path)
    code, out, _ = run(capsys, a, b)
    assert code == 0
    assert "WARNING" in out and "alpha / bravo" in out and out.splitlines()[-1].startswith(
        "summary:")
