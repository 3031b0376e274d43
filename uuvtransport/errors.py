"""Errors every layer may raise or catch (standard library only, so the command line stays light)."""

from __future__ import annotations

__all__ = ["OutputError", "WriteFailed", "PlanningError"]


class OutputError(OSError):
    """The run's folder cannot be used: a file in the way, an empty path, another run writing there."""


class WriteFailed(OutputError):
    """A file could not be written to its end (a full disk, a file size limit); the message names it."""


class PlanningError(ValueError):
    """The planner refuses: start or goal inside an obstacle, or invalid input
    (`uuvtransport.guidance.iff.PlanningError`; defined here so the command line can catch it without
    loading the planner)."""
