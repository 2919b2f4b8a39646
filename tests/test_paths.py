"""Paths: curvature estimator, resampling, projection, look-ahead, random paths, bad input."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from revo_lite import VehicleParams
from revo_lite.sim.paths import MAX_COORDINATE_M, Path
from revo_lite.sim.random_paths import PathConfig, path_from_curvature, random_path, rate_limited


@given(
    radius=st.floats(2.0, 500.0),
    spacing=st.floats(0.2, 2.0),
    direction=st.sampled_from([-1.0, 1.0]),
)
@settings(max_examples=50, deadline=None)
def test_menger_curvature_is_exact_on_circles(radius, spacing, direction):
    n = 30
    t = direction * np.arange(n) * spacing / radius
    pts = np.c_[radius * np.sin(np.abs(t)), direction * radius * (1 - np.cos(t))]
    k = Path(pts).curvature
    # Exact up to round-off: the cross product of near-parallel chords loses ~R/h digits.
    np.testing.assert_allclose(k, direction / radius, rtol=1e-7)


def test_curvature_of_a_clothoid_is_second_order_accurate():
    # kappa(s) = c s; integrated finely, sampled at 1 m: error O(h^2 kappa'') -> tiny.
    ds = 0.001
    s = np.arange(0, 60 + ds / 2, ds)
    kappa = 0.002 * s
    fine = path_from_curvature(kappa, ds)
    coarse = fine[::1000]  # every 1 m
    est = Path(coarse).curvature[1:-1]
    np.testing.assert_allclose(est, kappa[::1000][1:-1], atol=2e-5)


def test_resample_spacing_and_shape_preserved():
    t = np.linspace(0, np.pi, 400)
    p = Path(np.c_[20 * np.cos(t), 20 * np.sin(t)]).resample(1.0)
    seg = np.linalg.norm(np.diff(p.points, axis=0), axis=1)
    np.testing.assert_allclose(seg, 1.0, atol=1e-3)  # chords of 1 m of arc
    np.testing.assert_allclose(np.hypot(*p.points.T), 20.0, atol=2e-3)


def test_projection_arc_length_and_signed_offset():
    p = Path(np.c_[np.arange(0.0, 50.0), np.zeros(50)])
    s, lat = p.project([10.3, 1.5])
    assert s == pytest.approx(10.3) and lat == pytest.approx(1.5)
    s, lat = p.project([20.0, -0.7])
    assert s == pytest.approx(20.0) and lat == pytest.approx(-0.7)


def test_lookahead_in_vehicle_frame():
    p = Path(np.c_[np.arange(0.0, 100.0), np.zeros(100)])
    la = p.lookahead([10.0, 1.0], yaw=0.0)
    assert la.shape == (25, 2)
    np.testing.assert_allclose(la[:, 0], np.arange(25.0))  # ahead, 1 m apart
    np.testing.assert_allclose(la[:, 1], -1.0)  # path is 1 m to the right
    la = p.lookahead([10.0, 0.0], yaw=np.pi / 2)  # facing +y: the path runs to the right
    np.testing.assert_allclose(la[:, 1], -np.arange(25.0), atol=1e-12)


@pytest.mark.parametrize(
    "points, message",
    [
        (np.zeros((2, 2)), "at least 3"),
        (np.zeros((5, 3)), "shape"),
        (np.array([[0, 0], [1, np.nan], [2, 0]]), "NaN"),
        (np.array([[0, 0], [1, 0], [1, 0], [2, 0]]), "repeated"),
    ],
)
def test_bad_points_raise(points, message):
    with pytest.raises(ValueError, match=message):
        Path(points)


def test_too_sharp_path_raises_when_feasibility_is_asked():
    t = np.linspace(0, 1, 20)
    pts = np.c_[3 * np.cos(t), 3 * np.sin(t)]  # R = 3 m < 4.28 m
    Path(pts)  # geometry alone is fine
    with pytest.raises(ValueError, match="minimum turning radius"):
        Path(pts, min_radius_m=VehicleParams().min_turn_radius_m)


def test_random_path_properties():
    cfg = PathConfig()
    params = VehicleParams()
    for seed in range(20):
        p = random_path(np.random.default_rng(seed), min_turn_radius_m=params.min_turn_radius_m)
        assert p.length_m >= cfg.length_m - 2 * cfg.spacing_m  # 20 s at v_max + look-ahead
        assert np.max(np.abs(p.curvature)) <= 1 / cfg.min_radius_m * 1.001
        # Heading continuous: the turn per 1 m point is bounded by kappa_max * spacing.
        assert np.max(np.abs(np.diff(p.heading))) <= 1.01 / cfg.min_radius_m
        # Curvature continuous: clothoid transitions, |dk/ds| <= rate (+ estimator noise).
        assert np.max(np.abs(np.diff(p.curvature))) <= cfg.curvature_rate_per_m2 * 1.05
        np.testing.assert_allclose(np.diff(p.s), 1.0, atol=1e-3)


def test_random_path_is_reproducible_and_varied():
    a = random_path(np.random.default_rng(3)).points
    b = random_path(np.random.default_rng(3)).points
    c = random_path(np.random.default_rng(4)).points
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_random_path_refuses_sharper_than_the_vehicle():
    with pytest.raises(ValueError, match="minimum turning radius"):
        random_path(
            np.random.default_rng(0), config=PathConfig(min_radius_m=3.0), min_turn_radius_m=4.28
        )


# ---------------------------------------------------------------------------
# random_path over its whole configuration space
# ---------------------------------------------------------------------------

MIN_TURN = VehicleParams().min_turn_radius_m


def check_random_path(cfg: PathConfig, seed: int) -> None:
    """The generator's promises, checked without `assert` in the library (python -O)."""
    p = random_path(np.random.default_rng(seed), config=cfg, min_turn_radius_m=MIN_TURN)
    k_max = float(np.max(np.abs(p.curvature)))
    assert k_max * cfg.min_radius_m <= 1.0 + 1e-6, (k_max, 1 / cfg.min_radius_m)
    assert p.length_m >= cfg.length_m
    # Chords of `spacing` metres of arc: shorter on curves, by at most (h kappa)^2 / 24.
    seg = np.diff(p.s)
    assert np.all(seg >= 0.98 * cfg.spacing_m) and np.all(seg <= cfg.spacing_m * (1 + 1e-9))


