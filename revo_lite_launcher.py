"""The `revo-lite` command's entry point: the command line of `revo_lite.cli`, and a Ctrl-C
that arrives while the package is still being imported (numpy, gymnasium: the first
second) ends with one line and exit code 130, as it does at every later moment.

It lives outside the package because importing anything inside `revo_lite` first runs
`revo_lite/__init__.py`, whose imports are exactly the window to cover.
"""

import sys


def main() -> int:
    try:
        from revo_lite.cli import main as cli_main
    except KeyboardInterrupt:
        print("revo-lite: interrupted", file=sys.stderr)
        return 130
    return cli_main()


if __name__ == "__main__":
    sys.exit(main())
