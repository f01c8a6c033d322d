"""Independent references for daemon.em, used only by the tests.

`exact_interval` solves the same geometry with the textbook quadratic formula
in extended precision (np.longdouble), a different algorithm from the model's.
`brute_force` samples the segment densely and tests each point for inclusion.
"""

import numpy as np

from daemon.em import Cylinder, Ellipsoid

LD = np.longdouble


def _ball(px, py, pz, vx, vy, vz, r, closed):
    a = vx * vx + vy * vy + vz * vz
    b = 2 * (px * vx + py * vy + pz * vz)
    c = px * px + py * py + pz * pz - r * r
    with np.errstate(divide="ignore", invalid="ignore"):
        d = b * b - 4 * a * c
        sq = np.sqrt(np.maximum(d, 0))
        lo = (-b - sq) / (2 * a)
        hi = (-b + sq) / (2 * a)
    moving = a > 0
    inside = (c <= 0) if closed else (c < 0)
    hit = np.where(moving, (d >= 0) if closed else (d > 0), inside)
    lo = np.where(moving, lo, -np.inf)
    hi = np.where(moving, hi, np.inf)
    return lo, hi, hit, d


def exact_interval(s, v, volume, lookahead_s):
    """(conflict, t_in, t_out, discriminant scale) for (N, 3) inputs, in longdouble."""
    s = np.asarray(s, LD)
    v = np.asarray(v, LD)
    if isinstance(volume, Ellipsoid):
        k = LD(volume.horizontal_m) / LD(volume.vertical_m)
        lo, hi, hit, d = _ball(s[:, 0], s[:, 1], s[:, 2] * k, v[:, 0], v[:, 1], v[:, 2] * k,
                               LD(volume.horizontal_m), True)
        closed = True
    else:
        zero = np.zeros(len(s), LD)
        lo, hi, hit, d = _ball(s[:, 0], s[:, 1], zero, v[:, 0], v[:, 1], zero,
                               LD(volume.radius_m), False)
        h = LD(volume.half_height_m)
        with np.errstate(divide="ignore", invalid="ignore"):
            ta = (-h - s[:, 2]) / v[:, 2]
            tb = (h - s[:, 2]) / v[:, 2]
        level = v[:, 2] == 0
        lo = np.maximum(lo, np.where(level, -np.inf, np.minimum(ta, tb)))
        hi = np.minimum(hi, np.where(level, np.inf, np.maximum(ta, tb)))
        hit = hit & np.where(level, np.abs(s[:, 2]) < h, True) & (lo < hi)
        closed = False
    p = LD(lookahead_s)
    if closed:
        conflict = hit & (lo <= p) & (hi >= 0)
    else:
        conflict = hit & (lo < p) & (hi > 0)
    t_in = np.where(conflict, np.maximum(lo, 0), np.nan)
    t_out = np.where(conflict, np.minimum(hi, p), np.nan)
    return conflict, t_in.astype(float), t_out.astype(float), d


def brute_force(s, v, volume, lookahead_s, samples=4001, inflate=None):
    """Sampled times in [0, lookahead_s] and whether each point lies in the volume.

    inflate(t) -> volume at time t, for growing margins.
    Points within a relative 1e-9 of the boundary count as outside: ties at the
    exact boundary are rounding, not geometry.
    """
    t = np.linspace(0.0, lookahead_s, samples)
    shrink = 1 - 1e-9
    pts = np.asarray(s, float)[None, :] + t[:, None] * np.asarray(v, float)[None, :]
    if inflate is None:
        return t, _shrunk(volume, shrink).contains(pts)
    return t, np.array([_shrunk(inflate(ti), shrink).contains(p) for ti, p in zip(t, pts)])


def _shrunk(volume, factor):
    if isinstance(volume, Ellipsoid):
        return Ellipsoid(volume.horizontal_m * factor, volume.vertical_m * factor)
    return Cylinder(volume.radius_m * factor, volume.half_height_m * factor)


__all__ = ["Cylinder", "Ellipsoid", "brute_force", "exact_interval"]
