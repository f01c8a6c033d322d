"""uav-stca's alerts in MAVProxy (issue 40): `module load uav_stca` in MAVProxy, with
uav-stca installed in MAVProxy's Python (the top-level `uav_stca` is this module's name
there).

MAVProxy's console prints a STATUSTEXT only from the vehicle's autopilot (its primary
sysid and component), so the daemon's texts, from its component 196, reach the tlog but
not the operator's eyes. This module reads what already arrives and sends nothing:

- each STATUSTEXT from component 196 (any sysid: the daemon's identity may be its own) is
  printed in the alert's colour (red: a conflict, an obstacle, a zone, the safe height;
  orange: a caution; green: a clear; blue: advice) and spoken through MAVProxy's `say`
  where the speech module is loaded and on (it prints what it says too);
- the other drone the daemon reports (ADSB_VEHICLE from component 196) is drawn on the map
  where the map module is loaded;
- `uav_stca status` lists the alerts up: each subject (the other drone, the zone, LOW) with
  its latest text and how long ago it came.
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass

from MAVProxy.modules.lib import mp_module

DAEMON_COMPID = 196
ALERT_PREFIXES = ("CONFLICT", "CAUTION", "OBSTACLE", "ZONE", "KEEP-IN", "LOW")
ADVICE_PREFIXES = ("ADVISE", "NO")  # NO RESOLUTION, BEST ...
COLOUR = {"CAUTION": "orange", "CLEAR": "green", "ADVISE": "blue", "NO": "blue"}
# Where a subject's words end in an alert or clear text (alerts.operator's formats).
_SUBJECT_END = re.compile(r"^(NOW|in|\d+s|\d+(\.\d+)?m|apart|ADVISE)$")


def parse(text: str) -> tuple[str, str]:
    """(prefix, subject) of a daemon text: `CONFLICT drone2 7s 69m ...` -> (CONFLICT,
    drone2); `ZONE paint bay 5s` -> (ZONE, paint bay); `CLEAR drone2: no longer tracked`
    -> (CLEAR, drone2); `LOW 1.2m in 3s` -> (LOW, LOW)."""
    words = text.split()
    if not words:
        return "", ""
    prefix, subject = words[0].rstrip(":"), []
    for w in words[1:]:
        if _SUBJECT_END.match(w):
            break
        if w.endswith(":"):
            subject.append(w[:-1])
            break
        subject.append(w)
    return prefix, " ".join(subject) or prefix


def colour_of(prefix: str, severity: int) -> str:
    """The console colour of a daemon text: by what it says, else by its MAV_SEVERITY."""
    if prefix in COLOUR:
        return COLOUR[prefix]
    return "red" if severity <= 2 else "orange" if severity <= 4 else "black"


@dataclass
class Up:
    text: str
    since_s: float


class AlertBook:
    """The alerts up, by subject: an alert text puts one up (or updates it), a CLEAR of
    the same subject takes it down; advice is kept with the alert it came with."""

    def __init__(self):
        self.up: dict[str, Up] = {}
        self._last_subject: str | None = None

    def on_text(self, text: str, now_s: float):
        prefix, subject = parse(text)
        if prefix in ALERT_PREFIXES:
            self.up[subject] = Up(text, now_s)
            self._last_subject = subject
        elif prefix == "CLEAR":
            self.up.pop(subject, None)
        elif prefix in ADVICE_PREFIXES and self._last_subject in self.up:
            alert = self.up[self._last_subject]
            if "ADVISE" not in alert.text and "RESOLUTION" not in alert.text:
                alert.text = f"{alert.text} / {text}"

    def lines(self, now_s: float) -> list[str]:
        if not self.up:
            return ["uav-stca: no alert up"]
        return [f"uav-stca: {subject}: {u.text} ({now_s - u.since_s:.0f} s ago)"
                for subject, u in sorted(self.up.items())]


class UavStcaModule(mp_module.MPModule):
    def __init__(self, mpstate):
        super().__init__(mpstate, "uav_stca", "uav-stca's alerts: console, speech, map",
                         multi_vehicle=True)
        self.book = AlertBook()
        self.add_command("uav_stca", self.cmd, "uav-stca's alerts", ["<status>"])

    def cmd(self, args):
        if args and args[0] == "status":
            for line in self.book.lines(time.time()):
                self.console.writeln(line)
            return
        self.console.writeln("usage: uav_stca status")

    def mavlink_packet(self, m):
        if m.get_srcComponent() != DAEMON_COMPID:
            return
        kind = m.get_type()
        if kind == "STATUSTEXT":
            self._statustext(m)
        elif kind == "ADSB_VEHICLE":
            self._traffic(m)

    def _statustext(self, m):
        text = m.text if isinstance(m.text, str) else m.text.decode(errors="replace")
        text = text.rstrip("\0")
        prefix, _ = parse(text)
        self.book.on_text(text, time.time())
        self.console.writeln(f"uav-stca: {text}", fg=colour_of(prefix, m.severity))
        if getattr(self.mpstate.settings, "speech", 0):  # the speech module loaded and on
            self.say(text)

    def _traffic(self, m):
        mp = self.module("map")
        if mp is None:
            return
        from MAVProxy.modules.mavproxy_map import mp_slipmap

        callsign = m.callsign if isinstance(m.callsign, str) else m.callsign.decode(
            errors="replace")
        key = f"uav_stca:{callsign.rstrip(chr(0)) or m.ICAO_address}"
        mp.map.add_object(mp_slipmap.SlipIcon(key, (m.lat * 1e-7, m.lon * 1e-7),
                                              mp.map.icon("redplane.png"), layer=3,
                                              rotation=m.heading * 0.01, follow=False))


def init(mpstate):
    """MAVProxy's entry point for `module load uav_stca`."""
    return UavStcaModule(mpstate)
