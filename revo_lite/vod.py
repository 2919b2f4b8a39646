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


def limit_terms(
    curvature: np.ndarray,
    params: VehicleParams,
    vertical_curvature: np.ndarray | float = 0.0,
    lateral_margin: float = 0.0,
) -> dict[str, np.ndarray]:
    """Speed limit of each constraint at each point [m/s] (inf where it never binds).

    `lateral_margin` (0 <= margin < 1) shrinks every lateral-acceleration limit
    by that fraction: a documented safety margin for the gap between VOD's
    quasi-static model and the simulated vehicle (default 0: the paper's VOD).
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
    a_roll_limit = params.alpha_max_rad / params.roll_gradient_rad_per_mps2
    return {
        "sliding": np.sqrt(scale * params.mu * G * inv_k),
        "rollover": np.sqrt(scale * params.tipover_accel_mps2 * inv_k),
        "contact": np.sqrt(G * inv_kv),
        "roll_limit": np.sqrt(scale * a_roll_limit * inv_k),
        "v_max": np.full(kappa.shape, params.v_max_mps),
    }


def velocity_limit_curve(
    curvature: np.ndarray,
    params: VehicleParams,
    vertical_curvature: np.ndarray | float = 0.0,
    lateral_margin: float = 0.0,
    return_binding: bool = False,
):
    """The velocity limit curve v_lim(kappa) [m/s], the minimum of `limit_terms`.

    With `return_binding=True` also returns, per point, the name of the binding
    constraint (an array of str from LIMIT_NAMES).
    """
    terms = limit_terms(curvature, params, vertical_curvature, lateral_margin)
    stacked = np.stack([terms[n] for n in LIMIT_NAMES])
    v_lim = stacked.min(axis=0)
    if return_binding:
        return v_lim, np.array(LIMIT_NAMES)[stacked.argmin(axis=0)]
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
    """

    speed_factor: float = 1.0  # scales the velocity limit (paper Fig. 7: 1.00-1.25)
    v_end_mps: float = 0.0  # speed at the end of P_s: stop there, as in the paper
    control_dt_s: float = 0.2  # control step; the commanded acceleration is averaged over it
    lateral_margin: float = 0.3  # safety margin on the lateral limits (see below; paper: 0)

    def __post_init__(self) -> None:
        check_fields(
            self,
            {
                "speed_factor": POSITIVE,
                "v_end_mps": NON_NEGATIVE,
                "control_dt_s": POSITIVE,
                "lateral_margin": Range(0.0, 1.0, high_open=True),
            },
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
        v_lim = velocity_limit_curve(kappa, self.params, lateral_margin=self.config.lateral_margin)
        ds = np.linalg.norm(np.diff(points, axis=-2), axis=-1)
        return v_lim * self.config.speed_factor, ds

    def profile(self, speed: np.ndarray, points: np.ndarray) -> np.ndarray:
        """The optimal profile (B, K) over P_s from the current speed: the passes of
        `optimal_velocity_profile`, for all B vehicles at once (`vod_batch`)."""
        v_lim, ds = self.limit_curve(points)
        a = self.params.max_accel_mps2
        return optimal_velocity_profile_batch(v_lim, ds, speed, self.config.v_end_mps, a, a)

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
