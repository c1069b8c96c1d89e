"""The Instance: validation of every field, immutability, variants and derived views."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_allclose

from figop_opt import Constant, Exponential, Instance, Logistic


def base(**changes: Any) -> dict[str, Any]:
    """Keyword arguments of a valid 3-node instance, with some replaced."""
    kwargs: dict[str, Any] = {
        "costs": [[0, 1, 2], [1, 0, 3], [2, 3, 0]],
        "rewards": [0, 5, 7],
        "budget": 10.0,
    }
    kwargs.update(changes)
    return kwargs


NAN, INF = math.nan, math.inf

# (id, keyword changes, exception type, fragment the message must contain)
BAD_INPUTS: list[tuple[str, dict[str, Any], type[Exception], str]] = [
    (
        "costs-not-square",
        {"costs": [[0, 1], [1, 0], [2, 3]]},
        ValueError,
        "costs must be a square n x n matrix, got shape (3, 2)",
    ),
    (
        "costs-1d",
        {"costs": [0, 1, 2]},
        ValueError,
        "costs must be a square n x n matrix, got shape (3,)",
    ),
    ("costs-3d", {"costs": np.zeros((2, 2, 2))}, ValueError, "got shape (2, 2, 2)"),
    ("costs-ragged", {"costs": [[0, 1, 2], [1, 0], [2, 3, 0]]}, ValueError, "costs is ragged"),
    ("costs-empty", {"costs": np.zeros((0, 0)), "rewards": []}, ValueError, "at least one node"),
    (
        "costs-nan",
        {"costs": [[0, NAN, 2], [1, 0, 3], [2, 3, 0]]},
        ValueError,
        "costs[0][1] must be finite, got nan",
    ),
    (
        "costs-inf",
        {"costs": [[0, 1, 2], [1, 0, INF], [2, 3, 0]]},
        ValueError,
        "costs[1][2] must be finite, got inf",
    ),
    (
        "costs-negative",
        {"costs": [[0, 1, 2], [1, 0, 3], [-2, 3, 0]]},
        ValueError,
        "costs[2][0] must be >= 0, got -2.0",
    ),
    (
        "costs-diagonal",
        {"costs": [[0, 1, 2], [1, 0.5, 3], [2, 3, 0]]},
        ValueError,
        "costs[1][1] (diagonal) must be 0, got 0.5",
    ),
    (
        "costs-string",
        {"costs": "0 1; 1 0"},
        TypeError,
        "costs must be an array of numbers, got str",
    ),
    ("costs-none", {"costs": None}, TypeError, "costs must be an array of numbers, got NoneType"),
    (
        "costs-text-entries",
        {"costs": [["a", "b"], ["c", "d"]], "rewards": [0, 1]},
        ValueError,
        "costs must hold numbers only",
    ),
    (
        "rewards-short",
        {"rewards": [0, 5]},
        ValueError,
        "rewards must have length n=3 (one per node), got shape (2,)",
    ),
    ("rewards-long", {"rewards": [0, 5, 7, 9]}, ValueError, "rewards must have length n=3"),
    ("rewards-2d", {"rewards": [[0, 5, 7]]}, ValueError, "got shape (1, 3)"),
    ("rewards-nan", {"rewards": [0, NAN, 7]}, ValueError, "rewards[1] must be finite, got nan"),
    ("rewards-inf", {"rewards": [0, 5, INF]}, ValueError, "rewards[2] must be finite, got inf"),
    ("rewards-negative", {"rewards": [0, -5, 7]}, ValueError, "rewards[1] must be >= 0, got -5.0"),
    (
        "rewards-dict",
        {"rewards": {"a": 1}},
        TypeError,
        "rewards must be an array of numbers, got dict",
    ),
    ("budget-zero", {"budget": 0}, ValueError, "budget must be positive and finite, got 0"),
    (
        "budget-negative",
        {"budget": -3.5},
        ValueError,
        "budget must be positive and finite, got -3.5",
    ),
    ("budget-nan", {"budget": NAN}, ValueError, "budget must be positive and finite, got nan"),
    ("budget-inf", {"budget": INF}, ValueError, "budget must be positive and finite, got inf"),
    ("budget-string", {"budget": "10"}, TypeError, "budget must be a real number, got '10'"),
    ("budget-bool", {"budget": True}, TypeError, "budget must be a real number, got True"),
    ("root-out-of-range", {"root": 3}, IndexError, "root must be a node index in [0, 2], got 3"),
    ("root-negative", {"root": -1}, IndexError, "root must be a node index in [0, 2], got -1"),
    ("root-float", {"root": 1.0}, TypeError, "root must be an int node index, got 1.0"),
    ("end-out-of-range", {"end": 7}, IndexError, "end must be a node index in [0, 2], got 7"),
    ("end-string", {"end": "1"}, TypeError, "end must be an int node index, got '1'"),
    (
        "frontload-callable",
        {"frontload": lambda a: 1.0},
        TypeError,
        "frontload must be a Logistic, Exponential or Constant",
    ),
    ("frontload-none", {"frontload": None}, TypeError, "frontload must be a Logistic"),
    (
        "coords-wrong-length",
        {"coords": [[0, 0], [1, 1]]},
        ValueError,
        "coords must have shape (3, 2), got (2, 2)",
    ),
    (
        "coords-3d-points",
        {"coords": [[0, 0, 0], [1, 1, 1], [2, 2, 2]]},
        ValueError,
        "coords must have shape (3, 2), got (3, 3)",
    ),
    (
        "coords-nan",
        {"coords": [[0, 0], [1, NAN], [2, 2]]},
        ValueError,
        "coords[1][1] must be finite, got nan",
    ),
    (
        "keys-wrong-length",
        {"keys": ["a", "b"]},
        ValueError,
        "keys must have length n=3 (one per node), got 2",
    ),
    ("keys-duplicate", {"keys": ["a", "b", "a"]}, ValueError, "keys[2] duplicates keys[0]: 'a'"),
    ("keys-duplicate-int", {"keys": [4, 4, 5]}, ValueError, "keys[1] duplicates keys[0]: 4"),
    ("keys-float", {"keys": [1, 2.5, 3]}, TypeError, "keys[1] must be an int or str, got 2.5"),
    ("keys-string", {"keys": "abc"}, TypeError, "keys must be a sequence of int or str, got str"),
    ("meta-not-mapping", {"meta": [1, 2]}, TypeError, "meta must be a mapping, got list"),
    ("meta-not-json", {"meta": {"when": object()}}, TypeError, "meta must be JSON-serialisable"),
    ("meta-int-key", {"meta": {1: "x"}}, TypeError, "meta keys must be str, got 1"),
    (
        "costs-complex",
        {"costs": np.array([[0, 1, 2], [1, 0, 3], [2, 3, 0]], dtype=complex)},
        TypeError,
        "costs must be an array of real numbers, got dtype complex128",
    ),
    (
        "rewards-masked",
        {"rewards": np.ma.masked_array([0, 5, 7], mask=[0, 1, 0])},
        ValueError,
        "rewards is a masked array with masked entries",
    ),
    (
        "rewards-set",
        {"rewards": {0, 5, 7}},
        TypeError,
        "rewards must be an array of numbers, got an unordered set",
    ),
    (
        "costs-strings-dtype",
        {"costs": np.array([["0", "1", "2"], ["1", "0", "3"], ["2", "3", "0"]])},
        TypeError,
        "costs must be an array of real numbers, got dtype <U1",
    ),
]


def test_catalogue_is_large() -> None:
    """The issue asks for a catalogue of at least 30 bad inputs."""
    assert len(BAD_INPUTS) >= 30


@pytest.mark.parametrize(
    ("changes", "exc", "fragment"), [b[1:] for b in BAD_INPUTS], ids=[b[0] for b in BAD_INPUTS]
)
def test_bad_input_raises_naming_field_and_value(
    changes: dict[str, Any], exc: type[Exception], fragment: str
) -> None:
    """Each bad value raises the right exception type with the field and value named."""
    with pytest.raises(exc) as info:
        Instance(**base(**changes))
    assert fragment in str(info.value)


def test_valid_instance_and_defaults() -> None:
    """A plain instance: free end, root 0, the paper's Logistic(1, 50, 10)."""
    inst = Instance(**base())
    assert inst.n == 3 and inst.root == 0 and inst.end is None
    assert inst.end_mode == "free"
    assert inst.frontload == Logistic(1, 50, 10)
    assert inst.costs.dtype == np.float64 and inst.meta == {}


