"""The sweep store: append-only, resumable, a torn last line dropped, duplicates refused;
and the runner: the same rows in this process, on a pool, and resumed."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from figop_opt.orchestration.sweep import (
    THREADS_ENV,
    RowStore,
    cpus,
    run_tasks,
    thread_budget,
    threads,
    threads_capped,
)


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


def test_the_thread_budget_nests_and_reads_the_environment(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.delenv(THREADS_ENV, raising=False)
    assert threads() == cpus() and threads_capped() is None
    with thread_budget(1):
        assert threads() == 1 and threads_capped() == 1
        with thread_budget(3):
            assert threads() == 3
        assert threads() == 1
    assert threads_capped() is None
    monkeypatch.setenv(THREADS_ENV, "2")
    assert threads() == 2 and threads_capped() == 2
    for bad in ("0", "two", "1.5", "100000"):
        monkeypatch.setenv(THREADS_ENV, bad)
        message = rf"FIGOP_THREADS must be an integer in \[1, 1024\], got '{bad}'"
        with pytest.raises(ValueError, match=message):
            threads()
    capped = r"threads must be an int in \[1, 1024\]"
    for bad_n in (0, True, 1.0, 100000):
        with pytest.raises(ValueError, match=capped), thread_budget(bad_n):  # type: ignore[arg-type]
            pass


def test_solvers_take_their_thread_counts_from_the_budget() -> None:
    """FIG-GLS's chains and CP-SAT's workers on a frontloaded model follow the budget
    (the result's stats say how many ran)."""
    from figop_opt.generate import random_euclidean
    from figop_opt.heuristics import gls
    from figop_opt.models import cpsat

    inst = random_euclidean(8, seed=3)
    with thread_budget(1):
        assert gls.solve(inst, time_limit=0.2).stats.threads == 1
        assert cpsat.solve(inst, time_limit=30).stats.workers == 1
    with thread_budget(2):
        assert gls.solve(inst, time_limit=0.2).stats.threads == 2
        assert cpsat.solve(inst, time_limit=30).stats.workers == 2


def test_a_store_through_a_symlink_or_with_a_bad_byte(tmp_path: Path) -> None:
    """A store that is a symlink (to an input, say) is refused before anything is
    written through it; a line that is not UTF-8 is left out, the rest read."""
    target = tmp_path / "input.json"
    target.write_text('{"format": "figop-instance"}\n')
    before = target.read_bytes()
    link = tmp_path / "rows.jsonl"
    link.symlink_to(target)
    store = RowStore(link)
    for call in (store.rows, store.repair, lambda: store.append({"key": "a"})):
        with pytest.raises(ValueError, match="not a symlink"):
            call()
    assert target.read_bytes() == before
    good = RowStore(tmp_path / "good.jsonl")
    good.append({"key": "a"})
    with good.path.open("ab") as fh:
        fh.write(b'{"key": "\xff"}\n')
    good.append({"key": "b"})
    assert [r["key"] for r in good.rows()] == ["a", "b"]


KILLED_PARENT = r"""
import os, sys, time
from pathlib import Path
from figop_opt.orchestration.sweep import RowStore, run_tasks
folder = Path(sys.argv[1])

def task(k):
    (folder / f"worker-{k}").write_text(str(os.getpid()))
    time.sleep(120)
    return {"key": str(k)}

if __name__ == "__main__":
    list(run_tasks([0, 1], task, RowStore(folder / "rows.jsonl"), str, workers=2))
"""


@pytest.mark.slow
@pytest.mark.skipif(not hasattr(os, "fork"), reason="POSIX processes")
def test_pool_workers_end_with_a_killed_sweep(tmp_path: Path) -> None:
    """A SIGKILL of the sweep's process ends its pool workers too (they would run their
    tasks on to the end, past a resumed sweep's start)."""
    import signal
    import subprocess
    import sys
    import time

    script = tmp_path / "sweep_child.py"
    script.write_text(KILLED_PARENT)
    proc = subprocess.Popen([sys.executable, str(script), str(tmp_path)], cwd=tmp_path)
    deadline = time.monotonic() + 120
    while len(list(tmp_path.glob("worker-*"))) < 2 and time.monotonic() < deadline:
        time.sleep(0.2)
    pids = [int(p.read_text()) for p in tmp_path.glob("worker-*")]
    assert len(pids) == 2
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)

    def alive(pid: int) -> bool:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        return True

    end = time.monotonic() + 30
    while any(alive(p) for p in pids) and time.monotonic() < end:
        time.sleep(0.2)
    assert not any(alive(p) for p in pids)


def test_a_peer_that_is_not_a_dask_scheduler_is_one_connection_error(tmp_path: Path) -> None:
    """An address whose peer answers in another protocol (here HTTP) made distributed
    read a frame length of exabytes and raise a MemoryError traceback; it is now a
    ConnectionError naming the address, before any run, and nothing is stored."""
    import socket
    import threading

    server = socket.create_server(("127.0.0.1", 0))
    port = server.getsockname()[1]

    def answer() -> None:
        while True:
            try:
                conn, _ = server.accept()
            except OSError:
                return
            with conn:
                conn.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n" * 4)

    threading.Thread(target=answer, daemon=True).start()
    address = f"tcp://127.0.0.1:{port}"
    store = RowStore(tmp_path / "rows.jsonl")
    try:
        with pytest.raises(ConnectionError, match=f"'{address}': no Dask scheduler"):
            run_tasks([1, 2], _square, store, _key, dask=address, progress=False)
    finally:
        server.close()
    assert store.rows() == []
