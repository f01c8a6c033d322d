"""Tracks: one per drone, from GLOBAL_POSITION_INT plots to a state at any instant.

Times: `arrival_s` is the host's clock when a plot arrived (wall time live, tlog
time in replay); `time_boot_s` is the drone's own clock. A plot is placed on the
host's time line as time_boot_s + offset, where offset is the smallest
arrival - time_boot seen (the least-delayed plot), allowed to creep up by
DRIFT_ALLOWANCE so that a slowly drifting autopilot clock is followed. Scan
instants then propagate each track from its own plot to one common time.

Every plot is either accepted or rejected with one reason, counted. Without a configured
site origin, plots are held back until one is known (daemon.tracking.origin), then taken
in the order they came, as if the origin had been known all along.
"""

from __future__ import annotations

import logging
import math
from collections import Counter, deque
from dataclasses import dataclass

from daemon.autopilots import GENERIC, Mode, Profile
from daemon.model.motions import uses_intent, uses_motion
from daemon.settings.schema import Config
from daemon.tracking import intent, plot_checks, takeoff
from daemon.tracking.geodesy import SiteOrigin, plot_to_enu
from daemon.tracking.motion import Motion, make_motion_filter
from daemon.tracking.observations import (
    GpsAccuracy,
    LocalPosition,
    OriginReport,
    Plot,
)
from daemon.tracking.origin import GpsFix, OriginFinder
from daemon.tracking.targets import BAD_INTENT, Targets
from daemon.tracking.velocity import make_estimator

log = logging.getLogger("uav_stca.tracker")

DRIFT_ALLOWANCE = 1e-3  # s of clock offset creep allowed per s (1000 ppm)

REJECT_REASONS = {
    "no_fix": "within 1 km of lat = lon = 0: the autopilot has no position yet",
    "no_origin": "held while no site origin was known, and more came than are held "
                 "(600 per drone): the oldest is dropped",
    "out_of_range": "a coordinate, altitude, speed or distance from the site that is impossible",
    "duplicate": "same time_boot_ms as the previous plot",
    "out_of_order": "time_boot_ms older than the previous plot (reordered or delayed)",
    "reboot": "time_boot_ms went back by more than reboot_backstep_s: the track is reset",
    "jump": "implies a speed above max_speed_mps since the previous plot",
    "frozen_clock": "same time_boot_ms as the previous plot, but moved: the autopilot's "
                    "clock does not advance (after 5 over 1 s, plots are timed by arrival)",
    "time_jump": "time_boot_ms ran ahead of the time that passed here by more than 5 s "
                 "(an autopilot's clock never jumps forward)",
    "bad_intent": BAD_INTENT,
}
FROZEN_CLOCK_PLOTS = 5  # moved plots with one time_boot_ms before timing by arrival
FROZEN_CLOCK_S = 1.0  # ... over at least this long
PENDING_PLOTS = 600  # plots held per drone while no site origin is known (a minute at 10 Hz)
DATUM_STEP_M = 5.0  # a home altitude stepping this far: the autopilot moved its datum

STATUS_WAITING, STATUS_OK, STATUS_LOST = "waiting", "ok", "lost"


@dataclass(frozen=True)
class TrackState:
    """One drone at one instant, propagated to it. ENU m, m/s; sigmas 1-sigma.

    status: "waiting" (no plot yet), "ok", or "lost" (stale).
    age_s: time since the plot it is propagated from.
    """

    name: str
    status: str
    pos_m: tuple[float, float, float] | None
    vel_mps: tuple[float, float, float] | None
    heading_deg: float | None
    age_s: float | None
    pos_sigma_h_m: float
    pos_sigma_v_m: float
    vel_sigma_mps: float
    plots: int
    rejected: int
    height_above_home_m: float | None = None  # relative_alt of the last plot
    motion: Motion | None = None  # acceleration and manoeuvre (daemon.tracking.motion), when asked
    claim: intent.Claim | None = None  # where its autopilot says it goes, when asked
    mode: Mode | None = None  # its flight mode (daemon.autopilots), where its modes are read
    floor_m: float | None = None  # in LAND: the ENU height of the ground it lands on (home's)
    takeoff_m: float | None = None  # taking off: the ENU height its climb stops at
    landing: bool = False  # landing where it is, by its autopilot's rule (its LAND mode)
    profile: Profile = GENERIC  # its autopilot's (daemon.autopilots), by HEARTBEAT
    params: tuple[tuple[str, float], ...] = ()  # (name, value) read with its mission
    home_up_m: float | None = None  # the ENU height of its home: its ground station's zero


