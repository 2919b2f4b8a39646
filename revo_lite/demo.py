"""The quick demo: one random path, driven with a simple speed schedule.

Runs in a few seconds on a laptop CPU and writes a figure of the path, the
driven trajectory, speed, roll angle and wheel loads.
"""

from __future__ import annotations

from pathlib import Path as FsPath

import numpy as np

from revo_lite.drive import DrivingSim
from revo_lite.params import VehicleParams
from revo_lite.paths import random_path
from revo_lite.plots import drive_figure, save


def constant_speed_then_brake(
    t: float, speed: float, v_target: float = 7.0, brake_at_s: float = 14.0
) -> float:
    """Throttle holding `v_target` (proportional), then full braking from `brake_at_s`."""
    if t >= brake_at_s:
        return -1.0
    return float(np.clip(0.5 * (v_target - speed), -1.0, 1.0))


def run_demo(out_dir: str = "runs/demo", seed: int = 0, roll_engine: str = "analytic") -> FsPath:
    params = VehicleParams()
    path = random_path(np.random.default_rng(seed), min_turn_radius_m=params.min_turn_radius_m)
    sim = DrivingSim([path], params, roll_engine=roll_engine)
    sim.reset(speed=0.0)
    trace = {k: [] for k in ("t", "x", "y", "speed", "roll", "loads", "tau")}
    v = sim.vehicle
    for k in range(100):  # 100 control steps of 0.2 s = 20 s, as in the paper
        t = 0.2 * k
        tau = constant_speed_then_brake(t, float(v.vx[0]))
        for key, value in (
            ("t", t),
            ("x", v.x[0]),
            ("y", v.y[0]),
            ("speed", v.vx[0]),
            ("roll", v.roll[0]),
            ("loads", v.loads[0].copy()),
            ("tau", tau),
        ):
            trace[key].append(value)
        sim.step(tau)
    trace = {k: np.asarray(val) for k, val in trace.items()}
    status = sim.failure[0] or "no failure"
    fig = drive_figure(
        path,
        trace,
        params,
        title=f"random path (seed {seed}): 7 m/s, full brake at 14 s - {status}",
    )
    target = FsPath(out_dir) / "demo.png"
    save(fig, target)
    return target
