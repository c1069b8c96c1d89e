"""Compiled (numba) move kernels of FIG-GLS.

A solution is ``seq[0:k]``: the visited nodes in order, without the root and without
the path's *tail* (the fixed end, or the root again for a closed tour; none for a free
end).  Every move builds a candidate in a scratch buffer and evaluates it from the first
position it changes, starting from the prefix arrays of the current solution
(``arr[i]``: arrival cost at ``seq[i]``; ``objp[i]``: objective collected up to and
including ``seq[i]``), so a move costs the length of the changed suffix, not the path.

Problem data are passed as one tuple ``D`` (:data:`DATA`): ``C`` (costs), ``R``
(rewards), ``pen`` (the guided local search penalty of each node, in objective units),
``par`` (float parameters, see :data:`PAR`) and ``ip`` (integer parameters, see
:data:`IP`).  Arrival costs are summed
in path order, as the evaluator sums them, so a candidate accepted here has the
evaluator's total cost; the driver still re-evaluates the final path.  Insert and
Replace score most candidates from the delay the move gives the later nodes
(:func:`shift_prepare`), to rounding the same objective; a candidate within
:data:`FULL_SUM_MARGIN` of the budget is summed in full, so feasibility is always
decided by the sum in path order.

The kernels are grouped by family in sections of this one module: evaluation, the
order moves, Insert and Replace, the compound moves, and the local search that runs
them.  They stay in one file because numba's cache is invalidated per source file: a
kernel cached in one module would not be recompiled when a kernel it calls, in another
module, changed (numba's documented caching limitation), and a stale cache gives wrong
moves silently.

Acceptance is lexicographic: a candidate is better when its (augmented) objective is
higher by more than ``EPS`` relative, or no lower and its total cost lower.  The order
is transitive, so a move procedure cannot cycle; a tie that allowed a loss within
``EPS`` let two moves trade a hair of objective for cost and back until their move cap.
"""

# ruff: noqa: N803, N806  (C and R are the cost matrix and reward vector, as in the paper)
from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit
from numba.core import config as numba_config
from numba.core import types
from numba.extending import intrinsic

__all__ = ["BEST", "BUF", "CONVERGED", "DATA", "INFO", "IP", "MOVES", "NARROW", "PAR", "SETTINGS"]

# The kernels take their state as flat arrays (numba compiles them to plain loops); these
# names are the arrays' layouts.  numba reads module-level ints as compile-time constants.

#: Layout of ``par``: the three frontload parameters, the budget limit, the tail's reward,
#: the exponent of the added cost in Insert's gain-per-cost ratio, about how many
#: whole-tail removals a refill pass tries (``inf``: every one), and the share of the
#: path those removals reach (1: up to the whole path).
PAR = ("f0", "f1", "f2", "limit", "tail_reward", "alpha", "refill_tail", "refill_reach")
P_F0, P_F1, P_F2, P_LIMIT, P_TAIL_REWARD, P_ALPHA, P_REFILL_TAIL, P_REFILL_REACH = range(len(PAR))
#: Layout of ``ip``: frontload kind (:data:`CONSTANT`, :data:`LOGISTIC`,
#: :data:`EXPONENTIAL`), root, tail (-1 for a free end), 1 when the costs obey the
#: triangle inequality (else 0), and the *halt* flag: another thread sets it to 1 at the
#: time limit, and every kernel then returns at its next check with the solution it
#: holds, which is always a valid one (see :func:`halted`).
IP = ("kind", "root", "tail", "metric", "halt")
I_KIND, I_ROOT, I_TAIL, I_METRIC, I_HALT = range(len(IP))
#: Frontload kinds.
CONSTANT, LOGISTIC, EXPONENTIAL = 0, 1, 2
#: Layout of ``info``, the best solution's record: its objective, its length, its cost.
INFO = ("objective", "length", "cost")
B_OBJECTIVE, B_LENGTH, B_COST = range(len(INFO))
#: The moves of :func:`local_search`, in the order it tries them: the cheap ones, then
#: (from :data:`REFILL` on) the compound ones.
MOVES = ("two_opt", "or_opt", "swap", "backward_swap", "insert", "replace", "refill",
         "squeeze", "repair", "flip")  # fmt: skip
