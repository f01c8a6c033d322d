"""Reading one autopilot's own geofence over MAVLink, read-only, as a ground station does.

The mission protocol with mission_type FENCE (daemon.mav.mission_protocol, the client
shared with the mission's read), and the FENCE_* parameters. Nothing is ever uploaded
and no parameter is set. `FenceRead`'s `items` are (command, param1, lat deg, lon deg);
daemon.site.zones.fence_zones places them. A hostile or broken autopilot costs bounded
memory and time: at most MAX_ITEMS items, DEADLINE_S for the whole read (and the
client's retries and out-of-order budget).
"""

from __future__ import annotations

import math

from daemon.autopilots import profile_for
from daemon.mav.dialect import mavlink
from daemon.mav.mission_protocol import MESSAGES, ItemsRead, position_problem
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
PARAMS: tuple[str, ...] = ("FENCE_ENABLE", "FENCE_TYPE", "FENCE_ALT_MAX", "FENCE_RADIUS")
FENCE_TYPE_ALT_MAX, FENCE_TYPE_CIRCLE = 1, 2  # FENCE_TYPE bits (ArduPilot AC_Fence)
MAX_ITEMS = 256  # more than any ArduPilot fence holds: a count above is hostile or broken
DEADLINE_S = 20.0  # for the whole read
PX4_PARAMS = ("GF_ACTION", "GF_MAX_HOR_DIST", "GF_MAX_VER_DIST")
__all__ = ["FENCE", "MESSAGES", "FenceRead", "Px4FenceRead", "read_for"]


class FenceRead(ItemsRead):
    """One read of the fence of the autopilot at (sysid, compid)."""

    mission_type = FENCE
    what = "fence"
    wanted = PARAMS
    params_label = "the FENCE_* parameters"
    params_needed = frozenset({"FENCE_ENABLE"})
    max_items = MAX_ITEMS
    deadline_s = DEADLINE_S

    def _item(self, msg) -> tuple | str:
        if msg.command not in FENCE_COMMANDS:
            return f"command {msg.command} is not a fence item"
        problem = position_problem(msg)
        if problem:
            return problem
        if not math.isfinite(msg.param1) or msg.param1 < 0 or msg.param1 > 1e5:
            return f"param1 {msg.param1} is neither a vertex count nor a radius"
        return (msg.command, float(msg.param1), msg.x / 1e7, msg.y / 1e7)

    def _whole(self) -> str:
        try:  # every item a fence item, and together a fence?
            fence_items_to_zones(self.items, "fence", "the fence")
        except ZoneFileError as exc:
            return str(exc)
        return ""

    @property
    def enabled(self) -> bool:
        return self.params.get("FENCE_ENABLE", 1.0) != 0.0


class Px4FenceRead(FenceRead):
    """PX4's fence: the same items, its GF_* parameters instead of FENCE_* (none needed).
    PX4 has no switch for the fence: one uploaded is on (GF_ACTION says what PX4 does at a
    breach). Its GF_MAX_HOR_DIST / GF_MAX_VER_DIST limits are read, not yet placed as zones."""

    wanted = PX4_PARAMS
    bytewise = True
    params_label = "the GF_* parameters"
    params_needed = frozenset()

    @property
    def enabled(self) -> bool:
        return True


def read_for(autopilot: int | None) -> type[FenceRead]:
    """The fence read for a HEARTBEAT's autopilot (MAV_AUTOPILOT): its profile's protocol
    (daemon.autopilots), PX4's or ArduPilot's."""
    return Px4FenceRead if profile_for(autopilot).fence_protocol == "px4" else FenceRead

