"""VOD step 2: the time-optimal velocity profile under the limit curve, in two forms.

With b = v^2, a constant acceleration a over a segment of length ds changes b by
2 a ds, so the problem

    maximise sum_i b_i   s.t.  b_i <= v_limit_i^2,  b_0 = v_start^2,
                               b_{N-1} <= v_end^2,
                               -2 a_brake ds_i <= b_{i+1} - b_i <= 2 a_accel ds_i

is a linear program. Its unique maximal solution is the bang-bang profile: integrate
*backward* from the end with maximum braking, never above the limit curve, then
*forward* from v_start with maximum acceleration, never above the backward curve.
Every point is as high as any feasible profile allows there, so it also minimises
travel time (Shiller & Lu 1992; Bobrow, Dubowsky & Gibson 1985).

**Two forms.** `optimal_velocity_profile` is the one to read: one loop backward, one
forward, exactly the passes above. `optimal_velocity_profile_batch` runs the same passes
for a whole batch of problems without a loop over the points (running minima; one
1000-point profile in 60 us instead of 0.65 ms, docs/benchmarks.md): the form the
controller runs for a batch (`revo_lite.vod.controller.VODController.profile`; for one
vehicle it runs these running minima on floats, `revo_lite.vod.single`).
`tests/test_vod.py` (`test_batch_version_equals_the_readable_version`) checks that the
two agree.
"""

from __future__ import annotations

import numpy as np

from revo_lite.sim.params import VehicleParams

# ---------------------------------------------------------------------------
# The readable form: one loop backward, one forward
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
    the controller runs `optimal_velocity_profile_batch`, tested equal).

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
# The loop-free form: the same passes as running minima, for B problems at once
# ---------------------------------------------------------------------------


def optimal_velocity_profile_batch(
    v_limit: np.ndarray,
    ds: np.ndarray,
    v_start: np.ndarray,
    v_end: float = 0.0,
    a_accel: float | np.ndarray = 1.0,
    a_brake: float | np.ndarray = 1.0,
) -> np.ndarray:
    """`optimal_velocity_profile` for B problems at once, without a loop over the points:
    v_limit (B, N), ds (B, N-1), v_start (B,), a_accel / a_brake scalars or (B, N-1)
    -> (B, N). Tested equal to the readable version. No input checks: callers validate.

    Each pass of the readable version is a running minimum in disguise. With the
    cumulative "budgets" S_a[i] = sum_{k<i} 2 a_accel,k ds_k and S_b likewise,

        backward:  b_back[i] = min_{j >= i} (b_lim[j] + S_b[j]) - S_b[i]
        forward:   b[i]      = min_{k <= j <= i} (c_j - S_a[j]) + S_a[i],   i >= k,

    with c_j = b_back[j], except c_k = b[k] at the first point k where the profile is
    under the backward curve (k = 0 and b[0] = v_start^2 when v_start is feasible).
    Before k, an infeasible start brakes: b[i] = v_start^2 - S_b[i]. numpy evaluates a
    running minimum (`np.minimum.accumulate`) in one call, whatever N is.
    """
    b_lim = v_limit**2
    b_lim[:, -1] = np.minimum(b_lim[:, -1], v_end**2)
    n_batch, n = b_lim.shape
    zero = np.zeros((n_batch, 1))
    s_a = np.concatenate([zero, np.cumsum(2.0 * a_accel * ds, axis=1)], axis=1)
    s_b = np.concatenate([zero, np.cumsum(2.0 * a_brake * ds, axis=1)], axis=1)
    # Backward pass: a running minimum from the end.
    b_back = np.minimum.accumulate((b_lim + s_b)[:, ::-1], axis=1)[:, ::-1] - s_b
    # Forward pass. k: where the profile first runs under the backward curve.
    b0 = np.asarray(v_start, dtype=float) ** 2
    braking = b0[:, None] - s_b
    under = braking <= b_back
    under[:, 0] = b0 <= b_back[:, 0] * (1 + 1e-12) + 1e-12  # the readable version's test
    k = np.where(under.any(axis=1), under.argmax(axis=1), n)
    rows = np.flatnonzero(k < n)
    kr = k[rows]
    b_k = np.where(
        kr == 0,
        b0[rows],  # feasible start: b[0] = v_start^2
        np.minimum(b_back[rows, kr], braking[rows, kr - 1] + (s_a[rows, kr] - s_a[rows, kr - 1])),
    )
    before_k = np.arange(n)[None, :] < k[:, None]
    c = b_back - s_a
    c[before_k] = np.inf  # points before k do not count
    c[rows, kr] = b_k - s_a[rows, kr]
    b = np.minimum.accumulate(c, axis=1) + s_a
    b[before_k] = braking[before_k]
    return np.sqrt(np.maximum(b, 0.0))
