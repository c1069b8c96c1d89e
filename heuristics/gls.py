"""FIG-GLS: the frontloading Guided Local Search of the paper (its Algorithm 1).

The search follows Algorithm 1 of Peltzer, Bouman et al. (IROS 2022), built on the
Guided Local Search of Vansteenwegen et al. (EJOR 2009) for the orienteering problem:

1. **Construct**: the previous episode's solution when one is given (``initial``: a
   path, or a :class:`~figop_opt.heuristics.WarmStart` of node keys), with the newly
   appeared nodes put at the front of the path (nearest to the root first) and the tail
   cut until the path is within budget; then Insert fills it.  From scratch, Insert alone.
2. **Local search** (at most ``max_ls`` passes while anything changes): TSP (2-opt
   segment reversal and or-opt segment moves, forward or reversed), Swap (exchange two
   visited nodes, scanning forward), BackwardSwap (the same scanning from the back, so
   high-gain late nodes are tried earlier), Insert (the unvisited node and position with
   the largest gain per unit of added cost), Replace (a visited node for an unvisited
   one at its best position, best gain first).
3. **Outer loop** (at most ``max_alg`` iterations): keep the best solution; when the
   local search returns to it, Disturb once, and the second time run Swap and
   BackwardSwap and return (the early return of Algorithm 1); Disturb also at
   iteration ``max_alg / 2``.  Guided-local-search penalties after every iteration.

Choices where the papers leave a detail open, and why each is made (the current
figures of each are in ``benchmarks/README.md``):

- *Objective everywhere*: every move is scored under the instance's own ``F`` from the
  first position it changes (the prefix's arrival costs kept).  The new total cost of
  2-opt, or-opt, Insert and Replace candidates is known in O(1) first, so over-budget
  candidates cost nothing and, for ``F = 1``, the cost decides.
- *Acceptance*: lexicographic, a higher augmented objective (by more than a relative
  1e-10), or one no lower at a lower total cost.  The order is transitive, so no move
  procedure can cycle; for Swap and BackwardSwap it is the paper's rule, and for TSP it
  keeps the orienteering meaning (cut cost at equal score) without letting a reordering
  lose frontloaded reward.  Order moves take the first improvement, Insert and Replace
  the best candidate.
- *Squeeze*: the cost-only 2-opt/or-opt of Vansteenwegen's TSP step, followed by Insert
  into the freed budget and the frontloading order moves, kept only if the whole wins:
  under a frontloading ``F`` the shortest order may lose reward on its own.
- *Refill* (Replace generalised): a run of up to ``refill_length`` visited nodes, or the
  tail from a position on, is removed, kept out, and the path refilled by Insert;
  "insert-and-repair" puts in a node that does not fit and shortens only what follows
  it.  A heavy node behind several light ones is reached only by taking them out
  together.
- *Flip* (reverse and refill): a run of 2 to ``flip_length + 1`` visited nodes is
  reversed, what follows kept (cut to the budget) or dropped, and the path refilled.
  Frontloading makes local optima that take a run in the order that suits the rest of
  the path, where the optimum takes it the other way and goes on elsewhere; every path
  between the two is worse or over budget, so no single move crosses.  The compound
  moves run only when the cheap ones find nothing (variable neighbourhood descent).
- *Penalties*: the features are the visited nodes.  After each local search the node of
  largest utility ``detour / ((reward * F(arrival)) * (1 + p))``, the least efficient
  (GLS penalizes the costliest feature), gets ``p += 1``; Insert and Replace then see
  ``objective - penalty_weight * mean_reward * sum(p of visited nodes)``.  The weight is
  0.1, or 0.3 for a cold start on the classic OP, where many paths tie and a heavier
  push is needed to leave a local optimum.  Order moves do not change the visited set,
  so penalties leave them alone; the best solution is judged by the true objective.
- *Disturb*: removes a contiguous run of ``ceil(disturb_fraction * k)`` nodes, at most
  ``disturb_max``, at a seeded random position and keeps them out of the next local
  search (else the greedy Insert puts the same nodes straight back).  The cap is for
  long paths (dense frontier clusters, 300 nodes visited): the local search that
  rebuilds a removal of 90 nodes took most of such a run, for no better result.
- *Granular Replace on long paths*: from ``GRANULAR_LENGTH`` (100) visited nodes on,
  Replace puts a node only next to one of its 20 nearest (by the cheaper direction's
  cost): a scan of every position of every removal is O(k^2 n), and on a path of 300
  nodes it took most of each local search.  Shorter paths are searched in full.
- *Multi-start and restarts*: constructions with other exponents of the added cost in
  Insert's ratio (one local search each), Algorithm 1 from the best, then ``restarts``
  runs of it from the best perturbed, penalties cleared; their number grows with the
  instance (:meth:`GLSParams.resolve`).  A warm start runs Algorithm 1 once, as the
  paper does: a replan starts close to a good solution.
- *OP start* (``op_start``) and *the OP baseline inside* (``op_baseline``), for cold
  starts under a frontloading ``F``: the search on the true ``F`` alone can settle on a
  path that takes the wrong way first, where the classic-OP path (which only collects),
  re-ordered, does better.  One construction is the OP one; and after its own run
  FIG-GLS runs the OP baseline's default search (:func:`figop_opt.heuristics.op.solve`,
  same parameters and seed) and a local search under the true ``F`` from its path,
  keeping the better, so that FIG-GLS never scores below the OP baseline with the same
  integer seed.  The baselines run without it.
- *Sparse tail refills* (``refill_tails``, ``refill_reach``): each whole-tail removal
  rebuilds the path's end with a construction, so all of them make a refill pass
  O(n k^3).  About ``refill_tails`` tails evenly spaced in length, in the last half of
  the path only (a larger removal rebuilds most of the path and seldom wins), leave
  the time to restarts, which gain more.
- *Until the limit* (``until_limit``): after the default run the chains go on
  restarting from the best until the stopping criterion ends the search, so that a
  robot's replanning period is used whole; a longer limit never returns less than the
  default run.
- *Implant* (``implant_max``): a perturbation of those restarts.  A random unvisited
  node and up to 29 of its nearest unvisited ones go into the path, each at its
  cheapest place; then the visited nodes of least reward per unit of cost saved are
  dropped until the path is in budget, and kept out of the next local search.  Insert
  adds one node at a time by its own gain per cost, and Replace swaps one for one, so
  neither opens a cluster whose first node alone is a long detour.  A path that went
  to the wrong clusters stayed there for the whole limit: on OPLib's gen1 graphs of
  200-400 nodes, 10 s runs stopped 3-7 % below EA4OP on 5 of 13 without it.
- *Scattered removal* (``scatter_fraction``, off by default): a third perturbation of
  those restarts, removing visited nodes picked anywhere on the path (the random
  removal of large-neighbourhood search), for optima that differ from the incumbent in
  several places at once.  Off because on generated FIG-OP instances it does worse at
  equal iterations.
- *Chains*: the constructions and restarts are dealt round robin to ``chains``
  independent chains, each restarting from its own best with its own generator; the
  best is kept (the earlier chain on a tie).  They run on up to two threads (the
  kernels release the GIL), and the result does not depend on how many.
- *Refill bound* and *narrowed search* skip work that cannot win, and the search is the
  same with and without them (tested): with costs that obey the triangle inequality,
  a removal whose refill cannot beat the best is skipped; and a local search that
  starts where the last converged, with one node's penalty raised, first looks only
  where a move may now be (that node's removals).

The modules: :mod:`~figop_opt.heuristics._gls_params` (parameters and statistics),
:mod:`~figop_opt.heuristics._gls_state` (one chain's state and its moves),
:mod:`~figop_opt.heuristics._gls_search` (Algorithm 1 and a chain's restarts),
:mod:`~figop_opt.heuristics._gls_chains` (the chains side by side) and this one (the
kernels' readiness, the run and :func:`solve`).  The moves are compiled with numba
(:mod:`figop_opt.heuristics._kernels`); the outer loop is Python and checks the
stopping criteria once per iteration.  At the time limit a timer sets the kernels' halt
flag, and a local search returns at its next move with the best solution it has seen,
so the search uses the whole limit and ends within a move of it.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from figop_opt._random import as_generator
from figop_opt.evaluate import evaluate
from figop_opt.frontload import PAPER_FIG, Constant
from figop_opt.generate import random_euclidean
from figop_opt.heuristics import _kernels as kern
from figop_opt.heuristics import _ready
from figop_opt.heuristics._common import (
    Problem,
    WarmStart,
    check_args,
    halt_at,
    initial_sequence,
    problem_of,
    reach_end,
    to_path,
)
from figop_opt.heuristics._gls_chains import (
    children,
    counts_iterations,
    in_parallel,
    merge,
    task,
    until_limit,
)
from figop_opt.heuristics._gls_params import GLSParams, GLSStats
from figop_opt.heuristics._gls_search import (
    add_counts,
    chain,
)
from figop_opt.heuristics._gls_state import SearchState
from figop_opt.instance import Instance
from figop_opt.interrupts import stoppable
from figop_opt.progress import Progress
from figop_opt.result import Result, Termination, solver_version
from figop_opt.stop import AnyOf, MaxIterations, StoppingCriterion, criterion

__all__ = ["GLSParams", "GLSStats", "prepare", "ready", "run", "solve", "warm_up"]

# Documented and pickled as this module's: their home is the one users import.
GLSParams.__module__ = GLSStats.__module__ = __name__

logger = logging.getLogger(__name__)
logger.addHandler(logging.NullHandler())


_WARM_LOCK = threading.Lock()
_WARMED = threading.Event()
_WARMING = threading.local()


def ready() -> bool:
    """Whether FIG-GLS's kernels are loaded in this process (a search starts at once)."""
    return _WARMED.is_set()


