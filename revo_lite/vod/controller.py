"""VOD step 3: the receding-horizon controller tau = VOD(v, P_s), and its settings.

Every control step (0.2 s) the controller computes the time-optimal profile
(`revo_lite.vod.profile`) under the velocity limit curve (`revo_lite.vod.limits`) over
the look-ahead segment P_s (25 points, 1 m apart) from the current speed to v_end = 0 at
the end of P_s, and commands the throttle that realises the profile's initial
acceleration, tau = a_0 / a_max. The next step plans anew from where the vehicle is.

**The identified VOD** (`VODConfig.identified()`, off by default) changes two of these
assumptions, both explained in `revo_lite.vod.identified`: the lateral limits become one
speed-dependent limit a_safe(v) identified from the simulator, and the plan ends not at
v_end = 0 but at the speed that still stops within 20 m beyond P_s.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from revo_lite.core.checks import NON_NEGATIVE, POSITIVE, Range, check_fields
from revo_lite.sim.drive import CONTROL_DT_S
from revo_lite.sim.params import VehicleParams
from revo_lite.sim.paths import curvature as menger_curvature
from revo_lite.vod.identified import (
    IDENTIFIED_BEYOND_HORIZON_M,
    IDENTIFIED_LATERAL_LIMIT,
    MAX_SPEED_MPS,
    check_lateral_limit,
    end_speed_beyond_horizon,
)
from revo_lite.vod.limits import velocity_limit_curve
from revo_lite.vod.profile import optimal_velocity_profile_batch
from revo_lite.vod.single import plan_tau

# `speed_factor` scales VOD's limits: up to 10 times (the paper's Fig. 7 sweeps 1.00-1.25).
MAX_SPEED_FACTOR = 10.0
SPEED = Range(0.0, MAX_SPEED_MPS)  # v_end and the table's speeds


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
    (`benchmarks/studies/vod_scaled_up.py`), on 0.5 % at speed factor 1.00, 10.5 % at 1.05,
    52 % at 1.10 and 97.5 % at 1.20: the paper's "near optimality of VOD", with
    a steeper rise than the paper's (3 % at 1.05, ~50 % at 1.20).

    Two options go further (both off by default, which is the VOD above bit for bit;
    `VODConfig.identified()` turns both on): `beyond_horizon_m` and `lateral_limit_mps2`,
    the identified VOD, explained with the assumption each one makes in
    `revo_lite.vod.identified`. Speeds and accelerations are checked against physical
    ranges (`revo_lite.vod.identified`: MAX_SPEED_MPS, MIN/MAX_LATERAL_ACCEL_MPS2), as are
    `v_end_mps` and `speed_factor` (MAX_SPEED_FACTOR).
    """

    speed_factor: float = 1.0  # scales the velocity limit (paper Fig. 7: 1.00-1.25), <= 10
    v_end_mps: float = 0.0  # speed at the end of P_s: stop there, as in the paper; <= 400
    lateral_margin: float = 0.3  # safety margin on the lateral limits (see above; paper: 0)
    # Stopping distance assumed free beyond P_s's end [m] (revo_lite.vod.identified; 0: end
    # at v_end).
    beyond_horizon_m: float = 0.0
    # Speed-dependent lateral limit: ((v m/s, a_safe m/s^2), ...) (revo_lite.vod.identified;
    # None: the margin).
    lateral_limit_mps2: tuple[tuple[float, float], ...] | None = None
    # (No control step here: VOD plans with the environment's, EnvConfig.control_dt_s.)

    def __post_init__(self) -> None:
        check_fields(
            self,
            {
                "speed_factor": Range(0.0, MAX_SPEED_FACTOR, low_open=True),
                "v_end_mps": SPEED,
                "lateral_margin": Range(0.0, 1.0, high_open=True),
                "beyond_horizon_m": NON_NEGATIVE,
            },
        )
        if self.lateral_limit_mps2 is not None:
            table = check_lateral_limit(self.lateral_limit_mps2)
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


class VODController:
    """tau = VOD(v, P_s): the paper's model-based velocity controller.

    `__call__(speed, points)` takes the current speed [m/s] and the look-ahead
    points P_s in the vehicle frame, (K, 2) for one vehicle or (B, K, 2) for a
    batch, and returns tau in [-1, 1] (a float, or (B,)).

    The initial acceleration is read off the profile over the distance the
    vehicle covers in one control step dt (`control_dt_s`: the environment passes its
    `EnvConfig.control_dt_s`), d = max(v dt, ds_0):
    a_0 = (v_prof(d)^2 - v^2) / (2 d). With only the first 1 m segment, a
    vehicle accelerating towards a braking point would overshoot it by up to
    a whole 0.2 s control step.
    """

    def __init__(
        self,
        params: VehicleParams | None = None,
        config: VODConfig | None = None,
        control_dt_s: float = CONTROL_DT_S,
        **overrides,
    ) -> None:
        self.params = params or VehicleParams()
        self.config = replace(config or VODConfig(), **overrides)
        self.control_dt_s = POSITIVE.check("VODController control_dt_s", control_dt_s)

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
        return end_speed_beyond_horizon(self.config.v_end_mps, self.params.max_accel_mps2, d)

    def profile(self, speed: np.ndarray, points: np.ndarray) -> np.ndarray:
        """The optimal profile (B, K) over P_s from the current speed: the passes of
        `optimal_velocity_profile`, for all B vehicles at once
        (`optimal_velocity_profile_batch`)."""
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
        if len(pts) == 1:  # one vehicle: `plan`'s arithmetic on floats (revo_lite.vod.single)
            try:
                tau = plan_tau(float(speed[0]), pts[0].tolist(), self.params, self.config,
                               self.control_dt_s, self.end_speed())  # fmt: skip
                return tau if single else np.array([tau])
            except ZeroDivisionError:  # coinciding points: `plan` gives numpy's inf or nan
                pass
        tau = self.plan(speed, pts)
        return float(tau[0]) if single else tau

    def plan(self, speed: np.ndarray, points: np.ndarray) -> np.ndarray:
        """tau (B,) from speeds (B,) and look-aheads (B, K, 2), checked by `__call__`: the
        profile over P_s and its initial acceleration a_0, read off at d (class docstring).
        The batch form; `__call__` runs the scalar one for one vehicle (the same bits)."""
        v = self.profile(speed, points)
        s = np.concatenate(
            [
                np.zeros((len(points), 1)),
                np.cumsum(np.linalg.norm(np.diff(points, axis=1), axis=-1), axis=1),
            ],
            1,
        )
        d = np.clip(speed * self.control_dt_s, s[:, 1], s[:, -1])
        # Linear interpolation of b = v^2 in s (b is piecewise linear in s by construction).
        rows = np.arange(len(points))
        j = np.clip(np.sum(s < d[:, None], axis=1) - 1, 0, s.shape[1] - 2)
        w = (d - s[rows, j]) / (s[rows, j + 1] - s[rows, j])
        b_at_d = (1 - w) * v[rows, j] ** 2 + w * v[rows, j + 1] ** 2
        accel = (b_at_d - speed**2) / (2.0 * d)
        return np.clip(accel / self.params.max_accel_mps2, -1.0, 1.0)
