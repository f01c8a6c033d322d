"""The EM model: exact conflict prediction for pairs of drones.

Novák, Novák Sedláčková, Pecho (2022): drone M moves relative to drone L with the
relative velocity R = V_M - V_L; a conflict is predicted when the segment
M -> M + p·R enters the pair's conflict space within the look-ahead p.

Everything here is a pure function over numpy arrays. Frame: local ENU
(x east, y north, z up), metres, seconds, metres per second. Inputs are the
position and velocity of M relative to L, shape (N, 3) for N pairs or (3,) for
one pair; outputs have shape (N,) (or () for one pair).

Instead of the paper's sampled test (section 4, kept as `predict_sampled`), the
conflict interval is solved in closed form: substituting s + t·v into the
volume's inequality gives a quadratic in t (a linear inequality for the
cylinder's height).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from daemon.model import em_scalar

__all__ = [
    "Cylinder",
    "Ellipsoid",
    "Margins",
    "Prediction",
    "candidate_pairs",
    "entries_graded",
    "predict",
    "grown",
    "predict_graded",
    "predict_pairs",
    "predict_pairs_few",
    "predict_pairs_graded",
    "predict_polyline",
    "predict_polyline_graded",
    "predict_sampled",
]

GROWTH_STEPS = 16
"""Pieces of the look-ahead over which a growing margin is bounded (see `Margins`)."""

SCALAR_PAIRS_UP_TO = 8
"""Up to this many pairs (and no growing margin), `predict` works on plain floats
(daemon.model.em_scalar, the same arithmetic): numpy's overhead per call would cost more
than the arithmetic of a few pairs."""


def _at(value, k: int) -> float:
    """Pair k's value of a size given as a scalar or per pair (broadcasting one)."""
    if isinstance(value, float):
        return value
    arr = np.asarray(value, dtype=float)
    return float(arr) if arr.ndim == 0 else float(arr[k if arr.shape[0] > 1 else 0])


def _positive(name: str, value) -> np.ndarray | float:
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr) & (arr > 0)):
        raise ValueError(f"{name} must be finite and > 0 (got {value!r})")
    return value if arr.ndim else float(arr)


def _non_negative(name: str, value) -> np.ndarray | float:
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr) & (arr >= 0)):
        raise ValueError(f"{name} must be finite and >= 0 (got {value!r})")
    return value if arr.ndim else float(arr)


class Volume(Protocol):
    """A conflict volume about a drone, the shape the other drone's relative position
    must not enter: `Ellipsoid` (the paper's eq. 9, closed) or `Cylinder` (eq. 1, open).
    Sizes are floats, or arrays with one per pair. Not a zone: zones are fixed in the
    site's frame (daemon.model.zones)."""

    closed: bool

    def inflated(self, horizontal_m, vertical_m) -> Volume:
        """The same shape grown by the given margins (m)."""
        ...

    def reach_m(self) -> float:
        """The largest distance from the centre to a point of the volume (m)."""
        ...

    def contains(self, rel_pos_m) -> np.ndarray:
        """True where the relative position (..., 3) lies in the volume."""
        ...

    def _interval(self, s, v):
        """The exact entry and exit of relative positions s moving at v (this module's)."""
        ...

    def _interval_scalar(self, k: int):
        """em_scalar's interval function and pair k's sizes (this module's)."""
        ...


@dataclass(frozen=True)
class Ellipsoid:
    """The paper's rotational ellipsoid (eq. 9), a closed set.

    M is in conflict with L iff (x² + y²)/a² + z²/c² <= 1 for M's position
    (x, y, z) relative to L. Semi-axes may be floats or arrays (one per pair).
    """

    horizontal_m: float | np.ndarray  # a
    vertical_m: float | np.ndarray  # c
    closed: bool = field(default=True, init=False, repr=False)

    def __post_init__(self):
        object.__setattr__(self, "horizontal_m", _positive("horizontal_m", self.horizontal_m))
        object.__setattr__(self, "vertical_m", _positive("vertical_m", self.vertical_m))

    def inflated(self, horizontal_m, vertical_m) -> Ellipsoid:
        """The same shape with semi-axes grown by the given margins (m)."""
        return Ellipsoid(
            np.add(self.horizontal_m, horizontal_m), np.add(self.vertical_m, vertical_m)
        )

    def reach_m(self) -> float:
        """Largest distance from the centre to a point of the volume (m)."""
        if isinstance(self.horizontal_m, float) and isinstance(self.vertical_m, float):
            return max(self.horizontal_m, self.vertical_m)  # a scan's: no numpy call
        return float(np.max(np.maximum(self.horizontal_m, self.vertical_m)))

    def contains(self, rel_pos_m) -> np.ndarray:
        """True where the relative position (..., 3) lies in the volume."""
        p = np.asarray(rel_pos_m, dtype=float)
        a, c = self.horizontal_m, self.vertical_m
        return (p[..., 0] ** 2 + p[..., 1] ** 2) / a**2 + p[..., 2] ** 2 / c**2 <= 1.0

    def _interval(self, s, v):
        return _ellipsoid_interval(s, v, self.horizontal_m, self.vertical_m)

    def _interval_scalar(self, k: int):
        """em_scalar's interval function and pair k's semi-axes."""
        return em_scalar.ellipsoid_interval, _at(self.horizontal_m, k), _at(self.vertical_m, k)


