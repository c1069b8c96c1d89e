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

Choices where the papers leave a detail open (each checked against the DP's optima in
the quality study of ``benchmarks/README.md``):

- *Objective everywhere*: every move is scored under the instance's own ``F`` from the
  first position it changes (arrival costs from there on recomputed, the prefix kept);
  the new total cost of 2-opt, or-opt, Insert and Replace candidates is known in O(1)
  first, so over-budget candidates cost nothing and, for ``F = 1``, the cost decides.
- *Acceptance*: lexicographic, a higher (augmented) objective (by more than a relative
  1e-10), or one no lower and a lower total cost: a transitive order, so no move
  procedure can cycle.  For Swap and BackwardSwap this is exactly the
  paper's rule; for TSP it keeps the orienteering meaning (cut cost at equal score)
  without letting a reordering lose frontloaded reward.  Order moves are first
  improvement, Insert and Replace take the best candidate.
- *Cost-only TSP as a compound move* ("squeeze"): Vansteenwegen's TSP step shortens the
  path at equal score; under a frontloading ``F`` the shortest order may lose reward, so
  the cost-only 2-opt/or-opt is followed by Insert into the freed budget and the
  frontloading order moves, and kept only if the whole beats the current solution.
- *Replace, generalised* ("refill"): besides the 1-for-1 exchange, a run of up to
  ``refill_length`` visited nodes, or the whole tail from a position on, is removed,
  forbidden, and the path refilled by Insert; and "insert-and-repair" puts in a node
  that does not fit and shortens only the part after it until it does.
- *Reverse and refill* ("flip", up to 30 nodes): a run of 2 to ``flip_length + 1``
  visited nodes is reversed, what follows it kept (cut to the budget) or dropped, and
  the path refilled by Insert.  Frontloading makes local optima that take a run in the
  order that suits the rest of the path, where the optimum takes it the other way
  round and goes on elsewhere; every path between the two is worse or over budget, so
  no single move crosses; this move is what brings the worst gaps of the quality study
  under 2 %.  The local search runs these compound
  moves only when the cheap moves find nothing (variable neighbourhood descent).
- *Guided local search penalties*: the features are the visited nodes.  After each local
  search the visited node of largest utility ``detour / ((reward * F(arrival)) *
  (1 + p))`` (the least efficient node, as GLS penalizes the costliest feature) gets
  ``p += 1``; Insert and Replace then see the augmented objective ``objective -
  penalty_weight * mean_reward * sum(p of visited nodes)``; ``penalty_weight`` is 0.1,
  or 0.3 for a cold start on the classic OP, where many paths tie on the objective and
  the heavier penalties moved OPLib's hardest instances off their local optima
  (``benchmarks/README.md``, "FIG-GLS on OPLib").  Order moves do not change
  the visited set, so penalties leave them alone.  The best solution is judged by the
  true objective, after every move.
- *Disturb*: removes a contiguous run of ``ceil(disturb_fraction * k)`` nodes starting at
  a seeded random position; they may not come back in the next local search (without
  this the greedy Insert put the same nodes straight back).  "Disturbed before" is reset
  whenever the best improves.
- *Multi-start and restarts* (extensions of the paper's single run, scaled by the
  instance's size in :meth:`GLSParams.resolve`): constructions with other exponents of
  the added cost in Insert's ratio, one local search each, then Algorithm 1 from the
  best, then ``restarts`` further runs of it from the best solution disturbed (every
  other one by reversing a random run instead), penalties cleared.  A warm start runs
  Algorithm 1 once, as the paper does (a replan starts close to a good solution).
- *OP start* (``op_start``, cold starts): one construction is the classic-OP one,
  Insert and a local search with ``F = 1``, then a local search under the true ``F``.
  With frontloading, the search on the true ``F`` alone can settle on a path that takes
  the wrong way first, where the OP path (which only collects) re-ordered does better:
  without this start the OP baseline beat FIG-GLS on 6 of 40 generated instances with
  n = 20-200, by up to 5 % (``benchmarks/README.md``, "FIG-GLS anytime").
- *The OP baseline inside* (``op_baseline``, cold starts under a frontloading ``F``):
  after its own default run FIG-GLS runs the OP baseline's default run (the search
  of :func:`figop_opt.heuristics.op.solve`, with the same parameters and seed) and a
  local search under the true ``F`` from its path, and keeps the better.  The OP start
  alone left the OP baseline above FIG-GLS on 8 of 80 generated instances (by up to
  3.2 %), by the luck of the seed; with this FIG-GLS never scores below the OP
  baseline run with the same integer seed, on its own objective.  The OP baseline's
  run takes half of FIG-GLS's time or more (up to all of it at n = 20); with it,
  half the restarts up to 200 nodes gave about the same quality as before
  (``benchmarks/README.md``, "FIG-GLS anytime" and the quality study).  The baselines
  run without it.
- *Sparse tail refills* (``refill_tails``, above 30 nodes): the refill's whole-tail
  removals rebuild the path's end greedily, each costing a construction; with all of
  them a refill pass is O(n k^3) for k visited nodes, most of FIG-GLS's time from
  n = 100 on (23-36 s at n = 400, budget 250).  About ``refill_tails`` tails, evenly
  spaced in length, cut that by k / ``refill_tails``; the time saved pays for more
  restarts, which gained more than the tails left out cost.  Those tails reach the last
  half of the path only (``refill_reach``): a removal of more than half the path
  rebuilds most of it with one construction, costs more than any other and seldom
  wins, and the tails left are spaced twice as closely.  At n = 200 the default run
  took a quarter to a third less time, and the gap at 0.2 s with ``until_limit`` went
  from 1.09 % to 0.67 % (``benchmarks/README.md``, "FIG-GLS anytime").
