"""daemon.offline.truth: what was flown, measured exactly from two tracks."""

import math

import numpy as np
import pytest

from daemon import em
from daemon.offline.truth import Track, normalized, pair_truth


def straight(start, vel, t0=1000.0, duration_s=20.0, rate_hz=10.0, height_m=5.0):
    t = t0 + np.arange(0, duration_s + 1e-9, 1 / rate_hz)
    pos = np.array(start) + np.outer(t - t0, vel)
    return Track(t, pos, t, np.full(len(t), height_m))


def test_head_on_entry_is_exact_and_the_closest_approach_is_the_miss_distance():
    # 50 m apart, closing at 10 m/s, 1 m miss: the ellipsoid (5 m) is entered when the
    # horizontal distance is sqrt(25 - 1) m, i.e. (50 - sqrt(24)) / 10 s in.
    a = straight((-25.0, 0.0, 5.0), (5.0, 0.0, 0.0))
    b = straight((25.0, 1.0, 5.0), (-5.0, 0.0, 0.0))
    flown = pair_truth(a, b, em.Ellipsoid(5.0, 2.0))
    assert flown.first_entry_s == pytest.approx(1000.0 + (50 - math.sqrt(24)) / 10, abs=1e-9)
    assert flown.entries[0][1] == pytest.approx(1000.0 + (50 + math.sqrt(24)) / 10, abs=1e-9)
    assert flown.cpa_horizontal_m == pytest.approx(1.0, abs=1e-9)
    assert flown.cpa_vertical_m == pytest.approx(0.0, abs=1e-9)
    assert flown.cpa_normalized == pytest.approx(0.2, abs=1e-9)
    assert flown.cpa_time_s == pytest.approx(1005.0, abs=1e-6)


def test_closest_approach_relative_to_the_volume_not_in_metres():
    # A vertical pass 3 m below and a level pass 4 m aside: in metres the first is
    # closer, relative to a 5 m / 2 m ellipsoid the second (0.8 against 1.5).
    a = straight((0.0, 0.0, 10.0), (0.0, 0.0, 0.0))
    under = straight((-20.0, 0.0, 7.0), (2.0, 0.0, 0.0))
    aside = straight((-20.0, 4.0, 10.0), (2.0, 0.0, 0.0))
    vol = em.Ellipsoid(5.0, 2.0)
    assert pair_truth(a, under, vol).cpa_normalized == pytest.approx(1.5, abs=1e-9)
    assert pair_truth(a, aside, vol).cpa_normalized == pytest.approx(0.8, abs=1e-9)
    assert pair_truth(a, under, vol).entries == ()


def test_cylinder_normalised_distance_is_the_larger_ratio():
    vol = em.Cylinder(5.0, 2.0)
    assert normalized(vol, np.array([3.0, 0.0, 1.5])) == pytest.approx(0.75)
    assert normalized(vol, np.array([4.0, 3.0, 0.0])) == pytest.approx(1.0)


def test_nothing_is_invented_across_a_hole_in_a_track():
    # b's samples stop for 6 s exactly while the straight line between them would
    # pass through a: without samples there, no entry is claimed.
    a = straight((0.0, 0.0, 5.0), (0.0, 0.0, 0.0))
    full = straight((-20.0, 0.0, 5.0), (4.0, 0.0, 0.0))
    holed = Track(*(x[(full.time_s < 1002.0) | (full.time_s > 1008.0)] for x in
                    (full.time_s, full.pos_m, full.height_time_s, full.height_m)))
    assert pair_truth(a, full, em.Ellipsoid(5.0, 2.0)).entries
    assert pair_truth(a, holed, em.Ellipsoid(5.0, 2.0)).entries == ()


def test_two_drones_parked_side_by_side_are_not_an_entry_but_one_flying_in_is():
    parked = straight((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), height_m=0.0)
    beside = straight((3.0, 0.0, 0.0), (0.0, 0.0, 0.0), height_m=0.0)
    assert pair_truth(parked, beside, em.Ellipsoid(5.0, 2.0), 0.5).entries == ()
    assert pair_truth(parked, beside, em.Ellipsoid(5.0, 2.0), 0.0).entries  # rule off
    flying_in = straight((-20.0, 0.0, 0.3), (4.0, 0.0, 0.0), height_m=0.3)
    assert pair_truth(parked, flying_in, em.Ellipsoid(5.0, 2.0), 0.5).entries