@dataclass(frozen=True)
class Cylinder:
    """The paper's eq. 1, the classical STCA / DO-365 volume, an open set.

    M is in conflict with L iff |H| < HM and |V| < VM, where H is the
    horizontal and V the vertical separation (HM = radius_m, VM = half_height_m).
    """

    radius_m: float | np.ndarray  # HM
    half_height_m: float | np.ndarray  # VM
    closed: bool = field(default=False, init=False, repr=False)

    def __post_init__(self):
        object.__setattr__(self, "radius_m", _positive("radius_m", self.radius_m))
        object.__setattr__(self, "half_height_m", _positive("half_height_m", self.half_height_m))

    def inflated(self, horizontal_m, vertical_m) -> Cylinder:
        """The same shape with radius and half-height grown by the given margins (m)."""
        return Cylinder(np.add(self.radius_m, horizontal_m), np.add(self.half_height_m, vertical_m))

    def reach_m(self) -> float:
        """Largest distance from the centre to a point of the volume (m)."""
        if isinstance(self.radius_m, float) and isinstance(self.half_height_m, float):
            return float(np.hypot(self.radius_m, self.half_height_m))
        return float(np.max(np.hypot(self.radius_m, self.half_height_m)))

    def contains(self, rel_pos_m) -> np.ndarray:
        """True where the relative position (..., 3) lies in the volume."""
        p = np.asarray(rel_pos_m, dtype=float)
        return (np.hypot(p[..., 0], p[..., 1]) < self.radius_m) & (
            np.abs(p[..., 2]) < self.half_height_m
        )

    def _interval(self, s, v):
        return _cylinder_interval(s, v, self.radius_m, self.half_height_m)

    def _interval_scalar(self, k: int):
        """em_scalar's interval function and pair k's radius and half-height."""
        return em_scalar.cylinder_interval, _at(self.radius_m, k), _at(self.half_height_m, k)


@dataclass(frozen=True)
class Margins:
    """Error margins that inflate the volume (the paper's eq. 3, 5, 8).

    `horizontal_m` / `vertical_m` are added to the volume's horizontal and
    vertical size for the whole look-ahead (position error of both drones);
    `horizontal_mps` / `vertical_mps` grow with the time t into the look-ahead,
    adding rate·t (velocity error, possible deviation). Scalars or arrays that
    broadcast against the pairs.

    A growing margin is bounded conservatively, not solved exactly: the
    look-ahead is cut into GROWTH_STEPS equal pieces and on each piece the
    volume is taken at its size at the end of the piece. The inflated volume is
    therefore never entered unreported; the reported conflict set may be larger
    than the true one by at most rate·lookahead_s/GROWTH_STEPS, and t_in_s may be
    early by the time that takes to cross.
    """

    horizontal_m: float | np.ndarray = 0.0
    vertical_m: float | np.ndarray = 0.0
    horizontal_mps: float | np.ndarray = 0.0
    vertical_mps: float | np.ndarray = 0.0

    def __post_init__(self):
        for name in ("horizontal_m", "vertical_m", "horizontal_mps", "vertical_mps"):
            object.__setattr__(self, name, _non_negative(name, getattr(self, name)))

    def grows(self) -> bool:
        return bool(np.any(self.horizontal_mps) or np.any(self.vertical_mps))

    def max_reach_m(self, lookahead_s: float) -> float:
        """Largest inflation (m) over the look-ahead, for pruning."""
        h = np.max(self.horizontal_m) + np.max(self.horizontal_mps) * lookahead_s
        v = np.max(self.vertical_m) + np.max(self.vertical_mps) * lookahead_s
        return float(np.hypot(h, v))

    def for_pairs(self, pairs: np.ndarray) -> Margins:
        """Per-pair margins from per-drone ones: each pair gets the sum of its two drones'.

        Scalars stay scalars (they are already the pair's margin). The sum is the
        worst case the paper takes (|m_M - m_L| <= |m_M| + |m_L|).
        """

        def pick(value):
            arr = np.asarray(value, dtype=float)
            return value if arr.ndim == 0 else arr[pairs[:, 0]] + arr[pairs[:, 1]]

        return Margins(
            pick(self.horizontal_m),
            pick(self.vertical_m),
            pick(self.horizontal_mps),
            pick(self.vertical_mps),
        )


