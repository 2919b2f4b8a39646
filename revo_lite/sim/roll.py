"""Load transfer and the hand-coded one-degree-of-freedom roll model ("analytic" engine).

Roll plane (looking along the vehicle's x axis, y to the left, z up): the
unsprung mass m_u (axles, wheels) stands on the ground on two contacts at
y = +-t/2; the sprung mass m_s (body) rotates about the roll axis at height h_r,
held by a torsional spring K_phi and damper c. Roll angle phi > 0 means the left
side goes up, i.e. the body leans to the right, which is what a *left* turn
(lateral acceleration a_y > 0) does.

Roll equation (Gillespie 1992, "Fundamentals of Vehicle Dynamics", ch. 9;
Rajamani 2012, sec. 8.2), with h' = h_s - h_r the arm of the sprung CoM above
the roll axis and I = I_x + m_s h'^2 the inertia about that axis:

    I phi'' + c phi' + K_phi phi = m_s h' (a_y cos(phi) + g sin(phi))        (1)

Lateral load transfer from moment balance of the unsprung mass about the
ground centre line (tilt of the axle neglected). The suspension passes the
moment K_phi phi + c phi'; the pivot at the roll centre passes the lateral
force F_rc that accelerates the sprung mass. Its vertical force acts on the
centre line and has no arm. The sprung CoM sits at y_s = -h' sin(phi) in the
vehicle frame, so its lateral acceleration is a_y + y_s'' and (Newton)

    F_rc = m_s (a_y - h' (phi'' cos(phi) - phi'^2 sin(phi)))

(derived here from Newton's second law for the sprung mass; the steady
roll-plane balance of Gillespie ch. 9 is the special case phi'' = phi' = 0,
F_rc = m_s a_y. The pymunk engine, which applies no formula, is the
independent check: tests/test_roll_contact.py). The unsprung mass adds its own m_u a_y at h_u:

    dF_z t = K_phi phi + c phi' + h_r F_rc + m_u h_u a_y                    (2)

with phi'' from (1). At the start of a lateral step (phi = phi' = 0) the body
lags behind the axle, phi'' = m_s h' a_y / I, and the roll centre carries less
than m_s a_y: for a 5 m/s^2 step the term is -m_s h_r h' phi'' / t = -1053 N
(of 7252 N steady). Omitting it (F_rc = m_s a_y) gave 3320 N at the step start
where the pymunk contact engine, which knows no formula, gives 2332 N.

In steady state (1) gives K_phi phi = m_s h' (a_y + g phi) (small phi), and (2)
becomes the textbook  dF_z t = m a_y h + m_s g h' phi ; the
steady roll angle is

    phi = m_s h' a_y / (K_phi - m_s g h')                                    (3)

Side loads: F_right = m g / 2 + dF_z, F_left = m g / 2 - dF_z. Lift-off of the
inner wheels is F <= 0; this 1-DOF model is not valid beyond it (the whole
vehicle would start to tip), which is why lift-off is a failure.

Longitudinal load transfer (Gillespie ch. 2): dF_z,x = m a_x h / L from the
front to the rear axle. Each side's load is split between the axles in
proportion to the axle loads (equal lateral load transfer ratio front and
rear - a simplification: real vehicles distribute it by roll-stiffness share).
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from revo_lite.sim.params import G, VehicleParams


def axle_loads(params: VehicleParams, ax: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Front and rear axle loads [N] at longitudinal acceleration ax [m/s^2].

    F_zf = m g b / L - m a_x h / L,   F_zr = m g a / L + m a_x h / L.
    """
    m, h, wb = params.mass_kg, params.cg_height_m, params.wheelbase_m
    # Clipped so that no axle load turns negative even under absurd inputs.
    transfer = np.minimum(  # = np.clip, without its Python overhead (called every step)
        np.maximum(m * ax * h / wb, -m * G * params.cg_to_front_m / wb),
        m * G * params.cg_to_rear_m / wb,
    )
    front = m * G * params.cg_to_rear_m / wb - transfer
    rear = m * G * params.cg_to_front_m / wb + transfer
    return front, rear


def wheel_loads(
    params: VehicleParams, ax: np.ndarray, f_left: np.ndarray, f_right: np.ndarray
) -> np.ndarray:
    """Per-wheel normal loads (N, 4) ordered FL, FR, RL, RR [N].

    The side totals (from the roll engine) are split between the axles in
    proportion to the axle loads of `axle_loads` (equal LTR on both axles).
    """
    front, rear = axle_loads(params, ax)
    w = params.mass_kg * G
    ff, fr = front / w, rear / w
    loads = np.empty(np.shape(f_left) + (4,))  # (faster than np.stack; called every step)
    loads[..., 0], loads[..., 1] = f_left * ff, f_right * ff
    loads[..., 2], loads[..., 3] = f_left * fr, f_right * fr
    return loads


