"""Exercises 1-4, on the vehicle and VOD (Lessons 1 and 2): each one's reference answer,
its cases and its common mistakes (the engine that checks them: `revo_lite.teaching.checking`).

| exercise          | lesson   | the student writes                                      |
|-------------------|----------|---------------------------------------------------------|
| 1. curvature      | Lesson 1 | signed Menger curvature of a polyline, kappa_i          |
| 2. velocity limit | Lesson 2 | v_lim(kappa) = min(sliding, rollover, roll limit, v_max) |
| 3. backward pass  | Lesson 2 | VOD's backward pass, v_i^2 = min(v_lim^2, v_{i+1}^2 + 2 a ds) |
| 4. pure pursuit   | Lesson 1 | steering delta = atan(2 L sin(alpha) / L_d)             |
"""

from __future__ import annotations

import numpy as np

from revo_lite import vod
from revo_lite.sim import pursuit
from revo_lite.sim.params import G, VehicleParams
from revo_lite.sim.paths import curvature as menger_curvature
from revo_lite.teaching.checking import Exercise, Mistake
from revo_lite.teaching.checking import rounded as _rounded
from revo_lite.vod import velocity_limit_curve

# --- 1. Curvature (Lesson 1) -------------------------------------------------------------


def curvature_reference(points: np.ndarray) -> np.ndarray:
    """kappa_i = 2 (a x b) / (|a| |b| |c|) with a = p_i - p_{i-1}, b = p_{i+1} - p_i,
    c = p_{i+1} - p_{i-1} (Menger: 4 area / product of the sides, > 0 turning left);
    the two end points copy their neighbour."""
    return menger_curvature(np.asarray(points, dtype=float))


def _random_polyline(rng: np.random.Generator) -> tuple:
    n = int(rng.integers(3, 8))
    heading = np.cumsum(rng.uniform(-0.6, 0.6, n - 1))
    steps = rng.uniform(0.5, 2.0, n - 1)[:, None] * np.c_[np.cos(heading), np.sin(heading)]
    return (np.round(np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)]), 2),)


def _curvature_with_zero_ends(points):
    kappa = curvature_reference(points)
    kappa[[0, -1]] = 0.0
    return kappa


_FACTOR_2 = (
    "off by a factor 2: kappa = 4 area / (|a| |b| |c|) and the triangle's area is (a x b) / 2, "
    "so kappa = 2 (a x b) / (|a| |b| |c|)"
)
CURVATURE = Exercise(
    name="curvature",
    title="1. curvature",
    lesson="Lesson 1",
    reference=curvature_reference,
    package_answers=(menger_curvature,),
    random_case=_random_polyline,
    # An S: a left turn, then right turns, so that a lost or flipped sign shows.
    fixed_cases=((np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.5], [3.0, 0.5], [4.0, 0.0]]),),),
    mistakes=(
        Mistake(
            "unsigned",
            "the sign is lost: kappa is signed (> 0 turning left, < 0 turning right); keep the "
            "sign of the cross product a x b, no abs() or norm of it",
            lambda p: np.abs(curvature_reference(p)),
        ),
        Mistake(
            "sign_flipped",
            "the sign is flipped: a x b = a_x b_y - a_y b_x with a = p_i - p_{i-1} first, "
            "so that a left turn is positive",
            lambda p: -curvature_reference(p),
        ),
        Mistake("factor_2", _FACTOR_2, lambda p: curvature_reference(p) / 2),
        Mistake("factor_2", _FACTOR_2, lambda p: curvature_reference(p) * 2),
        Mistake(
            "ends",
            "the end points: kappa_0 copies kappa_1 and kappa_{N-1} copies kappa_{N-2}",
            _curvature_with_zero_ends,
        ),
    ),
)


# --- 2. Velocity limit curve (Lesson 2) --------------------------------------------------


def velocity_limit_reference(kappa: np.ndarray, params: VehicleParams) -> np.ndarray:
    """v_lim = min(sqrt(mu g / |kappa|), sqrt(g t / (2 h |kappa|)),
    sqrt(alpha_max / (G_phi |kappa|)), v_max); each square root is infinite at kappa = 0."""
    return velocity_limit_curve(np.asarray(kappa, dtype=float), params)


