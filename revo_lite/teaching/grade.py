"""The grading command (no extra package needed):

    python -m revo_lite.teaching.grade release [--out dist] [--repository .]
    python -m revo_lite.teaching.grade grade SUBMISSIONS [--out grades.csv] [--jobs N]
        [--timeout S] [--feedback DIR]

`release` writes the student bundle (`student/`: the lessons, the unsolved exercises
notebook, the package as a wheel, a README; no solution, answer or guide), see
`revo_lite.teaching.release`. It replaces only a folder an earlier `release` wrote, and
checks everything before it writes anything. `grade`
grades every *.ipynb in the folder SUBMISSIONS, each in a sandbox of its own
(`revo_lite.teaching.grading`, `revo_lite.teaching.sandbox`), into one CSV, a row per
submission (points per exercise, total, the exercises failed), and a feedback file per
submission with each lost exercise's verdict, hint included (`--feedback`, by default the
CSV's name without .csv, plus `_feedback`). The points: `revo_lite.teaching.grading.POINTS`.

Bad input - an option out of range, a SUBMISSIONS that is not a folder or holds no
notebook, an --out that is a folder - prints one line and exits with code 2 before any
submission is graded; nothing is written then. Ctrl-C or SIGTERM kills every sandbox,
removes their files, prints one line and exits with code 130; nothing is written then either.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import threading
from pathlib import Path

from revo_lite.core.commands import OneLineParser, interrupted, positive_int
from revo_lite.teaching import grading, release

MAX_JOBS = 32


class Parser(OneLineParser):
    """revo-lite's one-line errors, named `grade` as every other error of this command."""

    def error(self, message: str):
        self.exit(2, f"grade: error: {message} (see --help)\n")


def timeout_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number of seconds, got {text!r}") from None
    if not (math.isfinite(value) and 0 < value <= grading.MAX_TIMEOUT_S):
        limit = grading.MAX_TIMEOUT_S
        raise argparse.ArgumentTypeError(f"must be more than 0 and at most {limit} s, got {text}")
    return value


def jobs_count(text: str) -> int:
    value = positive_int(text)
    if value > MAX_JOBS:
        raise argparse.ArgumentTypeError(f"must be at most {MAX_JOBS}, got {value}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="python -m revo_lite.teaching.grade", description="Grade the revo_lite exercises."
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    rel = sub.add_parser("release", help="the student bundle")
    rel.add_argument("--out", type=Path, default=Path("dist"), help="holds student/")
    rel.add_argument(
        "--repository", type=Path, default=release.REPOSITORY, help="the revo_lite checkout"
    )
    grade = sub.add_parser("grade", help="a folder of submitted notebooks into one CSV")
    grade.add_argument("submissions", type=Path, help="folder of submitted .ipynb files")
    grade.add_argument("--out", type=Path, default=Path("grades.csv"))
    grade.add_argument("--feedback", type=Path, help="folder of one feedback file each")
    grade.add_argument(
        "--jobs", type=jobs_count, default=1, help=f"submissions graded at a time (1-{MAX_JOBS})"
    )
    grade.add_argument(
        "--timeout",
        type=timeout_seconds,
        default=grading.TIMEOUT_S,
        help=f"seconds each exercise's checks may take (default {grading.TIMEOUT_S})",
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    try:  # SIGTERM as Ctrl-C, as in revo-lite (revo_lite.core.commands): one line, rc 130
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, interrupted)
        try:
            args = build_parser().parse_args(argv)
        except SystemExit as exc:  # --help (0), or a bad option: its one line is printed
            return int(exc.code or 0)
        if args.command == "release":
            print(f"student bundle: {release.write_release(args.repository, args.out)}")
            return 0
        return grade(args)
    except (RuntimeError, ValueError, OSError) as exc:
        print(f"grade: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("grade: interrupted: every sandbox killed, nothing written", file=sys.stderr)
        return 130


def grade(args) -> int:
    """Check everything, grade, then write the CSV and the feedback."""
    if not args.submissions.is_dir():
        raise ValueError(f"{args.submissions} is not a folder")
    if not any(p.is_file() for p in args.submissions.glob("*.ipynb")):
        raise ValueError(f"{args.submissions} holds no .ipynb submission")
    if args.out.is_dir() or not args.out.name:
        raise ValueError(f"--out {args.out} is a folder: name the CSV file")
    feedback = args.feedback or args.out.with_name(args.out.stem + "_feedback")
    if feedback.exists() and not feedback.is_dir():
        raise ValueError(f"--feedback {feedback} is a file: name a folder")

    def warn(text: str) -> None:
        print(f"grade: warning: {text}", file=sys.stderr)

    folders = {args.out.absolute().parent, feedback.absolute().parent, Path.cwd()}
    grades = grading.grade_folder(
        args.submissions, args.timeout, args.jobs, warn, tuple(sorted(folders))
    )
    grading.write_csv(grades, args.out)
    grading.write_feedback(grades, feedback)
    possible = sum(grading.POINTS.values())
    for g in grades:
        failed = f"  failed: {' '.join(g.failed)}" if g.failed else ""
        error = f"  ({g.error})" if g.error else ""
        print(f"{g.submission}: {g.total:g} / {possible}{failed}{error}")
    print(f"grades: {args.out}\nfeedback: {feedback}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