def steady_roll_angle(params: VehicleParams, ay: np.ndarray | float) -> np.ndarray:
    """Linear steady-state roll angle, eq. (3) [rad]."""
    return params.roll_gradient_rad_per_mps2 * np.asarray(ay, dtype=float)


def steady_lateral_transfer(params: VehicleParams, ay: np.ndarray | float) -> np.ndarray:
    """Linear steady-state lateral load transfer dF_z = (m a_y h + m_s g h' phi) / t [N]."""
    ay = np.asarray(ay, dtype=float)
    phi = steady_roll_angle(params, ay)
    moment = params.mass_kg * ay * params.cg_height_m
    moment = moment + params.sprung_mass_kg * G * params.roll_arm_m * phi
    return moment / params.track_m


def liftoff_accel_suspended(params: VehicleParams) -> float:
    """Lateral acceleration at which the inner wheels lift off, linear model [m/s^2].

    dF_z = m g / 2 with (2)-(3):  a_y = m g t / (2 (m h + m_s g h' G_phi)),
    G_phi the roll gradient. Equals g t / (2 h) for a rigid body (G_phi = 0).
    """
    m = params.mass_kg
    shift = params.sprung_mass_kg * G * params.roll_arm_m * params.roll_gradient_rad_per_mps2
    return m * G * params.track_m / (2.0 * (m * params.cg_height_m + shift))


