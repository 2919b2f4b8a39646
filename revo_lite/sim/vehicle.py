"""The hand-coded planar rigid-body vehicle, batch-first (N vehicles at once).

State per vehicle: position (x, y), yaw psi, body-frame velocities v_x
(forward) and v_y (left), yaw rate r. Plus a roll engine (`revo_lite.sim.roll` or
`revo_lite.sim.contact`) that turns the lateral acceleration into roll angle and
left/right wheel loads.

Equations of motion in the body frame (Rajamani 2012, "Vehicle Dynamics and
Control", sec. 2.3 and 2.5; Gillespie 1992, ch. 6):

    m (v_x' - v_y r) = sum F_x
    m (v_y' + v_x r) = sum F_y
    I_z r'           = a F_yf - b F_yr + (t/2) (F_x,right - F_x,left)
    x' = v_x cos psi - v_y sin psi,  y' = v_x sin psi + v_y cos psi,  psi' = r

with front-wheel forces rotated by the steering angle delta into the body frame.

Tyres (per wheel i, loads F_z,i from the load-transfer model):

* slip angles (single-track kinematics):
  alpha_f = atan2(v_y + a r, v_x) - delta,  alpha_r = atan2(v_y - b r, v_x);
* lateral force, linear in slip: F_y,i = -C_i alpha_axle, with the cornering
  stiffness C_i = c_axle * (static load of wheel i). The stiffness is fixed, as
  in Rajamani's linear tyre model: real tyres are degressive in load, and a
  stiffness proportional to the *instantaneous* load makes this vehicle oversteer
  violently under full braking (front axle +37.6 %, rear -43.0 % load; the
  understeer gradient K_us = (m/L)(b/C_f - a/C_r) turns from +0.0139 rad/g
  (0.80 deg/g) to -0.104 rad/g, critical speed sqrt(-L/K_us) = 16.8 m/s), an artefact that
  real cars avoid with degressive tyres and front-biased brakes. The
  instantaneous load still matters through the friction circle below (a lifted
  wheel transmits nothing);
* longitudinal force: tau * F_max / 4 on every wheel (4x4 drive and brakes);
* friction circle: if sqrt(F_x^2 + F_y^2) > mu F_z,i both are scaled down onto
  the circle; the tyre is then *saturated*.

Normal loads: longitudinal transfer m a_x h / L between the axles, lateral
transfer from the roll engine (see `revo_lite.sim.roll`). Both use the
accelerations of the previous step (an explicit, one-step lag of 0.02 s;
avoids an algebraic loop and is far below the 1.3 Hz roll mode). As the
cornering stiffness is fixed, the loads act only through the friction circle:
in the linear range the lag changes no transient.

Integration (internal step dt, 0.02 s by default). The lateral/yaw mode is
fast: at 15 m/s its eigenvalues are -5.6 +- 1.8i 1/s (time constant ~0.18 s),
and explicit Euler would shorten time constants by ~ |lambda| dt / 2: its yaw-rate
rise time after a step steer at 15 m/s is 6.5 % shorter than linear theory (3.2 % at
0.01 s, 0.6 % at 0.002 s: first order in dt). Hence:

* v_y and r: one linearly implicit trapezoidal step (one-stage Rosenbrock
  method with gamma = 1/2; Hairer & Wanner, "Solving ODEs II", sec. IV.7):
  (I - dt/2 J) d = dt f(v_y, r), with J the state matrix of the linear bicycle
  at the current v_x. For the linear bicycle this *is* the trapezoidal rule
  (2nd order, A-stable); it needs one tyre-force evaluation, like Euler, plus a
  2x2 solve per vehicle. Rise time at 0.02 s: within 0.25 % of linear theory.
* v_x: explicit Euler (the drive force does not depend on v_x: not stiff).
* x, y, psi: semi-implicit Euler with the new velocities (first order; 1 cm
  over 55 m between 0.02 and 0.01 s).
* roll: the exact zero-order-hold discretisation of the linear roll equation
  (`revo_lite.sim.roll.AnalyticRoll`), fed with the step's mean a_y.

Low speed: the dynamic single-track model is stiff as v_x -> 0 (its lateral
eigenvalue is ~ C / (m v_x)). Below 3 m/s its lateral velocity and yaw rate
are blended into the kinematic bicycle (r = v_x tan(delta) / L, v_y = b r),
fully kinematic below 1 m/s (Rajamani sec. 2.2 for the kinematic model).
The tyres' slip angles are blended with the same weight w(v_x) (`low_speed_weight`):
alpha_eff = w alpha, so the lateral forces fade out below 3 m/s and vanish below
1 m/s. The kinematic bicycle assumes exactly that - the wheels roll where they
point, with no slip (Rajamani sec. 2.2) - and the CommonRoad single-track model
(`vehicle_dynamics_st` of commonroad-vehicle-models) likewise switches to the
kinematic model below |v| = 0.1 m/s, where its slip angles divide by ~0; here the
switch is a ramp, so forces stay continuous. Without it, at standstill
(v_y = r = 0) the slip formula gives
alpha_f = -delta: a front tyre force C_f delta across the steered wheel whose
body-x component, -C_f delta sin(delta), outweighed full drive from about 23 deg
of steer, and the car could not start on curves tighter than ~5 m radius. Above
3 m/s (w = 1) the dynamic model is untouched, bit for bit.

Speed: the drive force cuts out at v_max and the brakes cannot reverse the
vehicle, so 0 <= v_x <= v_max (the paper's 0 <= v <= v_max).

Scope - what this model is *not*. revo_lite is a linear-handling, load-transfer
and roll model, not a limit-handling model:

* no combined-slip reduction: a tyre gives its full linear F_y until the
  friction circle sqrt(F_x^2 + F_y^2) <= mu F_z clips the total;
* no wheel-spin degree of freedom: F_x is commanded directly, so wheels never
  lock under braking or spin up under drive;
* no pitch dynamics (longitudinal load transfer is instantaneous, m a_x h / L);
* rigid tyres (no vertical or lateral tyre compliance).

An outside cross-check against CommonRoad's single-track and multi-body models
(commonroad-vehicle-models 3.0.2, parameters mapped to VehicleParams)
found steady cornering within 0.12 % (single-track) and 0.34 % (multi-body) at
10-20 m/s, but in braking while cornering those models show a 2-3x higher yaw
rate (brake-in-turn oversteer), and at mu = 0.8 a rear-lock spin, while this
model stays benign and flags no failure. At the paper's mu = 5 the cross-check
found that this never binds (the 4 deg roll limit comes first); do not take the
model to braking in a turn at mu of order 1 or below.
"""

