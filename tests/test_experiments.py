"""The experiment protocol through the CLI: tiny runs, resume, report, bad input."""

import contextlib
import json
from dataclasses import replace

import numpy as np
import pytest
from experiment_helpers import TINY_PROTOCOL

from revo_lite import experiments
from revo_lite.cli import main
from revo_lite.core.files import read_json, write_json
from revo_lite.ddpg import DDPG
from revo_lite.experiments.errors import JobsFailed
from revo_lite.experiments.jobs import TrainJob, run_job
from revo_lite.experiments.runner import reproduce

TINY = [
    "--preset",
    "smoke",
    "--updates",
    "200",
    "--eval-every",
    "100",
    "--eval-paths",
    "2",
    "--quiet",
]


def train(out, *extra):
    return main(["train", "--method", "revo+a", "--seed", "0", "--out", str(out), *TINY, *extra])


def test_tiny_training_run_through_the_cli(tmp_path, capsys):
    out = tmp_path / "run"
    assert train(out) == 0
    meta = json.loads((out / "config.json").read_text())
    assert meta["version"] and meta["git_commit"]
    metrics = out / "runs" / "revo+a_seed0" / "metrics.csv"
    rows = experiments.read_metrics(metrics)
    assert [r["updates"] for r in rows] == [0, 100, 200]
    # The untrained REVO+A agent (outputs ~ +-3e-3) drives like VOD.
    assert rows[0]["norm_speed"] == pytest.approx(1.0, abs=0.01)
    for name in ("fig5_velocity.png", "fig6_failures.png"):
        assert (out / "figures" / name).stat().st_size > 5000
    assert "summary written" in capsys.readouterr().out
    # Re-running a finished run is skipped (same metrics, no error).
    text = metrics.read_text()
    assert train(out) == 0
    assert metrics.read_text() == text
    # evaluate: best checkpoint on new episodes.
    assert main(["evaluate", str(out), "--episodes", "3"]) == 0
    assert (out / "evaluation.json").exists()


def test_resume_after_interruption_gives_the_same_metrics(tmp_path, monkeypatch):
    assert train(tmp_path / "a") == 0
    saves = {"n": 0}
    original = DDPG.save

    def save_then_die(self, path, member=0):
        original(self, path, member)
        saves["n"] += 1
        if saves["n"] == 2:  # after the checkpoint at 100 updates
            raise KeyboardInterrupt

    monkeypatch.setattr(DDPG, "save", save_then_die)
    assert train(tmp_path / "b") == 130
    monkeypatch.setattr(DDPG, "save", original)
    partial = experiments.read_metrics(tmp_path / "b" / "runs" / "revo+a_seed0" / "metrics.csv")
    assert [r["updates"] for r in partial] == [0, 100]
    assert train(tmp_path / "b") == 2  # unfinished: needs --resume
    assert train(tmp_path / "b", "--resume") == 0
    a = (tmp_path / "a" / "runs" / "revo+a_seed0" / "metrics.csv").read_text()
    b = (tmp_path / "b" / "runs" / "revo+a_seed0" / "metrics.csv").read_text()
    assert a == b


def test_report_regenerates_identical_summaries(tmp_path):
    out = tmp_path / "run"
    assert train(out) == 0
    first = (out / "summary.md").read_text()
    (out / "summary.md").unlink()
    assert main(["report", str(out)]) == 0
    assert (out / "summary.md").read_text() == first


@pytest.mark.parametrize(
    "argv",
    [
        ["train", "--method", "ppo", "--out", "x"],
        ["train", "--method", "revo", "--updates", "-5", "--out", "x"],
        ["reproduce", "--preset", "huge", "--out", "x"],
    ],
)
def test_bad_arguments_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2


def test_bad_directories_exit_2_with_one_line(tmp_path, capsys):
    out = tmp_path / "run"
    assert train(out) == 0
    capsys.readouterr()
    other = ["train", "--method", "revo", "--seed", "0", "--out", str(out), *TINY]
    assert main(other) == 2  # a different configuration
    err = capsys.readouterr().err
    assert "different configuration" in err and len(err.strip().splitlines()) == 1
    assert main(["report", str(tmp_path / "nothing")]) == 2
    assert main(["evaluate", str(tmp_path / "nothing")]) == 2


