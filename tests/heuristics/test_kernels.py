"""The compiled kernels' helpers."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from figop_opt.generate import random_euclidean


def test_metric_check() -> None:
    """The triangle-inequality check behind the refill bound: Euclidean costs pass, a
    shortcut-violating matrix fails."""
    from figop_opt.heuristics._common import _is_metric

    assert _is_metric(random_euclidean(15, seed=0).costs.copy())
    bad = np.array([[0.0, 1.0, 5.0], [1.0, 0.0, 1.0], [5.0, 1.0, 0.0]])
    assert not _is_metric(bad)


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