def warm_up() -> float:
    """Make FIG-GLS's kernels ready, however long that takes: load them from numba's
    cache, or have them compiled into it first (:mod:`figop_opt.heuristics._ready`: one
    child process, 20-25 s on a fresh install) and then load them.

    Call this where waiting is fine (a planner's start-up, a benchmark's set-up) so that
    the first searches' times are the search's.  A solve does not need it: its time
    limit holds on a fresh install too (see :func:`prepare`).  Later calls return at
    once.

    Returns
    -------
    float
        The seconds this call spent; 0.0 once the kernels are ready.
    """
    return prepare(math.inf)[1]


def prepare(deadline: float) -> tuple[bool, float]:
    """Make the kernels ready by the :func:`time.perf_counter` instant ``deadline``, if
    that can be done: load them from numba's cache (under a second), or, on a fresh
    install, start the child that compiles them (once) and wait for it until
    ``deadline``.  Where no child can run, they are compiled here.

    Returns
    -------
    tuple
        Whether they are ready, and the seconds this call spent.
    """
    if _WARMED.is_set() or getattr(_WARMING, "active", False):
        return True, 0.0  # ready, or this is the warm-up's own search
    t0 = time.perf_counter()
    if not _ready.cached() and not _ready.failed():
        _ready.start_compiling()
        if not _ready.wait(deadline) and not _ready.failed():
            return False, time.perf_counter() - t0
    _load()
    return True, time.perf_counter() - t0


