"""The sweep store: append-only, resumable, a torn last line dropped, duplicates refused;
and the runner: the same rows in this process, on a pool, and resumed."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from figop_opt.sweep import RowStore, run_tasks


def _square(k: int) -> dict[str, object]:
    return {"key": f"k{k}", "value": k * k}


def _key(k: int) -> str:
    return f"k{k}"


def test_store_appends_whole_rows_and_refuses_duplicates(tmp_path: Path) -> None:
    store = RowStore(tmp_path / "rows.jsonl")
    assert store.rows() == []
    store.append({"key": "a", "x": 1})
    store.append({"key": "b", "x": 2})
    with pytest.raises(ValueError, match="'a' is already stored"):
        store.append({"key": "a", "x": 3})
    with pytest.raises(ValueError, match="string 'key'"):
        store.append({"x": 3})
    assert [r["key"] for r in store.rows()] == ["a", "b"]


def test_a_torn_last_line_is_dropped_and_repaired(tmp_path: Path) -> None:
    path = tmp_path / "rows.jsonl"
    path.write_text(json.dumps({"key": "a"}) + "\n" + '{"key": "b", "x"', encoding="utf-8")
    store = RowStore(path)
    assert [r["key"] for r in store.rows()] == ["a"]
    store.repair()
    store.append({"key": "b", "x": 2})
    assert [r["key"] for r in store.rows()] == ["a", "b"]
    assert path.read_text(encoding="utf-8").count("\n") == 2


def test_rows_without_keys_and_duplicate_lines_are_left_out(tmp_path: Path) -> None:
    path = tmp_path / "rows.jsonl"
    lines = [{"key": "a", "x": 1}, {"x": 2}, {"key": "a", "x": 3}, [1, 2]]
    path.write_text("".join(json.dumps(x) + "\n" for x in lines) + "nonsense\n")
    assert RowStore(path).rows() == [{"key": "a", "x": 1}]


@pytest.mark.parametrize("workers", [1, 2])
def test_run_tasks_resumes_where_it_stopped(tmp_path: Path, workers: int) -> None:
    """A sweep stopped part way (here: its store cut in the middle of a row) and started
    again ends with exactly one row per task, the same as an uninterrupted one."""
    store = RowStore(tmp_path / "rows.jsonl")
    rows = run_tasks(range(6), _square, store, _key, workers=workers, progress=False)
    assert sorted(r["key"] for r in rows) == [f"k{k}" for k in range(6)]
    data = store.path.read_bytes()
    cut = data.rfind(b"\n", 0, len(data) - 1)
    store.path.write_bytes(data[: cut + 5])  # the last row torn
    rows = run_tasks([*range(8), 3, 3], _square, store, _key, workers=workers, progress=False)
    assert sorted(r["key"] for r in rows) == sorted(f"k{k}" for k in range(8))
    assert {r["key"]: r["value"] for r in rows} == {f"k{k}": k * k for k in range(8)}


def test_run_tasks_refuses_bad_workers_and_foreign_rows(tmp_path: Path) -> None:
    store = RowStore(tmp_path / "rows.jsonl")
    with pytest.raises(ValueError, match="workers must be an int >= 1"):
        run_tasks([1], _square, store, _key, workers=0)
    with pytest.raises(ValueError, match="not one of its tasks'"):
        run_tasks([1], _square, store, lambda k: "other", workers=1, progress=False)
