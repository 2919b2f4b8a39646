"""The process in which grading runs a submission's code, and what it can reach.

A `Sandbox` is one child process that runs one submission's definitions and then calls
its functions on the inputs the grader sends, one at a time. It never decides anything:
the grader compares what it returns (`revo_lite.teaching.grading`). From the outside in:

- **A fresh folder.** The child's current folder, HOME and TMPDIR are a new temporary
  folder holding a copy of the notebook only; it is given no other path.
- **Another user.** When grading runs as root the child drops, before it receives any
  submission code, to a user of its own: a uid of `SANDBOX_UIDS` that has no account, no
  group and no process (checked), one per submission graded at the same time. It can then
  write only its folder and the places every user may write (/tmp, ...), read only what
  every user may read. It drops once it has imported numpy, torch and revo_lite, so that a
  Python only root may read (a pyenv in /root) still serves. Not root, it stays the
  grading user.
- **Landlock** (Linux >= 5.13, `sandbox_child`): it may read only the Python installation
  and the package and write only its folder, whoever runs grading; from Linux 6.7 it may
  make no TCP connection, from 6.12 signal no process outside the sandbox.
- **Limits** (`LIMITS`, resource limits, soft = hard): CPU time, memory (address space),
  processes and threads, open files, file size. The child sets them on itself first
  thing, still root, before it receives any submission code (`sandbox_child.set_limits`);
  `preexec_fn` would do it between fork and exec, which is not safe while the grader's
  other threads run (`--jobs`).
- **Its own session.** Everything it starts is killed when the submission is done
  (`Sandbox.close`): as root, every process of its uid (`kill -1` as that user, which
  reaches the processes that left its process group); otherwise its process group and the
  processes orphaned to the grader, which is their subreaper while it grades (Linux).

The protocol is frames (`sandbox_child.read_frame`) on the child's stdin and stdout; what
the child does after its setup, and how values cross, is `revo_lite.teaching.sandbox_protocol`.
"""

from __future__ import annotations

import base64
import contextlib
import ctypes
import grp
import json
import os
import pickle
import pwd
import select
import signal
import site
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

from revo_lite.teaching import sandbox_child
from revo_lite.teaching.sandbox_protocol import SandboxError

CHILD_SCRIPT = Path(sandbox_child.__file__)
PACKAGE_DIR = Path(__file__).resolve().parents[1]  # revo_lite/
SANDBOX_UIDS = range(64900, 65000)  # Debian's range of ids allocated on demand, rarely used
LIMITS = {  # resource limits of a sandbox process (its CPU time: `Sandbox(cpu_s=...)`)
    "RLIMIT_AS": 4 << 30,  # bytes of address space: torch alone maps 0.6 GB
    "RLIMIT_NPROC": 64,  # processes and threads of its user (as root: its own uid)
    "RLIMIT_NOFILE": 256,
    "RLIMIT_FSIZE": 64 << 20,  # bytes, the largest file it may write
    "RLIMIT_CORE": 0,
}
LANDLOCK = True  # confine with Landlock where the kernel has it (a test turns it off)
BOOT_S = 300  # time allowed to start and import numpy, torch and revo_lite (7-16 s here)
MAX_FRAME_BYTES = sandbox_child.MAX_FRAME_BYTES
PR_SET_CHILD_SUBREAPER = 36


# --- Starting, talking to and stopping one sandbox process ---------------------------------