def _load() -> float:
    """Compile the kernels in this process, or load them from numba's cache.

    numba compiles a kernel on its first call and caches it on disk.  This searches a
    12-node instance for 50 iterations, from scratch and from its own path, which
    reaches every kernel with every argument type the search uses (tested).  It takes
    about 0.2-0.7 s with the cache and 20-25 s without it; later calls return at once.

    Returns
    -------
    float
        The seconds this call spent; 0.0 once the kernels are ready.
    """
    if _WARMED.is_set() or getattr(_WARMING, "active", False):
        return 0.0  # ready, or this is the warm-up's own search
    with _WARM_LOCK:
        if _WARMED.is_set():
            return 0.0
        t0 = time.perf_counter()
        inst = random_euclidean(12, seed=1, budget=150.0, frontload=PAPER_FIG)
        args: dict[str, Any] = {"stop": MaxIterations(50), "time_limit": None, "seed": 0}
        _WARMING.active = True
        try:
            first = run(inst, initial=None, params=None, solver="warm-up", **args)
            args["stop"] = MaxIterations(50)
            run(inst, initial=first.path, params=None, solver="warm-up", **args)
        finally:
            _WARMING.active = False
        _WARMED.set()
        spent = time.perf_counter() - t0
    logger.debug("FIG-GLS kernels ready in %.2f s", spent)
    return spent


