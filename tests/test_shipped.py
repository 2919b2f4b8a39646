"""The shipped policies: they load with one call and keep their numbers on fresh paths."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import revo_lite
from revo_lite import experiments


# Measured at shipping (the gamma95_avg_n3_roll protocol's picks): REVO and REVO+A, the 270k
# run's picks, 1.124x VOD at 0.1 % failures and 1.112x at 0.4 % on 1000 fresh paths of seed
# 1,003,000 (VOD 0.6 %); REVO+F, the pick of the run with its seeds trained together, 1.094x
# at 0.2 % on 1000 fresh paths (seed 1,004,000; VOD 0.2 %). On the 100 paths below (seed 5):
# REVO 1.114x, REVO+A 1.104x (1 failure), REVO+F 1.086x, VOD no failures. The speed bars
# leave room for the noise of 100 paths but would catch a policy that lost its edge (the
# picks they replaced, REVO 1.058x, REVO+A 1.069x and REVO+F 1.050x here, fail theirs).
# The failure bar, VOD's failures + 1, has no room left for REVO+A: its 1 failure here (0.4 %
# on 1000 paths) uses it, and one more failure fails the test.
@pytest.mark.parametrize("method, min_ratio", [("revo+a", 1.08), ("revo", 1.08), ("revo+f", 1.07)])
def test_a_shipped_policy_keeps_its_edge_over_vod_on_fresh_paths(method, min_ratio):
    policy = revo_lite.pretrained(method)
    assert policy.env_config.revo_a_authority == 2.0 and policy.env_config.observe_roll
    paths = revo_lite.evaluation_paths(100, seed=5, config=policy.env_config)
    ours = revo_lite.evaluate(policy, method, paths, policy.env_config)
    vod = revo_lite.evaluate(None, "vod", paths, policy.env_config)
    ratio = ours["avg_speed"][ours["success"]].mean() / vod["avg_speed"][vod["success"]].mean()
    assert ratio >= min_ratio, ratio
    assert (~ours["success"]).sum() <= (~vod["success"]).sum() + 1


def test_a_method_without_a_shipped_policy_is_a_clear_error():
    shipped = "shipped: revo, revo\\+a, revo\\+f"
    with pytest.raises(
        ValueError, match=f"no pretrained 'vod' policy over the paper VOD; {shipped}"
    ):
        revo_lite.pretrained("vod")
    with pytest.raises(ValueError, match="unknown method"):
        revo_lite.pretrained("sac")


def test_the_shipped_policy_acts_on_one_or_many_observations():
    policy = revo_lite.pretrained("revo+a")
    obs = np.zeros((3, policy.obs_size), np.float32)
    assert policy(obs).shape == (3, 1) and np.all(np.abs(policy(obs)) <= 1)
    assert policy(obs[0]).shape == (1,)


def test_observations_of_another_environment_are_a_clear_error():
    policy = revo_lite.pretrained("revo+a")
    with pytest.raises(ValueError, match="evaluate it on its own environment"):
        policy(np.zeros((3, policy.obs_size + 2), np.float32))


def test_the_command_line_offers_every_preset():
    from revo_lite.cli import build_parser
    from revo_lite.experiments import ExperimentConfig

    # every classmethod that builds an ExperimentConfig from nothing is a preset, and named
    built = {
        name
        for name, attr in vars(ExperimentConfig).items()
        if isinstance(attr, classmethod) and name not in ("preset_named", "from_dict")
    }
    assert set(ExperimentConfig.PRESETS) == built
    assert all(ExperimentConfig.preset_named(n).preset == n for n in ExperimentConfig.PRESETS)
    parser = build_parser()
    for name in ExperimentConfig.PRESETS:
        assert parser.parse_args(["reproduce", "--preset", name, "--out", "x"]).preset == name
        train = ["train", "--method", "revo", "--preset", name, "--out", "x"]
        assert parser.parse_args(train).preset == name
    assert ExperimentConfig.preset_named("gamma95").ddpg.gamma == 0.95
    # gamma95_avg is gamma95 plus the averaged evaluation actor, nothing else
    averaged = ExperimentConfig.preset_named("gamma95_avg")
    assert averaged.ddpg.policy_average_tau == 2e-4
    assert replace(averaged.ddpg, policy_average_tau=0.0) == ExperimentConfig.gamma95().ddpg
    assert replace(averaged, preset="gamma95", ddpg=ExperimentConfig.gamma95().ddpg) == (
        ExperimentConfig.gamma95()
    )
    # gamma95_avg_n3 is gamma95_avg plus 3-step returns, nothing else
    n3 = ExperimentConfig.preset_named("gamma95_avg_n3")
    assert replace(n3, preset="gamma95_avg", ddpg=replace(n3.ddpg, n_step=1)) == averaged
    # gamma95_avg_n3_roll is gamma95_avg_n3 plus the roll state in the observation, nothing else
    rolled = ExperimentConfig.preset_named("gamma95_avg_n3_roll")
    assert rolled.env.observe_roll and not n3.env.observe_roll
    assert (
        replace(rolled, preset="gamma95_avg_n3", env=replace(rolled.env, observe_roll=False)) == n3
    )


SHIPPED_RUNS = ["gamma95_avg_n3_roll", "gamma95_avg_n3", "gamma95_avg", "identified_prior"]


@pytest.mark.parametrize("preset", SHIPPED_RUNS)
def test_a_shipped_full_run_holds_every_curve_of_5_seeds(preset):
    out = experiments.shipped_results(preset)
    cfg = experiments.load_config(out)
    assert (cfg.preset, cfg.seeds, cfg.updates) == (preset, (0, 1, 2, 3, 4), 90_000)
    for key in ("norm_speed", "failure_rate"):
        curves = experiments.learning_curves(out, cfg, key)
        assert set(curves) == {"revo", "revo+a", "revo+f"}
        for updates, values in curves.values():
            assert values.shape == (5, 19) and updates[-1] == 90_000


# shipped results folder -> (prior, observation, the methods whose policy is its pick). REVO's
# pick at the paper's observation failed on 1.1 % of its 1000 new episodes; REVO uses no
# prior, so there is no REVO over the identified VOD; REVO and REVO+A at the roll observation
# are picks of the 270k run (each beat its 90k pick on a fresh set), REVO+F of the 90k run
# whose seeds trained together (it beat the one-seed-at-a-time run's pick on a fresh set).
PICKED_FROM = {
    "gamma95_avg_n3_roll_batched": ("paper", "roll", {"revo+f"}),
    "gamma95_avg_n3_roll_270k": ("paper", "roll", {"revo", "revo+a"}),
    "gamma95_avg_n3": ("paper", "paper", {"revo+a", "revo+f"}),
    "identified_prior": ("identified", "roll", {"revo+a", "revo+f"}),
}


@pytest.mark.parametrize("folder", PICKED_FROM)
def test_the_shipped_policies_are_the_rule_picks_of_their_run(folder):
    prior, observation, methods = PICKED_FROM[folder]
    out = experiments.shipped_results(folder)
    cfg = experiments.load_config(out)
    assert cfg.env.observe_roll == (observation == "roll")
    best = experiments.best_checkpoints(out, cfg.methods, cfg.seeds)
    files = experiments.shipped.FILES
    for method in methods:
        seed, updates = best[method]
        assert files[method, prior, observation] == (
            f"{method.replace('+', '_')}_{cfg.preset}_seed{seed}_{updates}.pt"
        )


def test_every_current_policy_is_the_pick_of_one_shipped_run():
    picked = [(m, p, o) for p, o, methods in PICKED_FROM.values() for m in methods]
    assert sorted(picked) == sorted(experiments.shipped.FILES)


@pytest.mark.parametrize("method", ["revo+a", "revo+f"])
def test_a_policy_at_the_papers_observation_sees_no_roll_state_and_beats_vod(method):
    policy = revo_lite.pretrained(method, observation="paper")
    assert not policy.env_config.observe_roll and policy.obs_size == 51 + (method == "revo+f")
    paths = revo_lite.evaluation_paths(100, seed=5, config=policy.env_config)
    ours = revo_lite.evaluate(policy, method, paths, policy.env_config)
    vod = revo_lite.evaluate(None, "vod", paths, policy.env_config)
    ratio = ours["avg_speed"][ours["success"]].mean() / vod["avg_speed"][vod["success"]].mean()
    # 1.042x (REVO+A) and 1.023x (REVO+F) on their run's 1000 new episodes
    assert ratio > 1.0, ratio
    assert (~ours["success"]).sum() <= (~vod["success"]).sum() + 1


def test_without_an_observation_pretrained_gives_the_faster_one():
    assert revo_lite.pretrained("revo+a").env_config.observe_roll
    assert revo_lite.pretrained("revo+a", observation="roll").source == (
        revo_lite.pretrained("revo+a").source
    )
    with pytest.raises(
        ValueError,
        match="no pretrained 'revo' policy over the paper VOD at the paper observation; "
        "shipped: revo\\+a, revo\\+f",
    ):
        revo_lite.pretrained("revo", observation="paper")
    with pytest.raises(ValueError, match="unknown observation"):
        revo_lite.pretrained("revo+a", observation="lidar")


def test_pip_installs_every_shipped_file():
    """pyproject's package-data globs cover everything under revo_lite/shipped/."""
    from pathlib import Path

    import tomllib

    root = Path(revo_lite.__file__).parent
    data = tomllib.loads((root.parent / "pyproject.toml").read_text())
    globs = data["tool"]["setuptools"]["package-data"]["revo_lite"]
    covered = {p for g in globs for p in root.glob(g)}
    files = {p for p in (root / "shipped").rglob("*") if p.is_file()}
    assert files and files <= covered, sorted(str(p) for p in files - covered)


