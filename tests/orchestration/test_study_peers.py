"""``benchmarks/study_peers.py``: a resumed run with nothing left to run."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _study(args: list[str]) -> int:
    """Run the study script as a command (tests and benchmarks share no modules)."""
    proc = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "study_peers.py"), *args],
        capture_output=True, text=True, check=False, cwd=ROOT,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.returncode


def test_resume_with_nothing_left_rescores_and_writes_the_table(tmp_path: Path) -> None:
    """Every row kept: the table is written again (the gaps were not read back before,
    and the table failed on them), from the same rows."""
    args = ["--sets", "", "--random", "6", "--seeds", "0", "--limits", "0.05",
            "--methods", "FIG-GLS", "--out", str(tmp_path)]  # fmt: skip
    assert _study(args) == 0
    first = (tmp_path / "table.md").read_text().splitlines()[1:]
    with (tmp_path / "peers.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2 and all("gap" in r for r in rows)  # budgets 150 and 250
    (tmp_path / "table.md").unlink()
    assert _study([*args, "--resume"]) == 0
    assert (tmp_path / "table.md").read_text().splitlines()[1:] == first
    with (tmp_path / "peers.csv").open() as fh:
        assert [r["objective"] for r in csv.DictReader(fh)] == [r["objective"] for r in rows]
