"""Print what a benchmark result depends on: date, commit, CPU, cores and library versions.

python benchmarks/machine.py
"""

from __future__ import annotations

import datetime
import os
import platform
import subprocess
from importlib.metadata import PackageNotFoundError, version

PACKAGES = ("numpy", "torch", "pymunk", "gymnasium", "toppra", "stable-baselines3")


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def main() -> None:
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
        # (benchmarks/results.txt is the file `make bench` is writing: not a code change.)
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--", ".", ":!benchmarks/results.txt"],
            capture_output=True,
            text=True,
        )
        commit += " (uncommitted changes)" if dirty.stdout.strip() else ""
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    now = datetime.datetime.now(datetime.timezone.utc)
    print(f"date             : {now:%Y-%m-%d %H:%M} UTC")
    print(f"commit           : {commit}")
    print(f"machine          : {cpu_model()}, {os.cpu_count()} cores, {platform.system()}")
    print(f"python           : {platform.python_version()}")
    for name in PACKAGES:
        try:
            print(f"{name:17s}: {version(name)}")
        except PackageNotFoundError:
            print(f"{name:17s}: not installed")


if __name__ == "__main__":
    main()
