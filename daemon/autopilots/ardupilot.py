"""ArduPilot (ArduCopter): its custom_mode numbers, its defaults."""

from __future__ import annotations

from dataclasses import dataclass

from daemon.autopilots.base import COPTER_TYPES, Mode, Profile

MAV_AUTOPILOT_ARDUPILOTMEGA = 3
# ArduCopter's custom_mode numbers of the modes the prediction reads
COPTER_AUTO, COPTER_GUIDED = 3, 4
COPTER_LAND = 9  # LAND: the operator's landing, where the drone is
COPTER_MODES = {COPTER_AUTO: Mode.AUTO, COPTER_GUIDED: Mode.GUIDED, COPTER_LAND: Mode.LAND}
# ArduCopter's WPNAV_SPEED_UP / _DN defaults (250, 150 cm/s)
WPNAV_SPEED_UP_MPS, WPNAV_SPEED_DN_MPS = 2.5, 1.5
# The parameters a manoeuvre is flown at (cm/s, cm/s²): braking LOIT_BRK_ACCEL (default 250),
# climb and descent WPNAV_SPEED_UP / _DN, vertical acceleration WPNAV_ACCEL_Z (100), a
# turn's lateral acceleration WPNAV_ACCEL (250)
LOIT_BRK_ACCEL_MPS2, WPNAV_ACCEL_Z_MPS2, WPNAV_ACCEL_MPS2 = 2.5, 1.0, 2.5
LIMIT_PARAMS = (("brake_mps2", "LOIT_BRK_ACCEL", 0.01), ("climb_mps", "WPNAV_SPEED_UP", 0.01),
                ("descent_mps", "WPNAV_SPEED_DN", 0.01),
                ("vertical_accel_mps2", "WPNAV_ACCEL_Z", 0.01),
                ("turn_accel_mps2", "WPNAV_ACCEL", 0.01))


@dataclass(frozen=True)
class ArduPilot(Profile):
    def mode(self, mav_type: int, custom_mode: int) -> Mode | None:
        if mav_type not in COPTER_TYPES:
            return None  # a plane's or a rover's numbers mean other modes
        return COPTER_MODES.get(custom_mode, Mode.OTHER)


ARDUPILOT = ArduPilot("ArduPilot", MAV_AUTOPILOT_ARDUPILOTMEGA, WPNAV_SPEED_UP_MPS,
                      WPNAV_SPEED_DN_MPS, brake_mps2=LOIT_BRK_ACCEL_MPS2,
                      vertical_accel_mps2=WPNAV_ACCEL_Z_MPS2, turn_accel_mps2=WPNAV_ACCEL_MPS2,
                      limit_params=LIMIT_PARAMS)