TWO_OPT, OR_OPT, SWAP, BACKWARD_SWAP, INSERT, REPLACE, REFILL, SQUEEZE, REPAIR, FLIP = range(
    len(MOVES)
)

# The kernels take their inputs as a few plain tuples (numba passes a tuple of arrays
# as cheaply as its arrays, and a named tuple at twice the cost of a call); these
# names are their layouts, and each kernel unpacks what it reads at its top.

#: Layout of ``D``, the problem as the kernels see it: the costs ``C``, rewards ``R``,
#: the guided local search penalty of each node ``pen`` (in objective units), and the
#: float and integer parameters ``par`` and ``ip`` (:data:`PAR`, :data:`IP`).
DATA = ("C", "R", "pen", "par", "ip")
#: Layout of ``B``, a search's buffers: the candidate a move builds (``cand``), the work
#: sequences of removals and compound moves (``rem``, ``work``), and the current
#: solution's prefix arrays (``arr``: arrival costs, ``objp``: objective so far).
BUF = ("cand", "rem", "work", "arr", "objp")
#: Layout of ``S``, the local search's move settings (:func:`local_search`): most
#: passes, or-opt's segment length, the refill's run length, whether Squeeze runs,
#: Insert-repair's candidates, the move cap, the flip's run length.
SETTINGS = ("max_ls", "or_len", "refill_len", "squeeze", "repair_n", "cap", "flip_len")
#: Layout of ``keep``, the best solution seen under the true objective: its sequence
#: and its record (:data:`INFO`).
BEST = ("best", "info")
#: Layout of ``N``, what narrows a local search's first pass (:func:`local_search`):
#: whether it may, the visited nodes whose penalty changed, by how much, and the
#: refill's memo.
NARROW = ("narrow", "focus", "delta", "memo")
#: Layout of ``then``, what the last local search converged at (:func:`narrowable`):
#: its path, used marks, penalties and parameters.
CONVERGED = ("last", "used", "pen", "par")

EPS = 1e-10

#: numba's run-time configuration (untyped).
_CONFIG: Any = numba_config


def cache_dir() -> str:
    """Where numba caches these kernels: ``NUMBA_CACHE_DIR`` when it is set, else
    ``$XDG_CACHE_HOME/figop-opt/numba`` (``~/.cache/figop-opt/numba``).

    Not numba's default, ``__pycache__`` beside this file: that puts files pip does not
    know of into the installed package, and an uninstall leaves the folder behind, where
    it then shadows a later install of the package as an empty namespace package.
    """
    if _CONFIG.CACHE_DIR:
        return str(_CONFIG.CACHE_DIR)
    base = os.environ.get("XDG_CACHE_HOME")
    if not base:
        try:
            base = str(Path.home() / ".cache")
        except RuntimeError:  # no home directory
            base = tempfile.gettempdir()
    return str(Path(base) / "figop-opt" / "numba")


# numba picks a function's cache locator when it is decorated, so the cache folder is set
# for the decorators of this module only, and restored at its end.
_NUMBA_CACHE_DIR = _CONFIG.CACHE_DIR
_CONFIG.CACHE_DIR = cache_dir()


#: Relative margin below the budget within which Insert and Replace sum a candidate in
#: full rather than by the shifted evaluation, so that its feasibility is decided by the
#: costs summed in path order, as the evaluator sums them.
FULL_SUM_MARGIN = 1e-9
#: Largest |exponent| of the shifted evaluation (:func:`shift_prepare`): products of two
#: such exponentials stay far from overflow and underflow.
SHIFT_EXP = 300.0


# -- Evaluation: F, the halt flag, a path's prefix sums and a candidate's objective ----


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


