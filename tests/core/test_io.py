"""File formats: JSON round trip and schema, classic readers on the shipped data, and one
small bad file per error kind."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from helpers import DATA, TSILIGIRIDES_2, instances
from hypothesis import given, settings

from figop_opt import Constant, Exponential, Instance, Logistic, evaluate
from figop_opt.generate import random_euclidean
from figop_opt.io import (
    FormatError,
    instance_from_dict,
    instance_to_dict,
    parse_kuleuven,
    parse_oplib,
    read_instance,
    read_oplib_solution,
    schema,
    solution_path,
    tsplib_distances,
    write_instance,
)
from figop_opt.models import dp

BAD = DATA / "bad"

# file, fragment of the message, line number (None: about the whole file)
BAD_FILES = [
    ("kul_bad_header.txt", "header must be 'Tmax P'", 1),
    ("kul_bad_number.txt", "x must be a number, got 'abc'", 3),
    ("kul_truncated_point.txt", "point line must be 'x y score' (3 numbers), got 2 field(s)", 4),
    ("kul_one_point.txt", "needs at least 2 points", None),
    ("kul_two_paths.txt", "only single-path instances (P = 1)", 1),
    ("kul_empty.txt", "empty file", None),
    ("kul_negative_score.txt", "rewards[1] must be >= 0, got -3.0", None),
    ("kul_negative_budget.txt", "budget must be positive and finite, got -5.0", None),
    ("op_no_eof.oplib", "no EOF line: the file is truncated", None),
    ("op_bad_weight_type.oplib", "EDGE_WEIGHT_TYPE 'EUC_3D' is not supported", 5),
    ("op_missing_dimension.oplib", "missing keyword DIMENSION", None),
    ("op_coord_count.oplib", "NODE_COORD_SECTION has 2 node(s), DIMENSION says 3", None),
    ("op_bad_coord.oplib", "coord must be a number, got 'x'", 8),
    ("op_wrong_id.oplib", "expected node id 2, got 3", 8),
    ("op_negative_score.oplib", "rewards[1] must be >= 0, got -5.0", None),
    ("op_bad_cost_limit.oplib", "COST_LIMIT must be a number, got 'ten'", 4),
    ("op_missing_scores.oplib", "missing NODE_SCORE_SECTION", None),
    ("op_bad_depot.oplib", "depot 9 is not a node in 1..3", 15),
    ("js_invalid.json", "invalid JSON", 3),
    ("js_wrong_format.json", "field 'format' must be 'figop-instance'", None),
    ("js_wrong_version.json", "field 'version' must be 1, got 2", None),
    ("js_missing_costs.json", "missing field 'costs'", None),
    ("js_negative_budget.json", "budget must be positive and finite, got -5", None),
    ("js_n_mismatch.json", "field 'n' is 3 but costs has 2 nodes", None),
    ("js_unknown_field.json", "unknown field 'colour'", None),
    ("js_end_out_of_range.json", "end must be a node index in [0, 1], got 4", None),
    ("js_bad_frontload.json", "Logistic.k3 must be > 0, got 0", None),
    ("js_ragged_costs.json", "costs is ragged", None),
]
BAD_SOLUTIONS = [
    ("sol_no_terminator.sol", "no EOF line", None),
    ("sol_route_nodes_mismatch.sol", "ROUTE_NODES says 5 but NODE_SEQUENCE_SECTION lists 2", 2),
    ("sol_bad_node.sol", "node id must be an integer, got 'zwei'", 5),
]


def test_every_bad_file_is_in_the_table() -> None:
    """Each file in tests/data/bad is exercised by the raises-test below."""
    listed = {name for name, _, _ in BAD_FILES + BAD_SOLUTIONS}
    assert listed == {p.name for p in BAD.iterdir()}


@pytest.mark.parametrize(("name", "fragment", "line"), BAD_FILES)
def test_bad_instance_file_raises_with_file_and_line(
    name: str, fragment: str, line: int | None
) -> None:
    """A malformed or truncated file raises FormatError naming the file and the line."""
    path = BAD / name
    with pytest.raises(FormatError) as info:
        read_instance(path)
    err = info.value
    assert fragment in str(err)
    assert str(path) in str(err) and err.source == str(path)
    assert err.line == line
    if line is not None:
        assert f"line {line}" in str(err)


@pytest.mark.parametrize(("name", "fragment", "line"), BAD_SOLUTIONS)
def test_bad_solution_file_raises_with_file_and_line(
    name: str, fragment: str, line: int | None
) -> None:
    """A malformed .sol raises FormatError naming the file and the line."""
    with pytest.raises(FormatError) as info:
        read_oplib_solution(BAD / name)
    assert fragment in str(info.value) and info.value.line == line and name in str(info.value)


def test_format_error_is_a_value_error() -> None:
    """Callers that catch ValueError catch reader errors too."""
    assert issubclass(FormatError, ValueError)


def test_missing_file_is_file_not_found() -> None:
    """A missing file is FileNotFoundError with its name."""
    with pytest.raises(FileNotFoundError, match=r"nope\.json"):
        read_instance("nope.json")


# --- JSON ---------------------------------------------------------------------------------


def full_instance() -> Instance:
    inst = random_euclidean(
        7, seed=5, budget=123.456, frontload=Exponential(0.35, 17.5), end_mode="fixed"
    )
    return inst.replace(
        keys=["root", 11, "c-2", 3, "x", 99, "y"], meta={**inst.meta, "map": "maze", "t": 12.5}
    )


def test_json_round_trip_is_lossless(tmp_path: Path) -> None:
    """write_instance then read_instance gives an equal instance, floats bit for bit."""
    inst = full_instance()
    path = tmp_path / "a.json"
    write_instance(inst, path)
    back = read_instance(path)
    assert back == inst
    assert back.costs.tobytes() == inst.costs.tobytes()
    assert back.keys == inst.keys and dict(back.meta) == dict(inst.meta)


@settings(max_examples=80, deadline=None)
@given(instances(max_n=6))
def test_json_round_trip_property(instance: Instance) -> None:
    """Any valid instance survives the dictionary round trip unchanged."""
    assert instance_from_dict(json.loads(json.dumps(instance_to_dict(instance)))) == instance


def test_schema_validates_written_files(tmp_path: Path) -> None:
    """Every instance file and result file the package writes validates against the
    shipped schemas; a corrupted one does not."""
    inst_schema, res_schema = schema("instance"), schema("result")
    jsonschema.Draft202012Validator.check_schema(inst_schema)
    for i, inst in enumerate(
        [
            full_instance(),
            random_euclidean(1, seed=0),
            random_euclidean(5, seed=1, end_mode="closed", frontload=Constant()),
        ]
    ):
        path = tmp_path / f"{i}.json"
        write_instance(inst, path)
        jsonschema.validate(json.loads(path.read_text()), inst_schema)
        jsonschema.validate(json.loads(dp.solve(inst).to_json()), res_schema)
    data = json.loads((tmp_path / "0.json").read_text())
    data["budget"] = -1
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(data, inst_schema)


def test_write_failure_leaves_existing_file_intact(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """If writing fails midway, the file already there is unchanged and no temp is left."""
    path = tmp_path / "keep.json"
    write_instance(random_euclidean(4, seed=0), path)
    before = path.read_bytes()

    import figop_opt.io as io_mod

    def boom(instance: Instance) -> str:
        raise RuntimeError("disk full")

    monkeypatch.setattr(io_mod, "dumps_instance", boom)
    with pytest.raises(RuntimeError):
        io_mod.write_instance(random_euclidean(9, seed=1), path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["keep.json"]


# --- classic formats -----------------------------------------------------------------------


def test_kuleuven_parse_by_hand() -> None:
    """Tmax P header, x y score lines; start is point 1, end point 2, Euclidean costs."""
    data = parse_kuleuven("10 1\n0 0 0\n3 4 0\n6 8 5\n")
    assert data["budget"] == 10 and data["scores"] == [0, 0, 5]
    inst = read_instance_text("10 1\n0 0 0\n3 4 0\n6 8 5\n", "t.txt")
    assert inst.root == 0 and inst.end == 1 and isinstance(inst.frontload, Constant)
    assert inst.costs[0, 2] == 10.0 and inst.costs[1, 2] == 5.0


def read_instance_text(text: str, name: str) -> Instance:
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / name
        path.write_text(text)
        return read_instance(path)


def test_tsplib_rounding() -> None:
    """EUC_2D is nint, CEIL_2D the ceiling, ATT the pseudo-Euclidean distance."""
    xy = np.array([[0.0, 0.0], [3.0, 4.4], [10.0, 0.0]])
    euc = tsplib_distances(xy, "EUC_2D")
    assert euc[0, 1] == 5 and euc[0, 2] == 10  # sqrt(28.36) = 5.33 -> 5
    assert tsplib_distances(xy, "CEIL_2D")[0, 1] == 6
    att = tsplib_distances(xy, "ATT")
    # sqrt(100 / 10) = 3.162..., nint 3 < 3.162 so 4
    assert att[0, 2] == 4
    # GEO: Reinelt's formula gives an integer distance in km, symmetric, zero diagonal.
    geo = tsplib_distances(np.array([[38.24, 20.42], [39.57, 26.15]]), "GEO")
    assert geo[0, 1] == geo[1, 0] and geo[0, 1] == int(geo[0, 1]) and geo[0, 0] == 0
    assert 400 < geo[0, 1] < 700


def test_oplib_parse_by_hand() -> None:
    """Header, coordinates, scores and depot of a tiny OPLib file."""
    text = (
        "NAME : t\nTYPE : OP\nDIMENSION : 3\nCOST_LIMIT : 20\nEDGE_WEIGHT_TYPE: EUC_2D\n"
        "NODE_COORD_SECTION\n1 0 0\n2 3 4\n3 6 8\nNODE_SCORE_SECTION\n1 1\n2 5\n3 7\n"
        "DEPOT_SECTION\n 1\n -1\nEOF\n"
    )
    data = parse_oplib(text)
    assert data["dimension"] == 3 and data["cost_limit"] == 20 and data["depot"] == 0
    inst = read_instance_text(text, "t.oplib")
    assert inst.end_mode == "closed" and inst.costs[0, 2] == 10
    assert evaluate(inst, [0, 1, 2, 0]).objective == 12


def all_files(root: Path, pattern: str) -> list[Path]:
    return sorted(root.glob(pattern))


def test_every_classic_file_loads(op_data: Path) -> None:
    """Every Tsiligirides, Chao and OPLib file in instances/sources/op loads."""
    kul = [p for p in all_files(op_data, "*/*.txt")]
    oplib = all_files(op_data, "OPLib/gen*/*.oplib")
    assert len(kul) >= 80 and len(oplib) >= 27
    for path in kul:
        inst = read_instance(path)
        assert inst.root == 0 and inst.end == 1 and inst.n in (21, 32, 33, 64, 66)
    for path in oplib:
        inst = read_instance(path)
        assert inst.end_mode == "closed" and inst.n >= 48


@pytest.mark.slow
@pytest.mark.parametrize(("budget", "optimum"), sorted(TSILIGIRIDES_2.items()))
def test_dp_proves_tsiligirides_set_2(op_data: Path, budget: int, optimum: int) -> None:
    """The DP proves the published optimum of Tsiligirides set 2 at every budget."""
    path = op_data / "Tsiligirides_2" / f"tsiligirides_problem_2_budget_{budget}.txt"
    inst = read_instance(path)
    res = dp.solve(inst)
    assert res.is_optimal
    assert res.objective == pytest.approx(optimum, abs=1e-9)


def test_ea4op_solutions_are_feasible_and_score_what_they_say(op_data: Path) -> None:
    """Each EA4OP .sol path is a feasible closed tour whose cost and score (the depot's
    score counted, as OPLib does) are the ones the file states."""
    sols = all_files(op_data, "OPLib/ea4op/gen*/*.sol")
    assert len(sols) >= 27
    for sol_path in sols:
        inst = read_instance(op_data / "OPLib" / sol_path.parent.name / (sol_path.stem + ".oplib"))
        sol = read_oplib_solution(sol_path)
        ev = evaluate(inst, solution_path(sol, inst))
        assert ev.feasible, (sol_path.name, ev.reasons)
        assert ev.total_cost == sol["route_cost"]
        assert ev.objective + inst.meta["depot_score"] == sol["route_score"]


def test_solution_path_checks_nodes() -> None:
    """solution_path rejects node ids outside the instance and a wrong start."""
    inst = random_euclidean(3, seed=0, end_mode="closed", frontload=Logistic())
    with pytest.raises(IndexError, match="solution node 7"):
        solution_path({"sequence": [1, 7]}, inst)
    with pytest.raises(ValueError, match="not at the depot"):
        solution_path({"sequence": [2, 1]}, inst)
    assert solution_path({"sequence": [1, 3, 2]}, inst) == [0, 2, 1, 0]


def test_classic_instances_write_back_to_their_own_formats(tmp_path: Path) -> None:
    """``.oplib`` and KU Leuven text written from a read instance read back to the same
    costs, scores, budget, root and end; a closed Euclidean tour goes to KU Leuven text
    with its end a copy of the start; what a format cannot hold is refused, naming why."""
    from figop_opt.frontload import Constant
    from figop_opt.generate import random_euclidean
    from figop_opt.io.kuleuven import dumps_kuleuven
    from figop_opt.io.oplib import dumps_oplib

    src = Path(__file__).resolve().parents[2] / "instances" / "sources" / "op"
    cases = [
        (next((src / "OPLib" / "gen1").glob("*.oplib")), dumps_oplib, ".oplib"),
        (next((src / "OPLib" / "gen3").glob("*.oplib")), dumps_oplib, ".oplib"),
        (src / "Tsiligirides_2" / "tsiligirides_problem_2_budget_15.txt", dumps_kuleuven, ".txt"),
        (next((src / "ChaoSet_66").glob("*.txt")), dumps_kuleuven, ".txt"),
    ]
    for path, dumps, suffix in cases:
        inst = read_instance(path)
        out = tmp_path / f"{path.stem}{suffix}"
        out.write_text(dumps(inst))
        back = read_instance(out)
        np.testing.assert_allclose(back.costs, inst.costs, rtol=0, atol=0)
        np.testing.assert_array_equal(back.rewards, inst.rewards)
        assert (back.budget, back.root, back.end, back.n) == (
            inst.budget,
            inst.root,
            inst.end,
            inst.n,
        )
    closed = random_euclidean(9, seed=4, budget=180.0, frontload=Constant(), end_mode="closed")
    (tmp_path / "c.txt").write_text(dumps_kuleuven(closed))
    back = read_instance(tmp_path / "c.txt")
    assert back.n == closed.n + 1 and back.end == 1 and back.costs[0, 1] == 0.0
    np.testing.assert_allclose(back.costs[2:, 2:], np.delete(np.delete(closed.costs, 0, 0), 0, 1))
    with pytest.raises(ValueError, match="classic OP only"):
        dumps_kuleuven(random_euclidean(5, seed=0))
    with pytest.raises(ValueError, match="free end"):
        dumps_kuleuven(random_euclidean(5, seed=0, frontload=Constant()))
    with pytest.raises(ValueError, match="closed tours only"):
        dumps_oplib(read_instance(cases[2][0]))
    with pytest.raises(ValueError, match="TSPLIB distances only"):
        dumps_oplib(closed)


def _explicit(fmt: str, weights: str, n: int = 3) -> str:
    scores = "\n".join(f"{i + 1} {i}" for i in range(n))
    return (
        f"NAME : tiny\nTYPE : OP\nDIMENSION : {n}\nCOST_LIMIT : 10\n"
        f"EDGE_WEIGHT_TYPE : EXPLICIT\nEDGE_WEIGHT_FORMAT : {fmt}\nEDGE_WEIGHT_SECTION\n"
        f"{weights}\nNODE_SCORE_SECTION\n{scores}\nDEPOT_SECTION\n1\n-1\nEOF\n"
    )


@pytest.mark.parametrize(
    ("fmt", "weights"),
    [
        ("FULL_MATRIX", "0 1 2\n1 0 3\n2 3 0"),
        ("UPPER_ROW", "1 2\n3"),
        ("LOWER_ROW", "1\n2 3"),
        ("UPPER_DIAG_ROW", "0 1 2\n0 3\n0"),
        ("LOWER_DIAG_ROW", "0\n1 0\n2 3 0"),
    ],
)
def test_oplib_explicit_weights_in_every_tsplib_matrix_format(fmt: str, weights: str) -> None:
    from figop_opt.io.oplib import instance_from_oplib, parse_oplib

    inst = instance_from_oplib(parse_oplib(_explicit(fmt, weights)))
    assert inst.costs.tolist() == [[0, 1, 2], [1, 0, 3], [2, 3, 0]]
    assert inst.coords is None and inst.end_mode == "closed" and inst.budget == 10


@pytest.mark.parametrize(
    ("fmt", "weights", "match"),
    [
        ("UPPER_ROW", "1 2", "has 2 weights; UPPER_ROW of DIMENSION 3 needs 3"),
        ("UPPER_ROW", "1 -2 3", "finite and >= 0"),
        ("UPPER_COL", "1 2 3", "EDGE_WEIGHT_FORMAT 'UPPER_COL' is not supported"),
        ("FULL_MATRIX", "0 1 x\n1 0 3\n2 3 0", "EDGE_WEIGHT_SECTION data must be numbers"),
    ],
)
def test_oplib_bad_explicit_weights_are_refused(fmt: str, weights: str, match: str) -> None:
    from figop_opt.io.oplib import parse_oplib

    with pytest.raises(FormatError, match=match):
        parse_oplib(_explicit(fmt, weights))


def test_oplib_explicit_weights_need_their_format() -> None:
    from figop_opt.io.oplib import parse_oplib

    text = _explicit("UPPER_ROW", "1 2\n3").replace("EDGE_WEIGHT_FORMAT : UPPER_ROW\n", "")
    with pytest.raises(FormatError, match="missing keyword EDGE_WEIGHT_FORMAT"):
        parse_oplib(text)


def test_the_explicit_oplib_files_load_and_their_ea4op_routes_fit(op_data: Path) -> None:
    """brazil58, gr48, gr120 and hk48 (generations 1-3): EA4OP's routes are feasible and
    score as they should; such an instance is not written back as OPLib."""
    from figop_opt import evaluate
    from figop_opt.io import read_oplib_solution
    from figop_opt.io.oplib import dumps_oplib, solution_path

    explicit = ("brazil58", "gr48", "gr120", "hk48")
    files = [
        p for p in all_files(op_data, "OPLib-mid/gen*/*.oplib") if p.name.split("-")[0] in explicit
    ]
    assert len(files) == 12
    for path in files:
        inst = read_instance(path)
        sol = path.parent.parent / "ea4op" / path.parent.name / (path.stem + ".sol")
        ev = evaluate(inst, solution_path(read_oplib_solution(sol), inst))
        assert ev.feasible and ev.objective > 0
    with pytest.raises(ValueError, match=r"TSPLIB distances only|coordinates"):
        dumps_oplib(inst)