@dataclass(frozen=True)
class Prediction:
    """What the model predicts for each pair (arrays of shape (N,) or ()).

    conflict: some t in [0, lookahead_s] puts M in L's (inflated) volume.
    t_in_s, t_out_s: the conflict interval clipped to [0, lookahead_s]
        (t_in_s = 0 when already in conflict); NaN without conflict.
    t_cpa_s: time of the closest 3-D approach, clipped to [0, lookahead_s].
    cpa_horizontal_m, cpa_vertical_m: horizontal and vertical separation at t_cpa_s.
    """

    conflict: np.ndarray
    t_in_s: np.ndarray
    t_out_s: np.ndarray
    t_cpa_s: np.ndarray
    cpa_horizontal_m: np.ndarray
    cpa_vertical_m: np.ndarray

    def __len__(self) -> int:
        return int(np.size(self.conflict))


# --- exact intervals --------------------------------------------------------


def _line_ball_interval(sq_dist0, half_b, quad_a, cross_sq, radius):
    """Times where |s + t·v| <= radius for a line s + t·v, in any dimension.

    Takes |s|², s·v, |v|² and |s × v|² (precomputed so the caller may scale
    axes). Returns (lo, hi, hit) with lo <= hi where hit; moving lines only.
    Uses the discriminant in the cancellation-free form |v|²r² - |s × v|²
    (Lagrange's identity) and the stable pair of roots q/A, C/q. Also returns
    C = |s|² - r², whose sign says whether the line starts inside.
    """
    disc = quad_a * radius * radius - cross_sq
    root = np.sqrt(np.maximum(disc, 0.0))
    dist0 = np.sqrt(sq_dist0)
    c = (dist0 - radius) * (dist0 + radius)
    q = -(half_b + np.copysign(root, half_b))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t1 = q / quad_a
        t2 = c / q
    if (q == 0.0).any():  # only at a tangent touching at t = 0: both roots are 0
        t2 = np.where(q == 0.0, t1, t2)
    return np.minimum(t1, t2), np.maximum(t1, t2), disc, c


def _starting_inside(lo, hi, hit, inside):
    """Make a line that starts inside hit at t = 0, whatever rounding did to the roots.

    Mathematically implied (C <= 0 makes the discriminant >= 0); at grazing
    speeds of 1e-9 m/s the rounded discriminant can still come out negative.
    """
    if (inside & ~hit).any():
        fix = inside & ~hit
        lo = np.where(fix, np.fmin(lo, 0.0), lo)
        hi = np.where(fix, np.fmax(hi, 0.0), hi)
        hit = hit | fix
    return lo, hi, hit


def _ellipsoid_interval(s, v, a, c):
    """Unclipped times where s + t·v is in the ellipsoid; (lo, hi, hit)."""
    k = np.divide(a, c)
    sx, sy, sz = s[0], s[1], s[2] * k
    vx, vy, vz = v[0], v[1], v[2] * k
    quad_a = vx * vx + vy * vy + vz * vz
    half_b = sx * vx + sy * vy + sz * vz
    cx = sy * vz - sz * vy
    cy = sz * vx - sx * vz
    cz = sx * vy - sy * vx
    sq0 = sx * sx + sy * sy + sz * sz
    lo, hi, disc, c0 = _line_ball_interval(sq0, half_b, quad_a, cx * cx + cy * cy + cz * cz, a)
    lo, hi, hit = _starting_inside(lo, hi, disc >= 0.0, c0 <= 0.0)
    still = quad_a == 0.0
    if still.any():  # no relative motion: in conflict forever or never
        inside = sq0 <= np.square(a)
        lo = np.where(still, np.where(inside, -np.inf, np.nan), lo)
        hi = np.where(still, np.where(inside, np.inf, np.nan), hi)
        hit = np.where(still, inside, hit)
    return lo, hi, hit


