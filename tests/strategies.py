"""Hypothesis strategies for valid instances, shared by the property tests."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from figop_opt import Constant, Exponential, Instance, Logistic

frontloads = st.one_of(
    st.builds(
        Logistic,
        st.floats(0, 5),
        st.floats(-100, 300),
        st.floats(0.1, 100),
    ),
    st.builds(Exponential, st.floats(0.05, 1.0), st.floats(0.5, 200)),
    st.just(Constant()),
)


@st.composite
def instances(draw: st.DrawFn, min_n: int = 1, max_n: int = 8) -> Instance:
    """A valid instance of any end mode: Euclidean, asymmetric or with zero-cost edges."""
    n = draw(st.integers(min_n, max_n))
    kind = draw(st.sampled_from(["euclidean", "random", "duplicates"]))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    if kind == "random":
        costs = rng.uniform(0, 60, (n, n))
    else:
        pts = rng.uniform(0, 100, (n, 2))
        if kind == "duplicates":
            pts[rng.integers(0, n, n)] = pts[0]
        costs = np.sqrt(((pts[:, None] - pts[None]) ** 2).sum(-1))
    np.fill_diagonal(costs, 0.0)
    rewards = rng.uniform(0, 10, n) if draw(st.booleans()) else np.zeros(n)
    root = draw(st.integers(0, n - 1))
    modes = ["free", "closed"] + (["fixed"] if n >= 2 else [])
    mode = draw(st.sampled_from(modes))
    end = None if mode == "free" else root if mode == "closed" else (root + 1) % n
    budget = draw(st.floats(0.5, 400))
    return Instance(costs, rewards, budget, root=root, end=end, frontload=draw(frontloads))


@st.composite
def instance_and_path(draw: st.DrawFn, max_n: int = 8) -> tuple[Instance, list[int]]:
    """An instance and a path of distinct nodes from its root (feasibility not assured)."""
    inst = draw(instances(max_n=max_n))
    others = [v for v in range(inst.n) if v != inst.root]
    tail = draw(st.permutations(others))
    k = draw(st.integers(0, len(others)))
    return inst, [inst.root, *tail[:k]]
