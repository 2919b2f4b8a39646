"""The planar vehicle and the closed loop: textbook formulas, step size, robustness, failures."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from revo_lite import VehicleParams
from revo_lite.sim.drive import DrivingSim
from revo_lite.sim.params import G
from revo_lite.sim.paths import Path, path_table
from revo_lite.sim.random_paths import random_path
from revo_lite.sim.vehicle import Vehicle, static_loads

P = VehicleParams()


def drive_circle(v0: float, delta: float, seconds: float = 15.0, dt: float = 0.02) -> Vehicle:
    """Constant steering, speed held by a proportional throttle: steady circular driving."""
    veh = Vehicle(P, 1, dt=dt)
    veh.reset(0.0, 0.0, 0.0, v0)
    for _ in range(int(seconds / dt)):
        veh.step(np.clip(2.0 * (v0 - veh.vx), -1, 1), delta)
    return veh


@pytest.mark.parametrize("v0, delta", [(10.0, 0.03), (15.0, 0.015), (20.0, 0.01)])
def test_steady_yaw_rate_matches_the_linear_bicycle(v0, delta):
    """r = v delta / (L + K_us v^2) (Gillespie eq. 6-15) at a_y ~ 1 m/s^2."""
    veh = drive_circle(v0, delta)
    v = veh.vx[0]
    expected = v * delta / (P.wheelbase_m + P.understeer_gradient_rad_per_mps2 * v**2)
    assert veh.yaw_rate[0] == pytest.approx(expected, rel=5e-3)
    assert abs(veh.ay[0]) < 1.5


@pytest.mark.parametrize("v0", [0.5, 0.8, 2.0, 2.5])
def test_low_speed_yaw_rate_is_kinematic(v0):
    veh = drive_circle(v0, 0.3)
    assert veh.yaw_rate[0] == pytest.approx(veh.vx[0] * np.tan(0.3) / P.wheelbase_m, rel=1e-2)


def run_path(dt: float, engine: str = "analytic", seconds: float = 6.0) -> DrivingSim:
    path = random_path(np.random.default_rng(7))
    sim = DrivingSim([path], P, roll_engine=engine, internal_dt=dt)
    sim.reset(speed=8.0)
    for k in range(int(seconds / 0.2)):
        sim.step(0.3 * np.sin(0.3 * k))
    return sim


def test_halving_the_internal_step_changes_little():
    a, b = run_path(0.02), run_path(0.01)  # the default step, and half of it
    va, vb = a.vehicle, b.vehicle
    # Measured: 1.1 cm of position over 55 m, 5e-4 m/s, 1.4e-3 deg of roll. Tolerances:
    # 3 cm (0.05 % of the distance), 0.01 m/s, 0.01 deg.
    assert np.hypot(va.x - vb.x, va.y - vb.y)[0] < 0.03
    assert abs(va.vx - vb.vx)[0] < 0.01
    assert np.degrees(abs(va.roll - vb.roll))[0] < 0.01


def linear_bicycle_yaw_step(v: float, delta: float, t: np.ndarray) -> np.ndarray:
    """Yaw rate of the linear bicycle after a steering step, from scipy.signal.

    The independent reference: states (v_y, r), axle stiffnesses C = c * static axle load,
    small angles (Rajamani 2012, sec. 2.3; Gillespie 1992, ch. 6).
    """
    from scipy import signal

    loads = static_loads(P)
    cf = P.cornering_coeff_front_per_rad * loads[:2].sum()
    cr = P.cornering_coeff_rear_per_rad * loads[2:].sum()
    m, iz, a, b = P.mass_kg, P.yaw_inertia_kgm2, P.cg_to_front_m, P.cg_to_rear_m
    A = [
        [-(cf + cr) / (m * v), -(a * cf - b * cr) / (m * v) - v],
        [-(a * cf - b * cr) / (iz * v), -(a * a * cf + b * b * cr) / (iz * v)],
    ]
    B = [[cf / m], [a * cf / iz]]
    _, r = signal.step(signal.StateSpace(A, B, [[0.0, 1.0]], [[0.0]]), T=t)
    return delta * np.ravel(r)


def rise_time_and_overshoot(t: np.ndarray, r: np.ndarray) -> tuple[float, float]:
    """10-90 % rise time (crossings linearly interpolated) and overshoot over the last value."""
    final = r[-1]

    def crossing(level: float) -> float:
        k = int(np.argmax(r >= level * final))
        return t[k - 1] + (level * final - r[k - 1]) / (r[k] - r[k - 1]) * (t[k] - t[k - 1])

    return crossing(0.9) - crossing(0.1), r.max() / final - 1.0


def step_steer(v0: float, delta: float, seconds: float = 3.0, dt: float = 0.02):
    """(t, yaw rate) after a steering step at t = 0, speed held by a proportional throttle."""
    veh = Vehicle(P, 1, dt=dt)
    veh.reset(0.0, 0.0, 0.0, v0)
    n = int(round(seconds / dt))
    r = np.zeros(n + 1)
    for k in range(n):
        veh.step(np.clip(2.0 * (v0 - veh.vx), -1, 1), delta)
        r[k + 1] = veh.yaw_rate[0]
    return dt * np.arange(n + 1), r


@pytest.mark.parametrize("v0", [10.0, 15.0, 25.0])
def test_step_steer_rise_time_matches_the_linear_bicycle_at_the_default_step(v0):
    """Yaw-rate rise time after a 0.01 rad steering step, at the default step of 0.02 s.

    Measured: -0.24 / -0.07 / +0.06 % at 10 / 15 / 25 m/s (the reference on a 0.1 ms grid;
    the simulator's crossings interpolated between its 0.02 s samples). Explicit Euler on
    v_y and r would give -9.0 / -6.5 / -4.8 %. Tolerance 1 %.
    """
    t, r = step_steer(v0, 0.01)
    fine = np.linspace(0.0, t[-1], 30_001)
    expected, _ = rise_time_and_overshoot(fine, linear_bicycle_yaw_step(v0, 0.01, fine))
    rise, _ = rise_time_and_overshoot(t, r)
    assert rise == pytest.approx(expected, rel=0.01)


def test_step_steer_overshoot_matches_the_linear_bicycle_at_the_default_step():
    """At 25 m/s the yaw rate overshoots by 2.27 % (linear theory); measured 2.26 % at 0.02 s
    (explicit Euler gave 2.59 %, +14 %). Tolerance 5 % of the overshoot (the sampled maximum
    of a broad peak; the nonlinear slip angles and the speed controller shift it < 1 %)."""
    t, r = step_steer(25.0, 0.01)
    fine = np.linspace(0.0, t[-1], 30_001)
    _, expected = rise_time_and_overshoot(fine, linear_bicycle_yaw_step(25.0, 0.01, fine))
    _, overshoot = rise_time_and_overshoot(t, r)
    assert expected == pytest.approx(0.0227, abs=1e-4)  # the reference itself
    assert overshoot == pytest.approx(expected, rel=0.05)


def test_roll_after_a_step_steer_is_converged_at_the_default_step():
    """Roll over 2 s after a 0.04 rad steering step at 20 m/s (peak 2.76 deg), 0.02 s
    against a 0.5 ms run of the same simulator. Measured: 0.0009 deg largest gap; explicit
    Euler on v_y, r with semi-implicit Euler on the roll 0.057 deg, and
    0.039 deg with these integrators but a_y taken at the step's start instead of its
    mean. Tolerance 0.005 deg."""

    def roll(dt: float) -> np.ndarray:
        veh = Vehicle(P, 1, dt=dt)
        veh.reset(0.0, 0.0, 0.0, 20.0)
        out = []
        for _ in range(int(round(2.0 / dt))):
            veh.step(np.clip(2.0 * (20.0 - veh.vx), -1, 1), 0.04)
            out.append(veh.roll[0])
        return np.array(out)

    coarse, fine = roll(0.02), roll(0.0005)[39::40]
    assert np.degrees(fine.max()) == pytest.approx(2.757, abs=0.01)
    assert np.degrees(np.max(np.abs(coarse - fine))) < 0.005


def test_load_proportional_stiffness_would_oversteer_under_full_braking():
    """The numbers in vehicle.py's docstring: full braking moves +37.6 % load onto the front
    axle and -43.0 % off the rear; stiffness proportional to that load would give
    K_us = -0.104 rad/g and a critical speed of 16.8 m/s (why the stiffness is static)."""
    from revo_lite.sim.roll import axle_loads

    front, rear = (float(x[0]) for x in axle_loads(P, np.array([-P.max_accel_mps2])))
    f0, r0 = static_loads(P)[:2].sum(), static_loads(P)[2:].sum()
    assert 100 * (front / f0 - 1) == pytest.approx(37.6, abs=0.05)
    assert 100 * (rear / r0 - 1) == pytest.approx(-43.0, abs=0.05)
    cf, cr = P.cornering_coeff_front_per_rad * front, P.cornering_coeff_rear_per_rad * rear
    k_us = P.mass_kg / P.wheelbase_m * (P.cg_to_rear_m / cf - P.cg_to_front_m / cr)
    assert k_us * G == pytest.approx(-0.104, abs=5e-4)
    assert np.sqrt(-P.wheelbase_m / k_us) == pytest.approx(16.8, abs=0.05)
    assert P.understeer_gradient_rad_per_mps2 * G == pytest.approx(0.0139, abs=1e-4)  # static


@given(
    seed=st.integers(0, 10_000),
    v0=st.floats(0.0, 30.0),
    taus=st.lists(st.floats(-1.0, 1.0), min_size=5, max_size=30),
)
@settings(max_examples=25, deadline=None)
def test_no_nan_or_inf_for_any_action_sequence(seed, v0, taus):
    sim = DrivingSim([random_path(np.random.default_rng(seed))], P)
    sim.reset(speed=v0)
    for tau in taus:
        sim.step(tau)
        v = sim.vehicle
        state = np.r_[v.x, v.y, v.yaw, v.vx, v.vy, v.yaw_rate, v.roll, v.loads.ravel()]
        assert np.all(np.isfinite(state))
        assert 0.0 <= v.vx[0] <= P.v_max_mps


@pytest.mark.parametrize("engine", ["analytic", "pymunk"])
def test_two_fresh_runs_are_bitwise_identical(engine):
    a, b = run_path(0.02, engine, seconds=2.0), run_path(0.02, engine, seconds=2.0)
    for name in ("x", "y", "yaw", "vx", "vy", "yaw_rate", "loads"):
        assert np.array_equal(getattr(a.vehicle, name), getattr(b.vehicle, name))
    assert np.array_equal(a.vehicle.roll, b.vehicle.roll)


def test_engines_agree_in_the_closed_loop():
    a, b = run_path(0.02, "analytic"), run_path(0.02, "pymunk")
    assert np.degrees(np.max(np.abs(a.vehicle.roll - b.vehicle.roll))) < 0.1
    assert np.hypot(a.vehicle.x - b.vehicle.x, a.vehicle.y - b.vehicle.y)[0] < 0.05


def arc_path(radius: float, length: float = 300.0) -> Path:
    s = np.arange(0.0, length, 1.0)
    return Path(np.c_[radius * np.sin(s / radius), radius * (1 - np.cos(s / radius))])


def first_failure(params: VehicleParams, radius: float, speed: float, **kw) -> str:
    sim = DrivingSim([arc_path(radius)], params, **kw)
    sim.reset(speed=speed)
    for _ in range(50):
        sim.step(np.clip(speed - sim.vehicle.vx, -1, 1))
        if sim.failure[0]:
            return sim.failure[0]
    return ""


def test_failures_are_reported_by_name():
    assert first_failure(P, 30.0, 10.0) == ""  # a_y = 3.3 m/s^2: fine
    assert first_failure(P, 30.0, 16.0) == "roll"  # a_y = 8.5 m/s^2 > ~6.5
    no_roll_limit = dataclasses.replace(P, alpha_max_deg=60.0, d_max_m=50.0)
    assert first_failure(no_roll_limit, 30.0, 20.0) == "lift_off"  # a_y = 13 > 10.8
    icy = dataclasses.replace(P, mu=0.3, alpha_max_deg=60.0, d_max_m=50.0)
    assert first_failure(icy, 30.0, 12.0) == "slide"  # a_y = 4.8 > mu g = 2.9
    strict = dataclasses.replace(P, d_max_m=0.02)
    assert first_failure(strict, 30.0, 8.0) == "deviation"


def test_bad_inputs_raise():
    with pytest.raises(ValueError, match="roll engine"):
        Vehicle(P, 1, roll_engine="magic")
    with pytest.raises(ValueError, match="initial speed"):
        Vehicle(P, 1).reset(0, 0, 0, 31.0)
    sim = DrivingSim([arc_path(50.0)], P)
    sim.reset(5.0)
    with pytest.raises(ValueError, match="NaN"):
        sim.step(np.nan)


def test_the_narrow_projection_window_finds_the_same_closest_points(monkeypatch):
    """DrivingSim searches 16 path points around the previous closest one (for speed); the
    wider default window of `paths.project` (80 points) must give bitwise the same run, also
    when vehicles fail (VOD scaled by 1.25 rolls over on most paths, at the highest speeds).
    (Not the whole path: a path that curls back can come closer than the local closest
    point, and the local one is the one that is meant.)"""
    from revo_lite.env import EnvConfig, evaluate
    from revo_lite.sim import drive
    from revo_lite.vod import VODConfig

    rng = np.random.default_rng(3)
    paths = [random_path(rng) for _ in range(20)]
    cfg = EnvConfig(episode_steps=60, vod=VODConfig(speed_factor=1.25))

    def run(window: int) -> dict:
        monkeypatch.setattr(drive, "PROJECTION_WINDOW", window)
        return evaluate(None, "vod", paths, cfg, record=True)

    narrow, full = run(16), run(80)
    assert (narrow["failure"] != "").sum() >= 10  # most of them fail, as meant
    for name in ("x", "y", "speed", "s"):
        np.testing.assert_array_equal(narrow[f"{name}_trace"], full[f"{name}_trace"])
    assert list(narrow["failure"]) == list(full["failure"])


# ---------------------------------------------------------------------------
# Low-speed tyres
# ---------------------------------------------------------------------------


@given(steer=st.floats(-P.max_steer_rad, P.max_steer_rad), tau=st.floats(0.05, 1.0))
@settings(max_examples=100, deadline=None)
def test_throttle_from_standstill_accelerates_at_any_steering_angle(steer, tau):
    """At v = 0 the slip angle is undefined (the slip model gave alpha_f = -delta and a
    braking front tyre force from ~23 deg of steer on): any throttle must move the car."""
    veh = Vehicle(P, 1)
    veh.reset(0.0, 0.0, 0.0, 0.0)
    veh.step(np.array([tau]), np.array([steer]))
    # Rear wheels push straight, front ones along the steered wheel: a = tau a_max (1 + cos) / 2.
    expected = tau * P.max_accel_mps2 * (1.0 + np.cos(steer)) / 2.0 * veh.dt
    assert veh.vx[0] == pytest.approx(expected, rel=1e-9)


@given(
    vx=st.floats(3.0, 30.0),
    vy=st.floats(-2.0, 2.0),
    r=st.floats(-1.0, 1.0),
    steer=st.floats(-0.3, 0.3),
    tau=st.floats(-1.0, 1.0),
)
@settings(max_examples=100, deadline=None)
def test_the_low_speed_blend_leaves_the_dynamic_tyres_untouched_from_3_mps(vx, vy, r, steer, tau):
    """From DYNAMIC_ABOVE_MPS on, the lateral forces are the linear slip model, bit for bit."""
    veh = Vehicle(P, 1)
    veh.reset(0.0, 0.0, 0.0, vx)
    veh.vy[:], veh.yaw_rate[:] = vy, r
    fx, fy, slip, _ = veh.tyre_forces(np.array([tau]), np.array([steer]))
    alpha_f = np.arctan2(vy + P.cg_to_front_m * r, vx) - steer
    alpha_r = np.arctan2(vy - P.cg_to_rear_m * r, vx)
    np.testing.assert_array_equal(slip[0], [alpha_f, alpha_r])
    c = veh.cornering_stiffness
    raw = -c * np.array([alpha_f, alpha_f, alpha_r, alpha_r])
    demand = np.hypot(tau * P.max_wheel_force_n / 4 * (vx < P.v_max_mps or tau < 0), raw)
    limit = P.mu * np.maximum(veh.loads[0], 0)
    scale = np.where(demand > limit, limit / np.maximum(demand, 1e-12), 1.0)
    np.testing.assert_allclose(fy[0], raw * scale, rtol=1e-12, atol=1e-9)


def test_a_vehicle_driven_on_past_its_path_end_records_no_failure():
    """DrivingSim's rule: passing the end is `reached_end`, and a vehicle
    that keeps being stepped (here for 20 s, far beyond the 12 m extension) never fails."""
    s = np.arange(0.0, 61.0)
    sim = DrivingSim([Path(np.c_[s, 0 * s]), random_path(np.random.default_rng(0))], P)
    sim.reset()
    ended_at = None
    for k in range(100):  # 20 s at up to 6 m/s: the 60 m line ends, the random path does not
        sim.step(np.where(sim.vehicle.vx < 6.0, 1.0, 0.0))
        if ended_at is None and sim.reached_end[0]:
            ended_at = k + 1
    assert ended_at is not None and not sim.reached_end[1]
    assert sim.failure.tolist() == ["", ""]
    for _ in range(100):  # and on, past the end
        assert sim.step(np.ones(2))[0] == ""
    assert sim.failure[0] == "" and abs(sim.deviation[0]) > P.d_max_m  # it did leave the line


STATE = ("x", "y", "yaw", "vx", "vy", "yaw_rate", "steer", "ax", "ay", "loads", "slip", "roll")


def test_the_low_speed_blend_applies_to_a_lone_vehicle_between_1_and_3_mps():
    """slip = w(v_x) alpha also when no vehicle of the batch is below 1 m/s (a bug skipped
    the blend then: `w.all()` is True for any w > 0)."""
    veh = Vehicle(P, 1)
    veh.reset(0.0, 0.0, 0.0, 2.0)
    veh.vy[:], veh.yaw_rate[:] = 0.05, 0.1
    _, _, slip, _ = veh.tyre_forces(np.array([0.0]), np.array([0.1]))
    alpha_f = np.arctan2(0.05 + P.cg_to_front_m * 0.1, 2.0) - 0.1
    assert slip[0, 0] == pytest.approx(0.5 * alpha_f, rel=1e-12)  # w(2 m/s) = 0.5


@pytest.mark.parametrize("engine", ["analytic", "pymunk"])
def test_a_vehicle_drives_the_same_alone_and_in_a_batch(engine):
    """What vehicle i does depends on its own path and throttle only, not on the other
    vehicles of the batch (the vector env's sub-envs equal single envs because of this):
    random throttles from rest through the low-speed blend, to 1e-9."""
    paths = [random_path(np.random.default_rng(i)) for i in range(3)]
    batch = DrivingSim(paths, P, engine)
    alone = [DrivingSim([p], P, engine) for p in paths]
    for sim in (batch, *alone):
        sim.reset()
    rng = np.random.default_rng(0)
    for _ in range(15):
        tau = rng.uniform(-0.3, 1.0, 3)
        batch.step(tau)
        for i, sim in enumerate(alone):
            sim.step(tau[i : i + 1])
            for name in STATE:
                got, want = getattr(batch.vehicle, name)[i], getattr(sim.vehicle, name)[0]
                np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12, err_msg=name)
            assert batch.progress[i] == pytest.approx(sim.progress[0], rel=1e-9, abs=1e-12)


def test_a_vehicle_given_a_new_path_is_projected_on_the_new_one():
    """The simulator's path table (what every projection reads) follows `set_paths`, for
    all rows and for some: a stale one would project a restarted vehicle on its old path."""
    paths = [random_path(np.random.default_rng(i)) for i in range(4)]
    sim = DrivingSim(paths, P)
    sim.reset(speed=5.0)
    new = [random_path(np.random.default_rng(10)), random_path(np.random.default_rng(11))]
    sim.set_paths(new, rows=np.array([1, 3]))
    sim.reset(speed=5.0, rows=np.array([1, 3]))
    for got, want in zip(sim.table, path_table(sim.points, sim.s), strict=True):
        assert np.array_equal(got, want)
    fresh = DrivingSim(new, P)
    fresh.reset(speed=5.0)
    for _ in range(10):
        sim.step(np.full(4, 0.5))
        fresh.step(np.full(2, 0.5))
    np.testing.assert_allclose(sim.deviation[[1, 3]], fresh.deviation, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(sim.progress[[1, 3]], fresh.progress, rtol=1e-9, atol=1e-12)
    assert sim.progress[1] > 10.0  # they drove


def test_restarting_some_vehicles_leaves_the_others_bitwise_untouched():
    paths = [random_path(np.random.default_rng(i)) for i in range(4)]
    sim = DrivingSim(paths, P)
    sim.reset(speed=5.0)
    for _ in range(5):
        sim.step(np.full(4, 0.5))
    before = {name: np.copy(getattr(sim.vehicle, name)) for name in STATE}
    progress, distance = sim.progress.copy(), sim.distance
    new = [random_path(np.random.default_rng(10)), Path(np.c_[np.arange(30.0), np.zeros(30)])]
    sim.set_paths(new, rows=np.array([1, 3]))
    sim.reset(speed=2.0, rows=np.array([1, 3]))
    keep = np.array([0, 2])
    for name in STATE:
        assert np.array_equal(getattr(sim.vehicle, name)[keep], before[name][keep]), name
    assert np.array_equal(sim.progress[keep], progress[keep])
    assert np.array_equal(sim.distance[keep], distance[keep]) and distance[1] > 0  # not in place
    # the restarted ones are exactly where a fresh simulator of their paths puts them
    fresh = DrivingSim(new, P)
    fresh.reset(speed=2.0)
    for name in ("x", "y", "yaw", "vx"):
        assert np.array_equal(getattr(sim.vehicle, name)[[1, 3]], getattr(fresh.vehicle, name))
    assert np.array_equal(sim.distance[[1, 3]], [0.0, 0.0]) and sim.paths[3] is new[1]
    assert sim.path_length[3] == pytest.approx(29.0)
