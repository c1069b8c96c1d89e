"""Evaluation: F, the halt flag, a path's prefix sums and a candidate's objective, and the
shifted evaluation that Insert and Replace score most candidates by."""

# ruff: noqa: N803, N806  (C and R are the cost matrix and reward vector, as in the paper)
from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.core import types
from numba.extending import intrinsic

from figop_opt.heuristics._kernels.layout import (
    CONSTANT,
    EPS,
    EXPONENTIAL,
    I_HALT,
    I_KIND,
    I_ROOT,
    I_TAIL,
    LOGISTIC,
    P_F0,
    P_F1,
    P_F2,
    P_LIMIT,
    P_TAIL_REWARD,
    SHIFT_EXP,
)


@njit(cache=True, nogil=True, inline="always")
def fval(a: float, par: np.ndarray, kind: int) -> float:
    """F(a) for the frontload kind; the same formulas as :mod:`figop_opt.frontload`."""
    if kind == CONSTANT:
        return 1.0
    if kind == LOGISTIC:
        x = (a - par[P_F1]) / par[P_F2]
        if x >= 0.0:
            e = math.exp(-x)
            return float(1.0 + par[P_F0] * e / (1.0 + e))
        return float(1.0 + par[P_F0] / (1.0 + math.exp(x)))
    return math.exp(min(float(par[P_F0]) * a, 709.0))


@njit(cache=True, nogil=True, inline="always")
def lesser(a, b):  # type: ignore[no-untyped-def]
    """``min(a, b)`` as numba's ``min`` computes it (``b`` only when ``b < a``), inlined:
    the builtin is a call in the hot loops."""
    return b if b < a else a


@njit(cache=True, nogil=True, inline="always")
def greater(a, b):  # type: ignore[no-untyped-def]
    """``max(a, b)`` as numba's ``max`` computes it (``b`` only when ``b > a``), inlined."""
    return b if b > a else a


@intrinsic
def _halt_flag(typingctx, ip):  # type: ignore[no-untyped-def]
    """``ip[I_HALT]`` read as an atomic (monotonic) load: a plain read may be hoisted
    out of a loop that writes no memory (the triangle check was), and then a flag set
    by another thread is never seen."""
    sig = types.int64(ip)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        ptr = builder.gep(ary.data, [context.get_constant(types.intp, I_HALT)])
        return builder.load_atomic(ptr, "monotonic", 8)

    return sig, codegen


@njit(cache=True, nogil=True, inline="always")
def halted(ip):  # type: ignore[no-untyped-def]
    """Whether the halt flag of ``ip`` is set.  The kernels ask between whole moves (and
    between the trials of a compound move), so a set flag never leaves a half-made move."""
    return _halt_flag(ip) != 0  # type: ignore[call-arg]  # numba passes the typing context


@njit(cache=True, nogil=True)
def prefix(seq, k, D, arr, objp):  # type: ignore[no-untyped-def]
    """Fill the prefix arrays of ``seq[0:k]``; return (objective, total cost, feasible)."""
    C, R, _, par, ip = D
    kind, root, tail = ip[I_KIND], ip[I_ROOT], ip[I_TAIL]
    a = 0.0
    obj = 0.0
    prev = root
    for t in range(k):
        v = seq[t]
        a += C[prev, v]
        obj += R[v] * fval(a, par, kind)
        arr[t] = a
        objp[t] = obj
        prev = v
    if tail >= 0:
        a += C[prev, tail]
        obj += par[P_TAIL_REWARD] * fval(a, par, kind)
    return obj, a, a <= par[P_LIMIT]


@njit(cache=True, nogil=True)
def eval_from(cand, p, m, seq, arr, objp, D):  # type: ignore[no-untyped-def]
    """Evaluate ``cand[0:m]``, equal to ``seq`` before position ``p``.

    Returns (feasible, objective, total cost); stops early once over the budget (costs
    are non-negative, so arrival costs only grow).
    """
    C, R, _, par, ip = D
    kind, root, tail = ip[I_KIND], ip[I_ROOT], ip[I_TAIL]
    limit = par[P_LIMIT]
    if p == 0:
        a = 0.0
        obj = 0.0
        prev = root
    else:
        a = arr[p - 1]
        obj = objp[p - 1]
        prev = seq[p - 1]
    for t in range(p, m):
        v = cand[t]
        a += C[prev, v]
        if a > limit:
            return False, 0.0, a
        obj += R[v] * fval(a, par, kind)
        prev = v
    if tail >= 0:
        a += C[prev, tail]
        if a > limit:
            return False, 0.0, a
        obj += par[P_TAIL_REWARD] * fval(a, par, kind)
    return True, obj, a