def _cylinder_interval(s, v, radius, half_height):
    """Unclipped open interval where s + t·v is in the cylinder; (lo, hi, hit)."""
    sx, sy, sz = s
    vx, vy, vz = v
    quad_a = vx * vx + vy * vy
    half_b = sx * vx + sy * vy
    cross = sx * vy - sy * vx
    sq0 = sx * sx + sy * sy
    lo_h, hi_h, disc, c0 = _line_ball_interval(sq0, half_b, quad_a, cross * cross, radius)
    lo_h, hi_h, hit = _starting_inside(lo_h, hi_h, disc > 0.0, c0 < 0.0)
    still_h = quad_a == 0.0
    if still_h.any():  # no horizontal motion: inside horizontally forever or never
        hit = np.where(still_h, sq0 < np.square(radius), hit)
        lo_h = np.where(still_h, -np.inf, lo_h)
        hi_h = np.where(still_h, np.inf, hi_h)

    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t_a = (-half_height - sz) / vz
        t_b = (half_height - sz) / vz
    lo_v = np.minimum(t_a, t_b)
    hi_v = np.maximum(t_a, t_b)
    still_v = vz == 0.0
    if still_v.any():  # level: inside vertically forever or never
        hit = hit & np.where(still_v, np.abs(sz) < half_height, True)
        lo_v = np.where(still_v, -np.inf, lo_v)
        hi_v = np.where(still_v, np.inf, hi_v)

    lo = np.maximum(lo_h, lo_v)
    hi = np.minimum(hi_h, hi_v)
    return lo, hi, hit & (lo < hi)


def _clip_to_window(lo, hi, hit, start, end, closed):
    """Intersect the raw interval with the window [start, end]."""
    if closed:
        conflict = hit & (lo <= end) & (hi >= start)
    else:
        conflict = hit & (lo < end) & (hi > start)
    t_in = np.maximum(lo, start)
    t_out = np.minimum(hi, end)
    missed = ~conflict
    np.copyto(t_in, np.nan, where=missed)
    np.copyto(t_out, np.nan, where=missed)
    return conflict, t_in, t_out


# --- public API -------------------------------------------------------------


def _as_components(x, name):
    arr = np.asarray(x, dtype=float)
    if arr.shape[-1:] != (3,) or arr.ndim > 2:
        raise ValueError(f"{name} must have shape (N, 3) or (3,), got {arr.shape}")
    return np.ascontiguousarray(np.atleast_2d(arr).T)


def _cpa(s, v, lookahead_s):
    sv = s[0] * v[0] + s[1] * v[1] + s[2] * v[2]
    vv = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t = -sv / vv
    # fmax/fmin drop the NaN of 0/0 (no relative motion: closest now).
    t = np.fmin(np.fmax(t, 0.0), lookahead_s)
    x = s[0] + t * v[0]
    y = s[1] + t * v[1]
    z = s[2] + t * v[2]
    return t, np.sqrt(x * x + y * y), np.abs(z)


def _check_lookahead(lookahead_s):
    if not (math.isfinite(lookahead_s) and lookahead_s >= 0):
        raise ValueError(f"lookahead_s must be finite and >= 0 (got {lookahead_s!r})")
    return float(lookahead_s)


def predict(rel_pos_m, rel_vel_mps, volume: Volume, lookahead_s, margins: Margins | None = None):
    """Predict whether M enters L's volume within the look-ahead, exactly.

    rel_pos_m: position of M minus position of L, ENU metres, (N, 3) or (3,).
    rel_vel_mps: R = V_M - V_L, ENU m/s, same shape.
    volume: Ellipsoid or Cylinder (the pair's separation minima).
    lookahead_s: the paper's p, seconds >= 0.
    margins: optional inflation of the volume (see `Margins`).
    Returns a `Prediction`.
    """
    return predict_graded(rel_pos_m, rel_vel_mps, volume, (lookahead_s,), margins)[0]


def predict_graded(rel_pos_m, rel_vel_mps, volume: Volume, lookaheads_s,
                   margins: Margins | None = None) -> tuple[Prediction, ...]:
    """`predict` for several look-aheads at once (a caution's and a warning's): the
    conflict interval is solved once and clipped to each. One Prediction per
    look-ahead, in the order given."""
    windows = [_check_lookahead(p) for p in lookaheads_s]
    s = _as_components(rel_pos_m, "rel_pos_m")
    v = _as_components(rel_vel_mps, "rel_vel_mps")
    if s.shape != v.shape:
        raise ValueError(f"rel_pos_m {s.T.shape} and rel_vel_mps {v.T.shape} differ in shape")
    graded = _graded(s, v, volume, windows, margins, cpa=True)
    if np.ndim(rel_pos_m) == 1:  # one pair in, scalars (0-d arrays) out
        graded = [[f.reshape(()) for f in fields] for fields in graded]
    return tuple(Prediction(*fields) for fields in graded)


def entries_graded(rel_pos_m, rel_vel_mps, volume: Volume, lookaheads_s,
                   margins: Margins | None = None) -> list[tuple[np.ndarray, ...]]:
    """`predict_graded`'s entry alone, for those who want no closest approach: per
    look-ahead, (conflict, t_in_s, t_out_s) arrays of shape (N,), the same numbers."""
    windows = [_check_lookahead(p) for p in lookaheads_s]
    s = _as_components(rel_pos_m, "rel_pos_m")
    v = _as_components(rel_vel_mps, "rel_vel_mps")
    return _graded(s, v, volume, windows, margins, cpa=False)