def test_random_path_at_spacing_017_seed_130_is_not_sharper_than_asked():
    check_random_path(PathConfig(spacing_m=0.17), 130)


@given(
    length=st.floats(1.0, 400.0),
    spacing=st.floats(0.01, 10.0),
    seg_min=st.floats(0.1, 60.0),
    seg_extra=st.floats(0.0, 100.0),
    min_radius=st.floats(MIN_TURN, 200.0),
    radius_extra=st.floats(0.0, 1000.0),
    straight=st.floats(0.0, 1.0),
    rate=st.floats(1e-4, 1.0),
    seed=st.integers(0, 2**32 - 1),
)
@settings(max_examples=150, deadline=None)
def test_random_path_keeps_its_promises_or_refuses_the_config_with_a_value_error(
    length, spacing, seg_min, seg_extra, min_radius, radius_extra, straight, rate, seed
):
    try:
        cfg = PathConfig(
            length_m=length,
            spacing_m=spacing,
            segment_min_m=seg_min,
            segment_max_m=seg_min + seg_extra,
            min_radius_m=min_radius,
            max_radius_m=min_radius + radius_extra,
            straight_prob=straight,
            curvature_rate_per_m2=rate,
        )
    except ValueError:
        return  # refused up front, with a message: allowed
    check_random_path(cfg, seed)