@njit(cache=True, nogil=True, inline="always")
def better(obj1, cost1, obj0, cost0):  # type: ignore[no-untyped-def]
    tol = EPS * (1.0 + abs(obj0))
    if obj1 > obj0 + tol:
        return True
    return obj1 >= obj0 and cost1 < cost0 - EPS * (1.0 + cost0)


@njit(cache=True, nogil=True)
def arc_sums(seq, k, C, root, fw, bw):  # type: ignore[no-untyped-def]
    """Prefix sums of the arcs along root, seq[0:k]: ``fw[t]`` forward, ``bw[t]`` the
    same arcs reversed, both over the first ``t`` arcs (so a segment's cost either way
    is a difference of two entries)."""
    fw[0] = 0.0
    bw[0] = 0.0
    prev = root
    for t in range(1, k + 1):
        v = seq[t - 1]
        fw[t] = fw[t - 1] + C[prev, v]
        bw[t] = bw[t - 1] + C[v, prev]
        prev = v


@njit(cache=True, nogil=True, inline="always")
def link(C, u, v):  # type: ignore[no-untyped-def]
    """Cost of the arc u -> v, 0 when there is nothing after u (v = -1)."""
    return C[u, v] if v >= 0 else 0.0


@njit(cache=True, nogil=True, inline="always")
def arc_in(C, prev, u, nxt):  # type: ignore[no-untyped-def]
    """Added cost of putting ``u`` between ``prev`` and ``nxt`` (-1: nothing after)."""
    if nxt < 0:
        return C[prev, u]
    return C[prev, u] + C[u, nxt] - C[prev, nxt]


@njit(cache=True, nogil=True)
def is_metric(C, ip):  # type: ignore[no-untyped-def]
    """Whether ``C`` obeys the triangle inequality ``C[i, k] <= C[i, j] + C[j, k]`` (to
    a relative 1e-12); stops at the first violation.  False, too, once the halt flag of
    ``ip`` is set (checked once a row): the check is O(n^3) and only serves a pruning
    bound, so a caller may cut it short and lose nothing but that bound."""
    n = C.shape[0]
    for i in range(n):
        if halted(ip):
            return False
        ci = C[i]
        for j in range(n):
            cij = C[i, j]
            cj = C[j]
            # Counted without a branch, so that the loop over k is vectorised.
            bad = 0
            for k in range(n):
                bad += ci[k] > (cij + cj[k]) * (1.0 + 1e-12) + 1e-12
            if bad:
                return False
    return True


@njit(cache=True, nogil=True)
def shift_prepare(seq, k, arr, R, par, kind, ex, rs):  # type: ignore[no-untyped-def]
    """Prepare the *shifted* evaluation of ``seq[0:k]`` (see :func:`shifted_sum`).

    A move that inserts a node before position ``p`` delays every later node by the
    same added cost ``d``.  With the logistic F, ``R F(a + d) = R + R k1 / (1 + e E)``
    with ``e = exp((a - k2) / k3)`` fixed per node and ``E = exp(d / k3)`` per move, so
    the later nodes cost a division each instead of an exponential.  Fills ``ex`` (the
    ``e`` of each node) and ``rs`` (``R k1``); returns False when an exponent is out of
    :data:`SHIFT_EXP` (the caller then evaluates in full).  The exponential F needs no
    arrays: a delay scales the whole suffix by ``exp(rate d)``.
    """
    if kind != LOGISTIC:
        return kind == EXPONENTIAL
    k1, k2, k3 = par[P_F0], par[P_F1], par[P_F2]
    for t in range(k):
        x = (arr[t] - k2) / k3
        if abs(x) > SHIFT_EXP:
            return False
        ex[t] = math.exp(x)
        rs[t] = R[seq[t]] * k1
    return True


