"""Manoeuvre- and intent-aware prediction, as an operator sees it: when the warning
comes, and when none comes, for drones flown by the kinematic multicopter."""

import math

import numpy as np
import pytest

from daemon.config import ConfigError, config_from_dict
from daemon.model import motion_models
from daemon.model.motions import MOTIONS
from tests.flown import Drone, Leg, approach_to_a_stop, closest, config, fly


def approach(short_m: float, honest: bool = True, speed_mps: float = 5.0):
    """b flies at a hovering a from 45 m west and (claims to) stop short_m before it;
    not honest: it flies on to 20 m past a instead."""
    return approach_to_a_stop(short_m, speed_mps, honest)


def test_a_drone_stopping_short_by_plan_raises_no_warning():
    """Stopping 9 m short (4 m outside the 5 m volume): constant velocity warns for
    nothing; with the drone's GUIDED target known, a caution at most."""
    drones = approach(9.0)
    cv_warning, _, track, times = fly(drones, config("constant-velocity"), 30.0)
    warning, caution, _, _ = fly(drones, config("manoeuvre+intent"), 30.0)
    assert closest(track, times, "a", "b")[1] > 1.5  # it did stop outside
    assert cv_warning is not None
    assert warning is None
    assert caution is not None


def test_a_stop_claim_the_drone_does_not_keep_is_dropped_in_time():
    """b claims to stop 9 m short but flies on into a: the claim becomes implausible
    (it cannot stop in time any more) and the warning comes reaction_s before b enters
    a's volume, less what the alert engine takes to raise any warning."""
    cfg = config("manoeuvre+intent")
    drones = approach(9.0, honest=False)
    warning, _, track, times = fly(drones, cfg, 30.0)
    _, _, entry = closest(track, times, "a", "b")
    assert entry is not None and warning is not None
    # Scans see t_in at t0 steps, the engine raises after raise_scans, a plot is 0.1 s old.
    raising_s = cfg.scan.interval_s * cfg.alerts.raise_scans + 0.1
    assert entry - warning >= cfg.model.reaction_s - raising_s


def test_constant_velocity_warnings_within_the_reaction_time_are_never_delayed():
    """Stopping 5.3 m short (just outside): the claim holds and the curved path stays
    outside, but while b brakes constant velocity foresees entry in under reaction_s,
    and that warning is raised."""
    cfg = config("constant-velocity+intent")
    warning, _, track, times = fly(approach(5.3), cfg, 30.0)
    assert closest(track, times, "a", "b")[1] > 1.0  # no conflict was flown
    assert warning is not None
    relaxed = config("constant-velocity+intent", reaction_s=0.0)
    assert fly(approach(5.3), relaxed, 30.0)[0] is None  # the claim alone: no warning


def circle(name, start_deg, clockwise, radius_m=15.0, speed_mps=4.0, laps=0.75, step_deg=10):
    """A drone already circling an airframe at the origin through AUTO waypoints."""
    sign = 1 if clockwise else -1

    def at(deg):
        b = math.radians(deg)
        return (radius_m * math.sin(b), radius_m * math.cos(b), 6.0)
    legs = [Leg(at(start_deg + sign * k * step_deg), speed_mps, stop=False)
            for k in range(1, int(360 * laps / step_deg) + 1)]
    b = math.radians(start_deg)
    tangent = (sign * speed_mps * math.cos(b), -sign * speed_mps * math.sin(b), 0.0)
    return Drone(name, at(start_deg), legs, initial_vel=tangent)


def test_circling_drones_are_warned_earlier_than_by_constant_velocity():
    drones = [circle("a", 0, True), circle("b", 180, False)]
    cv, _, track, times = fly(drones, config("constant-velocity"), 40.0)
    curved, _, _, _ = fly(drones, config("coordinated-turn"), 40.0)
    t_cpa, d, entry = closest(track, times, "a", "b")
    assert entry is not None and cv is not None and curved is not None
    assert curved < cv < entry