class _Track:
    def __init__(self, name: str, config: Config):
        self.name = name
        self.config = config
        self.status = STATUS_WAITING
        self.accuracy: GpsAccuracy | None = None
        self.plots = 0
        self.rejected = 0
        self.rejected_by: dict[str, int] = {}
        self.restored = False  # lost, then a plot came: report at the next scan
        self.frozen_plots = 0  # successive plots with the same time_boot_ms but moved
        self.frozen_since_s: float | None = None  # arrival of the first of them
        self.clock_frozen = False  # time_boot_ms never advances: time plots by arrival
        self.pending: deque = deque()  # (plot, arrival, accuracy) held for the site origin
        self.grounded = False  # its last plot: on the ground (ground_height_m, slow)
        self.taking_off = False  # left the ground since, and not yet at its take-off height
        self.reset()

    def reset(self):
        """Forget everything: a new track starts with the next plot."""
        self.restart_clock()
        self.last_arrival_s = -math.inf  # arrival of the last plot taken (none yet)
        self.pos_m = self.vel_mps = self.raw_pos_m = None
        self.heading_deg = None
        self.height_above_home_m = None
        self.home_msl_m: float | None = None
        self.intent = intent.IntentState()

    def restart_clock(self):
        """The autopilot's clock restarted (a reboot): forget its time base and
        the estimator's history, keep the last position until the next plot."""
        self.estimator = make_estimator(self.config.tracker.velocity,
                                        self.config.tracker.accel_sigma_mps2)
        self.motion_filter = (make_motion_filter(self.config.tracker.motion_estimator)
                              if uses_motion(self.config.model.motion) else None)
        self.last_boot_s: float | None = None
        self.local_origin_m: tuple[float, float, float] | None = None  # the autopilot's, ENU
        self.last_local: LocalPosition | None = None  # to tie to the plot of its time
        self.last_local_target: tuple[float, tuple] | None = None  # (time_boot s, ENU m)
        self.offset_s: float | None = None

    def motion(self) -> Motion | None:
        """The acceleration and manoeuvre estimate as of the last plot (None when the
        motion model reads none, or before the first plot)."""
        return None if self.motion_filter is None else self.motion_filter.current()

    def sigmas(self) -> tuple[float, float, float]:
        """(horizontal m, vertical m, speed m/s): the GPS's own, else from its
        dilution x the configured range error, else the configured sigmas."""
        tc = self.config.tracker
        acc = self.accuracy
        h, v, s = tc.position_sigma_h_m, tc.position_sigma_v_m, tc.velocity_sigma_mps
        if acc is not None:
            h = acc.horizontal_m or (acc.hdop * tc.range_error_m if acc.hdop else h)
            v = acc.vertical_m or (acc.vdop * tc.range_error_m if acc.vdop else v)
            s = acc.speed_mps or s
        return h, v, s


