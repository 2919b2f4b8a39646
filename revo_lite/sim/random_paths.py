"""The paper's random paths: "smoothly connected short path segments of random length
and curvature" (paper, sec. III), never sharper than a minimum radius, with clothoid
transitions so that curvature (not just heading) is continuous.

A curvature profile kappa(s) is drawn (piecewise-constant targets, then rate-limited:
`random_curvature_profile`), integrated into points (`path_from_curvature`) and wrapped
as a `revo_lite.sim.paths.Path` (`random_path`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from revo_lite.core.checks import POSITIVE, UNIT_INTERVAL, Range, check_fields
from revo_lite.sim.paths import Path

MAX_PATH_LENGTH_M = 10_000.0  # 10 km = 333 s at v_max: far beyond an episode; bounds memory
MIN_SPACING_M = 0.01  # 1 cm: finer is pointless for a 5 m vehicle and costs memory
# Points at most 0.5 rad of heading apart on the sharpest curve (spacing <= 0.5 min_radius):
# a coarser polyline no longer describes the curve (its chords cut it by up to 3 %).
MAX_TURN_PER_POINT_RAD = 0.5
FINE_STEP_M = 0.05  # the curvature profile is integrated at most this far apart


@dataclass(frozen=True)
class PathConfig:
    """Settings of the random path generator (lengths in m, curvature in 1/m)."""

    length_m: float = 650.0  # 20 s at v_max = 30 m/s is 600 m, plus look-ahead and margin
    spacing_m: float = 1.0  # point spacing of the generated path
    segment_min_m: float = 10.0  # shortest segment of constant curvature
    segment_max_m: float = 60.0  # longest segment
    min_radius_m: float = 10.0  # sharpest curve; must be >= the vehicle's min turning radius
    max_radius_m: float = 300.0  # gentlest curve; radii are drawn log-uniformly in between
    straight_prob: float = 0.2  # probability that a segment is straight
    # Max d(kappa)/ds of the clothoid transitions [1/m^2]: entering a 20 m radius takes
    # 25 m, a transition length typical of road design (and gentle enough for the roll
    # dynamics); 0.01 made VOD's quasi-static model fail on most paths.
    curvature_rate_per_m2: float = 0.002

    def __post_init__(self) -> None:
        check_fields(
            self,
            {
                "length_m": Range(0.0, MAX_PATH_LENGTH_M, low_open=True),
                "segment_min_m": POSITIVE,
                "min_radius_m": POSITIVE,
                "straight_prob": UNIT_INTERVAL,
                "curvature_rate_per_m2": POSITIVE,
            },
        )
        # Ranges that depend on the fields checked above.
        max_spacing = MAX_TURN_PER_POINT_RAD * self.min_radius_m
        check_fields(
            self,
            {
                "segment_max_m": Range(self.segment_min_m, math.inf),
                "max_radius_m": Range(self.min_radius_m, math.inf),
                "spacing_m": Range(MIN_SPACING_M, max_spacing),
            },
        )


def random_curvature_profile(
    rng: np.random.Generator, length_m: float, config: PathConfig, ds: float
) -> np.ndarray:
    """Curvature kappa(s) sampled every `ds`: piecewise constant targets joined by
    linear ramps of slope <= curvature_rate (clothoids), so kappa is continuous."""
    n = int(math.ceil(length_m / ds)) + 1
    targets = np.empty(n)
    i = 0
    while i < n:
        seg_len = rng.uniform(config.segment_min_m, config.segment_max_m)
        if rng.random() < config.straight_prob:
            k = 0.0
        else:
            radius = math.exp(
                rng.uniform(math.log(config.min_radius_m), math.log(config.max_radius_m))
            )
            k = rng.choice([-1.0, 1.0]) / radius
        j = min(n, i + max(1, int(round(seg_len / ds))))
        targets[i:j] = k
        i = j
    # Rate-limit the piecewise-constant targets: kappa follows them with bounded slope.
    return rate_limited(targets, config.curvature_rate_per_m2 * ds)


def rate_limited(targets: np.ndarray, step: float) -> np.ndarray:
    """kappa_0 = target_0,  kappa_i = kappa_{i-1} + clip(target_i - kappa_{i-1}, -step, step).

    Computed run by run of a constant target T (a path has a few dozen, each hundreds of
    samples long), with the same floating-point operations in the same order as the
    element-by-element loop, so bitwise its numbers (tests/test_paths.py): while
    |T - kappa| > step the recursion adds +-step, a running sum (np.add.accumulate sums
    sequentially, like the loop); from the first sample within one step of T it adds
    T - kappa until that no longer changes kappa.
    """
    kappa = np.empty(len(targets))
    kappa[0] = x = float(targets[0])
    changes = (np.flatnonzero(targets[1:] != targets[:-1]) + 1).tolist()
    for start, end in zip([1, *changes], [*changes, len(targets)], strict=True):
        if start == end:  # one sample: nothing follows it
            continue
        t, i = float(targets[start]), start
        if abs(t - x) > step:  # the ramp: as many steps of +-step as the loop would take
            s = math.copysign(step, t - x)
            ramp = np.add.accumulate(np.concatenate([[x], np.full(end - start, s)]))
            before = ramp[:-1]  # kappa before each step
            ramping = (t - before > step) if s > 0 else (t - before < -step)
            taken = end - start if ramping.all() else int(np.argmin(ramping))
            kappa[start : start + taken] = ramp[1 : taken + 1]
            i, x = start + taken, float(ramp[taken])
        while i < end:  # within one step of T: x + (T - x) reaches T (or a neighbour)
            x_new = x + (t - x)
            kappa[i] = x_new
            i += 1
            if x_new == x:
                kappa[i:end] = x
                break
            x = x_new
    return kappa


def path_from_curvature(kappa: np.ndarray, ds: float) -> np.ndarray:
    """Integrate theta' = kappa, (x', y') = (cos theta, sin theta) from the origin.

    Heading by the trapezoidal rule, position with the midpoint heading of each
    step (both second order), starting at (0, 0) heading along +x.
    """
    theta = np.concatenate([[0.0], np.cumsum(0.5 * (kappa[1:] + kappa[:-1]) * ds)])
    mid = 0.5 * (theta[1:] + theta[:-1])
    xy = np.cumsum(np.c_[np.cos(mid), np.sin(mid)] * ds, axis=0)
    return np.vstack([[0.0, 0.0], xy])


def random_path(
    rng: np.random.Generator,
    length: float | None = None,
    config: PathConfig | None = None,
    min_turn_radius_m: float | None = None,
) -> Path:
    """A random, kinematically feasible path at least `length` metres long (paper, sec. III).

    Segments of random length and curvature (straight with probability
    `straight_prob`, otherwise radius log-uniform in [min_radius, max_radius],
    random sign) are joined by clothoid transitions. The curvature profile is
    integrated with a step ds = spacing / m (m = ceil(spacing / 0.05)) and every
    m-th point is kept, so every point of the path lies *on* the integrated curve.

    Not sharper than `min_radius_m`, by construction: the integrated polyline turns
    by at most kappa_max ds per step, so its vertices lie on or outside circles of
    radius ds / (2 sin(kappa_max ds / 2)) > 1 / kappa_max, and the Menger curvature
    of any three of them is at most kappa_max (interpolating *between* the fine
    points instead would put points off the curve: 3.8 % of random valid
    configurations then come out up to 1 % sharper than asked for, e.g. spacing
    0.17 m, seed 130).
    The check at the end guards that argument (ValueError, never an `assert`, which
    ``python -O`` strips). If `min_turn_radius_m` (the vehicle's) is given, the
    generator refuses settings sharper than it.
    """
    config = config or PathConfig()
    if length is None:
        length = config.length_m
    else:
        length = Range(0.0, MAX_PATH_LENGTH_M, low_open=True).check("random_path length", length)
    if min_turn_radius_m is not None and config.min_radius_m < min_turn_radius_m:
        raise ValueError(
            f"PathConfig.min_radius_m = {config.min_radius_m} m is sharper than the "
            f"vehicle's minimum turning radius {min_turn_radius_m:.2f} m"
        )
    h = config.spacing_m
    m = max(1, math.ceil(h / FINE_STEP_M - 1e-9))
    ds = h / m
    # Chords of h metres of arc are shorter on curves, by at most (h kappa_max)^2 / 24
    # (Schur's comparison theorem: the circle of the sharpest allowed curve is the worst
    # case); enough points that the polyline is still `length` long.
    shortening = 1.0 - (h / config.min_radius_m) ** 2 / 24.0
    n_points = max(3, math.ceil(length / (h * shortening) - 1e-9) + 1)  # a Path needs 3
    n_fine = (n_points - 1) * m + 1
    kappa = random_curvature_profile(rng, (n_fine - 1) * ds, config, ds)[:n_fine]
    path = Path(path_from_curvature(kappa, ds)[::m])
    k_max = float(np.max(np.abs(path.curvature)))
    # Allowed: the Menger estimator's own round-off. The coordinates carry ~eps |x| of error,
    # the cross product of two near-parallel chords of length h turns that into ~eps |x| / h^2
    # of curvature (measured: 1.3e-9 relative at h = 0.01 m, R = 90 m).
    roundoff = 16.0 * np.finfo(float).eps * max(1.0, float(np.abs(path.points).max())) / h**2
    if k_max > (1.0 + 1e-9) / config.min_radius_m + roundoff:
        raise ValueError(
            f"random_path: with PathConfig.spacing_m = {h} m the path came out sharper than "
            f"PathConfig.min_radius_m = {config.min_radius_m} m (radius {1 / k_max:.4f} m)"
        )
    return path
