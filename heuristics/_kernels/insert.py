"""Insert and Replace: a node added, or a visited node exchanged for an unvisited one."""

# ruff: noqa: N803, N806  (C and R are the cost matrix and reward vector, as in the paper)
from __future__ import annotations

import math

import numpy as np
from numba import njit

from figop_opt.heuristics._kernels.evaluate import (
    arc_in,
    eval_from,
    fval,
    greater,
    halted,
    least_added,
    lesser,
    powa,
    prefix,
    shift_prepare,
    shifted_sum,
)
from figop_opt.heuristics._kernels.layout import (
    CONSTANT,
    EPS,
    FULL_SUM_MARGIN,
    GRANULAR_LENGTH,
    I_KIND,
    I_METRIC,
    I_ROOT,
    I_TAIL,
    P_ALPHA,
    P_LIMIT,
    P_TAIL_REWARD,
)


@njit(cache=True, nogil=True)
def insert(seq, k, used, B, D):  # type: ignore[no-untyped-def]
    """Insert unvisited nodes while one gains (:func:`insert_from` knowing no bound on
    their added costs).  Returns the new length."""
    C, _, _, _, _ = D
    lowest = np.full(C.shape[0], -np.inf)
    return insert_from(seq, k, used, B, D, lowest)


@njit(cache=True, nogil=True)
def insert_from(seq, k, used, B, D, lowest):  # type: ignore[no-untyped-def]
    """Insert unvisited nodes while one gains: each time the (node, position) of the
    largest augmented-objective gain per unit of added cost (on a tie, the first in
    node-then-position order).  Returns the new length.

    ``lowest[u]`` bounds ``u``'s added cost at every position of ``seq[0:k]`` from
    below (-inf: no bound), each computed as :func:`arc_in` does; it is updated in
    place as positions are seen and split (positions only split, so it stays a bound,
    and a scan that sees them all makes it their minimum).  A node that does not fit
    even at that cost fits nowhere and is skipped without a scan.

    A candidate is scored only if its added cost fits the budget and the gain it could
    at most bring can beat the best ratio so far.  That gain is first bounded by the
    node's reward at the arrival of the node before the position (``F`` there is
    computed once per position: costs are non-negative and ``F`` never rises, so once
    that bound is gone no later position can bring a gain), then by its reward at its
    own arrival (the nodes after it, arriving later, only lose).
    """
    _, _, _, arr, objp = B
    C, R, pen, par, ip = D
    n = C.shape[0]
    kind, root, tail = ip[I_KIND], ip[I_ROOT], ip[I_TAIL]
    limit = par[P_LIMIT]
    alpha = par[P_ALPHA]
    f_at = np.empty(seq.shape[0] + 1, dtype=np.float64)
    # Per position: the node before, the node after (-1: none) and the arc between.
    before = np.empty(seq.shape[0] + 1, dtype=np.int64)
    after = np.empty(seq.shape[0] + 1, dtype=np.int64)
    base = np.empty(seq.shape[0] + 1, dtype=np.float64)
    ex = np.empty(seq.shape[0], dtype=np.float64)
    rs = np.empty(seq.shape[0], dtype=np.float64)
    safe = limit - FULL_SUM_MARGIN * (1.0 + abs(limit))
    frontloaded = kind != CONSTANT
    while not halted(ip):
        obj, cost, _ = prefix(seq, k, D, arr, objp)
        tol = EPS * (1.0 + abs(obj))
        ctol = EPS * (1.0 + cost)
        for p in range(k + 1):
            f_at[p] = fval(0.0 if p == 0 else arr[p - 1], par, kind)
            before[p] = root if p == 0 else seq[p - 1]
            after[p] = seq[p] if p < k else tail
            base[p] = C[before[p], after[p]] if after[p] >= 0 else 0.0
        fast = shift_prepare(seq, k, arr, R, par, kind, ex, rs)
        best_ratio = -1.0
        best_u = -1
        best_p = -1
        for u in range(n):
            if used[u] or R[u] <= 0.0 or cost + lowest[u] > limit:
                continue
            if (
                lowest[u] >= 0.0
                and (R[u] * f_at[0] - pen[u]) / powa(greater(lowest[u], ctol), alpha) <= best_ratio
            ):
                continue  # its gain per added cost at any position is bounded by this
            least = np.inf
            for p in range(k + 1):
                ub = R[u] * f_at[p] - pen[u]
                if ub <= tol:
                    least = lowest[u]  # not every position seen
                    break  # F never rises along the path: no later position gains more
                prev = before[p]
                nxt = after[p]
                d = C[prev, u] + C[u, nxt] - base[p] if nxt >= 0 else C[prev, u]  # arc_in
                least = lesser(least, d)
                if cost + d > limit:
                    continue
                if d >= 0.0 and ub / powa(greater(d, ctol), alpha) <= best_ratio:
                    continue
                c = cost + d
                o = obj + R[u]  # F = 1: the gain is the reward
                if frontloaded:  # the node's own gain at its arrival bounds the move's
                    ub = R[u] * fval(arr[p - 1] + C[prev, u] if p else C[prev, u], par, kind)
                    ub -= pen[u]
                    o = np.nan
                if frontloaded and (
                    ub <= tol or (d >= 0.0 and ub / powa(greater(d, ctol), alpha) <= best_ratio)
                ):
                    continue
                if frontloaded and fast and c <= safe:  # later nodes shifted by d, no exp each
                    o = (objp[p - 1] if p > 0 else 0.0) + ub + pen[u]
                    o += shifted_sum(seq, p, k, (ex, rs), objp, D, kind, d) if p < k else 0.0
                    o += par[P_TAIL_REWARD] * fval(c, par, kind) if tail >= 0 else 0.0
                ok = True
                if math.isnan(o):  # no shifted evaluation: in full
                    ok, o, c = eval_inserted(seq, k, p, u, B, D)
                if not ok:
                    continue
                gain = o - pen[u] - obj
                if gain <= tol:
                    continue
                ratio = gain / powa(greater(c - cost, ctol), alpha)
                if ratio > best_ratio:
                    best_ratio = ratio
                    best_u = u
                    best_p = p
            lowest[u] = least
        if best_u < 0:
            return k
        prev = before[best_p]
        nxt = after[best_p]
        for t in range(k, best_p, -1):
            seq[t] = seq[t - 1]
        seq[best_p] = best_u
        used[best_u] = True
        k += 1
        # The position split in two: the bound takes in the two new ones.
        for u in range(n):
            if lowest[u] > -np.inf:
                d1 = C[prev, u] + C[u, best_u] - C[prev, best_u]
                d2 = C[best_u, u] + C[u, nxt] - C[best_u, nxt] if nxt >= 0 else C[best_u, u]
                lowest[u] = lesser(lesser(lowest[u], d1), d2)
    return k


