"""Curved prediction: daemon.model.paths' closed form against numeric integration, and
daemon.em.predict_polyline against a dense sampler of the true curve (never a miss)."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from daemon import em
from daemon.model import paths, pipeline

speed = st.floats(0.0, 12.0)
angle = st.floats(-math.pi, math.pi)
turn = st.floats(-1.2, 1.2)
accel = st.floats(-3.0, 3.0)
duration = st.floats(0.0, 6.0)
horizontal = st.lists(st.tuples(duration, accel, turn), min_size=1, max_size=4)
vertical = st.lists(st.tuples(duration, st.floats(-2.0, 2.0)), min_size=1, max_size=3)
start = st.tuples(st.floats(-50, 50), st.floats(-50, 50), st.floats(-10, 10))


def _usable(speed_mps, phases):
    """Keep phase lists whose speed never goes negative (a path flies forwards) and
    whose last phase does not accelerate for ever."""
    v = speed_mps
    for d, a, _ in phases[:-1]:
        v += a * d
        if v < 0:
            return None
    return phases[:-1] + [(0.0, 0.0, phases[-1][2])]


def integrate(p: paths.Paths, k: int, times: np.ndarray, per_s: int = 2000) -> np.ndarray:
    """Drone k's path by small midpoint steps, independent of the closed form: each
    phase's accelerations held between breakpoints (the output times and the phase
    ends), so that the only error is the midpoint rule's."""
    h_ends = np.cumsum(p.phase_s[k])[:-1]
    v_ends = np.cumsum(p.climb_phase_s[k])[:-1]
    marks = np.unique(np.concatenate([times, h_ends, v_ends]))
    marks = marks[(marks >= 0) & (marks <= times[-1])]
    x, y, z = p.pos_m[k]
    v, c, w = p.speed_mps[k], p.course_rad[k], p.climb_mps[k]
    at = {0.0: (x, y, z)}
    for t0, t1 in zip(marks[:-1], marks[1:]):
        mid = (t0 + t1) / 2
        hk = int(np.searchsorted(h_ends, mid, side="right"))
        vk = int(np.searchsorted(v_ends, mid, side="right"))
        a, om, az = p.accel_mps2[k, hk], p.turn_rps[k, hk], p.climb_accel_mps2[k, vk]
        steps = max(int((t1 - t0) * per_s), 1)
        dt = (t1 - t0) / steps
        for _ in range(steps):
            vm, cm = v + a * dt / 2, c + om * dt / 2
            x += vm * math.cos(cm) * dt
            y += vm * math.sin(cm) * dt
            z += (w + az * dt / 2) * dt
            v, c, w = v + a * dt, c + om * dt, w + az * dt
        at[float(t1)] = (x, y, z)
    return np.array([at[float(t)] for t in times])


@settings(max_examples=60, deadline=None)
@given(start, speed, angle, st.floats(-3, 3), horizontal, vertical)
def test_closed_form_matches_numeric_integration(pos, v, course, climb, h, vz):
    h = _usable(v, h)
    if h is None:
        return
    vz = vz[:-1] + [(0.0, 0.0)]
    p = paths.from_phases([pos], [v], [course], [climb], [h], [vz])
    times = np.linspace(0.0, 12.0, 25)
    exact = paths.knots(p, times)[0]
    numeric = integrate(p, 0, times)
    assert np.allclose(exact, numeric, atol=1e-4 + 1e-6 * np.abs(numeric).max())


def test_constant_velocity_is_a_straight_line():
    p = paths.constant_velocity([[1.0, 2.0, 3.0]], [[3.0, -4.0, 0.5]])
    at = paths.knots(p, np.array([0.0, 2.0, 10.0]))[0]
    assert np.allclose(at, [[1, 2, 3], [7, -6, 4], [31, -38, 8]])


def test_a_circle_closes_on_itself():
    """ω = v / r: one full turn in 2πr / v seconds comes back to the start."""
    v, r = 4.0, 15.0
    p = paths.from_phases([[0.0, 0.0, 6.0]], [v], [0.0], [0.0], [[(0.0, 0.0, v / r)]], [[]])
    lap_s = 2 * math.pi * r / v
    at = paths.knots(p, np.array([0.0, lap_s / 2, lap_s]))[0]
    assert np.allclose(at[0], at[2], atol=1e-9)
    assert np.allclose(at[1], [0.0, 2 * r, 6.0], atol=1e-9)  # the far side, left turn


