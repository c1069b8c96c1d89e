"""The compiled kernels' helpers."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from figop_opt.generate import random_euclidean
from figop_opt.heuristics._gls_state import SearchState


def _ip() -> np.ndarray:
    """An ``ip`` array whose halt flag is clear (the other fields unused here)."""
    return np.zeros(5, dtype=np.int64)


def test_metric_check() -> None:
    """The triangle-inequality check behind the refill bound: Euclidean costs pass, a
    shortcut-violating matrix fails."""
    from figop_opt.heuristics._common import _is_metric

    assert _is_metric(random_euclidean(15, seed=0).costs.copy(), _ip())
    bad = np.array([[0.0, 1.0, 5.0], [1.0, 0.0, 1.0], [5.0, 1.0, 0.0]])
    assert not _is_metric(bad, _ip())


def test_halt_flag_is_set_at_its_instant_and_cleared_after() -> None:
    """``halt_at`` sets the flag from a timer thread, at once for an instant already
    past, never for ``inf``, and clears it when the block ends."""
    import math
    import time

    from figop_opt.heuristics import _kernels as kern
    from figop_opt.heuristics._common import halt_at

    ip = _ip()
    with halt_at(ip, time.perf_counter() - 1.0):
        assert ip[kern.I_HALT] == 1
    assert ip[kern.I_HALT] == 0
    with halt_at(ip, math.inf):
        assert ip[kern.I_HALT] == 0
    with halt_at(ip, time.perf_counter() + 0.01):
        waited = time.perf_counter()
        while ip[kern.I_HALT] == 0 and time.perf_counter() - waited < 60.0:
            time.sleep(0.001)
        assert ip[kern.I_HALT] == 1
    assert ip[kern.I_HALT] == 0


def test_a_running_kernel_sees_the_flag_set_by_another_thread() -> None:
    """The triangle check reads no memory it writes, so a plain read of the flag could
    be hoisted out of its loops; the atomic read is not.  On 1,500 nodes the whole
    check is 3.4e9 comparisons (seconds on any machine), so a flag set after 10 ms
    cuts it short and it answers no for metric costs."""
    import time

    from figop_opt.heuristics import _kernels as kern
    from figop_opt.heuristics._common import halt_at

    n = 1500
    costs = np.ones((n, n)) - np.eye(n)  # metric: every triangle is 1 <= 2
    assert kern.is_metric(costs[:50, :50].copy(), _ip())
    ip = _ip()
    with halt_at(ip, time.perf_counter() + 0.01):
        assert not kern.is_metric(costs, ip)


def test_a_set_flag_stops_the_local_search_before_any_move() -> None:
    """With the flag set, a local search returns the solution it was given: the kernels
    only stop between whole moves."""
    from figop_opt.heuristics import _kernels as kern
    from figop_opt.heuristics import gls
    from figop_opt.heuristics._common import problem_of

    inst = random_euclidean(30, seed=1, budget=250.0)
    problem = problem_of(inst)
    state = SearchState(problem, [5, 3, 9])
    before = state.seq[: state.k].copy()
    problem.ip[kern.I_HALT] = 1
    passes = state.local_search(gls.GLSParams().resolve(29, warm=False))
    assert passes == 1
    assert np.array_equal(state.seq[: state.k], before)
    problem.ip[kern.I_HALT] = 0
    state.local_search(gls.GLSParams().resolve(29, warm=False))
    assert state.best_objective > 0


@given(
    st.lists(
        st.tuples(st.floats(0, 100, allow_nan=False), st.floats(0, 300, allow_nan=False)),
        min_size=3,
        max_size=3,
    ),
    st.sampled_from([0.0, 1e-11, 5e-11, 1e-9]),
)
@settings(max_examples=300, deadline=None)
def test_acceptance_is_transitive(points: list[tuple[float, float]], nudge: float) -> None:
    """``better`` is a strict order: a chain of accepted moves never comes back to where
    it started (before, a loss within the tolerance made cycles possible; on
    instances/random-v1/rand-n022-b250-s1 a local search spun to its move cap)."""
    from figop_opt.heuristics import _kernels

    (a, ca), (b, cb), (c, cc) = points
    b = a - nudge * (1 + abs(a)) if nudge else b  # near-ties, where it matters
    c = b - nudge * (1 + abs(b)) if nudge else c
    ab = _kernels.better(a, ca, b, cb)
    bc = _kernels.better(b, cb, c, cc)
    if ab and bc:
        assert _kernels.better(a, ca, c, cc)
    assert not (ab and _kernels.better(b, cb, a, ca))


#: The kernels' relative tolerance on a gain (``_kernels.EPS``).
EPS_GAIN = 1e-10


def _out_of_range(fast: float, delay: float, par: np.ndarray, kind: int) -> bool:
    """Whether a shifted evaluation said NaN (the kernel then sums in full) because a
    delay's exponent is out of range."""
    from figop_opt.heuristics import _kernels as kern

    scale = par[kern.P_F0] if kind == kern.EXPONENTIAL else 1.0 / par[kern.P_F2]
    return bool(np.isnan(fast)) and abs(delay * scale) > kern.SHIFT_EXP


