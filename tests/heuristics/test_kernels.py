"""The compiled kernels' helpers."""

from __future__ import annotations

import numpy as np

from figop_opt.generate import random_euclidean


def test_metric_check() -> None:
    """The triangle-inequality check behind the refill bound: Euclidean costs pass, a
    shortcut-violating matrix fails."""
    from figop_opt.heuristics._common import _is_metric

    assert _is_metric(random_euclidean(15, seed=0).costs.copy())
    bad = np.array([[0.0, 1.0, 5.0], [1.0, 0.0, 1.0], [5.0, 1.0, 0.0]])
    assert not _is_metric(bad)
