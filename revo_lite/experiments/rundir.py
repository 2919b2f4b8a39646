"""Run directories: the one module that knows their layout, locks, metrics and checkpoints.

Layout of a run directory (every file written atomically, `revo_lite.core.files`)::

    config.json            ExperimentConfig + package version + git commit
    .lock                  held by the process writing the directory (`run_lock`)
    vod_eval.json          VOD on the evaluation paths
    runs/<method>_seed<s>/ (`run_dir`) metrics.csv, latest.pt (full resumable state) and
                           previous.pt (the checkpoint before it),
                           policies/policy_<updates>.pt (actor + critic weights)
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
import csv
import io
import json
import os
import shutil
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path as FsPath

import numpy as np

from revo_lite.core.files import (
    LINK_TEMP_NAME,
    RunFileError,
    atomic_write_text,
    damaged,
    ensure_dir,
    is_stale_temp_file,
    read_json,
    write_json,
)
from revo_lite.core.version import __version__
from revo_lite.ddpg import DDPG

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
    figures/, runs/<run>/ and runs/<run>/policies/. (A sweep's settings/<name>/ and the
    demo's revo_a/ are run directories with their own lock; they are cleaned by it.)"""
    yield root
    yield root / "figures"
    runs = root / "runs"
    if runs.is_dir() and not runs.is_symlink():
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
        problem = _metrics_row_problem(r)
        if problem:
            raise damaged(path, f"line {line}: {problem}")
        rows.append(r)
    return rows


def _metrics_row_problem(r: dict) -> str | None:
    """What is out of range in a metrics row (None if nothing): a checkpoint is picked by
    these numbers, so a failure rate of 5.0 or NaN must not reach the rule."""
    if r["updates"] < 0:
        return f"updates {r['updates']} < 0"
    if not 0.0 <= r["failure_rate"] <= 1.0:  # False for NaN too
        return f"failure_rate {r['failure_rate']} is not a rate in [0, 1]"
    for k in ("avg_speed", "norm_speed"):  # NaN where every episode failed
        if r[k] < 0 or r[k] == float("inf"):
            return f"{k} {r[k]} is not a speed"
    if not np.isfinite(r["return"]):
        return f"return {r['return']} is not finite"
    return None


def write_metrics(path: FsPath, rows: list[dict]) -> None:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=METRIC_FIELDS, lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: r[k] for k in METRIC_FIELDS})
    atomic_write_text(path, buf.getvalue())


# ---------------------------------------------------------------------------
# Run directories
# ---------------------------------------------------------------------------


def run_dir(out: FsPath, method: str, seed: int) -> FsPath:
    """The folder of one training run (method, seed) inside the run directory `out`."""
    return FsPath(out) / "runs" / f"{method}_seed{seed}"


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


def _foreign_entries(out: FsPath, known: frozenset[str] = frozenset()) -> list[str]:
    """What is in `out` besides our lock and temp files (and the names in `known`)."""
    ours = {LOCK_NAME, *known}
    return [p.name for p in out.iterdir() if p.name not in ours and not is_stale_temp_file(p.name)]


@contextlib.contextmanager
def open_run_dir(
    out: FsPath,
    config: dict,
    resume: bool,
    parse: Callable[[dict], object] | None = None,
    marker: str = "config.json",
    known: frozenset[str] = frozenset(),
) -> Iterator[FsPath]:
    """Hold run directory `out` for writing: create it with `marker` (config.json), or check
    that the existing one holds the same config (and is finished, or `resume` is set). With
    `parse`, a stored config that `parse` refuses is reported as damaged, not as different.
    A folder without `marker` is taken only if it is empty or holds nothing but `known`
    names (the demo's figures of a version that wrote no marker).

    Everything is checked before anything is written; then the directory is locked
    (`run_lock`) for the whole block."""
    out = FsPath(out)
    if out.exists() and not out.is_dir():
        raise RunFileError(f"{out} is a file, not a folder; choose another --out")
    if out.is_dir() and not (out / marker).exists() and _foreign_entries(out, known):
        what = "run directory" if marker == "config.json" else f"{FsPath(marker).stem} folder"
        raise RunFileError(
            f"{out} exists and is not a revo_lite {what} (no {marker}); choose another --out"
        )
    with run_lock(out):
        if (out / marker).exists():
            stored = read_run_meta(out, marker)["config"]
            # With `parse`, two configs are the same when they parse to the same object: a
            # config.json written before an option was retired (`ExperimentConfig.from_dict`)
            # still names the run it holds.
            same = read_run_config(out, parse) == parse(config) if parse else stored == config
            if not same:
                raise RunFileError(f"{out} holds a different configuration; choose another --out")
            if not resume and not (out / "done").exists():
                raise RunFileError(f"{out} holds an unfinished run; pass --resume to continue it")
        else:
            meta = {"config": config, "version": __version__, "git_commit": git_commit()}
            write_json(out / marker, meta)
        yield out