- *Above 200 nodes* the default run has two Insert exponents (0.5 and 2) and 4
  restarts, where it had one and 2 before the kernels skipped the nodes that cannot
  fit: on 46 generated instances with n = 250-600 that was better on 24 and worse on
  5, at 30-50 % more time (``benchmarks/README.md``, "FIG-GLS speed").
- *Until the limit* (``until_limit``): after the default run, the chains go on
  restarting from the best until the stopping criterion ends the search, so that a
  time budget (a robot's replanning period) is used whole.  The default run comes
  first and unchanged, so a longer limit never returns less than the default run.
- *Scattered removal* (``scatter_fraction``, off by default): a third perturbation for
  the restarts until the limit, taking turns with Disturb and the reversed run: a share
  of the visited nodes picked at random anywhere on the path is removed and kept out of
  the next local search (the random removal of large-neighbourhood search).  The other
  two change the path in one place; on OPLib's eil101-gen3 the optimum drops three nodes
  of FIG-GLS's path, at its start and at its end, and takes two others, and only
  restarts with the scattered removal found it.  It stays off because on generated
  FIG-OP instances (n = 50-200) it did worse at equal iterations (the figures of both
  are in ``benchmarks/README.md``, "FIG-GLS on OPLib against EA4OP").
- *Chains*: the constructions and the restarts are dealt round robin to ``chains``
  (2) independent chains, each restarting from its own best with its own seeded
  generator; the best of the chains is kept (the earlier chain on a tie).  The chains
  run on up to two threads (the kernels release the GIL), and the result does not
  depend on how many: one thread runs them one after another.
- *Refill bound*: with costs that obey the triangle inequality, a removal whose refill
  cannot beat the best (its remaining objective plus, for every node that alone still
  fits, its reward at the earliest arrival it could have) is skipped; the search is the
  same with and without it (tested).
- *Narrowed search*: most of Algorithm 1's local searches start where the last one
  converged, with one visited node's penalty raised.  Such a search first looks only
  where a move may now be: the removals of that node by Replace and the refill (whose
  memo of each run's last refill says whether it can now win).  The other moves found
  nothing there and still find nothing, as their scores do not depend on that
  penalty, or shift with it as the path's own.  The search is the same (tested
  against the full one); at n = 200 the default run takes about a third less time.

The moves are compiled with numba (:mod:`figop_opt.heuristics._kernels`); the outer loop
is Python and checks the stopping criteria once per iteration.  At the time limit a
timer sets the kernels' halt flag, and a local search then returns at its next move
with the best solution it has seen, so the search uses the whole limit and ends within
a move of it (a few milliseconds at n = 200).
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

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
from figop_opt.instance import Instance
from figop_opt.interrupts import stoppable
from figop_opt.params import Params
from figop_opt.progress import Progress
from figop_opt.result import Result, Termination, solver_version
from figop_opt.stats import Stats
from figop_opt.stop import AnyOf, MaxIterations, StoppingCriterion, criterion
from figop_opt.threads import threads as thread_count

__all__ = ["GLSParams", "GLSStats", "prepare", "ready", "solve", "warm_up"]

logger = logging.getLogger(__name__)
logger.addHandler(logging.NullHandler())


@dataclass(frozen=True, eq=False)
class GLSStats(Stats):
    """What FIG-GLS (and the OP and EXP baselines) report in ``Result.stats``.

    Attributes
    ----------
    params
        The parameters the run used, with every automatic field resolved.
    initial_nodes, initial_objective
        Nodes of the warm start after it was cut to the budget, and its objective.
    construct_objective
        Objective after the first Insert.
    iterations, ls_passes
        Outer iterations (local searches) and local-search passes, over all chains.
    disturbances, penalties, early_returns
        Disturb calls, guided-local-search penalty updates, and early returns of
        Algorithm 1 (the second return to the best solution).
    runs
        Runs of Algorithm 1, restarts included.
    chains, threads
        Independent chains, and the threads they ran on.
    compile_time
        Seconds :func:`warm_up` took (on the clock).
    reason
        Why there is no path (a fixed end out of reach).
    own_frontload, own_objective
        The baselines only: the ``F`` they optimised, and the path's objective under it.
    """

    params: dict[str, Any] | None = None
    initial_nodes: int | None = None
    initial_objective: float | None = None
    construct_objective: float | None = None
    iterations: int | None = None
    ls_passes: int | None = None
    disturbances: int | None = None
    penalties: int | None = None
    runs: int | None = None
    early_returns: int | None = None
    chains: int | None = None
    threads: int | None = None
    compile_time: float | None = None
    reason: str | None = None
    own_frontload: dict[str, Any] | None = None
    own_objective: float | None = None


#: Sizes (insertable nodes) up to which the automatic effort is "small", "medium" and
#: "large".
SMALL, MEDIUM, LARGE = 30, 100, 200


@dataclass(frozen=True)
class GLSParams(Params):
    """Parameters of FIG-GLS.

    Fields left at None are chosen by :meth:`resolve` from the instance's size (the
    number of nodes that can be inserted) and whether the run is warm-started, so that
    the default run meets the speed and quality targets of ``benchmarks/README.md``
    ("FIG-GLS speed", "FIG-GLS and the baselines against the proven optimum").

    Attributes
    ----------
    max_alg
        MaxAlg: iterations of the outer loop of Algorithm 1 (one local search each).
        Auto: 20, or 8 when warm-started (a replan starts close to a good solution).
    max_ls
        MaxLs: passes of the local-search loop per iteration while the solution changes.
    disturb_fraction
        Share of the visited nodes that Disturb removes (a contiguous run), in (0, 1].
    penalty_weight
        Guided-local-search penalty per unit of ``p``, as a share of the mean positive
        reward; 0 turns the penalties off.  Auto: 0.3 for a cold start under a constant
        ``F`` (the classic OP, and so the OP baseline's run), else 0.1.
    or_opt_length
        Longest segment that or-opt moves.  Auto: any length up to 30 nodes, else 3.
    refill_length
        Longest run Replace-by-refill removes (besides whole tails); 0 turns it off.
        Auto: 2 up to 100 nodes, 1 above.
    repair_candidates
        Nodes tried by insert-and-repair per local search; 0 turns it off.  Auto: 5, or
        0 above 100 nodes.
    flip_length
        Reverse-and-refill reverses runs of 2 to ``flip_length + 1`` visited nodes; 0
        turns it off.  Auto: 6 up to 30 nodes, 0 above (on larger instances it costs
        more time than it gains).
    squeeze
        Whether the compound TSP-then-Insert move runs.
    reorder
        Whether every other restart reverses a random run instead of removing one.
    scatter_fraction
        Share of the visited nodes that the scattered removal of the ``until_limit``
        restarts takes, picked at random along the path; 0 (the default) turns it off.
        When on, those restarts take turns at it, Disturb and the reversed run.
    refill_tails
        About how many whole-tail removals Replace-by-refill tries per pass, their
        lengths evenly spaced up to ``refill_reach``; one at least the path's length
        tries every tail within that reach.  Auto: every tail up to 30 nodes and when
        warm-started, else 6.
    refill_reach
        The share of the path, in (0, 1], that those whole-tail removals reach: the
        longest removes ``ceil(refill_reach * k)`` of the ``k`` visited nodes.  Auto: 0.5
        where ``refill_tails`` is chosen automatically and is not every tail (above 30
        nodes, cold start), else 1.  A removal of more than half the path rebuilds most
        of it with one construction: it costs more than any other and seldom wins.
    starts
        Exponents of the added cost in Insert's ratio for the extra constructions of the
        multi-start phase (one local search each).  Auto: (0.5, 2, 0, 1.5) up to 200
        nodes, (0.5, 2) above, and none when warm-started.
    restarts
        Further runs of Algorithm 1 from the disturbed best solution.  Auto: 4 up to 30
        nodes and 8 up to 200, half as many when ``op_baseline`` is on (the OP
        baseline's run takes their time, for about the same quality), 4 above, and 0
        when warm-started (the paper's single run).
    op_start
        Whether one construction is the classic-OP one (Insert and a local search with
        ``F = 1``, then a local search under the true ``F``).  Auto: on for a cold
        start, off when warm-started.
    op_baseline
        Whether the default run ends with the OP baseline's run (what
        :func:`figop_opt.heuristics.op.solve` does from scratch with these parameters and
        seed) and a local search under the true ``F`` from its path, which is kept when
        it scores more: FIG-GLS then never returns less than the OP baseline with the
        same integer seed on its own objective.  It costs the OP baseline's time, which
        fewer restarts make up.  Auto: on for a cold start under a frontloading ``F``;
        always off under a constant one (the search is the OP baseline's already) and
        off by default when warm-started.
    until_limit
        After the default run, go on restarting from the best until the stopping
        criterion (``time_limit``, ``max_iterations`` or ``stop``) ends the search.
        Without one of them the search runs to the default time limit
        (:data:`figop_opt.stop.DEFAULT_TIME_LIMIT`).
    patience
        Stop a chain's restarts after this many in a row that do not improve its best
        (None: run them all).
    chains
        Independent chains the multi-start constructions and the restarts are dealt to
        (round robin); each chain restarts from its own best and the best of all is
        kept.  Part of the algorithm: the result depends on it, not on ``threads``.
    threads
        Threads the chains run on (the kernels release the GIL).  Auto: up to 2, as
        many as :func:`figop_opt.threads.threads` allows (a sweep's thread budget,
        ``FIGOP_THREADS`` or the process's cores).  With ``max_iterations`` the chains run one after
        another, so that an iteration limit gives the same result everywhere.
    move_cap
        Most moves one move procedure makes per call (a guard against long chains of
        tiny improvements).
    skip_repeats
        Skip the compound moves when a local search starts from the very solution they
        last found nothing from (off by default: a little faster, but it changes the
        search's path and worsens the quality study's worst case).
    """

    max_alg: int | None = None
    max_ls: int = 10
    disturb_fraction: float = 0.3
    penalty_weight: float | None = None
    or_opt_length: int | None = None
    refill_length: int | None = None
    refill_tails: int | None = None
    refill_reach: float | None = None
    repair_candidates: int | None = None
    flip_length: int | None = None
    squeeze: bool = True
    reorder: bool = True
    scatter_fraction: float = 0.0
    starts: tuple[float, ...] | None = None
    restarts: int | None = None
    patience: int | None = None
    chains: int = 2
    threads: int | None = None
    move_cap: int = 10_000
    skip_repeats: bool = False
    until_limit: bool = False
    op_start: bool | None = None
    op_baseline: bool | None = None

    TOML_TABLE: ClassVar[str] = "gls"

    def __post_init__(self) -> None:
        for name in ("max_ls", "move_cap", "chains"):
            self._int(name, 1)
        for name in ("max_alg", "or_opt_length", "patience", "threads", "refill_tails"):
            self._int(name, 1, optional=True)
        for name in ("restarts", "refill_length", "repair_candidates", "flip_length"):
            self._int(name, 0, optional=True)
        self._number("disturb_fraction", 0.0, 1.0, open_low=True)
        self._number("scatter_fraction", 0.0, 1.0)
        self._number("refill_reach", 0.0, 1.0, open_low=True, optional=True)
        if self.penalty_weight is not None:
            self._number("penalty_weight", 0.0)
        for name in ("squeeze", "reorder", "skip_repeats", "until_limit"):
            self._bool(name)
        for name in ("op_start", "op_baseline"):
            if getattr(self, name) is not None:
                self._bool(name)
        given: object = self.starts
        if given is not None:
            if isinstance(given, (str, bytes)) or not isinstance(given, (Sequence, np.ndarray)):
                self._fail("starts", "a sequence of numbers", TypeError)
            starts = []
            for i, a in enumerate(given):
                if isinstance(a, bool) or not isinstance(a, (int, float, np.number)):
                    raise TypeError(f"GLSParams.starts[{i}] must be a number, got {a!r}")
                if not (math.isfinite(a) and a >= 0):
                    raise ValueError(f"GLSParams.starts[{i}] must be >= 0 and finite, got {a!r}")
                starts.append(float(a))
            object.__setattr__(self, "starts", tuple(starts))

    def resolve(self, size: int, warm: bool, constant: bool = False) -> GLSParams:
        """These parameters with every None field chosen for ``size`` insertable nodes
        (and a warm start when ``warm``, a constant ``F`` when ``constant``)."""
        small, medium, large = size <= SMALL, size <= MEDIUM, size <= LARGE
        op_inside = not constant and (not warm if self.op_baseline is None else self.op_baseline)
        full = 8 if large and not small else 4  # restarts without the OP baseline's run
        auto: dict[str, Any] = {
            "max_alg": 8 if warm else 20,
            "or_opt_length": max(3, size) if small else 3,
            "refill_length": 2 if medium else 1,
            "refill_tails": None if small or warm else 6,
            "refill_reach": 1.0 if small or warm or self.refill_tails is not None else 0.5,
            "repair_candidates": 5 if medium else 0,
            "starts": () if warm else ((0.5, 2.0, 0.0, 1.5) if large else (0.5, 2.0)),
            "flip_length": 6 if small else 0,
            "restarts": 0 if warm else (full // 2 if op_inside and large else full),
            "threads": min(2, thread_count()),
            "op_start": not warm,
            "penalty_weight": 0.3 if constant and not warm else 0.1,
        }
        chosen = {k: v for k, v in auto.items() if getattr(self, k) is None}
        # Off under a constant F even when asked for: the search is the OP baseline's.
        return replace(self, op_baseline=op_inside, **chosen)


class _State:
    """The current solution and the scratch buffers of the kernels."""

    def __init__(self, problem: Problem, seq: Sequence[int]) -> None:
        n = problem.n
        self.p = problem
        self.seq = np.zeros(n + 1, dtype=np.int64)
        self.cand = np.zeros(n + 1, dtype=np.int64)
        self.rem = np.zeros(n + 1, dtype=np.int64)
        self.work = np.zeros(n + 1, dtype=np.int64)
        self.arr = np.zeros(n + 1, dtype=np.float64)
        self.objp = np.zeros(n + 1, dtype=np.float64)
        self.used = problem.used.copy()
        self.pen = np.zeros(n, dtype=np.float64)
        self.k = len(seq)
        self.seq[: self.k] = seq
        self.used[self.seq[: self.k]] = True
        self.best = np.zeros(n + 1, dtype=np.int64)
        self.tabu = np.zeros(0, dtype=np.int64)
        self.progress: Progress | None = None
        self.last = np.zeros(0, dtype=np.int64)
        # What the last local search ended at, when it converged: the penalties, used
        # marks and parameters it ran under (see _focus).
        self.last_pen = np.zeros(n, dtype=np.float64)
        self.last_used = self.used.copy()
        self.last_par = problem.par.copy()
        self.converged = False
        self.focus = np.zeros(n, dtype=np.bool_)
        self.delta = np.zeros(n, dtype=np.float64)
        self.memo = np.zeros((n + 1, 1), dtype=np.float64)  # the refill's, see _kernels
        self.info = np.zeros(3, dtype=np.float64)
        self.remember()

    @property
    def best_objective(self) -> float:
        """The true objective of the best solution seen (``info``, see
        :data:`~figop_opt.heuristics._kernels.INFO`)."""
        return float(self.info[kern.B_OBJECTIVE])

    @property
    def best_length(self) -> int:
        return int(self.info[kern.B_LENGTH])

    @property
    def best_cost(self) -> float:
        return float(self.info[kern.B_COST])

    def evaluate(self) -> tuple[float, float, bool]:
        p = self.p
        obj, cost, ok = kern.prefix(self.seq, self.k, p.C, p.R, p.par, p.ip, self.arr, self.objp)
        return float(obj), float(cost), bool(ok)

    def remember(self) -> None:
        """Make the current solution the best one."""
        obj, cost, _ = self.evaluate()
        self.best[: self.k] = self.seq[: self.k]
        self.info[:] = (obj, self.k, cost)

    @property
    def best_seq(self) -> NDArray[np.int64]:
        return self.best[: self.best_length].copy()

    def is_best(self) -> bool:
        kb = self.best_length
        return kb == self.k and bool(np.array_equal(self.seq[: self.k], self.best[:kb]))

    def load(self, seq: NDArray[np.int64]) -> None:
        self.used[self.seq[: self.k]] = False
        self.k = len(seq)
        self.seq[: self.k] = seq
        self.used[seq] = True

    def insert(self) -> None:
        p = self.p
        self.k = int(
            kern.insert(
                self.seq, self.k, self.used, self.cand, self.arr, self.objp,
                p.C, p.R, self.pen, p.par, p.ip,
            )
        )  # fmt: skip

    def local_search(self, params: GLSParams) -> int:
        passes = self._local_search(params)
        if self.progress is not None:
            self.progress.update(self.best_objective)
        return passes

    def _local_search(self, params: GLSParams) -> int:
        p = self.p
        # The nodes Disturb just removed may not come back in this local search.
        saved = self.pen[self.tabu].copy()
        self.pen[self.tabu] = np.inf
        # The compound moves found nothing from this very solution last time: under
        # penalties that moved by one unit since, skip them until something changes.
        same = (
            params.skip_repeats
            and self.k == len(self.last)
            and bool(np.array_equal(self.seq[: self.k], self.last))
        )
        runs = (params.refill_length or 0) + 1
        if self.memo.shape[1] != runs:
            self.memo = np.zeros((self.p.n + 1, runs), dtype=np.float64)
            self.converged = False  # no memo of the refill for these parameters
        narrow = self._focus()
        k, passes, converged = kern.local_search(
            self.seq, self.k, self.used, self.cand, self.rem, self.work, self.arr, self.objp,
            p.C, p.R, self.pen, p.par, p.ip,
            params.max_ls, params.or_opt_length, params.refill_length, params.squeeze,
            params.repair_candidates, params.move_cap, self.best, self.info, not same,
            params.flip_length, narrow, self.focus, self.delta, self.memo,
        )  # fmt: skip
        self.k = int(k)
        self.last = self.seq[: self.k].copy()
        self.converged = bool(converged)
        if self.converged:
            np.copyto(self.last_pen, self.pen)
            np.copyto(self.last_used, self.used)
            np.copyto(self.last_par, p.par)
        self.pen[self.tabu] = saved
        self.tabu = self.tabu[:0]
        return int(passes)

    def _focus(self) -> bool:
        """Whether the local search about to start may begin narrowed (the current
        solution is the one the last search converged at, and only the penalties of
        visited nodes differ from what they were then); marks those nodes in
        ``focus`` and their changes in ``delta``.  The penalties are those the search
        runs under, tabu included."""
        return self.converged and bool(
            kern.narrowable(
                self.seq, self.k, self.last, self.used, self.last_used, self.pen,
                self.last_pen, self.p.par, self.last_par, self.focus, self.delta,
            )
        )  # fmt: skip

    def swaps(self, params: GLSParams) -> None:
        p = self.p
        for backward in (False, True):
            kern.swap(
                self.seq, self.k, self.cand, self.arr, self.objp,
                p.C, p.R, p.par, p.ip, backward, params.move_cap,
            )  # fmt: skip
        self.keep_if_better()

    def keep_if_better(self) -> None:
        """Make the current solution the best one if it is feasible and better."""
        obj, cost, ok = self.evaluate()
        if ok and kern.better(obj, cost, self.best_objective, self.best_cost):
            self.remember()

    def disturb(self, fraction: float, rng: np.random.Generator) -> None:
        """Remove a random contiguous run of ``ceil(fraction * k)`` nodes; they may not
        come back in the next local search."""
        if self.k == 0:
            return
        size = self._share(fraction)
        start = int(rng.integers(0, self.k - size + 1))
        out = np.zeros(self.k, dtype=np.bool_)
        out[start : start + size] = True
        self._remove(out)

    def scatter(self, fraction: float, rng: np.random.Generator) -> None:
        """Remove ``ceil(fraction * k)`` visited nodes picked at random along the path;
        they may not come back in the next local search."""
        if self.k == 0:
            return
        out = np.zeros(self.k, dtype=np.bool_)
        out[rng.choice(self.k, size=self._share(fraction), replace=False)] = True
        self._remove(out)

    def _share(self, fraction: float) -> int:
        """``ceil(fraction * k)`` visited nodes, at least one and at most all."""
        return min(self.k, max(1, math.ceil(fraction * self.k)))

    def _remove(self, out: NDArray[np.bool_]) -> None:
        """Remove the visited nodes at the positions ``out`` marks, keeping the others
        in order; the removed ones are freed and kept out of the next local search."""
        removed = self.seq[: self.k][out]
        kept = self.seq[: self.k][~out]
        self.k = len(kept)
        self.seq[: self.k] = kept
        self.used[removed] = False
        self.tabu = removed

    def reorder(self, rng: np.random.Generator) -> None:
        """Reverse a random run of the path, then cut the tail until it is in budget."""
        if self.k < 3:
            return
        i, j = sorted(int(x) for x in rng.choice(self.k, size=2, replace=False))
        self.seq[i : j + 1] = self.seq[i : j + 1][::-1].copy()
        while self.k and not self.evaluate()[2]:
            self.k -= 1
            self.used[self.seq[self.k]] = False

    def fork(self) -> _State:
        """A new state at this one's best, with its own problem parameters (the
        multi-start changes Insert's exponent) and buffers, for another chain."""
        other = _State(replace(self.p, par=self.p.par.copy()), self.best_seq.tolist())
        other.progress = self.progress
        return other

    def adopt_best(self, other: _State) -> None:
        """Take ``other``'s best solution as this one's best."""
        kb = other.best_length
        self.best[:kb] = other.best[:kb]
        self.info[:] = other.info

    def penalize(self, counts: NDArray[np.float64], unit: float) -> None:
        """Add a GLS penalty to the visited node of largest utility."""
        if self.k == 0 or unit <= 0:
            return
        p = self.p
        self.evaluate()
        node = int(kern.penalty_node(self.seq, self.k, p.C, p.root, p.tail, self.objp, counts))
        counts[node] += 1.0
        self.pen[node] = unit * counts[node]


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
) -> Result:
    """FIG-GLS on ``instance`` as it is (its own ``F``), reported as ``solver``; the
    kernels are made ready first (:func:`prepare`), on the time limit's clock: when the
    limit ends before they are (a fresh install), the answer is
    :func:`_without_kernels`'s."""
    t0 = time.perf_counter()
    check_args(instance, time_limit, max_iterations, initial)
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
        return _run(instance, problem, stop_, t0, compile_time, seed, initial, params, solver)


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

    problem = problem_of(instance, metric=False)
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


def _construct(state: _State) -> None:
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
) -> Result:
    """:func:`run` once the problem is built, under its halt flag's timer; ``quiet``: no
    progress lines (a search inside another)."""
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
    state = _State(problem, seq)
    if not (quiet or getattr(_WARMING, "active", False)):  # nor the warm-up's searches
        state.progress = Progress(logger, solver, start=t0)
    start_objective = state.best_objective
    _construct(state)
    state.remember()
    stats: dict[str, Any] = {
        "params": prm.to_dict(),
        "initial_nodes": len(seq),
        "initial_objective": float(start_objective),
        "construct_objective": float(state.best_objective),
        "iterations": 0,
        "ls_passes": 0,
        "disturbances": 0,
        "penalties": 0,
        "runs": 0,
        "early_returns": 0,
        "compile_time": compile_time,
    }
    positive = problem.R[problem.R > 0]
    assert prm.penalty_weight is not None  # resolved above
    unit = prm.penalty_weight * (float(positive.mean()) if positive.size else 0.0)

    assert prm.starts is not None and prm.restarts is not None  # resolved above
    assert prm.max_alg is not None and prm.chains is not None and prm.threads is not None
    # With an iteration limit the chains share one counter: run them one after another,
    # so that the result stays the same on any machine.
    threads = 1 if _counts_iterations(stop_) else prm.threads
    chains = min(prm.chains, max(prm.restarts, len(prm.starts), 1))

    # The chains: each runs its share of the constructions (round robin), Algorithm 1
    # once from its best, and its share of the restarts; the best of all is kept.
    forks = [state] + [state.fork() for _ in range(chains - 1)]
    rngs = [rng, *_children(rng, chains - 1)]
    tasks = []
    for c in range(chains):
        share, alphas = len(range(c, prm.restarts, chains)), prm.starts[c::chains]
        op_first = prm.op_start and c == chains - 1
        tasks.append(
            _task(_chain, forks[c], alphas, share, prm, stop_, rngs[c], unit, False, op_first)
        )
    done = _in_parallel(tasks, threads)
    status = _merge(state, forks, done, stats)
    problem.par[kern.P_ALPHA] = 1.0
    stats["chains"] = chains
    stats["threads"] = threads
    if status is Termination.CONVERGED:
        # The best was found under penalties; one plain local search from it.
        state.pen[:] = 0.0
        state.load(state.best_seq)
        stats["ls_passes"] += state.local_search(prm)
        if prm.op_baseline and not constant:
            status = _op_baseline(instance, problem, state, stop_, seed, params, prm, stats)
        if prm.until_limit and status is Termination.CONVERGED:
            status = _until_limit(state, prm, stop_, rng, unit, threads, stats)

    path = to_path(problem, state.best_seq)
    logger.debug("%s: %s", solver, stats)
    return Result.build(
        instance,
        path,
        bound=None,
        status=status,
        runtime=time.perf_counter() - t0,
        solver=solver,
        solver_version=solver_version(),
        stats=GLSStats.from_dict(stats),
    )