@pytest.mark.parametrize("preset", SHIPPED_RUNS)
def test_the_presets_are_still_the_configs_of_the_shipped_runs(preset):
    """Presets must not drift from the runs behind the shipped results."""
    cfg = experiments.load_config(experiments.shipped_results(preset))
    assert cfg == experiments.ExperimentConfig.preset_named(preset)


def test_the_shipped_270k_run_is_the_final_preset_with_3x_the_updates_and_every_curve():
    """benchmarks/studies/sweep_270k.json: `gamma95_avg_n3_roll` with updates = 270,000."""
    out = experiments.shipped_results("gamma95_avg_n3_roll_270k")
    cfg = experiments.load_config(out)
    base = experiments.ExperimentConfig.preset_named("gamma95_avg_n3_roll")
    assert set(cfg.methods) == set(base.methods)  # the sweep trains REVO+A last
    assert cfg == replace(base, updates=270_000, methods=cfg.methods)
    for key in ("norm_speed", "failure_rate"):
        curves = experiments.learning_curves(out, cfg, key)
        assert set(curves) == {"revo", "revo+a", "revo+f"}
        for updates, values in curves.values():
            assert values.shape == (5, 55) and updates[-1] == 270_000


# Measured at shipping, on 1000 fresh paths (seed 913,000, fixed before the identified_prior
# run; the paper VOD 0.3 %): REVO+A 1.128x at 0.0 %, REVO+F 1.103x at 0.5 %. 60 paths vary by
# about 1 %: the bars would catch a stack that fell back to its prior (the identified VOD
# alone: 1.102x) by much or lost its safety.
@pytest.mark.parametrize("method, min_ratio", [("revo+a", 1.09), ("revo+f", 1.06)])
def test_a_stack_over_the_identified_vod_beats_the_paper_vod_on_fresh_paths(method, min_ratio):
    from revo_lite import evaluate, evaluation_paths, pretrained
    from revo_lite.experiments import summarise
    from revo_lite.vod import VODConfig

    policy = pretrained(method, prior="identified")
    assert policy.env_config.vod == VODConfig.identified()  # it acts over its own prior
    paths = evaluation_paths(60, seed=929_000, config=policy.env_config)  # used nowhere else
    paper = replace(policy.env_config, vod=VODConfig())
    vod = summarise(evaluate(None, "vod", paths, paper))
    ours = summarise(evaluate(policy, method, paths, policy.env_config), vod["avg_speed"])
    assert ours["norm_speed"] > min_ratio and ours["failure_rate"] <= 1 / 60


