"""Step 3 of the protocol, the further experiments (paper, "Experimental Results").

(a) VOD scaled by 1.00-1.25 (Fig. 7), (b) the best checkpoints on new episodes against
VOD with Welch's t-test, (c) training on a single fixed path (Fig. 8), (d) an example
path with VOD's and REVO+A's profiles and the limit curve (Fig. 4). Each is a function
of the `ExperimentConfig` (and of the run directory for trained policies).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path as FsPath

import gymnasium as gym
import numpy as np

from revo_lite.core.files import load_torch
from revo_lite.ddpg import DDPG, make_agent, train
from revo_lite.env import evaluate, evaluation_paths, make_env
from revo_lite.experiments.config import ExperimentConfig
from revo_lite.experiments.protocol import policy_fn, summarise, warmup_policy
from revo_lite.experiments.rundir import run_dir
from revo_lite.sim import Path
from revo_lite.vod import velocity_limit_curve


def load_policy(run_dir: FsPath, method: str, updates: int, cfg: ExperimentConfig) -> DDPG:
    """A DDPG agent with the networks saved at `updates` (for evaluation only)."""
    env = make_env(method, cfg.env)
    agent = make_agent(replace(cfg.ddpg, buffer_size=cfg.ddpg.batch_size), env, seed=0)

    def use(weights: dict) -> DDPG:
        agent.policy_actor.load_state_dict(weights["actor"])
        agent.critic.load_state_dict(weights["critic"])
        return agent

    return load_torch(FsPath(run_dir) / "policies" / f"policy_{updates:06d}.pt", use)


def vod_factor_experiment(cfg: ExperimentConfig) -> list[dict]:
    """(a) Fig. 7: the baseline VOD with its velocity scaled by each factor, on the same paths."""
    paths = evaluation_paths(cfg.vod_factor_paths, cfg.eval_seed + 1, cfg.env)
    rows = []
    base = cfg.baseline_env()
    for f in cfg.vod_factors:
        env_cfg = replace(base, vod=replace(base.vod, speed_factor=f))
        rows.append({"factor": f, **summarise(evaluate(None, "vod", paths, env_cfg))})
    return rows


def final_evaluation(out: FsPath, cfg: ExperimentConfig, best: dict) -> dict:
    """(b) Best checkpoints on `final_episodes` new paths vs VOD, with Welch's t-test."""
    from scipy.stats import ttest_ind

    # Load every policy first: a damaged file fails before minutes of evaluation.
    agents = {
        method: load_policy(run_dir(out, method, seed), method, updates, cfg)
        for method, (seed, updates) in best.items()
    }
    paths = evaluation_paths(cfg.final_episodes, cfg.final_seed, cfg.env)
    vod = evaluate(None, "vod", paths, cfg.baseline_env())
    vod_ok = vod["avg_speed"][vod["success"]]
    result = {"episodes": cfg.final_episodes, "vod": summarise(vod)}
    for method, (seed, updates) in best.items():
        agent = agents[method]
        res = evaluate(policy_fn(agent), method, paths, cfg.env)
        ok = res["avg_speed"][res["success"]]
        test = ttest_ind(ok, vod_ok, equal_var=False) if len(ok) > 1 else None
        result[method] = {
            "seed": seed,
            "updates": updates,
            **summarise(res, float(np.mean(vod_ok))),
            "t_statistic": float(test.statistic) if test else float("nan"),
            "p_value": float(test.pvalue) if test else float("nan"),
        }
    return result


class FixedPath(gym.Wrapper):
    """Every reset drives the same path (the paper's single-path experiment), and the
    speed profile of every episode is recorded (distance [m], speed [m/s])."""

    def __init__(self, env: gym.Env, path: Path) -> None:
        super().__init__(env)
        self.fixed_path = path
        self.episodes: list[tuple[list[float], list[float]]] = []

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options={"path": self.fixed_path})
        self.episodes.append(([info["distance"]], [info["speed"]]))
        return obs, info

    def step(self, action):
        obs, r, term, trunc, info = self.env.step(action)
        self.episodes[-1][0].append(info["distance"])
        self.episodes[-1][1].append(info["speed"])
        return obs, r, term, trunc, info


