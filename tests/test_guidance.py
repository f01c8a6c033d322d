"""Resolution guidance (daemon.guidance): candidate manoeuvres as paths, tested by the exact
pipeline, one advisory per drone, coordinated and kept. Each rule checked against a
brute-force simulation of the manoeuvre flown in small steps."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from daemon.guidance.advice import (
    Advisory,
    Settings,
    Situation,
    advise,
    band_samples,
    runs,
    with_bands,
)
from daemon.guidance.conflicts import BEYOND_S, turns_either_way
from daemon.guidance.manoeuvres import Candidate, Limits, candidate_paths, compass_deg
from daemon.model import em, paths, pipeline, zones

LIMITS = Limits()
LOOKS = pipeline.Looks(caution_s=20.0, warning_s=10.0, reaction_s=2.0)
VOLUME = em.Ellipsoid(5.0, 2.0)
DT = 0.005
HORIZON_S = LOOKS.caution_s + BEYOND_S  # how far guidance looks: the caution's, then beyond


def flown(pos, vel, c: Candidate, limits=LIMITS, reaction_s=1.5, until_s=20.0, dt=DT):
    """The manoeuvre flown in small steps by a plain controller written apart from the
    phase model: positions (T, 3) at times (T,) from 0. After the reaction: horizontal
    speed braked or held, the course turned at its rate, the height flown by the
    stopping-distance law (climb toward the target no faster than can still stop)."""
    p = np.array(pos, dtype=float)
    speed, course, w = math.hypot(vel[0], vel[1]), math.atan2(vel[1], vel[0]), vel[2]
    times, out = [0.0], [p.copy()]
    t = 0.0
    while t < until_s - 1e-12:
        if t >= reaction_s - 1e-12:
            speed, course, w = _step(c, p, speed, course, w, limits, dt)
        p = p + dt * np.array([speed * math.cos(course), speed * math.sin(course), w])
        t += dt
        times.append(t)
        out.append(p.copy())
    return np.array(times), np.array(out)


def _step(c, p, speed, course, w, limits, dt):
    a, av = limits.brake_mps2, limits.vertical_accel_mps2

    def toward(x, target, rate):
        return min(target, x + rate * dt) if x < target else max(target, x - rate * dt)

    if c.action in ("stop", "climb", "descend"):
        speed = max(0.0, speed - a * dt)
    if c.action == "slow":
        speed = max(c.speed_mps, speed - a * dt)
    if c.action == "stop":
        w = toward(w, 0.0, av)
    if c.action in ("climb", "descend"):
        dz = c.height_m - p[2]
        top = limits.climb_mps if dz >= 0 else limits.descent_mps
        want = math.copysign(min(top, math.sqrt(2 * av * abs(dz))), dz)
        w = toward(w, want, av)
    if c.action == "turn" and speed > 0:
        target = math.radians(90.0 - c.course_deg)
        delta = math.remainder(target - course, 2 * math.pi)
        rate = min(limits.turn_accel_mps2 / speed, limits.max_turn_rps)
        course += math.copysign(min(abs(delta), rate * dt), delta)
    return speed, course, w


def path_at(pos, vel, c, times, reaction_s=1.5):
    p = candidate_paths(pos, vel, [c], LIMITS, reaction_s)
    return paths.knots(p, times)[0]


states = st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.floats(-1, 1))


@settings(max_examples=40, deadline=None)
@given(vel=states, rise=st.floats(-8, 8), course=st.floats(0, 359),
       action=st.sampled_from(["stop", "height", "turn", "slow"]))
def test_each_manoeuvre_path_is_the_manoeuvre_flown(vel, rise, course, action):
    pos = (0.0, 0.0, 10.0)
    speed = math.hypot(vel[0], vel[1])
    if action == "height":
        # A climb too fast to stop before the height overshoots (and stays): not this test.
        z_react = pos[2] + vel[2] * 1.5
        target = z_react + rise
        assume(abs(rise) > 0.5 and vel[2] * rise <= 0 or vel[2] ** 2 / 2 < abs(rise) - 0.5)
        c = Candidate("climb" if rise >= 0 else "descend", height_m=target)
    elif action == "turn":
        assume(speed > 0.5)
        c = Candidate("turn", course_deg=course)
    elif action == "slow":
        c = Candidate("slow", speed_mps=speed / 2)
    else:
        c = Candidate("stop")
    times, brute = flown(pos, vel, c)
    step = 200  # every second
    modelled = path_at(pos, vel, c, times[::step])
    assert np.max(np.abs(modelled - brute[::step])) < 0.1
    if action == "height":
        assert abs(modelled[-1, 2] - c.height_m) < 0.05


def test_a_climb_ends_at_its_height_and_stays():
    c = Candidate("climb", height_m=17.0)
    at = path_at((0, 0, 10), (2, 0, 0), c, [0, 1.5, 5, 10, 20, 40])
    assert at[1, 2] == pytest.approx(10.0)  # the reaction: straight on
    assert at[-2, 2] == pytest.approx(17.0) and at[-1, 2] == pytest.approx(17.0)
    assert at[-1, 0] == pytest.approx(at[-2, 0])  # horizontally stopped


def test_compass_courses():
    assert compass_deg(math.pi / 2) == pytest.approx(0.0)
    assert compass_deg(0.0) == pytest.approx(90.0)
    assert compass_deg(-math.pi / 2) == pytest.approx(180.0)


def head_on(z_b=10.0, gap_m=40.0, speed=3.0):
    """Two drones at 10 m flying at each other: a warning within the look-ahead."""
    return Situation(["a", "b"], [(-gap_m / 2, 0.0, 10.0), (gap_m / 2, 0.0, z_b)],
                     [(speed, 0.0, 0.0), (-speed, 0.0, 0.0)], None, VOLUME, LOOKS)


def min_normalised(brute_a, brute_b, volume=VOLUME, until=None):
    rel = brute_b - brute_a
    if until is not None:
        rel = rel[:until]
    return float(np.min(np.hypot(np.hypot(rel[:, 0], rel[:, 1]) / volume.horizontal_m,
                                 rel[:, 2] / volume.vertical_m)))


def test_the_first_manoeuvre_in_the_order_that_resolves_is_advised():
    s = head_on()
    assert straight_on_conflicts(s)
    out = advise(s, [(0, 1)], [], {})
    a, b = out["a"], out["b"]
    # Stopping does not resolve: b, flying on, still reaches a (brute force says so)...
    _, stopped = flown(s.pos_m[0], s.vel_mps[0], Candidate("stop"), until_s=10.0)
    _, b_on = flown(s.pos_m[1], s.vel_mps[1], Candidate("slow", speed_mps=3.0), until_s=10.0)
    _, b_far = flown(s.pos_m[1], s.vel_mps[1], Candidate("slow", speed_mps=3.0),
                     until_s=HORIZON_S, dt=0.02)
    assert min_normalised(stopped, b_on) < 1.0
    # ...so a climbs, by the least height that resolves, and b, with a's climb, continues.
    assert a.action == "climb" and a.resolves
    lower = Candidate("climb", height_m=a.candidate.height_m - 1.0)
    _, climbed_less = flown(s.pos_m[0], s.vel_mps[0], lower, until_s=HORIZON_S, dt=0.02)
    assert lower.height_m <= 10.0 or min_normalised(climbed_less, b_far) < 1.1
    assert b.action == "continue" and b.resolves
    banded = with_bands(s, out, ["a"], {})["a"]
    assert set(banded.bands) == {"course_deg", "speed_mps", "vertical_speed_mps", "height_m"}
    assert banded.candidate == a.candidate and not a.bands


def straight_on_conflicts(s: Situation) -> bool:
    """Brute force: the two drones flown straight on meet within the warning look-ahead."""
    a, b = (flown(p, v, Candidate("turn", course_deg=compass_deg(math.atan2(v[1], v[0]))),
                  until_s=LOOKS.warning_s)[1] for p, v in zip(s.pos_m, s.vel_mps))
    return min_normalised(a, b) < 1.0


def test_where_one_drones_manoeuvre_resolves_the_pair_the_other_continues():
    s = crossing()
    assert straight_on_conflicts(s)
    out = advise(s, [(0, 1)], [], {}, Settings(prefer=("climb",)))
    assert out["a"].action == "climb" and out["a"].resolves
    assert out["b"].action == "continue" and out["b"].resolves


def test_two_drones_of_a_pair_never_get_the_same_vertical_sense():
    s = head_on(gap_m=24.0)
    assert straight_on_conflicts(s)
    for prefer in [("climb", "descend"), ("descend", "climb"), ("climb",)]:
        out = advise(s, [(0, 1)], [], {}, Settings(prefer=prefer))
        senses = [o.action for o in out.values() if o.action in ("climb", "descend")]
        assert len(senses) == len(set(senses)), (prefer, out)


def crossing():
    """a flies east, b north, at 2 m/s and 10 m: they would meet over the origin at 10 s."""
    return Situation(["a", "b"], [(-20.0, 0.0, 10.0), (0.0, -20.0, 10.0)],
                     [(2.0, 0.0, 0.0), (0.0, 2.0, 0.0)], None, VOLUME, LOOKS)


def test_a_stop_that_only_delays_the_meeting_resolves_nothing():
    """Head-on, a hovering drone is met by the other flying on, only later than the
    look-ahead: stopping is not advised; crossing, a stop short of the crossing is."""
    s = head_on(gap_m=40.0, speed=2.0)
    assert straight_on_conflicts(s)
    assert advise(s, [(0, 1)], [], {})["a"].action != "stop"
    c = crossing()
    assert straight_on_conflicts(c)
    assert advise(c, [(0, 1)], [], {})["a"].action == "stop"


def turned(pos, vel, radius_m, sign, until_s=LOOKS.caution_s, dt=DT):
    """Brute force: a drone flown on at its speed and climb, turning at radius_m (sign 1:
    left, counterclockwise; 0: straight), in small steps: positions (T, 3)."""
    p, (ve, vn, vu) = np.array(pos, dtype=float), vel
    speed, course = math.hypot(ve, vn), math.atan2(vn, ve)
    out = [p.copy()]
    for _ in range(int(round(until_s / dt))):
        p = p + dt * np.array([speed * math.cos(course), speed * math.sin(course), vu])
        course += sign * speed / radius_m * dt
        out.append(p.copy())
    return np.array(out)


@settings(max_examples=30, deadline=None)
@given(vel=states, radius=st.floats(5, 200), left=st.booleans())
def test_a_path_turned_either_way_is_the_turn_flown(vel, radius, left):
    times = np.linspace(0.0, 15.0, 31)
    p = turns_either_way(paths.constant_velocity([(1.0, 2.0, 5.0)], [vel]), [radius])
    at = paths.knots(p, times)[0 if left else 1]
    brute = turned((1.0, 2.0, 5.0), vel, radius, 1 if left else -1, until_s=15.0)
    assert np.allclose(at, brute[::int(round(0.5 / DT))], atol=0.05)


def guessed(s: Situation, d: int) -> Situation:
    """s with drone d's straight path on a guess (Paths.straight_too: past a waypoint)."""
    p = paths.constant_velocity(s.pos_m, s.vel_mps)
    too = np.zeros(len(s.names), dtype=bool)
    too[d] = True
    return dataclasses.replace(s, predicted=dataclasses.replace(p, straight_too=too))


