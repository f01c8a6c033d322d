"""What the motion models read of a drone (ENU m, m/s, site frame): its state now, its
estimated manoeuvre (daemon.model.kinematics.Motion) and what its autopilot claims it will
do (a claim: daemon.tracking.intent.Claim), and, taking off or landing, the height its
climb stops at or the ground it lands on.

The tracker's TrackState (daemon.tracking.tracker) carries these fields and more; a test
or a study builds a DroneState.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from daemon.model.kinematics import Motion, Vec


@dataclass(frozen=True)
class DroneState:
    """One drone as the motion models take it. claim: where its autopilot says it goes
    (daemon.tracking.intent.Claim's fields), or None; takeoff_m: taking off, the ENU
    height its climb stops at; floor_m: landing, the ENU height of the ground."""

    pos_m: Vec
    vel_mps: Vec
    motion: Motion | None = None
    claim: Any = None
    takeoff_m: float | None = None
    floor_m: float | None = None
