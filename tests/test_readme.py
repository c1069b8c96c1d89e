"""The README's Python examples run as written, in order, in one fresh interpreter."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _blocks() -> list[str]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def test_readme_has_examples() -> None:
    assert len(_blocks()) >= 1


@pytest.mark.slow
def test_readme_examples_run(tmp_path: Path) -> None:
    """Each block runs after the ones before it (as a reader types them), from a
    folder that is not the clone's root."""
    script = "\n\n".join(_blocks())
    proc = subprocess.run(
        [sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True,
        check=False, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
