"""``benchmarks/study_peers.py``: a resumed run with nothing left to run."""

from __future__ import annotations

import csv
import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _study():  # type: ignore[no-untyped-def]
    """The study script as a module (benchmarks/ is not a package)."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        spec = importlib.util.spec_from_file_location(
            "study_peers", ROOT / "benchmarks/study_peers.py"
        )
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(ROOT / "benchmarks"))
    return module


def test_resume_with_nothing_left_rescores_and_writes_the_table(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Every row kept: the table is written again (the gaps were not read back before,
    and the table failed on them), from the same rows."""
    study = _study()
    args = ["--sets", "", "--random", "6", "--seeds", "0", "--limits", "0.05",
            "--methods", "FIG-GLS", "--out", str(tmp_path)]  # fmt: skip
    assert study.main(args) == 0
    first = (tmp_path / "table.md").read_text().splitlines()[1:]
    with (tmp_path / "peers.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2 and all("gap" in r for r in rows)  # budgets 150 and 250
    (tmp_path / "table.md").unlink()
    assert study.main([*args, "--resume"]) == 0
    assert (tmp_path / "table.md").read_text().splitlines()[1:] == first
    with (tmp_path / "peers.csv").open() as fh:
        assert [r["objective"] for r in csv.DictReader(fh)] == [r["objective"] for r in rows]
    capsys.readouterr()
