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
ground centre line: the suspension passes the moment K_phi phi + c phi' and,
at the roll centre, the lateral force m_s a_y; the unsprung mass adds its own
m_u a_y at h_u:

    dF_z t = K_phi phi + c phi' + (m_s h_r + m_u h_u) a_y                    (2)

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

import numpy as np

from revo_lite.params import G, VehicleParams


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
    """Batch of N one-DOF roll models, eq. (1)-(2), stepped with semi-implicit Euler.

    Semi-implicit (symplectic) Euler: phi'_{n+1} = phi'_n + dt phi''_n, then
    phi_{n+1} = phi_n + dt phi'_{n+1}; stable for omega_n dt < 2 (here ~0.08).
    """

    name = "analytic"

    def __init__(self, params: VehicleParams, n: int) -> None:
        self.params = params
        self.n = n
        self.roll = np.zeros(n)  # phi [rad]
        self.roll_rate = np.zeros(n)  # phi' [rad/s]
        self.ay = np.zeros(n)  # lateral acceleration of the last step [m/s^2]

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Upright and at rest (all vehicles, or those where `mask` is True)."""
        sel = slice(None) if mask is None else mask
        self.roll[sel] = 0.0
        self.roll_rate[sel] = 0.0
        self.ay[sel] = 0.0

    def step(self, ay: np.ndarray, dt: float) -> None:
        p = self.params
        msh = p.sprung_mass_kg * p.roll_arm_m
        torque = msh * (ay * np.cos(self.roll) + G * np.sin(self.roll))
        torque -= (
            p.roll_stiffness_nm_per_rad * self.roll + p.roll_damping_nms_per_rad * self.roll_rate
        )
        self.roll_rate = self.roll_rate + dt * torque / p.roll_inertia_kgm2
        self.roll = self.roll + dt * self.roll_rate
        self.ay = np.asarray(ay, dtype=float).copy()

    def side_loads(self) -> tuple[np.ndarray, np.ndarray]:
        """(F_left, F_right) [N] from eq. (2) at the current state."""
        p = self.params
        moment = (
            p.roll_stiffness_nm_per_rad * self.roll + p.roll_damping_nms_per_rad * self.roll_rate
        )
        moment = (
            moment
            + (
                p.sprung_mass_kg * p.roll_center_height_m
                + p.unsprung_mass_kg * p.unsprung_cg_height_m
            )
            * self.ay
        )
        half = 0.5 * p.mass_kg * G
        # Beyond lift-off (|dF_z| > m g / 2) the 1-DOF model no longer holds: the loads
        # stop at (0, m g) so that tyres never get more grip than the weight provides.
        transfer = np.minimum(np.maximum(moment / p.track_m, -half), half)  # = np.clip, faster
        return half - transfer, half + transfer

    @property
    def tilt(self) -> np.ndarray:
        """Tilt of the whole vehicle about the outer wheel [rad]: always 0 here."""
        return np.zeros(self.n)
