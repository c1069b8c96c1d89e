"""A Ctrl-C while the command line loads or ``figop demo`` solves: one line on stderr,
exit status 130.

The command runs in a child process that marks a file once the package itself is
imported (before that, about 0.1 s, the interpreter starts and imports ``figop_opt``,
whose ``__init__`` loads nothing heavy); SIGINT then comes at delays within the loading
of the command line (over a second: numpy, scipy, Pyomo) and within the demo's solves.
A script's solve in the main thread raises ``KeyboardInterrupt`` (every solver with an
engine to stop, in a child process).

A Ctrl-C while ``figop solve`` runs a solver stops the solver, which returns its best
path and a valid bound with status ``interrupted``; the command writes that result and
exits 130 (every solver, in a child process).  Through the API the same comes from
:func:`figop_opt.stop.interrupt`.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from figop_opt import stop
from figop_opt.evaluate import evaluate
from figop_opt.generate import random_euclidean
from figop_opt.io import read_instance, write_instance
from figop_opt.orchestration.solvers import SOLVERS, get_solver
from figop_opt.result import Result, Termination

CHILD = """
import signal, sys
# A shell without job control starts background jobs with SIGINT ignored, which Python
# keeps (no KeyboardInterrupt); a terminal's Ctrl-C is what is tested here.
signal.signal(signal.SIGINT, signal.default_int_handler)
from figop_opt.cli.entry import main
open(sys.argv[1], "w").close()
sys.argv = ["figop", "demo"]
sys.exit(main())
"""


def _cpu_seconds(pid: int) -> float:
    """CPU seconds process ``pid`` has used, all its threads (Linux's /proc; elsewhere
    the wall clock stands in)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return time.monotonic()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _interrupted(
    code: str, tmp_path: Path, delay: float, *args: str
) -> tuple[subprocess.Popen[bytes], bytes, bytes]:
    """Run ``code`` in a child process (``args`` after its argv[1]); SIGINT ``delay``
    seconds after it marks its start (the file named by its argv[1]).  Returns the
    child, stdout and stderr."""
    marker = tmp_path / "started"
    child = subprocess.Popen(
        [sys.executable, "-c", code, str(marker), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        cwd=tmp_path,
    )
    deadline = time.monotonic() + 120
    while not marker.exists() and child.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)
    # ``delay`` seconds of the child's own CPU time (and at least as much wall time): on
    # a loaded machine the child gets there later, but it gets there, past the same work.
    start, t0 = _cpu_seconds(child.pid), time.monotonic()
    while (
        child.poll() is None
        and time.monotonic() < deadline
        and not (time.monotonic() - t0 >= delay and _cpu_seconds(child.pid) - start >= delay)
    ):
        time.sleep(0.005)
    child.send_signal(signal.SIGINT)
    out, err = child.communicate(timeout=120)
    return child, out, err


@pytest.mark.skipif(os.name != "posix", reason="SIGINT to a child process is POSIX")
# 0-0.3 s: while the command line loads; 6 and 12 s: while the demo's solvers run (the
# exact solvers, HiGHS among them, on the first instances).
@pytest.mark.parametrize("delay", [0.0, 0.02, 0.1, 0.3, 6.0, 12.0])
def test_ctrl_c_is_one_line_and_exit_130(delay: float, tmp_path: Path) -> None:
    child, _, err = _interrupted(CHILD, tmp_path, delay)
    assert child.returncode == 130, err.decode()
    assert err.decode().splitlines() == ["figop: interrupted"]


TRAPPED_CHILD = """
import os, signal, sys
signal.signal(signal.SIGINT, signal.default_int_handler)
MARK = sys.argv[1]


class Trap:
    # A Ctrl-C inside numpy's import, turned into an ImportError as numpy's extension
    # modules turn one that lands in their initialisation.
    def find_spec(self, name, path=None, target=None):
        if name == "numpy":
            sys.meta_path.remove(self)
            open(MARK, "w").close()
            try:
                os.kill(os.getpid(), signal.SIGINT)
                sum(range(1000))  # the handler runs here
            except KeyboardInterrupt:
                raise ImportError("numpy._core.umath failed to import") from None
        return None


sys.meta_path.insert(0, Trap())
from figop_opt.cli.entry import main
sys.argv = ["figop", "--version"]
sys.exit(main())
"""


