"""How values cross a sandbox's pipe: `encode` in the child (`sandbox_child.serve`);
`decode`, `mirror` and `rebuilt_exception` in the grader; and what the child imports
before it drops its privileges (`preload`).

The grader's frames may hold pickles (the child trusts the grader). The child's replies are
JSON and .npy arrays without pickles, checked as they are decoded, so that nothing a
submission sends can run code in the grader: numbers, arrays and tensors of numbers, lists
and tuples of those, a network as its parameters; anything else arrives as its type's name.
"""

from __future__ import annotations

import base64
import builtins
import contextlib
import io
import json
from typing import Any, NamedTuple

import numpy as np
import torch


class SandboxError(RuntimeError):
    """The sandbox process broke off: it ended, ran out of time, or sent no valid reply."""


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
