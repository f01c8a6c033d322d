"""Zone volumes (daemon.model.zones): entry and exit times of a polyline path against a
dense sampler of the same path, for every shape, with margins: never a missed entry,
never a late one, and no earlier than the widened zone itself."""

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from daemon.model import zones

coord = st.floats(-30, 30)
height = st.floats(0, 12)
size = st.floats(0.5, 20)
margin = st.floats(0.0, 2.0)

boxes = st.builds(lambda c, z, s, h: zones.Box((c[0], c[1], z), s, h),
                  st.tuples(coord, coord), height, st.tuples(size, size, size),
                  st.floats(-180, 360))
cylinders = st.builds(lambda c, r, lo, dh: zones.Column(c, r, lo, lo + dh),
                      st.tuples(coord, coord), size, height, size)
floors = st.builds(zones.Floor, st.floats(0.0, 5.0))


@st.composite
def prisms(draw):
    """Star-shaped simple polygons (concave ones among them), either orientation."""
    n = draw(st.integers(3, 8))
    cx, cy = draw(coord), draw(coord)
    angles = sorted(draw(st.lists(st.floats(0, 2 * math.pi - 0.01), min_size=n, max_size=n,
                                  unique=True)))
    if min(np.diff(angles + [angles[0] + 2 * math.pi])) < 0.2:
        angles = list(np.linspace(0, 2 * math.pi, n, endpoint=False))
    radii = draw(st.lists(st.floats(2, 20), min_size=n, max_size=n))
    v = [(cx + r * math.cos(a), cy + r * math.sin(a)) for a, r in zip(angles, radii)]
    if draw(st.booleans()):
        v = v[::-1]
    lo = draw(height)
    return zones.Prism(tuple(v), lo, lo + draw(size))


@st.composite
def holed_prisms(draw):
    """A star-shaped polygon with one or two star-shaped holes well inside it (a canton
    with its airport cut out): the holes are not part of the zone."""
    outer = draw(prisms())
    v = np.array(outer.vertices_m)
    c = v.mean(axis=0)
    inner = float(np.min(np.linalg.norm(v - c, axis=1)))
    holes = []
    for k in range(draw(st.integers(1, 2))):
        n = draw(st.integers(3, 6))
        r = draw(st.lists(st.floats(0.15, 0.4), min_size=n, max_size=n))
        shift = (-1) ** k * 0.45 * inner if draw(st.booleans()) else 0.0
        if k and not shift:
            break
        ring = [(c[0] + shift + inner * rr * 0.5 * math.cos(2 * math.pi * j / n),
                 c[1] + inner * rr * 0.5 * math.sin(2 * math.pi * j / n))
                for j, rr in enumerate(r)]
        holes.append(tuple(ring[::-1] if draw(st.booleans()) else ring))
    return zones.Prism(outer.vertices_m, outer.lower_m, outer.upper_m, tuple(holes))


shapes = st.one_of(boxes, cylinders, floors, prisms(), holed_prisms())
point = st.tuples(st.floats(-45, 45), st.floats(-45, 45), st.floats(-3, 18))


@st.composite
def polylines(draw):
    """Knots at uneven times over 10 s, and each piece's horizontal and vertical margin."""
    k = draw(st.integers(1, 6))
    pts = np.array(draw(st.lists(point, min_size=k + 1, max_size=k + 1)))
    times = np.concatenate([[0.0], np.sort(draw(st.lists(st.floats(0.05, 9.95), min_size=k - 1,
                                                          max_size=k - 1, unique=True))), [10.0]])
    gh = np.array(draw(st.lists(margin, min_size=k, max_size=k)))
    gv = np.array(draw(st.lists(margin, min_size=k, max_size=k)))
    return times, pts, gh, gv