def test_concentric_circles_raise_fewer_warnings_than_constant_velocity():
    """Drones circling one airframe 6-14 m apart in radius (as the alerting study's
    circle-concentric class) never meet, but constant velocity's tangents cut across
    the other circle; the turn model follows the circles. Over 16 such pairs (radii,
    speeds, phases drawn once, fixed) it warns for at most half as many."""
    rng = np.random.default_rng(12)
    cv_warned = turn_warned = 0
    for _ in range(16):
        r = rng.uniform(8, 14)
        drones = [circle("a", 0, True, radius_m=r, speed_mps=rng.uniform(2, 5), laps=1.0),
                  circle("b", rng.uniform(0, 360), bool(rng.integers(2)),
                         radius_m=r + rng.uniform(6, 14), speed_mps=rng.uniform(2, 5), laps=1.0)]
        cv, _, track, times = fly(drones, config("constant-velocity"), 30.0)
        turn = fly(drones, config("coordinated-turn"), 30.0)[0]
        assert closest(track, times, "a", "b")[1] > 1.2
        cv_warned += cv is not None
        turn_warned += turn is not None
    assert cv_warned >= 3
    assert turn_warned <= cv_warned / 2


def test_concentric_coarse_waypoint_polygons_raise_no_more_warnings_than_constant_velocity():
    """The same circles flown through a waypoint every 30° (a coarse inspection mission):
    the drone turns hard at each corner and not between them. Carried on, the corner's
    turn rate bent the outer drone's path into the inner one's circle (the study's
    polygon-concentric: 28 false warnings of 40 against constant velocity's 11); the
    mean turn rate of the last seconds is milder there."""
    rng = np.random.default_rng(30)
    cv_warned = default_warned = 0
    for _ in range(10):
        r = rng.uniform(8, 14)
        drones = [circle("a", 0, True, radius_m=r, speed_mps=rng.uniform(2, 5), laps=1.0,
                         step_deg=30),
                  circle("b", rng.uniform(0, 360), bool(rng.integers(2)),
                         radius_m=r + rng.uniform(6, 14), speed_mps=rng.uniform(2, 5),
                         laps=1.0, step_deg=30)]
        cv, _, track, times = fly(drones, config("constant-velocity"), 30.0)
        assert closest(track, times, "a", "b")[1] > 1.2
        cv_warned += cv is not None
        default_warned += fly(drones, config("manoeuvre+intent"), 30.0)[0] is not None
    assert default_warned <= cv_warned


def test_the_constant_velocity_model_is_the_papers_and_unchanged():
    drones = approach(9.0)
    a = fly(drones, config("constant-velocity"), 20.0)
    b = fly(drones, config("constant-velocity"), 20.0)
    assert a[:2] == b[:2]


@pytest.mark.parametrize("motion", MOTIONS)
def test_every_motion_model_warns_a_drone_flying_into_another(motion):
    warning, _, track, times = fly(approach(0.0), config(motion), 30.0)
    _, _, entry = closest(track, times, "a", "b")
    assert warning is not None and entry - warning > 3.0


def test_a_bad_motion_value_names_the_key_and_the_choices():
    with pytest.raises(ConfigError,
                       match=r"\[model\] motion.*one of constant-velocity.*manoeuvre\+intent"):
        config_from_dict({"model": {"motion": "kalman"}})


@pytest.mark.parametrize("motion", ["constant-velocity", "manoeuvre", "manoeuvre+intent"])
def test_error_margins_apply_to_every_motion_model(motion):
    """b passes 8 m from a hovering a (outside the 5 m volume): no warning, until
    `[margins]` grows the volume past 8 m; then every motion model warns."""
    import dataclasses

    from daemon.config import MarginsConfig

    drones = [Drone("a", (0.0, 0.0, 6.0)),
              Drone("b", (-45.0, 8.0, 6.0), [Leg((40.0, 8.0, 6.0), 5.0, False)], start_s=2.0)]
    plain = config(motion)
    assert fly(drones, plain, 25.0)[0] is None
    wide = dataclasses.replace(plain, margins=MarginsConfig(enabled=True, deviation_h_mps=0.6))
    assert fly(drones, wide, 25.0)[0] is not None


