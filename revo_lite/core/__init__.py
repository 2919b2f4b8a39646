"""Layer 0, used by every other layer: input checks, run-directory files, the version.

* `revo_lite.core.checks`: the one input check ("finite real number in a range").
* `revo_lite.core.commands`: what the commands share (one-line argparse errors, SIGTERM as Ctrl-C).
* `revo_lite.core.files`: atomic writes and checked reads (JSON, torch), `RunFileError`.
* `revo_lite.core.progress`: progress bars (tqdm's widget in Jupyter, its text bar elsewhere).
* `revo_lite.core.version`: `__version__`, from the package metadata.
"""

from revo_lite.core.checks import Range, check_fields
from revo_lite.core.files import (
    RunFileError,
    atomic_torch_save,
    atomic_write,
    atomic_write_text,
    load_torch,
    read_json,
    write_json,
)
from revo_lite.core.version import __version__

__all__ = [
    "Range",
    "RunFileError",
    "__version__",
    "atomic_torch_save",
    "atomic_write",
    "atomic_write_text",
    "check_fields",
    "load_torch",
    "read_json",
    "write_json",
]
