"""The one place pymavlink is imported and its dialect fixed.

pymavlink picks its protocol version from the MAVLINK20 environment variable
at import time and flips it globally when it first meets a MAVLink 2 frame;
fixing it here, before the import, keeps parsing the same everywhere. The
MAVLink 2 parser reads MAVLink 1 frames as well.
"""

import os

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402

mavutil.set_dialect("ardupilotmega")
mavlink = mavutil.mavlink

__all__ = ["mavlink", "mavutil"]
