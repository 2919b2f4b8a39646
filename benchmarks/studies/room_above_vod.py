"""How much room above VOD is there for a policy that sees only the agent's observation?

The learners see the speed v and the 25-point look-ahead P_s (24 m), nothing else. The
reference policy here sees exactly that (it decodes the observation vector) and is VOD
with two of its assumptions replaced by what the random path generator guarantees:

1. **Beyond the look-ahead.** VOD plans to *stop* at the end of P_s, which caps it at
   17.7 m/s on a straight. But the generator's curvature changes at most at
   rate c = ``PathConfig.curvature_rate_per_m2`` (clothoid transitions) and never exceeds
   kappa_max = 1 / ``PathConfig.min_radius_m``. So the road beyond P_s is at worst
   kappa(s) = min(|kappa_end| + c s, kappa_max): the reference plans over P_s plus that
   worst-case extension (60 m), ending at the limit speed of kappa_max, which is safe
   forever after. This is a bet on the path distribution that a learner can learn from
   experience; no VOD on a real road could make it.
2. **A margin by curvature.** VOD's lateral margin is a flat 30 %. The closed loop needs
   less on sharp, slow curves and more on gentle, fast ones (pure pursuit's entry
   overshoot and the roll overshoot grow with speed): the margin here runs linearly in
   |kappa| from m_gentle at kappa <= 0.01 1/m to m_sharp at kappa_max.

The script grids (m_sharp, m_gentle) on a tuning set of paths, takes the fastest setting
with <= 1 % failures, and re-measures it on two fresh path sets. The result is the room
every learner is compared with in docs/results.md: "fraction of the room captured" =
(learner - 1) / (reference - 1), in speed normalised by VOD's on the same paths.

    python -m benchmarks.studies.room_above_vod            # about 6 minutes (374 s on 2 cores)
"""

from __future__ import annotations

import itertools
import time
from dataclasses import replace

import numpy as np

from revo_lite.env.closed_loop import evaluate, evaluation_paths
from revo_lite.env.environment import EnvConfig
from revo_lite.sim.paths import curvature as menger_curvature
from revo_lite.vod import VODController, velocity_limit_curve

TUNING_SEED, CHECK_SEEDS, N_PATHS = 40_000, (41_000, 42_000), 300
M_SHARP = (0.0, 0.05, 0.1, 0.15)
M_GENTLE = (0.4, 0.45, 0.5)
EXTENSION_POINTS = 60  # worst-case road appended to P_s, 1 m apart
GENTLE_KAPPA = 0.01  # 1/m: at and below it the margin is m_gentle
MAX_FAILURE = 0.01


class PathBoundVOD(VODController):
    """VOD over P_s plus the worst road the path generator can build beyond it."""

    def __init__(self, env: EnvConfig, m_sharp: float, m_gentle: float) -> None:
        super().__init__(env.params, env.vod)
        self.kappa_max = 1.0 / env.path.min_radius_m
        self.rate = env.path.curvature_rate_per_m2
        self.m_sharp, self.m_gentle = m_sharp, m_gentle
        v_end = float(self.v_limit(np.array([self.kappa_max]))[0])
        self.config = replace(self.config, v_end_mps=v_end, lateral_margin=0.0)

    def v_limit(self, kappa: np.ndarray) -> np.ndarray:
        """The paper's limit curve with the margin m(|kappa|) on the lateral limits."""
        k = np.abs(kappa)
        w = np.clip((k - GENTLE_KAPPA) / (self.kappa_max - GENTLE_KAPPA), 0.0, 1.0)
        margin = self.m_gentle + w * (self.m_sharp - self.m_gentle)
        # Every lateral limit is sqrt(a / |kappa|): a margin m on a scales v by sqrt(1 - m).
        return np.minimum(
            velocity_limit_curve(k, self.params) * np.sqrt(1.0 - margin), self.params.v_max_mps
        )

    def limit_curve(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        kappa = menger_curvature(points)
        ds = np.linalg.norm(np.diff(points, axis=-2), axis=-1)
        j = np.arange(1, EXTENSION_POINTS + 1)
        k_ext = np.minimum(np.abs(kappa[:, -1:]) + self.rate * j, self.kappa_max)
        v_lim = np.concatenate([self.v_limit(kappa), self.v_limit(k_ext)], axis=1)
        ds = np.concatenate([ds, np.ones((len(ds), EXTENSION_POINTS))], axis=1)
        return v_lim, ds


def observation_policy(controller: VODController, env: EnvConfig):
    """obs (B, 1 + 2K) -> tau (B, 1), decoding the observation exactly as the env builds it."""
    v_max, scale = env.params.v_max_mps, env.horizon_length_m

    def policy(obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=float)
        points = obs[:, 1:].reshape(len(obs), -1, 2) * scale
        return controller(obs[:, 0] * v_max, points)[:, None]

    return policy


def measure(policy, paths, env: EnvConfig) -> tuple[float, float, float]:
    """(speed over successful episodes / VOD's, failure rate, VOD's failure rate)."""
    vod = evaluate(None, "vod", paths, env)
    res = evaluate(policy, "revo", paths, env)
    vod_speed = float(np.mean(vod["avg_speed"][vod["success"]]))
    ok = res["success"]
    speed = float(np.mean(res["avg_speed"][ok])) / vod_speed if ok.any() else float("nan")
    return speed, float(1.0 - ok.mean()), float(1.0 - vod["success"].mean())


def main() -> None:
    env = EnvConfig()
    t0 = time.perf_counter()
    tuning = evaluation_paths(N_PATHS, TUNING_SEED, env)
    print(f"tuning set: {N_PATHS} paths, seed {TUNING_SEED}")
    print("| m_sharp | m_gentle | speed vs VOD | failures |")
    print("|---|---|---|---|")
    best = None
    for m_sharp, m_gentle in itertools.product(M_SHARP, M_GENTLE):
        policy = observation_policy(PathBoundVOD(env, m_sharp, m_gentle), env)
        speed, fail, vod_fail = measure(policy, tuning, env)
        print(f"| {m_sharp:.2f} | {m_gentle:.2f} | {speed:.3f} | {fail:.1%} |", flush=True)
        if fail <= MAX_FAILURE and (best is None or speed > best[0]):
            best = (speed, m_sharp, m_gentle)
    speed, m_sharp, m_gentle = best
    print(f"\nVOD fails on {vod_fail:.1%} of the tuning set.")
    print(f"reference: m_sharp {m_sharp}, m_gentle {m_gentle}: {speed:.3f}x VOD (tuning set)")
    policy = observation_policy(PathBoundVOD(env, m_sharp, m_gentle), env)
    for seed in CHECK_SEEDS:
        s, f, vf = measure(policy, evaluation_paths(N_PATHS, seed, env), env)
        print(f"check set seed {seed}: {s:.3f}x VOD, {f:.1%} failures (VOD: {vf:.1%})")
    print(f"wall time {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