def dense(times, pts, gh, gv, per_piece=600):
    """Every piece sampled densely: (t, point, its piece's margins)."""
    for k in range(len(times) - 1):
        u = np.linspace(0.0, 1.0, per_piece)
        yield (times[k] + u * (times[k + 1] - times[k]),
               pts[k] + u[:, None] * (pts[k + 1] - pts[k]), gh[k], gv[k])


def first_sampled(shape, path, widen: int):
    """The first sampled time inside the widened (widen=1) or outside the narrowed
    (widen=-1) shape, or None."""
    times, pts, gh, gv = path
    for t, p, h, v in dense(times, pts, gh, gv):
        inside = zones.contains(shape, p, widen * h, widen * v)
        hit = inside if widen > 0 else ~inside
        if hit.any():
            return t[np.argmax(hit)]
    return None


@settings(max_examples=400, deadline=None)
@given(shapes, polylines())
@example(zones.Prism(((0, 0), (10, 0), (10, 10), (5, 2), (0, 10)), 0, 5),  # concave: the notch
         (np.array([0.0, 10.0]), np.array([[5.0, 8.0, 2.0], [5.0, -5.0, 2.0]]),
          np.zeros(1), np.zeros(1)))
# Found by hypothesis: a piece that barely moves vertically (1e-105 m) and ends on the
# floor of the zone; its start, 1e-105 m below, was taken for the whole piece: missed.
@example(zones.Prism(((2.0, 0.0), (1.755, 0.959), (1.081, 1.683), (0.141, 1.995),
                      (-0.832, 1.819)), 0.0, 1.0),
         (np.array([0.0, 10.0]), np.array([[0.0, 0.0, -1.73429344e-105], [0.0, 0.0, 0.0]]),
          np.array([2.0]), np.array([0.0])))
def test_entry_is_never_missed_nor_late(shape, path):
    times, pts, gh, gv = path
    got = zones.entry_time_s(shape, times, pts, gh, gv)
    sampled = first_sampled(shape, path, +1)
    if sampled is not None:
        assert not math.isnan(got), "the path enters the widened zone; reported clear"
        assert got <= sampled + 1e-9
    if not math.isnan(got):  # and not early: at the reported time it is inside (or on)
        k = int(np.searchsorted(times, got, side="right") - 1)
        k = min(k, len(times) - 2)
        u = (got - times[k]) / (times[k + 1] - times[k])
        at = pts[k] + u * (pts[k + 1] - pts[k])
        assert zones.contains(shape, at, gh[k] + 1e-6, gv[k] + 1e-6)


keep_in = st.one_of(boxes, cylinders, prisms(), holed_prisms())


@settings(max_examples=400, deadline=None)
@given(keep_in, polylines())
# Found by hypothesis (the fast tier, 2026-12-17): a piece that starts on the floor of a
# keep-in zone and sinks 2e-244 m below it; taken for still and within EPS, it was never
# reported leaving, where the sampled path is outside at its end.
@example(zones.Prism(((2.0, 0.0), (1.0806046117362795, 1.682941969615793),
                      (0.1414744033354058, 1.994989973208109),
                      (-0.8322936730942848, 1.8185948536513634),
                      (-1.9799849932008908, 0.2822400161197344)), 0.0, 1.0),
         (np.array([0.0, 10.0]), np.array([[0.0, 1.0, 0.0], [0.0, 1.0, -1.99866723e-244]]),
          np.array([0.0]), np.array([0.0])))
@example(zones.Box((0.0, 0.0, 1.0), (4.0, 4.0, 2.0)),
         (np.array([0.0, 10.0]), np.array([[0.0, 1.0, 0.0], [0.0, 1.0, -1e-200]]),
          np.array([0.0]), np.array([0.0])))
# ... and a keep-in zone 1 m tall narrowed by a 1 m vertical margin to nothing: the path is
# outside it from the start (the inverted slab was taken for one from 0 to half the piece).
@example(zones.Column((0.0, 0.0), 1.0, 0.0, 1.0),
         (np.array([0.0, 10.0]), np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),
          np.array([0.0]), np.array([1.0])))
