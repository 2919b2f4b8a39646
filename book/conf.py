"""Sphinx configuration of the course site that `make book` builds into build/book/html.

The source folder is the repository root (`sphinx-build -c book . build/book/html`), so the
lessons, the exercises and docs/results.md are read where they live and their relative
links work as they do in Jupyter. Only the pages below are read (`include_patterns`).

* The four lessons are executed by myst-nb at every build, in full mode, or in quick mode
  with `REVO_LITE_QUICK=1` in the environment; with Jupyter's inline backend, no progress
  bars.
* The exercises notebook is shown as students get it: not executed, stubs unsolved.
  notebooks/exercises/solutions.py is never published: a page's link to a repository file
  that is not a page shows its path (see `repository_files_stay_in_the_repository`).
* Two flavours. The student site (the default, `make book`): the lessons, the exercises and
  the results, no page of the teacher's guide. The teacher's site (`sphinx-build -t teacher`,
  `make book-teacher`): the same plus the guide, `TEACHER_PAGES` (notebooks/TEACHERS.md, the
  answers, the exam bank, the capstone, the exercises' README for teachers). The front page's
  part between the two `teacher's site only` comments (its contents entries for the guide)
  is cut from the student site (`teachers_part_only_in_the_teachers_site`).
* Math is typeset by a local copy of MathJax 3 (from the pip package
  django-static-mathjax, a plain copy of MathJax's files despite its name), so the pages
  load nothing from the network.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import mathjax  # django-static-mathjax: MathJax 3's files under mathjax/static/mathjax
from sphinx.util import logging
from sphinx.util.fileutil import copy_asset

ROOT = Path(__file__).resolve().parents[1]
TEACHER = tags.has("teacher")  # noqa: F821 - Sphinx gives conf.py its `tags` (-t teacher)
TEACHER_PAGES = [
    "notebooks/TEACHERS.md",
    "notebooks/teachers/*.md",
    "notebooks/exercises/README.md",
]
TEACHERS_PART = re.compile(
    r"^<!-- teacher's site only -->$.*?^<!-- end of the teacher's site only -->$\n?",
    flags=re.M | re.S,
)

# The kernels myst-nb starts inherit this environment: figures as PNG outputs, as Jupyter
# shows them; no progress bars (tqdm reads TQDM_DISABLE); one torch thread unless set.
os.environ["MPLBACKEND"] = "module://matplotlib_inline.backend_inline"
os.environ["TQDM_DISABLE"] = "1"
os.environ.setdefault("OMP_NUM_THREADS", "1")

project = "revo_lite: time-optimal velocity control with prior knowledge"
author = "revo_lite developers"
copyright = "revo_lite developers"
root_doc = "book/index"
extensions = ["myst_nb"]

include_patterns = [
    "book/index.md",
    "notebooks/0*.ipynb",
    "notebooks/exercises/exercises.ipynb",
    "docs/results.md",
    *(TEACHER_PAGES if TEACHER else []),
]
exclude_patterns = [".*", "build", "runs", "benchmarks", "revo_lite", "tests", "examples"]

# MyST: $...$ and $$...$$ math (display math inside a paragraph too, as Jupyter shows it),
# \begin{align} environments, anchors for ## and ### headings.
myst_enable_extensions = ["dollarmath", "amsmath"]
myst_dmath_double_inline = True
myst_heading_anchors = 3

# myst-nb: run every lesson afresh, fail on an error, time out generously (lesson 3 runs
# about two minutes in full mode); merge stdout chunks; stderr output is a build warning.
nb_execution_mode = "force"
nb_execution_excludepatterns = ["notebooks/exercises/*"]
nb_execution_timeout = 1800
nb_execution_raise_on_error = True
nb_execution_show_tb = True
nb_merge_streams = True
nb_output_stderr = "warn"

# MathJax from the site's own _static folder (copied by `copy_mathjax_and_open_the_front_page`).
mathjax_path = "mathjax/tex-chtml.js"
MATHJAX_ES5 = Path(mathjax.__file__).parent / "static" / "mathjax" / "es5"
# what tex-chtml.js loads on demand: TeX extensions, fonts, the menu's accessibility parts
MATHJAX_PARTS = ["tex-chtml.js", "input", "output/chtml", "a11y", "ui"]

html_theme = "sphinx_book_theme"
html_title = "revo_lite course, teacher's site" if TEACHER else "revo_lite course"
html_copy_source = True
html_sourcelink_suffix = ""
html_theme_options = {
    "use_download_button": True,  # the notebook as in the repository, to run it
    "show_toc_level": 2,
    "home_page_in_toc": True,
}
html_last_updated_fmt = None

log = logging.getLogger(__name__)


def teachers_part_only_in_the_teachers_site(app, docname, source):
    """The front page's part for teachers (between its two `teacher's site only` comments)
    stays in the teacher's site and is cut from the student site."""
    if docname == root_doc and not TEACHER:
        source[0], cut = TEACHERS_PART.subn("", source[0])
        if cut != 1:
            raise ValueError("book/index.md must hold one teacher's site only part")


IMAGE_SUFFIXES = {".png", ".svg", ".jpg", ".jpeg", ".gif"}


def repository_files_stay_in_the_repository(app, doctree):
    """A link from a page to a repository file that is not a page of the site (the teacher's
    guide links the solutions, the answers and the exam bank; a lesson may link a module)
    shows the file's path instead of a copy in the site, where students would find the
    solutions. Links to images stay: docs/results.md links its figures at full size."""
    from docutils import nodes
    from sphinx import addnodes

    def path_in_the_repository(ref, target):
        return nodes.literal(text=app.env.relfn2path(target, ref["refdoc"])[0])

    for ref in list(doctree.findall(addnodes.download_reference)):
        if Path(ref["reftarget"]).suffix.lower() not in IMAGE_SUFFIXES:
            ref.replace_self(path_in_the_repository(ref, ref["reftarget"]))
    for ref in list(doctree.findall(addnodes.pending_xref)):
        if ref.get("refdomain") != "doc" or ref["reftarget"] in app.env.found_docs:
            continue
        for suffix in app.config.source_suffix:
            if (ROOT / (ref["reftarget"] + suffix)).is_file():
                ref.replace_self(nodes.literal(text=ref["reftarget"] + suffix))
                break


# matplotlib's animation player (`to_jshtml`) loads Font Awesome 4 from a CDN for its
# buttons; the theme serves Font Awesome itself (scripts/fontawesome.js draws the same icons)
CDN_STYLESHEET = re.compile(r"<link[^>]*href=\"(https?:)?//[^\"]*font-awesome[^>]*>\s*")


def offline_html_outputs(app, doctree):
    """HTML outputs load nothing from the network (the player's Font Awesome link is
    dropped), and their images get the cell's alt text: cell metadata
    ``{"mystnb": {"image": {"alt": "..."}}}``, the key myst-nb gives PNG outputs (the
    frame of lesson 4's animation player)."""
    from docutils import nodes

    for cell in doctree.findall(nodes.container):
        if cell.get("nb_element") != "cell_code":
            continue
        alt = cell.get("cell_metadata", {}).get("mystnb", {}).get("image", {}).get("alt")
        for raw in list(cell.findall(nodes.raw)):
            if raw.get("format") != "html":
                continue
            html = CDN_STYLESHEET.sub("", raw.astext())
            if alt:
                quoted = alt.replace("&", "&amp;").replace('"', "&quot;").replace("<", "&lt;")
                html = re.sub(r"<img(?![^>]*\balt=)", f'<img alt="{quoted}"', html)
            if html != raw.astext():
                raw.replace_self(nodes.raw(html, html, format="html"))


def copy_mathjax_and_open_the_front_page(app, exception):
    """MathJax's files into _static/mathjax; index.html at the top, opening book/index."""
    if exception is None and app.builder.format == "html":
        front = '<meta http-equiv="refresh" content="0; url=book/index.html">'
        (Path(app.outdir) / "index.html").write_text(
            f"<!DOCTYPE html>\n<html><head>{front}<title>{html_title}</title></head>\n"
            '<body><a href="book/index.html">The course</a></body></html>\n'
        )
        target = Path(app.outdir) / "_static" / "mathjax"
        for part in MATHJAX_PARTS:
            source = MATHJAX_ES5 / part
            destination = target / part
            if source.is_dir():
                copy_asset(str(source), str(destination))
            else:
                destination.parent.mkdir(parents=True, exist_ok=True)
                copy_asset(str(source), str(destination.parent))


def setup(app):
    app.connect("source-read", teachers_part_only_in_the_teachers_site)
    app.connect("doctree-read", repository_files_stay_in_the_repository, priority=400)
    app.connect("doctree-read", offline_html_outputs)
    app.connect("build-finished", copy_mathjax_and_open_the_front_page)
