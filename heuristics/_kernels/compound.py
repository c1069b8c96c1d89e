"""The compound moves: the refill, the flip, Squeeze and Insert-repair."""

# ruff: noqa: N803, N806  (C and R are the cost matrix and reward vector, as in the paper)
from __future__ import annotations

import math

import numpy as np
from numba import njit

from figop_opt.heuristics._kernels.evaluate import (
    arc_in,
    better,
    copy_part,
    cut_out,
    fval,
    halted,
    least_added,
    lesser,
    mark_used,
    penalty_of,
    prefix,
)
from figop_opt.heuristics._kernels.insert import insert, insert_from
from figop_opt.heuristics._kernels.layout import (
    EPS,
    I_KIND,
    I_METRIC,
    I_ROOT,
    I_TAIL,
    P_LIMIT,
    P_REFILL_REACH,
    P_REFILL_TAIL,
)
from figop_opt.heuristics._kernels.order import or_opt, order_moves, two_opt


@njit(cache=True, nogil=True)
def refill_bound(wseq, m, used, arr, objp, D, lowest, reach, stop_at=np.inf):  # type: ignore[no-untyped-def]
    """An upper bound on the augmented objective of any path that Insert can make from
    ``wseq[0:m]`` (valid when the costs obey the triangle inequality).

    Insert keeps the order of ``wseq`` and only adds nodes.  With the triangle
    inequality an added node never makes a later node arrive earlier, and F never
    rises, so the nodes of ``wseq`` gain nothing; an added node ``u`` is in the final
    path only if it alone fits (the final path, shortcut to ``wseq`` plus ``u``, costs
    at least ``wseq`` with ``u`` at a position) and then arrives no earlier than at its
    earliest position that fits.  The bound is ``wseq``'s augmented objective plus,
    for every such node, its reward at that earliest arrival less its penalty.  The
    terms are never negative, so the sum stops (and is returned) once it reaches
    ``stop_at``.  ``lowest[u]`` bounds ``u``'s added cost at every position of ``wseq``
    from below (-inf: no bound); a node that fits at none is skipped at once.

    ``reach[u]`` is ``u``'s reward at the arc from the root (:func:`direct_reward`):
    no path reaches ``u`` earlier, so the same sum with these terms bounds the bound,
    and is returned without the search for the earliest positions when it is already
    below ``stop_at``.
    """
    C, R, pen, par, ip = D
    n = C.shape[0]
    kind, root, tail = ip[I_KIND], ip[I_ROOT], ip[I_TAIL]
    limit = par[P_LIMIT] * (1.0 + 1e-12) + 1e-12
    obj, cost, _ = prefix(wseq, m, D, arr, objp)
    bound = obj - penalty_of(pen, wseq, m)
    if bound >= stop_at:
        return bound
    # First the looser bound that takes each node's reward at the direct arc from the
    # root (no path reaches it earlier), without looking for its earliest position.
    loose = bound
    for u in range(n):
        if used[u] or R[u] <= 0.0 or not math.isfinite(pen[u]) or cost + lowest[u] > limit:
            continue
        gain = reach[u] - pen[u]
        if gain > 0.0:
            loose += gain
    if loose < stop_at:
        return loose
    for u in range(n):
        if used[u] or R[u] <= 0.0 or not math.isfinite(pen[u]) or cost + lowest[u] > limit:
            continue
        earliest = np.inf
        for p in range(m + 1):
            prev = root if p == 0 else wseq[p - 1]
            nxt = wseq[p] if p < m else tail
            if cost + arc_in(C, prev, u, nxt) <= limit:
                earliest = (0.0 if p == 0 else arr[p - 1]) + C[prev, u]
                break  # with the triangle inequality the first fit arrives earliest
        if earliest < np.inf:
            gain = R[u] * fval(earliest, par, kind) - pen[u]
            if gain > 0.0:
                bound += gain
                if bound >= stop_at:
                    return bound
    return bound


