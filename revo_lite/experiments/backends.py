"""Where the jobs of an experiment run: local worker processes (the default) or Ray.

A backend has one duty: run `jobs.run_job` on each job description it is given and hand
back, as each one finishes, the job with its result or its error. Everything else - which
jobs there are, what they write, the progress lines, what a failure means - is the same
for every backend and lives outside it (`revo_lite.experiments.jobs`, `run_jobs` below).

* `LocalBackend(workers)`: a pool of `workers` processes on this machine
  (`concurrent.futures.ProcessPoolExecutor`), `reproduce --jobs N`.
* `RayBackend(address, cpus)`: one Ray task per job, declaring 1 CPU and no GPU
  (Moritz et al. 2018, "Ray: A Distributed Framework for Emerging AI Applications"), on a
  Ray instance started here with `cpus` CPUs, or on the running cluster at `address`
  (`reproduce --backend ray [--address ADDR]`). Ray is an optional extra
  (`pip install revo-lite[ray]`), imported only here and only when a RayBackend starts.

Storage. A job reads its config from the run directory and writes its checkpoints and
metrics.csv there (`TrainJob`), so every node must see the run directory at the same path
(an NFS or other shared folder). The alternative, workers sending their files back to the
driver, would lose a run's checkpoints with its node, and `--resume` after a failed node
could only start that run again. What does travel back is small: a `JobReport`, and for
Fig. 8 the single-path profiles, which the driver writes.

Failures. A job that raises does not stop the others: they run to the end and write their
results; then `run_jobs` raises `JobsFailed`, naming each failed job, and `--resume` runs
only what is unfinished, each training run from its last checkpoint. A local worker that
dies (kill -9, the OOM killer) takes the whole process pool with it - Python's
`ProcessPoolExecutor` can then run nothing more - so the backend stops the other workers at
once, and the report, within seconds, names as failed only the job of the dead worker; the
jobs that were running beside it or waiting are counted as stopped (`JobStopped`), not
failed, and `--resume` continues them too. Ray itself retries a task whose worker *process*
died (`max_retries`, Ray's default 3), which then also continues from the last checkpoint;
an exception raised by the job's own code (a damaged file) is not retried.
"""

from __future__ import annotations

import logging
import multiprocessing
import multiprocessing.connection
import os
import signal
import socket
import threading
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass

from revo_lite.core.progress import progress_bar
from revo_lite.experiments.errors import (  # raised here; defined apart, see there
    BackendUnavailable,
    JobsFailed,
    JobStopped,
    MissingExtraError,
)
from revo_lite.experiments.jobs import run_job
from revo_lite.experiments.protocol import RunsFailed

BACKENDS = ("local", "ray")
RAY_INSTALL = 'pip install "revo-lite[ray]" (or: pip install ray)'


def import_ray():
    """The `ray` module, or a MissingExtraError saying how to install it."""
    try:
        import ray
    except ImportError:
        message = f"the Ray backend needs Ray, which is not installed: {RAY_INSTALL}"
        raise MissingExtraError(message) from None
    return ray


@dataclass(frozen=True)
class LocalBackend:
    """`workers` processes on this machine."""

    workers: int = os.cpu_count() or 1

    def __post_init__(self) -> None:
        if not (isinstance(self.workers, int) and self.workers >= 1):
            raise ValueError(f"workers must be an int >= 1, got {self.workers!r}")

    @property
    def one_at_a_time(self) -> bool:
        """Whether jobs run one after the other (then each may draw its own progress bar)."""
        return self.workers == 1

    @contextmanager
    def session(self):
        yield self  # nothing to start: each `run` makes its own pool

    def run(self, jobs: Sequence) -> Iterator[tuple[object, object, BaseException | None]]:
        """(job, (result, report), None) or (job, None, error), in the order jobs finish.

        Ctrl-C or SIGTERM, to the driver or to a worker, stops them all within seconds: the
        workers are killed (every file they write is atomic, and `--resume` continues from
        the last checkpoints), instead of the pool's exit waiting for them to finish.

        A worker that dies (SIGKILL, the OOM killer) breaks the pool: Python fails every
        unfinished job with the same BrokenProcessPool, whichever worker held it. So each
        worker writes its pid into `started[i]` when it starts job i, and then the job of a
        dead pid has failed (its error says how the worker died), every other unfinished
        job is `JobStopped`, and the surviving workers are killed at once."""
        others = set(multiprocessing.active_children())  # not ours to stop
        started = multiprocessing.RawArray("q", len(jobs))  # job i -> pid that started it
        with _sigterm_interrupts():  # a script's driver too, not only the CLI's
            pool = ProcessPoolExecutor(
                max_workers=min(self.workers, len(jobs)),
                initializer=_worker_init,
                initargs=(started,),
            )
            try:
                futures = {pool.submit(_record_and_run, i, job): i for i, job in enumerate(jobs)}
                workers = set(multiprocessing.active_children()) - others  # all started by now
                unfinished = dict(enumerate(jobs))
                for future in as_completed(futures):
                    error = future.exception()
                    if isinstance(error, KeyboardInterrupt):  # a worker was interrupted
                        raise KeyboardInterrupt
                    if isinstance(error, BrokenProcessPool):  # a worker died: see the docstring
                        yield from _broken_pool_outcomes(unfinished, started, workers)
                        break
                    job = unfinished.pop(futures[future])
                    yield job, None if error else future.result(), error
            except BaseException:
                # SIGKILL, not SIGTERM: a worker that unwound from SIGTERM would take the next
                # job the pool had already queued to it. Killing is safe: every file is
                # written atomically, and --resume continues from the last checkpoint.
                for process in set(multiprocessing.active_children()) - others:
                    process.kill()  # the pool's workers
                pool.shutdown(wait=False, cancel_futures=True)
                raise
            pool.shutdown()


