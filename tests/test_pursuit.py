"""Pure pursuit: exact on a circle with a kinematic plant; within d_max at realistic speeds;
its scalar form is the batch law."""

import numpy as np
import pytest

from revo_lite import VehicleParams
from revo_lite.sim.drive import DrivingSim
from revo_lite.sim.paths import Path
from revo_lite.sim.pursuit import (
    PursuitConfig,
    pure_pursuit_steer,
    pure_pursuit_steer_single,
    rear_axle,
)

P = VehicleParams()


def circle(radius: float) -> Path:
    s = np.arange(0.0, 2 * np.pi * radius * 3, 0.5)
    return Path(np.c_[radius * np.sin(s / radius), radius * (1 - np.cos(s / radius))])


@pytest.mark.parametrize("radius", [10.0, 20.0, 50.0])
def test_pure_pursuit_on_a_circle_with_a_kinematic_plant(radius):
    """Below 1 m/s the vehicle is exactly the kinematic bicycle: steady offset < 1 cm.

    Pure pursuit steers the rear axle; the CoM, b ahead of it, runs on a circle
    of radius sqrt(R^2 + b^2), which is the geometric offset checked second.
    """
    sim = DrivingSim([circle(radius)], P)
    sim.reset(speed=0.8)
    for _ in range(200):  # 40 s
        sim.step(np.clip(0.8 - sim.vehicle.vx, -1, 1))
    v = sim.vehicle
    rear = rear_axle(v.x, v.y, v.yaw, P)[0]
    assert abs(np.hypot(rear[0], rear[1] - radius) - radius) < 0.01
    com_offset = np.sqrt(radius**2 + P.cg_to_rear_m**2) - radius
    assert abs(sim.deviation[0]) == pytest.approx(com_offset, abs=0.01)


@pytest.mark.parametrize("a_lat", [2.0, 4.0, 6.0])
@pytest.mark.parametrize("radius", [15.0, 40.0, 120.0])
def test_steady_tracking_on_arcs_at_realistic_lateral_accelerations(a_lat, radius):
    """Entering an arc from a straight (no transition) at v = sqrt(a_lat R): within d_max.

    Measured max deviation [m] (steady offset grows with speed, the entry adds):
    a_lat 2: 0.21 / 0.19 / 0.27; 4: 0.39 / 0.46 / 0.75; 6: 0.59 / 0.80 / 1.34
    for R = 15 / 40 / 120 m (v = 5.5 ... 26.8 m/s); steady offsets 0.17-0.95 m.
    """
    s = np.arange(0.0, 400.0, 1.0)
    arc = np.c_[radius * np.sin((s - 50) / radius), radius * (1 - np.cos((s - 50) / radius))]
    pts = np.where((s < 50)[:, None], np.c_[s - 50, np.zeros_like(s)], arc)
    sim = DrivingSim([Path(pts)], P)
    v = min(P.v_max_mps, np.sqrt(a_lat * radius))
    sim.reset(speed=v)
    for _ in range(int(300 / v / 0.2)):
        sim.step(np.clip(v - sim.vehicle.vx, -1, 1))
    assert sim.failure[0] == "" or (a_lat == 6.0 and sim.failure[0] == "roll")
    assert sim.max_abs_deviation[0] < P.d_max_m


def test_pursuit_config_validates():
    with pytest.raises(ValueError, match="lookahead_min_m"):
        PursuitConfig(lookahead_min_m=0.0)


@pytest.mark.parametrize("understeer_feedforward", [True, False])
def test_the_scalar_steering_law_is_the_batch_law(understeer_feedforward):
    """`pure_pursuit_steer_single` (what the one-vehicle step runs) gives the angle of
    `pure_pursuit_steer`, inside the steering limit and clipped at it, to float round-off
    (numpy's and the math module's arctan2 / arctan / hypot may differ in the last bit)."""
    rng = np.random.default_rng(0)
    n = 2000
    rear = rng.uniform(-50, 50, (n, 2))
    yaw = rng.uniform(-np.pi, np.pi, n)
    target = rear + rng.uniform(-15, 15, (n, 2))
    target[:10] = rear[:10]  # L_d = 0: the 1e-6 floor
    speed = rng.uniform(0, P.v_max_mps, n)
    batch = pure_pursuit_steer(rear, yaw, target, speed, P, understeer_feedforward)
    single = [
        pure_pursuit_steer_single(tuple(r), y, tuple(t), v, P, understeer_feedforward)
        for r, y, t, v in zip(rear, yaw, target, speed, strict=True)
    ]
    np.testing.assert_allclose(single, batch, rtol=0, atol=1e-12)
    clipped = np.abs(batch) == P.max_steer_rad
    assert 0.1 < clipped.mean() < 0.9  # both regimes are exercised