@settings(max_examples=60, deadline=None)
@given(start, speed, angle, horizontal, vertical, st.integers(2, 30))
def test_chord_bound_holds(pos, v, course, h, vz, pieces):
    """Between knots, the true path never strays from the chord by more than
    chord_bound (the bound each polyline piece's volume is grown by)."""
    h = _usable(v, h)
    if h is None:
        return
    vz = vz[:-1] + [(0.0, 0.0)]
    p = paths.from_phases([pos], [v], [course], [0.0], [h], [vz])
    knots_t = np.linspace(0.0, 10.0, pieces + 1)
    dense_t = np.linspace(0.0, 10.0, pieces * 40 + 1)
    at_knots = paths.knots(p, knots_t)[0]
    dense = paths.knots(p, dense_t)[0]
    whole = paths.chord_bound(paths.largest_accel(p), np.zeros(1), np.diff(knots_t))[0]
    none = np.zeros((1, pieces))
    per_piece = paths.chord_bound(paths.piece_accel(p, knots_t), none, np.diff(knots_t),
                                  paths.piece_velocity_change(p, knots_t), none)[0]
    assert np.all(per_piece <= whole + 1e-12)
    for k in range(pieces):
        inside = (dense_t >= knots_t[k]) & (dense_t <= knots_t[k + 1])
        f = (dense_t[inside] - knots_t[k]) / (knots_t[k + 1] - knots_t[k])
        chord = at_knots[k] + f[:, None] * (at_knots[k + 1] - at_knots[k])
        assert np.linalg.norm(dense[inside] - chord, axis=1).max() <= per_piece[k] + 1e-9


# --- the polyline test against the true curve --------------------------------------------

volumes = st.sampled_from([em.Ellipsoid(5.0, 2.0), em.Cylinder(5.0, 2.0),
                           em.Ellipsoid(3.0, 3.0)])


def pair_paths(draw_m, draw_l):
    (pos_m, v_m, c_m, h_m), (pos_l, v_l, c_l, h_l) = draw_m, draw_l
    return paths.from_phases([pos_l, pos_m], [v_l, v_m], [c_l, c_m], [0.0, 0.0], [h_l, h_m],
                             [[], []])


drone = st.tuples(start, speed, angle, horizontal)


def deviation(p: paths.Paths, times) -> np.ndarray:
    """Pair (drone 1 minus drone 0)'s chord bounds per piece, as the pipeline takes them."""
    a, dv = paths.piece_accel(p, times), paths.piece_velocity_change(p, times)
    return paths.chord_bound(a[1:], a[:1], np.diff(times), dv[1:], dv[:1])


@settings(max_examples=150, deadline=None)
@given(drone, drone, volumes)
def test_polyline_never_misses_a_conflict_of_the_true_curve(m, lead, volume):
    hm, hl = _usable(m[1], m[3]), _usable(lead[1], lead[3])
    if hm is None or hl is None:
        return
    p = pair_paths((m[0], m[1], m[2], hm), (lead[0], lead[1], lead[2], hl))
    times = pipeline.knot_times(10.0, 10.0)
    at = paths.knots(p, times)
    rel = (at[1] - at[0])[None]
    dev = deviation(p, times)
    got = em.predict_polyline(times, rel, dev, volume)
    dense_t = np.linspace(0.0, 10.0, 4001)
    dense = paths.knots(p, dense_t)
    inside = volume.contains(dense[1] - dense[0])
    if inside.any():
        assert got.conflict[0], "the true curve enters the volume; the polyline said clear"
        assert got.t_in_s[0] <= dense_t[inside].min() + 1e-9


margin_rates = st.tuples(st.floats(0.0, 2.0), st.floats(0.0, 1.0), st.floats(0.0, 0.5),
                         st.floats(0.0, 0.3))