def test_exit_from_a_keep_in_zone_is_never_missed_nor_late(shape, path):
    times, pts, gh, gv = path
    got = zones.exit_time_s(shape, times, pts, gh, gv)
    sampled = first_sampled(shape, path, -1)
    if sampled is not None:
        assert not math.isnan(got), "the path leaves the narrowed keep-in zone; reported in"
        assert got <= sampled + 1e-9
    if not math.isnan(got):
        k = min(int(np.searchsorted(times, got, side="right") - 1), len(times) - 2)
        u = (got - times[k]) / (times[k + 1] - times[k])
        at = pts[k] + u * (pts[k + 1] - pts[k])
        assert not zones.contains(shape, at, -gh[k] - 1e-6, -gv[k] - 1e-6)


def test_a_drone_flying_at_the_aircraft_enters_its_box_when_it_reaches_it():
    fuselage = zones.Box((0.0, 0.0, 2.0), (30.0, 4.0, 4.0), heading_deg=90.0)  # east-west
    # 20 m south of the fuselage's side (2 m half width), flying north at 4 m/s.
    t = zones.entry_time_s(fuselage, [0.0, 10.0], [[5.0, -20.0, 2.0], [5.0, 20.0, 2.0]],
                           [0.0], [0.0])
    assert math.isclose(t, 18.0 / 4.0)
    t = zones.entry_time_s(fuselage, [0.0, 10.0], [[5.0, -20.0, 2.0], [5.0, 20.0, 2.0]],
                           [1.0], [0.0])
    assert math.isclose(t, 17.0 / 4.0)  # a 1 m margin: 0.25 s earlier


def test_a_pass_alongside_the_fuselage_is_clear():
    fuselage = zones.Box((0.0, 0.0, 2.0), (30.0, 4.0, 4.0), heading_deg=90.0)
    t = zones.entry_time_s(fuselage, [0.0, 10.0], [[-30.0, 6.0, 2.0], [30.0, 6.0, 2.0]],
                           [1.0], [1.0])
    assert math.isnan(t)


def test_a_climb_leaves_the_hangar_through_its_ceiling():
    hangar = zones.Box((0.0, 0.0, 7.5), (60.0, 40.0, 15.0))
    t = zones.exit_time_s(hangar, [0.0, 10.0], [[0.0, 0.0, 5.0], [0.0, 0.0, 25.0]],
                          [0.5], [1.0])
    assert math.isclose(t, (14.0 - 5.0) / 2.0)  # ceiling at 15 m, 1 m in: at 14 m


def test_sinking_below_the_safe_height():
    t = zones.entry_time_s(zones.Floor(2.0), [0.0, 10.0], [[0, 0, 6.0], [0, 0, -4.0]],
                           [0.0], [0.5])
    assert math.isclose(t, (6.0 - 2.5) / 1.0)


def test_bounds_hold_every_point_of_the_shape():
    rng = np.random.default_rng(3)
    for shape in (zones.Box((3.0, -2.0, 4.0), (20.0, 6.0, 8.0), 33.0),
                  zones.Column((1.0, 2.0), 5.0, 0.0, 9.0),
                  zones.Prism(((0, 0), (10, 0), (10, 10), (5, 2), (0, 10)), 1.0, 4.0)):
        lo, hi = zones.bounds_m(shape)
        pts = rng.uniform(-40, 40, (20000, 3))
        inside = zones.contains(shape, pts)
        assert inside.any()
        assert np.all((pts[inside] >= lo - 1e-9) & (pts[inside] <= hi + 1e-9))


# --- the pipeline's pruning of zones ------------------------------------------------------

from daemon.model import paths, pipeline  # noqa: E402

