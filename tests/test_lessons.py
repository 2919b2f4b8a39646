"""Every lesson executes in quick mode with the inline backend, shows its figures and warns
about nothing; the exercises notebook executes with its unsolved stubs.

This is how a student sees the notebooks (Jupyter's inline backend, progress bars on), so
unlike a run under Agg it can tell whether a figure was really shown: each figure is a
PNG output of the cell that made it.
"""

from __future__ import annotations

import functools
import shutil
import tempfile
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = Path(__file__).parents[1] / "notebooks"

# The figures each lesson shows, in order (section numbers of the lesson).
FIGURES = {
    "01_vehicle_dynamics": [
        "1 a random path and its curvature",
        "2 pure-pursuit tracking at 8, 12 and 16 m/s",
        "4 load transfer and the roll step response",
        "5 tip-over: pymunk contact vs the closed form",
    ],
    "02_vod": [
        "1 the velocity limit curve, one limit per constraint",
        "2 (a) the backward pass, (b) the forward pass",
        "3 Fig. 2: the path, the limit curve and the profile",
        "5 Fig. 7: VOD scaled up, with the paper's numbers",
    ],
    "03_ddpg": [
        "6 Ornstein-Uhlenbeck vs Gaussian noise",
        "8 truncated vs terminated: the critic's values against the closed forms",
        "9 the Pendulum learning curve",
    ],
    "04_prior_knowledge": [
        "2 Fig. 5: velocity during training",
        "2 Fig. 6: failures during training (its own cell, for its own alt text)",
        "4 Fig. 4: one path, VOD and REVO+A, VOD's cruise speed",
        "4 speed by curvature",
        "5 Fig. 8: learning on a single path",
        "7 your own run: three REVO+A seeds trained together, each seed's speed",
    ],
}


# Appended to each notebook before it runs: was torch imported on the way?
TORCH_PROBE = 'import sys\nprint("torch imported:", "torch" in sys.modules)'


@functools.cache
def executed(notebook: Path) -> tuple[nbformat.NotebookNode, list[str]]:
    """The notebook after running it as a student's kernel would (quick mode, the inline
    backend, progress bars on), and what it left in its temporary-files folder."""
    tmp = Path(tempfile.mkdtemp(prefix="revo_lite_test_lessons_"))
    with pytest.MonkeyPatch.context() as env:
        env.setenv("REVO_LITE_QUICK", "1")
        env.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
        env.setenv("TMPDIR", str(tmp))  # where the kernel's tempfile puts its folders
        env.delenv("TQDM_DISABLE", raising=False)
        nb = nbformat.read(notebook, as_version=4)
        nb.cells.append(nbformat.v4.new_code_cell(TORCH_PROBE))  # the kernel's last words
        client = NotebookClient(
            nb, timeout=600, resources={"metadata": {"path": str(notebook.parent)}}
        )
        client.execute()
    # torch keeps its compiler cache in TMPDIR/torchinductor_<user>: one folder per user,
    # reused by every run, not something a lesson leaves behind
    left = sorted(p.name for p in tmp.iterdir() if not p.name.startswith("torchinductor_"))
    shutil.rmtree(tmp)
    return nb, left


def outputs(nb):
    return [out for cell in nb.cells if cell.cell_type == "code" for out in cell.outputs]


@pytest.mark.parametrize("lesson", sorted(FIGURES))
def test_a_lesson_shows_each_of_its_figures_and_no_warning(lesson):
    nb, left_behind = executed(NOTEBOOKS / f"{lesson}.ipynb")
    shown = [o for o in outputs(nb) if "image/png" in o.get("data", {})]
    assert len(shown) == len(FIGURES[lesson]), (len(shown), FIGURES[lesson])
    stderr = "".join(o.text for o in outputs(nb) if o.get("name") == "stderr")
    assert "Warning" not in stderr, stderr
    assert left_behind == []  # no temporary folders or files
    size = len(nbformat.writes(nb))
    assert size < 2_000_000, f"{lesson} is {size / 1e6:.1f} MB with its outputs"


def torch_imported(nb) -> bool:
    probe = nb.cells[-1]
    assert probe.source == TORCH_PROBE
    return {"torch imported: True\n": True, "torch imported: False\n": False}[probe.outputs[0].text]


def test_lessons_01_and_02_run_without_importing_torch_and_03_imports_it():
    """The vehicle and VOD lessons need no learner: a student without torch's 200 MB can
    take them (lesson 03, the DDPG, shows that the probe sees torch)."""
    assert not torch_imported(executed(NOTEBOOKS / "01_vehicle_dynamics.ipynb")[0])
    assert not torch_imported(executed(NOTEBOOKS / "02_vod.ipynb")[0])
    assert torch_imported(executed(NOTEBOOKS / "03_ddpg.ipynb")[0])


def test_lesson_4_reads_the_shipped_run_animates_it_and_trains_three_seeds_at_once():
    nb, _ = executed(NOTEBOOKS / "04_prior_knowledge.ipynb")
    stdout = "".join(o.text for o in outputs(nb) if o.get("name") == "stdout")
    # the shipped run's rule pick of REVO+A, from its metrics and final.json
    assert "seeds (0, 1, 2, 3, 4), 90000 updates" in stdout
    assert "revo+a        seed 3, 65k" in stdout
    for method in ("revo", "revo+a", "revo+f"):  # every metrics.csv is there
        assert f"{method}: 5 seeds x 19 checkpoints" in stdout
    # section 7 trains three seeds as one agent: a row per checkpoint, a column per seed
    assert "REVO+A, seeds (0, 1, 2), on 8 paths" in stdout
    assert "    400 " in stdout and "+-" in stdout
    html = [o["data"]["text/html"] for o in outputs(nb) if "text/html" in o.get("data", {})]
    players = [h for h in html if "anim_step_forward" in h or "Animation(" in h]
    assert len(players) == 1


def test_the_exercises_notebook_executes_with_its_stubs():
    nb, left_behind = executed(NOTEBOOKS / "exercises" / "exercises.ipynb")
    assert left_behind == []
    assert any(o.output_type == "stream" for o in outputs(nb))  # the checkers' verdicts