def prepare_dir(
    out: FsPath, config: dict, resume: bool, parse: Callable[[dict], object] | None = None
) -> None:
    """`open_run_dir` without holding the lock afterwards (for scripts and notebooks)."""
    with open_run_dir(out, config, resume, parse):
        pass


# ---------------------------------------------------------------------------
# Checkpoints and the best one
# ---------------------------------------------------------------------------

CHECKPOINTS = ("latest.pt", "previous.pt")  # newest first


def save_checkpoint(agent: DDPG, run_dir: FsPath) -> None:
    """Write latest.pt, keeping the checkpoint before it as previous.pt.

    A file can be damaged after it was written (a disk error, a copy cut short); then the
    run resumes from previous.pt. The old latest.pt becomes previous.pt through a hard
    link made *before* the new latest.pt replaces it, so at every instant latest.pt is a
    complete checkpoint (file systems without hard links get a copy instead)."""
    latest, previous = FsPath(run_dir) / CHECKPOINTS[0], FsPath(run_dir) / CHECKPOINTS[1]
    if latest.exists():
        link = previous.with_name(LINK_TEMP_NAME)  # a temp file: see core.files
        link.unlink(missing_ok=True)
        try:
            os.link(latest, link)
        except OSError:
            shutil.copyfile(latest, link)
        os.replace(link, previous)
    agent.save(latest)


def load_checkpoint(
    run_dir: FsPath, expect_config=None, expect_obs_dim: int | None = None
) -> DDPG | None:
    """The newest checkpoint of `run_dir` that loads; None if there is none yet.

    A damaged latest.pt is renamed latest.pt.damaged (kept for inspection; the next
    checkpoint must not turn it into previous.pt) and the run resumes from previous.pt,
    with a warning on stderr. If no checkpoint loads, a RunFileError says what to do."""
    damaged = []
    for name in CHECKPOINTS:
        path = FsPath(run_dir) / name
        if not path.exists():
            continue
        try:
            agent = DDPG.load(path, expect_config, expect_obs_dim)
        except RunFileError as exc:
            damaged.append((path, exc))
            continue
        for bad, exc in damaged:
            os.replace(bad, bad.with_name(bad.name + ".damaged"))
            print(
                f"revo-lite: warning: {exc}; resuming from {path.name} "
                f"({agent.n_updates} updates) instead, {bad.name} kept as {bad.name}.damaged",
                file=sys.stderr,
            )
        return agent
    if damaged:
        problems = "; ".join(exc.problem for _, exc in damaged)
        names = " and ".join(p.name for p, _ in damaged)
        raise RunFileError(
            f"no checkpoint in {run_dir} loads ({problems}); delete {names} and run again "
            "with --resume to train this run from the start"
        )
    return None


def best_checkpoint(rows_by_seed: dict[int, list[dict]], max_failure: float = 0.01):
    """(seed, updates) with the highest normalised speed among checkpoints failing on at most
    `max_failure` of the evaluation paths (the least-failing ones if none qualifies)."""
    cands = [(s, r) for s, rows in rows_by_seed.items() for r in rows]
    lowest = min(r["failure_rate"] for _, r in cands)
    # 1e-9 of slack: a rate is stored as 1 - successes / n, and 1 - 99/100 is
    # 0.010000000000000009 in floats, which would exclude exactly 1 % from "<= 1 %".
    bound = max(max_failure, lowest) + 1e-9
    allowed = [(s, r) for s, r in cands if r["failure_rate"] <= bound]
    s, r = max(allowed, key=lambda sr: (np.nan_to_num(sr[1]["norm_speed"]), -sr[1]["updates"]))
    return s, r["updates"]


def best_checkpoints(
    out: FsPath, methods, seeds, max_failure: float = 0.01
) -> dict[str, tuple[int, int]]:
    """method -> (seed, updates) of `best_checkpoint` over the runs of `out` that have
    metrics (methods without any are left out); `max_failure` as there (the protocol's:
    `experiments.selection_bound`)."""
    best = {}
    for method in methods:
        rows = {s: read_metrics(run_dir(out, method, s) / "metrics.csv") for s in seeds}
        rows = {s: r for s, r in rows.items() if r}
        if rows:
            best[method] = best_checkpoint(rows, max_failure)
    return best
