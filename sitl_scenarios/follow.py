"""Operators who follow the daemon's advice (`run NAME --operators follow`, issue 38).

Each ground station reads what its own link brings (sitl_scenarios.relay hands it every
message the ground station receives): the drone's GLOBAL_POSITION_INT, and the daemon's
STATUSTEXT (its component 196, or its own sysid). On advice it acts as an operator would
with a ground station's guided commands:

- `ADVISE STOP`: hold where the drone comes to a stop (a position target where braking at
  the autopilot's default deceleration ends);
- `ADVISE CLIMB TO 9m` / `DESCEND TO 3m`: a position target there, at that height above
  home (the altitude a ground station shows: the daemon's texts give heights so);
- `ADVISE TURN 090` / `SLOW TO 1.0m/s`: a velocity along the course (at the present
  speed) or the present course (at that speed), sent again every VELOCITY_RESEND_S;
- `NO RESOLUTION, BEST ...`: the best manoeuvre it names;
- `ADVISE CONTINUE`: carry on as now (the mission, or the manoeuvre being flown);
- the warning's `CLEAR`: back to the mission, where it left it; a zone's (`CLEAR fuselage`,
  not `CLEAR drone2 30m apart`): the mission is left, as an operator leaves a leg that
  flies into the aircraft on the stand, and the drone lands where it holds (back on the
  mission it flew into the zone's warning again, stopped, and was cleared, for ever).

ArduPilot flies the targets in GUIDED, and the mission again in AUTO; PX4 holds and
repositions in Hold (DO_REPOSITION), flies a velocity in Offboard, and the mission again
in Mission mode. The daemon itself never commands: these are the operators.
"""

from __future__ import annotations

import asyncio
import json
import logging
import math
import re
import threading
import time
from collections import deque
from dataclasses import dataclass

log = logging.getLogger("uav_stca.follow")

DAEMON_COMPID = 196
VELOCITY_RESEND_S = 0.5  # ArduCopter drops a velocity after 3 s; PX4's Offboard needs > 2 Hz
BRAKE_MPS2 = 2.5  # where a stop ends: the autopilot's default braking (ArduCopter's)
ARDUCOPTER_AUTO, ARDUCOPTER_GUIDED = 3, 4
PX4_AUTO, PX4_OFFBOARD, PX4_HOLD, PX4_MISSION = 4, 6, 3, 4
MAV_CMD_DO_SET_MODE, MAV_CMD_DO_REPOSITION = 176, 192
FRAME_GLOBAL_RELATIVE_ALT_INT, FRAME_LOCAL_NED = 6, 1
POSITION_ONLY, VELOCITY_ONLY = 0x0DF8, 0x0DC7  # SET_POSITION_TARGET_* type_mask

_ADVICE = re.compile(r"(?:ADVISE|BEST) (STOP|CONTINUE|CLIMB TO (-?\d+)m|DESCEND TO (-?\d+)m|"
                     r"TURN (\d{3})|SLOW TO ([\d.]+)m/s)")


@dataclass(frozen=True)
class Advice:
    """What an operator was told: action (stop, climb, descend, turn, slow, continue) and
    its target (height_m above home, course_deg compass, speed_mps)."""

    action: str
    height_m: float | None = None
    course_deg: float | None = None
    speed_mps: float | None = None


def advice_in(text: str) -> Advice | None:
    """The advice a STATUSTEXT of the daemon carries (alerts.operator.advice_text), if any."""
    m = _ADVICE.search(text)
    if m is None:
        return None
    word = m.group(1).split()[0].lower()
    if word in ("climb", "descend"):
        return Advice(word, height_m=float(m.group(2) or m.group(3)))
    if word == "turn":
        return Advice("turn", course_deg=float(m.group(4)))
    if word == "slow":
        return Advice("slow", speed_mps=float(m.group(5)))
    return Advice(word)


@dataclass
class Fix:
    """The drone's last GLOBAL_POSITION_INT, in degrees, m above home and NED m/s."""

    lat_deg: float
    lon_deg: float
    alt_rel_m: float
    alt_msl_m: float
    vn_mps: float
    ve_mps: float