@contextmanager
def _sigterm_interrupts():
    """In the driver: SIGTERM raises KeyboardInterrupt while jobs run, as Ctrl-C does, so
    that `run` kills the workers before the driver exits. The CLI installs such a handler
    itself; a script that calls `reproduce` or `run_jobs` would otherwise die at once on
    SIGTERM (Python's default) and leave its workers training. A handler someone else set
    is kept, and signals can only be handled in the main thread."""
    mine = threading.current_thread() is threading.main_thread()
    mine = mine and signal.getsignal(signal.SIGTERM) == signal.SIG_DFL
    if mine:
        signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        yield
    finally:
        if mine:
            signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _broken_pool_outcomes(unfinished: dict, started, workers: set) -> Iterator[tuple]:
    """(job, None, error) of every unfinished job once a worker has died: for the jobs a
    dead worker started, how it died; `JobStopped` for the others (running in a surviving
    worker, or not started). Kills the survivors first, so that none goes on to the next
    job queued to it (the pool only sends them SIGTERM, which a job unwinds from)."""
    ended = set(multiprocessing.connection.wait([p.sentinel for p in workers], timeout=0))
    dead = {p for p in workers if p.sentinel in ended}
    for process in workers - dead:
        process.kill()
    for process in workers:
        process.join()  # within milliseconds of SIGKILL; sets the exit code
    how = {p.pid: _death(p.exitcode) for p in dead}
    for index, job in unfinished.items():
        pid = started[index]  # 0: never started
        if pid in how:
            yield job, None, RuntimeError(f"its worker process {pid} {how[pid]}")
        else:
            yield job, None, JobStopped("stopped when another job's worker died")


def _death(exitcode: int | None) -> str:
    if exitcode is not None and exitcode < 0:
        return f"was killed by signal {-exitcode} ({signal.Signals(-exitcode).name})"
    return f"exited with code {exitcode}" if exitcode is not None else "died"


_started = None  # in a worker: the driver's job -> pid array (`_worker_init`)


def _worker_init(started) -> None:
    global _started
    _started = started
    _worker_signals()


def _record_and_run(index: int, job):
    """In a worker: record that this process runs job `index`, then run it."""
    _started[index] = os.getpid()
    return run_job(job)


def _worker_signals() -> None:
    """In a worker: SIGTERM unwinds as KeyboardInterrupt (reported to the driver, which then
    stops every worker), like SIGINT does by default."""
    signal.signal(signal.SIGTERM, _raise_interrupt)
    signal.signal(signal.SIGINT, signal.default_int_handler)


def _raise_interrupt(*_) -> None:
    raise KeyboardInterrupt


@dataclass(frozen=True)
class RayBackend:
    """One Ray task per job (1 CPU, no GPU) on a local Ray instance or a cluster.

    `address`: None starts a Ray instance on this machine with `cpus` CPUs (None: all its
    cores) and stops it afterwards; "auto" or "HOST:PORT" (or "ray://HOST:PORT") joins a
    running cluster, whose CPUs then bound how many jobs run at once. `max_retries`: how
    often Ray reruns a task whose worker process died (Ray's default is 3)."""

    address: str | None = None
    cpus: int | None = None
    max_retries: int = 3

    def __post_init__(self) -> None:
        if self.cpus is not None and not (isinstance(self.cpus, int) and self.cpus >= 1):
            raise ValueError(f"cpus must be an int >= 1, got {self.cpus!r}")
        if self.address is not None and self.cpus is not None:
            raise ValueError(
                "the CPUs of a Ray cluster are its own: give an address or a number of CPUs "
                "(for a Ray instance started here), not both"
            )
        if not (isinstance(self.max_retries, int) and self.max_retries >= 0):
            raise ValueError(f"max_retries must be an int >= 0, got {self.max_retries!r}")

    one_at_a_time = False  # worker output reaches the driver line by line: no inner bars

    @contextmanager
    def session(self):
        """Ray running for the block: started (or joined) on entry, stopped on exit
        (a cluster keeps running; only this driver leaves it)."""
        ray = import_ray()
        if ray.is_initialized():  # e.g. a notebook that called ray.init() itself
            yield self
            return
        try:
            try:
                if self.address is None:
                    ray.init(num_cpus=self.cpus, num_gpus=0, include_dashboard=False,
                             logging_level=logging.WARNING)  # fmt: skip
                else:
                    ray.init(address=self.address, logging_level=logging.WARNING)
            except Exception as exc:  # Ray raises plain Exceptions here (a raylet too slow)
                if self.address is not None:  # the address given: the input's fault, rc 2
                    raise ValueError(
                        f"no Ray cluster at --address {self.address} ({one_line(exc)})"
                    ) from None
                raise BackendUnavailable(
                    f"a Ray instance on this machine did not start ({one_line(exc)}); nothing "
                    "was trained: run the same command again (with --resume if the folder "
                    "exists)"
                ) from exc
            yield self
        finally:  # also after a failed start: it stops the processes already started
            ray.shutdown()

    def run(self, jobs: Sequence) -> Iterator[tuple[object, object, BaseException | None]]:
        """As `LocalBackend.run`, with one Ray task per job; call inside `session()`."""
        ray = import_ray()
        task = ray.remote(num_cpus=1, num_gpus=0, max_retries=self.max_retries)(run_job)
        refs = {task.remote(job): job for job in jobs}
        pending = list(refs)
        while pending:
            (ref,), pending = ray.wait(pending, num_returns=1)
            try:
                yield refs[ref], ray.get(ref), None
            except ray.exceptions.RayTaskError as exc:  # the job's own exception
                yield refs[ref], None, getattr(exc, "cause", None) or exc
            except ray.exceptions.RayError as exc:  # a worker or node died, ...
                yield refs[ref], None, exc


