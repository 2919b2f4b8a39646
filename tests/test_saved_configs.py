"""Saved configs are in today's format: what the package ships holds every field of
`ExperimentConfig.to_dict()` and nothing else, and a run directory of an older revo_lite
(a retired field in its config.json) is refused with one line that says what to do."""

from __future__ import annotations

import json

import pytest

from revo_lite.cli import main
from revo_lite.core.files import load_torch, write_json
from revo_lite.experiments.config import ExperimentConfig, unknown_fields
from revo_lite.experiments.rundir import LOCK_NAME
from revo_lite.experiments.shipped import FOLDER, RESULTS

SHIPPED_CONFIGS = sorted(RESULTS.glob("*/config.json"))
SHIPPED_POLICIES = sorted(FOLDER.glob("*.pt"))


def test_the_package_ships_configs_to_check():
    assert len(SHIPPED_CONFIGS) >= 4 and len(SHIPPED_POLICIES) >= 8


@pytest.mark.parametrize("path", SHIPPED_CONFIGS + SHIPPED_POLICIES, ids=lambda p: p.name)
def test_a_shipped_config_holds_exactly_todays_fields(path):
    if path.suffix == ".json":
        config = json.loads(path.read_text())["config"]
    else:
        config = load_torch(path)["config"]
    assert unknown_fields(config, ExperimentConfig) == []
    assert ExperimentConfig.from_dict(config).to_dict() == config  # none missing either


def test_unknown_fields_names_them_at_every_depth():
    config = ExperimentConfig.smoke().to_dict()
    config["ddpg"]["eval_every"] = 1000  # retired: train()'s argument now
    config["env"]["vod"]["control_dt_s"] = 0.2  # retired: VOD follows EnvConfig.control_dt_s
    config["colour"] = "red"
    assert unknown_fields(config, ExperimentConfig) == [
        "ddpg.eval_every",
        "env.vod.control_dt_s",
        "colour",
    ]


def test_an_old_run_directory_is_refused_with_one_line_saying_to_run_it_again(tmp_path, capsys):
    config = ExperimentConfig.smoke().to_dict()
    config["ddpg"]["eval_every"] = 1000
    config["env"]["vod"]["control_dt_s"] = 0.2
    old = tmp_path / "old_run"
    old.mkdir()
    write_json(old / "config.json", {"config": config, "version": "0.1.0", "git_commit": "d79ed27"})
    before = sorted(tmp_path.rglob("*"))
    assert main(["report", str(old)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1
    assert "written by revo_lite 0.1.0 (commit d79ed27)" in err
    assert "ddpg.eval_every, env.vod.control_dt_s" in err
    assert "run the experiment again with this version" in err
    # nothing written (but the run directory's lock file, which every command takes)
    assert sorted(p for p in tmp_path.rglob("*") if p.name != LOCK_NAME) == before
