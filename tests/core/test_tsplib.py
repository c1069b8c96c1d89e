"""TSPLIB .tsp and VRPLIB .vrp files read through vrplib (figop_opt.io.tsplib)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from figop_opt.cli import main
from figop_opt.io import FormatError, read_instance, read_tsplib
from figop_opt.io.oplib import tsplib_distances

DATA = Path(__file__).resolve().parent.parent / "data" / "tsplib"
OPLIB = Path(__file__).resolve().parents[2] / "instances" / "sources" / "op" / "OPLib"


def test_tsp_coordinates_rounded_as_tsplib_and_gen1_rewards() -> None:
    inst = read_tsplib(DATA / "a5.tsp", budget=20.0)
    assert inst.n == 5 and inst.root == 0 and inst.end_mode == "closed"
    assert inst.costs[0].tolist() == [0.0, 5.0, 10.0, 5.0, 7.0]  # nint(sqrt(50)) = 7
    assert inst.rewards.tolist() == [0.0, 1.0, 1.0, 1.0, 1.0]
    assert inst.frontload.is_constant and inst.meta["format"] == "tsplib"


def test_vrp_demands_are_the_rewards_and_the_depot_the_root() -> None:
    inst = read_tsplib(DATA / "c5.vrp", budget=25.0)
    assert inst.rewards.tolist() == [0.0, 3.0, 4.0, 2.0, 6.0] and inst.root == 0
    assert read_tsplib(DATA / "c5.vrp", budget=25.0, rewards="gen1").rewards.sum() == 4.0


def test_explicit_full_matrix_and_lower_row() -> None:
    inst = read_tsplib(DATA / "full4.tsp", budget=10.0)
    assert inst.costs.tolist() == [[0, 3, 5, 6], [3, 0, 4, 2], [5, 4, 0, 7], [6, 2, 7, 0]]
    assert inst.coords is None
    assert np.array_equal(read_tsplib(DATA / "lower-row4.tsp", budget=10.0).costs, inst.costs)


@pytest.mark.parametrize("gen", ["gen2", "gen3"])
def test_score_generations_match_oplib(gen: str, tmp_path: Path) -> None:
    """att48 written as a plain .tsp and read with OPLib's score rule gives OPLib's
    instance: the same ATT distances, the same scores (the depot's aside)."""
    ref = read_instance(OPLIB / gen / f"att48-{gen}-50.oplib")
    assert ref.coords is not None
    lines = ["NAME : att48", "TYPE : TSP", "DIMENSION : 48", "EDGE_WEIGHT_TYPE : ATT",
             "NODE_COORD_SECTION"]  # fmt: skip
    lines += [f"{k + 1} {x:g} {y:g}" for k, (x, y) in enumerate(ref.coords)]
    tsp = tmp_path / "att48.tsp"
    tsp.write_text("\n".join([*lines, "EOF", ""]))
    inst = read_tsplib(tsp, budget=ref.budget, rewards=gen)  # type: ignore[arg-type]
    assert np.array_equal(inst.costs, ref.costs)
    assert np.array_equal(inst.costs, tsplib_distances(ref.coords, "ATT"))
    keep = np.arange(48) != ref.root
    assert np.array_equal(inst.rewards[keep], ref.rewards[keep])


def test_bad_files_and_arguments_are_named(tmp_path: Path) -> None:
    with pytest.raises(FormatError, match=r"lower-diag4.tsp, line 5: EDGE_WEIGHT_FORMAT"):
        read_tsplib(DATA / "lower-diag4.tsp", budget=5.0)
    with pytest.raises(FormatError, match="has no budget"):
        read_instance(DATA / "a5.tsp")
    with pytest.raises(FormatError, match="no DEMAND_SECTION"):
        read_tsplib(DATA / "a5.tsp", budget=5.0, rewards="demand")
    with pytest.raises(ValueError, match="rewards must be one of"):
        read_tsplib(DATA / "a5.tsp", budget=5.0, rewards="gen9")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="budget"):
        read_tsplib(DATA / "a5.tsp", budget=-1.0)
    short = tmp_path / "short.tsp"
    short.write_text("NAME : s\nTYPE : TSP\nDIMENSION : 4\nEDGE_WEIGHT_TYPE : EUC_2D\n"
                     "NODE_COORD_SECTION\n1 0 0\n2 1 1\n")  # fmt: skip
    with pytest.raises(FormatError, match=r"short\.tsp: NODE_COORD_SECTION has 2 node\(s\), "
                       "DIMENSION says 4"):  # fmt: skip
        read_tsplib(short, budget=5.0)
    with pytest.raises(FileNotFoundError):
        read_tsplib(tmp_path / "none.tsp", budget=5.0)
    lenient = tmp_path / "lenient.tsp"
    lenient.write_text((DATA / "a5.tsp").read_text().replace("2 3 4", "2 1_0 4"))
    with pytest.raises(FormatError, match=r"line 8: coord must be a number, got '1_0'"):
        read_tsplib(lenient, budget=5.0)
    far = tmp_path / "far.tsp"
    far.write_text((DATA / "a5.tsp").read_text().replace("2 3 4", "2 inf 4"))
    with pytest.raises(FormatError, match="line 8: coord must be a number, got 'inf'"):
        read_tsplib(far, budget=5.0)


