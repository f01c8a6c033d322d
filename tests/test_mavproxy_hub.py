"""MAVProxy as the site's hub, between a vehicle and the daemon (a real
mavproxy.py process over loopback UDP).

Topology: vehicle --udp--> MAVProxy master; MAVProxy --out--> daemon and
--out--> the operator's ground station. MAVProxy forwards what arrives on an
--out only to its master, so the daemon's STATUSTEXT reaches the vehicle (and
MAVProxy's tlog) but not a ground station on another --out. ArduPilot does not
send a broadcast back on the link it came from, so with this topology the
operator does not see the alert; the compatibility table (docs/guide/run.md) says so and
what to do instead. This test pins down that behaviour.
"""

import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymavlink import mavutil

from tests.live_helpers import ServiceThread, SyntheticVehicle, free_udp_port

MAVPROXY = shutil.which("mavproxy.py") or str(Path(sys.executable).parent / "mavproxy.py")
pytestmark = [pytest.mark.slow, pytest.mark.skipif(not Path(MAVPROXY).exists(),
                                reason="mavproxy.py not installed (pip install mavproxy)")]


class Endpoint:
    """A ground station's UDP port: records every MAVLink message that arrives."""

    def __init__(self, port):
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}")

    def drain(self):
        got = []
        while (msg := self.conn.recv_match(blocking=False)) is not None:
            got.append(msg)
        return got


def tlog_messages(path):
    conn = mavutil.mavlink_connection(str(path))
    got = []
    while (msg := conn.recv_match()) is not None:
        got.append(msg)
    return got


def test_mavproxy_hub_forwards_the_alert_to_the_vehicle_not_to_other_outs(tmp_path):
    master, to_daemon, to_gcs, bravo_port = (free_udp_port() for _ in range(4))
    gcs = Endpoint(to_gcs)
    tlog = tmp_path / "mavproxy.tlog"
    proxy = subprocess.Popen(
        [sys.executable, MAVPROXY, f"--master=udpin:127.0.0.1:{master}",
         f"--out=udpout:127.0.0.1:{to_daemon}", f"--out=udpout:127.0.0.1:{to_gcs}",
         "--daemon", "--non-interactive", "--nowait", f"--logfile={tlog}",
         "--cmd=set flushlogs 1",  # the tlog written as it goes: read before MAVProxy stops
         f"--state-basedir={tmp_path}", "--default-modules=link"],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        cwd=tmp_path)
    doc = {"drones": [{"name": "alpha", "url": f"udpin:127.0.0.1:{to_daemon}"},
                      {"name": "bravo", "url": f"udpin:127.0.0.1:{bravo_port}"}],
           "scan": {"interval_s": 0.1}}
    alpha = SyntheticVehicle(("127.0.0.1", master), (-60, 0, 10), (6, 0, 0), sysid=1)
    bravo = SyntheticVehicle(("127.0.0.1", bravo_port), (60, 0, 10), (-6, 0, 0), sysid=2)
    gcs_seen = []
    try:
        time.sleep(2.0)  # MAVProxy starting up
        with ServiceThread(doc) as st:
            alpha.start(), bravo.start()
            raised = st.wait_for(lambda: any(e.event == "alert" for e in st.events()), 15)
            time.sleep(1.5)  # let the alert's STATUSTEXT travel and repeat
            gcs_seen = gcs.drain()
            alpha.stop(), bravo.stop()
        assert raised, "the encounter through MAVProxy raised no alert"
        # MAVProxy writes its tlog from a queue: wait for the alert to be in it before MAVProxy
        # is stopped (CI once found the tlog without it, where the vehicle had it).
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline and not any(
                m.get_type() == "STATUSTEXT" and m.text.startswith("CONFLICT bravo")
                for m in tlog_messages(tlog)):
            time.sleep(0.5)
    finally:
        proxy.terminate()
        proxy.wait(10)

    # The daemon's alert went through MAVProxy to the vehicle...
    assert any(t.startswith("CONFLICT bravo") for t in alpha.texts())
    # ...and MAVProxy's own tlog recorded it, from the daemon's identity.
    logged = [m for m in tlog_messages(tlog) if m.get_type() == "STATUSTEXT"]
    assert any(m.text.startswith("CONFLICT bravo") for m in logged)
    assert {(m.get_srcSystem(), m.get_srcComponent()) for m in logged} == {(1, 196)}
    # The ground station on the other --out saw the vehicle's telemetry but not the alert.
    types = {m.get_type() for m in gcs_seen}
    assert "GLOBAL_POSITION_INT" in types
    assert not [m for m in gcs_seen if m.get_type() == "STATUSTEXT"
                and m.text.startswith("CONFLICT")]
