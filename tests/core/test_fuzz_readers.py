"""Property-based fuzzing of every reader and of ``Result.from_dict``.

Whatever the bytes or the JSON, a reader either returns a valid instance or raises
:class:`~figop_opt.io.FormatError` (a ValueError naming the file); ``Result.from_dict``
either returns a result whose fields hold their invariants or raises ValueError naming a
field. No other exception escapes: no RecursionError, OverflowError, KeyError,
IndexError, AttributeError or ZeroDivisionError.
"""

from __future__ import annotations

import contextlib
import json
import math
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from figop_opt import Constant, Instance, Result, Termination
from figop_opt.generate import random_euclidean
from figop_opt.io import FormatError, read_instance
from figop_opt.io.json_format import instance_from_dict, instance_to_dict, parse_json
from figop_opt.io.kuleuven import instance_from_kuleuven, parse_kuleuven
from figop_opt.io.oplib import instance_from_oplib, parse_oplib, parse_oplib_solution

FUZZ = settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow],
    derandomize=True,
)  # fmt: skip

# JSON values: numbers of every kind JSON can spell, strings, nesting.
scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=False, allow_infinity=False),
    st.text(max_size=8),
)
json_values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=5), st.dictionaries(st.text(max_size=8), inner, max_size=5)
    ),
    max_leaves=30,
)
number_text = st.one_of(
    st.integers(-(10**6), 10**6).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(["1_0", "\u0663", "0x10", "1e999", "-", ".", "1e", "+.5", "nan", "Inf"]),
)


def _valid_instance_dict(n: int) -> dict[str, Any]:
    inst = random_euclidean(n, seed=n, frontload=Constant(), end_mode="fixed")
    return instance_to_dict(inst)


def _reads_or_refuses(read: Any, *args: Any) -> None:
    try:
        out = read(*args)
    except FormatError:
        return
    if isinstance(out, Instance):
        assert out.n >= 1 and math.isfinite(out.budget)


@FUZZ
@given(data=st.binary(max_size=400))
def test_any_bytes_read_or_refused(data: bytes, tmp_path_factory: pytest.TempPathFactory) -> None:
    folder = tmp_path_factory.mktemp("fuzz")
    for suffix in (".json", ".txt", ".oplib"):
        path = folder / f"x{suffix}"
        path.write_bytes(data)
        _reads_or_refuses(read_instance, path)


@FUZZ
@given(json_values)
def test_any_json_value_read_or_refused(value: Any) -> None:
    text = json.dumps(value)
    _reads_or_refuses(lambda: instance_from_dict(parse_json(text, "x.json"), "x.json"))


@FUZZ
@given(
    st.integers(2, 5),
    st.sampled_from(["n", "costs", "rewards", "budget", "root", "end", "frontload", "coords",
                     "version", "format", "keys", "meta"]),
    json_values,
)  # fmt: skip
def test_a_valid_instance_with_one_field_replaced(n: int, field: str, value: Any) -> None:
    data = _valid_instance_dict(n)
    data[field] = value
    text = json.dumps(data)
    _reads_or_refuses(lambda: instance_from_dict(parse_json(text, "x.json"), "x.json"))


@FUZZ
@given(st.lists(st.lists(number_text, min_size=0, max_size=4), min_size=0, max_size=6))
def test_kuleuven_text_read_or_refused(rows: list[list[str]]) -> None:
    text = "\n".join(" ".join(r) for r in rows)
    _reads_or_refuses(lambda: instance_from_kuleuven(parse_kuleuven(text, "x.txt"), "x"))


_OPLIB_KEYS = ["NAME", "TYPE", "DIMENSION", "COST_LIMIT", "EDGE_WEIGHT_TYPE", "ROUTE_NODES",
               "ROUTE_SCORE", "ROUTE_COST"]  # fmt: skip
_WORDS = st.sampled_from(["OP", "EUC_2D", "GEO", "ATT", "CEIL_2D", "XYZ"])
_OPLIB_SECTIONS = ["NODE_COORD_SECTION", "NODE_SCORE_SECTION", "DEPOT_SECTION",
                   "NODE_SEQUENCE_SECTION", "EOF"]  # fmt: skip


