"""VOD step 1: the velocity limit curve (paper, "Computing the Time optimal Velocity Profile").

Under VOD's simplified model - a rigid body moving exactly on the path, quasi-static -
each dynamic constraint caps the speed at a path point with curvature kappa (lateral
acceleration a_y = v^2 |kappa|):

===========  ==============================  ===================================
constraint   condition                        speed limit
===========  ==============================  ===================================
sliding      a_y <= mu g                      sqrt(mu g / |kappa|)
rollover     a_y <= g t / (2 h)               sqrt(g t / (2 h |kappa|))
contact      v^2 kappa_v <= g  (crests)       sqrt(g / kappa_v); none on flat ground
roll limit   phi = G_phi a_y <= alpha_max     sqrt(alpha_max / (G_phi |kappa|))
speed        v <= v_max                       v_max
===========  ==============================  ===================================

with G_phi the steady-state roll gradient (`VehicleParams`). The velocity limit is the
pointwise minimum (`velocity_limit_curve`); `limit_terms` shows every term. The
identified VOD (`VODConfig.identified`, `revo_lite.vod.identified`) replaces the three
lateral terms by one speed-dependent limit a_safe(v) (`lateral_speed_limit`).
"""

from __future__ import annotations

import numpy as np

from revo_lite.sim.params import G, VehicleParams
from revo_lite.vod.identified import lateral_speed_limit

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


def _check_finite(x, name: str) -> np.ndarray:
    arr = np.array(x, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    return arr
