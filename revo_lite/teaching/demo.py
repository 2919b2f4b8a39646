"""The quick demo (`make demo`, `revo-lite demo`): VOD, a short REVO+A run, a trained one.

1. One random path driven by the VOD controller: ``vod_profile.png`` (the
   paper's Fig. 2 on the first 250 m: velocity limit curve and time-optimal
   profile, binding constraints marked) and ``vod_drive.png`` (trajectory,
   speed and tau, roll angle, wheel loads of the 20 s drive). The paper's points B-E are
   marked on ``vod_profile.png``; every figure uses the course's colour-blind-safe palette
   (`revo_lite.core.palette`).
2. A short REVO+A training (the ``gamma95_avg_n3`` learner on the quick preset's
   schedule, well under a minute), evaluated against VOD on fixed paths:
   ``fig5_velocity.png`` (average velocity / VOD's vs updates) and ``fig4_example.png``
   (VOD's and REVO+A's velocity profiles on one evaluation path). It shows where learning
   *starts*: an agent that outputs 0 drives exactly like VOD (ratio 1), and with prior
   knowledge in the action it stays there, safe, while it learns; 2,000 updates are far
   too few to get above it (the full run needs about 20,000 for 1.02x). (The evaluated
   actor is this learner's average over about 5,000 updates, so after 2,000 it is still
   about two-thirds the initial one: part of the calm is the average's lag.) With the quick
   preset's own learner (no n-step returns, no averaged actor) the same 2,000 updates
   swing down to 0.3x with 60 % failures at 1,500 updates.
3. The REVO+A policy shipped with the package (`revo_lite.experiments.shipped`: 265,000
   updates of the ``gamma95_avg_n3_roll`` protocol) against VOD on 50 fresh random paths, the
   speed ratio and failure rates printed, then the shipped REVO+A over the identified VOD
   (``pretrained("revo+a", prior="identified")``) on the same paths, its speed still divided
   by the paper VOD's; and ``fig4_shipped.png``: VOD's and the trained REVO+A's velocity
   along the first of those paths (the paper's Fig. 4).

Every drive goes through the package's one closed loop, `revo_lite.env.closed_loop.evaluate`.
Part 1 needs no torch: the learner's modules are imported in parts 2 and 3, where they are used.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path as FsPath

import numpy as np

from revo_lite.env import EnvConfig, evaluate, evaluation_paths
from revo_lite.figures.plots import example_profile_figure, save
from revo_lite.figures.vod_plots import drive_figure, velocity_profile_figure
from revo_lite.sim.params import VehicleParams
from revo_lite.sim.paths import Path
from revo_lite.sim.random_paths import random_path
from revo_lite.vod import VODConfig, optimal_velocity_profile, velocity_limit_curve

# Part 3's paths: none of the protocol's sets (evaluation 10,000, final 20,000) nor the
# shipped policies' check sets (555,000 and 777,000), so the trained policy never saw them.
FRESH_PATHS_SEED = 31_000

# The demo's folder is marked by demo.json (its options).
DEMO_MARKER = "demo.json"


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
    cfg = EnvConfig(params=params, roll_engine=roll_engine)
    res = evaluate(None, "vod", [path], cfg, record=True)
    steps = res["steps"][0]  # the states before each executed step, and the tau chosen there
    trace = {name: res[f"{name}_trace"][0, :steps] for name in ("x", "y", "speed", "roll")}
    trace.update(t=cfg.control_dt_s * np.arange(steps), tau=res["tau_trace"][0, :steps])
    trace["loads"] = res["loads_trace"][0, :steps]
    status = res["failure"][0] or "no failure"
    title = f"VOD on a random path (seed {seed}): {res['avg_speed'][0]:.1f} m/s average, {status}"
    save(drive_figure(path, trace, params, title=title), out / "vod_drive.png")
    return [out / "vod_profile.png", out / "vod_drive.png"]


def revo_a_demo(out: FsPath, updates: int = 2000, progress: bool = True) -> list[FsPath]:
    """A short REVO+A training against VOD, with the Fig. 4 and Fig. 5 style figures."""
    from revo_lite import experiments
    from revo_lite.experiments.runner import train_single
    from revo_lite.figures.plots import learning_curve_figure

    cfg = replace(
        experiments.ExperimentConfig.smoke(),
        methods=("revo+a",),
        seeds=(0,),
        updates=updates,
        eval_every=updates // 4,
        eval_paths=10,
        # the learner of the shipped run: it stays at VOD while it is young (see above)
        ddpg=experiments.ExperimentConfig.gamma95_avg_n3().ddpg,
    )
    run = out / "revo_a"
    rows = train_single(run, "revo+a", 0, cfg, resume=True, progress=progress)
    updates_axis = np.array([r["updates"] for r in rows])
    curve = {"revo+a": (updates_axis, np.array([[r["norm_speed"] for r in rows]]))}
    fig5 = learning_curve_figure(curve, "norm_speed", "average velocity / VOD's", 1.0)
    speeds = np.nan_to_num(curve["revo+a"][1], nan=0.0)
    # a fixed scale around VOD, so that a drift of a few tenths of a per cent looks like one
    fig5.axes[0].set_ylim(min(0.8, speeds.min() - 0.02), max(1.1, speeds.max() + 0.02))
    save(fig5, out / "fig5_velocity.png")
    last = (0, rows[-1]["updates"])
    save(
        example_profile_figure(experiments.example_profiles(run, cfg, last)),
        out / "fig4_example.png",
    )
    return [out / "fig5_velocity.png", out / "fig4_example.png"]


def shipped_demo(out: FsPath, n_paths: int = 50) -> list[FsPath]:
    """The shipped REVO+A policy against VOD on `n_paths` fresh random paths."""
    from revo_lite.experiments.further import example_profile_data
    from revo_lite.experiments.protocol import summarise
    from revo_lite.experiments.shipped import pretrained

    policy = pretrained("revo+a")
    cfg = policy.env_config  # the environment it was trained on (authority k, roll state)
    paths = evaluation_paths(n_paths, FRESH_PATHS_SEED, cfg)
    vod = summarise(evaluate(None, "vod", paths, cfg))
    revo_a = summarise(evaluate(policy, "revo+a", paths, cfg), vod["avg_speed"])
    print(f"\nThe shipped REVO+A policy against VOD on {n_paths} fresh random paths:")
    print(f"  VOD    {vod['avg_speed']:5.2f} m/s, failures {vod['failure_rate']:.0%}")
    print(
        f"  REVO+A {revo_a['avg_speed']:5.2f} m/s = {revo_a['norm_speed']:.3f} x VOD, "
        f"failures {revo_a['failure_rate']:.0%}"
    )
    # The same learner over a better prior, the identified VOD, on the same paths: a better
    # model gains more than the learning over the paper's VOD (lesson 04, section 8).
    stack = pretrained("revo+a", prior="identified")
    over = summarise(evaluate(stack, "revo+a", paths, stack.env_config), vod["avg_speed"])
    print(
        f"  REVO+A over the identified VOD {over['avg_speed']:5.2f} m/s = "
        f"{over['norm_speed']:.3f} x VOD, failures {over['failure_rate']:.0%}"
    )
    print("  (average speed over the successful episodes; 1000 paths: docs/results.md)")
    data = example_profile_data(paths[0], cfg, policy)
    fig = example_profile_figure(
        data,
        path_title=f"(a) the first of the {n_paths} fresh paths",
        profile_title="(b) VOD and the shipped, trained REVO+A over the 20 s episode",
    )
    save(fig, out / "fig4_shipped.png")
    return [out / "fig4_shipped.png"]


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
    return files + shipped_demo(out)
