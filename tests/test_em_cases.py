"""Hand-worked encounters for daemon.em: each number can be checked on paper."""

import math

import numpy as np
import pytest

from daemon.em import Cylinder, Ellipsoid, predict, predict_sampled

ELL = Ellipsoid(horizontal_m=5.0, vertical_m=2.0)
CYL = Cylinder(radius_m=5.0, half_height_m=2.0)
BOTH = [ELL, CYL]


def one(rel_pos, rel_vel, volume, lookahead_s=10.0):
    p = predict(np.array(rel_pos, float), np.array(rel_vel, float), volume, lookahead_s)
    return {k: float(getattr(p, k)) for k in ("t_in_s", "t_out_s", "t_cpa_s",
                                               "cpa_horizontal_m", "cpa_vertical_m")} | {
        "conflict": bool(p.conflict)}


@pytest.mark.parametrize("volume", BOTH)
def test_head_on_same_altitude(volume):
    # 50 m apart, closing at 10 m/s: the 5 m boundary is reached at 4.5 s, left at 5.5 s.
    r = one([-50, 0, 0], [10, 0, 0], volume)
    assert r["conflict"]
    assert r["t_in_s"] == pytest.approx(4.5)
    assert r["t_out_s"] == pytest.approx(5.5)
    assert r["t_cpa_s"] == pytest.approx(5.0)
    assert r["cpa_horizontal_m"] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("volume", BOTH)
def test_crossing_at_right_angles(volume):
    # L flies east at 5 m/s, M flies north at 5 m/s; both reach the crossing at t = 6 s.
    # Relative: M starts 30 m west-south... at (30, -30) relative and moves (-5, 5).
    r = one([30, -30, 0], [-5, 5, 0], volume)
    assert r["conflict"]
    half = 5.0 / math.hypot(5, 5)  # time to cross one semi-axis at |R| = 7.07 m/s
    assert r["t_in_s"] == pytest.approx(6 - half)
    assert r["t_out_s"] == pytest.approx(6 + half)
    assert r["t_cpa_s"] == pytest.approx(6.0)


@pytest.mark.parametrize("volume", BOTH)
def test_overtaking_is_clipped_to_the_lookahead(volume):
    r = one([-20, 0, 0], [2, 0, 0], volume)
    assert r["conflict"]
    assert r["t_in_s"] == pytest.approx(7.5)
    assert r["t_out_s"] == pytest.approx(10.0)  # would leave at 12.5 s
    assert r["t_cpa_s"] == pytest.approx(10.0)
    assert r["cpa_horizontal_m"] == pytest.approx(0.0)


@pytest.mark.parametrize("volume", BOTH)
def test_parallel_tracks_15m_apart_are_safe(volume):
    r = one([40, 15, 0], [-10, 0, 0], volume)
    assert not r["conflict"]
    assert math.isnan(r["t_in_s"]) and math.isnan(r["t_out_s"])
    assert r["t_cpa_s"] == pytest.approx(4.0)
    assert r["cpa_horizontal_m"] == pytest.approx(15.0)


@pytest.mark.parametrize("volume", BOTH)
def test_already_in_conflict_starts_at_zero(volume):
    r = one([1, 1, 0.5], [3, 0, 0], volume)
    assert r["conflict"] and r["t_in_s"] == 0.0
    assert r["t_out_s"] > 0


@pytest.mark.parametrize("volume", BOTH)
def test_no_relative_motion_inside_is_conflict_for_the_whole_lookahead(volume):
    r = one([1, -2, 1], [0, 0, 0], volume)
    assert r["conflict"]
    assert (r["t_in_s"], r["t_out_s"], r["t_cpa_s"]) == (0.0, 10.0, 0.0)


@pytest.mark.parametrize("volume", BOTH)
def test_no_relative_motion_outside_is_never_conflict(volume):
    r = one([6, 0, 0], [0, 0, 0], volume)
    assert not r["conflict"]
    assert r["t_cpa_s"] == 0.0 and r["cpa_horizontal_m"] == pytest.approx(6.0)


@pytest.mark.parametrize("volume", BOTH)
def test_tiny_relative_velocity(volume):
    r = one([6, 0, 0], [-1e-12, 0, 0], volume)
    assert not r["conflict"]
    r = one([4, 0, 0], [1e-300, 0, 0], volume)
    assert r["conflict"] and r["t_in_s"] == 0.0 and r["t_out_s"] == 10.0


@pytest.mark.parametrize("volume", BOTH)
def test_purely_vertical_approach(volume):
    # M 20 m below, climbing at 4 m/s: the 2 m half-height is reached at 4.5 s.
    r = one([0, 0, -20], [0, 0, 4], volume)
    assert r["conflict"]
    assert r["t_in_s"] == pytest.approx(4.5)
    assert r["t_out_s"] == pytest.approx(5.5)
    assert r["cpa_vertical_m"] == pytest.approx(0.0)


