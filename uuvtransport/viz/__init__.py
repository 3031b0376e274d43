"""Viewers of a log: Rerun replay, EGL render, figures. They never re-run physics."""
