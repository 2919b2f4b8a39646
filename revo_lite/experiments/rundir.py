"""Run directories: the one module that knows their layout, their lock and their config.json.

Layout of a run directory (every file written atomically, `revo_lite.core.files`)::

    config.json            ExperimentConfig + package version + git commit
    .lock                  held by the process writing the directory (`run_lock`)
    vod_eval.json          VOD on the evaluation paths
    runs/<method>_seed<s>/ (`run_dir`) metrics.csv (`revo_lite.experiments.metrics`),
                           latest.pt (full resumable state) and previous.pt (the
                           checkpoint before it), policies/policy_<updates>.pt (actor +
                           critic weights) (`revo_lite.experiments.checkpoints`)
    runs/<method>_single_path.json  (`single_path_file`) one learner of Fig. 8, until
                           single_path.json gathers them (then removed)
    vod_factors.json, final.json, single_path.json, example.json
    figures/*.png, summary.md   (revo_lite.experiments.report)
    done                   written last: the run is finished

Locking. `run_lock` takes an exclusive `fcntl.flock` on ``<run dir>/.lock`` (Linux and
macOS; the lock goes away with the process, even after kill -9), so a second process
writing the same run directory is refused instead of interleaving with the first. (On
Windows there is no flock: there the directory is not locked.) flock is advisory and
unreliable on some network file systems; run directories belong on a local disk.
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
from collections.abc import Callable, Iterator
from pathlib import Path as FsPath

from revo_lite.core.files import (
    RunFileError,
    damaged,
    ensure_dir,
    is_stale_temp_file,
    read_json,
    write_json,
)
from revo_lite.core.version import __version__

try:
    import fcntl
except ImportError:  # Windows: no flock; run directories are then not locked
    fcntl = None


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
    lock_path = out / LOCK_NAME
    try:
        # O_NOFOLLOW: a .lock that is a symbolic link is refused (ELOOP), never followed, so
        # the pid written below cannot land in the file it points to.
        fd = os.open(lock_path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o666)
    except OSError as exc:
        if lock_path.is_symlink():
            raise RunFileError(f"{lock_path} is a symbolic link; {LINK_REMEDY}") from None
        raise RunFileError(f"cannot write in {out}: {exc.strerror}") from None
    f = os.fdopen(fd, "r+")  # held open for the whole block
    try:
        if fcntl is not None:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = f.read().strip() or "unknown"
        f.close()
        raise RunFileError(
            f"{out} is in use by another revo-lite process (pid {holder}); "
            "wait for it to finish, or choose another --out"
        ) from None
    try:
        refuse_links(out)
        f.truncate(0)
        f.write(f"{os.getpid()}\n")
        f.flush()
        remove_stale_temp_files(out)
        _held[key] = [f, 1]
        yield out
    finally:
        _held.pop(key, None)
        f.close()  # releases the flock


LINK_REMEDY = (
    "revo-lite does not follow links inside a run directory (a link could make it write "
    "elsewhere): replace it with a real file or folder, or choose another --out"
)


def refuse_links(out: FsPath) -> None:
    """RunFileError if anything below the run directory `out` is a symbolic link.

    Every file revo_lite writes is replaced by a rename (`atomic_write`), which replaces a
    link itself, not its target; but a linked *folder* (``figures/``, ``runs/<run>/``) would
    be written through. So links are refused before anything is written. `out` itself may be
    a link: it is the folder the user named."""
    for folder, subdirs, files in os.walk(out):  # os.walk does not descend into links
        for name in subdirs + files:
            path = FsPath(folder, name)
            if path.is_symlink():
                raise RunFileError(f"{path} is a symbolic link; {LINK_REMEDY}")


def _own_folders(root: FsPath) -> Iterator[FsPath]:
    """The folders revo_lite writes files into below run directory `root`: the root,
    figures/, runs/ (the single-path results), runs/<run>/ and runs/<run>/policies/. (A
    sweep's settings/<name>/ and the demo's revo_a/ are run directories with their own
    lock; they are cleaned by it.)"""
    yield root
    yield root / "figures"
    runs = root / "runs"
    if runs.is_dir() and not runs.is_symlink():
        yield runs
        for run in sorted(runs.iterdir()):
            if run.is_dir() and not run.is_symlink():
                yield run
                yield run / "policies"


def remove_stale_temp_files(root: FsPath) -> list[FsPath]:
    """Delete the temp files that killed processes left in run directory `root`; returns them.

    Only names revo_lite writes (`core.files.is_stale_temp_file`), only in the folders it
    writes them in (`_own_folders`); nothing else is touched. Call only while holding
    `run_lock(root)`: then no other process is writing there."""
    removed = []
    for folder in _own_folders(FsPath(root)):
        if not folder.is_dir() or folder.is_symlink():
            continue
        for entry in os.scandir(folder):
            if entry.is_file(follow_symlinks=False) and is_stale_temp_file(entry.name):
                os.unlink(entry.path)
                removed.append(FsPath(entry.path))
    return removed


# ---------------------------------------------------------------------------
# Run directories
# ---------------------------------------------------------------------------


def run_dir(out: FsPath, method: str, seed: int) -> FsPath:
    """The folder of one training run (method, seed) inside the run directory `out`."""
    return FsPath(out) / "runs" / f"{method}_seed{seed}"


def single_path_file(out: FsPath, method: str) -> FsPath:
    """Where Fig. 8's single-path learner `method` keeps its result until the driver
    gathers the learners' results into single_path.json."""
    return FsPath(out) / "runs" / f"{method}_single_path.json"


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


