"""Moved to `uuvtransport.validation` (issue 24): the old path, for one release."""

import warnings

from uuvtransport.validation.cases import TRIAL_S, run_cases
from uuvtransport.validation.command import main
from uuvtransport.validation.table import Case, to_json, to_markdown

__all__ = ["TRIAL_S", "Case", "main", "run_cases", "to_json", "to_markdown"]

warnings.warn(
    "uuvtransport.sim.validate moved to uuvtransport.validation (cases, command, table)",
    DeprecationWarning,
    stacklevel=2,
)
