"""`uav-stca demo` end to end: the real daemon on two simulated drones over
loopback UDP, as a new user first runs it (a subprocess, as installed)."""

import json
import os
import pty
import re
import select
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
ENV = dict(os.environ, PYTHONPATH=str(ROOT))
CMD = [sys.executable, "-m", "daemon.cli", "demo"]


@pytest.mark.live
def test_demo_json_prints_an_alert_and_its_clear_and_exits_0():
    proc = subprocess.run(CMD + ["--duration", "60", "--no-dashboard", "--json"],
                          capture_output=True, text=True, timeout=90, env=ENV)
    assert proc.returncode == 0, proc.stderr[-2000:]
    events = [json.loads(line) for line in proc.stdout.splitlines()]
    kinds = [e["event"] for e in events]
    assert "alert" in kinds and "clear" in kinds
    assert kinds.index("alert") < kinds.index("clear")
    alerts = [e for e in events if e["event"] == "alert" and "zone" not in e]
    assert {e["level"] for e in alerts} == {"caution", "warning"}
    assert all(e["drones"] == ["drone1", "drone2"] for e in alerts)
    clear = next(e for e in events if e["event"] == "clear" and "zone" not in e)
    assert clear["reason"] == "resolved"
    # ... and the parked aircraft's obstacle warning, for drone1 alone, before its clear.
    obstacle = [e for e in events if e.get("zone") == "aircraft"]
    assert [e["event"] for e in obstacle][-1] == "clear"
    assert any(e["event"] == "alert" and e["level"] == "warning" and e["drones"] == ["drone1"]
               and e["zone_kind"] == "obstacle" and e["time_to_entry_s"] > 0 for e in obstacle)
    assert "to drone1's operator: OBSTACLE aircraft" in proc.stderr
    assert "to drone2's operator: OBSTACLE" not in proc.stderr
    assert kinds[-1] == "summary" and events[-1]["active_at_end"] == []
    # The operators were told, on their own links (the log says what was sent).
    assert "to drone1's operator: CONFLICT drone2" in proc.stderr
    assert "to drone2's operator: CONFLICT drone1" in proc.stderr


@pytest.mark.live
def test_demo_shows_the_dashboard_with_an_alert_on_a_terminal():
    pid, fd = pty.fork()
    if pid == 0:  # the child: the demo on a pseudo-terminal of 100x30
        os.environ.update(ENV, COLUMNS="100", LINES="30", TERM="xterm-256color")
        os.execv(sys.executable, CMD + ["--duration", "32"])
    out = bytearray()
    end = time.time() + 60
    while time.time() < end:
        ready, _, _ = select.select([fd], [], [], 0.5)
        if ready:
            try:
                data = os.read(fd, 65536)
            except OSError:  # the child closed the terminal
                break
            if not data:
                break
            out += data
    _, status = os.waitpid(pid, 0)
    screen = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", out.decode("utf-8", "replace"))
    assert os.waitstatus_to_exitcode(status) == 0, screen[-2000:]
    assert "plan, north up" in screen and "alerts, newest first" in screen
    assert "WARNING" in screen and "drone1/drone2" in screen  # header and alert log
    assert "CONFLICT" in screen and "operator:" in screen  # what was sent, in the log
    assert "demo:" in screen and "alerts raised" in screen
