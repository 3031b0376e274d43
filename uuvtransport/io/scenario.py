"""The scenario a run's log records, read back: the one reader every viewer uses (replay, render,
plot), so that each draws the run with the geometry and settings it ran with."""

from __future__ import annotations

import tomllib
from pathlib import Path

from uuvtransport.config.schema import Scenario, parse_scenario
from uuvtransport.io.log import RunRecord

__all__ = ["read_scenario"]


def read_scenario(record: RunRecord, source: str | Path = "<log>", purpose: str = "") -> Scenario:
    """The resolved scenario from a read log's `scenario` metadata record (`RunLog` writes it).

    Args:
        record: the log, read (`io.log.read_run`).
        source: the log's path, for messages (a key named `SOURCE#scenario`).
        purpose: appended to the message when the record is missing (e.g. "; cannot rebuild the scene").

    Raises:
        ValueError: the log holds no scenario record. ScenarioError: the record is not a valid scenario.
    """
    toml = record.metadata.get("scenario", {}).get("toml")
    if not toml:
        raise ValueError(f"{source}: the log has no 'scenario' metadata record{purpose}")
    return parse_scenario(tomllib.loads(toml), f"{source}#scenario")
