"""Shared fixtures: where the shared benchmark data lives, and random instances."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
sys.path.insert(0, str(TESTS))  # for the brute-force reference, brute.py

#: ../shared next to the checkout (CI clones main with shared/ beside it).
SHARED = TESTS.parent.parent / "shared"
OP_DATA = SHARED / "data" / "op"


@pytest.fixture(scope="session")
def op_data() -> Path:
    """The classic OP sets in ../shared/data/op/; the test is skipped when absent."""
    if not OP_DATA.is_dir():
        pytest.skip(f"classic OP data not found at {OP_DATA}")
    return OP_DATA
