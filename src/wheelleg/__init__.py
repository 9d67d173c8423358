"""wheelleg: the control stack of the BHR-W wheel-legged humanoid robot."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("wheelleg")
except PackageNotFoundError:  # run from a source tree that was never installed
    __version__ = "unknown"
