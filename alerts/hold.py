"""What holds a warning up once it is raised, apart from the prediction that raised it (as
DAIDALUS keeps its hysteresis apart from its detection): the pair's relative state now
and its predicted closest approach.

Issue 18: a warning that drops while the drones still converge is worse than a late one.
So a warning up holds while the drones close on each other now (`converging`), or while
their predicted closest approach, still ahead, is near and that much closer on average
(`near_ahead`: drones on curves whose distance pauses, then shrinks). Separation is
measured as the conflict volume measures it: heights scaled by up_scale (its horizontal
size over its vertical). Relative position and velocity are the second drone's less the
first's, ENU (m, m/s).
"""

from __future__ import annotations

import math

CLOSING_MPS = 0.5  # a warning up holds while its drones close at this rate or more
# ... or while their predicted closest approach, still ahead, is within this many of the
# volume's horizontal size and that closing rate away on average (drones closing slowly
# now on a curve, whose distance pauses, then shrinks).
NEAR_SIZES = 2.0
NOW_S = 0.1  # a closest approach sooner than this is now, not ahead
NEAR_CLOSER_M = 1.0  # ... and at least this much closer than now: not GPS noise


def converging(rel_m, rel_vel_mps, up_scale: float) -> bool:
    """Whether the two drones close on each other now at CLOSING_MPS or more, heights
    scaled by up_scale, so that drones drawing apart in height while closing slowly
    across do not count; CLOSING_MPS is well above what GPS noise makes of two
    hovering."""
    rel, dv = list(rel_m), list(rel_vel_mps)
    rel[2], dv[2] = rel[2] * up_scale, dv[2] * up_scale
    closing = -sum(r * d for r, d in zip(rel, dv))
    return closing >= CLOSING_MPS * math.sqrt(sum(r * r for r in rel))


def near_ahead(rel_m, t_cpa_s: float, cpa_horizontal_m: float, cpa_vertical_m: float,
               size_h_m: float, up_scale: float) -> bool:
    """Whether the predicted closest approach is still ahead (more than NOW_S from now),
    within NEAR_SIZES of the volume's horizontal size size_h_m, and closer than the
    drones are now by CLOSING_MPS times the time to it (NEAR_CLOSER_M at least): drones
    that will close at CLOSING_MPS on average, if not now (on a curve); not two hovering
    whose GPS noise makes a closest approach."""
    if not t_cpa_s > NOW_S:
        return False
    now_m = math.hypot(rel_m[0], rel_m[1], rel_m[2] * up_scale)
    cpa_m = math.hypot(cpa_horizontal_m, cpa_vertical_m * up_scale)
    return cpa_m <= NEAR_SIZES * size_h_m and now_m - cpa_m >= max(
        CLOSING_MPS * t_cpa_s, NEAR_CLOSER_M)


def holds_warning(rel_m, rel_vel_mps, t_cpa_s: float, cpa_horizontal_m: float,
                  cpa_vertical_m: float, size_h_m: float, up_scale: float) -> bool:
    """Whether a warning up stays up whatever the prediction says now: `converging` or
    `near_ahead` (the warning look-ahead's closest approach)."""
    return (converging(rel_m, rel_vel_mps, up_scale)
            or near_ahead(rel_m, t_cpa_s, cpa_horizontal_m, cpa_vertical_m, size_h_m, up_scale))