def _header_text(keys: list[str], words: Any, sections: list[str]) -> Any:
    """Lines of a TSPLIB-style file: ``KEY : value``, section names, rows of numbers."""
    return st.lists(
        st.one_of(
            st.tuples(st.sampled_from(keys), st.one_of(number_text, words)).map(
                lambda kv: f"{kv[0]} : {kv[1]}"),
            st.sampled_from(sections),
            st.lists(number_text, min_size=1, max_size=3).map(" ".join),
        ),
        max_size=25,
    )  # fmt: skip


@FUZZ
@given(_header_text(_OPLIB_KEYS, _WORDS, _OPLIB_SECTIONS))
def test_oplib_text_read_or_refused(lines: list[str]) -> None:
    text = "\n".join(lines)
    _reads_or_refuses(lambda: instance_from_oplib(parse_oplib(text, "x.oplib"), "x"))
    _reads_or_refuses(lambda: parse_oplib_solution(text, "x.sol"))


_TSPLIB_KEYS = ["NAME", "TYPE", "DIMENSION", "EDGE_WEIGHT_TYPE", "EDGE_WEIGHT_FORMAT",
                "CAPACITY"]  # fmt: skip
_TSPLIB_SECTIONS = ["NODE_COORD_SECTION", "DEMAND_SECTION", "DEPOT_SECTION",
                    "EDGE_WEIGHT_SECTION", "EOF"]  # fmt: skip
_TSPLIB_WORDS = st.sampled_from(["EUC_2D", "CEIL_2D", "ATT", "GEO", "EXPLICIT", "FULL_MATRIX",
                                 "LOWER_ROW", "UPPER_ROW", "TSP", "CVRP", "x"])  # fmt: skip


@FUZZ
@given(
    lines=_header_text(_TSPLIB_KEYS, _TSPLIB_WORDS, _TSPLIB_SECTIONS),
    rewards=st.sampled_from([None, "gen1", "gen2", "gen3", "demand"]),
)  # fmt: skip
def test_tsplib_text_read_or_refused(
    lines: list[str], rewards: Any, tmp_path_factory: pytest.TempPathFactory
) -> None:
    from figop_opt.io import read_tsplib

    path = tmp_path_factory.mktemp("tsp") / "x.vrp"
    path.write_text("\n".join(lines))
    _reads_or_refuses(lambda: read_tsplib(path, budget=10.0, rewards=rewards))


def _valid_result() -> dict[str, Any]:
    inst = Instance(costs=[[0, 1, 2], [1, 0, 1], [2, 1, 0]], rewards=[0, 3, 4], budget=4)
    return Result.build(
        inst, [0, 1, 2], bound=20.0, status=Termination.TIME_LIMIT, runtime=0.5, solver="fuzz"
    ).to_dict()


_RESULT_FIELDS = list(_valid_result())


@FUZZ
@given(st.sampled_from(_RESULT_FIELDS), json_values)
def test_result_from_dict_with_one_field_replaced(field: str, value: Any) -> None:
    data = _valid_result()
    data[field] = value
    try:
        res = Result.from_dict(data)
    except ValueError as exc:
        assert "field" in str(exc) or "figop result" in str(exc)
        return
    assert res.path is None or all(isinstance(v, int) and v >= 0 for v in res.path)
    for x in (res.objective, res.bound, res.runtime):
        assert x is None or math.isfinite(x)
    assert res.runtime is None or res.runtime >= 0
    if res.solution.value == "optimal":
        assert res.bound is not None


@FUZZ
@given(json_values)
def test_result_from_dict_of_any_json(value: Any) -> None:
    with contextlib.suppress(ValueError):
        Result.from_dict(value)


def test_shipped_catalogue_is_fuzzed_too(tmp_path: Path) -> None:
    """The fuzz's valid starting points are valid: a sanity check of the strategies."""
    inst = instance_from_dict(parse_json(json.dumps(_valid_instance_dict(3)), "x.json"), "x")
    assert inst.n == 3
    assert Result.from_dict(_valid_result()).path == (0, 1, 2)
