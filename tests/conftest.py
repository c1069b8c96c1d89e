"""Shared fixtures: where the shipped benchmark data lives."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
sys.path.insert(0, str(TESTS))  # for the shared helpers and the reference: tests/*.py

from helpers import OP_DATA  # noqa: E402  (after the path insertion above)


@pytest.fixture(scope="session")
def op_data() -> Path:
    """The classic OP sets shipped in instances/sources/op/."""
    assert OP_DATA.is_dir(), f"classic OP data missing from the checkout: {OP_DATA}"
    return OP_DATA
