"""Moved to `uuvtransport.validation.cable_cases` (issue 24): the old path, for one release."""

import warnings

from uuvtransport.validation.cable_cases import *  # noqa: F403

warnings.warn(f"{__name__} moved to uuvtransport.validation.cable_cases", DeprecationWarning, stacklevel=2)
