"""What the motion models read of a drone (ENU m, m/s, site frame): its state now, its
estimated manoeuvre (daemon.model.kinematics.Motion) and what its autopilot claims it will
do (a Claim, which the tracker builds: daemon.tracking.intent), and, taking off or
landing, the height its climb stops at or the ground it lands on. The model defines these
types; tracking fills them.

The tracker's TrackState (daemon.tracking.tracker) carries these fields and more; a test
or a study builds a DroneState.
"""

from __future__ import annotations

from dataclasses import dataclass

from daemon.model.kinematics import Motion, Vec

# A claim's vertical speeds when none are given (m/s): ArduCopter's WPNAV_SPEED_UP / _DN
# defaults, as daemon.autopilots.ardupilot has them (the model imports none of it; a test
# keeps the two the same).
CLIMB_MPS, DESCENT_MPS = 2.5, 1.5


@dataclass(frozen=True)
class Claim:
    """A drone's claimed destination (ENU m; z None when only the horizontal is
    known), whether it stops there, and when the claim arrived (host clock s)."""

    target_m: tuple[float, float, float | None]
    stop: bool
    arrival_s: float
    max_speed_mps: float | None = None  # AUTO with the mission read: the plan's speed
    # AUTO with the mission read and placed: the next items' positions after the target
    # (ENU m; z None where unknown), up to the first the drone stops at, and whether the
    # last of them is such a stop. Without it: a survey's lane flown back, told from the
    # last waypoints (IntentState.lane_back), or ().
    then_m: tuple[tuple[float, float, float | None], ...] = ()
    then_stop: bool = False
    on_plan: bool = False  # AUTO, and the mission was read and placed
    # The vertical speeds the mission climbs and descends at (WPNAV_SPEED_UP / _DN, m/s;
    # the autopilot's defaults where the parameters were not read: the tracker's
    # IntentState; these defaults, for a claim built without them, are ArduCopter's).
    climb_mps: float = CLIMB_MPS
    descent_mps: float = DESCENT_MPS
    # A streamed setpoint (a moving target, ArduPilot): its velocity (ENU m/s) and the rate
    # its course turns at over the last STREAM_TURN_S (rad/s, counterclockwise; 0 until
    # two setpoints that far apart were seen).
    stream_vel_mps: tuple[float, float, float] | None = None
    stream_turn_rps: float = 0.0
    auto: bool = False  # claimed in AUTO: a mission item, flown to along its leg
    # AUTO without the mission's next items: the polygon the last waypoints make
    # (IntentState.polygon: a circle flown as waypoints), as (corner turn rad,
    # counterclockwise; leg m; course of the leg to the target, rad), or None.
    polygon: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class DroneState:
    """One drone as the motion models take it. claim: where its autopilot says it goes
    (a Claim), or None; takeoff_m: taking off, the ENU height its climb stops at;
    floor_m: landing, the ENU height of the ground."""

    pos_m: Vec
    vel_mps: Vec
    motion: Motion | None = None
    claim: Claim | None = None
    takeoff_m: float | None = None
    floor_m: float | None = None
