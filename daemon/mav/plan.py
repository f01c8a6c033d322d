"""Reading one autopilot's mission and the parameters that shape how it flies it, over
MAVLink, read-only, as a ground station does.

The mission protocol with mission_type MISSION (daemon.mav.mission_protocol, the client
the fence read uses) and ArduCopter's WPNAV_* parameters (waypoint speed, acceleration,
climb and descent speeds, cm/s and cm/s², and the waypoint radius, cm), or on PX4 the
ones that play the same parts (MPC_XY_CRUISE, MPC_ACC_HOR, MPC_Z_V_AUTO_UP / _DN,
NAV_ACC_RAD: m/s, m/s², m). Nothing is ever
uploaded and no parameter is set. `PlanRead`'s `items` are (seq, command, frame, param1,
param2, param3, param4, lat deg, lon deg, z m) as the autopilot holds them (item 0 is
ArduPilot's home). A hostile or broken autopilot costs bounded memory and time: at most
MAX_ITEMS items, DEADLINE_S for the whole read.
"""

from __future__ import annotations

import math

from daemon.autopilots import profile_for
from daemon.mav.dialect import mavlink
from daemon.mav.mission_protocol import MESSAGES, ItemsRead, position_problem

MISSION = mavlink.MAV_MISSION_TYPE_MISSION
# Read with the mission: the prediction's (speeds, radius, take-off height) and guidance's
# (daemon.autopilots' limit_params: braking, vertical acceleration)
PARAMS = ("WPNAV_SPEED", "WPNAV_ACCEL", "WPNAV_SPEED_UP", "WPNAV_SPEED_DN", "WPNAV_RADIUS",
          "PILOT_TKOFF_ALT", "LOIT_BRK_ACCEL", "WPNAV_ACCEL_Z")
PX4_PARAMS = ("MPC_XY_CRUISE", "MPC_ACC_HOR", "MPC_Z_V_AUTO_UP", "MPC_Z_V_AUTO_DN",
              "NAV_ACC_RAD", "MIS_TAKEOFF_ALT", "MPC_ACC_DOWN_MAX")
MAX_ITEMS = 1024  # more than a copter's mission storage holds
DEADLINE_S = 30.0
MAX_FRAME = 21  # MAV_FRAME values defined
__all__ = ["MESSAGES", "MISSION", "PlanRead", "Px4PlanRead", "plan_item", "read_for"]


class PlanRead(ItemsRead):
    """One read of the mission of the autopilot at (sysid, compid)."""

    mission_type = MISSION
    what = "mission"
    wanted: tuple[str, ...] = PARAMS
    params_label = "the WPNAV_* parameters"
    params_needed = frozenset()  # an autopilot without them (not ArduCopter): the items only
    max_items = MAX_ITEMS
    deadline_s = DEADLINE_S

    def _item(self, msg) -> tuple | str:
        return plan_item(msg)


class Px4PlanRead(PlanRead):
    """PX4's mission: the same protocol and items (without ArduPilot's home item 0), and
    PX4's MPC_* / NAV_ACC_RAD parameters instead of WPNAV_* (none needed)."""

    wanted = PX4_PARAMS
    bytewise = True
    params_label = "the MPC_* parameters"


def read_for(autopilot: int | None) -> type[PlanRead]:
    """The mission read for a HEARTBEAT's autopilot (MAV_AUTOPILOT): its profile's
    protocol (daemon.autopilots), PX4's or ArduPilot's."""
    return Px4PlanRead if profile_for(autopilot).mission_protocol == "px4" else PlanRead


def plan_item(msg) -> tuple | str:
    """A MISSION_ITEM_INT (or anything with its fields) as the tuple kept, or its problem."""
    if not 0 <= msg.frame <= MAX_FRAME:
        return f"frame {msg.frame} is not a MAV_FRAME"
    problem = position_problem(msg)
    if problem:
        return problem
    if not math.isfinite(msg.z) or abs(msg.z) > 20_000:
        return f"z {msg.z} is not a height"
    params = tuple(float(p) for p in (msg.param1, msg.param2, msg.param3, msg.param4))
    if any(math.isinf(p) for p in params):  # NaN is allowed: "unchanged"
        return f"params {params} are not numbers"
    return (msg.seq, msg.command, msg.frame, *params, msg.x / 1e7, msg.y / 1e7,
            float(msg.z))