@settings(max_examples=100, deadline=None)
@given(drone, drone, volumes, margin_rates)
def test_polyline_with_error_margins_never_misses_the_grown_volume(m, lead, volume, rates):
    """With margins (constant and growing with time), no point of the true curve inside
    the volume as it has grown at that time goes unreported."""
    hm, hl = _usable(m[1], m[3]), _usable(lead[1], lead[3])
    if hm is None or hl is None:
        return
    h_m, v_m, h_mps, v_mps = rates
    p = pair_paths((m[0], m[1], m[2], hm), (lead[0], lead[1], lead[2], hl))
    times = pipeline.knot_times(10.0, 10.0)
    at = paths.knots(p, times)
    dev = deviation(p, times)
    got = em.predict_polyline(times, (at[1] - at[0])[None], dev, volume,
                              em.Margins(h_m, v_m, h_mps, v_mps))
    dense_t = np.linspace(0.0, 10.0, 2001)
    dense = paths.knots(p, dense_t)
    rel = dense[1] - dense[0]
    inside = np.array([volume.inflated(h_m + h_mps * t, v_m + v_mps * t).contains(r)
                       for t, r in zip(dense_t, rel)])
    if inside.any():
        assert got.conflict[0], "the curve enters the grown volume; the polyline said clear"


def _piece_by_piece(times, rel, dev, volume):
    """The polyline's entry and exit the plain way: every piece solved by em.predict in
    its own grown volume (no piece skipped), per pair (conflict, t_in_s, t_out_s)."""
    out = []
    for knots_rel, grow in zip(rel, dev):
        t_in, t_out = math.inf, -math.inf
        for k, g in enumerate(grow):
            piece = em.predict(knots_rel[k], knots_rel[k + 1] - knots_rel[k],
                               em.grown(volume, float(g)), 1.0)
            if piece.conflict:
                span = times[k + 1] - times[k]
                t_in = min(t_in, times[k] + float(piece.t_in_s) * span)
                t_out = max(t_out, times[k] + float(piece.t_out_s) * span)
        out.append((t_in <= t_out, t_in, t_out))
    return out


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(start, st.tuples(st.floats(-6, 6), st.floats(-6, 6), st.floats(-2, 2)),
                          st.floats(0.0, 3.0)), min_size=1, max_size=6),
       st.sampled_from([em.Ellipsoid(5.0, 2.0), em.Cylinder(5.0, 2.0), em.Ellipsoid(2.0, 4.0)]),
       st.floats(0.0, 1.0))
@example([((5.0, 0.0, 0.0), (0.0, 1.0, 0.0), 0.0)], em.Ellipsoid(5.0, 2.0), 0.0)  # a touch
def test_polyline_skips_only_pieces_that_cannot_enter(pairs, volume, bend):
    """The polyline solves the exact interval only for the pieces whose closest approach
    comes within the grown volume's reach: every pair's entry and exit are those of
    solving every piece, to the bit (paths past the volume, grazing it, through it)."""
    times = pipeline.knot_times(10.0, 20.0)
    rel = np.array([[np.add(p0, np.multiply(v, t)) + bend * np.array([0.0, t * t / 4, 0.0])
                     for t in times] for p0, v, _ in pairs])
    dev = np.array([[g * (1 + k % 3) / 3 for k in range(len(times) - 1)] for *_, g in pairs])
    got = em.predict_polyline(times, rel, dev, volume)
    for k, (conflict, t_in, t_out) in enumerate(_piece_by_piece(times, rel, dev, volume)):
        assert bool(got.conflict[k]) == conflict
        if conflict:
            assert float(got.t_in_s[k]) == t_in and float(got.t_out_s[k]) == t_out


def test_polyline_of_one_piece_is_the_straight_line_test():
    rng = np.random.default_rng(7)
    s = rng.uniform(-40, 40, (500, 3))
    v = rng.uniform(-8, 8, (500, 3))
    vol = em.Ellipsoid(5.0, 2.0)
    line = em.predict(s, v, vol, 10.0)
    knots_rel = np.stack([s, s + 10.0 * v], axis=1)
    poly = em.predict_polyline(np.array([0.0, 10.0]), knots_rel, np.zeros((500, 1)), vol)
    assert np.array_equal(line.conflict, poly.conflict)
    hit = line.conflict
    assert np.allclose(line.t_in_s[hit], poly.t_in_s[hit])
    assert np.allclose(line.t_out_s[hit], poly.t_out_s[hit])
    assert np.allclose(line.cpa_horizontal_m, poly.cpa_horizontal_m)


