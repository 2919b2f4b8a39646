"""Pure-pursuit steering (Coulter 1992; Snider 2009, "Automatic Steering Methods
for Autonomous Automobile Path Tracking", sec. 2.2), batch-first.

Geometry: from the rear axle, aim at the path point a look-ahead distance L_d
ahead. The circular arc through the rear axle, tangent to its direction of
travel, that passes through that point has curvature

    kappa = 2 sin(alpha) / L_d                                              (1)

where alpha is the angle between the direction of travel and the line to the
target. A kinematic bicycle follows curvature kappa with steering
delta = atan(L kappa) (Snider eq. 6). The look-ahead grows with speed,
L_d = L_0 + k_v v (Snider sec. 2.2.2), which trades tracking precision at low
speed for stability at high speed.

One correction for a vehicle with tyre slip, on by default
(`understeer_feedforward`): the steady-state steering of an understeering vehicle
needs K_us a_y more than the kinematic angle (Gillespie eq. 6-15):

    delta = atan(L kappa) + K_us v^2 kappa                                   (2)

alpha is measured from the body heading, as in the textbook law.

The law in two forms: `pure_pursuit_steer` for a batch (numpy), `pure_pursuit_steer_single`
for one vehicle on Python floats (what `revo_lite.sim.single` runs); `tests/test_pursuit.py`
checks that they agree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from revo_lite.core.checks import NON_NEGATIVE, POSITIVE, check_fields
from revo_lite.sim.params import VehicleParams


@dataclass(frozen=True)
class PursuitConfig:
    """Pure-pursuit settings."""

    lookahead_min_m: float = 3.0  # L_0: look-ahead at standstill [m]
    lookahead_gain_s: float = 0.45  # k_v: extra look-ahead per m/s of speed [s]
    understeer_feedforward: bool = True  # add K_us v^2 kappa to the steering angle

    def __post_init__(self) -> None:
        check_fields(self, {"lookahead_min_m": POSITIVE, "lookahead_gain_s": NON_NEGATIVE})

    def lookahead(self, speed: np.ndarray | float) -> np.ndarray | float:
        """L_d = L_0 + k_v v [m] (speeds an array or one float)."""
        return self.lookahead_min_m + self.lookahead_gain_s * speed


def pure_pursuit_steer(
    rear_xy: np.ndarray,
    course: np.ndarray,
    target_xy: np.ndarray,
    speed: np.ndarray,
    params: VehicleParams,
    understeer_feedforward: bool = True,
) -> np.ndarray:
    """Steering angle [rad] toward `target_xy` (B, 2) from the rear axle at `rear_xy` (B, 2).

    `course` is the direction of travel alpha is measured from (the body heading). The
    result is clipped to the steering limit.
    """
    d = target_xy - rear_xy
    ld = np.hypot(d[:, 0], d[:, 1])
    alpha = np.arctan2(d[:, 1], d[:, 0]) - course
    kappa = 2.0 * np.sin(alpha) / np.maximum(ld, 1e-6)  # eq. (1)
    steer = np.arctan(params.wheelbase_m * kappa)
    if understeer_feedforward:
        steer = steer + params.understeer_gradient_rad_per_mps2 * speed**2 * kappa  # eq. (2)
    return np.clip(steer, -params.max_steer_rad, params.max_steer_rad)


def pure_pursuit_steer_single(
    rear: tuple[float, float],
    yaw: float,
    target: tuple[float, float],
    speed: float,
    params: VehicleParams,
    understeer_feedforward: bool = True,
) -> float:
    """`pure_pursuit_steer` for one vehicle on floats: the same eq. (1) and (2), with the
    `math` module (numpy's per-call overhead would dominate for one vehicle)."""
    (rear_x, rear_y), (tx, ty) = rear, target
    dx, dy = tx - rear_x, ty - rear_y
    ld = math.hypot(dx, dy)
    alpha = math.atan2(dy, dx) - yaw
    kappa = 2.0 * math.sin(alpha) / max(ld, 1e-6)  # eq. (1)
    steer = math.atan(params.wheelbase_m * kappa)
    if understeer_feedforward:
        steer = steer + params.understeer_gradient_rad_per_mps2 * (speed * speed) * kappa  # (2)
    return min(max(steer, -params.max_steer_rad), params.max_steer_rad)


def rear_axle(x, y, yaw, params: VehicleParams) -> np.ndarray:
    """Rear-axle position (B, 2): the CoM moved back by b along the heading."""
    b = params.cg_to_rear_m
    return np.stack([x - b * np.cos(yaw), y - b * np.sin(yaw)], axis=-1)