def _graded(s, v, volume: Volume, windows, margins: Margins | None, cpa: bool):
    """Per window, (conflict, t_in, t_out) and with cpa the closest approach's
    (t_cpa, horizontal, vertical): s, v (3, N)."""
    grows = margins is not None and margins.grows()
    if margins is not None and not grows:
        volume = volume.inflated(margins.horizontal_m, margins.vertical_m)
    if not grows and s.shape[1] <= SCALAR_PAIRS_UP_TO:
        return _predict_few(s.T.tolist(), v.T.tolist(), volume, windows, cpa)
    if not grows:
        lo, hi, hit = volume._interval(s, v)
        entries = [_clip_to_window(lo, hi, hit, 0.0, p, volume.closed) for p in windows]
    else:
        entries = [_growing_conflict(s, v, volume, p, margins) for p in windows]
    if not cpa:
        return entries
    return [(*entry, *_cpa(s, v, p)) for entry, p in zip(entries, windows)]


def _predict_few(s, v, volume: Volume, windows, cpa: bool = True):
    """_graded's fields per window for a few pairs, pair by pair on floats
    (daemon.model.em_scalar)."""
    rows: list[list[tuple]] = [[] for _ in windows]
    for k, (sk, vk) in enumerate(zip(s, v)):
        interval, a, c = volume._interval_scalar(k)
        lo, hi, hit = interval(sk, vk, a, c)
        for out, p in zip(rows, windows):
            entry = em_scalar.clip_to_window(lo, hi, hit, p, volume.closed)
            out.append((*entry, *em_scalar.cpa(sk, vk, p)) if cpa else entry)
    graded = []
    for out in rows:
        fields = list(zip(*out)) if out else [()] * (6 if cpa else 3)
        graded.append((np.array(fields[0], dtype=bool),
                       *(np.array(f, dtype=float) for f in fields[1:])))
    return graded


def _growing_conflict(s, v, volume: Volume, lookahead_s, margins):
    """Conservative bound for a margin that grows with t (see `Margins`)."""
    edges = np.linspace(0.0, lookahead_s, GROWTH_STEPS + 1)
    conflict = np.zeros(s.shape[1], dtype=bool)
    t_in = np.full(s.shape[1], np.inf)
    t_out = np.full(s.shape[1], -np.inf)
    for start, end in zip(edges[:-1], edges[1:]):
        piece = volume.inflated(
            np.add(margins.horizontal_m, np.multiply(margins.horizontal_mps, end)),
            np.add(margins.vertical_m, np.multiply(margins.vertical_mps, end)),
        )
        lo, hi, hit = piece._interval(s, v)
        c, ti, to = _clip_to_window(lo, hi, hit, start, end, piece.closed)
        conflict |= c
        t_in = np.where(c, np.minimum(t_in, ti), t_in)
        t_out = np.where(c, np.maximum(t_out, to), t_out)
    return conflict, np.where(conflict, t_in, np.nan), np.where(conflict, t_out, np.nan)


def sizes_m(volume: Volume) -> tuple:
    """A volume's horizontal and vertical size (m; floats or per-pair arrays): an
    ellipsoid's semi-axes a and c, a cylinder's radius and half-height."""
    if isinstance(volume, Cylinder):
        return volume.radius_m, volume.half_height_m
    assert isinstance(volume, Ellipsoid), f"not a conflict volume: {volume!r}"
    return volume.horizontal_m, volume.vertical_m


def grown(volume: Volume, by_m):
    """A volume of the same shape containing the given volume grown by by_m in every
    direction (its Minkowski sum with a ball): the cylinder's radius and half-height
    grow by by_m; the ellipsoid is scaled by 1 + by_m / (its smaller semi-axis), since
    growing its semi-axes by by_m alone would not contain that sum."""
    return type(volume)(*_grown_sizes(volume, by_m))


def _grown_sizes(volume: Volume, by_m) -> tuple:
    """sizes_m(grown(volume, by_m)), without building (and checking) the grown volume."""
    size_h, size_v = sizes_m(volume)
    if isinstance(volume, Cylinder):
        return np.add(size_h, by_m), np.add(size_v, by_m)
    scale = 1.0 + np.divide(by_m, np.minimum(size_h, size_v))
    return np.multiply(size_h, scale), np.multiply(size_v, scale)


REACH_SLACK = 1e-9  # relative and in metres: a piece this near the grown reach is solved


