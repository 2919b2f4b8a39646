"""What can go wrong when an experiment's jobs run, as error classes of their own.

Here, apart from the backends that raise them (`revo_lite.experiments.backends`), so that
the command line can tell them apart - the input's fault (exit code 2) or not (1: try
`--resume`) - without importing the backends, their jobs and the learner: `revo-lite
report` reads a run directory without torch.
"""


class MissingExtraError(ImportError):
    """An optional dependency that the chosen option needs is not installed."""


class JobsFailed(RuntimeError):
    """Some jobs failed (the others finished and kept their results)."""


class JobStopped(RuntimeError):
    """A job that did not run to its end, by no fault of its own: a local worker died
    beside it and the pool stopped every job (`--resume` continues it)."""


class BackendUnavailable(RuntimeError):
    """The backend could not start (e.g. Ray's processes did not come up in time)."""
