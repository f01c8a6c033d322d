"""A scripted autopilot answering the mission protocol (FENCE or MISSION items) and
PARAM_REQUEST_READ as ArduPilot does, and a read (daemon.mav.fence / daemon.mav.plan)
driven to its end against it; `mischief` bends one kind of answer, as a hostile or broken
autopilot would: "silence", "endless" (a count of 65535), "out_of_order", "denied",
"garbage" (a waypoint command where a fence item belongs), "no_position" (latitude 123).
An integer parameter (`int_params`: name -> MAV_PARAM_TYPE) goes out C-cast as ArduPilot
sends it, or with `bytewise` its bytes in the float, as PX4 sends it."""

import random
import struct

from daemon.mav import fence, plan
from daemon.mav.dialect import mavlink


class Autopilot:
    """items: (command, param1, lat deg, lon deg) for a fence, with the height (m above
    home) after them for a mission."""

    def __init__(self, items, params, mischief=None, rng=None, mission_type=fence.FENCE,
                 int_params=None, bytewise=False):
        self.items, self.params, self.mischief = items, params, mischief
        self.int_params, self.bytewise = int_params or {}, bytewise
        self.rng = rng or random.Random(1)
        self.mission_type = mission_type
        self.sent = []  # what the reader sent, by type

    def answer(self, msg):
        kind = msg.get_type()
        self.sent.append(kind)
        m, mtype = self.mischief, self.mission_type
        if m == "silence":
            return []
        if kind == "MISSION_REQUEST_LIST":
            count = 65535 if m == "endless" else len(self.items)
            return [mavlink.MAVLink_mission_count_message(250, 196, count, mtype)]
        if kind == "MISSION_REQUEST_INT":
            seq = msg.seq
            if m == "out_of_order" and self.rng.random() < 0.5:
                seq = (seq + 1) % len(self.items)
            if m == "denied":
                return [mavlink.MAVLink_mission_ack_message(
                    250, 196, mavlink.MAV_MISSION_DENIED, mtype)]
            command, p1, lat, lon, *z = self.items[seq]
            if m == "garbage":
                command = 16  # a waypoint, not a fence item
            if m == "no_position":
                lat = 123.0
            frame = (mavlink.MAV_FRAME_GLOBAL if mtype == fence.FENCE
                     else mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT)
            return [mavlink.MAVLink_mission_item_int_message(
                250, 196, seq, frame, command, 0, 1, p1, 0, 0, 0, round(lat * 1e7),
                round(lon * 1e7), z[0] if z else 0, mtype)]
        if kind == "PARAM_REQUEST_READ":
            name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode()
            name = name.rstrip("\x00")
            if name in self.params:
                value, kind = self.params[name], self.int_params.get(name)
                if kind is not None and self.bytewise:
                    fmt = {mavlink.MAV_PARAM_TYPE_INT32: "<i",
                           mavlink.MAV_PARAM_TYPE_INT8: "<b"}[kind]
                    value = struct.unpack("<f", struct.pack(fmt, int(value)).ljust(4, b"\0"))[0]
                return [mavlink.MAVLink_param_value_message(
                    name.encode(), value, kind or mavlink.MAV_PARAM_TYPE_REAL32,
                    len(self.params), 0)]
        return []


def run(autopilot: Autopilot, step_s=0.1, limit_s=60.0, make=None):
    """The read of the autopilot's mission type driven to its end against it (each reply as
    the next message, time in steps); returns (the read, seconds taken, messages the
    reader sent). make: the read's class (default ArduPilot's, for the mission type)."""
    if make is None:
        make = fence.FenceRead if autopilot.mission_type == fence.FENCE else plan.PlanRead
    read = make(1, 1)
    now = 0.0
    pending = list(read.start(now))
    while not (read.done or read.failed) and now < limit_s:
        replies = []
        for msg in pending:
            replies += autopilot.answer(wire(msg))
        pending = []
        for reply in replies:
            pending += read.on_message(wire(reply), now)
        now += step_s
        pending += read.tick(now)
    return read, now, len(autopilot.sent)


def wire(msg):
    """Through bytes and back, as a link hands it on."""
    mav = mavlink.MAVLink(None, 250, 196)
    return mav.parse_char(msg.pack(mav))