def _pieces_entered(volume: Volume, grow_m, s, v, dist_m):
    """Per polyline piece s + t·v, t in [0, 1] (s, v: (3, N, K)): whether it enters the
    volume grown by grow_m (N, K) (`grown`), and the fractions of the piece where it is
    in, t_in and t_out (NaN where not): the exact interval, solved only for the pieces
    whose closest approach dist_m (N, K) comes within the grown volume's reach (a
    piece that stays farther cannot enter; most pieces of most pairs do: the same
    numbers, for a fraction of the work)."""
    cylinder = isinstance(volume, Cylinder)
    size_h, size_v = (np.broadcast_to(x, dist_m.shape) for x in _grown_sizes(volume, grow_m))
    # Its farthest point from the centre: a cylinder's rim, an ellipsoid's larger semi-axis;
    # a little generous (REACH_SLACK), so that rounding never drops a touch.
    reach = np.hypot(size_h, size_v) if cylinder else np.maximum(size_h, size_v)
    near = dist_m <= reach * (1.0 + REACH_SLACK) + REACH_SLACK
    hit = np.zeros(dist_m.shape, dtype=bool)
    t_in, t_out = np.full(dist_m.shape, np.nan), np.full(dist_m.shape, np.nan)
    if near.any():
        interval = _cylinder_interval if cylinder else _ellipsoid_interval
        lo, hi, entered = interval(s[:, near], v[:, near], size_h[near], size_v[near])
        hit[near], t_in[near], t_out[near] = _clip_to_window(lo, hi, entered, 0.0, 1.0,
                                                             volume.closed)
    return hit, t_in, t_out


def predict_polyline(knot_times_s, rel_knots_m, deviation_m, volume: Volume,
                     margins: Margins | None = None) -> Prediction:
    """Predict conflicts along curved relative paths, exactly and conservatively.

    knot_times_s: (K + 1,) times from 0 to the look-ahead; rel_knots_m: (N, K + 1, 3)
    position of M minus L at those times (ENU m) for N pairs; deviation_m: (N, K) a bound
    on how far the true relative path strays from its chord over each piece
    (daemon.model.paths.chord_bound). Each piece is solved exactly as `predict` does, in a
    volume grown by its deviation (`grown`), so a curve that enters the volume is never
    reported clear. margins: as for `predict`, per pair; a growing one is taken at its
    size at the end of each piece. K = 1 with no deviation is `predict`.

    Returns a Prediction over the whole look-ahead: conflict in any piece, t_in_s the
    earliest entry, t_out_s the latest exit, the closest approach over the polyline.
    """
    knot_t = np.asarray(knot_times_s, dtype=float)
    return predict_polyline_graded(knot_t, rel_knots_m, deviation_m, volume,
                                   (float(knot_t[-1]),), margins)[0]


def predict_polyline_graded(knot_times_s, rel_knots_m, deviation_m, volume: Volume, lookaheads_s,
                            margins: Margins | None = None) -> tuple[Prediction, ...]:
    """`predict_polyline` for several look-ahead times at once (each one of the knot
    times): the pieces are solved once, and each look-ahead's Prediction is taken over
    the pieces before it."""
    knot_t = np.asarray(knot_times_s, dtype=float)
    rel = np.asarray(rel_knots_m, dtype=float)
    dev = np.asarray(deviation_m, dtype=float)
    n, k = rel.shape[0], len(knot_t) - 1
    if rel.shape != (n, k + 1, 3) or dev.shape != (n, k) or k < 1:
        raise ValueError(f"knots {knot_t.shape}, rel_knots_m {rel.shape}, deviation_m "
                         f"{dev.shape}: need (K+1,), (N, K+1, 3), (N, K)")
    knots = knot_t.tolist()  # checked on floats: cheaper than numpy calls for ~30 knots
    if knots[0] != 0 or any(t1 <= t0 for t0, t1 in zip(knots, knots[1:])):
        raise ValueError("knot_times_s must start at 0 and increase")
    ends = [bisect.bisect_left(knots, t) for t in lookaheads_s]
    if any(e < 1 or e > k or knots[e] != t for e, t in zip(ends, lookaheads_s)):
        raise ValueError(f"look-aheads {lookaheads_s} must be knot times after 0")
    piece = np.diff(knot_t)
    # Per piece (N, K), each component apart: its start and its step in unit time.
    comp = rel.transpose(2, 0, 1)  # (3, N, K + 1), a view
    s, v = np.ascontiguousarray(comp[:, :, :-1]), np.diff(comp, axis=2)  # contiguous: faster
    if margins is not None:
        def pick(x):  # a per-pair margin, per piece
            return np.asarray(x, dtype=float)[:, None] if np.ndim(x) else x

        at_end = knot_t[1:]
        volume = volume.inflated(
            np.add(pick(margins.horizontal_m), np.multiply(pick(margins.horizontal_mps), at_end)),
            np.add(pick(margins.vertical_m), np.multiply(pick(margins.vertical_mps), at_end)))
    t_cpa, cpa_h, cpa_v = _cpa(s, v, 1.0)
    dist = np.hypot(cpa_h, cpa_v)
    hit, t_in, t_out = _pieces_entered(volume, dev, s, v, dist)
    t0 = knot_t[:-1]
    t_in = np.where(hit, t0 + t_in * piece, np.inf)
    t_out = np.where(hit, t0 + t_out * piece, -np.inf)
    rows = np.arange(n)
    out = []
    for e in ends:
        conflict = hit[:, :e].any(axis=1)
        best = np.argmin(dist[:, :e], axis=1)
        out.append(Prediction(
            conflict,
            np.where(conflict, t_in[:, :e].min(axis=1), np.nan),
            np.where(conflict, t_out[:, :e].max(axis=1), np.nan),
            knot_t[best] + t_cpa[rows, best] * piece[best],
            cpa_h[rows, best],
            cpa_v[rows, best],
        ))
    return tuple(out)


