"""TSPLIB .tsp and VRPLIB .vrp files read through vrplib (figop_opt.io.tsplib)."""

from __future__ import annotations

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
    with pytest.raises(FormatError, match=r"short\.tsp"):
        read_tsplib(short, budget=5.0)
    with pytest.raises(FileNotFoundError):
        read_tsplib(tmp_path / "none.tsp", budget=5.0)
    lenient = tmp_path / "lenient.tsp"
    lenient.write_text((DATA / "a5.tsp").read_text().replace("2 3 4", "2 1_0 4"))
    with pytest.raises(FormatError, match=r"line 8: section data must be numbers, got '1_0'"):
        read_tsplib(lenient, budget=5.0)
    far = tmp_path / "far.tsp"
    far.write_text((DATA / "a5.tsp").read_text().replace("2 3 4", "2 inf 4"))
    with pytest.raises(FormatError, match="line 8: section data must be numbers, got 'inf'"):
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
