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
  every user may read. Not root, it stays the grading user.
- **Landlock** (Linux >= 5.13, `sandbox_child`): it may read only the Python installation
  and the package, write only its folder, make no TCP connection, signal no process
  outside the sandbox; whoever runs grading.
- **Limits** (`LIMITS`, resource limits, soft = hard): CPU time, memory (address space),
  processes and threads, open files, file size. The child sets them on itself first
  thing, still root, before it receives any submission code (`sandbox_child.set_limits`);
  `preexec_fn` would do it between fork and exec, which is not safe while the grader's
  other threads run (`--jobs`).
- **Its own session.** Everything it starts is killed when the submission is done
  (`Sandbox.close`): as root, every process of its uid (`kill -1` as that user, which
  reaches the processes that left its process group); otherwise its process group and the
  processes orphaned to the grader, which is their subreaper while it grades (Linux).

The protocol is frames (`sandbox_child.read_frame`) on the child's stdin and stdout. The
grader's frames may hold pickles (the child trusts the grader); the child's replies are
JSON and .npy arrays without pickles, checked as they are decoded (`decode`), so that
nothing a submission sends can run code in the grader.
"""

from __future__ import annotations

import base64
import builtins
import contextlib
import ctypes
import grp
import io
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
from typing import Any, NamedTuple

import numpy as np
import torch

import revo_lite
from revo_lite.teaching import sandbox_child
from revo_lite.teaching.sandbox_child import read_frame, write_frame

CHILD_SCRIPT = Path(sandbox_child.__file__)
PACKAGE_DIR = Path(revo_lite.__file__).resolve().parent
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


class SandboxError(RuntimeError):
    """The sandbox process broke off: it ended, ran out of time, or sent no valid reply."""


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


# --- In the child: run the definitions, answer the calls -----------------------------------

STDLIB_PRELOAD = (  # imported before the child drops to its user (see `preload`)
    "array bisect cmath collections copy dataclasses decimal enum fractions functools heapq "
    "itertools math numbers operator random statistics string time typing warnings"
).split()


def preload() -> None:
    """Import, while the child can still read everything, what a submission may import
    later: a Python installed where only root can read it (a pyenv in /root) cannot be
    read by the sandbox's user."""
    import importlib

    import revo_lite.teaching.exercises  # noqa: F401 - the reference and package answers

    for name in STDLIB_PRELOAD:
        importlib.import_module(name)


def serve(grader_in, grader_out) -> None:
    """The child's loop: the definitions, then one reply per call, until the grader closes
    the pipe. Runs the submission's code; never raises."""
    from revo_lite.teaching import checking
    from revo_lite.teaching.exercises import EXERCISES

    load = read_frame(grader_in)
    if load is None:
        return
    namespace = {"__name__": "__main__", "__builtins__": builtins}
    errors = []
    for statement in load["program"]:
        try:
            exec(compile(statement["source"], f"<cell {statement['cell']}>", "exec"), namespace)
        except BaseException as exc:  # noqa: BLE001 - a submission's error, reported
            errors.append(f"cell {statement['cell']}: {type(exc).__name__}: {exc}"[:500])
    names = {name: describe(namespace.get(name)) for name in load["names"]}
    write_frame(grader_out, {"functions": names, "errors": errors})
    while (request := read_frame(grader_in)) is not None:
        fn = namespace.get(request["name"])
        args = pickle.loads(base64.b64decode(request["args"]))
        reply = {"id": request["id"], "called": None, "raised": None}
        with checking.package_watch(EXERCISES[request["name"]]) as watch:
            try:
                out = fn(*args)
            except BaseException as exc:  # noqa: BLE001
                reply["raised"] = {"types": [c.__name__ for c in type(exc).__mro__]}
                reply["raised"]["message"] = _text(exc)
        reply["called"] = watch.called
        if reply["raised"] is None:
            reply |= {"returned": encode(out), "args": [encode(a) for a in args]}
        write_frame(grader_out, reply)


def describe(value: Any) -> dict:
    """What a submission's name is, for the grader's stand-in (`grading.RemoteFunction`)."""
    info = {"callable": callable(value), "defined": value is not None}
    for attribute in ("__module__", "__name__", "__qualname__"):
        text = getattr(value, attribute, None)
        info[attribute] = text[:200] if isinstance(text, str) else None
    return info


def _text(exc: BaseException) -> str:
    try:
        return str(exc)[:2000]
    except Exception:  # noqa: BLE001 - a submission's exception may fail to print
        return f"<{type(exc).__name__} that cannot be printed>"


# --- Values across the pipe: encoded in the child, decoded in the grader -------------------

TENSOR_DTYPES = (
    "float16 bfloat16 float32 float64 complex64 complex128 int8 int16 int32 int64 uint8 bool"
).split()
MAX_ITEMS, MAX_DEPTH = 100_000, 8


class Opaque:
    """In the grader: a value a submission returned that is not numbers (named by type)."""

    def __init__(self, type_name: str):
        self.type_name = type_name

    def __repr__(self) -> str:
        return f"<{self.type_name}>"


class ModuleState(NamedTuple):
    """In the grader: a network of the submission's, as its parameters and buffers."""

    type_name: str
    state: dict[str, Any]


def _npy(array: np.ndarray) -> str:
    buffer = io.BytesIO()
    np.save(buffer, array, allow_pickle=False)
    return base64.b64encode(buffer.getvalue()).decode()


