"""The frontloading functions: values, stability, derivatives, shape information."""

from __future__ import annotations

import itertools
import math
import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

from figop_opt import Constant, Exponential, Logistic, frontload_from_dict

FAMILIES = [
    Logistic(1, 50, 10),
    Logistic(3, -5, 0.5),
    Exponential(0.7, 50),
    Exponential(1.0, 3),
    Constant(),
]


def test_logistic_matches_paper_formula() -> None:
    """F(a) = 1 + k1 / (1 + exp((a - k2) / k3)) at ordinary costs."""
    f = Logistic(1.0, 50.0, 10.0)
    for a in (0.0, 10.0, 50.0, 73.5, 200.0):
        assert f(a) == pytest.approx(1 + 1 / (1 + math.exp((a - 50) / 10)), rel=1e-15)
    assert f(50.0) == pytest.approx(1.5)


def test_exponential_matches_paper_formula() -> None:
    """E(a) = gamma ** (a / k)."""
    f = Exponential(0.7, 50.0)
    for a in (0.0, 25.0, 50.0, 400.0):
        assert f(a) == pytest.approx(0.7 ** (a / 50), rel=1e-12)


@pytest.mark.parametrize("f", FAMILIES, ids=repr)
def test_no_overflow_for_any_cost(f) -> None:  # type: ignore[no-untyped-def]
    """F is finite, without warnings, even at extreme costs of either sign."""
    a = np.array([-1e308, -1e6, -800.0, 0.0, 800.0, 1e6, 1e308])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        values = f(a)
    assert np.isfinite(values).all()


@pytest.mark.parametrize("f", FAMILIES, ids=repr)
def test_vectorised_and_scalar_agree(f) -> None:  # type: ignore[no-untyped-def]
    """The array call equals the scalar call elementwise; a scalar gives a float."""
    a = np.linspace(0, 300, 31)
    assert_allclose(f(a), [f(float(x)) for x in a], rtol=0, atol=0)
    assert isinstance(f(3.0), float)
    assert f(a.reshape(31, 1)).shape == (31, 1)


@pytest.mark.parametrize("f", FAMILIES, ids=repr)
def test_nonincreasing(f) -> None:  # type: ignore[no-untyped-def]
    """Every family is non-increasing in the cost (the DP's dominance relies on it)."""
    values = f(np.linspace(-50, 500, 2001))
    assert (np.diff(values) <= 1e-15).all()
    assert f.is_nonincreasing


@pytest.mark.parametrize("f", FAMILIES, ids=repr)
def test_derivatives_match_finite_differences(f) -> None:  # type: ignore[no-untyped-def]
    """derivative and second_derivative agree with central differences."""
    a = np.linspace(1, 150, 40)
    h = 1e-4
    assert_allclose(f.derivative(a), (f(a + h) - f(a - h)) / (2 * h), rtol=1e-5, atol=1e-9)
    assert_allclose(
        f.second_derivative(a),
        (f.derivative(a + h) - f.derivative(a - h)) / (2 * h),
        rtol=1e-5,
        atol=1e-9,
    )


@pytest.mark.parametrize("f", FAMILIES, ids=repr)
def test_curvature_intervals_agree_with_second_derivative(f) -> None:  # type: ignore[no-untyped-def]
    """On each reported piece the sign of F'' is the one the shape says."""
    pieces = f.curvature_intervals(0.0, 200.0)
    assert pieces[0][0] == 0.0 and pieces[-1][1] == 200.0
    for (_, hi, _), (lo, _, _) in itertools.pairwise(pieces):
        assert hi == lo
    for lo, hi, shape in pieces:
        inner = np.linspace(lo, hi, 50)[1:-1]
        d2 = f.second_derivative(inner)
        if shape == "concave":
            assert (d2 <= 1e-15).all()
        elif shape == "convex":
            assert (d2 >= -1e-15).all()
        else:
            assert_allclose(d2, 0.0, atol=1e-15)


def test_logistic_inflection_splits_concave_then_convex() -> None:
    """The logistic is concave before k2 and convex after it."""
    f = Logistic(1, 50, 10)
    assert f.inflection == 50
    assert f.curvature_intervals(0, 200) == [(0, 50, "concave"), (50, 200, "convex")]
    assert f.curvature_intervals(60, 200) == [(60, 200, "convex")]
    assert Exponential(0.7, 50).inflection is None


@pytest.mark.parametrize("f", FAMILIES, ids=repr)
def test_value_range(f) -> None:  # type: ignore[no-untyped-def]
    """value_range gives (F(hi), F(lo)) for a non-increasing F."""
    lo, hi = f.value_range(0, 250)
    assert lo == f(250.0) and hi == f(0.0)
    with pytest.raises(ValueError, match="lo <= hi"):
        f.value_range(5, 1)


@pytest.mark.parametrize("f", FAMILIES, ids=repr)
def test_dict_round_trip(f) -> None:  # type: ignore[no-untyped-def]
    """to_dict / frontload_from_dict round-trips exactly."""
    assert frontload_from_dict(f.to_dict()) == f


@pytest.mark.parametrize(
    ("make", "exc", "fragment"),
    [
        (lambda: Logistic(1, 50, 0), ValueError, "Logistic.k3 must be > 0, got 0"),
        (lambda: Logistic(1, 50, -2), ValueError, "Logistic.k3 must be > 0, got -2"),
        (lambda: Logistic(-1, 50, 10), ValueError, "Logistic.k1 must be >= 0, got -1"),
        (lambda: Logistic(1, math.nan, 10), ValueError, "Logistic.k2 must be finite"),
        (lambda: Logistic("1", 50, 10), TypeError, "Logistic.k1 must be a real number"),
        (lambda: Exponential(0, 50), ValueError, "Exponential.gamma must be in (0, 1], got 0"),
        (lambda: Exponential(1.5, 50), ValueError, "Exponential.gamma must be in (0, 1], got 1.5"),
        (lambda: Exponential(0.7, 0), ValueError, "Exponential.k must be > 0, got 0"),
        (lambda: Exponential(0.7, math.inf), ValueError, "Exponential.k must be finite"),
        (lambda: frontload_from_dict({"type": "sigmoid"}), ValueError, "frontload.type"),
        (
            lambda: frontload_from_dict({"type": "logistic", "k1": 1, "k2": 2}),
            ValueError,
            "needs parameter 'k3'",
        ),
        (
            lambda: frontload_from_dict({"type": "constant", "k": 1}),
            ValueError,
            "takes no parameter 'k'",
        ),
        (lambda: frontload_from_dict([1]), TypeError, "frontload must be an object"),
    ],
)
def test_bad_parameters_raise_naming_the_field(make, exc, fragment) -> None:  # type: ignore[no-untyped-def]
    """Out-of-domain parameters raise with the parameter and its value in the message."""
    with pytest.raises(exc) as info:
        make()
    assert fragment in str(info.value)