class Follower:
    """Fed every message its ground station receives (on the relay's thread): keeps the
    last fix and queues the daemon's advice and clears for the ground station's loop."""

    def __init__(self, sysid: int):
        self.sysid = sysid
        self.fix: Fix | None = None
        self.told: list[tuple[float, str]] = []  # (unix s, text) of every daemon text
        self.acted: list[tuple[float, str]] = []  # (unix s, what) its operator did
        self._queue: deque = deque()
        self._lock = threading.Lock()

    def on_message(self, direction: str, msg):
        if direction != "in":
            return
        kind = msg.get_type()
        if kind == "GLOBAL_POSITION_INT" and msg.get_srcSystem() == self.sysid:
            self.fix = Fix(msg.lat / 1e7, msg.lon / 1e7, msg.relative_alt / 1000.0,
                           msg.alt / 1000.0, msg.vx / 100.0, msg.vy / 100.0)
        elif kind == "STATUSTEXT" and (msg.get_srcComponent() == DAEMON_COMPID
                                       or msg.get_srcSystem() != self.sysid):
            text = msg.text if isinstance(msg.text, str) else msg.text.decode(errors="replace")
            text = text.rstrip("\0")
            with self._lock:
                self.told.append((time.time(), text))
                advice = advice_in(text)
                if advice is not None:
                    self._queue.append(advice)
                elif text.startswith("CLEAR"):
                    self._queue.append("clear" if text.endswith(("apart", "no longer tracked"))
                                       else "zone clear")

    def take(self):
        """The oldest advice (Advice), "clear" (a pair's) or "zone clear" not yet acted on,
        or None."""
        with self._lock:
            return self._queue.popleft() if self._queue else None


def stop_point(fix: Fix, brake_mps2: float = BRAKE_MPS2) -> tuple[float, float]:
    """Where the drone stops braking from its present velocity (lat, lon degrees)."""
    speed = math.hypot(fix.vn_mps, fix.ve_mps)
    if speed < 0.1:
        return fix.lat_deg, fix.lon_deg
    run_m = speed * speed / (2 * brake_mps2)
    north, east = run_m * fix.vn_mps / speed, run_m * fix.ve_mps / speed
    lat = fix.lat_deg + north / 111_320.0
    lon = fix.lon_deg + east / (111_320.0 * math.cos(math.radians(fix.lat_deg)))
    return lat, lon


def velocity_for(advice: Advice, fix: Fix) -> tuple[float, float]:
    """The (north, east) velocity (m/s) a turn or a slow flies."""
    speed = math.hypot(fix.vn_mps, fix.ve_mps)
    if advice.action == "turn":
        course = math.radians(advice.course_deg or 0.0)
    else:
        course = math.atan2(fix.ve_mps, fix.vn_mps)
        speed = min(speed, advice.speed_mps or 0.0)
    return speed * math.cos(course), speed * math.sin(course)