class Sandbox:
    """One child process for one submission: `start`, then `call`s, then `close`."""

    def __init__(self, folder: Path, uid: int | None, cpu_s: float, log: Path):
        self.folder, self.uid, self.cpu_s, self.log = folder, uid, cpu_s, log
        self.proc: subprocess.Popen | None = None
        self.landlock = 0  # the Landlock version the child confined itself with, 0: none
        self.reachable = False  # whether the child, confined, can enter its folder by path
        self.readable: list[str] = []  # the secrets it could read (`start`)
        self.writable: list[str] = []  # the guarded folders its user may write
        self.unlimited: list[str] = []  # the limits this system refused to set
        self._requests = 0

    def start(self, secrets: tuple[Path, ...] = (), guarded: tuple[Path, ...] = (), probe=False):
        """Start the child and let it confine itself. It then tells (`readable`,
        `writable`) which of `secrets` it can read and which of the folders `guarded` its
        user may write (by their permissions: Landlock may still refuse); a probe stops there."""
        with self.log.open("ab") as log:
            self.proc = _spawn(
                [sys.executable, "-s", "-P", str(CHILD_SCRIPT)],
                cwd=self.folder,
                env=_child_env(self.folder),
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=log,
                start_new_session=True,
                close_fds=True,
            )
        with _children_lock:
            _live.add(self)
        os.set_blocking(self.proc.stdin.fileno(), False)  # a write never waits past a deadline
        setup = {
            "probe": probe,
            "uid": self.uid,
            "limits": self._limits(),
            "landlock": LANDLOCK,
            "read": [str(p) for p in read_paths()],
            "write": [str(self.folder), os.devnull],
            "secrets": [str(p) for p in secrets],
            "guarded": [str(p) for p in guarded],
        }
        self._send(setup, time.monotonic() + BOOT_S)
        ready = self._receive(time.monotonic() + BOOT_S)
        if ready.get("ready") is not True or ready.get("uid") != (self.uid or os.getuid()):
            raise SandboxError("the sandbox process did not start as its user")
        self.landlock = ready.get("landlock") if isinstance(ready.get("landlock"), int) else 0
        self.reachable = ready.get("reachable") is True
        unset = ready.get("unlimited")
        self.unlimited = [n for n in setup["limits"] if isinstance(unset, list) and n in unset]
        for name in ("readable", "writable"):
            found = ready.get(name) if isinstance(ready.get(name), list) else []
            asked = setup["secrets"] if name == "readable" else setup["guarded"]
            setattr(self, name, [p for p in asked if p in found])

    def load(self, program: list[dict], names: list[str], deadline: float) -> dict:
        """Run the submission's definitions (`program`: cells' statements); return what
        each of `names` is (`describe`) and the statements' errors."""
        self._send({"program": program, "names": names}, deadline)
        return self._receive(deadline)

    def call(self, name: str, args: tuple, deadline: float) -> dict:
        """Call the submission's `name` on `args` (the child gets a copy): its reply."""
        self._requests += 1
        request = {"id": self._requests, "name": name}
        self._send({**request, "args": base64.b64encode(pickle.dumps(args)).decode()}, deadline)
        reply = self._receive(deadline)
        if reply.get("id") != self._requests:
            raise SandboxError("the sandbox process sent a reply to another call")
        return reply

    def kill(self) -> None:
        """SIGKILL to the child, its process group and (as root) every process of its user."""
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(self.proc.pid, signal.SIGKILL)
        if self.uid is not None:
            kill_user(self.uid)
        self.proc.kill()

    def close(self) -> None:
        """Kill the child and everything it started; reap them."""
        if self.proc is None:
            return
        self.kill()
        self.proc.wait()
        _forget(self.proc.pid)
        with _children_lock:
            _live.discard(self)
        for pipe in (self.proc.stdin, self.proc.stdout):
            with contextlib.suppress(OSError):
                pipe.close()
        kill_orphans()
        self.proc = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    # --- the limits and the frames -------------------------------------------------------

    def _limits(self) -> dict[str, int]:
        limits = {**LIMITS, "RLIMIT_CPU": int(self.cpu_s) + 1}
        if self.uid is None:  # the grading user's own processes count too
            limits["RLIMIT_NPROC"] += _threads_of(os.getuid())
        return limits

    def _send(self, message: dict, deadline: float) -> None:
        body = json.dumps(message).encode()
        data = memoryview(struct.pack(">I", len(body)) + body)
        fd = self.proc.stdin.fileno()
        while data:
            _wait(fd, "w", deadline)
            try:
                data = data[os.write(fd, data[: 1 << 16]) :]
            except BlockingIOError:
                continue
            except BrokenPipeError:
                raise SandboxError(self._ended()) from None

    def _receive(self, deadline: float) -> dict:
        (n,) = struct.unpack(">I", self._read(4, deadline))
        if n > MAX_FRAME_BYTES:
            raise SandboxError(f"the sandbox process sent a reply of {n} bytes")
        try:
            message = json.loads(self._read(n, deadline))
        except (ValueError, RecursionError):
            raise SandboxError("the sandbox process sent a reply that is not JSON") from None
        if not isinstance(message, dict):
            raise SandboxError("the sandbox process sent a reply that is not an object")
        return message

    def _read(self, n: int, deadline: float) -> bytes:
        fd, data = self.proc.stdout.fileno(), bytearray()
        while len(data) < n:
            _wait(fd, "r", deadline)
            chunk = os.read(fd, min(n - len(data), 1 << 20))
            if not chunk:
                raise SandboxError(self._ended())
            data += chunk
        return bytes(data)

    def _ended(self) -> str:
        try:
            code = self.proc.wait(timeout=1)
        except subprocess.TimeoutExpired:
            return "the sandbox process closed its pipe"
        if code < 0 and -code in (signal.SIGKILL, signal.SIGXCPU):
            return f"the sandbox process was killed (signal {-code}: its limits?)"
        return f"the sandbox process ended (exit code {code}) {last_line(self.log)}".strip()