@pytest.mark.parametrize("delay_s", [0.0, 1.0, 2.0, 3.0])
def test_a_drone_that_has_just_stopped_its_climb_is_not_predicted_to_fall(delay_s):
    """b climbs to a hover 12 m up; a passes 8 m under it just after. A climb braked to
    a hover ends there: carrying the braking on past zero (the climb's deceleration,
    still in the estimator's window) predicted b falling onto a (found flying
    vertical_stack)."""
    drones = [Drone("a", (-30.0, 0.0, 4.0), [Leg((30.0, 0.0, 4.0), 4.0, False)],
                    start_s=delay_s),
              Drone("b", (0.0, 1.0, 0.0), [Leg((0.0, 1.0, 12.0), 3.0, True)])]
    warning, _, track, times = fly(drones, config("manoeuvre"), 25.0)
    assert closest(track, times, "a", "b")[1] > 3.0
    assert warning is None


@pytest.mark.parametrize("delay_s", [0.0, 1.0, 2.0, 3.0])
def test_a_drone_that_has_just_braked_to_a_stop_is_not_predicted_to_fly_back(delay_s):
    """b flies east and stops at the origin; a crosses 10 m west of it just after. The
    braking (westward, still in the estimator's window) ends at the stop: b does not
    set off west."""
    drones = [Drone("b", (-25.0, 0.0, 6.0), [Leg((0.0, 0.0, 6.0), 5.0, True)]),
              Drone("a", (-10.0, -30.0, 6.0), [Leg((-10.0, 30.0, 6.0), 5.0, False)],
                    start_s=delay_s)]
    warning, _, track, times = fly(drones, config("manoeuvre"), 25.0)
    assert closest(track, times, "a", "b")[1] > 1.8
    assert warning is None


def test_a_climb_braked_to_a_hover_is_not_carried_on_downwards():
    """The state vertical_stack flown on the sim vehicles ended in: b has just stopped
    climbing (its speed a hair below zero, the climb's braking still in the window, the
    recent vertical speed upwards). Its predicted height stays put; before the fix b
    was predicted to fall at the braking deceleration (a warning for a drone 8 m below)."""
    from daemon.model import paths
    from daemon.model.inputs import DroneState
    from daemon.model.kinematics import Motion

    stopped = Motion((0.0, 0.0, -2.85), (0.1, 0.1, 0.1), 1.0, 0.0, (0.0, 0.0, 1.2))
    b = DroneState(pos_m=(0.0, 0.0, 12.0), vel_mps=(0.0, 0.0, -0.01), motion=stopped,
                        claim=None)
    p, _ = motion_models.drone_paths([b], "manoeuvre", 1.0)
    heights = paths.knots(p, np.linspace(0.0, 10.0, 11))[0, :, 2]
    assert heights.min() > 11.8


def test_two_drones_holding_just_outside_the_volume_raise_no_warning():
    """Two drones holding their GUIDED positions 5.3 m apart (the volume is 5 m): the
    braking of a stop bends only the pieces of the prediction it happens in. Before,
    the largest acceleration anywhere on the path (a stop's 2.5 m/s²) grew every
    piece's volume past 5.3 m (found as false warnings in the study's climb-past)."""
    drones = [Drone("a", (0.0, 0.0, 6.0), [Leg((0.0, 0.0, 6.0), 1.0, True)],
                    initial_vel=(0.0, 0.1, 0.0)),  # position control's small corrections
              Drone("b", (5.3, 0.0, 6.0), [Leg((5.3, 0.0, 6.0), 1.0, True)],
                    initial_vel=(0.0, -0.1, 0.0))]
    warning, caution, _, _ = fly(drones, config("manoeuvre+intent"), 15.0)
    assert warning is None and caution is None


