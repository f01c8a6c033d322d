"""What each drone flies a manoeuvre at: its autopilot's parameters where they were read
with its mission (`[[drones]] mission = true`), else its autopilot profile's defaults
(daemon.autopilots: ArduCopter's LOIT_BRK_ACCEL, WPNAV_*; PX4's MPC_*). SI units."""

from __future__ import annotations

import math

from daemon.autopilots import Profile
from daemon.guidance.manoeuvres import Limits

FIELDS = ("brake_mps2", "climb_mps", "descent_mps", "vertical_accel_mps2", "turn_accel_mps2")


def limits_for(profile: Profile, params=()) -> Limits:
    """The Limits of a drone of this autopilot profile; params: (name, value) as read (in
    the autopilot's units), each a positive finite number to be used."""
    values = dict(params)
    fields = {f: float(getattr(profile, f)) for f in FIELDS}
    for field, name, to_si in profile.limit_params:
        value = values.get(name)
        if value is not None and math.isfinite(value) and value > 0:
            fields[field] = value * to_si
    return Limits(**fields)

