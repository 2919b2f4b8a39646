"""The package version, from its metadata (pyproject.toml): the one source of it."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("revo_lite")
except PackageNotFoundError:  # a source tree that was never installed
    __version__ = "unknown"
