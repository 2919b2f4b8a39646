"""Wall time and size of each lesson, full and quick mode, executed as Jupyter runs them.

    python -m benchmarks.speed.time_lessons            # from the repository root

Each notebook runs in a fresh kernel through nbclient with the inline backend and the
progress bars on (what a student sees); prints seconds and the size with outputs. The
README's lesson table quotes these numbers.
"""

from __future__ import annotations

import os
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
            start = time.perf_counter()
            client.execute()
            seconds = time.perf_counter() - start
            mode = "quick" if quick == "1" else "full"
            size_mb = len(nbformat.writes(nb)) / 1e6
            print(f"{name} {mode}: {seconds:.0f} s, {size_mb:.2f} MB with outputs", flush=True)


if __name__ == "__main__":
    main()