def test_help_on_every_command():
    for cmd in ("train", "evaluate", "reproduce", "sweep", "report", "demo"):
        with pytest.raises(SystemExit) as exc:
            main([cmd, "--help"])
        assert exc.value.code == 0


def test_best_checkpoint_prefers_fast_among_safe():
    rows = {
        0: [
            {"updates": 0, "norm_speed": 1.0, "failure_rate": 0.0},
            {"updates": 100, "norm_speed": 1.3, "failure_rate": 0.2},
        ],
        1: [{"updates": 100, "norm_speed": 1.1, "failure_rate": 0.01}],
    }
    assert experiments.best_checkpoint(rows) == (1, 100)


def test_best_checkpoint_counts_one_failure_in_100_as_1_percent():
    """1 - 99/100 is 0.010000000000000009 in floats: exactly 1 % must still qualify."""
    rows = {
        0: [
            {"updates": 0, "norm_speed": 1.0, "failure_rate": 0.0},
            {"updates": 5, "norm_speed": 1.03, "failure_rate": 1 - 99 / 100},
            {"updates": 10, "norm_speed": 1.05, "failure_rate": 1 - 98 / 100},
        ]
    }
    assert 1 - 99 / 100 > 0.01  # the float trap itself
    assert experiments.best_checkpoint(rows) == (0, 5)


def test_vod_itself_passes_the_quick_presets_checkpoint_rule_but_not_on_100_paths():
    """Why `quick` selects on 300 paths: on the protocol's first 100 VOD rolls on 2 (so the
    <= 1 % rule asks a REVO+A pick, built on VOD, to be safer than VOD), on 300 on 3."""
    from revo_lite.env import evaluate, evaluation_paths

    cfg = experiments.ExperimentConfig.quick()
    paths = evaluation_paths(cfg.eval_paths, cfg.eval_seed, cfg.env)
    failed = ~evaluate(None, "vod", paths, cfg.env)["success"]
    assert (cfg.eval_paths, failed[:100].sum(), failed.sum()) == (300, 2, 3)
    # a faster checkpoint failing where VOD fails, against a slower one that never fails
    for rate, pick in ((failed.mean(), 100), (failed[:100].mean(), 0)):
        rows = {
            0: [
                {"updates": 0, "norm_speed": 0.99, "failure_rate": 0.0},
                {"updates": 100, "norm_speed": 1.02, "failure_rate": float(rate)},
            ]
        }
        assert experiments.best_checkpoint(rows) == (0, pick), rate


def test_the_vod_rule_lets_a_pick_fail_as_often_as_vod_on_the_same_paths(tmp_path):
    rows = {
        0: [
            {"updates": 0, "norm_speed": 1.0, "failure_rate": 0.01},
            {"updates": 100, "norm_speed": 1.06, "failure_rate": 0.02},  # VOD's own rate
            {"updates": 200, "norm_speed": 1.09, "failure_rate": 0.03},
        ]
    }
    metrics = experiments.run_dir(tmp_path, "revo+a", 0) / "metrics.csv"
    metrics.parent.mkdir(parents=True)
    full = {"avg_speed": 12.0, "failures": "{}", "return": 8.0}
    experiments.write_metrics(metrics, [{**full, **r} for r in rows[0]])
    write_json(tmp_path / "vod_eval.json", {"failure_rate": 0.02, "avg_speed": 12.0})
    cfg = replace(experiments.ExperimentConfig.smoke(), methods=("revo+a",), seeds=(0,))
    picks = {}
    for rule in experiments.SELECTION_RULES:
        ruled = replace(cfg, selection_rule=rule)
        bound = experiments.selection_bound(tmp_path, ruled)
        picks[rule] = experiments.best_checkpoints(tmp_path, ("revo+a",), (0,), bound)["revo+a"]
    assert picks == {"absolute": (0, 0), "vod": (0, 100)}
    # VOD safer than 1 %: the vod rule is the absolute one
    write_json(tmp_path / "vod_eval.json", {"failure_rate": 0.0, "avg_speed": 12.0})
    assert experiments.selection_bound(tmp_path, replace(cfg, selection_rule="vod")) == 0.01
    with pytest.raises(ValueError, match="unknown selection_rule 'best'; valid: absolute, vod"):
        replace(cfg, selection_rule="best")


