"""FIG-GLS's parameters (:class:`GLSParams`) and the statistics of a run
(:class:`GLSStats`); :mod:`figop_opt.heuristics.gls` says what each step does."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, ClassVar

import numpy as np

from figop_opt.params import Params
from figop_opt.stats import Stats
from figop_opt.threads import MAX_THREADS
from figop_opt.threads import threads as thread_count

__all__ = ["GLSParams", "GLSStats"]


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
#: Most nodes Disturb removes by default (:attr:`GLSParams.disturb_max`).
DISTURB_MAX = 30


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
    disturb_max
        Most nodes Disturb removes, whatever the path's length.  A path of 300 nodes
        (dense frontier clusters) otherwise loses 90 at each Disturb, and the local
        search that rebuilds them takes most of the run.  Auto: 30.
    penalty_weight
        Guided-local-search penalty per unit of ``p``, as a share of the mean positive
        reward; 0 turns the penalties off.  Auto: 0.3 for a cold start under a constant
        ``F`` (the classic OP, and so the OP baseline's run), else 0.1.
    or_opt_length
        Longest segment that or-opt moves.  Auto: any length up to 30 nodes, else 3.
    refill_length
        Longest run Replace-by-refill removes (besides whole tails); 0 turns it off.
        Auto: 2 up to 100 nodes, 1 above.  A length past the instance's size is the
        size.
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
    implant_max
        Most unvisited nodes the implant of the ``until_limit`` restarts puts into the
        path; 0 turns it off.  The implant takes a random unvisited node and up to this
        many of its nearest unvisited ones (how many is drawn), puts each at its
        cheapest place, and drops the visited nodes of least reward per unit of cost
        saved until the path is in budget; those restarts take turns at it, Disturb
        and the reversed run.  Insert adds one node at a time by its own gain per
        cost, so it never opens a group of nodes whose first node alone is a long
        detour: a path that went to the wrong clusters stays there without it.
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
    disturb_max: int | None = None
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
    implant_max: int = DISTURB_MAX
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
        for name in ("max_ls", "move_cap"):
            self._int(name, 1)
        self._int("chains", 1, most=MAX_THREADS)
        self._int("threads", 1, optional=True, most=MAX_THREADS)
        for name in ("max_alg", "or_opt_length", "patience", "refill_tails", "disturb_max"):
            self._int(name, 1, optional=True)
        for name in ("restarts", "refill_length", "repair_candidates", "flip_length"):
            self._int(name, 0, optional=True)
        self._int("implant_max", 0)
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
            "disturb_max": DISTURB_MAX,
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
        if self.refill_length is not None and self.refill_length > max(size, 1):
            # No run is longer than the path: the same search, without a memo of a
            # billion columns for a refill_length of a billion.
            chosen["refill_length"] = max(size, 1)
        # Off under a constant F even when asked for: the search is the OP baseline's.
        return replace(self, op_baseline=op_inside, **chosen)