BRUTE_RADII_M = (10.0, 12.0, 15.0, 20.0, 25.0, 30.0, 45.0, 60.0, 120.0)


def test_a_stop_the_other_drone_could_turn_into_is_not_advised_where_more_holds():
    """Crossing, b's path a guess: a stop of a short of the crossing resolves b flying
    straight on, but b turning left at 20 m meets the hover. The pair is advised what
    keeps them apart whichever way b turns (b, whose path is the guess, is told to stop).
    Where nothing else holds (b cannot stop short, only stops asked for), a's stop is
    still given."""
    plain, guess = crossing(), guessed(crossing(), 1)
    assert advise(plain, [(0, 1)], [], {})["a"].action == "stop"  # straight on: a stops
    stop = flown(guess.pos_m[0], guess.vel_mps[0], Candidate("stop"))[1]
    assert min_normalised(stop, turned(guess.pos_m[1], guess.vel_mps[1], 20.0, 1)) < 1.0
    out = advise(guess, [(0, 1)], [], {})
    assert all(a.resolves for a in out.values())
    assert (out["a"].action, out["b"].action) != ("stop", "continue")
    a, b = (flown(guess.pos_m[d], guess.vel_mps[d], out[n].candidate)[1]
            for d, n in enumerate("ab"))
    if out["b"].action != "continue":
        assert min_normalised(a, b) >= 1.0
    else:
        for radius in BRUTE_RADII_M:
            for sign in (1, -1, 0):
                theirs = turned(guess.pos_m[1], guess.vel_mps[1], radius, sign)
                assert min_normalised(a, theirs) >= 1.0, (radius, sign)
    soft = {"b": Limits(brake_mps2=0.05)}
    only_stop = advise(guess, [(0, 1)], [], soft, Settings(prefer=("stop",)))
    assert only_stop["a"].action == "stop" and only_stop["a"].resolves
    assert only_stop["b"].action == "continue"