def test_cli_solves_and_converts_a_tsp_with_a_budget(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["solve", str(DATA / "a5.tsp"), "--budget", "20", "--solver", "dp"]) == 0
    assert "optimal" in capsys.readouterr().out
    out = tmp_path / "c.json"
    assert main(["convert", str(DATA / "c5.vrp"), str(out), "--budget", "25"]) == 0
    assert read_instance(out) == read_tsplib(DATA / "c5.vrp", budget=25.0)
    capsys.readouterr()
    assert main(["solve", str(DATA / "a5.tsp")]) == 2
    err = capsys.readouterr().err
    assert "give --budget" in err and len(err.strip().splitlines()) == 1


_A5 = (DATA / "a5.tsp").read_text()


@pytest.mark.parametrize(
    ("edit", "message", "line"),
    [
        (("5 7 1\n", "5 7 1\nNODE_COORD_SECTION\n"), "NODE_COORD_SECTION appears twice", 12),
        (("5 7 1\n", "5 7 1\nNAME : again\n"), "keyword NAME after a section", 12),
        (("COMMENT : five points", "COMMENT : stops at EOF here"), "only the last line", 3),
        (("COMMENT : five points", "COMMENT : see NODE_COORD_SECTION"), "_SECTION", 3),
        (("2 3 4\n", "3 3 4\n"), "expected node id 2, got 3", 8),
        (("2 3 4\n", "2 3\n"), "'id' and 2 number(s), got 2 field(s)", 8),
        (("DIMENSION : 5", "DIMENSION : 5.0"), "DIMENSION must be an integer", 4),
        (("NAME : a5\n", "NAME : a5\nNAME : b5\n"), "keyword NAME appears twice", 2),
        (("5 7 1\n", "5 7 1\nDEPOT_SECTION\n1 -1 2\n"), "depot 2 after the -1", 13),
        (("5 7 1\n", "5 7 1\nDEPOT_SECTION\n9\n-1\n"), "depot 9 is not a node in 1..5", 13),
    ],
)
def test_the_family_check_names_the_line(
    edit: tuple[str, str], message: str, line: int, tmp_path: Path
) -> None:
    """What vrplib would read leniently (or cut short) is refused with its line."""
    path = tmp_path / "x.tsp"
    path.write_text(_A5.replace(*edit))
    with pytest.raises(FormatError, match=re.escape(message)) as info:
        read_tsplib(path, budget=20.0)
    assert info.value.line == line


def test_oplib_goes_through_the_same_check(tmp_path: Path) -> None:
    """An OPLib file is checked by the same rules, OPLib's own keywords included."""
    text = (
        "NAME : t\nTYPE : OP\nDIMENSION : 3\nCOST_LIMIT : 1_0\nEDGE_WEIGHT_TYPE : EUC_2D\n"
        "NODE_COORD_SECTION\n1 0 0\n2 1 0\n3 0 1\nNODE_SCORE_SECTION\n1 0\n2 5\n3 7\n"
        "DEPOT_SECTION\n1\n-1\nEOF\n"
    )
    path = tmp_path / "t.oplib"
    path.write_text(text)
    with pytest.raises(FormatError, match="line 4: COST_LIMIT must be a number, got '1_0'"):
        read_instance(path)
    path.write_text(text.replace("1_0", "10").replace("3 7\n", "3 7\n4 1\n"))
    with pytest.raises(FormatError, match=r"has 4 node\(s\), DIMENSION says 3: rows past"):
        read_instance(path)
    path.write_text(text.replace("1_0", "10"))
    inst = read_instance(path)
    assert (inst.n, inst.budget, inst.root, list(inst.rewards)) == (3, 10.0, 0, [0.0, 5.0, 7.0])
