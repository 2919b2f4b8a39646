"""Command line: `revo-lite demo` (and, in later issues, train / evaluate / reproduce / report)."""

from __future__ import annotations

import argparse
import sys


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="revo-lite",
        description="Time-optimal velocity control of a ground vehicle: VOD, REVO, REVO+A, REVO+F.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="drive one random path with VOD and plot it (seconds)")
    demo.add_argument("--out", default="runs/demo", help="output directory (default runs/demo)")
    demo.add_argument("--seed", type=int, default=0, help="seed of the random path")
    demo.add_argument(
        "--engine",
        choices=("analytic", "pymunk"),
        default="analytic",
        help="roll engine (default analytic)",
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.command == "demo":
        from revo_lite.demo import run_demo

        out = run_demo(args.out, seed=args.seed, roll_engine=args.engine)
        for name in ("vod_profile.png", "vod_drive.png"):
            print(f"figure written to {out / name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
