"""Ablation of the learning setup: which change lets the learners beat VOD?

One arm = one named ExperimentConfig. Each arm is a single change on top of the arm it
names as its base (docs/results.md, "Ablations", has the tables). A run
trains one method with one seed through `experiments.train_run` (checkpoints every
`eval_every` updates on the protocol's 100 evaluation paths), picks the best checkpoint
by the paper's rule (fastest with <= 1 % failures on those paths), and re-evaluates it on
300 *held-out* paths (seed HELD_OUT_SEED, which no training or checkpoint selection sees).

    python -m benchmarks.studies.ablation_learners --arm td3 --seed 0 --out runs/ablation
    python -m benchmarks.studies.ablation_learners --table runs/ablation   # the rows so far
    python -m benchmarks.studies.ablation_learners --table benchmarks/studies/ablation_results

Each finished run writes ``<out>/<arm>/<method>_seed<s>/ablation.json`` and rewrites
``<out>/<arm>.csv``: one row per checkpoint of every finished run of the arm (the selection
paths' metrics.csv), the best checkpoint's row also holding its held-out check. These CSV
files are what benchmarks/studies/ablation_results/ keeps; ``--table`` prints one markdown
row per arm and method from them (median and range over seeds), which is that folder's
table.md.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import os
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from revo_lite import experiments
from revo_lite.core.files import atomic_write_text, write_json
from revo_lite.ddpg import load_agent
from revo_lite.env.closed_loop import evaluate, evaluation_paths
from revo_lite.vod import VODConfig

HELD_OUT_SEED = 31_000  # 300 paths for the ablations' held-out check
HELD_OUT_PATHS = 300


def _base() -> experiments.ExperimentConfig:
    """The smoke preset's learner (the quick preset's, when these arms were run) on the
    paper's protocol, shortened to 30k updates."""
    quick = experiments.ExperimentConfig.smoke()
    return replace(
        experiments.ExperimentConfig.paper(),
        preset="ablation",
        updates=30_000,
        eval_every=5_000,
        ddpg=quick.ddpg,
        env=replace(quick.env, revo_a_authority=1.0),  # the literal reading of the paper
    )


def _env(cfg: experiments.ExperimentConfig, **kw) -> experiments.ExperimentConfig:
    return replace(cfg, env=replace(cfg.env, **kw))


def _ddpg(cfg: experiments.ExperimentConfig, **kw) -> experiments.ExperimentConfig:
    return replace(cfg, ddpg=replace(cfg.ddpg, **kw))


def _over_identified_vod(cfg: experiments.ExperimentConfig) -> experiments.ExperimentConfig:
    """`cfg` with REVO+A's prior the identified VOD; its speeds still against cfg's VOD."""
    return replace(_env(cfg, vod=VODConfig.identified()), baseline_vod=cfg.env.vod)


# arm name -> (base arm, what changes, config). Each arm changes one thing of its base.
ARMS: dict[str, tuple[str | None, str, callable]] = {}


def arm(name: str, base: str | None, change: str):
    def register(fn):
        ARMS[name] = (base, change, fn)
        return fn

    return register


@arm("quick", None, "quick-preset DDPG (64/64, Gaussian 0.1), REVO+A authority 1")
def _a0() -> experiments.ExperimentConfig:
    return _base()


@arm("authority2", "quick", "REVO+A authority 2 (tau = clip(tau_VOD + 2a))")
def _a1() -> experiments.ExperimentConfig:
    return _env(_base(), revo_a_authority=2.0)


@arm("penalty10", "authority2", "failure reward -10 instead of -1")
def _a2() -> experiments.ExperimentConfig:
    return _env(ARMS["authority2"][2](), reward_unstable=-10.0)


@arm("td3", "penalty10", "TD3: twin critics, target smoothing 0.2, policy delay 2")
def _a3() -> experiments.ExperimentConfig:
    cfg = ARMS["penalty10"][2]()
    return replace(cfg, ddpg=cfg.ddpg.with_td3())


@arm("td3_p1", "authority2", "TD3 with the paper's -1 failure reward")
def _a3b() -> experiments.ExperimentConfig:
    cfg = ARMS["authority2"][2]()
    return replace(cfg, ddpg=cfg.ddpg.with_td3())


@arm("gamma95", "authority2", "discount 0.95 instead of 0.99 (horizon 4 s instead of 20 s)")
def _g95() -> experiments.ExperimentConfig:
    return _ddpg(ARMS["authority2"][2](), gamma=0.95)


