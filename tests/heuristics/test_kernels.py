"""The compiled kernels' helpers."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from figop_opt.generate import random_euclidean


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
    state = gls._State(problem, [5, 3, 9])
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
