"""Closed loop: N vehicles following N paths, steered by pure pursuit (batch-first).

This is the paper's plant as the velocity controller sees it: every control
step (0.2 s) it chooses tau; inside, the vehicle is simulated with a fixed
internal step (0.02 s), pure pursuit steers at every internal step, and the
state is checked for instability at every internal step:

* ``roll``      |alpha| > alpha_max (4 deg)
* ``deviation`` |d_err| > d_max (2 m), d_err the CoM's distance to the path
* ``lift_off``  a wheel's normal load <= 0
* ``slide``     a tyre on its friction circle with slip beyond the slide limit

The first failure of each vehicle is kept (`failure`); failed vehicles keep
being simulated, but callers ignore them (the environment ends the episode).
"""

from __future__ import annotations

import numpy as np

from revo_lite import paths as P
from revo_lite.params import VehicleParams
from revo_lite.pursuit import PursuitConfig, pure_pursuit_steer, rear_axle, rear_axle_course
from revo_lite.vehicle import FAILURES, Vehicle

# Path points searched around the previous closest segment in each internal step (from 4
# behind to 12 ahead). A vehicle moves at most v_max dt = 0.6 m per step and the path points
# are ~1 m apart, so this is ample, and the cost stays small for 1000 vehicles.
PROJECTION_WINDOW = 16


def stack_paths(paths: list[P.Path]) -> tuple[np.ndarray, np.ndarray]:
    """Stack paths of possibly different lengths into (B, P, 2) points and (B, P) arc lengths.

    Shorter paths are padded by extending their last segment in a straight line
    (the same extension the look-ahead uses beyond a path's end).
    """
    n_max = max(len(p) for p in paths)
    pts = np.empty((len(paths), n_max, 2))
    for i, path in enumerate(paths):
        k = len(path)
        pts[i, :k] = path.points
        if k < n_max:
            step = path.points[-1] - path.points[-2]
            pts[i, k:] = path.points[-1] + step * np.arange(1, n_max - k + 1)[:, None]
    return pts, P.arc_length(pts)


