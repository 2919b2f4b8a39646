"""Files of a run directory: atomic writes and checked reads (JSON, torch), one error type.

Writing. Every file revo_lite writes goes through `atomic_write` (a temp file
``.<name>-<random>.tmp`` in the same folder, then `os.replace`), so a killed process
leaves either the old or the new file, never half of one. Temp files are created with
mode 0666 minus the umask, like any file `open()` creates (`tempfile.mkstemp` would make
them 0600, and the course folder unreadable to the group). A process killed while
writing leaves its temp file behind; `revo_lite.experiments.rundir.run_lock` removes such
files when the next process takes over the directory.

Reading. Files can still be damaged from outside (a full disk, a copy cut short, an
editor). Every reader here checks what it reads and raises `RunFileError` - a
`ValueError` naming the file and what to do about it - which the command line prints as
its one-line error. Nothing else in the package needs to know how files break.
"""

from __future__ import annotations

import json
import math
import os
import re
import secrets
from collections.abc import Callable
from pathlib import Path as FsPath
from typing import IO


class RunFileError(ValueError):
    """A run-directory file (or folder) that cannot be used, with the file and the remedy.

    `problem` is what is wrong with a damaged file, without the remedy (see `damaged`)."""

    problem = ""


class DamagedContent(ValueError):
    """A value in a file that nothing of revo_lite writes (a NaN multiplier, negative
    priorities), raised by the code that reads it: `load_torch` names it in its RunFileError."""


# What a user can do about a damaged file, by file name (default: the file is a cache).
REMEDIES = {
    "config.json": "the run's configuration is lost: start again with another --out",
    "metrics.csv": "restore it from a copy, or train again with another --out",
}
RECOMPUTE = "delete it: `train --resume` or `reproduce --resume` computes it again"


def remedy(path: FsPath) -> str:
    name = FsPath(path).name
    if name.startswith("policy_"):
        return "restore it from a copy, or train again with another --out"
    return REMEDIES.get(name, RECOMPUTE)


def damaged(path: FsPath, problem: str, fix: str | None = None) -> RunFileError:
    """The error for a file that is there but cannot be used; `fix`: what to do about it
    (default: `remedy`, which knows the files of a run directory)."""
    exc = RunFileError(f"{path} is damaged ({problem}); {fix or remedy(path)}")
    exc.problem = f"{FsPath(path).name}: {problem}"
    return exc


# ---------------------------------------------------------------------------
# Writing
# ---------------------------------------------------------------------------