@arm("actor_l2", "authority2", "actor loss + 0.1 mean |a|^2 (residual pulled towards VOD)")
def _l2() -> experiments.ExperimentConfig:
    return _ddpg(ARMS["authority2"][2](), actor_action_l2=0.1)


@arm("critic_ln", "authority2", "LayerNorm in the critic's hidden layers")
def _ln() -> experiments.ExperimentConfig:
    return _ddpg(ARMS["authority2"][2](), critic_layer_norm=True)


@arm("ou05", "authority2", "OU noise (theta 0.15, sigma 0.05: stationary std 0.095) for Gaussian")
def _ou() -> experiments.ExperimentConfig:
    return _ddpg(ARMS["authority2"][2](), noise="ou", noise_sigma=0.05)


@arm("critic_warmup", "authority2", "critic-only warm-up: the actor waits 5,000 updates")
def _cw() -> experiments.ExperimentConfig:
    return _ddpg(ARMS["authority2"][2](), critic_warmup_updates=5000)


# (Its saved runs had updates_per_step updates per step of the batch: 8x the transitions per
# update. n_envs now keeps updates_per_step per transition, so a re-run measures the policy
# lag of 8 vehicles at the base's ratio instead; docs/results.md, "Ablations".)
@arm("n_envs8", "authority2", "8 vehicles per step of the batch (2 updates per transition)")
def _n8() -> experiments.ExperimentConfig:
    return replace(ARMS["authority2"][2](), n_envs=8)


@arm(
    "combo",
    "critic_warmup",
    "critic warm-up + discount 0.95 + actor L2 0.1 (the mildly positive ones)",
)
def _combo() -> experiments.ExperimentConfig:
    return _ddpg(ARMS["critic_warmup"][2](), gamma=0.95, actor_action_l2=0.1)


@arm("authority2_90k", "authority2", "the paper's 90,000 updates instead of 30,000")
def _a90() -> experiments.ExperimentConfig:
    return replace(ARMS["authority2"][2](), updates=90_000)


@arm("gamma95_90k", "gamma95", "the paper's 90,000 updates instead of 30,000")
def _g90() -> experiments.ExperimentConfig:
    return replace(ARMS["gamma95"][2](), updates=90_000)


@arm("gamma95_p5_90k", "gamma95_90k", "failure reward -5 instead of -1")
def _g90p5() -> experiments.ExperimentConfig:
    return _env(ARMS["gamma95_90k"][2](), reward_unstable=-5.0)


@arm(
    "gamma95_avg",
    "gamma95_90k",
    "evaluate a Polyak-averaged actor (tau_avg 2e-4: ~5,000 updates); training unchanged",
)
def _g90avg() -> experiments.ExperimentConfig:
    return _ddpg(ARMS["gamma95_90k"][2](), policy_average_tau=2e-4)


@arm(
    "gamma95_anneal",
    "gamma95_90k",
    "exploration noise annealed linearly 0.1 -> 0.02 over the first 60,000 updates",
)
def _g90anneal() -> experiments.ExperimentConfig:
    return _ddpg(ARMS["gamma95_90k"][2](), noise_decay_updates=60_000, noise_sigma_final=0.02)


@arm("gamma95_avg_p5", "gamma95_avg", "failure reward -5 instead of -1")
def _g90avgp5() -> experiments.ExperimentConfig:
    return _env(ARMS["gamma95_avg"][2](), reward_unstable=-5.0)


@arm(
    "gamma95_avg_anneal",
    "gamma95_avg",
    "exploration noise annealed linearly 0.1 -> 0.02 over the first 60,000 updates",
)
def _g90avganneal() -> experiments.ExperimentConfig:
    return _ddpg(ARMS["gamma95_avg"][2](), noise_decay_updates=60_000, noise_sigma_final=0.02)


@arm("gamma95_avg_p2", "gamma95_avg", "failure reward -2 instead of -1")
def _g90avgp2() -> experiments.ExperimentConfig:
    return _env(ARMS["gamma95_avg"][2](), reward_unstable=-2.0)


@arm("gamma95_avg10k", "gamma95_avg", "a longer average: tau_avg 1e-4 (~10,000 updates)")
def _g90avg10k() -> experiments.ExperimentConfig:
    return _ddpg(ARMS["gamma95_avg"][2](), policy_average_tau=1e-4)


@arm("gamma95_avg_n3", "gamma95_avg", "3-step returns (DDPGConfig.n_step = 3)")
def _g90avg_n3() -> experiments.ExperimentConfig:
    return _ddpg(ARMS["gamma95_avg"][2](), n_step=3)