@pytest.mark.skipif(os.name != "posix", reason="SIGINT to a child process is POSIX")
def test_ctrl_c_inside_an_extension_import_is_one_line_and_exit_130(tmp_path: Path) -> None:
    """A Ctrl-C that lands inside numpy's import, where it would come out as an
    ``ImportError``, is still one line and 130: while the command line loads, the
    interrupt is noted and acted on after the imports."""
    marker = tmp_path / "trapped"
    child = subprocess.run(
        [sys.executable, "-c", TRAPPED_CHILD, str(marker)],
        capture_output=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert marker.exists(), "numpy was imported before the command line loads"
    assert child.returncode == 130, child.stderr.decode()
    assert child.stderr.decode().splitlines() == ["figop: interrupted"]


SOLVE_CHILD = """
import signal, sys
signal.signal(signal.SIGINT, signal.default_int_handler)
from figop_opt.generate import random_euclidean
from figop_opt.orchestration.solvers import get_solver
inst = random_euclidean(int(sys.argv[3]), seed=1, budget=300.0)
solver = get_solver(sys.argv[2])
# FIG-GLS and its baselines restart until the limit: how soon their default run ends
# depends on the machine's speed.
params = {"until_limit": True} if sys.argv[2] in ("gls", "op", "exp") else None
open(sys.argv[1], "w").close()
try:
    solver.solve(inst, time_limit=600, params=params)
except KeyboardInterrupt as exc:
    res = exc.result
    print(type(exc).__name__, res.path is not None, res.objective, flush=True)
    raise
print("returned")
"""

#: A size each solver runs on for far longer than the delay before the Ctrl-C (the
#: DP refuses more than 62 nodes); greedy has nothing to stop.
_MAIN_THREAD = {"exact": 60, "dp": 60, "dssr": 60, "milp": 60, "cpsat": 40,
                "routing": 60, "gls": 600, "op": 600, "exp": 600}  # fmt: skip


@pytest.mark.skipif(os.name != "posix", reason="SIGINT to a child process is POSIX")
@pytest.mark.parametrize("solver", sorted(_MAIN_THREAD))
def test_ctrl_c_stops_a_solve_in_the_main_thread(solver: str, tmp_path: Path) -> None:
    """A script's ``solve`` in the main thread raises ``KeyboardInterrupt`` at a Ctrl-C
    instead of running on to its 600 s limit: an ``Interrupted`` that holds the result
    the solve had, with its path.  Before ``stop.stoppable``, the routing
    search ran to its limit and returned, CP-SAT ran to its limit before raising,
    highspy swallowed the Ctrl-C (the script went on) and FIG-GLS's kernels at n = 600
    held it for 23 s."""
    # 3 s: past the imports, the kernels' warm-up and the exact solvers' heuristic
    # start, while the engine runs.
    child, out, err = _interrupted(SOLVE_CHILD, tmp_path, 3.0, solver, str(_MAIN_THREAD[solver]))
    assert child.returncode != 0, err.decode()
    assert b"returned" not in out
    assert out.decode().split()[:2] == ["Interrupted", "True"], (out, err)
    assert err.decode().rstrip().splitlines()[-1].startswith("figop_opt.interrupts.Interrupted")


#: The solvers of ``figop solve`` and an instance each runs on for far longer than the
#: half second before the Ctrl-C (the DP and the label search refuse n = 320; FIG-GLS
#: restarts until the limit, on the largest instance for long kernel calls).
_LONG = {"dp": "n60", "dssr": "n60", "gls": "n600"}


#: Run argv[1:] with SIGINT at its default (see CHILD), so that Python turns it into
#: KeyboardInterrupt.
_WITH_SIGINT = (
    "import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_DFL); "
    "os.execv(sys.argv[1], sys.argv[1:])"
)


@pytest.fixture(scope="module")
def long_instances(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("long")
    made = {
        "n60": random_euclidean(60, seed=1, budget=300.0),
        "n320": random_euclidean(320, seed=1, budget=150.0),
        "n600": random_euclidean(600, seed=1, budget=100.0),
    }
    out = {}
    for name, inst in made.items():
        out[name] = folder / f"{name}.json"
        write_instance(inst, out[name])
    return out


@pytest.mark.skipif(os.name != "posix", reason="SIGINT to a child process is POSIX")
@pytest.mark.parametrize("solver", sorted(set(SOLVERS) - {"greedy", "op", "exp"}))
def test_ctrl_c_stops_the_solver_writes_its_result_and_exits_130(
    solver: str, long_instances: dict[str, Path], tmp_path: Path
) -> None:
    """Half a second into the solve, SIGINT: exit 130, and the result file holds the
    solver's best path (feasible) and bound (not below it) with status interrupted.
    (The greedy baseline ends in milliseconds, and the OP and EXP baselines are FIG-GLS
    on another F: the API test below covers them.)"""
    inst = long_instances[_LONG.get(solver, "n320")]
    out = tmp_path / "r.json"
    argv = [sys.executable, "-m", "figop_opt.cli", "-v", "solve", str(inst),
            "--solver", solver, "--time-limit", "300", "-o", str(out)]  # fmt: skip
    if solver == "gls":  # restarts until the limit, however fast the machine
        (tmp_path / "until.toml").write_text("until_limit = true\n")
        argv += ["--params", str(tmp_path / "until.toml")]
    child = subprocess.Popen(
        [sys.executable, "-c", _WITH_SIGINT, *argv],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
    )  # fmt: skip
    assert child.stderr is not None
    seen = []
    for line in child.stderr:
        seen.append(line)
        if "solving" in line:
            break
    time.sleep(0.5)
    child.send_signal(signal.SIGINT)
    try:
        _, err = child.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        child.kill()
        raise
    assert child.returncode == 130, "".join(seen) + err
    result = Result.from_json(out.read_text())
    assert result.status is Termination.INTERRUPTED
    if result.path is not None:
        assert evaluate(read_instance(inst), result.path).feasible
    if result.bound is not None and result.objective is not None:
        assert result.bound >= result.objective - 1e-9
    assert err.strip().splitlines()[-1].startswith("figop: interrupted")


@pytest.mark.parametrize("solver", sorted(SOLVERS))
def test_an_interrupt_stops_every_solver_through_the_registry(solver: str) -> None:
    """With an interrupt come, a solve through the registry stops at its first check:
    status interrupted (or a proof it finished first), a feasible path, a valid bound;
    once cleared, solves run again."""
    inst = random_euclidean(12, seed=3, budget=150.0)
    try:
        stop.interrupt()
        res = get_solver(solver).solve(inst, time_limit=60)
    finally:
        stop.clear_interrupt()
    assert res.status is Termination.INTERRUPTED or res.is_optimal, res.status
    if res.path is not None:
        assert evaluate(inst, res.path).feasible
    if res.bound is not None and res.objective is not None:
        assert res.bound >= res.objective - 1e-9
    assert get_solver(solver).solve(inst, time_limit=2).status is not Termination.INTERRUPTED


def test_run_interruptibly_turns_the_first_ctrl_c_into_an_interrupt() -> None:
    """A KeyboardInterrupt in the waiting thread (a Ctrl-C) interrupts the worker, which
    returns what it has; the interrupt is cleared after."""
    import _thread
    import threading

    def work() -> str:
        threading.Timer(0.05, _thread.interrupt_main).start()  # a Ctrl-C, soon
        waited = time.monotonic()
        while not stop.interrupted() and time.monotonic() - waited < 60.0:
            time.sleep(0.01)
        return "stopped"

    # interrupt_main does nothing where SIGINT is ignored (a background job): handle it.
    saved = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        value, stopped = stop.run_interruptibly(work)
    finally:
        signal.signal(signal.SIGINT, saved)
    assert (value, stopped) == ("stopped", True)
    assert not stop.interrupted()
    assert stop.run_interruptibly(lambda: 7) == (7, False)


def test_a_ctrl_c_inside_a_solvers_import_is_an_interrupt(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A Ctrl-C that lands inside an extension module's import (OR-Tools' when the demo
    first runs CP-SAT) comes out of it as an ImportError caused by the interrupt: the
    registry raises it as the KeyboardInterrupt it was, and the command line exits 130
    with one line."""
    import types

    from figop_opt.cli.commands import main as cli_main
    from figop_opt.generate import random_euclidean
    from figop_opt.orchestration import solvers

    def broken(name: str) -> object:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as exc:
            raise ImportError("initialization failed") from exc

    monkeypatch.setattr(solvers, "importlib", types.SimpleNamespace(import_module=broken))
    with pytest.raises(KeyboardInterrupt):
        solvers.get_solver("greedy").solve(random_euclidean(5, seed=0))
    assert cli_main(["demo", "--time-limit", "0.1"]) == 130
    assert capsys.readouterr().err.strip().splitlines()[-1] == "figop: interrupted"


@pytest.mark.skipif(os.name != "posix", reason="SIGINT to this process is POSIX")
def test_a_ctrl_c_during_a_deferred_block_is_raised_after_it() -> None:
    """A solver's first import runs under deferred_sigint: a Ctrl-C there is noted, the
    import finishes, and the KeyboardInterrupt comes after it (inside the import it was
    lost to importlib's clean-up, and the demo ran on to its end)."""
    import signal
    import time

    from figop_opt.interrupts import deferred_sigint

    finished = []
    # A background job starts with SIGINT ignored, and deferred_sigint then leaves it
    # so: Python's own handler for the test's duration.
    saved = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt), deferred_sigint():
            # raise_signal delivers it to this thread at once (os.kill may go to another
            # thread of the process, and on a loaded machine only after the block).
            signal.raise_signal(signal.SIGINT)
            time.sleep(0.05)
            finished.append(True)
        assert finished == [True]
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, saved)