def encode(value: Any, depth: int = 0) -> dict:
    """`value` as JSON (child side): numbers, arrays, tensors, networks' parameters, lists
    and tuples of those; anything else by its type's name only."""
    try:
        if value is None or type(value) in (bool, int, float) or type(value) is str:
            json.dumps(value)  # an int too long to print is refused here
            return {"t": "py", "v": value[:10_000] if isinstance(value, str) else value}
        if isinstance(value, torch.Tensor):
            t = value.detach().cpu()
            dtype = str(t.dtype).removeprefix("torch.")
            array = (t.float() if dtype == "bfloat16" else t).numpy()
            grad = bool(value.requires_grad)
            return {"t": "tensor", "dtype": dtype, "requires_grad": grad, "npy": _npy(array)}
        if isinstance(value, np.ndarray):
            return {"t": "ndarray", "npy": _npy(np.asarray(value))}
        if isinstance(value, np.generic):
            return {"t": "npscalar", "npy": _npy(np.asarray(value))}
        if isinstance(value, torch.nn.Module):
            state = {k: encode(v, depth + 1) for k, v in value.state_dict().items()}
            return {"t": "module", "type": type(value).__name__, "state": state}
        if type(value) in (list, tuple) and depth < MAX_DEPTH and len(value) <= MAX_ITEMS:
            return {"t": type(value).__name__, "items": [encode(v, depth + 1) for v in value]}
    except Exception:  # noqa: BLE001 - a submission's object may fail to convert
        pass
    return {"t": "opaque", "type": type(value).__name__[:100]}


def decode(data: Any, depth: int = 0) -> Any:
    """A value the child encoded (grader side), checked: no pickle, numbers and arrays of
    numbers only; raise SandboxError on anything else."""
    if not isinstance(data, dict) or not isinstance(data.get("t"), str) or depth > MAX_DEPTH:
        raise SandboxError("the sandbox process sent a malformed value")
    kind = data["t"]
    if kind == "py" and (data.get("v") is None or type(data["v"]) in (bool, int, float, str)):
        return data["v"]
    if kind in ("ndarray", "npscalar", "tensor"):
        array = _load_npy(data.get("npy"))
        if kind == "ndarray":
            return array
        if kind == "npscalar":
            return array[()]
        dtype = data.get("dtype")
        if dtype not in TENSOR_DTYPES:
            raise SandboxError("the sandbox process sent a tensor of an unknown type")
        tensor = torch.from_numpy(array.copy()).to(getattr(torch, dtype))
        if data.get("requires_grad") is True and tensor.is_floating_point():
            tensor.requires_grad_(True)
        return tensor
    if kind == "module" and isinstance(data.get("state"), dict):
        state = {str(k): decode(v, depth + 1) for k, v in data["state"].items()}
        return ModuleState(_name(data.get("type")), state)
    if kind in ("list", "tuple") and isinstance(data.get("items"), list):
        items = [decode(v, depth + 1) for v in data["items"][:MAX_ITEMS]]
        return items if kind == "list" else tuple(items)
    if kind == "opaque":
        return Opaque(_name(data.get("type")))
    raise SandboxError("the sandbox process sent a malformed value")


def _name(text: Any) -> str:
    return text[:100] if isinstance(text, str) else "object"


def _load_npy(text: Any) -> np.ndarray:
    try:
        array = np.load(io.BytesIO(base64.b64decode(text, validate=True)), allow_pickle=False)
    except (TypeError, ValueError, OSError, EOFError):
        raise SandboxError("the sandbox process sent a malformed array") from None
    if not isinstance(array, np.ndarray) or array.dtype.kind not in "biufc":
        raise SandboxError("the sandbox process sent an array that is not numbers")
    return array


def mirror(dest: Any, after: Any) -> None:
    """Make the grader's `dest` (an input it passed) what the submission's copy of it became
    during the call: arrays, tensors and networks changed in place are changed here too, in
    their numbers, and in their shape and type when the call changed those in place."""
    with torch.no_grad():
        if isinstance(dest, np.ndarray) and isinstance(after, np.ndarray):
            with contextlib.suppress(ValueError, TypeError):  # what numpy allows in place
                if after.dtype != dest.dtype:
                    dest.dtype = after.dtype
                if after.shape != dest.shape:
                    dest.resize(after.shape, refcheck=False)
            if after.shape == dest.shape and dest.flags.writeable:
                np.copyto(dest, after, casting="unsafe")
        elif isinstance(dest, torch.Tensor) and isinstance(after, torch.Tensor):
            if after.shape == dest.shape and after.dtype == dest.dtype:
                dest.copy_(after)
            else:
                dest.data = after
        elif isinstance(dest, torch.nn.Module) and isinstance(after, ModuleState):
            for key, tensor in dest.state_dict(keep_vars=True).items():
                new = after.state.get(key)
                if isinstance(new, torch.Tensor):
                    mirror(tensor, new)
        elif isinstance(dest, list) and isinstance(after, list):
            dest[:] = after


def rebuilt_exception(raised: Any) -> Exception:
    """The grader's copy of an exception the submission raised: the first built-in
    exception class among its classes (its own name is kept only if built in), with its
    message; a SystemExit or KeyboardInterrupt becomes a RuntimeError."""
    types = raised.get("types") if isinstance(raised, dict) else None
    message = raised.get("message") if isinstance(raised, dict) else None
    message = message if isinstance(message, str) else ""
    for name in types if isinstance(types, list) else ():
        cls = getattr(builtins, name, None) if isinstance(name, str) else None
        if isinstance(cls, type) and issubclass(cls, Exception):
            try:
                return cls(message)
            except Exception:  # noqa: BLE001 - a class that takes other arguments
                continue
    first = types[0] if isinstance(types, list) and types and isinstance(types[0], str) else "?"
    return RuntimeError(f"{first[:100]}: {message}")