def rate_limited_loop(targets, step):
    """The recursion of `rate_limited`, element by element (its definition)."""
    kappa = [float(targets[0])]
    for target in targets[1:].tolist():
        kappa.append(kappa[-1] + min(max(target - kappa[-1], -step), step))
    return np.array(kappa)


@settings(max_examples=300, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.sampled_from([0.0, 1 / 3, -1 / 7, 0.05, -0.2, 1e-3, 0.11111]),
            st.integers(1, 60),
        ),
        min_size=1,
        max_size=8,
    ),
    st.sampled_from([1e-4, 2.5e-3, 0.01, 0.05, 0.5]),
)
def test_rate_limited_is_bitwise_the_element_by_element_recursion(runs, step):
    """Run by run (a running sum on ramps, then a fixed point) is the same arithmetic as
    kappa_i = kappa_{i-1} + clip(T_i - kappa_{i-1}, -step, step): equal to the last bit,
    for ramps that end inside a run, run past its end, or go up and down."""
    targets = np.concatenate([np.full(n, value) for value, n in runs])
    assert rate_limited(targets, step).tobytes() == rate_limited_loop(targets, step).tobytes()


def test_random_paths_curvature_ramps_are_bitwise_the_recursion():
    """On the random paths' own targets (the default PathConfig, 300 m)."""
    import revo_lite.sim.random_paths as paths

    seen = []
    real = paths.rate_limited

    def recording(targets, step):
        seen.append((targets, step))
        return real(targets, step)

    try:
        paths.rate_limited = recording
        for seed in range(20):
            random_path(np.random.default_rng(seed), 300.0)
    finally:
        paths.rate_limited = real
    assert len(seen) == 20
    for targets, step in seen:
        assert real(targets, step).tobytes() == rate_limited_loop(targets, step).tobytes()


# ---------------------------------------------------------------------------
# Feasibility by turning angle: cusps and corners (reliability issue, item A)
# ---------------------------------------------------------------------------

FIXTURES = __import__("pathlib").Path(__file__).parent / "data"
D_MAX = VehicleParams().d_max_m


def check(points) -> Path:
    return Path(points).check_min_radius(MIN_TURN, D_MAX)


def circle(radius: float, spacing: float) -> np.ndarray:
    """Points `spacing` apart (chords) on a full circle of `radius`."""
    step = 2.0 * np.arcsin(spacing / (2.0 * radius))
    t = np.arange(int(2.0 * np.pi / step) + 1) * step
    return np.c_[radius * np.sin(t), radius * (1.0 - np.cos(t))]


@pytest.mark.parametrize("back_to", [[0.0, 0.0], [5.0, 0.0], [-20.0, 0.0]])
def test_a_reversal_is_refused_naming_the_point_the_angle_and_the_radii(back_to):
    # Menger curvature: 0/0 = NaN for [0, 0] (NaN fails no comparison, so it passed), and 0
    # ("straight") for the unequal legs, whose three points are collinear.
    with pytest.raises(
        ValueError, match=r"point 1: it turns by 180\.0 deg.*at most 1\.00 m.*4\.28"
    ):
        check([[0.0, 0.0], [10.0, 0.0], back_to])


def test_a_179_9_degree_hairpin_is_refused():
    # Menger's radius of these three points is 5 m > 4.28 m: it passed.
    t = np.radians(179.9)
    with pytest.raises(ValueError, match=r"point 1: it turns by 179\.9 deg"):
        check([[0.0, 0.0], [10.0, 0.0], [10.0 + 10.0 * np.cos(t), 10.0 * np.sin(t)]])


@pytest.mark.parametrize("n_corners", [4, 5])
def test_a_50_m_square_given_by_its_corners_is_refused(n_corners):
    # Menger's radius at each corner is 35.4 m: it passed. Rounding a 90-degree corner at
    # 4.28 m leaves the path by 4.28 (1 - cos 45 deg) = 1.25 m, more than half of d_max.
    square = np.array([[0, 0], [50, 0], [50, 50], [0, 50], [0, 0]], float)[:n_corners]
    with pytest.raises(ValueError, match=r"point 1: it turns by 90\.0 deg.*at most 3\.41 m"):
        check(square)


