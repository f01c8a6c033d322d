"""MAVLink units to SI, converted once at the edge."""

import pytest

from daemon.mav.dialect import mavlink
from daemon.mav.units import accuracy_from_gps_raw_int, plot_from_global_position_int


def test_global_position_int_to_si_and_enu():
    msg = mavlink.MAVLink_global_position_int_message(
        time_boot_ms=123_456, lat=-353632537, lon=1491649246, alt=584_090,
        relative_alt=5_250, vx=500, vy=-120, vz=-30, hdg=27_000)
    p = plot_from_global_position_int(msg)
    assert p.time_boot_s == pytest.approx(123.456)
    assert p.lat_deg == pytest.approx(-35.3632537)
    assert p.lon_deg == pytest.approx(149.1649246)
    assert p.alt_msl_m == pytest.approx(584.09)
    assert p.alt_rel_m == pytest.approx(5.25)
    # NED cm/s (north 5 m/s, west 1.2 m/s, climbing 0.3 m/s) -> ENU m/s
    assert p.vel_enu_mps == pytest.approx((-1.2, 5.0, 0.3))
    assert p.heading_deg == pytest.approx(270.0)


def test_unknown_heading_is_none():
    msg = mavlink.MAVLink_global_position_int_message(0, 1, 1, 0, 0, 0, 0, 0, 65535)
    assert plot_from_global_position_int(msg).heading_deg is None


def test_gps_accuracy_fields():
    msg = mavlink.MAVLink_gps_raw_int_message(
        time_usec=0, fix_type=6, lat=0, lon=0, alt=0, eph=121, epv=200, vel=0, cog=0,
        satellites_visible=10, alt_ellipsoid=0, h_acc=300, v_acc=450, vel_acc=40,
        hdg_acc=0, yaw=0)
    acc = accuracy_from_gps_raw_int(msg)
    assert acc.horizontal_m == pytest.approx(0.3)
    assert acc.vertical_m == pytest.approx(0.45)
    assert acc.speed_mps == pytest.approx(0.04)
    assert acc.hdop == pytest.approx(1.21) and acc.vdop == pytest.approx(2.0)


def test_gps_accuracy_not_sent_is_none():
    msg = mavlink.MAVLink_gps_raw_int_message(0, 3, 0, 0, 0, 65535, 65535, 0, 0, 8)
    acc = accuracy_from_gps_raw_int(msg)
    assert (acc.horizontal_m, acc.vertical_m, acc.speed_mps, acc.hdop, acc.vdop) == (
        None, None, None, None, None)