phase = st.tuples(st.floats(0.0, 5.0), st.floats(-2.0, 2.0), st.floats(-0.8, 0.8))
drones = st.lists(st.tuples(point, st.floats(0.0, 8.0), st.floats(-math.pi, math.pi),
                            st.floats(-1.5, 1.5), st.lists(phase, min_size=1, max_size=3)),
                  min_size=1, max_size=4)
threat = st.builds(pipeline.ZoneThreat, st.one_of(boxes, cylinders, prisms(), floors),
                   st.booleans(), margin, st.sampled_from([5.0, 10.0]),
                   st.sampled_from([10.0, 20.0]))


@settings(max_examples=150, deadline=None)
@given(drones, st.lists(threat, min_size=1, max_size=6), st.booleans())
@example([((0.0, 0.0, 5.0), 5.0, 0.0, 0.0, [(0.0, 0.0, 0.5)])],  # east, turning north:
         [pipeline.ZoneThreat(zones.Column((10.0, 10.0), 2.0, 0.0, 10.0), False, 0.0, 10.0,
                              20.0)], True)  # its circle runs through the mast, its line not
def test_pruning_zones_never_drops_a_reachable_one(drone_list, threats, curved):
    """predict_zones with its bounding-box pruning says exactly what it says testing every
    drone against every zone."""
    threats = [t._replace(keep_in=False) if isinstance(t.shape, zones.Floor) else t
               for t in threats]
    pos = [d[0] for d in drone_list]
    speed, course, climb = ([d[i] for d in drone_list] for i in (1, 2, 3))
    horizontal = [d[4][:-1] + [(0.0, 0.0, d[4][-1][2])] for d in drone_list]
    p = paths.from_phases(pos, speed, course, climb, horizontal if curved else
                          [[] for _ in drone_list], [[] for _ in drone_list])
    vel = paths.velocities(p)
    zone_set = pipeline.ZoneSet(threats)
    got = pipeline.predict_zones(pos, vel, p, zone_set, 4.0)
    brute = pipeline.predict_zones(pos, vel, p, zone_set, 4.0, prune=False)
    assert [(o.drone, o.zone, o.caution.conflict, o.warning.conflict) for o in got] == \
        [(o.drone, o.zone, o.caution.conflict, o.warning.conflict) for o in brute]
    assert [o.caution.t_in_s for o in got] == [o.caution.t_in_s for o in brute]


def test_a_turn_the_drone_may_end_warns_of_the_zone_on_its_straight_line_too():
    """A drone flying east at 5 m/s, predicted to turn left for ever (a 10 m circle); a
    mast 20 m ahead on its line, which the circle never reaches: entered in 3.6 s straight
    on. As for pairs, a lone turn read from the track alone (straight_too) warns on the
    straight line too; a circle keeps the curve's answer (the line's 3.6 s, past
    reaction_s: a caution)."""
    mast = pipeline.ZoneThreat(zones.Column((20.0, 0.0), 2.0, 0.0, 10.0), False, 0.0,
                               10.0, 20.0)

    def outlook(straight_too):
        p = paths.from_phases([(0.0, 0.0, 5.0)], [5.0], [0.0], [0.0], [[(0.0, 0.0, 0.5)]],
                              [[]], straight_too=[straight_too])
        (o,) = pipeline.predict_zones([(0.0, 0.0, 5.0)], paths.velocities(p), p,
                                      pipeline.ZoneSet([mast]), 1.0)
        return o

    unsure, circle = outlook(True), outlook(False)
    assert unsure.warning.conflict and math.isclose(unsure.warning.t_in_s, 18.0 / 5.0)
    assert not circle.warning.conflict and circle.caution.conflict