class Tracker:
    """Tracks for a fixed list of drone names. Not thread-safe: one owner."""

    def __init__(self, names: list[str], config: Config, to_enu=plot_to_enu):
        """to_enu(plot, origin, altitude_source): plot_to_enu, or a faster equal (replay
        converts all its plots at once: daemon.tracking.geodesy.BatchEnu)."""
        self.config = config
        self.to_enu = to_enu
        self.tracks = {name: _Track(name, config) for name in names}
        site = config.site
        self.origin: SiteOrigin | None = None
        lat, lon, alt = site.origin_lat_deg, site.origin_lon_deg, site.origin_alt_m
        if lat is not None and lon is not None and alt is not None:
            self.origin = SiteOrigin(lat, lon, alt, "[site] origin")
        tc = config.tracker
        self.finder = OriginFinder(tc.max_speed_mps, tc.jump_tolerance_m)
        self.rejected: Counter[str] = Counter()
        self.accepted = 0
        self.targets = Targets(lambda: self.config, lambda: self.origin, self.rejected)

    def reconfigure(self, config: Config):
        """A new configuration's limits, for every track kept."""
        self.config = config
        for track in self.tracks.values():
            track.config = config

    # --- input ---------------------------------------------------------------

    def add_accuracy(self, name: str, accuracy: GpsAccuracy):
        self.tracks[name].accuracy = accuracy
        if self.origin is None and accuracy.fix_type is not None:
            self.finder.gps(name, GpsFix(accuracy.fix_type, accuracy.alt_msl_m))

    def add_origin_report(self, name: str, report: OriginReport):
        """The autopilot's own EKF origin or home: the site origin, if none is known yet."""
        if self.origin is None:
            origin = self.finder.reported(name, report.what, report.lat_deg, report.lon_deg,
                                          report.alt_msl_m)
            if origin is not None:
                self._set_origin(origin)

    def add_plot(self, name: str, plot: Plot, arrival_s: float) -> str | None:
        """Accept the plot into the drone's track, or return why it was rejected. Without a
        site origin yet it is held (None), and taken or rejected once the origin is known."""
        track = self.tracks[name]
        if self.origin is not None:
            return self._add(track, plot, arrival_s)
        reason, detail = plot_checks.plausible(plot, self.config.tracker)
        if reason is not None:
            return self._reject(track, reason, detail)
        if len(track.pending) >= PENDING_PLOTS:
            track.pending.popleft()
            self._reject(track, "no_origin", f"{PENDING_PLOTS} plots held already")
        track.pending.append((plot, arrival_s, track.accuracy))
        origin = self.finder.plot(name, plot, arrival_s)
        if origin is not None:
            self._set_origin(origin)
        return None

    def _set_origin(self, origin: SiteOrigin):
        """The site origin is known: take every plot held for it, in the order they came."""
        self.origin = origin
        log.log(logging.WARNING if self.finder.unbacked else logging.INFO,
                "site origin from %s: %.7f, %.7f, %.2f m MSL", origin.source, origin.lat_deg,
                origin.lon_deg, origin.alt_msl_m)
        held = sorted(((arrival, k, track, plot, accuracy)
                       for k, track in enumerate(self.tracks.values())
                       for plot, arrival, accuracy in track.pending), key=lambda x: x[:2])
        latest = {track.name: track.accuracy for track in self.tracks.values()}
        for track in self.tracks.values():
            track.pending = deque()
        for arrival, _, track, plot, accuracy in held:
            track.accuracy = accuracy
            self._add(track, plot, arrival)
        for track in self.tracks.values():
            track.accuracy = latest[track.name]

    def _add(self, track: _Track, plot: Plot, arrival_s: float) -> str | None:
        if track.clock_frozen:
            plot = plot._replace(time_boot_s=arrival_s)
        assert self.origin is not None  # plots wait for it (pending)
        origin, source = self.origin, self.config.site.altitude_source
        reason, pos, detail = plot_checks.check(
            track, plot, arrival_s, lambda p: self.to_enu(p, origin, source), origin.source,
            track.status == STATUS_LOST or track.last_boot_s is None, self.config.tracker)
        if reason == "frozen_clock":
            self._note_frozen_clock(track, plot, arrival_s)
        if reason == "jump" and self._datum_moved(track, plot, pos):
            reason = None
        if reason is None:
            track.frozen_plots, track.frozen_since_s = 0, None
            self._accept(track, plot, arrival_s, pos)
            self.accepted += 1
            track.plots += 1
            return None
        if reason == "reboot":
            track.restart_clock()
        return self._reject(track, reason, detail)

    def _reject(self, track: _Track, reason: str, detail: str) -> str:
        """Count the rejection; the 1st, 10th, 100th ... of each kind is logged, naming the
        check and the value that failed it."""
        self.rejected[reason] += 1
        track.rejected += 1
        n = track.rejected_by[reason] = track.rejected_by.get(reason, 0) + 1
        if math.log10(n).is_integer():
            # No fix is normal for the first seconds after boot: not a warning.
            level = logging.INFO if reason in ("no_fix", "no_origin") else logging.WARNING
            log.log(level, "%s: plot rejected (%s: %s); %d so far", track.name, reason,
                    detail, n)
        return reason

    def _datum_moved(self, track: _Track, plot: Plot, pos) -> bool:
        """A jump that is the autopilot moving its altitude datum (its EKF origin set:
        heights about 0 m MSL, then the site's): its home altitude stepped and the plot is
        within reach across. The track starts again from this plot instead of rejecting
        every plot until the old position is out of reach."""
        if track.home_msl_m is None or track.raw_pos_m is None or pos is None:
            return False
        step = (plot.alt_msl_m - plot.alt_rel_m) - track.home_msl_m
        if abs(step) < DATUM_STEP_M:
            return False
        if math.dist(pos[:2], track.raw_pos_m[:2]) > self.config.tracker.jump_tolerance_m + \
                DATUM_STEP_M:
            return False  # it moved across too: a jump, not a datum
        log.warning("%s: its home altitude moved by %+.1f m (the autopilot set its altitude "
                    "datum); its track starts again", track.name, step)
        track.restart_clock()
        track.raw_pos_m = None
        return True

    def _note_frozen_clock(self, track: _Track, plot: Plot, arrival_s: float):
        """A plot with the last plot's time_boot_ms that moved. Some MAVLink vehicles
        (MAVSDK's telemetry_server among them) send time_boot_ms = 0 always; after
        FROZEN_CLOCK_PLOTS such plots in a row the track is timed by arrival instead,
        and says so."""
        track.frozen_plots += 1
        if track.frozen_since_s is None:
            track.frozen_since_s = arrival_s
        # Only a clock frozen for a while with no good plot in between: a burst of
        # forged frames between two genuine plots must not change the timing.
        if (track.frozen_plots >= FROZEN_CLOCK_PLOTS
                and arrival_s - track.frozen_since_s >= FROZEN_CLOCK_S):
            track.clock_frozen = True
            track.restart_clock()
            log.warning("%s: time_boot_ms does not advance (%.3f s); timing its plots by "
                        "arrival", track.name, plot.time_boot_s)

    def _accept(self, track: _Track, plot: Plot, arrival_s: float, pos):
        """Take the plot; pos: its ENU position about the site origin, from _check."""
        if track.status == STATUS_LOST:
            track.reset()
            track.restored = True
        h, v, s = track.sigmas()
        est = track.estimator.update(plot.time_boot_s, pos, plot.vel_enu_mps,
                                     pos_sigma_m=(h, h, v), vel_sigma_mps=s)
        if track.motion_filter is not None:
            track.motion_filter.add(plot.time_boot_s, plot.vel_enu_mps, s)
        latency = arrival_s - plot.time_boot_s
        if track.offset_s is None:
            track.offset_s = latency
        else:
            creep = DRIFT_ALLOWANCE * max(arrival_s - track.last_arrival_s, 0.0)
            track.offset_s = min(track.offset_s + creep, latency)
        track.raw_pos_m = pos
        track.pos_m, track.vel_mps = est.pos_m, est.vel_mps
        track.heading_deg = plot.heading_deg
        track.height_above_home_m = plot.alt_rel_m
        track.home_msl_m = plot.alt_msl_m - plot.alt_rel_m
        takeoff.update(track, plot, self.config)
        track.last_boot_s = plot.time_boot_s
        track.last_arrival_s = arrival_s
        track.status = STATUS_OK
        if track.last_local is not None:  # PX4 sends its local position first, mostly
            self.targets.tie_local_frame(track, track.last_local)

    # --- intent (daemon.tracking.intent) --------------------------------------------------

    def add_intent(self, name: str, obs, arrival_s: float) -> str | None:
        """Feed a ModeReport, MissionProgress, PositionTarget or NavTarget of the drone's
        autopilot (daemon.tracking.observations); returns a rejection reason for an impossible
        target (daemon.tracking.targets)."""
        return self.targets.add(self.tracks[name], obs, arrival_s)

    # --- output --------------------------------------------------------------

    def update_status(self, now_s: float) -> list[tuple[str, str]]:
        """Mark stale tracks lost; returns ("track_lost" | "track_restored", name)."""
        events = []
        for track in self.tracks.values():
            if track.restored:
                track.restored = False
                events.append(("track_restored", track.name))
                log.warning("%s: track restored", track.name)
            if (track.status == STATUS_OK
                    and now_s - track.last_arrival_s > self.config.tracker.stale_after_s):
                track.status = STATUS_LOST
                events.append(("track_lost", track.name))
                log.warning("%s: track lost, no plot for %.1f s", track.name,
                            now_s - track.last_arrival_s)
        return events

    def states(self, now_s: float) -> list[TrackState]:
        """Every track propagated to now_s (constant velocity), in name order given."""
        out = []
        tc = self.config.tracker
        claims = uses_intent(self.config.model.motion)
        for track in self.tracks.values():
            h, v, s = track.sigmas()
            if track.pos_m is None:
                out.append(TrackState(track.name, track.status, None, None, None, None,
                                      h, v, s, track.plots, track.rejected))
                continue
            # After a reboot the plot's time is its arrival until the next plot.
            plot_time = (track.last_arrival_s if track.last_boot_s is None
                         else track.last_boot_s + (track.offset_s or 0.0))
            dt = max(now_s - plot_time, 0.0)
            (x, y, z), (ve, vn, vu) = track.pos_m, track.vel_mps
            pos = (x + ve * dt, y + vn * dt, z + vu * dt)
            # A stale plot grows less certain: velocity error and unseen acceleration.
            growth = s * dt + 0.5 * tc.accel_sigma_mps2 * dt * dt
            out.append(TrackState(track.name, track.status, pos, track.vel_mps,
                                  track.heading_deg, dt, h + growth, v + growth, s,
                                  track.plots, track.rejected, track.height_above_home_m,
                                  track.motion(), track.intent.claim(now_s) if claims else None,
                                  track.intent.mode, _floor_m(track),
                                  takeoff.stops_at_m(track, self.config), _landing(track),
                                  track.intent.profile, track.intent.params,
                                  takeoff.home_up_m(track)))
        return out


def _landing(track) -> bool:
    """Landing where it is: in its autopilot's landing mode (ArduCopter's LAND, PX4's Land)."""
    return track.intent.profile.landing(track.intent.mode)


def _floor_m(track) -> float | None:
    """The ENU height of the ground a landing drone descends to: its home's (the last
    plot's height less its height above home); None if it is not landing."""
    return takeoff.home_up_m(track) if _landing(track) else None