@njit(cache=True, nogil=True, inline="always")
def shifted_sum(seq, lo, hi, shift, objp, D, kind, d):  # type: ignore[no-untyped-def]
    """The objective of ``seq[lo:hi]`` when each of those nodes arrives ``d`` later than
    in the prepared arrays (``shift``: the ``ex`` and ``rs`` of :func:`shift_prepare`);
    NaN when ``d`` is out of range."""
    ex, rs = shift
    _, R, _, par, _ = D
    if kind == EXPONENTIAL:
        x = par[P_F0] * d
        if abs(x) > SHIFT_EXP:
            return np.nan
        return (objp[hi - 1] - (objp[lo - 1] if lo > 0 else 0.0)) * math.exp(x)
    x = d / par[P_F2]
    if abs(x) > SHIFT_EXP:
        return np.nan
    e = math.exp(x)
    s = 0.0
    for t in range(lo, hi):
        s += R[seq[t]] + rs[t] / (1.0 + ex[t] * e)
    return s


@njit(cache=True, nogil=True, inline="always")
def powa(x, alpha):  # type: ignore[no-untyped-def]
    """``x ** alpha`` for ``x > 0``, without a call to ``pow`` for the exponents that
    the constructions use (0, 1/2, 1, 3/2, 2): Insert asks this of every candidate."""
    if alpha == 1.0:
        return x
    if alpha == 0.0:
        return 1.0
    if alpha == 2.0:
        return x * x
    if alpha == 0.5:
        return math.sqrt(x)
    if alpha == 1.5:
        return x * math.sqrt(x)
    return x**alpha


@njit(cache=True, nogil=True)
def least_added(seq, k, used, C, R, root, tail, out):  # type: ignore[no-untyped-def]
    """``out[u]``: the least added cost (:func:`arc_in`) of each unvisited node ``u``
    over the positions of ``seq[0:k]`` (inf for the others).  A path that keeps some of
    these positions and adds others bounds its own from below by the minimum of this
    and the added ones, each computed the same way, so a node that fits at none of
    them is skipped without a scan."""
    n = C.shape[0]
    for u in range(n):
        out[u] = np.inf
        if used[u] or R[u] <= 0.0:
            continue
        least = np.inf
        for p in range(k + 1):
            prev = root if p == 0 else seq[p - 1]
            nxt = seq[p] if p < k else tail
            least = lesser(least, arc_in(C, prev, u, nxt))
        out[u] = least


@njit(cache=True, nogil=True, inline="always")
def penalty_of(pen, seq, k):  # type: ignore[no-untyped-def]
    """The summed GLS penalty of the nodes ``seq[0:k]``."""
    total = 0.0
    for t in range(k):
        total += pen[seq[t]]
    return total


@njit(cache=True, nogil=True, inline="always")
def mark_used(used, old, m, seq, k):  # type: ignore[no-untyped-def]
    """Undo a trial's marks: ``old[0:m]`` unused, then ``seq[0:k]`` used again."""
    for t in range(m):
        used[old[t]] = False
    for t in range(k):
        used[seq[t]] = True


@njit(cache=True, nogil=True, inline="always")
def copy_part(dst, src, lo, hi):  # type: ignore[no-untyped-def]
    """``dst[lo:hi] = src[lo:hi]``, as a loop the compiler keeps in place."""
    for t in range(lo, hi):
        dst[t] = src[t]


@njit(cache=True, nogil=True, inline="always")
def reverse_into(dst, src, i, j):  # type: ignore[no-untyped-def]
    """``dst[i..j]``: ``src[i..j]`` reversed (both ends included)."""
    for t in range(i, j + 1):
        dst[t] = src[j - (t - i)]


@njit(cache=True, nogil=True, inline="always")
def cut_out(seq, k, q, seg, out):  # type: ignore[no-untyped-def]
    """``out``: ``seq[0:k]`` without the run ``seq[q:q+seg]``; returns its length."""
    m = 0
    for t in range(k):
        if t < q or t >= q + seg:
            out[m] = seq[t]
            m += 1
    return m
