"""What the release and site tests share: the answer files, and passages that give them away.

A passage is a run of `WORDS` consecutive words (lower case letters and digits; punctuation,
markup and math delimiters dropped, so that a passage of a Markdown file is found in the HTML
page made from it too) of an answer file that occurs nowhere in what students may see: the
lessons, the exercises notebook, the results page, the site's front page, the README and the
package's own source. Such a passage found in a student bundle or site means that the
answer file, or a part of it, was published. (A question the guide quotes from a lesson is
no passage: the lesson holds it too.)
"""

from __future__ import annotations

import io
import json
import re
import zipfile
from html.parser import HTMLParser
from pathlib import Path

ROOT = Path(__file__).parents[1]
NOTEBOOKS = ROOT / "notebooks"
ANSWER_FILES = [
    NOTEBOOKS / "exercises" / "solutions.py",
    NOTEBOOKS / "exercises" / "README.md",  # for teachers: says where the key is
    NOTEBOOKS / "TEACHERS.md",
    *sorted(p for p in (NOTEBOOKS / "teachers").iterdir() if p.is_file()),
]
WORDS = 8
TEXT_SUFFIXES = {".py", ".md", ".txt", ".json", ".csv", ".ipynb", ".html", ".js", ".cfg", ""}


def student_sources() -> list[Path]:
    """What students may see, as sources: lessons, notebook, results, front page, README,
    package."""
    return [
        ROOT / "README.md",
        ROOT / "book" / "index.md",
        ROOT / "docs" / "results.md",
        *sorted(NOTEBOOKS.glob("0*.py")),
        NOTEBOOKS / "exercises" / "exercises.py",
        *sorted((ROOT / "revo_lite").rglob("*.py")),
    ]


def words(text: str) -> str:
    """The text as its words, one space apart, with a space at each end."""
    return " " + " ".join(re.findall(r"[a-z0-9]+", text.lower())) + " "


def passages(path: Path, allowed: str) -> list[str]:
    """The passages of answer file `path`: every run of WORDS words (end to end) that is not
    in `allowed` (the words of what students may see)."""
    w = words(path.read_text(encoding="utf-8")).split()
    runs = [" ".join(w[i : i + WORDS]) for i in range(0, len(w) - WORDS + 1, WORDS)]
    return [r for r in dict.fromkeys(runs) if f" {r} " not in allowed]


class _Text(HTMLParser):
    def __init__(self, html: str):
        super().__init__(convert_charrefs=True)
        self.parts: list[str] = []
        self.feed(html)

    def handle_data(self, data):
        self.parts.append(data)


def text_of(name: str, data: bytes) -> str:
    """The readable text of a file: an HTML page's text, a notebook's cells and outputs, every
    member of a zip (a wheel), else the file as text."""
    suffix = Path(name).suffix.lower()
    if suffix in {".whl", ".zip"}:
        with zipfile.ZipFile(io.BytesIO(data)) as z:
            return "\n".join(text_of(n, z.read(n)) for n in z.namelist() if not n.endswith("/"))
    if suffix not in TEXT_SUFFIXES:
        return ""
    text = data.decode("utf-8", errors="replace")
    if suffix == ".html":
        return " ".join(_Text(text).parts)
    if suffix == ".ipynb":
        try:
            cells = json.loads(text)["cells"]
        except (ValueError, KeyError, TypeError):
            return text
        parts = []
        for cell in cells:
            parts.append("".join(cell.get("source", "")))
            for output in cell.get("outputs", []):
                parts.append("".join(output.get("text", "")))
                parts += ["".join(v) for v in output.get("data", {}).values() if v]
        return "\n".join(parts)
    return text


def words_of_folder(folder: Path, skip: tuple[str, ...] = ()) -> str:
    """The words of every file under `folder` (wheels and zips opened), but folders named in
    `skip`."""
    texts = []
    for path in sorted(folder.rglob("*")):
        if path.is_file() and not set(path.relative_to(folder).parts) & set(skip):
            texts.append(text_of(path.name, path.read_bytes()))
    return words("\n".join(texts))
