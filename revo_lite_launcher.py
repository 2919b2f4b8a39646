"""The entry points of the `revo-lite` and `revo-lite-grade` commands: the command lines of
`revo_lite.cli` and `revo_lite.teaching.grade`, and a Ctrl-C
or SIGTERM that arrives while the package is still being imported (numpy, gymnasium: the
first second) ends with one line and exit code 130, as it does at every later moment.

It lives outside the package because importing anything inside `revo_lite` first runs
`revo_lite/__init__.py`, whose imports are exactly the window to cover. What it cannot
cover is the interpreter's own start, before this file runs (tens of milliseconds): a
SIGTERM then ends the process with Python's default, exit code 143 and no line.
"""

import signal
import sys
import threading


def interrupted(*_) -> None:
    """SIGTERM as Ctrl-C, until `revo_lite.cli.main` installs the package's own
    (`revo_lite.core.commands.interrupted`, the same; not imported here, as importing it
    would run the very imports this covers)."""
    raise KeyboardInterrupt


def launch(load_command, interrupted_line: str) -> int:
    """Run the command that ``load_command()`` imports and returns, with SIGTERM as Ctrl-C
    and a Ctrl-C during that import ending in ``interrupted_line`` and exit code 130."""
    try:
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, interrupted)
        command = load_command()
    except KeyboardInterrupt:
        print(interrupted_line, file=sys.stderr)
        return 130
    return command()


def cli_command():
    from revo_lite.cli import main as cli_main

    return cli_main


def grade_command():
    from revo_lite.teaching.grade import main as grade_main

    return grade_main


def main() -> int:
    """`revo-lite`: the command line of `revo_lite.cli`."""
    return launch(cli_command, "revo-lite: interrupted")


def grade_main() -> int:
    """`revo-lite-grade`: the grading command, `revo_lite.teaching.grade` (release, grade),
    with the same one line and exit code 130 for a signal while it imports."""
    return launch(grade_command, "grade: interrupted: every sandbox killed, nothing written")


if __name__ == "__main__":
    sys.exit(main())
