"""What each autopilot family does its own way, one module per family behind one interface
(daemon.autopilots.base.Profile), picked from the HEARTBEAT's MAV_AUTOPILOT: its flight modes
as the project's (Mode), its landing rule, its default speeds, how it counts its mission and
frames its take-off, how it reports targets and its local frame, which fence and mission
protocol it speaks. Links, replay, the tracker, intent, the scan and evaluate's truth ask
the profile; nothing else spells an autopilot's numbers.

A new autopilot family: a module here with its Profile, and a line in PROFILES."""

from daemon.autopilots.ardupilot import ARDUPILOT
from daemon.autopilots.base import COPTER_TYPES, GENERIC, SETPOINT_MODES, Mode, Profile
from daemon.autopilots.px4 import PX4

PROFILES = {p.autopilot: p for p in (ARDUPILOT, PX4)}

__all__ = ["ARDUPILOT", "COPTER_TYPES", "GENERIC", "Mode", "PROFILES", "PX4", "Profile",
           "SETPOINT_MODES", "profile_for"]


def profile_for(autopilot: int | None) -> Profile:
    """The profile of a HEARTBEAT's MAV_AUTOPILOT (GENERIC for any other)."""
    return PROFILES.get(autopilot, GENERIC)
