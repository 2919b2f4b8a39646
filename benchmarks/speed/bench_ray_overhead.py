"""What Ray costs on one machine: `reproduce` on local processes vs a local Ray instance.

    python -m benchmarks.speed.bench_ray_overhead [OUT] [--rounds 2] [--jobs 2] [--updates N]

Runs the same `reproduce` (the smoke preset; with
--updates, shortened to N updates with a checkpoint every N/2, every other setting the
smoke preset's) on `--jobs` local worker
processes and on a Ray instance started for the run with as many CPUs, alternating, in
`--rounds` rounds, into OUT/<backend>_<round> (default: a temporary folder, removed
after). Each Ray run includes starting and stopping its instance, as `revo-lite reproduce
--backend ray` does; that part alone is timed too (an empty session). Prints each wall
time, the medians and their ratio, and checks that every run wrote the same metrics.csv
files as the first local one (it exits 1 if not). Needs the ray extra (`pip install
"revo-lite[ray]"`).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from revo_lite import experiments


def config(updates: int | None) -> experiments.ExperimentConfig:
    cfg = experiments.ExperimentConfig.smoke()
    if updates is None:
        return cfg
    if updates % 2:
        raise SystemExit("--updates must be even (a checkpoint every updates / 2)")
    return replace(cfg, updates=updates, eval_every=updates // 2)


def metrics(out: Path) -> dict[str, bytes]:
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("metrics.csv"))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out", type=Path, nargs="?")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--updates", type=int, help="shorten the smoke preset's 6,000 updates")
    args = ap.parse_args()
    if args.out is None:
        with tempfile.TemporaryDirectory() as folder:
            args.out = Path(folder)
            measure(args)
    else:
        measure(args)


def measure(args) -> None:
    cfg = config(args.updates)
    print(
        f"reproduce, preset smoke, {cfg.updates} updates (checkpoint every {cfg.eval_every}), "
        f"{len(cfg.methods)} methods x {len(cfg.seeds)} seeds, {args.jobs} workers / Ray CPUs",
        flush=True,
    )
    backends = {
        "local": lambda: experiments.LocalBackend(args.jobs),
        "ray": lambda: experiments.RayBackend(cpus=args.jobs),
    }
    walls = {name: [] for name in backends}
    reference = None
    same = True
    for round_ in range(args.rounds):
        for name, make in backends.items():
            out = args.out / f"{name}_{round_}"
            start = time.perf_counter()
            experiments.reproduce(out, cfg, backend=make(), progress=False)
            walls[name].append(time.perf_counter() - start)
            reference = reference or metrics(out)
            same &= metrics(out) == reference
            print(f"round {round_}: {name:5s} {walls[name][-1]:7.1f} s", flush=True)
    start = time.perf_counter()
    with experiments.RayBackend(cpus=args.jobs).session():
        pass
    session = time.perf_counter() - start
    local, ray = (statistics.median(walls[n]) for n in ("local", "ray"))
    print(f"median wall: local {local:.1f} s, ray {ray:.1f} s, ray / local {ray / local:.2f}x")
    print(f"ray start + stop alone (no job): {session:.1f} s")
    print(f"metrics.csv files identical across all runs: {same}")
    if not same:
        sys.exit(1)


if __name__ == "__main__":
    main()
