"""VOD's time-optimal profile for a batch of problems, without a loop over the points.

This is the form the controller runs (`revo_lite.vod.VODController.profile`). Read
`revo_lite.vod.optimal_velocity_profile` first: it is the same forward/backward passes
as two plain loops. Here the passes are rewritten as running minima, which numpy
evaluates in one call whatever the horizon length. `tests/test_vod.py`
(`test_batch_version_equals_the_readable_version`) checks that both give the same profile.
"""

from __future__ import annotations

import numpy as np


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
