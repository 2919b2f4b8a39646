"""The first lines a submission's sandbox process runs (`revo_lite.teaching.sandbox` starts
it as ``python -s -P sandbox_child.py``): set up, then serve the grader.

It is run by its path, not imported as part of revo_lite, so that it starts with the
standard library only (the grader's probe of what a sandbox can read needs nothing else).
For a submission it imports numpy, torch and revo_lite first, while it may still read
everything, then confines itself (`landlock_restrict`) and becomes its user
(`drop_identity`, when started as root), all before it receives the submission's code; then
it hands over to `serve`.

Its stdin and stdout carry the grader's protocol (frames: a 4-byte big-endian length, then
JSON); they are moved to other descriptors first, so that what the submission prints goes
to stderr (the grader's log of this process), not into a reply.

Landlock (Linux >= 5.13, https://docs.kernel.org/userspace-api/landlock.html) is a set of
rules a process puts on itself and everything it starts, without privileges: here, read
only under the folders the grader names (the Python installation, the package), write only
under the submission's folder, no TCP connection, no signal to a process outside the
sandbox. On a kernel without it the process stays unconfined and says so (`landlock`: 0).
"""

import base64
import builtins
import ctypes
import json
import os
import pickle
import resource
import struct
import sys

MAX_FRAME_BYTES = 64 << 20


def read_frame(f) -> dict | None:
    """The next frame's JSON, or None when the grader closed the pipe."""
    header = f.read(4)
    if len(header) < 4:
        return None
    (n,) = struct.unpack(">I", header)
    body = f.read(n)
    return json.loads(body) if len(body) == n else None


def write_frame(f, message: dict) -> None:
    body = json.dumps(message).encode()
    f.write(struct.pack(">I", len(body)) + body)
    f.flush()


# --- Landlock ------------------------------------------------------------------------------

SYS_CREATE_RULESET, SYS_ADD_RULE, SYS_RESTRICT_SELF = 444, 445, 446  # every architecture
PR_SET_NO_NEW_PRIVS = 38
RULE_PATH_BENEATH = 1
CREATE_RULESET_VERSION = 1
# Filesystem rights (ABI 1 has the first 13; REFER came in ABI 2, TRUNCATE in 3, IOCTL_DEV in 5)
EXECUTE, WRITE_FILE, READ_FILE, READ_DIR = 1 << 0, 1 << 1, 1 << 2, 1 << 3
FILE_RIGHTS = {1: 0b111, 2: 0b111, 3: 0b111 | 1 << 14, 5: 0b111 | 1 << 14 | 1 << 15}
ALL_RIGHTS = {1: (1 << 13) - 1, 2: (1 << 14) - 1, 3: (1 << 15) - 1, 5: (1 << 16) - 1}
NET_BIND_TCP, NET_CONNECT_TCP = 1 << 0, 1 << 1  # ABI 4
SCOPE_ABSTRACT_UNIX_SOCKET, SCOPE_SIGNAL = 1 << 0, 1 << 1  # ABI 6


class RulesetAttr(ctypes.Structure):
    _fields_ = [
        ("handled_access_fs", ctypes.c_uint64),
        ("handled_access_net", ctypes.c_uint64),
        ("scoped", ctypes.c_uint64),
    ]


class PathBeneathAttr(ctypes.Structure):
    _pack_ = 1
    _fields_ = [("allowed_access", ctypes.c_uint64), ("parent_fd", ctypes.c_int32)]


def landlock_abi(libc) -> int:
    """The kernel's Landlock version, 0 if it has none (or not Linux)."""
    if not sys.platform.startswith("linux"):
        return 0
    abi = libc.syscall(SYS_CREATE_RULESET, None, 0, CREATE_RULESET_VERSION)
    return max(abi, 0)


