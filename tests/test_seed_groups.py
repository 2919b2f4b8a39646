"""The seeds of one method trained together in the protocol (``protocol.train_runs``): each
seed's run directory gets the files a run of its own writes, byte for byte; a group killed
while it checkpoints resumes to the same files; a seed whose files are damaged fails alone;
``reproduce`` and ``sweep`` make one job per method with its unfinished seeds."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from revo_lite.ddpg import DDPG, make_agent
from revo_lite.env import evaluate, evaluation_paths, make_env
from revo_lite.experiments import ExperimentConfig, pending_train_jobs, read_metrics
from revo_lite.experiments.protocol import (
    RunsFailed,
    evaluate_seeds,
    train_run,
    train_runs,
    vod_baseline,
)
from revo_lite.experiments.rundir import run_dir

CFG = replace(ExperimentConfig.smoke(), updates=200, eval_every=100, eval_paths=10,
              ddpg=replace(ExperimentConfig.smoke().ddpg, warmup_steps=64))  # fmt: skip
METHOD, SEEDS = "revo+a", [0, 1, 2]


def run_files(folder: Path) -> dict[str, object]:
    """Every file of a run directory: bytes, or for .pt files the tensors they hold."""
    out = {}
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        name = str(path.relative_to(folder))
        pt = path.suffix == ".pt"
        out[name] = torch.load(path, weights_only=True) if pt else path.read_bytes()
    return out


def assert_same_files(a: Path, b: Path) -> None:
    fa, fb = run_files(a), run_files(b)
    assert fa.keys() == fb.keys()
    for name in fa:
        assert same(fa[name], fb[name]), name


def same(x, y) -> bool:
    if isinstance(x, dict):
        return x.keys() == y.keys() and all(same(x[k], y[k]) for k in x)
    if isinstance(x, list | tuple):
        return len(x) == len(y) and all(same(u, v) for u, v in zip(x, y, strict=True))
    if isinstance(x, torch.Tensor):
        nan = x.isnan() & y.isnan() if x.is_floating_point() else torch.zeros_like(x, dtype=bool)
        return x.shape == y.shape and bool(((x == y) | nan).all())
    return x == y or (x != x and y != y)


def group(out: Path, seeds=SEEDS) -> list[list[dict]]:
    paths = evaluation_paths(CFG.eval_paths, CFG.eval_seed, CFG.env)
    vod = vod_baseline(out, CFG, paths)
    return train_runs([run_dir(out, METHOD, s) for s in seeds], METHOD, list(seeds), CFG,
                      vod["avg_speed"], paths)  # fmt: skip


@pytest.fixture(scope="module")
def alone(tmp_path_factory) -> Path:
    """Each seed trained by itself (`train_run`), in one run directory."""
    out = tmp_path_factory.mktemp("alone")
    paths = evaluation_paths(CFG.eval_paths, CFG.eval_seed, CFG.env)
    vod = vod_baseline(out, CFG, paths)
    for seed in SEEDS:
        train_run(run_dir(out, METHOD, seed), METHOD, seed, CFG, vod["avg_speed"], paths)
    return out


def test_each_seed_of_a_group_writes_the_files_of_a_run_of_its_own(alone, tmp_path):
    rows = group(tmp_path)
    assert [[r["updates"] for r in seed_rows] for seed_rows in rows] == [[0, 100, 200]] * 3
    for seed in SEEDS:
        assert_same_files(run_dir(alone, METHOD, seed), run_dir(tmp_path, METHOD, seed))


def test_a_group_killed_while_it_checkpoints_resumes_to_the_same_files(
    alone, tmp_path, monkeypatch
):
    """Killed after seed 0's checkpoint at 100 updates, before seed 1's: seed 0 continues
    from its previous one (at 0), with the others, to the same files."""
    saves = {"n": 0}
    original = DDPG.save

    def save_then_die(self, path, member=0):
        original(self, path, member)
        saves["n"] += 1
        if saves["n"] == len(SEEDS) + 1:  # the first save of the checkpoint at 100 updates
            raise KeyboardInterrupt

    monkeypatch.setattr(DDPG, "save", save_then_die)
    with pytest.raises(KeyboardInterrupt):
        group(tmp_path)
    monkeypatch.setattr(DDPG, "save", original)
    counts = [len(read_metrics(run_dir(tmp_path, METHOD, s) / "metrics.csv")) for s in SEEDS]
    assert counts == [2, 1, 1]  # seed 0 is one checkpoint ahead
    group(tmp_path)
    for seed in SEEDS:
        assert_same_files(run_dir(alone, METHOD, seed), run_dir(tmp_path, METHOD, seed))


def test_a_seed_whose_checkpoints_are_damaged_fails_alone(alone, tmp_path):
    """Seeds 0 and 2 train on; RunsFailed names seed 1 only."""
    group(tmp_path, seeds=[1])  # a finished seed 1 ...
    folder = run_dir(tmp_path, METHOD, 1)
    (folder / "done").unlink()  # ... made unfinished, its checkpoints damaged
    for name in ("latest.pt", "previous.pt"):
        (folder / name).write_bytes(b"not a checkpoint")
    with pytest.raises(RunsFailed, match="latest.pt") as failed:
        group(tmp_path)
    assert failed.value.runs == ["revo+a seed 1"]
    for seed in (0, 2):
        assert (run_dir(tmp_path, METHOD, seed) / "done").exists()
        assert_same_files(run_dir(alone, METHOD, seed), run_dir(tmp_path, METHOD, seed))


def test_the_jobs_are_one_per_method_with_its_unfinished_seeds(tmp_path):
    cfg = replace(CFG, methods=("revo", "revo+a"), seeds=tuple(SEEDS))
    for seed in (0, 2):  # revo+a seeds 0 and 2 finished
        folder = run_dir(tmp_path, "revo+a", seed)
        folder.mkdir(parents=True)
        (folder / "done").write_text("200\n")
    jobs = pending_train_jobs(tmp_path, cfg)
    assert [(job.method, job.seeds) for job in jobs] == [("revo", (0, 1, 2)), ("revo+a", (1,))]
    assert [job.name for job in jobs] == ["revo seeds 0, 1, 2", "revo+a seed 1"]
    several = pending_train_jobs(tmp_path, replace(cfg, n_envs=4, ddpg=replace(
        cfg.ddpg, noise="gaussian")))  # fmt: skip
    assert [job.seeds for job in several] == [(0,), (1,), (2,), (1,)]  # N vehicles: one by one


@pytest.mark.parametrize("n_paths", [2, 12])
def test_the_seeds_evaluated_in_one_batch_get_their_own_evaluations_bitwise(n_paths):
    """K x P vehicles in one simulator, one forward of the stacked actors per step (P >= 8;
    seed by seed below): each seed's speeds, failures and returns are those it gets alone."""
    agent = make_agent(CFG.ddpg, make_env(METHOD, CFG.env), seed=(4, 5, 6))
    with torch.no_grad():  # actors away from their near-zero initial outputs
        for p in agent.policy_actor.parameters():
            p.mul_(60.0)
    paths = evaluation_paths(n_paths, CFG.eval_seed, CFG.env)
    together = evaluate_seeds(agent, METHOD, paths, CFG.env)
    for k in range(3):
        alone = evaluate(agent.member_policy(k), METHOD, paths, CFG.env)
        assert together[k].keys() == alone.keys()
        for key, value in alone.items():
            assert np.array_equal(together[k][key], value), (k, key)
    speeds = [r["avg_speed"] for r in together]
    assert not np.array_equal(speeds[0], speeds[1])  # the seeds do drive differently