@njit(cache=True, nogil=True)
def eval_inserted(seq, k, p, u, B, D):  # type: ignore[no-untyped-def]
    """Evaluate ``seq[0:k]`` with ``u`` inserted before position ``p``, built in ``B``'s
    candidate buffer: (feasible, objective, total cost) as :func:`eval_from` gives."""
    cand, _, _, arr, objp = B
    cand[p] = u
    for t in range(p, k):
        cand[t + 1] = seq[t]
    return eval_from(cand, p, k + 1, seq, arr, objp, D)


@njit(cache=True, nogil=True)
def replaced(seq, k, move, costs, shift, arr, objp, D):  # type: ignore[no-untyped-def]
    """The objective of ``seq[0:k]`` with ``seq[q]`` removed (which changes the cost by
    ``d_rem``) and ``u`` put at position ``p`` of what is left, after ``prev`` (adding
    ``d_ins``), for a total cost ``c`` (``move``: ``(q, u, p, prev)``; ``costs``: ``(c,
    d_rem, d_ins)``), by the shifted evaluation (``shift``, see :func:`shift_prepare`);
    NaN when a delay is out of its range.  The nodes between the two changes arrive
    later by one of them, those after both by their sum."""
    q, u, p, prev = move
    c, d_rem, d_ins = costs
    C, R, _, par, ip = D
    kind, tail = ip[I_KIND], ip[I_TAIL]
    if p <= q:
        a_u = (arr[p - 1] if p > 0 else 0.0) + C[prev, u]
        o = (objp[p - 1] if p > 0 else 0.0) + R[u] * fval(a_u, par, kind)
        if p < q:
            o += shifted_sum(seq, p, q, shift, objp, D, kind, d_ins)
        lo = q + 1
    else:
        before = objp[q - 1] if q > 0 else 0.0
        o = before + shifted_sum(seq, q + 1, p + 1, shift, objp, D, kind, d_rem)
        o += R[u] * fval(arr[p] + d_rem + C[prev, u], par, kind)
        lo = p + 1
    if lo < k:
        o += shifted_sum(seq, lo, k, shift, objp, D, kind, d_rem + d_ins)
    if tail >= 0:
        o += par[P_TAIL_REWARD] * fval(c, par, kind)
    return o


