"""Static checks run as tests, so CI enforces them: ruff and mypy (strict) are clean.

mypy cannot follow setuptools' ``package-dir`` mapping (models/ is ``figop_opt.models``),
so it checks a staging tree of symlinks laid out as the installed package.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _tool(name: str) -> None:
    if (
        shutil.which(name) is None
        and subprocess.run(
            [sys.executable, "-m", name, "--version"], capture_output=True, check=False
        ).returncode
        != 0
    ):
        pytest.skip(f"{name} is not installed (pip install -e '.[dev]')")


def test_ruff_clean() -> None:
    """ruff check and ruff format --check report nothing."""
    _tool("ruff")
    for args in (["check", "."], ["format", "--check", "."]):
        proc = subprocess.run(
            [sys.executable, "-m", "ruff", *args],
            cwd=ROOT,
            capture_output=True,
            text=True,
            check=False,
        )
        assert proc.returncode == 0, proc.stdout + proc.stderr


@pytest.mark.slow
def test_mypy_strict_clean(tmp_path: Path) -> None:
    """mypy --strict (the pyproject settings) finds no error in the package."""
    _tool("mypy")
    stage = tmp_path / "figop_opt"
    stage.mkdir()
    for item in (ROOT / "figop_opt").iterdir():
        if item.name != "__pycache__":
            (stage / item.name).symlink_to(item)
    (stage / "models").symlink_to(ROOT / "models")
    (stage / "heuristics").symlink_to(ROOT / "heuristics")
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "mypy",
            "--config-file",
            str(ROOT / "pyproject.toml"),
            "--cache-dir",
            str(tmp_path / "cache"),
            "-p",
            "figop_opt",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