class AnalyticRoll:
    """Batch of N one-DOF roll models, eq. (1)-(2), with an exact step for the linear part.

    Split (1) into its linear part and a small remainder,

        I phi'' = -k phi - c phi' + m_s h' a_y + R,   k = K_phi - m_s g h',
        R = m_s h' (a_y (cos(phi) - 1) + g (sin(phi) - phi))      (|R| < 0.2 % of m_s h' a_y
                                                                   below 4 deg),

    and hold the input u = (m_s h' a_y + R) / I constant over the step (zero-order
    hold, R at the step's start). The linear system x' = A x + B u, x = (phi, phi'),
    A = [[0, 1], [-k/I, -c/I]], B = (0, 1), then has the exact discrete form
    (the zero-order-hold equivalent; Franklin, Powell & Workman, "Digital Control of
    Dynamic Systems", 3rd ed., ch. 4)

        x_{n+1} = Phi x_n + Gamma u_n,   Phi = e^{A dt},   Gamma = int_0^dt e^{A s} ds B,

    computed once per step size from the matrix exponential of [[A, B], [0, 0]] dt.
    For a step in a_y this is the 2nd-order closed-form response at the sample times,
    whatever dt (semi-implicit Euler, for comparison, gives 24.1 % overshoot for 25.4 % at
    dt = 0.02 s). The input a_y of a step is the vehicle's mean over that step.
    """

    name = "analytic"

    def __init__(self, params: VehicleParams, n: int) -> None:
        self.params = params
        self.n = n
        self.roll = np.zeros(n)  # phi [rad]
        self.roll_rate = np.zeros(n)  # phi' [rad/s]
        self.ay = np.zeros(n)  # lateral acceleration of the last step [m/s^2]
        self._u = np.zeros(n)  # held input (m_s h' a_y + R) / I of the last step [rad/s^2]
        self._discrete: dict[float, tuple[float, ...]] = {}  # dt -> (Phi, Gamma) entries

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Upright and at rest (all vehicles, or those where `mask` is True)."""
        sel = slice(None) if mask is None else mask
        self.roll[sel] = 0.0
        self.roll_rate[sel] = 0.0
        self.ay[sel] = 0.0
        self._u[sel] = 0.0

    @property
    def held_input(self) -> np.ndarray:
        """u of the last step (the input held over it) [rad/s^2] (read-only: `set_state`)."""
        return self._u

    def set_state(self, roll, roll_rate, ay, held_input) -> None:
        """Replace the state (N,) arrays: roll, roll rate, the last step's a_y and held input
        (how the scalar fast path, `revo_lite.sim.single`, writes its control step back)."""
        self.roll, self.roll_rate, self.ay, self._u = roll, roll_rate, ay, held_input

    def discretisation(self, dt: float) -> tuple[float, ...]:
        """(Phi_00, Phi_01, Phi_10, Phi_11, Gamma_0, Gamma_1) of the linear part for step dt."""
        if dt not in self._discrete:
            from scipy.linalg import expm  # imported here: only needed once per step size

            p = self.params
            i, k = p.roll_inertia_kgm2, p.roll_stiffness_nm_per_rad
            k = k - p.sprung_mass_kg * G * p.roll_arm_m
            aug = np.zeros((3, 3))  # [[A, B], [0, 0]]: expm gives [[Phi, Gamma], [0, 1]]
            aug[0, 1] = 1.0
            aug[1, 0], aug[1, 1], aug[1, 2] = -k / i, -p.roll_damping_nms_per_rad / i, 1.0
            e = expm(aug * dt)
            self._discrete[dt] = (e[0, 0], e[0, 1], e[1, 0], e[1, 1], e[0, 2], e[1, 2])
        return self._discrete[dt]

    def roll_acceleration(self) -> np.ndarray:
        """phi'' from eq. (1) at the current state and the last step's a_y [rad/s^2]."""
        p = self.params
        torque = (
            p.sprung_mass_kg * p.roll_arm_m * (self.ay * np.cos(self.roll) + G * np.sin(self.roll))
        )
        torque -= (
            p.roll_stiffness_nm_per_rad * self.roll + p.roll_damping_nms_per_rad * self.roll_rate
        )
        return torque / p.roll_inertia_kgm2

    def step(self, ay: np.ndarray, dt: float) -> None:
        p = self.params
        p00, p01, p10, p11, g0, g1 = self.discretisation(dt)
        ay = np.asarray(ay, dtype=float)
        phi, rate = self.roll, self.roll_rate
        msh = p.sprung_mass_kg * p.roll_arm_m
        # u = (m_s h' a_y + R) / I, with R the nonlinear remainder (class docstring).
        u = msh * (ay * np.cos(phi) + G * (np.sin(phi) - phi)) / p.roll_inertia_kgm2
        self.roll = p00 * phi + p01 * rate + g0 * u
        self.roll_rate = p10 * phi + p11 * rate + g1 * u
        self.ay = ay.copy()
        self._u = u  # held input of the last step, for phi'' in `side_loads`

    def side_loads(self) -> tuple[np.ndarray, np.ndarray]:
        """(F_left, F_right) [N] from eq. (2) at the current state.

        F_rc = m_s (a_y - h' phi''), with phi'' = u - (k phi + c phi') / I the acceleration
        of the discretised (1) under the step's held input u (so phi'' = 0 exactly in steady
        state and the steady transfer is unchanged). The dropped factors cos(phi) and
        phi'^2 sin(phi) change the transfer by < 3 N below 4 deg. Then eq. (2) reads
        dF_z t = K_phi phi + c phi' + (m_s h_r + m_u h_u) a_y - m_s h_r h' phi''
               = k_phi phi + k_rate phi' + k_ay a_y + k_u u,  coefficients computed once.
        """
        p = self.params
        k_phi, k_rate, k_ay, k_u = self.load_coefficients
        moment = k_phi * self.roll + k_rate * self.roll_rate + k_ay * self.ay + k_u * self._u
        half = 0.5 * p.mass_kg * G
        # Beyond lift-off (|dF_z| > m g / 2) the 1-DOF model no longer holds: the loads
        # stop at (0, m g) so that tyres never get more grip than the weight provides.
        transfer = np.clip(moment / p.track_m, -half, half)
        return half - transfer, half + transfer

    @cached_property
    def load_coefficients(self) -> tuple[float, float, float, float]:
        """(k_phi, k_rate, k_ay, k_u) of eq. (2) with phi'' = u - (k phi + c phi') / I."""
        p = self.params
        i, c, hp = p.roll_inertia_kgm2, p.roll_damping_nms_per_rad, p.roll_arm_m
        k = p.roll_stiffness_nm_per_rad - p.sprung_mass_kg * G * hp
        msh = p.sprung_mass_kg * p.roll_center_height_m * hp  # m_s h_r h'
        return (
            p.roll_stiffness_nm_per_rad + msh * k / i,
            c + msh * c / i,
            p.sprung_mass_kg * p.roll_center_height_m + p.unsprung_mass_kg * p.unsprung_cg_height_m,
            -msh,
        )

    @property
    def tilt(self) -> np.ndarray:
        """Tilt of the whole vehicle about the outer wheel [rad]: always 0 here."""
        return np.zeros(self.n)