def test_a_drone_flying_straight_on_is_not_taken_to_turn():
    """Crossing, both paths straight and sure: a's stop short of the crossing is advised,
    although b could turn into it (only a path that turns or is a guess may)."""
    out = advise(crossing(), [(0, 1)], [], {}, Settings(prefer=("stop", "climb")))
    assert (out["a"].action, out["b"].action) == ("stop", "continue")


def test_an_advisory_is_kept_while_it_still_resolves_and_a_change_is_a_reversal():
    s = crossing()
    assert advise(s, [(0, 1)], [], {})["a"].action == "stop"  # preferred, without history
    before = {"a": Advisory("a", Candidate("climb", height_m=16.0), True)}
    kept = advise(s, [(0, 1)], [], {}, Settings(), before)["a"]
    assert kept.candidate == Candidate("climb", height_m=16.0) and not kept.reversal
    # Given 1 s ago, its reaction is 1 s gone: kept, tested from then, still since then.
    later = advise(s, [(0, 1)], [], {}, Settings(), before, now_s=1.0)["a"]
    assert later.candidate == kept.candidate and later.since_s == 0.0
    # A "turn" to the course the drone flies already resolves nothing, and b, braking
    # softly, cannot stop short of the crossing: a's advice is replaced, a reversal.
    stale = {"a": Advisory("a", Candidate("turn", course_deg=90.0), True)}
    soft = {"b": Limits(brake_mps2=0.05)}
    replaced = advise(s, [(0, 1)], [], soft, Settings(prefer=("stop",)), stale)["a"]
    assert replaced.candidate == Candidate("stop") and replaced.reversal
    # Kept on the next scan, it is not a reversal again (the events counted it once; they
    # counted it at every scan it was kept, 739 in 640 encounters of the guidance study).
    again = advise(s, [(0, 1)], [], soft, Settings(prefer=("stop",)), {"a": replaced},
                   now_s=0.25)["a"]
    assert again.candidate == replaced.candidate and not again.reversal