from __future__ import annotations

import numpy as np

from revo_lite.sim.params import G, VehicleParams
from revo_lite.sim.roll import AnalyticRoll, wheel_loads

ROLL_ENGINES = ("analytic", "pymunk")
KINEMATIC_BELOW_MPS = 1.0  # fully kinematic below this speed
DYNAMIC_ABOVE_MPS = 3.0  # fully dynamic above this speed
FAILURES = ("roll", "deviation", "lift_off", "slide")  # names reported on failure


def make_roll_engine(name: str, params: VehicleParams, n: int):
    if name == "analytic":
        return AnalyticRoll(params, n)
    if name == "pymunk":
        # Imported here, where it is chosen: the default engine (analytic) needs no pymunk,
        # so `import revo_lite` does not load it.
        from revo_lite.sim.contact import PymunkRoll

        return PymunkRoll(params, n)
    raise ValueError(f"unknown roll engine {name!r}; choose one of {ROLL_ENGINES}")


class Vehicle:
    """N planar vehicles with tyres, load transfer and a roll engine.

    All state attributes are float arrays of shape (N,); `loads` is (N, 4) in
    the order FL, FR, RL, RR. `step(tau, steer)` advances all vehicles by the
    internal step `dt`.
    """

    def __init__(
        self,
        params: VehicleParams | None = None,
        n: int = 1,
        roll_engine: str = "analytic",
        dt: float = 0.02,
    ) -> None:
        if n < 1:
            raise ValueError(f"need at least one vehicle, got n={n}")
        if not dt > 0:
            raise ValueError(f"internal step must be positive, got dt={dt}")
        self.params = p = params or VehicleParams()
        self.n = n
        self.dt = dt
        self.roll_engine = make_roll_engine(roll_engine, self.params, n)
        z = np.zeros
        self.x, self.y, self.yaw = z(n), z(n), z(n)
        self.vx, self.vy, self.yaw_rate = z(n), z(n), z(n)
        self.steer = z(n)  # front steering angle delta [rad]
        self.ax, self.ay = z(n), z(n)  # body-frame accelerations sum(F)/m [m/s^2]
        self.slip = z((n, 2))  # slip angles front, rear [rad]
        self.saturated = np.zeros((n, 4), dtype=bool)  # tyre on the friction circle
        self.loads = z((n, 4))
        # Cornering stiffness of each wheel [N/rad], from its *static* load (see docstring).
        c = np.array([p.cornering_coeff_front_per_rad] * 2 + [p.cornering_coeff_rear_per_rad] * 2)
        self._cornering_stiffness = c * static_loads(self.params)
        # Axle cornering stiffnesses C_f, C_r [N/rad] of the linear bicycle (for the Jacobian).
        self._axle_stiffness = self._cornering_stiffness.reshape(2, 2).sum(axis=1)
        self.reset(z(n), z(n), z(n), z(n))

    # ------------------------------------------------------------------
    def reset(self, x, y, yaw, speed, mask: np.ndarray | None = None) -> None:
        """Place vehicles at (x, y) heading `yaw` driving straight at `speed`."""
        sel = np.ones(self.n, bool) if mask is None else np.asarray(mask, bool)
        speed = np.broadcast_to(np.asarray(speed, float), (self.n,))
        if np.any(speed[sel] < 0) or np.any(speed[sel] > self.params.v_max_mps):
            raise ValueError(f"initial speed must lie in [0, {self.params.v_max_mps}] m/s")
        for name, value in (("x", x), ("y", y), ("yaw", yaw), ("vx", speed)):
            getattr(self, name)[sel] = np.broadcast_to(np.asarray(value, float), (self.n,))[sel]
        for name in ("vy", "yaw_rate", "steer", "ax", "ay"):
            getattr(self, name)[sel] = 0.0
        self.slip[sel] = 0.0
        self.saturated[sel] = False
        self.roll_engine.reset(None if mask is None else sel)
        self._update_loads()

    def _update_loads(self) -> None:
        f_left, f_right = self.roll_engine.side_loads()
        self.loads = wheel_loads(self.params, self.ax, f_left, f_right)

    # ------------------------------------------------------------------
    @property
    def speed(self) -> np.ndarray:
        """Speed of the CoM [m/s]."""
        return np.hypot(self.vx, self.vy)

    @property
    def cornering_stiffness(self) -> np.ndarray:
        """Cornering stiffness of each wheel FL, FR, RL, RR [N/rad] (read-only)."""
        return self._cornering_stiffness

    @property
    def axle_stiffness(self) -> np.ndarray:
        """Axle cornering stiffnesses C_f, C_r of the linear bicycle [N/rad] (read-only)."""
        return self._axle_stiffness

    @property
    def roll(self) -> np.ndarray:
        """Body roll angle relative to the ground [rad], positive = leaning right."""
        return self.roll_engine.roll

    @property
    def roll_rate(self) -> np.ndarray:
        return self.roll_engine.roll_rate

    # ------------------------------------------------------------------
    def tyre_forces(
        self, tau: np.ndarray, steer: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Tyre forces in each wheel's frame, (F_x (N,4), F_y (N,4), slip (N,2), saturated).

        `slip` is the effective slip angle w(v_x) alpha of the low-speed blend (module
        docstring): the dynamic single-track slip from 3 m/s on, none below 1 m/s.
        """
        p = self.params
        vx_safe = np.maximum(self.vx, 1e-3)  # slip is undefined at standstill
        alpha_f = np.arctan2(self.vy + p.cg_to_front_m * self.yaw_rate, vx_safe) - steer
        alpha_r = np.arctan2(self.vy - p.cg_to_rear_m * self.yaw_rate, vx_safe)
        w = low_speed_weight(self.vx)
        # (w == 1 above 3 m/s: skip two multiplications in the common case. The test is
        # `w.min() < 1`, not `not w.all()`: any w > 0 counts as true, and the blend between
        # 1 and 3 m/s must not depend on the other vehicles of the batch.)
        if w.min() < 1.0:
            alpha_f, alpha_r = w * alpha_f, w * alpha_r
        fz = np.maximum(self.loads, 0.0)  # a lifted wheel carries and transmits nothing
        slip = np.empty((self.n, 2))
        slip[:, 0], slip[:, 1] = alpha_f, alpha_r
        fy = -self._cornering_stiffness * np.repeat(slip, 2, axis=1)  # FL, FR, RL, RR
        # Drive force cuts out at v_max; brakes only resist motion (no reversing).
        drive = np.where((tau > 0) & (self.vx >= p.v_max_mps), 0.0, tau)
        drive = np.where((drive < 0) & (self.vx <= 0.0), 0.0, drive)
        fx = (drive * p.max_wheel_force_n / 4.0)[:, None]  # the same on all 4 wheels
        # Friction circle: |F| <= mu F_z.
        demand = np.hypot(fx, fy)
        limit = p.mu * fz
        saturated = demand > limit
        scale = np.where(saturated, limit / np.maximum(demand, 1e-12), 1.0)
        return fx * scale, fy * scale, slip, saturated

    def step(self, tau: np.ndarray, steer: np.ndarray) -> None:
        """Advance all vehicles by `dt` with throttle/brake tau in [-1, 1] and steering."""
        p = self.params
        tau = np.clip(np.broadcast_to(tau, (self.n,)), -1.0, 1.0)
        steer = np.clip(np.broadcast_to(steer, (self.n,)), -p.max_steer_rad, p.max_steer_rad)
        fx, fy, self.slip, self.saturated = self.tyre_forces(tau, steer)
        # Front wheels (0, 1) are steered: rotate their forces into the body frame.
        cd, sd = np.cos(steer)[:, None], np.sin(steer)[:, None]
        bx, by = fx, fy  # (new arrays from tyre_forces: safe to change in place)
        bx[:, :2], by[:, :2] = fx[:, :2] * cd - fy[:, :2] * sd, fx[:, :2] * sd + fy[:, :2] * cd
        sum_fx, sum_fy = bx.sum(1), by.sum(1)
        half_t = 0.5 * p.track_m
        yaw_moment = (
            p.cg_to_front_m * by[:, :2].sum(1)
            - p.cg_to_rear_m * by[:, 2:].sum(1)
            + half_t * (bx[:, 1] + bx[:, 3] - bx[:, 0] - bx[:, 2])
        )
        dt = self.dt
        # Longitudinal speed: explicit Euler (not stiff: the drive force does not depend on v_x).
        vx = self.vx + dt * (sum_fx / p.mass_kg + self.vy * self.yaw_rate)
        # Lateral velocity and yaw rate: one linearly implicit trapezoidal step (see the
        # module docstring, "Integration"): (I - dt/2 J) d = dt f(v_y, r), d solved per
        # vehicle by Cramer's rule, J the linear bicycle's state matrix at the current v_x.
        f_vy = sum_fy / p.mass_kg - self.vx * self.yaw_rate
        f_r = yaw_moment / p.yaw_inertia_kgm2
        inv_v = 1.0 / np.maximum(self.vx, 1e-3)
        m11, m12, m21, m22 = implicit_matrix(
            p, self._axle_stiffness, self.vx, inv_v, cd[:, 0], 0.5 * dt
        )
        scale = dt / (m11 * m22 - m12 * m21)  # dt / det, Cramer's rule
        vy = self.vy + scale * (m22 * f_vy - m12 * f_r)
        r = self.yaw_rate + scale * (m11 * f_r - m21 * f_vy)
        # Mean lateral acceleration over the step, (v_y' + v_x r) averaged: for the trapezoidal
        # rule the mean of f is the increment over dt, so this is second-order accurate too.
        ay_dyn = (vy - self.vy) / dt + self.vx * 0.5 * (r + self.yaw_rate)
        vx = np.clip(vx, 0.0, p.v_max_mps)
        # Lateral acceleration felt by the body (the step's mean).
        ay = ay_dyn
        # Blend into the kinematic bicycle at low speed (see module docstring). Skipped when
        # every vehicle is above DYNAMIC_ABOVE_MPS (w = 1 gives bitwise the same): this saves
        # what the implicit step above costs, in the common case.
        if vx.min() < DYNAMIC_ABOVE_MPS:
            w = low_speed_weight(vx)
            r_kin = vx * np.tan(steer) / p.wheelbase_m
            r = w * r + (1.0 - w) * r_kin
            vy = w * vy + (1.0 - w) * r_kin * p.cg_to_rear_m
            # Blended like v_y and r, so that a stopped vehicle with its wheels turned (slip
            # undefined) has none.
            ay = w * ay_dyn + (1.0 - w) * vx * r
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        self.x = self.x + dt * (vx * c - vy * s)
        self.y = self.y + dt * (vx * s + vy * c)
        self.yaw = self.yaw + dt * r
        self.vx, self.vy, self.yaw_rate, self.steer = vx, vy, r, steer
        self.ax = sum_fx / p.mass_kg
        self.ay = ay
        self.roll_engine.step(self.ay, dt)
        self._update_loads()

    # ------------------------------------------------------------------
    def failures(self) -> dict[str, np.ndarray]:
        """Instability flags (N,) that do not need the path: roll, lift_off, slide."""
        p = self.params
        # An axle slides when both its tyres are on the friction circle and its slip angle
        # is past the stated limit (a single unloaded wheel spinning up is not sliding).
        axle_saturated = self.saturated.reshape(self.n, 2, 2).all(axis=2)  # front, rear
        sliding = axle_saturated & (np.abs(self.slip) > p.slide_slip_limit_rad)
        return {
            "roll": np.abs(self.roll) > p.alpha_max_rad,
            "lift_off": np.min(self.loads, axis=1) <= 0.0,
            "slide": sliding.any(axis=1),
        }


def implicit_matrix(params: VehicleParams, axle_stiffness, vx, inv_v, cos_steer, h: float):
    """Entries of I - h J, J = d(v_y', r')/d(v_y, r) of the linear bicycle, for arrays (N,)
    or floats alike (arithmetic only: `revo_lite.sim.single` calls it on floats).

    With axle stiffnesses C_f cos(delta), C_r and s = 1 / v_x (Rajamani 2012, sec. 2.3):
    J = [[-(C_f + C_r) s / m,            -(a C_f - b C_r) s / m - v_x],
         [-(a C_f - b C_r) s / I_z,      -(a^2 C_f + b^2 C_r) s / I_z]],
    `inv_v` = 1 / max(v_x, 1e-3). The stiffness is the fixed linear one also on the friction
    circle, where the true derivative is smaller: the step is then a W-method (approximate
    Jacobian), first order, and more damped than the explicit Euler step it replaces.
    """
    p = params
    cf_s, cr_s = axle_stiffness
    cf = (cf_s * cos_steer) * inv_v  # C_f s
    cr = cr_s * inv_v  # C_r s
    a, b, hm, hi = p.cg_to_front_m, p.cg_to_rear_m, h / p.mass_kg, h / p.yaw_inertia_kgm2
    moment = a * cf - b * cr
    return (
        1.0 + hm * (cf + cr),
        hm * moment + h * vx,
        hi * moment,
        1.0 + hi * (a * a * cf + b * b * cr),
    )


def low_speed_weight(vx: np.ndarray) -> np.ndarray:
    """Weight w of the dynamic model in the low-speed blend: 0 below KINEMATIC_BELOW_MPS,
    1 above DYNAMIC_ABOVE_MPS, linear in between (used by `tyre_forces` and `Vehicle.step`)."""
    w = (np.asarray(vx, float) - KINEMATIC_BELOW_MPS) / (DYNAMIC_ABOVE_MPS - KINEMATIC_BELOW_MPS)
    return np.clip(w, 0.0, 1.0)


def static_loads(params: VehicleParams) -> np.ndarray:
    """Per-wheel loads at rest, FL, FR, RL, RR [N] (sum m g)."""
    half = 0.5 * params.mass_kg * G
    return wheel_loads(params, np.zeros(1), np.array([half]), np.array([half]))[0]