def test_circling_drones_conflict_that_a_straight_line_misses():
    """Two drones circling one airframe in opposite directions meet on the far side:
    the curved prediction sees it; the constant-velocity lines fly apart."""
    r, v = 15.0, 4.0
    p = paths.from_phases([[0.0, -r, 6.0], [0.0, r, 6.0]], [v, v], [0.0, 0.0], [0.0, 0.0],
                          [[(0.0, 0.0, v / r)], [(0.0, 0.0, -v / r)]], [[], []])
    times = pipeline.knot_times(10.0, 10.0)
    at = paths.knots(p, times)
    dev = deviation(p, times)
    vol = em.Ellipsoid(5.0, 2.0)
    curved = em.predict_polyline(times, (at[1] - at[0])[None], dev, vol)
    straight = em.predict(at[1, 0] - at[0, 0], paths.velocities(p)[1] - paths.velocities(p)[0],
                          vol, 10.0)
    assert curved.conflict[0] and not straight.conflict
    # They meet a quarter lap in: (π r / 2) / v = 5.9 s, less the volume's reach.
    assert 4.5 < curved.t_in_s[0] < 5.9


def test_bad_knots_are_refused():
    with pytest.raises(ValueError, match="start at 0"):
        em.predict_polyline(np.array([1.0, 2.0]), np.zeros((1, 2, 3)), np.zeros((1, 1)),
                            em.Ellipsoid(5, 2))
    with pytest.raises(ValueError, match="need"):
        em.predict_polyline(np.array([0.0, 2.0]), np.zeros((1, 3, 3)), np.zeros((1, 1)),
                            em.Ellipsoid(5, 2))


near = st.tuples(st.floats(-25, 25), st.floats(-25, 25), st.floats(-4, 4))
turning = st.lists(st.tuples(duration, accel, st.floats(-1.2, 1.2).filter(lambda w: abs(w) > 0.2)),
                   min_size=1, max_size=3)
circling = [([0.0, -15.0, 6.0], 4.0, 0.0, [(0.0, 0.0, 4.0 / 15.0)]),  # opposite ways round
            ([0.0, 15.0, 6.0], 4.0, 0.0, [(0.0, 0.0, -4.0 / 15.0)]),  # one airframe: meet
            ([200.0, 0.0, 6.0], 4.0, 0.0, [(0.0, 0.0, 0.0)])]  # far away


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.one_of(drone, st.tuples(near, speed, angle, turning)), vertical),
                min_size=2, max_size=5), volumes)
@example([(d, [(0.0, 0.0)]) for d in circling], em.Ellipsoid(5.0, 2.0))
def test_curved_candidate_pruning_never_drops_a_pair_whose_true_curves_meet(drones, volume):
    """The pipeline prunes pairs of curved paths by how far each strays from its straight
    line: no pair whose true curves come within the volume over the caution look-ahead
    may be pruned."""
    usable = [(d, _usable(d[1], d[3]), vz[:-1] + [(0.0, 0.0)]) for d, vz in drones]
    if any(h is None for _, h, _ in usable):
        return
    p = paths.from_phases([d[0] for d, _, _ in usable], [d[1] for d, _, _ in usable],
                          [d[2] for d, _, _ in usable], [0.0] * len(usable),
                          [h for _, h, _ in usable], [vz for _, _, vz in usable])
    looks = pipeline.Looks(caution_s=10.0, warning_s=6.0, reaction_s=4.0)
    starts = paths.phase_starts(p)
    at = paths.knots(p, looks.knot_times_s, starts)
    kept = set(pipeline.candidates(p.pos_m, paths.velocities(p), (p, starts, at), looks,
                                   volume))
    dense = paths.knots(p, np.linspace(0.0, 10.0, 2001))
    n = len(usable)
    for i in range(n):
        for j in range(i + 1, n):
            if volume.contains(dense[j] - dense[i]).any():
                assert (i, j) in kept, f"pair {(i, j)} meets along its curves but was pruned"


