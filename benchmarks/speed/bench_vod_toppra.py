"""VOD's profile vs TOPP-RA (toppra), the standard time-optimal path parametrisation library.

    python -m benchmarks.speed.bench_vod_toppra [--problems 50] [--repeats 5]

Both solve the *same* problem, so only the solvers differ: a 1-D path q(s) = s
(path velocity ds/dt = v, so TOPP-RA's state x = sdot^2 = v^2 and control
u = sddot = a_t) with one custom linear constraint per grid point i,

    x_i <= min(a_lat_max / |kappa_i|, v_max^2)      (v^2 |kappa| <= a_lat_max)
    -a_max <= u_i <= a_max                          (|a_t| <= a_max)

fed the same curvature samples kappa_i (Menger curvature of a random path,
1 m apart), from the same start speed to v_end = 0. TOPP-RA's grid dynamics
x_{i+1} = x_i + 2 ds u_i are exactly VOD's LP (`revo_lite.vod`), so the two
maximal profiles should agree to solver precision.

Horizons: the controller's 25-point look-ahead (many problems at random
places and start speeds) and one 1000-point path from rest to rest. Time per
solve is the median over repeats; for toppra it includes building the solver
instance, which a receding-horizon controller must do at every step because
its constraint changes. revo_lite is timed three ways: the readable
`optimal_velocity_profile` (with its input checks), the loop-free
`optimal_velocity_profile_batch` called on one problem at a time (B = 1), and
the same on all problems in one call, divided by their number - the way the
batched evaluation and `VODController` on B vehicles use it.

Agreement is reported as max |dv| over all points; the largest differences sit
where v is near 0 (the horizon end), where sqrt amplifies solver rounding in v^2.
"""

from __future__ import annotations

import argparse
import logging
import statistics
import time
from importlib.metadata import version

import numpy as np
import toppra
import toppra.algorithm
import toppra.constraint

from revo_lite.sim.params import VehicleParams
from revo_lite.sim.paths import curvature
from revo_lite.sim.random_paths import random_path
from revo_lite.vod import optimal_velocity_profile, optimal_velocity_profile_batch

PARAMS = VehicleParams()
A_MAX = PARAMS.max_accel_mps2  # |a_t| <= a_max  [m/s^2]
A_LAT = 0.7 * PARAMS.alpha_max_rad / PARAMS.roll_gradient_rad_per_mps2  # VOD's roll limit
V_MAX = PARAMS.v_max_mps


def limit_squared(kappa: np.ndarray) -> np.ndarray:
    """x_max_i = v_lim_i^2 = min(a_lat / |kappa_i|, v_max^2) [m^2/s^2]."""
    with np.errstate(divide="ignore"):
        return np.minimum(A_LAT / np.abs(kappa), V_MAX**2)


class CurvatureSpeedConstraint(toppra.constraint.LinearConstraint):
    """v^2 |kappa| <= a_lat and |a_t| <= a_max on q(s) = s, given kappa at the grid points."""

    def __init__(self, kappa: np.ndarray) -> None:
        super().__init__()
        self.kappa = kappa
        self.dof = 1

    def compute_constraint_params(self, path, gridpoints):
        n = len(gridpoints)
        assert n == len(self.kappa), "one curvature sample per grid point"
        xbound = np.column_stack([np.zeros(n), limit_squared(self.kappa)])
        ubound = np.tile([-A_MAX, A_MAX], (n, 1))
        return None, None, None, None, None, ubound, xbound


def solve_toppra(kappa: np.ndarray, s: np.ndarray, v_start: float) -> np.ndarray:
    """Speeds v_i at the grid points from TOPP-RA (seidel solver)."""
    path = toppra.SplineInterpolator(s, s[:, None])  # q(s) = s, so q' = 1, q'' = 0
    algo = toppra.algorithm.TOPPRA(
        [CurvatureSpeedConstraint(kappa)], path, gridpoints=s, solver_wrapper="seidel"
    )
    _, sd, _ = algo.compute_parameterization(v_start, 0.0)
    if sd is None:
        raise RuntimeError("toppra found the problem infeasible")
    return np.asarray(sd)


def solve_revo(kappa: np.ndarray, s: np.ndarray, v_start: float) -> np.ndarray:
    return optimal_velocity_profile(
        np.sqrt(limit_squared(kappa)), np.diff(s), v_start, 0.0, A_MAX, A_MAX
    )


