"""VOD step 3: the receding-horizon controller tau = VOD(v, P_s), and its settings.

Every control step (0.2 s) the controller computes the time-optimal profile
(`revo_lite.vod.profile`) under the velocity limit curve (`revo_lite.vod.limits`) over
the look-ahead segment P_s (25 points, 1 m apart) from the current speed to v_end = 0 at
the end of P_s, and commands the throttle that realises the profile's initial
acceleration, tau = a_0 / a_max. The next step plans anew from where the vehicle is.

**The identified VOD** (`VODConfig.identified()`, off by default) changes two of these
assumptions, both documented at `VODConfig`: the lateral limits become one
speed-dependent limit a_safe(v) identified from the simulator
(`revo_lite.vod.limits.lateral_speed_limit`), and the plan ends not at v_end = 0 but at
the speed that still stops within 20 m beyond P_s.
"""

from __future__ import annotations

from dataclasses import InitVar, dataclass, replace

import numpy as np

from revo_lite.core.checks import NON_NEGATIVE, POSITIVE, Range, check_fields
from revo_lite.sim.drive import CONTROL_DT_S
from revo_lite.sim.params import VehicleParams
from revo_lite.sim.paths import curvature as menger_curvature
from revo_lite.vod.limits import velocity_limit_curve
from revo_lite.vod.profile import optimal_velocity_profile_batch

RETIRED_CONTROL_DT_S = 0.2  # the one value VODConfig(control_dt_s=...) accepts (see there)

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
# `speed_factor` scales VOD's limits: up to 10 times (the paper's Fig. 7 sweeps 1.00-1.25).
MAX_SPEED_FACTOR = 10.0
SPEED = Range(0.0, MAX_SPEED_MPS)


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
    (`python -m benchmarks.studies.vod_scaled_up`), on 0.5 % at speed factor 1.00,
    10.5 % at 1.05, 52 % at 1.10 and 97.5 % at 1.20: the paper's "near optimality of
    VOD", with a steeper rise than the paper's (3 % at 1.05, ~50 % at 1.20).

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
    first and last knot, not rising with speed; speeds and accelerations in the physical
    ranges above the class (MAX_SPEED_MPS, MIN/MAX_LATERAL_ACCEL_MPS2), as are `v_end_mps`
    and `speed_factor`. When set it replaces the flat margin's
    three lateral limits: v_lim(kappa) = the largest v with v^2 |kappa| <= a_safe(v)
    (`lateral_speed_limit`); `lateral_margin` must then be 0, as it no longer applies.
    Identified from the simulator's closed-loop response by
    `benchmarks/studies/identify_lateral_limit.py` (steady roll plus the overshoot on
    curve entries, which grows with speed), instead of one margin for every speed.
    """

    speed_factor: float = 1.0  # scales the velocity limit (paper Fig. 7: 1.00-1.25), <= 10
    v_end_mps: float = 0.0  # speed at the end of P_s: stop there, as in the paper; <= 400
    lateral_margin: float = 0.3  # safety margin on the lateral limits (see below; paper: 0)
    # Stopping distance assumed free beyond P_s's end [m] (see above; 0: end at v_end).
    beyond_horizon_m: float = 0.0
    # Speed-dependent lateral limit: ((v m/s, a_safe m/s^2), ...) (see above; None: the margin).
    lateral_limit_mps2: tuple[tuple[float, float], ...] | None = None
    # Not a setting: VOD plans with the environment's control step, EnvConfig.control_dt_s.
    # Accepted only at 0.2 s, the value the config.json files that still hold it carry.
    control_dt_s: InitVar[float | None] = None

    def __post_init__(self, control_dt_s: float | None) -> None:
        if control_dt_s is not None and control_dt_s != RETIRED_CONTROL_DT_S:
            raise ValueError(
                "VODConfig.control_dt_s is not a setting: VOD plans with EnvConfig.control_dt_s"
                f" (a saved config may hold it at {RETIRED_CONTROL_DT_S} s only), got "
                f"{control_dt_s!r}"
            )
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
        v = SPEED.check(f"{where}[{i}] speed", knot[0])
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
        return float(np.sqrt(max(self.config.v_end_mps**2, 2.0 * self.params.max_accel_mps2 * d)))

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
        v = self.profile(speed, pts)
        s = np.concatenate(
            [
                np.zeros((len(pts), 1)),
                np.cumsum(np.linalg.norm(np.diff(pts, axis=1), axis=-1), axis=1),
            ],
            1,
        )
        d = np.clip(speed * self.control_dt_s, s[:, 1], s[:, -1])
        # Linear interpolation of b = v^2 in s (b is piecewise linear in s by construction).
        rows = np.arange(len(pts))
        j = np.clip(np.sum(s < d[:, None], axis=1) - 1, 0, s.shape[1] - 2)
        w = (d - s[rows, j]) / (s[rows, j + 1] - s[rows, j])
        b_at_d = (1 - w) * v[rows, j] ** 2 + w * v[rows, j + 1] ** 2
        accel = (b_at_d - speed**2) / (2.0 * d)
        tau = np.clip(accel / self.params.max_accel_mps2, -1.0, 1.0)
        return float(tau[0]) if single else tau