def test_the_outlook_says_where_constant_velocity_still_foresees_the_warning():
    # b flies at a hovering a from 40 m west at 5 m/s and is predicted to brake to a stop
    # 29 m short: constant velocity foresees entry in 7 s, within the warning look-ahead
    # but after reaction_s, so the curve's answer (no warning) is the level, and the
    # outlook says that the paper's own prediction still calls for a warning (which
    # holds one that is up: alerts.engine).
    pos, vel = [(0.0, 0.0, 6.0), (-40.0, 0.0, 6.0)], [(0.0, 0.0, 0.0), (5.0, 0.0, 0.0)]
    braking = paths.from_phases(pos, [0.0, 5.0], [0.0, 0.0], [0.0, 0.0],
                                [[], [(1.0, 0.0, 0.0), (2.5, -2.0, 0.0), (0.0, 0.0, 0.0)]],
                                [[], []])
    looks = pipeline.Looks(caution_s=20.0, warning_s=10.0, reaction_s=1.0)
    volume = em.Ellipsoid(5.0, 2.0)
    (curved,) = pipeline.predict_pairs(pos, vel, braking, volume, looks).pairs
    assert not curved.warning.conflict and curved.straight_warning
    (straight,) = pipeline.predict_pairs(pos, vel, None, volume, looks).pairs
    assert straight.warning.conflict and straight.straight_warning
    still = [(0.0, 0.0, 6.0), (-40.0, 0.0, 6.0)], [(0.0, 0.0, 0.0)] * 2
    (apart,) = pipeline.predict_pairs(*still, None, volume, looks, active=[(0, 1)]).pairs
    assert not apart.straight_warning


def test_a_turn_the_drone_may_end_warns_on_its_straight_line_too():
    # a flies east at 4 m/s from 30 m west of b and is predicted to turn left for ever
    # (a circle of 8 m radius, that never reaches b); b hovers ahead, on a's line:
    # straight on, a enters in 6.25 s. A lone turn read from the track alone may end at
    # any moment (straight_too): the warning then takes the straight line's entry within
    # the warning look-ahead; a turn believed (a circle) keeps the curve's answer, and
    # constant velocity's 6.25 s (past reaction_s) only raises the caution.
    from alerts import levels

    pos, vel = [(-30.0, 0.0, 6.0), (0.0, 0.0, 6.0)], [(4.0, 0.0, 0.0), (0.0, 0.0, 0.0)]
    looks = pipeline.Looks(caution_s=20.0, warning_s=10.0, reaction_s=1.0)
    volume = em.Ellipsoid(5.0, 2.0)

    def outlook(straight_too):
        turning = paths.from_phases(pos, [4.0, 0.0], [0.0, 0.0], [0.0, 0.0],
                                    [[(0.0, 0.0, 0.5)], []], [[], []],
                                    straight_too=[straight_too, False])
        (pair,) = pipeline.predict_pairs(pos, vel, turning, volume, looks).pairs
        return pair

    unsure, circle = outlook(True), outlook(False)
    assert unsure.warning.conflict and unsure.warning.t_in_s == pytest.approx(6.25)
    assert not circle.warning.conflict and circle.caution.conflict
    assert unsure.caution == circle.caution
    assert "where a drone is in a lone turn" in levels.WARNING.raised_by  # the manual's


@pytest.mark.parametrize("decel_mps2, warned", [
    (0.19, True),  # the curve enters at 11.0 s: 1 s past the warning look-ahead
    (0.24, False),  # at 12.8 s: past EDGE_S; constant velocity's 8.4 s only cautions
    (0.30, False),  # never (a stops short): constant velocity's entry is its alone
])
def test_a_curve_entering_just_past_the_warning_look_ahead_takes_the_lines_warning(
        decel_mps2, warned):
    """Issue 18, never later than the paper: a flies east at 4.5 m/s at b, 43 m ahead,
    slowing at decel_mps2: straight on it enters b's volume in 8.4 s. Where the curve
    foresees the entry too, by EDGE_S (2 s) past the warning look-ahead (10 s), the two
    disagree only on when, at the look-ahead's edge: the warning takes the straight
    line's entry (the study's turn-in 10 and accelerating 24 were warned 0.5-0.75 s after
    constant velocity). A curve that enters later, or not at all, keeps its answer."""
    from alerts import levels

    pos, vel = [(-43.0, 0.0, 6.0), (0.0, 0.0, 6.0)], [(4.5, 0.0, 0.0), (0.0, 0.0, 0.0)]
    looks = pipeline.Looks(caution_s=20.0, warning_s=10.0, reaction_s=1.0)
    slowing = paths.from_phases(pos, [4.5, 0.0], [0.0, 0.0], [0.0, 0.0],
                                [[(20.0, -decel_mps2, 0.0)], []], [[], []])
    (pair,) = pipeline.predict_pairs(pos, vel, slowing, em.Ellipsoid(5.0, 2.0), looks).pairs
    assert pair.straight_warning and pair.caution.conflict
    assert pair.warning.conflict is warned
    if warned:
        assert pair.warning.t_in_s == pytest.approx(38.0 / 4.5)
    assert "the predicted paths foresee the conflict too" in levels.WARNING.raised_by


