"""The order moves: 2-opt, or-opt and the two Swaps (the visited set kept)."""

# ruff: noqa: N803, N806  (C and R are the cost matrix and reward vector, as in the paper)
from __future__ import annotations

import numpy as np
from numba import njit

from figop_opt.heuristics._kernels.evaluate import (
    arc_sums,
    better,
    copy_part,
    eval_from,
    greater,
    halted,
    lesser,
    link,
    prefix,
    reverse_into,
)
from figop_opt.heuristics._kernels.layout import CONSTANT, EPS, I_KIND, I_ROOT, I_TAIL, P_LIMIT


@njit(cache=True, nogil=True, inline="always")
def reversed_better(seq, k, ij, obj, cost, B, D):  # type: ignore[no-untyped-def]
    """Whether ``seq[0:k]`` with ``seq[i..j]`` reversed (``ij``) is better than the path's
    ``(obj, cost)``, evaluated from ``i``; the candidate is left in ``cand``."""
    cand, _, _, arr, objp = B
    i, j = ij
    reverse_into(cand, seq, i, j)
    copy_part(cand, seq, j + 1, k)
    ok, o, c = eval_from(cand, i, k, seq, arr, objp, D)
    return ok and better(o, c, obj, cost)


@njit(cache=True, nogil=True)
def two_opt(seq, k, B, D, cap, lo=0):  # type: ignore[no-untyped-def]
    """Reverse segments ``seq[i..j]`` while that improves (first improvement).

    The new total cost comes from four arcs and the segment's reversed cost in O(1);
    over-budget candidates are skipped, and when F is constant the cost decides alone,
    so only the others are evaluated from ``i`` on.  Only positions from ``lo`` on
    change.  Returns the number of moves made (at most ``cap``).
    """
    cand, _, _, arr, objp = B
    C, _, _, par, ip = D
    kind, root, tail = ip[I_KIND], ip[I_ROOT], ip[I_TAIL]
    limit = par[P_LIMIT]
    fw = np.empty(k + 1)
    bw = np.empty(k + 1)
    obj, cost, _ = prefix(seq, k, D, arr, objp)
    arc_sums(seq, k, C, root, fw, bw)
    moves = 0
    improved = True
    while improved and moves < cap and not halted(ip):
        improved = False
        for i in range(lo, k - 1):
            before = root if i == 0 else seq[i - 1]
            for j in range(i + 1, k):
                after = seq[j + 1] if j + 1 < k else tail
                c = (
                    cost
                    - C[before, seq[i]] - (fw[j + 1] - fw[i + 1]) - link(C, seq[j], after)
                    + C[before, seq[j]] + (bw[j + 1] - bw[i + 1]) + link(C, seq[i], after)
                )  # fmt: skip
                if c > limit:
                    continue
                if kind == CONSTANT and not c < cost - EPS * (1.0 + cost):
                    continue
                if kind != CONSTANT and not reversed_better(seq, k, (i, j), obj, cost, B, D):
                    continue
                reverse_into(cand, seq, i, j)
                copy_part(seq, cand, i, j + 1)
                obj, cost, _ = prefix(seq, k, D, arr, objp)
                arc_sums(seq, k, C, root, fw, bw)
                moves += 1
                improved = True
    return moves


