"""Run directories on disk: atomic writes, strict JSON, the metrics CSV, locks, config checks.

Writing. Every file of a run directory is written through `atomic_write` (a temp file
``.<name>-<random>.tmp`` in the same folder, then `os.replace`), so a killed process
leaves either the old or the new file, never half of one. Temp files are created with
mode 0666 minus the umask, like any file `open()` creates (`tempfile.mkstemp` would make
them 0600, and the course folder unreadable to the group). A process killed while
writing leaves its temp file behind; `run_lock` removes such files when the next process
takes over the directory.

Reading. Files can still be damaged from outside (a full disk, a copy cut short, an
editor). Every reader here checks what it reads and raises `RunFileError` - a
`ValueError` naming the file and what to do about it - which the command line prints as
its one-line error. Nothing else in the package needs to know how files break.

Locking. `run_lock` takes an exclusive `fcntl.flock` on ``<run dir>/.lock`` (Linux and
macOS; the lock goes away with the process, even after kill -9), so a second process
writing the same run directory is refused instead of interleaving with the first. (On
Windows there is no flock: there the directory is not locked.) flock is advisory and
unreliable on some network file systems; run directories belong on a local disk.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import secrets
import subprocess
from collections.abc import Callable, Iterator
from pathlib import Path as FsPath
from typing import IO

try:
    import fcntl
except ImportError:  # Windows: no flock; run directories are then not locked
    fcntl = None


class RunFileError(ValueError):
    """A run-directory file (or folder) that cannot be used, with the file and the remedy.

    `problem` is what is wrong with a damaged file, without the remedy (see `damaged`)."""

    problem = ""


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


def damaged(path: FsPath, problem: str) -> RunFileError:
    """The error for a file that is there but cannot be used."""
    exc = RunFileError(f"{path} is damaged ({problem}); {remedy(path)}")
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


def is_stale_temp_file(name: str) -> bool:
    """A temp file of `atomic_write` (also ``.ddpg-*.tmp`` and ``*.tmp.png`` of older
    versions). Only revo_lite writes dot-files ending in .tmp into a run directory."""
    return (name.startswith(".") and name.endswith(TEMP_SUFFIX)) or name.endswith(".tmp.png")


def remove_stale_temp_files(root: FsPath) -> list[FsPath]:
    """Delete the temp files that killed processes left under `root`; returns them.

    Call only while holding `run_lock(root)`: then no other process is writing there.
    Sub-folders with a lock of their own (e.g. the demo's REVO+A run) are left to it."""
    removed = []
    for folder, subdirs, files in os.walk(root):
        subdirs[:] = [d for d in subdirs if not (FsPath(folder, d) / LOCK_NAME).exists()]
        for name in files:
            if is_stale_temp_file(name):
                (FsPath(folder) / name).unlink(missing_ok=True)
                removed.append(FsPath(folder) / name)
    return removed


# ---------------------------------------------------------------------------
# Locking
# ---------------------------------------------------------------------------

LOCK_NAME = ".lock"
_held: dict[str, list] = {}  # real path of a locked run dir -> [lock file, depth]


@contextlib.contextmanager
def run_lock(out: FsPath) -> Iterator[FsPath]:
    """Hold the run directory `out` exclusively (creating it); refuse if another process does.

    Re-entrant within a process (`train` writes its report under the lock it holds). On
    first entry, removes the temp files of killed processes. The lock is an `fcntl.flock`
    on ``out/.lock``: the kernel drops it when the holder exits, however it exits, so a
    stale lock file never blocks anybody. Worker processes forked by the holder share it."""
    out = ensure_dir(out)
    key = os.path.realpath(out)
    if key in _held:
        _held[key][1] += 1
        try:
            yield out
        finally:
            _held[key][1] -= 1
        return
    try:
        f = open(out / LOCK_NAME, "a+")  # held open for the whole block
    except OSError as exc:
        raise RunFileError(f"cannot write in {out}: {exc.strerror}") from None
    try:
        if fcntl is not None:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        f.seek(0)
        holder = f.read().strip() or "unknown"
        f.close()
        raise RunFileError(
            f"{out} is in use by another revo-lite process (pid {holder}); "
            "wait for it to finish, or choose another --out"
        ) from None
    try:
        f.truncate(0)
        f.write(f"{os.getpid()}\n")
        f.flush()
        remove_stale_temp_files(out)
        _held[key] = [f, 1]
        yield out
    finally:
        _held.pop(key, None)
        f.close()  # releases the flock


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
# The metrics CSV
# ---------------------------------------------------------------------------

METRIC_FIELDS = ("updates", "avg_speed", "norm_speed", "failure_rate", "failures", "return")
FLOAT_FIELDS = ("avg_speed", "norm_speed", "failure_rate", "return")


def read_metrics(path: FsPath) -> list[dict]:
    """The rows of a metrics.csv (numbers converted); [] if there is no such file."""
    path = FsPath(path)
    try:
        text = path.read_bytes().decode()
    except FileNotFoundError:
        return []
    except UnicodeDecodeError:
        raise damaged(path, "not text") from None
    # write_metrics ends every file with a newline: without it the last row was cut short.
    if not text.endswith("\n"):
        raise damaged(path, "its last line is incomplete" if text else "empty, not even a header")
    reader = csv.DictReader(io.StringIO(text))
    if tuple(reader.fieldnames or ()) != METRIC_FIELDS:
        raise damaged(path, f"its first line is not the header {','.join(METRIC_FIELDS)}")
    rows = []
    for line, r in enumerate(reader, start=2):
        try:
            if None in r or None in r.values():  # too many or too few fields
                raise ValueError
            r["updates"] = int(r["updates"])
            for k in FLOAT_FIELDS:
                r[k] = float(r[k])
        except ValueError:
            raise damaged(path, f"line {line} is not a row of numbers") from None
        rows.append(r)
    return rows


def write_metrics(path: FsPath, rows: list[dict]) -> None:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=METRIC_FIELDS, lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: r[k] for k in METRIC_FIELDS})
    atomic_write_text(path, buf.getvalue())


