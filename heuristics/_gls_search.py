"""One chain of FIG-GLS: constructions, Algorithm 1 from the chain's best, and restarts
from it perturbed (see :mod:`figop_opt.heuristics.gls` for why each is there)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from figop_opt.heuristics import _kernels as kern
from figop_opt.heuristics._gls_params import GLSParams
from figop_opt.heuristics._gls_state import SearchState
from figop_opt.result import Termination
from figop_opt.stop import AnyOf

Counts = dict[str, int]


def add_counts(total: dict[str, Any], part: Counts) -> None:
    for key, value in part.items():
        total[key] = total.get(key, 0) + value


def algorithm1(
    state: SearchState,
    prm: GLSParams,
    stop: AnyOf,
    rng: np.random.Generator,
    counts: NDArray[np.float64],
    unit: float,
) -> tuple[Termination, bool, Counts]:
    """One run of Algorithm 1 from the current solution; (status, whether the run
    improved the best, counts)."""
    assert prm.max_alg is not None
    st: Counts = {"iterations": 0, "ls_passes": 0, "disturbances": 0, "penalties": 0,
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
                state.disturb(prm.disturb_fraction, rng, prm.disturb_max)
                st["disturbances"] += 1
                disturbed = True
            else:
                state.swaps(prm)
                st["early_returns"] += 1
                break
        if alg == prm.max_alg // 2:
            state.disturb(prm.disturb_fraction, rng, prm.disturb_max)
            st["disturbances"] += 1
        state.penalize(counts, unit)
        st["penalties"] += 1
    return Termination.CONVERGED, float(state.best_objective) > run_best, st


def op_start(state: SearchState, prm: GLSParams) -> int:
    """The classic-OP construction: Insert and one local search with ``F = 1`` (the
    frontload's height set to 0, in a state of its own), loaded into ``state`` (and
    kept as its best if it is, under the true ``F``); the caller then runs a local
    search from it under the true ``F``.  With frontloading, the search on the true
    ``F`` alone can settle on a path that goes the wrong way first, where the OP path
    (which only collects) re-ordered does better.  Returns the local-search passes."""
    flat = replace(state.p, par=state.p.par.copy())
    flat.par[kern.P_F0] = 0.0  # the Logistic's height k1, or the Exponential's rate
    op = SearchState(flat, [])
    op.insert()
    op.remember()
    passes = op.local_search(prm)
    state.load(op.best_seq)
    state.keep_if_better()
    return passes


def chain(
    state: SearchState,
    alphas: Sequence[float],
    restarts: int,
    prm: GLSParams,
    stop: AnyOf,
    rng: np.random.Generator,
    unit: float,
    perturb_first: bool = False,
    op_first: bool = False,
) -> tuple[Termination, Counts]:
    """One chain: constructions with the given Insert exponents (one local search
    each), Algorithm 1 from the chain's best, then ``restarts`` runs of it from the
    chain's best perturbed, penalties cleared each time, by the perturbations of
    :func:`perturbations` in turn (disturbed, then a run reversed, ...).  With
    ``perturb_first`` (the restarts until the limit) the first run starts from the best
    perturbed too, by the last of them, and the implant (``implant_max``) and the
    scattered removal (``scatter_fraction``) are among them when on; with ``op_first``
    the constructions begin with the classic-OP one (:func:`op_start`)."""
    st: Counts = {"iterations": 0, "ls_passes": 0, "runs": 0, "disturbances": 0}
    if op_first and state.p.ip[kern.I_KIND] != kern.CONSTANT:
        for step in range(2):
            if stop(float(state.best_objective)):
                return stop.reason() or Termination.CONVERGED, st
            st["iterations"] += 1
            st["ls_passes"] += op_start(state, prm) if step == 0 else state.local_search(prm)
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
    kicks = perturbations(state, prm, scatter=perturb_first)
    stale = 0
    for i in range(restarts + 1):
        if prm.patience is not None and stale >= prm.patience:
            break
        state.pen[:] = 0.0
        counts[:] = 0.0
        state.load(state.best_seq)
        if i > 0 or perturb_first:
            kicks[(i - 1) % len(kicks)](rng)
            st["disturbances"] += 1
        st["runs"] += 1
        status, improved, part = algorithm1(state, prm, stop, rng, counts, unit)
        add_counts(st, part)
        if status is not Termination.CONVERGED:
            return status, st
        stale = 0 if improved else stale + 1
    return Termination.CONVERGED, st


def perturbations(
    state: SearchState, prm: GLSParams, scatter: bool
) -> list[Callable[[np.random.Generator], None]]:
    """The perturbations a chain's restarts take in turn: Disturb, the reversed run
    (``reorder``), and with ``scatter`` (the restarts until the limit) the implant of a
    group of unvisited nodes (``implant_max``) and the scattered removal
    (``scatter_fraction``)."""
    found: list[Callable[[np.random.Generator], None]] = [
        lambda rng: state.disturb(prm.disturb_fraction, rng, prm.disturb_max)
    ]
    if prm.reorder:
        found.append(state.reorder)
    if scatter and prm.implant_max > 0:
        found.append(lambda rng: state.implant(prm.implant_max, rng))
    if scatter and prm.scatter_fraction > 0:
        found.append(lambda rng: state.scatter(prm.scatter_fraction, rng))
    return found
