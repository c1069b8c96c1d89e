"""The planner-facing helper a mission calls once per planning episode: any solver of the
package by its registry name, warm-started from the previous episode's plan."""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from typing import Any, Literal, get_args

import numpy as np

from figop_opt.heuristics import exp, gls, greedy, op
from figop_opt.heuristics._common import WarmStart, initial_sequence, problem_of, to_path
from figop_opt.instance import Instance, Key
from figop_opt.models import portfolio
from figop_opt.result import Result
from figop_opt.stop import StoppingCriterion

__all__ = ["METHODS", "Method", "canonical_method", "plan"]

Method = Literal["gls", "op", "exp", "greedy", "exact"]
#: The planners :func:`plan` knows: the solver registry's names
#: (:data:`figop_opt.orchestration.solvers.SOLVERS`).
METHODS: tuple[str, ...] = get_args(Method)

#: Old names still accepted, with a DeprecationWarning.
ALIASES = {"fig": "gls"}


def canonical_method(method: str) -> Method:
    """``method`` by its registry name (``"fig"`` is ``"gls"``, with a
    DeprecationWarning).

    Raises
    ------
    ValueError
        For an unknown method, naming the known ones.
    """
    if method in ALIASES:
        new = ALIASES[method]
        warnings.warn(
            f"method {method!r} is deprecated; use {new!r} (the solver registry's name)",
            DeprecationWarning,
            stacklevel=3,
        )
        method = new
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    return method  # type: ignore[return-value]


def plan(
    instance: Instance,
    method: Method = "gls",
    previous: Sequence[Key] | WarmStart | None = None,
    *,
    new_nodes: Sequence[Key] | None = None,
    stop: StoppingCriterion | None = None,
    time_limit: float | None = None,
    seed: int | np.random.Generator = 0,
    params: Mapping[str, Any] | Any | None = None,
) -> Result:
    """Plan a path for one episode.

    Parameters
    ----------
    instance
        This episode's instance.
    method
        ``gls`` (FIG-GLS; ``fig`` is its deprecated name), ``op`` (GLS with
        ``F = 1``), ``exp`` (GLS with the paper's exponential discount), ``greedy``
        (nearest node first) or ``exact`` (the exact portfolio, for instances with few
        nodes).
    previous
        The previous episode's plan: its node keys in order (see
        :func:`~figop_opt.heuristics.path_keys`), or a
        :class:`~figop_opt.heuristics.WarmStart`.  On an instance without keys, a
        sequence is taken as node indices of this instance.
    new_nodes
        Keys (node indices without keys) of the nodes that appeared since the previous
        episode; FIG-GLS puts them at the front of the warm-start path.
    stop, time_limit
        The method's stopping criterion and time limit (:func:`figop_opt.stop.criterion`;
        with neither, :data:`figop_opt.stop.DEFAULT_TIME_LIMIT`).
    seed
        Seed of the randomized methods.
    params
        The method's parameters.

    Returns
    -------
    Result
        The plan; its objective is under the instance's ``F`` whatever the method.

    Raises
    ------
    ValueError
        For an unknown method, naming the known ones.
    """
    return _plan(
        instance,
        method,
        previous,
        new_nodes=new_nodes,
        stop=stop,
        time_limit=time_limit,
        seed=seed,
        params=params,
    )


def _plan(
    instance: Instance,
    method: Method = "gls",
    previous: Sequence[Key] | WarmStart | None = None,
    *,
    new_nodes: Sequence[Key] | None = None,
    stop: StoppingCriterion | None = None,
    time_limit: float | None = None,
    seed: int | np.random.Generator = 0,
    params: Mapping[str, Any] | Any | None = None,
) -> Result:
    """The work of :func:`plan`, whose docstring gives the arguments and the result."""
    method = canonical_method(method)
    initial: Sequence[int] | WarmStart | None
    if previous is None or isinstance(previous, WarmStart):
        initial = previous
        if initial is not None and new_nodes is not None:
            initial = WarmStart(initial.keys, new=new_nodes, known=initial.known)
    elif instance.keys is not None:
        initial = WarmStart(list(previous), new=new_nodes)
    else:
        initial = [int(v) for v in previous]
        if new_nodes is not None:
            fresh = [int(v) for v in new_nodes]
            initial = fresh + [v for v in initial if v not in set(fresh)]
    if method == "exact":
        start: Sequence[int] | None
        if isinstance(initial, WarmStart):
            problem = problem_of(instance, metric=False, near=False)
            start = to_path(problem, initial_sequence(instance, problem, initial))
        else:
            start = initial
        exact_seed = seed if isinstance(seed, int) else int(seed.integers(2**31))
        return portfolio.solve(
            instance, stop=stop, time_limit=time_limit, seed=exact_seed, initial=start,
            params=params,
        )  # fmt: skip
    module = {"gls": gls, "op": op, "exp": exp, "greedy": greedy}[method]
    return module.solve(  # type: ignore[no-any-return]
        instance, stop=stop, time_limit=time_limit, seed=seed, initial=initial, params=params
    )
