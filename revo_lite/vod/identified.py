"""The identified VOD (`VODConfig.identified()`): the paper's VOD with two of its
assumptions replaced by what the simulated vehicle shows. Both are `VODConfig` options,
off by default (the paper's VOD, bit for bit); `VODConfig.identified()` turns both on.

1. **A plan that ends beyond P_s** (`VODConfig.beyond_horizon_m` = d > 0,
   `end_speed_beyond_horizon`): the plan over P_s no longer ends at v_end but at the
   speed from which the vehicle can still stop within d metres *beyond* P_s's last
   point, b_end = max(v_end^2, 2 a_brake d) (b = v^2), never above the limit curve
   there. Why that is safe on the paths this package drives: the random path
   generator (`revo_lite.sim.random_paths`) changes curvature at most at rate
   c = `PathConfig.curvature_rate_per_m2` (0.002 1/m^2). If the last point is on a
   straight (kappa_end = 0), the road s metres further curves at most c s, and braking
   from b_end to a stop over those d metres keeps b(s) = 2 a (d - s); its lateral
   demand b(s) c s peaks at s = d / 2 at a c d^2 / 2 = 2.6 m/s^2 for d = 20 m, below
   every lateral limit at those speeds (a_safe >= 3.7 m/s^2 below sqrt(2 a d) = 16.2
   m/s in the identified table): there is always a safe continuation, and the next plan
   (0.2 s later, a look-ahead further) starts from a feasible state. With curvature
   at the end the plan ends at most at the limit speed there, and the worst road
   bends on at rate c while the vehicle brakes; from |kappa_end| >=
   sqrt(a_lat c / (2 a_brake)) (0.027 1/m for a_lat = 4.8 m/s^2) braking sheds the
   lateral demand faster than the road adds it. In between the worst case exceeds the
   limit briefly: with the identified table by up to 9 % (kappa_end = 0.014 1/m, 3 m
   beyond P_s at 14.8 m/s: 4.58 m/s^2 against a_safe 4.20; a brute-force search over
   kappa_end and the braking distance), inside the table's own 15 % roll margin. So
   this is an assumption about the roads, not a guarantee of the model: the generator's
   curvature rate (a clothoid no sharper than road design asks) holds beyond the
   look-ahead, and the lateral limit's margin absorbs the rest; the measured failure
   rates (`benchmarks/studies/room_identified_vod.py`) are the check. On a real road
   with an unannounced hairpin it is not safe.

2. **A speed-dependent lateral limit** (`VODConfig.lateral_limit_mps2`,
   `lateral_speed_limit`): a_safe(v), knots ((speed m/s, a_safe m/s^2), ...), piecewise
   linear in the speed, constant beyond the first and last knot, not rising with speed
   (`check_lateral_limit`). When set it replaces the flat margin's three lateral limits:
   v_lim(kappa) = the largest v with v^2 |kappa| <= a_safe(v); `lateral_margin` must then
   be 0, as it no longer applies. Identified from the simulator's closed-loop response
   by `benchmarks/studies/identify_lateral_limit.py` (steady roll plus the overshoot on
   curve entries, which grows with speed), instead of one margin for every speed
   (`IDENTIFIED_LATERAL_LIMIT`).
"""

from __future__ import annotations

import numpy as np

from revo_lite.core.checks import Range

# The physical ranges of VOD's settings, checked by VODConfig. Far beyond them the plan's
# squares and products overflow float64: v_end near 1e154 m/s gave an OverflowError in the
# controller, a_safe near 1e154 m/s^2 a speed limit that collapsed to 0 on curves
# (`lateral_speed_limit`'s m^2 + 4 |kappa| c overflowed).
# Speeds (v_end, the table's knots) [m/s]: above any ground vehicle's, the land speed record
# being 341 m/s (ThrustSSC, 1997).
MAX_SPEED_MPS = 400.0
# Lateral accelerations (the table's a_safe) [m/s^2]: up to about 10 g, beyond any tyre's
# grip (racing cars with aerodynamic downforce reach 5-6 g); at least 1/1000 g (below it the
# speed limits, sqrt(a_safe / |kappa|), and their squares fall into float64's subnormals).
MIN_LATERAL_ACCEL_MPS2, MAX_LATERAL_ACCEL_MPS2 = 0.01, 100.0
# The table's knots are at least this far apart [m/s], so that a_safe's slope between two
# knots stays a physical number (at most 1e4 m/s^2 per m/s) instead of overflowing.
MIN_KNOT_SPACING_MPS = 0.01
MAX_KNOTS = 1000  # each knot is one pass over the look-ahead in every control step
SPEED_RANGE = Range(0.0, MAX_SPEED_MPS)

# The identified VOD (`VODConfig.identified`). Produced by
# benchmarks/studies/identify_lateral_limit.py (its printed table, frozen here; re-run it
# after changing the vehicle, the pursuit or the path generator).
IDENTIFIED_BEYOND_HORIZON_M = 20.0  # d of option 1
# a_safe(v): constant-speed drives through the generator's sharpest curve entries and
# reversals, peak roll <= 85 % of the 4 deg limit (the script's docstring says why 85 %).
# Below 8 m/s it stays 5.6 (constant before the first knot); the paper VOD's flat margin is
# 0.7 * 6.515 = 4.56 m/s^2 at every speed.
IDENTIFIED_LATERAL_LIMIT: tuple[tuple[float, float], ...] = (
    (8.0, 5.60),
    (10.0, 5.40),
    (12.0, 5.00),
    (14.0, 4.50),
    (16.0, 3.80),
    (18.0, 3.50),
    (20.0, 3.40),
    (22.0, 3.30),
    (24.0, 3.20),
    (26.0, 3.00),
    (28.0, 2.90),
    (30.0, 2.70),
)