@njit(cache=True, nogil=True)
def cannot_win(wseq, m, used, arr, objp, D, best_aug, lowest, reach):  # type: ignore[no-untyped-def]
    """Whether no Insert refill of ``wseq[0:m]`` can beat the augmented objective
    ``best_aug`` (by :func:`refill_bound`, so only with the triangle inequality; with
    a margin far above rounding; ``lowest`` and ``reach`` as there)."""
    return not math.isnan(losing_bound(wseq, m, used, arr, objp, D, best_aug,
                                       lowest, reach))  # fmt: skip


@njit(cache=True, nogil=True)
def losing_bound(wseq, m, used, arr, objp, D, best_aug, lowest, reach):  # type: ignore[no-untyped-def]
    """The bound of :func:`refill_bound` when it shows that no Insert refill of
    ``wseq[0:m]`` can beat ``best_aug`` (see :func:`cannot_win`), else NaN."""
    _, _, _, _, ip = D
    if ip[I_METRIC] != 1:
        return np.nan
    threshold = best_aug - EPS * 100.0 * (1.0 + abs(best_aug))
    bound = refill_bound(wseq, m, used, arr, objp, D, lowest, reach, threshold)
    return bound if bound < threshold else np.nan


@njit(cache=True, nogil=True)
def direct_reward(D):  # type: ignore[no-untyped-def]
    """Each node's reward at the arc from the root, the earliest any path can reach it
    when the costs obey the triangle inequality (F never rises)."""
    C, R, _, par, ip = D
    kind, root = ip[I_KIND], ip[I_ROOT]
    out = np.empty(C.shape[0], dtype=np.float64)
    for u in range(C.shape[0]):
        out[u] = R[u] * fval(C[root, u], par, kind)
    return out


@njit(cache=True, nogil=True)
def refill(  # type: ignore[no-untyped-def]
    seq, k, used, B, D, max_len, cap
):
    """Remove a run of 1 to ``max_len`` visited nodes, forbid them, and refill the path
    with Insert; keep the best such result when it raises the augmented objective (see
    :func:`refill_in`).  Returns (new length, moves)."""
    none = (False, np.zeros(0, dtype=np.bool_), np.zeros(0), np.empty((k + 1, max_len + 1)))
    return refill_in(seq, k, used, B, D, max_len, cap, none)


@njit(cache=True, nogil=True, inline="always")
def still_loses(seq, run, focus, delta, memo, margin):  # type: ignore[no-untyped-def]
    """In a narrowed scan (see :func:`refill_in`), whether the run ``seq[q:q+seg]``
    (``run``: ``(q, si, seg)``) need not be refilled: it has no marked node, or its
    memo less the change of its penalties still loses (the memo is then updated)."""
    q, si, seg = run
    hit = False
    lift = 0.0
    for t in range(q, q + seg):
        if focus[seq[t]]:
            hit = True
            lift += delta[seq[t]]
    if not hit:
        return True
    if memo[q, si] + lift < margin:
        memo[q, si] += lift
        return True  # it still loses
    return False