def run(
    instance: Instance,
    *,
    stop: StoppingCriterion | None = None,
    time_limit: float | None = None,
    max_iterations: int | None = None,
    seed: int | np.random.Generator,
    initial: Sequence[int] | WarmStart | None,
    params: GLSParams | Mapping[str, Any] | None,
    solver: str,
    on_best: OnBest | None = None,
) -> Result:
    """FIG-GLS on ``instance`` as it is (its own ``F``), reported as ``solver``; the
    kernels are made ready first (:func:`prepare`), on the time limit's clock: when the
    limit ends before they are (a fresh install), the answer is
    :func:`_without_kernels`'s.  :func:`solve` and the baselines are this with their
    own names.

    ``on_best``, when given, is called as ``on_best(path, objective)`` with each path
    better than every one before it, while the search runs (after the local search that
    found it, from the thread of the chain that did, one call at a time), so that
    another solver can take it as its incumbent (the exact portfolio's branch-and-cut
    does).  The objective is the search's own score (the evaluator's up to rounding);
    the result's path is the last one passed, or one at least as good.  Keep it short:
    the chains wait for it.  (Not a ``solve`` argument: every solver's ``solve`` has
    the one signature.)"""
    t0 = time.perf_counter()
    check_args(instance, time_limit, max_iterations, initial)
    if on_best is not None and not callable(on_best):
        raise TypeError(f"on_best must be a callable of (path, objective), got {on_best!r}")
    stop_ = criterion(stop, time_limit, max_iterations, start=t0)
    ready_, compile_time = prepare(stop_.deadline())
    if not ready_:
        return _without_kernels(instance, t0, compile_time, initial, solver)
    deadline = stop_.deadline()
    # The triangle check is O(n^3) and serves only a pruning bound: a fifth of the time.
    problem = problem_of(
        instance, metric_seconds=_METRIC_SHARE * max(0.0, deadline - time.perf_counter())
    )
    with halt_at(problem.ip, deadline):
        return _run(
            instance, problem, stop_, t0, compile_time, seed, initial, params, solver,
            on_best=on_best,
        )  # fmt: skip


#: ``solve``'s ``on_best``: called with each better path and its objective.
OnBest = Callable[[tuple[int, ...], float], None]


class _Publisher:
    """Tells ``on_best`` of each better best solution of the chains, in order: called
    after every local search of every chain (their threads share it)."""

    def __init__(self, problem: Problem, on_best: OnBest) -> None:
        self.problem, self.on_best = problem, on_best
        self.best = -math.inf
        self.lock = threading.Lock()

    def __call__(self, state: SearchState) -> None:
        if state.best_objective <= self.best:  # the common case, without the lock
            return
        with self.lock:
            objective = state.best_objective
            if objective <= self.best:
                return
            self.best = objective
            path = tuple(to_path(self.problem, state.best_seq))
            self.on_best(path, self.problem.objective(objective))


def _without_kernels(
    instance: Instance,
    t0: float,
    compile_time: float,
    initial: Sequence[int] | WarmStart | None,
    solver: str,
) -> Result:
    """The answer of a search whose time ended before the kernels were ready: the better
    of the greedy baseline's path and the start (cut to the budget), built with numpy
    alone; never worse than the start, as a search's answer."""
    from figop_opt.heuristics import greedy  # late: greedy is FIG-GLS's fallback only

    problem = problem_of(instance, metric=False, near=False)
    start = to_path(problem, initial_sequence(instance, problem, initial))
    quick = greedy.solve(instance)
    stats = GLSStats(
        reason="kernels not ready: greedy path or the start", compile_time=compile_time
    )
    paths = [p for p in (quick.path, start) if p is not None and evaluate(instance, p).feasible]
    if not paths:
        return Result.build(
            instance, None, bound=None, status=Termination.INFEASIBLE,
            runtime=time.perf_counter() - t0, solver=solver, solver_version=solver_version(),
            stats=replace(stats, reason="fixed end out of reach"),
        )  # fmt: skip
    best = max(paths, key=lambda p: evaluate(instance, p).objective)
    logger.info("%s: the kernels are still compiling; answered with a greedy path", solver)
    return Result.build(
        instance, best, bound=None, status=Termination.TIME_LIMIT,
        runtime=time.perf_counter() - t0, solver=solver, solver_version=solver_version(),
        stats=stats,
    )  # fmt: skip


