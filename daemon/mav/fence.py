"""Reading one autopilot's own geofence over MAVLink, read-only, as a ground station does.

The mission protocol with mission_type FENCE: MISSION_REQUEST_LIST -> MISSION_COUNT, then
MISSION_REQUEST_INT per item -> MISSION_ITEM_INT, then MISSION_ACK; and the FENCE_*
parameters by PARAM_REQUEST_READ -> PARAM_VALUE. Nothing is ever uploaded and no parameter
is set. The autopilot answers to the requester's sysid/compid, so every request goes out
as the daemon's own identity.

`FenceRead` is a state machine with time passed in: `start`, `on_message` and `tick`
return the messages to send; `done`, `failed` (with `reason`), `items` and `params` say
how it ended (daemon.site.zones.fence_zones places them). A hostile or broken autopilot
costs bounded memory and time: at most MAX_ITEMS items, RETRIES per request, DEADLINE_S
for the whole read; an item out of order is asked for again (OUT_OF_ORDER_BUDGET times),
garbage fails the read with the reason.
"""

from __future__ import annotations

import math

from daemon.mav.dialect import mavlink
from daemon.site.files import (
    CIRCLE_EXCLUSION,
    CIRCLE_INCLUSION,
    POLYGON_EXCLUSION,
    POLYGON_INCLUSION,
    RETURN_POINT,
    ZoneFileError,
    fence_items_to_zones,
)

FENCE = mavlink.MAV_MISSION_TYPE_FENCE
FENCE_COMMANDS = {POLYGON_INCLUSION, POLYGON_EXCLUSION, CIRCLE_INCLUSION, CIRCLE_EXCLUSION,
                  RETURN_POINT}
PARAMS = ("FENCE_ENABLE", "FENCE_TYPE", "FENCE_ALT_MAX", "FENCE_RADIUS")
FENCE_TYPE_ALT_MAX, FENCE_TYPE_CIRCLE = 1, 2  # FENCE_TYPE bits (ArduPilot AC_Fence)
MAX_ITEMS = 256  # more than any ArduPilot fence holds: a count above is hostile or broken
RETRIES = 3
TIMEOUT_S = 1.0  # per request
DEADLINE_S = 20.0  # for the whole read
OUT_OF_ORDER_BUDGET = 64  # items answered out of order before the read gives up
MESSAGES = ("MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ACK", "PARAM_VALUE")