# ---------------------------------------------------------------------------
# Torch files
# ---------------------------------------------------------------------------


def load_torch(path: FsPath, use: Callable | None = None):
    """`torch.load(path, weights_only=True)`, then `use(value)` if given; returns the result.

    Any failure - a truncated or foreign file, or content that `use` cannot take (wrong
    keys, shapes) - becomes a RunFileError naming the file. Torch's own message is not
    passed on: for a non-tensor pickle it advises retrying with weights_only=False, i.e.
    running whatever code the file holds, which is the last thing to do with a damaged
    file."""
    import torch

    path = FsPath(path)
    if not path.is_file():
        raise RunFileError(f"{path} is missing; {remedy(path)}")
    try:
        value = torch.load(path, weights_only=True)
    except Exception:  # torch raises RuntimeError, EOFError, UnpicklingError, ...
        raise damaged(path, "truncated or not a torch file of revo_lite") from None
    if use is None:
        return value
    try:
        return use(value)
    except (KeyError, TypeError, ValueError, AttributeError, RuntimeError, IndexError):
        raise damaged(path, "not what this run saved there") from None


# ---------------------------------------------------------------------------
# Run directories
# ---------------------------------------------------------------------------


def git_commit() -> str:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            cwd=FsPath(__file__).parent,
        )
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def check_run_dir(out: FsPath) -> FsPath:
    """`out` must be an existing run directory (for commands that read one)."""
    out = FsPath(out)
    if not out.exists():
        raise RunFileError(f"{out} does not exist")
    if not out.is_dir():
        raise RunFileError(f"{out} is a file, not a run directory")
    if not (out / "config.json").exists():
        raise RunFileError(f"{out} is not a revo_lite run directory (no config.json)")
    return out


def read_run_meta(out: FsPath) -> dict:
    """config.json of run directory `out`: {"config": dict, "version": str, "git_commit": str}."""
    path = FsPath(out) / "config.json"
    meta = read_json(path, keys=("config", "version", "git_commit"))
    if not isinstance(meta["config"], dict):
        raise damaged(path, "its config is not an object")
    return meta


def read_run_config(out: FsPath, parse: Callable[[dict], object]):
    """`parse` (e.g. ExperimentConfig.from_dict) of the config in `out`/config.json; what
    it cannot parse is a damaged config.json."""
    path = FsPath(out) / "config.json"
    config = read_run_meta(out)["config"]
    try:
        return parse(config)
    except KeyError as exc:
        raise damaged(path, f"its config has no {exc}") from None
    except (TypeError, ValueError, AttributeError) as exc:
        raise damaged(path, f"its config is wrong: {exc}") from None


def _foreign_entries(out: FsPath) -> list[str]:
    """What is in `out` besides our lock and temp files."""
    return [p.name for p in out.iterdir() if p.name != LOCK_NAME and not is_stale_temp_file(p.name)]


@contextlib.contextmanager
def open_run_dir(
    out: FsPath, config: dict, resume: bool, parse: Callable[[dict], object] | None = None
) -> Iterator[FsPath]:
    """Hold run directory `out` for writing: create it with config.json, or check that the
    existing one holds the same config (and is finished, or `resume` is set). With `parse`,
    a stored config that `parse` refuses is reported as damaged, not as different.

    Everything is checked before anything is written; then the directory is locked
    (`run_lock`) for the whole block."""
    out = FsPath(out)
    if out.exists() and not out.is_dir():
        raise RunFileError(f"{out} is a file, not a folder; choose another --out")
    if out.is_dir() and not (out / "config.json").exists() and _foreign_entries(out):
        raise RunFileError(
            f"{out} exists and is not a revo_lite run directory (no config.json); "
            "choose another --out"
        )
    with run_lock(out):
        if (out / "config.json").exists():
            if parse is not None:
                read_run_config(out, parse)
            if read_run_meta(out)["config"] != config:
                raise RunFileError(f"{out} holds a different configuration; choose another --out")
            if not resume and not (out / "done").exists():
                raise RunFileError(f"{out} holds an unfinished run; pass --resume to continue it")
        else:
            from revo_lite import __version__  # here: runfiles is imported by the package

            meta = {"config": config, "version": __version__, "git_commit": git_commit()}
            write_json(out / "config.json", meta)
        yield out


def prepare_dir(
    out: FsPath, config: dict, resume: bool, parse: Callable[[dict], object] | None = None
) -> None:
    """`open_run_dir` without holding the lock afterwards (for scripts and notebooks)."""
    with open_run_dir(out, config, resume, parse):
        pass