@arm("gamma95_avg_n5", "gamma95_avg", "5-step returns (DDPGConfig.n_step = 5, as D4PG)")
def _g90avg_n5() -> experiments.ExperimentConfig:
    return _ddpg(ARMS["gamma95_avg"][2](), n_step=5)


@arm(
    "gamma95_avg_roll",
    "gamma95_avg",
    "roll angle and rate in the observation (EnvConfig.observe_roll)",
)
def _g90avg_roll() -> experiments.ExperimentConfig:
    return _env(ARMS["gamma95_avg"][2](), observe_roll=True)


@arm("gamma95_avg_roll_p5", "gamma95_avg_roll", "failure reward -5 instead of -1")
def _g90avg_roll_p5() -> experiments.ExperimentConfig:
    return _env(ARMS["gamma95_avg_roll"][2](), reward_unstable=-5.0)


@arm("gamma95_avg_roll_p3", "gamma95_avg_roll", "failure reward -3 instead of -1")
def _g90avg_roll_p3() -> experiments.ExperimentConfig:
    return _env(ARMS["gamma95_avg_roll"][2](), reward_unstable=-3.0)


@arm(
    "gamma95_avg_n3_roll",
    "gamma95_avg_n3",
    "roll angle and rate in the observation (EnvConfig.observe_roll)",
)
def _g90avg_n3_roll() -> experiments.ExperimentConfig:
    return _env(ARMS["gamma95_avg_n3"][2](), observe_roll=True)


@arm(
    "gamma98_avg_n3_roll",
    "gamma95_avg_n3_roll",
    "discount 0.98 instead of 0.95 (horizon 10 s, past the look-ahead: the straight-road bet)",
)
def _g98avg_n3_roll() -> experiments.ExperimentConfig:
    return _ddpg(ARMS["gamma95_avg_n3_roll"][2](), gamma=0.98)


@arm(
    "per_n3_roll",
    "gamma95_avg_n3_roll",
    "prioritised replay (Schaul et al. 2016): alpha 0.6, beta 0.4 -> 1 over the 90k updates",
)
def _per_n3_roll() -> experiments.ExperimentConfig:
    # The straight-road bet's transitions (fast on a straight, then the sharp curve after the
    # look-ahead) are rare in the buffer and badly predicted: replay them by TD error.
    return _ddpg(ARMS["gamma95_avg_n3_roll"][2](), replay_alpha=0.6, replay_beta0=0.4,
                 replay_beta_updates=90_000)  # fmt: skip


@arm(
    "lag_n3_roll",
    "gamma95_avg_n3_roll",
    "DDPG-Lagrangian: failures <= 0.005 per training episode (PID lambda: kp 10, ki 0.2)",
)
def _lag_n3_roll() -> experiments.ExperimentConfig:
    # The budget is on the *exploring* training episodes (noise 0.1 on a residual of
    # authority 2), which fail more often than the evaluated deterministic policy does.
    # Gains: the window's failure rate J_c moves in steps of 1/20; an error of 0.1 (the base
    # arm's exploring episodes fail 11-20 %) adds ki e = 0.02 to lambda per episode (~1 per
    # 50 episodes = 10k updates) and kp e = 1 at once; the toy loop of
    # tests/test_ddpg_lagrangian.py shows kp 10 damping ki 0.5's overshoot. kd = 0: the
    # derivative of a 20-episode window of 0/1 costs is +-1/20 noise.
    return _ddpg(
        ARMS["gamma95_avg_n3_roll"][2](),
        cost_budget=0.005,
        lagrangian_kp=10.0,
        lagrangian_ki=0.2,
        lagrangian_kd=0.0,
        lagrangian_window=20,
    )


@arm(
    "idvod_n3_roll",
    "gamma95_avg_n3_roll",
    "REVO+A's prior the identified VOD (VODConfig.identified()); speeds still vs the paper VOD",
)
def _idvod_n3_roll() -> experiments.ExperimentConfig:
    return _over_identified_vod(ARMS["gamma95_avg_n3_roll"][2]())


@arm(
    "idvod_lag_n3_roll",
    "idvod_n3_roll",
    "DDPG-Lagrangian as in lag_n3_roll (budget 0.005, PID kp 10, ki 0.2) over the identified VOD",
)
def _idvod_lag_n3_roll() -> experiments.ExperimentConfig:
    # Over the identified VOD REVO+A's median failures pass 5 % at 2 of 19 checkpoints of
    # the identified_prior run: does the constraint keep it safe while it learns, as over
    # the paper's VOD?
    return _over_identified_vod(ARMS["lag_n3_roll"][2]())


