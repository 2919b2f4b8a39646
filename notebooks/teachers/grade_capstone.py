"""Grade a capstone submission: a student's policy against VOD on paths the teacher draws.

    python notebooks/teachers/grade_capstone.py SUBMISSION --seed SEED [--paths 1000]
        [--method M] [--updates N] [--preset P] [--min-gain 0.06] [--max-failure 0.01]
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
a prior that is the paper's VOD (`--any-prior` lifts that), and an actor that is none of
the shipped policies (`revo_lite.pretrained`): the same weights, or the same actions within
`SHIPPED_ACTION_TOL` on the observations of the grading episodes (a copy with its weights
nudged). A file in the shipped format is driven as the method it was trained for (its
`source`, or the shipped file it copies); another `--method` is refused.

Exit code 0 PASS, 1 FAIL, 2 bad input: an option out of range, a submission that is no
policy file (empty, garbage, a crafted dict, an unknown config key), a method that is not
the file's; one line on stderr, before any episode is driven. Ctrl-C or SIGTERM: one line,
exit code 130.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import signal
import sys
import threading
from dataclasses import fields, replace
from pathlib import Path

import numpy as np
import torch
from scipy.stats import ttest_ind

from revo_lite import EnvConfig, evaluate, evaluation_paths, make_env
from revo_lite.cli import PRESETS, seed
from revo_lite.core.commands import OneLineParser, interrupted, positive_int
from revo_lite.ddpg import Actor, load_agent
from revo_lite.env import METHODS
from revo_lite.experiments import (
    ExperimentConfig,
    best_checkpoints,
    load_config,
    load_policy,
    policy_fn,
    selection_bound,
)
from revo_lite.experiments.rundir import UnknownFieldsError
from revo_lite.experiments.shipped import FILES, RETIRED, load_shipped
from revo_lite.experiments.shipped import FOLDER as SHIPPED_FOLDER
from revo_lite.vod import VODConfig

KEPT = ("observe_roll", "revo_a_authority", "vod")  # what a policy needs of its environment
LEARNERS = tuple(m for m in METHODS if m != "vod")
SHIPPED_METHODS = {f: key[0] for key, f in FILES.items()} | {f: k[0] for f, k in RETIRED.items()}
# A submission whose actions differ from a shipped policy's by less than this on average
# (actions lie in [-1, 1]) is that policy. Measured on the observations of 20 paths (seed
# 555): two different shipped actors of one observation size differ by 0.16 to 0.56, a
# shipped actor and its copy with every weight nudged by 1 % of its layer's spread by 0.005
# to 0.026.
SHIPPED_ACTION_TOL = 0.05
COMPARED_OBSERVATIONS = 20_000  # of the grading episodes, to compare with the shipped actors


class Parser(OneLineParser):
    def error(self, message: str):
        self.exit(2, f"grade_capstone: error: {message} (see --help)\n")


def fraction(text: str) -> float:
    """A number in [0, 1] (a rate, a gain, a p-value)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not (math.isfinite(value) and 0 <= value <= 1):
        raise argparse.ArgumentTypeError(f"must be from 0 to 1, got {text}")
    return value