class FenceRead:
    """One read of the fence of the autopilot at (sysid, compid)."""

    def __init__(self, sysid: int, compid: int):
        self.sysid, self.compid = sysid, compid
        self.items: list[tuple[int, float, float, float]] = []
        self.params: dict[str, float] = {}
        self.count: int | None = None
        self.done = False
        self.failed = False
        self.reason = ""
        self._started_s = 0.0
        self._sent_s = 0.0
        self._tries = 0
        self._waiting: str = "count"  # "count", "items", "params"
        self._wrong = 0  # items that came out of order

    # --- the protocol -----------------------------------------------------------------

    def start(self, now_s: float) -> list:
        self._started_s = now_s
        return self._ask(now_s, first=True)

    def on_message(self, msg, now_s: float) -> list:
        """Feed a message from the autopilot (one of MESSAGES); the replies to send."""
        if self.done or self.failed:
            return []
        kind = msg.get_type()
        if kind == "MISSION_ACK" and getattr(msg, "mission_type", FENCE) == FENCE:
            if msg.type != mavlink.MAV_MISSION_ACCEPTED:
                return self._fail(f"the autopilot refused the read (MISSION_ACK type "
                                  f"{msg.type}: {_ack_name(msg.type)})")
            return []
        if kind == "MISSION_COUNT" and self._waiting == "count":
            if getattr(msg, "mission_type", FENCE) != FENCE:
                return []
            if not 0 <= msg.count <= MAX_ITEMS:
                return self._fail(f"MISSION_COUNT {msg.count}: more than {MAX_ITEMS} fence "
                                  "items")
            self.count = msg.count
            self._waiting = "items" if msg.count else "params"
            return self._ask(now_s, first=True)
        if kind == "MISSION_ITEM_INT" and self._waiting == "items":
            if getattr(msg, "mission_type", FENCE) != FENCE:
                return []
            if msg.seq != len(self.items):  # not the one asked for: ask again, a few times
                self._wrong += 1
                if self._wrong > OUT_OF_ORDER_BUDGET:
                    return self._fail(f"{self._wrong} fence items out of order")
                return self._ask(now_s, first=True)
            problem = _item_problem(msg)
            if problem:
                return self._fail(f"fence item {msg.seq}: {problem}")
            self.items.append((msg.command, float(msg.param1), msg.x / 1e7, msg.y / 1e7))
            if len(self.items) == self.count:
                try:  # every item a fence item, and together a fence?
                    fence_items_to_zones(self.items, "fence", "the fence")
                except ZoneFileError as exc:
                    return self._fail(f"malformed fence: {exc}")
                self._waiting = "params"
                return [self._ack()] + self._ask(now_s, first=True)
            return self._ask(now_s, first=True)
        if kind == "PARAM_VALUE" and self._waiting == "params":
            name = _param_name(msg.param_id)
            if name in PARAMS and math.isfinite(msg.param_value):
                self.params[name] = float(msg.param_value)
            if all(p in self.params for p in PARAMS):
                self.done = True
            return []
        return []

    def tick(self, now_s: float) -> list:
        """Time passing: ask again after TIMEOUT_S, give up after RETRIES or DEADLINE_S."""
        if self.done or self.failed:
            return []
        if now_s - self._started_s > DEADLINE_S:
            return self._fail(f"no complete fence within {DEADLINE_S:.0f} s")
        if now_s - self._sent_s < TIMEOUT_S:
            return []
        if self._tries >= RETRIES:
            if self._waiting == "params" and self.params.keys() >= {"FENCE_ENABLE"}:
                self.done = True  # an autopilot without some FENCE_* parameter: go on
                return []
            what = {"count": "MISSION_COUNT", "items": f"fence item {len(self.items)}",
                    "params": "the FENCE_* parameters"}[self._waiting]
            return self._fail(f"no answer for {what} after {RETRIES} requests")
        return self._ask(now_s)

    def _ask(self, now_s: float, first: bool = False) -> list:
        self._tries = 1 if first else self._tries + 1
        self._sent_s = now_s
        if self._waiting == "count":
            return [mavlink.MAVLink_mission_request_list_message(self.sysid, self.compid,
                                                                 FENCE)]
        if self._waiting == "items":
            return [mavlink.MAVLink_mission_request_int_message(self.sysid, self.compid,
                                                                len(self.items), FENCE)]
        return [mavlink.MAVLink_param_request_read_message(self.sysid, self.compid,
                                                           name.encode(), -1)
                for name in PARAMS if name not in self.params]

    def _ack(self):
        return mavlink.MAVLink_mission_ack_message(self.sysid, self.compid,
                                                   mavlink.MAV_MISSION_ACCEPTED, FENCE)

    def _fail(self, reason: str) -> list:
        self.failed, self.reason = True, reason
        return []

    @property
    def enabled(self) -> bool:
        return self.params.get("FENCE_ENABLE", 1.0) != 0.0


def _item_problem(msg) -> str:
    if msg.command not in FENCE_COMMANDS:
        return f"command {msg.command} is not a fence item"
    lat, lon = msg.x / 1e7, msg.y / 1e7
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        return f"({lat}, {lon}) is not a position"
    if not math.isfinite(msg.param1) or msg.param1 < 0 or msg.param1 > 1e5:
        return f"param1 {msg.param1} is neither a vertex count nor a radius"
    return ""


def _param_name(raw) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return str(raw).rstrip("\x00")


def _ack_name(code: int) -> str:
    entry = mavlink.enums.get("MAV_MISSION_RESULT", {}).get(code)
    return entry.name if entry is not None else "unknown"