class DrivingSim:
    """N vehicles on N paths. `step(tau)` advances one control step of `control_dt`."""

    def __init__(
        self,
        paths: list[P.Path],
        params: VehicleParams | None = None,
        roll_engine: str = "analytic",
        internal_dt: float = 0.02,
        control_dt: float = 0.2,
        pursuit: PursuitConfig | None = None,
    ) -> None:
        if not paths:
            raise ValueError("DrivingSim needs at least one path")
        n_sub = control_dt / internal_dt
        if abs(n_sub - round(n_sub)) > 1e-9 or round(n_sub) < 1:
            raise ValueError("control_dt must be a whole multiple of internal_dt")
        self.params = params or VehicleParams()
        self.n = len(paths)
        self.substeps = int(round(n_sub))
        self.control_dt = control_dt
        self.pursuit = pursuit or PursuitConfig()
        self.vehicle = Vehicle(self.params, self.n, roll_engine, internal_dt)
        self.set_paths(paths)

    def set_paths(self, paths: list[P.Path]) -> None:
        if len(paths) != self.n:
            raise ValueError(f"expected {self.n} paths, got {len(paths)}")
        self.paths = list(paths)
        self.points, self.s = stack_paths(self.paths)

    def reset(self, speed: np.ndarray | float = 0.0) -> None:
        """Put every vehicle at its path's start, on the path, driving at `speed`."""
        start = self.points[:, 0]
        d = self.points[:, 1] - self.points[:, 0]
        yaw = np.arctan2(d[:, 1], d[:, 0])
        # Shift forward by b so that the rear axle, where pure pursuit lives, is on the path.
        b = self.params.cg_to_rear_m
        x = start[:, 0] + b * np.cos(yaw)
        y = start[:, 1] + b * np.sin(yaw)
        self.vehicle.reset(x, y, yaw, speed)
        self.hint = np.zeros(self.n, dtype=int)  # segment index hints for the projections
        self.rear_hint = np.zeros(self.n, dtype=int)
        self.distance = np.zeros(self.n)  # travelled along the path since the reset [m]
        self.failure = np.full(self.n, "", dtype=object)  # first failure of each vehicle
        self.max_abs_deviation = np.zeros(self.n)
        self.progress, self.deviation, self.hint = self._project_com(self.hint)
        self._start_progress = self.progress.copy()
        self.vehicle_time = 0.0

    # ------------------------------------------------------------------
    def _project_com(self, hint):
        v = self.vehicle
        xy = np.stack([v.x, v.y], axis=-1)
        return P.project(self.points, self.s, xy, hint, PROJECTION_WINDOW)

    def steering(self) -> np.ndarray:
        """Pure-pursuit steering for the current state (B,) [rad]."""
        v, cfg = self.vehicle, self.pursuit
        rear = rear_axle(v.x, v.y, v.yaw, self.params)
        s_rear, _, self.rear_hint = P.project(
            self.points, self.s, rear, self.rear_hint, PROJECTION_WINDOW
        )
        ld = cfg.lookahead(v.vx)
        target = P.interpolate_along(self.points, self.s, (s_rear + ld)[:, None])[:, 0]
        if cfg.course_reference:
            course = rear_axle_course(v.yaw, v.vx, v.vy, v.yaw_rate, self.params)
        else:
            course = v.yaw
        return pure_pursuit_steer(
            rear, course, target, v.vx, self.params, cfg.understeer_feedforward
        )

    def step(self, tau: np.ndarray) -> np.ndarray:
        """Advance one control step with throttle/brake `tau` (B,). Returns the names of
        failures that happened during this step ("" where none, or failed before)."""
        tau = np.broadcast_to(np.asarray(tau, float), (self.n,))
        if not np.all(np.isfinite(tau)):
            raise ValueError("tau contains NaN or inf")
        new_failure = np.full(self.n, "", dtype=object)
        for _ in range(self.substeps):
            self.vehicle.step(tau, self.steering())
            self.progress, self.deviation, self.hint = self._project_com(self.hint)
            self.max_abs_deviation = np.maximum(self.max_abs_deviation, np.abs(self.deviation))
            flags = self.vehicle.failures()
            flags["deviation"] = np.abs(self.deviation) > self.params.d_max_m
            if not any(flags[name].any() for name in FAILURES):
                continue  # the common case: skip the (slow) bookkeeping on str arrays
            for name in FAILURES:
                hit = flags[name] & (self.failure == "")
                self.failure[hit] = name
                new_failure[hit] = name
        self.distance = self.progress - self._start_progress
        self.vehicle_time += self.control_dt
        return new_failure

    # ------------------------------------------------------------------
    def lookahead(self, n_points: int = 25, spacing_m: float = 1.0) -> np.ndarray:
        """The paper's P_s for every vehicle, in its vehicle frame -> (B, n_points, 2)."""
        v = self.vehicle
        s_query = self.progress[:, None] + spacing_m * np.arange(n_points)
        pts = P.interpolate_along(self.points, self.s, s_query)
        return P.to_vehicle_frame(pts, np.stack([v.x, v.y], -1), v.yaw)


def rollout(sim: DrivingSim, policy, steps: int = 100, speed0: float = 0.0) -> dict:
    """Drive every vehicle of `sim` from the start of its path with
    `policy(speed (B,), lookahead (B, K, 2)) -> tau (B,)` for `steps` control steps.

    Returns per-vehicle arrays: ``failure`` (name or ""), ``distance`` [m] and
    ``avg_speed`` [m/s] up to the end or the failure, ``steps`` survived.
    """
    sim.reset(speed=speed0)
    survived = np.full(sim.n, steps)
    distance = np.zeros(sim.n)
    for k in range(steps):
        alive = sim.failure == ""
        if not alive.any():
            break
        sim.step(policy(sim.vehicle.vx, sim.lookahead()))
        distance[alive] = sim.distance[alive]
        survived[alive & (sim.failure != "")] = k + 1
    duration = survived * sim.control_dt
    return {
        "failure": sim.failure.copy(),
        "distance": distance,
        "avg_speed": distance / duration,
        "steps": survived,
    }
