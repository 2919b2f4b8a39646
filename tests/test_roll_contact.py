"""Load transfer and roll: both engines against closed forms and against each other."""

import numpy as np
import pytest

from revo_lite import VehicleParams
from revo_lite.sim.contact import LEFT_WHEEL, RIGHT_WHEEL, PymunkRoll, RollPlane
from revo_lite.sim.params import G
from revo_lite.sim.roll import (
    AnalyticRoll,
    liftoff_accel_suspended,
    steady_lateral_transfer,
    steady_roll_angle,
)
from revo_lite.sim.vehicle import Vehicle, static_loads

P = VehicleParams()
ENGINES = [AnalyticRoll, PymunkRoll]


def settle(engine_cls, ay, seconds=4.0, dt=0.01):
    eng = engine_cls(P, 1)
    for _ in range(int(seconds / dt)):
        eng.step(np.array([ay]), dt)
    return eng


def test_static_loads_sum_to_weight_and_follow_the_cg_position():
    loads = static_loads(P)
    assert loads.sum() == pytest.approx(P.mass_kg * G, rel=1e-12)
    front = loads[:2].sum()
    assert front == pytest.approx(P.mass_kg * G * P.cg_to_rear_m / P.wheelbase_m, rel=1e-12)
    plane = RollPlane(P)  # contact impulses of the pymunk roll plane at rest
    total = plane.load[LEFT_WHEEL] + plane.load[RIGHT_WHEEL]
    assert total == pytest.approx(P.mass_kg * G, rel=1e-4)


def test_longitudinal_load_transfer_matches_m_ax_h_over_L():
    v = Vehicle(P, n=1)
    v.reset(0.0, 0.0, 0.0, 5.0)
    for _ in range(20):
        v.step(1.0, 0.0)  # full throttle, straight
    ax = v.ax[0]
    assert ax == pytest.approx(P.max_accel_mps2, rel=1e-9)
    rear_gain = v.loads[0, 2:].sum() - static_loads(P)[2:].sum()
    assert rear_gain == pytest.approx(P.mass_kg * ax * P.cg_height_m / P.wheelbase_m, rel=5e-3)


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("ay", [1.0, 3.0, -3.0])
def test_steady_roll_and_lateral_transfer_match_closed_forms(engine, ay):
    eng = settle(engine, ay)
    # Linearised formulas vs the nonlinear models: sin/cos terms differ by < 0.1 % here.
    assert eng.roll[0] == pytest.approx(steady_roll_angle(P, ay), rel=1e-2)
    left, right = eng.side_loads()
    transfer = 0.5 * (right[0] - left[0])
    assert transfer == pytest.approx(steady_lateral_transfer(P, ay), rel=5e-3)
    assert left[0] + right[0] == pytest.approx(P.mass_kg * G, rel=1e-3)


@pytest.mark.parametrize("engine", ENGINES)
def test_the_4_deg_limit_is_reached_at_6_531_steady(engine):
    """Steady 4 deg of roll from eq. (1) with its cos/sin: a_y = (K phi / (m_s h') - g sin phi)
    / cos phi = 6.531 m/s^2; the linear formula (3) says 6.515 (0.25 % lower). Measured on
    both engines: 4.00002 deg at 6.5311 and 3.98996 deg at 6.5146. Tolerance 0.002 deg
    (a fifth of the 0.01 deg the two accelerations differ by)."""
    assert np.degrees(settle(engine, 6.5311).roll[0]) == pytest.approx(4.0, abs=2e-3)
    assert np.degrees(settle(engine, 6.5146).roll[0]) == pytest.approx(3.990, abs=2e-3)


def test_step_response_analytic_vs_pymunk():
    """A 5 m/s^2 lateral step: overshoot and settling agree between the engines.

    Linear theory for zeta = 0.4 gives 25.4 % overshoot. The analytic engine (exact
    discretisation) gives 25.4 % at any step; pymunk (0.002 s substeps) 22.3 % - its
    iterative joint solver adds numerical damping that vanishes as its step shrinks.
    """
    a, b = AnalyticRoll(P, 1), PymunkRoll(P, 1)
    ra, rb = [], []
    for _ in range(200):
        a.step(np.array([5.0]), 0.01)
        b.step(np.array([5.0]), 0.01)
        ra.append(a.roll[0])
        rb.append(b.roll[0])
    ra, rb = np.array(ra), np.array(rb)
    assert rb.max() == pytest.approx(ra.max(), rel=0.03)
    assert rb[-1] == pytest.approx(ra[-1], rel=5e-3)
    assert np.max(np.abs(ra - rb)) < np.radians(0.25)
    z = P.roll_damping_ratio
    theory = np.exp(-np.pi * z / np.sqrt(1 - z * z))
    assert ra.max() / ra[-1] - 1 == pytest.approx(theory, abs=0.01)


def second_order_step(t: np.ndarray, ay: float) -> np.ndarray:
    """Closed-form roll after a lateral step of the linearised eq. (1) (any 2nd-order text,
    e.g. Ogata, "Modern Control Engineering", ch. 5): omega_n = sqrt(k / I),
    k = K_phi - m_s g h', zeta from params, phi_ss from eq. (3)."""
    k = P.roll_stiffness_nm_per_rad - P.sprung_mass_kg * G * P.roll_arm_m
    wn, z = np.sqrt(k / P.roll_inertia_kgm2), P.roll_damping_ratio
    wd = wn * np.sqrt(1 - z * z)
    decay = np.exp(-z * wn * t) * (np.cos(wd * t) + z / np.sqrt(1 - z * z) * np.sin(wd * t))
    return steady_roll_angle(P, ay) * (1.0 - decay)


