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


# The vehicles of the random cases: the paper's car and others, heavier or lighter, lower or
# higher, narrower or wider, softer or stiffer in roll, slower or faster, so that a function
# that takes any of these numbers from the paper's car instead of `params` meets a case where
# it matters. (Each combination is a valid VehicleParams: the roll stiffness exceeds
# m_s g h' for the heaviest and highest of them.)
MASSES_KG = (1500.0, 3200.0, 8000.0)  # sprung mass 7/8 of it, as the paper's car's
TRACKS_M = (1.6, 2.1, 2.5)
CG_HEIGHTS_M = (0.6, 0.9, 1.3)
ROLL_STIFFNESSES_NM_PER_RAD = (165_000.0, 300_000.0, 600_000.0)
V_MAXES_MPS = (20.0, 30.0, 40.0)


def _random_vehicle(rng: np.random.Generator) -> VehicleParams:
    mass = float(rng.choice(MASSES_KG))
    return VehicleParams(
        mass_kg=mass,
        sprung_mass_kg=0.875 * mass,
        width_m=float(rng.choice(TRACKS_M)),
        cg_height_m=float(rng.choice(CG_HEIGHTS_M)),
        roll_stiffness_nm_per_rad=float(rng.choice(ROLL_STIFFNESSES_NM_PER_RAD)),
        v_max_mps=float(rng.choice(V_MAXES_MPS)),
        mu=float(rng.choice([0.3, 0.8, 5.0])),
        alpha_max_deg=float(rng.choice([4.0, 30.0])),
    )


def _random_curvatures(rng: np.random.Generator) -> tuple:
    kappa = _rounded(rng, -0.2, 0.2, int(rng.integers(2, 8)), decimals=3)
    kappa[rng.random(kappa.shape) < 0.2] = 0.0
    return kappa, _random_vehicle(rng)


def _lateral_limit(p: VehicleParams, alpha_max: float, tipover=None, roll_gradient=None) -> float:
    """The smallest lateral acceleration limit [m/s^2]: sliding, rollover, roll limit (with
    the rollover limit or the roll gradient given in place of the vehicle's, for a mistake)."""
    tipover = p.tipover_accel_mps2 if tipover is None else tipover
    roll_gradient = p.roll_gradient_rad_per_mps2 if roll_gradient is None else roll_gradient
    return min(p.mu * G, tipover, alpha_max / roll_gradient)


def _speed(a_lat: float, kappa, v_max: float) -> np.ndarray:
    with np.errstate(divide="ignore"):
        return np.minimum(np.sqrt(a_lat / np.abs(kappa)), v_max)


PAPER_CAR = VehicleParams()


def _v_max_only_on_straights(kappa, p: VehicleParams) -> np.ndarray:
    a_lat = _lateral_limit(p, p.alpha_max_rad)
    with np.errstate(divide="ignore"):
        return np.where(kappa == 0, p.v_max_mps, np.sqrt(a_lat / np.abs(kappa)))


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
    # and a right turn; then gentle curves, where sqrt(6.51 / |kappa|) = 36 and 40 m/s
    # exceed v_max = 30 m/s. Then three other vehicles, each showing one number taken from the
    # paper's car: a narrow high one (width 1.6 m, CoG 1.3 m, roll limit 30 deg: its rollover
    # limit 6.04 m/s^2 binds, the paper's car's is 11.45); a heavier one (4000 kg: its roll
    # gradient gives 5.07 m/s^2 at 4 deg, the paper's car's 6.51); a slower one (v_max 20).
    fixed_cases=(
        (np.array([0.05, -0.02]), VehicleParams(alpha_max_deg=0.1)),
        (np.array([0.0, 0.05, -0.1, 0.2]), VehicleParams()),
        (np.array([0.005, -0.004, 0.0]), VehicleParams()),
        (np.array([0.1, -0.05]), VehicleParams(width_m=1.6, cg_height_m=1.3, alpha_max_deg=30.0)),
        (np.array([0.1, -0.05]), VehicleParams(mass_kg=4000.0, sprung_mass_kg=3500.0)),
        (np.array([0.0, 0.01]), VehicleParams(v_max_mps=20.0)),
    ),
    mistakes=(
        Mistake(
            "no_roll_limit",
            "the roll limit alpha_max / G_phi (params.alpha_max_rad / "
            "params.roll_gradient_rad_per_mps2) caps the lateral acceleration too, besides "
            "sliding and rollover",
            lambda k, p: _speed(min(p.mu * G, p.tipover_accel_mps2), k, p.v_max_mps),
        ),
        Mistake(
            "no_v_max",
            "cap at v_max (params.v_max_mps): on a straight (kappa = 0) every "
            "sqrt(a / |kappa|) is infinite",
            lambda k, p: _speed(_lateral_limit(p, p.alpha_max_rad), k, np.inf),
        ),
        Mistake(
            "v_max_only_on_straights",
            "cap every point at v_max, not only the straights: on a gentle curve "
            "sqrt(a / |kappa|) exceeds v_max too, v_lim = min(sqrt(a / |kappa|), v_max)",
            _v_max_only_on_straights,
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
            lambda k, p: _speed(_lateral_limit(p, p.alpha_max_deg), k, p.v_max_mps),
        ),
        Mistake(
            "only_sliding",
            "take the smallest of the three lateral limits: sliding mu g, rollover "
            "g t / (2 h) (params.tipover_accel_mps2) and the roll limit alpha_max / G_phi",
            lambda k, p: _speed(p.mu * G, k, p.v_max_mps),
        ),
        Mistake(
            "paper_rollover",
            "the rollover limit g t / (2 h) of the vehicle passed in: params.track_m and "
            "params.cg_height_m (or params.tipover_accel_mps2), not the paper's 2.1 m and 0.9 m",
            lambda k, p: _speed(
                _lateral_limit(p, p.alpha_max_rad, tipover=PAPER_CAR.tipover_accel_mps2),
                k,
                p.v_max_mps,
            ),
        ),
        Mistake(
            "paper_roll_gradient",
            "the roll gradient G_phi of the vehicle passed in, "
            "params.roll_gradient_rad_per_mps2: it changes with the mass, the CoG height and "
            "the roll stiffness, so it is not the paper's car's",
            lambda k, p: _speed(
                _lateral_limit(
                    p, p.alpha_max_rad, roll_gradient=PAPER_CAR.roll_gradient_rad_per_mps2
                ),
                k,
                p.v_max_mps,
            ),
        ),
        Mistake(
            "paper_v_max",
            "the speed cap of the vehicle passed in, params.v_max_mps, not the paper's 30 m/s",
            lambda k, p: _speed(_lateral_limit(p, p.alpha_max_rad), k, PAPER_CAR.v_max_mps),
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
            "in_place",
            "the pass wrote into the caller's v_limit (`v = v_limit` names the same array, it "
            "does not copy it): start from a copy, v = np.array(v_limit, dtype=float) "
            "(or v_limit.copy())",
            changed="v_limit",
        ),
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
    n_random=60,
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
