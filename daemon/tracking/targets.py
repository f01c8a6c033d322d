"""Where a track's autopilot says its drone goes, placed in the site's ENU frame: its mode,
its mission (the navigation items placed, daemon.tracking.intent.plan_points), its
position or navigation target, a PX4's local-frame target (placed through the local frame
tied to the plots), a take-off command. The tracker (daemon.tracking.tracker) feeds its
tracks' intent input through `Targets.add`; the claims themselves are intent.Intent's.
"""

from __future__ import annotations

import logging
import math
from collections import Counter
from collections.abc import Callable
from typing import Any

from daemon.settings.schema import Config
from daemon.tracking import intent
from daemon.tracking.geodesy import plot_to_enu
from daemon.tracking.observations import (
    LocalPosition,
    LocalTarget,
    MissionProgress,
    ModeReport,
    NavTarget,
    PlanReport,
    Plot,
    PositionTarget,
    TakeoffCommand,
)

log = logging.getLogger("uav_stca.tracker")

LOCAL_TARGET_GAP_S = 2.0  # a PX4 local target this soon after the last tells if it moves
MOVING_TARGET_MPS = 0.2  # ... and moving faster than this, it is a trajectory followed
TARGETS_KEPT = 1024  # target points whose ENU position is remembered (Targets._point_enu)
BAD_INTENT = ("a POSITION_TARGET_GLOBAL_INT or NAV_CONTROLLER_OUTPUT target that is "
              f"impossible or over {intent.MAX_RANGE_M:.0f} m from the drone (ignored)")


def _hovering_at(track) -> tuple[float, float] | None:
    """Where the drone hovers (its estimated position, east and north m: averaged over
    the hover; intent.HOVER_MPS), None if it moves or its velocity is not known yet."""
    v, here = track.vel_mps, track.pos_m
    if v is None or here is None or math.hypot(v[0], v[1]) >= intent.HOVER_MPS:
        return None
    return here[0], here[1]