@given(
    st.integers(0, 10_000),
    st.sampled_from(["logistic", "steep", "exponential"]),
    st.sampled_from(["free", "fixed", "closed"]),
)
@settings(max_examples=150, deadline=None)
def test_shifted_evaluation_matches_the_full_one(seed: int, shape: str, end: str) -> None:
    """Insert and Replace score a candidate from the delay it gives the later nodes
    (:func:`shifted_sum`, :func:`replaced`); that is the objective :func:`eval_from`
    sums node by node, to rounding, for every position of the added and the removed
    node."""
    from figop_opt.frontload import Exponential, Logistic
    from figop_opt.heuristics import _kernels as kern
    from figop_opt.heuristics._common import problem_of

    rng = np.random.default_rng(seed)
    frontload = {
        "logistic": Logistic(float(rng.uniform(0, 3)), float(rng.uniform(0, 200)), 10.0),
        "steep": Logistic(1.0, float(rng.uniform(0, 200)), float(rng.uniform(0.5, 5))),
        "exponential": Exponential(float(rng.uniform(0.5, 0.99)), 50.0),
    }[shape]
    inst = random_euclidean(14, seed=seed, budget=1e4, frontload=frontload, end_mode=end)
    pb = problem_of(inst)
    C, R, par, ip = pb.C, pb.R, pb.par, pb.ip  # noqa: N806  (the kernels' names)
    kind, root, tail = int(ip[kern.I_KIND]), int(ip[kern.I_ROOT]), int(ip[kern.I_TAIL])
    free = [v for v in range(inst.n) if not pb.used[v]]
    rng.shuffle(free)
    k = int(rng.integers(1, 8))
    seq = np.zeros(inst.n + 1, dtype=np.int64)
    seq[:k] = free[:k]
    u = int(free[k])
    arr, objp = np.zeros(inst.n + 1), np.zeros(inst.n + 1)
    ex, rs = np.zeros(inst.n + 1), np.zeros(inst.n + 1)
    _, cost, _ = kern.prefix(seq, k, (C, R, np.zeros(len(R)), par, ip), arr, objp)
    if not kern.shift_prepare(seq, k, arr, R, par, kind, ex, rs):
        # Only an exponent out of range turns it off (Insert then sums in full).
        assert kind == kern.LOGISTIC
        assert np.abs((arr[:k] - par[kern.P_F1]) / par[kern.P_F2]).max() > kern.SHIFT_EXP
        return
    cand = np.zeros(inst.n + 1, dtype=np.int64)
    for p in range(k + 1):  # Insert: u before seq[p]
        prev = root if p == 0 else int(seq[p - 1])
        nxt = int(seq[p]) if p < k else tail
        d = kern.arc_in(C, prev, u, nxt)
        cand[: k + 1] = np.insert(seq[:k], p, u)
        _, full, c = kern.eval_from(
            cand, 0, k + 1, seq, arr, objp, (C, R, np.zeros(len(R)), par, ip)
        )
        a_u = (arr[p - 1] if p else 0.0) + C[prev, u]
        fast = (objp[p - 1] if p else 0.0) + R[u] * kern.fval(a_u, par, kind)
        if p < k:
            fast += kern.shifted_sum(
                seq, p, k, (ex, rs), objp, (C, R, np.zeros(len(R)), par, ip), kind, d
            )
        if tail >= 0:
            fast += par[kern.P_TAIL_REWARD] * kern.fval(cost + d, par, kind)
        assert np.isclose(c, cost + d, rtol=1e-12)
        assert np.isclose(fast, full, rtol=1e-9, atol=1e-9) or _out_of_range(fast, d, par, kind)
    for q in range(k):  # Replace: seq[q] out, u in at position p of the rest
        rem = np.delete(seq[:k], q)
        a = root if q == 0 else int(seq[q - 1])
        b = int(seq[q + 1]) if q + 1 < k else tail
        d_rem = -kern.arc_in(C, a, int(seq[q]), b)
        for p in range(k):
            prev = root if p == 0 else int(rem[p - 1])
            nxt = int(rem[p]) if p < k - 1 else tail
            d_ins = kern.arc_in(C, prev, u, nxt)
            c = cost + d_rem + d_ins
            cand[:k] = np.insert(rem, p, u)
            _, full, c_full = kern.eval_from(
                cand, 0, k, seq, arr, objp, (C, R, np.zeros(len(R)), par, ip)
            )
            fast = kern.replaced(
                seq,
                k,
                (q, u, p, prev),
                (c, d_rem, d_ins),
                (ex, rs),
                arr,
                objp,
                (C, R, np.zeros(len(R)), par, ip),
            )
            assert np.isclose(c, c_full, rtol=1e-12)
            assert np.isclose(fast, full, rtol=1e-9, atol=1e-9) or _out_of_range(
                fast, max(abs(d_rem), abs(d_rem + d_ins), abs(d_ins)), par, kind
            )


