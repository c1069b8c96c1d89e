"""The stopping criteria: each alone, combined, split into shares; and the one rule that
turns ``stop`` and ``time_limit`` into the criterion a solver runs under."""

from __future__ import annotations

import math
import time

import pytest

from figop_opt.result import Termination
from figop_opt.stop import (
    DEFAULT_TIME_LIMIT,
    AnyOf,
    Deadline,
    MaxIterations,
    MaxRuntime,
    StoppingCriterion,
    criterion,
)


def test_criteria_alone_and_combined() -> None:
    stop = AnyOf(MaxIterations(2), MaxRuntime(1e9))
    assert [stop(0.0) for _ in range(3)] == [False, False, True]
    assert stop.reason() is Termination.ITERATION_LIMIT
    assert stop.termination is Termination.ITERATION_LIMIT
    assert AnyOf(MaxRuntime(0.0))(0.0)
    assert Deadline(time.perf_counter() - 1)(0.0)
    assert not Deadline(math.inf)(0.0)
    assert isinstance(AnyOf(), StoppingCriterion)


def test_seconds_left_and_shares() -> None:
    """A share is a fresh criterion for a fraction of what is left: time for a clock,
    calls for an iteration limit; an AnyOf shares every member."""
    clock = MaxRuntime(10.0)
    assert 9.0 < clock.seconds_left() <= 10.0
    half = clock.share(0.5)
    assert 4.0 < half.seconds_left() <= 5.0
    assert clock.share(0.5, at_most=1.0).seconds_left() <= 1.0
    assert clock.share(0.0).seconds_left() == 0.0
    assert Deadline(math.inf).share(0.1).seconds_left() == math.inf
    limit = MaxIterations(10)
    limit(0.0)
    assert limit.share(0.5).limit == 5 and limit.seconds_left() == math.inf
    both = AnyOf(MaxRuntime(10.0), MaxIterations(4)).share(0.5)
    assert 4.0 < both.seconds_left() <= 5.0
    assert [both(0.0) for _ in range(3)] == [False, False, True]
    assert AnyOf(MaxIterations(3)).deadline() == math.inf


def test_a_share_of_a_share_keeps_its_clock() -> None:
    """A solver run for part of another's time gets an AnyOf inside an AnyOf: its
    deadline is still found (the exact portfolio's stages ran without one otherwise)."""
    outer = criterion(time_limit=10.0).share(0.5)
    inner = criterion(outer)
    at = inner.deadline()
    assert math.isfinite(at) and 4.0 < at - time.perf_counter() <= 5.0
    assert inner.clock() is not None and inner.clock() is outer.clock()
    nested = criterion(criterion(criterion(time_limit=3.0).share(1.0)).share(1.0))
    assert math.isfinite(nested.deadline())
    assert criterion(AnyOf(MaxIterations(3)).share(0.5)).deadline() == math.inf


def test_the_default_rule() -> None:
    """With neither ``stop`` nor ``time_limit``: DEFAULT_TIME_LIMIT; with either, those
    given only."""
    default = criterion()
    assert DEFAULT_TIME_LIMIT - 1 < default.seconds_left() <= DEFAULT_TIME_LIMIT
    only_iterations = criterion(max_iterations=5)
    assert only_iterations.seconds_left() == math.inf
    both = criterion(MaxIterations(3), time_limit=2.0)
    assert 1.0 < both.seconds_left() <= 2.0
    assert criterion(Deadline(math.inf)).seconds_left() == math.inf


@pytest.mark.parametrize(
    ("make", "error", "fragment"),
    [
        (lambda: MaxRuntime(-1.0), ValueError, "time_limit"),
        (lambda: MaxRuntime(math.inf), ValueError, "time_limit"),
        (lambda: MaxRuntime("5"), TypeError, "time_limit"),
        (lambda: MaxIterations(-1), ValueError, "max_iterations"),
        (lambda: MaxIterations(2.5), TypeError, "max_iterations"),
        (lambda: Deadline(math.nan), ValueError, "NaN"),
        (lambda: MaxRuntime(1.0).share(1.5), ValueError, "fraction"),
        (lambda: criterion(stop=lambda best: True), TypeError, "stopping criterion"),
        (lambda: AnyOf(3), TypeError, "stopping criterion"),
    ],
)
def test_bad_criteria(make, error, fragment) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(error, match=fragment):
        make()


def test_a_solver_honours_a_stop() -> None:
    """Every solver takes ``stop``: an iteration limit ends FIG-GLS after that many
    local searches and the label search before its first round; the exact portfolio
    under a spent deadline still answers with a path."""
    from figop_opt.generate import random_euclidean
    from figop_opt.heuristics import gls
    from figop_opt.models import dssr, portfolio

    inst = random_euclidean(20, seed=3)
    res = gls.solve(inst, stop=MaxIterations(3))
    assert res.status is Termination.ITERATION_LIMIT and res.stats["iterations"] <= 3
    none = dssr.solve(inst, stop=MaxIterations(0))
    assert none.status is Termination.ITERATION_LIMIT and none.stats["rounds"] == []
    assert none.path is not None and none.bound is not None
    spent = portfolio.solve(inst, stop=Deadline(time.perf_counter()))
    assert spent.path is not None
