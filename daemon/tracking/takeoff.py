"""Taking off: whether a track's drone is climbing away from the ground to its take-off
height, and that height, from what its autopilot was told (a take-off command, its
mission's NAV_TAKEOFF, its take-off parameter) or the site's default. Heights in m above
the drone's home; the track is the tracker's (daemon.tracking.tracker).
"""

from __future__ import annotations

import math

from daemon.settings.schema import Config
from daemon.tracking import intent
from daemon.tracking.observations import Plot

GROUND_SPEED_MPS = 1.0  # on the ground: below ground_height_m and slower than this
TAKEOFF_REACHED_M = 0.3  # a take-off this close to its height, and still, has reached it
TAKEOFF_STILL_MPS = 0.2  # ... still: climbing slower than this
TAKEOFF_OVER_M = 0.5  # a drone this far above its take-off height climbs on: no take-off
TAKEOFF_UNTOLD_OVER_M = 3.0  # ... the site's default height: it may have been told another
TAKEOFF_ACROSS_MPS = 1.5  # ... and one flying across faster than this is over
TAKEOFF_DESCENT_MPS = 0.3  # ... as is one descending


def update(track, plot: Plot, config: Config):
    """Whether the drone is taking off (track.grounded, track.taking_off, from its new
    plot): it left the ground (on it: below ground_height_m above home and slower than
    GROUND_SPEED_MPS) and has not yet stopped at its take-off height (height_m: within
    TAKEOFF_REACHED_M, climbing slower than TAKEOFF_STILL_MPS), climbed on past it
    (TAKEOFF_OVER_M), turned to fly across or begun to descend."""
    ve, vn, vu = plot.vel_enu_mps
    across = math.hypot(ve, vn)
    ground = config.alerts.ground_height_m
    on_ground = plot.alt_rel_m < ground and across < GROUND_SPEED_MPS and abs(vu) < \
        GROUND_SPEED_MPS
    if on_ground:
        track.grounded, track.taking_off = True, False
        return
    if track.grounded:
        track.taking_off = True
    track.grounded = False
    if track.taking_off:
        height, was_told = height_m(track, config), told(track)
        stopped = plot.alt_rel_m >= height - TAKEOFF_REACHED_M and vu < TAKEOFF_STILL_MPS
        over = height + (TAKEOFF_OVER_M if was_told else TAKEOFF_UNTOLD_OVER_M)
        done = (stopped or plot.alt_rel_m > over or across > TAKEOFF_ACROSS_MPS
                or vu < -TAKEOFF_DESCENT_MPS)
        track.taking_off = not done


def told(track) -> bool:
    """Whether the drone's take-off height was told (a command, its mission, its
    parameter), not the site's default."""
    i = track.intent
    return any(x is not None for x in (i.takeoff_command, i.plan_takeoff, i.takeoff_param_m))


def height_m(track, config: Config) -> float:
    """The height above home (m) the drone's take-off climbs to: its last take-off
    command's, else its mission's NAV_TAKEOFF, else its take-off parameter's, else
    [site] takeoff_height_m."""
    i = track.intent
    for given in (i.takeoff_command, i.plan_takeoff):
        if given is not None:
            alt, frame = given
            unsaid_msl = frame is None and i.profile.takeoff_msl_unsaid
            msl = frame in intent.FRAMES_MSL or unsaid_msl
            if not msl:
                return alt
            if track.home_msl_m is not None:
                return alt - track.home_msl_m
    if i.takeoff_param_m is not None:
        return i.takeoff_param_m
    return config.site.takeoff_height_m


def home_up_m(track) -> float | None:
    """The ENU height of the drone's home, the zero of the altitude its ground station
    shows (relative_alt): the last plot's height less its height above home; None before
    a plot."""
    if track.height_above_home_m is None or track.raw_pos_m is None:
        return None
    return track.raw_pos_m[2] - track.height_above_home_m


def stops_at_m(track, config: Config) -> float | None:
    """Taking off: the ENU height its climb stops at (home's height and its take-off
    height); else None."""
    home_z = home_up_m(track)
    if not track.taking_off or home_z is None:
        return None
    return home_z + height_m(track, config)