def test_advice_that_no_longer_resolves_is_held_where_the_other_drone_can_resolve():
    """Head-on, a was told to stop (b was then to pass beside it); b flies straight at it
    now, so a's stop alone resolves nothing. Rather than reverse a, b, told to continue
    so far, is advised too: both stop, and flown so (brute force) they stay apart. Found
    in the closed-loop guidance study: 31 of its 66 reversals were a stop replaced by a
    climb where the other drone, told to continue, could have stopped as well."""
    s = head_on(gap_m=40.0, speed=2.0)
    assert advise(s, [(0, 1)], [], {})["a"].action != "stop"  # a's stop alone: no
    held = advise(s, [(0, 1)], [], {}, Settings(),
                  {"a": Advisory("a", Candidate("stop"), True),
                   "b": Advisory("b", Candidate("continue"), True)}, now_s=0.5)
    assert held["a"].candidate == Candidate("stop") and not held["a"].reversal
    assert held["b"].candidate == Candidate("stop") and held["b"].resolves
    _, a = flown(s.pos_m[0], s.vel_mps[0], Candidate("stop"), reaction_s=1.0,
                 until_s=HORIZON_S, dt=0.02)
    _, b = flown(s.pos_m[1], s.vel_mps[1], Candidate("stop"), until_s=HORIZON_S, dt=0.02)
    assert min_normalised(a, b) > 1.0


def test_the_drone_whose_manoeuvre_disturbs_least_is_the_one_advised():
    """a hovers at 10 m; b climbs at 2 m/s past it 3 m to the side. By name, a would be
    advised first, and a hovering drone can only get out of the way by climbing far above
    b's climb (climb-past in the guidance study: 8-9 m, and it seldom resolved); b
    stopping its climb resolves, so b is told to stop and a to continue."""
    s = Situation(["a", "b"], [(0.0, 0.0, 10.0), (3.0, 0.0, 2.0)],
                  [(0.0, 0.0, 0.0), (0.0, 0.0, 2.0)], None, VOLUME, LOOKS)
    out = advise(s, [(0, 1)], [], {})
    assert out["b"].candidate == Candidate("stop") and out["b"].resolves
    assert out["a"].action == "continue"
    _, b = flown(s.pos_m[1], s.vel_mps[1], Candidate("stop"), until_s=HORIZON_S, dt=0.02)
    a = np.tile(np.array(s.pos_m[0]), (len(b), 1))
    assert min_normalised(a, b) > 1.0


