"""Site zones as volumes, and when a predicted path enters (or leaves) one: exact per piece.

Local ENU frame (m), times (s) from now. A path is a polyline through knots `pts_m`
(T, 3) at `times_s` (T,), each piece k widened by a margin: `grow_h_m[k]` horizontally
and `grow_v_m[k]` vertically (how far the true path may stray from the chord, plus the
track's error margins at the piece's end, plus the zone's own margin). A path that
enters the widened zone is never reported clear:

- Box (heading rotated about the vertical), cylinder and floor (the safe height) are
  convex: each piece's line meets the widened shape in one interval of its parameter,
  solved in closed form (slabs, a quadratic). Widening a box horizontally by r along
  both axes holds the true Minkowski sum (rounded corners): a little early at corners,
  never late.
- Polygon prisms may be concave, and may have holes (not part of the zone): a piece enters
  the widened polygon where it starts inside it or where it first meets a capsule (the
  points within r of an edge of any ring, the outer one or a hole's): every way into the
  inside crosses the boundary, and the capsules cover the boundary. Inside is the
  crossing number over every ring's edges, so a hole's inside is outside.

Keep-in zones are the same shapes narrowed by the margins instead; `exit_time_s` is the
first time a piece leaves the narrowed shape. No I/O, no clocks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

EPS = 1e-12


@dataclass(frozen=True)
class Box:
    """center_m (east, north, up) of the box's centre; size_m (length, width, height);
    heading_deg: the length axis, degrees clockwise from north."""

    center_m: tuple[float, float, float]
    size_m: tuple[float, float, float]
    heading_deg: float = 0.0


@dataclass(frozen=True)
class Column:
    """A vertical cylinder zone (a `[[zones]]` shape = "cylinder": a mast, a tail fin, an
    exclusion circle): center_m (east, north), radius_m, from lower_m to upper_m. Not the
    drone's conflict volume, daemon.model.em.Cylinder, which moves with the drone."""

    center_m: tuple[float, float]
    radius_m: float
    lower_m: float
    upper_m: float


@dataclass(frozen=True)
class Prism:
    """A vertical prism over a simple polygon vertices_m ((east, north), ...), from
    lower_m to upper_m; holes_m: rings inside it that are not part of it."""

    vertices_m: tuple[tuple[float, float], ...]
    lower_m: float
    upper_m: float
    holes_m: tuple[tuple[tuple[float, float], ...], ...] = ()


@dataclass(frozen=True)
class Floor:
    """Everything below height_m: the site's safe height, as a volume to keep out of."""

    height_m: float


Shape = Box | Column | Prism | Floor


def entry_time_s(shape: Shape, times_s, pts_m, grow_h_m, grow_v_m, pieces=None) -> float:
    """The first time (s) the path is inside the shape widened per piece, or NaN.
    pieces: a mask (K,) of the pieces that can meet it at all (the others are skipped:
    a caller's pruning), or None for every piece."""
    t, p0, d = _pieces(times_s, pts_m)
    gh, gv = np.asarray(grow_h_m, float), np.asarray(grow_v_m, float)
    if pieces is not None:
        t0, t1 = t[:-1][pieces], t[1:][pieces]
        p0, d, gh, gv = p0[pieces], d[pieces], gh[pieces], gv[pieces]
        return _first_of(t0, t1, _entry_u(shape, p0, d, gh, gv))
    return _first(t, _entry_u(shape, p0, d, gh, gv))


def _entry_u(shape: Shape, p0, d, gh, gv) -> np.ndarray:
    if isinstance(shape, Prism):
        return _prism_entry(shape, p0, d, gh, gv)
    lo, hi = _convex_interval(shape, p0, d, gh, gv)
    lo, hi = np.maximum(lo, 0.0), np.minimum(hi, 1.0)
    return np.where(lo <= hi, lo, np.inf)


