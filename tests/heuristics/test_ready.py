"""FIG-GLS's kernels off the critical path: a solve whose time ends before they are
compiled answers with a greedy path (never worse than its start), exact solvers prove
without waiting for them, and the child process fills numba's cache once."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from figop_opt import evaluate
from figop_opt.generate import random_euclidean
from figop_opt.heuristics import gls, greedy
from figop_opt.models import dp, portfolio
from figop_opt.result import Termination


def _not_ready(monkeypatch: pytest.MonkeyPatch) -> None:
    """As on a fresh install whose compile child is still at work."""
    monkeypatch.setattr(gls, "prepare", lambda deadline: (False, 0.0))
    monkeypatch.setattr(gls, "ready", lambda: False)


@pytest.mark.parametrize("end", ["free", "closed", "fixed"])
def test_a_solve_before_the_kernels_answers_with_a_real_path(
    monkeypatch: pytest.MonkeyPatch, end: str
) -> None:
    """The better of the greedy path and the start, feasible, status time_limit, and
    never worse than the start."""
    inst = random_euclidean(30, seed=3, budget=200.0, end_mode=end)
    start = gls.solve(inst, max_iterations=30, seed=1).path
    assert start is not None
    _not_ready(monkeypatch)
    for initial in (None, start):
        res = gls.solve(inst, time_limit=0.5, initial=initial)
        assert res.status is Termination.TIME_LIMIT and res.path is not None
        assert "kernels not ready" in str(res.stats.get("reason"))
        ev = evaluate(inst, res.path)
        assert ev.feasible and ev.objective == pytest.approx(res.objective)
        floor = greedy.solve(inst).objective if initial is None else evaluate(inst, start).objective
        assert res.objective >= floor - 1e-9


def test_exact_solvers_prove_without_waiting_for_the_kernels(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Before the kernels are ready the exact portfolio never calls FIG-GLS, and still
    proves the optimum (the label search's)."""
    inst = random_euclidean(14, seed=5, budget=150.0)
    _not_ready(monkeypatch)

    def no_gls(*args: object, **kwargs: object) -> None:
        raise AssertionError("FIG-GLS was called before its kernels were ready")

    monkeypatch.setattr(gls, "solve", no_gls)
    res = portfolio.solve(inst, time_limit=600.0)
    assert res.status is Termination.OPTIMAL
    assert res.objective == pytest.approx(dp.solve(inst).objective, rel=1e-4)


CHILD = r"""
import json, sys, time
from figop_opt.generate import random_euclidean
from figop_opt.heuristics import _ready, gls
first = sys.argv[1] == "first"
inst = random_euclidean(20, seed=2, budget=150.0)
if first:
    res = gls.solve(inst, max_iterations=20)  # no deadline: waits for the compile child
    out = {"reason": res.stats.get("reason"), "path": res.path, "cached": _ready.cached()}
else:
    ready, _ = gls.prepare(time.perf_counter())  # no wait: ready only from the cache
    out = {"ready": ready}
print(json.dumps(out))
"""


@pytest.mark.slow
def test_the_compile_child_fills_the_cache_once(tmp_path: Path) -> None:
    """On an empty numba cache, a search with no deadline waits for the child and then
    searches; the marker is written; a later process finds the kernels ready at once."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    runs = []
    for which in ("first", "later"):
        done = subprocess.run(
            [sys.executable, "-c", CHILD, which], capture_output=True, text=True, env=env,
            timeout=600, check=True,
        )  # fmt: skip
        runs.append(json.loads(done.stdout.strip().splitlines()[-1]))
    first, later = runs
    assert (
        first["cached"] is True
        and first["path"]
        and first["reason"] != ("kernels not ready: greedy path or the start")
    )
    assert later == {"ready": True}
    assert list((tmp_path / "numba").glob("kernels-*/figop-kernels-*.ready"))
    assert not list((tmp_path / "numba").rglob("figop-kernels-*.lock"))


def test_another_install_of_the_same_source_has_its_own_marker(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """numba keys its cache by each source file's path: a second install (a pip install
    beside a checkout) of the same source must not take the first one's marker as its
    own, or its first solve compiles on its clock (51 s at a 10 s limit)."""
    from figop_opt.heuristics import _ready

    here = _ready.marker()
    assert here.parent == _ready.marker().parent  # one cache folder per source
    monkeypatch.setattr(_ready, "_install", lambda: "/elsewhere/site-packages/figop_opt")
    there = _ready.marker()
    assert there != here and there.parent == here.parent
