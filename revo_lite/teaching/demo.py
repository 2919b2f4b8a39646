"""The quick demo (`make demo`, `revo-lite demo`): VOD, then a short REVO+A run.

1. One random path driven by the VOD controller: ``vod_profile.png`` (the
   paper's Fig. 2 on the first 250 m: velocity limit curve and time-optimal
   profile, binding constraints marked) and ``vod_drive.png`` (trajectory,
   speed and tau, roll angle, wheel loads of the 20 s drive).
2. A short REVO+A training (quick preset, about a minute on a laptop CPU),
   evaluated against VOD on fixed paths: ``fig5_velocity.png`` (average
   velocity / VOD's vs updates) and ``fig4_example.png`` (VOD's and REVO+A's
   velocity profiles on one evaluation path).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path as FsPath

import numpy as np

from revo_lite.experiments.plots import drive_figure, save, velocity_profile_figure
from revo_lite.sim.drive import DrivingSim
from revo_lite.sim.params import VehicleParams
from revo_lite.sim.paths import Path, random_path
from revo_lite.vod import (
    VODConfig,
    VODController,
    optimal_velocity_profile,
    velocity_limit_curve,
)


def drive(sim: DrivingSim, policy, steps: int = 100) -> dict[str, np.ndarray]:
    """Run `policy(speed, lookahead) -> tau` on vehicle 0 for `steps` control steps."""
    v = sim.vehicle
    trace = {k: [] for k in ("t", "x", "y", "speed", "roll", "loads", "tau")}
    for k in range(steps):
        tau = float(np.atleast_1d(policy(v.vx, sim.lookahead()))[0])
        for key, value in (
            ("t", 0.2 * k),
            ("x", v.x[0]),
            ("y", v.y[0]),
            ("speed", v.vx[0]),
            ("roll", v.roll[0]),
            ("loads", v.loads[0].copy()),
            ("tau", tau),
        ):
            trace[key].append(value)
        sim.step(tau)
        if sim.failure[0]:
            break
    return {k: np.asarray(val) for k, val in trace.items()}


def vod_demo(out: FsPath, seed: int = 0, roll_engine: str = "analytic") -> list[FsPath]:
    params = VehicleParams()
    path = random_path(np.random.default_rng(seed), min_turn_radius_m=params.min_turn_radius_m)

    # Fig. 2: the full-path optimal profile on the first 250 m (from rest, stop at the end).
    head = Path(path.points[:251])
    margin = VODConfig().lateral_margin  # the limit curve VOD itself plans with
    v_lim, binding = velocity_limit_curve(
        head.curvature, params, lateral_margin=margin, return_binding=True
    )
    profile = optimal_velocity_profile(v_lim, np.diff(head.s), 0.0)
    title = f"(a) random path, seed {seed}, first 250 m (limits with VOD's {margin:.0%} margin)"
    save(
        velocity_profile_figure(head, v_lim, profile, binding, title=title), out / "vod_profile.png"
    )

    # The VOD controller driving the path for 20 s, as in the paper.
    sim = DrivingSim([path], params, roll_engine=roll_engine)
    sim.reset(speed=0.0)
    trace = drive(sim, VODController(params))
    status = sim.failure[0] or "no failure"
    avg = sim.distance[0] / (0.2 * len(trace["t"]))
    title = f"VOD on a random path (seed {seed}): {avg:.1f} m/s average, {status}"
    save(drive_figure(path, trace, params, title=title), out / "vod_drive.png")
    return [out / "vod_profile.png", out / "vod_drive.png"]


def revo_a_demo(out: FsPath, updates: int = 2000, progress: bool = True) -> list[FsPath]:
    """A short REVO+A training against VOD, with the Fig. 4 and Fig. 5 style figures."""
    from revo_lite import experiments
    from revo_lite.experiments.plots import example_profile_figure, learning_curve_figure
    from revo_lite.experiments.runner import train_single

    cfg = replace(
        experiments.ExperimentConfig.quick(),
        methods=("revo+a",),
        seeds=(0,),
        updates=updates,
        eval_every=updates // 4,
        eval_paths=10,
    )
    run = out / "revo_a"
    rows = train_single(run, "revo+a", 0, cfg, resume=True, progress=progress)
    updates_axis = np.array([r["updates"] for r in rows])
    curve = {"revo+a": (updates_axis, np.array([[r["norm_speed"] for r in rows]]))}
    save(
        learning_curve_figure(curve, "norm_speed", "average velocity / VOD's", 1.0),
        out / "fig5_velocity.png",
    )
    last = (0, rows[-1]["updates"])
    save(
        example_profile_figure(experiments.example_profiles(run, cfg, last)),
        out / "fig4_example.png",
    )
    return [out / "fig5_velocity.png", out / "fig4_example.png"]


def run_demo(
    out_dir: str = "runs/demo",
    seed: int = 0,
    roll_engine: str = "analytic",
    updates: int = 2000,
    progress: bool = True,
) -> list[FsPath]:
    out = FsPath(out_dir)
    files = vod_demo(out, seed, roll_engine)
    if updates > 0:
        files += revo_a_demo(out, updates, progress)
    return files
