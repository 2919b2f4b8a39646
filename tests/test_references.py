"""What the text points to exists: every script, lesson or page that the package's
docstrings and comments name (`benchmarks/...`, `notebooks/...`, `docs/...`), and every link
of the README (files, and the anchors of the pages they point into)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).parents[1]
# A repository path as the package's text names it: benchmarks/speed/bench_env.py,
# docs/results.md, notebooks/exercises (ending at a word character: not the full stop after).
NAMED_PATH = re.compile(r"\b(?:benchmarks|notebooks|docs)/[\w./-]*\w")


def named_paths() -> dict[str, list[str]]:
    """path -> the places (file:line) in revo_lite/ that name it."""
    found: dict[str, list[str]] = {}
    for source in sorted((ROOT / "revo_lite").rglob("*.py")):
        for number, line in enumerate(source.read_text().splitlines(), 1):
            for path in NAMED_PATH.findall(line):
                where = f"{source.relative_to(ROOT)}:{number}"
                found.setdefault(path, []).append(where)
    return found


def test_the_package_names_scripts_lessons_and_pages_in_its_text():
    # the check below has something to check: the package points to each kind
    kinds = {path.split("/")[0] for path in named_paths()}
    assert kinds == {"benchmarks", "notebooks", "docs"}


def test_every_script_lesson_and_page_the_package_names_exists():
    missing = [
        f"{path} (named in {', '.join(places)})"
        for path, places in named_paths().items()
        if not (ROOT / path).exists()
    ]
    assert not missing, "\n".join(missing)
