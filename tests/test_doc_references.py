"""Every reference to a section of docs/results.md names a section that exists.

The lessons, the teacher's guide, the docs and the docstrings cite docs/results.md by section
number ("docs/results.md §4", "results.md, section 6", "results.md sections 2 and 6"). When
results.md is reorganised, such a reference silently points elsewhere; this test reads the
numbers of its `## N.` headings and checks every reference against them.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results.md"
SEARCHED = ("notebooks", "docs", "revo_lite")
SUFFIXES = (".py", ".md")  # the .ipynb files are the .py files' pairs

NUMBER = r"\d+[a-z]?(?:\.\d+)*"
# "results.md" (also inside a Markdown link: "results.md](../docs/results.md)"), then within
# a few characters "§N" or "section(s) N", and more numbers joined by ",", "and" or "-".
REFERENCE = re.compile(
    r"results\.md(?:\]\([^)]*\))?[`*]*[,:]?\s*\(?\s*"
    rf"(?:§\s*|sections?\s+)({NUMBER}(?:\s*(?:,|and|-|–)\s*(?:§\s*)?{NUMBER})*)",
    re.IGNORECASE,
)


def section_numbers() -> set[str]:
    """The numbers of docs/results.md's `## N. Title` headings."""
    return set(re.findall(r"^## (\d+)\. ", RESULTS.read_text(), re.MULTILINE))


def as_prose(text: str) -> str:
    """The text with line breaks and comment markers (`# `, `#`) joined into spaces, so
    that a reference broken over two comment lines reads as one."""
    return re.sub(r"\s*\n\s*#*\s*", " ", text)


def references(text: str) -> list[str]:
    """Every section number cited after "results.md" in `text`."""
    cited = []
    for match in REFERENCE.finditer(as_prose(text)):
        cited += re.findall(NUMBER, match.group(1))
    return cited


def searched_files() -> list[Path]:
    return sorted(
        path
        for folder in SEARCHED
        for path in (ROOT / folder).rglob("*")
        if path.suffix in SUFFIXES and path.is_file() and path != RESULTS
    )


def test_the_reference_pattern_reads_the_forms_the_course_uses():
    text = (
        "docs/results.md §4.2; results.md, section 6, says; (docs/results.md\n"
        "# section 3); results.md sections 2 and 6; results.md §1 and §1b;"
        " [results.md](../docs/results.md), section 5"
    )
    assert references(text) == ["4.2", "6", "3", "2", "6", "1", "1b", "5"]


def test_results_md_has_its_numbered_sections():
    assert {"1", "2", "6"} <= section_numbers()


def test_every_results_md_section_reference_names_a_section_that_exists():
    sections = section_numbers()
    dead = [
        f"{path.relative_to(ROOT)}: {number}"
        for path in searched_files()
        for number in references(path.read_text(errors="replace"))
        if number not in sections
    ]
    assert not dead, f"results.md has sections {sorted(sections, key=int)}; cited: {dead}"
