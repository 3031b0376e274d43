"""Moved to `uuvtransport.validation.crosscheck` (issue 24): the old path, for one release."""

import warnings

from uuvtransport.validation.crosscheck import *  # noqa: F403

warnings.warn(f"{__name__} moved to uuvtransport.validation.crosscheck", DeprecationWarning, stacklevel=2)