def _frontload(rng: np.random.Generator, shape: str) -> object:
    """A constant, logistic or exponential ``F`` with parameters drawn from ``rng``."""
    from figop_opt.frontload import Constant, Exponential, Logistic

    return {
        "constant": Constant(),
        "logistic": Logistic(float(rng.uniform(0.5, 3)), float(rng.uniform(0, 150)), 10.0),
        "exponential": Exponential(float(rng.uniform(0.5, 0.99)), 50.0),
    }[shape]


@given(
    st.integers(0, 10_000),
    st.sampled_from(["constant", "logistic", "exponential"]),
    st.sampled_from(["free", "fixed", "closed"]),
)
@settings(max_examples=60, deadline=None)
def test_replace_bound_changes_nothing(seed: int, shape: str, end: str) -> None:
    """Replace's pruning (the bound that needs the triangle inequality, and the first
    fit with a constant F) makes the same exchanges as the search without it."""
    from figop_opt.heuristics import _kernels as kern
    from figop_opt.heuristics._common import problem_of

    rng = np.random.default_rng(seed)
    frontload = _frontload(rng, shape)
    inst = random_euclidean(25, seed=seed, budget=180.0, frontload=frontload, end_mode=end)
    pen = np.where(rng.random(inst.n) < 0.2, rng.uniform(0, 3, inst.n), 0.0)  # GLS penalties
    runs = []
    for metric in (1, 0):
        pb = problem_of(inst)
        assert pb.ip[kern.I_METRIC] == 1
        pb.ip[kern.I_METRIC] = metric
        used = pb.used.copy()
        free = [v for v in range(inst.n) if not used[v]]
        order = np.random.default_rng(seed).permutation(free)
        seq = np.zeros(inst.n + 1, dtype=np.int64)
        k = 0
        for v in order:  # a feasible start of random nodes
            seq[k] = v
            arr, objp = np.zeros(inst.n + 1), np.zeros(inst.n + 1)
            if not kern.prefix(
                seq, k + 1, (pb.C, pb.R, np.zeros(len(pb.R)), pb.par, pb.ip), arr, objp
            )[2]:
                break
            used[v] = True
            k += 1
        buf = [np.zeros(inst.n + 1, dtype=np.int64) for _ in range(2)]
        arr, objp = np.zeros(inst.n + 1), np.zeros(inst.n + 1)
        moves = kern.replace(
            seq,
            k,
            used,
            (buf[0], buf[1], np.zeros_like(buf[0]), arr, objp),
            (pb.C, pb.R, pen, pb.par, pb.ip),
            50,
        )
        runs.append((moves, seq[:k].tolist(), used.tolist()))
    assert runs[0] == runs[1]
    if shape == "constant":  # the first exchange, against the plain scan in Python
        pb = problem_of(inst)
        seq = np.zeros(inst.n + 1, dtype=np.int64)
        seq[:k] = start = order[:k]
        used = pb.used.copy()
        used[start] = True
        C, R, tail = pb.C, pb.R, int(pb.tail)  # noqa: N806  (the kernels' names)
        path = [pb.root, *start.tolist(), *([tail] if tail >= 0 else [])]
        best = (EPS_GAIN * (1 + float(R[start].sum())), None)  # the kernel's tolerance
        for q in range(k):
            rest = [*path[: q + 1], *path[q + 2 :]]
            for u in range(inst.n):
                if used[u] or R[u] <= 0:
                    continue
                for p in range(k):
                    trial = [*rest[: p + 1], u, *rest[p + 1 :]]
                    c = sum(C[a, b] for a, b in itertools.pairwise(trial))
                    if c > pb.par[kern.P_LIMIT]:
                        continue
                    gain = R[u] - pen[u] + pen[path[q + 1]] - R[path[q + 1]]
                    if gain > best[0]:
                        best = (gain, trial[1 : len(trial) - (tail >= 0)])
                    break  # every position has the same gain: the first that fits
        arr, objp = np.zeros(inst.n + 1), np.zeros(inst.n + 1)
        buf = [np.zeros(inst.n + 1, dtype=np.int64) for _ in range(2)]
        moves = kern.replace(
            seq,
            k,
            used,
            (buf[0], buf[1], np.zeros_like(buf[0]), arr, objp),
            (C, R, pen, pb.par, pb.ip),
            1,
        )
        assert (moves, seq[:k].tolist()) == (
            (0, start.tolist()) if best[1] is None else (1, best[1])
        )


