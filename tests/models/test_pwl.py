"""``figop_opt.models.pwl``: the piecewise-linear over-estimator of ``F`` that the MILP
and CP-SAT bound the true objective with."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from figop_opt import Exponential, Logistic
from figop_opt.models.pwl import overestimator


def test_overestimator_is_above_f_and_exact_at_points() -> None:
    """Every segment's line lies above F on its segment and touches it at added points."""
    for f in (Logistic(1, 50, 10), Logistic(3, 20, 2)):
        est = overestimator(f, 0.0, 250.0, 12, points=[17.3, 49.0, 88.8])
        for k in range(est.segments):
            a = np.linspace(est.q[k], est.q[k + 1], 400)
            assert (est.alpha[k] + est.beta[k] * a >= f(a) - 1e-13).all()
        for p in (17.3, 49.0, 88.8):
            assert abs(float(est(p)) - f(p)) < 1e-10


@settings(max_examples=60, deadline=None)
@given(
    k1=st.floats(0.1, 8.0),
    k2=st.floats(1.0, 200.0),
    k3=st.floats(0.5, 40.0),
    hi=st.floats(10.0, 600.0),
    segments=st.integers(1, 24),
    points=st.lists(st.floats(0.0, 1.0), max_size=6),
)
def test_never_below_f_anywhere(
    k1: float, k2: float, k3: float, hi: float, segments: int, points: list[float]
) -> None:
    """On a fine grid of the whole interval, for any logistic F, segment count and
    refinement points."""
    f = Logistic(k1, k2, k3)
    est = overestimator(f, 0.0, hi, segments, points=[p * hi for p in points])
    a = np.linspace(0.0, hi, 5001)
    assert (est(a) >= f(a) - 1e-12).all()
    assert est.q[0] == 0.0 and est.q[-1] == hi
    assert np.all(np.diff(est.q) >= 0)
    assert est.error >= 0


def test_convex_f_is_over_estimated_by_its_chords() -> None:
    f = Exponential(0.7, 50.0)
    est = overestimator(f, 0.0, 300.0, 8)
    assert set(est.shape) <= {"convex", "linear"}
    a = np.linspace(0.0, 300.0, 3001)
    assert (est(a) >= f(a) - 1e-12).all()
    assert est.error < 0.05


def test_more_segments_fit_closer() -> None:
    f = Logistic(1, 50, 10)
    coarse, fine = overestimator(f, 0.0, 250.0, 4), overestimator(f, 0.0, 250.0, 32)
    assert fine.error < coarse.error


@pytest.mark.parametrize(
    ("args", "match"),
    [((0.0, 10.0, 0), "segments"), ((10.0, 10.0, 4), "lo < hi"), ((0.0, 10.0, True), "segments")],
)
def test_bad_arguments_are_named(args: tuple[float, float, int], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        overestimator(Logistic(), *args)
