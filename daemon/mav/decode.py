"""MAVLink messages to the project's own types (daemon.tracking.observations), at the edge.

`decode` takes one pymavlink message from a live link; `COLUMN_DECODERS` take the
columns of many payloads of one message id (daemon.mav.tlog, for replay) and give the
same types with the same floats. Either way a message the tracker does not use, or
a position target with no position in it, decodes to None.
"""

from __future__ import annotations

import math
from functools import partial

from daemon.mav.dialect import mavlink
from daemon.mav.source import is_vehicle
from daemon.mav.units import (
    accuracies_from_columns,
    accuracy_from_gps_raw_int,
    origin_report,
    origin_reports_from_columns,
    plot_from_global_position_int,
    plots_from_columns,
)
from daemon.tracking.observations import (
    LocalPosition,
    LocalTarget,
    MissionProgress,
    ModeReport,
    NavTarget,
    PositionTarget,
    TakeoffCommand,
)

POSITION_IGNORED = 0b111  # POSITION_TARGET type_mask bits: x, y, z ignored
VELOCITY_IGNORED = 0b111000  # ... vx, vy, vz ignored
MOVING_MPS = 0.2  # a target whose velocity is set and faster than this moves
LOCAL_NED = 1  # MAV_FRAME_LOCAL_NED


def mode_report(msg) -> ModeReport:
    return ModeReport(is_vehicle(msg.type, msg.autopilot), msg.type, msg.autopilot,
                      msg.custom_mode)


def mission_progress(msg) -> MissionProgress:
    return MissionProgress(msg.seq, getattr(msg, "total", 0))  # total: a MAVLink 2 extension


def position_target(msg) -> PositionTarget | None:
    """lat/lon 1e-7 deg to deg; None for a velocity or acceleration target; moving: its
    velocity is set too, and not zero (a trajectory followed, not a place to stop)."""
    if msg.type_mask & POSITION_IGNORED:
        return None
    return _target(msg.lat_int, msg.lon_int, msg.alt, msg.coordinate_frame, msg.type_mask,
                   msg.vx, msg.vy, msg.vz)


def _target(lat_int, lon_int, alt, frame, type_mask, vx, vy, vz) -> PositionTarget:
    """A position target; a moving one with its velocity, NED m/s to ENU m/s."""
    moving = _moving(int(type_mask), float(vx), float(vy), float(vz))
    return PositionTarget(lat_int * 1e-7, lon_int * 1e-7, float(alt), int(frame), moving,
                          (float(vy), float(vx), -float(vz)) if moving else None)


def _moving(type_mask: int, vx: float, vy: float, vz: float) -> bool:
    speed = math.sqrt(vx * vx + vy * vy + vz * vz)
    return not type_mask & VELOCITY_IGNORED and math.isfinite(speed) and speed > MOVING_MPS


def local_target(msg) -> LocalTarget | None:
    """A POSITION_TARGET_LOCAL_NED (NED m about the local origin); None for a velocity or
    acceleration target, or one in another frame (body, offset)."""
    return _local(msg.type_mask, msg.coordinate_frame, msg.x, msg.y, msg.z, msg.vx, msg.vy,
                  msg.vz, msg.time_boot_ms)


def _local(type_mask, frame, x, y, z, vx, vy, vz, time_boot_ms) -> LocalTarget | None:
    if type_mask & POSITION_IGNORED or frame != LOCAL_NED:
        return None
    moving = _moving(int(type_mask), float(vx), float(vy), float(vz))
    return LocalTarget(float(x), float(y), float(z), moving,
                       (float(vy), float(vx), -float(vz)) if moving else None,
                       time_boot_ms / 1000.0)


NAV_TAKEOFF = 22  # MAV_CMD_NAV_TAKEOFF


def takeoff_command(msg) -> TakeoffCommand | None:
    """A ground station's COMMAND_LONG / COMMAND_INT NAV_TAKEOFF (param7 / z: the height);
    None for any other command."""
    if msg.command != NAV_TAKEOFF:
        return None
    if msg.get_type() == "COMMAND_INT":
        return TakeoffCommand(int(msg.target_system), float(msg.z), int(msg.frame))
    return TakeoffCommand(int(msg.target_system), float(msg.param7), None)


def local_position(msg) -> LocalPosition:
    return LocalPosition(msg.time_boot_ms / 1000.0, float(msg.x), float(msg.y), float(msg.z))


def nav_target(msg) -> NavTarget:
    return NavTarget(msg.target_bearing, msg.wp_dist)


def autopilot_origin(msg):
    """GPS_GLOBAL_ORIGIN or HOME_POSITION: where the autopilot's own frame is."""
    return origin_report(msg.get_type(), msg.latitude, msg.longitude, msg.altitude)