@arm(
    "idvod_n3",
    "gamma95_avg_n3",
    "REVO+A's prior the identified VOD (paper observation); speeds still vs the paper VOD",
)
def _idvod_n3() -> experiments.ExperimentConfig:
    return _over_identified_vod(ARMS["gamma95_avg_n3"][2]())


@arm(
    "lag_i_n3_roll",
    "lag_n3_roll",
    "the plain integral multiplier (kp 0: gradient ascent on lambda, lr 0.2)",
)
def _lag_i_n3_roll() -> experiments.ExperimentConfig:
    return _ddpg(ARMS["lag_n3_roll"][2](), lagrangian_kp=0.0)


@arm("lag03_n3_roll", "lag_n3_roll", "a looser budget: 0.03 failures per training episode")
def _lag03_n3_roll() -> experiments.ExperimentConfig:
    return _ddpg(ARMS["lag_n3_roll"][2](), cost_budget=0.03)


@arm("sigma05", "authority2", "exploration noise std 0.05 instead of 0.1")
def _a4() -> experiments.ExperimentConfig:
    return _ddpg(ARMS["authority2"][2](), noise_sigma=0.05)


@arm("ups1", "authority2", "1 update per env step (2x the env steps for the same updates)")
def _a5() -> experiments.ExperimentConfig:
    return _ddpg(ARMS["authority2"][2](), updates_per_step=1)


def run(arm_name: str, method: str, seed: int, out: Path, updates: int | None = None) -> dict:
    cfg = ARMS[arm_name][2]()
    if updates is not None:  # a shorter smoke run
        cfg = replace(cfg, updates=updates, eval_every=updates)
    run_dir = out / arm_name / f"{method}_seed{seed}"
    run_dir.mkdir(parents=True, exist_ok=True)
    write_json(run_dir / "config.json", cfg.to_dict())
    paths = evaluation_paths(cfg.eval_paths, cfg.eval_seed, cfg.env)
    # The baseline VOD (the paper's, also when REVO+A's prior is another: cfg.baseline_vod).
    vod = experiments.summarise(evaluate(None, "vod", paths, cfg.baseline_env()))
    t0 = time.perf_counter()
    rows = experiments.train_run(run_dir, method, seed, cfg, vod["avg_speed"], paths)
    wall = time.perf_counter() - t0
    seed_best, updates = experiments.best_checkpoint({seed: rows})
    agent = experiments.load_policy(run_dir, method, updates, cfg)
    held = evaluation_paths(HELD_OUT_PATHS, HELD_OUT_SEED, cfg.env)
    vod_held = evaluate(None, "vod", held, cfg.baseline_env())
    res = evaluate(experiments.policy_fn(agent), method, held, cfg.env)
    vod_speed = float(np.mean(vod_held["avg_speed"][vod_held["success"]]))
    last = load_agent(run_dir / "latest.pt")
    lengths = np.asarray(last.train_state.episode_lengths)
    result = {
        "arm": arm_name,
        "method": method,
        "seed": seed,
        "best_updates": updates,
        "best_on_selection": next(r for r in rows if r["updates"] == updates),
        "held_out": experiments.summarise(res, vod_speed),
        "vod_held_out_failure_rate": float(1 - vod_held["success"].mean()),
        # Training episodes ended early = failures (exploration on, warm-up included).
        "train_episode_failure_rate": float(np.mean(lengths < cfg.env.episode_steps)),
        "curve": [(r["updates"], r["norm_speed"], r["failure_rate"]) for r in rows],
        "wall_s": wall,
    }
    if getattr(last, "multiplier", None) is not None:  # DDPG-Lagrangian: lambda per episode
        hist = np.asarray(last.multiplier.history).reshape(-1, 3)
        result["lagrangian"] = {
            "updates": hist[:, 0].astype(int).tolist(),
            "window_failure_rate": hist[:, 1].tolist(),
            "lambda": hist[:, 2].tolist(),
            # lambda at each checkpoint: the value after the last episode before it
            "lambda_at_checkpoints": [
                (r["updates"], float(hist[hist[:, 0] <= r["updates"], 2][-1:].sum())) for r in rows
            ],
        }
    write_json(run_dir / "ablation.json", result)
    write_arm_csv(out, arm_name)
    return result