#: The share of the time left that the triangle inequality check may take.
_METRIC_SHARE = 0.2


def _construct(state: SearchState) -> None:
    """Insert's greedy construction, completed even when the halt flag went up before or
    during it (a limit spent loading the kernels, or shorter than the construction): the
    flag is lowered for the rest of the construction and raised again, so the search
    after it stops at once.  The timer sets the flag once, so nothing raises it again
    meanwhile but an interrupt, which then stops the construction where it is."""
    ip = state.p.ip
    state.insert()
    if ip[kern.I_HALT]:
        ip[kern.I_HALT] = 0
        state.insert()
        ip[kern.I_HALT] = 1


def _run(
    instance: Instance,
    problem: Problem,
    stop_: AnyOf,
    t0: float,
    compile_time: float,
    seed: int | np.random.Generator,
    initial: Sequence[int] | WarmStart | None,
    params: GLSParams | Mapping[str, Any] | None,
    solver: str,
    quiet: bool = False,
    on_best: OnBest | None = None,
) -> Result:
    """:func:`run` once the problem is built, under its halt flag's timer; ``quiet``: no
    progress lines (a search inside another); ``on_best``: told of each better path."""
    size = int(np.count_nonzero(~problem.used & (problem.R > 0)))
    constant = bool(problem.ip[kern.I_KIND] == kern.CONSTANT)
    prm = GLSParams.coerce(params).resolve(size, warm=initial is not None, constant=constant)
    rng = as_generator(seed)
    tails = prm.refill_tails
    problem.par[kern.P_REFILL_TAIL] = math.inf if tails is None else float(tails)
    assert prm.refill_reach is not None  # resolved above
    problem.par[kern.P_REFILL_REACH] = prm.refill_reach

    seq = initial_sequence(instance, problem, initial)
    if (
        problem.tail >= 0
        and problem.tail != problem.root
        and not seq
        and not evaluate(instance, to_path(problem, [])).feasible
    ):
        reach = reach_end(problem)
        if reach is None:
            return Result.build(
                instance, None, bound=None, status=Termination.INFEASIBLE,
                runtime=time.perf_counter() - t0, solver=solver, solver_version=solver_version(),
                stats=GLSStats(reason="fixed end out of reach", compile_time=compile_time),
            )  # fmt: skip
        seq = reach
    state = SearchState(problem, seq)
    if not (quiet or getattr(_WARMING, "active", False)):  # nor the warm-up's searches
        state.progress = Progress(logger, solver, start=t0)
    if on_best is not None:
        state.publish = _Publisher(problem, on_best)
    stats = _start(state, prm, seq, compile_time)
    if problem.reward_exp:  # the criteria see objectives in the instance's units
        stop_ = _InUnits(stop_, problem)
    status = _search(state, prm, stop_, rng, stats)
    if status is Termination.CONVERGED:
        status = _polish(instance, problem, state, stop_, seed, params, prm, rng, stats)
    path = to_path(problem, state.best_seq)
    logger.debug("%s: %s", solver, stats)
    return Result.build(
        instance, path, bound=None, status=status, runtime=time.perf_counter() - t0,
        solver=solver, solver_version=solver_version(), stats=GLSStats.from_dict(stats),
    )  # fmt: skip


def _start(
    state: SearchState, prm: GLSParams, seq: Sequence[int], compile_time: float
) -> dict[str, Any]:
    """Insert's construction from the start ``seq``, kept as the best; the run's
    statistics so far."""
    start_objective = state.best_objective
    _construct(state)
    state.remember()
    return {
        "params": prm.to_dict(),
        "initial_nodes": len(seq),
        "initial_objective": state.p.objective(start_objective),
        "construct_objective": state.p.objective(state.best_objective),
        "iterations": 0,
        "ls_passes": 0,
        "disturbances": 0,
        "penalties": 0,
        "runs": 0,
        "early_returns": 0,
        "compile_time": compile_time,
    }