def test_a_retired_pick_still_loads_by_its_file_name():
    from revo_lite.experiments import load_shipped, pretrained
    from revo_lite.experiments.shipped import FILES, RETIRED, shipped_policies

    listed = {row["file"]: row["current"] for row in shipped_policies()}
    assert listed == {f: True for f in FILES.values()} | {f: False for f in RETIRED}
    for file, (method, prior, observation) in RETIRED.items():
        old = load_shipped(file)
        new = pretrained(method, prior, observation)
        assert old.method == method and old.source != new.source
        obs = np.zeros((2, old.obs_size), np.float32)
        assert not np.array_equal(old(obs), new(obs))  # another actor, same interface
    with pytest.raises(ValueError, match="no shipped policy file 'best.pt'; shipped: revo_a_"):
        load_shipped("best.pt")


def test_an_unknown_prior_or_a_missing_stack_is_a_value_error():
    from revo_lite import pretrained

    with pytest.raises(ValueError, match="unknown prior"):
        pretrained("revo+a", prior="oracle")
    with pytest.raises(ValueError, match="no pretrained 'revo' policy over the identified"):
        pretrained("revo", prior="identified")


def _crafted(saved: dict, damage: str):
    """A shipped file's contents, damaged as `damage` says (None: truncated bytes)."""
    import torch

    if damage == "wrong shapes":
        return saved | {"actor": {k: torch.zeros(3, 3) for k in saved["actor"]}}
    if damage == "no actor":
        return {k: v for k, v in saved.items() if k != "actor"}
    if damage == "a foreign config":
        return saved | {"config": {"ddpg": {"hidden_sizes": "wide"}}}
    if damage == "not a dict":
        return [1, 2, 3]
    return None