def _op_baseline(
    instance: Instance,
    problem: Problem,
    state: _State,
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
    flat = problem_of(flat_instance, metric=False)
    flat.ip[kern.I_METRIC] = problem.ip[kern.I_METRIC]  # the same costs
    own = replace(GLSParams.coerce(params), until_limit=False)
    inner = _OnBest(stop, lambda: state.best_objective)
    with halt_at(flat.ip, stop.deadline()):
        res = _run(
            flat_instance, flat, inner, time.perf_counter(), 0.0, seed, None, own, "op", quiet=True
        )
    _add(stats, {k: int(res.stats[k]) for k in _COUNTS if res.stats.get(k) is not None})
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


class _OnBest(AnyOf):
    """``stop`` asked with ``best()`` whatever objective the search it stops passes:
    the OP baseline's run inside FIG-GLS scores under ``F = 1``, and a criterion on the
    objective (a target, say) must see FIG-GLS's best under the true ``F``."""

    def __init__(self, stop: AnyOf, best: Callable[[], float]) -> None:
        super().__init__(*stop.criteria)  # so that an iteration limit is seen
        self.outer, self.best = stop, best

    def __call__(self, best: float) -> bool:
        return self.outer(self.best())

    def reason(self) -> Termination | None:
        return self.outer.reason()

    def deadline(self) -> float:
        return self.outer.deadline()


#: The counts of a run's statistics that add up over runs.
_COUNTS = ("iterations", "ls_passes", "disturbances", "penalties", "runs", "early_returns")


def _until_limit(
    state: _State,
    prm: GLSParams,
    stop: AnyOf,
    rng: np.random.Generator,
    unit: float,
    threads: int,
    stats: dict[str, Any],
) -> Termination:
    """The search after the default run has converged: every chain restarts from the
    best (disturbed, or a run reversed) until the stopping criterion ends it; ``state``
    keeps the best of all.  Returns the criterion's status."""
    assert prm.chains is not None
    forks = [state.fork() for _ in range(prm.chains)]
    rngs = _children(rng, prm.chains)
    endless = replace(prm, patience=None)
    tasks = [
        _task(_chain, fork, (), _ENDLESS, endless, stop, r, unit, True)
        for fork, r in zip(forks, rngs, strict=True)
    ]
    return _merge(state, forks, _in_parallel(tasks, threads), stats)


#: Restarts of a chain that runs until its stopping criterion ends it.
_ENDLESS = 2**62


def _counts_iterations(stop: StoppingCriterion) -> bool:
    """Whether ``stop`` (or a member of it) limits iterations."""
    if isinstance(stop, AnyOf):
        return any(_counts_iterations(c) for c in stop.criteria)
    return stop.termination is Termination.ITERATION_LIMIT


_Stats = dict[str, int]
_Task = Callable[[], tuple[Termination, _Stats]]


def _task(fn: Callable[..., tuple[Termination, _Stats]], *args: Any) -> _Task:
    """``fn(*args)`` as a callable of no arguments."""
    return lambda: fn(*args)


def _add(total: dict[str, Any], part: _Stats) -> None:
    for key, value in part.items():
        total[key] = total.get(key, 0) + value


_POOL: tuple[ThreadPoolExecutor, int] | None = None  # the pool and its size
_POOL_LOCK = threading.Lock()


def _in_parallel(tasks: list[_Task], threads: int) -> list[tuple[Termination, _Stats]]:
    """Run ``tasks`` (the first in this thread), on up to ``threads`` threads; the
    kernels release the GIL, so the chains of a search run side by side."""
    global _POOL
    if threads <= 1 or len(tasks) <= 1:
        return [task() for task in tasks]
    with _POOL_LOCK:
        if _POOL is None or _POOL[1] < threads - 1:
            pool = ThreadPoolExecutor(max_workers=threads - 1, thread_name_prefix="figop-gls")
            _POOL = (pool, threads - 1)
        pool = _POOL[0]
    rest = tasks[1:]
    futures = [pool.submit(task) for task in rest[: threads - 1]]
    first = [tasks[0]()] + [task() for task in rest[threads - 1 :]]
    return first[:1] + [f.result() for f in futures] + first[1:]


def _merge(
    state: _State,
    forks: list[_State],
    done: list[tuple[Termination, _Stats]],
    stats: dict[str, Any],
) -> Termination:
    """Make ``state``'s best the best of the chains' (the earlier chain on a tie) and
    add up their counts; the first status that is not CONVERGED, else CONVERGED."""
    status = Termination.CONVERGED
    for fork, (st, part) in zip(forks, done, strict=True):
        _add(stats, part)
        if status is Termination.CONVERGED:
            status = st
        if fork is not state and kern.better(
            fork.best_objective, fork.best_cost, state.best_objective, state.best_cost
        ):
            state.adopt_best(fork)
    return status


def _algorithm1(
    state: _State,
    prm: GLSParams,
    stop: AnyOf,
    rng: np.random.Generator,
    counts: NDArray[np.float64],
    unit: float,
) -> tuple[Termination, bool, _Stats]:
    """One run of Algorithm 1 from the current solution; (status, whether the run
    improved the best, counts)."""
    assert prm.max_alg is not None
    st: _Stats = {"iterations": 0, "ls_passes": 0, "disturbances": 0, "penalties": 0,
                  "early_returns": 0}  # fmt: skip
    run_best = float(state.best_objective)
    disturbed = False
    best_before = state.best_objective
    for alg in range(1, prm.max_alg + 1):
        if stop(float(state.best_objective)):
            return stop.reason() or Termination.CONVERGED, False, st
        st["iterations"] += 1
        st["ls_passes"] += state.local_search(prm)
        if state.best_objective > best_before:
            best_before = state.best_objective
            disturbed = False
        elif state.is_best():
            if not disturbed:
                state.disturb(prm.disturb_fraction, rng)
                st["disturbances"] += 1
                disturbed = True
            else:
                state.swaps(prm)
                st["early_returns"] += 1
                break
        if alg == prm.max_alg // 2:
            state.disturb(prm.disturb_fraction, rng)
            st["disturbances"] += 1
        state.penalize(counts, unit)
        st["penalties"] += 1
    return Termination.CONVERGED, float(state.best_objective) > run_best, st


def _children(rng: np.random.Generator, count: int) -> list[np.random.Generator]:
    """``count`` independent generators derived from ``rng`` (spawned, so ``rng``'s own
    stream is unchanged; drawn from it when it cannot spawn)."""
    if count <= 0:
        return []
    try:
        return list(rng.spawn(count))
    except (TypeError, ValueError, AttributeError):
        return [np.random.default_rng(int(s)) for s in rng.integers(0, 2**63 - 1, size=count)]


def _op_start(state: _State, prm: GLSParams) -> int:
    """The classic-OP construction: Insert and one local search with ``F = 1`` (the
    frontload's height set to 0, in a state of its own), loaded into ``state`` (and
    kept as its best if it is, under the true ``F``); the caller then runs a local
    search from it under the true ``F``.  With frontloading, the search on the true
    ``F`` alone can settle on a path that goes the wrong way first, where the OP path
    (which only collects) re-ordered does better.  Returns the local-search passes."""
    flat = replace(state.p, par=state.p.par.copy())
    flat.par[kern.P_F0] = 0.0  # the Logistic's height k1, or the Exponential's rate
    op = _State(flat, [])
    op.insert()
    op.remember()
    passes = op.local_search(prm)
    state.load(op.best_seq)
    state.keep_if_better()
    return passes


def _chain(
    state: _State,
    alphas: Sequence[float],
    restarts: int,
    prm: GLSParams,
    stop: AnyOf,
    rng: np.random.Generator,
    unit: float,
    perturb_first: bool = False,
    op_first: bool = False,
) -> tuple[Termination, _Stats]:
    """One chain: constructions with the given Insert exponents (one local search
    each), Algorithm 1 from the chain's best, then ``restarts`` runs of it from the
    chain's best perturbed, penalties cleared each time, by the perturbations of
    :func:`_perturbations` in turn (disturbed, then a run reversed, ...).  With
    ``perturb_first`` (the restarts until the limit) the first run starts from the best
    perturbed too, by the last of them, and the scattered removal is one of them when
    ``scatter_fraction`` is on; with ``op_first`` the constructions begin with the
    classic-OP one (:func:`_op_start`)."""
    st: _Stats = {"iterations": 0, "ls_passes": 0, "runs": 0, "disturbances": 0}
    if op_first and state.p.ip[kern.I_KIND] != kern.CONSTANT:
        for step in range(2):
            if stop(float(state.best_objective)):
                return stop.reason() or Termination.CONVERGED, st
            st["iterations"] += 1
            st["ls_passes"] += _op_start(state, prm) if step == 0 else state.local_search(prm)
    for alpha in alphas:
        if stop(float(state.best_objective)):
            return stop.reason() or Termination.CONVERGED, st
        state.p.par[kern.P_ALPHA] = alpha
        state.load(np.zeros(0, dtype=np.int64))
        state.insert()
        st["iterations"] += 1
        st["ls_passes"] += state.local_search(prm)
    state.p.par[kern.P_ALPHA] = 1.0
    counts = np.zeros(state.p.n, dtype=np.float64)
    perturbations = _perturbations(state, prm, scatter=perturb_first)
    stale = 0
    for i in range(restarts + 1):
        if prm.patience is not None and stale >= prm.patience:
            break
        state.pen[:] = 0.0
        counts[:] = 0.0
        state.load(state.best_seq)
        if i > 0 or perturb_first:
            perturbations[(i - 1) % len(perturbations)](rng)
            st["disturbances"] += 1
        st["runs"] += 1
        status, improved, part = _algorithm1(state, prm, stop, rng, counts, unit)
        _add(st, part)
        if status is not Termination.CONVERGED:
            return status, st
        stale = 0 if improved else stale + 1
    return Termination.CONVERGED, st


def _perturbations(
    state: _State, prm: GLSParams, scatter: bool
) -> list[Callable[[np.random.Generator], None]]:
    """The perturbations a chain's restarts take in turn: Disturb, the reversed run
    (``reorder``), and with ``scatter`` the scattered removal (``scatter_fraction``)."""
    found: list[Callable[[np.random.Generator], None]] = [
        lambda rng: state.disturb(prm.disturb_fraction, rng)
    ]
    if prm.reorder:
        found.append(state.reorder)
    if scatter and prm.scatter_fraction > 0:
        found.append(lambda rng: state.scatter(prm.scatter_fraction, rng))
    return found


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
