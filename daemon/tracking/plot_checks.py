"""A plot's checks before the tracker takes it (docs/design/hostile-input.md): a fix
nobody could use (no fix yet, impossible coordinates, heights or speed), too far from the
site, a duplicate, a frozen or jumping clock, a reboot, a reordered plot, a move faster
than a drone flies. Each answer is (reason, what failed, in words) for the log and the
counts (daemon.tracking.tracker.REJECT_REASONS).
"""

from __future__ import annotations

import math
from collections.abc import Callable

from daemon.settings.schema import TrackerConfig
from daemon.tracking.observations import Plot
from daemon.tracking.origin import near_null_island

TIME_JUMP_SLACK_S = 5.0  # a radio may hold plots back this long and then burst them
FROZEN_MOVE_M = 0.01  # the same time_boot_ms and moved less: the same frame again


def plausible(plot: Plot, tc: TrackerConfig) -> tuple[str | None, str]:
    """(no_fix or out_of_range, what failed) for a plot nobody could use, else None."""
    if (plot.raw_lat == 0 and plot.raw_lon == 0) or near_null_island(plot.lat_deg,
                                                                      plot.lon_deg):
        return "no_fix", f"lat {plot.lat_deg:.7f}, lon {plot.lon_deg:.7f}"
    ve, vn, vu = plot.vel_enu_mps
    speed = math.sqrt(ve * ve + vn * vn + vu * vu)
    if (abs(plot.lat_deg) <= 90 and abs(plot.lon_deg) <= 180
            and -500 <= plot.alt_msl_m <= 9000 and -1000 <= plot.alt_rel_m <= 9000
            and speed <= tc.max_speed_mps):
        return None, ""  # the common case: nothing to say
    if abs(plot.lat_deg) > 90:
        return "out_of_range", f"lat {plot.lat_deg:g} deg not in [-90, 90]"
    if abs(plot.lon_deg) > 180:
        return "out_of_range", f"lon {plot.lon_deg:g} deg not in [-180, 180]"
    if not -500 <= plot.alt_msl_m <= 9000:
        return "out_of_range", f"altitude {plot.alt_msl_m:g} m MSL not in [-500, 9000]"
    if not -1000 <= plot.alt_rel_m <= 9000:
        return "out_of_range", f"height above home {plot.alt_rel_m:g} m not in [-1000, 9000]"
    return "out_of_range", (f"reported speed {speed:.1f} m/s above [tracker] max_speed_mps "
                            f"{tc.max_speed_mps:g}")


def check(track, plot: Plot, arrival_s: float, pos_of: Callable[[Plot], tuple],
          origin_source: str, fresh: bool, tc: TrackerConfig
          ) -> tuple[str | None, tuple | None, str]:
    """(why the plot is rejected or None, its ENU position when it got that far, what
    failed the check). pos_of(plot): its ENU position (m) about the site origin, which
    came from origin_source; fresh: the track starts afresh (after a loss or a reboot)."""
    reason, detail = plausible(plot, tc)
    if reason is not None:
        return reason, None, detail
    pos = pos_of(plot)
    away = math.hypot(pos[0], pos[1])
    if away > tc.max_range_m:
        return "out_of_range", pos, (
            f"{_distance(away)} from the site origin ({origin_source or 'given'}), "
            f"beyond [tracker] max_range_m {_distance(tc.max_range_m)}")
    if track.raw_pos_m is None:
        return None, pos, ""  # the first plot: nothing to compare with
    if fresh:
        # A fresh start (after a loss or a reboot): the autopilot's clock cannot be
        # compared, but the drone cannot have gone further than it can fly since.
        reason, detail = jump(pos, track.raw_pos_m, arrival_s - track.last_arrival_s, tc)
        return reason, pos, detail
    back_s = track.last_boot_s - plot.time_boot_s
    if back_s == 0:  # the same frame again, or an autopilot clock that does not advance
        moved = math.dist(pos, track.raw_pos_m)
        return (("duplicate" if moved < FROZEN_MOVE_M else "frozen_clock"), pos,
                f"time_boot {plot.time_boot_s:.3f} s again, moved {moved:.2f} m")
    if back_s > tc.reboot_backstep_s:
        return "reboot", pos, (f"time_boot went back {back_s:.1f} s, more than [tracker] "
                               f"reboot_backstep_s {tc.reboot_backstep_s:g}")
    if back_s > 0:
        return "out_of_order", pos, f"time_boot {back_s:.3f} s older than the last plot's"
    dt = -back_s
    passed = arrival_s - track.last_arrival_s
    if dt > passed + TIME_JUMP_SLACK_S:
        return "time_jump", pos, (f"time_boot ran {dt:.1f} s ahead while {passed:.1f} s "
                                  "passed here")
    reason, detail = jump(pos, track.raw_pos_m, dt, tc)
    return reason, pos, detail


def jump(pos, last_pos, dt_s: float, tc: TrackerConfig) -> tuple[str | None, str]:
    """(jump, what failed) for a move faster than max_speed_mps allows, else None."""
    moved = math.dist(pos, last_pos)
    if moved > tc.max_speed_mps * max(dt_s, 0.0) + tc.jump_tolerance_m:
        return "jump", (f"moved {moved:.1f} m in {max(dt_s, 0.0):.2f} s, more than "
                        f"[tracker] max_speed_mps {tc.max_speed_mps:g} (+ "
                        f"jump_tolerance_m {tc.jump_tolerance_m:g}) allows")
    return None, ""


def _distance(m: float) -> str:
    """A distance for a message: metres below 10 km, else km."""
    return f"{m:.0f} m" if m < 10_000 else f"{m / 1000:.1f} km"