class Operator:
    """One ground station's hands (MAVSDK's MavlinkDirect of its system): flies the advice
    on its autopilot ("ardupilot" or "px4")."""

    def __init__(self, direct, sysid: int, autopilot: str, follower: Follower):
        self.direct, self.sysid, self.autopilot = direct, sysid, autopilot
        self.follower = follower
        self.following: Advice | None = None
        self.left_mission = False  # its leg flies into a zone: its ground station lands it
        self.acted = follower.acted
        self._resent_s = 0.0

    async def step(self, name: str):
        """Act on what came since the last step; resend a velocity that must be streamed."""
        item = self.follower.take()
        fix = self.follower.fix
        if isinstance(item, Advice) and fix is not None:
            # CONTINUE: what the drone does now resolves; for one already following advice,
            # that is the manoeuvre it flies (its mission again only at the CLEAR).
            if item.action != "continue" and item != self.following:
                await self._act(name, item, fix)
        elif item == "clear":
            await self._resume(name)
        elif item == "zone clear" and self.following is not None:
            log.info("%s: the operator leaves the mission: its leg flies into the zone", name)
            self.acted.append((time.time(), "leave mission"))
            self.following, self.left_mission = None, True
        if (self.following is not None and self.following.action in ("turn", "slow")
                and fix is not None and time.monotonic() - self._resent_s >= VELOCITY_RESEND_S):
            await self._velocity(self.following, fix)

    async def _act(self, name: str, advice: Advice, fix: Fix):
        log.info("%s: the operator follows %s", name, advice)
        self.acted.append((time.time(), advice.action))
        self.following = advice
        if advice.action in ("turn", "slow"):
            for _ in range(2):  # PX4 enters Offboard only with setpoints already streaming
                await self._velocity(advice, fix)
                await self._mode(PX4_OFFBOARD if self.autopilot == "px4" else ARDUCOPTER_GUIDED)
                await asyncio.sleep(0.1)
                await self._velocity(advice, fix)
            return
        lat, lon = stop_point(fix)
        height = fix.alt_rel_m if advice.height_m is None else advice.height_m
        for _ in range(2):  # a command lost on a loaded machine: sent twice
            if self.autopilot == "px4":
                await self._mode(PX4_AUTO, PX4_HOLD)
                await asyncio.sleep(0.1)
                await self._reposition(lat, lon, fix.alt_msl_m + height - fix.alt_rel_m)
            else:
                await self._mode(ARDUCOPTER_GUIDED)
                await asyncio.sleep(0.1)  # ArduCopter takes a target only once in GUIDED
                await self._position(lat, lon, height)

    async def _resume(self, name: str):
        if self.following is None:
            return
        log.info("%s: the operator flies the mission again", name)
        self.acted.append((time.time(), "mission"))
        self.following = None
        for _ in range(2):
            if self.autopilot == "px4":
                await self._mode(PX4_AUTO, PX4_MISSION)
            else:
                await self._mode(ARDUCOPTER_AUTO)
            await asyncio.sleep(0.1)

    async def _mode(self, main: int, sub: int = 0):
        await self._send("COMMAND_LONG", {
            "command": MAV_CMD_DO_SET_MODE, "confirmation": 0, **_zeros(*PARAMS),
            "param1": 1, "param2": main, "param3": sub})

    async def _reposition(self, lat: float, lon: float, alt_msl_m: float):
        await self._send("COMMAND_INT", {
            "command": MAV_CMD_DO_REPOSITION, "frame": 0, "current": 0, "autocontinue": 0,
            **_zeros(*PARAMS[:4]), "param1": -1.0, "param2": 1,
            "x": int(lat * 1e7), "y": int(lon * 1e7), "z": alt_msl_m})

    async def _position(self, lat: float, lon: float, height_m: float):
        await self._send("SET_POSITION_TARGET_GLOBAL_INT", {
            "time_boot_ms": 0, "coordinate_frame": FRAME_GLOBAL_RELATIVE_ALT_INT,
            "type_mask": POSITION_ONLY, "lat_int": int(lat * 1e7), "lon_int": int(lon * 1e7),
            "alt": height_m, **_zeros(*TARGET_REST)})

    async def _velocity(self, advice: Advice, fix: Fix):
        vn, ve = velocity_for(advice, fix)
        self._resent_s = time.monotonic()
        await self._send("SET_POSITION_TARGET_LOCAL_NED", {
            "time_boot_ms": 0, "coordinate_frame": FRAME_LOCAL_NED, "type_mask": VELOCITY_ONLY,
            **_zeros("x", "y", "z", *TARGET_REST), "vx": vn, "vy": ve})

    async def _send(self, name: str, fields: dict):
        """One message to the autopilot (every field given), as its ground station."""
        from mavsdk.plugins.mavlink_direct import MavlinkMessage

        full = {"target_system": self.sysid, "target_component": 1, **fields}
        try:
            await asyncio.wait_for(self.direct.send_message(MavlinkMessage(
                name, 0, 0, self.sysid, 1, json.dumps(full))), 2.0)
        except Exception as exc:  # a loaded machine: _act sends each command twice
            log.warning("operator of sysid %d: %s not sent: %s", self.sysid, name, exc)


PARAMS = tuple(f"param{i}" for i in range(1, 8))  # COMMAND_LONG's; COMMAND_INT's first four
TARGET_REST = ("vx", "vy", "vz", "afx", "afy", "afz", "yaw", "yaw_rate")  # SET_POSITION_TARGET


def _zeros(*names: str) -> dict:
    return dict.fromkeys(names, 0.0)
