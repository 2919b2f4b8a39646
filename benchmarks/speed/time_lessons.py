"""Wall time and size of each lesson, full and quick mode, executed as Jupyter runs them.

    python -m benchmarks.speed.time_lessons            # from the repository root

Each notebook runs in a fresh kernel through nbclient with the inline backend and the
progress bars on (what a student sees); prints the wall time, the kernel's CPU time and the
size with outputs. The README's lesson table quotes these numbers. On an idle machine the
wall time is the CPU time plus a few seconds of kernel start-up; on a loaded one the wall
time grows with the load and the CPU time much less, so the CPU time is the number to
compare with an idle machine's (the lessons use one torch thread).
"""

from __future__ import annotations

import os
import resource
import time
from pathlib import Path

import nbformat
from nbclient import NotebookClient

ROOT = Path(__file__).parents[2]
LESSONS = ("01_vehicle_dynamics", "02_vod", "03_ddpg", "04_prior_knowledge")


def main() -> None:
    os.environ["MPLBACKEND"] = "module://matplotlib_inline.backend_inline"
    os.environ.pop("TQDM_DISABLE", None)
    for name in LESSONS:
        for quick in ("1", "0"):
            os.environ["REVO_LITE_QUICK"] = quick
            nb = nbformat.read(ROOT / "notebooks" / f"{name}.ipynb", as_version=4)
            client = NotebookClient(
                nb, timeout=1800, resources={"metadata": {"path": str(ROOT / "notebooks")}}
            )
            start, cpu_start = time.perf_counter(), kernels_cpu_s()
            client.execute()  # starts the kernel, runs every cell, shuts the kernel down
            seconds, cpu_s = time.perf_counter() - start, kernels_cpu_s() - cpu_start
            mode = "quick" if quick == "1" else "full"
            size_mb = len(nbformat.writes(nb)) / 1e6
            print(
                f"{name} {mode}: {seconds:.0f} s wall, {cpu_s:.0f} s CPU of the kernel, "
                f"{size_mb:.2f} MB with outputs",
                flush=True,
            )


def kernels_cpu_s() -> float:
    """User + system CPU seconds of this process's finished children: the kernels, which
    nbclient starts as child processes and waits for at shutdown."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


if __name__ == "__main__":
    main()
