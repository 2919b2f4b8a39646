"""Grade a capstone submission: a student's policy against VOD on paths the teacher draws.

    python notebooks/teachers/grade_capstone.py SUBMISSION --seed SEED [--paths 1000]
        [--method M] [--updates N] [--preset P] [--min-gain 0.03] [--max-failure 0.01]
        [--alpha 0.01]

SUBMISSION is one of
* a run directory of `revo-lite train` or `revo-lite reproduce` (it holds config.json):
  the protocol's best checkpoint of `--method` (the only method of a `train` run by
  default), or checkpoint `--updates N`;
* a checkpoint file inside such a run directory: ``latest.pt`` / ``previous.pt``
  (`DDPG.save`) or ``policies/policy_NNNNNN.pt``; method and environment come from the
  run's config.json;
* a bare `DDPG.save` file: `--method` and `--preset` (whose environment it was trained
  on) say how to drive it;
* a file in the shipped format (`revo_lite.experiments.shipped.export`, e.g. the files
  of `revo_lite/shipped/`), with `--method`.

The policy and the paper's VOD (`VODConfig()`) drive the same `--paths` paths,
`evaluation_paths(paths, SEED)`, in the standard environment (`EnvConfig()`): of the
student's environment only what the policy needs is kept (`observe_roll`,
`revo_a_authority` and the VOD its prior comes from); any other field the student changed
(the vehicle, the paths, the horizon, ...) is named in a warning and not used. PASS needs
all four: speed over successful episodes >= (1 + min_gain) x VOD's, failure rate <=
max_failure, Welch's t-test of the two speed samples p < alpha with the policy faster,
and a prior that is the paper's VOD (`--any-prior` lifts that). A submission whose actor
is one of the shipped policies is named in a warning. Exit code 0 PASS, 1 FAIL, 2 bad
input (one line on stderr).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import fields, replace
from pathlib import Path

import numpy as np
import torch
from scipy.stats import ttest_ind

from revo_lite import EnvConfig, evaluate, evaluation_paths, make_env
from revo_lite.ddpg import Actor, load_agent
from revo_lite.experiments import (
    ExperimentConfig,
    best_checkpoints,
    load_config,
    load_policy,
    policy_fn,
    selection_bound,
)
from revo_lite.experiments.shipped import FOLDER as SHIPPED_FOLDER
from revo_lite.vod import VODConfig

KEPT = ("observe_roll", "revo_a_authority", "vod")  # what a policy needs of its environment


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("submission", type=Path, help="run directory or checkpoint file")
    p.add_argument("--seed", type=int, required=True, help="the teacher's held-out path seed")
    p.add_argument("--paths", type=int, default=1000, help="held-out paths (default 1000)")
    p.add_argument("--method", help="revo, revo+a or revo+f (default: the run's only one)")
    p.add_argument("--updates", type=int, help="in a run directory: this checkpoint")
    p.add_argument("--preset", default="paper", help="for a bare DDPG.save file: its preset")
    p.add_argument("--min-gain", type=float, default=0.03, help="speed gain over VOD needed")
    p.add_argument("--max-failure", type=float, default=0.01, help="failure rate allowed")
    p.add_argument("--alpha", type=float, default=0.01, help="Welch p-value needed")
    p.add_argument("--any-prior", action="store_true", help="allow a prior other than VOD's")
    return p.parse_args(argv)


def run_root(path: Path) -> Path | None:
    """The run directory (holding config.json) that `path` lies in, or None."""
    for folder in (path, *path.parents):
        if (folder / "config.json").is_file():
            return folder
    return None


def one_method(cfg: ExperimentConfig, method: str | None) -> str:
    if method is None and len(cfg.methods) > 1:
        raise ValueError(f"the run has methods {', '.join(cfg.methods)}: choose one, --method")
    method = method or cfg.methods[0]
    if method not in cfg.methods:
        raise ValueError(f"the run has no {method!r}; it has {', '.join(cfg.methods)}")
    return method


def load_submission(args):
    """(policy obs -> action, method, ExperimentConfig, what was loaded, actor weights)."""
    sub = args.submission
    if not sub.exists():
        raise ValueError(f"{sub} does not exist")
    root = run_root(sub)
    if sub.is_dir():
        if root != sub:
            raise ValueError(f"{sub} is not a run directory (no config.json)")
        cfg = load_config(sub)
        method = one_method(cfg, args.method)
        if args.updates is None:
            seed, updates = best_checkpoints(sub, (method,), cfg.seeds, selection_bound(sub, cfg))[
                method
            ]
        else:
            seeds = [s for s in cfg.seeds if (policy_file(sub, method, s, args.updates)).is_file()]
            if not seeds:
                raise ValueError(f"{sub} has no {method} checkpoint at {args.updates} updates")
            seed, updates = seeds[0], args.updates
        agent = load_policy(sub / "runs" / f"{method}_seed{seed}", method, updates, cfg)
        what = f"{method} seed {seed} @ {updates} updates"
        return policy_fn(agent), method, cfg, what, agent.policy_actor.state_dict()
    saved = torch.load(sub, weights_only=True, map_location="cpu")
    if not isinstance(saved, dict):
        raise ValueError(f"{sub} is not a revo_lite checkpoint")
    if root is not None:  # a checkpoint inside a run directory
        cfg = load_config(root)
        folder = sub.parent.parent if sub.parent.name == "policies" else sub.parent
        method = args.method or folder.name.rsplit("_seed", 1)[0]
        method = one_method(cfg, method)
    elif "actor" in saved and "source" in saved:  # the shipped format
        cfg = ExperimentConfig.from_dict(saved["config"])
        method = one_method(cfg, args.method)
    else:  # a bare DDPG.save file
        if args.method is None:
            raise ValueError(f"{sub} holds no config: say how to drive it, --method")
        cfg = replace(ExperimentConfig.preset_named(args.preset), methods=(args.method,))
        method = args.method
    obs_dim = make_env(method, cfg.env).observation_space.shape[0]
    if "format" in saved:  # DDPG.save
        agent = load_agent(sub, expect_obs_dim=obs_dim)
        what = f"{sub.name}, {agent.n_updates} updates"
        return policy_fn(agent), method, cfg, what, agent.policy_actor.state_dict()
    if "actor" not in saved:
        raise ValueError(f"{sub} holds no actor")
    d = cfg.ddpg
    gen = torch.Generator().manual_seed(0)
    actor = Actor(obs_dim, 1, d.hidden_sizes, d.batch_norm, d.final_layer_init, gen)
    actor.load_state_dict(saved["actor"])
    actor.eval()

    def act(obs):
        with torch.no_grad():
            return actor(torch.as_tensor(np.asarray(obs, np.float32))).numpy()

    return act, method, cfg, str(saved.get("source", sub.name)), saved["actor"]


def policy_file(out: Path, method: str, seed: int, updates: int) -> Path:
    return out / "runs" / f"{method}_seed{seed}" / "policies" / f"policy_{updates:06d}.pt"


def shipped_name(actor: dict) -> str | None:
    """The shipped file whose actor has exactly these weights, if any."""
    for file in sorted(SHIPPED_FOLDER.glob("*.pt")):
        theirs = torch.load(file, weights_only=True)["actor"]
        if theirs.keys() == actor.keys() and all(
            theirs[k].shape == actor[k].shape and torch.equal(theirs[k], actor[k]) for k in actor
        ):
            return file.name
    return None


def grading_env(env: EnvConfig) -> tuple[EnvConfig, list[str]]:
    """The standard environment with what the policy needs of `env`; the other changed fields."""
    standard = EnvConfig()
    changed = [
        f.name
        for f in fields(EnvConfig)
        if f.name not in KEPT
        and not f.name.startswith("reward_")  # rewards do not change how a policy drives
        and getattr(env, f.name) != getattr(standard, f.name)
    ]
    return replace(standard, **{name: getattr(env, name) for name in KEPT}), changed


def grade(args) -> dict:
    policy, method, cfg, what, actor = load_submission(args)
    if args.paths < 2:
        raise ValueError("--paths must be at least 2")
    env, changed = grading_env(cfg.env)
    if changed:
        print(
            f"warning: the policy was trained with other {', '.join(changed)}; graded in the "
            "standard environment",
            file=sys.stderr,
        )
    shipped = shipped_name(actor)
    if shipped:
        print(f"warning: this is the shipped policy {shipped}", file=sys.stderr)
    if args.seed in (cfg.eval_seed, cfg.eval_seed + 1, cfg.final_seed):
        print(
            f"warning: seed {args.seed} is one of the protocol's path sets, which a student "
            "may have selected on; draw another",
            file=sys.stderr,
        )
    paths = evaluation_paths(args.paths, args.seed, env)
    res = evaluate(policy, method, paths, env)
    vod = evaluate(None, "vod", paths, EnvConfig())  # the paper's VOD
    ok, vod_ok = res["avg_speed"][res["success"]], vod["avg_speed"][vod["success"]]
    ratio = float(ok.mean() / vod_ok.mean()) if len(ok) else float("nan")
    test = ttest_ind(ok, vod_ok, equal_var=False) if len(ok) > 1 else None
    p = float(test.pvalue) if test else float("nan")
    failure = float(1 - res["success"].mean())
    checks = {
        f"speed >= {1 + args.min_gain:.3f} x VOD": bool(ratio >= 1 + args.min_gain),
        f"failures <= {args.max_failure:.1%}": bool(failure <= args.max_failure),
        f"Welch p < {args.alpha:g}, faster": bool(test and test.statistic > 0 and p < args.alpha),
        "prior: the paper's VOD": args.any_prior or method == "revo" or env.vod == VODConfig(),
    }
    return {
        "submission": what,
        "method": method,
        "paths": args.paths,
        "seed": args.seed,
        "speed_ratio": ratio,
        "failure_rate": failure,
        "vod_avg_speed": float(vod_ok.mean()),
        "vod_failure_rate": float(1 - vod["success"].mean()),
        "p_value": p,
        "shipped": shipped,
        "checks": checks,
        "passed": all(checks.values()),
    }


def main(argv=None) -> int:
    args = parse_args(argv)
    try:
        r = grade(args)
    except (ValueError, OSError, KeyError, RuntimeError) as exc:
        print(f"grade_capstone: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    print(f"{r['submission']} ({r['method']}) on {r['paths']} paths, seed {r['seed']}")
    print(
        f"speed ratio {r['speed_ratio']:.3f} x VOD ({r['vod_avg_speed']:.2f} m/s), failures "
        f"{r['failure_rate']:.1%} (VOD {r['vod_failure_rate']:.1%}), Welch p = {r['p_value']:.2g}"
    )
    for name, ok in r["checks"].items():
        print(f"  [{'ok' if ok else 'no'}] {name}")
    print("PASS" if r["passed"] else "FAIL")
    print(json.dumps(r))
    return 0 if r["passed"] else 1


if __name__ == "__main__":
    sys.exit(main())
