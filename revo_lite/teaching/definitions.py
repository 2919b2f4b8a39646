"""What of a submitted notebook grading runs: the definitions the graded functions need.

The notebook is read as JSON (`code_cells`), nothing of it executed. Of its code cells,
`definitions` keeps the top-level statements that define a name the graded functions need,
transitively: imports, `def`s, classes, assignments to plain names (`G = 9.81`). No other
statement runs: no check cell, no print, no loop, no call at the top of a cell. What a
function uses is read by Python's own `symtable` (the global names its body reads).
"""

from __future__ import annotations

import ast
import json
import symtable
import threading
from typing import NamedTuple

# Grading reads several notebooks at once, one thread each. CPython 3.11's `ast.parse` keeps
# one depth counter per interpreter, not per thread: it sets it at its start (from the calling
# thread's stack depth) and checks it at its end. When a parse lets another thread run (a
# garbage collection that calls a __del__) and that thread parses too, the first parse ends
# with "SystemError: AST constructor recursion depth mismatch" (CPython gh-106905, fixed by
# PR 113035 in December 2023, after 3.11.7, the Python CI runs on). So the grader's threads
# parse one notebook at a time (they parse nothing else: a submission's code runs, and its
# tracebacks form, in its sandbox's own process).
_PARSE_LOCK = threading.Lock()


class Statement(NamedTuple):
    """A top-level statement of a code cell that defines names."""

    cell: int  # the cell's number in the notebook, 1 = the first cell
    source: str
    binds: frozenset[str]  # the names it defines ("*": a star import)
    uses: frozenset[str]  # the global names it, or the functions it defines, read


def code_cells(data: bytes) -> list[tuple[int, str]]:
    """(number, source) of a notebook's code cells; ValueError if it is not a notebook."""
    try:
        nb = json.loads(data)
    except (ValueError, RecursionError):
        raise ValueError("not a notebook (not JSON)") from None
    cells = nb.get("cells") if isinstance(nb, dict) else None
    if not isinstance(cells, list) or not all(isinstance(c, dict) for c in cells):
        raise ValueError("not a notebook (no list of cells)")
    out = []
    for number, cell in enumerate(cells, 1):
        source = cell.get("source", "")
        if isinstance(source, list) and all(isinstance(s, str) for s in source):
            source = "".join(source)
        if cell.get("cell_type") == "code" and isinstance(source, str):
            out.append((number, source))
    return out


def definitions(cells: list[tuple[int, str]], names) -> tuple[list[dict], list[str]]:
    """The statements that define `names` and what they use, in notebook order, as the
    sandbox runs them ({"cell", "source"}); and notes for the feedback (cells that are not
    Python). A statement is kept when it binds a needed name: an import, a `def`, a
    `class`, or an assignment to plain names; every binding of a needed name is kept (the
    last one wins, as when the notebook runs top to bottom)."""
    statements, notes = [], []
    for number, source in cells:
        # IPython's magics and shell lines (%..., !...) are not Python: blank lines here
        lines = source.splitlines()
        python = "\n".join("" if ln.lstrip().startswith(("%", "!")) else ln for ln in lines)
        try:
            with _PARSE_LOCK:
                tree = ast.parse(python)
        except SyntaxError as exc:
            notes.append(f"cell {number} is not valid Python (line {exc.lineno}): not graded")
            continue
        statements += [s for node in tree.body if (s := _statement(number, node))]
    needed, kept = set(names), set()
    while True:
        new = {
            i
            for i, s in enumerate(statements)
            if i not in kept and (s.binds & needed or "*" in s.binds)
        }
        if not new:
            break
        kept |= new
        for i in new:
            needed |= statements[i].uses
    program = [{"cell": s.cell, "source": s.source} for i, s in enumerate(statements) if i in kept]
    return program, notes


def _statement(cell: int, node: ast.stmt) -> Statement | None:
    if isinstance(node, ast.ImportFrom) and node.module == "__future__":
        return None
    if isinstance(node, ast.Import | ast.ImportFrom):
        binds = {a.asname or a.name.split(".")[0] for a in node.names}
    elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
        binds = {node.name}
    elif isinstance(node, ast.Assign):
        binds = set().union(*(_plain_names(t) or {""} for t in node.targets))
    elif isinstance(node, ast.AnnAssign | ast.AugAssign) and isinstance(node.target, ast.Name):
        binds = {node.target.id} if getattr(node, "value", None) is not None else set()
    else:
        return None
    if not binds or "" in binds:  # `x.attr = ...`, `x[0] = ...`: not a definition
        return None
    source = ast.unparse(node)
    return Statement(cell, source, frozenset(binds), frozenset(_global_names(source)))


def _plain_names(target: ast.expr) -> set[str]:
    """The names `target` assigns when it is made of names only (a, (a, b), *a), else {}."""
    if isinstance(target, ast.Name):
        return {target.id}
    if isinstance(target, ast.Starred):
        return _plain_names(target.value)
    if isinstance(target, ast.Tuple | ast.List):
        parts = [_plain_names(t) for t in target.elts]
        return set().union(*parts) if all(parts) else set()
    return set()


def _global_names(source: str) -> set[str]:
    """The global names a statement reads, inside the functions it defines too."""

    def walk(table: symtable.SymbolTable) -> set[str]:
        found = {
            s.get_name()
            for s in table.get_symbols()
            if s.is_referenced() and (table.get_type() == "module" or s.is_global())
        }
        return found.union(*(walk(child) for child in table.get_children()))

    return walk(symtable.symtable(source, "<cell>", "exec"))
