"""The scalar form of the closed loop (`revo_lite.sim.single`, one vehicle on Python floats)
follows the batch-first form's trajectory: the same equations in the same order, so only
the last bits of a few `math` functions differ (numpy's arctan2, arctan, tan and hypot
round differently for a few per cent of arguments). Measured when it was written: at most
7.5e-13 relative over 20 episodes of random throttle; 1e-9 here."""

import numpy as np
import pytest

from revo_lite.sim.drive import PROJECTION_REACH_M, PROJECTION_WINDOW, DrivingSim
from revo_lite.sim.params import VehicleParams
from revo_lite.sim.paths import Path, project
from revo_lite.sim.random_paths import random_path
from revo_lite.sim.single import PathLists

P = VehicleParams()
VEHICLE_STATE = ("x", "y", "yaw", "vx", "vy", "yaw_rate", "steer", "ax", "ay", "slip", "loads")
ROLL_STATE = ("roll", "roll_rate", "ay", "_u")
SIM_STATE = ("progress", "deviation", "max_abs_deviation", "distance")


def assert_same_state(scalar: DrivingSim, batch: DrivingSim, where: str) -> None:
    for owner, names in (
        (lambda sim: sim.vehicle, VEHICLE_STATE),
        (lambda sim: sim.vehicle.roll_engine, ROLL_STATE),
        (lambda sim: sim, SIM_STATE),
    ):
        for name in names:
            got, want = getattr(owner(scalar), name), getattr(owner(batch), name)
            assert got.shape == want.shape, (where, name)
            np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9, err_msg=f"{where} {name}")
    for name in ("hint", "rear_hint", "reached_end", "failure"):
        assert np.array_equal(getattr(scalar, name), getattr(batch, name)), (where, name)
    assert np.array_equal(scalar.vehicle.saturated, batch.vehicle.saturated), where


@pytest.mark.parametrize(
    ("start_speed", "throttle"),
    [
        (0.0, (-0.3, 1.0)),  # from rest through the low-speed blend; most episodes fail
        (12.0, (-1.0, 0.4)),  # braking hard, down to a stop
    ],
)
def test_the_scalar_form_follows_the_batch_form(start_speed, throttle):
    failures, slowest = set(), np.inf
    for seed in range(8):
        rng = np.random.default_rng(seed)
        path = random_path(rng)
        scalar, batch = DrivingSim([path], P), DrivingSim([path], P, scalar=False)
        assert scalar.scalar and not batch.scalar
        scalar.reset(start_speed)
        batch.reset(start_speed)
        for t in range(100):
            tau = rng.uniform(*throttle)
            new = scalar.step(tau)
            assert new.dtype == object and list(new) == list(batch.step(tau)), (seed, t)
            assert_same_state(scalar, batch, f"seed {seed}, step {t}")
            slowest = min(slowest, scalar.vehicle.vx[0])
        failures.add(scalar.failure[0])
    # What was compared: failures (from rest), or a stop (braking).
    assert failures != {""} if start_speed == 0.0 else slowest < 1.0


def test_the_scalar_form_on_a_new_path_and_past_the_path_end():
    """`set_paths` gives the scalar form the new path; past its end it stays clean."""
    scalar = DrivingSim([random_path(np.random.default_rng(0))], P)
    batch = DrivingSim([random_path(np.random.default_rng(0))], P, scalar=False)
    s = np.arange(40.0)
    short = Path(np.c_[s, 0.02 * s**1.5])
    for sim in (scalar, batch):
        sim.reset(8.0)
        sim.step(0.5)
        sim.set_paths([short])
        sim.reset(8.0)
    for t in range(30):
        scalar.step(0.6)
        batch.step(0.6)
        assert_same_state(scalar, batch, f"step {t}")
    assert scalar.reached_end[0] and scalar.failure[0] == ""


def test_the_scalar_projection_equals_paths_project():
    rng = np.random.default_rng(1)
    path = random_path(rng)
    lists = PathLists(path.points, path.s)
    for _ in range(300):
        i = int(rng.integers(0, len(path) - 1))
        q = path.points[i] + rng.uniform(-3.0, 3.0, 2)
        hint = int(np.clip(i + rng.integers(-3, 4), 0, len(path) - 2))
        want = project(
            path.points[None], path.s[None], q[None], np.array([hint]), PROJECTION_WINDOW
        )
        got = lists.project(float(q[0]), float(q[1]), hint, PROJECTION_WINDOW)
        assert got[2] == want[2][0]
        assert got[:2] == (want[0][0], want[1][0])  # no transcendental function: bitwise


def test_the_projection_reach_is_the_same_in_both_forms_and_skips_a_later_pass():
    """On the looping 2.81 m fixture path the 16-point window reaches 33 m ahead, to the
    later pass that crosses the vehicle's position; the reach (4 m behind, 12 m ahead)
    keeps the projection on the current pass, in the scalar form and the batch form alike."""
    from pathlib import Path as FilePath

    path = Path(np.load(FilePath(__file__).parent / "data" / "slide_at_3mps_path.npy"))
    lists = PathLists(path.points, path.s)
    # The rear axle in the internal step where it jumped (segment 16, 3 cm from segment 27).
    crossing = np.array([-2554.2667618057767, -9012.071419811882])
    for hint in [16]:
        args = (path.points[None], path.s[None], crossing[None], np.array([hint]))
        assert project(*args, PROJECTION_WINDOW)[2][0] == 27  # the later pass
        want = project(*args, PROJECTION_WINDOW, PROJECTION_REACH_M)
        got = lists.project(*crossing.tolist(), hint, PROJECTION_WINDOW, PROJECTION_REACH_M)
        assert want[2][0] == got[2] == 16
        assert got[:2] == (want[0][0], want[1][0])
    rng = np.random.default_rng(2)
    for _ in range(300):  # anywhere near the path, with hints around the closest point
        i = int(rng.integers(0, len(path) - 1))
        q = path.points[i] + rng.uniform(-3.0, 3.0, 2)
        hint = int(np.clip(i + rng.integers(-2, 3), 0, len(path) - 2))
        want = project(
            path.points[None],
            path.s[None],
            q[None],
            np.array([hint]),
            PROJECTION_WINDOW,
            PROJECTION_REACH_M,
        )
        got = lists.project(float(q[0]), float(q[1]), hint, PROJECTION_WINDOW, PROJECTION_REACH_M)
        assert got[2] == want[2][0] and got[:2] == (want[0][0], want[1][0])


@pytest.mark.parametrize("scalar", [True, False])
def test_the_looping_fixture_path_is_driven_in_both_forms(scalar):
    from pathlib import Path as FilePath

    path = Path(np.load(FilePath(__file__).parent / "data" / "slide_at_3mps_path.npy"))
    sim = DrivingSim([path], scalar=scalar)
    sim.reset(speed=0.0)
    for _ in range(150):  # over the crossing twice: first pass at s = 45 m, second at 78 m
        v = sim.vehicle.vx[0]
        before = sim.progress[0]
        sim.step(0.3 if v < 3.67 else (-0.3 if v > 4.17 else 0.0))
        assert sim.progress[0] - before < 1.0  # no jump to the later pass
    assert sim.failure[0] == "" and sim.progress[0] > 100.0
