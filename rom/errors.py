"""The kinds of failure a user sees, so the command line can tell them apart.

Input errors are ``ValueError`` subclasses (``SceneError``, ``TableError``,
``OutputError``, ...): the message names the key or file, the value and what is
allowed, and nothing has run. The two below are failures after input was accepted.
"""

from __future__ import annotations


class ToolMissing(RuntimeError):
    """An external program the work needs (OpenFOAM, Slurm) is not installed."""


class SolveFailed(RuntimeError):
    """A solve diverged, gave up or left its bounds: there is no result to use."""