def _random_state(
    seed: int, shape: str, end: str, metric: bool
) -> tuple[object, np.ndarray, int, np.ndarray, np.ndarray]:
    """A problem (Euclidean costs, or asymmetric ones off the triangle inequality), a
    feasible path of random nodes, its ``used`` mask and random GLS penalties."""
    from figop_opt.heuristics import _kernels as kern
    from figop_opt.heuristics._common import problem_of

    rng = np.random.default_rng(seed)
    frontload = _frontload(rng, shape)
    inst = random_euclidean(30, seed=seed, budget=200.0, frontload=frontload, end_mode=end)
    if not metric:
        costs = inst.costs * rng.uniform(0.3, 1.7, size=inst.costs.shape)
        np.fill_diagonal(costs, 0.0)
        inst = inst.replace(costs=costs)
    pb = problem_of(inst)
    pen = np.where(rng.random(inst.n) < 0.2, rng.uniform(0, 3, inst.n), 0.0)
    used = pb.used.copy()
    seq = np.zeros(inst.n + 1, dtype=np.int64)
    arr, objp = np.zeros(inst.n + 1), np.zeros(inst.n + 1)
    k = 0
    for v in rng.permutation([v for v in range(inst.n) if not used[v]]):
        seq[k] = v
        if (
            not kern.prefix(
                seq, k + 1, (pb.C, pb.R, np.zeros(len(pb.R)), pb.par, pb.ip), arr, objp
            )[2]
            or k >= 8
        ):
            break
        used[v] = True
        k += 1
    return pb, seq, k, used, pen


