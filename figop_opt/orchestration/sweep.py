"""Resumable sweeps: many independent runs, each a row in an append-only JSON Lines store,
on this machine's cores or on a Dask cluster.

A sweep is a list of tasks and a function that turns one task into one row (a JSON
object with a unique ``key``). :class:`RowStore` keeps the rows: every row is written
whole and fsynced before the next, a last line cut short by a kill is detected and
dropped, and a key already stored is refused, so a sweep started again goes on where
it stopped with no row lost and none twice. :func:`run_tasks` runs the tasks whose key
is not yet stored: in this process, on a process pool (``workers``), or on a Dask
cluster (``dask``: a scheduler address, ``"local"`` for a ``LocalCluster``, or a
``distributed.Client``), with a tqdm bar on a terminal and log lines otherwise. The
rows are the same whichever runs them, except for their timing fields.

The mission study (:mod:`figop_opt.world.study`) and certification
(:mod:`figop_opt.orchestration.certify`) are built on it.
"""

from __future__ import annotations

import json
import logging
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from multiprocessing import get_context
from pathlib import Path
from typing import Any, TypeVar

from figop_opt.threads import (
    THREADS_ENV,
    cpus,
    max_workers,
    thread_budget,
    threads,
    threads_capped,
)

__all__ = [
    "THREADS_ENV",
    "RowStore",
    "cpus",
    "run_tasks",
    "thread_budget",
    "threads",
    "threads_capped",
]

logger = logging.getLogger(__name__)

T = TypeVar("T")
Row = dict[str, Any]


