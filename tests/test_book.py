"""The course site (`make book`, book/conf.py) builds in quick mode without the network and
without a warning: every lesson page shows the figures of its executed notebook, no page
shows an error, a traceback or a progress bar, every internal link and image resolves,
every image has alt text, nothing is loaded from the network (MathJax is served by the site
itself), and the exercises are shown unsolved. The student site holds no page of the
teacher's guide and no passage of any answer file; the teacher's site (`make book-teacher`)
holds the guide.

Three builds: the student site with the lessons executed in quick mode (the tests marked
`slow`, run by `make test-all`), and not executed (`make test`: links, offline, the
contents, no answers); the teacher's site, not executed.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from dataclasses import dataclass
from functools import cached_property
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest
from answer_helpers import ANSWER_FILES, passages, student_sources, words, words_of_folder

pytest.importorskip("myst_nb", reason="the book extra: pip install -e '.[book]'")

ROOT = Path(__file__).parents[1]
LESSONS = ["01_vehicle_dynamics", "02_vod", "03_ddpg", "04_prior_knowledge"]
PROGRESS_BAR = re.compile(r"\d+%\|.*\|\s*\d+/\d+|it/s\]")


VOID = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source"}
NOT_PROSE = {"pre", "code", "script", "style", "textarea"}


class Page(HTMLParser):
    """The tags (name, attributes), ids and text of one HTML page, and its prose: the text
    outside code, scripts and math."""

    def __init__(self, path: Path):
        super().__init__(convert_charrefs=True)
        self.path = path
        self.tags: list[tuple[str, dict[str, str]]] = []
        self.ids: set[str] = set()
        self.text: list[str] = []
        self.prose: list[str] = []
        self.open: list[tuple[str, bool]] = []  # (tag, inside code or math)
        self.feed(path.read_text(encoding="utf-8"))

    def handle_starttag(self, tag, attrs):
        attributes = {k: v or "" for k, v in attrs}
        self.tags.append((tag, attributes))
        if "id" in attributes:
            self.ids.add(attributes["id"])
        if tag not in VOID:
            inside = bool(self.open and self.open[-1][1])
            math = "math" in attributes.get("class", "").split()
            self.open.append((tag, inside or tag in NOT_PROSE or math))

    def handle_endtag(self, tag):
        while self.open:
            if self.open.pop()[0] == tag:
                break

    def handle_data(self, data):
        self.text.append(data)
        if not (self.open and self.open[-1][1]):
            self.prose.append(data)

    def all(self, tag: str) -> list[dict[str, str]]:
        return [a for t, a in self.tags if t == tag]

    def classes(self) -> set[str]:
        return {c for _, a in self.tags for c in a.get("class", "").split()}

    def links(self) -> list[tuple[str, str]]:
        """(tag, url) of every link and every resource the page loads."""
        out = []
        for tag, a in self.tags:
            for key in ("href", "src"):
                if a.get(key) and tag in {"a", "img", "link", "script", "iframe", "source"}:
                    out.append((tag, a[key]))
        return out


@dataclass
class Site:
    out: Path
    build: subprocess.CompletedProcess

    @property
    def html(self) -> Path:
        return self.out / "html"

    @cached_property
    def pages(self) -> dict[Path, Page]:
        """Every page of the site (not the theme's templates in _static)."""
        paths = sorted(self.html.rglob("*.html"))
        return {p: Page(p) for p in paths if "_static" not in p.relative_to(self.html).parts}

    @property
    def content(self) -> dict[Path, Page]:
        """The pages of the course (not the search page and the index of terms)."""
        skip = {self.html / "search.html", self.html / "genindex.html"}
        return {p: page for p, page in self.pages.items() if p not in skip}

    def page(self, name: str) -> Page:
        return self.pages[self.html / name]


BUILDS: dict[str, Site] = {}


@pytest.fixture
def site(request, tmp_path_factory) -> Site:
    """The site built once per session: the student site with the lessons executed (quick
    mode) or not, or the teacher's site (`-t teacher`), not executed."""
    mode = request.param
    if mode not in BUILDS:
        out = tmp_path_factory.mktemp(f"book_{mode}")
        env = {**os.environ, "REVO_LITE_QUICK": "1", "OMP_NUM_THREADS": "1"}
        env.pop("TQDM_DISABLE", None)  # book/conf.py switches the bars off itself
        command = [sys.executable, "-m", "sphinx", "-E", "-q", "-b", "html", "-c", "book"]
        command += ["-d", str(out / "doctrees"), "-w", str(out / "warnings.txt")]
        if mode in ("unexecuted", "teacher"):
            command += ["-D", "nb_execution_mode=off"]
        if mode == "teacher":
            command += ["-t", "teacher"]
        command += [".", str(out / "html")]
        build = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True)
        BUILDS[mode] = Site(out, build)
    return BUILDS[mode]