@given(
    st.integers(0, 10_000),
    st.sampled_from(["constant", "logistic", "exponential"]),
    st.sampled_from(["free", "fixed", "closed"]),
    st.booleans(),
    st.sampled_from([0.0, 0.5, 1.0, 1.5, 2.0, 0.7]),
)
@settings(max_examples=120, deadline=None)
def test_insert_skips_change_nothing(
    seed: int, shape: str, end: str, metric: bool, alpha: float
) -> None:
    """Insert skips a node when the least added cost it has seen (its bound on every
    position) does not fit or cannot beat the best ratio: with Euclidean costs the path
    it builds is the plain greedy scan's, in Python, candidate by candidate; with the
    bound known from the start (:func:`least_added`) it is the same path, and so it is
    with asymmetric non-metric costs (where Insert's bounds on the gain, which assume
    that an added node delays the later ones, make it differ from the plain scan)."""
    from figop_opt.heuristics import _kernels as kern

    pb, seq, k, used, pen = _random_state(seed, shape, end, metric)
    C, R, par, ip = pb.C, pb.R, pb.par.copy(), pb.ip  # noqa: N806  (the kernels' names)
    par[kern.P_ALPHA] = alpha
    root, tail, n = int(pb.root), int(pb.tail), C.shape[0]
    arr, objp = np.zeros(n + 1), np.zeros(n + 1)

    want, free = seq[:k].tolist(), used.copy()
    while metric:  # the plain scan: every node at every position, scored in full
        cur = np.array([*want, 0], dtype=np.int64)
        obj, cost, _ = kern.prefix(cur, len(want), (C, R, np.zeros(len(R)), par, ip), arr, objp)
        tol, ctol = kern.EPS * (1 + abs(obj)), kern.EPS * (1 + cost)
        best = (-1.0, None)
        for u in range(n):
            if free[u] or R[u] <= 0:
                continue
            for p in range(len(want) + 1):
                trial = np.array([*want[:p], u, *want[p:], 0], dtype=np.int64)
                ok, o, c = kern.eval_from(
                    trial,
                    0,
                    len(want) + 1,
                    cur,
                    arr,
                    objp,
                    (C, R, np.zeros(len(R)), par, ip),
                )
                if shape == "constant":
                    # As Insert has it: the same gain at every position, and the cost
                    # from the added arcs (so that a tie, a position and its mirror on
                    # a closed tour, goes to the first).
                    prev = root if p == 0 else want[p - 1]
                    nxt = want[p] if p < len(want) else tail
                    c = cost + kern.arc_in(C, prev, u, nxt)
                    o, ok = obj + R[u], c <= par[kern.P_LIMIT]
                gain = o - pen[u] - obj
                if not ok or gain <= tol:
                    continue
                ratio = gain / kern.powa(max(c - cost, ctol), alpha)
                if ratio > best[0]:
                    best = (ratio, trial[:-1].tolist())
        if best[1] is None:
            break
        want = best[1]
        free[want] = True

    lowest = np.zeros(n)
    kern.least_added(seq, k, used, C, R, root, tail, lowest)
    for u in range(n):
        if not used[u] and R[u] > 0:
            positions = [
                kern.arc_in(C, root if p == 0 else seq[p - 1], u, seq[p] if p < k else tail)
                for p in range(k + 1)
            ]
            assert lowest[u] == min(positions)
    paths = []
    for bound in (None, lowest):
        s, mask = seq.copy(), used.copy()
        cand = np.zeros(n + 1, dtype=np.int64)
        if bound is None:
            got = kern.insert(
                s,
                k,
                mask,
                (cand, np.zeros_like(cand), np.zeros_like(cand), arr, objp),
                (C, R, pen, par, ip),
            )
        else:
            got = kern.insert_from(
                s,
                k,
                mask,
                (cand, np.zeros_like(cand), np.zeros_like(cand), arr, objp),
                (C, R, pen, par, ip),
                bound,
            )
        paths.append(s[:got].tolist())
    assert paths[0] == paths[1]
    if metric:
        assert paths[0] == want


