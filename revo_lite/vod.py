"""VOD: Velocity Optimisation using Direct computation (the paper's baseline).

Section "Computing the Time optimal Velocity Profile" of the paper, after
Shiller & Lu (1992) and Bobrow, Dubowsky & Gibson (1985). Three steps:

1. **Velocity limit curve.** Under VOD's simplified model - a rigid body moving
   exactly on the path, quasi-static - each dynamic constraint caps the speed
   at a path point with curvature kappa (lateral acceleration a_y = v^2 |kappa|):

   ===========  ==============================  ===================================
   constraint   condition                        speed limit
   ===========  ==============================  ===================================
   sliding      a_y <= mu g                      sqrt(mu g / |kappa|)
   rollover     a_y <= g t / (2 h)               sqrt(g t / (2 h |kappa|))
   contact      v^2 kappa_v <= g  (crests)       sqrt(g / kappa_v); none on flat ground
   roll limit   phi = G_phi a_y <= alpha_max     sqrt(alpha_max / (G_phi |kappa|))
   speed        v <= v_max                       v_max
   ===========  ==============================  ===================================

   with G_phi the steady-state roll gradient (`VehicleParams`). The velocity
   limit is the pointwise minimum; `limit_terms` shows every term.

2. **Time-optimal profile.** With b = v^2, a constant acceleration a over a
   segment of length ds changes b by 2 a ds, so the problem

       maximise sum_i b_i   s.t.  b_i <= v_limit_i^2,  b_0 = v_start^2,
                                  b_{N-1} <= v_end^2,
                                  -2 a_brake ds_i <= b_{i+1} - b_i <= 2 a_accel ds_i

   is a linear program. Its unique maximal solution is the bang-bang profile:
   integrate *backward* from the end with maximum braking, never above the limit
   curve, then *forward* from v_start with maximum acceleration, never above the
   backward curve. Every point is as high as any feasible profile allows there,
   so it also minimises travel time.

3. **Receding horizon controller.** Every control step (0.2 s), compute the
   profile over the look-ahead segment P_s (25 points, 1 m apart) from the current
   speed to v_end = 0 at the end of P_s, and command the throttle that realises
   the profile's initial acceleration, tau = a_0 / a_max.

**The identified VOD** (`VODConfig.identified()`, off by default) changes two of these
assumptions, both documented at `VODConfig`: the lateral limits become one speed-dependent
limit a_safe(v) identified from the simulator (`lateral_speed_limit`), and the plan ends
not at v_end = 0 but at the speed that still stops within 20 m beyond P_s.

**Two forms of step 2.** `optimal_velocity_profile` below is the one to read: one loop
backward, one forward, exactly the passes above. The controller runs the same passes for
a whole batch of vehicles without a loop, `revo_lite.vod_batch.optimal_velocity_profile_batch`
(running minima; one 1000-point profile in 60 us instead of 0.65 ms, docs/benchmarks.md).
`tests/test_vod.py`
(`test_batch_version_equals_the_readable_version`) checks that the two agree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from revo_lite.core.checks import NON_NEGATIVE, POSITIVE, Range, check_fields
from revo_lite.sim.params import G, VehicleParams
from revo_lite.sim.paths import curvature as menger_curvature
from revo_lite.vod_batch import optimal_velocity_profile_batch

# ---------------------------------------------------------------------------
# 1. Velocity limit curve
# ---------------------------------------------------------------------------

LIMIT_NAMES = ("sliding", "rollover", "contact", "roll_limit", "v_max")
# With a speed-dependent lateral limit (VODConfig.lateral_limit_mps2) in place of the three
# lateral terms:
IDENTIFIED_LIMIT_NAMES = ("identified", "contact", "v_max")


def limit_terms(
    curvature: np.ndarray,
    params: VehicleParams,
    vertical_curvature: np.ndarray | float = 0.0,
    lateral_margin: float = 0.0,
    lateral_limit_mps2: tuple[tuple[float, float], ...] | None = None,
) -> dict[str, np.ndarray]:
    """Speed limit of each constraint at each point [m/s] (inf where it never binds).

    `lateral_margin` (0 <= margin < 1) shrinks every lateral-acceleration limit
    by that fraction: a documented safety margin for the gap between VOD's
    quasi-static model and the simulated vehicle (default 0: the paper's VOD).

    `lateral_limit_mps2` (knots (speed, a_safe), see `VODConfig`), when given, replaces
    the three lateral terms (sliding, rollover, roll limit, and so the margin) by one,
    "identified": the speed-dependent limit of `lateral_speed_limit`.
    """
    kappa = np.abs(_check_finite(curvature, "curvature"))
    kv = np.broadcast_to(_check_finite(vertical_curvature, "vertical_curvature"), kappa.shape)
    if not 0.0 <= lateral_margin < 1.0:
        raise ValueError(f"lateral_margin must lie in [0, 1), got {lateral_margin}")
    scale = 1.0 - lateral_margin
    # 1/kappa of a straight (0) or of a denormal kappa (overflow) is an unbounded radius
    with np.errstate(divide="ignore", over="ignore"):
        inv_k = np.where(kappa > 0, 1.0 / kappa, np.inf)
        inv_kv = np.where(kv > 0, 1.0 / np.maximum(kv, 1e-300), np.inf)
    if lateral_limit_mps2 is not None:
        return {
            "identified": lateral_speed_limit(kappa, lateral_limit_mps2),
            "contact": np.sqrt(G * inv_kv),
            "v_max": np.full(kappa.shape, params.v_max_mps),
        }
    a_roll_limit = params.alpha_max_rad / params.roll_gradient_rad_per_mps2
    return {
        "sliding": np.sqrt(scale * params.mu * G * inv_k),
        "rollover": np.sqrt(scale * params.tipover_accel_mps2 * inv_k),
        "contact": np.sqrt(G * inv_kv),
        "roll_limit": np.sqrt(scale * a_roll_limit * inv_k),
        "v_max": np.full(kappa.shape, params.v_max_mps),
    }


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


def velocity_limit_curve(
    curvature: np.ndarray,
    params: VehicleParams,
    vertical_curvature: np.ndarray | float = 0.0,
    lateral_margin: float = 0.0,
    return_binding: bool = False,
    lateral_limit_mps2: tuple[tuple[float, float], ...] | None = None,
):
    """The velocity limit curve v_lim(kappa) [m/s], the minimum of `limit_terms`.

    With `return_binding=True` also returns, per point, the name of the binding
    constraint (an array of str from LIMIT_NAMES).
    """
    terms = limit_terms(curvature, params, vertical_curvature, lateral_margin, lateral_limit_mps2)
    stacked = np.stack(list(terms.values()))  # in LIMIT_NAMES order (or the identified one's)
    v_lim = stacked.min(axis=0)
    if return_binding:
        return v_lim, np.array(list(terms))[stacked.argmin(axis=0)]
    return v_lim


# ---------------------------------------------------------------------------
# 2. Time-optimal profile (readable version: one loop backward, one forward)
# ---------------------------------------------------------------------------


def optimal_velocity_profile(
    v_limit: np.ndarray,
    ds: float | np.ndarray,
    v_start: float,
    v_end: float = 0.0,
    a_accel: float | np.ndarray | None = None,
    a_brake: float | np.ndarray | None = None,
    params: VehicleParams | None = None,
    return_feasible: bool = False,
):
    """The time-optimal (maximal) velocity profile on N points [m/s] (the readable form;
    the controller runs `revo_lite.vod_batch.optimal_velocity_profile_batch`, tested equal).

    v[0] = v_start; every later v[i] is the largest speed reachable from v_start
    with dv^2/ds in [-2 a_brake, 2 a_accel] that never exceeds v_limit and can
    still slow to v_end at the last point. `ds` is a scalar spacing or the N-1
    segment lengths; `a_accel`, `a_brake` are scalars or per-segment arrays,
    by default the vehicle's F_max / m.

    If v_start is too fast to honour the limits (it cannot brake in time), the
    profile brakes at a_brake from v_start until it is back under the backward
    curve - necessarily crossing v_limit - and, with `return_feasible=True`,
    the returned flag is False. Never NaN.
    """
    v_limit, ds, a_accel, a_brake = _check_profile_inputs(
        v_limit, ds, v_start, v_end, a_accel, a_brake, params
    )
    n = len(v_limit)
    # Plain Python lists of floats in the loops: ~5x faster than indexing numpy arrays.
    b_lim = (v_limit**2).tolist()
    b_lim[-1] = min(b_lim[-1], v_end**2)
    ds, a_accel, a_brake = ds.tolist(), a_accel.tolist(), a_brake.tolist()

    # Backward pass: the fastest speeds from which one can still brake to the end.
    b_back = [0.0] * n
    b_back[-1] = b_lim[-1]
    for i in range(n - 2, -1, -1):
        b_back[i] = min(b_lim[i], b_back[i + 1] + 2.0 * a_brake[i] * ds[i])

    # Forward pass: accelerate as hard as allowed, never above the backward curve.
    b = [0.0] * n
    b[0] = v_start**2
    feasible = b[0] <= b_back[0] * (1 + 1e-12) + 1e-12
    for i in range(n - 1):
        b[i + 1] = min(b_back[i + 1], b[i] + 2.0 * a_accel[i] * ds[i])
        # Only when v_start was infeasible: brake as hard as possible instead.
        b[i + 1] = max(b[i + 1], b[i] - 2.0 * a_brake[i] * ds[i], 0.0)
    v = np.sqrt(b)
    return (v, bool(feasible)) if return_feasible else v


def _check_finite(x, name: str) -> np.ndarray:
    arr = np.array(x, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    return arr


def _check_profile_inputs(v_limit, ds, v_start, v_end, a_accel, a_brake, params):
    v_limit = np.array(v_limit, dtype=float)  # a copy: the caller's array is not touched
    if v_limit.ndim != 1 or len(v_limit) < 2:
        raise ValueError(f"v_limit must be 1-D with at least 2 points, got shape {v_limit.shape}")
    if np.any(np.isnan(v_limit)) or np.any(v_limit < 0):
        raise ValueError("v_limit must be >= 0 and not NaN (inf means unlimited)")
    v_limit = np.minimum(v_limit, 1e6)  # inf -> large: keeps the arithmetic finite
    n = len(v_limit)
    ds = np.broadcast_to(np.asarray(ds, dtype=float), (n - 1,)) if np.ndim(ds) == 0 else ds
    ds = np.asarray(ds, dtype=float)
    if ds.shape != (n - 1,):
        raise ValueError(f"ds must be a scalar or {n - 1} segment lengths, got shape {ds.shape}")
    if not np.all(np.isfinite(ds)) or np.any(ds <= 0):
        raise ValueError("segment lengths ds must be positive and finite")
    for name, value in (("v_start", v_start), ("v_end", v_end)):
        if not np.isfinite(value) or value < 0:
            raise ValueError(f"{name} must be finite and >= 0, got {value}")
    params = params or VehicleParams()
    out = []
    for name, a in (("a_accel", a_accel), ("a_brake", a_brake)):
        a = params.max_accel_mps2 if a is None else a
        a = np.broadcast_to(np.asarray(a, dtype=float), (n - 1,))
        if not np.all(np.isfinite(a)) or np.any(a <= 0):
            raise ValueError(f"{name} must be positive and finite")
        out.append(a)
    return v_limit, ds, out[0], out[1]


# ---------------------------------------------------------------------------
# 3. The receding-horizon controller
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class VODConfig:
    """Settings of the VOD controller.

    `lateral_margin` = 0.3 is revo_lite's one departure from the paper's VOD,
    a documented assumption: VOD plans with 70 % of each lateral-acceleration
    limit. Its quasi-static, on-the-path model misses two closed-loop effects
    of the simulated vehicle: the roll overshoot of the suspension (+25 % for a
    step at damping ratio 0.4) and pure pursuit turning tighter than the path on
    curve entries (+13-15 % lateral acceleration measured), together a factor
    of about 1 / (1.25 * 1.14) = 0.70. With no margin VOD failed on 98 % of
    100 random paths (the tuning set); with 0.3 it fails, on 200 fresh paths
    (`benchmarks/bench_vod.py`), on 0.5 % at speed factor 1.00, 10.5 % at 1.05,
    50 % at 1.10 and 97.5 % at 1.20: the paper's "near optimality of VOD", with
    a steeper rise than the paper's (3 % at 1.05, ~50 % at 1.20).

    Two options go further (both off by default, which is the VOD above bit for bit;
    `VODConfig.identified()` turns both on):

    `beyond_horizon_m` = d > 0: the plan over P_s no longer ends at v_end but at the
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
    rates (`benchmarks/studies/room_identified_vod.py`) are the
    check. On a real road with an unannounced hairpin it is not safe.

    `lateral_limit_mps2`: a speed-dependent lateral limit a_safe(v), knots
    ((speed m/s, a_safe m/s^2), ...), piecewise linear in the speed, constant beyond the
    first and last knot, not rising with speed. When set it replaces the flat margin's
    three lateral limits: v_lim(kappa) = the largest v with v^2 |kappa| <= a_safe(v)
    (`lateral_speed_limit`); `lateral_margin` must then be 0, as it no longer applies.
    Identified from the simulator's closed-loop response by
    `benchmarks/studies/identify_lateral_limit.py` (steady roll plus the overshoot on
    curve entries, which grows with speed), instead of one margin for every speed.
    """

    speed_factor: float = 1.0  # scales the velocity limit (paper Fig. 7: 1.00-1.25)
    v_end_mps: float = 0.0  # speed at the end of P_s: stop there, as in the paper
    control_dt_s: float = 0.2  # control step; the commanded acceleration is averaged over it
    lateral_margin: float = 0.3  # safety margin on the lateral limits (see below; paper: 0)
    # Stopping distance assumed free beyond P_s's end [m] (see above; 0: end at v_end).
    beyond_horizon_m: float = 0.0
    # Speed-dependent lateral limit: ((v m/s, a_safe m/s^2), ...) (see above; None: the margin).
    lateral_limit_mps2: tuple[tuple[float, float], ...] | None = None

    def __post_init__(self) -> None:
        check_fields(
            self,
            {
                "speed_factor": POSITIVE,
                "v_end_mps": NON_NEGATIVE,
                "control_dt_s": POSITIVE,
                "lateral_margin": Range(0.0, 1.0, high_open=True),
                "beyond_horizon_m": NON_NEGATIVE,
            },
        )
        if self.lateral_limit_mps2 is not None:
            table = _check_lateral_limit(self.lateral_limit_mps2)
            object.__setattr__(self, "lateral_limit_mps2", table)  # tuples (config.json: lists)
            if self.lateral_margin != 0.0:
                raise ValueError(
                    "VODConfig.lateral_margin must be 0 when lateral_limit_mps2 is set (the "
                    f"table replaces the margin), got {self.lateral_margin}"
                )

    @classmethod
    def identified(cls) -> VODConfig:
        """The identified VOD: the speed-dependent lateral limit IDENTIFIED_LATERAL_LIMIT
        and a plan that ends at the speed a 20 m straight beyond P_s allows (see the
        class docstring for both, and for the assumption the second one makes)."""
        return cls(
            lateral_margin=0.0,
            beyond_horizon_m=IDENTIFIED_BEYOND_HORIZON_M,
            lateral_limit_mps2=IDENTIFIED_LATERAL_LIMIT,
        )


def _check_lateral_limit(knots) -> tuple[tuple[float, float], ...]:
    """The knots of a lateral limit as a tuple of (speed, a_safe) float pairs, or ValueError:
    at least one knot, speeds >= 0 and strictly increasing, a_safe > 0 and not rising."""
    where = "VODConfig.lateral_limit_mps2"
    if isinstance(knots, str | bytes) or not hasattr(knots, "__len__") or len(knots) == 0:
        raise ValueError(f"{where} must be a non-empty sequence of (speed, a_safe), got {knots!r}")
    table = []
    for i, knot in enumerate(knots):
        if isinstance(knot, str | bytes) or not hasattr(knot, "__len__") or len(knot) != 2:
            raise ValueError(f"{where}[{i}] must be a pair (speed m/s, a_safe m/s^2), got {knot!r}")
        v = NON_NEGATIVE.check(f"{where}[{i}] speed", knot[0])
        a = POSITIVE.check(f"{where}[{i}] a_safe", knot[1])
        if table and v <= table[-1][0]:
            raise ValueError(f"{where}: speeds must increase, got {v} after {table[-1][0]}")
        if table and a > table[-1][1]:
            raise ValueError(
                f"{where}: a_safe must not rise with speed, got {a} at {v} m/s after "
                f"{table[-1][1]} at {table[-1][0]} m/s"
            )
        table.append((v, a))
    return tuple(table)


# The identified VOD (`VODConfig.identified`). Produced by
# benchmarks/studies/identify_lateral_limit.py (its printed table, frozen here; re-run it
# after changing the vehicle, the pursuit or the path generator).
IDENTIFIED_BEYOND_HORIZON_M = 20.0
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


class VODController:
    """tau = VOD(v, P_s): the paper's model-based velocity controller.

    `__call__(speed, points)` takes the current speed [m/s] and the look-ahead
    points P_s in the vehicle frame, (K, 2) for one vehicle or (B, K, 2) for a
    batch, and returns tau in [-1, 1] (a float, or (B,)).

    The initial acceleration is read off the profile over the distance the
    vehicle covers in one control step, d = max(v dt, ds_0):
    a_0 = (v_prof(d)^2 - v^2) / (2 d). With only the first 1 m segment, a
    vehicle accelerating towards a braking point would overshoot it by up to
    a whole 0.2 s control step.
    """

    def __init__(
        self, params: VehicleParams | None = None, config: VODConfig | None = None, **overrides
    ) -> None:
        from dataclasses import replace

        self.params = params or VehicleParams()
        self.config = replace(config or VODConfig(), **overrides)

    def limit_curve(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(v_limit (B, K), ds (B, K-1)) of look-ahead points (B, K, 2), scaled by speed_factor."""
        kappa = menger_curvature(points)
        v_lim = velocity_limit_curve(
            kappa,
            self.params,
            lateral_margin=self.config.lateral_margin,
            lateral_limit_mps2=self.config.lateral_limit_mps2,
        )
        ds = np.linalg.norm(np.diff(points, axis=-2), axis=-1)
        return v_lim * self.config.speed_factor, ds

    def end_speed(self) -> float:
        """The speed the plan ends at, at P_s's last point (before the limit curve there
        caps it): v_end, or with `beyond_horizon_m` = d the speed that still stops within
        d metres, sqrt(max(v_end^2, 2 a_brake d))."""
        d = self.config.beyond_horizon_m
        if d == 0.0:
            return self.config.v_end_mps  # the paper's plan, untouched
        return float(np.sqrt(max(self.config.v_end_mps**2, 2.0 * self.params.max_accel_mps2 * d)))

    def profile(self, speed: np.ndarray, points: np.ndarray) -> np.ndarray:
        """The optimal profile (B, K) over P_s from the current speed: the passes of
        `optimal_velocity_profile`, for all B vehicles at once (`vod_batch`)."""
        v_lim, ds = self.limit_curve(points)
        a = self.params.max_accel_mps2
        return optimal_velocity_profile_batch(v_lim, ds, speed, self.end_speed(), a, a)

    def __call__(self, speed, points):
        pts = np.asarray(points, dtype=float)
        single = pts.ndim == 2
        if single:
            pts = pts[None]
        if pts.ndim != 3 or pts.shape[-1] != 2 or pts.shape[1] < 3:
            raise ValueError(f"points must have shape (K, 2) or (B, K, 2), K >= 3; got {pts.shape}")
        speed = np.broadcast_to(np.asarray(speed, dtype=float), (pts.shape[0],))
        if not (np.all(np.isfinite(pts)) and np.all(np.isfinite(speed))):
            raise ValueError("speed and points must be finite")
        if np.any(speed < 0):
            raise ValueError("speed must be >= 0")
        v = self.profile(speed, pts)
        s = np.concatenate(
            [
                np.zeros((len(pts), 1)),
                np.cumsum(np.linalg.norm(np.diff(pts, axis=1), axis=-1), axis=1),
            ],
            1,
        )
        d = np.clip(speed * self.config.control_dt_s, s[:, 1], s[:, -1])
        # Linear interpolation of b = v^2 in s (b is piecewise linear in s by construction).
        rows = np.arange(len(pts))
        j = np.clip(np.sum(s < d[:, None], axis=1) - 1, 0, s.shape[1] - 2)
        w = (d - s[rows, j]) / (s[rows, j + 1] - s[rows, j])
        b_at_d = (1 - w) * v[rows, j] ** 2 + w * v[rows, j + 1] ** 2
        accel = (b_at_d - speed**2) / (2.0 * d)
        tau = np.clip(accel / self.params.max_accel_mps2, -1.0, 1.0)
        return float(tau[0]) if single else tau
