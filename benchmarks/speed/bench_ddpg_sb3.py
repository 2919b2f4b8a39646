"""revo_lite's DDPG training loop vs Stable-Baselines3's DDPG on Pendulum-v1, side by side.

    python -m benchmarks.speed.bench_ddpg_sb3 [--seeds 0 1 2] [--steps 20000]

Both run RL Zoo's DDPG configuration for Pendulum-v1 (hyperparams/ddpg.yml and
SB3's defaults): 400/300 ReLU nets with obs and action at the critic's input,
PyTorch default init, Adam lr 1e-3 (actor and critic), gamma 0.98, tau 0.005,
batch 256, buffer 200k, 10k random warm-up steps, Gaussian action noise std 0.1,
one gradient step per env step, 20k env steps (so 10k updates). revo_lite uses
`DDPGConfig.rl_zoo_pendulum()`, which states these values field by field.

Both use one torch thread on the CPU and are run alternately, seed by seed, in
this one process, so that machine noise hits both alike. Reported: training
wall time (median over seeds and the ratio of medians) and the mean return of
10 deterministic evaluation episodes (env seeds 10000-10009) after training.
Target: revo_lite's wall time <= 0.8x SB3's with returns in the same range
(RL Zoo reports -152 +- 94).

This is also revo_lite's DDPG learning anchor: the median over seeds of its
evaluation return must be >= -200 (a random policy scores about -1100 to -1300).
"""

from __future__ import annotations

import argparse
import statistics
import time
from importlib.metadata import version

import gymnasium as gym
import numpy as np
import torch

from revo_lite.ddpg import DDPGConfig, evaluate_returns, make_agent, train

EVAL_SEED = 10_000  # evaluation episodes use env seeds 10000..10009, unseen in training
ANCHOR = -200.0


def run_revo(seed: int, steps: int) -> tuple[float, float]:
    cfg = DDPGConfig.rl_zoo_pendulum()
    env = gym.make("Pendulum-v1")
    agent = make_agent(cfg, env, seed=seed)
    t0 = time.perf_counter()
    train(env, agent, total_updates=(steps - cfg.warmup_steps) * cfg.updates_per_step)
    wall = time.perf_counter() - t0
    returns = evaluate_returns(gym.make("Pendulum-v1"), agent, n_episodes=10, seed=EVAL_SEED)
    return wall, float(np.mean(returns))


def run_sb3(seed: int, steps: int) -> tuple[float, float]:
    from stable_baselines3 import DDPG as SB3DDPG
    from stable_baselines3.common.noise import NormalActionNoise

    # SB3's arguments read off the same DDPGConfig, so that the two cannot drift apart.
    cfg = DDPGConfig.rl_zoo_pendulum()
    assert (
        cfg.actor_lr == cfg.critic_lr and cfg.noise == "gaussian" and cfg.critic_action_layer == 1
    )
    assert cfg.critic_weight_decay == 0 and cfg.final_layer_init is None and not cfg.batch_norm
    env = gym.make("Pendulum-v1")
    n_act = env.action_space.shape[0]
    model = SB3DDPG(
        "MlpPolicy",
        env,
        learning_rate=cfg.actor_lr,  # one rate for actor and critic in SB3
        buffer_size=cfg.buffer_size,
        learning_starts=cfg.warmup_steps,
        batch_size=cfg.batch_size,
        tau=cfg.tau,
        gamma=cfg.gamma,
        train_freq=1,
        gradient_steps=cfg.updates_per_step,
        # SB3 adds action noise in its [-1, 1] scaled action space, as revo_lite does.
        action_noise=NormalActionNoise(np.zeros(n_act), cfg.noise_sigma * np.ones(n_act)),
        policy_kwargs={"net_arch": list(cfg.hidden_sizes)},
        seed=seed,
        device="cpu",
        verbose=0,
    )
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps)
    wall = time.perf_counter() - t0
    eval_env, returns = gym.make("Pendulum-v1"), []
    for i in range(10):
        obs, _ = eval_env.reset(seed=EVAL_SEED + i)
        done, ret = False, 0.0
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, r, term, trunc, _ = eval_env.step(action)
            ret += float(r)
            done = term or trunc
        returns.append(ret)
    return wall, float(np.mean(returns))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--steps", type=int, default=20_000, help="env steps incl. 10k warm-up")
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(f"torch {torch.__version__}, stable-baselines3 {version('stable-baselines3')}, "
          f"Pendulum-v1, {args.steps} env steps, 1 torch thread")  # fmt: skip
    print(f"{'seed':>4} {'revo_lite s':>12} {'SB3 s':>8} {'ratio':>6} "
          f"{'revo_lite return':>17} {'SB3 return':>11}")  # fmt: skip
    rows = []
    for seed in args.seeds:
        revo = run_revo(seed, args.steps)
        sb3 = run_sb3(seed, args.steps)
        rows.append((revo, sb3))
        print(f"{seed:>4} {revo[0]:>12.1f} {sb3[0]:>8.1f} {revo[0] / sb3[0]:>6.2f} "
              f"{revo[1]:>17.1f} {sb3[1]:>11.1f}")  # fmt: skip
    t_revo = statistics.median(r[0][0] for r in rows)
    t_sb3 = statistics.median(r[1][0] for r in rows)
    print(f"median wall time: revo_lite {t_revo:.1f} s, SB3 {t_sb3:.1f} s, "
          f"ratio {t_revo / t_sb3:.2f} (target <= 0.8)")  # fmt: skip
    median_revo = statistics.median(r[0][1] for r in rows)
    print(f"median return: revo_lite {median_revo:.1f}, "
          f"SB3 {statistics.median(r[1][1] for r in rows):.1f} (RL Zoo: -152 +- 94)")  # fmt: skip
    verdict = "PASS" if median_revo >= ANCHOR else "FAIL"
    print(f"learning anchor, revo_lite median >= {ANCHOR:.0f}: {verdict}")


if __name__ == "__main__":
    main()
