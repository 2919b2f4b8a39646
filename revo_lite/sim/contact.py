"""The roll plane simulated by pymunk's contact solver ("pymunk" roll engine).

The same cross-section as `revo_lite.sim.roll` (look there for the equations), but
nothing about loads or lift-off is a formula here: a 2-D rigid-body world
in the (y, z) plane of the vehicle (pymunk x = vehicle y = left, pymunk y = up)
holds

* the ground, a static segment;
* the unsprung axle, a body of mass m_u at height h_u with two wheel circles
  of radius h_u touching the ground at y = +-t/2;
* the sprung body, mass m_s and roll inertia I_x at height h_s, pinned to the
  axle at the roll centre (``PivotJoint``) and held upright by a
  ``DampedRotarySpring`` with stiffness K_phi and damping c.

The vehicle's lateral acceleration a_y enters as the d'Alembert force -m a_y on
every body (the world is the vehicle's accelerating frame), added to gravity
in each body's velocity update. The ground pushes back through the wheel
contacts; their normal impulses divided by the step are the side loads. When a
wheel's contact opens its load is exactly zero (lift-off), and if the lateral
force keeps growing the whole vehicle tips about the outer wheel; with a
friction coefficient below t / (2 h) the axle slides sideways instead.

pymunk is in pixels by default; for metres the collision slop must be small
(1e-4 m) and stiff stacks want more solver iterations (60). Each reset builds
a fresh space: pymunk caches contact impulses between steps, so reusing a
space would make two runs from the same state differ.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk

from revo_lite.sim.params import G, VehicleParams

GROUND, LEFT_WHEEL, RIGHT_WHEEL = 1, 2, 3


class RollPlane:
    """One vehicle cross-section in its own pymunk space.

    `rigid=True` replaces axle + suspension by one rigid body of mass m at the
    total CoM height h (the paper's VOD model), used to check the tip-over
    threshold g t / (2 h).
    """

    def __init__(
        self,
        params: VehicleParams,
        dt: float = 0.002,
        rigid: bool = False,
        mu: float | None = None,
        settle_s: float = 0.1,
    ) -> None:
        self.params = params
        self.dt = dt
        self.ay = 0.0  # lateral acceleration currently applied [m/s^2]
        self.load = {LEFT_WHEEL: 0.0, RIGHT_WHEEL: 0.0}  # normal loads [N]
        self.friction_impulse = {LEFT_WHEEL: 0.0, RIGHT_WHEEL: 0.0}
        mu = params.mu if mu is None else mu
        p = params
        t, h_u = p.track_m, p.unsprung_cg_height_m

        space = pymunk.Space()
        space.gravity = (0.0, -G)
        space.iterations = 60
        space.collision_slop = 1e-4
        ground = pymunk.Segment(space.static_body, (-1e4, 0.0), (1e4, 0.0), 0.0)
        ground.friction = 1.0  # pymunk multiplies the two shapes' friction values
        ground.collision_type = GROUND
        space.add(ground)

        if rigid:
            # One body: mass m, CoM at h, roll inertia of the whole vehicle about its CoM.
            inertia = p.roll_inertia_kgm2 + p.unsprung_mass_kg * (t / 2) ** 2 * 0.5
            axle = pymunk.Body(p.mass_kg, inertia)
            axle.position = (0.0, p.cg_height_m)
            wheel_y = h_u - p.cg_height_m
            self.body = axle
        else:
            # Unsprung axle: wheels and axle, inertia of two wheels at +-t/2 (half their mass).
            axle = pymunk.Body(p.unsprung_mass_kg, p.unsprung_mass_kg * (t / 2) ** 2 * 0.5)
            axle.position = (0.0, h_u)
            wheel_y = 0.0
            body = pymunk.Body(p.sprung_mass_kg, p.sprung_roll_inertia_kgm2)
            body.position = (0.0, p.sprung_cg_height_m)
            pivot = pymunk.PivotJoint(axle, body, (0.0, p.roll_center_height_m))
            spring = pymunk.DampedRotarySpring(
                axle, body, 0.0, p.roll_stiffness_nm_per_rad, p.roll_damping_nms_per_rad
            )
            space.add(body, pivot, spring)
            self.body = body
        space.add(axle)
        for side, y in ((LEFT_WHEEL, t / 2), (RIGHT_WHEEL, -t / 2)):
            wheel = pymunk.Circle(axle, h_u, (y, wheel_y))
            wheel.friction = mu
            wheel.elasticity = 0.0
            wheel.collision_type = side
            space.add(wheel)
            space.on_collision(GROUND, side, post_solve=self._record_load)
        for b in space.bodies:
            b.velocity_func = self._inertial_force
        self.axle = axle
        self.space = space
        self.time = 0.0
        for _ in range(int(round(settle_s / dt))):  # let the contacts take the weight
            self.step_once()

    def _inertial_force(self, body: pymunk.Body, gravity, damping: float, dt: float) -> None:
        # d'Alembert force of the accelerating vehicle frame: -a_y along vehicle y.
        pymunk.Body.update_velocity(body, (gravity[0] - self.ay, gravity[1]), damping, dt)

    def _record_load(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data) -> None:
        side = arbiter.shapes[1].collision_type
        if side == GROUND:
            side = arbiter.shapes[0].collision_type
        impulse = arbiter.total_impulse
        self.load[side] += abs(impulse.y) / self._step_dt
        self.friction_impulse[side] += impulse.x

    def step_once(self, dt: float | None = None) -> None:
        self._step_dt = self.dt if dt is None else dt
        for side in self.load:
            self.load[side] = 0.0
            self.friction_impulse[side] = 0.0
        self.space.step(self._step_dt)
        self.time += self._step_dt

    def step(self, ay: float, duration: float) -> None:
        """Apply lateral acceleration `ay` for `duration` seconds, in equal substeps of
        at most `dt`."""
        self.ay = float(ay)
        n = max(1, int(math.ceil(duration / self.dt - 1e-9)))
        for _ in range(n):
            self.step_once(duration / n)

    @property
    def roll(self) -> float:
        """Body roll angle relative to the ground [rad] (suspension roll + tilt)."""
        return float(self.body.angle)

    @property
    def roll_rate(self) -> float:
        return float(self.body.angular_velocity)

    @property
    def tilt(self) -> float:
        """Angle of the axle (the whole vehicle tipping about a wheel) [rad]."""
        return float(self.axle.angle)

    @property
    def lateral_slip_speed(self) -> float:
        """Sideways speed of the axle over the ground [m/s] (sliding when non-zero)."""
        return float(self.axle.velocity.x)


class PymunkRoll:
    """Batch of N `RollPlane`s with the interface of `revo_lite.sim.roll.AnalyticRoll`."""

    name = "pymunk"

    def __init__(self, params: VehicleParams, n: int, dt: float = 0.002) -> None:
        self.params = params
        self.n = n
        self.dt = dt
        self.planes = [RollPlane(params, dt) for _ in range(n)]
        self.ay = np.zeros(n)

    def reset(self, mask: np.ndarray | None = None) -> None:
        idx = range(self.n) if mask is None else np.flatnonzero(mask)
        for i in idx:
            self.planes[i] = RollPlane(self.params, self.dt)
            self.ay[i] = 0.0

    def step(self, ay: np.ndarray, dt: float) -> None:
        ay = np.broadcast_to(np.asarray(ay, dtype=float), (self.n,))
        for plane, a in zip(self.planes, ay, strict=True):
            plane.step(a, dt)
        self.ay = ay.copy()

    def side_loads(self) -> tuple[np.ndarray, np.ndarray]:
        left = np.array([pl.load[LEFT_WHEEL] for pl in self.planes])
        right = np.array([pl.load[RIGHT_WHEEL] for pl in self.planes])
        return left, right

    @property
    def roll(self) -> np.ndarray:
        return np.array([pl.roll for pl in self.planes])

    @property
    def roll_rate(self) -> np.ndarray:
        return np.array([pl.roll_rate for pl in self.planes])

    @property
    def tilt(self) -> np.ndarray:
        return np.array([pl.tilt for pl in self.planes])