@pytest.mark.parametrize(
    "damage", ["wrong shapes", "no actor", "a foreign config", "not a dict", "truncated"]
)
def test_a_damaged_shipped_file_is_one_value_error_naming_it_and_saying_reinstall(
    damage, tmp_path, monkeypatch
):
    import torch

    from revo_lite.experiments import shipped

    name = shipped.FILES["revo+a", "paper", "paper"]
    original = shipped.FOLDER / name
    target = tmp_path / name
    crafted = _crafted(torch.load(original, weights_only=True), damage)
    if crafted is None:
        target.write_bytes(original.read_bytes()[:300])
    else:
        torch.save(crafted, target)
    monkeypatch.setattr(shipped, "FOLDER", tmp_path)
    with pytest.raises(ValueError) as caught:
        shipped.load_shipped(name)
    message = str(caught.value)
    assert name in message and "\n" not in message
    assert "reinstall" in message and "--resume" not in message


def test_the_batched_run_is_the_preset_and_the_first_90k_of_the_270k_run_byte_for_byte():
    """`reproduce --preset gamma95_avg_n3_roll --jobs 2` with each method's seeds trained
    together (REVO+F's pick ships from it) wrote the metrics that the 270k sweep wrote up to
    90k: the same seeds give the same runs however long they go on."""
    batched = experiments.shipped_results("gamma95_avg_n3_roll_batched")
    long_run = experiments.shipped_results("gamma95_avg_n3_roll_270k")
    assert experiments.load_config(batched) == (
        experiments.ExperimentConfig.preset_named("gamma95_avg_n3_roll")
    )
    runs = sorted(p.name for p in (batched / "runs").iterdir())
    assert len(runs) == 15
    for run in runs:
        mine = (batched / "runs" / run / "metrics.csv").read_text().splitlines()
        theirs = (long_run / "runs" / run / "metrics.csv").read_text().splitlines()
        assert len(mine) == 20 and mine == theirs[:20], run
