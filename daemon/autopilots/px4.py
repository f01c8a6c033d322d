"""PX4: its custom_mode (main mode in bits 16-23, sub mode in bits 24-31), its defaults and
conventions."""

from __future__ import annotations

from dataclasses import dataclass

from daemon.autopilots.base import COPTER_TYPES, Mode, Profile

MAV_AUTOPILOT_PX4 = 12
PX4_MAIN_AUTO = 4
PX4_MAIN_OFFBOARD = 6  # flown to setpoints a companion or script streams
# AUTO's sub modes: Hold (LOITER, which also flies a DO_REPOSITION to its target and stops
# there) flies as GUIDED, Mission as AUTO, Land as LAND; any other (Takeoff, Return) as OTHER.
PX4_AUTO_SUB = {3: Mode.GUIDED, 4: Mode.AUTO, 6: Mode.LAND}
# PX4's MPC_Z_V_AUTO_UP / _DN defaults (m/s; read from the PX4 SITL, 2026-12-23)
PX4_Z_V_AUTO_UP_MPS, PX4_Z_V_AUTO_DN_MPS = 3.0, 1.5
# The parameters a manoeuvre is flown at (m/s, m/s²; defaults from the PX4 SITL bundle's
# parameter metadata, etc/extras/parameters.json): braking and a turn's lateral acceleration
# MPC_ACC_HOR (3.0, the autonomous modes' acceleration), climb and descent MPC_Z_V_AUTO_UP /
# _DN, vertical acceleration MPC_ACC_DOWN_MAX (3.0; the lesser of it and MPC_ACC_UP_MAX, 4.0)
PX4_ACC_HOR_MPS2, PX4_ACC_DOWN_MAX_MPS2 = 3.0, 3.0
LIMIT_PARAMS = (("brake_mps2", "MPC_ACC_HOR", 1.0), ("climb_mps", "MPC_Z_V_AUTO_UP", 1.0),
                ("descent_mps", "MPC_Z_V_AUTO_DN", 1.0),
                ("vertical_accel_mps2", "MPC_ACC_DOWN_MAX", 1.0),
                ("turn_accel_mps2", "MPC_ACC_HOR", 1.0))


def px4_main_mode(custom_mode: int) -> int:
    """A PX4 custom_mode's main mode (bits 16-23)."""
    return (custom_mode >> 16) & 0xFF


def px4_sub_mode(custom_mode: int) -> int:
    """A PX4 custom_mode's sub mode (bits 24-31)."""
    return (custom_mode >> 24) & 0xFF


@dataclass(frozen=True)
class Px4(Profile):
    def mode(self, mav_type: int, custom_mode: int) -> Mode | None:
        if mav_type not in COPTER_TYPES:
            return None
        main = px4_main_mode(custom_mode)
        if main == PX4_MAIN_OFFBOARD:
            return Mode.OFFBOARD
        if main == PX4_MAIN_AUTO:
            return PX4_AUTO_SUB.get(px4_sub_mode(custom_mode), Mode.OTHER)
        return Mode.OTHER


PX4 = Px4("PX4", MAV_AUTOPILOT_PX4, PX4_Z_V_AUTO_UP_MPS, PX4_Z_V_AUTO_DN_MPS,
          brake_mps2=PX4_ACC_HOR_MPS2, vertical_accel_mps2=PX4_ACC_DOWN_MAX_MPS2,
          turn_accel_mps2=PX4_ACC_HOR_MPS2, limit_params=LIMIT_PARAMS,
          mission_total_has_home=True, takeoff_msl_unsaid=True, target_streams=False,
          local_frame=True, fence_protocol="px4", mission_protocol="px4")
