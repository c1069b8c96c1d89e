"""What the tests share: where the data lives, instance builders and hypothesis strategies.

Test modules import from here (and the independent reference from ``brute``), never from
one another.  The benchmark scripts that need the tests' instance builders or the
brute-force reference import them from here too: this module is the one place the tests
and the benchmarks share code.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from brute import brute_force  # noqa: F401 (re-exported: the benchmarks' way to it)
from hypothesis import strategies as st

from figop_opt import Constant, Exponential, Instance, Logistic
from figop_opt.generate import random_euclidean

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent
#: Files the tests read: bad instances and maps.
DATA = TESTS / "data"
#: The public data the package ships (classic OP sets, real maps), with provenance.
SOURCES = ROOT / "instances" / "sources"
OP_DATA = SOURCES / "op"
MAPS = SOURCES / "maps"

#: The frontloading families the exact tests sweep.
FAMILIES = {
    "logistic": Logistic(1.0, 50.0, 10.0),
    "logistic-steep": Logistic(4.0, 30.0, 3.0),
    "exponential": Exponential(0.7, 50.0),
    "constant": Constant(),
}
MODES = ("free", "fixed", "closed")

#: The published optima of Tsiligirides set 2, by budget.
TSILIGIRIDES_2 = {
    15: 120,
    20: 200,
    23: 210,
    25: 230,
    27: 230,
    30: 265,
    32: 300,
    35: 320,
    38: 360,
    40: 395,
    45: 450,
}

#: Metres per cell of the shipped real maps that have no YAML of their own.
RESOLUTION = {
    "stage_willow-full.pgm": 0.1,
    "intel_freiburg_radish.pgm": 0.05,
    "dungeon_img_10000.png": 0.05,
    "movingai_maze512-16-0.map": 0.2,
}


def random_instance(n: int, mode: str, family: str, seed: int) -> Instance:
    """Random instance of one of three cost kinds (Euclidean, asymmetric, zero edges)."""
    rng = np.random.default_rng(seed)
    kind = seed % 3
    if kind == 1:
        costs = rng.uniform(0, 70, (n, n))  # asymmetric, no triangle inequality
    else:
        pts = rng.uniform(0, 100, (n, 2))
        costs = np.sqrt(((pts[:, None] - pts[None]) ** 2).sum(-1))
        if kind == 2:
            costs[costs < 25] = 0.0  # zero-cost edges between distinct nodes
    np.fill_diagonal(costs, 0.0)
    rewards = rng.uniform(0, 10, n)
    root = int(rng.integers(0, n))
    end = None if mode == "free" else root if mode == "closed" else (root + 1) % n
    budget = float(rng.uniform(40, 260))
    return Instance(costs, rewards, budget, root=root, end=end, frontload=FAMILIES[family])


def keyed_instance(n: int, seed: int, keys: list[int]) -> Instance:
    """``random_euclidean(n, seed)`` with node keys."""
    return random_euclidean(n, seed=seed).replace(keys=tuple(keys))


def shipped_maps() -> list[Path]:
    """The real maps in instances/sources/maps, one file per map."""
    out = []
    for f in sorted(MAPS.iterdir()):
        if f.is_dir() or f.suffix == ".md" or f.name.endswith("LICENCE.txt"):
            continue
        if f.suffix == ".pgm" and f.with_suffix(".yaml").exists():
            continue  # read through its YAML
        out.append(f)
    return out


# --- hypothesis strategies --------------------------------------------------------------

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