@njit(cache=True, nogil=True)
def refill_in(seq, k, used, B, D, max_len, cap, N):  # type: ignore[no-untyped-def]
    """Remove a run of 1 to ``max_len`` visited nodes, forbid them, and refill the path
    with Insert; keep the best such result when it raises the augmented objective.

    This is the Replace of a visited run by unvisited nodes, as many as then fit, so a
    node that closes a dead end can give way to several.  The whole tails from a
    position on are removed too, those no longer than ``s = ceil(r k)`` nodes
    (``r = par[P_REFILL_REACH]``): all of them, or with ``par[P_REFILL_TAIL]`` = t < s
    those whose length is a multiple of ceil(s / t), about t of them.

    ``memo[q, i]`` keeps, for the run of ``i + 1`` nodes from ``q`` (the whole tail
    for ``i = max_len``), its refill's augmented objective less the path's, or the
    refill bound's when that pruned it: what a scan that found nothing saw.  With
    ``N.narrow`` (:data:`NARROW`), the first scan tries only the runs with a node that
    ``focus`` marks (see :func:`local_search`): Insert refills any other run as it did in that scan,
    and its penalties change as the path's do.  A marked run's refill is the same too
    (its nodes are kept out of it); only the path's penalties changed, by ``delta``,
    so the memo less their change says whether it can now win, and it is refilled only
    then.  Returns (new length, moves).
    """
    _, wseq, _, arr, objp = B
    C, R, pen, par, ip = D
    narrow, focus, delta, memo = N
    n = C.shape[0]
    root, tail = ip[I_ROOT], ip[I_TAIL]
    lowest = np.empty(n, dtype=np.float64)
    here = np.empty(n, dtype=np.float64)
    kept = np.empty(seq.shape[0], dtype=np.int64)  # the best refill so far
    reach = direct_reward(D)
    moves = 0
    tails = par[P_REFILL_TAIL]
    share = par[P_REFILL_REACH]
    while moves < cap:
        # At most about ``tails`` whole-tail removals, evenly spaced from the end over
        # the ``span`` last positions.
        span = max(1, math.ceil(share * k))  # k itself at share 1
        stride = 1
        if tails < span:
            t = max(1, int(tails))
            stride = (span + t - 1) // t
        obj, cost, _ = prefix(seq, k, D, arr, objp)
        pens = penalty_of(pen, seq, k)
        best_aug = obj - pens
        best_cost = cost
        best_q = -1
        best_len = 0
        least_added(seq, k, used, C, R, root, tail, lowest)
        here_aug = best_aug
        # Far above the rounding of the sums; a run this close to winning is refilled.
        margin = -1e-7 * (1.0 + abs(here_aug))
        for q in range(k):
            if halted(ip):
                break  # the best refill found so far is still made
            for si in range(max_len + 1):
                # Runs of 1..max_len nodes, and the whole tail from q on.
                seg = si + 1 if si < max_len else k - q
                if q + seg > k or (
                    si == max_len and (seg <= max_len or seg > span or (k - q) % stride)
                ):
                    continue
                if narrow and still_loses(seq, (q, si, seg), focus, delta, memo, margin):
                    continue
                m = cut_out(seq, k, q, seg, wseq)
                # The positions left are the path's but those in and around the run,
                # which become the one that closes the gap.
                a = root if q == 0 else seq[q - 1]
                b = seq[q + seg] if q + seg < k else tail
                for u in range(n):
                    here[u] = lesser(lowest[u], arc_in(C, a, u, b))
                bound = losing_bound(wseq, m, used, arr, objp, D, best_aug, here, reach)
                if not math.isnan(bound):
                    memo[q, si] = bound - here_aug
                    continue  # no refill of this run can beat the best
                # The removed run stays marked used, so Insert cannot put it back.
                filled = insert_from(wseq, m, used, B, D, here)
                o, c, ok = prefix(wseq, filled, D, arr, objp)
                wp = penalty_of(pen, wseq, filled)
                mark_used(used, wseq, filled, seq, k)
                memo[q, si] = o - wp - here_aug if ok else -np.inf
                if ok and better(o - wp, c, best_aug, best_cost):
                    best_aug = o - wp
                    best_cost = c
                    best_q = q
                    best_len = filled
                    copy_part(kept, wseq, 0, filled)
        if best_q < 0:
            return k, moves
        for t in range(k):
            used[seq[t]] = False
        for t in range(best_len):
            seq[t] = kept[t]
            used[kept[t]] = True
        k = best_len
        moves += 1
        narrow = False
        if halted(ip):
            break
    return k, moves


@njit(cache=True, nogil=True)
def flip_build(seq, k, cut, used, wseq, D, arr, objp):  # type: ignore[no-untyped-def]
    """Build ``seq`` with ``seq[i..j]`` reversed in ``wseq``, the nodes after ``j`` kept
    (``keep``; the tail cut from the end until the path is within budget) or dropped,
    ``cut`` being ``(i, j, keep)``; the nodes left out are marked unused.  Returns the
    length, -1 if the reversed part alone is over budget."""
    i, j, keep = cut
    m = 0
    for t in range(i):
        wseq[m] = seq[t]
        m += 1
    for t in range(j, i - 1, -1):
        wseq[m] = seq[t]
        m += 1
    if keep:
        for t in range(j + 1, k):
            wseq[m] = seq[t]
            m += 1
    else:
        for t in range(j + 1, k):
            used[seq[t]] = False
    while not prefix(wseq, m, D, arr, objp)[2]:
        if m <= j + 1:
            return -1
        m -= 1
        used[wseq[m]] = False
    return m


