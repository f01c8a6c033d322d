"""The interface every autopilot profile gives (daemon.autopilots): the project's flight
modes and the rules where autopilots differ. GENERIC is an autopilot nobody described: no
modes read (so no intent), ArduPilot's conventions elsewhere."""

from __future__ import annotations

import enum
from dataclasses import dataclass

# MAV_TYPE of the copters whose modes are read: quad, coaxial, helicopter, hexa, octo, tricopter
COPTER_TYPES = frozenset({2, 3, 4, 13, 14, 15})


class Mode(enum.Enum):
    """A copter's flight mode as the prediction reads it, whatever the autopilot."""

    AUTO = "auto"  # flying its mission
    GUIDED = "guided"  # flying to a target the ground station sets (or holding at one)
    OFFBOARD = "offboard"  # flying to setpoints a companion streams (PX4 Offboard)
    LAND = "land"  # landing where it is (the operator's landing)
    OTHER = "other"  # any other: manual, loiter, return, take-off ...


SETPOINT_MODES = frozenset({Mode.GUIDED, Mode.OFFBOARD})  # flown to targets set from outside


@dataclass(frozen=True)
class Profile:
    """One autopilot family.

    name: for messages; autopilot: its MAV_AUTOPILOT (None: any other);
    climb_mps, descent_mps: its default vertical speeds in missions (m/s) where none was read;
    brake_mps2, vertical_accel_mps2, turn_accel_mps2: its default braking deceleration,
    vertical acceleration and lateral (turning) acceleration (m/s²), what resolution guidance
    flies a manoeuvre at where the parameters were not read; limit_params: the parameters
    that set them and climb_mps / descent_mps, as (field, parameter, factor to SI);
    mission_total_has_home: MISSION_CURRENT's total counts the home item (so the last item's
    seq is total - 1; ArduPilot's leaves it out); takeoff_msl_unsaid: a take-off command
    whose frame is not said gives an altitude above sea level (PX4), not above home;
    target_streams: a moving POSITION_TARGET_GLOBAL_INT is a setpoint stream to follow
    (ArduPilot's GUIDED), not a navigator's waypoint sent with the velocity of the moment;
    local_frame: it reports LOCAL_POSITION_NED and, in Offboard, its target only in that
    frame (POSITION_TARGET_LOCAL_NED), so both are read and tied to its plots;
    fence_protocol, mission_protocol: which read of daemon.mav.fence / daemon.mav.plan.
    """

    name: str = "other"
    autopilot: int | None = None
    climb_mps: float = 2.5
    descent_mps: float = 1.5
    brake_mps2: float = 2.5
    vertical_accel_mps2: float = 1.0
    turn_accel_mps2: float = 2.5
    limit_params: tuple[tuple[str, str, float], ...] = ()
    mission_total_has_home: bool = False
    takeoff_msl_unsaid: bool = False
    target_streams: bool = True
    local_frame: bool = False
    fence_protocol: str = "ardupilot"
    mission_protocol: str = "ardupilot"

    def mode(self, mav_type: int, custom_mode: int) -> Mode | None:
        """A HEARTBEAT's mode as the project's; None where the modes are not read (not a
        copter, or an autopilot nobody described)."""
        return None

    def landing(self, mode: Mode | None) -> bool:
        """Whether the drone in this mode lands where it is (below the safe height it is
        landing, not sinking; its descent ends on the ground)."""
        return mode is Mode.LAND


GENERIC = Profile()