class _EnoughEpisodes(Exception):
    """Raised by the single-path callback to end training once the last snapshot is driven."""


def single_path_experiment(cfg: ExperimentConfig, method: str, seed: int = 0) -> dict:
    """(c) Train on one fixed path; return the profiles of the chosen training episodes
    (exploration on, as the paper's Fig. 8 shows the learning process)."""
    path = evaluation_paths(1, cfg.single_path_seed, cfg.env)[0]
    env = FixedPath(make_env(method, cfg.env), path)
    wanted = max(cfg.single_path_episodes)
    agent = make_agent(cfg.ddpg, env, seed=seed)

    def stop_when_done(agent: DDPG, n_updates: int) -> None:
        if len(env.episodes) > wanted:  # episode `wanted` is complete once the next began
            raise _EnoughEpisodes

    # An upper bound: every episode lasts at most episode_steps steps.
    budget = (wanted + 1) * cfg.env.episode_steps * cfg.ddpg.updates_per_step
    try:
        train(
            env, agent, budget, callback=stop_when_done, eval_every=cfg.ddpg.updates_per_step,
            warmup_policy=warmup_policy(method),
        )  # fmt: skip
    except _EnoughEpisodes:
        pass
    return {
        str(k): {"distance": env.episodes[k - 1][0], "speed": env.episodes[k - 1][1]}
        for k in cfg.single_path_episodes
        if k <= len(env.episodes)
    }


def single_path_vod(cfg: ExperimentConfig) -> dict:
    """The baseline VOD's profile on the single fixed path (the reference line of Fig. 8)."""
    path = evaluation_paths(1, cfg.single_path_seed, cfg.env)[0]
    res = evaluate(None, "vod", [path], cfg.baseline_env(), record=True)
    return {"distance": res["s_trace"][0].tolist(), "speed": res["speed_trace"][0].tolist()}


def example_profile_data(path: Path, env_config, revo_a_policy=None, baseline_env=None) -> dict:
    """Fig. 4's data on one path: the limit curves, VOD's profile and, given a REVO+A
    policy (obs -> agent actions), REVO+A's (in `env_config`). VOD is the baseline's:
    `baseline_env` (`ExperimentConfig.baseline_env`), by default `env_config`."""
    base = env_config if baseline_env is None else baseline_env
    vod = evaluate(None, "vod", [path], base, record=True)
    data = {
        "path": path.points.tolist(),
        "s": path.s.tolist(),
        "v_limit": velocity_limit_curve(path.curvature, env_config.params).tolist(),
        "v_limit_vod": velocity_limit_curve(
            path.curvature,
            base.params,
            lateral_margin=base.vod.lateral_margin,
            lateral_limit_mps2=base.vod.lateral_limit_mps2,
        ).tolist(),
        "vod": {"s": vod["s_trace"][0].tolist(), "speed": vod["speed_trace"][0].tolist()},
    }
    if revo_a_policy is not None:
        res = evaluate(revo_a_policy, "revo+a", [path], env_config, record=True)
        data["revo+a"] = {"s": res["s_trace"][0].tolist(), "speed": res["speed_trace"][0].tolist()}
    return data


def example_profiles(out: FsPath, cfg: ExperimentConfig, best_revo_a) -> dict:
    """(d) Fig. 4: the first evaluation path, VOD's and the best REVO+A checkpoint's
    profiles (`best_revo_a` = (seed, updates), or None for VOD alone), limit curve."""
    path = evaluation_paths(1, cfg.eval_seed, cfg.env)[0]
    policy = None
    if best_revo_a is not None:
        seed, updates = best_revo_a
        policy = policy_fn(load_policy(run_dir(out, "revo+a", seed), "revo+a", updates, cfg))
    return example_profile_data(path, cfg.env, policy, cfg.baseline_env())