def parse_args(argv=None) -> argparse.Namespace:
    p = Parser(prog="grade_capstone", description=__doc__.split("\n\n")[0])
    p.add_argument("submission", type=Path, help="run directory or checkpoint file")
    p.add_argument("--seed", type=seed, required=True, help="the teacher's held-out path seed")
    p.add_argument("--paths", type=positive_int, default=1000, help="held-out paths (>= 2)")
    p.add_argument("--method", choices=LEARNERS, help="default: the run's or the file's own")
    p.add_argument("--updates", type=positive_int, help="in a run directory: this checkpoint")
    p.add_argument("--preset", choices=PRESETS, default="paper", help="of a bare DDPG.save file")
    p.add_argument("--min-gain", type=fraction, default=0.06, help="speed gain over VOD needed")
    p.add_argument("--max-failure", type=fraction, default=0.01, help="failure rate allowed")
    p.add_argument("--alpha", type=fraction, default=0.01, help="Welch p-value needed")
    p.add_argument("--any-prior", action="store_true", help="allow a prior other than VOD's")
    args = p.parse_args(argv)
    if args.paths < 2:
        p.error(f"argument --paths: must be at least 2, got {args.paths}")
    return args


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
    """(policy obs -> action, method, ExperimentConfig, what was loaded, actor weights);
    ValueError, with one line to print, for anything that is not a policy of revo_lite."""
    sub = args.submission
    if not sub.exists():
        raise ValueError(f"{sub} does not exist")
    root = run_root(sub)
    if sub.is_dir():
        if root != sub:
            raise ValueError(f"{sub} is not a run directory (no config.json)")
        cfg = run_config(sub)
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
    saved = read_torch(sub)
    if root is not None:  # a checkpoint inside a run directory: its folder names the method
        cfg = run_config(root)
        folder = sub.parent.parent if sub.parent.name == "policies" else sub.parent
        own = folder.name.rsplit("_seed", 1)[0]
        method = one_method(cfg, own if own in cfg.methods else args.method)
        if args.method not in (None, method):
            raise ValueError(f"{sub} is a {method} checkpoint, not {args.method}: drop --method")
    elif "actor" in saved and "source" in saved:  # the shipped format
        cfg = embedded_config(saved, sub)
        method = shipped_format_method(saved, sub, args.method)
    else:  # a bare DDPG.save file
        if args.method is None:
            raise ValueError(f"{sub} holds no config: say how to drive it, --method")
        cfg = replace(ExperimentConfig.preset_named(args.preset), methods=(args.method,))
        method = args.method
    obs_dim = make_env(method, cfg.env).observation_space.shape[0]
    if "format" in saved:  # DDPG.save
        try:
            agent = load_agent(sub, expect_obs_dim=obs_dim)
        except ValueError as exc:
            problem = getattr(exc, "problem", str(exc))
            raise ValueError(f"{sub} is not a policy of revo_lite ({problem})") from None
        what = f"{sub.name}, {agent.n_updates} updates"
        return policy_fn(agent), method, cfg, what, agent.policy_actor.state_dict()
    if not isinstance(saved.get("actor"), dict):
        raise ValueError(f"{sub} holds no actor")
    d = cfg.ddpg
    gen = torch.Generator().manual_seed(0)
    actor = Actor(obs_dim, 1, d.hidden_sizes, d.batch_norm, d.final_layer_init, gen)
    try:
        actor.load_state_dict(saved["actor"])
    except (RuntimeError, TypeError, ValueError, AttributeError) as exc:
        problem = str(exc).split("\n")[0][:200]
        raise ValueError(f"{sub}: its actor does not fit a {method} actor ({problem})") from None
    actor.eval()

    def act(obs):
        with torch.no_grad():
            return actor(torch.as_tensor(np.asarray(obs, np.float32))).numpy()

    return act, method, cfg, str(saved.get("source", sub.name)), saved["actor"]


def read_torch(path: Path) -> dict:
    """The dict a revo_lite .pt file holds (tensors only: nothing in it runs)."""
    try:
        saved = torch.load(path, weights_only=True, map_location="cpu")
    except Exception:  # torch raises EOFError, UnpicklingError, RuntimeError, ...
        raise ValueError(f"{path} is not a revo_lite policy file (empty, cut or foreign)") from None
    if not isinstance(saved, dict):
        raise ValueError(f"{path} is not a revo_lite policy file (no dict of tensors)")
    return saved


def run_config(root: Path) -> ExperimentConfig:
    try:
        return load_config(root)
    except (TypeError, KeyError, AttributeError) as exc:  # a hand-made config.json
        raise ValueError(f"{root / 'config.json'} is not a revo_lite config ({exc})") from None


def embedded_config(saved: dict, sub: Path) -> ExperimentConfig:
    """The ExperimentConfig a shipped-format file holds; ValueError naming a bad key."""
    try:
        return ExperimentConfig.from_dict(saved["config"])
    except UnknownFieldsError as exc:  # its message is the unknown keys, comma-separated
        keys = ", ".join(repr(k) for k in str(exc).split(", "))
        raise ValueError(f"{sub}: unknown config key {keys}") from None
    except TypeError as exc:
        raise ValueError(f"{sub}: {exc}") from None
    except (KeyError, AttributeError, ValueError) as exc:
        raise ValueError(f"{sub}: its config is not a revo_lite config ({exc})") from None