@pytest.mark.parametrize("decel_mps2, warned", [(0.0661, True), (0.1, False)])
def test_a_curve_entering_the_zone_just_past_the_warning_look_ahead_takes_the_lines_warning(
        decel_mps2, warned):
    """As for pairs: a drone flying east at 2 m/s at a mast 20 m ahead, slowing at
    decel_mps2: straight on it enters in 9 s; along its curve in 11 s (warned, the
    line's entry) or in 13.7 s (past EDGE_S: a caution only)."""
    mast = pipeline.ZoneThreat(zones.Column((20.0, 0.0), 2.0, 0.0, 10.0), False, 0.0,
                               10.0, 20.0)
    p = paths.from_phases([(0.0, 0.0, 5.0)], [2.0], [0.0], [0.0], [[(20.0, -decel_mps2, 0.0)]],
                          [[]])
    (o,) = pipeline.predict_zones([(0.0, 0.0, 5.0)], [(2.0, 0.0, 0.0)], p,
                                  pipeline.ZoneSet([mast]), 1.0)
    assert o.caution.conflict and o.warning.conflict is warned
    if warned:
        assert math.isclose(o.warning.t_in_s, 9.0)


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.one_of(boxes, cylinders, floors, prisms(), holed_prisms()),
                          polylines()), min_size=1, max_size=6))
def test_many_entries_at_once_are_each_ones_entry(cases):
    """zones.entry_times_s (every test of one kind in one numpy call) gives what
    entry_time_s gives test by test, padding included."""
    k = max(len(path[0]) - 1 for _, path in cases)
    m = len(cases)
    t0, t1 = np.zeros((m, k)), np.ones((m, k))
    p0, d = np.zeros((m, k, 3)), np.zeros((m, k, 3))
    gh, gv = np.zeros((m, k)), np.zeros((m, k))
    live = np.zeros((m, k), dtype=bool)
    for row, (_, (times, pts, h, v)) in enumerate(cases):
        n = len(times) - 1
        t0[row, :n], t1[row, :n] = times[:-1], times[1:]
        p0[row, :n], d[row, :n] = pts[:-1], pts[1:] - pts[:-1]
        gh[row, :n], gv[row, :n], live[row, :n] = h, v, True
    got = zones.entry_times_s([shape for shape, _ in cases], t0, t1, p0, d, gh, gv, live)
    want = [zones.entry_time_s(shape, *path) for shape, path in cases]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(st.one_of(boxes, cylinders, floors, prisms(), holed_prisms()), point)
def test_signed_distance_agrees_with_contains(shape, p):
    """Negative exactly inside; and a point is inside the shape widened by g exactly when
    its distance is at most g (outside, where widening is the Minkowski sum's, for
    convex shapes: boxes widened by a box, checked only where unambiguous)."""
    d = float(zones.signed_distance_m(shape, np.array(p)))
    inside = bool(zones.contains(shape, np.array(p)))
    if abs(d) > 1e-9:
        assert (d < 0) == inside
    near = zones.nearest_point_m(shape, p)
    if d > 1e-9 and not isinstance(shape, zones.Floor):
        assert math.isclose(d, math.dist(p, near), rel_tol=1e-6, abs_tol=1e-6)


HOLED = zones.Prism(((-50, -50), (50, -50), (50, 50), (-50, 50)), 0.0, 100.0,
                    (((-10, -10), (10, -10), (10, 10), (-10, 10)),))


def test_a_flight_inside_a_holes_hole_never_enters_the_zone():
    """A restricted area with an airport cut out: flying in the cut-out is not entering."""
    times, pts = np.array([0.0, 10.0]), np.array([[-8.0, 0.0, 20.0], [8.0, 0.0, 20.0]])
    assert math.isnan(zones.entry_time_s(HOLED, times, pts, [0.0], [0.0]))
    out = np.array([[0.0, 0.0, 20.0], [30.0, 0.0, 20.0]])  # from the hole out into the zone
    assert math.isclose(zones.entry_time_s(HOLED, times, out, [0.0], [0.0]), 10 / 3)
    assert not zones.contains(HOLED, np.array([0.0, 0.0, 20.0]))
    assert zones.nearest_point_m(HOLED, (0.0, 2.0, 20.0)) == (0.0, 10.0, 20.0)