def _random_curvatures(rng: np.random.Generator) -> tuple:
    kappa = _rounded(rng, -0.2, 0.2, int(rng.integers(2, 8)), decimals=3)
    kappa[rng.random(kappa.shape) < 0.2] = 0.0
    mu, alpha = float(rng.choice([0.3, 0.8, 5.0])), float(rng.choice([4.0, 30.0]))
    return kappa, VehicleParams(mu=mu, alpha_max_deg=alpha)


def _lateral_limit(p: VehicleParams, alpha_max: float) -> float:
    """The smallest lateral acceleration limit [m/s^2]: sliding, rollover, roll limit."""
    return min(p.mu * G, p.tipover_accel_mps2, alpha_max / p.roll_gradient_rad_per_mps2)


VELOCITY_LIMIT = Exercise(
    name="velocity_limit",
    title="2. velocity limit",
    lesson="Lesson 2",
    reference=velocity_limit_reference,
    package_answers=(velocity_limit_curve, vod.limit_terms),
    random_case=_random_curvatures,
    # First a roll limit of 0.1 deg, where leaving the roll limit out (the rollover limit
    # 11.45 m/s^2 binds) and taking it in degrees (0.1 / G_phi = 9.33 m/s^2) give different
    # speeds; then the default parameters, where the roll limit binds: a straight, a left
    # and a right turn.
    fixed_cases=(
        (np.array([0.05, -0.02]), VehicleParams(alpha_max_deg=0.1)),
        (np.array([0.0, 0.05, -0.1, 0.2]), VehicleParams()),
    ),
    mistakes=(
        Mistake(
            "no_roll_limit",
            "the roll limit alpha_max / G_phi (params.alpha_max_rad / "
            "params.roll_gradient_rad_per_mps2) caps the lateral acceleration too, besides "
            "sliding and rollover",
            lambda k, p: np.minimum(
                np.sqrt(min(p.mu * G, p.tipover_accel_mps2) / np.abs(k)), p.v_max_mps
            ),
        ),
        Mistake(
            "no_v_max",
            "cap at v_max (params.v_max_mps): on a straight (kappa = 0) every "
            "sqrt(a / |kappa|) is infinite",
            lambda k, p: np.sqrt(_lateral_limit(p, p.alpha_max_rad) / np.abs(k)),
        ),
        Mistake(
            "signed",
            "use |kappa|: a right turn (kappa < 0) limits the speed as much as a left one "
            "(sqrt of a negative number is nan)",
            lambda k, p: np.minimum(np.sqrt(_lateral_limit(p, p.alpha_max_rad) / k), p.v_max_mps),
        ),
        Mistake(
            "degrees",
            "alpha_max in radians (params.alpha_max_rad), not degrees: G_phi is in rad/(m/s^2)",
            lambda k, p: np.minimum(
                np.sqrt(_lateral_limit(p, p.alpha_max_deg) / np.abs(k)), p.v_max_mps
            ),
        ),
        Mistake(
            "only_sliding",
            "take the smallest of the three lateral limits: sliding mu g, rollover "
            "g t / (2 h) (params.tipover_accel_mps2) and the roll limit alpha_max / G_phi",
            lambda k, p: np.minimum(np.sqrt(p.mu * G / np.abs(k)), p.v_max_mps),
        ),
    ),
)


# --- 3. VOD's backward pass (Lesson 2) ---------------------------------------------------


def backward_pass_reference(v_limit: np.ndarray, ds: np.ndarray, a_brake: float) -> np.ndarray:
    """v_{N-1} = v_lim[N-1];  v_i = min(v_lim[i], sqrt(v_{i+1}^2 + 2 a_brake ds_i)) for
    i = N-2 .. 0: braking at a_brake over ds changes b = v^2 by 2 a_brake ds."""
    return _braking_pass(v_limit, ds, a_brake)


def _braking_pass(v_limit, ds, a_brake, factor=2.0, ahead_from_limit=False):
    v = np.array(v_limit, dtype=float)
    ahead = np.array(v_limit, dtype=float) if ahead_from_limit else v
    for i in range(len(v) - 2, -1, -1):
        v[i] = min(v[i], np.sqrt(ahead[i + 1] ** 2 + factor * a_brake * ds[i]))
    return v


def _forward_pass(v_limit, ds, a_brake):
    v = np.array(v_limit, dtype=float)
    for i in range(1, len(v)):
        v[i] = min(v[i], np.sqrt(v[i - 1] ** 2 + 2 * a_brake * ds[i - 1]))
    return v


