"""Autopilot profiles (daemon.autopilots): each family's modes as the project's, its rules,
and its numbers checked against pymavlink's own tables."""

import pytest
from pymavlink import mavutil

from daemon.autopilots import ARDUPILOT, GENERIC, PX4, Mode, profile_for
from daemon.autopilots.base import COPTER_TYPES
from daemon.mav.dialect import mavlink

QUAD = mavlink.MAV_TYPE_QUADROTOR


def px4_mode(main: int, sub: int = 0) -> int:
    return main << 16 | sub << 24


def test_each_autopilot_is_picked_from_its_heartbeats_mav_autopilot():
    assert profile_for(mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA) is ARDUPILOT
    assert profile_for(mavlink.MAV_AUTOPILOT_PX4) is PX4
    assert profile_for(mavlink.MAV_AUTOPILOT_GENERIC) is GENERIC
    assert profile_for(None) is GENERIC
    assert GENERIC.mode(QUAD, 3) is None  # nobody described its modes: no intent read


@pytest.mark.parametrize("name, mode", [("AUTO", Mode.AUTO), ("GUIDED", Mode.GUIDED),
                                        ("LAND", Mode.LAND), ("LOITER", Mode.OTHER),
                                        ("RTL", Mode.OTHER)])
def test_arducopters_modes_by_pymavlinks_names(name, mode):
    number = {v: k for k, v in mavutil.mode_mapping_acm.items()}[name]
    assert ARDUPILOT.mode(QUAD, number) is mode


def test_a_plane_or_rovers_mode_numbers_are_not_read_as_a_copters():
    assert ARDUPILOT.mode(mavlink.MAV_TYPE_FIXED_WING, 3) is None
    assert PX4.mode(mavlink.MAV_TYPE_GROUND_ROVER, px4_mode(4, 4)) is None


@pytest.mark.parametrize("main, sub, mode", [
    (mavutil.PX4_CUSTOM_MAIN_MODE_AUTO, mavutil.PX4_CUSTOM_SUB_MODE_AUTO_MISSION, Mode.AUTO),
    (mavutil.PX4_CUSTOM_MAIN_MODE_AUTO, mavutil.PX4_CUSTOM_SUB_MODE_AUTO_LOITER, Mode.GUIDED),
    (mavutil.PX4_CUSTOM_MAIN_MODE_AUTO, mavutil.PX4_CUSTOM_SUB_MODE_AUTO_LAND, Mode.LAND),
    (mavutil.PX4_CUSTOM_MAIN_MODE_AUTO, mavutil.PX4_CUSTOM_SUB_MODE_AUTO_RTL, Mode.OTHER),
    (mavutil.PX4_CUSTOM_MAIN_MODE_AUTO, mavutil.PX4_CUSTOM_SUB_MODE_AUTO_TAKEOFF, Mode.OTHER),
    (mavutil.PX4_CUSTOM_MAIN_MODE_OFFBOARD, 0, Mode.OFFBOARD),
    (mavutil.PX4_CUSTOM_MAIN_MODE_POSCTL, 0, Mode.OTHER),
])
def test_px4s_modes_by_pymavlinks_names(main, sub, mode):
    assert PX4.mode(QUAD, px4_mode(main, sub)) is mode


def test_both_land_in_their_land_mode_and_in_no_other():
    for profile in (ARDUPILOT, PX4):
        assert profile.landing(Mode.LAND)
        assert not any(profile.landing(m) for m in Mode if m is not Mode.LAND)


def test_the_copter_types_are_pymavlinks():
    assert COPTER_TYPES == {mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_TYPE_COAXIAL,
                            mavlink.MAV_TYPE_HELICOPTER, mavlink.MAV_TYPE_HEXAROTOR,
                            mavlink.MAV_TYPE_OCTOROTOR, mavlink.MAV_TYPE_TRICOPTER}


def test_where_the_two_differ():
    assert (ARDUPILOT.climb_mps, PX4.climb_mps) == (2.5, 3.0)
    assert PX4.mission_total_has_home and not ARDUPILOT.mission_total_has_home
    assert PX4.local_frame and not ARDUPILOT.local_frame
    assert (ARDUPILOT.fence_protocol, PX4.fence_protocol) == ("ardupilot", "px4")


def test_a_claims_default_vertical_speeds_are_ardupilots():
    """The model's Claim defaults its mission climb and descent speeds (it imports nothing
    of the autopilots): they must stay ArduCopter's WPNAV_SPEED_UP / _DN defaults."""
    from daemon.autopilots.ardupilot import WPNAV_SPEED_DN_MPS, WPNAV_SPEED_UP_MPS
    from daemon.model.inputs import Claim

    claim = Claim((0.0, 0.0, 5.0), True, 0.0)
    assert (claim.climb_mps, claim.descent_mps) == (WPNAV_SPEED_UP_MPS, WPNAV_SPEED_DN_MPS)