@njit(cache=True, nogil=True, inline="always")
def flips_tried(seq, k, used, B, D, ij, top, known):  # type: ignore[no-untyped-def]
    """The flips of ``seq[i..j]`` (``ij``), what follows kept and dropped, each
    refilled with Insert unless it cannot win; the best so far, ``top``: ``(augmented
    objective, cost, (i, j, keep))``, updated.  ``known``: the added-cost bounds and
    the reward reach of :func:`cannot_win`."""
    _, wseq, _, arr, objp = B
    pen = D[2]
    i, j = ij
    best_aug, best_cost, best = top
    unknown, reach = known
    for keep in (True, False):
        if not keep and j == k - 1:
            continue  # nothing after j to drop
        m = flip_build(seq, k, (i, j, keep), used, wseq, D, arr, objp)
        filled = max(m, 0)
        if m > 0 and not cannot_win(wseq, m, used, arr, objp, D, best_aug, unknown, reach):
            filled = insert(wseq, m, used, B, D)
            o, c, ok = prefix(wseq, filled, D, arr, objp)
            wp = penalty_of(pen, wseq, filled)
            if ok and better(o - wp, c, best_aug, best_cost):
                best_aug = o - wp
                best_cost = c
                best = (i, j, keep)
        mark_used(used, wseq, filled, seq, k)
    return best_aug, best_cost, best


@njit(cache=True, nogil=True)
def flip_refill(  # type: ignore[no-untyped-def]
    seq, k, used, B, D, max_len, cap
):
    """Reverse a run of 2 to ``max_len + 1`` visited nodes, keep what follows (cut to
    the budget) or drop it, and refill the path with Insert; keep the best such result
    when it raises the augmented objective.

    A frontloading local optimum can visit a run of nodes in the order that suits the
    rest of the path, where the better path takes the run the other way round and
    continues elsewhere, and every path between the two is over budget or worse.
    Returns (new length, moves).
    """
    _, wseq, _, arr, objp = B
    C, _, pen, _, ip = D
    unknown = np.full(C.shape[0], -np.inf)  # reversed runs add positions of their own
    known = (unknown, direct_reward(D))
    moves = 0
    while moves < cap:
        obj, cost, _ = prefix(seq, k, D, arr, objp)
        best_aug = obj - penalty_of(pen, seq, k)
        best_cost = cost
        best = (-1, -1, False)
        for i in range(k - 1):
            if halted(ip):
                break  # the best flip found so far is still made
            for j in range(i + 1, min(k, i + max_len + 1)):
                top = (best_aug, best_cost, best)
                best_aug, best_cost, best = flips_tried(seq, k, used, B, D, (i, j), top, known)
        if best[0] < 0:
            return k, moves
        m = flip_build(seq, k, best, used, wseq, D, arr, objp)
        k = insert(wseq, m, used, B, D)
        for t in range(k):
            seq[t] = wseq[t]
        moves += 1
        if halted(ip):
            break
    return k, moves