def test_end_modes() -> None:
    """end None is free, end == root is a closed tour, another node a fixed end."""
    assert Instance(**base(end=0)).end_mode == "closed"
    assert Instance(**base(end=2)).end_mode == "fixed"
    assert Instance(**base(root=1, end=1)).end_mode == "closed"


def test_arrays_are_read_only_and_copied() -> None:
    """Arrays are private read-only copies: neither the caller nor a user can mutate them."""
    costs = np.array([[0.0, 1.0], [2.0, 0.0]])
    inst = Instance(costs=costs, rewards=[0, 1], budget=5, coords=[[0, 0], [1, 1]])
    costs[0, 1] = 99
    assert inst.costs[0, 1] == 1.0
    for arr in (inst.costs, inst.rewards, inst.coords):
        assert arr is not None
        with pytest.raises(ValueError, match="read-only"):
            arr[0] = 5
    with pytest.raises(dataclasses.FrozenInstanceError):
        inst.budget = 3  # type: ignore[misc]
    with pytest.raises(TypeError):
        inst.meta["x"] = 1  # type: ignore[index]


def test_meta_is_detached_from_the_caller() -> None:
    """meta is copied: changing the caller's dict later does not change the instance."""
    meta = {"map": "maze", "nested": {"seed": 1}}
    inst = Instance(**base(meta=meta))
    meta["nested"]["seed"] = 2
    assert inst.meta["nested"]["seed"] == 1


