"""uav-stca's MAVProxy module (issue 40): `module load uav_stca` shows the daemon's alerts in
MAVProxy's console, in their colour, speaks them where speech is on, and lists what is up
(`uav_stca status`). The module in a MAVProxy of its own making here; and a real MAVProxy
(mavproxy.py, as constraints.txt pins it) fed by a scripted autopilot over loopback UDP,
its console read. The flight on ArduCopter SITL the issue asks for is not here yet."""

import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("MAVProxy")

from alerts.mavproxy_module import AlertBook, UavStcaModule, colour_of, parse  # noqa: E402
from daemon.mav.dialect import mavlink  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
MAVPROXY = shutil.which("mavproxy.py") or str(Path(sys.executable).parent / "mavproxy.py")
CONFLICT = "CONFLICT drone2 7s 69m 2 o'clock level"


@pytest.mark.parametrize("text, prefix, subject", [
    (CONFLICT, "CONFLICT", "drone2"),
    ("CAUTION bravo 14s 40m 12 o'clock 2m above", "CAUTION", "bravo"),
    ("CLEAR drone2 3m apart", "CLEAR", "drone2"),
    ("CLEAR drone2: no longer tracked", "CLEAR", "drone2"),
    ("ZONE paint bay 5s", "ZONE", "paint bay"),
    ("OBSTACLE fuselage NOW", "OBSTACLE", "fuselage"),
    ("CLEAR paint bay", "CLEAR", "paint bay"),
    ("LOW 1.2m in 3s", "LOW", "LOW"),
    (f"{CONFLICT} ADVISE CLIMB TO 9m", "CONFLICT", "drone2"),
])
def test_each_daemon_text_is_told_by_what_it_is_about(text, prefix, subject):
    assert parse(text) == (prefix, subject)


def test_colours_say_how_urgent():
    assert colour_of("CONFLICT", mavlink.MAV_SEVERITY_CRITICAL) == "red"
    assert colour_of("CAUTION", mavlink.MAV_SEVERITY_WARNING) == "orange"
    assert colour_of("CLEAR", mavlink.MAV_SEVERITY_WARNING) == "green"
    assert colour_of("ADVISE", mavlink.MAV_SEVERITY_CRITICAL) == "blue"


def test_the_book_keeps_what_is_up_until_its_clear():
    book = AlertBook()
    book.on_text(CONFLICT, 100.0)
    book.on_text("ADVISE CLIMB TO 9m", 100.0)
    book.on_text("ZONE paint bay 5s", 101.0)
    assert book.lines(103.0) == [
        f"uav-stca: drone2: {CONFLICT} / ADVISE CLIMB TO 9m (3 s ago)",
        "uav-stca: paint bay: ZONE paint bay 5s (2 s ago)"]
    book.on_text("CLEAR drone2 3m apart", 104.0)
    book.on_text("CLEAR paint bay", 104.0)
    assert book.lines(105.0) == ["uav-stca: no alert up"]


class Console:
    def __init__(self):
        self.lines = []

    def writeln(self, text, fg="black", bg="white"):
        self.lines.append((text, fg))


class Settings:
    pass


class MpState:
    """What MAVProxy's mpstate gives a module that this one uses."""

    def __init__(self, speech=None):
        self.console, self.settings = Console(), Settings()
        if speech is not None:
            self.settings.speech = speech
        self.public_modules, self.multi_instance, self.instance_count = {}, {}, {}
        self.command_map, self.completions = {}, {}
        self.said = []
        self.functions = type("F", (), {"say": lambda _, text, priority="": self.said.append(
            text)})()

    def module(self, name):
        return self.public_modules.get(name)


def statustext(text, sysid=1, compid=196, severity=mavlink.MAV_SEVERITY_CRITICAL):
    msg = mavlink.MAVLink_statustext_message(severity, text.encode())
    return mavlink.MAVLink(None).parse_char(msg.pack(mavlink.MAVLink(None, sysid, compid)))


@pytest.mark.parametrize("speech", [None, 0, 1])
def test_the_module_prints_the_daemons_texts_in_colour_and_speaks_them_where_speech_is_on(
        speech):
    mp = MpState(speech)
    module = UavStcaModule(mp)
    module.mavlink_packet(statustext("PreArm: Need Position Estimate", compid=1))
    module.mavlink_packet(statustext(CONFLICT))
    module.mavlink_packet(statustext("CLEAR drone2 3m apart", sysid=250,
                                     severity=mavlink.MAV_SEVERITY_WARNING))
    assert mp.console.lines == [(f"uav-stca: {CONFLICT}", "red"),
                                ("uav-stca: CLEAR drone2 3m apart", "green")]
    assert mp.said == ([CONFLICT, "CLEAR drone2 3m apart"] if speech else [])
    mp.console.lines.clear()
    mp.command_map["uav_stca"][0](["status"])
    assert mp.console.lines == [("uav-stca: no alert up", "black")]