class RowStore:
    """An append-only JSON Lines file of rows, each with a unique ``key``.

    Parameters
    ----------
    path
        The file (created on the first append).
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)

    def _check(self) -> bool:
        """Whether the store exists; a symlink or a non-regular file is refused, so that
        an append never writes into another file (an input, say) through it.

        Raises
        ------
        ValueError
            Naming the store.
        """
        if self.path.is_symlink():
            raise ValueError(
                f"{self.path}: a store must be a regular file, not a symlink (to "
                f"{os.readlink(self.path)!r}): appending would change that file"
            )
        if not self.path.exists():
            return False
        if not self.path.is_file():
            raise ValueError(f"{self.path}: a store must be a regular file")
        return True

    def rows(self) -> list[Row]:
        """The complete rows, in the order written.  A last line without its newline (a
        write cut short) is left out; a later row with a key already seen is left out
        with a warning (a store written by two sweeps at once), as is a line that is not
        UTF-8 JSON (each warning names the file and the line)."""
        if not self._check():
            return []
        rows: list[Row] = []
        seen: set[str] = set()
        data = self.path.read_bytes()
        complete = data[: data.rfind(b"\n") + 1]
        for no, raw in enumerate(complete.split(b"\n"), 1):
            try:
                line = raw.decode("utf-8")
            except UnicodeDecodeError:
                logger.warning("%s:%d: not UTF-8; left out", self.path, no)
                continue
            if not line.strip():
                continue
            try:
                row = json.loads(line)
            except ValueError:
                logger.warning("%s:%d: not a JSON row; left out", self.path, no)
                continue
            if not isinstance(row, dict) or not isinstance(row.get("key"), str):
                logger.warning("%s:%d: a row without a key; left out", self.path, no)
                continue
            if row["key"] in seen:
                logger.warning("%s:%d: duplicate row %s; left out", self.path, no, row["key"])
                continue
            seen.add(row["key"])
            rows.append(row)
        return rows

    def keys(self) -> set[str]:
        return {r["key"] for r in self.rows()}

    def repair(self) -> None:
        """Cut a partly written last line off the file, so that appends start on a new
        line."""
        if not self._check():
            return
        data = self.path.read_bytes()
        cut = data.rfind(b"\n") + 1
        if cut < len(data):
            logger.warning("%s: a partly written last row dropped", self.path)
            with self.path.open("r+b") as fh:
                fh.truncate(cut)

    def append(self, row: Row, known: set[str] | None = None) -> None:
        """Write ``row`` whole and fsync it.

        Raises
        ------
        ValueError
            If ``row`` has no string ``key``, or one already stored (``known``: the
            stored keys, when the caller keeps them; else the file is read).
        """
        key = row.get("key")
        if not isinstance(key, str):
            raise ValueError(f"a row needs a string 'key', got {key!r}")
        if key in (self.keys() if known is None else known):
            raise ValueError(f"{self.path}: row {key!r} is already stored")
        line = json.dumps(row, allow_nan=False) + "\n"
        self._check()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self.path.open("a", encoding="utf-8") as fh:
            fh.write(line)
            fh.flush()
            os.fsync(fh.fileno())
        if known is not None:
            known.add(key)


def _client(dask: Any) -> tuple[Any, Any]:
    """A ``distributed.Client`` for ``dask`` and the cluster this call made (or None)."""
    # Optional: only a Dask sweep needs distributed (the "cluster" extra).
    import distributed

    dist: Any = distributed  # its functions are not annotated
    Client, LocalCluster = dist.Client, dist.LocalCluster  # noqa: N806
    if isinstance(dask, Client):
        return dask, None
    if dask == "local":
        cluster = LocalCluster(n_workers=cpus(), threads_per_worker=1, processes=True)
        return Client(cluster), cluster
    if isinstance(dask, str):
        return _connect(Client, dask), None
    raise TypeError(f"dask must be an address, 'local' or a distributed.Client, got {dask!r}")


def _connect(client: Any, address: str) -> Any:
    """``client(address)``, or a ConnectionError naming the address when no Dask
    scheduler answers there (refused, timed out, or a peer whose bytes are not Dask's
    protocol: distributed then reads a frame length of exabytes and fails to allocate).
    """
    try:
        return client(address)
    except OSError:
        raise
    except (MemoryError, ValueError, TypeError, EOFError) as exc:
        raise ConnectionError(
            f"--dask {address!r}: no Dask scheduler answers there (the peer's reply is not "
            f"Dask's protocol: {type(exc).__name__})"
        ) from None


def _results(fn: Callable[[T], Row], todo: Sequence[T], workers: int, dask: Any) -> Iterator[Row]:
    """The rows of ``todo``, in the order they finish."""
    if dask is not None:
        import distributed  # optional: see _client

        client, cluster = _client(dask)
        try:
            futures = client.map(fn, list(todo), pure=False)
            as_completed: Any = distributed.as_completed
            for fut in as_completed(futures):
                yield fut.result()
        finally:
            if client is not dask:  # made here: closed here
                client.close()
            if cluster is not None:
                cluster.close()
        return
    if workers == 1 or len(todo) <= 1:
        for task in todo:
            yield fn(task)
        return
    # Spawned, not forked: a fork of a process whose threads hold locks (FIG-GLS's thread
    # pool, numba's and the BLAS's) can deadlock in the child.
    with ProcessPoolExecutor(
        max_workers=workers, mp_context=get_context("spawn"), initializer=_die_with_parent,
        initargs=(os.getpid(),),
    ) as pool:  # fmt: skip
        pending: set[Future[Row]] = {pool.submit(fn, t) for t in todo}
        while pending:
            ready, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in ready:
                yield fut.result()


def _die_with_parent(parent: int) -> None:
    """A pool worker's start: end when the sweep's process ends, however it ends (a
    SIGKILL leaves no time to shut the pool down, and a worker would run its task to
    the end, past a resumed sweep's start).  Linux's parent-death signal, and a watcher
    thread elsewhere."""
    try:
        import ctypes  # late: only in a pool worker

        libc = ctypes.CDLL(None, use_errno=True)
        pr_set_pdeathsig = 1
        if libc.prctl(pr_set_pdeathsig, signal.SIGKILL) == 0 and os.getppid() == parent:
            return
    except (OSError, AttributeError):
        pass

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, name="figop-parent-watch", daemon=True).start()


def run_tasks(
    tasks: Sequence[T],
    fn: Callable[[T], Row],
    store: RowStore,
    key: Callable[[T], str],
    *,
    workers: int | None = None,
    dask: Any = None,
    progress: bool | None = None,
    unit: str = "run",
) -> list[Row]:
    """Run the tasks whose key is not in ``store``, append each row as it finishes, and
    return every stored row.

    Parameters
    ----------
    tasks
        The sweep (duplicates by key run once).
    fn
        Task to row; the row's ``key`` must be ``key(task)``.  It runs in another process
        with ``workers > 1`` or ``dask``, so it and its tasks must pickle.
    store
        Where the rows go.
    key
        The key of a task.
    workers
        Processes on this machine (default: its cores); 1 runs in this process.
        Ignored with ``dask``.
    dask
        A Dask scheduler's address (``tcp://host:8786``), ``"local"`` for a
        ``LocalCluster`` of one single-threaded worker a core, or a
        ``distributed.Client``.
    progress
        A tqdm bar with an ETA (default: when stderr is a terminal); log lines otherwise.
    unit
        What a task is called in the progress output.

    Raises
    ------
    ValueError
        For a bad ``workers``, or a row whose key is not its task's.
    """
    return _run_tasks(
        tasks, fn, store, key, workers=workers, dask=dask, progress=progress, unit=unit
    )


def _run_tasks(
    tasks: Sequence[T],
    fn: Callable[[T], Row],
    store: RowStore,
    key: Callable[[T], str],
    *,
    workers: int | None = None,
    dask: Any = None,
    progress: bool | None = None,
    unit: str = "run",
) -> list[Row]:
    """The work of :func:`run_tasks`, whose docstring gives the arguments and the result."""
    if workers is None:
        workers = cpus()
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an int >= 1, got {workers!r}")
    if workers > max_workers():
        raise ValueError(f"workers must be at most {max_workers()} here, got {workers!r}")
    store.repair()
    known = store.keys()
    todo = list({key(t): t for t in tasks if key(t) not in known}.values())
    logger.info("%d %ss, %d already done, %d to run", len(tasks), unit, len(known), len(todo))
    if progress is None:
        progress = sys.stderr.isatty()
    bar = None
    if progress and todo:
        from tqdm import tqdm  # only on a terminal: plain log lines otherwise

        bar = tqdm(total=len(todo), unit=unit, desc=f"{unit}s")
    expected = {key(t) for t in todo}
    t0 = time.perf_counter()
    try:
        for k, row in enumerate(_results(fn, todo, workers, dask), 1):
            if row.get("key") not in expected:
                raise ValueError(f"a row's key {row.get('key')!r} is not one of its tasks'")
            store.append(row, known)
            if bar is not None:
                bar.update(1)
            else:
                eta = (time.perf_counter() - t0) / k * (len(todo) - k)
                logger.info("%d/%d %s (eta %.0f s)", k, len(todo), row["key"], eta)
    finally:
        if bar is not None:
            bar.close()
    return store.rows()
