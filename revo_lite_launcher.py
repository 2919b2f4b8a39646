"""The `revo-lite` command's entry point: the command line of `revo_lite.cli`, and a Ctrl-C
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


def main() -> int:
    try:
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, interrupted)
        from revo_lite.cli import main as cli_main
    except KeyboardInterrupt:
        print("revo-lite: interrupted", file=sys.stderr)
        return 130
    return cli_main()


if __name__ == "__main__":
    sys.exit(main())