class Autopilot:
    """A scripted ArduCopter on UDP: HEARTBEATs from 1/1 at 1 Hz, and the daemon's texts
    from 1/196, as ArduPilot forwards them to its ground station."""

    def __init__(self, port):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.target = ("127.0.0.1", port)
        self.autopilot = mavlink.MAVLink(None, 1, 1)
        self.daemon = mavlink.MAVLink(None, 1, 196)

    def beat(self):
        hb = mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_QUADROTOR,
                                              mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 5,
                                              mavlink.MAV_STATE_STANDBY, 3)
        self.sock.sendto(hb.pack(self.autopilot), self.target)

    def say(self, text, severity=mavlink.MAV_SEVERITY_CRITICAL):
        msg = mavlink.MAVLink_statustext_message(severity, text.encode())
        self.sock.sendto(msg.pack(self.daemon), self.target)


def console_of(tmp_path, load: bool) -> str:
    """What MAVProxy's console printed while the scripted autopilot raised and cleared a
    conflict; with the module loaded or not."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = tmp_path / f"console-{load}.txt"
    cmd = "module load uav_stca" if load else "set moddebug 0"
    env = dict(os.environ, PYTHONPATH=str(ROOT))  # as an installed uav-stca would be
    with open(out, "w") as f:
        proxy = subprocess.Popen(
            [sys.executable, MAVPROXY, f"--master=udpin:127.0.0.1:{port}", "--non-interactive",
             "--nowait", f"--state-basedir={tmp_path}", "--default-modules=link",
             f"--cmd={cmd}"], stdin=subprocess.DEVNULL, stdout=f, stderr=subprocess.STDOUT,
            cwd=tmp_path, env=env)
        ap = Autopilot(port)
        try:
            for k in range(12):
                ap.beat()
                if k == 6:
                    ap.say(CONFLICT)
                if k == 9:
                    ap.say("CLEAR drone2 3m apart", mavlink.MAV_SEVERITY_WARNING)
                time.sleep(0.5)
        finally:
            proxy.terminate()
            proxy.wait(10)
    return out.read_text()


@pytest.mark.slow
@pytest.mark.skipif(not Path(MAVPROXY).exists(), reason="mavproxy.py not installed")
def test_in_a_real_mavproxy_the_module_shows_the_conflict_and_the_clear_the_console_does_not(
        tmp_path):
    shown = console_of(tmp_path, load=True)
    assert "Loaded module uav_stca" in shown, shown
    assert f"uav-stca: {CONFLICT}" in shown and "uav-stca: CLEAR drone2 3m apart" in shown
    assert shown.index(CONFLICT) < shown.index("CLEAR drone2")
    # Without the module the console prints neither (MAVProxy's link module prints a
    # STATUSTEXT only from the vehicle's own component), as measured on SITL for issue 40.
    plain = console_of(tmp_path, load=False)
    assert "CONFLICT" not in plain and "CLEAR drone2" not in plain, plain


def test_the_other_drone_the_daemon_reports_is_drawn_where_the_map_is_loaded(monkeypatch):
    """ADSB_VEHICLE from the daemon's component: an icon at its position and heading on
    MAVProxy's map (here a stand-in for the map module, which needs wx); none without a map,
    and the autopilot's own traffic is left to MAVProxy's adsb module."""
    import types

    drawn = []
    slipmap = types.SimpleNamespace(
        SlipIcon=lambda key, latlon, icon, **kw: (key, latlon, icon, kw["rotation"]))
    monkeypatch.setitem(sys.modules, "MAVProxy.modules.mavproxy_map",
                        types.SimpleNamespace(mp_slipmap=slipmap))
    mp = MpState()
    module = UavStcaModule(mp)
    adsb = mavlink.MAVLink_adsb_vehicle_message(
        2, -353632000, 1491652000, 0, 589000, 9000, 500, 0, b"drone2", 14, 1, 0x1FF, 0)

    def frame(compid):
        return mavlink.MAVLink(None).parse_char(adsb.pack(mavlink.MAVLink(None, 1, compid)))

    module.mavlink_packet(frame(196))  # no map loaded: nothing drawn, nothing fails
    mp.public_modules["map"] = types.SimpleNamespace(map=types.SimpleNamespace(
        add_object=drawn.append, icon=lambda name: name))
    module.mavlink_packet(frame(1))
    module.mavlink_packet(frame(196))
    assert drawn == [("uav_stca:drone2", (-35.3632, 149.1652), "redplane.png", 90.0)]