@njit(cache=True, nogil=True, inline="always")
def without(seq, k, q, rem):  # type: ignore[no-untyped-def]
    """``rem[0:k-1]``: ``seq[0:k]`` without position ``q``."""
    r = 0
    for t in range(k):
        if t != q:
            rem[r] = seq[t]
            r += 1


@njit(cache=True, nogil=True, inline="always")
def put_in(rem, k, p, u, out, lo):  # type: ignore[no-untyped-def]
    """``out[lo:k]``: the ``k - 1`` nodes of ``rem`` with ``u`` at position ``p``, from
    position ``lo`` on (``out[0:lo]`` is the caller's, equal to ``rem``'s)."""
    for t in range(lo, p):
        out[t] = rem[t]
    out[p] = u
    for t in range(p, k - 1):
        out[t + 1] = rem[t]


@njit(cache=True, nogil=True, inline="always")
def replaced_in_full(seq, k, q, u, p, B, D):  # type: ignore[no-untyped-def]
    """The objective of ``seq`` with position ``q`` replaced by ``u`` at position ``p``
    of what is left (``rem``), summed from the first position it changes; NaN when it
    does not fit the budget."""
    cand, rem, _, arr, objp = B
    s = min(p, q)
    put_in(rem, k, p, u, cand, s)
    ok, o, _ = eval_from(cand, s, k, seq, arr, objp, D)
    return o if ok else np.nan


@njit(cache=True, nogil=True, inline="always")
def marked(mark, near, u, granular, on):  # type: ignore[no-untyped-def]
    """Set (``on``) or clear the marks of ``u``'s nearest nodes, when ``granular``."""
    if granular:
        for t in range(near.shape[1]):
            mark[near[u, t]] = on


@njit(cache=True, nogil=True, inline="always")
def best_place(seq, k, qu, bar, aux, B, D):  # type: ignore[no-untyped-def]
    """The best position of ``u`` in ``rem`` (the path without its node at ``q``;
    ``qu``: ``(q, u)``) and the gain there, if it beats the best so far; else
    ``(best_gain, -1)``.  ``bar``: the path's objective and cost, the removal's cost
    change, the bound on the gain less ``u``'s reward (see :func:`replace_in`), the best
    gain so far, whether the shifted evaluation may score it, and whether the bound
    holds; ``aux``: F at each arrival of ``rem``, the shifted evaluation's arrays, the
    cost below which it may score, and with ``granular`` the nodes ``u`` may go next
    to (``mark``)."""
    _, rem, _, arr, objp = B
    C, R, pen, par, ip = D
    kind, root, tail = ip[I_KIND], ip[I_ROOT], ip[I_TAIL]
    limit = par[P_LIMIT]
    q, u = qu
    obj, cost, d_rem, top, best_gain, fast, bounded = bar
    fb, ex, rs, safe, mark, granular = aux
    v = seq[q]
    best_p = -1
    for p in range(k):
        if bounded and top + R[u] * fb[p] <= best_gain:
            break  # see replace_in's docstring: no later position gains more either
        prev = root if p == 0 else rem[p - 1]
        nxt = rem[p] if p < k - 1 else tail
        if granular and not (mark[prev] or mark[nxt]):
            continue
        d_ins = arc_in(C, prev, u, nxt)
        c = cost + d_rem + d_ins
        if c > limit:
            continue
        if kind == CONSTANT:
            o = obj - R[v] + R[u]
        else:
            o = np.nan
            if fast and c <= safe:
                o = replaced(seq, k, (q, u, p, prev), (c, d_rem, d_ins), (ex, rs), arr, objp, D)
            if math.isnan(o):  # no shifted evaluation
                o = replaced_in_full(seq, k, q, u, p, B, D)
                if math.isnan(o):
                    continue
        gain = o - pen[u] + pen[v] - obj
        if gain > best_gain:
            best_gain = gain
            best_p = p
        if kind == CONSTANT:
            break  # a later position has the same gain, so it is not taken
    return best_gain, best_p


@njit(cache=True, nogil=True)
def replace(seq, k, used, B, D, cap):  # type: ignore[no-untyped-def]
    """Replace a visited node by an unvisited one (at its best position) while that
    raises the augmented objective; each time the best such exchange (see
    :func:`replace_in`).  Returns the number of exchanges made (at most ``cap``)."""
    return replace_in(
        seq, k, used, B, D, cap, (False, np.zeros(0, dtype=np.bool_)),
        np.zeros((0, 0), dtype=np.int64),
    )  # fmt: skip


