"""Property tests: daemon.em against brute force and an independent exact reference."""

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from daemon.em import Cylinder, Ellipsoid, Margins, predict, predict_sampled
from tests.reference import brute_force, exact_interval

coord = st.floats(-60, 60, allow_nan=False)
speed = st.floats(-15, 15, allow_nan=False)
vec_pos = st.tuples(coord, coord, st.floats(-15, 15))
vec_vel = st.tuples(speed, speed, st.floats(-5, 5))
sizes = st.tuples(st.floats(0.5, 20), st.floats(0.3, 10))
shape = st.sampled_from(["ellipsoid", "cylinder"])
lookahead = st.floats(0.5, 30)


def make(kind, a, c):
    return Ellipsoid(a, c) if kind == "ellipsoid" else Cylinder(a, c)


def dt_margin(s, v, lookahead_s, samples):
    """Time a sample step can hide: the brute force resolves entries to this."""
    return lookahead_s / (samples - 1) * 1.01


@given(vec_pos, vec_vel, shape, sizes, lookahead)
def test_exact_interval_contains_every_sampled_conflict(s, v, kind, ac, p):
    vol = make(kind, *ac)
    pred = predict(np.array(s), np.array(v), vol, p)
    t, inside = brute_force(s, v, vol, p)
    if inside.any():
        assert pred.conflict
        eps = 1e-9 * (1 + p)
        assert float(pred.t_in_s) <= t[inside].min() + eps
        assert float(pred.t_out_s) >= t[inside].max() - eps


@given(vec_pos, vec_vel, shape, sizes, lookahead)
def test_reported_interval_is_inside_the_volume(s, v, kind, ac, p):
    vol = make(kind, *ac)
    pred = predict(np.array(s), np.array(v), vol, p)
    if pred.conflict:
        t_in, t_out = float(pred.t_in_s), float(pred.t_out_s)
        assume(t_out - t_in > 1e-6)
        # Within a relative 1e-9 of the boundary is a tie, not a verdict.
        mid = 0.5 * (t_in + t_out)
        assert make(kind, *(x * (1 + 1e-9) for x in ac)).contains(
            np.array(s) + mid * np.array(v))
        # Just outside the interval (when inside the window) the point is outside.
        for t_edge, sign in ((t_in, -1), (t_out, 1)):
            t = t_edge + sign * 1e-6 * (1 + p)
            if 0 < t < p:
                assert not make(kind, *(x * (1 - 1e-9) for x in ac)).contains(
                    np.array(s) + t * np.array(v))


@given(vec_pos, vec_vel, shape, sizes, lookahead)
def test_swapping_l_and_m_gives_the_same_answer(s, v, kind, ac, p):
    vol = make(kind, *ac)
    a = predict(np.array(s), np.array(v), vol, p)
    b = predict(-np.array(s), -np.array(v), vol, p)
    assert bool(a.conflict) == bool(b.conflict)
    np.testing.assert_allclose(a.t_in_s, b.t_in_s, atol=1e-9)
    np.testing.assert_allclose(a.t_out_s, b.t_out_s, atol=1e-9)
    np.testing.assert_allclose(a.cpa_horizontal_m, b.cpa_horizontal_m, atol=1e-9)


@given(vec_pos, vec_vel, shape, sizes, lookahead,
       st.tuples(*[st.floats(0, 3)] * 2, *[st.floats(0, 0.5)] * 2))
def test_margins_never_shrink_the_conflict_set(s, v, kind, ac, p, m):
    vol = make(kind, *ac)
    plain = predict(np.array(s), np.array(v), vol, p)
    wide = predict(np.array(s), np.array(v), vol, p, Margins(*m))
    if plain.conflict:
        assert wide.conflict
        assert float(wide.t_in_s) <= float(plain.t_in_s) + 1e-9
        assert float(wide.t_out_s) >= float(plain.t_out_s) - 1e-9


@given(vec_pos, vec_vel, shape, sizes, lookahead,
       st.tuples(*[st.floats(0, 3)] * 2, *[st.floats(0.01, 1)] * 2))
def test_growing_margin_never_misses_the_growing_volume(s, v, kind, ac, p, m):
    vol = make(kind, *ac)
    margins = Margins(*m)
    pred = predict(np.array(s), np.array(v), vol, p, margins)

    def at(t):
        return vol.inflated(m[0] + m[2] * t, m[1] + m[3] * t)

    t, inside = brute_force(s, v, vol, p, samples=801, inflate=at)
    if inside.any():
        assert pred.conflict
        assert float(pred.t_in_s) <= t[inside].min() + 1e-9


def test_agrees_with_independent_reference_on_many_random_encounters():
    rng = np.random.default_rng(20261213)
    n = 200_000
    for vol in (Ellipsoid(5.0, 2.0), Cylinder(5.0, 2.0), Ellipsoid(12.0, 3.0)):
        s = rng.uniform(-40, 40, (n, 3)) * [1, 1, 0.1]
        v = rng.uniform(-12, 12, (n, 3)) * [1, 1, 0.3]
        pred = predict(s, v, vol, 10.0)
        conflict, t_in, t_out, disc = exact_interval(s, v, vol, 10.0)
        # Ties at the exact boundary excepted: tangents and grazing entries.
        scale = np.abs(disc).astype(float)
        clear = scale > 1e-6 * np.max(scale)
        assert conflict.sum() > 1000  # the sample exercises conflicts
        assert np.array_equal(pred.conflict[clear], conflict[clear])
        both = clear & conflict
        np.testing.assert_allclose(pred.t_in_s[both], t_in[both], atol=1e-6, rtol=0)
        np.testing.assert_allclose(pred.t_out_s[both], t_out[both], atol=1e-6, rtol=0)


def test_sampled_never_finds_more_than_exact():
    rng = np.random.default_rng(7)
    s = rng.uniform(-60, 60, (50_000, 3)) * [1, 1, 0.1]
    v = rng.uniform(-10, 10, (50_000, 3)) * [1, 1, 0.1]
    for vol in (Ellipsoid(5, 2), Cylinder(5, 2)):
        exact = predict(s, v, vol, 10.0).conflict
        for n in (2, 3, 4):
            sampled = predict_sampled(s, v, vol, 10.0, n)
            assert not np.any(sampled & ~exact)
            assert np.sum(exact & ~sampled) > 0  # sampling misses some


@pytest.mark.parametrize("kind", ["ellipsoid", "cylinder"])
def test_large_coordinates_random(kind):
    # Drones 100 km from the origin, metres apart: relative vectors stay exact.
    rng = np.random.default_rng(3)
    base = rng.uniform(-1e5, 1e5, (10_000, 3))
    rel = rng.uniform(-30, 30, (10_000, 3))
    v = rng.uniform(-5, 5, (10_000, 3))
    vol = make(kind, 5, 2)
    far = predict((base + rel) - base, v, vol, 10.0)
    near = predict(rel, v, vol, 10.0)
    assert np.array_equal(far.conflict, near.conflict) or (
        np.sum(far.conflict != near.conflict) <= 2)  # boundary ties from the 1e-11 rounding
    ok = far.conflict & near.conflict
    np.testing.assert_allclose(far.t_in_s[ok], near.t_in_s[ok], atol=1e-6)
