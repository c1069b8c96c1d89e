"""FIG-GLS's kernels compiled off the critical path.

numba compiles the kernels on their first call (20-25 s on 2 cores) and caches them on
disk; a process that finds the cache loads them in under a second.  On a fresh install
a solve that compiled them in its own thread would break its time limit by the whole
compile.  Instead, the first solve that finds no cache starts one child process that
compiles them into the cache (:func:`start_compiling`) and waits for it only as long as
its own limit allows (:func:`wait`); a solve whose limit ends first answers without the
kernels (FIG-GLS with its numpy-only construction).  The child runs on even after the
process that started it has ended, so the next run finds the cache.

A marker file beside numba's cache (:func:`marker`) says that the child finished for
this exact kernel source (a hash of its modules) at this install's path, this numba,
this Python and this host CPU; a lock file says that a child is at work, so that
concurrent processes (a pool's workers) start one child between them.
Where no child can be started, or one failed, the kernels are compiled in the process,
on its clock, as numba would.
"""

from __future__ import annotations

import atexit
import contextlib
import hashlib
import logging
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import llvmlite.binding as llvm
import numba

from figop_opt.heuristics import _kernels as kern

__all__ = ["cached", "failed", "marker", "start_compiling", "wait"]

logger = logging.getLogger(__name__)

#: Seconds after which a lock file whose child cannot be seen is taken as stale.
STALE_LOCK = 300.0
#: Seconds between two looks at the marker while waiting.
POLL = 0.05

_LOCK = threading.Lock()
_CHILD: subprocess.Popen[bytes] | None = None
_FAILED = False


def _install() -> str:
    """Where the kernel modules are: numba keys its cache index by each source file's
    full path, so two installs of one source (a checkout and a pip install) share the
    cache folder but not its entries."""
    return str(Path(kern.__file__).resolve().parent)


def _key() -> str:
    # numba's cache index is valid for one numba, Python, host CPU and source path; the
    # kernels' source has a cache folder of its own (kern.kernel_cache).  Without the
    # path, a second install found the first one's marker and compiled on its clock
    # (51 s at a 10 s limit).
    cpu = llvm.get_host_cpu_name()
    text = f"{kern.source_key()}|{numba.__version__}|{sys.version}|{cpu}|{_install()}"
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def marker() -> Path:
    """The file that says the kernels of this source are in numba's cache."""
    return kern.kernel_cache() / f"figop-kernels-{_key()}.ready"


def _lock_file() -> Path:
    return marker().with_suffix(".lock")


def cached() -> bool:
    """Whether a child (of this or an earlier process) compiled the kernels into the
    cache: loading them then takes under a second."""
    return marker().is_file()


def failed() -> bool:
    """Whether this process's child ended without compiling the kernels (or none could
    be started)."""
    return _FAILED


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _lock_is_stale(lock: Path) -> bool:
    try:
        pid = int(lock.read_text(encoding="ascii").strip() or "0")
        age = time.time() - lock.stat().st_mtime
    except (OSError, ValueError):
        return True
    return age > STALE_LOCK or (pid > 0 and not _alive(pid))


def _child_command() -> list[str]:
    # The child sees the modules this process sees (a source checkout's too).
    code = (
        "import sys; sys.path[:0] = " + repr([p for p in sys.path if p]) + "\n"
        "from figop_opt.heuristics._ready import _child\n"
        "_child()\n"
    )
    return [sys.executable, "-c", code]


def start_compiling() -> None:
    """Start the child that compiles the kernels into the cache, unless the cache has
    them, this process started one, or another process's child is at work."""
    global _CHILD, _FAILED
    with _LOCK:
        if _CHILD is not None or cached():
            return
        lock = _lock_file()
        try:
            lock.parent.mkdir(parents=True, exist_ok=True)
            if lock.exists() and _lock_is_stale(lock):
                with contextlib.suppress(OSError):
                    lock.unlink()
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            return  # another process's child is at work
        except OSError as exc:
            logger.info("no kernel compile child (%s); compiling in this process", exc)
            _FAILED = True
            return
        try:
            _CHILD = subprocess.Popen(
                _child_command(),
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                # Not in a session of its own: Linux schedules each session as a group
                # with its own share of the CPU, and beside that group HiGHS's presolve,
                # whose threads wait for each other, ran 5-9 times slower.  The child
                # ignores SIGINT instead (_child), so a Ctrl-C of the caller leaves it.
            )
            os.write(fd, str(_CHILD.pid).encode("ascii"))
        except OSError as exc:
            logger.info("no kernel compile child (%s); compiling in this process", exc)
            _FAILED = True
            with contextlib.suppress(OSError):
                lock.unlink()
        finally:
            os.close(fd)
        logger.info("compiling FIG-GLS's kernels in a child process (once per install)")


def wait(deadline: float) -> bool:
    """Wait until the kernels are in the cache or the :func:`time.perf_counter` instant
    ``deadline`` (``math.inf``: as long as it takes); whether they are.  Returns False
    at once when the child failed; starts a new child when another process's one
    vanished without finishing."""
    global _FAILED
    while True:
        if cached():
            return True
        if _FAILED:
            return False
        child = _CHILD
        if child is not None and child.poll() is not None and not cached():
            logger.warning("the kernel compile child ended with status %s", child.returncode)
            _FAILED = True
            return False
        if child is None:
            lock = _lock_file()
            if not lock.exists() or _lock_is_stale(lock):
                start_compiling()
                continue
        left = deadline - time.perf_counter()
        if left <= 0:
            return False
        time.sleep(min(POLL, left) if math.isfinite(left) else POLL)


@atexit.register
def _leave_child() -> None:
    """At exit, a child still at work runs on by itself (it fills the cache for the
    next run); this process no longer waits for it, nor warns that it still runs."""
    child = _CHILD
    if child is not None and child.poll() is None:
        child.returncode = 0


def _child() -> None:
    """The child: compile (or load) the kernels, then write the marker."""
    from figop_opt.heuristics import gls  # late: the child's own import

    # A background job: a Ctrl-C in the caller's terminal does not cut it short, and
    # the caller's solves come first.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with contextlib.suppress(OSError, AttributeError):
        os.nice(19)
    lock = _lock_file()
    try:
        gls._load()
        target = marker()
        tmp = target.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(f"{numba.__version__}\n", encoding="ascii")
        os.replace(tmp, target)
    finally:
        with contextlib.suppress(OSError):
            lock.unlink()