def _penalty_unit(problem: Problem, prm: GLSParams) -> float:
    """The size of one guided-local-search penalty: the weight times the mean reward."""
    positive = problem.R[problem.R > 0]
    assert prm.penalty_weight is not None  # resolved
    return prm.penalty_weight * (float(positive.mean()) if positive.size else 0.0)


def _threads(stop_: AnyOf, prm: GLSParams) -> int:
    """The threads the chains run on.  With an iteration limit the chains share one
    counter: they run one after another, so that the result stays the same on any
    machine."""
    assert prm.threads is not None  # resolved
    return 1 if counts_iterations(stop_) else prm.threads


def _search(
    state: SearchState,
    prm: GLSParams,
    stop_: AnyOf,
    rng: np.random.Generator,
    stats: dict[str, Any],
) -> Termination:
    """The chains: each runs its share of the constructions (round robin), Algorithm 1
    once from its best, and its share of the restarts; ``state`` keeps the best of all."""
    assert prm.starts is not None and prm.restarts is not None  # resolved
    assert prm.max_alg is not None and prm.chains is not None
    threads = _threads(stop_, prm)
    chains = min(prm.chains, max(prm.restarts, len(prm.starts), 1))
    unit = _penalty_unit(state.p, prm)
    forks = [state] + [state.fork() for _ in range(chains - 1)]
    rngs = [rng, *children(rng, chains - 1)]
    tasks = []
    for c in range(chains):
        share, alphas = len(range(c, prm.restarts, chains)), prm.starts[c::chains]
        op_first = prm.op_start and c == chains - 1
        tasks.append(
            task(chain, forks[c], alphas, share, prm, stop_, rngs[c], unit, False, op_first)
        )
    status = merge(state, forks, in_parallel(tasks, threads), stats)
    state.p.par[kern.P_ALPHA] = 1.0
    stats["chains"] = chains
    stats["threads"] = threads
    return status


def _polish(
    instance: Instance,
    problem: Problem,
    state: SearchState,
    stop_: AnyOf,
    seed: int | np.random.Generator,
    params: GLSParams | Mapping[str, Any] | None,
    prm: GLSParams,
    rng: np.random.Generator,
    stats: dict[str, Any],
) -> Termination:
    """After the chains converged: one plain local search from the best (found under
    penalties), the OP baseline's run when it is on, and the restarts until the limit
    with ``until_limit``."""
    state.pen[:] = 0.0
    state.load(state.best_seq)
    stats["ls_passes"] += state.local_search(prm)
    status = Termination.CONVERGED
    if prm.op_baseline and problem.ip[kern.I_KIND] != kern.CONSTANT:
        status = _op_baseline(instance, problem, state, stop_, seed, params, prm, stats)
    if prm.until_limit and status is Termination.CONVERGED:
        unit = _penalty_unit(problem, prm)
        status = until_limit(state, prm, stop_, rng, unit, _threads(stop_, prm), stats)
    return status


def _op_baseline(
    instance: Instance,
    problem: Problem,
    state: SearchState,
    stop: AnyOf,
    seed: int | np.random.Generator,
    params: GLSParams | Mapping[str, Any] | None,
    prm: GLSParams,
    stats: dict[str, Any],
) -> Termination:
    """The OP baseline's default run (GLS with ``F = 1``: what
    :func:`figop_opt.heuristics.op.solve` does with these parameters and ``seed``), then
    a local search under the true ``F`` from its path; ``state`` keeps the better of that
    and its best (``prm``: this run's resolved parameters).  Runs under ``stop``;
    returns its status."""
    flat_instance = instance.replace(frontload=Constant())
    # The same costs: their triangle check and nearest nodes are the instance's.
    flat = replace(problem_of(flat_instance, metric=False, near=False), near=problem.near)
    flat.ip[kern.I_METRIC] = problem.ip[kern.I_METRIC]
    own = replace(GLSParams.coerce(params), until_limit=False)
    inner = _OnBest(stop, lambda: state.best_objective)
    with halt_at(flat.ip, stop.deadline()):
        res = _run(
            flat_instance, flat, inner, time.perf_counter(), 0.0, seed, None, own, "op", quiet=True
        )
    add_counts(stats, {k: int(res.stats[k]) for k in _COUNTS if res.stats.get(k) is not None})
    if res.path is None:
        return res.status
    state.pen[:] = 0.0
    state.load(np.array(initial_sequence(instance, problem, res.path), dtype=np.int64))
    state.keep_if_better()
    if res.status is not Termination.CONVERGED:
        return res.status
    if stop(float(state.best_objective)):
        return stop.reason() or Termination.CONVERGED
    stats["iterations"] += 1
    stats["ls_passes"] += state.local_search(prm)
    return Termination.CONVERGED