def test_roll_step_response_matches_the_second_order_closed_form_at_the_default_step():
    """A 1 m/s^2 step (small: the closed form is linear) at the vehicle's 0.02 s step.

    Measured: largest error over 3 s 1.1e-4 of the steady roll (the cos/sin terms of (1),
    which scale with a_y^2), overshoot 25.34 % vs 25.38 %, peak at the sample nearest
    pi / omega_d = 0.427 s. A semi-implicit Euler roll step would give 7.1e-2, 24.1 %
    and 0.40 s. Tolerances: 5e-4 of steady roll; overshoot 0.2 percentage points (the
    sampled maximum is up to 0.1 pt below the true one); peak time within dt / 2.
    """
    dt, n, ay = 0.02, 150, 1.0
    eng = AnalyticRoll(P, 1)
    phi = np.zeros(n)
    for k in range(n):
        eng.step(np.array([ay]), dt)
        phi[k] = eng.roll[0]
    t = dt * np.arange(1, n + 1)
    expected = second_order_step(t, ay)
    assert np.max(np.abs(phi - expected)) / steady_roll_angle(P, ay) < 5e-4
    z = P.roll_damping_ratio
    theory = np.exp(-np.pi * z / np.sqrt(1 - z * z))
    assert phi.max() / steady_roll_angle(P, ay) - 1 == pytest.approx(theory, abs=2e-3)
    k_eff = P.roll_stiffness_nm_per_rad - P.sprung_mass_kg * G * P.roll_arm_m
    peak_time = np.pi / (np.sqrt(k_eff / P.roll_inertia_kgm2) * np.sqrt(1 - z * z))
    assert abs(t[phi.argmax()] - peak_time) <= dt / 2


def transfer_history(engine, ay: float, dt: float, seconds: float) -> np.ndarray:
    out = []
    for _ in range(int(round(seconds / dt))):
        engine.step(np.array([ay]), dt)
        left, right = engine.side_loads()
        out.append(0.5 * (right[0] - left[0]))
    return np.array(out)


def test_lateral_transfer_follows_pymunk_over_the_whole_step_response():
    """A 5 m/s^2 step, analytic engine at the vehicle's 0.02 s step against the pymunk roll
    plane with 0.25 ms substeps (its solver's numerical damping shrinks with the substep).

    eq. (2) with the transient term -m_s h_r h' phi'': measured largest gap over 3 s 18 N
    (0.25 % of the 7252 N steady transfer; 35 / 70 / 139 N at 0.5 / 1 / 2 ms substeps);
    2643 vs 2647 N at the first sample (t = 0.02 s); peaks 9077 vs 9059 N. Without the
    term (F_rc = m_s a_y): 999 N gap, 3646 N at the first sample, peak
    8750 N (3.4 % low). Tolerance 75 N (1 % of the steady transfer).
    """
    dt, seconds, ay = 0.02, 3.0, 5.0
    analytic = transfer_history(AnalyticRoll(P, 1), ay, dt, seconds)
    contact = transfer_history(PymunkRoll(P, 1, dt=0.00025), ay, dt, seconds)
    assert np.max(np.abs(analytic - contact)) < 75.0
    assert analytic[-1] == pytest.approx(steady_lateral_transfer(P, ay), rel=1e-3)
    # The term matters: with F_rc = m_s a_y the same check fails by an order of magnitude.
    eng = AnalyticRoll(P, 1)
    missing = []
    for _ in range(int(round(seconds / dt))):
        eng.step(np.array([ay]), dt)
        arm = P.sprung_mass_kg * P.roll_center_height_m * P.roll_arm_m / P.track_m
        missing.append(arm * eng.roll_acceleration()[0] * np.cos(eng.roll[0]))
    without = analytic + np.array(missing)
    assert np.max(np.abs(without - contact)) > 500.0


def ramp_until_liftoff(plane: RollPlane, rate=0.5, limit=20.0):
    a = 0.0
    while a < limit:
        a += rate * plane.dt
        plane.step(a, plane.dt)
        if plane.load[LEFT_WHEEL] <= 0.0:
            return a
        if abs(plane.lateral_slip_speed) > 0.01:
            return None  # slid instead
    raise AssertionError("neither lifted off nor slid")


def test_pymunk_rigid_body_tips_at_g_t_over_2h():
    a = ramp_until_liftoff(RollPlane(P, rigid=True))
    assert a == pytest.approx(P.tipover_accel_mps2, rel=5e-3)


def test_pymunk_suspended_vehicle_lifts_off_at_the_suspended_formula():
    a = ramp_until_liftoff(RollPlane(P))
    # Formula is linear in phi (~6.6 deg here); the nonlinear contact model differs ~0.4 %.
    assert a == pytest.approx(liftoff_accel_suspended(P), rel=1e-2)
    assert a < P.tipover_accel_mps2  # body roll moves the CoM outward: lower threshold


def test_pymunk_low_friction_slides_instead_of_tipping():
    mu = 0.8  # below t / (2h) = 1.167
    plane = RollPlane(P, rigid=True, mu=mu)
    assert ramp_until_liftoff(plane) is None
    assert plane.ay == pytest.approx(mu * G, rel=0.03)  # slid at the friction limit
    assert plane.load[LEFT_WHEEL] > 0 and plane.load[RIGHT_WHEEL] > 0


def test_pymunk_runs_are_bitwise_identical():
    def run():
        eng = PymunkRoll(P, 2)
        out = []
        for k in range(50):
            eng.step(np.array([4.0 * np.sin(0.1 * k), 2.0]), 0.01)
            out.append(np.concatenate([eng.roll, *eng.side_loads()]))
        return np.array(out)

    assert np.array_equal(run(), run())
