"""Geodetic -> site ENU: against pymap3d and values worked by hand."""

import math

import pymap3d
import pytest

from daemon.mav.units import Plot
from daemon.tracking.geodesy import SiteOrigin, geodetic_to_enu, plot_to_enu


def plot(lat, lon, alt_msl, alt_rel=0.0):
    return Plot(0.0, lat, lon, alt_msl, alt_rel, (0, 0, 0), None, 1, 1)


def test_hand_values_at_the_equator():
    o = SiteOrigin(0.0, 0.0, 0.0)
    # One thousandth of a degree of longitude at the equator: a/1000 * pi/180.
    e, n, u = geodetic_to_enu(0.0, 0.001, 0.0, o)
    assert e == pytest.approx(6378137.0 * math.radians(0.001), abs=1e-3)
    assert n == pytest.approx(0.0, abs=1e-6)
    # Ten metres up is ten metres up.
    assert geodetic_to_enu(0.0, 0.0, 10.0, o)[2] == pytest.approx(10.0, abs=1e-9)


def test_hand_value_north_at_the_sitl_site():
    # Meridian radius of curvature M = a(1-e²)/(1-e² sin²phi)^1.5, at height h: M + h.
    a, e2 = 6378137.0, 6.69437999014e-3
    phi = math.radians(-35.3632)
    m = a * (1 - e2) / (1 - e2 * math.sin(phi) ** 2) ** 1.5
    o = SiteOrigin(-35.3632, 149.1652, 584.0)
    _, n, _ = geodetic_to_enu(-35.3632 + 1e-4, 149.1652, 584.0, o)
    assert n == pytest.approx((m + 584.0) * math.radians(1e-4), abs=1e-4)


def test_matches_pymap3d_for_the_recorded_homes():
    o = SiteOrigin(-35.3632, 149.1652, 584.0)
    e, n, u = plot_to_enu(plot(-35.3632539, 149.1649246, 584.0), o, "msl")
    ref = pymap3d.geodetic2enu(-35.3632539, 149.1649246, 584.0, -35.3632, 149.1652, 584.0)
    assert (e, n, u) == pytest.approx(ref, abs=1e-9)
    # scenario.json: drone1's home is 25 m west, 6 m south of the centre.
    assert e == pytest.approx(-25.0, abs=0.05) and n == pytest.approx(-6.0, abs=0.05)


def test_relative_altitude_source_uses_height_above_home():
    o = SiteOrigin(-35.3632, 149.1652, 584.0)
    # MSL says 590.2, the home-relative altitude says 6.0: relative wins when asked.
    p = plot(-35.3632, 149.1652, 590.2, alt_rel=6.0)
    assert plot_to_enu(p, o, "relative")[2] == pytest.approx(6.0, abs=1e-6)
    assert plot_to_enu(p, o, "msl")[2] == pytest.approx(6.2, abs=1e-6)