def test_the_outlook_has_one_prediction_per_alert_level():
    # The scan grades a pair, and a drone against a zone, by the outlook's prediction at
    # each level of the table, in its order.
    from alerts import levels
    from daemon.model import em, pipeline, zones

    looks = pipeline.Looks(15.0, 10.0, 5.0)
    pos, vel = [(0.0, 0.0, 5.0), (100.0, 0.0, 5.0)], [(6.0, 0.0, 0.0), (-6.0, 0.0, 0.0)]
    (pair,) = pipeline.predict_pairs(pos, vel, None, em.Ellipsoid(5.0, 2.0), looks).pairs
    box = zones.Box((30.0, 0.0, 5.0), (2.0, 2.0, 2.0), 0.0)
    zone_set = pipeline.ZoneSet([pipeline.ZoneThreat(box, False, 0.0, 10.0, 15.0)])
    (zone,) = pipeline.predict_zones(pos[:1], vel[:1], None, zone_set, 5.0)
    # The model knows a level by its rank: the table's ranks count from 1, in its order.
    assert [level.rank for level in levels.TABLE] == list(range(1, len(levels.TABLE) + 1))
    for outlook in (pair, zone):
        assert len(outlook.by_level) == len(levels.TABLE)
        assert [outlook.at(level) for level in levels.TABLE] == list(outlook.by_level)
    # Head on at 12 m/s closing from 100 m: the 5 m volume is entered after 7.9 s, within
    # both look-aheads: a warning. The box is reached after (30 - 1 - 0) / 6 s: 4.8 s.
    assert levels.grade(pair) == levels.WARNING.rank
    assert pair.at(levels.WARNING).t_in_s == pytest.approx(95.0 / 12.0)
    assert levels.grade(zone) == levels.WARNING.rank
    assert zone.at(levels.CAUTION).t_in_s == pytest.approx(29.0 / 6.0)


@pytest.mark.parametrize("radius_m, speed_mps, step_deg", [(15.0, 3.0, 10), (10.0, 2.0, 30)])
def test_a_circle_of_waypoints_told_without_its_mission_is_predicted_round_it(
        radius_m, speed_mps, step_deg):
    """A drone on a circle of waypoints (Claim.polygon, told from its last three targets:
    the mission not read) is predicted round the circle over the whole caution look-ahead:
    its next corners, then on at their mean rate from the middle of the last leg known.
    From the last leg's end, half a corner off the circle's course, the path had drifted
    off the circle by 2.5 m in 20 s (10° waypoints 15 m round); straight on past the next
    waypoint (before the polygon was told), by metres within seconds."""
    from daemon.model import paths
    from daemon.model.inputs import DroneState
    from daemon.tracking.intent import Claim

    def on_circle(deg):
        return (radius_m * math.cos(math.radians(deg)), radius_m * math.sin(math.radians(deg)),
                6.0)

    here = step_deg / 2  # between two waypoints, heading for the one at step_deg
    course = math.radians(here + 90)
    leg = 2 * radius_m * math.sin(math.radians(step_deg / 2))
    drone = DroneState(pos_m=on_circle(here), motion=None, floor_m=None,
                            vel_mps=(speed_mps * math.cos(course),
                                     speed_mps * math.sin(course), 0.0),
                            claim=Claim(on_circle(step_deg), False, 0.0, auto=True,
                                        polygon=(math.radians(step_deg), leg, course)))
    p, used = motion_models.drone_paths([drone], "manoeuvre+intent", 2.0)
    times = np.linspace(0.0, 20.0, 41)
    at = paths.knots(p, times)[0]
    off = np.abs(np.hypot(at[:, 0], at[:, 1]) - radius_m)  # from the circle (inside: corners)
    assert used == [True]
    assert off.max() < 0.2 * leg + 0.1, off.max()