# -- Order moves: 2-opt, or-opt and the two Swaps (the visited set kept) ---------------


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
                if kind == CONSTANT:
                    if not c < cost - EPS * (1.0 + cost):
                        continue
                    o = obj
                else:
                    for t in range(i, j + 1):
                        cand[t] = seq[j - (t - i)]
                    for t in range(j + 1, k):
                        cand[t] = seq[t]
                    ok, o, c = eval_from(cand, i, k, seq, arr, objp, D)
                    if not (ok and better(o, c, obj, cost)):
                        continue
                for t in range(i, j + 1):
                    cand[t] = seq[j - (t - i)]
                for t in range(i, j + 1):
                    seq[t] = cand[t]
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
    while improved and moves < cap and not halted(ip):
        improved = False
        for seg in range(1, min(max_len, k - 1) + 1):
            i = lo
            while i < k - seg + 1 and moves < cap:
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
                done = False
                for j in range(lo, k - seg + 1):
                    y = root if j == 0 else rem[j - 1]
                    z = rem[j] if j < k - seg else tail
                    for rev in range(2 if seg > 1 else 1):
                        if j == i and rev == 0:
                            continue
                        if rev:
                            add = C[y, xb] + inner_b + link(C, xa, z)
                        else:
                            add = C[y, xa] + inner_f + link(C, xb, z)
                        c = rem_cost + add - link(C, y, z)
                        if c > limit:
                            continue
                        if kind == CONSTANT and not c < cost - ctol:
                            continue
                        p = lesser(i, j)
                        for t in range(p, j):
                            cand[t] = rem[t]
                        for s in range(seg):
                            cand[j + s] = seq[i + seg - 1 - s] if rev else seq[i + s]
                        for t in range(j, k - seg):
                            cand[t + seg] = rem[t]
                        if kind != 0:
                            ok, o, c = eval_from(cand, p, k, seq, arr, objp, D)
                            if not (ok and better(o, c, obj, cost)):
                                continue
                        for t in range(p, k):
                            seq[t] = cand[t]
                        obj, cost, _ = prefix(seq, k, D, arr, objp)
                        arc_sums(seq, k, C, root, fw, bw)
                        ctol = EPS * (1.0 + cost)
                        moves += 1
                        improved = True
                        done = True
                        break
                    if done:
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


# -- Insert and Replace ----------------------------------------------------------------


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
    cand, _, _, arr, objp = B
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
                if kind == CONSTANT:
                    o = obj + R[u]
                    c = cost + d
                else:
                    a_u = (0.0 if p == 0 else arr[p - 1]) + C[prev, u]
                    ub = R[u] * fval(a_u, par, kind) - pen[u]
                    if ub <= tol:
                        continue
                    if d >= 0.0 and ub / powa(greater(d, ctol), alpha) <= best_ratio:
                        continue
                    o = np.nan
                    if fast and cost + d <= safe:
                        c = cost + d
                        o = (objp[p - 1] if p > 0 else 0.0) + ub + pen[u]
                        if p < k:
                            o += shifted_sum(seq, p, k, (ex, rs), objp, D, kind, d)
                        if tail >= 0:
                            o += par[P_TAIL_REWARD] * fval(c, par, kind)
                    if math.isnan(o):  # no shifted evaluation
                        cand[p] = u
                        for t in range(p, k):
                            cand[t + 1] = seq[t]
                        ok, o, c = eval_from(cand, p, k + 1, seq, arr, objp, D)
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


@njit(cache=True, nogil=True)
def replace(seq, k, used, B, D, cap):  # type: ignore[no-untyped-def]
    """Replace a visited node by an unvisited one (at its best position) while that
    raises the augmented objective; each time the best such exchange (see
    :func:`replace_in`).  Returns the number of exchanges made (at most ``cap``)."""
    return replace_in(
        seq, k, used, B, D, cap, False,
        np.zeros(0, dtype=np.bool_),
    )  # fmt: skip