@given(st.lists(st.tuples(speed, angle, horizontal), min_size=1, max_size=4))
def test_phase_starts_in_one_call_are_the_phases_flown_one_by_one(drones):
    """phase_starts solves every phase at once; each phase's numbers must be those of
    flying the phases in order, one _arc at a time (a phase no drone turns in: a line)."""
    drones = [(v, c, h) for v, c, h in drones if _usable(v, h) is not None]
    if not drones:
        return
    p = paths.from_phases([(0.0, 0.0, 0.0)] * len(drones), [d[0] for d in drones],
                          [d[1] for d in drones], [0.0] * len(drones),
                          [_usable(v, h) for v, _, h in drones], [[]] * len(drones))
    start_t, start_v, start_c, start_z = paths.phase_starts(p)
    t, v, c = np.zeros(len(drones)), p.speed_mps.copy(), p.course_rad.copy()
    z = np.zeros(len(drones), dtype=complex)
    for k in range(p.phase_s.shape[1]):
        for got, want in ((start_t, t), (start_v, v), (start_c, c), (start_z, z)):
            assert np.array_equal(got[:, k], want)
        d, a, w = p.phase_s[:, k], p.accel_mps2[:, k], p.turn_rps[:, k]
        z = z + paths._arc(v, a, c, w, d)
        t, v, c = t + d, v + a * d, c + w * d


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(start, speed, angle, horizontal, vertical), min_size=2, max_size=5))
@example([((0.0, 0.0, 5.0), 3.1, 0.3, [(0.7, 0.0, 0.0), (2.3, 0.37, 0.0), (0.0, 0.0, 0.0)],
           [(0.0, 0.0)]),
          ((9.0, 1.0, 5.0), 4.2, 2.0, [(1.3, 0.0, 0.4), (0.0, 0.0, 0.2)], [(0.0, 0.0)])])
def test_a_drones_path_is_the_same_bit_for_bit_whichever_drones_it_is_predicted_with(drones):
    """Replay predicts many scans' drones in one call (pipeline.predict_scans); a drone's
    knots and chord bounds must not depend on the others in the call (a straight one
    beside a turning one was once computed by the turning formula's series, an ulp off)."""
    usable = [(pos, v, c, _usable(v, h), vz[:-1] + [(0.0, 0.0)]) for pos, v, c, h, vz in drones]
    usable = [d for d in usable if d[3] is not None]
    if len(usable) < 2:
        return
    times = pipeline.Looks(20.0, 10.0, 4.0).knot_times_s

    def made(ds):
        return paths.from_phases([d[0] for d in ds], [d[1] for d in ds], [d[2] for d in ds],
                                 [0.0] * len(ds), [d[3] for d in ds], [d[4] for d in ds])

    together = made(usable)
    at, bends = paths.knots(together, times), paths.piece_bends(together, times)
    for k, d in enumerate(usable):
        alone = made([d])
        assert np.array_equal(at[k:k + 1], paths.knots(alone, times))
        for got, want in zip(bends, paths.piece_bends(alone, times)):
            assert np.array_equal(got[k:k + 1], want)


def _same(a, b) -> bool:
    """Outlooks equal field for field to the last bit (NaN equal to NaN; a numpy float
    equal to the same Python float)."""
    def bits(o):
        if isinstance(o, (tuple, list)):
            return [bits(x) for x in o]
        if dataclasses.is_dataclass(o):
            return [bits(getattr(o, f.name)) for f in dataclasses.fields(o)]
        return None if o is None else repr(float(o))

    return bits(a) == bits(b)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.lists(st.tuples(st.one_of(drone, st.tuples(near, speed, angle, turning)),
                                   vertical), min_size=0, max_size=4), min_size=1, max_size=6),
       volumes)