class InProcess:
    """A backend that runs the jobs here, one after the other, failing those that `fails`
    names (a training job that crashed); it records the names of the jobs it was given."""

    one_at_a_time = True

    def __init__(self, fails=lambda job: False):
        self.fails, self.given = fails, []

    @contextlib.contextmanager
    def session(self):
        yield self

    def run(self, jobs):
        for job in jobs:
            self.given.append(job.name)
            if self.fails(job):
                yield job, None, RuntimeError("the worker crashed")
            else:
                yield job, run_job(job), None


def test_a_failed_training_job_loses_no_finished_single_path_run(tmp_path):
    """Fig. 8's learners queue behind the training jobs in one batch: when a training job
    fails, the single-path runs that finished are kept, and --resume does not run them again."""
    cfg = TINY_PROTOCOL
    out = tmp_path / "r"
    crashing = InProcess(fails=lambda job: isinstance(job, TrainJob) and job.method == "revo+a")
    with pytest.raises(JobsFailed, match="1 of 3 jobs failed"):
        reproduce(out, cfg, backend=crashing, progress=False)
    assert "revo+f on the single path" in crashing.given
    kept = read_json(out / "runs" / "revo+f_single_path.json")
    assert set(kept) == {"1", "2"}

    again = InProcess()
    reproduce(out, cfg, backend=again, resume=True, progress=False)
    assert again.given == ["revo+a seed 0"]  # the failed job only
    single = read_json(out / "single_path.json")
    assert single["revo+f"] == kept and set(single) == {"revo+f", "vod"}
    assert not (out / "runs" / "revo+f_single_path.json").exists()  # gathered into it

    # A stop between writing single_path.json and deleting the learner's file: the next
    # resume deletes it and runs nothing again.
    (out / "runs" / "revo+f_single_path.json").write_text("{}")
    last = InProcess()
    reproduce(out, cfg, backend=last, resume=True, progress=False)
    assert last.given == [] and not (out / "runs" / "revo+f_single_path.json").exists()
    assert read_json(out / "single_path.json")["revo+f"] == kept


def test_tiny_reproduce_writes_every_result(tmp_path):
    cfg = replace(
        experiments.ExperimentConfig.smoke(),
        methods=("revo", "revo+a", "revo+f"),
        seeds=(0,),
        updates=100,
        eval_every=100,
        eval_paths=2,
        vod_factors=(1.0, 1.2),
        vod_factor_paths=3,
        final_episodes=3,
        single_path_episodes=(1, 2),
        ddpg=replace(experiments.ExperimentConfig.smoke().ddpg, warmup_steps=64),
    )
    out = reproduce(tmp_path / "r", cfg, jobs=2, progress=False)
    for name in (
        "vod_factors.json",
        "final.json",
        "single_path.json",
        "example.json",
        "summary.md",
    ):
        assert (out / name).exists(), name
    for fig in (
        "fig4_example",
        "fig5_velocity",
        "fig6_failures",
        "fig7_vod_factor",
        "fig8_single_path",
    ):
        assert (out / "figures" / f"{fig}.png").exists(), fig
    final = read_json(out / "final.json")
    assert set(final) >= {"vod", "revo", "revo+a", "revo+f"}
    assert 0.0 <= final["revo+a"]["failure_rate"] <= 1.0
    summary = (out / "summary.md").read_text()
    assert "Best checkpoints on 3 new episodes" in summary and "| 1.20 |" in summary
    assert np.isfinite(final["vod"]["avg_speed"])
