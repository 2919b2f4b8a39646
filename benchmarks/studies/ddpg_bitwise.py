"""Bitwise reference of the DDPG learner: record on one commit, compare on another.

For every config of ``CONFIGS`` (the presets' learners, TD3, DDPG-Lagrangian, each remedy
alone, the ablation arms' learners) it trains 300 updates on a small deterministic env
(Pendulum-v1 whose episodes fail above 5 rad/s and end after 40 steps, so that n-step
returns, costs and truncations all occur) from seed 7, and stores everything the agent
holds (networks, optimisers, RNG, noise, buffer, loop state: ``agent.state_dict()``), the
training history and the deterministic actions on 16 fixed observations. It also saves a
checkpoint after 150 updates: ``--compare`` loads that file (written by the recorded
commit) and trains it on to 300, which must give the same numbers as the uninterrupted run.

    python -m benchmarks.studies.ddpg_bitwise --record /tmp/ddpg_ref      # e.g. on main
    python -m benchmarks.studies.ddpg_bitwise --compare /tmp/ddpg_ref     # after a change

``--compare`` prints one line per config and exits 1 if any tensor or value differs.
``--compare-runs REF NEW`` compares two output folders of ``revo_lite.cli reproduce``
(e.g. ``--preset smoke`` on both commits): every file byte for byte, except the ``.pt``
files (checkpoints, policies), whose tensors and values must be equal.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from revo_lite import ddpg
from revo_lite.ddpg import DDPGConfig, train
from revo_lite.experiments import ExperimentConfig

SEED, TOTAL, HALF = 7, 300, 150


class FailingPendulum(gym.Wrapper):
    """Pendulum-v1 that fails (terminated) above 5 rad/s and is truncated after 40 steps."""

    def __init__(self) -> None:
        super().__init__(gym.make("Pendulum-v1"))
        self.t = 0

    def reset(self, **kw):
        self.t = 0
        return self.env.reset(**kw)

    def step(self, action):
        obs, reward, _, _, info = self.env.step(action)
        self.t += 1
        return obs, reward, bool(abs(obs[2]) > 5.0), self.t >= 40, info


def configs() -> dict[str, DDPGConfig]:
    """name -> DDPGConfig; buffers capped at 20k transitions (300 updates fill < 11k)."""
    from benchmarks.studies.ablation_learners import ARMS

    small = ExperimentConfig.small_ddpg()
    r = dataclasses.replace
    out = {
        "paper": DDPGConfig.paper(),
        "paper_bn": r(DDPGConfig.paper(), batch_norm=True),
        "quick": DDPGConfig.quick(),
        "rl_zoo_pendulum": DDPGConfig.rl_zoo_pendulum(),
        "smoke": small,
        "td3": small.with_td3(),
        "twin_only": r(small, twin_critics=True),
        "target_noise_only": r(small, target_noise=0.2),
        "policy_delay_only": r(small, policy_delay=3),
        "lagrangian_n1": r(small, cost_budget=0.0, lagrangian_kp=1.0, lagrangian_window=4),
        "n_step3": r(small, n_step=3),
        "policy_average": r(small, policy_average_tau=0.05),
        "noise_anneal": r(small, noise_decay_updates=200, noise_sigma_final=0.02),
        "actor_l2": r(small, actor_action_l2=0.1),
        "critic_warmup": r(small, critic_warmup_updates=100),
        "critic_layer_norm": r(small, critic_layer_norm=True),
        "ou_noise": r(small, noise="ou", noise_sigma=0.05),
        "per_n1": r(small, replay_alpha=0.6, replay_beta_updates=200),
    }
    for preset in ("gamma95", "gamma95_avg", "gamma95_avg_n3", "gamma95_avg_n3_roll", "quick",
                   "identified_prior"):  # fmt: skip
        out[f"preset_{preset}"] = getattr(ExperimentConfig, preset)().ddpg
    for name, (_, _, make) in ARMS.items():
        out[f"arm_{name}"] = make().ddpg
    # identical configs once only (the first name wins)
    unique: dict[str, DDPGConfig] = {}
    for name, cfg in out.items():
        cfg = r(cfg, buffer_size=min(cfg.buffer_size, 20_000))
        if cfg not in unique.values():
            unique[name] = cfg
    return unique


def make(cfg: DDPGConfig, env):
    if hasattr(ddpg, "make_agent"):
        return ddpg.make_agent(cfg, env, seed=SEED)
    return ddpg.DDPG.from_env(env, cfg, seed=SEED)


def load(path: Path):
    if hasattr(ddpg, "load_agent"):
        return ddpg.load_agent(path)
    return ddpg.DDPG.load(path)


def flatten(x, prefix: str = "") -> dict:
    """Nested dicts / lists of tensors and values -> {dotted name: tensor or value}."""
    if isinstance(x, dict):
        out = {}
        for k, v in x.items():
            out.update(flatten(v, f"{prefix}{k}."))
        return out
    if isinstance(x, list | tuple) and any(isinstance(v, dict | torch.Tensor) for v in x):
        out = {}
        for i, v in enumerate(x):
            out.update(flatten(v, f"{prefix}{i}."))
        return out
    return {prefix.rstrip("."): x}


def snapshot(agent, history: dict) -> dict:
    obs = np.random.default_rng(0).normal(size=(16, agent.obs_dim)).astype(np.float32)
    return {
        **flatten(agent.state_dict(), "state."),
        **{f"history.{k}": torch.tensor(v, dtype=torch.float64) for k, v in history.items()},
        "act": torch.from_numpy(agent.act(obs, explore=False)),
        "class": type(agent).__name__,
    }


def run(cfg: DDPGConfig, folder: Path | None = None):
    agent = make(cfg, FailingPendulum())
    history = train(FailingPendulum(), agent, TOTAL)
    full = snapshot(agent, history)
    half = make(cfg, FailingPendulum())
    train(FailingPendulum(), half, HALF)
    if folder is not None:
        half.save(folder / "half.pt")
    return full


def equal(a, b) -> bool:
    if isinstance(a, torch.Tensor) and isinstance(b, torch.Tensor):
        if a.dtype != b.dtype or a.shape != b.shape:
            return False
        if a.is_floating_point():
            return bool(((a == b) | (a.isnan() & b.isnan())).all())
        return torch.equal(a, b)
    if isinstance(a, float) and isinstance(b, float) and np.isnan(a) and np.isnan(b):
        return True
    return type(a) is type(b) and a == b


def compare(ref: dict, new: dict) -> list[str]:
    """The differences: missing / extra keys and unequal values (the class name aside)."""
    diffs = [f"missing {k}" for k in ref if k not in new and k != "class"]
    diffs += [f"extra {k}" for k in new if k not in ref and k != "class"]
    diffs += [
        f"differs {k}" for k in ref if k in new and k != "class" and not equal(ref[k], new[k])
    ]
    return diffs


def compare_runs(ref: Path, new: Path) -> int:
    """Two `reproduce` output folders: the same files, equal bytes (tensors for .pt)."""
    ref_files = sorted(p.relative_to(ref) for p in ref.rglob("*") if p.is_file())
    new_files = sorted(p.relative_to(new) for p in new.rglob("*") if p.is_file())
    bad = [f"only in {ref}: {f}" for f in ref_files if f not in new_files]
    bad += [f"only in {new}: {f}" for f in new_files if f not in ref_files]
    n_pt = n_bytes = 0
    for f in (f for f in ref_files if f in new_files):
        if f.suffix == ".pt":
            a, b = (torch.load(d / f, weights_only=True) for d in (ref, new))
            diffs = compare(flatten(a), flatten(b))
            bad += [f"{f}: {d}" for d in diffs[:5]]
            n_pt += 1
        else:
            if (ref / f).read_bytes() != (new / f).read_bytes():
                bad.append(f"{f}: bytes differ")
            n_bytes += 1
    print(f"{n_bytes} files compared byte for byte, {n_pt} .pt files tensor by tensor: "
          f"{'all equal' if not bad else f'{len(bad)} differences'}")  # fmt: skip
    for line in bad[:40]:
        print("    ", line)
    return 1 if bad else 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--record", type=Path)
    g.add_argument("--compare", type=Path)
    g.add_argument("--compare-runs", type=Path, nargs=2, metavar=("REF", "NEW"))
    p.add_argument("--only", nargs="*", help="config names (default: all)")
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    if args.compare_runs:
        return compare_runs(*args.compare_runs)
    bad = 0
    for name, cfg in configs().items():
        if args.only and name not in args.only:
            continue
        if args.record:
            folder = args.record / name
            folder.mkdir(parents=True, exist_ok=True)
            snap = run(cfg, folder)
            torch.save({"config": cfg.to_dict(), **snap}, folder / "full.pt")
            print(f"{name:28s} recorded ({snap['class']}, {len(snap)} entries)", flush=True)
            continue
        folder = args.compare / name
        ref = torch.load(folder / "full.pt", weights_only=False)
        if DDPGConfig.from_dict(ref.pop("config")) != cfg:
            print(f"{name:28s} CONFIG CHANGED")
            bad += 1
            continue
        new = run(cfg)
        resumed = load(folder / "half.pt")  # the recorded commit's checkpoint
        res = snapshot(resumed, train(FailingPendulum(), resumed, TOTAL))
        diffs = compare(ref, new)
        rdiffs = compare(ref, res)
        ok = not diffs and not rdiffs
        bad += not ok
        print(
            f"{name:28s} {'bitwise equal' if ok else 'DIFFERS'}: {len(ref) - 1} entries "
            f"({ref['class']} -> {new['class']}); resumed from the old checkpoint: "
            f"{'equal' if not rdiffs else 'DIFFERS'}",
            flush=True,
        )
        for d in (diffs + [f"resumed: {x}" for x in rdiffs])[:10]:
            print("    ", d)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
