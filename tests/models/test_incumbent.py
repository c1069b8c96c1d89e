"""``figop_opt.models._incumbent``: the first paths and the time shares every exact
solver starts from."""

from __future__ import annotations

import math

import pytest
from helpers import MODES, random_instance

from figop_opt import evaluate
from figop_opt.generate import random_euclidean
from figop_opt.models import _incumbent
from figop_opt.models._common import build_graph
from figop_opt.stop import Deadline, MaxIterations, criterion


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("family", ["constant", "logistic"])
def test_first_incumbent_is_feasible_and_scored_by_the_evaluator(mode: str, family: str) -> None:
    for seed in range(4):
        inst = random_instance(9, mode, family, 101 * seed + 7)
        path, value = _incumbent.first_incumbent(inst, None, 64, criterion(time_limit=30.0))
        if path is None:
            assert value == -math.inf
            continue
        ev = evaluate(inst, path)
        assert ev.feasible
        assert value == pytest.approx(ev.objective, rel=1e-12, abs=1e-12)


def test_the_callers_path_is_kept_when_it_is_the_best() -> None:
    inst = random_euclidean(12, seed=5, budget=150.0)
    best = _incumbent.first_incumbent(inst, None, 64, criterion(time_limit=30.0))
    path, value = _incumbent.first_incumbent(inst, best[0], 0, criterion(time_limit=30.0))
    assert value >= best[1] - 1e-12
    assert path == best[0] or value > best[1]


def test_improve_never_returns_less() -> None:
    inst = random_euclidean(30, seed=2, budget=200.0)
    start, value = _incumbent.first_incumbent(inst, None, 0, criterion(time_limit=30.0))
    path, better = _incumbent.improve(inst, start, criterion(time_limit=30.0))
    assert better >= value
    assert path is not None and evaluate(inst, path).feasible


def test_the_beam_serves_a_frontloaded_f_the_dp_holds() -> None:
    logistic = random_instance(9, "free", "logistic", 1)
    constant = random_instance(9, "free", "constant", 1)
    assert _incumbent.beam_applies(logistic, build_graph(logistic))
    assert not _incumbent.beam_applies(constant, build_graph(constant))


def test_shares_and_the_clock() -> None:
    shares = _incumbent.TimeShares()
    assert 0 < shares.start_share <= 1 and 0 < shares.improve_share <= 1
    clock = _incumbent.clock(criterion(MaxIterations(5), time_limit=10.0))
    assert isinstance(clock, Deadline)
    assert 0 < clock.seconds_left() <= 10.0
    assert _incumbent.clock(criterion(MaxIterations(5))).seconds_left() == math.inf


def test_begin_checks_the_arguments() -> None:
    inst = random_euclidean(6, seed=1)
    crit, t0, compile_time = _incumbent.begin(inst, None, 5.0, None, warm=False)
    assert compile_time == 0.0 and crit.seconds_left() <= 5.0 and t0 > 0
    with pytest.raises(TypeError):
        _incumbent.begin("not an instance", None, 5.0, None)
    with pytest.raises(ValueError, match="time_limit"):
        _incumbent.begin(inst, None, -1.0, None)