def ensure_dir(folder: FsPath) -> FsPath:
    """Create `folder` (and its parents); a one-line RunFileError if that is impossible."""
    folder = FsPath(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except FileExistsError:  # mkdir's word for "a file is in the way"
        raise RunFileError(f"{folder} is a file where a folder should be") from None
    except NotADirectoryError:
        raise RunFileError(f"cannot create {folder}: a file is in its path") from None
    except OSError as exc:
        raise RunFileError(f"cannot create {folder}: {exc.strerror}") from None
    return folder


TEMP_SUFFIX = ".tmp"


def _open_temp(folder: FsPath, name: str) -> tuple[FsPath, IO[bytes]]:
    """A new, empty temp file ``.<name>-<random>.tmp`` in `folder`, open for writing.

    Like `tempfile.mkstemp` (O_EXCL: never an existing file), but with mode 0666, which the
    kernel reduces by the umask (and by a default ACL) exactly as for any new file."""
    while True:
        tmp = folder / f".{name}-{secrets.token_hex(4)}{TEMP_SUFFIX}"
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            continue
        return tmp, os.fdopen(fd, "wb")


def atomic_write(path: FsPath, write: Callable[[IO[bytes]], None]) -> None:
    """Write `path` through `write(binary file)` into a temp file, then os.replace.

    The one place every file of a run directory is written (text, JSON, CSV, torch
    checkpoints, figures). The data is fsync'ed before the rename, so that after a power
    cut the new name holds the new data, not an empty file."""
    path = FsPath(path)
    ensure_dir(path.parent)
    try:
        tmp, f = _open_temp(path.parent, path.name)
    except OSError as exc:
        raise RunFileError(f"cannot write {path}: {exc.strerror}") from None
    try:
        with f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as exc:  # disk full, a folder in the way, ...
        tmp.unlink(missing_ok=True)
        raise RunFileError(f"cannot write {path}: {exc.strerror or exc}") from exc
    except BaseException:  # KeyboardInterrupt included: no temp file left behind
        tmp.unlink(missing_ok=True)
        raise


def atomic_write_text(path: FsPath, text: str) -> None:
    """Write `text` (UTF-8) to `path` atomically."""
    atomic_write(path, lambda f: f.write(text.encode()))


def atomic_torch_save(obj, path: FsPath) -> None:
    """`torch.save` through a temp file and os.replace (checkpoints, policy snapshots)."""
    import torch

    atomic_write(path, lambda f: torch.save(obj, f))


# The names of the temp files this module writes (`_open_temp`: a dot, the target's name, a
# dash, 8 hex digits, ".tmp"), and the one other temp name of the package (the hard link
# `experiments.checkpoints.save_checkpoint` makes before a rename). Nothing else is ever
# removed as "stale".
_TEMP_NAME = re.compile(r"\.[^/]+-[0-9a-f]{8}" + re.escape(TEMP_SUFFIX))
LINK_TEMP_NAME = ".previous.pt-link" + TEMP_SUFFIX


def is_stale_temp_file(name: str) -> bool:
    """A temp file that only revo_lite writes: ``.<name>-<8 hex>.tmp`` of `atomic_write`,
    or ``.previous.pt-link.tmp`` of a checkpoint rotation."""
    return name == LINK_TEMP_NAME or _TEMP_NAME.fullmatch(name) is not None


# ---------------------------------------------------------------------------
# JSON
# ---------------------------------------------------------------------------


def _strict(value):
    """`value` with every NaN and infinity replaced by None (JSON has no such numbers)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _strict(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_strict(v) for v in value]
    return value


def write_json(path: FsPath, data) -> None:
    """Strict JSON (NaN and infinities written as null, which readers show as n/a)."""
    text = json.dumps(_strict(data), indent=1, sort_keys=True, allow_nan=False)
    atomic_write_text(path, text + "\n")


def read_json(path: FsPath, keys: tuple[str, ...] = ()):
    """The JSON value in `path`; with `keys`, it must be an object holding them.

    A missing file raises FileNotFoundError (callers test for it: caches, optional
    results); a file that is there but unusable raises RunFileError."""
    path = FsPath(path)
    try:
        value = json.loads(path.read_bytes().decode())
    except FileNotFoundError:
        raise
    except IsADirectoryError:
        raise RunFileError(f"{path} is a folder, not a file; remove it") from None
    except UnicodeDecodeError:
        raise damaged(path, "not text") from None
    except json.JSONDecodeError as exc:
        raise damaged(path, f"not valid JSON: {exc.msg}, line {exc.lineno}") from None
    if keys:
        if not isinstance(value, dict):
            raise damaged(path, f"a JSON {type(value).__name__}, not an object")
        missing = [k for k in keys if k not in value]
        if missing:
            raise damaged(path, f"no {', '.join(missing)}")
    return value


# ---------------------------------------------------------------------------
# Torch files
# ---------------------------------------------------------------------------


def load_torch(path: FsPath, use: Callable | None = None, fix: str | None = None):
    """`torch.load(path, weights_only=True)`, then `use(value)` if given; returns the result.

    Any failure - a truncated or foreign file, or content that `use` cannot take (wrong
    keys, shapes) - becomes a RunFileError naming the file and what to do (`fix`, default:
    the run directory's `remedy`; a file of the package says reinstall). Torch's own message is not
    passed on: for a non-tensor pickle it advises retrying with weights_only=False, i.e.
    running whatever code the file holds, which is the last thing to do with a damaged
    file."""
    import torch

    path = FsPath(path)
    if path.is_dir():
        exc = RunFileError(f"{path} is a folder, not a file; remove it")
        exc.problem = f"{path.name} is a folder, not a file"
        raise exc
    if not path.is_file():
        raise RunFileError(f"{path} is missing; {fix or remedy(path)}")
    try:
        value = torch.load(path, weights_only=True)
    except Exception:  # torch raises RuntimeError, EOFError, UnpicklingError, ...
        raise damaged(path, "truncated or not a torch file of revo_lite", fix) from None
    if use is None:
        return value
    try:
        return use(value)
    except DamagedContent as exc:  # the reader's own check: what is wrong, by name
        raise damaged(path, str(exc), fix) from None
    except (KeyError, TypeError, ValueError, AttributeError, RuntimeError, IndexError):
        raise damaged(path, "not what revo_lite saved there", fix) from None