def read_run_meta(out: FsPath, marker: str = "config.json") -> dict:
    """config.json (or `marker`) of run directory `out`: {"config": dict, "version": str,
    "git_commit": str}."""
    path = FsPath(out) / marker
    meta = read_json(path, keys=("config", "version", "git_commit"))
    if not isinstance(meta["config"], dict):
        raise damaged(path, "its config is not an object")
    return meta


def training_run_config(run_dir: FsPath) -> dict:
    """The config dict one training run was made with: its own config.json (`train`, the
    ablations) or, for OUT/runs/<method>_seed<s> of `reproduce`, OUT/config.json; taken
    out of the {"config": ...} envelope where `train` and `reproduce` wrap it."""
    run_dir = FsPath(run_dir)
    own = run_dir / "config.json"
    saved = json.loads((own if own.exists() else run_dir.parents[1] / "config.json").read_text())
    return saved.get("config", saved)


class UnknownFieldsError(ValueError):
    """A saved config holds fields that this revo_lite does not have (the message names
    them): it was written by another version. `parse` functions raise it;
    `read_run_config` says which version wrote the file and what to do."""


def read_run_config(out: FsPath, parse: Callable[[dict], object]):
    """`parse` (e.g. ExperimentConfig.from_dict) of the config in `out`/config.json; what
    it cannot parse is a damaged config.json, or one from another version of revo_lite."""
    path = FsPath(out) / "config.json"
    meta = read_run_meta(out)
    try:
        return parse(meta["config"])
    except UnknownFieldsError as exc:
        raise RunFileError(
            f"{path} was written by revo_lite {meta['version']} (commit "
            f"{str(meta['git_commit'])[:10]}) and holds {exc}, which this version does not "
            "have: run the experiment again with this version (another --out)"
        ) from None
    except KeyError as exc:
        raise damaged(path, f"its config has no {exc}") from None
    except (TypeError, ValueError, AttributeError) as exc:
        raise damaged(path, f"its config is wrong: {exc}") from None


def _foreign_entries(out: FsPath) -> list[str]:
    """What is in `out` besides our lock and temp files."""
    return [p.name for p in out.iterdir() if p.name != LOCK_NAME and not is_stale_temp_file(p.name)]


@contextlib.contextmanager
def open_run_dir(
    out: FsPath,
    config: dict,
    resume: bool,
    parse: Callable[[dict], object] | None = None,
    marker: str = "config.json",
) -> Iterator[FsPath]:
    """Hold run directory `out` for writing: create it with `marker` (config.json), or check
    that the existing one holds the same config (and is finished, or `resume` is set). With
    `parse`, two configs are the same when they parse to the same object, and a stored
    config that `parse` refuses is reported as damaged, not as different. A folder without
    `marker` is taken only if it holds nothing but a lock and temp files of revo_lite.

    Everything is checked before anything is written; then the directory is locked
    (`run_lock`) for the whole block."""
    out = FsPath(out)
    if out.exists() and not out.is_dir():
        raise RunFileError(f"{out} is a file, not a folder; choose another --out")
    if out.is_dir() and not (out / marker).exists() and _foreign_entries(out):
        what = "run directory" if marker == "config.json" else f"{FsPath(marker).stem} folder"
        raise RunFileError(
            f"{out} exists and is not a revo_lite {what} (no {marker}); choose another --out"
        )
    with run_lock(out):
        if (out / marker).exists():
            stored = read_run_meta(out, marker)["config"]
            same = read_run_config(out, parse) == parse(config) if parse else stored == config
            if not same:
                raise RunFileError(f"{out} holds a different configuration; choose another --out")
            if not resume and not (out / "done").exists():
                raise RunFileError(f"{out} holds an unfinished run; pass --resume to continue it")
        else:
            meta = {"config": config, "version": __version__, "git_commit": git_commit()}
            write_json(out / marker, meta)
        yield out
