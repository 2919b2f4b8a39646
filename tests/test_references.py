"""What the text points to exists: every script, lesson or page that the package's
docstrings and comments name (`benchmarks/...`, `notebooks/...`, `docs/...`, `book/...`),
and every link of the README (files, and the anchors of the pages they point into); the
README's Python example prints what the README says it prints."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
# A repository path as the package's text names it: benchmarks/speed/bench_env.py,
# docs/results.md, book/ray.md, notebooks/exercises (ending at a word character: not the
# full stop after). A pattern (notebooks/0N_*.ipynb) names no one file: it is left out.
NAMED_PATH = re.compile(r"\b(?:benchmarks|notebooks|docs|book)/[\w./*-]*[\w*]")


def named_paths() -> dict[str, list[str]]:
    """path -> the places (file:line) in revo_lite/ that name it."""
    found: dict[str, list[str]] = {}
    for source in sorted((ROOT / "revo_lite").rglob("*.py")):
        for number, line in enumerate(source.read_text().splitlines(), 1):
            for path in NAMED_PATH.findall(line):
                if "*" in path:
                    continue
                where = f"{source.relative_to(ROOT)}:{number}"
                found.setdefault(path, []).append(where)
    return found


def test_the_package_names_scripts_lessons_and_pages_in_its_text():
    # the check below has something to check: the package points to each kind
    kinds = {path.split("/")[0] for path in named_paths()}
    assert kinds == {"benchmarks", "notebooks", "docs", "book"}


def test_every_script_lesson_and_page_the_package_names_exists():
    missing = [
        f"{path} (named in {', '.join(places)})"
        for path, places in named_paths().items()
        if not (ROOT / path).exists()
    ]
    assert not missing, "\n".join(missing)


# --------------------------------------------------------------------------- the README
README = ROOT / "README.md"
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")  # [text](target) and ![alt](target)


def heading_anchors(markdown: Path) -> set[str]:
    """The anchors GitHub (and the site's MyST, `myst_heading_anchors`) gives the headings
    of a Markdown page: lower case, punctuation dropped, spaces as hyphens."""
    anchors = set()
    in_code = False
    for line in markdown.read_text().splitlines():
        if line.startswith("```"):
            in_code = not in_code
        elif not in_code and line.startswith("#"):
            title = line.lstrip("#").strip().lower()
            anchors.add(re.sub(r"[^\w\- ]", "", title).replace(" ", "-"))
    return anchors


def readme_links() -> list[str]:
    return [t for t in LINK.findall(README.read_text()) if not t.startswith(("http:", "https:"))]


def test_the_readme_is_a_front_page_with_links_to_check():
    assert len(README.read_text().splitlines()) <= 150
    assert len(readme_links()) >= 10


@pytest.mark.parametrize("link", readme_links())
def test_every_readme_link_reaches_a_file_and_its_anchor(link):
    path, _, anchor = link.partition("#")
    target = ROOT / path if path else README
    assert target.is_file(), f"{link}: no file {target.relative_to(ROOT)}"
    if anchor:
        assert anchor in heading_anchors(target), f"{link}: no heading with anchor #{anchor}"


def test_the_readmes_python_example_prints_what_the_readme_says():
    text = README.read_text()
    example = re.search(r"```python\n(.*?)```\n\nprints[^\n]*\n\n```text\n(.*?)```", text, re.S)
    assert example, "the README's example and its printed output"
    code, printed = example.groups()
    assert len(code.splitlines()) <= 15
    res = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env=dict(os.environ, PYTHONPATH=str(ROOT), TQDM_DISABLE="1"),
    )
    assert res.returncode == 0, res.stderr
    assert res.stdout == printed
