"""VehicleParams: the paper's values, validation, derived quantities."""

import dataclasses
import math

import pytest

from revo_lite import VehicleParams


def test_defaults_are_the_papers_vehicle():
    p = VehicleParams()
    assert (p.width_m, p.height_m, p.length_m) == (2.1, 1.9, 5.1)
    assert (p.cg_height_m, p.mass_kg, p.max_wheel_force_n) == (0.9, 3200.0, 21000.0)
    assert (p.v_max_mps, p.mu, p.alpha_max_deg, p.d_max_m) == (30.0, 5.0, 4.0, 2.0)
    assert p.max_accel_mps2 == pytest.approx(6.5625)
    assert p.tipover_accel_mps2 == pytest.approx(9.81 * 2.1 / 1.8)


def test_assumptions_land_in_the_documented_ranges():
    p = VehicleParams()
    assert 5.0 <= p.roll_gradient_deg_per_g <= 7.0
    # The 4 deg roll limit binds at 5-8 m/s^2, well below rigid tip-over.
    a_roll_limit = p.alpha_max_rad / p.roll_gradient_rad_per_mps2
    assert 5.0 <= a_roll_limit <= 8.0 < p.tipover_accel_mps2
    k_eff = p.roll_stiffness_nm_per_rad - p.sprung_mass_kg * 9.81 * p.roll_arm_m
    zeta = p.roll_damping_nms_per_rad / (2 * math.sqrt(k_eff * p.roll_inertia_kgm2))
    assert zeta == pytest.approx(p.roll_damping_ratio)
    # Mass split reproduces the paper's CoM height.
    h = p.sprung_mass_kg * p.sprung_cg_height_m + p.unsprung_mass_kg * p.unsprung_cg_height_m
    assert h / p.mass_kg == pytest.approx(p.cg_height_m)


@pytest.mark.parametrize(
    "field", ["mass_kg", "cg_height_m", "width_m", "wheelbase_m", "roll_stiffness_nm_per_rad"]
)
@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_values_raise_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        dataclasses.replace(VehicleParams(), **{field: value})


def test_inconsistent_geometry_raises():
    with pytest.raises(ValueError, match="cg_to_front_m"):
        VehicleParams(cg_to_front_m=3.5)
    with pytest.raises(ValueError, match="sprung_mass_kg"):
        VehicleParams(sprung_mass_kg=4000.0)
    with pytest.raises(ValueError, match="roll_stiffness"):
        VehicleParams(roll_stiffness_nm_per_rad=10_000.0)


def test_params_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        VehicleParams().mass_kg = 1.0
