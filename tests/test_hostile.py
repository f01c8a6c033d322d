"""Hostile input on the live links: a real encounter streamed to `uav-stca run`
while the same UDP ports are flooded with malformed and hostile frames.

Expected: the daemon stays up, the encounter's warning reaches both operators
in time, no other alert is raised, and the rejected frames are counted. And a
garbage datagram costs nothing but itself: every valid position reaches the
tracker, flood or not.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pymap3d
import pytest

from daemon.mav.signing import signing_key
from daemon.offline.demo import head_on_cpa_unix
from daemon.offline.demo import players as head_on_players
from tests.hostile import Flood, Hostile
from tests.live_helpers import ServiceThread, SyntheticVehicle, free_udp_port
from tests.mavlink_fixtures import ORIGIN

pytestmark = pytest.mark.slow  # daemons and vehicles on loopback, in real time

ROOT = Path(__file__).resolve().parent.parent
CPA = head_on_cpa_unix()
SCAN_S = 0.25
CENTRE = (-353632000, 1491652000, 589040)  # where the two drones meet


def players(ports, before_s=16.0, after_s=6.0):
    return head_on_players(ports, before_s, after_s)


def for_unsigned_link(h: Hostile) -> Hostile:
    # Unsigned links cannot tell a spoofed frame with the autopilot's own ids from
    # the autopilot (SECURITY.md): badly signed frames belong to the signing test.
    h.kinds.remove(h.badly_signed)
    return h


@pytest.fixture(scope="module")
def flooded(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("hostile")
    ports = [free_udp_port(), free_udp_port()]
    config = tmp / "uav-stca.toml"
    config.write_text(f"""