def landlock_restrict(read: list[str], write: list[str]) -> int:
    """Confine this process and its future children: read (and execute) only under `read`,
    read and write only under `write`; no TCP, no signals out (when the kernel knows those
    rules). Return the Landlock version used, 0 when the kernel has none."""
    libc = ctypes.CDLL(None, use_errno=True)
    abi = landlock_abi(libc)
    if abi == 0:
        return 0
    level = max(v for v in ALL_RIGHTS if v <= abi)
    all_fs, file_only = ALL_RIGHTS[level], FILE_RIGHTS[level]
    attr = RulesetAttr(all_fs, NET_BIND_TCP | NET_CONNECT_TCP if abi >= 4 else 0, 0)
    if abi >= 6:
        attr.scoped = SCOPE_ABSTRACT_UNIX_SOCKET | SCOPE_SIGNAL
    size = 8 if abi < 4 else 16 if abi < 6 else 24  # the fields this kernel knows
    ruleset = libc.syscall(SYS_CREATE_RULESET, ctypes.byref(attr), size, 0)
    if ruleset < 0:
        raise OSError(ctypes.get_errno(), "landlock_create_ruleset")
    try:
        rules = [(p, EXECUTE | READ_FILE | READ_DIR) for p in read] + [(p, all_fs) for p in write]
        for path, rights in rules:
            try:
                fd = os.open(path, os.O_PATH | os.O_CLOEXEC)
            except OSError:  # missing, or not ours to open: no rule, no access
                continue
            try:
                if not os.path.isdir(path):
                    rights &= file_only  # a file takes only the rights of files
                rule = PathBeneathAttr(rights, fd)
                if libc.syscall(SYS_ADD_RULE, ruleset, RULE_PATH_BENEATH, ctypes.byref(rule), 0):
                    raise OSError(ctypes.get_errno(), f"landlock_add_rule {path}")
            finally:
                os.close(fd)
        if libc.prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0):
            raise OSError(ctypes.get_errno(), "prctl(PR_SET_NO_NEW_PRIVS)")
        if libc.syscall(SYS_RESTRICT_SELF, ruleset, 0):
            raise OSError(ctypes.get_errno(), "landlock_restrict_self")
    finally:
        os.close(ruleset)
    return abi


def readable(paths: list[str]) -> list[str]:
    """Those of `paths` that this process can open for reading."""
    found = []
    for path in paths:
        try:
            with open(path, "rb") as f:
                f.read(1)
            found.append(path)
        except OSError:
            pass
    return found


def set_limits(limits: dict[str, int]) -> list[str]:
    """Resource limits, soft = hard (never above a hard limit already set); return the names
    of those this system refuses (macOS has no RLIMIT_AS to speak of, ...)."""
    refused = []
    for name, value in limits.items():
        try:
            kind = getattr(resource, name)
            hard = resource.getrlimit(kind)[1]
            value = value if hard == resource.RLIM_INFINITY else min(value, hard)
            resource.setrlimit(kind, (value, value))
        except (AttributeError, ValueError, OSError):
            refused.append(name)
    return refused


def drop_identity(uid: int) -> None:
    """Become `uid` (no groups, gid = uid) for good: root's capabilities go with it."""
    os.setgroups([])
    os.setgid(uid)
    os.setuid(uid)
    if os.getuid() != uid or os.geteuid() != uid or os.getegid() != uid:
        raise OSError(f"could not become user {uid}")


# --- Serving the grader, once confined ----------------------------------------------------


def serve(grader_in, grader_out) -> None:
    """The child's loop: the definitions, then one reply per call, until the grader closes
    the pipe. Runs the submission's code; never raises."""
    from revo_lite.teaching import checking
    from revo_lite.teaching.exercises import EXERCISES
    from revo_lite.teaching.sandbox_protocol import encode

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


def describe(value) -> dict:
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


def main() -> None:
    # The protocol moves off stdin/stdout; fd 0 reads nothing, fd 1 is the log (fd 2).
    grader_in = os.fdopen(os.dup(0), "rb")
    grader_out = os.fdopen(os.dup(1), "wb")
    devnull = os.open(os.devnull, os.O_RDONLY)
    os.dup2(devnull, 0)
    os.dup2(2, 1)
    setup = read_frame(grader_in)
    if setup is None:
        return
    unlimited = set_limits(setup["limits"])  # first: they hold for all that follows
    if not setup["probe"]:  # imported while it may still read everything (`preload`)
        from revo_lite.teaching import sandbox_protocol

        sandbox_protocol.preload()
    # Landlock first: its rules name folders that only root may open (a Python in /root)
    abi = landlock_restrict(setup["read"], setup["write"]) if setup["landlock"] else 0
    if setup["uid"] is not None:
        drop_identity(setup["uid"])
    reachable = os.access(os.getcwd(), os.W_OK | os.X_OK)  # by its path, from the root
    ready = {"ready": True, "landlock": abi, "uid": os.getuid(), "reachable": reachable}
    ready["unlimited"] = unlimited
    writable = [p for p in setup["guarded"] if os.access(p, os.W_OK)]  # by permissions
    write_frame(grader_out, {**ready, "readable": readable(setup["secrets"]), "writable": writable})
    if not setup["probe"]:
        serve(grader_in, grader_out)


if __name__ == "__main__":
    main()