DECODE = {
    "GLOBAL_POSITION_INT": plot_from_global_position_int,
    "GPS_GLOBAL_ORIGIN": autopilot_origin,
    "HOME_POSITION": autopilot_origin,
    "GPS_RAW_INT": accuracy_from_gps_raw_int,
    "HEARTBEAT": mode_report,
    "MISSION_CURRENT": mission_progress,
    "POSITION_TARGET_GLOBAL_INT": position_target,
    "NAV_CONTROLLER_OUTPUT": nav_target,
    "POSITION_TARGET_LOCAL_NED": local_target,
    "LOCAL_POSITION_NED": local_position,
    "COMMAND_LONG": takeoff_command,
    "COMMAND_INT": takeoff_command,
}


def decode(msg):
    """The observation a pymavlink message carries, or None."""
    convert = DECODE.get(msg.get_type())
    return None if convert is None else convert(msg)


# --- columns of many payloads (replay) -------------------------------------------------


def _rows(fields, names):
    return zip(*(fields[f].tolist() for f in names))


def mode_reports(fields) -> list[ModeReport]:
    return [ModeReport(is_vehicle(t, a), t, a, m)
            for t, a, m in _rows(fields, ("type", "autopilot", "custom_mode"))]


def mission_progresses(fields) -> list[MissionProgress]:
    return [MissionProgress(*row) for row in _rows(fields, ("seq", "total"))]


def position_targets(fields) -> list[PositionTarget | None]:
    return [None if mask & POSITION_IGNORED else
            _target(lat, lon, alt, frame, mask, vx, vy, vz)
            for mask, lat, lon, alt, frame, vx, vy, vz in _rows(
                fields, ("type_mask", "lat_int", "lon_int", "alt", "coordinate_frame", "vx",
                         "vy", "vz"))]


def nav_targets(fields) -> list[NavTarget]:
    return [NavTarget(*row) for row in _rows(fields, ("target_bearing", "wp_dist"))]


def local_targets(fields) -> list[LocalTarget | None]:
    return [_local(*row) for row in _rows(fields, ("type_mask", "coordinate_frame", "x", "y",
                                                   "z", "vx", "vy", "vz", "time_boot_ms"))]


def takeoff_commands_long(fields) -> list[TakeoffCommand | None]:
    return [TakeoffCommand(target, z, None) if command == NAV_TAKEOFF else None
            for command, target, z in _rows(fields, ("command", "target_system", "param7"))]


def takeoff_commands_int(fields) -> list[TakeoffCommand | None]:
    return [TakeoffCommand(target, z, frame) if command == NAV_TAKEOFF else None
            for command, target, z, frame in _rows(fields, ("command", "target_system", "z",
                                                            "frame"))]


def local_positions(fields) -> list[LocalPosition]:
    return [LocalPosition(t / 1000.0, x, y, z)
            for t, x, y, z in _rows(fields, ("time_boot_ms", "x", "y", "z"))]


HEARTBEAT = mavlink.MAVLINK_MSG_ID_HEARTBEAT
GPS_RAW_INT = mavlink.MAVLINK_MSG_ID_GPS_RAW_INT
GLOBAL_POSITION_INT = mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT

GPS_GLOBAL_ORIGIN = mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN
HOME_POSITION = mavlink.MAVLINK_MSG_ID_HOME_POSITION

COLUMN_DECODERS = ((HEARTBEAT, mode_reports), (GPS_RAW_INT, accuracies_from_columns),
                   (GLOBAL_POSITION_INT, plots_from_columns),
                   (GPS_GLOBAL_ORIGIN, partial(origin_reports_from_columns, "GPS_GLOBAL_ORIGIN")),
                   (HOME_POSITION, partial(origin_reports_from_columns, "HOME_POSITION")))
"""What replay decodes of a tlog: who is the autopilot, GPS accuracy and fix, the plots,
where the autopilot's own frame is."""
COMMAND_LONG = mavlink.MAVLINK_MSG_ID_COMMAND_LONG
COMMAND_INT = mavlink.MAVLINK_MSG_ID_COMMAND_INT
COMMANDS = (COMMAND_LONG, COMMAND_INT)  # a ground station's, to the drone: not the drone's
INTENT_COLUMN_DECODERS = COLUMN_DECODERS + (
    (mavlink.MAVLINK_MSG_ID_MISSION_CURRENT, mission_progresses),
    (mavlink.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT, nav_targets),
    (mavlink.MAVLINK_MSG_ID_POSITION_TARGET_GLOBAL_INT, position_targets),
    (COMMAND_LONG, takeoff_commands_long), (COMMAND_INT, takeoff_commands_int))
"""... and with a motion model that uses intent (daemon.tracking.intent), the intent messages
(a ground station's take-off command to the drone among them)."""
PX4_LOCAL_DECODERS = (
    (mavlink.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED, local_targets),
    (mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED, local_positions))
"""... and of a PX4's tlog, its Offboard target in its local frame, and that frame."""
