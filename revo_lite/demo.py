"""The quick demo: one random path driven by the VOD controller.

Runs in seconds on a laptop CPU and writes two figures to the output folder:
``vod_profile.png`` (the paper's Fig. 2 on the first 250 m of the path: velocity
limit curve and time-optimal profile with the binding constraints) and
``vod_drive.png`` (trajectory, speed and tau, roll angle, wheel loads of the
20 s drive).
"""

from __future__ import annotations

from pathlib import Path as FsPath

import numpy as np

from revo_lite.drive import DrivingSim
from revo_lite.params import VehicleParams
from revo_lite.paths import Path, random_path
from revo_lite.plots import drive_figure, save, velocity_profile_figure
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


def run_demo(out_dir: str = "runs/demo", seed: int = 0, roll_engine: str = "analytic") -> FsPath:
    params = VehicleParams()
    path = random_path(np.random.default_rng(seed), min_turn_radius_m=params.min_turn_radius_m)
    out = FsPath(out_dir)

    # Fig. 2: the full-path optimal profile on the first 250 m (from rest, stop at the end).
    head = Path(path.points[:251])
    margin = VODConfig().lateral_margin  # the limit curve VOD itself plans with
    v_lim, binding = velocity_limit_curve(
        head.curvature, params, lateral_margin=margin, return_binding=True
    )
    profile = optimal_velocity_profile(v_lim, np.diff(head.s), 0.0)
    save(
        velocity_profile_figure(
            head,
            v_lim,
            profile,
            binding,
            title=f"(a) random path, seed {seed}, first 250 m "
            f"(limits with VOD's {margin:.0%} lateral margin)",
        ),
        out / "vod_profile.png",
    )

    # The VOD controller driving the path for 20 s, as in the paper.
    sim = DrivingSim([path], params, roll_engine=roll_engine)
    sim.reset(speed=0.0)
    trace = drive(sim, VODController(params))
    status = sim.failure[0] or "no failure"
    avg = sim.distance[0] / (0.2 * len(trace["t"]))
    fig = drive_figure(
        path,
        trace,
        params,
        title=f"VOD on a random path (seed {seed}): {avg:.1f} m/s average, {status}",
    )
    save(fig, out / "vod_drive.png")
    return out
