"""The guided local search's penalties, and the local search that runs the moves."""

# ruff: noqa: N803  (C and R are the cost matrix and reward vector, as in the paper)
from __future__ import annotations

from numba import njit

from figop_opt.heuristics._kernels.compound import flip_refill, insert_repair, refill_in, squeeze
from figop_opt.heuristics._kernels.evaluate import better, halted, prefix
from figop_opt.heuristics._kernels.insert import insert, replace_in
from figop_opt.heuristics._kernels.layout import (
    B_COST,
    B_LENGTH,
    B_OBJECTIVE,
    BACKWARD_SWAP,
    FLIP,
    INSERT,
    MOVES,
    OR_OPT,
    REFILL,
    REPAIR,
    REPLACE,
    SQUEEZE,
    SWAP,
    TWO_OPT,
)
from figop_opt.heuristics._kernels.order import or_opt, swap, two_opt


@njit(cache=True, nogil=True)
def penalty_node(seq, k, C, root, tail, objp, counts):  # type: ignore[no-untyped-def]
    """The visited node of largest GLS utility: its detour (cost saved by skipping it)
    over its objective gain times one plus its penalty count; first of the largest."""
    best, node = -1.0, -1
    for t in range(k):
        s = seq[t]
        prev = root if t == 0 else seq[t - 1]
        nxt = seq[t + 1] if t + 1 < k else tail
        detour = C[prev, s] - (C[prev, nxt] if nxt >= 0 else 0.0)
        detour = detour + (C[s, nxt] if nxt >= 0 else 0.0)
        gained = objp[t] - (objp[t - 1] if t > 0 else 0.0)
        utility = max(detour, 0.0) / ((gained + 1e-12) * (1.0 + counts[s]))
        if utility > best or node < 0:
            best, node = utility, s
    return node


@njit(cache=True, nogil=True)
def narrowable(seq, k, used, pen, par, then, focus, delta):  # type: ignore[no-untyped-def]
    """Whether a local search from ``seq[0:k]`` may begin narrowed (see
    :func:`local_search`), given what the last one converged at (``then``, a
    :data:`CONVERGED`): its path, its ``used`` marks, penalties and parameters.  Marks
    in ``focus`` the visited nodes whose penalty changed, by ``delta``; no if another
    node's penalty changed."""
    last, last_used, last_pen, last_par = then
    if k != last.shape[0] or par.shape[0] != last_par.shape[0]:
        return False
    for t in range(k):
        if seq[t] != last[t]:
            return False
    for u in range(used.shape[0]):
        if used[u] != last_used[u]:
            return False
    for i in range(par.shape[0]):
        if par[i] != last_par[i]:
            return False  # a NaN parameter too: then never narrowed
    for u in range(focus.shape[0]):
        focus[u] = False
        delta[u] = 0.0
    for t in range(k):
        v = seq[t]
        if pen[v] != last_pen[v]:
            focus[v] = True
            delta[v] = pen[v] - last_pen[v]
    clean = True
    for u in range(pen.shape[0]):
        clean = clean and (pen[u] == last_pen[u] or focus[u])
    return clean


@njit(cache=True, nogil=True)
def local_search(seq, k, used, B, D, S, keep, compound, N):  # type: ignore[no-untyped-def]
    """The inner loop of Algorithm 1: TSP (2-opt, or-opt), Swap, BackwardSwap, Insert,
    Replace, repeated while the solution changes, at most ``max_ls`` times.

    ``S`` holds the move settings (:data:`SETTINGS`), ``keep`` the best solution's
    record (:data:`BEST`) and ``N`` what narrows the search (:data:`NARROW`).

    With ``compound`` False the compound moves are skipped until a cheap move changes
    the solution (the caller knows they found nothing from this solution last time).

    With ``narrow`` the caller knows that a search that ended by converging (see below)
    found no move from this very solution, under the same parameters and the same
    penalties but for those of the visited nodes that ``focus`` marks (changed by
    ``delta``; ``memo``: the refill's, see :func:`refill_in`).  The first pass
    then looks only where a move may now be found, which gives the same search as a
    full pass (up to rounding in the sums of penalties): TSP, Swap and Insert score
    no visited node's penalty and are skipped; Squeeze and Insert-repair keep every
    visited node, so their results change by the path's own penalties and are
    skipped; Replace and the refill try only the removals of a marked node.  After the
    first move, every move looks everywhere again.

    The best solution under the *true* objective seen after any move is kept in
    ``best`` (``info``: its objective, length and total cost, see :data:`INFO`), so a
    good solution passed through while the penalties steer elsewhere is not lost.
    Returns (new length, passes made, whether the search converged: its last pass ran
    every move and none found anything).
    """
    _, _, _, arr, objp = B
    _, _, _, _, ip = D
    max_ls, or_len, refill_len, squeeze_on, repair_n, cap, flip_len = S
    best, info = keep
    narrow, focus, delta, memo, near = N
    ls = 0
    changed = False
    converged = False
    while ls < max_ls:
        ls += 1
        moves = 0
        compounds = False
        # Cheap neighbourhoods first; the compound moves only once these are exhausted.
        for step in range(len(MOVES)):
            if halted(ip):
                break
            if step == REFILL and (moves > 0 or not (compound or changed)):
                break
            compounds = compounds or step == REFILL
            # Only in the first pass, and only until a move is made.
            narrowed = narrow and ls == 1 and moves == 0
            if narrowed and step != REPLACE and step != REFILL and step != FLIP:
                continue  # found nothing from here before, and still finds nothing
            if step == TWO_OPT:
                moves += two_opt(seq, k, B, D, cap)
            elif step == OR_OPT:
                moves += or_opt(seq, k, B, D, or_len, cap)
            elif step == SWAP:
                moves += swap(seq, k, B, D, False, cap)
            elif step == BACKWARD_SWAP:
                moves += swap(seq, k, B, D, True, cap)
            elif step == INSERT:
                k2 = insert(seq, k, used, B, D)
                moves += k2 - k
                k = k2
            elif step == REPLACE:
                moves += replace_in(seq, k, used, B, D, cap, (narrowed, focus), near)
            elif step == REFILL:
                if refill_len > 0:
                    k, m = refill_in(
                        seq, k, used, B, D, refill_len, cap, (narrowed, focus, delta, memo)
                    )
                    moves += m
            elif step == SQUEEZE:
                if squeeze_on:
                    k, m = squeeze(seq, k, used, B, D, or_len, cap)
                    moves += m
            elif step == REPAIR:
                if repair_n > 0:
                    k, m = insert_repair(
                        seq, k, used, B, D,
                        or_len, repair_n, cap,
                    )  # fmt: skip
                    moves += m
            elif step == FLIP and flip_len > 0:
                k, m = flip_refill(seq, k, used, B, D, flip_len, cap)
                moves += m
            obj, cost, ok = prefix(seq, k, D, arr, objp)
            if ok and better(obj, cost, info[B_OBJECTIVE], info[B_COST]):
                for t in range(k):
                    best[t] = seq[t]
                info[B_OBJECTIVE] = obj
                info[B_LENGTH] = k
                info[B_COST] = cost
        if moves == 0 or halted(ip):
            converged = moves == 0 and compounds and not halted(ip)
            break
        changed = True
    return k, ls, converged