@given(
    st.integers(0, 10_000),
    st.sampled_from(["constant", "logistic", "exponential"]),
    st.sampled_from(["free", "fixed", "closed"]),
    st.booleans(),
    st.booleans(),
)
@settings(max_examples=120, deadline=None)
def test_swap_cost_check_changes_nothing(
    seed: int, shape: str, end: str, metric: bool, backward: bool
) -> None:
    """Swap drops an exchange whose cost, from the arcs it changes, is over the budget
    by far more than rounding: the exchanges it makes are those of the plain scan that
    scores every one in full."""
    from figop_opt.heuristics import _kernels as kern

    pb, seq, k, _, _ = _random_state(seed, shape, end, metric)
    C, R, par, ip = pb.C, pb.R, pb.par, pb.ip  # noqa: N806  (the kernels' names)
    n = C.shape[0]
    arr, objp = np.zeros(n + 1), np.zeros(n + 1)
    want = seq.copy()
    obj, cost, _ = kern.prefix(want, k, (C, R, np.zeros(len(R)), par, ip), arr, objp)
    improved = True
    while improved:  # the plain scan, in the kernel's order
        improved = False
        for ii in range(k):
            i = k - 1 - ii if backward else ii
            for jj in range(k - 1 - ii):
                j = i - 1 - jj if backward else i + 1 + jj
                trial = want.copy()
                trial[i], trial[j] = want[j], want[i]
                ok, o, c = kern.eval_from(
                    trial, 0, k, want, arr, objp, (C, R, np.zeros(len(R)), par, ip)
                )
                if ok and kern.better(o, c, obj, cost):
                    want = trial
                    obj, cost, _ = kern.prefix(
                        want, k, (C, R, np.zeros(len(R)), par, ip), arr, objp
                    )
                    improved = True
    got = seq.copy()
    cand = np.zeros(n + 1, dtype=np.int64)
    kern.swap(
        got,
        k,
        (cand, np.zeros_like(cand), np.zeros_like(cand), arr, objp),
        (C, R, np.zeros(len(R)), par, ip),
        backward,
        10_000,
    )
    assert got[:k].tolist() == want[:k].tolist()


@given(
    st.integers(0, 10_000),
    st.sampled_from(["constant", "logistic", "exponential"]),
    st.sampled_from(["free", "fixed", "closed"]),
    st.booleans(),
    st.integers(1, 3),
)
@settings(max_examples=120, deadline=None)
def test_a_narrowed_local_search_is_the_full_one(
    seed: int, shape: str, end: str, metric: bool, changed: int
) -> None:
    """From the solution the last local search converged at, with the penalties of a
    few visited nodes changed (up or down, as Algorithm 1's penalties and their reset
    do), the narrowed search (:meth:`SearchState._focus`) makes the same moves as a full one;
    a changed penalty of an unvisited node turns the narrowing off."""
    from figop_opt.heuristics import gls

    pb, seq, k, _, pen = _random_state(seed, shape, end, metric)
    rng = np.random.default_rng(seed + 1)
    prm = gls.GLSParams(
        refill_length=int(rng.integers(1, 3)),
        repair_candidates=int(rng.integers(0, 4)),
        flip_length=int(rng.choice([0, 6])),
        refill_tails=None,
    ).resolve(pb.n, warm=False)
    state = SearchState(pb, seq[:k].tolist())
    state.pen[:] = pen
    for _ in range(50):  # to a solution where a search converges
        state.local_search(prm)
        if state.converged:
            break
    assert state.converged
    visited = state.seq[: state.k].copy()
    if visited.size == 0:
        return
    for v in rng.choice(visited, size=min(changed, visited.size), replace=False):
        state.pen[v] = max(0.0, state.pen[v] + float(rng.choice([-1.0, 1.0, 2.5])))
    full = SearchState(pb, visited.tolist())
    full.pen[:] = state.pen
    full.best[:], full.info[:] = state.best, state.info
    assert state._focus() and not full._focus()
    passes = [s.local_search(prm) for s in (state, full)]
    assert passes[0] <= passes[1]
    assert state.seq[: state.k].tolist() == full.seq[: full.k].tolist()
    assert state.best_seq.tolist() == full.best_seq.tolist()
    assert state.converged == full.converged
    # An unvisited node's penalty changed: a move may now be anywhere.
    if state.converged:
        free = np.flatnonzero(~state.used & (pb.R > 0))
        if free.size:
            state.pen[free[0]] += 1.0
            assert not state._focus()