def test_scans_predicted_together_are_each_scan_predicted_alone(scans, volume):
    """pipeline.predict_scans (replay's batches) gives each scan of curved paths exactly
    predict_pairs' outlooks of that scan alone, and leaves the others to it (None)."""
    looks = pipeline.Looks(caution_s=20.0, warning_s=10.0, reaction_s=4.0)
    kept = []
    for scan in scans:
        usable = [(d, _usable(d[1], d[3]), vz[:-1] + [(0.0, 0.0)]) for d, vz in scan]
        kept.append([u for u in usable if u[1] is not None])
    flat = [u for scan in kept for u in scan]
    if not flat:
        return

    def made(us):
        return paths.from_phases([d[0] for d, _, _ in us], [d[1] for d, _, _ in us],
                                 [d[2] for d, _, _ in us], [0.0] * len(us),
                                 [h for _, h, _ in us], [vz for _, _, vz in us])

    together = made(flat)
    pos, vel = together.pos_m, paths.velocities(together)
    got = pipeline.predict_scans(pos, vel, together, [len(s) for s in kept], volume, looks)
    for scan, outlooks in zip(kept, got):
        if len(scan) < 2:
            assert outlooks is None
            continue
        alone = made(scan)
        if paths.straight(alone):
            assert outlooks is None
            continue
        want = pipeline.predict_pairs(alone.pos_m, paths.velocities(alone), alone, volume,
                                      looks).pairs
        assert outlooks is not None and _same(outlooks, want)


def test_a_site_of_many_drones_is_pruned_to_the_same_alerts_as_every_pair_predicted(
        monkeypatch):
    """Above pipeline.ALL_PAIRS_UP_TO drones the pairs whose paths cannot meet are pruned
    first: two hangars 200 m apart, twelve drones circling each airframe both ways, give
    the same conflicts at both levels, with the same entry times, as predicting every
    pair, and no pair across the hangars is predicted."""
    rng = np.random.default_rng(7)
    pos, speed, course, turns = [], [], [], []
    for hangar_e in (0.0, 200.0):
        for _ in range(12):
            r, angle = rng.uniform(8.0, 30.0), rng.uniform(0.0, 2 * math.pi)
            v = rng.uniform(2.0, 5.0) * rng.choice([-1.0, 1.0])
            pos.append([hangar_e + r * math.cos(angle), r * math.sin(angle), 6.0])
            speed.append(abs(v))
            course.append(math.degrees(angle + math.copysign(math.pi / 2, v)))
            turns.append([(0.0, 0.0, math.copysign(abs(v) / r, v))])
    p = paths.from_phases(pos, speed, [math.radians(90.0 - c) for c in course],
                          [0.0] * len(pos), turns, [[] for _ in pos])
    vel = paths.velocities(p)
    looks = pipeline.Looks(caution_s=10.0, warning_s=6.0, reaction_s=2.0)
    volume = em.Ellipsoid(5.0, 2.0)
    assert len(pos) > pipeline.ALL_PAIRS_UP_TO
    pruned = pipeline.predict_pairs(pos, vel, p, volume, looks).pairs
    monkeypatch.setattr(pipeline, "ALL_PAIRS_UP_TO", 10_000)
    every = {o.pair: o for o in pipeline.predict_pairs(pos, vel, p, volume, looks).pairs}
    assert len(every) == 24 * 23 // 2 and len(pruned) < 2 * 12 * 11 // 2 + 1
    assert all((i < 12) == (j < 12) for i, j in (o.pair for o in pruned))
    kept = {o.pair: o for o in pruned}
    for pair, o in every.items():
        levels = (o.caution.conflict, o.warning.conflict)
        if pair not in kept:
            assert levels == (False, False), f"pair {pair} conflicts but was pruned"
            continue
        k = kept[pair]
        assert (k.caution.conflict, k.warning.conflict) == levels
        if o.warning.conflict:
            assert k.warning.t_in_s == o.warning.t_in_s
    assert any(o.warning.conflict for o in every.values())  # the test has conflicts to keep
