"""Moved to `uuvtransport.validation.remus` (issue 24): the old path, for one release."""

import warnings

from uuvtransport.validation.remus import *  # noqa: F403

warnings.warn(f"{__name__} moved to uuvtransport.validation.remus", DeprecationWarning, stacklevel=2)
