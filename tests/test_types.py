"""The package type-checks (mypy, configured in pyproject.toml), where the dev extra installs mypy.

Slow (~40 s of CPU on 2 cores): run with `-m slow`. Independent of the code under test: mypy reads
the annotations and the calls, not what the code computes.
"""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.slow


def test_mypy_finds_no_error_in_the_package():
    api = pytest.importorskip("mypy.api", reason="mypy is in the dev extra")
    out, err, status = api.run(["uuvtransport"])
    assert status == 0, out + err