class _Asked(AnyOf):
    """``stop`` asked with another objective than the one the search passes (see the
    subclasses); its members are this one's, so that an iteration limit is seen."""

    def __init__(self, stop: AnyOf) -> None:
        super().__init__(*stop.criteria)
        self.outer = stop

    def reason(self) -> Termination | None:
        return self.outer.reason()

    def deadline(self) -> float:
        return self.outer.deadline()


class _InUnits(_Asked):
    """``stop`` asked with the search's objectives in the instance's units (the kernels
    score rewards below 1 raised by a power of two: :class:`Problem`'s ``reward_exp``)."""

    def __init__(self, stop: AnyOf, problem: Problem) -> None:
        super().__init__(stop)
        self.problem = problem

    def __call__(self, best: float) -> bool:
        return self.outer(self.problem.objective(best))


class _OnBest(_Asked):
    """``stop`` asked with ``best()`` whatever objective the search it stops passes:
    the OP baseline's run inside FIG-GLS scores under ``F = 1``, and a criterion on the
    objective (a target, say) must see FIG-GLS's best under the true ``F``."""

    def __init__(self, stop: AnyOf, best: Callable[[], float]) -> None:
        super().__init__(stop)
        self.best = best

    def __call__(self, best: float) -> bool:
        return self.outer(self.best())


#: The counts of a run's statistics that add up over runs.
_COUNTS = ("iterations", "ls_passes", "disturbances", "penalties", "runs", "early_returns")


@stoppable
def solve(
    instance: Instance,
    *,
    stop: StoppingCriterion | None = None,
    time_limit: float | None = None,
    max_iterations: int | None = None,
    seed: int | np.random.Generator = 0,
    initial: Sequence[int] | WarmStart | None = None,
    params: GLSParams | Mapping[str, Any] | None = None,
) -> Result:
    """Solve FIG-OP with FIG-GLS.

    Parameters
    ----------
    instance
        The instance; its ``frontload`` is the objective's ``F``.
    time_limit
        Seconds of wall time (checked once per outer iteration); None: no limit of its
        own, so the search runs under ``stop`` or ``max_iterations`` when either is
        given, and under :data:`~figop_opt.stop.DEFAULT_TIME_LIMIT` (60 s) when neither
        is (the default run usually ends by itself well before).  The first call in a
        process makes the kernels ready first (:func:`prepare`: loading numba's cache,
        under a second), within this limit and ``Result.runtime``; on a fresh install,
        where they are compiled in a child process first (20-25 s, once), a limit that
        ends before they are ready returns the better of the greedy baseline's path and
        ``initial``, with status ``time_limit``.  Call :func:`warm_up` beforehand to
        keep the loading out.  However short the limit, Insert's greedy construction is
        completed (a few milliseconds), so a result always has a path when one fits the
        budget.
    max_iterations
        Most outer iterations (local searches) over all runs; None: no limit.
    seed
        Seed or generator of the disturbances; same seed, same result.
    initial
        The previous solution: a path of node indices of this instance, or a
        :class:`~figop_opt.heuristics.WarmStart` of node keys.  Its nodes are kept in
        order, the tail cut to the budget; the result is never worse than it.
    params
        A :class:`GLSParams` or a mapping of its fields.

    Returns
    -------
    Result
        Status ``converged`` (the search ended by itself), ``time_limit`` or
        ``iteration_limit``, or ``infeasible`` when a fixed end is out of reach; no
        bound.  ``stats`` has the iteration, disturbance and penalty counts, and
        ``compile_time`` (the seconds :func:`warm_up` took, on the clock).

    Raises
    ------
    TypeError, ValueError, IndexError
        For bad arguments, naming them.
    """
    return run(
        instance,
        stop=stop,
        time_limit=time_limit,
        max_iterations=max_iterations,
        seed=seed,
        initial=initial,
        params=params,
        solver="gls",
    )
