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

**The end of a path** is a clean end, not a failure. Every path is extended
beyond its last point by a straight line (its last segment continued) - one
extended polyline that the look-ahead, the pure-pursuit target *and* the CoM
projection (so the deviation check) all use: a vehicle driving on past the end of
a straight neither steers away from nor "deviates" from the line it follows. A
vehicle whose CoM has passed its path's last point by the
end of a control step without having failed is marked `reached_end`; from the
next step on no failure is recorded for it (it may be driven on, e.g. by a
batch in which other vehicles are still running). The extension covers two
control steps at v_max, more than the CoM moves in the step that crosses the end.

`DrivingSim.step` is one control step. The loop over them, with a velocity controller
choosing tau, is `revo_lite.env.closed_loop.evaluate` (one layer up: it also computes the
observation, the reward and VOD's action, as the environment does).
"""

from __future__ import annotations

import math

import numpy as np

from revo_lite.sim.params import VehicleParams
from revo_lite.sim.paths import (
    Path,
    arc_length,
    interpolate_along,
    path_table,
    project,
    to_vehicle_frame,
)
from revo_lite.sim.pursuit import PursuitConfig, pure_pursuit_steer, rear_axle
from revo_lite.sim.single import ScalarStepper, Track
from revo_lite.sim.vehicle import FAILURES, Vehicle

# Path points searched around the previous closest segment in each internal step (from 4
# behind to 12 ahead). A vehicle moves at most v_max dt = 0.6 m per step and the path points
# are ~1 m apart, so this is ample, and the cost stays small for 1000 vehicles.
PROJECTION_WINDOW = 16
# ... and of those only the segments within 4 m of arc behind to 12 m ahead of the previous
# one's start: on a path sampled coarser than 1 m, 12 points ahead can reach a later pass of
# a path crossing itself (a 2.81 m polyline looping at radius ~5 m: without the reach the
# closest point jumps 33 m ahead, pure pursuit steers from +27 to -24 deg in one internal
# step and the front tyres slide; benchmarks/studies/slide_at_3mps.py). The window needs no
# more: the vehicle moves at most v_max dt = 0.6 m per step. On the 1 m random paths (chords
# <= 1 m) every segment of the 16-point window lies within this reach: it excludes nothing.
PROJECTION_REACH_M = (4.0, 12.0)

CONTROL_DT_S = 0.2  # the paper's control step [s] ("Settings"): the default of every config


def substeps(control_dt: float, internal_dt: float) -> int:
    """Internal steps per control step, control_dt / internal_dt, or ValueError if that is
    not a whole number >= 1. To 1e-6, not exactly: 0.2 / 0.02 is 10.000000000000002 in
    floats, and np.float32(0.2) / 0.02 is 10.00000015 (float32 has ~7 digits)."""
    n_sub = control_dt / internal_dt
    if not abs(n_sub - round(n_sub)) <= 1e-6 * max(1.0, n_sub) or round(n_sub) < 1:
        raise ValueError(
            f"control_dt ({control_dt} s) must be a whole multiple of internal_dt ({internal_dt} s)"
        )
    return int(round(n_sub))


def stack_paths(
    paths: list[Path], extension_m: float = 0.0, min_points: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Stack paths of possibly different lengths into (B, P, 2) points and (B, P) arc lengths.

    Every path is extended by at least `extension_m` beyond its last point, and the
    shorter ones up to the common length P (at least `min_points`), by continuing their
    last segment in a straight line (the same extension `interpolate_along` uses beyond a
    path's end).
    """
    steps = [p.points[-1] - p.points[-2] for p in paths]
    extra = [math.ceil(extension_m / float(np.hypot(*d))) for d in steps]
    n_max = max(min_points, *(len(p) + k for p, k in zip(paths, extra, strict=True)))
    pts = np.empty((len(paths), n_max, 2))
    for i, (path, step) in enumerate(zip(paths, steps, strict=True)):
        k = len(path)
        pts[i, :k] = path.points
        if k < n_max:
            pts[i, k:] = path.points[-1] + step * np.arange(1, n_max - k + 1)[:, None]
    return pts, arc_length(pts)


class DrivingSim:
    """N vehicles on N paths. `step(tau)` advances one control step of `control_dt`.

    One vehicle with the analytic roll engine is stepped on Python floats
    (`revo_lite.sim.single.ScalarStepper`, the same equations, ~6x faster for N = 1);
    `scalar=False` keeps it on the batch-first code.
    """

    def __init__(
        self,
        paths: list[Path],
        params: VehicleParams | None = None,
        roll_engine: str = "analytic",
        internal_dt: float = 0.02,
        control_dt: float = CONTROL_DT_S,
        pursuit: PursuitConfig | None = None,
        scalar: bool = True,
    ) -> None:
        if not paths:
            raise ValueError("DrivingSim needs at least one path")
        self.params = params or VehicleParams()
        self.n = len(paths)
        self.substeps = substeps(control_dt, internal_dt)
        self.control_dt = control_dt
        self.pursuit = pursuit or PursuitConfig()
        self.vehicle = Vehicle(self.params, self.n, roll_engine, internal_dt)
        self._scalar = None  # the scalar fast path, for one vehicle with the analytic engine
        if scalar and self.n == 1 and roll_engine == "analytic":
            self._scalar = ScalarStepper(
                self.vehicle,
                self.params,
                self.pursuit,
                self.substeps,
                PROJECTION_WINDOW,
                PROJECTION_REACH_M,
            )
        self.set_paths(paths)

    @property
    def scalar(self) -> bool:
        """Whether `step` runs the scalar fast path (`revo_lite.sim.single`)."""
        return self._scalar is not None

    def set_paths(self, paths: list[Path], rows: np.ndarray | None = None) -> None:
        """Give every vehicle a new path, or only the vehicles `rows` (indices), one path
        each; the other rows keep theirs. Call `reset` (with the same rows) afterwards."""
        # Extended beyond each end (module docstring): two control steps at v_max.
        extension = 2.0 * self.params.v_max_mps * self.control_dt
        if rows is None:
            if len(paths) != self.n:
                raise ValueError(f"expected {self.n} paths, got {len(paths)}")
            self.paths = list(paths)
            self.points, self.s = stack_paths(self.paths, extension)
            self.path_length = np.array([p.length_m for p in self.paths])  # own ends [m]
        else:
            self._set_rows(paths, np.asarray(rows, dtype=int), extension)
        # What every projection and look-ahead reads of the paths, computed once for them
        self.table = path_table(self.points, self.s)
        if self._scalar is not None:  # the scalar form's copy of the path
            self._scalar.use_path(self.points[0], self.s[0])

    def _set_rows(self, paths: list[Path], rows: np.ndarray, extension: float) -> None:
        """`set_paths` for the vehicles `rows` only."""
        if len(paths) != len(rows):
            raise ValueError(f"expected {len(rows)} paths for {len(rows)} rows, got {len(paths)}")
        for i, path in zip(rows.tolist(), paths, strict=True):
            self.paths[i] = path
        points, s = stack_paths(paths, extension, min_points=self.points.shape[1])
        if points.shape[1] > self.points.shape[1]:  # a longer path: restack every row
            self.points, self.s = stack_paths(self.paths, extension)
        else:  # the common case (random paths all have the same number of points)
            self.points[rows], self.s[rows] = points, s
        self.path_length[rows] = [p.length_m for p in paths]

    def reset(self, speed: np.ndarray | float = 0.0, rows: np.ndarray | None = None) -> None:
        """Put every vehicle at its path's start, on the path, driving at `speed`; with
        `rows` (indices) only those vehicles, while the others keep their state (a vector
        environment resets its episodes one at a time)."""
        n = self.n
        if rows is None:
            sel, mask = slice(None), None
            self.hint = np.zeros(n, dtype=int)  # segment index hints for the projections
            self.rear_hint = np.zeros(n, dtype=int)
            self.distance = np.zeros(n)  # travelled along the path since the reset [m]
            self.failure = np.full(n, "", dtype=object)  # first failure of each vehicle
            self.reached_end = np.zeros(n, dtype=bool)  # passed its path's end, no failure
            self.max_abs_deviation = np.zeros(n)
            self.progress, self.deviation = np.zeros(n), np.zeros(n)
            self._start_progress = np.zeros(n)
            self.vehicle_time = 0.0
        else:
            sel = np.asarray(rows, dtype=int)
            mask = np.zeros(n, dtype=bool)
            mask[sel] = True
            # New arrays, not writes into the current ones: a caller may still hold those.
            for name, value in (
                ("hint", 0),
                ("rear_hint", 0),
                ("distance", 0.0),
                ("failure", ""),
                ("reached_end", False),
                ("max_abs_deviation", 0.0),
                ("progress", 0.0),
                ("deviation", 0.0),
                ("_start_progress", 0.0),
            ):
                array = getattr(self, name).copy()
                array[sel] = value
                setattr(self, name, array)
        start = self.points[:, 0]
        d = self.points[:, 1] - self.points[:, 0]
        yaw = np.arctan2(d[:, 1], d[:, 0])
        # Shift forward by b so that the rear axle, where pure pursuit lives, is on the path.
        b = self.params.cg_to_rear_m
        x = start[:, 0] + b * np.cos(yaw)
        y = start[:, 1] + b * np.sin(yaw)
        self.vehicle.reset(x, y, yaw, speed, mask)
        v = self.vehicle
        xy = np.stack([v.x[sel], v.y[sel]], axis=-1)
        # the table holds all B paths; for a subset `rows`, project builds one of theirs
        table = self.table if rows is None else None
        progress, deviation, hint = project(
            self.points[sel], self.s[sel], xy, self.hint[sel], PROJECTION_WINDOW,
            PROJECTION_REACH_M, table,
        )  # fmt: skip
        self.progress[sel], self.deviation[sel], self.hint[sel] = progress, deviation, hint
        self._start_progress[sel] = progress

    # ------------------------------------------------------------------
    def _project_com(self, hint):
        v = self.vehicle
        xy = np.stack([v.x, v.y], axis=-1)
        return project(
            self.points, self.s, xy, hint, PROJECTION_WINDOW, PROJECTION_REACH_M, self.table
        )

    def steering(self) -> np.ndarray:
        """Pure-pursuit steering for the current state (B,) [rad]."""
        v, cfg = self.vehicle, self.pursuit
        rear = rear_axle(v.x, v.y, v.yaw, self.params)
        s_rear, _, self.rear_hint = project(
            self.points, self.s, rear, self.rear_hint, PROJECTION_WINDOW, PROJECTION_REACH_M,
            self.table,
        )  # fmt: skip
        ld = cfg.lookahead(v.vx)
        target = interpolate_along(self.points, self.s, (s_rear + ld)[:, None], self.table)[:, 0]
        return pure_pursuit_steer(
            rear, v.yaw, target, v.vx, self.params, cfg.understeer_feedforward
        )

    def step(self, tau: np.ndarray) -> np.ndarray:
        """Advance one control step with throttle/brake `tau` (B,). Returns the names of
        failures that happened during this step ("" where none, or failed or reached the
        end of the path before); `reached_end` is updated at the end of the step."""
        tau = np.broadcast_to(np.asarray(tau, float), (self.n,))
        if not np.all(np.isfinite(tau)):
            raise ValueError("tau contains NaN or inf")
        if self._scalar is not None:  # one vehicle: the same loop on floats
            new_failure = self._step_scalar(float(tau[0]))
        else:
            new_failure = self._substeps(tau)
        self.reached_end |= (self.progress >= self.path_length) & (self.failure == "")
        self.distance = self.progress - self._start_progress
        self.vehicle_time += self.control_dt
        return new_failure

    def _step_scalar(self, tau: float) -> np.ndarray:
        """The internal steps of one control step of the one vehicle, on floats
        (`ScalarStepper`); the new failure's name."""
        before = Track(
            int(self.hint[0]),
            int(self.rear_hint[0]),
            float(self.progress[0]),
            float(self.deviation[0]),
            float(self.max_abs_deviation[0]),
            self.failure[0],
            bool(self.reached_end[0]),
        )
        after, new_failure = self._scalar.step(self.vehicle, tau, before)
        self.hint, self.rear_hint = np.array([after.hint]), np.array([after.rear_hint])
        self.progress, self.deviation = np.array([after.progress]), np.array([after.deviation])
        self.max_abs_deviation = np.array([after.max_abs_deviation])
        self.failure[0] = after.failure
        return np.array([new_failure], dtype=object)

    def _substeps(self, tau: np.ndarray) -> np.ndarray:
        """The internal steps of one control step (batch form); the new failures' names."""
        new_failure = np.full(self.n, "", dtype=object)
        still_open = ~self.reached_end  # vehicles whose failures still count
        for _ in range(self.substeps):
            self.vehicle.step(tau, self.steering())
            self.progress, self.deviation, self.hint = self._project_com(self.hint)
            self.max_abs_deviation = np.maximum(self.max_abs_deviation, np.abs(self.deviation))
            flags = self.vehicle.failures()
            flags["deviation"] = np.abs(self.deviation) > self.params.d_max_m
            if not any(flags[name].any() for name in FAILURES):
                continue  # the common case: skip the (slow) bookkeeping on str arrays
            for name in FAILURES:
                hit = flags[name] & (self.failure == "") & still_open
                self.failure[hit] = name
                new_failure[hit] = name
        return new_failure

    # ------------------------------------------------------------------
    def lookahead(
        self, n_points: int = 25, spacing_m: float = 1.0, rows: np.ndarray | None = None
    ) -> np.ndarray:
        """The paper's P_s for every vehicle (or the vehicles `rows`), in its vehicle frame
        -> (B, n_points, 2)."""
        v = self.vehicle
        sel = slice(None) if rows is None else np.asarray(rows, dtype=int)
        s_query = self.progress[sel, None] + spacing_m * np.arange(n_points)
        # the table holds all B paths; for a subset `rows`, interpolate_along builds one of theirs
        table = self.table if rows is None else None
        pts = interpolate_along(self.points[sel], self.s[sel], s_query, table)
        return to_vehicle_frame(pts, np.stack([v.x[sel], v.y[sel]], -1), v.yaw[sel])