def test_tangent_touches_the_closed_ellipsoid_but_not_the_open_cylinder():
    # Passing 5 m abeam at 1 m/s touches the 5 m boundary at t = 10 s exactly.
    r = one([-10, 5, 0], [1, 0, 0], ELL, lookahead_s=20)
    assert r["conflict"]
    assert r["t_in_s"] == pytest.approx(10.0) and r["t_out_s"] == pytest.approx(10.0)
    assert not one([-10, 5, 0], [1, 0, 0], CYL, lookahead_s=20)["conflict"]
    # Level flight exactly at the cylinder's half-height never enters the open set.
    assert not one([-10, 0, 2], [1, 0, 0], CYL, lookahead_s=20)["conflict"]
    assert one([-10, 0, 2], [1, 0, 0], Ellipsoid(5, 2), lookahead_s=20)["conflict"]


def test_conflict_starting_exactly_at_and_just_after_the_lookahead():
    assert not one([-50, 0, 0], [10, 0, 0], ELL, lookahead_s=4.49)["conflict"]
    r = one([-50, 0, 0], [10, 0, 0], ELL, lookahead_s=4.5)
    assert r["conflict"] and r["t_in_s"] == r["t_out_s"] == 4.5
    # The open cylinder is not entered at the instant it is reached.
    assert not one([-50, 0, 0], [10, 0, 0], CYL, lookahead_s=4.5)["conflict"]


@pytest.mark.parametrize("volume", BOTH)
def test_large_coordinates_keep_metre_precision(volume):
    # 100 km away at 10 km/s, passing 1 m abeam: entry at (1e5 - sqrt(24)) / 1e4 s.
    r = one([-1e5, 1, 0], [1e4, 0, 0], volume, lookahead_s=20)
    assert r["conflict"]
    assert r["t_in_s"] == pytest.approx((1e5 - math.sqrt(24)) / 1e4, abs=1e-9)
    assert r["t_out_s"] == pytest.approx((1e5 + math.sqrt(24)) / 1e4, abs=1e-9)
    assert r["cpa_horizontal_m"] == pytest.approx(1.0, abs=1e-6)
    # ...and 5.0001 m abeam is a miss.
    assert not one([-1e5, 5.0001, 0], [1e4, 0, 0], volume, lookahead_s=20)["conflict"]


def test_ellipsoid_is_narrower_than_cylinder_off_axis():
    # At (3.5, 0, 1.5): (3.5/5)^2 + (1.5/2)^2 = 1.0525 > 1, outside the ellipsoid,
    # but inside the cylinder (3.5 < 5, 1.5 < 2).
    assert not one([3.5, 0, 1.5], [0, 0, 0], ELL)["conflict"]
    assert one([3.5, 0, 1.5], [0, 0, 0], CYL)["conflict"]


@pytest.mark.parametrize("volume", BOTH)
def test_vectorised_and_single_pair_agree(volume):
    pos = np.array([[-50, 0, 0], [40, 15, 0], [1, 1, 0.5]], float)
    vel = np.array([[10, 0, 0], [-10, 0, 0], [3, 0, 0]], float)
    many = predict(pos, vel, volume, 10.0)
    assert many.conflict.shape == (3,)
    assert list(many.conflict) == [True, False, True]
    for i in range(3):
        single = predict(pos[i], vel[i], volume, 10.0)
        assert single.conflict.shape == ()
        np.testing.assert_equal(float(single.t_in_s), many.t_in_s[i])


def test_sampling_with_n4_misses_what_the_exact_test_catches():
    # READING-NOTES: p = 10 s, |R| = 10 m/s: samples 25 m apart straddle the 5 m ellipsoid.
    s, v = np.array([-37.5, 0, 0]), np.array([10.0, 0, 0])
    assert not predict_sampled(s, v, ELL, 10.0, n=4)
    exact = predict(s, v, ELL, 10.0)
    assert exact.conflict and float(exact.t_in_s) == pytest.approx(3.25)


def test_sampled_algorithm_tests_both_ends_of_the_segment():
    ell = Ellipsoid(5, 2)
    assert predict_sampled([1, 0, 0], [100, 0, 0], ell, 10, n=2)  # M itself inside
    assert predict_sampled([-100, 0, 0], [10, 0, 0], ell, 10, n=2)  # M_p inside
    assert not predict_sampled([-100, 0, 0], [10, 0, 0], ell, 9, n=2)


@pytest.mark.parametrize("bad", [0, -1, float("nan"), float("inf")])
def test_volume_sizes_are_validated(bad):
    with pytest.raises(ValueError, match="horizontal_m"):
        Ellipsoid(bad, 2)
    with pytest.raises(ValueError, match="half_height_m"):
        Cylinder(5, bad)


def test_shapes_and_lookahead_are_validated():
    with pytest.raises(ValueError, match="shape"):
        predict(np.zeros((4, 2)), np.zeros((4, 2)), ELL, 10)
    with pytest.raises(ValueError, match="differ"):
        predict(np.zeros((4, 3)), np.zeros((5, 3)), ELL, 10)
    with pytest.raises(ValueError, match="lookahead_s"):
        predict(np.zeros(3), np.zeros(3), ELL, -1)