def predict_sampled(rel_pos_m, rel_vel_mps, volume: Volume, lookahead_s, n: int) -> np.ndarray:
    """The paper's section-4 algorithm exactly as published, to show what sampling misses.

    Tests the points M + p_i·R, p_i = i·p/n, for i = n, n-1, ..., 0, and signals
    a conflict as soon as one satisfies the volume's inequality. Vectorised, so
    "stop at the first inside" is an any() over the n + 1 points (same result).
    Returns a bool array of shape (N,) or ().
    """
    if int(n) != n or n < 1:
        raise ValueError(f"n must be a natural number (got {n!r})")
    lookahead_s = _check_lookahead(lookahead_s)
    s = np.asarray(rel_pos_m, dtype=float)
    v = np.asarray(rel_vel_mps, dtype=float)
    found = np.zeros(s.shape[:-1], dtype=bool)
    for i in range(int(n), -1, -1):
        found |= volume.contains(s + (i * lookahead_s / n) * v)
    return found


def candidate_pairs(pos_m, vel_mps, lookahead_s: float, reach_m: float) -> np.ndarray:
    """Pairs (i < j) of N drones that could come within reach_m inside the look-ahead.

    A pair whose separation exceeds what its relative speed can close in
    lookahead_s plus reach_m cannot meet, since |d(t)| >= |d(0)| - |v_rel|·t.
    Small fleets test every pair; large ones query a k-d tree with radius
    2·max speed·lookahead_s + reach_m first. Returns an int array (K, 2).
    """
    pos = np.asarray(pos_m, dtype=float)
    vel = np.asarray(vel_mps, dtype=float)
    n = len(pos)
    if n < 2:
        return np.empty((0, 2), dtype=np.intp)
    if n * (n - 1) // 2 <= SCALAR_PAIRS_UP_TO:
        return _candidate_pairs_few(pos.tolist(), vel.tolist(), lookahead_s, reach_m)
    if n <= 128:
        pairs = np.column_stack(np.triu_indices(n, k=1))
    else:
        from scipy.spatial import cKDTree

        radius = 2.0 * float(np.max(np.linalg.norm(vel, axis=1))) * lookahead_s + reach_m
        pairs = cKDTree(pos).query_pairs(radius * (1 + 1e-9) + 1e-6, output_type="ndarray")
        pairs = pairs.astype(np.intp, copy=False)
    d = pos[pairs[:, 1]] - pos[pairs[:, 0]]
    dv = vel[pairs[:, 1]] - vel[pairs[:, 0]]
    limit = np.linalg.norm(dv, axis=1) * lookahead_s + reach_m
    # Tolerance: the test must never drop a pair the exact predictor would keep.
    keep = np.linalg.norm(d, axis=1) <= limit * (1 + 1e-9) + 1e-6
    pairs = pairs[keep]
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


def _candidate_pairs_few(pos, vel, lookahead_s, reach_m) -> np.ndarray:
    """candidate_pairs for a few drones, on floats (the same test, in the same order)."""
    return np.array(candidates_few(pos, vel, lookahead_s, reach_m),
                    dtype=np.intp).reshape(-1, 2)


def candidates_few(pos, vel, lookahead_s, reach_m) -> list[tuple[int, int]]:
    """candidate_pairs on plain floats and lists, as a list of (i, j)."""
    keep = []
    for i in range(len(pos)):
        for j in range(i + 1, len(pos)):
            d = [b - a for a, b in zip(pos[i], pos[j])]
            dv = [b - a for a, b in zip(vel[i], vel[j])]
            limit = math.sqrt(dv[0] * dv[0] + dv[1] * dv[1] + dv[2] * dv[2]) * lookahead_s \
                + reach_m
            if math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) <= limit * (1 + 1e-9) + 1e-6:
                keep.append((i, j))
    return keep


