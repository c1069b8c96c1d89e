"""Shared fixtures: where the shared benchmark data lives, and random instances."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
sys.path.insert(0, str(TESTS))  # for the shared helpers and the reference: tests/*.py

from helpers import OP_DATA  # noqa: E402  (after the path insertion above)


@pytest.fixture(scope="session")
def op_data() -> Path:
    """The classic OP sets in ../shared/data/op/; the test is skipped when absent."""
    if not OP_DATA.is_dir():
        pytest.skip(f"classic OP data not found at {OP_DATA}")
    return OP_DATA