def test_a_young_track_flying_through_a_waypoint_to_no_known_next_takes_the_straight_line_too():
    """Past an AUTO waypoint with no next one known (no mission read, no polygon told yet)
    and no turn memory of its own, a drone's path is a guess: its warnings take constant
    velocity's straight line too (Paths.straight_too), as a lone turn's do. Not so where a
    polygon tells where next, nor for a stop."""
    from daemon.model.inputs import DroneState
    from daemon.tracking.intent import Claim

    def straight_too(claim, motion=None):
        drone = DroneState(pos_m=(0.0, 0.0, 6.0), vel_mps=(3.0, 0.0, 0.0), motion=motion,
                                floor_m=None, claim=claim)
        return bool(motion_models.drone_paths([drone], "manoeuvre+intent", 2.0)[0]
                    .straight_too[0])

    waypoint = Claim((20.0, 0.0, 6.0), False, 0.0, auto=True)
    assert straight_too(waypoint)
    assert not straight_too(Claim((20.0, 0.0, 6.0), False, 0.0, auto=True,
                                  polygon=(math.radians(10), 2.6, 0.0)))
    assert not straight_too(Claim((20.0, 0.0, 6.0), True, 0.0, auto=True))  # a stop
    assert not straight_too(Claim((20.0, 0.0, 6.0), False, 0.0))  # not AUTO: no mission


def test_a_drone_about_to_pass_a_waypoint_to_no_known_next_takes_the_straight_line_too():
    """A drone with a turn memory of its own is predicted past its AUTO waypoint from its
    track; about to pass it (within FLY_TO_MIN_S of flight) with no next one known, the
    claim says nothing more and that path is a guess too: its warnings take the straight
    line's (issue 18: a drone at its first corner of a polygon, the other drone's polygon
    told, was warned of a second after constant velocity). Farther from it, its leg is
    known: no straight line."""
    from daemon.model.inputs import DroneState
    from daemon.model.kinematics import Motion
    from daemon.tracking.intent import Claim

    known = Motion((0.0, 0.0, 0.0), (0.1, 0.1, 0.1), 0.0, turn_memory_rps=0.05,
                   turn_before_rps=-0.01)

    def straight_too(target_east_m):
        drone = DroneState(pos_m=(0.0, 0.0, 6.0), vel_mps=(3.0, 0.0, 0.0), motion=known,
                                floor_m=None, claim=Claim((target_east_m, 0.0, 6.0), False,
                                                          0.0, auto=True))
        return bool(motion_models.drone_paths([drone], "manoeuvre+intent", 2.0)[0]
                    .straight_too[0])

    assert straight_too(4.0)  # 1.3 s away at 3 m/s
    assert not straight_too(20.0)


def test_a_drone_speeding_up_to_no_told_speed_takes_the_straight_line_too():
    """A drone setting off (2.5 m/s² along its track at 1 m/s) may be at the speed it was
    told already: with no speed told (no mission read, no streamed velocity), its warning
    takes the straight line on too (Paths.straight_too). Before, the speed-up alone was
    predicted, and two drones whose straight lines met were warned 0.75 s after constant
    velocity (the study's accelerating 35, issue 18). Not where the mission's speed is
    known, nor towards a stop the straight line over the look-ahead would fly past."""
    from daemon.model.inputs import DroneState
    from daemon.model.kinematics import Motion
    from daemon.tracking.intent import Claim

    setting_off = Motion((2.5, 0.0, 0.0), (0.2, 0.2, 0.1), 1.0, mean_speed_mps=0.6,
                         mean_vel_mps=(0.6, 0.0, 0.0))

    def straight_too(claim, lookahead_s=10.0, motion=setting_off):
        drone = DroneState(pos_m=(0.0, 0.0, 6.0), vel_mps=(1.0, 0.0, 0.0),
                                motion=motion, floor_m=None, claim=claim)
        return bool(motion_models.drone_paths([drone], "manoeuvre+intent", 1.0,
                                              lookahead_s=lookahead_s)[0].straight_too[0])

    far_stop = Claim((40.0, 0.0, 6.0), True, 0.0, auto=True)  # its mission's end
    assert straight_too(None)
    assert straight_too(far_stop)
    assert not straight_too(far_stop, lookahead_s=None)
    assert not straight_too(Claim((8.0, 0.0, 6.0), True, 0.0, auto=True))  # a near stop
    assert not straight_too(Claim((40.0, 0.0, 6.0), True, 0.0, auto=True, max_speed_mps=1.0))
    assert not straight_too(None, motion=None)  # flying steady: the straight line is all


