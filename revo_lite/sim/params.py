"""Vehicle parameters: the paper's vehicle plus documented assumptions.

The paper ("Settings") gives: width 2.1 m, height 1.9 m, length 5.1 m, centre of
mass (CoM) height 0.9 m, mass 3200 kg, total wheel force 21 kN (so the maximum
acceleration is 21000 / 3200 = 6.5625 m/s^2), v_max = 30 m/s, 4x4 drive and
braking, Ackermann front steering, friction coefficient 5, roll limit 4 deg and
path-deviation limit 2 m.

Everything else is an *assumption* for a 3.2 t SUV-like vehicle. Each field says
where its value comes from. The derived quantities (roll gradient, roll natural
frequency, the lateral accelerations at which the 4 deg limit and rigid-body
tip-over are reached) are properties below, so a student can see how the
choices combine:

* roll gradient          ~ 6 deg/g   (passenger cars 3-7 deg/g, Gillespie 1992, ch. 9)
* roll damping ratio     ~ 0.4       (typical 0.3-0.5)
* 4 deg reached at       6.531 m/s^2 steady lateral acceleration (6.515 by the
                           linear formula; the simulator solves the sin/cos of the
                           roll equation, `revo_lite.sim.roll` eq. (1))
* rigid tip-over at      g t / (2 h) = 11.45 m/s^2 (static stability factor 1.167)

so the roll limit binds well before tip-over - that is intended and is what
makes the paper's problem interesting.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from functools import cached_property

from revo_lite.core.checks import POSITIVE, Range, check_fields

G = 9.81  # gravitational acceleration [m/s^2]

# Roll damping ratio zeta in (0, 2]. Road vehicles have 0.2-0.7 (Gillespie ch. 9: shock
# absorbers are tuned to 0.2-0.4 of critical for ride; 0.4 here), so 2 (well overdamped) is a
# generous physical limit. The bound is about the vehicle, not the integration: the analytic
# roll step is exact (zero-order hold, `revo_lite.sim.roll.AnalyticRoll`) and stays bounded
# at any zeta, as does pymunk's. But the two roll engines drift apart as zeta grows (pymunk's
# damped spring damps more than the exact solution): their roll differs by at most 0.08 deg
# at zeta 0.7, 0.29 deg at 2 and 0.79 deg at 5, in a 0.05 rad step steer at 15 m/s.
ROLL_DAMPING_RATIO_RANGE = Range(0.0, 2.0, low_open=True)


@dataclass(frozen=True)
class VehicleParams:
    """Physical parameters of the vehicle (SI units; names carry the unit)."""

    # --- given by the paper -------------------------------------------------
    width_m: float = 2.1  # body width, used as track width t (paper)
    height_m: float = 1.9  # body height (paper; only for drawing and inertia)
    length_m: float = 5.1  # body length (paper)
    cg_height_m: float = 0.9  # total CoM height h above ground (paper)
    mass_kg: float = 3200.0  # total mass m (paper)
    max_wheel_force_n: float = 21000.0  # total drive/brake force of all 4 wheels (paper)
    v_max_mps: float = 30.0  # speed limit (paper)
    mu: float = 5.0  # tyre-ground friction coefficient, "arbitrarily high" (paper)
    alpha_max_deg: float = 4.0  # roll angle beyond which the state is unstable (paper)
    d_max_m: float = 2.0  # allowed deviation from the path (paper)

    # --- assumptions (not in the paper) -----------------------------------
    # Wheelbase of a 5.1 m long SUV (e.g. full-size SUVs: 2.9-3.1 m).
    wheelbase_m: float = 3.0
    # CoM position behind the front axle, a; b = L - a. Slightly front-heavy, as usual.
    cg_to_front_m: float = 1.4
    # Max front-wheel steering angle; gives a minimum turning radius L / tan(35 deg) = 4.3 m.
    max_steer_rad: float = math.radians(35.0)
    # Sprung (body) mass; the rest is unsprung (axles, wheels): 10-15 % is typical.
    sprung_mass_kg: float = 2800.0
    # Height of the unsprung mass CoM (about the wheel radius of a 33" tyre).
    unsprung_cg_height_m: float = 0.4
    # Roll-centre height (roll axis) above ground; SUVs with solid/multi-link axles 0.3-0.5 m.
    roll_center_height_m: float = 0.4
    # Roll stiffness K_phi; chosen for a roll gradient of ~6 deg/g (see `roll_gradient_deg_per_g`).
    roll_stiffness_nm_per_rad: float = 165_000.0
    # Roll damping ratio zeta; the damping coefficient c follows (see `roll_damping_nms_per_rad`).
    # Bounded to ROLL_DAMPING_RATIO_RANGE (see there).
    roll_damping_ratio: float = 0.4
    # Roll inertia of the sprung mass about its own CoM (x axis). A uniform box of this
    # size gives ~1870 kg m^2; real vehicles are less (mass concentrated low/centre).
    sprung_roll_inertia_kgm2: float = 1400.0
    # Yaw inertia; the common estimate I_z = m a b (dynamic index 1, Rajamani 2012 sec 2.5).
    yaw_inertia_kgm2: float = 3200.0 * 1.4 * 1.6
    # Cornering stiffness per newton of wheel load [1/rad]: C_alpha = c * F_z. Measured tyres:
    # ~15 %/deg of load (range 11-19 %), i.e. ~8.6 /rad. Front a little lower than rear gives
    # mild understeer (K_us ~ 0.8 deg/g), as for a production SUV.
    cornering_coeff_front_per_rad: float = 8.0
    cornering_coeff_rear_per_rad: float = 9.0
    # A tyre is saturated when its force demand reaches the friction circle mu * F_z; the
    # vehicle counts as sliding when both tyres of an axle are saturated and the axle's slip
    # angle is beyond this limit (well past the peak of the tyre curve).
    slide_slip_limit_rad: float = math.radians(8.0)

    def __post_init__(self) -> None:
        # Every field is a finite positive real (numpy numbers are stored as float; bools,
        # complex numbers and strings are refused), two of them with a tighter range.
        ranges = dict.fromkeys((f.name for f in fields(self)), POSITIVE)
        ranges["roll_damping_ratio"] = ROLL_DAMPING_RATIO_RANGE
        ranges["max_steer_rad"] = Range(0.0, math.pi / 2, low_open=True, high_open=True)
        check_fields(self, ranges)
        if self.cg_to_front_m >= self.wheelbase_m:
            raise ValueError("VehicleParams.cg_to_front_m must be smaller than wheelbase_m")
        if self.sprung_mass_kg >= self.mass_kg:
            raise ValueError("VehicleParams.sprung_mass_kg must be smaller than mass_kg")
        if self.roll_center_height_m >= self.sprung_cg_height_m:
            raise ValueError(
                "VehicleParams.roll_center_height_m must lie below the sprung CoM "
                f"({self.sprung_cg_height_m:.3f} m)"
            )
        if self.roll_stiffness_nm_per_rad <= self.sprung_mass_kg * G * self.roll_arm_m:
            raise ValueError(
                "VehicleParams.roll_stiffness_nm_per_rad must exceed m_s*g*(h_s-h_r) "
                "or the body falls over under gravity alone"
            )

    # --- derived quantities -------------------------------------------------
    # cached_property: computed once per (frozen, so unchanging) instance; the simulator
    # reads them in every internal step.
    @cached_property
    def track_m(self) -> float:
        """Track width t [m] (the body width; the paper gives no separate track)."""
        return self.width_m

    @cached_property
    def cg_to_rear_m(self) -> float:
        """b = L - a [m]."""
        return self.wheelbase_m - self.cg_to_front_m

    @cached_property
    def unsprung_mass_kg(self) -> float:
        return self.mass_kg - self.sprung_mass_kg

    @cached_property
    def sprung_cg_height_m(self) -> float:
        """h_s from m h = m_s h_s + m_u h_u [m]."""
        m_u = self.unsprung_mass_kg
        return (self.mass_kg * self.cg_height_m - m_u * self.unsprung_cg_height_m) / (
            self.sprung_mass_kg
        )

    @cached_property
    def roll_arm_m(self) -> float:
        """h' = h_s - h_r, the sprung CoM height above the roll axis [m]."""
        return self.sprung_cg_height_m - self.roll_center_height_m

    @cached_property
    def roll_inertia_kgm2(self) -> float:
        """Sprung-mass roll inertia about the roll axis, I_x + m_s h'^2 (parallel axes)."""
        return self.sprung_roll_inertia_kgm2 + self.sprung_mass_kg * self.roll_arm_m**2

    @cached_property
    def roll_damping_nms_per_rad(self) -> float:
        """c = 2 zeta sqrt((K_phi - m_s g h') I) [N m s/rad]."""
        k_eff = self.roll_stiffness_nm_per_rad - self.sprung_mass_kg * G * self.roll_arm_m
        return 2.0 * self.roll_damping_ratio * math.sqrt(k_eff * self.roll_inertia_kgm2)

    @cached_property
    def roll_gradient_rad_per_mps2(self) -> float:
        """Steady roll per lateral acceleration, m_s h' / (K_phi - m_s g h') [rad/(m/s^2)]."""
        msh = self.sprung_mass_kg * self.roll_arm_m
        return msh / (self.roll_stiffness_nm_per_rad - msh * G)

    @cached_property
    def roll_gradient_deg_per_g(self) -> float:
        return math.degrees(self.roll_gradient_rad_per_mps2 * G)

    @cached_property
    def alpha_max_rad(self) -> float:
        return math.radians(self.alpha_max_deg)

    @cached_property
    def max_accel_mps2(self) -> float:
        """Maximum acceleration (and braking) F_max / m [m/s^2]: 6.5625 for the paper's car."""
        return self.max_wheel_force_n / self.mass_kg

    @cached_property
    def min_turn_radius_m(self) -> float:
        """Kinematic minimum turning radius of the rear axle, L / tan(delta_max) [m]."""
        return self.wheelbase_m / math.tan(self.max_steer_rad)

    @cached_property
    def tipover_accel_mps2(self) -> float:
        """Rigid-body static rollover threshold g t / (2 h) [m/s^2] (Gillespie eq. 9-2)."""
        return G * self.track_m / (2.0 * self.cg_height_m)

    @cached_property
    def understeer_gradient_rad_per_mps2(self) -> float:
        """K_us = (m/L)(b/C_f - a/C_r) with C = c * static axle load (Gillespie eq. 6-14)."""
        # With C_f = c_f m g b / L and C_r = c_r m g a / L this reduces to (1/c_f - 1/c_r) / g.
        return (
            1.0 / self.cornering_coeff_front_per_rad - 1.0 / self.cornering_coeff_rear_per_rad
        ) / G
