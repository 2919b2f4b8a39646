"""What the package's commands share (`revo-lite`, `python -m revo_lite.teaching.grade`):
one-line argparse errors, positive integers, SIGTERM taken as Ctrl-C.

Each command catches KeyboardInterrupt in its `main` and ends with one line and exit code
130; `interrupted` makes SIGTERM take the same way out (workers stopped, files closed)
instead of dying mid-write.
"""

from __future__ import annotations

import argparse


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text}")
    return value


class OneLineParser(argparse.ArgumentParser):
    """argparse, with its errors on one line like every other error of the command
    (argparse prints the usage first; --help has it)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def interrupted(*_) -> None:
    """The SIGTERM handler: SIGTERM as Ctrl-C."""
    raise KeyboardInterrupt