def _wait(fd: int, mode: str, deadline: float) -> None:
    """Until `fd` is ready to read ("r") or write ("w"); TimeoutError at the deadline."""
    watched = ([fd], []) if mode == "r" else ([], [fd])
    ready = select.select(*watched, [], max(deadline - time.monotonic(), 0))
    if not (ready[0] or ready[1]):
        raise TimeoutError("stopped after the time limit")


def last_line(log: Path) -> str:
    """The last line of a sandbox's log (what it printed to stderr), for an error."""
    try:
        lines = log.read_bytes()[-2000:].decode(errors="replace").strip().splitlines()
    except OSError:
        return ""
    return f"({lines[-1][:300]})" if lines else ""


def _child_env(folder: Path) -> dict:
    """The child's whole environment: no variable of the grader's but these."""
    return {
        "PATH": "/usr/local/bin:/usr/bin:/bin",
        "HOME": str(folder),
        "TMPDIR": str(folder),
        "USER": "student",
        "LOGNAME": "student",
        "LANG": "C.UTF-8",
        "PYTHONPATH": str(PACKAGE_DIR.parent),  # the grader's revo_lite, nothing else
        "PYTHONDONTWRITEBYTECODE": "1",
        "OMP_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
        "OPENBLAS_NUM_THREADS": "1",
        "MPLBACKEND": "Agg",
        "MPLCONFIGDIR": str(folder / ".matplotlib"),
        "TQDM_DISABLE": "1",
    }


def read_paths() -> list[Path]:
    """What a confined child may read: the Python installation, the site-packages, the
    package, the system's libraries and settings; nothing else of the repository."""
    paths = {sys.prefix, sys.base_prefix, sys.exec_prefix, *site.getsitepackages()}
    paths |= {str(PACKAGE_DIR), "/usr", "/lib", "/lib64", "/bin", "/etc", "/opt/conda"}
    paths |= {"/proc/cpuinfo", "/sys/devices/system/cpu", "/dev/urandom", "/dev/random"}
    return sorted({Path(os.path.realpath(p)) for p in paths if os.path.exists(p)})


# --- The processes the grader started: spawned, killed, reaped ------------------------------

_children: set[int] = set()  # pids of the live children the grader spawned
_live: set[Sandbox] = set()  # the sandboxes started and not closed
_children_lock = threading.Lock()


def kill_all() -> None:
    """Kill every live sandbox's processes (on Ctrl-C: their threads then close them)."""
    with _children_lock:
        boxes = list(_live)
    for box in boxes:
        box.kill()


def _spawn(args: list[str], **kwargs) -> subprocess.Popen:
    """Popen, the child counted as the grader's own (not an orphan) while it lives."""
    with _children_lock:
        proc = subprocess.Popen(args, **kwargs)
        _children.add(proc.pid)
    return proc