def exit_time_s(shape: Shape, times_s, pts_m, shrink_h_m, shrink_v_m) -> float:
    """The first time (s) the path is outside the shape narrowed per piece (a keep-in
    zone), or NaN while it stays inside over the whole path."""
    t, p0, d = _pieces(times_s, pts_m)
    sh, sv = np.asarray(shrink_h_m, float), np.asarray(shrink_v_m, float)
    if isinstance(shape, Prism):
        u = _prism_exit(shape, p0, d, sh, sv)
    else:
        lo, hi = _convex_interval(shape, p0, d, -sh, -sv, eps=0.0)
        inside_at_start = (lo <= 0.0) & (hi >= 0.0)
        u = np.where(inside_at_start, np.where(hi < 1.0, hi, np.inf), 0.0)
    return _first(t, u)


def _pieces(times_s, pts_m):
    t = np.asarray(times_s, dtype=float)
    p = np.asarray(pts_m, dtype=float)
    if t.ndim != 1 or len(t) < 2 or p.shape != (len(t), 3):
        raise ValueError("times_s (T,) with T >= 2 and pts_m (T, 3) are needed")
    return t, p[:-1], p[1:] - p[:-1]


def _first(t: np.ndarray, u: np.ndarray) -> float:
    """The first piece's time at parameter u (inf: not in this piece), or NaN."""
    return _first_of(t[:-1], t[1:], u)


def _first_of(t0: np.ndarray, t1: np.ndarray, u: np.ndarray) -> float:
    """As _first, for pieces from t0 to t1 (in time order)."""
    hit = np.flatnonzero(np.isfinite(u))
    if not len(hit):
        return math.nan
    k = int(hit[0])
    return float(t0[k] + u[k] * (t1[k] - t0[k]))


def _slab(p0, d, lo_b, hi_b, eps=EPS):
    """The interval of u where lo_b <= p0 + u d <= hi_b (arrays (K,)); empty: lo > hi.
    A piece that does not move along the axis (|d| < eps) is inside all along when it is
    within eps of the slab: its end may be inside where its start is not (an entry never
    late). eps = 0 (a keep-in zone's exit): only a piece that does not move at all is
    still, and it is inside only where it is: a piece that leaves by a hair leaves."""
    still = np.abs(d) < eps if eps > 0 else d == 0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        a, b = (lo_b - p0) / d, (hi_b - p0) / d
    inside = (p0 >= lo_b - eps) & (p0 <= hi_b + eps)
    lo = np.where(still, np.where(inside, -np.inf, np.inf), np.minimum(a, b))
    hi = np.where(still, np.where(inside, np.inf, -np.inf), np.maximum(a, b))
    if np.any(np.greater(lo_b, hi_b)):  # narrowed to nothing (a keep-in zone's margin)
        empty = np.broadcast_to(np.greater(lo_b, hi_b), lo.shape)
        lo, hi = np.where(empty, np.inf, lo), np.where(empty, -np.inf, hi)
    return lo, hi


