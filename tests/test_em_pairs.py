"""predict_pairs: every conflicting pair of N drones is found, with or without pruning."""

import numpy as np
import pytest

from daemon.em import Cylinder, Ellipsoid, Margins, predict, predict_pairs


def all_pairs(pos, vel, volume, lookahead_s, margins=None):
    i, j = np.triu_indices(len(pos), k=1)
    if margins is not None:
        margins = margins.for_pairs(np.column_stack([i, j]))
    pred = predict(pos[j] - pos[i], vel[j] - vel[i], volume, lookahead_s, margins)
    return {(a, b): k for k, (a, b) in enumerate(zip(i, j))}, pred


def fleet(rng, n, spread_m, speed_mps):
    pos = rng.uniform(-spread_m, spread_m, (n, 3))
    pos[:, 2] = rng.uniform(0, 20, n)
    vel = rng.uniform(-speed_mps, speed_mps, (n, 3))
    vel[:, 2] *= 0.2
    return pos, vel


@pytest.mark.parametrize("n", [2, 10, 128, 129, 300, 1500])
@pytest.mark.parametrize("volume", [Ellipsoid(5, 2), Cylinder(5, 2)])
def test_no_conflicting_pair_is_dropped(n, volume):
    rng = np.random.default_rng(n)
    pos, vel = fleet(rng, n, spread_m=8.0 * np.sqrt(n) + 20, speed_mps=6)
    pairs, pred = predict_pairs(pos, vel, volume, 10.0)
    assert pairs.dtype.kind == "i" and pairs.shape[1] == 2
    assert np.all(pairs[:, 0] < pairs[:, 1])
    assert len({tuple(p) for p in pairs}) == len(pairs)
    index, ref = all_pairs(pos, vel, volume, 10.0)
    expected = {pair for pair, k in index.items() if ref.conflict[k]}
    found = {tuple(p) for p, c in zip(pairs.tolist(), pred.conflict) if c}
    assert found == expected
    assert len(expected) > 0 or n <= 10
    for (a, b), t_in in zip(pairs.tolist(), pred.t_in_s):
        k = index[(a, b)]
        np.testing.assert_equal(t_in, ref.t_in_s[k])


def test_per_drone_margins_add_up_per_pair():
    rng = np.random.default_rng(5)
    pos, vel = fleet(rng, 200, 120, 5)
    share = Margins(horizontal_m=rng.uniform(0, 2, 200), vertical_m=0.5,
                    horizontal_mps=rng.uniform(0, 0.3, 200))
    pairs, pred = predict_pairs(pos, vel, Ellipsoid(5, 2), 10.0, share)
    index, ref = all_pairs(pos, vel, Ellipsoid(5, 2), 10.0, share)
    expected = {pair for pair, k in index.items() if ref.conflict[k]}
    found = {tuple(p) for p, c in zip(pairs.tolist(), pred.conflict) if c}
    assert found == expected and expected


def test_large_absolute_coordinates():
    # A site 100 km from the frame origin: relative geometry is what counts.
    pos = np.array([[1e5, 1e5, 10.0], [1e5 - 50, 1e5 + 0.5, 10.0]])
    vel = np.array([[0.0, 0, 0], [10.0, 0, 0]])
    pairs, pred = predict_pairs(pos, vel, Ellipsoid(5, 2), 10.0)
    assert pairs.tolist() == [[0, 1]]
    assert pred.conflict[0]
    assert pred.t_in_s[0] == pytest.approx((50 - np.sqrt(25 - 0.25)) / 10, abs=1e-6)


def test_fewer_than_two_drones_have_no_pairs():
    pairs, pred = predict_pairs(np.zeros((1, 3)), np.zeros((1, 3)), Ellipsoid(5, 2), 10)
    assert pairs.shape == (0, 2) and len(pred) == 0
