"""`reproduce` and `sweep` on Ray give the local backend's files, and survive a dead worker.

One local Ray instance with 2 CPUs serves the module (starting one takes seconds). The
reference is the same tiny config run on 2 local worker processes. Skipped where Ray is
not installed (`pip install "revo-lite[ray]"`; `make test` installs it).
"""

import os
import signal
import threading
import time
from pathlib import Path

import pytest
from experiment_helpers import TINY_PROTOCOL

from revo_lite import experiments
from revo_lite.core.files import RunFileError
from revo_lite.experiments import RayBackend, reproduce, sweep

ray = pytest.importorskip("ray")
pytestmark = pytest.mark.ray


def files(out: Path) -> dict[str, bytes]:
    """Every file of a run directory but its lock (which holds the writer's pid)."""
    return {
        str(p.relative_to(out)): p.read_bytes()
        for p in sorted(out.rglob("*"))
        if p.is_file() and p.name != ".lock"
    }


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    return reproduce(
        tmp_path_factory.mktemp("local") / "run", TINY_PROTOCOL, jobs=2, progress=False
    )


@pytest.fixture(scope="module")
def ray_instance(local_run, tiny_sweep):
    """A local Ray instance with 2 CPUs for the whole module; backends made inside it join it.

    Started after the local runs: those fork worker processes, and forking a process whose
    Ray threads are running is not safe."""
    with RayBackend(cpus=2).session() as backend:
        yield backend


def test_reproduce_on_ray_writes_the_local_backends_files_byte_for_byte(
    ray_instance, local_run, tmp_path
):
    out = reproduce(tmp_path / "run", TINY_PROTOCOL, backend=ray_instance, progress=False)
    local, on_ray = files(local_run), files(out)
    assert sorted(on_ray) == sorted(local)
    assert "runs/revo+a_seed0/metrics.csv" in on_ray and "single_path.json" in on_ray
    assert [name for name in local if on_ray[name] != local[name]] == []
    assert len(experiments.read_metrics(out / "runs/revo+a_seed0/metrics.csv")) == 4


def run_job_workers() -> list[int]:
    """The pids of the Ray workers of *this* process's Ray instance that are running a job
    (their title is ray::run_job while they do), found among this process's descendants."""
    parent = {}
    for entry in Path("/proc").iterdir():
        try:
            stat = (entry / "stat").read_text()
            parent[int(entry.name)] = int(stat.rsplit(")", 1)[1].split()[1])
        except (ValueError, OSError, IndexError):
            continue

    def ours(pid: int) -> bool:
        while pid > 1:
            pid = parent.get(pid, 0)
            if pid == os.getpid():
                return True
        return False

    found = []
    for pid in parent:
        try:
            title = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")[0]
        except OSError:
            continue
        if title.startswith(b"ray::run_job") and ours(pid):
            found.append(pid)
    return found


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="finds the Ray workers through /proc")
def test_a_killed_worker_fails_its_run_and_resume_completes_it_with_the_same_metrics(
    ray_instance, local_run, tmp_path
):
    out = tmp_path / "run"
    run = out / "runs" / "revo+a_seed0"
    killed = []

    def kill_after_the_first_checkpoint():
        deadline = time.monotonic() + 1800  # only against a hang
        # previous.pt appears when the checkpoint at 100 updates replaces the one at 0
        while not (run / "previous.pt").exists() and time.monotonic() < deadline:
            time.sleep(0.02)
        for pid in run_job_workers():
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    killer = threading.Thread(target=kill_after_the_first_checkpoint)
    killer.start()
    with pytest.raises(experiments.JobsFailed, match="revo\\+a seed 0.*--resume"):
        # no retries: Ray would otherwise rerun the task itself (from the same checkpoint)
        reproduce(out, TINY_PROTOCOL, backend=RayBackend(max_retries=0), progress=False)
    killer.join()
    assert killed, "no Ray worker was running a job"
    # Killed mid-run: trained past its first checkpoint, not finished, nothing after it.
    assert not (run / "done").exists() and not (out / "done").exists()
    assert 2 <= len(experiments.read_metrics(run / "metrics.csv")) < 4

    with pytest.raises(RunFileError, match="--resume"):
        reproduce(out, TINY_PROTOCOL, backend=ray_instance, progress=False)
    reproduce(out, TINY_PROTOCOL, backend=ray_instance, resume=True, progress=False)
    for name in ("runs/revo+a_seed0/metrics.csv", "runs/revo+f_seed0/metrics.csv", "final.json"):
        assert (out / name).read_bytes() == (local_run / name).read_bytes(), name


def test_a_sweep_on_ray_writes_the_files_of_the_local_backend(ray_instance, tiny_sweep, tmp_path):
    file, local = tiny_sweep  # conftest.TINY_SWEEP, run on 2 local processes
    on_ray = sweep(tmp_path / "sweep", experiments.load_sweep(file), ray_instance, progress=False)
    assert len((on_ray / "sweep.csv").read_text().splitlines()) == 1 + 2  # a row per setting
    assert files(on_ray) == files(local)  # the table, the figure, every run's files
