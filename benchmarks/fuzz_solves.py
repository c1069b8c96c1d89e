"""A fuzz run of every registered solver and of the exact portfolio's bound stage
(``lp``) on random small instances, checked against a brute-force optimum
(hostile-input issue): 0 infeasible paths, 0 results the evaluator
scores differently, 0 bounds below the optimum, 0 false OPTIMAL, 0 heuristic objectives
above it, and no exception other than a ValueError refusal; with ``--scaled``, also 0
heuristic objectives more than 0.1 % below the same solver's with the rewards divided
back by their factor.

The instances are drawn to be awkward rather than typical: 2 to 9 nodes; Euclidean,
asymmetric, non-metric, zero-cost and duplicate-point costs; rewards of 0, equal
rewards and a spread of 1e6; free, fixed and closed ends; the paper's logistic ``F``,
random logistic and exponential ``F`` and the classic ``F = 1``; budgets from below the
cheapest edge to above every tour. The heuristics end on an iteration limit and the exact
solvers prove within a generous limit, so that no outcome depends on the machine's
speed. The brute force is ``tests/brute.py`` (imported through ``tests/helpers.py``),
which scores paths with its own arithmetic.

Usage::

    python benchmarks/fuzz_solves.py --instances 1000 --workers 2   # 10,000 solves
    python benchmarks/fuzz_solves.py --instances 1000 --scaled     # at every scale
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import traceback
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np
from _common import machine

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from helpers import brute_force  # the tests' independent reference

from figop_opt import Constant, Exponential, Instance, Logistic, evaluate
from figop_opt.orchestration.solvers import SOLVERS, get_solver

TOL = 1e-6


#: Ranges of the scale fuzz (``--scaled``): rewards times 10**U(-300, 300), costs and
#: budget times 10**U(-9, 9).
REWARD_DECADES, COST_DECADES = 300.0, 9.0


def scales(seed: int) -> tuple[float, float]:
    """The reward and cost factors of the scaled instance ``seed`` (a stream of their
    own, so that the scaled instance is the unscaled one, scaled)."""
    rng = np.random.default_rng([seed, 1])
    return 10.0 ** rng.uniform(-REWARD_DECADES, REWARD_DECADES), 10.0 ** rng.uniform(
        -COST_DECADES, COST_DECADES
    )


def draw(seed: int, scaled: bool = False) -> Instance:
    """One awkward random instance; with ``scaled``, its rewards, costs and budget
    multiplied by :func:`scales`."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 10))
    kind = rng.choice(["euclid", "asym", "nonmetric", "zeros", "dupes"])
    pts = rng.uniform(0, 100, size=(n, 2))
    if kind == "dupes":
        pts[rng.integers(0, n, size=n // 2)] = pts[0]
    costs = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
    if kind == "asym":
        costs = costs * rng.uniform(0.5, 1.5, size=(n, n))
    elif kind == "nonmetric":
        costs = rng.uniform(0, 100, size=(n, n))
    elif kind == "zeros":
        costs[rng.random((n, n)) < 0.3] = 0.0
    np.fill_diagonal(costs, 0.0)
    reward_kinds = [
        rng.uniform(0, 10, n),
        np.full(n, 5.0),
        10.0 ** rng.uniform(0, 6, n),
        rng.integers(0, 2, n).astype(float),
    ]
    rewards = reward_kinds[int(rng.integers(len(reward_kinds)))]
    k1, k2, k3 = rng.uniform(0, 5), rng.uniform(0, 200), rng.uniform(1, 50)
    frontloads = [
        Logistic(1, 50, 10),
        Constant(),
        Logistic(float(k1), float(k2), float(k3)),
        Exponential(float(rng.uniform(0.1, 0.99)), float(rng.uniform(5, 100))),
    ]
    frontload = frontloads[int(rng.integers(len(frontloads)))]
    end = [None, 1, 0][int(rng.integers(3))]  # free, fixed at node 1, closed tour
    budget = max(float(rng.choice([rng.uniform(0, 30), rng.uniform(30, 200), 1e4])), 1e-6)
    if scaled:
        by_reward, by_cost = scales(seed)
        rewards, costs, budget = rewards * by_reward, costs * by_cost, budget * by_cost
    return Instance(costs=costs, rewards=rewards, budget=budget, end=end, frontload=frontload)


def _kwargs(name: str) -> dict[str, Any]:
    if name == "routing":
        return {"time_limit": 60.0, "params": {"metaheuristic": "GREEDY_DESCENT"}}
    if SOLVERS[name].exact:
        return {"time_limit": 120.0}
    return {"max_iterations": 30}


def check(seed: int, scaled: bool = False) -> list[tuple[str, str]]:
    """Every solver on instance ``seed``, and the portfolio's bound stage ``lp``
    (:mod:`figop_opt.models.lp_bound`, whose path is only the trivial one): a list of
    (solver, outcome) pairs.  The tolerance is relative to the optimum, with a floor of
    a unit reward's size (1, or the reward factor of a scaled instance)."""
    from figop_opt.models import lp_bound

    inst = draw(seed, scaled)
    optimum, _ = brute_force(inst)
    unit = scales(seed)[0] if scaled else 1.0
    scale = max(unit, abs(optimum)) if math.isfinite(optimum) else unit
    out = []
    for name in [*SOLVERS, "lp"]:
        try:
            if name == "lp":
                res = lp_bound.solve(inst, seed=seed, time_limit=120.0)
            else:
                res = get_solver(name).solve(inst, seed=seed, **_kwargs(name))
        except ValueError as exc:
            out.append((name, f"refused: {str(exc)[:60]}"))
            continue
        except Exception:
            out.append((name, "EXCEPTION " + traceback.format_exc(limit=2).splitlines()[-1]))
            continue
        verdict = _verdict(inst, res, optimum, scale, bound_only=name == "lp")
        if verdict == "ok" and scaled and name != "lp" and not SOLVERS[name].exact:
            verdict = _scale_free(name, seed, res, unit)
        out.append((name, verdict))
    return out


def _scale_free(name: str, seed: int, res: Any, unit: float) -> str:
    """A heuristic's objective on the scaled instance (divided by the reward factor)
    against its objective on that instance with its rewards divided back (the same
    costs and ``F``, which the cost factor changes): "SCALE-DEPENDENT" when it is more
    than 0.1 % lower (rewards of 1e-12 once gave every heuristic the root alone)."""
    inst = draw(seed, True)
    back = inst.replace(rewards=np.asarray(inst.rewards) / scales(seed)[0])
    found = get_solver(name).solve(back, seed=seed, **_kwargs(name))
    if found.path == res.path:  # the same answer (its score may underflow once scaled)
        return "ok"
    plain, scaled = _own(found), _own(res) / unit
    if scaled < plain - 1e-3 * abs(plain):
        return "SCALE-DEPENDENT"
    return "ok"


def _own(res: Any) -> float:
    """The objective a heuristic searched for: a GLS baseline's under its own ``F``
    (the OP baseline's paths of one score under ``F = 1`` differ under the instance's),
    else the result's."""
    own = res.stats.get("own_objective") if res.stats else None
    return float(own if own is not None else res.objective)


def _verdict(inst: Instance, res: Any, optimum: float, scale: float, bound_only: bool) -> str:
    """What is wrong with ``res`` against the brute force's ``optimum`` ("ok" if
    nothing); a bound-only stage may have no path."""
    if res.bound is not None and not math.isfinite(res.bound):
        return "NON-FINITE BOUND"
    if res.bound is not None and res.bound < optimum - TOL * scale:
        return "BOUND BELOW THE OPTIMUM"
    if res.path is None:
        if bound_only or not math.isfinite(optimum):
            return "no path"
        return "NO PATH (one exists)"
    ev = evaluate(inst, res.path)
    if not (math.isfinite(res.objective) and math.isfinite(ev.objective)):
        return "NON-FINITE OBJECTIVE"
    if not ev.feasible:
        return "INFEASIBLE"
    if abs(ev.objective - res.objective) > TOL * scale:
        return "MISEVALUATED"
    if res.objective > optimum + TOL * scale:
        return "ABOVE THE OPTIMUM"
    if res.solution.value == "optimal" and res.objective < optimum - 1e-4 * scale:
        return "FALSE OPTIMAL"
    return "ok"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--instances", type=int, default=1000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument(
        "--scaled", action="store_true",
        help="rewards times 10**U(-300, 300), costs and budget times 10**U(-9, 9)",
    )  # fmt: skip
    args = parser.parse_args()
    seeds = range(args.first_seed, args.first_seed + args.instances)
    t0 = time.perf_counter()
    tally: Counter[tuple[str, str]] = Counter()
    bad: list[tuple[int, str, str]] = []
    with ProcessPoolExecutor(args.workers, mp_context=get_context("spawn")) as pool:
        jobs = pool.map(check, seeds, [args.scaled] * len(seeds), chunksize=4)
        for seed, rows in zip(seeds, jobs, strict=True):
            for name, verdict in rows:
                kind = verdict.split(":")[0] if verdict.startswith("refused") else verdict
                tally[(name, kind.split(" ")[0] if kind.startswith("EXCEPTION") else kind)] += 1
                if verdict.isupper() or verdict.startswith(("EXCEPTION", "NO PATH")):
                    bad.append((seed, name, verdict))
    wall = time.perf_counter() - t0
    solves = sum(tally.values())
    print(
        f"machine: {machine()}; {args.instances} {'scaled ' if args.scaled else ''}instances "
        f"(seeds {seeds.start}-{seeds.stop - 1}), {len(SOLVERS)} solvers and the lp stage, "
        f"{solves} solves in {wall / 60:.1f} min\n"
    )
    kinds = sorted({k for _, k in tally})
    print("| solver | " + " | ".join(kinds) + " |")
    print("|---|" + "---:|" * len(kinds))
    for name in [*SOLVERS, "lp"]:
        print(f"| {name} | " + " | ".join(str(tally[(name, k)]) for k in kinds) + " |")
    print(f"\n{len(bad)} failures")
    for seed, name, verdict in bad[:50]:
        print(f"- seed {seed}, {name}: {verdict}")


if __name__ == "__main__":
    main()