def test_the_feasibility_error_names_the_first_bad_point():
    pts = np.c_[np.arange(10.0), np.zeros(10)]
    pts = np.vstack([pts, [[8.0, 0.0]]])  # reverses at point 9
    with pytest.raises(ValueError, match="point 9"):
        check(pts)


@pytest.mark.parametrize("spacing", [0.25, 1.0, 2.0, 2.81, 4.0, 5.0])
def test_circles_down_to_the_minimum_radius_are_accepted_at_fine_and_coarse_spacing(spacing):
    check(circle(MIN_TURN, spacing))
    check(circle(2.0 * MIN_TURN, spacing))


@pytest.mark.parametrize("spacing", [0.25, 1.0, 2.81])
def test_a_circle_one_percent_sharper_than_the_minimum_radius_is_refused(spacing):
    with pytest.raises(ValueError, match="sharper than the minimum turning radius"):
        check(circle(0.99 * MIN_TURN, spacing))


def test_the_shipped_fixture_path_is_accepted():
    check(np.load(FIXTURES / "slide_at_3mps_path.npy"))  # 2.81 m spacing, radius >= 4.68 m


def test_1000_evaluation_paths_pass_the_feasibility_check():
    from revo_lite import evaluation_paths

    for path in evaluation_paths(1000, seed=0):
        path.check_min_radius(MIN_TURN, D_MAX)


# --- coordinates in a physical range, and no warnings on the way to an error ---------------

# Any float: tiny, metre-sized and astronomically large coordinates, mixed.
COORDINATE = st.one_of(
    st.floats(-1e3, 1e3),
    st.floats(allow_nan=False, allow_infinity=False),
    st.sampled_from([1e9, -1e9, 1e48, 1e154, 1.5e154, -1e302, 1e308]),
)


@given(points=st.lists(st.tuples(COORDINATE, COORDINATE), min_size=3, max_size=12))
@settings(max_examples=400, deadline=None)
def test_any_points_give_a_finite_path_or_one_value_error_and_never_a_warning(points):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a numpy overflow or 0/0 warning fails the test
        try:
            path = Path(np.array(points))
        except ValueError as exc:
            assert "\n" not in str(exc)
            return
        for values in (path.s, path.heading, path.curvature):
            assert np.all(np.isfinite(values))
        assert np.abs(path.points).max() <= MAX_COORDINATE_M
        try:
            path.check_min_radius(MIN_TURN, D_MAX)
        except ValueError as exc:
            assert "\n" not in str(exc)


@pytest.mark.parametrize("scale", [1e11, 1e48, 1e154, 1e302])
def test_coordinates_beyond_the_physical_range_are_refused_naming_the_range(scale):
    t = np.linspace(0.0, 1.0, 50)
    for points in (np.c_[t, t**2] * scale, np.c_[t * 100.0, np.zeros_like(t)] + scale):
        with pytest.raises(ValueError, match=r"path coordinates must lie within \+-1e\+10 m"):
            Path(points)


def test_a_path_beyond_the_range_is_refused_at_reset_not_later_by_vod():
    from revo_lite import make_env

    t = np.linspace(0.0, 600.0, 601)
    with pytest.raises(ValueError, match="path coordinates must lie within"):
        make_env("vod").reset(options={"path": np.c_[t, np.zeros_like(t)] * 1e48})


@pytest.mark.parametrize("back_to", [[0.0, 0.0], [5.0, 0.0]])
def test_a_reversal_is_refused_without_a_warning_first(back_to):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError, match=r"turns by 180\.0 deg"):
            check([[0.0, 0.0], [10.0, 0.0], back_to])