@njit(cache=True, nogil=True)
def replace_in(seq, k, used, B, D, cap, narrowing, near):  # type: ignore[no-untyped-def]
    """Replace a visited node by an unvisited one (at its best position) while that
    raises the augmented objective; each time the best such exchange.

    A candidate is scored only if its total cost, known from the four or six arcs it
    changes, fits the budget, and, with the triangle inequality, only if it can beat
    the best exchange so far: putting ``u`` into what is left without the removed node
    delays no node there, and ``u`` arrives no earlier than the node before it, so the
    objective is at most that of what is left plus ``u``'s reward at that node's
    arrival, which never rises along the path.  With a constant ``F`` the gain is the
    same at every position, so only the first that fits is looked for.

    With ``narrow`` (``narrowing``: ``(narrow, focus)``), the first scan removes only
    the visited nodes that ``focus`` marks (see :func:`local_search`: the gain of
    removing any other is what it was when the same scan found nothing).  On a path of
    at least :data:`GRANULAR_LENGTH` nodes, ``u`` goes only next to one of its nearest
    nodes ``near[u]`` (when ``near`` has rows).  Returns the number of exchanges made
    (at most ``cap``).
    """
    narrow, focus = narrowing
    _, rem, _, arr, objp = B
    C, R, pen, par, ip = D
    n = C.shape[0]
    kind, root, tail = ip[I_KIND], ip[I_ROOT], ip[I_TAIL]
    limit = par[P_LIMIT]
    safe = limit - FULL_SUM_MARGIN * (1.0 + abs(limit))
    ex = np.empty(seq.shape[0], dtype=np.float64)
    rs = np.empty(seq.shape[0], dtype=np.float64)
    bounded = kind != CONSTANT and ip[I_METRIC] == 1
    ra = np.empty(seq.shape[0], dtype=np.float64)
    ro = np.empty(seq.shape[0], dtype=np.float64)
    fb = np.empty(seq.shape[0], dtype=np.float64)
    lowest = np.empty(n, dtype=np.float64)
    mark = np.zeros(n + 1, dtype=np.bool_)  # u's nearest nodes, and -1 (a free end)
    o_rem = 0.0
    moves = 0
    while moves < cap:
        granular = near.shape[0] > 0 and k >= GRANULAR_LENGTH
        obj, cost, _ = prefix(seq, k, D, arr, objp)
        least_added(seq, k, used, C, R, root, tail, lowest)
        fast = shift_prepare(seq, k, arr, R, par, kind, ex, rs)
        tol = EPS * (1.0 + abs(obj))
        slack = 1e-9 * (1.0 + abs(obj))  # far above rounding and the metric check's tolerance
        best_gain = tol
        best_q = -1
        best_u = -1
        best_p = -1
        for q in range(k):
            if halted(ip):
                break  # the best exchange found so far is still made
            v = seq[q]
            if narrow and not focus[v]:
                continue
            a = root if q == 0 else seq[q - 1]
            b = seq[q + 1] if q + 1 < k else tail
            d_rem = -arc_in(C, a, v, b)
            without(seq, k, q, rem)
            if bounded:
                # What is left without seq[q]: its objective, and F at each arrival.
                o_rem = prefix(rem, k - 1, D, ra, ro)[0]
                for p in range(k):
                    fb[p] = fval(0.0 if p == 0 else ra[p - 1], par, kind)
            left = cost + d_rem
            for u in range(n):
                if used[u] or R[u] <= 0.0:
                    continue
                if kind == CONSTANT and R[u] - pen[u] + pen[v] - R[v] <= best_gain:
                    continue  # the gain is the same at every position
                # The positions left are the path's but the two around seq[q], which
                # become the one from a to b: if u fits at none, skip it.
                if left + lesser(lowest[u], arc_in(C, a, u, b)) > limit:
                    continue
                top = o_rem - pen[u] + pen[v] - obj + slack
                bar = (obj, cost, d_rem, top, best_gain, fast, bounded)
                marked(mark, near, u, granular, True)
                gain, p = best_place(seq, k, (q, u), bar, (fb, ex, rs, safe, mark, granular), B, D)
                marked(mark, near, u, granular, False)
                if p >= 0:
                    best_gain = gain
                    best_q = q
                    best_u = u
                    best_p = p
        if best_q < 0:
            return moves
        v = seq[best_q]
        without(seq, k, best_q, rem)
        put_in(rem, k, best_p, best_u, seq, 0)
        used[v] = False
        used[best_u] = True
        moves += 1
        narrow = False
        if halted(ip):
            break
    return moves
