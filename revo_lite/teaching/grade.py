"""The grading command (`grade` needs the `grade` extra, otter-grader; so does `release`,
for the autograder):

    python -m revo_lite.teaching.grade release [--out dist] [--repository .]
    python -m revo_lite.teaching.grade grade SUBMISSIONS [--out grades.csv]

`release` writes the student bundle (`student/`: the lessons, the unsolved exercises
notebook, the package as a wheel, a README; no solution, answer or guide) and the autograder
(`autograder/autograder.zip`, for `otter run`), see `revo_lite.teaching.release`. It replaces
only folders an earlier `release` wrote, and checks everything before it writes anything.
`grade` grades every *.ipynb in the folder SUBMISSIONS into one CSV, a row per submission
(points per exercise, total, the exercises failed), and a feedback file per submission with
each lost exercise's verdict, hint included (`--feedback`, by default the CSV's name without
.csv, plus `_feedback`). Without `--autograder` it makes one from the installed revo_lite
first. The points: `revo_lite.teaching.grading.POINTS`. Bad input prints one line and exits
with code 2.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from revo_lite.teaching import grading, release


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m revo_lite.teaching.grade", description="Grade the revo_lite exercises."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    rel = sub.add_parser("release", help="the student bundle and the autograder")
    rel.add_argument("--out", type=Path, default=Path("dist"), help="holds student/, autograder/")
    rel.add_argument(
        "--repository", type=Path, default=release.REPOSITORY, help="the revo_lite checkout"
    )
    grade = sub.add_parser("grade", help="a folder of submitted notebooks into one CSV")
    grade.add_argument("submissions", type=Path, help="folder of submitted .ipynb files")
    grade.add_argument("--out", type=Path, default=Path("grades.csv"))
    grade.add_argument("--feedback", type=Path, help="folder of one feedback file each")
    grade.add_argument("--autograder", type=Path, help="autograder.zip (default: a new one)")
    grade.add_argument("--jobs", type=int, default=1, help="submissions graded at a time")
    grade.add_argument("--timeout", type=float, default=grading.TIMEOUT_S, help="s each")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command == "release":
            student, autograder = release.write_release(args.repository, args.out)
            print(f"student bundle: {student}\nautograder: {autograder / 'autograder.zip'}")
            return 0
        return grade(args)
    except (RuntimeError, ValueError, OSError) as exc:
        print(f"grade: error: {exc}", file=sys.stderr)
        return 2


def grade(args) -> int:
    if not args.submissions.is_dir():
        raise ValueError(f"{args.submissions} is not a folder")
    if args.jobs < 1:
        raise ValueError(f"--jobs must be at least 1, got {args.jobs}")
    with tempfile.TemporaryDirectory(prefix="revo_lite_autograder_") as tmp:
        autograder = args.autograder
        if autograder is None:
            autograder = grading.write_autograder(Path(tmp) / "autograder")
        elif not autograder.is_file():
            raise ValueError(f"{autograder} is not a file")
        grades = grading.grade_folder(args.submissions, autograder, args.timeout, args.jobs)
    feedback = args.feedback or args.out.with_name(args.out.stem + "_feedback")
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