def test_no_advisory_leads_into_a_zone():
    # An obstacle above a: climbing is out, and with climb the only preference, nothing
    # resolves: "none", with the manoeuvre keeping the most separation outside the zone.
    box = zones.Box((-20.0, 0.0, 16.0), (30.0, 30.0, 8.0))
    zone_set = pipeline.ZoneSet([pipeline.ZoneThreat(box, False, 0.0, 10.0, 20.0)])
    s = head_on(gap_m=24.0)
    climb_only = Settings(prefer=("climb",), max_height_change_m=3)
    assert advise(s, [(0, 1)], [], {}, climb_only)["a"].candidate == Candidate(
        "climb", height_m=13.0)  # without the zone, a climb of 3 m resolves
    s = Situation(s.names, s.pos_m, s.vel_mps, None, VOLUME, LOOKS, None, zone_set)
    out = advise(s, [(0, 1)], [], {}, climb_only)
    a = with_bands(s, out, ["a"], {}, climb_only)["a"]
    # a may not climb into the box; b, clear of it, climbs instead and a continues.
    assert a.action == "continue" and out["b"].action == "climb" and out["b"].resolves
    _, b = flown(s.pos_m[1], s.vel_mps[1], out["b"].candidate, until_s=HORIZON_S, dt=0.02)
    _, a_on = flown(s.pos_m[0], s.vel_mps[0], Candidate("turn", course_deg=90.0),
                    until_s=HORIZON_S, dt=0.02)
    assert min_normalised(a_on, b) > 1.0 and not np.any(zones.contains(box, b))
    free_heights = [r for r in a.bands["height_m"] if r[2] == "free"]
    assert all(r[1] <= 12.0 + 0.5 for r in free_heights)


def test_nothing_resolves_says_none_and_gives_the_most_separation():
    s = head_on(gap_m=8.0, speed=3.0)  # already nearly inside each other's volume
    out = advise(s, [(0, 1)], [], {}, Settings(prefer=("slow",)))
    assert out["a"].action == "none" and not out["a"].resolves
    assert out["a"].fallback is not None and out["a"].fallback.action == "slow"


@settings(max_examples=25, deadline=None)
@given(gap=st.floats(15, 60), dz=st.floats(-3, 3), speed=st.floats(1, 4))
@example(gap=15.0, dz=0.0, speed=1.9999999999999996)  # a speed sample past the range's end
@example(gap=19.0, dz=1.5, speed=3.369543825319674)  # a height band exactly at the volume
def test_a_free_band_is_free_when_flown(gap, dz, speed):
    """Bands against brute force: every sample of a free band, flown in small steps beside
    the other drone flown straight on, stays outside the volume over guidance's horizon
    (the caution look-ahead and BEYOND_S after it); every conflicting sample comes within
    the volume grown by the polyline's conservatism (10 %)."""
    s = head_on(z_b=10.0 + dz, gap_m=gap, speed=speed)
    settings_ = Settings(course_step_deg=30.0)
    out = advise(s, [(0, 1)], [], {}, settings_)
    out["b"] = Advisory("b", Candidate("continue"), True)  # b flown straight on, below
    adv = with_bands(s, out, ["a"], {}, settings_)["a"]
    _, b = flown(s.pos_m[1], s.vel_mps[1], Candidate("slow", speed_mps=speed),
                 until_s=HORIZON_S, dt=0.02)
    grids = band_samples(s, 0, LIMITS, settings_)
    for key in ("course_deg", "speed_mps", "height_m"):
        values, cands, _, _ = grids[key]
        for v, c in zip(values, cands):
            verdict = next(r[2] for r in adv.bands[key] if r[0] <= v <= r[1])
            _, a = flown(s.pos_m[0], s.vel_mps[0], c, until_s=HORIZON_S, dt=0.02)
            closest = min_normalised(a, b)
            if verdict == "free":
                assert closest > 1.0 - 1e-3, (key, v, closest)  # 1e-3: the brute force steps
            else:
                assert closest < 1.1, (key, v, closest)