def make_backend(name: str, workers: int | None = None, address: str | None = None):
    """The backend of the command-line options --backend, --jobs and --address."""
    if name not in BACKENDS:
        raise ValueError(f"unknown backend {name!r}; valid: {', '.join(BACKENDS)}")
    if name == "local":
        if address is not None:
            raise ValueError("--address is the address of a Ray cluster: use it with --backend ray")
        return LocalBackend(workers or os.cpu_count() or 1)
    if address is not None and workers is not None:
        raise ValueError(
            "--jobs sets the CPUs of a Ray instance started here; with --address the "
            "cluster's own CPUs decide: leave out one of them"
        )
    import_ray()  # a missing Ray is reported before anything is written
    if address is not None:
        check_ray_address(address)
    return RayBackend(address=address, cpus=workers)


RAY_CONNECT_TIMEOUT_S = 10.0


def check_ray_address(address: str) -> None:
    """ValueError, before anything is written, if `address` is not "auto", HOST:PORT or
    ray://HOST:PORT, or if nothing answers there within RAY_CONNECT_TIMEOUT_S. (Ray itself
    would retry an unreachable address for minutes.) "auto" is left to Ray: it finds the
    cluster started on this machine by `ray start`, or fails at once."""
    if address == "auto":
        return
    usage = "--address must be auto, HOST:PORT or ray://HOST:PORT"
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"{usage}, got {address!r}")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), RAY_CONNECT_TIMEOUT_S):
            pass
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise ValueError(
            f"no Ray cluster answers at {address} ({reason}); start one with "
            "`ray start --head`, or check the address (see book/ray.md)"
        ) from None


def one_line(error: BaseException) -> str:
    """The first line of an error's message (Ray's worker errors run over many lines)."""
    text = str(error).strip() or type(error).__name__
    return text.splitlines()[0]


def run_jobs(backend, jobs: Sequence, progress: bool = True, desc: str = "runs") -> list:
    """Run `jobs` on `backend` (inside its session); their results, in the order of `jobs`.

    With `progress`: one line per finished job and a bar over all of them. If any job
    failed, raises `JobsFailed` after every other job has finished (or was stopped, see
    `JobStopped`), naming the failed ones only."""
    if not jobs:
        return []
    results, failed, stopped = {}, [], 0
    bar = progress_bar(total=len(jobs), desc=desc, disable=not progress or backend.one_at_a_time)
    for job, outcome, error in backend.run(jobs):
        if error is None:
            results[job], report = outcome
            line = f"{report.line} ({report.seconds:.0f} s on {report.host})"
        elif isinstance(error, JobStopped):
            stopped += 1
            line = f"{job.name}: {one_line(error)}"
        else:  # a job of K seeds names the runs that failed (maybe not all K)
            name = "; ".join(error.runs) if isinstance(error, RunsFailed) else job.name
            failed.append(f"{name}: {one_line(error)}")
            line = f"{name}: FAILED: {one_line(error)}"
        if progress:
            bar.write(line)
        bar.update()
    bar.close()
    if failed or stopped:  # (stopped alone: a worker died between two jobs)
        parts = [f"{len(failed)} of {len(jobs)} {desc} failed ({'; '.join(failed)})"] * bool(failed)
        parts += [f"{stopped} were stopped unfinished when a worker died"] * bool(stopped)
        raise JobsFailed(
            f"{'; '.join(parts)}; {len(results)} finished and are kept: run the same command "
            "with --resume to do the rest"
        )
    return [results[job] for job in jobs]