def _disk(p0, d, center, radius):
    """The interval of u where |p0 + u d - center| <= radius (2-D, arrays (K, 2),
    radius (K,)); empty: lo > hi."""
    q = p0 - center
    a = (d * d).sum(axis=-1)
    b = 2.0 * (q * d).sum(axis=-1)
    c = (q * q).sum(axis=-1) - radius * np.abs(radius)  # a negative radius: empty
    disc = b * b - 4.0 * a * c
    still = a < EPS
    root = np.sqrt(np.maximum(disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        lo = np.where(disc >= 0, (-b - root) / (2 * a), np.inf)
        hi = np.where(disc >= 0, (-b + root) / (2 * a), -np.inf)
    ok_still = (c <= 0) & (radius >= 0)
    lo = np.where(still, np.where(ok_still, -np.inf, np.inf), lo)
    hi = np.where(still, np.where(ok_still, np.inf, -np.inf), hi)
    return lo, hi


def _convex_interval(shape, p0, d, grow_h, grow_v, eps=EPS):
    """Per piece, the interval of u (the line's parameter) inside the convex shape
    widened by grow_h horizontally and grow_v vertically (negative: narrowed); eps: as
    for _slab."""
    if isinstance(shape, Floor):
        return _slab(p0[:, 2], d[:, 2], -np.inf, shape.height_m + grow_v, eps)
    if isinstance(shape, Column):
        c = np.asarray(shape.center_m, dtype=float)
        lo, hi = _disk(p0[:, :2], d[:, :2], c, shape.radius_m + grow_h)
        zlo, zhi = _slab(p0[:, 2], d[:, 2], shape.lower_m - grow_v, shape.upper_m + grow_v,
                         eps)
        return np.maximum(lo, zlo), np.minimum(hi, zhi)
    if isinstance(shape, Box):
        h = math.radians(shape.heading_deg)
        along, across = np.array([math.sin(h), math.cos(h)]), np.array([math.cos(h), -math.sin(h)])
        c = np.asarray(shape.center_m, dtype=float)
        q = p0 - c
        half = np.asarray(shape.size_m, dtype=float) / 2.0
        lo, hi = np.full(len(p0), -np.inf), np.full(len(p0), np.inf)
        for axis, (qa, da, r) in enumerate((
                (q[:, :2] @ along, d[:, :2] @ along, grow_h),
                (q[:, :2] @ across, d[:, :2] @ across, grow_h),
                (q[:, 2], d[:, 2], grow_v))):
            a, b = _slab(qa, da, -half[axis] - r, half[axis] + r, eps)
            lo, hi = np.maximum(lo, a), np.minimum(hi, b)
        return lo, hi
    raise TypeError(f"not a convex zone shape: {shape!r}")


def _edges(shape: Prism):
    """(a, b): the start and end (E, 2) of every edge of every ring, the outer one first."""
    rings = [np.asarray(r, dtype=float) for r in (shape.vertices_m, *shape.holes_m)]
    return (np.concatenate(rings), np.concatenate([np.roll(r, -1, axis=0) for r in rings]))


def _inside_edges(points, a, b) -> np.ndarray:
    """Crossing number parity over edges a_i -> b_i (E, 2): inside the region they bound
    (holes included as outside; points on the boundary may go either way)."""
    pts = np.asarray(points, dtype=float)
    x, y = pts[..., None, 0], pts[..., None, 1]
    straddle = (a[:, 1] > y) != (b[:, 1] > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = a[:, 0] + (y - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    return (straddle & (x < x_cross)).sum(axis=-1) % 2 == 1


def inside_prism(points_m, shape: Prism) -> np.ndarray:
    """Whether each (east, north) point (..., 2) is inside the prism's polygon and not in
    one of its holes."""
    return _inside_edges(points_m, *_edges(shape))


def inside_polygon(points_m, vertices_m) -> np.ndarray:
    """Whether each (east, north) point (..., 2) is inside the polygon (crossing number;
    points on the boundary may go either way: callers cover the boundary)."""
    pts = np.asarray(points_m, dtype=float)
    a = np.asarray(vertices_m, dtype=float)
    b = np.roll(a, -1, axis=0)
    x, y = pts[..., None, 0], pts[..., None, 1]
    straddle = (a[:, 1] > y) != (b[:, 1] > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = a[:, 0] + (y - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    return (straddle & (x < x_cross)).sum(axis=-1) % 2 == 1


def _capsule_start(p0, d, a, b, r, u_from, u_to):
    """Per piece (K,), the first u in [u_from, u_to] where the 2-D line p0 + u d comes
    within r (K,) of any edge a_i b_i (V, 2), or inf."""
    K, V = len(p0), len(a)
    p0k, dk = p0[:, None, :], d[:, None, :]
    edge = b - a
    length = np.linalg.norm(edge, axis=1)
    t_hat = edge / np.maximum(length, EPS)[:, None]
    n_hat = np.column_stack([-t_hat[:, 1], t_hat[:, 0]])
    q = p0k - a[None]
    rr = np.broadcast_to(r[:, None], (K, V))
    # The edge's rectangle: along the edge in [0, length], across it within r.
    lo1, hi1 = _slab((q * t_hat).sum(-1), (dk * t_hat).sum(-1), 0.0, length[None, :])
    lo2, hi2 = _slab((q * n_hat).sum(-1), (dk * n_hat).sum(-1), -rr, rr)
    lo, hi = np.maximum(lo1, lo2), np.minimum(hi1, hi2)
    # ... and the disk at the edge's first vertex (every vertex is some edge's first).
    dlo, dhi = _disk(np.broadcast_to(p0k, (K, V, 2)), np.broadcast_to(dk, (K, V, 2)),
                     a[None], rr)
    best = np.full(K, np.inf)
    for s, e in ((lo, hi), (dlo, dhi)):
        s = np.maximum(s, u_from[:, None])
        e = np.minimum(e, u_to[:, None])
        best = np.minimum(best, np.where(s <= e, s, np.inf).min(axis=1))
    return best


def _prism_entry(shape: Prism, p0, d, grow_h, grow_v):
    zlo, zhi = _slab(p0[:, 2], d[:, 2], shape.lower_m - grow_v, shape.upper_m + grow_v)
    u_from, u_to = np.maximum(zlo, 0.0), np.minimum(zhi, 1.0)
    open_ = u_from <= u_to
    a, b = _edges(shape)
    start = p0[:, :2] + np.where(open_, u_from, 0.0)[:, None] * d[:, :2]
    inside = _inside_edges(start, a, b)
    crossing = _capsule_start(p0[:, :2], d[:, :2], a, b, np.maximum(grow_h, 0.0),
                              u_from, u_to)
    return np.where(open_, np.where(inside, u_from, crossing), np.inf)


def _prism_exit(shape: Prism, p0, d, shrink_h, shrink_v):
    zlo, zhi = _slab(p0[:, 2], d[:, 2], shape.lower_m + shrink_v, shape.upper_m - shrink_v,
                     eps=0.0)
    z_inside_at_start = (zlo <= 0.0) & (zhi >= 0.0)
    z_exit = np.where(z_inside_at_start, np.where(zhi < 1.0, zhi, np.inf), 0.0)
    a, b = _edges(shape)
    inside = _inside_edges(p0[:, :2], a, b)
    band = _capsule_start(p0[:, :2], d[:, :2], a, b, np.maximum(shrink_h, 0.0),
                          np.zeros(len(p0)), np.ones(len(p0)))
    h_exit = np.where(inside, band, 0.0)
    return np.minimum(z_exit, h_exit)


def contains(shape: Shape, points_m, grow_h_m: float = 0.0, grow_v_m: float = 0.0
             ) -> np.ndarray:
    """Whether each ENU point (..., 3) is inside the shape widened by grow_h_m
    horizontally and grow_v_m vertically (negative: narrowed; for a box, cylinder or
    floor also arrays that broadcast against the points' (...)). For tests, display and
    the keep-in shortcut: by distances, independent of the interval solvers above."""
    p = np.asarray(points_m, dtype=float)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    if isinstance(shape, Floor):
        return z <= shape.height_m + grow_v_m
    if isinstance(shape, Column):
        dh = np.hypot(x - shape.center_m[0], y - shape.center_m[1])
        return ((dh <= shape.radius_m + grow_h_m) & (z >= shape.lower_m - grow_v_m)
                & (z <= shape.upper_m + grow_v_m))
    if isinstance(shape, Box):
        h = math.radians(shape.heading_deg)
        qx, qy, qz = x - shape.center_m[0], y - shape.center_m[1], z - shape.center_m[2]
        along = qx * math.sin(h) + qy * math.cos(h)
        across = qx * math.cos(h) - qy * math.sin(h)
        L, W, H = (s / 2.0 for s in shape.size_m)
        return ((np.abs(along) <= L + grow_h_m) & (np.abs(across) <= W + grow_h_m)
                & (np.abs(qz) <= H + grow_v_m))
    if isinstance(shape, Prism):
        dist = _boundary_distance(p[..., :2], shape)
        inside = inside_prism(p[..., :2], shape)
        h_ok = (inside & (dist >= -grow_h_m)) if grow_h_m < 0 else (inside | (dist <= grow_h_m))
        return h_ok & (z >= shape.lower_m - grow_v_m) & (z <= shape.upper_m + grow_v_m)
    raise TypeError(f"not a zone shape: {shape!r}")


def _boundary_distance(points, shape: Prism) -> np.ndarray:
    """Distance (m) from each 2-D point (..., 2) to the prism's boundary (every ring)."""
    a, b = _edges(shape)
    q = np.asarray(points, dtype=float)[..., None, :] - a
    e = b - a
    f = np.clip((q * e).sum(-1) / np.maximum((e * e).sum(-1), EPS), 0.0, 1.0)
    return np.linalg.norm(q - f[..., None] * e, axis=-1).min(axis=-1)


def nearest_point_m(shape: Shape, point_m) -> tuple[float, float, float]:
    """The point of the shape (boundary or inside) nearest an ENU point; the point
    itself when inside."""
    x, y, z = (float(c) for c in point_m)
    if isinstance(shape, Floor):
        return (x, y, min(z, shape.height_m))
    if isinstance(shape, Column):
        cx, cy = shape.center_m
        dh = math.hypot(x - cx, y - cy)
        f = 1.0 if dh <= shape.radius_m else shape.radius_m / dh
        return (cx + (x - cx) * f, cy + (y - cy) * f, min(max(z, shape.lower_m), shape.upper_m))
    if isinstance(shape, Box):
        h = math.radians(shape.heading_deg)
        sa, ca = math.sin(h), math.cos(h)
        qx, qy = x - shape.center_m[0], y - shape.center_m[1]
        L, W, H = (s / 2.0 for s in shape.size_m)
        along = min(max(qx * sa + qy * ca, -L), L)
        across = min(max(qx * ca - qy * sa, -W), W)
        up = min(max(z - shape.center_m[2], -H), H)
        return (shape.center_m[0] + along * sa + across * ca,
                shape.center_m[1] + along * ca - across * sa, shape.center_m[2] + up)
    if isinstance(shape, Prism):
        zc = min(max(z, shape.lower_m), shape.upper_m)
        if inside_prism(np.array([x, y]), shape):
            return (x, y, zc)
        a, b = _edges(shape)
        e = b - a
        q = np.array([x, y]) - a
        f = np.clip((q * e).sum(-1) / np.maximum((e * e).sum(-1), EPS), 0.0, 1.0)
        on = a + f[:, None] * e
        k = int(np.argmin(np.linalg.norm(on - [x, y], axis=1)))
        return (float(on[k, 0]), float(on[k, 1]), zc)
    raise TypeError(f"not a zone shape: {shape!r}")


def face_of(shape: Shape, point_m) -> str:
    """The face of a keep-in shape nearest a point inside it (where a predicted path
    leaves it): "ceiling", "floor", or a wall; a box's walls by the compass side they
    face ("north wall"), other walls "wall"."""
    x, y, z = (float(c) for c in point_m)
    if isinstance(shape, Floor):
        return "floor"
    if isinstance(shape, Box):
        h = math.radians(shape.heading_deg)
        qx, qy = x - shape.center_m[0], y - shape.center_m[1]
        along = qx * math.sin(h) + qy * math.cos(h)
        across = qx * math.cos(h) - qy * math.sin(h)
        L, W, H = (s / 2.0 for s in shape.size_m)
        up = z - shape.center_m[2]
        gaps = {"ceiling": H - up, "floor": H + up, "along": L - abs(along),
                "across": W - abs(across)}
        face = min(gaps, key=gaps.__getitem__)
        if face in ("ceiling", "floor"):
            return face
        # The wall's outward normal, as a compass bearing (degrees clockwise from north).
        bearing = shape.heading_deg + (0.0 if face == "along" else 90.0)
        if (along if face == "along" else across) < 0:
            bearing += 180.0
        return f"{_COMPASS[round(bearing / 90.0) % 4]} wall"
    if isinstance(shape, Column):
        side = shape.radius_m - math.hypot(x - shape.center_m[0], y - shape.center_m[1])
    elif isinstance(shape, Prism):
        side = float(_boundary_distance(np.array([x, y]), shape))
    else:
        raise TypeError(f"not a zone shape: {shape!r}")
    gaps = {"ceiling": shape.upper_m - z, "floor": z - shape.lower_m, "wall": side}
    return min(gaps, key=gaps.__getitem__)


_COMPASS = ("north", "east", "south", "west")


def bounds_m(shape: Shape) -> tuple[np.ndarray, np.ndarray]:
    """The shape's axis-aligned bounding box (lo (3,), hi (3,)), for pruning."""
    if isinstance(shape, Floor):
        return np.array([-np.inf, -np.inf, -np.inf]), np.array([np.inf, np.inf, shape.height_m])
    if isinstance(shape, Column):
        cx, cy = shape.center_m
        r = shape.radius_m
        return np.array([cx - r, cy - r, shape.lower_m]), np.array([cx + r, cy + r, shape.upper_m])
    if isinstance(shape, Box):
        h = math.radians(shape.heading_deg)
        L, W, H = (s / 2.0 for s in shape.size_m)
        ex = abs(L * math.sin(h)) + abs(W * math.cos(h))
        ny = abs(L * math.cos(h)) + abs(W * math.sin(h))
        c = np.asarray(shape.center_m, dtype=float)
        return c - [ex, ny, H], c + [ex, ny, H]
    if isinstance(shape, Prism):
        v = np.asarray(shape.vertices_m, dtype=float)
        return (np.array([*v.min(axis=0), shape.lower_m]),
                np.array([*v.max(axis=0), shape.upper_m]))
    raise TypeError(f"not a zone shape: {shape!r}")


# --- many drone-zone tests at once -----------------------------------------------------------


class ShapeTable:
    """Shapes packed by kind into numpy arrays once (a site's zones: per configuration),
    so that many drone-zone tests are solved without touching a shape object: kind[j]
    the kind of shape j, slot[j] its row in that kind's arrays (params[kind])."""

    def __init__(self, shapes):
        self.shapes = list(shapes)
        self.kind = [type(s) for s in self.shapes]
        self.slot = np.zeros(len(self.shapes), dtype=int)
        self.params: dict[type, dict[str, np.ndarray]] = {}
        by_kind: dict[type, list[int]] = {}
        for j, kind in enumerate(self.kind):
            by_kind.setdefault(kind, []).append(j)
        for kind, members in by_kind.items():
            self.slot[members] = np.arange(len(members))
            self.params[kind] = _PACK[kind]([self.shapes[j] for j in members])
        self.kind_of = np.array([_KINDS.index(k) for k in self.kind], dtype=int)


def entry_times_s(shapes, t0, t1, p0, d, grow_h, grow_v, live) -> np.ndarray:
    """Entry times (M,) of M paths into M shapes at once (as entry_time_s each; NaN: no
    entry): path m's pieces from p0[m, k] (M, K, 3) along d[m, k] over [t0[m, k],
    t1[m, k]], widened per piece by grow_h, grow_v (M, K); live (M, K): the pieces that
    can meet the shape at all (padding and pruned pieces are not, and are not solved)."""
    return table_entry_times_s(ShapeTable(shapes), np.arange(len(shapes)), t0, t1, p0, d,
                               grow_h, grow_v, live)


def table_entry_times_s(table: ShapeTable, which, t0, t1, p0, d, grow_h, grow_v, live
                        ) -> np.ndarray:
    """As entry_times_s, path m against the table's shape which[m] (M,). Shapes of one
    kind go through numpy together: one call per kind, not per test."""
    which = np.asarray(which, dtype=int)
    m = len(which)
    u = np.full(t0.shape, np.inf)
    kind_of = table.kind_of[which]
    for k, kind in enumerate(_KINDS):
        rows = np.flatnonzero(kind_of == k)
        if not len(rows):
            continue
        r, piece = np.nonzero(live[rows])  # the live pieces of these rows, flat
        if len(r):
            at = (rows[r], piece)
            u[at] = _BATCH[kind](table.params[kind], table.slot[which[rows[r]]], p0[at],
                                 d[at], grow_h[at], grow_v[at])
    first = np.argmax(np.isfinite(u), axis=1)
    each = np.arange(m)
    uf = u[each, first]
    return np.where(np.isfinite(uf), t0[each, first] + uf * (t1[each, first] - t0[each, first]),
                    np.nan)


def _clip(lo, hi):
    lo, hi = np.maximum(lo, 0.0), np.minimum(hi, 1.0)
    return np.where(lo <= hi, lo, np.inf)


# Each kind: its packed parameters (_PACK), the slot of each piece's shape (L,), pieces
# p0, d (L, 3), their widening gh, gv (L,)) -> the parameter u (L,) of each piece's entry,
# inf for none.


def _pack_floors(shapes):
    return {"height": np.array([s.height_m for s in shapes], dtype=float)}


def _pack_cylinders(shapes):
    return {"center": np.array([s.center_m for s in shapes], dtype=float).reshape(-1, 2),
            "radius": np.array([s.radius_m for s in shapes], dtype=float),
            "lower": np.array([s.lower_m for s in shapes], dtype=float),
            "upper": np.array([s.upper_m for s in shapes], dtype=float)}


def _pack_boxes(shapes):
    h = np.radians([s.heading_deg for s in shapes])
    return {"along": np.column_stack([np.sin(h), np.cos(h)]),
            "across": np.column_stack([np.cos(h), -np.sin(h)]),
            "center": np.array([s.center_m for s in shapes], dtype=float).reshape(-1, 3),
            "half": np.array([s.size_m for s in shapes], dtype=float).reshape(-1, 3) / 2.0}


def _pack_prisms(shapes):
    """Every ring's edges of each polygon, padded to the most edges (edges of no length at
    the first vertex, which meet nothing but that vertex's disk: the polygon's anyway)."""
    edges = [_edges(s) for s in shapes]
    most = max(len(a) for a, _ in edges)

    def padded(points, first):
        return np.concatenate([points, np.repeat(first[None], most - len(points), axis=0)])

    a = np.array([padded(ea, ea[0]) for ea, _ in edges], dtype=float)  # (S, V, 2)
    b = np.array([padded(eb, ea[0]) for ea, eb in edges], dtype=float)
    edge = b - a
    length = np.linalg.norm(edge, axis=-1)  # (S, V)
    t_hat = edge / np.maximum(length, EPS)[..., None]
    return {"a": a, "b": b, "length": length, "t_hat": t_hat,
            "n_hat": np.stack([-t_hat[..., 1], t_hat[..., 0]], axis=-1),
            "lower": np.array([s.lower_m for s in shapes], dtype=float),
            "upper": np.array([s.upper_m for s in shapes], dtype=float)}


def _floors(P, row, p0, d, gh, gv):
    return _clip(*_slab(p0[:, 2], d[:, 2], -np.inf, P["height"][row] + gv))


def _cylinders(P, row, p0, d, gh, gv):
    lo, hi = _disk(p0[:, :2], d[:, :2], P["center"][row], P["radius"][row] + gh)
    zlo, zhi = _slab(p0[:, 2], d[:, 2], P["lower"][row] - gv, P["upper"][row] + gv)
    return _clip(np.maximum(lo, zlo), np.minimum(hi, zhi))


def _boxes(P, row, p0, d, gh, gv):
    along, across = P["along"][row], P["across"][row]
    q = p0 - P["center"][row]
    half = P["half"][row]
    lo = hi = None
    for axis, (qa, da, r) in enumerate((
            ((q[:, :2] * along).sum(-1), (d[:, :2] * along).sum(-1), gh),
            ((q[:, :2] * across).sum(-1), (d[:, :2] * across).sum(-1), gh),
            (q[:, 2], d[:, 2], gv))):
        a, b = _slab(qa, da, -half[:, axis] - r, half[:, axis] + r)
        lo = a if lo is None else np.maximum(lo, a)
        hi = b if hi is None else np.minimum(hi, b)
    return _clip(lo, hi)


def _prisms(P, row, p0, d, gh, gv):
    a, b = P["a"][row], P["b"][row]  # (L, V, 2)
    zlo, zhi = _slab(p0[:, 2], d[:, 2], P["lower"][row] - gv, P["upper"][row] + gv)
    u_from, u_to = np.maximum(zlo, 0.0), np.minimum(zhi, 1.0)
    open_ = u_from <= u_to
    start = p0[:, :2] + np.where(open_, u_from, 0.0)[:, None] * d[:, :2]  # (L, 2)
    x, y = start[:, None, 0], start[:, None, 1]  # (L, 1)
    ay, by = a[..., 1], b[..., 1]
    straddle = (ay > y) != (by > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = a[..., 0] + (y - ay) * (b[..., 0] - a[..., 0]) / (by - ay)
    inside = (straddle & (x < x_cross)).sum(axis=-1) % 2 == 1
    # The capsules: each edge's rectangle (edges with a length) and its first vertex's disk.
    length, t_hat, n_hat = P["length"][row], P["t_hat"][row], P["n_hat"][row]
    q = p0[:, None, :2] - a  # (L, V, 2)
    dk = d[:, None, :2]
    r = np.maximum(gh, 0.0)[:, None]  # (L, 1)
    lo1, hi1 = _slab((q * t_hat).sum(-1), (dk * t_hat).sum(-1), 0.0, length)
    lo2, hi2 = _slab((q * n_hat).sum(-1), (dk * n_hat).sum(-1), -r, r)
    has_length = length > EPS
    lo = np.where(has_length, np.maximum(lo1, lo2), np.inf)
    hi = np.where(has_length, np.minimum(hi1, hi2), -np.inf)
    dlo, dhi = _disk(np.broadcast_to(p0[:, None, :2], q.shape), np.broadcast_to(dk, q.shape),
                     a, np.broadcast_to(r, lo.shape))
    best = np.full(u_from.shape, np.inf)
    for s_, e_ in ((lo, hi), (dlo, dhi)):
        s_ = np.maximum(s_, u_from[:, None])
        e_ = np.minimum(e_, u_to[:, None])
        best = np.minimum(best, np.where(s_ <= e_, s_, np.inf).min(axis=-1))
    return np.where(open_, np.where(inside, u_from, best), np.inf)


_KINDS = (Floor, Column, Box, Prism)
_BATCH = {Floor: _floors, Column: _cylinders, Box: _boxes, Prism: _prisms}
_PACK = {Floor: _pack_floors, Column: _pack_cylinders, Box: _pack_boxes, Prism: _pack_prisms}


def signed_distance_m(shape: Shape, points_m) -> np.ndarray:
    """Each ENU point's (..., 3) distance (m) to the shape: positive outside, negative
    inside (how deep); for judging flown paths."""
    p = np.asarray(points_m, dtype=float)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    if isinstance(shape, Floor):
        return z - shape.height_m
    if isinstance(shape, Box):
        h = math.radians(shape.heading_deg)
        qx, qy = x - shape.center_m[0], y - shape.center_m[1]
        q = np.stack([np.abs(qx * math.sin(h) + qy * math.cos(h)),
                      np.abs(qx * math.cos(h) - qy * math.sin(h)),
                      np.abs(z - shape.center_m[2])], axis=-1)
        over = q - np.asarray(shape.size_m, dtype=float) / 2.0
        outside = np.linalg.norm(np.maximum(over, 0.0), axis=-1)
        return np.where(outside > 0, outside, over.max(axis=-1))
    if isinstance(shape, Column):
        dh = np.hypot(x - shape.center_m[0], y - shape.center_m[1]) - shape.radius_m
    elif isinstance(shape, Prism):
        db = _boundary_distance(p[..., :2], shape)
        dh = np.where(inside_prism(p[..., :2], shape), -db, db)
    else:
        raise TypeError(f"not a zone shape: {shape!r}")
    dz = np.maximum(shape.lower_m - z, z - shape.upper_m)
    outside = np.hypot(np.maximum(dh, 0.0), np.maximum(dz, 0.0))
    return np.where(outside > 0, outside, np.maximum(dh, dz))