# The lessons executed take about 1 min of CPU (4 min on a loaded 2-core machine): `slow`.
EXECUTED = pytest.param("executed", marks=pytest.mark.slow)
BOTH = pytest.mark.parametrize("site", ["unexecuted", EXECUTED], indirect=True)
ONLY_EXECUTED = pytest.mark.parametrize("site", [EXECUTED], indirect=True)
ONLY_UNEXECUTED = pytest.mark.parametrize("site", ["unexecuted"], indirect=True)
EVERY_FLAVOUR = pytest.mark.parametrize("site", ["unexecuted", EXECUTED, "teacher"], indirect=True)
TEACHERS_SITE = pytest.mark.parametrize("site", ["teacher"], indirect=True)
GUIDE_PAGES = ["notebooks/TEACHERS.html", "notebooks/exercises/README.html"]
GUIDE_PAGES += [f"notebooks/teachers/{name}.html" for name in ("answers", "exam", "capstone")]


def resolve(page: Path, url: str) -> tuple[Path, str]:
    parts = urlsplit(url)
    target = (page.parent / unquote(parts.path)).resolve() if parts.path else page
    return target, parts.fragment


@EVERY_FLAVOUR
def test_the_site_builds_without_a_warning(site):
    assert site.build.returncode == 0, site.build.stderr[-5000:]
    warnings = (site.out / "warnings.txt").read_text()
    assert warnings == "", warnings


@ONLY_EXECUTED
@pytest.mark.parametrize("lesson", LESSONS)
def test_a_lesson_page_shows_every_figure_of_its_executed_notebook(site, lesson):
    executed = json.loads((site.out / "jupyter_execute/notebooks" / f"{lesson}.ipynb").read_text())
    outputs = [o for c in executed["cells"] if c["cell_type"] == "code" for o in c["outputs"]]
    figures = [o for o in outputs if "image/png" in o.get("data", {})]
    assert figures, f"{lesson} executed without a figure"
    page = site.page(f"notebooks/{lesson}.html")
    shown = [img["src"] for img in page.all("img") if "_images/" in img.get("src", "")]
    assert len(shown) == len(figures)
    for src in shown:
        assert resolve(page.path, src)[0].stat().st_size > 1000, src


@ONLY_EXECUTED
def test_no_page_shows_an_error_a_traceback_or_a_progress_bar(site):
    for path, page in site.content.items():
        text = "".join(page.text)
        outputs = [a["class"].split() for a in page.all("div") if "output" in a.get("class", "")]
        assert not [c for c in outputs if {"stderr", "traceback", "error"} & set(c)], path
        assert "Traceback (most recent call last)" not in text, path
        assert not PROGRESS_BAR.search(text), (path, PROGRESS_BAR.search(text))


@BOTH
def test_every_formula_is_typeset_as_math_not_shown_as_tex(site):
    """A formula the Markdown parser did not take as math shows up as TeX, dollars and all,
    in the prose (a `|` inside $...$ ends a table cell; $$...$$ inside a paragraph needs
    myst_dmath_double_inline)."""
    tex = re.compile(r"\$|\\(frac|sqrt|kappa|alpha|mu|le|text)\b")
    shown = []
    for path, page in site.content.items():
        prose = "".join(page.prose)
        shown += [
            (path.relative_to(site.html), prose[m.start() - 20 : m.end() + 20])
            for m in tex.finditer(prose)
        ]
    assert shown == []


@EVERY_FLAVOUR
def test_every_internal_link_and_image_resolves(site):
    broken = []
    for path, page in site.pages.items():
        for _, url in page.links():
            if urlsplit(url).scheme or url.startswith("//"):
                continue  # external: a link to read elsewhere, checked below not to be loaded
            target, fragment = resolve(path, url)
            if not target.is_file():
                broken.append((path.relative_to(site.html), url))
            elif fragment and target.suffix == ".html":
                ids = site.pages[target].ids if target in site.pages else Page(target).ids
                if fragment not in ids:
                    broken.append((path.relative_to(site.html), url))
    assert broken == []


@BOTH
def test_nothing_is_loaded_from_the_network_and_mathjax_is_served_locally(site):
    for path, page in site.pages.items():
        for tag, url in page.links():
            if tag != "a":  # what the page loads: scripts, style sheets, images, frames
                assert not (urlsplit(url).scheme or url.startswith("//")), (path, url)
    for css in site.html.rglob("*.css"):
        assert not re.search(r"url\(\s*['\"]?(https?:)?//", css.read_text(errors="replace")), css
    lesson = site.page("notebooks/02_vod.html")
    mathjax = [s["src"] for s in lesson.all("script") if "mathjax" in s.get("src", "")]
    assert mathjax and resolve(lesson.path, mathjax[0])[0].is_file()
    fonts = site.html / "_static/mathjax/output/chtml/fonts/woff-v2"
    assert len(list(fonts.glob("*.woff"))) > 10
    assert lesson.classes() & {"math", "math notranslate nohighlight"}


