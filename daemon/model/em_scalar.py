"""The EM model's exact test for a few pairs, on plain Python floats.

A scan of a few drones predicts one to a few pairs, twice; numpy's overhead per
call (tens of microseconds) is then most of the scan. This is the same
arithmetic as daemon.model.em's vectorised functions, operation for operation, on
floats (IEEE-754 doubles, the same correctly rounded +, -, *, /, sqrt), so the
results are the same numbers (a zero may differ in sign: numpy's own SIMD and
plain loops disagree on which of -0.0 and 0.0 a tie gives; they compare equal):
daemon.model.em.predict uses it up to
SCALAR_PAIRS_UP_TO pairs, and tests/test_em_scalar.py checks it against the
vectorised path. Frame ENU, metres, seconds.

numpy's min/max rules are kept exactly, ties and NaN included, with the helpers
below (np.minimum/np.maximum propagate NaN and give the second argument on a
tie; np.fmin/np.fmax ignore NaN and give the first).
"""

from __future__ import annotations

import math

NAN, INF = math.nan, math.inf


def _maximum(x, y):  # np.maximum
    return x if (x > y or x != x) else y


def _minimum(x, y):  # np.minimum
    return x if (x < y or x != x) else y


def _fmax(x, y):  # np.fmax
    return x if (x >= y or y != y) else y


def _fmin(x, y):  # np.fmin
    return x if (x <= y or y != y) else y


def _line_ball(sq_dist0, half_b, quad_a, cross_sq, radius):
    """em._line_ball_interval for one moving line (quad_a > 0): (lo, hi, disc, c)."""
    disc = quad_a * radius * radius - cross_sq
    root = math.sqrt(_maximum(disc, 0.0))
    dist0 = math.sqrt(sq_dist0)
    c = (dist0 - radius) * (dist0 + radius)
    q = -(half_b + math.copysign(root, half_b))
    t1 = q / quad_a
    t2 = t1 if q == 0.0 else c / q
    return _minimum(t1, t2), _maximum(t1, t2), disc, c


def _starting_inside(lo, hi, hit, inside):
    """em._starting_inside for one line."""
    if inside and not hit:
        return _fmin(lo, 0.0), _fmax(hi, 0.0), True
    return lo, hi, hit


def ellipsoid_interval(s, v, a, c):
    """em._ellipsoid_interval for one pair: s, v are (x, y, z) floats; (lo, hi, hit)."""
    k = a / c
    sx, sy, sz = s[0], s[1], s[2] * k
    vx, vy, vz = v[0], v[1], v[2] * k
    quad_a = vx * vx + vy * vy + vz * vz
    sq0 = sx * sx + sy * sy + sz * sz
    if quad_a == 0.0:  # no relative motion: in conflict forever or never
        inside = sq0 <= a * a
        return (-INF, INF, True) if inside else (NAN, NAN, False)
    half_b = sx * vx + sy * vy + sz * vz
    cx = sy * vz - sz * vy
    cy = sz * vx - sx * vz
    cz = sx * vy - sy * vx
    lo, hi, disc, c0 = _line_ball(sq0, half_b, quad_a, cx * cx + cy * cy + cz * cz, a)
    return _starting_inside(lo, hi, disc >= 0.0, c0 <= 0.0)


def cylinder_interval(s, v, radius, half_height):
    """em._cylinder_interval for one pair; (lo, hi, hit) of the open interval."""
    sx, sy, sz = s
    vx, vy, vz = v
    quad_a = vx * vx + vy * vy
    sq0 = sx * sx + sy * sy
    if quad_a == 0.0:  # no horizontal motion: inside horizontally forever or never
        hit = sq0 < radius * radius
        lo_h, hi_h = -INF, INF
    else:
        half_b = sx * vx + sy * vy
        cross = sx * vy - sy * vx
        lo_h, hi_h, disc, c0 = _line_ball(sq0, half_b, quad_a, cross * cross, radius)
        lo_h, hi_h, hit = _starting_inside(lo_h, hi_h, disc > 0.0, c0 < 0.0)
    if vz == 0.0:  # level: inside vertically forever or never
        hit = hit and abs(sz) < half_height
        lo_v, hi_v = -INF, INF
    else:
        t_a = (-half_height - sz) / vz
        t_b = (half_height - sz) / vz
        lo_v, hi_v = _minimum(t_a, t_b), _maximum(t_a, t_b)
    lo = _maximum(lo_h, lo_v)
    hi = _minimum(hi_h, hi_v)
    return lo, hi, hit and lo < hi


def clip_to_window(lo, hi, hit, end, closed):
    """em._clip_to_window for one pair and the window [0, end]: (conflict, t_in, t_out)."""
    if closed:
        conflict = hit and lo <= end and hi >= 0.0
    else:
        conflict = hit and lo < end and hi > 0.0
    if not conflict:
        return False, NAN, NAN
    return True, _maximum(lo, 0.0), _minimum(hi, end)


def cpa(s, v, lookahead_s):
    """em._cpa for one pair: (t_cpa, horizontal, vertical) within [0, lookahead_s]."""
    sv = s[0] * v[0] + s[1] * v[1] + s[2] * v[2]
    vv = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
    if vv != 0.0:
        t = -sv / vv
    else:  # no relative motion (0/0: closest now), or a speed whose square underflows
        t = math.copysign(INF, -sv) if sv != 0.0 else NAN
    t = _fmin(_fmax(t, 0.0), lookahead_s)
    x = s[0] + t * v[0]
    y = s[1] + t * v[1]
    z = s[2] + t * v[2]
    return t, math.sqrt(x * x + y * y), abs(z)
