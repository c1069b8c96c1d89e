"""Static checks run as tests, so CI enforces them: ruff and mypy (strict) are clean.

The project's layout maps ``figop_opt.models`` to ``models/`` and ``figop_opt.heuristics``
to ``heuristics/`` (setuptools' ``package-dir``), which no static tool follows; so mypy
checks the package as it ships: the tree setuptools' ``build_py`` writes, the same files
a wheel holds.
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


def build_tree(out: Path) -> Path:
    """The package as setuptools lays it out for a wheel, written under ``out``."""
    subprocess.run(
        [sys.executable, "-c", "from setuptools import setup; setup()", "-q",
         "build_py", "--build-lib", str(out)],
        cwd=ROOT, check=True, capture_output=True,
    )  # fmt: skip
    return out


@pytest.mark.slow
def test_mypy_strict_clean(tmp_path: Path) -> None:
    """mypy --strict (the pyproject settings) finds no error in the package as built."""
    _tool("mypy")
    tree = build_tree(tmp_path / "build")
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
        cwd=tree,
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr


if __name__ == "__main__":
    # mypy strict on the built package, from the command line: python tests/test_static.py
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        tree = build_tree(Path(tmp) / "build")
        raise SystemExit(
            subprocess.run(
                [sys.executable, "-m", "mypy", "--config-file", str(ROOT / "pyproject.toml"),
                 "-p", "figop_opt"],
                cwd=tree, check=False,
            ).returncode
        )  # fmt: skip