@njit(cache=True, nogil=True)
def replace_in(seq, k, used, B, D, cap, narrow, focus):  # type: ignore[no-untyped-def]
    """Replace a visited node by an unvisited one (at its best position) while that
    raises the augmented objective; each time the best such exchange.

    A candidate is scored only if its total cost, known from the four or six arcs it
    changes, fits the budget, and, with the triangle inequality, only if it can beat
    the best exchange so far: putting ``u`` into what is left without the removed node
    delays no node there, and ``u`` arrives no earlier than the node before it, so the
    objective is at most that of what is left plus ``u``'s reward at that node's
    arrival, which never rises along the path.  With a constant ``F`` the gain is the
    same at every position, so only the first that fits is looked for.

    With ``narrow``, the first scan removes only the visited nodes that ``focus``
    marks (see :func:`local_search`: the gain of removing any other is what it was
    when the same scan found nothing).  Returns the number of exchanges made (at most
    ``cap``).
    """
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
    o_rem = 0.0
    moves = 0
    while moves < cap:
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
                for p in range(k):
                    if bounded and top + R[u] * fb[p] <= best_gain:
                        break  # see the docstring: no later position gains more either
                    prev = root if p == 0 else rem[p - 1]
                    nxt = rem[p] if p < k - 1 else tail
                    d_ins = arc_in(C, prev, u, nxt)
                    c = cost + d_rem + d_ins
                    if c > limit:
                        continue
                    if kind == CONSTANT:
                        o = obj - R[v] + R[u]
                    else:
                        o = np.nan
                        if fast and c <= safe:
                            o = replaced(seq, k, (q, u, p, prev), (c, d_rem, d_ins), (ex, rs),
                                         arr, objp, D)  # fmt: skip
                        if math.isnan(o):  # no shifted evaluation
                            o = replaced_in_full(seq, k, q, u, p, B, D)
                            if math.isnan(o):
                                continue
                    gain = o - pen[u] + pen[v] - obj
                    if gain > best_gain:
                        best_gain = gain
                        best_q = q
                        best_u = u
                        best_p = p
                    if kind == CONSTANT:
                        break  # a later position has the same gain, so it is not taken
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


# -- Compound moves: the refill, the flip, Squeeze and Insert-repair -------------------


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
                if narrow:
                    hit = False
                    lift = 0.0
                    for t in range(q, q + seg):
                        if focus[seq[t]]:
                            hit = True
                            lift += delta[seq[t]]
                    if not hit:
                        continue
                    if memo[q, si] + lift < margin:
                        memo[q, si] += lift
                        continue  # it still loses
                m = 0
                for t in range(k):
                    if t < q or t >= q + seg:
                        wseq[m] = seq[t]
                        m += 1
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
                    for t in range(filled):
                        kept[t] = wseq[t]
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
    reach = direct_reward(D)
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
                for keep in (True, False):
                    if not keep and j == k - 1:
                        continue  # nothing after j to drop
                    m = flip_build(seq, k, (i, j, keep), used, wseq, D, arr, objp)
                    filled = max(m, 0)
                    if m > 0 and not cannot_win(
                        wseq, m, used, arr, objp, D, best_aug, unknown, reach
                    ):
                        filled = insert(wseq, m, used, B, D)
                        o, c, ok = prefix(wseq, filled, D, arr, objp)
                        wp = penalty_of(pen, wseq, filled)
                        if ok and better(o - wp, c, best_aug, best_cost):
                            best_aug = o - wp
                            best_cost = c
                            best = (i, j, keep)
                    mark_used(used, wseq, filled, seq, k)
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


# -- Penalties and the local search ----------------------------------------------------


@njit(cache=True, nogil=True, inline="always")
def penalty_of(pen, seq, k):  # type: ignore[no-untyped-def]
    """The summed GLS penalty of the nodes ``seq[0:k]``."""
    total = 0.0
    for t in range(k):
        total += pen[seq[t]]
    return total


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


@njit(cache=True, nogil=True, inline="always")
def mark_used(used, old, m, seq, k):  # type: ignore[no-untyped-def]
    """Undo a trial's marks: ``old[0:m]`` unused, then ``seq[0:k]`` used again."""
    for t in range(m):
        used[old[t]] = False
    for t in range(k):
        used[seq[t]] = True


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
    narrow, focus, delta, memo = N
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
            near = narrow and ls == 1 and moves == 0
            if near and step != REPLACE and step != REFILL and step != FLIP:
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
                moves += replace_in(seq, k, used, B, D, cap, near, focus)
            elif step == REFILL:
                if refill_len > 0:
                    k, m = refill_in(
                        seq, k, used, B, D, refill_len, cap, (near, focus, delta, memo)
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


_CONFIG.CACHE_DIR = _NUMBA_CACHE_DIR
