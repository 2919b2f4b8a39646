"""What a part of the package imports: each check runs in a fresh interpreter and reads its
`sys.modules` afterwards (what one test imports would otherwise leak into the next).

torch is the learner's (revo_lite.ddpg): the command line's --help, the simulator, VOD, the
figures, the demo's VOD part and `revo-lite report` (a run directory's files, the learner's
config among them) need none of it. pymunk is the "pymunk" roll engine's, Ray
the ray backend's, Stable-Baselines3 the SB3 adapter's: each is imported where it is chosen.
(How long `revo-lite --help` takes: benchmarks/speed/bench_cli_startup.py.)
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
HEAVY = ("torch", "pymunk", "ray", "stable_baselines3", "matplotlib", "revo_lite.experiments.sweep")


def modules_after(code: str) -> set[str]:
    """The heavy modules (HEAVY) in sys.modules after running `code` in a fresh interpreter."""
    probe = textwrap.dedent(code) + textwrap.dedent(
        f"""
        import json, sys
        print(json.dumps([m for m in {list(HEAVY)!r} if m in sys.modules]))
        """
    )
    res = subprocess.run(
        [sys.executable, "-c", probe],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env=dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg"),
    )
    assert res.returncode == 0, res.stderr
    return set(json.loads(res.stdout.splitlines()[-1]))


COMMANDS = ("demo", "train", "evaluate", "reproduce", "sweep", "report")


def test_the_probe_sees_torch_where_the_learner_is_imported():
    assert "torch" in modules_after("from revo_lite.ddpg import DDPG")


def test_the_learners_config_is_read_without_torch():
    assert "torch" not in modules_after("from revo_lite.ddpg import DDPGConfig")


def test_the_command_line_and_each_commands_help_answer_without_torch():
    code = f"""
        from revo_lite.cli import main
        for args in [["--help"]] + [[c, "--help"] for c in {COMMANDS!r}]:
            try:
                main(args)
            except SystemExit as exc:
                assert exc.code == 0, (args, exc.code)
        """
    assert modules_after(code) & {"torch", "pymunk", "ray", "matplotlib"} == set()


def test_report_draws_a_finished_runs_figures_and_summary_without_torch(run):
    # `run` (tests/conftest.py): a copy of a tiny finished `train` run, whose own report is
    # removed first, so that the one checked here is written by the probe
    (run / "summary.md").unlink()
    for png in (run / "figures").glob("*.png"):
        png.unlink()
    code = f"""
        from revo_lite.cli import main
        assert main(["report", {str(run)!r}]) == 0
        """
    assert "torch" not in modules_after(code)
    assert "## Learning curves" in (run / "summary.md").read_text()
    figures = sorted(p.name for p in (run / "figures").glob("*.png"))
    assert figures == ["fig5_velocity.png", "fig6_failures.png"]


@pytest.mark.parametrize("module", ["revo_lite", "revo_lite.sim", "revo_lite.vod"])
def test_the_front_the_simulator_and_vod_import_neither_torch_nor_pymunk(module):
    assert modules_after(f"import {module}") & {"torch", "pymunk"} == set()


@pytest.mark.parametrize("module", ["revo_lite.figures.plots", "revo_lite.figures.vod_plots"])
def test_the_figures_import_no_torch(module):
    assert "torch" not in modules_after(f"import {module}")


def test_pymunk_is_imported_when_its_roll_engine_is_chosen():
    code = """
        from revo_lite.sim import Vehicle
        Vehicle(n=1, roll_engine="pymunk")
        """
    assert "pymunk" in modules_after(code)


def test_the_experiments_front_imports_nothing_until_a_name_is_used():
    assert modules_after("import revo_lite.experiments") & {"torch", "ray"} == set()
    # reproduce's modules (runner, backends, jobs, ...) load the learner, but neither the
    # Ray backend's ray nor the sweeps nor Stable-Baselines3
    used = modules_after("from revo_lite.experiments import reproduce")
    assert "torch" in used
    assert used & {"ray", "stable_baselines3", "revo_lite.experiments.sweep"} == set()


def test_the_demos_vod_part_draws_its_figures_without_torch(tmp_path):
    code = f"""
        from pathlib import Path
        from revo_lite.teaching.demo import vod_demo
        files = vod_demo(Path({str(tmp_path)!r}))
        assert all(f.stat().st_size > 10_000 for f in files), files
        """
    assert "torch" not in modules_after(code)