[scan]
interval_s = {SCAN_S}
[[drones]]
name = "drone1"
url = "udpin:127.0.0.1:{ports[0]}"
[[drones]]
name = "drone2"
url = "udpin:127.0.0.1:{ports[1]}"
""")
    proc = subprocess.Popen([sys.executable, "-m", "daemon.cli", "run", "--config", str(config),
                             "--json", "--no-dashboard"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONPATH=str(ROOT)))
    floods = [Flood(("127.0.0.1", port),
                    for_unsigned_link(Hostile(sysid=i + 1, near=CENTRE, seed=i)), 500.0)
              for i, port in enumerate(ports)]
    for f in floods:
        f.start()  # the flood is on before the autopilots are heard
    time.sleep(1.0)
    vehicles = players(ports)
    start = time.time() + 0.2
    for v in vehicles:
        v.start(at_wall=start)
    for v in vehicles:
        v.done.wait(60)
    time.sleep(3.0)
    alive = proc.poll() is None
    for f in floods:
        f.stop()
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=20)
    for v in vehicles:
        v.stop()
    return {"alive": alive, "code": proc.returncode, "stderr": err, "floods": floods,
            "events": [json.loads(line) for line in out.splitlines()], "players": vehicles}


def test_daemon_stays_up_under_the_flood(flooded):
    assert flooded["alive"] and flooded["code"] == 0, flooded["stderr"][-3000:]
    assert sum(sum(f.sent.values()) for f in flooded["floods"]) > 10_000


def test_the_encounter_raises_exactly_its_own_alerts(flooded):
    alerts = [e for e in flooded["events"] if e["event"] in ("alert", "clear")
              and e.get("change") != "updated"]  # updated: the advice changed (guidance)
    assert [(e["event"], e.get("change") or e.get("reason"), e["level"]) for e in alerts] == [
        ("alert", "raised", "caution"), ("alert", "escalated", "warning"),
        ("clear", "resolved", "warning")]
    assert all(e["drones"] == ["drone1", "drone2"] for e in alerts)
    warning = alerts[1]
    assert warning["time_unix_s"] < cpa_wall(flooded) - 3.0


def cpa_wall(flooded):
    return flooded["players"][0].wall_time_of(CPA)


def test_the_warning_reaches_both_operators_in_time(flooded):
    warning = next(e for e in flooded["events"] if e["event"] == "alert"
                   and e["level"] == "warning")
    for player, other in zip(flooded["players"], ("drone2", "drone1")):
        got = [r for r in player.statustexts() if r.msg.text.startswith(f"CONFLICT {other}")]
        assert got, f"no CONFLICT {other} at {other}'s partner"
        assert got[0].arrival_s - warning["time_unix_s"] <= SCAN_S + 0.05


def test_rejected_frames_are_counted_by_reason(flooded):
    summary = flooded["events"][-1]
    assert summary["event"] == "summary"
    rejected, ignored = summary["rejected"], summary["ignored"]
    assert rejected["bad_frame"] > 1000  # truncated, bit-flipped, bad CRC, random bytes
    assert rejected["out_of_range"] > 100  # lat 91, alt -1e6 m, INT32 extremes, 424 m/s
    assert rejected["no_fix"] > 50
    assert ignored["other_source"] > 100  # the stranger
    assert "stopped:" in flooded["stderr"] and "bad_frame" in flooded["stderr"]


def count_plots_delivered(flood: bool) -> tuple[int, int]:
    """(GLOBAL_POSITION_INT sent by drone1's player, plots its track accepted)."""
    ports = [free_udp_port(), free_udp_port()]
    doc = {"drones": [{"name": "drone1", "url": f"udpin:127.0.0.1:{ports[0]}", "sysid": 1,
                       "compid": 1},
                      {"name": "drone2", "url": f"udpin:127.0.0.1:{ports[1]}", "sysid": 2,
                       "compid": 1}],
           "scan": {"interval_s": SCAN_S}}
    hostile = for_unsigned_link(Hostile(sysid=1, near=CENTRE, seed=7))
    hostile.kinds.remove(hostile.absurd_values)  # those are GLOBAL_POSITION_INT too
    floods = [Flood(("127.0.0.1", ports[0]), hostile, 1000.0)] if flood else []
    with ServiceThread(doc) as st:
        for f in floods:
            f.start()
        vehicles = players(ports, before_s=12.0, after_s=-4.0)
        for v in vehicles:
            v.start()
        for v in vehicles:
            v.done.wait(30)
        time.sleep(0.5)
        for f in floods:
            f.stop()
        track = st.service.loop.tracker.tracks["drone1"]
        plots = track.plots + track.rejected
    sent = sum(1 for _, frame in vehicles[0].frames if frame[7:10] == b"\x21\x00\x00")
    for v in vehicles:
        v.stop()
    return sent, plots


def test_a_garbage_datagram_costs_nothing_but_itself():
    sent_quiet, quiet = count_plots_delivered(flood=False)
    sent_flood, flooded = count_plots_delivered(flood=True)
    assert sent_quiet == sent_flood > 50
    assert quiet == sent_quiet
    assert flooded == sent_flood


def test_with_signing_a_spoofing_flood_with_the_drones_own_ids_changes_nothing():
    """Badly signed frames carrying the autopilot's own sysid/compid and a position
    1 m from the other drone: dropped and counted, no alert but the encounter's."""
    key_text = "hangar-7 secret"
    ports = [free_udp_port(), free_udp_port()]
    doc = {"drones": [{"name": "alpha", "url": f"udpin:127.0.0.1:{ports[0]}",
                       "signing_key": key_text, "require_signed": True},
                      {"name": "bravo", "url": f"udpin:127.0.0.1:{ports[1]}"}],
           "scan": {"interval_s": 0.1}}
    # alpha hovers 40 m from bravo (no conflict); the spoofer puts "alpha" on top of bravo.
    a = SyntheticVehicle(("127.0.0.1", ports[0]), (0, 0, 10), (0, 0, 0), sysid=1,
                         signer=signing_key(key_text))
    b = SyntheticVehicle(("127.0.0.1", ports[1]), (40, 0, 10), (0, 0, 0), sysid=2)
    lat, lon, alt = pymap3d.enu2geodetic(40.0, 1.0, 10.0, *ORIGIN)
    spoof = Hostile(sysid=1, near=(round(lat * 1e7), round(lon * 1e7), round(alt * 1000)))
    spoof.kinds = [spoof.badly_signed, spoof.absurd_values, spoof.bit_flipped]
    flood = Flood(("127.0.0.1", ports[0]), spoof, 300.0)
    with ServiceThread(doc) as st:
        a.start(), b.start(), flood.start()
        time.sleep(5.0)
        flood.stop(), a.stop(), b.stop()
        counts = st.service.links["alpha"].counts
        assert counts["bad_signature"] > 200
        track = st.service.loop.tracker.tracks["alpha"]
        assert track.plots > 20, (dict(counts), track.rejected_by)
    assert not [e for e in st.events() if e.event == "alert"]