@ONLY_EXECUTED
def test_every_image_has_alt_text(site):
    """The lessons' figures get theirs from the cell metadata
    ``{"mystnb": {"image": {"alt": "..."}}}`` (myst-nb; book/conf.py gives it to the frame of
    lesson 4's animation too); without one, Sphinx writes the file's path as alt."""
    missing = []
    for path, page in site.pages.items():
        for img in page.all("img"):
            alt = img.get("alt", "").strip()
            if not alt or alt == img.get("src") or re.search(r"\.(png|svg|jpe?g|gif)$", alt):
                missing.append((path.relative_to(site.html), img.get("src") or img.get("id")))
    assert missing == []


@BOTH
def test_the_exercises_are_unsolved_and_no_solution_or_other_repository_file_is_published(site):
    source = (ROOT / "notebooks/exercises/exercises.ipynb").read_text()
    stubs = source.count("raise NotImplementedError")
    assert stubs >= 1
    page = site.page("notebooks/exercises/exercises.html")
    assert "".join(page.text).count("raise NotImplementedError") == stubs
    assert "cell_output" not in page.classes()  # shown as students get it, not executed
    assert not [p for p in site.html.rglob("*solutions*")]
    # a link to a repository file that is not a page shows its path, not a copy in the site
    downloads = [p for p in (site.html / "_downloads").rglob("*") if p.is_file()]
    assert [p for p in downloads if p.suffix != ".png"] == []


@ONLY_UNEXECUTED
def test_the_student_sites_contents_list_the_lessons_exercises_and_results_and_no_guide(site):
    front = site.page("book/index.html")
    linked = {resolve(front.path, a["href"])[0] for a in front.all("a") if "href" in a}
    expected = [f"notebooks/{lesson}.html" for lesson in LESSONS]
    expected += ["notebooks/exercises/exercises.html", "docs/results.html"]
    for name in expected:
        assert (site.html / name).resolve() in linked, name
    assert site.page("index.html").all("meta")[0]["content"].endswith("book/index.html")
    published = [p.relative_to(site.html) for p in site.html.rglob("*")]
    published = [str(p) for p in published if p.parts[0] != "_static"]
    assert not [p for p in published if "TEACHERS" in p or "teachers" in p or "README" in p]
    assert "For teachers" not in "".join(front.text)


@TEACHERS_SITE
def test_the_teachers_site_adds_the_guide_to_the_contents(site):
    front = site.page("book/index.html")
    linked = {resolve(front.path, a["href"])[0] for a in front.all("a") if "href" in a}
    expected = [f"notebooks/{lesson}.html" for lesson in LESSONS] + GUIDE_PAGES
    expected += ["notebooks/exercises/exercises.html", "docs/results.html"]
    for name in expected:
        assert (site.html / name).resolve() in linked, name
    assert not [p for p in site.html.rglob("*solutions*")]


@pytest.fixture(scope="module")
def allowed() -> str:
    return words("\n".join(p.read_text(encoding="utf-8") for p in student_sources()))


@BOTH
@pytest.mark.parametrize("answer_file", ANSWER_FILES, ids=lambda p: p.name)
def test_no_passage_of_an_answer_file_is_in_the_student_site(site, allowed, answer_file):
    """Every file of the student site (its pages' text, the sources it copies, the search
    index) holds no passage of the solutions, the guide, the answers, the exam or the
    capstone."""
    published = words_of_folder(site.html, skip=("_static",))
    found = passages(answer_file, allowed)
    assert len(found) >= 20, "too few passages to tell the file"
    assert [p for p in found if f" {p} " in published] == []


@TEACHERS_SITE
@pytest.mark.parametrize(
    "answer_file", [p for p in ANSWER_FILES if p.suffix == ".md"], ids=lambda p: p.name
)
def test_the_teachers_pages_show_the_guides_passages(site, allowed, answer_file):
    """The search above finds a guide page's passages in its HTML page (not only in the
    copied source): at least 90 % of them, the rest being runs across a link's address."""
    pages = words_of_folder(site.html, skip=("_static", "_sources"))
    found = passages(answer_file, allowed)
    shown = [p for p in found if f" {p} " in pages]
    assert len(shown) >= 0.9 * len(found), (answer_file.name, len(shown), len(found))
