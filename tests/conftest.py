import json
import os

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

# A tiny sweep (2 settings x 2 seeds, a few hundred updates), run once per session on local
# processes: tests/test_sweep.py checks what it wrote, tests/test_ray.py runs it on Ray too.
TINY_SWEEP = {
    "preset": "smoke",
    "methods": ["revo+a"],
    "seeds": [0, 1],
    "base": {"updates": 200, "eval_every": 100, "eval_paths": 2, "ddpg.warmup_steps": 64},
    "grid": {"ddpg.gamma": [0.95, 0.99]},
}


@pytest.fixture(scope="session")
def tiny_sweep(tmp_path_factory):
    """(the sweep file, the sweep directory) of TINY_SWEEP, run through the command line."""
    from revo_lite.cli import main

    folder = tmp_path_factory.mktemp("tiny_sweep")
    file = folder / "sweep.json"
    file.write_text(json.dumps(TINY_SWEEP))
    out = folder / "sweep"
    assert main(["sweep", str(file), "--out", str(out), "--jobs", "2", "--quiet"]) == 0
    return file, out


# One tiny finished `train` run (a few seconds), shared by the tests of bad input and
# damaged run directories (tests/test_cli_errors.py, tests/test_reliability.py); written
# under UMASK, which the umask test checks.
TINY_TRAIN = ["--preset", "smoke", "--updates", "200", "--eval-every", "100", "--eval-paths", "2"]
UMASK = 0o002  # a course folder shared with a group: files rw-rw-r--


@pytest.fixture(scope="session")
def finished_run(tmp_path_factory):
    from revo_lite.cli import main

    out = tmp_path_factory.mktemp("finished") / "run"
    argv = ["train", "--method", "revo+a", "--seed", "0", "--out", str(out), *TINY_TRAIN]
    old = os.umask(UMASK)
    try:
        assert main([*argv, "--quiet"]) == 0
    finally:
        os.umask(old)
    return out


@pytest.fixture
def run(finished_run, tmp_path):
    """A private copy of the finished run."""
    import shutil

    copy = tmp_path / "run"
    shutil.copytree(finished_run, copy)
    return copy
