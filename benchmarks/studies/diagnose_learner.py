"""Diagnose a trained REVO+A checkpoint: where does it differ from VOD, and how good is its critic?

    python -m benchmarks.studies.diagnose_learner RUN_DIR UPDATES [--paths 200]

RUN_DIR is a training run directory (with config.json and policies/), e.g. one written by
benchmarks/studies/ablation_learners.py. On `--paths` held-out paths (seed 31,000, the
ablations' held-out set) the deterministic policy drives, and per look-ahead curvature
and speed bin the script prints:

* the agent's mean correction a and the executed tau next to VOD's tau_VOD;
* the critic's Q(s, mu(s)) - Q(s, 0): what the critic thinks the correction is worth
  over driving like VOD (a = 0 is VOD in REVO+A);
* the critic's error Q(s_t, a_t) - G_t against the return actually obtained,
  G_t = sum_k gamma^k r_{t+k} up to the episode's end, plus gamma^(T-t) Q(s_T, mu(s_T))
  where the time limit cut it (a failure ends it with no tail).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from revo_lite import experiments
from revo_lite.env.closed_loop import MethodBatch, evaluation_paths
from revo_lite.sim.paths import curvature as menger_curvature

CURVATURE_BINS = ((0.0, 0.004, "straight"), (0.004, 0.02, "gentle"), (0.02, 0.05, "medium"),
                  (0.05, 1.0, "sharp"))  # fmt: skip
SPEED_BINS = ((0, 10), (10, 14), (14, 17), (17, 31))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("updates", type=int)
    ap.add_argument("--paths", type=int, default=200)
    args = ap.parse_args()
    cfg = experiments.ExperimentConfig.from_dict(
        json.loads((args.run_dir / "config.json").read_text())
    )
    env, gamma = cfg.env, cfg.ddpg.gamma
    agent = experiments.load_policy(args.run_dir, "revo+a", args.updates, cfg)
    batch = MethodBatch("revo+a", evaluation_paths(args.paths, 31_000, env), env)

    obs = batch.reset()
    alive = np.ones(batch.sim.n, dtype=bool)
    rec = {k: [] for k in ("obs", "a", "tau_vod", "r", "alive", "failed")}
    for _ in range(env.episode_steps):
        a = agent.act(obs, explore=False)
        rec["obs"].append(obs), rec["a"].append(a[:, 0]), rec["tau_vod"].append(batch.tau_vod)
        obs, r, failed = batch.step(a)
        rec["r"].append(r), rec["alive"].append(alive.copy()), rec["failed"].append(failed)
        alive &= ~failed & ~batch.sim.reached_end
    o = np.stack(rec["obs"])  # (T, B, d)
    a, tau_vod = np.stack(rec["a"]), np.stack(rec["tau_vod"])
    r, live, failed = np.stack(rec["r"]), np.stack(rec["alive"]), np.stack(rec["failed"])
    T, B = r.shape

    with torch.no_grad():
        flat = torch.from_numpy(o.reshape(T * B, -1))
        q_agent = agent.critic(flat, torch.from_numpy(a.reshape(-1, 1))).numpy().reshape(T, B)
        q_zero = agent.critic(flat, torch.zeros(T * B, 1)).numpy().reshape(T, B)
        last = torch.from_numpy(obs)
        tail = agent.critic(last, agent.actor(last)).numpy()
    # Return-to-go, bootstrapped with the critic where the time limit cut the episode.
    g = np.where(live[-1] & ~failed[-1], tail, 0.0)
    returns = np.zeros((T, B))
    for t in range(T - 1, -1, -1):
        g = np.where(live[t], r[t] + gamma * np.where(failed[t], 0.0, g), 0.0)
        returns[t] = g

    speed = o[..., 0] * env.params.v_max_mps
    points = o[..., 1:].reshape(T, B, -1, 2) * env.horizon_length_m
    kappa = np.abs(menger_curvature(points)).max(axis=-1)
    tau = np.clip(tau_vod + env.revo_a_authority * a, -1, 1)
    print(f"{args.run_dir} at {args.updates} updates, {B} held-out paths")
    print("| look-ahead | speed [m/s] | samples | a | tau_VOD | tau | Q(mu) - Q(0) "
          "| critic error Q - G |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    for k_lo, k_hi, name in CURVATURE_BINS:
        for v_lo, v_hi in SPEED_BINS:
            m = live & (kappa >= k_lo) & (kappa < k_hi) & (speed >= v_lo) & (speed < v_hi)
            if m.sum() < 30:
                continue
            err = q_agent[m] - returns[m]
            print(
                f"| {name} | {v_lo}-{v_hi} | {m.sum()} | {a[m].mean():+.3f} "
                f"| {tau_vod[m].mean():+.3f} | {tau[m].mean():+.3f} "
                f"| {(q_agent[m] - q_zero[m]).mean():+.4f} "
                f"| {err.mean():+.3f} (rms {np.sqrt((err**2).mean()):.3f}) |"
            )
    print(f"\nmean Q over driven states {q_agent[live].mean():.3f}, return-to-go "
          f"{returns[live].mean():.3f}; failures {failed.any(axis=0).mean():.1%}")  # fmt: skip


if __name__ == "__main__":
    main()
