"""End to end: wall time of `revo-lite reproduce --preset quick`, and of the paper preset.

    python -m benchmarks.speed.bench_end_to_end                    # quick reproduce, --jobs 2
    python -m benchmarks.speed.bench_end_to_end --paper            # + paper seed-methods (~11 min)
    python -m benchmarks.speed.bench_end_to_end --paper --paper-updates 10000  # shortened

Each run is a fresh `revo-lite` process on an empty temporary directory, as a user
would start it. The paper seed-method is `revo-lite train --preset paper --method
revo+a --seed S` (90k updates, evaluations at 0, 5k, ..., 90k on 100 paths); `--jobs`
of them (seeds 0, 1, ...) run at once, as `reproduce --jobs` would run them.

Projection of the full paper protocol (`reproduce --preset paper --jobs J`): 15
training runs (3 methods x 5 seeds) of about one seed-method each, J at a time, then
the single-path experiment (REVO and REVO+F side by side, up to 406 episodes of 100
steps, 2 updates per step: ~0.9 of a seed-method's updates), then the VOD factors and
the final evaluation (minutes; not projected). `--paper-updates` shortens the measured
seed-method and scales it to 90k updates (evaluations included proportionally).
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time

CLI = [sys.executable, "-m", "revo_lite.cli"]
PAPER_UPDATES = 90_000
PAPER_RUNS = 15  # 3 methods x 5 seeds
SINGLE_PATH_SHARE = 406 * 100 * 2 / PAPER_UPDATES  # updates of the single-path runs


def timed_cli(*commands: list[str]) -> float:
    """Run `revo-lite ARGS` for each ARGS, all at once, each in a new process; seconds of
    wall time until the last one ends (raises if one fails)."""
    t0 = time.perf_counter()
    procs = [subprocess.Popen(CLI + args, stdout=subprocess.DEVNULL) for args in commands]
    for p in procs:
        if p.wait() != 0:
            raise RuntimeError(f"revo-lite {' '.join(p.args[len(CLI) :])} failed")
    return time.perf_counter() - t0


def fmt(seconds: float) -> str:
    return f"{seconds / 60:6.1f} min" if seconds >= 60 else f"{seconds:6.1f} s  "


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--paper", action="store_true", help="also time a paper seed-method")
    parser.add_argument("--paper-updates", type=int, default=PAPER_UPDATES)
    parser.add_argument("--skip-quick", action="store_true")
    parser.add_argument("--keep", metavar="DIR", help="write the runs into DIR (must not exist)")
    args = parser.parse_args()
    print(f"{os.cpu_count()} cores; each run a fresh process on an empty directory")
    with tempfile.TemporaryDirectory() as scratch:
        tmp = args.keep or scratch
        if not args.skip_quick:
            t = timed_cli(["reproduce", "--preset", "quick", "--jobs", str(args.jobs),
                           "--out", f"{tmp}/quick", "--quiet"])  # fmt: skip
            print(f"reproduce --preset quick --jobs {args.jobs}: {fmt(t)} (target <= 10 min)")
        if args.paper:
            # `--jobs` seed-methods at once, as `reproduce --jobs` runs them (they share the
            # cores, memory bandwidth and caches).
            u = args.paper_updates
            t = timed_cli(*[["train", "--preset", "paper", "--method", "revo+a", "--seed", str(s),
                             "--updates", str(u), "--eval-every", str(min(u, 5000)),
                             "--out", f"{tmp}/paper_seed{s}", "--quiet"]
                            for s in range(args.jobs)])  # fmt: skip
            seed_method = t * PAPER_UPDATES / u
            note = "measured" if u == PAPER_UPDATES else f"projected from {u} updates"
            print(f"paper seed-method (revo+a, 90k updates + 19 evaluations), {args.jobs} at "
                  f"once: {fmt(seed_method)} ({note})")  # fmt: skip
            rounds = math.ceil(PAPER_RUNS / args.jobs)
            full = (rounds + SINGLE_PATH_SHARE) * seed_method
            print(f"projected reproduce --preset paper --jobs {args.jobs}: {full / 3600:.1f} h "
                  f"({rounds} rounds of training + single-path runs; VOD factors and the "
                  f"final evaluation not included)")  # fmt: skip


if __name__ == "__main__":
    main()
