"""The live daemon end to end over loopback UDP, as a site runs it.

Two vehicle processes play the recorded SITL head-on encounter at recorded
pace into `uav-stca run` (a real subprocess, with sd_notify); each vehicle's
socket records what the daemon sends back, which is what the autopilot would
forward to its operator's ground station.
"""

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from daemon.offline.demo import head_on_cpa_unix
from daemon.offline.demo import players as head_on_players
from tests.live_helpers import free_udp_port

pytestmark = pytest.mark.slow  # daemons and vehicles on loopback, in real time

ROOT = Path(__file__).resolve().parent.parent
SCAN_S = 0.25


def notify_messages(sock, until, timeout_s):
    """Read sd_notify datagrams until one contains `until` (returns all read)."""
    got = []
    end = time.time() + timeout_s
    while time.time() < end:
        sock.settimeout(max(0.01, end - time.time()))
        try:
            got.append(sock.recv(4096).decode())
        except (TimeoutError, BlockingIOError):
            break
        if until in got[-1]:
            break
    return got


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("live")
    ports = [free_udp_port(), free_udp_port()]
    events_file = tmp / "events.jsonl"
    config = tmp / "uav-stca.toml"
    config.write_text(f"""
[scan]
interval_s = {SCAN_S}
[output]
collision = true
adsb_vehicle = true
[service]
events_file = "{events_file}"
[[drones]]
name = "drone1"
url = "udpin:127.0.0.1:{ports[0]}"
[[drones]]
name = "drone2"
url = "udpin:127.0.0.1:{ports[1]}"
""")
    notify_path = str(tmp / "notify.sock")
    notify = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    notify.bind(notify_path)
    env = dict(os.environ, NOTIFY_SOCKET=notify_path, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "daemon.cli", "run", "--config", str(config),
                             "--json", "--no-dashboard"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env=env, text=True)
    ready = notify_messages(notify, "READY=1", 20)
    cpa = head_on_cpa_unix()
    players = head_on_players(ports, before_s=16.0, after_s=6.0)
    start = time.time() + 0.2
    for p in players:
        p.start(at_wall=start)
    for p in players:
        p.done.wait(60)
    time.sleep(1.5)
    proc.send_signal(signal.SIGHUP)
    reload = notify_messages(notify, "READY=1", 10)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=20)
    stopping = notify_messages(notify, "STOPPING=1", 2)
    for p in players:
        p.stop()
    notify.close()
    return {
        "events": [json.loads(line) for line in out.splitlines()],
        "stderr": err, "code": proc.returncode, "players": players, "cpa": cpa,
        "ready": ready, "reload": reload, "stopping": stopping,
        "events_file": events_file,
    }


def by_drone(live):
    return {"drone1": live["players"][0], "drone2": live["players"][1]}


def test_warning_reaches_both_operators_within_a_scan_plus_50ms(live):
    warnings = [e for e in live["events"] if e["event"] == "alert" and e["level"] == "warning"
                and e["change"] != "updated"]  # updated: the advice changed (guidance)
    assert len(warnings) == 1, live["events"]
    raised_at = warnings[0]["time_unix_s"]
    assert raised_at < live["players"][0].wall_time_of(live["cpa"])  # before the CPA
    for me, player in by_drone(live).items():
        other = "drone2" if me == "drone1" else "drone1"
        conflict = [r for r in player.statustexts() if r.msg.text.startswith("CONFLICT")]
        assert conflict, f"{me}'s operator got no CONFLICT"
        first = conflict[0]
        assert first.arrival_s - raised_at <= SCAN_S + 0.05
        assert first.arrival_s >= raised_at - 0.01
        text = first.msg.text
        assert text.split()[1] == other and len(text) < 50
        assert first.msg.severity == 2  # MAV_SEVERITY_CRITICAL: QGC pops it up


def test_statustext_names_direction_distance_and_height(live):
    text = next(r.msg.text for r in live["players"][0].statustexts()
                if r.msg.text.startswith("CONFLICT"))
    # Head-on: drone2 dead ahead of drone1 at the same height.
    assert "12 o'clock" in text and text.endswith("level")
    assert text.split()[2].endswith("s") and text.split()[3].endswith("m")


def test_clear_follows_and_names_the_other_drone(live):
    for me, player in by_drone(live).items():
        other = "drone2" if me == "drone1" else "drone1"
        texts = [r.msg.text for r in player.statustexts()]
        assert any(t.startswith(f"CLEAR {other}") for t in texts), texts
        last_conflict = max(i for i, t in enumerate(texts) if t.startswith("CONFLICT"))
        assert any(t.startswith("CLEAR") for t in texts[last_conflict:])
    assert [e["event"] for e in live["events"]].count("clear") == 1


def test_statustext_source_identity_is_the_vehicle_with_the_daemon_compid(live):
    for sysid, player in ((1, live["players"][0]), (2, live["players"][1])):
        for r in player.statustexts():
            assert (r.msg.get_srcSystem(), r.msg.get_srcComponent()) == (sysid, 196)


def test_collision_and_adsb_vehicle_when_enabled(live):
    p1 = live["players"][0]
    collisions = [r.msg for r in p1.received if r.msg.get_type() == "COLLISION"]
    assert any(c.threat_level == 2 and c.action == 1 for c in collisions)  # HIGH, REPORT
    adsb = [r.msg for r in p1.received if r.msg.get_type() == "ADSB_VEHICLE"]
    assert adsb and adsb[0].callsign == "drone2"


def test_daemon_heartbeats_and_never_commands(live):
    for player in live["players"]:
        kinds = {r.msg.get_type() for r in player.received}
        assert kinds <= {"HEARTBEAT", "STATUSTEXT", "COLLISION", "ADSB_VEHICLE"}, kinds
        beats = [r for r in player.received if r.msg.get_type() == "HEARTBEAT"]
        assert beats[0].msg.type == 18 and beats[0].msg.autopilot == 8  # onboard controller
        span = beats[-1].arrival_s - beats[0].arrival_s
        assert len(beats) - 1 == pytest.approx(span, abs=2)  # 1 Hz


def test_sd_notify_ready_reload_and_clean_sigterm(live):
    assert any("READY=1" in m for m in live["ready"])
    assert any("RELOADING=1" in m for m in live["reload"])
    assert any("READY=1" in m for m in live["reload"])
    assert any("STOPPING=1" in m for m in live["stopping"])
    assert live["code"] == 0, live["stderr"]
    assert "configuration reloaded" in live["stderr"]


def test_event_file_is_intact_and_matches_stdout(live):
    lines = live["events_file"].read_text().splitlines()
    *events, summary = live["events"]
    assert [json.loads(line) for line in lines] == events
    assert summary["event"] == "summary" and summary["alerts"] >= 1
    assert lines and all(line.startswith('{"event": ') for line in lines)
