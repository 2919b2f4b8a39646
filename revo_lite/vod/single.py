"""The scalar fast path of `VODController` (one vehicle on Python floats), tested bitwise
equal to its batch form (tests/test_vod.py).

Why a second form: for one vehicle the batch form makes about 120 numpy calls per plan,
each with 1-3 us of call overhead whatever the size of its arrays. On floats the same plan
costs about a third (`benchmarks/speed/bench_vod_single.py`: 102 us against 321 us,
docs/benchmarks.md, "K seeds in one update"). A training run plans once per control step
of every seed's vehicle, so this was a good part of its env steps' time.

Read the batch form for the method: `revo_lite.vod.limits` (the limit curve),
`revo_lite.vod.profile` (`optimal_velocity_profile_batch`) and
`revo_lite.vod.controller` (`VODController.plan`). Everything here transcribes it
operation for operation, in the same order, so that the two give the same bits:
the running minima of the batch form, not the readable loops of `optimal_velocity_profile`,
which round differently (b_back[i] = min(b_lim[i], b_back[i+1] + 2 a ds) there against
min_j (b_lim[j] + S_b[j]) - S_b[i] here). The only function beyond + - * / is the square
root, which numpy and `math` both round correctly; the Euclidean norms are
sqrt(x x + y y) as numpy's `linalg.norm` computes them, not `math.hypot`.
"""

from __future__ import annotations

import math

from revo_lite.sim.params import G


def curvature(xs: list, ys: list) -> list:
    """`revo_lite.sim.paths.curvature` of one polyline: the signed Menger curvature."""
    inner = []
    for i in range(1, len(xs) - 1):
        ax, ay = xs[i] - xs[i - 1], ys[i] - ys[i - 1]
        bx, by = xs[i + 1] - xs[i], ys[i + 1] - ys[i]
        cx, cy = xs[i + 1] - xs[i - 1], ys[i + 1] - ys[i - 1]
        cross = ax * by - ay * bx
        len_a, len_c = math.sqrt(ax * ax + ay * ay), math.sqrt(cx * cx + cy * cy)
        denom = len_a * math.sqrt(bx * bx + by * by) * len_c
        inner.append(2.0 * cross / denom if len_c > 0 else 2.0 / len_a)
    return [inner[0], *inner, inner[-1]]


def limit_curve(kappa: list, params, config) -> list:
    """`velocity_limit_curve` on flat ground (the contact limit is inf there), times
    `config.speed_factor`."""
    knots = config.lateral_limit_mps2
    scale = 1.0 - config.lateral_margin
    sliding = scale * params.mu * G
    rollover = scale * params.tipover_accel_mps2
    roll_limit = scale * (params.alpha_max_rad / params.roll_gradient_rad_per_mps2)
    v_lim = []
    for k in kappa:
        k = abs(k)
        inv_k = 1.0 / k if k > 0 else math.inf
        if knots is None:
            v = min(
                math.sqrt(sliding * inv_k),
                math.sqrt(rollover * inv_k),
                math.inf,  # contact
                math.sqrt(roll_limit * inv_k),
                params.v_max_mps,
            )
        else:
            v = min(lateral_speed_limit(k, inv_k, knots), math.inf, params.v_max_mps)
        v_lim.append(v * config.speed_factor)
    return v_lim


def lateral_speed_limit(kappa: float, inv_k: float, knots) -> float:
    """`revo_lite.vod.identified.lateral_speed_limit` for one |kappa| (inv_k = 1 / |kappa|)."""
    below = sum(kappa * (v * v) <= a for v, a in knots)
    if below == 0:
        return math.sqrt(knots[0][1] * inv_k)
    if below == len(knots):
        return math.sqrt(knots[-1][1] * inv_k)
    (v0, a0), (v1, a1) = knots[below - 1], knots[below]
    m = (a1 - a0) / (v1 - v0)
    c = a0 - m * v0
    return 2.0 * c / (math.sqrt(m * m + 4.0 * kappa * c) - m)


def profile(v_lim: list, ds: list, v_start: float, v_end: float, a: float) -> list:
    """`optimal_velocity_profile_batch` for one problem, a_accel = a_brake = a."""
    n = len(v_lim)
    b_lim = [v * v for v in v_lim]
    b_lim[-1] = min(b_lim[-1], v_end**2)
    s_a = [0.0]
    for d in ds:
        s_a.append(s_a[-1] + 2.0 * a * d)
    s_b = s_a  # a_brake = a_accel: the same budgets
    # Backward pass: a running minimum from the end.
    b_back = [0.0] * n
    low = math.inf
    for i in range(n - 1, -1, -1):
        low = min(low, b_lim[i] + s_b[i])
        b_back[i] = low - s_b[i]
    # Forward pass. k: where the profile first runs under the backward curve.
    b0 = v_start * v_start
    braking = [b0 - s for s in s_b]
    if b0 <= b_back[0] * (1 + 1e-12) + 1e-12:  # the readable version's test
        k = 0
    else:  # an infeasible start: it brakes until it first runs under (n: never)
        k = next((i for i in range(1, n) if braking[i] <= b_back[i]), n)
    b = braking[:k]  # before k: braking
    if k < n:
        b_k = b0 if k == 0 else min(b_back[k], braking[k - 1] + (s_a[k] - s_a[k - 1]))
        low = b_k - s_a[k]
        b.append(low + s_a[k])
        for i in range(k + 1, n):
            low = min(low, b_back[i] - s_a[i])
            b.append(low + s_a[i])
    return [math.sqrt(max(x, 0.0)) for x in b]


def plan_tau(speed: float, points: list, params, config, control_dt_s: float, v_end: float):
    """`VODController.plan` for one vehicle: tau from the speed [m/s] and P_s as a list
    of (x, y) in the vehicle frame. `v_end`: the controller's `end_speed()`."""
    xs, ys = [p[0] for p in points], [p[1] for p in points]
    v_lim = limit_curve(curvature(xs, ys), params, config)
    ds = []
    for i in range(len(xs) - 1):
        dx, dy = xs[i + 1] - xs[i], ys[i + 1] - ys[i]
        ds.append(math.sqrt(dx * dx + dy * dy))
    a_max = params.max_accel_mps2
    v = profile(v_lim, ds, speed, v_end, a_max)
    s = [0.0]
    for d in ds:
        s.append(s[-1] + d)
    d = min(max(speed * control_dt_s, s[1]), s[-1])
    # Linear interpolation of b = v^2 in s (b is piecewise linear in s by construction).
    j = min(max(sum(x < d for x in s) - 1, 0), len(s) - 2)
    w = (d - s[j]) / (s[j + 1] - s[j])
    b_at_d = (1 - w) * (v[j] * v[j]) + w * (v[j + 1] * v[j + 1])
    accel = (b_at_d - speed * speed) / (2.0 * d)
    return min(max(accel / a_max, -1.0), 1.0)