@njit(cache=True, nogil=True)
def or_opt(seq, k, B, D, max_len, cap, lo=0):  # type: ignore[no-untyped-def]
    """Move a segment of 1 to ``max_len`` nodes elsewhere, forward or reversed.

    Total costs in O(1) as in :func:`two_opt`.  After a move the scan goes on with
    the next segment start.  Only positions from ``lo`` on change.  Returns the number
    of moves made (at most ``cap``).
    """
    cand, rem, _, arr, objp = B
    C, _, _, par, ip = D
    kind, root, tail = ip[I_KIND], ip[I_ROOT], ip[I_TAIL]
    limit = par[P_LIMIT]
    fw = np.empty(k + 1)
    bw = np.empty(k + 1)
    obj, cost, _ = prefix(seq, k, D, arr, objp)
    arc_sums(seq, k, C, root, fw, bw)
    ctol = EPS * (1.0 + cost)
    moves = 0
    improved = True
    last = min(max_len, k - 1)
    while improved and moves < cap and not halted(ip):
        improved = False
        # One cursor over (segment length, start): each length scans the starts from lo.
        seg = 1
        i = lo
        while seg <= last:
            if i >= k - seg + 1 or moves >= cap:
                seg += 1
                i = lo
                continue
            xa = seq[i]
            xb = seq[i + seg - 1]
            y0 = root if i == 0 else seq[i - 1]
            z0 = seq[i + seg] if i + seg < k else tail
            inner_f = fw[i + seg] - fw[i + 1]
            inner_b = bw[i + seg] - bw[i + 1]
            rem_cost = cost - C[y0, xa] - inner_f - link(C, xb, z0) + link(C, y0, z0)
            r = 0
            for t in range(k):
                if t < i or t >= i + seg:
                    rem[r] = seq[t]
                    r += 1
            # Each place j of what is left, forward then (for 2 nodes or more) reversed.
            ways = 2 if seg > 1 else 1
            for jr in range((k - seg + 1 - lo) * ways):
                j = lo + jr // ways
                rev = jr % ways
                if j == i and rev == 0:
                    continue
                y = root if j == 0 else rem[j - 1]
                z = rem[j] if j < k - seg else tail
                if rev:
                    add = C[y, xb] + inner_b + link(C, xa, z)
                else:
                    add = C[y, xa] + inner_f + link(C, xb, z)
                c = rem_cost + add - link(C, y, z)
                if c > limit or (kind == CONSTANT and not c < cost - ctol):
                    continue
                p = lesser(i, j)
                for t in range(p, j):
                    cand[t] = rem[t]
                for s in range(seg):
                    cand[j + s] = seq[i + seg - 1 - s] if rev else seq[i + s]
                for t in range(j, k - seg):
                    cand[t + seg] = rem[t]
                ok = True
                if kind != 0:
                    ok, o, c = eval_from(cand, p, k, seq, arr, objp, D)
                    ok = ok and better(o, c, obj, cost)
                if not ok:
                    continue
                for t in range(p, k):
                    seq[t] = cand[t]
                obj, cost, _ = prefix(seq, k, D, arr, objp)
                arc_sums(seq, k, C, root, fw, bw)
                ctol = EPS * (1.0 + cost)
                moves += 1
                improved = True
                break
            i += 1
    return moves


@njit(cache=True, nogil=True, inline="always")
def swap_delta(seq, k, C, root, tail, i, j):  # type: ignore[no-untyped-def]
    """The change of the total cost when the visited nodes at positions ``i < j``
    change places (the arcs between them keep their direction)."""
    a = root if i == 0 else seq[i - 1]
    x = seq[i]
    y = seq[j]
    d = seq[j + 1] if j + 1 < k else tail
    if j == i + 1:
        old = C[a, x] + C[x, y] + link(C, y, d)
        new = C[a, y] + C[y, x] + link(C, x, d)
    else:
        b = seq[i + 1]
        c = seq[j - 1]
        old = C[a, x] + C[x, b] + C[c, y] + link(C, y, d)
        new = C[a, y] + C[y, b] + C[c, x] + link(C, x, d)
    return new - old


@njit(cache=True, nogil=True)
def swap(seq, k, B, D, backward, cap):  # type: ignore[no-untyped-def]
    """Exchange the positions of two visited nodes while that improves.

    Forward: ``i`` from the front, ``j`` after it.  Backward: ``i`` from the back, ``j``
    before it, so that a high-gain node late in the path is tried at earlier positions
    first (frontloading); an exchange that keeps the objective is made only if it cuts
    the total cost.  Returns the number of moves made (at most ``cap``).
    """
    cand, _, _, arr, objp = B
    C, _, _, par, ip = D
    root, tail = ip[I_ROOT], ip[I_TAIL]
    # The exchange's cost from the arcs it changes decides only what is over the budget
    # by far more than rounding; the rest is evaluated in full.
    over = par[P_LIMIT] + 1e-9 * (1.0 + abs(par[P_LIMIT]))
    obj, cost, _ = prefix(seq, k, D, arr, objp)
    moves = 0
    improved = True
    while improved and moves < cap and not halted(ip):
        improved = False
        for ii in range(k):
            i = k - 1 - ii if backward else ii
            for jj in range(k - 1 - ii):
                j = i - 1 - jj if backward else i + 1 + jj
                p = lesser(i, j)
                if cost + swap_delta(seq, k, C, root, tail, p, greater(i, j)) > over:
                    continue
                for t in range(p, k):
                    cand[t] = seq[t]
                cand[i] = seq[j]
                cand[j] = seq[i]
                ok, o, c = eval_from(cand, p, k, seq, arr, objp, D)
                if ok and better(o, c, obj, cost):
                    seq[i], seq[j] = seq[j], seq[i]
                    obj, cost, _ = prefix(seq, k, D, arr, objp)
                    moves += 1
                    improved = True
    return moves


@njit(cache=True, nogil=True)
def order_moves(seq, k, B, D, or_len, cap):  # type: ignore[no-untyped-def]
    """2-opt, or-opt, Swap and BackwardSwap once each under the true F."""
    two_opt(seq, k, B, D, cap)
    or_opt(seq, k, B, D, or_len, cap)
    swap(seq, k, B, D, False, cap)
    swap(seq, k, B, D, True, cap)