def _random_limit_curve(rng: np.random.Generator) -> tuple:
    n = int(rng.integers(2, 10))
    v_limit = _rounded(rng, 0.0, 30.0, n, decimals=1)
    if rng.random() < 0.5:  # stop at the end, as VOD does; else end at the limit there
        v_limit[-1] = 0.0
    return v_limit, _rounded(rng, 0.2, 2.0, n - 1, decimals=1), float(_rounded(rng, 1.0, 8.0))


BACKWARD_PASS = Exercise(
    name="backward_pass",
    title="3. backward pass",
    lesson="Lesson 2",
    reference=backward_pass_reference,
    package_answers=(
        vod.optimal_velocity_profile,
        vod.optimal_velocity_profile_batch,
    ),
    random_case=_random_limit_curve,
    # Stop at the end: the braking curve 0, 2, 2.83, 3.46, 4 m/s runs under the limit 10.
    # Then an end speed of 3 m/s (the last point keeps its limit): 3, 3.61, 4.12, 4.58, 5.
    fixed_cases=(
        (np.array([10.0, 10.0, 10.0, 10.0, 0.0]), np.array([1.0, 1.0, 1.0, 1.0]), 2.0),
        (np.array([10.0, 10.0, 10.0, 10.0, 3.0]), np.array([1.0, 1.0, 1.0, 1.0]), 2.0),
    ),
    mistakes=(
        Mistake(
            "end_zero",
            "the last point keeps its own limit v_limit[-1] (the end speed): it is 0 only "
            "where the plan must stop there",
            lambda v, ds, a: _braking_pass(np.append(v[:-1], 0.0), ds, a),
        ),
        Mistake(
            "factor_2",
            "the factor 2: v_i^2 = v_{i+1}^2 + 2 a_brake ds_i (from v^2 = v0^2 - 2 a s)",
            lambda v, ds, a: _braking_pass(v, ds, a, factor=1.0),
        ),
        Mistake(
            "forward",
            "run the pass backwards, from the last point to the first: each point must still "
            "be able to brake down to every speed after it, down to the end speed",
            _forward_pass,
        ),
        Mistake(
            "limit_ahead",
            "use the v_{i+1} you have just computed, not v_limit[i+1]: braking for a slow "
            "point may have to start many points before it",
            lambda v, ds, a: _braking_pass(v, ds, a, ahead_from_limit=True),
        ),
    ),
)


# --- 4. Pure pursuit (Lesson 1) ----------------------------------------------------------


def pure_pursuit_reference(alpha: float, lookahead_m: float, wheelbase_m: float) -> float:
    """delta = atan(2 L sin(alpha) / L_d): the rear axle follows the arc through the target,
    of curvature 2 sin(alpha) / L_d, and a bicycle steers it with tan(delta) = L kappa
    (Snider 2009, eq. 6)."""
    return float(np.arctan(2.0 * wheelbase_m * np.sin(alpha) / lookahead_m))


PURE_PURSUIT = Exercise(
    name="pure_pursuit",
    title="4. pure pursuit",
    lesson="Lesson 1",
    reference=pure_pursuit_reference,
    package_answers=(pursuit.pure_pursuit_steer, pursuit.pure_pursuit_steer_single),
    random_case=lambda rng: (
        float(_rounded(rng, -1.2, 1.2, decimals=3)),
        float(_rounded(rng, 1.0, 20.0, decimals=1)),
        float(_rounded(rng, 2.0, 4.0)),
    ),
    fixed_cases=((0.3, 10.0, 3.0),),
    n_random=30,
    mistakes=(
        Mistake(
            "factor_2",
            "the factor 2: the arc through the target has radius R = L_d / (2 sin(alpha))",
            lambda al, ld, L: np.arctan(L * np.sin(al) / ld),
        ),
        Mistake(
            "arcsin",
            "arctan, not arcsin: a bicycle turning on radius R steers tan(delta) = L / R",
            lambda al, ld, L: np.arcsin(2 * L * np.sin(al) / ld),
        ),
        Mistake(
            "degrees",
            "return radians, not degrees (np.arctan already gives radians)",
            lambda al, ld, L: np.degrees(pure_pursuit_reference(al, ld, L)),
        ),
    ),
)