def test_replace_validates_and_keeps_the_rest() -> None:
    """replace builds a validated variant; the original is unchanged."""
    inst = Instance(**base(keys=["r", "a", "b"]))
    other = inst.replace(budget=3.0, frontload=Constant())
    assert other.budget == 3.0 and other.keys == inst.keys and inst.budget == 10.0
    with pytest.raises(ValueError, match="budget"):
        inst.replace(budget=-1)


def test_equality_compares_contents() -> None:
    """Two instances with equal fields are equal; one different field makes them differ."""
    a = Instance(**base())
    b = Instance(**base())
    assert a == b and hash(a) == hash(b)
    assert a != Instance(**base(budget=11))
    assert a != Instance(**base(frontload=Exponential(0.7, 50)))
    assert a != Instance(**base(costs=[[0, 1, 2], [1, 0, 3], [2, 3.5, 0]]))


def test_asymmetric_and_non_metric_costs_are_allowed() -> None:
    """Costs from maps may be asymmetric and break the triangle inequality."""
    costs = [[0, 10, 1], [1, 0, 1], [1, 1, 0]]
    inst = Instance(costs=costs, rewards=[0, 1, 1], budget=5)
    assert_allclose(inst.shortest_paths[0], [0, 2, 1])


def test_shortest_paths_handle_zero_cost_edges() -> None:
    """Zero-cost edges between distinct nodes are real edges for the shortest paths."""
    costs = [[0, 0, 5], [0, 0, 0], [5, 0, 0]]
    inst = Instance(costs=costs, rewards=[0, 1, 1], budget=5)
    assert_allclose(inst.shortest_paths, np.zeros((3, 3)))
    assert not inst.shortest_paths.flags.writeable


def test_keys_lookup() -> None:
    """index_of_key maps a stable key back to its node index."""
    inst = Instance(**base(keys=[10, "a", 7]))
    assert inst.index_of_key("a") == 1 and inst.index_of_key(7) == 2
    with pytest.raises(KeyError):
        inst.index_of_key("zz")
    with pytest.raises(ValueError, match="no keys"):
        Instance(**base()).index_of_key(1)


def test_clustered_instances_are_seeded_and_shaped_as_a_robots() -> None:
    """random_clustered: the same seed gives the same instance; nodes bunch around few
    centres, rewards are heavy-tailed, asymmetry makes the two directions differ within
    its factor; bad arguments are refused naming them."""
    from figop_opt.generate import random_clustered, random_euclidean

    a = random_clustered(200, seed=4, asymmetry=0.3)
    b = random_clustered(200, seed=4, asymmetry=0.3)
    assert np.array_equal(a.costs, b.costs) and np.array_equal(a.rewards, b.rewards)
    assert a.meta["clusters"] in (2, 3, 4) and a.budget == 200.0
    rewards = np.asarray(a.rewards)[1:]
    assert rewards.min() >= 1.0 and rewards.max() > 8 * np.median(rewards)
    xy = np.asarray(a.coords)
    d = np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1))
    ratio = np.asarray(a.costs)[d > 0] / d[d > 0]
    assert ratio.min() >= 1.0 - 1e-12 and ratio.max() <= 1.3 + 1e-12
    assert not np.allclose(a.costs, np.asarray(a.costs).T)
    # bunched: a node's nearest neighbour is nearer than among uniform points
    uniform = np.asarray(random_euclidean(200, seed=4).coords)
    du = np.sqrt(((uniform[:, None] - uniform[None]) ** 2).sum(-1))
    np.fill_diagonal(d, np.inf)
    np.fill_diagonal(du, np.inf)
    assert np.median(d.min(axis=1)) < np.median(du.min(axis=1))
    sym = random_clustered(30, seed=1)
    assert np.allclose(sym.costs, np.asarray(sym.costs).T)
    for kwargs, match in (
        ({"spread": 0.0}, "spread"), ({"tail": -1.0}, "tail"), ({"asymmetry": -0.1}, "asymmetry"),
        ({"clusters": 0}, "clusters"),
    ):  # fmt: skip
        with pytest.raises(ValueError, match=match):
            random_clustered(10, **kwargs)  # type: ignore[arg-type]
