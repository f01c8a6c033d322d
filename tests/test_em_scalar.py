"""The few-pairs path of daemon.em (plain floats, daemon.model.em_scalar) gives the same
numbers as the vectorised path: bit for bit, NaNs included, for both shapes,
per-pair sizes, constant margins, tangents, starts inside and motionless pairs.
(Only the sign of a zero may differ: numpy's own SIMD and plain loops disagree on
which of -0.0 and 0.0 a tie gives; -0.0 == 0.0 everywhere it is used.)"""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from daemon.model import em

COORD = st.one_of(
    st.floats(-200, 200, allow_nan=False),
    st.sampled_from([0.0, -0.0, 5.0, -5.0, 2.0, -2.0, 1e-12, -1e-12, 1e5, 3.0, 4.0]),
)
VEL = st.one_of(
    st.floats(-30, 30, allow_nan=False),
    st.sampled_from([0.0, -0.0, 1e-9, -1e-9, 1e-170, 10.0, -10.0]),
)
SIZE = st.one_of(st.floats(0.1, 50, allow_nan=False), st.sampled_from([5.0, 2.0, 1.0]))


def vector_path(*args, **kwargs):
    with pytest.MonkeyPatch.context() as m:
        m.setattr(em, "SCALAR_PAIRS_UP_TO", -1)
        return em.predict(*args, **kwargs)


def assert_same(a: em.Prediction, b: em.Prediction):
    for field in ("conflict", "t_in_s", "t_out_s", "t_cpa_s", "cpa_horizontal_m",
                  "cpa_vertical_m"):
        x, y = getattr(a, field), getattr(b, field)
        assert x.shape == y.shape and x.dtype == y.dtype, field
        assert np.array_equal(x, y, equal_nan=True), (field, x, y)


@given(st.lists(st.tuples(st.tuples(COORD, COORD, COORD), st.tuples(VEL, VEL, VEL)),
                min_size=1, max_size=em.SCALAR_PAIRS_UP_TO),
       SIZE, SIZE, st.sampled_from(["ellipsoid", "cylinder"]), st.sampled_from([0.0, 10.0, 20.0]))
def test_few_pairs_are_predicted_exactly_as_the_vectorised_path(pairs, a, c,
                                                                 shape, lookahead_s):
    s = np.array([p[0] for p in pairs])
    v = np.array([p[1] for p in pairs])
    volume = em.Ellipsoid(a, c) if shape == "ellipsoid" else em.Cylinder(a, c)
    assert_same(em.predict(s, v, volume, lookahead_s), vector_path(s, v, volume,
                                                                    lookahead_s))


@given(st.lists(st.tuples(st.tuples(COORD, COORD, COORD), st.tuples(VEL, VEL, VEL), SIZE, SIZE,
                          st.floats(0, 3), st.floats(0, 3)),
                min_size=1, max_size=em.SCALAR_PAIRS_UP_TO),
       st.sampled_from(["ellipsoid", "cylinder"]))
def test_per_pair_sizes_and_constant_margins_too(pairs, shape):
    s = np.array([p[0] for p in pairs])
    v = np.array([p[1] for p in pairs])
    a, c = np.array([p[2] for p in pairs]), np.array([p[3] for p in pairs])
    margins = em.Margins(np.array([p[4] for p in pairs]), np.array([p[5] for p in pairs]))
    volume = em.Ellipsoid(a, c) if shape == "ellipsoid" else em.Cylinder(a, c)
    assert_same(em.predict(s, v, volume, 10.0, margins),
                vector_path(s, v, volume, 10.0, margins))


def test_one_pair_in_gives_zero_dimensional_fields_on_both_paths():
    args = (np.array([-50.0, 0, 0]), np.array([10.0, 0, 0]), em.Ellipsoid(5, 2), 10)
    few, vec = em.predict(*args), vector_path(*args)
    assert few.conflict.shape == () and bool(few.conflict)
    assert float(few.t_in_s) == 4.5 and float(few.t_cpa_s) == 5.0
    assert_same(few, vec)


DRONE = st.tuples(st.tuples(COORD, COORD, COORD), st.tuples(VEL, VEL, VEL))


@given(st.lists(DRONE, min_size=2, max_size=4), st.sampled_from(["ellipsoid", "cylinder"]))
def test_predict_pairs_few_prunes_and_predicts_as_the_vectorised_path(drones, shape):
    pos = [d[0] for d in drones]
    vel = [d[1] for d in drones]
    volume = em.Ellipsoid(5.0, 2.0) if shape == "ellipsoid" else em.Cylinder(5.0, 2.0)
    pairs, graded = em.predict_pairs_few(pos, vel, volume, (20.0, 10.0))
    with pytest.MonkeyPatch.context() as m:
        m.setattr(em, "SCALAR_PAIRS_UP_TO", -1)
        vec_pairs, vec = em.predict_pairs_graded(np.array(pos), np.array(vel), volume,
                                                 (20.0, 10.0))
    assert [tuple(p) for p in vec_pairs.tolist()] == pairs
    for few, prediction in zip(graded, vec):
        columns = [getattr(prediction, f).tolist() for f in (
            "conflict", "t_in_s", "t_out_s", "t_cpa_s", "cpa_horizontal_m", "cpa_vertical_m")]
        expected = list(zip(*columns))
        assert np.array_equal(np.array(few, dtype=float).reshape(-1, 6),
                              np.array(expected, dtype=float).reshape(-1, 6), equal_nan=True)


@given(st.lists(DRONE, min_size=2, max_size=5), st.sampled_from(["ellipsoid", "cylinder"]))
def test_entries_alone_are_the_predictions_entries_on_both_paths(drones, shape):
    pos = [d[0] for d in drones]
    vel = [d[1] for d in drones]
    volume = em.Ellipsoid(5.0, 2.0) if shape == "ellipsoid" else em.Cylinder(5.0, 2.0)
    pairs = [(i, j) for i in range(len(pos)) for j in range(i + 1, len(pos))]
    windows = (20.0, 4.0, 10.0)
    _, graded = em.predict_pairs_few(pos, vel, volume, windows, pairs)
    few = em.entries_few(pos, vel, volume, windows, pairs)
    assert np.array_equal(np.array(few, dtype=float),
                          np.array(graded, dtype=float)[..., :3], equal_nan=True)
    idx = np.array(pairs)
    s = np.array(pos)[idx[:, 1]] - np.array(pos)[idx[:, 0]]
    v = np.array(vel)[idx[:, 1]] - np.array(vel)[idx[:, 0]]
    with pytest.MonkeyPatch.context() as m:
        m.setattr(em, "SCALAR_PAIRS_UP_TO", -1)
        full = em.predict_graded(s, v, volume, windows)
        alone = em.entries_graded(s, v, volume, windows)
    for p, (conflict, t_in, t_out) in zip(full, alone):
        assert np.array_equal(p.conflict, conflict)
        assert np.array_equal(p.t_in_s, t_in, equal_nan=True)
        assert np.array_equal(p.t_out_s, t_out, equal_nan=True)