def shipped_format_method(saved: dict, sub: Path, asked: str | None) -> str:
    """The method a shipped-format file was trained for: the shipped file whose actor it
    holds, else its `source` ("..., revo+a_seed3, ..." as `export` writes it), else
    `asked`. A different `asked` is refused: a REVO+A actor is no REVO."""
    copied = shipped_name(saved.get("actor") if isinstance(saved.get("actor"), dict) else {})
    named = re.search(r"\b(revo\+a|revo\+f|revo)_seed\d+", str(saved.get("source", "")))
    own = SHIPPED_METHODS[copied] if copied else named[1] if named else None
    if own is None and asked is None:
        raise ValueError(f"{sub} does not say which method it is: --method")
    if own is not None and asked not in (None, own):
        raise ValueError(
            f"{sub} holds a {own} policy, not {asked}: grade it without --method (or with "
            f"--method {own})"
        )
    return own or asked


def policy_file(out: Path, method: str, seed: int, updates: int) -> Path:
    return out / "runs" / f"{method}_seed{seed}" / "policies" / f"policy_{updates:06d}.pt"


def shipped_name(actor: dict) -> str | None:
    """The shipped file whose actor has exactly these weights, if any."""
    for file in sorted(SHIPPED_FOLDER.glob("*.pt")):
        theirs = torch.load(file, weights_only=True)["actor"]
        if theirs.keys() == actor.keys() and all(
            isinstance(actor[k], torch.Tensor)
            and theirs[k].shape == actor[k].shape
            and torch.equal(theirs[k], actor[k])
            for k in actor
        ):
            return file.name
    return None


def nearest_shipped(policy, observations: np.ndarray) -> tuple[str | None, float]:
    """(the shipped policy whose actions on `observations` are closest to `policy`'s, the
    mean absolute difference of the actions); every shipped policy of that observation
    size, whatever its method, is compared. (None, inf) if none has that size."""
    mine = np.asarray(policy(observations), dtype=float).reshape(len(observations), -1)
    best, distance = None, math.inf
    for file in sorted(SHIPPED_METHODS):
        shipped = load_shipped(file)
        if shipped.obs_size != observations.shape[1]:
            continue
        theirs = np.asarray(shipped(observations), dtype=float).reshape(mine.shape)
        gap = float(np.mean(np.abs(theirs - mine)))
        if gap < distance:
            best, distance = file, gap
    return best, distance


class Watched:
    """`policy`, keeping the observations it is called on (for `nearest_shipped`)."""

    def __init__(self, policy):
        self.policy, self.seen = policy, []

    def __call__(self, obs):
        self.seen.append(np.asarray(obs, np.float32))
        return self.policy(obs)

    def sample(self, n: int) -> np.ndarray:
        rows = np.concatenate(self.seen)
        return rows[:: max(1, len(rows) // n)][:n]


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
    env, changed = grading_env(cfg.env)
    if changed:
        print(
            f"warning: the policy was trained with other {', '.join(changed)}; graded in the "
            "standard environment",
            file=sys.stderr,
        )
    if args.seed in (cfg.eval_seed, cfg.eval_seed + 1, cfg.final_seed):
        print(
            f"warning: seed {args.seed} is one of the protocol's path sets, which a student "
            "may have selected on; draw another",
            file=sys.stderr,
        )
    paths = evaluation_paths(args.paths, args.seed, env)
    watched = Watched(policy)
    res = evaluate(watched, method, paths, env)
    vod = evaluate(None, "vod", paths, EnvConfig())  # the paper's VOD
    shipped = shipped_name(actor)
    nearest, gap = nearest_shipped(policy, watched.sample(COMPARED_OBSERVATIONS))
    if shipped is None and gap < SHIPPED_ACTION_TOL:
        shipped = nearest
    if shipped:
        print(f"warning: this is the shipped policy {shipped}", file=sys.stderr)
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
        "not a shipped policy": shipped is None,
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
        "nearest_shipped": nearest,
        "action_gap_to_nearest": gap,
        "checks": checks,
        "passed": all(checks.values()),
    }


def main(argv=None) -> int:
    try:  # SIGTERM as Ctrl-C, as in revo-lite (revo_lite.core.commands): one line, rc 130
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, interrupted)
        try:
            args = parse_args(argv)
        except SystemExit as exc:  # --help, or a bad option (its one line printed)
            return int(exc.code or 0)
        try:
            r = grade(args)
        except (ValueError, OSError) as exc:
            print(f"grade_capstone: error: {' '.join(str(exc).split())}", file=sys.stderr)
            return 2
    except KeyboardInterrupt:
        print("grade_capstone: interrupted", file=sys.stderr)
        return 130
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