@pytest.mark.parametrize("above_m, climb_mps", [(0.09, 0.08), (-0.2, -0.1), (0.0, 0.3)])
def test_a_drone_at_its_stops_height_drifting_off_it_slowly_holds_the_height(above_m,
                                                                             climb_mps):
    """Flying level to a stop at its own height, a drone whose GPS says it climbs a
    little away from that height (noise in the climb rate, within SLOW_CLIMB_MPS) is
    predicted to hold the height, as position control does; carried on, the noise had
    parted two level drones by a metre in 10 s and a warning of their crossing came and
    went (the study's straight class, issue 18). A real climb away is carried on."""
    from daemon.model import paths
    from daemon.model.inputs import DroneState
    from daemon.tracking.intent import Claim

    def heights(climb):
        drone = DroneState(pos_m=(0.0, 0.0, 8.0 + above_m), vel_mps=(2.0, 0.0, climb),
                                motion=None, floor_m=None,
                                claim=Claim((40.0, 0.0, 8.0), True, 0.0, auto=True))
        p, used = motion_models.drone_paths([drone], "manoeuvre+intent", 2.0)
        assert used == [True]
        return paths.knots(p, np.linspace(0.0, 10.0, 11))[0, :, 2]

    held = heights(climb_mps)
    assert np.abs(held - (8.0 + above_m)).max() < 0.05
    climbing = heights(math.copysign(1.0, climb_mps))  # a real climb (or descent)
    assert abs(climbing[-1] - (8.0 + above_m)) > 5.0


@pytest.mark.parametrize("climb_mps, accel_mps2", [(1.5, 1.0), (-0.8, -1.0)])
def test_a_drone_speeding_up_its_climb_in_auto_climbs_no_faster_than_its_mission(
        climb_mps, accel_mps2):
    """In AUTO, a drone speeding up its climb (or descent) goes no faster than the
    mission's vertical speed (WPNAV_SPEED_UP / _DN, PX4's MPC_Z_V_AUTO_UP / _DN): the
    speed-up ends there, as the horizontal one ends at the mission's speed. Before, a
    climb at 1.5 m/s speeding up at 1 m/s² was carried on for manoeuvre_s to 4.5 m/s, and
    held there: 20 m above where the drone climbs to in 10 s."""
    from daemon.model import paths
    from daemon.model.inputs import DroneState
    from daemon.model.kinematics import Motion
    from daemon.tracking.intent import Claim

    climbing = Motion((0.0, 0.0, accel_mps2), (0.1, 0.1, 0.1), 1.0, mean_speed_mps=3.0,
                      mean_vel_mps=(3.0, 0.0, climb_mps / 2))

    def height_in_10_s(claim):
        drone = DroneState(pos_m=(0.0, 0.0, 20.0), vel_mps=(3.0, 0.0, climb_mps),
                                motion=climbing, floor_m=None, claim=claim)
        made, _ = motion_models.drone_paths([drone], "manoeuvre+intent", 3.0)
        return float(paths.knots(made, [10.0])[0, 0, 2]) - 20.0

    far = (120.0, 0.0, 60.0 if climb_mps > 0 else 0.0)
    limit = 2.5 if climb_mps > 0 else 1.5
    in_auto = Claim(far, False, 0.0, auto=True, climb_mps=2.5, descent_mps=1.5)
    assert abs(height_in_10_s(in_auto)) <= limit * 10.0
    assert abs(height_in_10_s(in_auto)) > abs(climb_mps) * 10.0  # it still speeds up
    carried = abs(climb_mps + accel_mps2 * 3.0) * 10.0 - abs(accel_mps2) * 9.0 / 2.0
    assert abs(height_in_10_s(None)) == pytest.approx(carried)  # no claim: as the track says