def predict_pairs_few(pos_m, vel_mps, volume: Volume, lookaheads_s, pairs=None):
    """`predict_pairs_graded` for a few drones (no margins), on plain floats and lists,
    as a scan of a few drones wants it: numpy's overhead per call would be most of it.

    pos_m, vel_mps: per drone an (east, north, up) tuple (m, m/s). pairs: the (i, j)
    to predict, default those that could conflict within the longest look-ahead.
    Returns (pairs, graded): graded holds per look-ahead, per pair, the tuple
    (conflict, t_in_s, t_out_s, t_cpa_s, cpa_horizontal_m, cpa_vertical_m), the same
    numbers as `predict`'s fields.
    """
    windows = [_check_lookahead(p) for p in lookaheads_s]
    if pairs is None:
        pairs = candidates_few(pos_m, vel_mps, max(windows), volume.reach_m())
    return pairs, _pairs_few(pos_m, vel_mps, volume, windows, pairs, cpa=True)


def entries_few(pos_m, vel_mps, volume: Volume, lookaheads_s, pairs):
    """`predict_pairs_few`'s entries alone: per look-ahead, per pair (i, j) in pairs,
    (conflict, t_in_s, t_out_s), without the closest approach."""
    windows = [_check_lookahead(p) for p in lookaheads_s]
    return _pairs_few(pos_m, vel_mps, volume, windows, pairs, cpa=False)


def _pairs_few(pos_m, vel_mps, volume: Volume, windows, pairs, cpa: bool) -> list[list[tuple]]:
    """Per window, per pair (i, j): the entry (conflict, t_in_s, t_out_s) and with cpa
    the closest approach's (t_cpa_s, horizontal, vertical), on floats (em_scalar)."""
    graded: list[list[tuple]] = [[] for _ in windows]
    interval, size_h, size_v = volume._interval_scalar(0)
    for i, j in pairs:
        s = [b - a for a, b in zip(pos_m[i], pos_m[j])]
        v = [b - a for a, b in zip(vel_mps[i], vel_mps[j])]
        lo, hi, hit = interval(s, v, size_h, size_v)
        for out, p in zip(graded, windows):
            entry = em_scalar.clip_to_window(lo, hi, hit, p, volume.closed)
            out.append((*entry, *em_scalar.cpa(s, v, p)) if cpa else entry)
    return graded


def predict_pairs(pos_m, vel_mps, volume: Volume, lookahead_s, margins: Margins | None = None):
    """Predict every pair of N drones that could conflict within the look-ahead.

    pos_m, vel_mps: (N, 3) ENU positions (m) and velocities (m/s) of the drones
    at one instant. margins: optional `Margins`; a scalar field is every pair's
    margin, an array of shape (N,) is each drone's share (a pair gets the sum).
    Returns (pairs, prediction): pairs is an int array (K, 2) with i < j, and
    prediction covers those K pairs with L = drone i and M = drone j. Pairs that
    cannot conflict may be left out; a pair in conflict never is.
    """
    pairs, (prediction,) = predict_pairs_graded(pos_m, vel_mps, volume, (lookahead_s,), margins)
    return pairs, prediction


def predict_pairs_graded(pos_m, vel_mps, volume: Volume, lookaheads_s,
                         margins: Margins | None = None):
    """`predict_pairs` for several look-aheads at once: (pairs, one Prediction per
    look-ahead). Pairs are left out only when they cannot conflict within the
    longest look-ahead."""
    longest = max(_check_lookahead(p) for p in lookaheads_s)
    pos = np.asarray(pos_m, dtype=float)
    vel = np.asarray(vel_mps, dtype=float)
    if pos.ndim != 2 or pos.shape[1] != 3 or pos.shape != vel.shape:
        raise ValueError(f"pos_m {pos.shape} and vel_mps {vel.shape} must both be (N, 3)")
    reach = volume.reach_m()
    if margins is not None:
        # Per-drone shares sum per pair: twice the largest share bounds any pair.
        reach += 2.0 * margins.max_reach_m(longest)
    pairs = candidate_pairs(pos, vel, longest, reach)
    pair_margins = margins.for_pairs(pairs) if margins is not None else None
    rel_pos = pos[pairs[:, 1]] - pos[pairs[:, 0]]
    rel_vel = vel[pairs[:, 1]] - vel[pairs[:, 0]]
    return pairs, predict_graded(rel_pos, rel_vel, volume, lookaheads_s, pair_margins)
