"""Planar paths: geometry, curvature, projection and look-ahead.

A path is a polyline P = {p_1, ..., p_N}, p_i in R^2 (paper, "Problem Statement").
Everything the rest of the package needs from it lives here:

* arc length s_i = sum_{j<i} |p_{j+1} - p_j|  (chord lengths of the polyline);
* heading theta_i, from central differences (one-sided at the ends);
* signed curvature kappa_i from three consecutive points: the Menger curvature
  of the circle through them,

      kappa = 4 * Area(p_{i-1}, p_i, p_{i+1}) / (|a| |b| |c|),

  with the sign of the cross product (positive = turning left). It is *exact* on
  a circle for any spacing and second-order accurate on smooth curves;
* projection of a position onto the path (closest point, arc length, signed
  lateral offset d_err, positive to the left of the path);
* the look-ahead segment P_s of the paper: k points at spacing d starting from the
  closest point, expressed in the vehicle frame.

The paper's random paths are made in `revo_lite.sim.random_paths`.

The functions with a leading batch axis (B, ...) are used by the batch-first
simulator; `Path` wraps them for a single path.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from revo_lite.core.checks import real_array

# A segment shorter than this many units in the last place (ulps) of its coordinates counts
# as a repeated point: its direction would be mostly round-off (1000 ulps: a 1e-3 relative
# error). Relative to the coordinates' *precision*, not their size - 1 m segments at 1e9 m
# from the origin are fine (precision 1.2e-7 m).
REPEATED_POINT_ULPS = 1000.0

# Path coordinates are metres in a local frame, within +-MAX_COORDINATE_M of its origin:
# 1e10 m, a thousand times what any map projection needs (UTM northings reach 1e7 m), where
# float64 still resolves 2e-6 m. Every product the geometry forms (squared distances, cross
# products, the curvature's three-chord product, up to ~1e31) stays far below float64's
# 1.8e308; near 1e154 m they overflow to inf and NaN.
MAX_COORDINATE_M = 1e10

# The share of the deviation limit that rounding one corner of the polyline may take at the
# vehicle's minimum turning radius (`Path.check_min_radius`, condition 2); the rest is left
# for tracking (pure pursuit's own error, speed).
CORNER_DEVIATION_SHARE = 0.5

# ---------------------------------------------------------------------------
# Geometry of one polyline
# ---------------------------------------------------------------------------


def validate_points(points: np.ndarray) -> np.ndarray:
    """Return `points` as a float (N, 2) array or raise ValueError saying what is wrong."""
    pts = real_array("path points", points)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"path points must have shape (N, 2), got {pts.shape}")
    if len(pts) < 3:
        raise ValueError(f"a path needs at least 3 points, got {len(pts)}")
    if not np.all(np.isfinite(pts)):
        raise ValueError("path points contain NaN or inf")
    largest = float(np.abs(pts).max())
    if largest > MAX_COORDINATE_M:
        raise ValueError(
            f"path coordinates must lie within +-{MAX_COORDINATE_M:g} m of the origin (metres "
            f"in a local frame: shift or rescale the path), got {largest:g}"
        )
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    ulp = np.finfo(float).eps * max(1.0, largest)
    repeated = np.flatnonzero(seg <= REPEATED_POINT_ULPS * ulp)
    if len(repeated):
        raise ValueError(f"path has repeated consecutive points at index {int(repeated[0])}")
    return pts


def arc_length(points: np.ndarray) -> np.ndarray:
    """Cumulative chord length s_i, s_0 = 0 [m]."""
    seg = np.linalg.norm(np.diff(points, axis=-2), axis=-1)
    zero = np.zeros(seg.shape[:-1] + (1,))
    return np.concatenate([zero, np.cumsum(seg, axis=-1)], axis=-1)


def heading(points: np.ndarray) -> np.ndarray:
    """Heading theta_i = atan2(dy, dx) of central differences, unwrapped [rad]."""
    d = np.gradient(points, axis=-2)
    return np.unwrap(np.arctan2(d[..., 1], d[..., 0]), axis=-1)


def curvature(points: np.ndarray) -> np.ndarray:
    """Signed Menger curvature at every point [1/m] (ends copy their neighbour).

    For the triangle p_{i-1}, p_i, p_{i+1} with sides a = p_i - p_{i-1},
    b = p_{i+1} - p_i, c = p_{i+1} - p_{i-1}:  kappa_i = 2 (a x b) / (|a| |b| |c|),
    since the triangle area is (a x b) / 2.

    At an exact reversal, p_{i+1} = p_{i-1} (c = 0), the formula is 0/0: there kappa_i is
    its limit along equal chords on a circle, 2 sin(theta / 2) / |a| at turning angle
    theta = pi, i.e. 2 / |a| - the tightest circle through the two points. (No path with a
    reversal can be driven: `Path.check_min_radius` refuses it.)
    """
    a = points[..., 1:-1, :] - points[..., :-2, :]
    b = points[..., 2:, :] - points[..., 1:-1, :]
    c = points[..., 2:, :] - points[..., :-2, :]
    cross = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    len_a, len_c = np.linalg.norm(a, axis=-1), np.linalg.norm(c, axis=-1)
    denom = len_a * np.linalg.norm(b, axis=-1) * len_c
    with np.errstate(divide="ignore", invalid="ignore"):  # c = 0: the other branch
        inner = np.where(len_c > 0, 2.0 * cross / denom, 2.0 / len_a)
    return np.concatenate([inner[..., :1], inner, inner[..., -1:]], axis=-1)


# ---------------------------------------------------------------------------
# Batched queries: points (B, P, 2), s (B, P)
# ---------------------------------------------------------------------------


class PathTable(NamedTuple):
    """What the batched queries read of B polylines of P points, flat (B * P,) in row order:
    the points, their segment vectors p_{i+1} - p_i and squared lengths (0 at each row's last
    point, which starts no segment), the arc lengths, and the arc lengths shifted by a
    per-row offset into one sorted array (one ``searchsorted`` for all rows).

    `path_table` computes it; the queries compute it themselves unless given one. The
    simulator keeps one per set of paths (`DrivingSim.table`), since it queries the same
    paths three times per internal step: the same numbers, computed once instead of at every
    query (a 5-seed evaluation on 300 paths 1.38x faster, docs/benchmarks.md). The scalar
    simulator reads its lists from it too (`single.PathLists`)."""

    x: np.ndarray  # (B * P,) points [m]
    y: np.ndarray
    seg_x: np.ndarray  # (B * P,) segment vectors [m]
    seg_y: np.ndarray
    seg_len2: np.ndarray  # (B * P,) their squared lengths [m^2]
    s: np.ndarray  # (B * P,) arc lengths [m]
    sorted_s: np.ndarray  # (B * P,) s + row_offset, increasing over all rows
    row_offset: np.ndarray  # (B, 1) each row's shift [m]


def path_table(points: np.ndarray, s: np.ndarray) -> PathTable:
    """The `PathTable` of polylines `points` (B, P, 2) with arc lengths `s` (B, P)."""
    n_batch = s.shape[0]
    seg = np.zeros_like(points)
    seg[:, :-1] = points[:, 1:] - points[:, :-1]
    seg_x, seg_y = seg[..., 0], seg[..., 1]
    # Each row's arc lengths shifted past the previous row's, so that all rows are one
    # increasing array.
    span = s[:, -1:] - s[:, :1] + 1.0
    row_offset = np.arange(n_batch)[:, None] * (span.max() + 1.0)
    return PathTable(
        points[..., 0].ravel(), points[..., 1].ravel(), seg_x.ravel(), seg_y.ravel(),
        (seg_x * seg_x + seg_y * seg_y).ravel(), s.ravel(), (s + row_offset).ravel(), row_offset,
    )  # fmt: skip


def interpolate_along(
    points: np.ndarray, s: np.ndarray, s_query: np.ndarray, table: PathTable | None = None
) -> np.ndarray:
    """Points at arc lengths `s_query` (B, Q) on each of B polylines -> (B, Q, 2).

    Linear interpolation on the polyline; beyond either end the first/last
    segment is extended in a straight line (so a look-ahead never collapses).
    `table`: these paths' `path_table`, if kept (the same result).
    """
    n_batch, n_pts = s.shape
    table = path_table(points, s) if table is None else table
    # One searchsorted for all rows, each shifted into its own range.
    shifted = (s_query + table.row_offset).ravel()
    idx = np.searchsorted(table.sorted_s, shifted, side="right").reshape(s_query.shape)
    idx = idx - np.arange(n_batch)[:, None] * n_pts - 1
    idx = np.clip(idx, 0, n_pts - 2)
    rows = np.arange(n_batch)[:, None]
    s0, s1 = s[rows, idx], s[rows, idx + 1]
    w = ((s_query - s0) / (s1 - s0))[..., None]
    return points[rows, idx] * (1.0 - w) + points[rows, idx + 1] * w


def project(
    points: np.ndarray,
    s: np.ndarray,
    xy: np.ndarray,
    hint: np.ndarray | None = None,
    window: int = 80,
    reach_m: tuple[float, float] | None = None,
    table: PathTable | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closest point of each of B polylines to positions `xy` (B, 2).

    Returns (s_closest (B,), lateral offset (B,), segment index (B,)). The
    lateral offset is signed: positive when `xy` lies left of the path direction.
    With `hint` (the previous segment index) only `window` points around it are
    searched, which keeps the batched simulator O(B) per step; the search
    window runs from hint - window//4 to hint + window. With `reach_m` = (behind, ahead)
    as well, only the segments of the window that overlap the arc lengths from
    s[hint] - behind to s[hint] + ahead are searched: a window counted in points reaches
    further on a coarsely sampled path, up to a later pass of a path that crosses itself.
    `table`: these paths' `path_table`, if kept (the same result).
    """
    n_batch, n_pts = s.shape
    table = path_table(points, s) if table is None else table
    if hint is None:
        cand = np.broadcast_to(np.arange(n_pts - 1), (n_batch, n_pts - 1))
    else:
        start = np.clip(np.asarray(hint) - window // 4, 0, max(0, n_pts - 1 - window))
        cand = np.minimum(start[:, None] + np.arange(window), n_pts - 2)
    # Flat indices into the table's (B * n_pts,) arrays: a cheap 1-D gather of the candidates.
    flat = cand + (n_pts * np.arange(n_batch))[:, None]
    ax, ay = table.x[flat], table.y[flat]  # segment starts a (B, W)
    sx, sy = table.seg_x[flat], table.seg_y[flat]  # segment vectors b - a
    rx, ry = xy[:, :1] - ax, xy[:, 1:] - ay  # from a to the query point
    seg_len2 = table.seg_len2[flat]
    # Foot of the perpendicular a + t (b - a), t clipped to the segment.
    t = np.clip((rx * sx + ry * sy) / seg_len2, 0.0, 1.0)
    dx, dy = rx - t * sx, ry - t * sy
    dist2 = dx * dx + dy * dy
    if hint is not None and reach_m is not None:
        behind, ahead = reach_m
        s_flat = table.s
        s_hint = s_flat[np.asarray(hint) + n_pts * np.arange(n_batch)][:, None]
        outside = (s_flat[flat] > s_hint + ahead) | (s_flat[flat + 1] < s_hint - behind)
        if outside.any():  # (never on the 1 m random paths: their window is 4 m + 12 m)
            dist2 = np.where(outside, np.inf, dist2)
    # The closest segment of each row, as flat indices into the (B, W) arrays.
    best = np.argmin(dist2, axis=1) + cand.shape[1] * np.arange(n_batch)

    def pick(arr: np.ndarray) -> np.ndarray:  # arr[row, best[row]] for every row
        return arr.ravel()[best]

    i = pick(cand)
    # The signed side from the cross product (b - a) x (q - a); the distance itself is the
    # true one, also beyond the last point where the closest point is the end (t = 1).
    cross = pick(sx) * pick(ry) - pick(sy) * pick(rx)
    d = np.sqrt(pick(dist2))
    lateral = np.where(cross >= 0, d, -d)
    s_flat = table.s
    i_flat = i + n_pts * np.arange(n_batch)
    s_closest = s_flat[i_flat] + pick(t) * (s_flat[i_flat + 1] - s_flat[i_flat])
    return s_closest, lateral, i


def to_vehicle_frame(points: np.ndarray, xy: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Express world points (B, Q, 2) in the frames of vehicles at xy (B, 2), yaw (B,).

    p_vehicle = R(-yaw) (p - q): x forward, y to the left.
    """
    d = points - xy[:, None, :]
    c, sn = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    return np.stack([c * d[..., 0] + sn * d[..., 1], -sn * d[..., 0] + c * d[..., 1]], axis=-1)


# ---------------------------------------------------------------------------
# A single path
# ---------------------------------------------------------------------------


class Path:
    """A planar path with arc length, heading and curvature.

    >>> import numpy as np
    >>> t = np.linspace(0, np.pi, 50)
    >>> p = Path(np.c_[10 * np.cos(t), 10 * np.sin(t)])
    >>> round(float(p.curvature[10]), 6)
    0.1
    """

    def __init__(self, points: np.ndarray, min_radius_m: float | None = None) -> None:
        self.points = validate_points(points)
        self.points.setflags(write=False)
        self.s = arc_length(self.points)
        self.heading = heading(self.points)
        self.curvature = curvature(self.points)
        if min_radius_m is not None:
            self.check_min_radius(min_radius_m)

    def check_min_radius(self, min_radius_m: float, deviation_limit_m: float = 2.0) -> Path:
        """The path itself if a vehicle with minimum turning radius `min_radius_m` (L /
        tan(delta_max)) and deviation limit `deviation_limit_m` can drive it, else ValueError
        naming the point, its turning angle and the radius needed vs available. This is the
        package's one feasibility check (custom env paths, evaluation, `random_path`).

        It reads every interior point i by its turning angle theta_i in [0, pi] (the angle
        between the segments a = p_i - p_{i-1} and b = p_{i+1} - p_i, atan2(|a x b|, a . b):
        defined for any two non-zero segments, so no 0/0 and no NaN) and the spacing
        ds_i = (|a| + |b|) / 2. Two conditions:

        1. Radius: the circle through p_{i-1}, p_i, p_{i+1} has radius
           R_i = ds_i / (2 sin(theta_i / 2)) (equal chords ds subtend the central angle
           theta), which must be >= min_radius_m. This is the Menger radius of the three
           points (exactly for equal chords, to second order in their difference otherwise),
           computed from the angle; Menger's own formula is 0/0 = NaN for a reversal and
           calls a reversal with unequal legs straight (its three points are collinear).
        2. Corner: the polyline itself is the road (the simulator follows it and measures
           the deviation to it), and at p_i its heading jumps by theta_i. A vehicle that
           turns no tighter than R = min_radius_m rounds that corner on the arc tangent to
           both segments, whose middle is R (1 - cos(theta_i / 2)) from them. That must not
           take more than CORNER_DEVIATION_SHARE (half) of `deviation_limit_m` (the rest is
           for tracking), i.e. the radius needed to round the corner within the share,
           share * d_max / (1 - cos(theta_i / 2)), must be >= min_radius_m. A reversal
           (theta = 180 deg) needs R <= 1 m, a 90-degree corner R <= 3.41 m, so both are
           refused for the paper's 4.28 m; a circle of radius 4.28 m passes up to ~5.5 m
           spacing (80 degrees a point), the random paths' 1 m at radius >= 10 m turn
           0.1 rad (0.05 m).
        """
        a = self.points[1:-1] - self.points[:-2]
        b = self.points[2:] - self.points[1:-1]
        cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
        dot = a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]
        theta = np.arctan2(np.abs(cross), dot)  # turning angle in [0, pi], never NaN
        ds = 0.5 * (np.linalg.norm(a, axis=1) + np.linalg.norm(b, axis=1))
        half_sin = np.sin(0.5 * theta)
        # 1. R_i >= R_min as ds >= 2 R_min sin(theta / 2): no division (theta = 0 is straight).
        too_sharp = 2.0 * min_radius_m * half_sin > ds * (1.0 + 1e-6)
        # 2. share * d_max >= R_min (1 - cos(theta / 2)); 1 - cos(x) = 2 sin^2(x / 2) is exact
        #    for small angles too.
        sag = 2.0 * np.sin(0.25 * theta) ** 2  # 1 - cos(theta / 2)
        allowed = CORNER_DEVIATION_SHARE * deviation_limit_m
        corner = min_radius_m * sag > allowed * (1.0 + 1e-6)
        bad = np.flatnonzero(too_sharp | corner)
        if len(bad):
            j = int(bad[0])
            i, angle = j + 1, math.degrees(float(theta[j]))
            if corner[j]:
                need = allowed / float(sag[j])
                raise ValueError(
                    f"path has a corner at point {i}: it turns by {angle:.1f} deg; rounding it "
                    f"within {allowed:.2f} m of the path (half the deviation limit) needs a "
                    f"turning radius of at most {need:.2f} m, the vehicle's minimum turning "
                    f"radius is {min_radius_m:.2f} m"
                )
            radius = float(ds[j]) / (2.0 * float(half_sin[j]))
            raise ValueError(
                f"path is sharper than the minimum turning radius {min_radius_m:.2f} m at "
                f"point {i}: it turns by {angle:.1f} deg over segments of {float(ds[j]):.2f} m, "
                f"which needs a radius of {radius:.2f} m"
            )
        return self

    def __len__(self) -> int:
        return len(self.points)

    @property
    def length_m(self) -> float:
        return float(self.s[-1])

    def resample(self, spacing_m: float) -> Path:
        """The same path with points every `spacing_m` metres of arc length."""
        if not spacing_m > 0 or not math.isfinite(spacing_m):
            raise ValueError(f"spacing must be positive, got {spacing_m}")
        n = int(math.floor(self.length_m / spacing_m + 1e-9)) + 1
        if n < 3:
            raise ValueError(f"path of {self.length_m:.2f} m is too short for spacing {spacing_m}")
        s_new = np.arange(n) * spacing_m
        pts = interpolate_along(self.points[None], self.s[None], s_new[None])[0]
        return Path(pts)

    def project(self, xy: np.ndarray) -> tuple[float, float]:
        """(arc length of the closest point, signed lateral offset) of position `xy`."""
        s, lat, _ = project(self.points[None], self.s[None], np.asarray(xy, float)[None])
        return float(s[0]), float(lat[0])

    def points_at(self, s_query: np.ndarray) -> np.ndarray:
        """World points at arc lengths `s_query` (straight extension beyond the ends)."""
        q = np.atleast_1d(np.asarray(s_query, float))
        return interpolate_along(self.points[None], self.s[None], q[None])[0]

    def lookahead(
        self, xy: np.ndarray, yaw: float, n_points: int = 25, spacing_m: float = 1.0
    ) -> np.ndarray:
        """The paper's P_s: `n_points` points `spacing_m` apart from the closest point,
        in the vehicle frame (x forward, y left) -> (n_points, 2)."""
        s0, _ = self.project(xy)
        pts = self.points_at(s0 + spacing_m * np.arange(n_points))
        return to_vehicle_frame(pts[None], np.asarray(xy, float)[None], np.array([yaw]))[0]
