"""Downloading one autopilot's items of one mission type over MAVLink, read-only, as a
ground station does; the client that daemon.mav.fence (mission_type FENCE) and
daemon.mav.plan (mission_type MISSION) configure.

The mission protocol: MISSION_REQUEST_LIST -> MISSION_COUNT, then MISSION_REQUEST_INT per
item -> MISSION_ITEM_INT, then MISSION_ACK; and some parameters by PARAM_REQUEST_READ ->
PARAM_VALUE. Nothing is ever uploaded and no parameter is set. The autopilot answers to
the requester's sysid/compid, so every request goes out as the daemon's own identity.

`ItemsRead` is a state machine with time passed in: `start`, `on_message` and `tick`
return the messages to send; `done`, `failed` (with `reason`), `items` and `params` (the
values of the `wanted` parameters) say how it ended. A hostile or broken autopilot costs
bounded memory and time: at most max_items items, RETRIES per request, deadline_s for
the whole read; an item out of order is asked for again (OUT_OF_ORDER_BUDGET times),
garbage fails the read with the reason.
"""

from __future__ import annotations

import math
import struct

from daemon.mav.dialect import mavlink

RETRIES = 3
TIMEOUT_S = 1.0  # per request
OUT_OF_ORDER_BUDGET = 64  # items answered out of order before the read gives up
MESSAGES = ("MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ACK", "PARAM_VALUE")


class ItemsRead:
    """One read of the items of `mission_type` and of `params` from the autopilot at
    (sysid, compid). Subclasses say what an item is (`_item`: the tuple kept, or a
    problem) and whether the items make a whole (`_whole`: a problem, or "")."""

    mission_type: int = mavlink.MAV_MISSION_TYPE_MISSION
    what = "mission"  # in reasons: "mission item 3", "no complete mission"
    wanted: tuple[str, ...] = ()  # the parameters to read
    params_label = "the parameters"
    params_needed: frozenset[str] = frozenset()  # without these after RETRIES: failed
    max_items = 1024
    deadline_s = 30.0
    bytewise = False  # how the autopilot puts an integer parameter in PARAM_VALUE (PX4: True)

    def __init__(self, sysid: int, compid: int):
        self.sysid, self.compid = sysid, compid
        self.items: list[tuple] = []
        self.params: dict[str, float] = {}  # the parameters read
        self.count: int | None = None
        self.done = False
        self.failed = False
        self.reason = ""
        self._started_s = 0.0
        self._sent_s = 0.0
        self._tries = 0
        self._waiting: str = "count"  # "count", "items", "params"
        self._wrong = 0  # items that came out of order

    # --- what an item is (subclasses) ---------------------------------------------------

    def _item(self, msg) -> tuple | str:
        raise NotImplementedError

    def _whole(self) -> str:
        return ""

    # --- the protocol -----------------------------------------------------------------

    def start(self, now_s: float) -> list:
        self._started_s = now_s
        return self._ask(now_s, first=True)

    def on_message(self, msg, now_s: float) -> list:
        """Feed a message from the autopilot (one of MESSAGES); the replies to send."""
        if self.done or self.failed:
            return []
        kind = msg.get_type()
        mine = getattr(msg, "mission_type", self.mission_type) == self.mission_type
        if kind == "MISSION_ACK" and mine:
            if msg.type != mavlink.MAV_MISSION_ACCEPTED:
                return self._fail(f"the autopilot refused the read (MISSION_ACK type "
                                  f"{msg.type}: {_ack_name(msg.type)})")
            return []
        if kind == "MISSION_COUNT" and self._waiting == "count" and mine:
            if not 0 <= msg.count <= self.max_items:
                return self._fail(f"MISSION_COUNT {msg.count}: more than {self.max_items} "
                                  f"{self.what} items")
            self.count = msg.count
            self._waiting = "items" if msg.count else "params"
            return self._ask(now_s, first=True)
        if kind == "MISSION_ITEM_INT" and self._waiting == "items" and mine:
            return self._on_item(msg, now_s)
        if kind == "PARAM_VALUE" and self._waiting == "params":
            name = param_name(msg.param_id)
            value = param_value(msg, self.bytewise)
            if name in self.wanted and math.isfinite(value):
                self.params[name] = value
            if all(p in self.params for p in self.wanted):
                self.done = True
        return []

    def _on_item(self, msg, now_s: float) -> list:
        if msg.seq != len(self.items):  # not the one asked for: ask again, a few times
            self._wrong += 1
            if self._wrong > OUT_OF_ORDER_BUDGET:
                return self._fail(f"{self._wrong} {self.what} items out of order")
            return self._ask(now_s, first=True)
        item = self._item(msg)
        if isinstance(item, str):
            return self._fail(f"{self.what} item {msg.seq}: {item}")
        self.items.append(item)
        if len(self.items) < (self.count or 0):
            return self._ask(now_s, first=True)
        problem = self._whole()
        if problem:
            return self._fail(f"malformed {self.what}: {problem}")
        self._waiting = "params"
        if not self.wanted:
            self.done = True
            return [self._ack()]
        return [self._ack()] + self._ask(now_s, first=True)

    def tick(self, now_s: float) -> list:
        """Time passing: ask again after TIMEOUT_S, give up after RETRIES or deadline_s."""
        if self.done or self.failed:
            return []
        if self._waiting == "params" and not self.wanted:
            self.done = True  # an empty list and nothing else to read
            return []
        if now_s - self._started_s > self.deadline_s:
            return self._fail(f"no complete {self.what} within {self.deadline_s:.0f} s")
        if now_s - self._sent_s < TIMEOUT_S:
            return []
        if self._tries >= RETRIES:
            if self._waiting == "params" and self.params.keys() >= self.params_needed:
                self.done = True  # an autopilot without some of the parameters: go on
                return []
            what = {"count": "MISSION_COUNT", "items": f"{self.what} item {len(self.items)}",
                    "params": self.params_label}[self._waiting]
            return self._fail(f"no answer for {what} after {RETRIES} requests")
        return self._ask(now_s)

    def _ask(self, now_s: float, first: bool = False) -> list:
        self._tries = 1 if first else self._tries + 1
        self._sent_s = now_s
        if self._waiting == "count":
            return [mavlink.MAVLink_mission_request_list_message(self.sysid, self.compid,
                                                                 self.mission_type)]
        if self._waiting == "items":
            return [mavlink.MAVLink_mission_request_int_message(
                self.sysid, self.compid, len(self.items), self.mission_type)]
        return [mavlink.MAVLink_param_request_read_message(self.sysid, self.compid,
                                                           name.encode(), -1)
                for name in self.wanted if name not in self.params]

    def _ack(self):
        return mavlink.MAVLink_mission_ack_message(self.sysid, self.compid,
                                                   mavlink.MAV_MISSION_ACCEPTED,
                                                   self.mission_type)

    def _fail(self, reason: str) -> list:
        self.failed, self.reason = True, reason
        return []