def test_nothing_resolving_is_searched_again_each_second_not_each_scan():
    s = head_on(gap_m=8.0, speed=3.0)
    first = advise(s, [(0, 1)], [], {}, Settings(prefer=("slow",)), None, now_s=10.0)
    assert first["a"].action == "none" and first["a"].searched_s == 10.0
    soon = advise(s, [(0, 1)], [], {}, Settings(prefer=("slow",)), first, now_s=10.5)
    assert soon["a"] == first["a"]  # kept as it was: not searched
    later = advise(s, [(0, 1)], [], {}, Settings(prefer=("slow",)), first, now_s=11.0)
    assert later["a"].searched_s == 11.0 and later["a"].since_s == 10.0


def test_runs_join_samples_of_one_verdict():
    assert runs([0, 1, 2, 3], [True, True, False, True], 1.0, 0.0, 3.0) == [
        [0.0, 1.5, "free"], [1.5, 2.5, "conflict"], [2.5, 3.0, "free"]]


def test_heights_are_advised_on_whole_metres_above_each_drones_home():
    """A drone whose home is 1.1 m below the site origin is told heights on the grid above
    its home (what its ground station shows), the least that resolves, and flying it keeps
    the pair apart (brute force)."""
    s = head_on()
    homed = Situation(s.names, s.pos_m, s.vel_mps, None, VOLUME, LOOKS, homes_m=[-1.1, None])
    out = advise(homed, [(0, 1)], [], {}, Settings(prefer=("climb",)))
    a = out["a"]
    assert a.action == "climb" and a.resolves
    above = a.candidate.height_m + 1.1
    assert above == pytest.approx(round(above))
    _, b_far = flown(s.pos_m[1], s.vel_mps[1], Candidate("slow", speed_mps=3.0),
                     until_s=HORIZON_S, dt=0.02)
    _, climbed = flown(s.pos_m[0], s.vel_mps[0], a.candidate, until_s=HORIZON_S, dt=0.02)
    lower = Candidate("climb", height_m=a.candidate.height_m - 1.0)
    _, climbed_less = flown(s.pos_m[0], s.vel_mps[0], lower, until_s=HORIZON_S, dt=0.02)
    assert min_normalised(climbed, b_far) > 1.0 > min_normalised(climbed_less, b_far)


def test_a_level_drones_noisy_climb_rate_does_not_undo_the_others_climb():
    """Found in the closed-loop guidance study: b, told to continue, flies level at 10 m,
    its climb rate read as 0.15 m/s (noise). Carried on over the 20 s guidance looks
    ahead, b reached a's advised height and a's climb was replaced, a reversal, though b
    never left 10 m. Guidance flies such a drone level (scan_guidance.held_height, as
    position control holds it): the climb is kept."""
    from daemon.scan_guidance import held_height
    from daemon.tracking.tracker import TrackState

    def track(vz, **kw):
        return TrackState("b", "ok", (20.0, 0.0, 10.0), (-3.0, 0.0, vz), 270.0, 0.0, 1.0,
                          1.5, 0.3, 10, 0, **kw)

    assert held_height(track(0.15)).vel_mps == (-3.0, 0.0, 0.0)
    assert held_height(track(-0.3)).vel_mps == (-3.0, 0.0, 0.0)
    assert held_height(track(1.0)).vel_mps[2] == 1.0  # a climb is a climb
    assert held_height(track(0.15, takeoff_m=12.0)).vel_mps[2] == 0.15  # taking off
    assert held_height(track(-0.3, landing=True)).vel_mps[2] == -0.3  # landing

    climb = {"a": Advisory("a", Candidate("climb", height_m=13.0), True)}

    def advised_with(b_vz):
        s = Situation(["a", "b"], [(-20.0, 0.0, 10.0), (20.0, 0.0, 10.0)],
                      [(3.0, 0.0, 0.0), (-3.0, 0.0, b_vz)], None, VOLUME, LOOKS)
        out = advise(s, [(0, 1)], [], {}, Settings(), climb, now_s=1.0)
        return out["a"].candidate, out["b"].action

    # b carried up to 13 m: a's climb no longer resolves alone (b is told to manoeuvre too)
    assert advised_with(0.15) != (climb["a"].candidate, "continue")
    level = held_height(track(0.15)).vel_mps[2]
    assert advised_with(level) == (climb["a"].candidate, "continue")
