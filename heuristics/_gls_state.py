"""The search state of FIG-GLS: the current and best sequences, the penalties and the
scratch buffers of one chain, and the moves applied to them by the compiled kernels
(:mod:`figop_opt.heuristics._kernels`)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from figop_opt.heuristics import _kernels as kern
from figop_opt.heuristics._common import (
    Problem,
)
from figop_opt.heuristics._gls_params import GLSParams
from figop_opt.progress import Progress


class SearchState:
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
        #: The buffers as the kernels take them (the layout of ``_kernels.BUF``).
        self.buf = (self.cand, self.rem, self.work, self.arr, self.objp)
        self.used = problem.used.copy()
        self.pen = np.zeros(n, dtype=np.float64)
        #: The problem and the penalties as the kernels take them (the same arrays; the
        #: layout of ``_kernels.DATA``).
        self.data = (problem.C, problem.R, self.pen, problem.par, problem.ip)
        self.k = len(seq)
        self.seq[: self.k] = seq
        self.used[self.seq[: self.k]] = True
        self.best = np.zeros(n + 1, dtype=np.int64)
        self.tabu = np.zeros(0, dtype=np.int64)
        self.progress: Progress | None = None
        #: Told of the best solution after every local search (``solve``'s ``on_best``).
        self.publish: Callable[[SearchState], None] | None = None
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
        #: The best solution's sequence and record as the kernels take them (``BEST``).
        self.keep = (self.best, self.info)
        self._settings: tuple[object, tuple[Any, ...]] = (None, ())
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
        obj, cost, ok = kern.prefix(self.seq, self.k, self.data, self.arr, self.objp)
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
        self.k = int(
            kern.insert(
                self.seq, self.k, self.used, self.buf,
                self.data,
            )
        )  # fmt: skip

    def local_search(self, params: GLSParams) -> int:
        passes = self._local_search(params)
        if self.progress is not None:
            self.progress.update(self.p.objective(self.best_objective))
        if self.publish is not None:
            self.publish(self)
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
        if self._settings[0] is not params:  # the kernels' layout SETTINGS, once a run
            self._settings = (params, (
                params.max_ls, params.or_opt_length, params.refill_length, params.squeeze,
                params.repair_candidates, params.move_cap, params.flip_length,
            ))  # fmt: skip
        k, passes, converged = kern.local_search(
            self.seq, self.k, self.used, self.buf, self.data, self._settings[1], self.keep,
            not same, (narrow, self.focus, self.delta, self.memo, p.near),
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
                self.seq, self.k, self.used, self.pen, self.p.par,
                (self.last, self.last_used, self.last_pen, self.last_par),
                self.focus, self.delta,
            )
        )  # fmt: skip

    def swaps(self, params: GLSParams) -> None:
        for backward in (False, True):
            kern.swap(
                self.seq, self.k, self.buf,
                self.data, backward, params.move_cap,
            )  # fmt: skip
        self.keep_if_better()

    def keep_if_better(self) -> None:
        """Make the current solution the best one if it is feasible and better."""
        obj, cost, ok = self.evaluate()
        if ok and kern.better(obj, cost, self.best_objective, self.best_cost):
            self.remember()

    def disturb(self, fraction: float, rng: np.random.Generator, most: int | None = None) -> None:
        """Remove a random contiguous run of ``ceil(fraction * k)`` nodes, at most
        ``most``; they may not come back in the next local search."""
        if self.k == 0:
            return
        size = self._share(fraction) if most is None else min(self._share(fraction), most)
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

    def implant(self, most: int, rng: np.random.Generator) -> None:
        """Put an unvisited node drawn at random and up to ``most - 1`` of its nearest
        unvisited ones (how many is drawn) into the path, each at its cheapest place,
        then drop the visited nodes of least reward per unit of cost saved, those put
        in last, until the path is within budget; the dropped ones are kept out of the
        next local search.  Insert adds one node at a time by its own ratio and never
        opens a group whose first node alone is a long detour; this does."""
        p = self.p
        free = np.flatnonzero(~self.used & (p.R > 0))
        if free.size == 0:
            return
        seed = int(free[rng.integers(free.size)])
        size = int(rng.integers(1, min(most, free.size) + 1))
        near = np.minimum(p.C[seed, free], p.C[free, seed])
        group = free[np.argsort(near, kind="stable")[:size]].tolist()
        before = self.seq[: self.k].copy()
        path = before.tolist()
        for v in group:
            path.insert(int(np.argmin(_insertion_costs(p, path, v))), v)
        dropped = _drop_to_budget(p, path, group)
        self.load(np.array(path, dtype=np.int64))
        if not self.evaluate()[2]:  # costs without the triangle inequality
            self.load(before)
            return
        self.tabu = np.array(dropped, dtype=np.int64)

    def reorder(self, rng: np.random.Generator) -> None:
        """Reverse a random run of the path, then cut the tail until it is in budget."""
        if self.k < 3:
            return
        i, j = sorted(int(x) for x in rng.choice(self.k, size=2, replace=False))
        self.seq[i : j + 1] = self.seq[i : j + 1][::-1].copy()
        while self.k and not self.evaluate()[2]:
            self.k -= 1
            self.used[self.seq[self.k]] = False

    def fork(self) -> SearchState:
        """A new state at this one's best, with its own problem parameters (the
        multi-start changes Insert's exponent) and buffers, for another chain."""
        other = SearchState(replace(self.p, par=self.p.par.copy()), self.best_seq.tolist())
        other.progress = self.progress
        other.publish = self.publish
        return other

    def adopt_best(self, other: SearchState) -> None:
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


def _walk(p: Problem, path: Sequence[int]) -> NDArray[np.int64]:
    """The root, ``path`` and the tail (when there is one)."""
    return np.array([p.root, *path, *([p.tail] if p.tail >= 0 else [])], dtype=np.int64)


def _insertion_costs(p: Problem, path: Sequence[int], v: int) -> NDArray[np.float64]:
    """The cost that ``v`` adds at each place ``0..len(path)`` of ``path``."""
    walk = _walk(p, path)
    prev, nxt = walk[: len(path) + 1], walk[1:]
    add: NDArray[np.float64] = p.C[prev, v].copy()
    m = len(nxt)  # the last place of a free end has no next node
    add[:m] += p.C[v, nxt] - p.C[prev[:m], nxt]
    return add


def _removal_savings(p: Problem, walk: NDArray[np.int64], k: int) -> NDArray[np.float64]:
    """The cost saved by removing each of the ``k`` visited nodes of ``walk`` (a
    :func:`_walk`) alone."""
    before, inner, after = walk[:k], walk[1 : k + 1], walk[2:]
    saved: NDArray[np.float64] = p.C[before, inner].copy()
    m = len(after)  # the last node of a free end has no next node
    saved[:m] += p.C[inner[:m], after] - p.C[before[:m], after]
    return saved


def _drop_to_budget(p: Problem, path: list[int], last: Sequence[int]) -> list[int]:
    """Drop nodes of ``path`` (in place), the least reward per unit of cost saved
    first and those of ``last`` only when no other is left, until it is within budget
    or empty; returns the dropped nodes."""
    limit = float(p.par[kern.P_LIMIT])
    dropped: list[int] = []
    while path:
        walk = _walk(p, path)
        if float(p.C[walk[:-1], walk[1:]].sum()) <= limit:
            break
        worth = p.R[path] / np.maximum(_removal_savings(p, walk, len(path)), 1e-12)
        late = np.isin(path, last)
        if not late.all():
            worth[late] = np.inf
        dropped.append(path.pop(int(np.argmin(worth))))
    return dropped