def position_problem(msg) -> str:
    """Whether an item's x/y (1e-7 deg) can be a place: "" if so, else the problem."""
    lat, lon = msg.x / 1e7, msg.y / 1e7
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        return f"({lat}, {lon}) is not a position"
    return ""


# An integer parameter's bytes, little-endian, at the start of PARAM_VALUE's float.
_BYTEWISE = {mavlink.MAV_PARAM_TYPE_UINT8: "<B", mavlink.MAV_PARAM_TYPE_INT8: "<b",
             mavlink.MAV_PARAM_TYPE_UINT16: "<H", mavlink.MAV_PARAM_TYPE_INT16: "<h",
             mavlink.MAV_PARAM_TYPE_UINT32: "<I", mavlink.MAV_PARAM_TYPE_INT32: "<i"}


def param_value(msg, bytewise: bool) -> float:
    """A PARAM_VALUE's value as the number it is. ArduPilot casts an integer parameter to
    the float field (C cast); PX4 copies the integer's bytes into it (bytewise, its
    MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE), so its INT32 GF_ACTION 2 arrives as
    the float 2.8e-45 and must be read back as an integer. A float parameter is the same
    either way."""
    value = float(msg.param_value)
    fmt = _BYTEWISE.get(msg.param_type) if bytewise else None
    if fmt is None:
        return value
    return float(struct.unpack_from(fmt, struct.pack("<f", value))[0])


def param_name(raw) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return str(raw).rstrip("\x00")


def _ack_name(code: int) -> str:
    entry = mavlink.enums.get("MAV_MISSION_RESULT", {}).get(code)
    return entry.name if entry is not None else "unknown"