@given(
    st.integers(0, 10_000),
    st.sampled_from(["constant", "logistic", "exponential"]),
    st.sampled_from(["free", "fixed", "closed"]),
    st.booleans(),
    st.sampled_from([0.2, 0.5, 0.75, 1.0]),
    st.sampled_from([np.inf, 1.0, 2.0, 3.0]),
)
@settings(max_examples=120, deadline=None)
def test_the_refill_tries_the_whole_tails_within_reach(
    seed: int, shape: str, end: str, metric: bool, reach: float, tails: float
) -> None:
    """The refill's whole-tail removals are those no longer than ``ceil(reach * k)``
    nodes, every one or (about ``tails`` of them) each ``ceil(span / tails)``-th in
    length: with no shorter runs (``max_len`` 0) its move is the best of those tails,
    each refilled by Insert with its own nodes kept out, found here one by one."""
    import math

    from figop_opt.heuristics import _kernels as kern

    pb, seq, k, used, pen = _random_state(seed, shape, end, metric)
    C, R, par, ip = pb.C, pb.R, pb.par.copy(), pb.ip  # noqa: N806  (the kernels' names)
    par[kern.P_REFILL_TAIL], par[kern.P_REFILL_REACH] = tails, reach
    n = C.shape[0]
    arr, objp, cand = np.zeros(n + 1), np.zeros(n + 1), np.zeros(n + 1, dtype=np.int64)
    span = max(1, math.ceil(reach * k))
    stride = math.ceil(span / max(1, int(tails))) if tails < span else 1

    obj, cost, _ = kern.prefix(seq, k, (C, R, np.zeros(len(R)), par, ip), arr, objp)
    best_aug, best_cost, want = obj - kern.penalty_of(pen, seq, k), cost, seq[:k].tolist()
    for q in range(k):
        if k - q > span or (k - q) % stride:
            continue
        wseq, free = seq.copy(), used.copy()  # the removed tail stays marked used
        filled = kern.insert(
            wseq,
            q,
            free,
            (cand, np.zeros_like(cand), np.zeros_like(cand), arr, objp),
            (C, R, pen, par, ip),
        )
        o, c, ok = kern.prefix(wseq, filled, (C, R, np.zeros(len(R)), par, ip), arr, objp)
        aug = o - kern.penalty_of(pen, wseq, filled)
        if ok and kern.better(aug, c, best_aug, best_cost):
            best_aug, best_cost, want = aug, c, wseq[:filled].tolist()

    got, mask, wseq = seq.copy(), used.copy(), np.zeros(n + 1, dtype=np.int64)
    k2, moves = kern.refill(
        got,
        k,
        mask,
        (cand, wseq, np.zeros_like(cand), arr, objp),
        (C, R, pen, par, ip),
        0,
        1,
    )
    assert got[:k2].tolist() == want
    assert moves == (want != seq[:k].tolist())


def test_the_cache_key_covers_every_kernel_module() -> None:
    """The kernels' cache folder is named by a hash of every module of the package, so
    that a change to any of them recompiles them all (numba checks a cached kernel
    against its own file only)."""
    from figop_opt.heuristics import _kernels

    here = Path(_kernels.__file__).parent
    assert {p.stem for p in here.glob("*.py")} == {"__init__", *_kernels.MODULES}
    assert _kernels.kernel_cache().name == f"kernels-{_kernels.source_key()}"