def end_speed_beyond_horizon(v_end_mps: float, a_brake_mps2: float, d_m: float) -> float:
    """Option 1's end speed at P_s's last point (before the limit curve there caps it):
    the speed that still stops within `d_m` metres, sqrt(max(v_end^2, 2 a_brake d))."""
    return float(np.sqrt(max(v_end_mps**2, 2.0 * a_brake_mps2 * d_m)))


def lateral_speed_limit(
    curvature: np.ndarray, knots: tuple[tuple[float, float], ...]
) -> np.ndarray:
    """v_lim(kappa) [m/s] under a speed-dependent lateral limit a_safe(v): the largest v
    with v^2 |kappa| <= a_safe(v) (inf on a straight).

    a_safe is piecewise linear through `knots` = ((v_0, a_0), (v_1, a_1), ...), speeds
    increasing, and constant beyond the first and the last knot. It must not rise with
    speed (`VODConfig` checks), so g(v) = v^2 |kappa| - a_safe(v) rises with v and crosses
    0 once: in the segment [v_j, v_j+1] with g(v_j) <= 0 < g(v_j+1), where a_safe =
    a_j + m (v - v_j) (slope m <= 0) and the crossing is the root of |kappa| v^2 - m v - c
    = 0, c = a_j - m v_j > 0:  v = 2 c / (sqrt(m^2 + 4 |kappa| c) - m)  (the usual
    formula rearranged: no cancellation for small kappa). Before the first knot and
    after the last, a_safe is constant: v = sqrt(a / |kappa|).
    """
    kappa = np.abs(np.asarray(curvature, dtype=float))
    v_knot = np.array([v for v, _ in knots])
    a_knot = np.array([a for _, a in knots])
    with np.errstate(divide="ignore", over="ignore"):
        inv_k = np.where(kappa > 0, 1.0 / kappa, np.inf)
    # How many knots lie at or below the limit (g <= 0 there): 0 .. len(knots).
    below = np.sum(kappa[..., None] * v_knot**2 <= a_knot, axis=-1)
    v_lim = np.sqrt(a_knot[-1] * inv_k)  # all knots below: beyond the last one
    v_lim = np.where(below == 0, np.sqrt(a_knot[0] * inv_k), v_lim)  # before the first
    for j in range(len(knots) - 1):  # the crossing in segment j
        m = (a_knot[j + 1] - a_knot[j]) / (v_knot[j + 1] - v_knot[j])
        c = a_knot[j] - m * v_knot[j]
        with np.errstate(divide="ignore", invalid="ignore"):  # (kappa = 0, m = 0: not used)
            root = 2.0 * c / (np.sqrt(m * m + 4.0 * kappa * c) - m)
        v_lim = np.where(below == j + 1, root, v_lim)
    return v_lim


def check_lateral_limit(knots) -> tuple[tuple[float, float], ...]:
    """The knots of a lateral limit as a tuple of (speed, a_safe) float pairs, or ValueError:
    1 to MAX_KNOTS knots, speeds in [0, MAX_SPEED_MPS] increasing by at least
    MIN_KNOT_SPACING_MPS, a_safe in [MIN_LATERAL_ACCEL_MPS2, MAX_LATERAL_ACCEL_MPS2] and not
    rising."""
    where = "VODConfig.lateral_limit_mps2"
    if isinstance(knots, str | bytes) or not hasattr(knots, "__len__") or len(knots) == 0:
        raise ValueError(f"{where} must be a non-empty sequence of (speed, a_safe), got {knots!r}")
    if len(knots) > MAX_KNOTS:
        raise ValueError(f"{where} must have at most {MAX_KNOTS} knots, got {len(knots)}")
    accel = Range(MIN_LATERAL_ACCEL_MPS2, MAX_LATERAL_ACCEL_MPS2)
    table = []
    for i, knot in enumerate(knots):
        if isinstance(knot, str | bytes) or not hasattr(knot, "__len__") or len(knot) != 2:
            raise ValueError(f"{where}[{i}] must be a pair (speed m/s, a_safe m/s^2), got {knot!r}")
        v = SPEED_RANGE.check(f"{where}[{i}] speed", knot[0])
        a = accel.check(f"{where}[{i}] a_safe", knot[1])
        if table and v < table[-1][0] + MIN_KNOT_SPACING_MPS:
            raise ValueError(
                f"{where}: speeds must increase by at least {MIN_KNOT_SPACING_MPS} m/s, got {v} "
                f"after {table[-1][0]}"
            )
        if table and a > table[-1][1]:
            raise ValueError(
                f"{where}: a_safe must not rise with speed, got {a} at {v} m/s after "
                f"{table[-1][1]} at {table[-1][0]} m/s"
            )
        table.append((v, a))
    return tuple(table)