class Targets:
    """config(), origin(): the tracker's configuration and site origin (None while
    unknown); rejected: the tracker's counter of rejections, which bad_intent joins."""

    def __init__(self, config: Callable[[], Config], origin: Callable[[], Any],
                 rejected: Counter):
        self.config, self.origin, self.rejected = config, origin, rejected
        self.cache: dict[tuple, tuple[float, float, float]] = {}  # _point_enu's

    def add(self, track, obs, arrival_s: float) -> str | None:
        """Feed a ModeReport, MissionProgress, PositionTarget or NavTarget of the track's
        autopilot (daemon.tracking.observations); returns a rejection reason for an impossible
        target."""
        kind = type(obs)
        if kind is ModeReport:
            track.intent.on_heartbeat(obs.autopilot, obs.mav_type, obs.custom_mode)
        elif kind is TakeoffCommand:
            track.intent.on_takeoff(obs.alt_m, obs.frame)
            return None
        elif kind is PlanReport:
            read = obs.reason is None  # a failed read: no plan (its stops are not known)
            track.intent.on_plan(obs.items if read else (), obs.params if read else ())
            self.place_plan(track)
        elif kind is MissionProgress:
            track.intent.on_mission_current(obs.seq, obs.total)
        elif track.raw_pos_m is None or self.origin() is None:
            return None  # no position yet to put a target beside
        if kind is LocalPosition:
            self.tie_local_frame(track, obs)
            return None
        if kind is LocalTarget:
            return self._local_target(track, obs, arrival_s)
        if track.intent.plan_items and not track.intent.plan_points:
            self.place_plan(track)
        if kind is NavTarget:
            if obs.distance_m > intent.MAX_RANGE_M:
                return self._bad_intent(track)
            if obs.distance_m <= 0:
                # ArduCopter's wp_dist is 0 where no waypoint is flown (GUIDED following a
                # stream of velocity or position+velocity setpoints): no target, not a stop
                # where the drone is.
                track.intent.on_nav_controller(None, arrival_s)
                return None
            track.intent.on_nav_controller(
                intent.target_from_bearing(track.raw_pos_m, obs.bearing_deg, obs.distance_m),
                arrival_s)
        elif kind is PositionTarget:
            if track.intent.offboard:
                return None  # not sent in Offboard; one that were would be the navigator's old
            target = (self._target_enu(track, obs.lat_deg, obs.lon_deg, obs.alt_m, obs.frame)
                      if intent.plausible_target(obs) else None)
            if target is None:
                return self._bad_intent(track)
            # PX4's global target is its navigator's waypoint, sent with the velocity
            # setpoint of the moment (type_mask 0): no stream to follow.
            moving = obs.moving and track.intent.profile.target_streams
            track.intent.on_target(target, arrival_s, moving, obs.vel_mps if moving else None,
                                   _hovering_at(track))
        return None

    def tie_local_frame(self, track, local: LocalPosition):
        """Where the autopilot's local frame's origin is in ENU: the plot of the same
        time_boot less the local position (NED to ENU); PX4 sends both from one estimate,
        the local position mostly first (then the plot that follows ties them)."""
        track.last_local = local
        if track.last_boot_s is None or abs(local.time_boot_s - track.last_boot_s) > 5e-4:
            return
        e, n, u = track.raw_pos_m
        origin = (e - local.east_m, n - local.north_m, u + local.down_m)
        if all(math.isfinite(x) for x in origin):
            track.local_origin_m = origin

    def _local_target(self, track, obs: LocalTarget, arrival_s: float) -> str | None:
        """A PX4's Offboard target, placed by its local frame (none placed yet: not used).
        Only in Offboard: elsewhere PX4 reports the same target globally too."""
        if not track.intent.offboard or track.local_origin_m is None:
            return None
        o, here = track.local_origin_m, track.raw_pos_m
        target = (o[0] + obs.east_m, o[1] + obs.north_m, o[2] - obs.down_m)
        if not all(math.isfinite(x) for x in target) or math.dist(target, here) > \
                intent.MAX_RANGE_M:
            return self._bad_intent(track)
        # PX4 sends its controller's velocity setpoint with any target (as with its global
        # one, above): a trajectory followed is a target that moves itself, a fixed
        # setpoint a place to stop.
        t = arrival_s if obs.time_boot_s is None else obs.time_boot_s
        last, track.last_local_target = track.last_local_target, (t, target)
        moving = obs.moving and last is not None and 0 < t - last[0] <= LOCAL_TARGET_GAP_S \
            and math.dist(target, last[1]) > MOVING_TARGET_MPS * (t - last[0])
        track.intent.on_target(target, arrival_s, moving, obs.vel_mps if moving else None)
        return None

    def place_plan(self, track):
        """The read mission's navigation items in ENU (intent.plan_points), once there is
        an origin and a position to put them beside; items with no place (lat = lon = 0:
        "here", as a take-off), or too far, are None."""
        items = track.intent.plan_items
        if not items or track.raw_pos_m is None or self.origin() is None:
            return
        points = []
        for seq, command, frame, *_, lat, lon, z in items:
            if seq == 0 or command not in intent.NAV_COMMANDS:
                continue  # ArduPilot's home, and the DO_/CONDITION_ commands
            placed = None if lat == 0 and lon == 0 else self._target_enu(track, lat, lon, z,
                                                                          frame)
            points.append((seq, placed))
        track.intent.plan_points = tuple(points)

    def _target_enu(self, track, lat, lon, alt, frame):
        """A position target in ENU (z None if its altitude frame cannot be placed), or
        None if farther than intent.MAX_RANGE_M from the drone."""
        home = track.home_msl_m
        if frame in intent.FRAMES_MSL:
            msl, rel = alt, None if home is None else alt - home
        elif frame in intent.FRAMES_RELATIVE and home is not None:
            msl, rel = home + alt, alt
        else:
            msl = rel = None
        source = self.config().site.altitude_source
        usable = (msl if source == "msl" else rel) is not None
        here = track.raw_pos_m
        e, n, u = self._point_enu(lat, lon, msl or 0.0, rel or 0.0, source)
        target = (e, n, u if usable else None)
        if math.dist((e, n), here[:2]) > intent.MAX_RANGE_M or (
                usable and abs(u - here[2]) > intent.MAX_RANGE_M):
            return None
        return target

    def _point_enu(self, lat, lon, msl_m: float, rel_m: float, source: str):
        """plot_to_enu of a target's point about the site origin, remembered: an autopilot
        repeats its target several times a second (bounded: forgotten past TARGETS_KEPT)."""
        origin = self.origin()
        key = (lat, lon, msl_m, rel_m, source, origin)
        enu = self.cache.get(key)
        if enu is None:
            if len(self.cache) >= TARGETS_KEPT:
                self.cache.clear()
            assert origin is not None  # targets are placed once it is known
            point = Plot(0.0, lat, lon, msl_m, rel_m, (0.0, 0.0, 0.0), None, 0, 0)
            enu = self.cache[key] = plot_to_enu(point, origin, source)
        return enu

    def _bad_intent(self, track) -> str:
        self.rejected["bad_intent"] += 1
        n = track.rejected_by["bad_intent"] = track.rejected_by.get("bad_intent", 0) + 1
        if math.log10(n).is_integer():
            log.warning("%s: intent ignored (bad_intent: %s); %d so far", track.name,
                        BAD_INTENT, n)
        return "bad_intent"