# One row per checkpoint; the columns after `best` are set on the best checkpoint's row only.
CSV_FIELDS = (
    "method", "seed", "updates", "avg_speed", "norm_speed", "failure_rate", "failures",
    "return", "lambda", "best", "held_out_avg_speed", "held_out_norm_speed",
    "held_out_failure_rate", "held_out_failures", "vod_held_out_failure_rate",
    "train_episode_failure_rate", "lambda_max", "wall_s",
)  # fmt: skip


def run_rows(run_dir: Path) -> list[dict]:
    """The CSV rows of one finished run: its metrics.csv, and its ablation.json's results."""
    r = json.loads((run_dir / "ablation.json").read_text())
    lag = r.get("lagrangian")
    lam = {int(u): v for u, v in lag["lambda_at_checkpoints"]} if lag else {}
    rows = []
    with (run_dir / "metrics.csv").open(newline="") as f:
        for m in csv.DictReader(f):
            u = int(m["updates"])
            row = {"method": r["method"], "seed": r["seed"], **m, "lambda": lam.get(u, "")}
            row["best"] = int(u == r["best_updates"])
            if row["best"]:
                held = r["held_out"]
                row.update({f"held_out_{k}": held[k] for k in ("avg_speed", "norm_speed")})
                row.update({f"held_out_{k}": held[k] for k in ("failure_rate", "failures")})
                row["vod_held_out_failure_rate"] = r["vod_held_out_failure_rate"]
                row["train_episode_failure_rate"] = r["train_episode_failure_rate"]
                row["lambda_max"] = max(lag["lambda"]) if lag else ""
                row["wall_s"] = r["wall_s"]
            rows.append(row)
    return rows


def write_arm_csv(out: Path, arm_name: str) -> Path:
    """`out/<arm>.csv` from every finished run under `out/<arm>/`."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, CSV_FIELDS, restval="", lineterminator="\n")
    writer.writeheader()
    for f in sorted((out / arm_name).glob("*/ablation.json")):
        writer.writerows(run_rows(f.parent))
    path = out / f"{arm_name}.csv"
    atomic_write_text(path, buf.getvalue())
    return path


def read_arm_csv(path: Path) -> list[dict]:
    """The best checkpoint's row of every run in an arm's CSV, in the file's order."""
    with path.open(newline="") as f:
        return [r for r in csv.DictReader(f) if r["best"] == "1"]


def table(out: Path) -> str:
    lines = [
        "| arm | change | method | seeds | held-out speed vs VOD, median (range) "
        "| held-out failures, median (max) | train-episode failures | best updates |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, (_, change, _) in ARMS.items():
        if not (out / f"{name}.csv").exists():
            continue
        by_method: dict[str, list[dict]] = {}
        for r in read_arm_csv(out / f"{name}.csv"):
            by_method.setdefault(r["method"], []).append(r)
        for method, rs in by_method.items():
            sp = [float(r["held_out_norm_speed"]) for r in rs]
            fr = [float(r["held_out_failure_rate"]) for r in rs]
            tr = [float(r["train_episode_failure_rate"]) for r in rs]
            lines.append(
                f"| {name} | {change} | {method} | {len(rs)} "
                f"| {np.median(sp):.3f} ({min(sp):.3f}-{max(sp):.3f}) "
                f"| {np.median(fr):.1%} ({max(fr):.1%}) | {np.median(tr):.0%} "
                f"| {', '.join(r['updates'] for r in rs)} |"
            )
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--arm", choices=sorted(ARMS))
    ap.add_argument("--method", default="revo+a", choices=experiments.LEARNERS)
    ap.add_argument("--seed", type=int, nargs="+", default=[0])
    ap.add_argument("--out", type=Path, default=Path("runs/ablation"))
    ap.add_argument("--updates", type=int, help="override the arm's updates (smoke runs)")
    ap.add_argument("--table", type=Path, metavar="OUT", help="print the table of OUT and exit")
    args = ap.parse_args()
    if args.table:
        print(table(args.table))
        return
    if args.arm is None:
        ap.error("--arm is required (or --table)")
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    for seed in args.seed:
        r = run(args.arm, args.method, seed, args.out, args.updates)
        h = r["held_out"]
        print(
            f"{args.arm} {args.method} seed {seed}: best {r['best_updates']} updates, held-out "
            f"{h['norm_speed']:.3f}x VOD, {h['failure_rate']:.1%} failures; train episodes "
            f"failed {r['train_episode_failure_rate']:.0%}; {r['wall_s']:.0f} s",
            flush=True,
        )


if __name__ == "__main__":
    main()