def _forget(pid: int) -> None:
    with _children_lock:
        _children.discard(pid)


def kill_user(uid: int) -> None:
    """Kill every process of `uid`, a sandbox user: `kill -1` run as that user signals all
    processes of that user (and no other), whatever their session or parent."""
    if uid not in SANDBOX_UIDS:  # never as root, never as a person's account
        raise ValueError(f"{uid} is not a sandbox user")
    for attempt in range(500):  # until /proc shows none (at least once: no /proc on macOS)
        alive = [pid for pid, owner, state in _processes() if owner == uid and state != "Z"]
        if attempt and not alive:
            return
        proc = _spawn(
            ["/bin/sh", "-c", "kill -s KILL -- -1"],
            user=uid,
            group=uid,
            extra_groups=[],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            env={"PATH": "/usr/bin:/bin"},
            cwd="/",
        )
        proc.wait()
        _forget(proc.pid)
        kill_orphans()
        time.sleep(0.01)
    raise SandboxError(f"processes of the sandbox user {uid} survive SIGKILL")


def kill_orphans() -> None:
    """Kill and reap the processes orphaned to the grader (its subreaper children that it
    did not spawn), until there are none: each one's death may orphan its own children."""
    me = os.getpid()
    for _ in range(1000):
        with _children_lock:
            orphans = [pid for pid, ppid in _parents() if ppid == me and pid not in _children]
        if not orphans:
            return
        for pid in orphans:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
            with contextlib.suppress(ChildProcessError):
                os.waitpid(pid, 0)


@contextlib.contextmanager
def subreaper():
    """While grading: the grader adopts the orphans of the processes it starts (Linux), so
    that `kill_orphans` finds a process that left its sandbox's session."""
    libc = ctypes.CDLL(None, use_errno=True) if sys.platform.startswith("linux") else None
    if libc is not None:
        libc.prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0)
    try:
        yield
    finally:
        kill_orphans()
        if libc is not None:
            libc.prctl(PR_SET_CHILD_SUBREAPER, 0, 0, 0, 0)


def _proc_status(pid: str) -> dict:
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return {}
    return dict(line.split(":\t", 1) for line in text.splitlines() if ":\t" in line)


def _processes() -> list[tuple[int, int, str]]:
    """(pid, real uid, state letter) of every process (Linux /proc; [] elsewhere)."""
    out = []
    for entry in os.listdir("/proc") if os.path.isdir("/proc") else ():
        status = _proc_status(entry) if entry.isdigit() else {}
        if "Uid" in status:
            out.append((int(entry), int(status["Uid"].split()[0]), status["State"][:1]))
    return out


def _parents() -> list[tuple[int, int]]:
    """(pid, parent pid) of every process (Linux /proc)."""
    out = []
    for entry in os.listdir("/proc") if os.path.isdir("/proc") else ():
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            out.append((int(entry), int(stat.rsplit(")", 1)[1].split()[1])))
    return out


def _threads_of(uid: int) -> int:
    """How many threads the user `uid` runs (they count against RLIMIT_NPROC)."""
    total = 0
    for entry in os.listdir("/proc") if os.path.isdir("/proc") else ():
        status = _proc_status(entry) if entry.isdigit() else {}
        if status.get("Uid", "").split()[:1] == [str(uid)]:
            total += int(status.get("Threads", "1"))
    return total


def free_uids(n: int) -> list[int]:
    """`n` uids of SANDBOX_UIDS with no account, no group and no process."""
    running = {owner for _, owner, _ in _processes()}
    free = []
    for uid in SANDBOX_UIDS:
        if uid in running:
            continue
        try:
            pwd.getpwuid(uid)
            continue
        except KeyError:
            pass
        try:
            grp.getgrgid(uid)
            continue
        except KeyError:
            free.append(uid)
        if len(free) == n:
            return free
    raise SandboxError(f"fewer than {n} free sandbox users in {SANDBOX_UIDS}")
