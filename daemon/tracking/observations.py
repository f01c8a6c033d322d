"""What a drone's telemetry tells the tracker, in the project's own types and SI units.

The MAVLink edge (daemon.mav.decode) turns each message the tracker uses into one of
these, once; nothing past it sees a pymavlink object. Live links and tlog replay
produce the same types, so both feed the scan loop through the same dispatch.
NamedTuples: a replay creates millions of them, ten times faster than dataclasses.

Frames: ENU where a vector is given; lat/lon WGS-84 degrees; altitudes metres.
"""

from __future__ import annotations

from typing import NamedTuple


class Plot(NamedTuple):
    """One position report of one drone, in SI units (immutable: a NamedTuple, which
    a replay creates ten times faster per plot than a frozen dataclass).

    time_boot_s: the autopilot's own clock (s since boot).
    lat_deg, lon_deg: WGS-84; alt_msl_m: altitude above mean sea level (m);
    alt_rel_m: altitude above home (m).
    vel_enu_mps: reported velocity (east, north, up) in m/s.
    heading_deg: 0..360 clockwise from north, or None when unknown.
    raw_lat, raw_lon: the integers as sent (lat = lon = 0 means no fix).
    """

    time_boot_s: float
    lat_deg: float
    lon_deg: float
    alt_msl_m: float
    alt_rel_m: float
    vel_enu_mps: tuple[float, float, float]
    heading_deg: float | None
    raw_lat: int
    raw_lon: int


class GpsAccuracy(NamedTuple):
    """1-sigma accuracy the GPS reports, or None for what it does not send.

    horizontal_m, vertical_m: position; speed_mps: velocity. hdop, vdop: the
    dilutions (unitless), used with a configured range error when the
    accuracies are missing.
    """

    horizontal_m: float | None
    vertical_m: float | None
    speed_mps: float | None
    hdop: float | None
    vdop: float | None
    fix_type: int | None = None  # GPS_FIX_TYPE: 3 is a 3-D fix; None where not known
    alt_msl_m: float | None = None  # the GPS's own altitude (m MSL)


class OriginReport(NamedTuple):
    """Where an autopilot's own frame is: its EKF origin (GPS_GLOBAL_ORIGIN) or its home
    (HOME_POSITION); `what` names the message. WGS-84 degrees, metres MSL."""

    what: str
    lat_deg: float
    lon_deg: float
    alt_msl_m: float


class ModeReport(NamedTuple):
    """A HEARTBEAT: who sent it and the flight mode it reports.

    vehicle: from a vehicle's autopilot (daemon.mav.source.is_vehicle), not a ground
    station or a companion; mav_type, autopilot: MAV_TYPE and MAV_AUTOPILOT;
    custom_mode: the autopilot's own mode number.
    """

    vehicle: bool
    mav_type: int
    autopilot: int
    custom_mode: int


class TakeoffCommand(NamedTuple):
    """A MAV_CMD_NAV_TAKEOFF (COMMAND_LONG or COMMAND_INT) to the drone's autopilot: the
    height it climbs to, alt_m in MAV_FRAME `frame` (None: COMMAND_LONG's param7, which
    ArduPilot takes above home and PX4 above mean sea level), NaN where the autopilot's
    own default applies. target_system: the autopilot it was sent to (a ground station
    sends it: not from the drone)."""

    target_system: int
    alt_m: float
    frame: int | None


class MissionProgress(NamedTuple):
    """A MISSION_CURRENT: the item flown now and the mission's item count (0 unknown)."""

    seq: int
    total: int


class PositionTarget(NamedTuple):
    """A POSITION_TARGET_GLOBAL_INT whose position is set: where the position
    controller is going. alt_m in the MAV_FRAME `frame` (MSL or above home);
    not yet checked for plausibility (daemon.tracking.intent.plausible_target)."""

    lat_deg: float
    lon_deg: float
    alt_m: float
    frame: int
    moving: bool = False  # its velocity is set too: a trajectory followed (streamed setpoints)
    vel_mps: tuple[float, float, float] | None = None  # a moving one's velocity, ENU m/s


class LocalTarget(NamedTuple):
    """A POSITION_TARGET_LOCAL_NED in the autopilot's local frame (MAV_FRAME_LOCAL_NED)
    whose position is set: where a PX4 in Offboard is going (it sends no global target
    there). Its position in NED metres about the autopilot's own local origin, placed by
    daemon.tracking.tracker through LocalPosition; moving and vel_mps as PositionTarget's
    (PX4 sends its controller's velocity setpoint of the moment with every target, so the
    tracker also asks whether the target itself moves, by time_boot_s)."""

    north_m: float
    east_m: float
    down_m: float
    moving: bool = False
    vel_mps: tuple[float, float, float] | None = None  # a moving one's velocity, ENU m/s
    time_boot_s: float | None = None


class LocalPosition(NamedTuple):
    """A LOCAL_POSITION_NED: where the drone is in its autopilot's local frame (NED m) at
    time_boot_s. Paired with the plot of the same time_boot, it places that frame's
    origin, so that a LocalTarget can be placed."""

    time_boot_s: float
    north_m: float
    east_m: float
    down_m: float


class NavTarget(NamedTuple):
    """A NAV_CONTROLLER_OUTPUT: the bearing (deg clockwise from north) and the
    horizontal distance (m) to the waypoint flown to."""

    bearing_deg: float
    distance_m: float


class PlanReport(NamedTuple):
    """A drone's mission as its autopilot gave it (daemon.mav.plan): items (seq, command,
    frame, param1..4, lat deg, lon deg, z m) and its WPNAV_* parameters; or, when it
    could not be read, why (reason; items empty)."""

    items: tuple
    params: tuple  # (name, value) pairs
    reason: str | None


class FenceReport(NamedTuple):
    """A drone's own geofence as its autopilot gave it (daemon.mav.fence): zone tables
    (`[[zones]]` keys, degrees) of its polygons and circles, its FENCE_* parameters; or,
    when it could not be read, why (reason; tables empty)."""

    tables: tuple
    params: tuple  # (name, value) pairs
    reason: str | None


INTENT_TYPES = (ModeReport, MissionProgress, PositionTarget, NavTarget, PlanReport, LocalTarget,
                LocalPosition, TakeoffCommand)
"""What daemon.tracking.intent reads (a motion model with "+intent")."""
