"""The one place pymavlink is imported and its dialect fixed.

pymavlink picks its protocol version from the MAVLINK20 environment variable
at import time and flips it globally when it first meets a MAVLink 2 frame;
fixing it here, before the import, keeps parsing the same everywhere. The
MAVLink 2 parser reads MAVLink 1 frames as well.

`mavlink` is the ardupilotmega dialect (message classes, ids, CRC_EXTRA).
`mavutil` (connections, log files) is imported on first use: it loads every
dialect pymavlink has, which replay, the tlog reader and the model never need.
"""

import os

os.environ.setdefault("MAVLINK20", "1")

from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

__all__ = ["mavlink"]  # and mavutil, on first use (__getattr__ below)


def __getattr__(name):
    if name == "mavutil":
        from pymavlink import mavutil

        mavutil.set_dialect("ardupilotmega")
        if mavutil.mavlink is not mavlink:  # one dialect module for both, or types differ
            raise ImportError("pymavlink's mavutil did not load the ardupilotmega v2 dialect")
        return mavutil
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
