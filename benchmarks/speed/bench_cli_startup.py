"""How long `revo-lite --help` (and each command's --help) takes, against bare Python.

    python -m benchmarks.speed.bench_cli_startup [--repeats 7] [--baseline CHECKOUT]

Each case is a fresh interpreter, started as the `revo-lite` script starts one
(`python -m revo_lite_launcher ARGS`, the script's entry point), with this checkout first on
the path. The cases run interleaved (one of each, `--repeats` times over), so that a change
of the machine's load hits all of them alike; the table gives each one's median wall time
and its ratio to the medians of `python -c pass` (the interpreter alone) and of
`python -c "import revo_lite"` (the package's front: numpy, gymnasium, the environment).

`--baseline` adds `revo-lite --help` of another checkout (e.g. a worktree of an older
commit), run in the same rounds: a before/after under the same load.

The target: every --help at most 1.5 s on an idle machine, that is a small multiple of
`import revo_lite` (the parser itself imports no torch: tests/test_light.py).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
COMMANDS = ("demo", "train", "evaluate", "reproduce", "sweep", "report")
TARGET_S = 1.5


def cases(baseline: Path | None) -> dict[str, tuple[list[str], Path]]:
    """name -> (argv, the checkout it runs in)."""
    python = [sys.executable]
    launch = python + ["-m", "revo_lite_launcher"]
    found = {
        "python -c pass": (python + ["-c", "pass"], ROOT),
        "python -c 'import revo_lite'": (python + ["-c", "import revo_lite"], ROOT),
        "revo-lite --help": (launch + ["--help"], ROOT),
    }
    found.update({f"revo-lite {c} --help": (launch + [c, "--help"], ROOT) for c in COMMANDS})
    if baseline is not None:
        found[f"revo-lite --help of {baseline}"] = (launch + ["--help"], baseline)
    return found


def wall_time_s(argv: list[str], checkout: Path) -> float:
    env = dict(os.environ, PYTHONPATH=str(checkout))
    start = time.perf_counter()
    subprocess.run(argv, cwd=checkout, env=env, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7, help="runs of each case (default 7)")
    ap.add_argument("--baseline", type=Path, help="another checkout to time --help of")
    args = ap.parse_args()
    runs = cases(args.baseline.resolve() if args.baseline else None)
    times: dict[str, list[float]] = {name: [] for name in runs}
    load_at_start = os.getloadavg()[0]  # 1-minute load: how idle the machine was
    for argv, checkout in runs.values():  # one warm-up each: the files in the page cache
        wall_time_s(argv, checkout)
    for _ in range(args.repeats):
        for name, (argv, checkout) in runs.items():
            times[name].append(wall_time_s(argv, checkout))
    median = {name: statistics.median(t) for name, t in times.items()}
    bare, front = median["python -c pass"], median["python -c 'import revo_lite'"]
    print(f"{args.repeats} runs of each case, interleaved; median wall time; load average "
          f"{load_at_start:.2f} at the start, {os.getloadavg()[0]:.2f} at the end "
          f"({os.cpu_count()} cores)")  # fmt: skip
    print("| case | median s | min s | / python -c pass | / import revo_lite |")
    print("|---|---|---|---|---|")
    for name, t in times.items():
        print(f"| `{name}` | {median[name]:.2f} | {min(t):.2f} | {median[name] / bare:.1f}x "
              f"| {median[name] / front:.2f}x |")  # fmt: skip
    slowest = max((m, n) for n, m in median.items() if n.endswith("--help"))
    print(f"target: every --help <= {TARGET_S} s on an idle machine; slowest here "
          f"{slowest[1]!r} {slowest[0]:.2f} s")  # fmt: skip


if __name__ == "__main__":
    main()