def travel_time(v: np.ndarray, s: np.ndarray) -> float:
    """Time over the profile, t = sum 2 ds / (v_i + v_{i+1}) (constant accel per segment);
    the last segment ends at rest, which is finite as long as v_{N-2} > 0."""
    return float(np.sum(2 * np.diff(s) / (v[1:] + v[:-1])))


def median_time(fn, repeats: int) -> float:
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples)


def horizon_problems(n_problems: int, rng: np.random.Generator):
    """(kappa, s, v_start) of 25-point look-ahead windows at random places on random paths,
    start speeds feasible for the window (below the backward braking curve)."""
    out = []
    while len(out) < n_problems:
        path = random_path(rng)
        i = int(rng.integers(0, len(path) - 26))
        pts = path.points[i : i + 25]
        kappa = curvature(pts)
        s = path.s[i : i + 25] - path.s[i]
        v_start = float(rng.uniform(0.0, np.sqrt(limit_squared(kappa)[0])))
        _, feasible = optimal_velocity_profile(
            np.sqrt(limit_squared(kappa)), np.diff(s), v_start, return_feasible=True
        )
        if feasible:  # toppra rejects an uncontrollable start; compare where both solve
            out.append((kappa, s, v_start))
    return out


def compare(problems, repeats: int, label: str) -> None:
    dv, db, dt = 0.0, 0.0, 0.0
    for kappa, s, v0 in problems:
        a, b = solve_revo(kappa, s, v0), solve_toppra(kappa, s, v0)
        dv = max(dv, float(np.max(np.abs(a - b))))
        db = max(db, float(np.max(np.abs(a**2 - b**2))))
        dt = max(dt, abs(travel_time(a, s) - travel_time(b, s)) / travel_time(b, s))
    t_top = median_time(lambda: [solve_toppra(*p) for p in problems], repeats) / len(problems)
    t_rev = median_time(lambda: [solve_revo(*p) for p in problems], repeats) / len(problems)
    v_lim = np.stack([np.sqrt(limit_squared(k)) for k, _, _ in problems])
    ds = np.stack([np.diff(s) for _, s, _ in problems])
    v0 = np.array([p[2] for p in problems])

    def batch_one_by_one():
        for i in range(len(problems)):
            optimal_velocity_profile_batch(v_lim[i : i + 1], ds[i : i + 1], v0[i : i + 1], 0.0,
                                           A_MAX, A_MAX)  # fmt: skip

    t_one = median_time(batch_one_by_one, repeats) / len(problems)
    t_all = median_time(
        lambda: optimal_velocity_profile_batch(v_lim, ds, v0, 0.0, A_MAX, A_MAX), repeats
    ) / len(problems)
    print(f"\n{label}: {len(problems)} problem(s), {len(problems[0][1])} points each")
    print(f"  agreement: max |dv| = {dv:.2e} m/s (target <= 1e-3), max |d(v^2)| = {db:.2e} "
          f"m^2/s^2, max rel. travel-time diff = {dt:.2e}")  # fmt: skip
    print(f"  {'solver':34s} {'time/solve':>12s} {'speed-up':>9s}")
    print(f"  {'toppra (seidel, incl. setup)':34s} {t_top * 1e6:10.1f}us {1.0:9.1f}")
    print(
        f"  {'revo_lite optimal_velocity_profile':34s} {t_rev * 1e6:10.1f}us {t_top / t_rev:9.1f}"
    )
    print(f"  {'revo_lite batch variant, B = 1':34s} {t_one * 1e6:10.1f}us {t_top / t_one:9.1f}")
    if len(problems) > 1:
        label_all = f"revo_lite batch variant, B = {len(problems)}"
        print(f"  {label_all:34s} {t_all * 1e6:10.1f}us {t_top / t_all:9.1f}  (per problem)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problems", type=int, default=50)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    logging.getLogger("toppra").setLevel(logging.ERROR)
    print(f"toppra {version('toppra')}; a_max = {A_MAX:.3f} m/s^2, a_lat = {A_LAT:.3f} m/s^2")
    rng = np.random.default_rng(0)
    compare(horizon_problems(args.problems, rng), args.repeats, "25-point horizon")
    path = random_path(rng, length=999.0)
    pts, s = path.points[:1000], path.s[:1000]
    compare([(curvature(pts), s, 0.0)], args.repeats, "1000-point path")


if __name__ == "__main__":
    main()
