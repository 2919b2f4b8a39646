"""The scalar fast path of `revo_lite.sim.drive` (one vehicle on Python floats), tested
equal to its batch-first form to 1e-9 (tests/test_single.py).

Why a second form: the batch-first code makes about 150 numpy calls per internal step,
and for one vehicle each costs 1-2 us of call overhead whatever the size of its arrays
(an internal step of one vehicle takes ~290 us there, of which almost nothing is
arithmetic). The same arithmetic on Python floats and the `math` module costs ~0.05 us an
operation. A training run steps one vehicle (`VelocityControlEnv`) between its network
updates, so this is where its time would go (docs/benchmarks.md, "Simulator, environment,
evaluation").

Read the batch-first code for the physics: `revo_lite.sim.vehicle` (tyres, the implicit
lateral step, the low-speed blend), `revo_lite.sim.roll` (the exact roll step, eq. (2)
for the loads), `revo_lite.sim.pursuit` (the steering law, whose scalar form
`pure_pursuit_steer_single` this module calls) and `revo_lite.sim.paths`
(`project`, `interpolate_along`). Everything here is a transcription of it, equation for
equation and in the same order of operations (the four-wheel sums too, which numpy adds
left to right), so that the two forms follow the same trajectory:
`tests/test_single.py` runs both on random paths and throttles and compares every state
variable to 1e-9. They are not bitwise equal: numpy's arctan2, arctan, tan and hypot
differ from the `math` module's in the last bit for a few per cent of arguments.

`DrivingSim` uses this form when it simulates one vehicle with the analytic roll engine
(`DrivingSim(..., scalar=False)` forces the batch form): its `step` delegates to
`ScalarStepper.step`. The state stays in the simulator's arrays between control steps,
so callers see no difference, and crosses over through public names only: the stepper
reads the `Vehicle`'s state and its read-only `cornering_stiffness`, `axle_stiffness`,
the roll engine's `load_coefficients` and `held_input`, and writes the vehicle's state
back (the roll's with `AnalyticRoll.set_state`); what `DrivingSim` tracks of the vehicle
(closest segments, deviation, first failure) goes in and out as a `Track`, which
`DrivingSim` stores itself.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from typing import NamedTuple

import numpy as np

from revo_lite.sim.params import G
from revo_lite.sim.paths import path_table
from revo_lite.sim.pursuit import pure_pursuit_steer_single
from revo_lite.sim.vehicle import (
    DYNAMIC_ABOVE_MPS,
    FAILURES,
    KINEMATIC_BELOW_MPS,
    implicit_matrix,
)


def clip(value: float, low: float, high: float) -> float:
    """np.clip for one float (np.clip itself costs ~4 us per call)."""
    return min(max(value, low), high)


def low_speed_weight(vx: float) -> float:
    """`revo_lite.sim.vehicle.low_speed_weight` for one speed."""
    w = (vx - KINEMATIC_BELOW_MPS) / (DYNAMIC_ABOVE_MPS - KINEMATIC_BELOW_MPS)
    return clip(w, 0.0, 1.0)


class PathLists:
    """One stacked (extended) path as Python lists, for `project` and `point_at`."""

    def __init__(self, points: np.ndarray, s: np.ndarray) -> None:
        table = path_table(points[None], s[None])  # the batch form's numbers, as lists
        self.x, self.y = table.x.tolist(), table.y.tolist()
        self.dx, self.dy = table.seg_x.tolist(), table.seg_y.tolist()  # segment vectors b - a
        self.len2 = table.seg_len2.tolist()
        self.s = table.s.tolist()

    def project(
        self, qx: float, qy: float, hint: int, window: int, reach_m=None
    ) -> tuple[float, float, int]:
        """`paths.project` with a hint (and `reach_m`), for one point: (s_closest, lateral
        offset, segment)."""
        n_pts = len(self.s)
        start = clip(hint - window // 4, 0, max(0, n_pts - 1 - window))
        s_low, s_high = -math.inf, math.inf
        if reach_m is not None:
            s_low, s_high = self.s[hint] - reach_m[0], self.s[hint] + reach_m[1]
        # The batch form clamps its candidates to the last segment; repeats of it never win
        # (argmin keeps the first of equal distances), so they are simply not visited here.
        best, best_d2 = start, math.inf
        for i in range(start, min(start + window, n_pts - 1)):
            if self.s[i] > s_high:  # beyond the reach, as all that follow
                break
            if self.s[i + 1] < s_low:  # ends before the reach
                continue
            rx, ry = qx - self.x[i], qy - self.y[i]
            sx, sy = self.dx[i], self.dy[i]
            t = (rx * sx + ry * sy) / self.len2[i]
            t = 0.0 if t < 0.0 else 1.0 if t > 1.0 else t  # clip(t, 0, 1), inlined: hot loop
            dx, dy = rx - t * sx, ry - t * sy
            d2 = dx * dx + dy * dy
            if d2 < best_d2:
                best, best_d2, best_t, best_rx, best_ry = i, d2, t, rx, ry
        cross = self.dx[best] * best_ry - self.dy[best] * best_rx
        d = math.sqrt(best_d2)
        s0 = self.s[best]
        return s0 + best_t * (self.s[best + 1] - s0), (d if cross >= 0 else -d), best

    def point_at(self, s_query: float) -> tuple[float, float]:
        """`paths.interpolate_along` for one arc length (straight beyond the ends)."""
        i = clip(bisect_right(self.s, s_query) - 1, 0, len(self.s) - 2)
        s0, s1 = self.s[i], self.s[i + 1]
        w = (s_query - s0) / (s1 - s0)
        return self.x[i] * (1.0 - w) + self.x[i + 1] * w, self.y[i] * (1.0 - w) + self.y[i + 1] * w


class SingleVehicle:
    """The state of one `Vehicle` (with its `AnalyticRoll`) as floats, and its step."""

    STATE = ("x", "y", "yaw", "vx", "vy", "yaw_rate", "steer", "ax", "ay")

    def __init__(self, vehicle) -> None:
        self.params = vehicle.params
        self.dt = vehicle.dt
        self.roll_engine = vehicle.roll_engine
        self.neg_stiffness = (-vehicle.cornering_stiffness).tolist()  # -C_i, FL FR RL RR
        self.axle_stiffness = vehicle.axle_stiffness.tolist()  # C_f, C_r
        self.discrete = [float(v) for v in self.roll_engine.discretisation(self.dt)]
        self.load_coefficients = [float(v) for v in self.roll_engine.load_coefficients]

    def load(self, vehicle) -> None:
        """Read the state of `vehicle` (N = 1) into floats."""
        for name in self.STATE:
            setattr(self, name, float(getattr(vehicle, name)[0]))
        self.slip = vehicle.slip[0].tolist()
        self.saturated = vehicle.saturated[0].tolist()
        self.loads = vehicle.loads[0].tolist()
        roll = self.roll_engine
        self.roll, self.roll_rate = float(roll.roll[0]), float(roll.roll_rate[0])
        self.roll_ay, self.roll_u = float(roll.ay[0]), float(roll.held_input[0])

    def store(self, vehicle) -> None:
        """Write the state back into `vehicle`, as new arrays (as `Vehicle.step` does)."""
        for name in self.STATE:
            setattr(vehicle, name, np.array([getattr(self, name)]))
        vehicle.slip = np.array([self.slip])
        vehicle.saturated = np.array([self.saturated])
        vehicle.loads = np.array([self.loads])
        self.roll_engine.set_state(
            np.array([self.roll]),
            np.array([self.roll_rate]),
            np.array([self.roll_ay]),
            np.array([self.roll_u]),
        )

    # ------------------------------------------------------------------
    def tyre_forces(self, tau: float, steer: float) -> tuple[list, list]:
        """`Vehicle.tyre_forces`: (F_x, F_y) per wheel FL, FR, RL, RR in the wheel frames;
        sets `slip` (front, rear) and `saturated` (per wheel)."""
        p = self.params
        vx_safe = max(self.vx, 1e-3)  # slip is undefined at standstill
        alpha_f = math.atan2(self.vy + p.cg_to_front_m * self.yaw_rate, vx_safe) - steer
        alpha_r = math.atan2(self.vy - p.cg_to_rear_m * self.yaw_rate, vx_safe)
        w = low_speed_weight(self.vx)
        if w < 1.0:
            alpha_f, alpha_r = w * alpha_f, w * alpha_r
        self.slip = [alpha_f, alpha_r]
        drive = 0.0 if tau > 0 and self.vx >= p.v_max_mps else tau  # cuts out at v_max
        drive = 0.0 if drive < 0 and self.vx <= 0.0 else drive  # brakes do not reverse
        fx = drive * p.max_wheel_force_n / 4.0
        forces_x, forces_y, self.saturated = [], [], []
        for load, neg_c, alpha in zip(
            self.loads, self.neg_stiffness, (alpha_f, alpha_f, alpha_r, alpha_r), strict=True
        ):
            fy = neg_c * alpha
            demand = math.hypot(fx, fy)  # friction circle |F| <= mu F_z
            limit = p.mu * max(load, 0.0)
            saturated = demand > limit
            scale = limit / max(demand, 1e-12) if saturated else 1.0
            forces_x.append(fx * scale)
            forces_y.append(fy * scale)
            self.saturated.append(saturated)
        return forces_x, forces_y

    def step(self, tau: float, steer: float, cos_yaw: float, sin_yaw: float) -> None:
        """`Vehicle.step` for one vehicle; cos_yaw, sin_yaw of the current heading."""
        p = self.params
        tau = clip(tau, -1.0, 1.0)
        steer = clip(steer, -p.max_steer_rad, p.max_steer_rad)
        (fx0, fx1, bx2, bx3), (fy0, fy1, by2, by3) = self.tyre_forces(tau, steer)
        cd, sd = math.cos(steer), math.sin(steer)  # front wheels: into the body frame
        bx0, by0 = fx0 * cd - fy0 * sd, fx0 * sd + fy0 * cd
        bx1, by1 = fx1 * cd - fy1 * sd, fx1 * sd + fy1 * cd
        sum_fx, sum_fy = bx0 + bx1 + bx2 + bx3, by0 + by1 + by2 + by3
        yaw_moment = (
            p.cg_to_front_m * (by0 + by1)
            - p.cg_to_rear_m * (by2 + by3)
            + 0.5 * p.track_m * (bx1 + bx3 - bx0 - bx2)
        )
        dt, vx0, vy0, r0 = self.dt, self.vx, self.vy, self.yaw_rate
        vx = vx0 + dt * (sum_fx / p.mass_kg + vy0 * r0)
        # The linearly implicit trapezoidal step, (I - dt/2 J) d = dt f, by Cramer's rule.
        f_vy = sum_fy / p.mass_kg - vx0 * r0
        f_r = yaw_moment / p.yaw_inertia_kgm2
        inv_v = 1.0 / max(vx0, 1e-3)
        m11, m12, m21, m22 = implicit_matrix(p, self.axle_stiffness, vx0, inv_v, cd, 0.5 * dt)
        scale = dt / (m11 * m22 - m12 * m21)
        vy = vy0 + scale * (m22 * f_vy - m12 * f_r)
        r = r0 + scale * (m11 * f_r - m21 * f_vy)
        ay_dyn = (vy - vy0) / dt + vx0 * 0.5 * (r + r0)
        vx = clip(vx, 0.0, p.v_max_mps)
        ay = ay_dyn
        if vx < DYNAMIC_ABOVE_MPS:  # the low-speed blend into the kinematic bicycle
            w = low_speed_weight(vx)
            r_kin = vx * math.tan(steer) / p.wheelbase_m
            r = w * r + (1.0 - w) * r_kin
            vy = w * vy + (1.0 - w) * r_kin * p.cg_to_rear_m
            ay = w * ay_dyn + (1.0 - w) * vx * r
        self.x = self.x + dt * (vx * cos_yaw - vy * sin_yaw)
        self.y = self.y + dt * (vx * sin_yaw + vy * cos_yaw)
        self.yaw = self.yaw + dt * r
        self.vx, self.vy, self.yaw_rate, self.steer = vx, vy, r, steer
        self.ax = sum_fx / p.mass_kg
        self.ay = ay
        self.roll_step(ay)
        self.update_loads()

    def roll_step(self, ay: float) -> None:
        """`AnalyticRoll.step`: the exact zero-order-hold step of the roll equation."""
        p = self.params
        p00, p01, p10, p11, g0, g1 = self.discrete
        phi, rate = self.roll, self.roll_rate
        msh = p.sprung_mass_kg * p.roll_arm_m
        u = msh * (ay * math.cos(phi) + G * (math.sin(phi) - phi)) / p.roll_inertia_kgm2
        self.roll = p00 * phi + p01 * rate + g0 * u
        self.roll_rate = p10 * phi + p11 * rate + g1 * u
        self.roll_ay, self.roll_u = ay, u

    def update_loads(self) -> None:
        """`AnalyticRoll.side_loads` (eq. (2)) and `roll.wheel_loads`: loads FL, FR, RL, RR."""
        p = self.params
        k_phi, k_rate, k_ay, k_u = self.load_coefficients
        moment = (
            k_phi * self.roll + k_rate * self.roll_rate + k_ay * self.roll_ay + k_u * self.roll_u
        )
        half = 0.5 * p.mass_kg * G
        transfer = clip(moment / p.track_m, -half, half)
        left, right = half - transfer, half + transfer
        m, h, wb = p.mass_kg, p.cg_height_m, p.wheelbase_m
        axle_transfer = clip(
            m * self.ax * h / wb, -m * G * p.cg_to_front_m / wb, m * G * p.cg_to_rear_m / wb
        )
        front = m * G * p.cg_to_rear_m / wb - axle_transfer
        rear = m * G * p.cg_to_front_m / wb + axle_transfer
        weight = p.mass_kg * G
        ff, fr = front / weight, rear / weight
        self.loads = [left * ff, right * ff, left * fr, right * fr]

    def failures(self) -> dict[str, bool]:
        """`Vehicle.failures`: roll, lift_off, slide."""
        p = self.params
        sat = self.saturated
        limit = p.slide_slip_limit_rad
        return {
            "roll": abs(self.roll) > p.alpha_max_rad,
            "lift_off": min(self.loads) <= 0.0,
            "slide": (sat[0] and sat[1] and abs(self.slip[0]) > limit)
            or (sat[2] and sat[3] and abs(self.slip[1]) > limit),
        }


class Track(NamedTuple):
    """What `DrivingSim` tracks of its one vehicle besides the vehicle's own state, as
    floats: what a control step starts from and what it leaves."""

    hint: int  # closest path segment of the CoM (where the next projection starts)
    rear_hint: int  # ... of the rear axle (pure pursuit's)
    progress: float  # arc length of the CoM's closest point [m]
    deviation: float  # signed distance of the CoM from the path [m]
    max_abs_deviation: float  # largest |deviation| so far [m]
    failure: str  # the first failure so far ("" if none)
    reached_end: bool  # passed its path's end without failing: failures no longer count


class ScalarStepper:
    """`DrivingSim.step` for a simulator of one vehicle (analytic roll engine), on floats.

    `DrivingSim` makes one and delegates to `step`; `use_path` gives it each new path."""

    def __init__(self, vehicle, params, pursuit, substeps: int, window: int, reach_m) -> None:
        self.floats = SingleVehicle(vehicle)
        self.params, self.pursuit, self.substeps = params, pursuit, substeps
        self.window, self.reach_m = window, reach_m
        self.path: PathLists | None = None

    def use_path(self, points: np.ndarray, s: np.ndarray) -> None:
        """The (extended) path the vehicle follows from now on: points (P, 2), arc lengths (P,)."""
        self.path = PathLists(points, s)

    def step(self, vehicle, tau: float, track: Track) -> tuple[Track, str]:
        """One control step of `vehicle` (its state read, stepped, written back) from
        `track`: the new track and the failure of this step ("" if none)."""
        path, floats, p = self.path, self.floats, self.params
        floats.load(vehicle)
        hint, rear_hint = track.hint, track.rear_hint
        max_abs_deviation = track.max_abs_deviation
        failure, new_failure = track.failure, ""
        still_open = not track.reached_end
        b, cfg, window, reach_m = p.cg_to_rear_m, self.pursuit, self.window, self.reach_m
        for _ in range(self.substeps):
            # Pure pursuit from the rear axle (`DrivingSim.steering`).
            cos_yaw, sin_yaw = math.cos(floats.yaw), math.sin(floats.yaw)
            rear_x, rear_y = floats.x - b * cos_yaw, floats.y - b * sin_yaw
            s_rear, _, rear_hint = path.project(
                rear_x, rear_y, rear_hint, self.window, self.reach_m
            )
            target = path.point_at(s_rear + cfg.lookahead(floats.vx))
            steer = pure_pursuit_steer_single(
                (rear_x, rear_y), floats.yaw, target, floats.vx, p, cfg.understeer_feedforward
            )
            floats.step(tau, steer, cos_yaw, sin_yaw)
            progress, deviation, hint = path.project(floats.x, floats.y, hint, window, reach_m)
            max_abs_deviation = max(max_abs_deviation, abs(deviation))
            if failure == "" and still_open:
                flags = floats.failures()
                flags["deviation"] = abs(deviation) > p.d_max_m
                failure = new_failure = next((name for name in FAILURES if flags[name]), "")
        floats.store(vehicle)
        after = Track(
            hint, rear_hint, progress, deviation, max_abs_deviation, failure, track.reached_end
        )
        return after, new_failure