@njit(cache=True, nogil=True)
def squeeze(  # type: ignore[no-untyped-def]
    seq, k, used, B, D, or_len, cap
):
    """TSP for cost alone, then Insert into the budget it frees, then the frontloading
    order moves; kept only if the result beats the current augmented objective.

    The classic TSP step of GLS shortens the path at equal score; under a frontloading
    F the shortest order may lose reward, so it is tried as one compound move instead
    of being accepted on its own.  Returns (new length, 1 if the move was made else 0).
    """
    _, _, work, arr, objp = B
    C, R, pen, par, ip = D
    obj, cost, _ = prefix(seq, k, D, arr, objp)
    pens = penalty_of(pen, seq, k)
    ip0 = ip.copy()
    ip0[0] = 0
    for t in range(k):
        work[t] = seq[t]
    two_opt(work, k, B, (C, R, pen, par, ip0), cap)
    or_opt(work, k, B, (C, R, pen, par, ip0), or_len, cap)
    _, c0, _ = prefix(work, k, (C, R, pen, par, ip0), arr, objp)
    if c0 >= cost - EPS * (1.0 + cost):
        return k, 0
    wk = insert(work, k, used, B, D)
    if wk == k:
        return k, 0
    order_moves(work, wk, B, D, or_len, cap)
    o, c, ok = prefix(work, wk, D, arr, objp)
    wp = penalty_of(pen, work, wk)
    if ok and better(o - wp, c, obj - pens, cost):
        for t in range(wk):
            seq[t] = work[t]
        return wk, 1
    mark_used(used, work, wk, seq, k)
    return k, 0


@njit(cache=True, nogil=True)
def insert_repair(  # type: ignore[no-untyped-def]
    seq, k, used, B, D, or_len, ncand, cap
):
    """Insert a node that does not fit, then shorten the path (TSP for cost alone)
    until it does, then restore the frontloading order and fill what budget is left.

    Tried for the ``ncand`` unvisited nodes of best reward per added cost whose
    cheapest insertion is over budget; the best result is kept if it beats the current
    augmented objective.  Returns (new length, 1 if a move was made else 0).
    """
    _, _, work, arr, objp = B
    C, R, pen, par, ip = D
    n = C.shape[0]
    root, tail = ip[I_ROOT], ip[I_TAIL]
    limit = par[P_LIMIT]
    obj, cost, _ = prefix(seq, k, D, arr, objp)
    pens = penalty_of(pen, seq, k)
    # Candidates: cheapest position of each unvisited node, ranked by reward per cost.
    score = np.full(n, -1.0)
    where = np.zeros(n, dtype=np.int64)
    for u in range(n):
        if used[u] or R[u] <= 0.0 or not math.isfinite(pen[u]):
            continue
        best_d = np.inf
        for p in range(k + 1):
            prev = root if p == 0 else seq[p - 1]
            nxt = seq[p] if p < k else tail
            d = arc_in(C, prev, u, nxt)
            if d < best_d:
                best_d = d
                where[u] = p
        if cost + best_d > limit:
            score[u] = R[u] / max(best_d, EPS)
    order = np.argsort(-score)
    ip0 = ip.copy()
    ip0[0] = 0
    par_free = par.copy()
    par_free[3] = np.inf
    best_aug = obj - pens
    best_cost = cost
    best_k = -1
    out = np.zeros(n + 1, dtype=np.int64)
    for r in range(min(ncand, n)):
        u = order[r]
        if score[u] < 0.0 or halted(ip):
            break
        p = where[u]
        for t in range(p):
            work[t] = seq[t]
        work[p] = u
        for t in range(p, k):
            work[t + 1] = seq[t]
        m = k + 1
        # Shorten only what comes after the new node: the frontloaded part before it
        # keeps its order.
        two_opt(work, m, B, (C, R, pen, par_free, ip0), cap, p + 1)
        or_opt(work, m, B, (C, R, pen, par_free, ip0), or_len, cap, p + 1)
        ok = prefix(work, m, (C, R, pen, par, ip0), arr, objp)[2]
        if not ok:
            continue
        used[u] = True
        m2 = insert(work, m, used, B, D)
        order_moves(work, m2, B, D, or_len, cap)
        o, c, ok = prefix(work, m2, D, arr, objp)
        wp = penalty_of(pen, work, m2)
        if ok and better(o - wp, c, best_aug, best_cost):
            best_aug = o - wp
            best_cost = c
            best_k = m2
            for t in range(m2):
                out[t] = work[t]
        mark_used(used, work, m2, seq, k)
    if best_k < 0:
        return k, 0
    for t in range(k):
        used[seq[t]] = False
    for t in range(best_k):
        seq[t] = out[t]
        used[out[t]] = True
    return best_k, 1
